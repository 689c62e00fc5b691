"""The fleet's vehicle step in one compiled call: what
:func:`uavfleet.vehicles.kinematics.step_many_reference` computes with some 30 numpy calls
(whose per-call cost dominates for a handful of vehicles), the same states bit for bit.

The states and commands are packed into one array, stepped by
:func:`uavfleet.vehicles._step_kernel.step_many` and unpacked into one new
:class:`~uavfleet.world.UAVState` per vehicle; a dead vehicle gets
:func:`~uavfleet.vehicles.kinematics.step` (its state unchanged but for the time).

Frame and units: local east-north plane, metres, seconds, m/s, radians (CCW from east).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from operator import is_
from typing import Any

import numpy as np

from uavfleet.vehicles import _step_kernel
from uavfleet.vehicles.kinematics import _spec_columns, step
from uavfleet.world import Command, UAVSpec, UAVState


def step_many(
    specs: Sequence[UAVSpec], states: Sequence[UAVState], commands: Sequence[Command], dt_s: float
) -> list[UAVState]:
    """``[step(spec, state, command, dt_s) ...]`` for many vehicles: the numpy of
    :func:`~uavfleet.vehicles.kinematics.step_many_reference` in one compiled call
    (:func:`uavfleet.vehicles._step_kernel.step_many`, numpy's operations element by
    element, so the same states bit for bit: tested on random fleets), then one state
    object per vehicle."""
    if dt_s <= 0.0:
        raise ValueError(f"dt_s: must be positive, got {dt_s}")
    n = len(states)
    if n == 0:
        return []
    fixed, top, lim, acc = _spec_columns(specs)
    if len(commands) != n:
        raise ValueError(f"commands: {len(commands)} for {n} states")
    last = _LAST
    ids: list[str] | None = None
    t1: float | None = None
    if len(last) == 4 and len(last[0]) == n and all(map(is_, states, last[0])):
        state = last[1]  # the floats of these very states, from the last call
        alive = True
        ids = last[2]
        if last[3] is not None:  # they are all at one time: one sum for all
            t1 = last[3] + dt_s
    else:
        flat: list[float] = []
        put = flat.extend
        for s in states:
            put(s.position)
            put((s.heading_rad, s.speed_mps))
        state = np.array(flat, dtype=np.float64).reshape(n, 4).T
        alive = all(s.alive for s in states)
    orders: list[float] = []
    put = orders.extend
    for c in commands:
        put((c.turn_rate_rad_s, c.speed_mps))
    cmd = np.array(orders, dtype=np.float64).reshape(n, 2).T
    powers = _POWERS.get(dt_s)
    if powers is None:
        if len(_POWERS) > 64:  # many tick lengths (a sweep): keep the table small
            _POWERS.clear()
        powers = _POWERS[dt_s] = _step_kernel.powers(dt_s)
    out = np.empty((4, n))
    _step_kernel.step_many(fixed, top, lim, acc, state, cmd, dt_s, *powers, out)
    x1, y1, h1, v1 = out.tolist()
    if not (alive and _FAST_STATE):
        moved = [
            UAVState(s.id, s.t_s + dt_s, (x1[i], y1[i]), h1[i], v1[i], True)
            if s.alive
            else step(specs[i], s, commands[i], dt_s)
            for i, s in enumerate(states)
        ]
        _LAST[:] = []
        return moved
    if ids is None:
        ids = [s.id for s in states]
    if t1 is None:
        ts = [s.t_s + dt_s for s in states]
        t_one = ts[0] if ts.count(ts[0]) == n else None
    else:
        ts = [t1] * n
        t_one = t1
    moved = [_new(UAVState) for _ in range(n)]
    for st, i, t, p, h, v in zip(moved, ids, ts, zip(x1, y1, strict=True), h1, v1, strict=True):
        _set(
            st,
            "__dict__",
            {"id": i, "t_s": t, "position": p, "heading_rad": h, "speed_mps": v, "alive": True},
        )
    _LAST[:] = [tuple(moved), out, ids, t_one]  # a copy: the caller may change its list
    return moved


_LAST: list[Any] = []
"""The last call's states, their floats, ids and time (``[states, (4, n) array, ids,
the time if they all have the same one]``, when all were alive): a fleet steps the states
it was given last time, so what they hold is read from here instead of from each state."""

_POWERS: dict[float, tuple[float, float, float]] = {}
"""numpy's ``dt**2``, ``dt**3``, ``dt**4`` per tick length (a run keeps one)."""

_UAV_STATE_FIELDS = ("id", "t_s", "position", "heading_rad", "speed_mps", "alive")
"""A new state is built as ``UAVState(...)`` would (these fields in this order) without the
frozen dataclass's six guarded attribute sets (tested against the constructor)."""
_FAST_STATE = tuple(f.name for f in dataclasses.fields(UAVState)) == _UAV_STATE_FIELDS
_new = object.__new__
_set = object.__setattr__
