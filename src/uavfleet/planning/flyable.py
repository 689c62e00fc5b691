"""Flyable paths for fixed-wing UAVs: lines and arcs of radius >= R that keep the margin.

Frame and units: local east-north plane, metres, radians (headings counter-clockwise from
east). ``R`` is the minimum turn radius (``speed / max_turn_rate``, or given explicitly).

The procedure
-------------
1. *Route.* The exact polyline planner (:class:`~uavfleet.planning.IntersectionPlanner`)
   finds the shortest polyline among the obstacles inflated by ``margin + e``, for a few
   extra widths ``e`` (by default ``1.1 R, 0.5 R, 0, 1.5 R, 2.5 R``). Its corners are convex
   vertices of that inflated map. ``e ≈ R`` leaves room to round the corners (the round
   joins of the inflation turn by at most about 34° per vertex, so consecutive corners of
   radius ``R`` fit on chords of a join of radius ``> 1.05 R``); smaller ``e`` keeps narrow
   passages open, larger ones route wider around. Where the start or the goal is closer
   than ``margin + e`` to an obstacle, the route follows the exact polyline at the margin
   until it first leaves the wider inflation (and likewise into the goal).
2. *Start.* From the aircraft's pose (position, heading) a turn of radius ``R`` to the left
   or to the right onto the tangent line through the polyline's first waypoint (the
   shortest "CS" Dubins path to that point, :func:`~uavfleet.planning.dubins.start_turn`).
3. *Corners.* Each corner is replaced by the arc of radius ``R`` tangent to both legs
   (tangent length ``R tan(θ/2)`` for a turn ``θ``). When two consecutive corners' tangent
   lengths do not fit on the leg between them and both turn the same way (total < 180°),
   the two are merged into one corner where the outer legs meet (a wider turn); when they
   turn opposite ways (an S-bend too short for both), the smaller turn is dropped; when the
   first or last corner does not fit, it is dropped (the line aims past it). A dropped
   corner lets a line cut it: the verification then decides. The result is
   position- and heading-continuous (every line is tangent to the arcs it meets) and its
   curvature is at most ``1/R`` everywhere. The goal is reached by a straight line (free end
   heading).
4. *Verification.* Every segment is checked against the **raw** obstacles
   (:mod:`uavfleet.planning._verify`): a line must stay ``margin`` away; an arc is checked
   as a thin polygon that contains it (between its inscribed chords and the circumscribed
   polyline, chords within ``check_error_m`` of the arc), so the check is conservative.
   Compiled loops over the polygons' edges decide, with shapely's ``dwithin`` as their
   reference. A candidate that fails is discarded, never repaired by hand.
5. *Fallbacks.* All widths ``e`` and both start turns are tried and the shortest verified
   path is returned (or, with ``exhaustive=False``, the first width that gives one). When
   none verifies, the start is extended by a straight run-out (``R, 2 R, 4 R`` ahead, if
   that line is clear) and everything is tried again: this gets an aircraft out from a pose
   pointed at a nearby wall or with the first waypoint inside both turning circles, and
   sometimes lines a route up with a corner it could not turn onto at once. Otherwise the status says why: ``no_path`` (not
   even a polyline exists at the margin), ``cannot_round`` (polylines exist, none can be
   flown with radius ``R`` inside the margin; ``reason`` names the failures),
   ``invalid_start`` / ``invalid_goal`` (closer than the margin to an obstacle).

Optimality
----------
Exact shortest curvature-bounded paths among polygons are hard (no polynomial algorithm is
known); this planner does not claim them. What it gives:

* *Lower bound.* ``lower_bound`` is the shortest polyline among the margin-inflated
  obstacles (``e = 0``, exact): no admissible path, curvature-bounded or not, is shorter
  (up to the polygonal approximation of the margin's round joins, under 2.5 % of the
  margin in width). The benchmark (``benchmarks/flyable.py``) reports the overhead
  ``length / lower_bound - 1``.
* *Upper bound.* Rounding a corner shortens the route by ``R (2 tan(θ/2) - θ) >= 0``, so
  a candidate is no longer than the polyline it rounds (the route at width ``e``, after
  any merged or dropped corners) plus ``L_start``, the excess of the start turn and its
  tangent line over the straight first leg (at most about ``(2π + 2) R``). Without merges
  or dropped corners that polyline is the shortest at ``margin + e`` (with the margin
  polyline near an endpoint that is closer than ``margin + e`` to an obstacle).
* *Not found.* Routes that need a turn to line up before a narrow gap (a corridor
  narrower than ``2 (margin + e)`` entered on a diagonal) are not generated: the
  planner then goes around (``tests/test_flyable.py`` has such a case: 150 m around a
  wall against an 85 m lower bound through its gap) or reports ``cannot_round``.
* Within the route of each candidate, the start turn is the shortest "CS" path to the first
  waypoint, and each corner's arc is the shortest radius-``R`` curve tangent to both legs.

Replanning in mid-flight is a new query from the aircraft's current position and heading.

Why one module: the candidate generation, the rounding and the verification share one
notion of the map (the raw polygons, the per-width polyline planners) and fail together.
"""

from __future__ import annotations

import functools
import math
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from enum import StrEnum

import numpy as np
from shapely.geometry import Polygon

from uavfleet.errors import InputError
from uavfleet.geometry import DEFAULT_MARGIN_M, ObstacleMap
from uavfleet.geometry.obstacle_map import PolygonLike
from uavfleet.planning._common import (
    ObstaclesLike,
    as_obstacle_map,
    as_point,
    checked_polygon,
    margin_keyword,
    polyline_length,
)
from uavfleet.planning._rounding import (
    MAX_ROUNDING_STEPS,
    Rounded,
    distinct,
    next_waypoints,
    settle,
)
from uavfleet.planning._verify import FreeScreen, ShapelyVerifier, Verifier
from uavfleet.planning.base import PlanResult, PlanStatus
from uavfleet.planning.dubins import (
    TINY,
    Arc,
    FlyablePath,
    Line,
    Segment,
    corner_arc,
    path_from,
    start_turn,
    turn_angle,
)
from uavfleet.planning.intersection import IntersectionPlanner
from uavfleet.world import Point, UAVSpec

DEFAULT_EXTRAS = (1.1, 0.5, 0.0, 1.5, 2.5)  # extra inflation widths, in turn radii
RUN_OUTS = (1.0, 2.0, 4.0)  # straight run-outs tried last, in turn radii


class FlyableStatus(StrEnum):
    """Outcome of a flyable query; only FOUND carries a path."""

    FOUND = "found"
    NO_PATH = "no_path"
    CANNOT_ROUND = "cannot_round"
    INVALID_START = "invalid_start"
    INVALID_GOAL = "invalid_goal"


@dataclass(frozen=True)
class FlyableResult:
    """``path``: lines and arcs from the start pose to the goal (None unless FOUND);
    ``length`` (m, inf without a path); ``lower_bound``: the shortest polyline at the margin
    (m, inf if none); ``clearance_m``: the least distance from the path to a raw obstacle
    of the map it was planned on (m, from chords within 1 cm of the arcs; measured when
    first read: the simulator never reads it); ``variant``: which candidate won (extra
    width in turn radii, start turn side, run-out); ``reason``: why not, when not FOUND;
    ``candidates``: how many candidates the rounding gave (every width and start turn
    that could be rounded, those left unverified because a shorter one was found
    included); ``elapsed_s``: wall time (without the clearance)."""

    status: FlyableStatus
    path: FlyablePath | None = None
    length: float = math.inf
    lower_bound: float = math.inf
    variant: str = ""
    reason: str = ""
    candidates: int = 0
    elapsed_s: float = 0.0
    measure: ShapelyVerifier | None = field(default=None, repr=False, compare=False)
    """The map's checks that measure ``clearance_m`` when it is first read."""

    @property
    def ok(self) -> bool:
        return self.status is FlyableStatus.FOUND

    @functools.cached_property
    def clearance_m(self) -> float:
        """The least distance (m) from the path to a raw obstacle (inf without a path)."""
        if self.path is None or self.measure is None:
            return math.inf
        return self.measure.clearance(self.path)


def turn_radius_of(spec: UAVSpec, min_turn_radius_m: float | None = None) -> float:
    """The turn radius (m) to plan with: ``min_turn_radius_m`` when given, else the spec's
    ``speed / max_turn_rate``."""
    r = spec.min_turn_radius_m if min_turn_radius_m is None else float(min_turn_radius_m)
    if not (math.isfinite(r) and r > 0.0):
        raise InputError(f"uavs[{spec.id!r}].min_turn_radius_m: must be positive, got {r}")
    return r


@dataclass
class _Candidate:
    path: FlyablePath
    variant: str


@dataclass
class _Failures:
    reasons: dict[str, int] = field(default_factory=dict)

    def add(self, why: str) -> None:
        self.reasons[why] = self.reasons.get(why, 0) + 1

    def summary(self) -> str:
        items = sorted(self.reasons.items(), key=lambda kv: (-kv[1], kv[0]))
        return "; ".join(f"{k} ({v}x)" for k, v in items)


def _densify(path: Sequence[Point], step: float) -> tuple[np.ndarray, list[int]]:
    """Points along the polyline ``path`` (m) at most ``step`` (m) apart, vertices
    included, and for each point the index of the polyline segment it lies on."""
    xs: list[np.ndarray] = [np.array([path[0][0]])]
    ys: list[np.ndarray] = [np.array([path[0][1]])]
    seg: list[int] = [0]
    for k in range(len(path) - 1):
        a, b = path[k], path[k + 1]
        n = max(1, math.ceil(math.hypot(b[0] - a[0], b[1] - a[1]) / step))
        f = np.arange(1, n + 1) / n  # m / n, as floats: the same values one by one
        xs.append(a[0] + f * (b[0] - a[0]))
        ys.append(a[1] + f * (b[1] - a[1]))
        seg.extend([k] * (n - 1))
        seg.append(k + 1)
    return np.stack([np.concatenate(xs), np.concatenate(ys)], axis=1), seg


def round_polyline(
    start: Point,
    heading: float,
    polyline: Sequence[Point],
    radius: float,
    direction: float,
) -> tuple[FlyablePath | None, str]:
    """Lines and arcs of ``radius`` (m) from the pose (``start``, ``heading`` rad) along
    ``polyline`` (m, its first vertex is ``start``): a start turn to the ``direction`` side
    (+1 left, -1 right), then every corner rounded by a tangent arc (see the module doc,
    step 3). Returns the path, or None and why not. No obstacle check here."""
    pts = [(float(x), float(y)) for x, y in polyline]
    if len(pts) < 2 or math.hypot(pts[-1][0] - start[0], pts[-1][1] - start[1]) <= TINY:
        return path_from([Line(start, start)]), ""
    pts = pts[1:]  # the waypoints after the start
    for _ in range(MAX_ROUNDING_STEPS):
        st = start_turn(start, heading, radius, direction, pts[0])
        if st is None:
            if len(pts) > 1:
                pts = pts[1:]  # aim past a waypoint inside the turning circle
                continue
            return None, "goal inside the turning circle"
        arc0, exit_p = st
        verts = distinct([exit_p, *pts])
        n = len(verts)
        if n < 2:
            return path_from([arc0]), ""
        theta = [0.0] + [turn_angle(verts[i - 1], verts[i], verts[i + 1]) for i in range(1, n - 1)]
        theta.append(0.0)
        if any(abs(t) > math.pi - 1e-6 for t in theta):
            return None, "a corner reverses the direction"
        tl = [radius * math.tan(0.5 * abs(t)) for t in theta]
        bad = next(
            (
                j
                for j in range(n - 1)
                if tl[j] + tl[j + 1]
                > math.hypot(verts[j + 1][0] - verts[j][0], verts[j + 1][1] - verts[j][1])
                * (1.0 + 1e-12)
                + 1e-9
            ),
            None,
        )
        if bad is None:
            return _assemble(start, arc0, verts, radius), ""
        nxt, why = next_waypoints(pts, verts, theta, bad)
        if nxt is None:
            return None, why
        pts = nxt
    return None, "rounding did not settle"


def _settled_reference(
    start: Point, heading: float, polyline: Sequence[Point], radius: float, direction: float
) -> tuple[Rounded | None, str]:
    """:func:`round_polyline`'s answer as the planner takes it (an assembled rounding)."""
    path, why = round_polyline(start, heading, polyline, radius, direction)
    return (None if path is None else Rounded.of(path)), why


def _assemble(start: Point, arc0: Arc, verts: list[Point], radius: float) -> FlyablePath:
    segs: list[Segment] = [arc0]
    cur = verts[0]
    for i in range(1, len(verts) - 1):
        ca = corner_arc(verts[i - 1], verts[i], verts[i + 1], radius)
        if ca is None:
            continue
        arc, _ = ca
        segs.append(Line(cur, arc.start))
        segs.append(arc)
        cur = arc.end
    segs.append(Line(cur, verts[-1]))
    return path_from(segs)


class FlyablePlanner:
    """Flyable paths (lines and arcs of radius >= ``turn_radius_m``) among ``obstacles``
    keeping ``margin_m`` (m) from every raw obstacle (see the module doc; ``margin``: its
    old name, deprecated).

    ``obstacles``: as for :class:`~uavfleet.planning.IntersectionPlanner` (polygons, a
    mapping id → polygon, or an :class:`~uavfleet.geometry.ObstacleMap`, whose raw polygons
    and margin are used). ``extras``: the extra inflation widths tried, in turn radii.
    ``check_error_m``: how far (m) the chords of the arc check may stray from the arcs
    (default ``0.002 R``, between 1 mm and 10 cm). ``exhaustive``: try every width and keep
    the shortest verified path (default); ``False`` stops at the first width, in the order
    of ``extras``, that gives one (faster, longer paths: see the benchmark).

    ``verifier_type``: the segment checks' class, the compiled :class:`Verifier` (the
    shapely reference, :class:`ShapelyVerifier`, gives the same verdicts, slower);
    ``quick_screen``: answer the routes at the extra widths that are plainly free (free
    endpoints, a free straight line) without the polyline planners (the same routes);
    ``fast_rounding``: round the corners with :func:`~uavfleet.planning._rounding.
    settle` (the same paths as :func:`round_polyline`, with less Python, each assembled
    only when its length estimate cannot rule it out against the best so far).
    """

    verifier_type: type[ShapelyVerifier] = Verifier
    quick_screen: bool = True  # answer plainly free straight routes without the planners
    fast_rounding: bool = True  # round corners with ``_rounding.settle`` (the same floats)
    ordered_checks: bool = True  # exhaustive: check the candidates shortest first (same pick)

    def __init__(
        self,
        obstacles: ObstaclesLike = (),
        margin_m: float = DEFAULT_MARGIN_M,
        turn_radius_m: float = 20.0,
        *,
        extras: Sequence[float] = DEFAULT_EXTRAS,
        check_error_m: float | None = None,
        exhaustive: bool = True,
        margin: float | None = None,
    ) -> None:
        margin_m = margin_keyword(margin_m, margin, type(self).__name__)
        if not (isinstance(turn_radius_m, int | float) and math.isfinite(turn_radius_m)):
            raise InputError(f"turn_radius_m: must be a finite number (m), got {turn_radius_m!r}")
        if turn_radius_m <= 0.0:
            raise InputError(f"turn_radius_m: must be positive (m), got {turn_radius_m}")
        base = as_obstacle_map(obstacles, margin_m)
        self.margin = base.margin
        self.radius = float(turn_radius_m)
        if not extras or any(not (math.isfinite(e) and e >= 0.0) for e in extras):
            raise InputError(f"extras: must be finite numbers >= 0 (turn radii), got {extras!r}")
        self.extras = tuple(dict.fromkeys(float(e) for e in extras))
        self.exhaustive = bool(exhaustive)
        self.check_error_m = (
            min(0.1, max(1e-3, 0.002 * self.radius)) if check_error_m is None else check_error_m
        )
        self._raw: dict[str, Polygon] = {oid: base.raw(oid) for oid in base.ids}
        self._planners: dict[float, IntersectionPlanner] = {}
        self._screens: dict[float, FreeScreen] = {}  # per width, rebuilt after map changes
        self._base = IntersectionPlanner(base)
        self._planners[0.0] = self._base
        self._verifier = self._make_verifier()

    @property
    def obstacle_map(self) -> ObstacleMap:
        """The map at the margin (the lower bound's)."""
        return self._base.obstacle_map

    def _make_verifier(self) -> ShapelyVerifier:
        return self.verifier_type(
            [self._raw[k] for k in sorted(self._raw)], self.margin, self.check_error_m
        )

    def _planner(self, extra: float) -> IntersectionPlanner:
        p = self._planners.get(extra)
        if p is None:
            p = IntersectionPlanner(dict(self._raw), margin_m=self.margin + extra * self.radius)
            self._planners[extra] = p
        return p

    def _screen(self, extra: float) -> FreeScreen:
        sc = self._screens.get(extra)
        if sc is None:
            m = self._planner(extra).obstacle_map
            sc = FreeScreen(m.local_polygons, m.origin, m.local_limit_m, m.tol)
            self._screens[extra] = sc
        return sc

    @property
    def verifier(self) -> ShapelyVerifier:
        return self._verifier

    def prepare(self) -> None:
        """Build now what a plan builds on first use: the polyline planner and the free
        screen of every width (a real-time caller does this before its clock starts, so
        that no decision waits for it; the plans are the same either way)."""
        for extra in (0.0, *self.extras):
            self._screen(extra)

    def add_obstacle(self, oid: str, polygon: PolygonLike) -> None:
        """Add (or replace) a raw obstacle; the next plan sees it."""
        poly = checked_polygon(polygon, f"obstacle {oid!r}")
        self._raw[oid] = poly
        for p in self._planners.values():
            p.add_obstacle(oid, poly)
        self._screens.clear()
        self._verifier = self._make_verifier()

    def remove_obstacle(self, oid: str) -> None:
        """Remove obstacle ``oid``."""
        if oid not in self._raw:
            raise InputError(f"obstacle {oid!r}: not on the map")
        del self._raw[oid]
        for p in self._planners.values():
            p.remove_obstacle(oid)
        self._screens.clear()
        self._verifier = self._make_verifier()

    def plan(self, start: Point, heading_rad: float, goal: Point) -> FlyableResult:
        """A flyable path from the pose (``start`` m, ``heading_rad`` rad CCW from east) to
        ``goal`` (m, any arrival heading): the shortest verified candidate."""
        t0 = time.perf_counter()
        s = as_point(start, "start")
        g = as_point(goal, "goal")
        if not (isinstance(heading_rad, int | float) and math.isfinite(heading_rad)):
            raise InputError(f"heading_rad: must be a finite number (rad), got {heading_rad!r}")
        h = float(heading_rad)
        v = self._verifier

        def done(status: FlyableStatus, **kw: object) -> FlyableResult:
            return FlyableResult(status, elapsed_s=time.perf_counter() - t0, **kw)  # type: ignore[arg-type]

        if not v.point_clear(s):
            return done(FlyableStatus.INVALID_START, reason="start closer than the margin")
        if not v.point_clear(g):
            return done(FlyableStatus.INVALID_GOAL, reason="goal closer than the margin")
        lb_res = self._base_plan(s, g)
        lower = lb_res.length if lb_res.ok else math.inf
        if lb_res.status is PlanStatus.NO_PATH:
            return done(
                FlyableStatus.NO_PATH,
                lower_bound=lower,
                reason="no polyline path keeps the margin (the goal is in another free region)",
            )
        if lb_res.status in (PlanStatus.INVALID_START, PlanStatus.INVALID_GOAL):
            # outside the exact margin but inside its polygonal approximation (round joins
            # drawn a little wide, under 2.5 % of the margin)
            which = "start" if lb_res.status is PlanStatus.INVALID_START else "goal"
            return done(
                FlyableStatus(lb_res.status.value),
                reason=f"{which} inside the polygonal approximation of the margin",
            )
        rounding = settle if self.fast_rounding else _settled_reference
        ordered = self.ordered_checks and self.exhaustive
        failures = _Failures()
        count = 0
        best: _Candidate | None = None
        for run_out in (0.0, *RUN_OUTS):
            prefix: list[Line] = []
            s1 = s
            if run_out > 0.0:
                s1 = (
                    s[0] + run_out * self.radius * math.cos(h),
                    s[1] + run_out * self.radius * math.sin(h),
                )
                pre = Line(s, s1)
                if not v.segment_clear(pre):
                    failures.add(f"run-out {run_out:g}R blocked")
                    continue
                prefix = [pre]
            base = lb_res.path if run_out == 0.0 else self._base_plan(s1, g).path
            if not base:
                failures.add(f"no polyline after run-out {run_out:g}R")
                continue
            # widths often give the same route (the straight line, say): its candidates and
            # their checks are then the ones already made, so they are reused (same outcome)
            rounded: dict[tuple[tuple[Point, ...], float], tuple[Rounded | None, str]] = {}
            samples: list[tuple[np.ndarray, list[int]]] = []  # ``base`` densified, once
            verdicts: dict[int, int | None] = {}  # id of a path kept in ``rounded``
            pending: list[tuple[Rounded, float, float]] = []  # with ``ordered``, in order
            for extra in self.extras:
                poly = self._polyline(extra, s1, g, base, failures, samples)
                if poly is None:
                    continue
                for direction in (1.0, -1.0):
                    hit = rounded.get((poly, direction))
                    if hit is None:
                        cand, why = rounding(s1, h, poly, self.radius, direction)
                        if cand is not None and prefix:
                            cand = cand.with_prefix(prefix[0])
                        hit = rounded[(poly, direction)] = (cand, why)
                    cand, why = hit
                    if cand is None:
                        failures.add(why)
                        continue
                    count += 1
                    if ordered:
                        pending.append((cand, extra, direction))
                        continue
                    # a candidate surely not shorter than the best is not even assembled
                    if best is not None and cand.surely_not_shorter(best.path.length):
                        continue
                    path = cand.path()
                    if best is not None and path.length >= best.path.length:
                        continue
                    got = self._verified(path, extra, direction, run_out, verdicts, failures)
                    if got is not None:
                        best = got
                if best is not None and not self.exhaustive:
                    break
            if ordered:
                best = self._shortest_clear(pending, run_out, failures)
            if best is not None:
                break
        if best is None:
            return done(
                FlyableStatus.CANNOT_ROUND,
                lower_bound=lower,
                reason=failures.summary() or "no candidate",
                candidates=count,
            )
        return done(
            FlyableStatus.FOUND,
            path=best.path,
            length=best.path.length,
            lower_bound=lower,
            measure=v,
            variant=best.variant,
            candidates=count,
        )

    def _shortest_clear(
        self,
        pending: list[tuple[Rounded, float, float]],
        run_out: float,
        failures: _Failures,
    ) -> _Candidate | None:
        """The candidate the exhaustive loop keeps (the first, in ``pending``'s order, of
        the shortest that verify), checking them from the shortest estimate up: a
        candidate whose length cannot beat the best so far is neither assembled nor
        checked, so fewer are than in order; failures are noted as that loop notes them
        (every candidate is checked when none verifies)."""
        order = sorted(
            range(len(pending)), key=lambda i: pending[i][0].estimate - pending[i][0].slack
        )
        best: _Candidate | None = None
        best_at = -1
        verdicts: dict[int, int | None] = {}
        for i in order:
            cand, extra, direction = pending[i]
            if best is not None and cand.estimate - cand.slack > best.path.length:
                break  # this one and every one after it is longer than the best
            path = cand.path()
            if best is not None and (
                path.length > best.path.length or (path.length == best.path.length and i > best_at)
            ):
                continue
            got = self._verified(path, extra, direction, run_out, verdicts, failures)
            if got is not None:
                best, best_at = got, i
        return best

    def _verified(
        self,
        path: FlyablePath,
        extra: float,
        direction: float,
        run_out: float,
        verdicts: dict[int, int | None],
        failures: _Failures,
    ) -> _Candidate | None:
        """``path`` named by its width, start turn and run-out if the verifier clears it
        (its verdict kept in ``verdicts`` by the path's identity, for a route rounded at
        several widths); None, with the failure noted, if a segment cuts the margin."""
        blocked = verdicts.get(id(path), -1)
        if blocked == -1:
            blocked = verdicts[id(path)] = self._verifier.first_blocked(path)
        if blocked is not None:
            kind = "arc" if isinstance(path.segments[blocked], Arc) else "line"
            failures.add(f"an {kind} cuts the margin")
            return None
        side = "left" if direction > 0 else "right"
        name = f"extra {extra:g}R, start turn {side}"
        if run_out > 0.0:
            name += f", run-out {run_out:g}R"
        return _Candidate(path, name)

    def _base_plan(self, s: Point, g: Point) -> PlanResult:
        """The polyline planner's answer at the margin, without asking it where the
        straight line is plainly free (what it returns then: the line, its length taken
        in its local frame), nor testing endpoints the screen calls free."""
        if not self.quick_screen:
            return self._base.plan(s, g)
        state_s, state_g, line = self._screen(0.0).route(s, g)
        if line == 1:
            m = self._base.obstacle_map
            local = (m.to_local(s, "start"), m.to_local(g, "goal"))
            return PlanResult(PlanStatus.EXACT, (s, g), polyline_length(local))
        # endpoints the screen calls free are free for the planner's own test too, and a
        # line it finds blocked is blocked for the planner's
        return self._base.plan(
            s, g, ends_free=state_s == 1 and state_g == 1, line_blocked=line == 0
        )

    def _polyline(
        self,
        extra: float,
        s: Point,
        g: Point,
        base: tuple[Point, ...],
        failures: _Failures,
        samples: list[tuple[np.ndarray, list[int]]] | None = None,
    ) -> tuple[Point, ...] | None:
        """The route at width ``extra`` (turn radii): the shortest polyline among the
        obstacles inflated by ``margin + extra R``; where the start or the goal lies inside
        that inflation (closer than ``margin + extra R`` to an obstacle), the route follows
        the exact polyline at the margin (``base``) from the start until it first leaves
        the wider inflation, and likewise into the goal. ``samples``: where the caller
        keeps ``base``'s samples across widths (filled on first use)."""
        if extra == 0.0:
            return base
        planner = self._planner(extra)
        index = planner.obstacle_map.index
        # what the planner's own tests would say, sooner where the answer is plain: free
        # endpoints, and a free straight line, which the planner returns as it is
        screen = self._screen(extra) if self.quick_screen else None

        # the screen's states of both endpoints and of the line, in one call
        state_s, state_g, line = screen.route(s, g) if screen is not None else (-1, -1, -1)

        def point_free(p: Point, state: int) -> bool:
            return index.is_free(p) if state < 0 else state == 1

        if point_free(s, state_s) and point_free(g, state_g):
            if line == 1:
                return (s, g)
            # a line the screen finds blocked is not tested again by the planner
            r = planner.plan(s, g, ends_free=screen is not None, line_blocked=line == 0)
            if r.ok:
                return r.path
            failures.add(f"no polyline at extra {extra:g}R ({r.status.value})")
            return None
        if samples is None:
            samples = []
        if not samples:  # the same samples at every width: made once per ``base``
            samples.append(_densify(base, 0.25 * self.radius))
        pts, seg = samples[0]
        if screen is not None:  # the index only where the screen cannot tell
            states = screen.states(pts)
            free = states == 1
            unsure = states < 0
            if unsure.any():
                free[unsure] = index.are_free(pts[unsure])
        else:
            free = index.are_free(pts)
        if free.all() or not free.any():
            return None  # the same route as at the margin (or none): nothing new
        i = int(np.argmax(free))  # first free sample from the start
        j = len(free) - 1 - int(np.argmax(free[::-1]))  # first free sample from the goal
        if i >= j:
            return None
        a, b = (float(pts[i, 0]), float(pts[i, 1])), (float(pts[j, 0]), float(pts[j, 1]))
        mid: tuple[Point, ...] = ()
        # a plainly free line between the samples is the planner's answer (its ends)
        if screen is None or not screen.clearly_free(a, b):
            blocked = screen is not None and screen.clearly_blocked(a, b)
            # the samples are free, as found above
            r = planner.plan(a, b, ends_free=screen is not None, line_blocked=blocked)
            if not r.ok:
                failures.add(f"no polyline at extra {extra:g}R ({r.status.value})")
                return None
            mid = r.path[1:-1]
        head = [*base[: seg[i] + 1], a]
        tail = [b, *base[seg[j] + 1 :]]
        out: list[Point] = []
        for q in [*head, *mid, *tail]:
            if not out or math.hypot(q[0] - out[-1][0], q[1] - out[-1][1]) > TINY:
                out.append(q)
        return tuple(out)

    def plan_for(
        self, spec: UAVSpec, position: Point, heading_rad: float, goal: Point
    ) -> FlyableResult:
        """:meth:`plan` for a vehicle (the same query; ``spec`` only checks the radius:
        a vehicle whose minimum turn radius exceeds this planner's is refused)."""
        if spec.min_turn_radius_m > self.radius * (1.0 + 1e-9):
            raise InputError(
                f"uavs[{spec.id!r}]: minimum turn radius {spec.min_turn_radius_m:.3g} m exceeds "
                f"the planner's {self.radius:.3g} m"
            )
        return self.plan(position, heading_rad, goal)
