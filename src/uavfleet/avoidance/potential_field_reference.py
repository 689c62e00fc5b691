"""Potential-field collision avoidance over candidate paths (paper §5, Eqs. 5-7): the plain
numpy reference implementation.

This is the oracle the compiled :class:`uavfleet.avoidance.potential_field.PotentialFieldAvoider`
(the registered ``potential_field`` avoider) is tested against: every decision of the fast
one must equal this one's (same candidate, same command). It is kept readable rather than
fast (0.4-1.3 ms per decision in crowds) and is used only by tests and benchmarks. One
module on purpose: the algorithm is one decision whose terms share the candidate arrays;
split, the equations below would be scattered over files.

Frame and units: local east-north plane, metres, seconds, m/s, radians (CCW from east).

Each tick, for one UAV (:meth:`ReferencePotentialFieldAvoider.command`):

1. **Candidates.** A fixed-wing flies ``config.candidates`` constant turn rates spread evenly
   over ``[-max, +max]`` (always including 0); a multirotor flies ``config.candidates``
   target headings around the circle at three speeds (full, half, hover). The nominal
   command (plain guidance: ``Situation.nominal``, else the heading controller toward the
   waypoint) is always a candidate too. Each candidate is integrated with the vehicle
   kinematics (:mod:`uavfleet.vehicles.kinematics`, exact arcs, all candidates × samples in
   one closed-form evaluation; a fixed-wing's spread of turn rates is computed once in the
   body frame and rotated to the current pose) over the horizon
   ``T = max(config.horizon_s, T_turn)``, where for a fixed-wing ``T_turn = 1.25 / w_max +
   margin / v`` (a fixed-wing cannot stop: it must see an obstacle at least a turn radius
   plus the margin ahead to still turn away), sampled every ``dt`` (at most 40 samples).
2. **Score** (lowest wins), all candidates × samples × obstacles × edges at once in numpy:

   * Eq. 6, waypoint attraction ``J_wp = 1 - exp(-d_c / d_0)``, ``d_0`` the distance from
     the UAV to the waypoint now and ``d_c`` the candidate's closest approach to it within
     the horizon. Without a waypoint the nominal candidate's end point is the target.
   * Eq. 7 for every obstacle or threat the planner does not know, and within
     ``influence_m``: ``J_i = (0.5 cos θ + 0.5 + C_obstacle) · g(|n_i|)``, with ``n_i`` the
     vector from the candidate to the nearest boundary point of the polygon (as drawn), taken
     at the candidate's closest approach, ``θ`` the angle between ``n_i`` and the candidate's
     velocity there *relative to the object's velocity* (moving threats), and ``g`` the decay
     ``(exp(-d/λ) - exp(-R/λ)) / (1 - exp(-R/λ))`` of the clearance beyond the margin
     ``d = max(|n_i| - margin, 0)``, ``R = influence_m``, ``λ = R / 5`` (0 beyond ``R``;
     ``R / 3`` kept vehicles 8-29 m apart where 2 m were required).
   * The same form for each other UAV, predicted forward at constant velocity: ``n`` from
     the candidate to the neighbour at the time of closest approach, the relative velocity
     in θ, the clearance beyond ``separation_m``; weight ``w_uav``.
   * A hard penalty (``1e3`` plus depth and earliness of the violation) for a candidate
     whose samples come closer than ``margin_m`` to any obstacle (known or not; moving ones
     at their predicted position) or than ``separation_m`` to another UAV's predicted path.
   * A progress term when another UAV or an unknown obstacle is in play (any neighbour or
     Eq. 7 term is non-zero): ``0.3 · (1 - (d_0 - d_c) / min(reach, d_0))`` (clipped to
     ``[0, 2]``; ``reach`` = top speed × horizon): 0 for a candidate that closes in on the
     waypoint as fast as the vehicle can, 0.3 for hovering or flying sideways, more for
     backing away. Eq. 6 alone is scaled by ``d_0`` and is nearly flat far from the
     waypoint, so repulsion used to win every trade: multirotors hovered or were herded
     away in crowds (deadlocks).
   * A deliberate right-of-way rule in the same situations: a bias of ``0.05`` per unit of
     leftward motion, so exactly symmetric geometries (head-on pairs, rings, a hovering
     multirotor facing the middle of an obstacle) resolve by everybody keeping right, as in
     the rules of the air, instead of by argmin index order or rounding noise. For a
     fixed-wing the lean is ``ω / ω_max``; for a multirotor it is the candidate's end-point
     displacement across the direction to the waypoint, over ``reach``: hovering is neutral
     and only actually moving right is favoured (a heading change while hovering used to
     earn the bias, so hovering in place beat stepping aside). With the progress term, a
     packed multirotor steps aside to its right instead of waiting; rings turn into a
     roundabout. Neither term needs state: the same situation, the same choice.
3. **Act.** The best candidate's first command is returned (its samples in ``preview``).
   **Ties** are broken explicitly, the same way everywhere a minimum is taken (best
   candidate, time of closest approach, nearest edge): the first index whose value is within
   ``TIE_TOL · max(1, |min|)`` of the minimum (:func:`first_min`). Exactly symmetric
   candidates (mirror images, hovering in different headings) then resolve by index order
   and not by rounding noise, so any implementation that computes the same terms to
   rounding makes the same choice.
   When nothing is in range (no term active and the nominal candidate is free), the nominal
   command is returned unchanged: the avoider intervenes only when something is near.
   **Quiet short cut**: objects are first screened with exact bounds (a candidate stays
   within ``reach`` of the UAV, an object moves at most ``|v| T``; obstacles by their
   bounding box): when no other UAV and no unknown obstacle can matter, only the nominal
   path is rolled out and checked against the margin of the known obstacles near it, and
   the rest is skipped. The decision is the same as with full scoring (tested).

Speed: no shapely call in the hot path. Each polygon's edges become flat arrays once
(cached on the avoider by polygon identity, holding the polygon) and the signed clearance of
all samples to all edges is one numpy evaluation (even-odd crossings for inside).

Corrections to the printed equations, and why:

* Eq. 6 prints ``1 - exp(+d_{t+Δt} / d_t)``: that cost *decreases* as the candidate ends
  farther from the waypoint, so minimising it would fly away. The text wants attraction:
  the cost must grow with the remaining distance relative to now, hence ``exp(-ratio)``.
  The candidate's closest approach within the horizon is used for ``d_{t+Δt}``, since a
  fixed-wing that flies through a waypoint and past it has reached it (the follower moves
  on); the end point alone made curving away early look better near a waypoint.
* Eq. 7 prints ``θ = acos(n·v / |n||v|) - π``: with the ``- π``, ``cos θ = -cos(angle)`` and
  the cost would be largest when flying *away* from the object, the opposite of the text
  ("if the angle ... is close to zero, i.e. the vehicle approaches the object, the cost
  grows"). Dropped: ``θ`` is the plain angle between ``n`` (pointing from the UAV to the
  object) and the velocity.
* Eq. 7 prints ``exp(-|n| / |x_t - x_obstacle|)``: a ratio of the future to the present
  distance is scale-free, so an obstacle 1 km away repels as strongly as one 1 m away.
  The text wants repulsion that decays with distance and acts on objects "in range":
  the exponent uses a fixed length ``λ`` (from ``influence_m``) and the clearance beyond
  the margin, tapered to exactly 0 at ``influence_m``.
* Known obstacles (``ObstacleView.known``) only get the hard margin check: the planner's
  path already hugs their inflated boundary, and their repulsion would push the vehicle
  off the planned path. Pop-ups and threats the planner does not know get the full Eq. 7.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
from shapely.geometry import Polygon

from uavfleet.avoidance.base import ObstacleView, Situation
from uavfleet.vehicles.guidance import heading_command
from uavfleet.vehicles.kinematics import (
    arc_samples,
    heading_profiles,
    integrate_profiles,
    rate_profiles,
)
from uavfleet.world import Command, UAVState, VehicleKind

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.intp]

HARD_PENALTY = 1e3
RIGHT_OF_WAY_BIAS = 0.05
# The hard separation test keeps this fraction beyond ``separation_m`` (constant-velocity
# predictions of turning neighbours are off by up to a few percent over the horizon).
SEPARATION_BUFFER = 0.1
PROGRESS_WEIGHT = 0.3
DECAY_FRACTION = 0.2
MAX_SAMPLES = 40
_FAR = 1e12
_CACHE_SIZE = 4096
TIE_TOL = 1e-12
"""Values within ``TIE_TOL · max(1, |min|)`` of a minimum tie; the first index wins."""


@dataclass(frozen=True)
class Scores:
    """Per-candidate cost terms of the last full decision (for tests and plots)."""

    attraction: FloatArray
    progress: FloatArray
    obstacle: FloatArray
    uav: FloatArray
    hard: FloatArray
    bias: FloatArray

    @property
    def total(self) -> FloatArray:
        return np.asarray(
            self.attraction + self.progress + self.obstacle + self.uav + self.hard + self.bias
        )


@dataclass(frozen=True)
class _Edges:
    """One polygon's boundary edges (exterior and holes) as flat arrays (m): starts
    ``(ax, ay)``, directions ``(dx, dy)``, ``1 / |d|^2``, ``dx / dy`` (0 for horizontal
    edges) and the bounding box."""

    ax: FloatArray
    ay: FloatArray
    dx: FloatArray
    dy: FloatArray
    inv_ll: FloatArray
    slope: FloatArray
    bounds: tuple[float, float, float, float]

    @classmethod
    def of(cls, poly: Polygon) -> _Edges:
        rings = [np.asarray(poly.exterior.coords, dtype=np.float64)]
        rings += [np.asarray(r.coords, dtype=np.float64) for r in poly.interiors]
        segs = [np.stack([r[:-1], r[1:]], axis=1) for r in rings if len(r) > 1]
        e = np.concatenate(segs, axis=0) if segs else np.full((1, 2, 2), _FAR)
        a, b = e[:, 0], e[:, 1]
        d = b - a
        ll = np.maximum(d[:, 0] ** 2 + d[:, 1] ** 2, 1e-300)
        flat = d[:, 1] == 0.0
        slope = np.where(flat, 0.0, d[:, 0] / np.where(flat, 1.0, d[:, 1]))
        x0, y0, x1, y1 = poly.bounds if not poly.is_empty else (_FAR, _FAR, _FAR, _FAR)
        return cls(
            a[:, 0].copy(),
            a[:, 1].copy(),
            d[:, 0].copy(),
            d[:, 1].copy(),
            1.0 / ll,
            slope,
            (float(x0), float(y0), float(x1), float(y1)),
        )

    def box_distance(self, x: float, y: float) -> float:
        """Distance (m) from ``(x, y)`` to the bounding box: a lower bound of the distance
        to the polygon."""
        x0, y0, x1, y1 = self.bounds
        ddx = max(x0 - x, 0.0, x - x1)
        ddy = max(y0 - y, 0.0, y - y1)
        return math.hypot(ddx, ddy)


@dataclass(frozen=True)
class _EdgeSet:
    """Several obstacles' edges concatenated; ``starts[o]`` indexes obstacle ``o``'s first
    edge; ``vx, vy`` per edge (the obstacle's velocity, m/s)."""

    ax: FloatArray
    ay: FloatArray
    dx: FloatArray
    dy: FloatArray
    inv_ll: FloatArray
    slope: FloatArray
    vx: FloatArray
    vy: FloatArray
    starts: IntArray
    moving: bool

    @classmethod
    def of(cls, edges: Sequence[_Edges], velocities: Sequence[tuple[float, float]]) -> _EdgeSet:
        lens = [len(e.ax) for e in edges]
        starts = np.concatenate([[0], np.cumsum(lens)[:-1]]).astype(np.intp)
        vx = np.repeat([v[0] for v in velocities], lens).astype(np.float64)
        vy = np.repeat([v[1] for v in velocities], lens).astype(np.float64)
        return cls(
            np.concatenate([e.ax for e in edges]),
            np.concatenate([e.ay for e in edges]),
            np.concatenate([e.dx for e in edges]),
            np.concatenate([e.dy for e in edges]),
            np.concatenate([e.inv_ll for e in edges]),
            np.concatenate([e.slope for e in edges]),
            vx,
            vy,
            starts,
            any(v != (0.0, 0.0) for v in velocities),
        )

    def signed_clearance(self, x: FloatArray, y: FloatArray, t: FloatArray) -> FloatArray:
        """Signed distance (m, negative inside, even-odd rule) from every sample ``(C, K)``
        at times ``t`` ``(K,)`` to every obstacle's boundary, moving obstacles at their
        predicted position: ``(C, K, O)``."""
        if self.moving:
            ax = self.ax + t[:, None] * self.vx
            ay = self.ay + t[:, None] * self.vy
        else:
            ax, ay = self.ax, self.ay
        qax = x[..., None] - ax
        qay = y[..., None] - ay
        u = (qax * self.dx + qay * self.dy) * self.inv_ll
        np.clip(u, 0.0, 1.0, out=u)
        ex = u * self.dx
        ex -= qax
        ey = u * self.dy
        ey -= qay
        ex *= ex
        ey *= ey
        ex += ey
        d2 = np.minimum.reduceat(ex, self.starts, axis=-1)
        cross = ((qay < 0.0) != (qay < self.dy)) & (qax < qay * self.slope)
        odd = np.add.reduceat(cross, self.starts, axis=-1, dtype=np.intp) & 1
        sd = np.sqrt(d2)
        return np.asarray(np.where(odd == 1, -sd, sd), dtype=np.float64)


def first_min(v: FloatArray, axis: int = -1) -> IntArray:
    """Index of the first value along ``axis`` within ``TIE_TOL · max(1, |min|)`` of the
    minimum: ``argmin`` with explicit, reproducible tie-breaking."""
    m = np.min(v, axis=axis, keepdims=True)
    near = v <= m + TIE_TOL * np.maximum(1.0, np.abs(m))
    return np.asarray(np.argmax(near, axis=axis), dtype=np.intp)


def _decay(d: FloatArray, r: float) -> FloatArray:
    lam = r * DECAY_FRACTION
    floor = math.exp(-r / lam)
    g = (np.exp(-d / lam) - floor) / (1.0 - floor)
    return np.asarray(np.where(d < r, np.maximum(g, 0.0), 0.0), dtype=np.float64)


def _rings(poly: Polygon) -> list[FloatArray]:
    rings = [np.asarray(poly.exterior.coords, dtype=np.float64)]
    rings += [np.asarray(r.coords, dtype=np.float64) for r in poly.interiors]
    return rings


def _edge_table(obstacles: Sequence[ObstacleView]) -> tuple[FloatArray, FloatArray]:
    """Edges padded to one table: starts and ends ``(O, E_max, 2)``; padding edges are
    degenerate points far away (never nearest, never crossed). (For
    :func:`signed_clearance`, the plain reference the fast path is tested against.)"""
    per = []
    for o in obstacles:
        segs = [np.stack([r[:-1], r[1:]], axis=1) for r in _rings(o.polygon) if len(r) > 1]
        per.append(np.concatenate(segs, axis=0) if segs else np.zeros((0, 2, 2)))
    e_max = max((len(p) for p in per), default=0)
    table = np.full((len(obstacles), max(e_max, 1), 2, 2), _FAR)
    for i, p in enumerate(per):
        table[i, : len(p)] = p
    return table[:, :, 0, :], table[:, :, 1, :]


def signed_clearance(
    points: FloatArray, a: FloatArray, b: FloatArray
) -> tuple[FloatArray, FloatArray]:
    """Signed distance (m) from every point to every polygon boundary and the vector from
    the point to the nearest boundary point (plain reference implementation).

    ``points``: ``(..., O, 2)`` (each point already shifted into obstacle ``o``'s frame);
    ``a``, ``b``: edge tables ``(O, E, 2)``. Returns ``(sd (..., O), n (..., O, 2))`` with
    ``sd < 0`` inside (even-odd rule, so holes count as outside)."""
    q = points[..., None, :]  # (..., O, 1, 2)
    ab = b - a  # (O, E, 2)
    ll = np.maximum(np.sum(ab * ab, axis=-1), 1e-300)
    aq = q - a
    u = np.clip(np.sum(aq * ab, axis=-1) / ll, 0.0, 1.0)
    near = a + u[..., None] * ab  # (..., O, E, 2)
    diff = near - q
    dist = np.hypot(diff[..., 0], diff[..., 1])
    k = first_min(dist, axis=-1)
    dmin = np.take_along_axis(dist, k[..., None], axis=-1)[..., 0]
    n = np.take_along_axis(diff, k[..., None, None], axis=-2)[..., 0, :]
    qx, qy = q[..., 0], q[..., 1]
    ay, by = a[..., 1], b[..., 1]
    straddle = (ay > qy) != (by > qy)
    with np.errstate(divide="ignore", invalid="ignore"):
        x_cross = a[..., 0] + (qy - ay) * (b[..., 0] - a[..., 0]) / (by - ay)
    crossings = np.sum(straddle & (qx < x_cross), axis=-1)
    inside = (crossings % 2) == 1
    return np.where(inside, -dmin, dmin), n


def _nearest_vector(e: _Edges, x: FloatArray, y: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Vector (m) from each point ``(N,)`` to the nearest point of ``e``'s boundary."""
    qax = x[:, None] - e.ax
    qay = y[:, None] - e.ay
    u = np.clip((qax * e.dx + qay * e.dy) * e.inv_ll, 0.0, 1.0)
    ex = u * e.dx - qax
    ey = u * e.dy - qay
    k = first_min(ex * ex + ey * ey, axis=1)
    r = np.arange(len(x))
    return ex[r, k], ey[r, k]


@dataclass
class _Candidates:
    turn: FloatArray  # first-tick turn-rate command (rad/s)
    speed: FloatArray  # speed command (m/s)
    lean: FloatArray  # signed sideways motion in [-1, 1] (positive = left), right-of-way rule
    x: FloatArray  # (C, K+1) m
    y: FloatArray
    cos: FloatArray  # (C, K+1) heading cosine / sine
    sin: FloatArray
    spd: FloatArray  # (C, K+1) m/s


class ReferencePotentialFieldAvoider:
    """The paper's potential field over candidate paths (see the module doc), in plain numpy.

    Decisions are pure: the same :class:`Situation` always gives the same :class:`Command`.
    The instance keeps a bounded cache of obstacle edge arrays (keyed by polygon identity,
    holding the polygon so the key cannot be reused) and ``last_scores``, the cost terms of
    the most recent full decision (``None`` when the last call took the quiet short cut);
    neither ever influences a decision."""

    def __init__(self, *, shortcut: bool = True) -> None:
        self.shortcut = shortcut
        """Take the quiet short cut (only the nominal path is checked when no other UAV and
        no unknown obstacle is in range). ``False`` scores every candidate every time: same
        decisions, slower (the tests compare the two)."""
        self.last_scores: Scores | None = None
        self._edges: dict[int, tuple[Polygon, _Edges]] = {}
        self._sets: dict[tuple[int, ...], tuple[tuple[_Edges, ...], _EdgeSet]] = {}
        self._arcs: dict[tuple[float, ...], tuple[FloatArray, ...]] = {}

    def _edges_of(self, poly: Polygon) -> _Edges:
        hit = self._edges.get(id(poly))
        if hit is not None and hit[0] is poly:
            return hit[1]
        e = _Edges.of(poly)
        if len(self._edges) >= _CACHE_SIZE:
            self._edges.pop(next(iter(self._edges)))
        self._edges[id(poly)] = (poly, e)
        return e

    def _edge_set(self, group: Sequence[tuple[_Edges, tuple[float, float]]]) -> _EdgeSet:
        key = tuple(id(e) for e, _ in group) + tuple(v for _, vo in group for v in vo)
        hit = self._sets.get(key)  # type: ignore[arg-type]
        edges = tuple(e for e, _ in group)
        if hit is not None and all(a is b for a, b in zip(hit[0], edges, strict=True)):
            return hit[1]
        es = _EdgeSet.of(edges, [vo for _, vo in group])
        if len(self._sets) >= _CACHE_SIZE:
            self._sets.pop(next(iter(self._sets)))
        self._sets[key] = (edges, es)  # type: ignore[index]
        return es

    def _spread_arcs(
        self, speed: float, wmax: float, dt: float, k: int, n: int
    ) -> tuple[FloatArray, ...]:
        """Body-frame arcs (start at the origin heading east) of the ``n`` spread turn rates:
        the same for every call with the same vehicle and horizon, rotated per call."""
        key = (speed, wmax, dt, float(k), float(n))
        hit = self._arcs.get(key)
        if hit is None:
            turns = np.linspace(-wmax, wmax, n)
            t = np.arange(k + 1, dtype=np.float64) * dt
            hit = (turns, *arc_samples((0.0, 0.0), 0.0, speed, turns, t))
            if len(self._arcs) >= 64:
                self._arcs.pop(next(iter(self._arcs)))
            self._arcs[key] = hit
        return hit

    # -- candidates ---------------------------------------------------------------------
    def _nominal(self, sit: Situation) -> Command:
        if sit.nominal is not None:
            return sit.nominal
        spec = sit.spec
        if sit.waypoint is not None:
            return heading_command(spec, sit.state, sit.waypoint)
        if spec.kind is VehicleKind.MULTIROTOR:
            return Command(0.0, 0.0)
        return Command(0.0, spec.speed_mps)

    def _horizon(self, sit: Situation) -> tuple[float, int]:
        spec = sit.spec
        t = sit.config.horizon_s
        if spec.kind is VehicleKind.FIXED_WING:
            t = max(t, 1.25 / spec.max_turn_rate_rad_s + sit.margin_m / spec.speed_mps)
        t = max(t, sit.dt_s)
        steps = max(1, math.ceil(t / sit.dt_s - 1e-9))
        if steps > MAX_SAMPLES:
            steps = MAX_SAMPLES
        return t / steps, steps

    def _candidates(
        self, sit: Situation, nominal: Command, dt: float, k: int, ref: tuple[float, float]
    ) -> _Candidates:
        spec, st = sit.spec, sit.state
        wmax = spec.max_turn_rate_rad_s
        n = max(3, sit.config.candidates)
        n += 1 - n % 2  # odd: 0 is a candidate
        if spec.kind is VehicleKind.FIXED_WING:
            w0 = min(max(nominal.turn_rate_rad_s, -wmax), wmax)
            v0 = spec.speed_mps
            nx, ny, nc, ns = _nominal_arc(st, v0, w0, dt, k)
            spread, bx, by, bc, bs = self._spread_arcs(v0, wmax, dt, k, n)
            c0, s0 = math.cos(st.heading_rad), math.sin(st.heading_rad)
            px, py = st.position
            x = np.concatenate([nx, px + c0 * bx - s0 * by])
            y = np.concatenate([ny, py + s0 * bx + c0 * by])
            ch = np.concatenate([nc, c0 * bc - s0 * bs])
            sh = np.concatenate([ns, s0 * bc + c0 * bs])
            turns = np.concatenate([[w0], spread])
            speeds = np.full(len(turns), v0)
            return _Candidates(turns, speeds, turns / wmax, x, y, ch, sh, np.full(x.shape, v0))
        # multirotor: target headings x speeds, plus the nominal command as flown
        offsets = np.linspace(-math.pi, math.pi, n + 1)[:-1]
        offsets = offsets[np.argsort(np.abs(offsets), kind="stable")]
        levels = np.array([1.0, 0.5, 0.0]) * spec.speed_mps
        off = np.repeat(offsets, len(levels))
        sp = np.tile(levels, len(offsets))
        hn, vn = rate_profiles(
            spec, st, np.array([nominal.turn_rate_rad_s]), np.array([nominal.speed_mps]), dt, k
        )
        hh, vh = heading_profiles(spec, st, off, sp, dt, k)
        h = np.concatenate([hn, hh])
        v = np.concatenate([vn, vh])
        x, y, ch, sh = integrate_profiles(st, h, v, dt)
        # sideways motion of the end point relative to the reference direction, so that a
        # hover (no motion) is neutral and only actually moving right is favoured
        reach = max(spec.speed_mps * dt * k, 1e-9)
        side = ref[0] * (y[:, -1] - st.position[1]) - ref[1] * (x[:, -1] - st.position[0])
        return _Candidates(
            turn=np.concatenate([[nominal.turn_rate_rad_s], np.clip(off / sit.dt_s, -wmax, wmax)]),
            speed=np.concatenate([[nominal.speed_mps], sp]),
            lean=np.clip(side / reach, -1.0, 1.0),
            x=x,
            y=y,
            cos=ch,
            sin=sh,
            spd=v,
        )

    # -- the decision -------------------------------------------------------------------
    def command(self, situation: Situation) -> Command:
        sit = situation
        cfg = sit.config
        spec, st = sit.spec, sit.state
        nominal = self._nominal(sit)
        dt, k = self._horizon(sit)
        horizon = dt * k
        reach = spec.speed_mps * horizon
        r_inf = cfg.influence_m
        px, py = st.position

        # What can matter at all (exact bounds: anything dropped contributes exactly 0).
        # A candidate stays within ``reach`` of the UAV, an object moves at most |v| T.
        known: list[tuple[_Edges, tuple[float, float]]] = []
        unknown: list[tuple[_Edges, tuple[float, float]]] = []
        for o in sit.obstacles:
            slack = reach + math.hypot(*o.velocity) * horizon + sit.margin_m
            e = self._edges_of(o.polygon)
            lb = e.box_distance(px, py)
            if not o.known and lb <= slack + r_inf:
                unknown.append((e, o.velocity))
            elif o.known and lb <= slack:
                known.append((e, o.velocity))
        nbs = [
            nb
            for nb in sit.neighbours
            if math.dist(nb.position, st.position)
            <= reach + math.hypot(*nb.velocity) * horizon + r_inf + sit.separation_m
        ]
        t = np.arange(1, k + 1, dtype=np.float64) * dt

        if self.shortcut and not nbs and not unknown:
            # quiet unless the nominal path itself breaks the margin of a known obstacle
            if spec.kind is VehicleKind.FIXED_WING:
                w0 = min(
                    max(nominal.turn_rate_rad_s, -spec.max_turn_rate_rad_s),
                    spec.max_turn_rate_rad_s,
                )
                x, y, _, _ = _nominal_arc(st, spec.speed_mps, w0, dt, k)
            else:
                h, v = rate_profiles(
                    spec,
                    st,
                    np.array([nominal.turn_rate_rad_s]),
                    np.array([nominal.speed_mps]),
                    dt,
                    k,
                )
                x, y, _, _ = integrate_profiles(st, h, v, dt)
            free = True
            if known:
                sd = self._edge_set(known).signed_clearance(x[:, 1:], y[:, 1:], t)
                free = not bool((sd < sit.margin_m).any())
            if free:
                self.last_scores = None
                return Command(nominal.turn_rate_rad_s, nominal.speed_mps, _preview(x[0], y[0]))

        if sit.waypoint is not None:
            wx, wy = sit.waypoint
            d_wp = math.hypot(wx - px, wy - py)
            ref = ((wx - px) / d_wp, (wy - py) / d_wp) if d_wp > 1e-9 else _unit(st.heading_rad)
        else:
            ref = _unit(st.heading_rad)
        cand = self._candidates(sit, nominal, dt, k, ref)
        c = len(cand.turn)
        xs, ys = cand.x[:, 1:], cand.y[:, 1:]
        vx = cand.spd[:, 1:] * cand.cos[:, 1:]
        vy = cand.spd[:, 1:] * cand.sin[:, 1:]
        rows = np.arange(c)[:, None]

        # Eq. 6 (corrected): attraction to the waypoint, and the progress term
        if sit.waypoint is not None:
            d0 = max(d_wp, 1e-6)
            dc = np.sqrt(np.min((xs - wx) ** 2 + (ys - wy) ** 2, axis=1))
            attraction = cfg.w_waypoint * (1.0 - np.exp(-dc / d0))
            gain = (d0 - dc) / max(min(reach, d0), 1e-6)
            progress = PROGRESS_WEIGHT * np.clip(1.0 - gain, 0.0, 2.0)
        else:
            tx, ty = cand.x[0, -1], cand.y[0, -1]
            d0 = max(reach, 1e-6)
            dc = np.hypot(cand.x[:, -1] - tx, cand.y[:, -1] - ty)
            attraction = cfg.w_waypoint * (1.0 - np.exp(-dc / d0))
            progress = np.zeros(c)

        obstacle = np.zeros(c)
        uav = np.zeros(c)
        hard = np.zeros(c)

        # obstacles and threats: signed clearance of every sample, moving ones predicted
        every = known + unknown
        if every:
            sd = self._edge_set(every).signed_clearance(xs, ys, t)  # (C, K, O)
            hard += _hard(np.maximum(sit.margin_m - sd, 0.0), max(sit.margin_m, 1.0))
            for j, (e, (ovx, ovy)) in enumerate(unknown, start=len(known)):
                kstar = first_min(sd[:, :, j], axis=1)  # (C,)
                d_at = sd[rows[:, 0], kstar, j]
                tk = t[kstar]
                nx, ny = _nearest_vector(
                    e, xs[rows[:, 0], kstar] - ovx * tk, ys[rows[:, 0], kstar] - ovy * tk
                )
                rvx = vx[rows[:, 0], kstar] - ovx
                rvy = vy[rows[:, 0], kstar] - ovy
                cos = _cos(nx, ny, rvx, rvy)
                g = _decay(np.maximum(d_at - sit.margin_m, 0.0), r_inf)
                obstacle += cfg.w_obstacle * (0.5 * cos + 0.5 + cfg.c_obstacle) * g

        # other UAVs, predicted at constant velocity
        conflict = False
        if nbs:
            nbx = np.array([nb.position[0] for nb in nbs])
            nby = np.array([nb.position[1] for nb in nbs])
            nvx = np.array([nb.velocity[0] for nb in nbs])
            nvy = np.array([nb.velocity[1] for nb in nbs])
            relx = (nbx + t[:, None] * nvx)[None] - xs[:, :, None]  # (C, K, J)
            rely = (nby + t[:, None] * nvy)[None] - ys[:, :, None]
            d2 = relx * relx + rely * rely
            # neighbours are predicted at constant velocity while they may turn: aim a
            # little beyond the required separation so that prediction error cannot eat it
            sep = sit.separation_m * (1.0 + SEPARATION_BUFFER)
            viol = np.maximum(sep - np.sqrt(np.min(d2, axis=2)), 0.0)  # (C, K)
            hard += _hard(viol, max(sep, 1.0))
            kstar = first_min(d2, axis=1)  # (C, J)
            cols = np.arange(len(nbs))[None, :]
            d_at = np.sqrt(d2[rows, kstar, cols])
            rvx = vx[rows, kstar] - nvx
            rvy = vy[rows, kstar] - nvy
            cos = _cos(relx[rows, kstar, cols], rely[rows, kstar, cols], rvx, rvy)
            g = _decay(np.maximum(d_at - sit.separation_m, 0.0), r_inf)
            uav = cfg.w_uav * np.sum((0.5 * cos + 0.5 + cfg.c_obstacle) * g, axis=1)
            conflict = bool(np.any(g > 0.0) or np.any(viol > 0.0))

        threat = bool(np.any(obstacle > 0.0))
        active = conflict or threat
        bias = RIGHT_OF_WAY_BIAS * cand.lean if active else np.zeros(c)
        if not active:
            progress = np.zeros(c)
        scores = Scores(attraction, progress, obstacle, uav, hard, bias)
        self.last_scores = scores
        if not active and hard[0] == 0.0:
            return Command(
                nominal.turn_rate_rad_s, nominal.speed_mps, _preview(cand.x[0], cand.y[0])
            )
        best = int(first_min(scores.total, axis=0))
        return Command(
            float(cand.turn[best]), float(cand.speed[best]), _preview(cand.x[best], cand.y[best])
        )


def _nominal_arc(
    st: UAVState, speed: float, w: float, dt: float, k: int
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    t = np.arange(k + 1, dtype=np.float64) * dt
    return arc_samples(st.position, st.heading_rad, speed, np.array([w]), t)


def _unit(heading: float) -> tuple[float, float]:
    return (math.cos(heading), math.sin(heading))


def _hard(viol: FloatArray, scale: float) -> FloatArray:
    """Hard penalty per candidate from violation depths ``(C, K, ...)`` (m): a large constant
    for any violation, plus its mean depth and how early it starts (later is better)."""
    v = viol.reshape(viol.shape[0], viol.shape[1], -1).max(axis=2)  # (C, K)
    any_v = v > 0.0
    k = v.shape[1]
    hit = any_v.any(axis=1)
    first = np.where(hit, np.argmax(any_v, axis=1), k)
    return np.asarray(
        HARD_PENALTY * (hit * (1.0 + (k - first) / k) + v.mean(axis=1) / scale),
        dtype=np.float64,
    )


def _cos(nx: FloatArray, ny: FloatArray, vx: FloatArray, vy: FloatArray) -> FloatArray:
    """Cosine of the angle between ``n`` and ``v``; 0 where either is ~0."""
    num = nx * vx + ny * vy
    den = np.sqrt((nx * nx + ny * ny) * (vx * vx + vy * vy))
    return np.asarray(np.where(den > 1e-12, num / np.maximum(den, 1e-12), 0.0), dtype=np.float64)


def _preview(x: FloatArray, y: FloatArray) -> tuple[tuple[float, float], ...]:
    return tuple(zip(x.tolist(), y.tolist(), strict=True))
