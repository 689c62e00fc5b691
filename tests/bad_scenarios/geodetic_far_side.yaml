# mistake: a geodetic task on the far side of the earth (it was projected onto a near point)
# expect: tasks[1] (far).position: 12734 km from the origin; geodetic points must lie within 1000 km
schema_version: 1
name: far
coordinates: geodetic
origin: {lat_deg: 47.397742, lon_deg: 8.545594, alt_m: 488.0}
uavs:
  - {id: uav1, position: [47.3980, 8.5460], speed_mps: 15}
tasks:
  - {id: near, position: [47.3990, 8.5470]}
  - {id: far, position: [-47.397742, -171.454406]}
