"""Vehicle kinematics: how a commanded turn rate and speed move a UAV over one tick.

Frame and units: local east-north plane, metres, seconds, m/s, radians; headings are
counter-clockwise from east (+x) and wrapped to ``[-pi, pi)``; a positive turn rate turns
left (CCW).

Integration scheme (both kinds): over one tick of length ``dt`` the turn rate ``w`` and the
acceleration ``a`` are held constant, so heading and speed are
``h(s) = h0 + w s`` and ``v(s) = v0 + a s`` for ``0 <= s <= dt``, and the displacement is the
closed form of ``integral_0^s (v0 + a u) * exp(i h(u)) du`` (complex notation, x + iy)::

    D(s) = exp(i h0) * [ ((v0 + a s) exp(i w s) - v0) / (i w) + a (exp(i w s) - 1) / w^2 ]

with a second-order series in ``w`` when ``|w s| < 1e-3`` (avoids the cancellation of the
closed form). The scheme is exact for the commanded motion: no integration error at any
``dt`` (tests compare it with fine Euler integration and with exact circles).

* ``fixed_wing``: constant airspeed ``spec.speed_mps`` (``a = 0``, the command's speed is
  ignored: a fixed-wing never slows or stops); turn rate clipped to
  ``±spec.max_turn_rate_rad_s``, so each tick flies an exact circular arc of radius
  ``v / |w|`` (a straight line for ``w = 0``).
* ``multirotor``: the commanded speed is clipped to ``[0, spec.speed_mps]``; the speed moves
  toward it at constant acceleration ``a = clip((v_cmd - v0) / dt, ±spec.max_accel_mps2)``
  (reaching it at the end of the tick when the acceleration bound allows). The heading is
  the direction of travel and its rate is bounded by ``spec.max_turn_rate_rad_s`` too
  (a simplification: real multirotors can translate sideways; this keeps both kinds one
  model). Speed 0 is a hover; the heading can still turn while hovering.
"""

from __future__ import annotations

import math
import operator
from collections.abc import Sequence
from typing import Any

import numpy as np
import numpy.typing as npt

from uavfleet.world import Command, Point, UAVSpec, UAVState, VehicleKind

FloatArray = npt.NDArray[np.float64]

_SMALL_TURN = 1e-3  # |w * s| below this: series instead of the closed form


def wrap_angle(a: float) -> float:
    """``a`` (rad) wrapped to ``[-pi, pi)``."""
    return (a + math.pi) % (2.0 * math.pi) - math.pi


def _wrap(a: FloatArray) -> FloatArray:
    return np.asarray((a + np.pi) % (2.0 * np.pi) - np.pi, dtype=np.float64)


def tick_rates(
    spec: UAVSpec, speed_mps: FloatArray, turn_cmd: FloatArray, speed_cmd: FloatArray, dt_s: float
) -> tuple[FloatArray, FloatArray]:
    """The turn rate (rad/s) and acceleration (m/s^2) held over one tick, after the limits.

    Vectorised over arrays of current speeds and commands (same shape)."""
    w = np.clip(turn_cmd, -spec.max_turn_rate_rad_s, spec.max_turn_rate_rad_s)
    if spec.kind is VehicleKind.FIXED_WING:
        return np.asarray(w, dtype=np.float64), np.zeros_like(w, dtype=np.float64)
    target = np.clip(speed_cmd, 0.0, spec.speed_mps)
    a = np.clip((target - speed_mps) / dt_s, -spec.max_accel_mps2, spec.max_accel_mps2)
    return np.asarray(w, dtype=np.float64), np.asarray(a, dtype=np.float64)


def displacement(
    heading: FloatArray, v0: FloatArray, a: FloatArray, w: FloatArray, s: FloatArray
) -> tuple[FloatArray, FloatArray]:
    """Closed-form displacement (dx, dy) in m after ``s`` seconds of constant turn rate ``w``
    and acceleration ``a`` from heading ``heading`` and speed ``v0`` (see the module doc).
    All arguments broadcast."""
    heading, v0, a, w, s = np.broadcast_arrays(
        *(np.asarray(x, dtype=np.float64) for x in (heading, v0, a, w, s))
    )
    ws = w * s
    small = np.abs(ws) < _SMALL_TURN
    # each element gets the same expression either way; a form no element needs is skipped
    n_small = int(np.count_nonzero(small))
    closed: Any = None
    series: Any = None
    if n_small < small.size:
        w_safe = np.where(small, 1.0, w)
        e = np.exp(1j * ws)
        closed = ((v0 + a * s) * e - v0) / (1j * w_safe) + a * (e - 1.0) / (w_safe * w_safe)
    if n_small:
        series = (
            v0 * s
            + 0.5 * a * s**2
            + 1j * w * (0.5 * v0 * s**2 + a * s**3 / 3.0)
            - 0.5 * w**2 * (v0 * s**3 / 3.0 + 0.25 * a * s**4)
        )
    # an array as np.where returns (numpy multiplies scalars another way than arrays)
    if closed is None:
        picked = np.asarray(series)
    elif series is None:
        picked = np.asarray(closed)
    else:
        picked = np.where(small, series, closed)
    d = np.exp(1j * heading) * picked
    return np.asarray(d.real, dtype=np.float64), np.asarray(d.imag, dtype=np.float64)


def step(spec: UAVSpec, state: UAVState, command: Command, dt_s: float) -> UAVState:
    """The state ``dt_s`` seconds later under ``command`` (limits applied, exact arc).

    ``state.t_s`` advances by ``dt_s``; a dead UAV (``alive=False``) is returned unchanged
    except for the time."""
    if dt_s <= 0.0:
        raise ValueError(f"dt_s: must be positive, got {dt_s}")
    if not state.alive:
        return UAVState(state.id, state.t_s + dt_s, state.position, state.heading_rad, 0.0, False)
    v0 = np.array(spec.speed_mps if spec.kind is VehicleKind.FIXED_WING else state.speed_mps)
    w, a = tick_rates(
        spec, v0, np.array(command.turn_rate_rad_s), np.array(command.speed_mps), dt_s
    )
    dx, dy = displacement(np.array(state.heading_rad), v0, a, w, np.array(dt_s))
    x, y = state.position
    return UAVState(
        id=state.id,
        t_s=state.t_s + dt_s,
        position=(x + float(dx), y + float(dy)),
        heading_rad=wrap_angle(state.heading_rad + float(w) * dt_s),
        speed_mps=max(0.0, float(v0 + a * dt_s)),
        alive=True,
    )


_SPEC_COLUMNS: list[tuple[tuple[UAVSpec, ...], tuple[FloatArray, ...]]] = []
"""The last fleet's spec columns (a fleet keeps its specs from tick to tick)."""


def _spec_columns(specs: Sequence[UAVSpec]) -> tuple[FloatArray, ...]:
    """Per spec: fixed-wing or not, top speed, turn-rate limit, acceleration limit, as
    arrays (the last fleet's reused when it is the very same specs)."""
    if _SPEC_COLUMNS:
        last, cols = _SPEC_COLUMNS[0]
        if len(last) == len(specs) and all(map(operator.is_, last, specs)):
            return cols
    cols = (
        np.array([sp.kind is VehicleKind.FIXED_WING for sp in specs], dtype=bool),
        np.array([sp.speed_mps for sp in specs], dtype=np.float64),
        np.array([sp.max_turn_rate_rad_s for sp in specs], dtype=np.float64),
        np.array([sp.max_accel_mps2 for sp in specs], dtype=np.float64),
    )
    for c in cols:
        c.setflags(write=False)
    _SPEC_COLUMNS[:] = [(tuple(specs), cols)]
    return cols


def step_many_reference(
    specs: Sequence[UAVSpec], states: Sequence[UAVState], commands: Sequence[Command], dt_s: float
) -> list[UAVState]:
    """``[step(spec, state, command, dt_s) ...]`` for many vehicles in one set of array
    operations: the same expressions element by element, so the same states bit for bit
    (tested). The reference of
    :func:`uavfleet.vehicles.fleet_step.step_many`, which computes the same in one compiled
    call (some 30 numpy calls on a handful of vehicles cost about 10x that)."""
    if dt_s <= 0.0:
        raise ValueError(f"dt_s: must be positive, got {dt_s}")
    n = len(states)
    if n == 0:
        return []
    fixed, top, lim, acc = _spec_columns(specs)
    cols = np.array(
        [
            (s.speed_mps, s.heading_rad, c.turn_rate_rad_s, c.speed_mps, *s.position)
            for s, c in zip(states, commands, strict=True)
        ],
        dtype=np.float64,
    ).reshape(n, 6)
    cols = cols.T.copy()  # each column contiguous, as the arrays built one by one were
    v0 = np.where(fixed, top, cols[0])
    turn, speed = cols[2], cols[3]
    w = np.clip(turn, -lim, lim)
    with np.errstate(invalid="ignore", divide="ignore"):
        target = np.clip(speed, 0.0, top)
        a = np.where(fixed, 0.0, np.clip((target - v0) / dt_s, -acc, acc))
    dx, dy = displacement(cols[1], v0, a, w, np.full(n, dt_s))
    v1 = v0 + a * dt_s
    # the per-vehicle tail in arrays, element by element the same floating-point operations:
    # position plus displacement, wrap_angle's (h + pi) % 2 pi - pi (numpy's remainder is
    # Python's float one), and max(0, v) as "v if v > 0 else 0"
    x1 = (cols[4] + dx).tolist()
    y1 = (cols[5] + dy).tolist()
    h1 = (((cols[1] + w * dt_s) + math.pi) % (2.0 * math.pi) - math.pi).tolist()
    v1l = np.where(v1 > 0.0, v1, 0.0).tolist()
    t1 = [s.t_s + dt_s for s in states]
    out = [
        UAVState(s.id, t1[i], (x1[i], y1[i]), h1[i], v1l[i], True)
        if s.alive
        else step(specs[i], s, commands[i], dt_s)
        for i, s in enumerate(states)
    ]
    return out


def sweep(spec: UAVSpec, state: UAVState, command: Command, dt_s: float, n: int) -> FloatArray:
    """Positions (m) along the tick that :func:`step` would fly: an ``(n + 1, 2)`` array at
    times ``k * dt_s / n`` for ``k = 0..n`` (row 0 is the start, row ``n`` the end), for
    checking the path between samples against obstacles and other UAVs."""
    if n < 1:
        raise ValueError(f"n: must be at least 1, got {n}")
    if dt_s <= 0.0:
        raise ValueError(f"dt_s: must be positive, got {dt_s}")
    v0 = np.array(spec.speed_mps if spec.kind is VehicleKind.FIXED_WING else state.speed_mps)
    w, a = tick_rates(
        spec, v0, np.array(command.turn_rate_rad_s), np.array(command.speed_mps), dt_s
    )
    s = np.linspace(0.0, dt_s, n + 1)
    dx, dy = displacement(np.array(state.heading_rad), v0, a, w, s)
    return np.stack([state.position[0] + dx, state.position[1] + dy], axis=1)


def rate_profiles(
    spec: UAVSpec,
    state: UAVState,
    turn_rates: FloatArray,
    speeds: FloatArray,
    dt_s: float,
    steps: int,
) -> tuple[FloatArray, FloatArray]:
    """Unwrapped headings (rad) and speeds (m/s) ``(C, steps+1)`` at the tick boundaries when
    each candidate holds the turn-rate command ``turn_rates[c]`` (rad/s, clipped to the
    limit) and speed command ``speeds[c]`` (m/s) for ``steps`` ticks of ``dt_s`` s."""
    w = np.clip(turn_rates, -spec.max_turn_rate_rad_s, spec.max_turn_rate_rad_s)
    t = np.arange(steps + 1, dtype=np.float64) * dt_s
    h = state.heading_rad + w[:, None] * t[None, :]
    return h, _speed_profile(spec, state, speeds, t)


def heading_profiles(
    spec: UAVSpec, state: UAVState, dh: FloatArray, speeds: FloatArray, dt_s: float, steps: int
) -> tuple[FloatArray, FloatArray]:
    """Unwrapped headings (rad) and speeds (m/s) ``(C, steps+1)`` at the tick boundaries when
    each candidate wants to change heading by ``dh[c]`` (rad) and reach speed ``speeds[c]``
    (m/s), as fast as the limits allow (what repeated :func:`step` calls with the per-tick
    command ``remaining / dt`` do)."""
    t = np.arange(steps + 1, dtype=np.float64) * dt_s
    turn_reach = t * spec.max_turn_rate_rad_s
    h = state.heading_rad + np.clip(dh[:, None], -turn_reach, turn_reach)
    return h, _speed_profile(spec, state, speeds, t)


def _speed_profile(spec: UAVSpec, state: UAVState, speeds: FloatArray, t: FloatArray) -> FloatArray:
    c = len(speeds)
    if spec.kind is VehicleKind.FIXED_WING:
        return np.full((c, len(t)), spec.speed_mps)
    dv = np.clip(speeds, 0.0, spec.speed_mps) - state.speed_mps
    acc_reach = t * spec.max_accel_mps2
    v = state.speed_mps + np.clip(dv[:, None], -acc_reach, acc_reach)
    return np.asarray(np.maximum(v, 0.0), dtype=np.float64)


def integrate_profiles(
    state: UAVState, h: FloatArray, v: FloatArray, dt_s: float
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """Positions along tick-boundary heading and speed profiles ``(C, K+1)``: per tick the
    turn rate and acceleration are constant (the module's scheme), written in real arithmetic
    on the boundary headings, all ticks at once, then summed.

    Returns ``(x, y, cos h, sin h)``, each ``(C, K+1)`` (m, m, -, -); column 0 is the current
    state. With ``h0, h1`` and ``v0, v1`` the headings and speeds at the ends of a tick,
    ``w = (h1 - h0) / dt`` and ``a = (v1 - v0) / dt``, the tick's displacement is
    ``dx = (v1 sin h1 - v0 sin h0) / w + a (cos h1 - cos h0) / w^2``,
    ``dy = (v0 cos h0 - v1 cos h1) / w + a (sin h1 - sin h0) / w^2`` (the complex closed form
    of :func:`displacement`), and its second-order series in ``w`` when ``|w dt| < 1e-3``."""
    ch, sh = np.cos(h), np.sin(h)
    c0, s0, c1, s1 = ch[:, :-1], sh[:, :-1], ch[:, 1:], sh[:, 1:]
    v0, v1 = v[:, :-1], v[:, 1:]
    wdt = h[:, 1:] - h[:, :-1]
    a = (v1 - v0) / dt_s
    small = np.abs(wdt) < _SMALL_TURN
    if small.all():
        dx, dy = _series(c0, s0, v0, a, wdt / dt_s, dt_s)
    else:
        w = np.where(small, 1.0, wdt / dt_s)
        iw = 1.0 / w
        aw2 = a * iw * iw
        dx = (v1 * s1 - v0 * s0) * iw + aw2 * (c1 - c0)
        dy = (v0 * c0 - v1 * c1) * iw + aw2 * (s1 - s0)
        if small.any():
            sx, sy = _series(c0, s0, v0, a, wdt / dt_s, dt_s)
            dx = np.where(small, sx, dx)
            dy = np.where(small, sy, dy)
    n, k1 = h.shape
    x = np.empty((n, k1))
    y = np.empty((n, k1))
    x[:, 0], y[:, 0] = state.position
    np.cumsum(dx, axis=1, out=x[:, 1:])
    np.cumsum(dy, axis=1, out=y[:, 1:])
    x[:, 1:] += state.position[0]
    y[:, 1:] += state.position[1]
    return x, y, ch, sh


def _series(
    c0: FloatArray, s0: FloatArray, v0: FloatArray, a: FloatArray, w: FloatArray, s: float
) -> tuple[FloatArray, FloatArray]:
    re = v0 * s + 0.5 * a * s**2 - 0.5 * w**2 * (v0 * s**3 / 3.0 + 0.25 * a * s**4)
    im = w * (0.5 * v0 * s**2 + a * s**3 / 3.0)
    return c0 * re - s0 * im, s0 * re + c0 * im


def arc_samples(
    position: Point, heading: float, speed: float, turn_rates: FloatArray, t: FloatArray
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """Exact constant-speed, constant-turn-rate arcs from one pose, sampled at times ``t``
    (s, ``(T,)``), one row per turn rate (rad/s, ``(C,)``, already within the limits):
    ``(x, y, cos h, sin h)``, each ``(C, T)`` (m, m, -, -).

    ``x = x0 + v (sin h - sin h0) / w``, ``y = y0 + v (cos h0 - cos h) / w`` with
    ``h = h0 + w t``; rows with ``|w| t_max < 1e-3`` use the series to second order in ``w t``
    (error below ``v t (w t)^3 / 24``). What :func:`rollout` gives a fixed-wing, in one
    evaluation instead of a sum over ticks."""
    w = turn_rates
    wt = w[:, None] * t[None, :]
    h = heading + wt
    ch, sh = np.cos(h), np.sin(h)
    c0, s0 = math.cos(heading), math.sin(heading)
    t_max = float(t[-1]) if len(t) else 0.0
    small = np.abs(w) * t_max < _SMALL_TURN
    if small.all():
        vt = speed * t
        return (
            position[0] + vt * (c0 - s0 * 0.5 * wt - c0 * wt * wt / 6.0),
            position[1] + vt * (s0 + c0 * 0.5 * wt - s0 * wt * wt / 6.0),
            ch,
            sh,
        )
    r = speed / np.where(small, 1.0, w)[:, None]
    x = position[0] + r * (sh - s0)
    y = position[1] + r * (c0 - ch)
    if small.any():
        vt = speed * t
        rows = small[:, None]
        x = np.where(rows, position[0] + vt * (c0 - s0 * 0.5 * wt - c0 * wt * wt / 6.0), x)
        y = np.where(rows, position[1] + vt * (s0 + c0 * 0.5 * wt - s0 * wt * wt / 6.0), y)
    return x, y, ch, sh


def _pack(
    x: FloatArray, y: FloatArray, h: FloatArray, v: FloatArray
) -> tuple[FloatArray, FloatArray, FloatArray]:
    return np.stack([x, y], axis=-1), _wrap(h), v


def rollout(
    spec: UAVSpec,
    state: UAVState,
    turn_rates: npt.ArrayLike,
    speeds: npt.ArrayLike,
    dt_s: float,
    steps: int,
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Fly ``C`` constant commands (``turn_rates[c]``, ``speeds[c]``) for ``steps`` ticks each,
    as repeated :func:`step` calls would (same limits, same scheme, to rounding).

    Returns ``(positions (C, steps+1, 2) m, headings (C, steps+1) rad, speeds (C, steps+1)
    m/s)``; index 0 is the current state. Vectorised over candidates and ticks (one
    closed-form evaluation, :func:`integrate_profiles`)."""
    w_cmd = np.atleast_1d(np.asarray(turn_rates, dtype=np.float64))
    v_cmd = np.broadcast_to(np.asarray(speeds, dtype=np.float64), w_cmd.shape)
    h, v = rate_profiles(spec, state, w_cmd, v_cmd, dt_s, steps)
    x, y, _, _ = integrate_profiles(state, h, v, dt_s)
    return _pack(x, y, h, v)


def rollout_headings(
    spec: UAVSpec,
    state: UAVState,
    headings: npt.ArrayLike,
    speeds: npt.ArrayLike,
    dt_s: float,
    steps: int,
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Like :func:`rollout`, but each candidate turns toward a target heading (rad) the short
    way round as fast as the turn-rate limit allows and then holds it (the command each tick
    is ``wrap(heading_c - h) / dt_s``, clipped). Used for multirotor candidates."""
    h_tgt = np.atleast_1d(np.asarray(headings, dtype=np.float64))
    v_cmd = np.broadcast_to(np.asarray(speeds, dtype=np.float64), h_tgt.shape)
    h, v = heading_profiles(spec, state, _wrap(h_tgt - state.heading_rad), v_cmd, dt_s, steps)
    x, y, _, _ = integrate_profiles(state, h, v, dt_s)
    return _pack(x, y, h, v)


def velocity(state: UAVState) -> Point:
    """Ground velocity (m/s) of a state: speed along the heading."""
    return (
        state.speed_mps * math.cos(state.heading_rad),
        state.speed_mps * math.sin(state.heading_rad),
    )


def initial_state(spec: UAVSpec, t_s: float = 0.0) -> UAVState:
    """The state of ``spec`` at mission start: a fixed-wing flies at its airspeed, a
    multirotor starts hovering."""
    speed = spec.speed_mps if spec.kind is VehicleKind.FIXED_WING else 0.0
    return UAVState(spec.id, t_s, spec.position, wrap_angle(spec.heading_rad), speed)


def loiter_radius(spec: UAVSpec) -> float:
    """Default loiter radius (m): 1.5 minimum turn radii (some authority left to correct
    drift); 0 for a multirotor, which hovers instead."""
    return 1.5 * spec.min_turn_radius_m


def loiter_command(
    spec: UAVSpec, state: UAVState, center: Point, radius: float | None = None
) -> Command:
    """Command that keeps a UAV waiting at ``center`` (m) while it has no task.

    A fixed-wing circles ``center`` counter-clockwise at ``radius`` (m, default
    :func:`loiter_radius`, never below the minimum turn radius): the desired heading is the
    CCW tangent rotated toward the centre by ``atan(2 (d - r) / r)`` (so from far away it
    flies at the centre), plus the feed-forward turn rate ``v / r``. A multirotor flies to
    ``center`` and hovers there (speed tapered by the stopping distance ``sqrt(2 a d)``).
    """
    dx, dy = state.position[0] - center[0], state.position[1] - center[1]
    d = math.hypot(dx, dy)
    if spec.kind is VehicleKind.MULTIROTOR:
        if d < 1e-6:
            return Command(0.0, 0.0)
        bearing = math.atan2(-dy, -dx)
        err = wrap_angle(bearing - state.heading_rad)
        w = _clip(4.0 * err, spec.max_turn_rate_rad_s)
        v = min(spec.speed_mps, math.sqrt(2.0 * spec.max_accel_mps2 * d), 2.0 * d)
        return Command(w, v * max(0.0, math.cos(err)))
    r = max(radius if radius is not None else loiter_radius(spec), spec.min_turn_radius_m)
    v = spec.speed_mps
    phi = math.atan2(dy, dx)
    desired = phi + 0.5 * math.pi + math.atan(2.0 * (d - r) / r)
    err = wrap_angle(desired - state.heading_rad)
    w = v / r + 3.0 * err
    return Command(_clip(w, spec.max_turn_rate_rad_s), v)


def _clip(x: float, limit: float) -> float:
    return max(-limit, min(limit, x))
