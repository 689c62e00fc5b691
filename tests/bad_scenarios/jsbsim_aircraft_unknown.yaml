# mistake: an aircraft JSBSim does not have
# expect: uavs[0] (uav1).aircraft: unknown aircraft 'c171x' (known: c172x, c172p, J3Cub)
schema_version: 1
name: jsbsim-base
area_m: [0, 0, 8000, 6000]
margin_m: 150.0
obstacles:
  - id: zone
    polygon: [[3000, 2000], [4500, 2000], [4500, 3500], [3000, 3500]]
uavs:
  - {id: uav1, position: [500, 500], speed_mps: 50, dynamics: jsbsim, aircraft: c171x}
tasks:
  - {id: t1, position: [6500, 4500]}
