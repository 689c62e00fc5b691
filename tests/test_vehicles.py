"""Kinematics against slow oracles and exact circles; limits as properties; the follower."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from uavfleet.vehicles.kinematics import (
    initial_state,
    loiter_command,
    rollout,
    step,
    sweep,
    wrap_angle,
)
from uavfleet.world import Command, UAVSpec, UAVState, VehicleKind

FW = UAVSpec("fw", (0.0, 0.0), 0.3, 12.0, VehicleKind.FIXED_WING, math.radians(40.0))
MR = UAVSpec("mr", (0.0, 0.0), 0.3, 8.0, VehicleKind.MULTIROTOR, math.radians(120.0), 2.5)


def euler_oracle(spec: UAVSpec, state: UAVState, cmd: Command, dt: float, n: int = 20000):
    """Fine forward-Euler integration of the same model (limits applied the obvious way)."""
    w = max(-spec.max_turn_rate_rad_s, min(spec.max_turn_rate_rad_s, cmd.turn_rate_rad_s))
    if spec.kind is VehicleKind.FIXED_WING:
        v, a = spec.speed_mps, 0.0
    else:
        v = state.speed_mps
        target = max(0.0, min(spec.speed_mps, cmd.speed_mps))
        a = max(-spec.max_accel_mps2, min(spec.max_accel_mps2, (target - v) / dt))
    x, y = state.position
    h = state.heading_rad
    h_step = dt / n
    for k in range(n):
        s = (k + 0.5) * h_step  # midpoint in time for speed and heading: 2nd order
        vv = v + a * s
        hh = state.heading_rad + w * s
        x += vv * math.cos(hh) * h_step
        y += vv * math.sin(hh) * h_step
    h = state.heading_rad + w * dt
    return x, y, wrap_angle(h), v + a * dt


speeds = st.floats(0.0, 8.0)
turns = st.floats(-3.0, 3.0)
headings = st.floats(-math.pi, math.pi)
dts = st.floats(0.01, 2.0)


@settings(max_examples=60, deadline=None)
@given(h=headings, w=turns, dt=dts)
def test_fixed_wing_matches_euler_oracle(h: float, w: float, dt: float) -> None:
    s0 = UAVState("fw", 0.0, (3.0, -4.0), h, FW.speed_mps)
    out = step(FW, s0, Command(w, 0.0), dt)
    x, y, hh, _v = euler_oracle(FW, s0, Command(w, 0.0), dt, n=4000)
    assert out.position == pytest.approx((x, y), abs=1e-5)
    assert abs(wrap_angle(out.heading_rad - hh)) < 1e-9
    assert out.speed_mps == pytest.approx(FW.speed_mps)
    assert out.t_s == pytest.approx(dt)


@settings(max_examples=60, deadline=None)
@given(h=headings, w=turns, dt=dts, v0=speeds, vc=st.floats(-2.0, 12.0))
def test_multirotor_matches_euler_oracle(h: float, w: float, dt: float, v0: float, vc: float):
    s0 = UAVState("mr", 0.0, (1.0, 2.0), h, v0)
    out = step(MR, s0, Command(w, vc), dt)
    x, y, hh, v = euler_oracle(MR, s0, Command(w, vc), dt, n=4000)
    assert out.position == pytest.approx((x, y), abs=1e-5)
    assert abs(wrap_angle(out.heading_rad - hh)) < 1e-9
    assert out.speed_mps == pytest.approx(v, abs=1e-9)


@pytest.mark.parametrize("w", [FW.max_turn_rate_rad_s, -FW.max_turn_rate_rad_s, 0.2, -0.05])
def test_fixed_wing_flies_exact_circles(w: float) -> None:
    s0 = UAVState("fw", 0.0, (0.0, 0.0), 0.0, FW.speed_mps)
    r = FW.speed_mps / abs(w)
    center = (0.0, math.copysign(r, w))  # left of heading east for w > 0
    st_ = s0
    period = 2 * math.pi / abs(w)
    n = 37
    for _ in range(n):
        st_ = step(FW, st_, Command(w, 0.0), period / n)
        d = math.dist(st_.position, center)
        assert d == pytest.approx(r, rel=1e-9)
    # a full period comes back to the start, heading east
    assert st_.position == pytest.approx((0.0, 0.0), abs=1e-6)
    assert abs(wrap_angle(st_.heading_rad)) < 1e-9


def test_min_turn_radius_is_v_over_max_rate() -> None:
    s0 = UAVState("fw", 0.0, (0.0, 0.0), 0.0, FW.speed_mps)
    pts = sweep(FW, s0, Command(10.0, 0.0), 2 * math.pi / FW.max_turn_rate_rad_s, 200)
    center = np.array([0.0, FW.min_turn_radius_m])
    assert np.allclose(np.hypot(*(pts - center).T), FW.min_turn_radius_m, rtol=1e-9)


@settings(max_examples=80, deadline=None)
@given(
    h=headings,
    v0=speeds,
    cmds=st.lists(st.tuples(turns, st.floats(-5.0, 20.0)), min_size=1, max_size=15),
    dt=st.floats(0.02, 0.5),
    kind=st.sampled_from([VehicleKind.FIXED_WING, VehicleKind.MULTIROTOR]),
)
def test_limits_are_kept(h, v0, cmds, dt, kind) -> None:
    spec = FW if kind is VehicleKind.FIXED_WING else MR
    s = UAVState(spec.id, 0.0, (0.0, 0.0), h, v0 if kind is VehicleKind.MULTIROTOR else 12.0)
    for w, v in cmds:
        nxt = step(spec, s, Command(w, v), dt)
        dh = abs(wrap_angle(nxt.heading_rad - s.heading_rad))
        assert dh <= spec.max_turn_rate_rad_s * dt + 1e-9
        moved = math.dist(nxt.position, s.position)
        if kind is VehicleKind.FIXED_WING:
            assert nxt.speed_mps == pytest.approx(spec.speed_mps)  # never slows, never stops
            # an arc is no longer than v * dt, and no shorter than its chord at max turn
            assert moved <= spec.speed_mps * dt + 1e-9
            half = spec.max_turn_rate_rad_s * dt / 2
            chord = 2 * spec.speed_mps / spec.max_turn_rate_rad_s * math.sin(min(half, 1.5))
            assert moved >= min(chord, spec.speed_mps * dt) - 1e-6
        else:
            assert 0.0 <= nxt.speed_mps <= spec.speed_mps + 1e-9
            assert abs(nxt.speed_mps - s.speed_mps) <= spec.max_accel_mps2 * dt + 1e-9
            assert moved <= max(s.speed_mps, nxt.speed_mps) * dt + 1e-9
        s = nxt


def test_multirotor_hovers_and_stops() -> None:
    s = UAVState("mr", 0.0, (0.0, 0.0), 0.0, 8.0)
    for _ in range(60):
        s = step(MR, s, Command(0.0, 0.0), 0.1)
    assert s.speed_mps == 0.0
    # stopping from 8 m/s at 2.5 m/s^2 covers v^2 / 2a = 12.8 m
    assert s.position[0] == pytest.approx(8.0**2 / (2 * 2.5), abs=1e-9)
    held = step(MR, s, Command(0.5, 0.0), 0.1)
    assert held.position == s.position
    assert held.heading_rad == pytest.approx(0.05)


def test_sweep_ends_where_step_ends_and_rollout_equals_repeated_steps() -> None:
    for spec in (FW, MR):
        s0 = UAVState(spec.id, 0.0, (5.0, 5.0), 1.0, 3.0)
        cmd = Command(0.4, 6.0)
        pts = sweep(spec, s0, cmd, 0.3, 6)
        end = step(spec, s0, cmd, 0.3)
        assert pts[0] == pytest.approx(s0.position)
        assert pts[-1] == pytest.approx(end.position)
        pos, hdg, spd = rollout(spec, s0, [0.4, -1.0, 0.0], [6.0, 0.0, 100.0], 0.1, 12)
        for c, (w, v) in enumerate([(0.4, 6.0), (-1.0, 0.0), (0.0, 100.0)]):
            s = s0
            for k in range(1, 13):
                s = step(spec, s, Command(w, v), 0.1)
                assert pos[c, k] == pytest.approx(s.position, abs=1e-9)
                assert abs(wrap_angle(hdg[c, k] - s.heading_rad)) < 1e-9
                assert spd[c, k] == pytest.approx(s.speed_mps, abs=1e-9)


def test_bad_dt_is_rejected() -> None:
    s0 = initial_state(FW)
    with pytest.raises(ValueError, match="dt_s"):
        step(FW, s0, Command(0.0, 0.0), 0.0)


def test_fixed_wing_loiter_converges_to_circle() -> None:
    center = (50.0, -20.0)
    s = initial_state(FW)
    r = 1.5 * FW.min_turn_radius_m
    for _ in range(1500):
        s = step(FW, s, loiter_command(FW, s, center), 0.1)
    dists = []
    for _ in range(200):
        s = step(FW, s, loiter_command(FW, s, center), 0.1)
        dists.append(math.dist(s.position, center))
    assert min(dists) == pytest.approx(r, rel=0.05)
    assert max(dists) == pytest.approx(r, rel=0.05)


def test_multirotor_loiter_hovers_at_center() -> None:
    s = initial_state(MR)
    for _ in range(400):
        s = step(MR, s, loiter_command(MR, s, (30.0, 10.0)), 0.1)
    assert math.dist(s.position, (30.0, 10.0)) < 0.2
    assert s.speed_mps < 0.2


# -- guidance --------------------------------------------------------------------------------

ZIGZAG = [(0.0, 0.0), (80.0, 0.0), (80.0, 70.0), (-20.0, 90.0), (-30.0, -40.0), (40.0, -45.0)]


@pytest.mark.parametrize("spec", [FW, MR], ids=["fixed_wing", "multirotor"])
def test_follower_reaches_every_vertex(spec: UAVSpec) -> None:
    from uavfleet.vehicles.guidance import PathFollower, follow

    s = UAVState(spec.id, 0.0, ZIGZAG[0], 0.0, 0.0 if spec is MR else spec.speed_mps)
    f = PathFollower.start(ZIGZAG, acceptance_m=2.0)
    reached_at: dict[int, int] = {}
    closest = [math.inf] * len(ZIGZAG)
    for k in range(4000):
        f, cmd = follow(spec, s, f)
        for i in range(f.index):
            reached_at.setdefault(i, k)
        if f.done:
            break
        pts = sweep(spec, s, cmd, 0.1, 4)
        for i, v in enumerate(ZIGZAG):
            closest[i] = min(closest[i], float(np.min(np.hypot(*(pts - v).T))))
        s = step(spec, s, cmd, 0.1)
    assert f.done, "the follower never reached the final vertex"
    order = [reached_at[i] for i in range(1, len(ZIGZAG))]
    assert order == sorted(order)
    assert math.dist(s.position, ZIGZAG[-1]) <= 2.0 + 1e-9
    # a multirotor touches every corner; a fixed-wing passes each within a turn radius
    slack = 2.0 if spec is MR else 2.0 + spec.min_turn_radius_m
    assert max(closest[1:]) <= slack


def test_follower_passing_rule_and_purity() -> None:
    from uavfleet.vehicles.guidance import PathFollower

    f = PathFollower.start([(0, 0), (10, 0), (10, 10)], acceptance_m=1.0)
    assert f.target == (10.0, 0.0)
    g = f.update((10.5, 5.0))  # abeam-and-beyond the first corner, 5 m off it
    assert g.target == (10.0, 10.0) and f.target == (10.0, 0.0)
    h = g.update((10.0, 12.0))  # beyond the final vertex but not within acceptance
    assert not h.done
    assert h.update((10.2, 10.3)).done
    assert f.update((3.0, 1.0)) is f


def test_heading_command_turn_limits_and_straight_when_target_inside_turn_circle() -> None:
    from uavfleet.vehicles.guidance import heading_command

    s = UAVState("fw", 0.0, (0.0, 0.0), 0.0, FW.speed_mps)
    cmd = heading_command(FW, s, (-100.0, 1.0))
    assert cmd.turn_rate_rad_s == pytest.approx(FW.max_turn_rate_rad_s)
    assert heading_command(FW, s, (100.0, -1.0)).turn_rate_rad_s < 0.0
    assert heading_command(FW, s, (3.0, 3.0)).turn_rate_rad_s == 0.0  # inside left circle
    m = UAVState("mr", 0.0, (0.0, 0.0), 0.0, 0.0)
    assert heading_command(MR, m, (-10.0, 0.0)).speed_mps == 0.0  # turn first
    assert heading_command(MR, m, (0.5, 0.0), stop_at_target=True).speed_mps < 2.0


def test_rollout_headings_equals_repeated_steps_with_the_heading_command() -> None:
    from uavfleet.vehicles.kinematics import rollout_headings

    targets = [0.3 + 2.5, 0.3 - 3.0, 0.3, 0.3 + math.pi]
    speeds_ = [8.0, 0.0, 4.0, 20.0]
    for spec in (FW, MR):
        s0 = UAVState(spec.id, 0.0, (1.0, -2.0), 0.3, 3.0 if spec is MR else spec.speed_mps)
        pos, hdg, spd = rollout_headings(spec, s0, targets, speeds_, 0.1, 25)
        for c, (ht, v) in enumerate(zip(targets, speeds_, strict=True)):
            s = s0
            for k in range(1, 26):
                cmd = Command(wrap_angle(ht - s.heading_rad) / 0.1, v)
                s = step(spec, s, cmd, 0.1)
                assert pos[c, k] == pytest.approx(s.position, abs=1e-9)
                assert abs(wrap_angle(hdg[c, k] - s.heading_rad)) < 1e-9
                assert spd[c, k] == pytest.approx(s.speed_mps, abs=1e-9)


@settings(max_examples=60, deadline=None)
@given(
    h=headings,
    w=st.lists(st.one_of(turns, st.floats(-1e-4, 1e-4), st.just(0.0)), min_size=1, max_size=5),
    steps=st.integers(1, 40),
)
def test_arc_samples_equal_rollout(h: float, w: list[float], steps: int) -> None:
    """The one-shot closed-form arcs the avoider uses equal the tick-by-tick rollout."""
    from uavfleet.vehicles.kinematics import arc_samples

    s0 = UAVState("fw", 0.0, (3.0, -4.0), h, FW.speed_mps)
    rates = np.clip(np.array(w), -FW.max_turn_rate_rad_s, FW.max_turn_rate_rad_s)
    pos, hdg, _ = rollout(FW, s0, rates, FW.speed_mps, 0.1, steps)
    t = np.arange(steps + 1) * 0.1
    x, y, c, s = arc_samples(s0.position, h, FW.speed_mps, rates, t)
    assert np.allclose(x, pos[..., 0], atol=1e-9)
    assert np.allclose(y, pos[..., 1], atol=1e-9)
    assert np.allclose(c, np.cos(hdg), atol=1e-12)
    assert np.allclose(s, np.sin(hdg), atol=1e-12)


@pytest.mark.parametrize("seed", range(4))
def test_step_many_is_step_bit_for_bit(seed: int) -> None:
    """The fleet's vectorised step gives exactly each vehicle's own :func:`step` (both kinds
    mixed, turn rates at, beyond and far below the limit, speeds to clip, hovering, tiny
    turns on the series branch, a dead vehicle)."""
    from uavfleet.vehicles.fleet_step import step_many

    rng = np.random.default_rng(seed)
    for _ in range(50):
        n = int(rng.integers(1, 60))
        specs, states, cmds = [], [], []
        for i in range(n):
            fixed = rng.random() < 0.5
            kind = VehicleKind.FIXED_WING if fixed else VehicleKind.MULTIROTOR
            top = float(rng.uniform(1, 30))
            turn_lim = math.radians(float(rng.choice([40, 90, 180])))
            specs.append(UAVSpec(f"u{i}", (0.0, 0.0), 0.0, top, kind, turn_lim, 2.0))
            pos = tuple(rng.uniform(-1e3, 1e3, 2).tolist())
            v = float(rng.choice([0.0, top, rng.uniform(0, top)]))
            alive = bool(rng.random() > 0.02)
            states.append(
                UAVState(f"u{i}", 1.0, pos, float(rng.uniform(-math.pi, math.pi)), v, alive)
            )
            w = float(rng.choice([0.0, 1e-5, rng.normal(0, 1), 10.0, -10.0]))
            cmds.append(Command(w, float(rng.choice([0.0, top, rng.uniform(-1, 2 * top)]))))
        dt = float(rng.choice([0.05, 0.1, 0.25]))
        got = step_many(specs, states, cmds, dt)
        want = [step(sp, s, c, dt) for sp, s, c in zip(specs, states, cmds, strict=True)]
        assert got == want


def _displacement_both_forms(heading, v0, a, w, s):  # type: ignore[no-untyped-def]
    """The displacement evaluating both forms for every element (the oracle of the
    skipping one)."""
    heading, v0, a, w, s = np.broadcast_arrays(
        *(np.asarray(x, dtype=np.float64) for x in (heading, v0, a, w, s))
    )
    ws = w * s
    small = np.abs(ws) < 1e-3
    w_safe = np.where(small, 1.0, w)
    e = np.exp(1j * ws)
    closed = ((v0 + a * s) * e - v0) / (1j * w_safe) + a * (e - 1.0) / (w_safe * w_safe)
    series = (
        v0 * s
        + 0.5 * a * s**2
        + 1j * w * (0.5 * v0 * s**2 + a * s**3 / 3.0)
        - 0.5 * w**2 * (v0 * s**3 / 3.0 + 0.25 * a * s**4)
    )
    d = np.exp(1j * heading) * np.where(small, series, closed)
    return d.real, d.imag


@pytest.mark.parametrize("seed", range(4))
def test_displacement_skipping_an_unneeded_form_is_bit_for_bit(seed: int) -> None:
    """Turns all tiny (series only), all large (closed form only) or mixed, scalars and
    arrays: the same bits as evaluating both forms everywhere."""
    from uavfleet.vehicles.kinematics import displacement

    rng = np.random.default_rng(seed)
    for _ in range(200):
        n = int(rng.integers(1, 20))
        mix = rng.choice(["small", "large", "mixed"])
        w = rng.normal(0, 1, n)
        if mix == "small":
            w = rng.uniform(-5e-3, 5e-3, n)
        elif mix == "mixed":
            w[rng.random(n) < 0.5] = rng.uniform(-5e-3, 5e-3)
        args = (rng.uniform(-4, 4, n), rng.uniform(0, 30, n), rng.normal(0, 2, n), w)
        s = rng.choice([0.05, 0.1, 0.25])
        got = displacement(*args, np.full(n, s))
        want = _displacement_both_forms(*args, np.full(n, s))
        assert np.array_equal(got[0], want[0]) and np.array_equal(got[1], want[1])
        one = displacement(*(x[0] for x in args), s)
        want1 = _displacement_both_forms(*(x[0] for x in args), s)
        assert float(one[0]) == float(want1[0]) and float(one[1]) == float(want1[1])
