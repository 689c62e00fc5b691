# mistake: a jsbsim UAV with a turn rate its aircraft cannot fly
# expect: uavs[0] (uav1).max_turn_rate_dps: a jsbsim UAV turns as its aircraft does
schema_version: 1
name: jsbsim-base
area_m: [0, 0, 8000, 6000]
margin_m: 150.0
obstacles:
  - id: zone
    polygon: [[3000, 2000], [4500, 2000], [4500, 3500], [3000, 3500]]
uavs:
  - {id: uav1, position: [500, 500], speed_mps: 50, dynamics: jsbsim, aircraft: c172x, max_turn_rate_dps: 20}
tasks:
  - {id: t1, position: [6500, 4500]}
