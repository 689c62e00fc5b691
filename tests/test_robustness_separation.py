"""The paper's simulation in the robustness campaign's world (``scenarios/campaigns/
robustness.yaml``: a westerly of 1/3 of the airspeed with gusts, 1 m / 2 deg navigation
noise, 10 % of the messages lost) keeps its UAVs apart and off the obstacles.

Seeds that lost separation before the fix, both within the first minutes of the mission:

* seed 7 (hungarian): uav1 and uav2 entered the gap between ``block_a`` and ``wedge`` at
  the same time and flew north side by side; the avoider kept them 2.0-2.6 m apart as
  they believed (the required 2 m and its buffer) while their navigation errors of up to
  2 m put them 0.4 m apart in truth (15.5 s);
* seed 4 (hungarian): uav1 and uav3 crossed at right angles on flyable plans near the
  northern edge; the avoider was first asked at 8 m (``influence_m``), 1.5 s before they
  met, and they passed 1.9 m apart (134 s).

The fix: the avoider keeps the separation plus a navigation allowance between believed
positions (:attr:`~uavfleet.sim.disturbances.Disturbances.separation_allowance_m`), and a
UAV on a flyable plan or a holding circle asks it as soon as another UAV may come within
``influence_m`` over its horizon (:func:`~uavfleet.sim.flyable.watch_m`).
"""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml

from uavfleet import api
from uavfleet.campaign import _apply_overrides
from uavfleet.sim import Trace
from uavfleet.sim import events as ev
from uavfleet.world import Scenario

ROOT = Path(__file__).resolve().parents[1]
CAMPAIGN = ROOT / "scenarios" / "campaigns" / "robustness.yaml"


def robust_paper_simulation(algorithm: str, t_max_s: float) -> Scenario:
    """The paper's simulation with the campaign's own disturbances (read from its file)."""
    spec = yaml.safe_load(CAMPAIGN.read_text())
    (run,) = [r for r in spec["runs"] if r["id"] == "paper_simulation"]
    data = yaml.safe_load((CAMPAIGN.parent / run["scenario"]).read_text())
    data = _apply_overrides(
        data,
        {**run["overrides"], "assignment.algorithm": algorithm, "sim.t_max_s": t_max_s},
    )
    return api.parse_scenario(data, source="robustness paper_simulation")


def safety_events(trace: Trace) -> list[tuple[float, str, dict]]:
    kinds = {ev.SEPARATION_LOST, ev.MARGIN_BREACHED, ev.OBSTACLE_INTRUSION}
    return [(e.t_s, e.type, dict(e.data)) for e in trace.events if e.type in kinds]


@pytest.mark.parametrize(
    ("seed", "t_max_s"),
    [(7, 40.0), (4, 145.0)],
    ids=["seed7-side-by-side", "seed4-crossing"],
)
def test_seeds_that_lost_separation_keep_it(seed: int, t_max_s: float) -> None:
    trace = api.simulate(robust_paper_simulation("hungarian", t_max_s), seed=seed)
    assert safety_events(trace) == []
    assert trace.summary["min_separation_m"] >= 2.0


def test_the_departure_keeps_separation_and_margin_on_many_seeds() -> None:
    """Property over seeds (both assigners): the first 30 s, where the three UAVs leave
    the southern edge towards the tasks between the first obstacles, keep the separation
    and the margin in truth (before the fix seed 7 lost separation there with either
    assigner)."""
    bad = {}
    for algorithm in ("hungarian", "negotiation"):
        scenario = robust_paper_simulation(algorithm, 30.0)
        for seed in range(10):
            got = safety_events(api.simulate(scenario, seed=seed))
            if got:
                bad[(algorithm, seed)] = got
    assert bad == {}
