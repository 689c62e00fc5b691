"""The arc tracker of every fixed-wing on a flyable plan or holding circle, for one tick, in
one compiled call (:func:`command_many`, :mod:`uavfleet.vehicles._arc_kernel`), and the
tick's record of those commands (:class:`FirstCommands`), which
:class:`~uavfleet.sim.flight.Flight` reads back per UAV. Each answer is exactly what
:meth:`~uavfleet.sim.flyable.ArcFollower.command` gives (tested in
``tests/test_arc_batch.py``). Frame and units: local east-north plane, metres, seconds,
radians (CCW from east).
"""

from __future__ import annotations

import itertools
import operator
from collections.abc import Sequence

import numpy as np

from uavfleet.planning.dubins import FlyablePath
from uavfleet.sim import _values
from uavfleet.sim._arrays import float_rows
from uavfleet.sim.flyable import ArcFollower, tracking_spec
from uavfleet.vehicles import _arc_kernel as _kernel
from uavfleet.vehicles.arc_guidance import ArcTracker
from uavfleet.world import Command, UAVSpec, UAVState


class FirstCommands:
    """The tracker's commands of one tick computed together: ``todo`` lists ``(follower,
    spec, state)``; :meth:`command` answers ``follower.command(spec, state, dt_s)`` from the
    batch (:func:`command_many`) when it holds those very objects, else by the Python."""

    def __init__(
        self,
        todo: Sequence[tuple[ArcFollower, UAVSpec, UAVState]] = (),
        dt_s: float = 0.0,
        horizon_s: float = 0.0,
    ) -> None:
        fs, specs, states = [t[0] for t in todo], [t[1] for t in todo], [t[2] for t in todo]
        self._fill(fs, specs, states, dt_s, horizon_s)

    @classmethod
    def of(
        cls,
        followers: Sequence[ArcFollower],
        specs: Sequence[UAVSpec],
        states: Sequence[UAVState],
        dt_s: float,
        horizon_s: float,
    ) -> FirstCommands:
        """``FirstCommands(list(zip(followers, specs, states)), dt_s, horizon_s)``."""
        new = object.__new__(cls)
        new._fill(followers, specs, states, dt_s, horizon_s)
        return new

    @classmethod
    def known(
        cls,
        followers: Sequence[ArcFollower],
        specs: Sequence[UAVSpec],
        states: Sequence[UAVState],
        got: Sequence[tuple[ArcFollower, Command, float]],
    ) -> FirstCommands:
        """The record of ``got``, :func:`command_many`'s answers for those followers,
        specs and states (computed by the caller)."""
        new = object.__new__(cls)
        new._got = {
            id(f): (f, sp, st, r)
            for f, sp, st, r in zip(followers, specs, states, got, strict=True)
        }
        return new

    def _fill(
        self,
        fs: Sequence[ArcFollower],
        specs: Sequence[UAVSpec],
        states: Sequence[UAVState],
        dt_s: float,
        horizon_s: float,
    ) -> None:
        got = command_many(fs, specs, states, dt_s, horizon_s) if fs else []
        self._got = {
            id(f): (f, sp, st, r) for f, sp, st, r in zip(fs, specs, states, got, strict=True)
        }

    def __contains__(self, f: object) -> bool:
        return id(f) in self._got

    def command(
        self, f: ArcFollower, spec: UAVSpec, state: UAVState, dt_s: float
    ) -> tuple[ArcFollower, Command, float]:
        hit = self._got.get(id(f))
        if hit is not None and hit[0] is f and hit[1] is spec and hit[2] is state:
            return hit[3]
        return f.command(spec, state, dt_s)


_GAINS = operator.attrgetter(
    "s", "lookahead_m", "heading_gain_per_s", "back_m", "window_m", "lead_s"
)
"""A tracker's row of the kernel's ``trk`` table."""
_TRACKING_SPECS: dict[int, tuple[UAVSpec, UAVSpec]] = {}
"""Per spec (by identity), the spec and its :func:`tracking_spec`."""


def _tracking_spec(spec: UAVSpec) -> UAVSpec:
    """:func:`tracking_spec`, computed once per spec object."""
    got = _TRACKING_SPECS.get(id(spec))
    if got is None or got[0] is not spec:
        if len(_TRACKING_SPECS) > 4096:  # specs of runs gone
            _TRACKING_SPECS.clear()
        got = _TRACKING_SPECS[id(spec)] = (spec, tracking_spec(spec))
    return got[1]


class _Stack:
    """The path tables (``FlyablePath.packed``) of the fleet's plans, stacked in one table
    as the plans come (plans change at replans, not every tick): each path's rows are
    appended once and found again by the path's identity. Started afresh when it grows
    past ``LIMIT`` rows (the paths of plans gone)."""

    LIMIT = 1 << 16

    def __init__(self) -> None:
        self._clear()

    def _clear(self) -> None:
        self.segs = np.empty((256, _kernel.SEG_COLUMNS))
        self.offs = np.empty(256 + 64)
        self.n_seg = self.n_off = 0
        self.where: dict[int, tuple[FlyablePath, tuple[int, int, int, int]]] = {}

    def at(self, paths: Sequence[FlyablePath]) -> np.ndarray:
        """Per path, its rows and offsets in :attr:`segs` and :attr:`offs` (``(n, 4)``:
        the kernel's ``at``), appending the paths not stacked yet."""
        if self.n_seg > self.LIMIT:
            self._clear()
        where, rows = self.where, []
        for p in paths:
            hit = where.get(id(p))
            if hit is None or hit[0] is not p:
                hit = where[id(p)] = (p, self._append(p))
            rows.append(hit[1])
        flat = itertools.chain.from_iterable(rows)
        return np.fromiter(flat, dtype=np.int64, count=4 * len(rows)).reshape(-1, 4)

    def _append(self, path: FlyablePath) -> tuple[int, int, int, int]:
        tab, off = path.packed()
        s0, o0 = self.n_seg, self.n_off
        s1, o1 = s0 + len(tab), o0 + len(off)
        if s1 > len(self.segs):
            self.segs = np.concatenate([self.segs[:s0], np.empty((s1 + s0, tab.shape[1]))])
        if o1 > len(self.offs):
            self.offs = np.concatenate([self.offs[:o0], np.empty(o1 + o0)])
        self.segs[s0:s1] = tab
        self.offs[o0:o1] = off
        self.n_seg, self.n_off = s1, o1
        return s0, s1, o0, o1


_STACK = _Stack()


def command_many(
    followers: Sequence[ArcFollower],
    specs: Sequence[UAVSpec],
    states: Sequence[UAVState],
    dt_s: float,
    horizon_s: float,
) -> list[tuple[ArcFollower, Command, float]]:
    """``[f.command(spec, state, dt_s) ...]`` for many followers in one compiled call
    (:func:`uavfleet.vehicles._arc_kernel.track_many`: the same floats bit for bit,
    tested against the per-follower Python on random plans); each new follower also
    knows its :meth:`ArcFollower.carrot` for ``(state.speed_mps, horizon_s)`` and the
    plan's point at its progress (for :meth:`ArcFollower.remaining_m`)."""
    n = len(followers)
    out: list[tuple[ArcFollower, Command, float] | None] = [None] * n
    trackers = [f.tracker for f in followers]
    todo = [k for k, tr in enumerate(trackers) if tr.path.segments]
    if len(todo) < n:
        for k in range(n):
            if not trackers[k].path.segments:  # no table for an empty path
                out[k] = followers[k].command(specs[k], states[k], dt_s)
    if todo:
        if len(todo) < n:
            followers = [followers[k] for k in todo]
            trackers = [trackers[k] for k in todo]
            specs = [specs[k] for k in todo]
            states = [states[k] for k in todo]
        at = _STACK.at([tr.path for tr in trackers])
        m = len(todo)
        trk = float_rows(map(_GAINS, trackers), m, 6)
        tspecs = [_tracking_spec(sp) for sp in specs]
        veh = float_rows(
            [
                (*st.position, st.heading_rad, st.speed_mps, sp.speed_mps, sp.max_turn_rate_rad_s)
                for st, sp in zip(states, tspecs, strict=True)
            ],
            m,
            6,
        )
        got = np.empty((len(todo), _kernel.OUT_COLUMNS))
        horizon = max(horizon_s, 1e-3)
        _kernel.track_many(_STACK.segs, _STACK.offs, at, trk, veh, float(dt_s), horizon, got)
        # the new trackers (``tr.advanced(s1)``, inline) and followers: built without the
        # frozen dataclasses' per-field ``__init__`` (plain fields, no ``__post_init__``),
        # which cost more than the batch's arithmetic; each follower also knows its carrot
        # ``(speed, horizon, point)`` and the plan's point at its progress
        new, command = object.__new__, _values.command
        for k, f, tr, st, sp, (s1, w, off, cx, cy, x, y) in zip(
            todo, followers, trackers, states, tspecs, got.tolist(), strict=True
        ):
            tr1 = new(ArcTracker)
            d = tr1.__dict__
            d.update(tr.__dict__)
            d["s"] = s1
            f1 = new(ArcFollower)
            f1.__dict__.update(
                tracker=tr1,
                points=f.points,
                s_of_points=f.s_of_points,
                _carrot=(st.speed_mps, horizon_s, (cx, cy)),
                _at_s=(x, y),
            )
            out[k] = (f1, command(w, sp.speed_mps), off)
    return out  # type: ignore[return-value]
