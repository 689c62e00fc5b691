# Paper section 8, Fig. 8, Table 2: the first flight experiment, in latitude/longitude.
# Generated from paper_flight_nofly.yaml (same mission; a test checks they agree within mm).
# coordinates: geodetic: every position/polygon pair is [lat_deg, lon_deg] (WGS-84).
schema_version: 1
name: paper-flight-nofly-geo
description: >-
  Reproduces the first flight experiment of paper section 8 (Figs. 8 and 9, Table 2):
  three fixed-wing UAVs start at the lower right of an 800 m field and fly toward the
  upper left to visit six reconnaissance check points, with a no-fly zone on the left.
  Realistic small fixed-wing aircraft: 15 m/s, 28.6 deg/s (turn radius about 30 m); a
  check point counts as visited within 15 m.
# Where the local frame's (0, 0) is on the earth, so the ground station can fly it with
# MAVLink (an open field near Zurich, the PX4 simulator's default home). area_m stays in
# metres east/north of it.
coordinates: geodetic
origin: {lat_deg: 47.397742, lon_deg: 8.545594, alt_m: 488.0}
area_m: [0, 0, 800, 800]
margin_m: 10.0
obstacles:
  - id: nofly_west
    polygon: [[47.39999046, 8.54638878], [47.39990048, 8.54864066], [47.40133949, 8.54903815], [47.40241877, 8.54824340], [47.40223892, 8.54652129]]
uavs:
  - {id: uav1, position: [47.39873096, 8.55473379], heading_deg: 135, speed_mps: 15, kind: fixed_wing, max_turn_rate_dps: 28.6}
  - {id: uav2, position: [47.39927053, 8.55539619], heading_deg: 135, speed_mps: 15, kind: fixed_wing, max_turn_rate_dps: 28.6}
  - {id: uav3, position: [47.39828133, 8.55393895], heading_deg: 135, speed_mps: 15, kind: fixed_wing, max_turn_rate_dps: 28.6}
tasks:
  - {id: cp1, position: [47.40043993, 8.55274711]}
  - {id: cp2, position: [47.40394767, 8.54996563]}
  - {id: cp3, position: [47.40151929, 8.55089271]}
  - {id: cp4, position: [47.40349805, 8.54705120]}
  - {id: cp5, position: [47.40277828, 8.55354225]}
  - {id: cp6, position: [47.39909107, 8.54678615]}
sim:
  dt_s: 0.1
  t_max_s: 600
  task_radius_m: 15.0
  separation_m: 20.0
  sensor_range_m: 150.0
  stall_timeout_s: 120.0
avoidance:
  influence_m: 80.0
