"""Travel costs for fixed-wings with flyable plans: the UAV-to-task leg from the pose.

Frame and units: local east-north plane, metres, radians (CCW from east).

A fixed-wing cannot turn on a point, so the polyline length from its position to a task
(the run's :class:`~uavfleet.assignment.costs.PlannerCosts`) undercuts the plan it will
fly most where it matters: a task behind it or beside it, within a few turn radii. Each
event, the simulator tells :class:`FlyableCosts` the pose (position, heading) of every
fixed-wing that gets flyable plans (:meth:`FlyableCosts.observe_poses`); from such an
origin the leg costs

    max(polyline length, shortest curvature-bounded length to the point)

where the second is the shortest path of turn radius ``R`` from the pose to the task with
any arrival heading in the open plane (:func:`dubins_to_point`: a turn onto the tangent
line through the task, the shorter side; taken as 0 when the task lies inside a turning
circle, where that path would be turn-turn). Both terms are lower bounds of any flyable
plan's length, so the cost stays admissible: the polyline's by its own optimality (the
shortest path at the margin), the turn's because obstacles only lengthen the way.

Exact where it says so: :meth:`FlyableCosts.leg` also reports whether the value is the
flyable planner's plan length: when the straight segment to the task keeps the margin and
the turn-and-line path itself verifies (the planner's own verifier, its margin plus the
UAV's planning reserve), the planner's shortest candidate is that path (no curvature-bounded
path to the point is shorter). Elsewhere (an obstacle in the way) it is a lower bound.

Not exact: the task-to-task legs of a route (origins without a pose) stay polyline lengths
(a lower bound: the arrival heading at a task is not known when the route is priced), and
turning an obstacle's corners costs nothing extra here. Planning every UAV x task pair
with :class:`~uavfleet.planning.flyable.FlyablePlanner` would be exact but costs tens of
milliseconds per pair (seconds per event at 20 UAVs x 200 tasks, thousands of ticks); the
closed-form correction costs microseconds per pair on top of the polyline matrix
(``benchmarks/flyable.py --costs``).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from typing import Any

import numpy as np
import numpy.typing as npt

from uavfleet.assignment.base import CostOracle
from uavfleet.planning._reuse import LastPoints
from uavfleet.planning.dubins import Line, path_from, start_turn
from uavfleet.sim import _turn_kernel
from uavfleet.sim.flyable import FlyablePlans, planning_reserve_m
from uavfleet.world import Point, UAVSpec

FloatMatrix = npt.NDArray[np.float64]
Pose = tuple[UAVSpec, float]
"""A fixed-wing's spec (its turn radius, m) and heading (rad) at the position it is keyed by."""


def dubins_to_point(
    position: Point, heading_rad: float, radius_m: float, goals: FloatMatrix
) -> FloatMatrix:
    """Length (m) of the shortest turn-then-line path of radius ``radius_m`` (m) from the
    pose (``position`` m, ``heading_rad`` rad) to each of ``goals`` (``(n, 2)``, m), the
    shorter of the left and the right turn; 0 where a goal lies inside a turning circle
    (no tangent line on that side, and the other side's path is not the shortest there).

    The same arcs as :func:`uavfleet.planning.dubins.start_turn`, vectorised (see
    :func:`dubins_to_points` for many poses at once)."""
    p = np.array([position], dtype=np.float64)
    out = dubins_to_points(p, np.array([heading_rad]), np.array([radius_m]), goals)
    return np.asarray(out[0], dtype=np.float64)


def dubins_to_points(
    positions: FloatMatrix, headings_rad: FloatMatrix, radii_m: FloatMatrix, goals: FloatMatrix
) -> FloatMatrix:
    """:func:`dubins_to_point` for ``k`` poses (``(k, 2)`` m, ``(k,)`` rad, radii ``(k,)``
    m) and ``n`` goals (``(n, 2)`` m) at once: ``(k, n)`` (m)."""
    g = np.asarray(goals, dtype=np.float64).reshape(1, -1, 2)
    p = np.asarray(positions, dtype=np.float64).reshape(-1, 1, 2)
    h = np.asarray(headings_rad, dtype=np.float64).reshape(-1, 1)
    r = np.asarray(radii_m, dtype=np.float64).reshape(-1, 1)
    best = np.full((p.shape[0], g.shape[1]), math.inf)
    inside = np.zeros(best.shape, dtype=bool)
    two_pi = 2.0 * math.pi
    for direction in (1.0, -1.0):
        cx = p[..., 0] - direction * r * np.sin(h)
        cy = p[..., 1] + direction * r * np.cos(h)
        dx, dy = g[..., 0] - cx, g[..., 1] - cy
        d2 = dx * dx + dy * dy
        ok = d2 >= (r * (1.0 + 1e-12)) ** 2
        inside |= ~ok
        t = np.sqrt(np.maximum(0.0, d2 - r * r))
        phi = np.arctan2(dy, dx) - direction * np.arctan2(t, r)
        phi0 = np.arctan2(p[..., 1] - cy, p[..., 0] - cx)
        sweep = np.mod(direction * (phi - phi0), two_pi)
        sweep = np.where(sweep > two_pi - 1e-9, 0.0, sweep)
        best = np.where(ok, np.minimum(best, r * sweep + t), best)
    return np.asarray(np.where(inside | ~np.isfinite(best), 0.0, best), dtype=np.float64)


def dubins_pairs(
    positions: FloatMatrix, headings_rad: FloatMatrix, radii_m: FloatMatrix, goals: FloatMatrix
) -> FloatMatrix:
    """:func:`dubins_to_points` pair by pair: pose ``k`` (``positions[k]`` m,
    ``headings_rad[k]``, ``radii_m[k]``) to ``goals[k]`` (m), ``(p,)``: the same
    operations on the same numbers element by element, so the same floats."""
    g = np.asarray(goals, dtype=np.float64).reshape(-1, 2)
    p = np.asarray(positions, dtype=np.float64).reshape(-1, 2)
    h = np.asarray(headings_rad, dtype=np.float64).reshape(-1)
    r = np.asarray(radii_m, dtype=np.float64).reshape(-1)
    best = np.full(len(g), math.inf)
    inside = np.zeros(best.shape, dtype=bool)
    two_pi = 2.0 * math.pi
    for direction in (1.0, -1.0):
        cx = p[:, 0] - direction * r * np.sin(h)
        cy = p[:, 1] + direction * r * np.cos(h)
        dx, dy = g[:, 0] - cx, g[:, 1] - cy
        d2 = dx * dx + dy * dy
        ok = d2 >= (r * (1.0 + 1e-12)) ** 2
        inside |= ~ok
        t = np.sqrt(np.maximum(0.0, d2 - r * r))
        phi = np.arctan2(dy, dx) - direction * np.arctan2(t, r)
        phi0 = np.arctan2(p[:, 1] - cy, p[:, 0] - cx)
        sweep = np.mod(direction * (phi - phi0), two_pi)
        sweep = np.where(sweep > two_pi - 1e-9, 0.0, sweep)
        best = np.where(ok, np.minimum(best, r * sweep + t), best)
    return np.asarray(np.where(inside | ~np.isfinite(best), 0.0, best), dtype=np.float64)


TurnCentres = tuple[tuple[FloatMatrix, FloatMatrix, FloatMatrix], ...]
"""Per turn direction (left, then right), per pose: the turning circle's centre (m) and
the pose's angle on it (rad), as :func:`dubins_pairs` computes them."""


def turn_centres(
    positions: FloatMatrix, headings_rad: FloatMatrix, radii_m: FloatMatrix
) -> TurnCentres:
    """What :func:`dubins_pairs` computes of each pose alone (``(k, 2)`` m, ``(k,)`` rad,
    ``(k,)`` m), once per pose rather than once per pair (:func:`dubins_pairs_of`)."""
    p = np.asarray(positions, dtype=np.float64).reshape(-1, 2)
    h = np.asarray(headings_rad, dtype=np.float64).reshape(-1)
    r = np.asarray(radii_m, dtype=np.float64).reshape(-1)
    out = []
    for direction in (1.0, -1.0):
        cx = p[:, 0] - direction * r * np.sin(h)
        cy = p[:, 1] + direction * r * np.cos(h)
        out.append((cx, cy, np.arctan2(p[:, 1] - cy, p[:, 0] - cx)))
    return tuple(out)


def dubins_pairs_of(
    centres: TurnCentres, radii_m: FloatMatrix, poses: npt.NDArray[np.intp], goals: FloatMatrix
) -> FloatMatrix:
    """:func:`dubins_pairs` of pose ``poses[k]`` (its :func:`turn_centres`, radius
    ``radii_m[poses[k]]`` m) to ``goals[k]`` (m): the same operations on the same numbers
    element by element, so the same floats; the pose's own terms computed once per pose,
    the rest in two compiled loops around numpy's ``arctan2``
    (:mod:`uavfleet.sim._turn_kernel`)."""
    g = np.asarray(goals, dtype=np.float64).reshape(-1, 2)
    r = np.ascontiguousarray(radii_m, dtype=np.float64).reshape(-1)
    idx = np.ascontiguousarray(poses, dtype=np.int64).reshape(-1)
    (cxl, cyl, phil), (cxr, cyr, phir) = centres
    dx, dy, t, ok, rp = _turn_kernel.turn_legs(
        np.ascontiguousarray(g[:, 0]),
        np.ascontiguousarray(g[:, 1]),
        idx,
        cxl,
        cyl,
        cxr,
        cyr,
        r,
        r * r,
        (r * (1.0 + 1e-12)) ** 2,
    )
    a = np.arctan2(dy, dx)
    b = np.arctan2(t, rp[None, :])
    out = _turn_kernel.turn_costs(a, b, t, ok, idx, phil, phir, rp)
    return np.asarray(out, dtype=np.float64)


class FlyableCosts:
    """``base``'s travel costs (m), with the UAV-to-task legs of the fixed-wings whose
    poses were observed raised to :func:`dubins_to_point` where that is longer (see the
    module doc). ``plans``: the run's flyable plans (for :meth:`leg`'s verification).
    Any other attribute is ``base``'s (``path``, ``queries``, ...)."""

    def __init__(self, base: CostOracle, plans: FlyablePlans) -> None:
        self.base = base
        self.plans = plans
        _turn_kernel.warm_up()
        self._poses: dict[Point, Pose] = {}
        self._rows: dict[Point, tuple[float, float]] = {}
        """Per observed position: ``(heading, turn radius)``, as the costs use them."""
        self._goals = LastPoints()
        """The last :meth:`pair_costs`' destinations as asked and as an array (an
        assignment event asks for the open tasks of the one before, less those done)."""

    def observe_poses(self, poses: Mapping[Point, Pose]) -> None:
        """The fixed-wings' poses at this event, keyed by the position the assigner will
        ask from (m); replaces the previous event's."""
        self._poses = {(float(p[0]), float(p[1])): v for p, v in poses.items()}
        self._rows = {p: (v[1], v[0].min_turn_radius_m) for p, v in self._poses.items()}

    def __getattr__(self, name: str) -> Any:
        if name in ("base", "plans", "_poses", "_rows", "_goals"):
            raise AttributeError(name)
        return getattr(self.base, name)

    def costs(self, origins: Sequence[Point], destinations: Sequence[Point]) -> FloatMatrix:
        out = np.array(self.base.costs(origins, destinations), dtype=np.float64, copy=True)
        if not self._poses or out.size == 0:
            return out
        rows, poses = [], []
        for i, o in enumerate(origins):
            pose = self._poses.get((float(o[0]), float(o[1])))
            if pose is not None:
                rows.append(i)
                poses.append((float(o[0]), float(o[1]), pose[1], pose[0].min_turn_radius_m))
        if not rows:
            return out
        arr = np.array(poses, dtype=np.float64)
        turn = dubins_to_points(arr[:, :2], arr[:, 2], arr[:, 3], np.asarray(destinations))
        sub = out[rows]
        out[rows] = np.where(np.isfinite(sub), np.maximum(sub, turn), sub)
        return out

    def costs_masked(
        self, origins: Sequence[Point], destinations: Sequence[Point], mask: npt.ArrayLike
    ) -> FloatMatrix:
        """:meth:`costs` for the pairs where ``mask[i, j]`` (see :meth:`pair_costs`)."""
        return self.pair_costs(origins, destinations)(mask)

    def pair_costs(
        self, origins: Sequence[Point], destinations: Sequence[Point]
    ) -> Callable[[npt.ArrayLike], FloatMatrix]:
        """:meth:`costs` for the pairs of a mask, as a function of the mask
        (``base.pair_costs``, then the turn of :func:`dubins_pairs` on the asked pairs
        only: the same numbers); the other entries are not meaningful. The poses are the
        ones observed when it is made. :meth:`costs` when ``base`` cannot answer pairs."""
        open_base = getattr(self.base, "pair_costs", None)
        if open_base is None:
            return lambda mask: self.costs(origins, destinations)
        base_ask = open_base(origins, destinations)
        n, m = len(origins), len(destinations)
        has = np.zeros(n, dtype=bool)
        pose = np.zeros((n, 4))
        if self._rows:
            xy = [(float(o[0]), float(o[1])) for o in origins]
            found = [self._rows.get(p) for p in xy]
            hit = [i for i, p in enumerate(found) if p is not None]
            if hit:
                has[hit] = True
                pose[hit] = [(*xy[i], *found[i]) for i in hit]  # type: ignore[misc]
        goals = self._goals_of(destinations)
        centres = turn_centres(pose[:, :2], pose[:, 2], pose[:, 3]) if has.any() else ()
        radii = pose[:, 3]

        def ask(mask: npt.ArrayLike) -> FloatMatrix:
            want = np.asarray(mask, dtype=bool).reshape(n, m)
            out = np.array(base_ask(want), dtype=np.float64, copy=True)
            if not has.any() or out.size == 0:
                return out
            ii, jj = np.nonzero(want & has[:, None])
            if not len(ii):
                return out
            turn = dubins_pairs_of(centres, radii, ii, goals[jj])  # dubins_pairs' numbers
            sub = out[ii, jj]
            out[ii, jj] = np.where(np.isfinite(sub), np.maximum(sub, turn), sub)
            return out

        return ask

    def _goals_of(self, destinations: Sequence[Point]) -> FloatMatrix:
        """``destinations`` as an ``(n, 2)`` array (m); rows of the last one when every
        destination is one of the last query's points."""
        idx = self._goals.find(destinations, None)
        if idx is not None:
            goals = np.asarray(self._goals.value[idx]).reshape(-1, 2)
        else:
            goals = np.asarray(destinations, dtype=np.float64).reshape(-1, 2)
            self._goals.keep(destinations, None, goals)
        return goals

    def leg(
        self, spec: UAVSpec, position: Point, heading_rad: float, goal: Point
    ) -> tuple[float, bool]:
        """The cost (m) of the leg from the pose to ``goal`` (as :meth:`costs` gives it
        from an observed pose) and whether it is exact: the flyable planner's plan length
        (the straight segment keeps the margin and the turn-and-line path verifies)."""
        saved = self._poses
        try:
            self._poses = {(float(position[0]), float(position[1])): (spec, heading_rad)}
            value = float(self.costs([position], [goal])[0, 0])
        finally:
            self._poses = saved
        r = spec.min_turn_radius_m
        planner = self.plans.planner(r, planning_reserve_m(spec))
        verifier = planner.verifier
        if min(verifier.point_clearance(position), verifier.point_clearance(goal)) < planner.margin:
            return value, False  # the planner refuses the start or the goal
        if not verifier.segment_clear(Line(position, goal)):
            return value, False
        best: float | None = None
        for direction in (1.0, -1.0):
            turn = start_turn(position, heading_rad, r, direction, goal)
            if turn is None:
                return value, False  # inside a turning circle: a turn-turn path may be shorter
            arc, leave = turn
            path = path_from([arc, Line(leave, goal)])
            if verifier.first_blocked(path) is None and (best is None or path.length < best):
                best = path.length
        exact = best is not None and math.isclose(best, value, rel_tol=1e-9, abs_tol=1e-6)
        return value, exact
