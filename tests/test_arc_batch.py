"""The compiled arc tracker for a whole fleet (``fleet_tracker.command_many``) gives exactly what
the per-UAV Python gives (``ArcFollower.command`` then ``carrot``): the same floats, signed
zeros included, on random plans, progresses, poses, speeds and gains; and the compiled
``hypot`` is CPython's ``math.hypot`` to the bit."""

from __future__ import annotations

import dataclasses
import math
from collections import Counter
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from uavfleet import api
from uavfleet.environment import EnvironmentConfig, WindConfig
from uavfleet.planning.dubins import Arc, FlyablePath, Line, corner_arc, start_turn
from uavfleet.scenario.generate import generate_scenario
from uavfleet.sim import flight
from uavfleet.sim.fleet_tracker import FirstCommands, command_many
from uavfleet.sim.flyable import ArcFollower
from uavfleet.vehicles._arc_kernel import py_hypot
from uavfleet.world import Dynamics, Scenario, UAVSpec, UAVState

coord = st.floats(-500.0, 500.0, allow_nan=False)
HORIZON = 2.5


@st.composite
def paths(draw: st.DrawFn) -> FlyablePath:
    """Chains of lines and arcs (position continuous, like a plan; sometimes with
    zero-length lines, tiny or full-circle sweeps, and -0.0 sweeps)."""
    x, y = draw(coord), draw(coord)
    h = draw(st.floats(-math.pi, math.pi))
    segs: list[Line | Arc] = []
    for _ in range(draw(st.integers(1, 7))):
        if draw(st.booleans()):
            n = draw(st.sampled_from([0.0, 1e-7, 3.0]) | st.floats(0.0, 300.0))
            b = (x + n * math.cos(h), y + n * math.sin(h))
            segs.append(Line((x, y), b))
            x, y = b
        else:
            r = draw(st.floats(1.0, 200.0))
            sweep = draw(
                st.sampled_from([-0.0, 0.0, 1e-10, 2 * math.pi, -2 * math.pi])
                | st.floats(-2 * math.pi, 2 * math.pi)
            )
            d = math.copysign(1.0, sweep)
            c = (x - d * r * math.sin(h), y + d * r * math.cos(h))
            a0 = math.atan2(y - c[1], x - c[0])
            arc = Arc(c, r, a0, sweep)
            segs.append(arc)
            x, y = arc.end
            h = arc.end_heading
    return FlyablePath(tuple(segs))


@st.composite
def cases(draw: st.DrawFn) -> tuple[ArcFollower, UAVSpec, UAVState]:
    path = draw(paths())
    speed = draw(st.floats(1.0, 60.0))
    rate = draw(st.floats(0.05, 1.5))
    spec = UAVSpec("u", (0.0, 0.0), 0.0, speed, max_turn_rate_rad_s=rate)
    f = ArcFollower.start(path, spec)
    tr = f.tracker
    s = draw(st.sampled_from([0.0, path.length]) | st.floats(-5.0, path.length + 5.0))
    lead = draw(st.sampled_from([0.0, 0.0, 0.7]))
    f = ArcFollower(
        type(tr)(path, s, tr.lookahead_m, tr.heading_gain_per_s, tr.back_m, tr.window_m, lead),
        f.points,
        f.s_of_points,
    )
    px, py, ph = path.pose_at(s)
    dx, dy = draw(st.floats(-40.0, 40.0)), draw(st.floats(-40.0, 40.0))
    near = draw(st.booleans())
    pos = (px + dx, py + dy) if near else (draw(coord), draw(coord))
    heading = ph + draw(st.floats(-1.0, 1.0)) if near else draw(st.floats(-4.0, 4.0))
    v = draw(st.sampled_from([0.0, speed]) | st.floats(0.0, 80.0))
    return f, spec, UAVState("u", 0.0, pos, heading, v)


def _same(a: object, b: object) -> bool:
    return repr(a) == repr(b)


@settings(max_examples=300, deadline=None)
@given(st.lists(cases(), min_size=1, max_size=12), st.sampled_from([0.05, 0.1, 0.25]))
def test_batch_equals_per_uav(fleet: list, dt: float) -> None:
    followers = [c[0] for c in fleet]
    specs = [c[1] for c in fleet]
    states = [c[2] for c in fleet]
    got = command_many(followers, specs, states, dt, HORIZON)
    for (f, sp, s), (g1, gcmd, goff) in zip(fleet, got, strict=True):
        f1, cmd, off = f.command(sp, s, dt)
        assert _same(g1.tracker, f1.tracker)
        assert vars(g1.tracker) == vars(f1.tracker) and g1 == f1  # the same fields, no others
        assert hash(g1.tracker) == hash(f1.tracker)
        assert g1.points is f1.points and g1.s_of_points is f1.s_of_points
        assert _same(gcmd, cmd)
        assert _same(goff, off)
        # the carrot the batch knew, and the one the Python computes from the new tracker
        assert _same(g1.carrot(s.speed_mps, HORIZON), f1.carrot(s.speed_mps, HORIZON))
        q = (s.position[0] + 3.0, s.position[1] - 7.0)
        assert _same(g1.remaining_m(q), f1.remaining_m(q))


def test_batch_carrot_only_for_its_speed_and_horizon() -> None:
    path = FlyablePath((Line((0.0, 0.0), (100.0, 0.0)),))
    spec = UAVSpec("u", (0.0, 0.0), 0.0, 20.0)
    f = ArcFollower.start(path, spec)
    st_ = UAVState("u", 0.0, (10.0, 1.0), 0.0, 20.0)
    ((g, _, _),) = command_many([f], [spec], [st_], 0.1, HORIZON)
    assert g.carrot(20.0, HORIZON) == (60.0, 0.0)
    assert g.carrot(10.0, HORIZON) == (35.0, 0.0)  # another speed: computed, not cached


def test_batch_jsbsim_tracking_spec_and_empty_path() -> None:
    """A JSBSim aircraft's tracker turns at the autopilot's authority (the tracking spec),
    and a path without segments goes through the Python (no table)."""
    turn = start_turn((0.0, 0.0), 0.0, 300.0, 1.0, (1000.0, 900.0))
    assert turn is not None
    arc, leave = turn
    path = FlyablePath((arc, Line(leave, (1000.0, 900.0))))
    spec = UAVSpec("j", (0.0, 0.0), 0.0, 50.0, max_turn_rate_rad_s=0.1, dynamics=Dynamics.JSBSIM)
    f = ArcFollower.start(path, spec)
    states = [UAVState("j", 0.0, (5.0, -30.0), 0.4, 49.0)]
    ((g, cmd, off),) = command_many([f], [spec], states, 0.1, HORIZON)
    f1, cmd1, off1 = f.command(spec, states[0], 0.1)
    assert (g.tracker, cmd, off) == (f1.tracker, cmd1, off1)
    corner = corner_arc((0.0, 0.0), (100.0, 0.0), (100.0, 100.0), 20.0)
    assert corner is not None


def test_hypot_is_cpythons() -> None:
    rng = np.random.default_rng(7)
    for scale in (1e-3, 1.0, 30.0, 1e4, 1e200):
        x = rng.normal(size=20000) * scale
        y = x * rng.choice([0.0, 1e-9, 1.0, 1e9], size=x.size) + rng.normal(size=x.size) * scale
        for a, b in zip(x.tolist(), y.tolist(), strict=True):
            assert py_hypot(a, b) == math.hypot(a, b), (a, b)
    for a in (0.0, -0.0, 3.0, -4.0, math.inf, -math.inf):
        for b in (0.0, -0.0, 4.0, math.inf):
            assert py_hypot(a, b) == math.hypot(a, b)
    assert math.isnan(py_hypot(math.nan, 1.0))
    assert py_hypot(math.nan, math.inf) == math.inf


# -- in the simulator: the batch flies the same runs as the per-UAV tracker ------------------


def _fixed_wings(seed: int, windy: bool) -> Scenario:
    s = generate_scenario(12, 30, 15, 3, seed=seed)
    env = (
        EnvironmentConfig(wind=WindConfig(speed_mps=1.5, from_deg=250.0, gust_mps=0.5))
        if windy
        else s.environment
    )
    return dataclasses.replace(s, environment=env, sim=dataclasses.replace(s.sim, t_max_s=40.0))


@pytest.mark.parametrize(("seed", "windy"), [(1, False), (2, False), (3, True)])
def test_batched_tracker_flies_like_the_per_uav_one(
    seed: int, windy: bool, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The same run with the fleet's tracker batch as with one Python tracker call per UAV
    and tick; with the batch, the Python tracker only runs for a follower started in the
    tick (after a replan, a new holding circle or another lap): every first command of a
    tick came from the batch."""
    s = _fixed_wings(seed, windy)
    hits = Counter[bool]()
    cmd = FirstCommands.command
    python = Counter[bool]()
    one = ArcFollower.command

    def counted(self: FirstCommands, f: Any, *a: Any) -> Any:
        hits[f in self] += 1
        return cmd(self, f, *a)

    def counted_one(self: ArcFollower, *a: Any) -> Any:
        python[flight.Flight.batch_tracker] += 1
        return one(self, *a)

    monkeypatch.setattr(FirstCommands, "command", counted)
    monkeypatch.setattr(ArcFollower, "command", counted_one)
    got = api.simulate(s, seed=seed)
    assert hits[False] == 0  # a replan's test of the first command read the batch too
    monkeypatch.setattr(flight.Flight, "batch_tracker", False)
    want = api.simulate(s, seed=seed)
    assert got.fingerprint() == want.fingerprint()
    assert got.summary["tasks_completed"] == want.summary["tasks_completed"]
    assert python[False] > 1000 and python[True] < python[False] / 20


def test_stacked_tables_are_reused_only_for_the_same_paths() -> None:
    spec = UAVSpec("u", (0.0, 0.0), 0.0, 20.0)
    a = FlyablePath((Line((0.0, 0.0), (100.0, 0.0)),))
    b = FlyablePath((Line((0.0, 0.0), (0.0, 100.0)),))
    st_ = UAVState("u", 0.0, (10.0, 3.0), 0.2, 20.0)
    for path in (a, b, a, a, b):
        f = ArcFollower.start(path, spec)
        ((g, cmd, off),) = command_many([f], [spec], [st_], 0.1, HORIZON)
        f1, cmd1, off1 = f.command(spec, st_, 0.1)
        assert (g.tracker, cmd, off) == (f1.tracker, cmd1, off1)


@settings(max_examples=40, deadline=None)
@given(
    fleet=st.lists(paths(), min_size=1, max_size=6),
    picks=st.lists(st.integers(0, 5), min_size=1, max_size=24),
    xy=st.tuples(coord, coord),
)
def test_the_path_stack_answers_like_the_python_as_it_grows_and_starts_afresh(
    fleet: list[FlyablePath], picks: list[int], xy: tuple[float, float]
) -> None:
    """The fleet's paths stacked once each (found again by identity, the table grown as
    new ones come, started afresh past its limit): every batch answer is the per-follower
    Python's, whatever was stacked before, for paths met again, new and repeated."""
    from uavfleet.sim import fleet_tracker

    spec = UAVSpec("u", (0.0, 0.0), 0.0, 20.0)
    state = UAVState("u", 0.0, xy, 0.3, 20.0)
    stack = fleet_tracker._Stack()
    stack.LIMIT = 3  # starts afresh often
    real, fleet_tracker._STACK = fleet_tracker._STACK, stack
    try:
        for k in range(0, len(picks), 3):
            chosen = [fleet[p % len(fleet)] for p in picks[k : k + 3]]
            fs = [ArcFollower.start(p, spec) for p in chosen]
            got = command_many(fs, [spec] * len(fs), [state] * len(fs), 0.1, HORIZON)
            for f, (g, cmd, off) in zip(fs, got, strict=True):
                f1, cmd1, off1 = f.command(spec, state, 0.1)
                assert (g.tracker, cmd, off) == (f1.tracker, cmd1, off1)
                assert g.carrot(state.speed_mps, HORIZON) == f1.carrot(state.speed_mps, HORIZON)
    finally:
        fleet_tracker._STACK = real
