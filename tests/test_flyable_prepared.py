"""The flyable planners are built before the run's clock starts: a simulator's set-up
builds the planner of every fixed-wing with flyable plans, every width's polyline planner
and screen included (:meth:`FlyablePlans.prepare`), so that no assignment event builds one
(at 80 obstacles that took longer than a tick); and a prepared planner plans exactly as
one built on first use."""

from __future__ import annotations

import math

import numpy as np

from uavfleet import api
from uavfleet.planning import intersection
from uavfleet.planning.flyable import FlyablePlanner
from uavfleet.scenario.generate import generate_scenario
from uavfleet.sim.flyable import planning_reserve_m


def test_set_up_builds_every_width_and_the_run_builds_none(monkeypatch) -> None:
    sc = generate_scenario(6, 20, 25, 2, seed=3)
    sim = api.simulator(sc, seed=3)
    plans = sim.tasking.flyable
    flyers = [u.spec for u in sim.uavs.values() if plans.applies(u.spec, u.driver)]
    assert flyers, "the generated fleet has fixed-wings with flyable plans"
    for spec in flyers:
        p = plans._planners[(spec.min_turn_radius_m, planning_reserve_m(spec))]
        assert set(p._planners) == {0.0, *p.extras}
        assert set(p._screens) == {0.0, *p.extras}
    built: list[float] = []
    init = intersection.IntersectionPlanner.__init__

    def counting(self, *a, **k):  # type: ignore[no-untyped-def]
        built.append(1.0)
        init(self, *a, **k)

    monkeypatch.setattr(intersection.IntersectionPlanner, "__init__", counting)
    tr = sim.run()
    assert any(e.type == "PathPlanned" and e.data.get("planner") == "flyable" for e in tr.events)
    assert built == [], "a polyline planner was built inside the run"


def test_a_prepared_planner_plans_as_one_built_on_first_use() -> None:
    sc = generate_scenario(3, 10, 30, 0, seed=5)
    raw = {o.id: o.shape() for o in sc.obstacles}
    ready = FlyablePlanner(dict(raw), sc.margin_m, 8.0)
    ready.prepare()
    rng = np.random.default_rng(5)
    lo = np.min([o.shape().bounds[:2] for o in sc.obstacles])
    hi = np.max([o.shape().bounds[2:] for o in sc.obstacles])
    found = 0
    for _ in range(25):
        lazy = FlyablePlanner(dict(raw), sc.margin_m, 8.0)
        s, g = rng.uniform(lo, hi, 2), rng.uniform(lo, hi, 2)
        h = float(rng.uniform(-math.pi, math.pi))
        a, b = ready.plan(tuple(s), h, tuple(g)), lazy.plan(tuple(s), h, tuple(g))
        assert (a.status, a.variant, a.reason) == (b.status, b.variant, b.reason)
        assert a.path == b.path
        found += a.ok
    assert found >= 5
