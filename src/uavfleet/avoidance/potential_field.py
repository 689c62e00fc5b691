"""Potential-field collision avoidance over candidate paths (paper §5, Eqs. 5-7).

Frame and units: local east-north plane, metres, seconds, m/s, radians (CCW from east).

Each tick, for one UAV (:meth:`PotentialFieldAvoider.command`):

1. **Candidates.** A fixed-wing flies ``config.candidates`` constant turn rates spread evenly
   over ``[-max, +max]`` (always including 0); a multirotor flies ``config.candidates``
   target headings around the circle at three speeds (full, half, hover). The nominal
   command (plain guidance: ``Situation.nominal``, else the heading controller toward the
   waypoint) is always a candidate too. Each candidate is integrated with the vehicle
   kinematics (:mod:`uavfleet.vehicles.kinematics`, exact arcs) over the horizon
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
     ``d = max(|n_i| - margin, 0)``, ``R = influence_m``, ``λ = R / 3`` (0 beyond ``R``).
   * The same form for each other UAV, predicted forward at constant velocity: ``n`` from
     the candidate to the neighbour at the time of closest approach, the relative velocity
     in θ, the clearance beyond ``separation_m``; weight ``w_uav``.
   * A hard penalty (``1e3`` plus depth and earliness of the violation) for a candidate
     whose samples come closer than ``margin_m`` to any obstacle (known or not; moving ones
     at their predicted position) or than ``separation_m`` to another UAV's predicted path.
   * A deliberate right-of-way rule when another UAV or an unknown obstacle is in play (any
     neighbour or Eq. 7 term is non-zero): a bias of ``0.05`` per unit of left turn
     (``+ω / ω_max``; for a multirotor the signed heading change / π), so exactly symmetric
     geometries (head-on pairs, rings, a hovering multirotor facing the middle of an
     obstacle) resolve by everybody turning right, as in the rules of the air, instead of by
     argmin index order or rounding noise.
3. **Act.** The best candidate's first command is returned (its samples in ``preview``).
   When nothing is in range (no term active and the nominal candidate is free), the nominal
   command is returned unchanged: the avoider intervenes only when something is near.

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
from shapely.geometry import Point as ShapelyPoint
from shapely.geometry import Polygon

from uavfleet.avoidance.base import AVOIDERS, Command, ObstacleView, Situation
from uavfleet.vehicles.guidance import heading_command
from uavfleet.vehicles.kinematics import rollout, rollout_headings
from uavfleet.world import VehicleKind

FloatArray = npt.NDArray[np.float64]

HARD_PENALTY = 1e3
RIGHT_OF_WAY_BIAS = 0.05
MAX_SAMPLES = 40
_FAR = 1e12


@dataclass(frozen=True)
class Scores:
    """Per-candidate cost terms of the last decision (for tests and plots)."""

    attraction: FloatArray
    obstacle: FloatArray
    uav: FloatArray
    hard: FloatArray
    bias: FloatArray

    @property
    def total(self) -> FloatArray:
        return np.asarray(self.attraction + self.obstacle + self.uav + self.hard + self.bias)


@dataclass(frozen=True)
class _Candidates:
    turn: FloatArray  # first-tick turn-rate command (rad/s)
    speed: FloatArray  # speed command (m/s)
    lean: FloatArray  # signed turn in [-1, 1] (positive = left) for the right-of-way rule
    pos: FloatArray  # (C, K+1, 2)
    hdg: FloatArray  # (C, K+1)
    spd: FloatArray  # (C, K+1)


def _decay(d: FloatArray, r: float) -> FloatArray:
    lam = r / 3.0
    floor = math.exp(-r / lam)
    g = (np.exp(-d / lam) - floor) / (1.0 - floor)
    return np.asarray(np.where(d < r, np.maximum(g, 0.0), 0.0), dtype=np.float64)


def _rings(poly: Polygon) -> list[FloatArray]:
    rings = [np.asarray(poly.exterior.coords, dtype=np.float64)]
    rings += [np.asarray(r.coords, dtype=np.float64) for r in poly.interiors]
    return rings


def _edge_table(obstacles: Sequence[ObstacleView]) -> tuple[FloatArray, FloatArray]:
    """Edges padded to one table: starts and ends ``(O, E_max, 2)``; padding edges are
    degenerate points far away (never nearest, never crossed)."""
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
    the point to the nearest boundary point.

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
    k = np.argmin(dist, axis=-1)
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


class PotentialFieldAvoider:
    """The paper's potential field over candidate paths (see the module doc).

    Stateless: the same :class:`Situation` always gives the same :class:`Command`.
    ``last_scores`` holds the cost terms of the most recent call (diagnostics only; it
    never influences a decision)."""

    def __init__(self) -> None:
        self.last_scores: Scores | None = None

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

    def _candidates(self, sit: Situation, nominal: Command, dt: float, k: int) -> _Candidates:
        spec, st = sit.spec, sit.state
        wmax = spec.max_turn_rate_rad_s
        n = max(3, sit.config.candidates)
        n += 1 - n % 2  # odd: 0 is a candidate
        if spec.kind is VehicleKind.FIXED_WING:
            turns = np.concatenate([[nominal.turn_rate_rad_s], np.linspace(-wmax, wmax, n)])
            turns = np.clip(turns, -wmax, wmax)
            speeds = np.full(len(turns), spec.speed_mps)
            pos, hdg, spd = rollout(spec, st, turns, speeds, dt, k)
            return _Candidates(turns, speeds, turns / wmax, pos, hdg, spd)
        # multirotor: target headings x speeds, plus the nominal command as flown
        offsets = np.linspace(-math.pi, math.pi, n + 1)[:-1]
        offsets = offsets[np.argsort(np.abs(offsets), kind="stable")]
        levels = np.array([1.0, 0.5, 0.0]) * spec.speed_mps
        off = np.repeat(offsets, len(levels))
        sp = np.tile(levels, len(offsets))
        pos_h, hdg_h, spd_h = rollout_headings(spec, st, st.heading_rad + off, sp, dt, k)
        turn_h = np.clip(off / sit.dt_s, -wmax, wmax)
        pos_n, hdg_n, spd_n = rollout(
            spec, st, [nominal.turn_rate_rad_s], [nominal.speed_mps], dt, k
        )
        return _Candidates(
            turn=np.concatenate([[nominal.turn_rate_rad_s], turn_h]),
            speed=np.concatenate([[nominal.speed_mps], sp]),
            lean=np.concatenate([[np.clip(nominal.turn_rate_rad_s / wmax, -1, 1)], off / math.pi]),
            pos=np.concatenate([pos_n, pos_h]),
            hdg=np.concatenate([hdg_n, hdg_h]),
            spd=np.concatenate([spd_n, spd_h]),
        )

    # -- the decision -------------------------------------------------------------------
    def command(self, situation: Situation) -> Command:
        sit = situation
        cfg = sit.config
        spec, st = sit.spec, sit.state
        nominal = self._nominal(sit)
        dt, k = self._horizon(sit)
        horizon = dt * k
        cand = self._candidates(sit, nominal, dt, k)
        c = len(cand.turn)
        t = np.arange(k + 1) * dt
        vel = np.stack([cand.spd * np.cos(cand.hdg), cand.spd * np.sin(cand.hdg)], axis=-1)
        r_inf = cfg.influence_m

        # Eq. 6 (corrected): attraction to the waypoint
        if sit.waypoint is not None:
            wp = np.asarray(sit.waypoint, dtype=np.float64)
            d0 = max(float(np.hypot(*(wp - np.asarray(st.position)))), 1e-6)
            dc = np.min(np.hypot(*(cand.pos[:, 1:] - wp).transpose(2, 0, 1)), axis=1)
        else:
            target = cand.pos[0, -1]
            d0 = max(spec.speed_mps * horizon, 1e-6)
            dc = np.hypot(*(cand.pos[:, -1] - target).T)
        attraction = cfg.w_waypoint * (1.0 - np.exp(-dc / d0))

        obstacle = np.zeros(c)
        uav = np.zeros(c)
        hard = np.zeros(c)
        reach = spec.speed_mps * horizon

        # obstacles and threats: signed clearance of every sample, moving ones shifted
        here = ShapelyPoint(st.position)
        obs = [
            o
            for o in sit.obstacles
            if o.polygon.distance(here)
            <= reach + math.hypot(*o.velocity) * horizon + r_inf + sit.margin_m
        ]
        if obs:
            a, b = _edge_table(obs)
            ov = np.asarray([o.velocity for o in obs], dtype=np.float64)  # (O, 2)
            shifted = cand.pos[:, :, None, :] - ov[None, None] * t[None, :, None, None]
            sd, n_vec = signed_clearance(shifted, a, b)  # (C, K+1, O), (C, K+1, O, 2)
            viol = np.maximum(sit.margin_m - sd[:, 1:], 0.0)  # (C, K, O)
            hard += _hard(viol, max(sit.margin_m, 1.0))
            unknown = np.array([not o.known for o in obs])
            if unknown.any():
                kstar = np.argmin(sd[:, 1:], axis=1) + 1  # (C, O)
                d_at = np.take_along_axis(sd, kstar[:, None, :], axis=1)[:, 0]  # (C, O)
                n_at = np.take_along_axis(n_vec, kstar[:, None, :, None], axis=1)[:, 0]
                v_at = vel[np.arange(c)[:, None], kstar]  # (C, O, 2)
                v_rel = v_at - ov[None]
                cos = _cos(n_at, v_rel)
                g = _decay(np.maximum(d_at - sit.margin_m, 0.0), r_inf)
                term = (0.5 * cos + 0.5 + cfg.c_obstacle) * g
                obstacle = cfg.w_obstacle * np.sum(term * unknown[None], axis=1)

        # other UAVs, predicted at constant velocity
        nbs = [
            nb
            for nb in sit.neighbours
            if math.dist(nb.position, st.position)
            <= reach + math.hypot(*nb.velocity) * horizon + r_inf + sit.separation_m
        ]
        conflict = False
        if nbs:
            p_nb = np.asarray([nb.position for nb in nbs], dtype=np.float64)  # (J, 2)
            v_nb = np.asarray([nb.velocity for nb in nbs], dtype=np.float64)
            pred = p_nb[None] + t[:, None, None] * v_nb[None]  # (K+1, J, 2)
            rel = pred[None] - cand.pos[:, :, None, :]  # (C, K+1, J, 2)
            dist = np.hypot(rel[..., 0], rel[..., 1])
            viol = np.maximum(sit.separation_m - dist[:, 1:], 0.0)
            hard += _hard(viol, max(sit.separation_m, 1.0))
            kstar = np.argmin(dist[:, 1:], axis=1) + 1  # (C, J)
            d_at = np.take_along_axis(dist, kstar[:, None, :], axis=1)[:, 0]
            n_at = np.take_along_axis(rel, kstar[:, None, :, None], axis=1)[:, 0]
            v_rel = vel[np.arange(c)[:, None], kstar] - v_nb[None]
            cos = _cos(n_at, v_rel)
            g = _decay(np.maximum(d_at - sit.separation_m, 0.0), r_inf)
            uav = cfg.w_uav * np.sum((0.5 * cos + 0.5 + cfg.c_obstacle) * g, axis=1)
            conflict = bool(np.any(g > 0.0) or np.any(viol > 0.0))

        threat = bool(np.any(obstacle > 0.0))
        bias = RIGHT_OF_WAY_BIAS * cand.lean if (conflict or threat) else np.zeros(c)
        scores = Scores(attraction, obstacle, uav, hard, bias)
        self.last_scores = scores
        quiet = not conflict and not threat and hard[0] == 0.0
        if quiet:
            return Command(nominal.turn_rate_rad_s, nominal.speed_mps, _preview(cand.pos[0]))
        best = int(np.argmin(scores.total))
        return Command(float(cand.turn[best]), float(cand.speed[best]), _preview(cand.pos[best]))


def _hard(viol: FloatArray, scale: float) -> FloatArray:
    """Hard penalty per candidate from violation depths ``(C, K, ...)`` (m): a large constant
    for any violation, plus its mean depth and how early it starts (later is better)."""
    v = viol.reshape(viol.shape[0], viol.shape[1], -1).max(axis=2)  # (C, K)
    any_v = v > 0.0
    k = v.shape[1]
    first = np.where(any_v.any(axis=1), np.argmax(any_v, axis=1), k)
    return np.asarray(
        HARD_PENALTY * (any_v.any(axis=1) * (1.0 + (k - first) / k) + v.mean(axis=1) / scale),
        dtype=np.float64,
    )


def _cos(n: FloatArray, v: FloatArray) -> FloatArray:
    """Cosine of the angle between ``n`` and ``v`` (last axis); 0 where either is ~0."""
    num = np.sum(n * v, axis=-1)
    den = np.hypot(n[..., 0], n[..., 1]) * np.hypot(v[..., 0], v[..., 1])
    return np.asarray(np.where(den > 1e-12, num / np.maximum(den, 1e-12), 0.0), dtype=np.float64)


def _preview(pos: FloatArray) -> tuple[tuple[float, float], ...]:
    return tuple((float(x), float(y)) for x, y in pos)


@AVOIDERS.register("potential_field")
def _make() -> PotentialFieldAvoider:
    return PotentialFieldAvoider()
