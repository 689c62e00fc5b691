# Paper section 7 (Figs. 3, 5 and 6): three UAVs, ten arbitrarily shaped obstacles,
# ten task points, a 2 m margin. Small, slow fixed-wing UAVs with a tight turn.
schema_version: 1
name: paper-simulation
description: >-
  Reproduces the simulation of paper section 7 (Figs. 5 and 6): three UAVs carry out a
  mission in a 120 m x 120 m field with ten arbitrarily shaped obstacles and ten task
  points placed in the free space, with a 2 m safety margin around every obstacle and
  tasks renegotiated after each completion. Small, slow fixed-wing vehicles (2 m/s,
  40 deg/s, so a turn radius of about 2.9 m) starting along the southern edge.
area_m: [0, 0, 120, 120]
margin_m: 2.0
obstacles:
  - id: block_a          # a rotated building
    polygon: [[20, 20], [35, 24], [32, 36], [17, 32]]
  - id: wedge            # triangle
    polygon: [[50, 16], [66, 21], [55, 33]]
  - id: hangar_l         # L-shaped hangar
    polygon: [[80, 14], [98, 14], [98, 21], [87, 21], [87, 38], [80, 38]]
  - id: pentagon
    polygon: [[6, 50], [16, 44], [24, 51], [20, 61], [9, 61]]
  - id: wall             # a long, thin wall at an angle
    polygon: [[37, 47], [62, 55], [60, 60], [35, 52]]
  - id: hexagon
    polygon: [[78, 50], [88, 46], [96, 52], [95, 62], [85, 66], [77, 60]]
  - id: boot             # concave
    polygon: [[12, 76], [32, 76], [33, 84], [24, 84], [23, 96], [13, 95]]
  - id: diamond
    polygon: [[56, 70], [66, 77], [59, 87], [49, 80]]
  - id: trapezoid
    polygon: [[80, 80], [102, 78], [98, 92], [84, 94]]
  - id: shard            # thin triangle near the northern edge
    polygon: [[42, 100], [62, 103], [50, 112]]
uavs:
  - {id: uav1, position: [10, 6], heading_deg: 90, speed_mps: 2.0, kind: fixed_wing, max_turn_rate_dps: 40}
  - {id: uav2, position: [60, 6], heading_deg: 90, speed_mps: 2.0, kind: fixed_wing, max_turn_rate_dps: 40}
  - {id: uav3, position: [110, 6], heading_deg: 90, speed_mps: 2.0, kind: fixed_wing, max_turn_rate_dps: 40}
tasks:
  - {id: t1, position: [42, 30]}
  - {id: t2, position: [72, 32]}
  - {id: t3, position: [109, 36]}
  - {id: t4, position: [30, 64]}
  - {id: t5, position: [68, 44]}
  - {id: t6, position: [108, 66]}
  - {id: t7, position: [42, 72]}
  - {id: t8, position: [72, 100]}
  - {id: t9, position: [30, 108]}
  - {id: t10, position: [106, 108]}
sim:
  dt_s: 0.1
  t_max_s: 400
  task_radius_m: 1.0
  separation_m: 2.0
  sensor_range_m: 10.0
avoidance:
  influence_m: 8.0
