# uavfleet campaign scenarios/campaigns/uncertain_world.yaml --out out/uncertain --workers 2
# Issue #14's "done when": 5 m/s of wind from the west with 1.5 m/s gusts and 1 m of
# navigation noise (2 deg of course, correlated over 5 s) on the paper's scenarios (20 seeds
# each, 40 for the paper's simulation) and on six generated maps (5 seeds each). The paper's
# simulation flies 2 m/s aircraft, which a 5 m/s wind would blow backwards: it gets the same
# wind relative to airspeed (1/3, gusts 1/10), the noise as is. Each generated map is also
# flown once in a perfect world (its -calm entry).
name: uncertain-world
pictures: false
runs:
  - scenario: ../paper_flight_nofly.yaml
    seeds: [1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 17, 18, 19, 20]
    overrides:
      environment.wind.speed_mps: 5
      environment.wind.from_deg: 270
      environment.wind.gust_mps: 1.5
      environment.navigation.position_sigma_m: 1.0
      environment.navigation.heading_sigma_deg: 2.0
      environment.navigation.correlation_s: 5.0
  - scenario: ../paper_flight_popups.yaml
    seeds: [1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 17, 18, 19, 20]
    overrides:
      environment.wind.speed_mps: 5
      environment.wind.from_deg: 270
      environment.wind.gust_mps: 1.5
      environment.navigation.position_sigma_m: 1.0
      environment.navigation.heading_sigma_deg: 2.0
      environment.navigation.correlation_s: 5.0
  - scenario: ../paper_simulation.yaml
    seeds: [1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 17, 18, 19, 20, 21, 22, 23, 24, 25, 26, 27, 28, 29, 30, 31, 32, 33, 34, 35, 36, 37, 38, 39, 40]
    overrides:
      environment.wind.speed_mps: 0.667
      environment.wind.from_deg: 270
      environment.wind.gust_mps: 0.2
      environment.navigation.position_sigma_m: 1.0
      environment.navigation.heading_sigma_deg: 2.0
      environment.navigation.correlation_s: 5.0
  - id: gen21-calm
    generate: {uavs: 4, tasks: 10, obstacles: 8, popups: 2, seed: 21, speed_mps: 15, margin: 10}
    seeds: [1]
  - id: gen21
    generate: {uavs: 4, tasks: 10, obstacles: 8, popups: 2, seed: 21, speed_mps: 15, margin: 10}
    seeds: [1, 2, 3, 4, 5]
    overrides:
      environment.wind.speed_mps: 5
      environment.wind.from_deg: 270
      environment.wind.gust_mps: 1.5
      environment.navigation.position_sigma_m: 1.0
      environment.navigation.heading_sigma_deg: 2.0
      environment.navigation.correlation_s: 5.0
  - id: gen22-calm
    generate: {uavs: 4, tasks: 10, obstacles: 8, popups: 2, seed: 22, speed_mps: 15, margin: 10}
    seeds: [1]
  - id: gen22
    generate: {uavs: 4, tasks: 10, obstacles: 8, popups: 2, seed: 22, speed_mps: 15, margin: 10}
    seeds: [1, 2, 3, 4, 5]
    overrides:
      environment.wind.speed_mps: 5
      environment.wind.from_deg: 270
      environment.wind.gust_mps: 1.5
      environment.navigation.position_sigma_m: 1.0
      environment.navigation.heading_sigma_deg: 2.0
      environment.navigation.correlation_s: 5.0
  - id: gen23-calm
    generate: {uavs: 4, tasks: 10, obstacles: 8, popups: 2, seed: 23, speed_mps: 15, margin: 10}
    seeds: [1]
  - id: gen23
    generate: {uavs: 4, tasks: 10, obstacles: 8, popups: 2, seed: 23, speed_mps: 15, margin: 10}
    seeds: [1, 2, 3, 4, 5]
    overrides:
      environment.wind.speed_mps: 5
      environment.wind.from_deg: 270
      environment.wind.gust_mps: 1.5
      environment.navigation.position_sigma_m: 1.0
      environment.navigation.heading_sigma_deg: 2.0
      environment.navigation.correlation_s: 5.0
  - id: gen24-calm
    generate: {uavs: 4, tasks: 10, obstacles: 8, popups: 2, seed: 24, speed_mps: 15, margin: 10}
    seeds: [1]
  - id: gen24
    generate: {uavs: 4, tasks: 10, obstacles: 8, popups: 2, seed: 24, speed_mps: 15, margin: 10}
    seeds: [1, 2, 3, 4, 5]
    overrides:
      environment.wind.speed_mps: 5
      environment.wind.from_deg: 270
      environment.wind.gust_mps: 1.5
      environment.navigation.position_sigma_m: 1.0
      environment.navigation.heading_sigma_deg: 2.0
      environment.navigation.correlation_s: 5.0
  - id: gen31-mr-calm
    generate: {uavs: 4, tasks: 10, obstacles: 8, popups: 2, seed: 31, kind: multirotor, speed_mps: 8, margin: 5}
    seeds: [1]
  - id: gen31-mr
    generate: {uavs: 4, tasks: 10, obstacles: 8, popups: 2, seed: 31, kind: multirotor, speed_mps: 8, margin: 5}
    seeds: [1, 2, 3, 4, 5]
    overrides:
      environment.wind.speed_mps: 5
      environment.wind.from_deg: 270
      environment.wind.gust_mps: 1.5
      environment.navigation.position_sigma_m: 1.0
      environment.navigation.heading_sigma_deg: 2.0
      environment.navigation.correlation_s: 5.0
  - id: gen32-mr-calm
    generate: {uavs: 4, tasks: 10, obstacles: 8, popups: 2, seed: 32, kind: multirotor, speed_mps: 8, margin: 5}
    seeds: [1]
  - id: gen32-mr
    generate: {uavs: 4, tasks: 10, obstacles: 8, popups: 2, seed: 32, kind: multirotor, speed_mps: 8, margin: 5}
    seeds: [1, 2, 3, 4, 5]
    overrides:
      environment.wind.speed_mps: 5
      environment.wind.from_deg: 270
      environment.wind.gust_mps: 1.5
      environment.navigation.position_sigma_m: 1.0
      environment.navigation.heading_sigma_deg: 2.0
      environment.navigation.correlation_s: 5.0
