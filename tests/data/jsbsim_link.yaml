# A short JSBSim mission for the MAVLink end-to-end test: a c172x and a J3Cub, one zone.
schema_version: 1
name: jsbsim-link
origin: {lat_deg: 47.26, lon_deg: 11.35, alt_m: 580.0}
area_m: [-1500, -1500, 7500, 6500]  # room for the start loiters before the ground station takes over
margin_m: 150.0
obstacles:
  - id: zone
    polygon: [[2200, 1500], [3600, 1500], [3600, 3200], [2200, 3200]]
uavs:
  - {id: uav1, position: [600, 800], heading_deg: 0, speed_mps: 50, dynamics: jsbsim, aircraft: c172x}
  - {id: uav2, position: [600, 4000], heading_deg: 0, speed_mps: 30, dynamics: jsbsim, aircraft: J3Cub}
tasks:
  - {id: cp1, position: [4800, 1000]}
  - {id: cp2, position: [4600, 4200]}
  - {id: cp3, position: [2900, 4300]}
sim:
  dt_s: 0.2
  t_max_s: 600
  task_radius_m: 100.0
  separation_m: 150.0
  sensor_range_m: 1500.0
  stall_timeout_s: 300.0
avoidance:
  horizon_s: 6.0
  influence_m: 600.0
