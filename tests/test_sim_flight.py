"""The tick (:mod:`uavfleet.sim.flight`): the others as each UAV sees them are built on
demand, once per UAV per tick, and flying with them so gives the same runs as building
them afresh at every use."""

from __future__ import annotations

import dataclasses
from collections import Counter
from pathlib import Path
from typing import Any

import pytest

from uavfleet import api
from uavfleet.avoidance.base import Neighbour
from uavfleet.environment import CommsConfig, EnvironmentConfig
from uavfleet.scenario.generate import generate_scenario
from uavfleet.sim import disturbances as dist_mod
from uavfleet.sim import engine, flight, nearby
from uavfleet.world import Scenario

ROOT = Path(__file__).resolve().parents[1]


def _mission(lossy: bool) -> Scenario:
    """Eight multirotors for 25 s (on polylines: most of their ticks ask the avoider, some
    do not), with or without a lossy, late position link."""
    s = generate_scenario(8, 16, 4, 0, seed=1, kind="multirotor")
    env = EnvironmentConfig(comms=CommsConfig(loss=0.3, latency_s=0.2) if lossy else CommsConfig())
    return dataclasses.replace(s, environment=env, sim=dataclasses.replace(s.sim, t_max_s=25.0))


class _Fresh(flight.Flight):
    """The obviously correct form: every use builds the others' tuple afresh (and asks the
    link again)."""

    def _neighbours(self, i: int) -> tuple[Neighbour, ...]:
        seen, heard = self._seen, self._heard
        return (*seen[:i], *seen[i + 1 :]) if heard is None else heard(i, seen[i].id)


@pytest.mark.parametrize("lossy", [False, True])
def test_on_demand_neighbours_fly_like_fresh_ones(lossy: bool, monkeypatch: Any) -> None:
    s = _mission(lossy)
    want = api.simulate(s, seed=2)
    monkeypatch.setattr(engine, "Flight", _Fresh)
    got = api.simulate(s, seed=2)
    assert got.fingerprint() == want.fingerprint()
    assert got.summary["tasks_completed"] > 0


def _paper(lossy: bool) -> Scenario:
    """The paper's fixed-wings on their flyable plans for 30 s, perhaps over a lossy link."""
    s = api.load_scenario(ROOT / "scenarios" / "paper_simulation.yaml")
    env = EnvironmentConfig(comms=CommsConfig(loss=0.3, latency_s=0.2) if lossy else CommsConfig())
    return dataclasses.replace(s, environment=env, sim=dataclasses.replace(s.sim, t_max_s=30.0))


def test_a_lossy_link_is_asked_once_per_uav_per_tick(monkeypatch: Any) -> None:
    """What each UAV heard of the others is read from the link once per UAV and tick (the
    closeness test and the avoider's situation share it)."""
    calls: Counter[tuple[float, int]] = Counter()
    real = dist_mod.Disturbances.neighbours

    def counting(self: dist_mod.Disturbances, t_s: float, states: Any) -> Any:
        heard = real(self, t_s, states)

        def wrapped(i: int, u: str) -> tuple[Neighbour, ...]:
            calls[(t_s, i)] += 1
            out: tuple[Neighbour, ...] = heard(i, u)
            return out

        return wrapped

    monkeypatch.setattr(dist_mod.Disturbances, "neighbours", counting)
    tr = api.simulate(_paper(lossy=True), seed=2)
    assert len(calls) > len(tr.times) and max(calls.values()) == 1


def test_the_others_tuple_is_built_only_for_the_uavs_that_ask(monkeypatch: Any) -> None:
    """With a perfect link, a UAV whose tick needs no avoider (loitering with nobody near,
    a fixed-wing on its plan: the closeness test screens the fleet's array) gets no tuple of
    the others: the tuples are built at most once per UAV per tick, and for fewer than
    every UAV of every tick."""
    built: Counter[tuple[int, int]] = Counter()
    ticks = Counter[str]()

    class Counting(flight.Flight):
        def tick(self, t: float, dt: float) -> None:
            ticks["n"] += 1
            super().tick(t, dt)

        def _neighbours(self, i: int) -> tuple[Neighbour, ...]:
            if self._nb[i] is None:
                built[(ticks["n"], i)] += 1
            return super()._neighbours(i)

    monkeypatch.setattr(engine, "Flight", Counting)
    tr = api.simulate(_mission(lossy=False), seed=2)
    assert built and max(built.values()) == 1
    assert len(built) < ticks["n"] * len(tr.uav_ids)


@pytest.mark.parametrize(
    "name,seed",
    [("paper", 1), ("fixed_wing", 3), ("multirotor", 4), ("fixed_wing_noisy", 5)],
)
def test_reused_nearby_obstacles_are_what_a_fresh_query_finds(
    name: str, seed: int, monkeypatch: Any
) -> None:
    """The static obstacles near each UAV, reused from an earlier tick's query while the UAV
    cannot have crossed any obstacle's reach edge, are at every tick exactly the ones a
    fresh spatial query finds (the oracle: the query every tick made before), and most
    UAV-ticks are answered without one."""
    from shapely.geometry import Point

    from uavfleet.environment import NavigationConfig, WindConfig

    if name == "paper":
        s = _paper(lossy=False)
    else:
        kind = "multirotor" if name == "multirotor" else "fixed_wing"
        s = generate_scenario(6, 12, 25, 3, seed=seed, kind=kind)
        if name.endswith("noisy"):
            env = EnvironmentConfig(
                wind=WindConfig(speed_mps=2.0, gust_mps=1.0),
                navigation=NavigationConfig(position_sigma_m=0.5, correlation_s=2.0),
            )
            s = dataclasses.replace(s, environment=env)
        s = dataclasses.replace(s, sim=dataclasses.replace(s.sim, t_max_s=40.0))
    seen = Counter[str]()

    class Checking(nearby.Nearby):
        def near(self, alive: Any, states: Any, views: Any) -> Any:
            got = super().near(alive, states, views)
            av = self.scenario.avoidance
            pad = max(av.horizon_s, 2.0)
            mine = {id(v) for v in self.static_views}
            for i, u in enumerate(alive):
                st = states[u.id]
                reach = st.speed_mps * pad + av.influence_m + self.scenario.margin_m
                fresh = self.static_tree.query(
                    Point(st.position), predicate="dwithin", distance=reach
                )
                want = [self.static_views[j].id for j in sorted(fresh.tolist())]
                assert [v.id for v in got[i] if id(v) in mine] == want
                seen["uav_ticks"] += 1
            return got

        def _query(self, alive: Any, need: Any, *a: Any) -> None:
            seen["queried"] += len(need)
            super()._query(alive, need, *a)

    monkeypatch.setattr(flight, "Nearby", Checking)
    tr = api.simulate(s, seed=seed)
    assert seen["uav_ticks"] > 100 and len(tr.times) > 100
    assert seen["queried"] < seen["uav_ticks"] / 2
