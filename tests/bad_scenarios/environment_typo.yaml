# mistake: misspelt key in the environment section
# expect: environment.navigation.position_sigma: unknown key; did you mean 'position_sigma_m'
schema_version: 1
name: base
area_m: [0, 0, 100, 100]
margin_m: 2.0
obstacles:
  - id: hangar
    polygon: [[20, 20], [40, 20], [40, 40], [20, 40]]
  - id: tower
    polygon: [[60, 60], [70, 60], [65, 72]]
popups:
  - id: threat1
    appears_s: 10
    polygon: [[70, 20], [80, 20], [75, 30]]
uavs:
  - id: uav1
    position: [5, 5]
    heading_deg: 45
    speed_mps: 5.0
    kind: fixed_wing
    capabilities: [camera]
  - id: uav2
    position: [95, 5]
    speed_mps: 4.0
    kind: multirotor
tasks:
  - id: t1
    position: [50, 50]
    type: camera
  - id: t2
    position: [10, 90]
events:
  - {at_s: 40, type: uav_lost, uav: uav2}
  - {at_s: 20, type: task_added, task: {id: t3, position: [90, 90]}}
environment:
  navigation: {position_sigma: 1.0}
