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
    flat: list[float] = []
    put = flat.extend
    for s, c in zip(states, commands, strict=True):
        put((s.speed_mps, s.heading_rad, c.turn_rate_rad_s, c.speed_mps, *s.position))
    cols = np.array(flat, dtype=np.float64).reshape(n, 6)
    powers = _POWERS.get(dt_s)
    if powers is None:
        if len(_POWERS) > 64:  # many tick lengths (a sweep): keep the table small
            _POWERS.clear()
        powers = _POWERS[dt_s] = _step_kernel.powers(dt_s)
    out = np.empty((4, n))
    _step_kernel.step_many(fixed, top, lim, acc, cols.T, dt_s, *powers, out)
    x1, y1, h1, v1 = out.tolist()
    moved = [_new(UAVState) for _ in range(n)]
    for i, (st, s) in enumerate(zip(moved, states, strict=True)):
        if not s.alive:
            moved[i] = step(specs[i], s, commands[i], dt_s)
        elif _FAST_STATE:
            _set(
                st,
                "__dict__",
                {
                    "id": s.id,
                    "t_s": s.t_s + dt_s,
                    "position": (x1[i], y1[i]),
                    "heading_rad": h1[i],
                    "speed_mps": v1[i],
                    "alive": True,
                },
            )
        else:  # pragma: no cover - UAVState has changed its fields
            moved[i] = UAVState(s.id, s.t_s + dt_s, (x1[i], y1[i]), h1[i], v1[i], True)
    return moved


_POWERS: dict[float, tuple[float, float, float]] = {}
"""numpy's ``dt**2``, ``dt**3``, ``dt**4`` per tick length (a run keeps one)."""

_UAV_STATE_FIELDS = ("id", "t_s", "position", "heading_rad", "speed_mps", "alive")
"""A new state is built as ``UAVState(...)`` would (these fields in this order) without the
frozen dataclass's six guarded attribute sets (tested against the constructor)."""
_FAST_STATE = tuple(f.name for f in dataclasses.fields(UAVState)) == _UAV_STATE_FIELDS
_new = object.__new__
_set = object.__setattr__
