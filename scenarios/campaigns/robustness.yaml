# uavfleet campaign scenarios/campaigns/robustness.yaml --out out/robustness --workers 2
# The paper's simulation in an imperfect world: 5 m/s westerly with 1.5 m/s gusts, 1 m
# navigation noise and 10 % of the negotiation's messages lost (0.2 s latency), 100 seeds
# for each of two assigners. The README's robustness picture comes from this campaign:
#   uavfleet campaign-report out/robustness --png docs/images/robustness.png
name: robustness
pictures: false
runs:
  - scenario: ../paper_simulation.yaml
    id: paper_simulation
    seeds: {count: 100}
    algorithms: [negotiation, hungarian]
    overrides:
      environment:
        wind: {speed_mps: 5, from_deg: 270, gust_mps: 1.5}
        navigation: {position_sigma_m: 1.0, heading_sigma_deg: 2.0, correlation_s: 5}
        comms: {loss: 0.1, latency_s: 0.2}
