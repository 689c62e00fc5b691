# mistake: a J3Cub faster than it flies
# expect: uavs[0] (uav1).speed_mps: the J3Cub flies at 22-40 m/s
schema_version: 1
name: jsbsim-base
area_m: [0, 0, 8000, 6000]
margin_m: 150.0
obstacles:
  - id: zone
    polygon: [[3000, 2000], [4500, 2000], [4500, 3500], [3000, 3500]]
uavs:
  - {id: uav1, position: [500, 500], speed_mps: 60, dynamics: jsbsim, aircraft: J3Cub}
tasks:
  - {id: t1, position: [6500, 4500]}
