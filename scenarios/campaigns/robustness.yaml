# uavfleet campaign scenarios/campaigns/robustness.yaml --out out/robustness --workers 2
# The paper's scenarios in an imperfect world: 10 % of the messages lost (0.2 s latency),
# 1 m navigation noise (2 deg of course, correlated over 5 s) and a westerly wind with gusts:
# 5 m/s with 1.5 m/s gusts for the 15 m/s aircraft of the pop-up flight, the same wind
# relative to airspeed (1/3, gusts 1/10) for the 2 m/s aircraft of the paper's simulation
# (a 5 m/s wind would blow them backwards, and validation refuses it). 100 seeds for each
# of two assigners. The README's robustness picture comes from this campaign:
#   uavfleet campaign-report out/robustness --png docs/images/robustness.png
name: robustness
pictures: false
runs:
  - scenario: ../paper_flight_popups.yaml
    id: paper_flight_popups
    seeds: {count: 100}
    algorithms: [negotiation, hungarian]
    overrides:
      environment:
        wind: {speed_mps: 5, from_deg: 270, gust_mps: 1.5}
        navigation: {position_sigma_m: 1.0, heading_sigma_deg: 2.0, correlation_s: 5}
        comms: {loss: 0.1, latency_s: 0.2}
  - scenario: ../paper_simulation.yaml
    id: paper_simulation
    seeds: {count: 100}
    algorithms: [negotiation, hungarian]
    overrides:
      environment:
        wind: {speed_mps: 0.667, from_deg: 270, gust_mps: 0.2}
        navigation: {position_sigma_m: 1.0, heading_sigma_deg: 2.0, correlation_s: 5}
        comms: {loss: 0.1, latency_s: 0.2}
