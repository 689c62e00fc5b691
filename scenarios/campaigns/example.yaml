# uavfleet campaign scenarios/campaigns/example.yaml --out out/campaign --workers 2
# Kept out of scenarios/*.yaml, which holds scenario files only.
# The three paper scenarios x 2 seeds x 3 assigners, plus a few generated missions.
name: example
pictures: false
runs:
  - scenario: ../paper_simulation.yaml
    seeds: [1, 2]
    algorithms: [negotiation, hungarian, sequence]
  - scenario: ../paper_flight_nofly.yaml
    seeds: [1, 2]
    algorithms: [negotiation, hungarian, sequence]
  - scenario: ../paper_flight_popups.yaml
    seeds: [1, 2]
    algorithms: [negotiation, hungarian, sequence]
  - generate: {uavs: 3, tasks: 6, obstacles: 4, popups: 1, seed: 11}
    seeds: [1]
    algorithms: [negotiation, hungarian, sequence]
  - generate: {uavs: 4, tasks: 8, obstacles: 6, popups: 0, seed: 12, kind: multirotor}
    seeds: [1]
    algorithms: [negotiation, hungarian, sequence]
