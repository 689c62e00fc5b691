# Paper section 8, Fig. 10: the second flight experiment, with pop-up threats.
schema_version: 1
name: paper-flight-popups
description: >-
  Reproduces the second flight experiment of paper section 8 (Fig. 10): two fixed-wing
  UAVs fly from the lower right of an 800 m field into an area with a known no-fly zone
  and four pop-up threat zones unknown at planning time. Each threat appears on or near
  the planned paths but at least several turn radii away from starts and check points,
  so a UAV that senses it (150 m range) has room to turn away; threat4 moves at 2.1 m/s.
  Same aircraft as the first experiment: 15 m/s, turn radius about 30 m.
# Where the local frame's (0, 0) is on the earth, so the ground station can fly it with
# MAVLink (the same open field as the first experiment); x east, y north.
origin: {lat_deg: 47.397742, lon_deg: 8.545594, alt_m: 488.0}
area_m: [0, 0, 800, 800]
margin_m: 10.0
obstacles:
  - id: nofly_west
    polygon: [[40, 280], [200, 260], [230, 420], [170, 520], [50, 500]]
popups:
  - id: threat1
    appears_s: 8
    polygon: [[480, 300], [510, 270], [550, 270], [580, 300], [580, 340], [550, 370], [510, 370], [480, 340]]
  - id: threat2
    appears_s: 20
    polygon: [[400, 535], [430, 505], [470, 505], [500, 535], [500, 575], [470, 605], [430, 605], [400, 575]]
  - id: threat3
    appears_s: 15
    polygon: [[270, 150], [300, 120], [340, 120], [370, 150], [370, 190], [340, 220], [300, 220], [270, 190]]
  - id: threat4
    appears_s: 5
    polygon: [[560, 550], [590, 520], [630, 520], [660, 550], [660, 590], [630, 620], [590, 620], [560, 590]]
    velocity_mps: [0.5, -2.0]
uavs:
  - {id: uav1, position: [700, 110], heading_deg: 135, speed_mps: 15, kind: fixed_wing, max_turn_rate_dps: 28.6}
  - {id: uav2, position: [750, 170], heading_deg: 135, speed_mps: 15, kind: fixed_wing, max_turn_rate_dps: 28.6}
tasks:
  - {id: cp1, position: [380, 400]}
  - {id: cp2, position: [160, 680]}
  - {id: cp3, position: [520, 700]}
  - {id: cp4, position: [120, 130]}
sim:
  dt_s: 0.1
  t_max_s: 600
  task_radius_m: 15.0
  separation_m: 20.0
  sensor_range_m: 150.0
  stall_timeout_s: 120.0
avoidance:
  influence_m: 80.0
