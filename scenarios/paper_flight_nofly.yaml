# Paper section 8, Fig. 8, Table 2: the first flight experiment.
schema_version: 1
name: paper-flight-nofly
description: >-
  Reproduces the first flight experiment of paper section 8 (Figs. 8 and 9, Table 2):
  three fixed-wing UAVs start at the lower right of an 800 m field and fly toward the
  upper left to visit six reconnaissance check points, with a no-fly zone on the left.
  Realistic small fixed-wing aircraft: 15 m/s, 28.6 deg/s (turn radius about 30 m); a
  check point counts as visited within 15 m.
# Where the local frame's (0, 0) is on the earth, so the ground station can fly it with
# MAVLink (an open field near Zurich, the PX4 simulator's default home); x east, y north.
origin: {lat_deg: 47.397742, lon_deg: 8.545594, alt_m: 488.0}
area_m: [0, 0, 800, 800]
margin_m: 10.0
obstacles:
  - id: nofly_west
    polygon: [[60, 250], [230, 240], [260, 400], [200, 520], [70, 500]]
uavs:
  - {id: uav1, position: [690, 110], heading_deg: 135, speed_mps: 15, kind: fixed_wing, max_turn_rate_dps: 28.6}
  - {id: uav2, position: [740, 170], heading_deg: 135, speed_mps: 15, kind: fixed_wing, max_turn_rate_dps: 28.6}
  - {id: uav3, position: [630, 60], heading_deg: 135, speed_mps: 15, kind: fixed_wing, max_turn_rate_dps: 28.6}
tasks:
  - {id: cp1, position: [540, 300]}
  - {id: cp2, position: [330, 690]}
  - {id: cp3, position: [400, 420]}
  - {id: cp4, position: [110, 640]}
  - {id: cp5, position: [600, 560]}
  - {id: cp6, position: [90, 150]}
sim:
  dt_s: 0.1
  t_max_s: 600
  task_radius_m: 15.0
  separation_m: 20.0
  sensor_range_m: 150.0
  stall_timeout_s: 120.0
avoidance:
  influence_m: 80.0
