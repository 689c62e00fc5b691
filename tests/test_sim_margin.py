"""One margin per run: the simulator hands the scenario's ``margin_m`` to every layer that
keeps one (the avoider's situations, the planner's map, the safety monitor, the summary and
the breach events), whatever the margin, and no layer falls back to a default of its own.
"""

from __future__ import annotations

import dataclasses
import inspect
from collections.abc import Sequence

import pytest

from uavfleet import api
from uavfleet.avoidance.base import Crowd, Situation, commands
from uavfleet.avoidance.potential_field import PotentialFieldAvoider
from uavfleet.environment import EnvironmentConfig, NavigationConfig
from uavfleet.geometry import DEFAULT_MARGIN_M, ObstacleMap
from uavfleet.scenario.generate import generate_scenario
from uavfleet.sim import events as ev
from uavfleet.sim.disturbances import ALLOWANCE_SIGMAS, planning_allowance_m
from uavfleet.sim.engine import Simulator
from uavfleet.sim.trace import Trace
from uavfleet.world import Command, Scenario


class MarginSpy:
    """The potential field, recording the margin of every situation it is shown."""

    def __init__(self) -> None:
        self.inner = PotentialFieldAvoider()
        self.margins: list[float] = []

    def command(self, situation: Situation) -> Command:
        self.margins.append(situation.margin_m)
        return self.inner.command(situation)

    def command_many(
        self, situations: Sequence[Situation], crowd: Crowd | None = None
    ) -> list[Command]:
        self.margins += [s.margin_m for s in situations]
        return commands(self.inner, situations, crowd)


@dataclasses.dataclass
class Flown:
    spy: MarginSpy
    sim: Simulator
    trace: Trace


def _scenario(margin_m: float, seed: int) -> Scenario:
    """A generated mission with moving pop-ups across the UAVs' way (so the avoider has
    obstacles to keep off), its margin ``margin_m`` (m), short enough for a test."""
    s = generate_scenario(3, 4, 4, 4, seed, margin=margin_m, moving_fraction=1.0)
    return dataclasses.replace(s, sim=dataclasses.replace(s.sim, t_max_s=60.0))


def _fly(margin_m: float, seed: int, environment: EnvironmentConfig | None = None) -> Flown:
    """Fly generated maps from ``seed`` on until one brings a pop-up near enough for the
    avoider to be asked (most do), with a spy for an avoider."""
    for s in range(seed, seed + 500, 100):
        scenario = _scenario(margin_m, s)
        if environment is not None:
            scenario = dataclasses.replace(scenario, environment=environment)
        assert scenario.margin_m == margin_m
        spy = MarginSpy()
        sim = api.simulator(scenario, avoider=spy)
        trace = sim.run()
        if spy.margins:
            return Flown(spy, sim, trace)
    raise AssertionError("the avoider was never asked")


@pytest.mark.parametrize(("margin_m", "seed"), [(0.5, 1), (3.0, 2), (DEFAULT_MARGIN_M, 4)])
def test_every_layer_gets_the_scenarios_margin(margin_m: float, seed: int):
    f = _fly(margin_m, seed)
    assert set(f.spy.margins) == {margin_m}
    assert f.sim.planner.obstacle_map.margin == margin_m
    assert f.sim.safety.margin_m == margin_m
    assert f.trace.summary["margin_m"] == margin_m
    assert all(e.data["margin_m"] == margin_m for e in f.trace.events_of(ev.MARGIN_BREACHED))


def test_under_navigation_noise_the_avoider_adds_the_allowance_to_the_runs_margin():
    sigma = 0.4
    env = EnvironmentConfig(navigation=NavigationConfig(position_sigma_m=sigma, correlation_s=5.0))
    f = _fly(1.5, 4, env)
    want = 1.5 + ALLOWANCE_SIGMAS * sigma
    assert want > 1.5 and f.spy.margins == pytest.approx([want] * len(f.spy.margins))
    # the planners keep the disturbances' planning allowance beyond it; safety the margin
    assert f.sim.planner.obstacle_map.margin == pytest.approx(1.5 + planning_allowance_m(env))
    assert planning_allowance_m(env) > 0.0
    assert f.sim.safety.margin_m == 1.5
    assert f.trace.summary["margin_m"] == 1.5


def test_no_layer_has_a_margin_default_of_its_own():
    """Every margin default is the one constant, or there is none (the caller must say)."""
    from uavfleet.avoidance import harness
    from uavfleet.planning import (
        IntersectionPlanner,
        PaperPlanner,
        VisibilityGraphPlanner,
        make_planner,
    )
    from uavfleet.planning.flyable import FlyablePlanner
    from uavfleet.viz.synthetic import synthetic_trace

    assert {f.name: f for f in dataclasses.fields(Situation)}["margin_m"].default is (
        dataclasses.MISSING
    )
    with pytest.raises(TypeError, match="margin"):
        ObstacleMap({})  # type: ignore[call-arg]
    for fn, name in [
        (IntersectionPlanner, "margin_m"),
        (VisibilityGraphPlanner, "margin_m"),
        (PaperPlanner, "margin_m"),
        (FlyablePlanner, "margin_m"),
        (make_planner, "margin_m"),
        (harness.run, "margin_m"),
        (synthetic_trace, "margin_m"),
        (generate_scenario, "margin"),
    ]:
        assert inspect.signature(fn).parameters[name].default == DEFAULT_MARGIN_M, fn
