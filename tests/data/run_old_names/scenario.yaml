schema_version: 1
name: synthetic
description: A fabricated mission with known tracks, for the viz layer.
area_m:
- 0.0
- 0.0
- 100.0
- 80.0
margin_m: 2.0
obstacles:
- id: box
  polygon:
  - - 40.0
    - 30.0
  - - 55.0
    - 30.0
  - - 55.0
    - 45.0
  - - 40.0
    - 45.0
popups:
- id: wall
  appears_s: 60.0
  polygon:
  - - 70.0
    - 50.0
  - - 76.0
    - 50.0
  - - 76.0
    - 62.0
  - - 70.0
    - 62.0
- id: threat
  appears_s: 30.0
  polygon:
  - - 10.0
    - 60.0
  - - 16.0
    - 60.0
  - - 16.0
    - 66.0
  - - 10.0
    - 66.0
  velocity_mps:
  - 0.25
  - 0.0
uavs:
- id: uav1
  position:
  - 5.0
  - 10.0
  heading_deg: 0.0
  speed_mps: 1.0
  kind: fixed_wing
  max_turn_rate_dps: 40.0
- id: uav2
  position:
  - 5.0
  - 25.0
  heading_deg: 0.0
  speed_mps: 1.0
  kind: fixed_wing
  max_turn_rate_dps: 40.0
- id: uav3
  position:
  - 95.0
  - 5.0
  heading_deg: 90.0
  speed_mps: 1.0
  kind: fixed_wing
  max_turn_rate_dps: 40.0
tasks:
- id: t1
  position:
  - 30.0
  - 10.0
- id: t2
  position:
  - 60.0
  - 10.0
- id: t3
  position:
  - 90.0
  - 20.0
- id: t4
  position:
  - 35.0
  - 25.0
- id: t5
  position:
  - 35.0
  - 55.0
- id: t6
  position:
  - 60.0
  - 70.0
- id: t7
  position:
  - 95.0
  - 40.0
- id: t8
  position:
  - 85.0
  - 75.0
sim:
  dt_s: 2.0
