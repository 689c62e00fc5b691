"""The fleet's compiled vehicle step against its numpy reference, bit for bit.

:func:`uavfleet.vehicles.fleet_step.step_many` (one compiled call) must give exactly the
floats of :func:`~uavfleet.vehicles.kinematics.step_many_reference` (numpy) and of the
per-vehicle :func:`~uavfleet.vehicles.kinematics.step`, signed zeros included: first each
numpy operation the kernel writes out (complex multiply and divide, ``exp(1j x)``,
``clip``, float ``%``) on many random inputs, then whole random fleets (both kinds, speed
and turn limits, commands at, beyond and far below them, tiny turns on the series branch,
hovering, dead vehicles, tick lengths), then the drivers' step (:func:`apply_orders`) on
fleets mixing plain and wind-carried vehicles.
"""

from __future__ import annotations

import math
import struct
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from uavfleet.sim.vehicles import SimulatedVehicle, WindVehicle, apply_orders
from uavfleet.vehicles import _step_kernel as kernel
from uavfleet.vehicles.fleet_step import step_many
from uavfleet.vehicles.kinematics import step, step_many_reference
from uavfleet.world import Command, UAVSpec, UAVState, VehicleKind


def bits(x: float) -> int:
    return int(struct.unpack("<q", struct.pack("<d", x))[0])


def state_bits(s: UAVState) -> tuple[Any, ...]:
    """A state with its floats as their bit patterns (so -0.0 differs from 0.0)."""
    return (
        s.id,
        bits(s.t_s),
        bits(s.position[0]),
        bits(s.position[1]),
        bits(s.heading_rad),
        bits(s.speed_mps),
        s.alive,
    )


def _floats(rng: np.random.Generator, n: int) -> np.ndarray:
    """Random doubles over many magnitudes and both signs, with signed zeros among them."""
    x = rng.normal(size=n) * 10.0 ** rng.integers(-8, 5, n)
    x[rng.random(n) < 0.03] = 0.0
    x[rng.random(n) < 0.03] = -0.0
    return x


def _numpy_fuses() -> bool:
    """Whether numpy's complex multiply uses fused multiply-adds on this CPU (it does where
    the CPU has them). The kernel always fuses, as the golden runs were made; where numpy
    does not, the comparisons with numpy in this file cannot hold and are skipped."""
    rng = np.random.default_rng(7)
    a = _floats(rng, 4000) + 1j * _floats(rng, 4000)
    b = _floats(rng, 4000) + 1j * _floats(rng, 4000)
    return bool(np.count_nonzero((a * b).real != a.real * b.real - a.imag * b.imag))


pytestmark = pytest.mark.skipif(
    not _numpy_fuses(), reason="numpy's complex multiply does not fuse on this CPU"
)


def test_complex_multiply_is_numpys() -> None:
    """numpy's complex multiply (on this CPU: fused multiply-adds) equals the kernel's
    ``_cmul`` bit for bit, at every array length (SIMD body and tail alike)."""
    rng = np.random.default_rng(1)
    for n in [1, 2, 3, 4, 5, 7, 50, 201, 4000]:
        a = _floats(rng, n) + 1j * _floats(rng, n)
        b = _floats(rng, n) + 1j * _floats(rng, n)
        p = a * b
        for i in range(n):
            re, im = kernel._cmul(a[i].real, a[i].imag, b[i].real, b[i].imag)
            assert (bits(re), bits(im)) == (bits(p[i].real), bits(p[i].imag)), (a[i], b[i])


def test_the_multiply_check_can_fail() -> None:
    """The inputs above do tell a fused multiply from a plain one (so the check has teeth)."""
    rng = np.random.default_rng(1)
    a = _floats(rng, 4000) + 1j * _floats(rng, 4000)
    b = _floats(rng, 4000) + 1j * _floats(rng, 4000)
    p = a * b
    plain = a.real * b.real - a.imag * b.imag
    assert np.count_nonzero(plain != p.real) > 100


def test_complex_divide_is_numpys() -> None:
    """numpy's complex divide equals ``_cdiv`` (Smith's algorithm), including the shapes the
    step divides by: ``1j * w`` and a real ``w * w``."""
    rng = np.random.default_rng(2)
    n = 20000
    a = _floats(rng, n) + 1j * _floats(rng, n)
    w = _floats(rng, n)
    w[w == 0.0] = 1.5
    for b in (_floats(rng, n) + 1j * _floats(rng, n), 1j * w, (w * w).astype(complex)):
        with np.errstate(all="ignore"):
            q = a / b
        for i in range(0, n, 7):
            re, im = kernel._cdiv(a[i].real, a[i].imag, b[i].real, b[i].imag)
            assert (bits(re), bits(im)) == (bits(q[i].real), bits(q[i].imag)), (a[i], b[i])


def test_exp_of_imaginary_is_the_c_librarys_cos_and_sin() -> None:
    """``np.exp(1j * x)`` is ``(cos y, sin y)`` of ``math`` (the C library the compiled
    kernel calls too) with ``y = x + 0.0`` (the imaginary part of ``1j * x``: -0.0 turns
    into 0.0), over the headings and turn angles a step meets and far beyond."""
    rng = np.random.default_rng(3)
    x = np.concatenate(
        [rng.uniform(-4.0, 4.0, 30000), _floats(rng, 10000), rng.uniform(-1e3, 1e3, 5000)]
    )
    e = np.exp(1j * x)
    assert [bits(math.cos(v + 0.0)) for v in x] == [bits(v) for v in e.real]
    assert [bits(math.sin(v + 0.0)) for v in x] == [bits(v) for v in e.imag]
    got = kernel.cos_sin(x)
    assert [bits(v) for v in got[0]] == [bits(v) for v in e.real]
    assert [bits(v) for v in got[1]] == [bits(v) for v in e.imag]


def test_clip_and_wrap_are_numpys() -> None:
    """``_clip`` is ``np.clip`` with array bounds, as the reference calls it (signed zeros
    at the bounds included: on a tie it returns the bound; with both bounds scalars numpy
    takes another loop, which returns ``x`` on a tie at the lower bound), and the kernel's
    float ``%`` wrap is numpy's remainder."""
    rng = np.random.default_rng(4)
    x = np.concatenate([_floats(rng, 5000), [0.0, -0.0, 1.0, -1.0, 2.0, -2.0]])
    for lo, hi in [(0.0, 2.0), (-1.0, 1.0), (-0.0, 0.0), (0.0, -0.0), (-2.0, 5.0)]:
        los, his = np.full_like(x, lo), np.full_like(x, hi)
        got = [bits(kernel._clip(float(v), lo, hi)) for v in x]
        assert got == [bits(v) for v in np.clip(x, los, his)]
        assert got == [bits(v) for v in np.clip(x, lo, his)]  # the speed's clip
    h = np.concatenate([rng.uniform(-20, 20, 5000), [-math.pi, math.pi, 0.0, -0.0]])
    want = (h + math.pi) % (2.0 * math.pi) - math.pi
    assert [bits(v) for v in kernel.wrap(h)] == [bits(v) for v in want]


def test_new_states_are_the_constructors() -> None:
    """The step's states are ``UAVState`` objects as the constructor builds them: equal,
    same hash, same fields in the same order."""
    spec = UAVSpec("u", (0.0, 0.0), 0.3, 5.0)
    s0 = UAVState("u", 2.0, (1.0, -1.0), 0.3, 5.0)
    (got,) = step_many([spec], [s0], [Command(0.2, 5.0)], 0.1)
    want = step(spec, s0, Command(0.2, 5.0), 0.1)
    assert type(got) is UAVState
    assert got == want and hash(got) == hash(want) and repr(got) == repr(want)
    assert list(vars(got)) == list(vars(want))


_SPEED_CMD = st.one_of(
    st.sampled_from([0.0, -0.0, -1.0]),
    st.floats(-5.0, 60.0, allow_nan=False),
)
_TURN_CMD = st.one_of(
    st.sampled_from([0.0, -0.0, 1e-5, -1e-5, 10.0, -10.0]),
    st.floats(-0.02, 0.02),
    st.floats(-5.0, 5.0),
)


@st.composite
def fleets(draw: st.DrawFn) -> tuple[list[UAVSpec], list[UAVState], list[Command], float]:
    n = draw(st.integers(1, 40))
    specs, states, cmds = [], [], []
    for i in range(n):
        kind = draw(st.sampled_from(list(VehicleKind)))
        top = draw(st.floats(0.5, 40.0))
        lim = draw(st.one_of(st.floats(0.01, 4.0), st.sampled_from([math.radians(40.0)])))
        acc = draw(st.floats(0.1, 8.0))
        specs.append(UAVSpec(f"u{i}", (0.0, 0.0), 0.0, top, kind, lim, acc))
        v = draw(st.one_of(st.sampled_from([0.0, top]), st.floats(0.0, top)))
        pos = (draw(st.floats(-2e3, 2e3)), draw(st.floats(-2e3, 2e3)))
        h = draw(st.floats(-math.pi, math.pi, exclude_max=True))
        alive = draw(st.booleans()) or draw(st.booleans()) or draw(st.booleans())
        t = draw(st.sampled_from([0.0, 1.0, 12.3]))
        states.append(UAVState(f"u{i}", t, pos, h, v, alive))
        cmds.append(Command(draw(_TURN_CMD), draw(_SPEED_CMD)))
    dt = draw(st.one_of(st.sampled_from([0.1, 0.05, 0.25, 1.0]), st.floats(1e-3, 2.0)))
    return specs, states, cmds, dt


@settings(max_examples=400, deadline=None)
@given(fleets())
def test_compiled_step_is_the_numpy_step_bit_for_bit(
    fleet: tuple[list[UAVSpec], list[UAVState], list[Command], float],
) -> None:
    specs, states, cmds, dt = fleet
    got = [state_bits(s) for s in step_many(specs, states, cmds, dt)]
    assert got == [state_bits(s) for s in step_many_reference(specs, states, cmds, dt)]
    assert got == [
        state_bits(step(sp, s, c, dt)) for sp, s, c in zip(specs, states, cmds, strict=True)
    ]


@settings(max_examples=60, deadline=None)
@given(fleets(), st.lists(st.booleans(), min_size=40, max_size=40), st.floats(0.0, 8.0))
def test_apply_orders_is_each_drivers_own_step(
    fleet: tuple[list[UAVSpec], list[UAVState], list[Command], float],
    windy: list[bool],
    wind: float,
) -> None:
    """A fleet of plain and wind-carried vehicles (wind on or off per vehicle) stepped
    together is each driver stepped alone, bit for bit."""
    specs, states, cmds, dt = fleet
    alive = [(sp, s, c) for sp, s, c in zip(specs, states, cmds, strict=True) if s.alive]
    if not alive:
        return

    def drivers() -> list[Any]:
        out: list[Any] = []
        for k, (sp, s, _) in enumerate(alive):
            if windy[k]:
                d = WindVehicle(sp, (wind, -0.5 * wind), s)
                d.set_wind((wind, -0.5 * wind), (1.1 * wind, -0.4 * wind))
                out.append(d)
            else:
                out.append(SimulatedVehicle(sp, s))
        return out

    together, alone = drivers(), drivers()
    orders = [c for _, _, c in alive]
    got = apply_orders(together, orders, [None] * len(orders), 0.0, dt)
    want = [d.apply(c, None, 0.0, dt) for d, c in zip(alone, orders, strict=True)]
    assert [state_bits(s) for s in got] == [state_bits(s) for s in want]
    assert [state_bits(d.state()) for d in together] == [state_bits(s) for s in want]


def test_bad_lengths_and_tick() -> None:
    spec = UAVSpec("u", (0.0, 0.0), 0.0, 5.0)
    s0 = UAVState("u", 0.0, (0.0, 0.0), 0.0, 5.0)
    with pytest.raises(ValueError, match="dt_s"):
        step_many([spec], [s0], [Command(0.0, 5.0)], 0.0)
    with pytest.raises(ValueError, match="commands"):
        step_many([spec], [s0], [], 0.1)
    assert step_many([], [], [], 0.1) == []


@settings(max_examples=60, deadline=None)
@given(fleets(), st.integers(2, 12), st.integers(0, 2**32 - 1))
def test_a_fleet_stepped_tick_after_tick_is_the_numpy_fleet(
    fleet: tuple[list[UAVSpec], list[UAVState], list[Command], float],
    ticks: int,
    seed: int,
) -> None:
    """Fed its own states back (it then reads their floats from its last call), with new
    commands each tick and now and then a state from elsewhere or a vehicle lost, the
    compiled step stays the numpy one bit for bit."""
    specs, states, cmds, dt = fleet
    rng = np.random.default_rng(seed)
    mine, ref = list(states), list(states)
    for _ in range(ticks):
        cmds = [
            Command(float(rng.choice([0.0, rng.normal(0, 1), 1e-4])), float(rng.uniform(0, 30)))
            for _ in cmds
        ]
        mine = step_many(specs, mine, cmds, dt)
        ref = step_many_reference(specs, ref, cmds, dt)
        assert [state_bits(s) for s in mine] == [state_bits(s) for s in ref]
        k = int(rng.integers(0, len(mine)))
        if rng.random() < 0.2:  # a state from elsewhere, equal in value: a new object
            s = mine[k]
            mine[k] = UAVState(s.id, s.t_s, s.position, s.heading_rad, s.speed_mps, s.alive)
        if rng.random() < 0.1:  # a vehicle lost
            s = mine[k]
            mine[k] = ref[k] = UAVState(s.id, s.t_s, s.position, s.heading_rad, 0.0, False)
