# Three light aircraft flown by JSBSim (dynamics: jsbsim) under uavfleet's autopilot loops.
schema_version: 1
name: jsbsim-fixed-wing
description: >-
  Two Cessna 172s (JSBSim's c172x, 50 and 45 m/s) and a Piper J-3 Cub (30 m/s) visit six
  check points among four no-fly zones on a 12 km x 10 km field, holding 1000 m above sea
  level. Each aircraft's turn radius is its own (V^2 / (g tan 30 deg): 442 m, 358 m and
  159 m), so the map is scaled to them: a 150 m margin, gaps between zones of at least
  1.6 km, check points at least two turn radii from every zone and from each other.
origin: {lat_deg: 47.26, lon_deg: 11.35, alt_m: 580.0}
area_m: [-1500, -1500, 13500, 11500]  # the field, and room for loitering at the start over MAVLink
margin_m: 150.0
obstacles:
  - id: zone_west
    polygon: [[2500, 2500], [4000, 2200], [4300, 4200], [2800, 4600]]
  - id: zone_north
    polygon: [[5200, 6500], [7600, 6300], [7800, 7600], [5400, 7900]]
  - id: zone_centre
    polygon: [[5800, 3000], [7200, 3000], [7200, 4600], [5800, 4600]]
  - id: zone_east
    polygon: [[9000, 1800], [10400, 2400], [10000, 4800], [8800, 4200]]
uavs:
  - {id: uav1, position: [1000, 1000], heading_deg: 30, speed_mps: 50, dynamics: jsbsim, aircraft: c172x}
  - {id: uav2, position: [1000, 5500], heading_deg: 0, speed_mps: 30, dynamics: jsbsim, aircraft: J3Cub}
  - {id: uav3, position: [6500, 1000], heading_deg: 90, speed_mps: 45, dynamics: jsbsim, aircraft: c172x}
tasks:
  - {id: cp1, position: [5000, 5200]}
  - {id: cp2, position: [6600, 8900]}
  - {id: cp3, position: [11000, 6500]}
  - {id: cp4, position: [3000, 8000]}
  - {id: cp5, position: [6500, 2200]}
  - {id: cp6, position: [9600, 5700]}
sim:
  dt_s: 0.2
  t_max_s: 1500
  task_radius_m: 100.0
  separation_m: 150.0
  sensor_range_m: 1500.0
  stall_timeout_s: 400.0
avoidance:
  horizon_s: 6.0
  influence_m: 600.0
assignment:
  algorithm: sequence  # whole routes per aircraft: each of the three gets a share
