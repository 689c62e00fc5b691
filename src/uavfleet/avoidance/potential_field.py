"""Potential-field collision avoidance over candidate paths (paper §5, Eqs. 5-7), compiled.

The algorithm, its equations and the corrections to the printed ones are documented in
:mod:`uavfleet.avoidance.potential_field_reference`; :class:`PotentialFieldAvoider` (the
registered ``potential_field`` avoider) makes exactly the decisions of that plain numpy
reference (same candidate, same command to rounding, ties broken the same explicit way;
tested on many random situations), in one compiled call
(:func:`uavfleet.avoidance._pf_kernel.decide`) per UAV per tick.

Frame and units: local east-north plane, metres, seconds, m/s, radians (CCW from east).

One module: the avoider is the Python half of one compiled decision; its caches (profiles,
obstacle tables, stacked buffers) and the single and batched calls all fill the same
buffer layout of :mod:`uavfleet.avoidance._pf_kernel`, so split they would have to share
private layouts across files.

Where the time went (cProfile, ring of 24 multirotors over 40 s, 9600 decisions, and a
50-UAV mission of :func:`uavfleet.api.simulate` on a generated scenario): in the reference,
building the candidate paths took about half of a decision in a crowd (``_candidates``:
7.3 of 15.7 s, numpy kinematics on ``(34, 21)`` arrays, a dozen calls each costing more in
call overhead than in arithmetic), scoring the neighbours ``(C, K, J)`` and the hard
penalty most of the rest, and ``np.clip``, ``np.where`` and small reductions alone were
140 000 calls (60 small-array calls per decision). The arithmetic itself is a few tens of
thousands of flops. Hence one compiled kernel that loops over candidates x samples x
neighbours x obstacle edges without temporaries, and in Python only what must touch
Python objects:

* per vehicle, horizon and configuration (cached by identity): the sample spacing, the
  candidates' tables (a fixed-wing's spread of arcs in the body frame, a multirotor's
  heading offsets reached at each sample with their cos and sin: rotated per call instead
  of evaluating trigonometric functions per sample) and the kernel's parameter/output
  buffer;
* per set of obstacle views (cached by identity, and by what the views hold: each
  polygon's edges, velocity and known flag): the edges of all polygons as one flat table
  with per-obstacle bounding boxes, velocities and known flags (a polygon's edges are
  extracted once, by :func:`uavfleet.geometry.clearance.polygon_edges`, and found again
  by its coordinates when it comes back as a new object: a pop-up is a new polygon every
  tick, usually at the same place); the kernel's clearances and nearest boundary points
  are that module's compiled primitives too;
* per call: the nominal command (the same guidance call as the reference), one flat
  vector with the pose, waypoint and neighbours, the kernel call, and the preview (a
  :class:`~uavfleet.avoidance.preview.Preview` over a copy of the output, no tuples).

Inside the kernel, neighbours that cannot come within the influence distance of any
candidate's samples are skipped exactly (their terms are 0), so the cost grows with the
neighbours that matter, not with the crowd. Two more exact short cuts (with ``shortcut``
only): a tick with no obstacle in range whose neighbours cannot reach any candidate is
decided nominal before any candidate is built, and the candidates are scored in the order
of a lower bound of their totals (attraction, progress and bias: the other terms are >= 0),
stopping once the bound is beyond the best total's tie threshold. Both leave some scores
unwritten; ``last_scores`` then scores that situation in full when asked.

What remains per decision (process CPU time, ring of 24 multirotors, ``benchmarks/
avoidance.py`` on the shared 2-core host at a load average of about 5): about 10-12 µs in
the kernel (a decision that scores its candidates 11 µs, a tick proved quiet 2 µs), and
in Python about 10 µs for one call (the situation's neighbours to one float vector, the
preview, the :class:`Command`) or 2-4 µs in a batched call; the reference
takes about 0.9 ms. The script prints these and ORCA's.

A tick's vehicles can be decided in one call, :meth:`PotentialFieldAvoider.command_many`
(the simulator's way): one compiled loop (:func:`uavfleet.avoidance._pf_kernel.decide_many`)
over all situations, reading the neighbours from one crowd table of the fleet (every
vehicle but the decider's own, :class:`~uavfleet.avoidance.base.Crowd`) instead of
flattening each situation's neighbour tuple, one ``W`` buffer per profile (vehicles with
equal specs share one), the outputs copied out per decision. The decisions are those of
one :meth:`~PotentialFieldAvoider.command` call each, bit for bit (tested). What a batch
of the same profiles keeps between ticks (stacked ``W`` buffers and tables, the output
buffers, constant inputs) is one cached object, found by the tuple of profiles. In a
50-UAV mission the kernel's share is then about 6 µs per decision; what remains per
vehicle is Python: its head row, profile and obstacle-table look-ups, its preview and its
:class:`Command`. The last two are what survives the call. The preview was a tuple of 22
``(x, y)`` tuples per multirotor decision: a tick of 25 added about 650 to the collector's
young-generation counter (threshold 700), so in a closed loop that keeps the commands a
young-generation pass started inside the batched call about every tick. A
:class:`~uavfleet.avoidance.preview.Preview` (one per decision, over one array per call
that the kernel fills with the batch's previews and that is read-only after, the tuples
built only when read) leaves two tracked objects per
decision (about 126 on the counter for 25): the collector's share of the batched CPU in the
ring of 24 fell from about 50 to 25 % (``benchmarks/avoidance.py``).

In the closed loop the kernel took about 12.6 µs per agent-step where the same inputs
replayed took about 6. Replaying the recorded ticks once each (not the least of three), the
kernel timed alone, gave 9.2 and 9.8 µs against 11.5 and 14.5 µs in the closed loop (ring
of 24 and random crossings of 16 multirotors, load average 4), and in a second run at the
same load 15-16 µs against 14-15 µs: part of the gap is the replay's least-of-three on warm
caches, the rest follows the closed loop's work between ticks (the harness's kinematics and
shapely) and the host's other processes, within a noise as large as the gap. Nothing is
rebuilt per call in the closed loop that a replay keeps (the profiles, batch buffers and
joined obstacle tables are found by identity each tick). What the kernel did
per decision that it need not do: about 30 small allocations (its working arrays, and
``np.argsort``'s), now one float and one integer scratch per batched call; and every
multirotor candidate's headings (cos, sin) and speeds copied into its own rows (3 x 34 x 21
values a decision), now stored once per heading offset and per speed level and read by
row index, which also shrinks what a cold cache must fetch; a multirotor offset's three
speed levels are integrated side by side. On the recorded ticks (mean over all
agent-steps, least of 5 passes, collector paused, load average 7) the kernel's share per
multirotor agent-step went from 8.7 to 8.4 µs in the ring and 8.5 to 7.9 µs in the random
crossings with the last of these, after the first two had cut the closed loop's batched
median from 17.8 to 14.3 µs in the ring and 20.0 to 18.5 µs in the random crossings
(interleaved runs, load average 5-7; the fixed-wings, which copied no rows, unchanged
within the noise). Inside the kernel, cumulatively per multirotor agent-step in the ring
(replayed): screening and the nominal path 1.9 µs, the candidates 4.3, the attraction and
progress 5.2, the neighbour prefilter 6.0, scoring 9.0 µs (random crossings: 1.8, 5.0, 5.8,
6.6, 13.2); the Python around the call is 3-4 µs per agent-step.

The kernels are loaded (compiled the very first time, then from numba's cache) when the
first avoider is made, not in the first tick.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
import numpy.typing as npt
import shapely
from shapely.geometry import Polygon

from uavfleet.avoidance import _pf_kernel as kern
from uavfleet.avoidance.base import AVOIDERS, Crowd, ObstacleView, Situation
from uavfleet.avoidance.potential_field_reference import (
    DECAY_FRACTION,
    HARD_PENALTY,
    MAX_SAMPLES,
    PROGRESS_WEIGHT,
    RIGHT_OF_WAY_BIAS,
    SEPARATION_BUFFER,
    TIE_TOL,
    FloatArray,
    Scores,
    _Edges,
)
from uavfleet.avoidance.preview import Preview
from uavfleet.geometry.clearance import polygon_edges
from uavfleet.vehicles.guidance import heading_command
from uavfleet.vehicles.kinematics import arc_samples
from uavfleet.world import AvoidanceConfig, Command, UAVSpec, VehicleKind

_CACHE_SIZE = 4096
_NO_EDGES = np.zeros((0, 6))
_NO_OBSTACLES = np.zeros((0, 9))
_NO_OFFSETS = np.zeros(1, dtype=np.int64)
_ZERO_OFFSET = np.zeros(1, dtype=np.int64)
_warm = False


def horizon(spec: UAVSpec, cfg: AvoidanceConfig, dt_s: float, margin_m: float) -> tuple[float, int]:
    """Sample spacing (s) and number of samples of the candidate paths (the reference's)."""
    t = cfg.horizon_s
    if spec.kind is VehicleKind.FIXED_WING:
        t = max(t, 1.25 / spec.max_turn_rate_rad_s + margin_m / spec.speed_mps)
    t = max(t, dt_s)
    steps = max(1, math.ceil(t / dt_s - 1e-9))
    if steps > MAX_SAMPLES:
        steps = MAX_SAMPLES
    return t / steps, steps


class _Poly:
    """One polygon's edge rows ``(E, 6)`` for the kernel and its bounding box ``(x0, y0,
    x1, y1)``; hashed by identity (a key of the obstacle-table cache, which holds it)."""

    __slots__ = ("bounds", "rows")

    def __init__(self, rows: FloatArray, bounds: tuple[float, float, float, float]) -> None:
        self.rows, self.bounds = rows, bounds


class _Profile:
    """What stays the same for one vehicle, tick, margin and configuration: the kernel's
    parameter/output buffer ``W`` and candidate tables ``T`` (layouts in
    :mod:`uavfleet.avoidance._pf_kernel`)."""

    def __init__(
        self,
        spec: UAVSpec,
        cfg: AvoidanceConfig,
        dt_s: float,
        margin_m: float,
        separation_m: float,
        shortcut: bool,
    ) -> None:
        self.spec, self.cfg = spec, cfg  # held: the cache is keyed by their identity
        dt, k = horizon(spec, cfg, dt_s, margin_m)
        wmax = spec.max_turn_rate_rad_s
        n = max(3, cfg.candidates)
        n += 1 - n % 2
        fixed = spec.kind is VehicleKind.FIXED_WING
        c = 1 + n if fixed else 1 + 3 * n
        t = np.arange(k + 1, dtype=np.float64) * dt
        tab = np.zeros((5, n, max(k + 1, 3)))
        if fixed:
            turns = np.linspace(-wmax, wmax, n)
            bx, by, bc, bs = arc_samples((0.0, 0.0), 0.0, spec.speed_mps, turns, t)
            tab[0, :, : k + 1], tab[1, :, : k + 1] = bx, by
            tab[2, :, : k + 1], tab[3, :, : k + 1] = bc, bs
            tab[4, :, 0] = turns
        else:
            offsets = np.linspace(-math.pi, math.pi, n + 1)[:-1]
            offsets = offsets[np.argsort(np.abs(offsets), kind="stable")]
            rel = np.clip(offsets[:, None], -(t * wmax), t * wmax)
            tab[0, :, : k + 1], tab[1, :, : k + 1], tab[2, :, : k + 1] = (
                rel,
                np.cos(rel),
                np.sin(rel),
            )
            tab[3, :, 0] = np.clip(offsets / dt_s, -wmax, wmax)
            tab[4, 0, :3] = np.array([1.0, 0.5, 0.0]) * spec.speed_mps
        r = cfg.influence_m
        lam = r * DECAY_FRACTION
        hz = dt * k
        w = np.zeros(kern.W_OUT + 2 * (k + 1) + 2 + 6 * c + 5 * c * (k + 1))
        for i, v in (
            (kern.W_KIND, 0.0 if fixed else 1.0),
            (kern.W_SIT_DT, dt_s),
            (kern.W_DT, dt),
            (kern.W_K, k),
            (kern.W_MARGIN, margin_m),
            (kern.W_SEP, separation_m),
            (kern.W_SEP_BUF, separation_m * (1.0 + SEPARATION_BUFFER)),
            (kern.W_R_INF, r),
            (kern.W_LAM, lam),
            (kern.W_FLOOR, math.exp(-r / lam)),
            (kern.W_W_WP, cfg.w_waypoint),
            (kern.W_W_OBS, cfg.w_obstacle),
            (kern.W_W_UAV, cfg.w_uav),
            (kern.W_C_OBS, cfg.c_obstacle),
            (kern.W_SPEED, spec.speed_mps),
            (kern.W_WMAX, wmax),
            (kern.W_ACCEL, spec.max_accel_mps2),
            (kern.W_SHORTCUT, 1.0 if shortcut else 0.0),
            (kern.W_N, n),
            (kern.W_C, c),
            (kern.W_HORIZON, hz),
            (kern.W_REACH, spec.speed_mps * hz),
            (kern.W_REACH_SIDE, max(spec.speed_mps * dt * k, 1e-9)),
            (kern.W_HARD, HARD_PENALTY),
            (kern.W_BIAS, RIGHT_OF_WAY_BIAS),
            (kern.W_PROGRESS, PROGRESS_WEIGHT),
            (kern.W_TIE, TIE_TOL),
            (kern.W_DT2, dt**2),
            (kern.W_DT3, dt**3),
            (kern.W_DT4, dt**4),
        ):
            w[i] = v
        self.W, self.T = w, tab
        self.k, self.c = k, c
        self.o_turn = kern.W_OUT + 2 * (k + 1)


class PotentialFieldAvoider:
    """The paper's potential field over candidate paths, compiled (see the module doc and,
    for the algorithm, :mod:`uavfleet.avoidance.potential_field_reference`).

    Decisions are pure: the same :class:`Situation` always gives the same :class:`Command`.
    The instance keeps bounded caches (per-vehicle profiles and obstacle tables, keyed by
    the identity of the objects they were built from and holding them, so a key cannot be
    reused) and ``last_scores``, the cost terms of the most recent full decision (``None``
    when the last call took the quiet short cut); none of them ever influences a decision.
    Not safe to share between threads (the profile buffers are reused)."""

    def __init__(self, *, shortcut: bool = True) -> None:
        self.shortcut = shortcut
        """Take the quiet short cut (only the nominal path is checked when no other UAV and
        no unknown obstacle is in range). ``False`` scores every candidate every time: same
        decisions, slower."""
        self._profiles: dict[
            tuple[int, int, float, float, float], tuple[UAVSpec, AvoidanceConfig, _Profile]
        ] = {}
        self._shared: dict[tuple[Any, ...], _Profile] = {}
        self._edges: dict[int, tuple[Polygon, _Poly]] = {}
        self._by_coords: dict[bytes, _Poly] = {}
        self._by_content: dict[
            tuple[tuple[_Poly, float, float, bool], ...], tuple[FloatArray, FloatArray]
        ] = {}
        self._tables: dict[
            tuple[int, ...], tuple[tuple[ObstacleView, ...], FloatArray, FloatArray]
        ] = {}
        self._last: tuple[FloatArray, int, int] | Situation | None = None
        self._stacks: dict[tuple[_Profile, ...], _Batch] = {}
        self._joins: dict[
            tuple[int, ...],
            tuple[
                tuple[FloatArray, ...],
                tuple[FloatArray, npt.NDArray[np.int64], FloatArray, npt.NDArray[np.int64]],
            ],
        ] = {}
        self._by_spec: dict[
            int, tuple[UAVSpec, AvoidanceConfig, float, float, float, _Profile]
        ] = {}
        warm_up()

    @property
    def last_scores(self) -> Scores | None:
        """Per-candidate cost terms of the most recent call, ``None`` after the quiet short
        cut (copies; built when asked for)."""
        last = self._last
        if last is None:
            return None
        if isinstance(last, Situation):  # screened quiet (code -3): score it in full now
            x, _, p, e, ob = self._inputs(last)
            w = p.W.copy()
            w[kern.W_SHORTCUT] = 0.0
            kern.decide(x, w, p.T, e, ob)
            self._last = last = (w, p.o_turn + 2, p.c)
        w, start, c = last
        terms = [w[start + i * c : start + (i + 1) * c].copy() for i in range(6)]
        return Scores(*terms)

    def _profile(self, sit: Situation) -> _Profile:
        """The profile of ``sit``'s vehicle, tick, margin and configuration: cached by the
        identity of its spec and configuration (held, so an id cannot be reused), and
        shared by vehicles whose specs agree on everything a profile reads."""
        spec, cfg = sit.spec, sit.config
        key = (id(spec), id(cfg), sit.dt_s, sit.margin_m, sit.separation_m)
        hit = self._profiles.get(key)
        if hit is not None and hit[0] is spec and hit[1] is cfg:
            return hit[2]
        same = (
            spec.kind,
            spec.speed_mps,
            spec.max_turn_rate_rad_s,
            spec.max_accel_mps2,
            id(cfg),
            sit.dt_s,
            sit.margin_m,
            sit.separation_m,
        )
        p = self._shared.get(same)
        if p is None or p.cfg is not cfg:
            p = _Profile(spec, cfg, sit.dt_s, sit.margin_m, sit.separation_m, self.shortcut)
            if len(self._shared) >= 64:
                self._shared.pop(next(iter(self._shared)))
            self._shared[same] = p
        if len(self._profiles) >= _CACHE_SIZE:
            self._profiles.pop(next(iter(self._profiles)))
        self._profiles[key] = (spec, cfg, p)
        return p

    def _edges_of(self, poly: Polygon) -> tuple[FloatArray, tuple[float, float, float, float]]:
        """``poly``'s edge rows ``(E, 6)`` for the kernel and its bounding box (cached)."""
        entry = self._entry_of(poly)
        return entry.rows, entry.bounds

    def _entry_of(self, poly: Polygon) -> _Poly:
        """``poly``'s edge rows ``(E, 6)`` for the kernel and its bounding box, cached by
        the polygon's identity and, for a polygon without holes, by its coordinates: a
        pop-up's view is a new polygon every tick, usually at the same place."""
        hit = self._edges.get(id(poly))
        if hit is not None and hit[0] is poly:
            return hit[1]
        coords = shapely.get_coordinates(poly)
        if len(coords) == 0:  # empty, no boundary: the reference's stand-in edge, far away
            e = _Edges.of(poly)
            rows = np.column_stack([e.ax, e.ay, e.dx, e.dy, e.inv_ll, e.slope])
            entry = _Poly(rows, e.bounds)
        elif shapely.get_num_interior_rings(poly) == 0:
            # the edge rows are a function of the coordinates alone (polygon_edges reads
            # exactly these): equal bytes, equal rows
            key = coords.tobytes()
            found = self._by_coords.get(key)
            if found is None:
                found = _Poly(*polygon_edges(poly))
                if len(self._by_coords) >= _CACHE_SIZE:
                    self._by_coords.pop(next(iter(self._by_coords)))
                self._by_coords[key] = found
            entry = found
        else:  # the reference's _Edges.of values, compiled (geometry's one clearance engine)
            entry = _Poly(*polygon_edges(poly))
        if len(self._edges) >= _CACHE_SIZE:
            self._edges.pop(next(iter(self._edges)))
        self._edges[id(poly)] = (poly, entry)
        return entry

    def _obstacle_table(self, views: Sequence[ObstacleView]) -> tuple[FloatArray, FloatArray]:
        """The kernel's edge and obstacle tables of ``views``: cached by the views'
        identity, and by what they hold (each polygon's edge entry, velocity and known
        flag) when the views are new but say the same (a pop-up's view every tick)."""
        if not views:
            return _NO_EDGES, _NO_OBSTACLES
        key = tuple(map(id, views))
        hit = self._tables.get(key)
        if hit is not None and all(a is b for a, b in zip(hit[0], views, strict=True)):
            return hit[1], hit[2]
        parts = [self._entry_of(v.polygon) for v in views]
        # velocities compare as floats (0.0 == -0.0: the kernel only adds, multiplies and
        # compares them, where a zero's sign changes no result)
        what = tuple(
            (p, v.velocity[0], v.velocity[1], v.known) for p, v in zip(parts, views, strict=True)
        )
        same = self._by_content.get(what)
        if same is not None:
            table, ob = same
        else:
            table = parts[0].rows if len(parts) == 1 else np.concatenate([p.rows for p in parts])
            rows = []
            start = 0
            for v, p in zip(views, parts, strict=True):
                end = start + len(p.rows)
                rows.append((start, end, *p.bounds, *v.velocity, 1.0 if v.known else 0.0))
                start = end
            ob = np.array(rows, dtype=np.float64)
            if len(self._by_content) >= _CACHE_SIZE:
                self._by_content.pop(next(iter(self._by_content)))
            self._by_content[what] = (table, ob)
        if len(self._tables) >= _CACHE_SIZE:
            self._tables.pop(next(iter(self._tables)))
        self._tables[key] = (tuple(views), table, ob)
        return table, ob

    def _nominal(self, sit: Situation) -> Command:
        if sit.nominal is not None:
            return sit.nominal
        spec = sit.spec
        if sit.waypoint is not None:
            return heading_command(spec, sit.state, sit.waypoint)
        if spec.kind is VehicleKind.MULTIROTOR:
            return Command(0.0, 0.0)
        return Command(0.0, spec.speed_mps)

    def _head(self, sit: Situation) -> tuple[list[Any], Command]:
        """The first ``X_HEAD`` values of the kernel's ``X`` for ``sit`` (the neighbour
        count left 0) and the nominal command."""
        nominal = sit.nominal if sit.nominal is not None else self._nominal(sit)
        st = sit.state
        wp = sit.waypoint
        head: list[Any] = [
            st.position[0],
            st.position[1],
            st.heading_rad,
            st.speed_mps,
            wp[0] if wp is not None else 0.0,
            wp[1] if wp is not None else 0.0,
            0.0 if wp is None else 1.0,
            nominal.turn_rate_rad_s,
            nominal.speed_mps,
            0,
        ]
        return head, nominal

    @staticmethod
    def _result(w: FloatArray, p: _Profile, code: int, nominal: Command) -> Command:
        # preview (x, y interleaved), then turn and speed
        xy = w[kern.W_OUT : p.o_turn].reshape(1, -1, 2).copy()
        xy.flags.writeable = False
        preview = Preview(xy, 0, p.k + 1)
        if code < 0:
            return Command(nominal.turn_rate_rad_s, nominal.speed_mps, preview)
        turn, speed = w[p.o_turn : p.o_turn + 2].tolist()
        return Command(turn, speed, preview)

    def _inputs(
        self, sit: Situation
    ) -> tuple[FloatArray, Command, _Profile, FloatArray, FloatArray]:
        """The kernel's inputs for ``sit``: ``X``, the nominal command, the profile and the
        obstacle tables."""
        flat, nominal = self._head(sit)
        p = self._profile(sit)
        nbs = sit.neighbours
        flat[kern.X_NB] = len(nbs)
        for nb in nbs:
            flat += nb.position
            flat += nb.velocity
        e, ob = self._obstacle_table(sit.obstacles)
        return np.array(flat, dtype=np.float64), nominal, p, e, ob

    def _remember(self, sit: Situation, code: int, w: FloatArray, p: _Profile) -> None:
        """What ``last_scores`` reads: nothing after the quiet short cut (-1), the situation
        itself when the screening proved it quiet (-3) or some candidates were left
        unscored (``W_PARTIAL``; scored in full when asked), else ``w``."""
        if code == -1:
            self._last = None
        elif code == -3 or (code >= 0 and w[kern.W_PARTIAL] != 0.0):
            self._last = sit
        else:
            self._last = (w, p.o_turn + 2, p.c)

    def command(self, situation: Situation) -> Command:
        x, nominal, p, e, ob = self._inputs(situation)
        w = p.W
        code = kern.decide(x, w, p.T, e, ob)
        self._remember(situation, code, w, p)
        return self._result(w, p, code, nominal)

    def _batch(self, profiles: list[_Profile]) -> _Batch:
        """The stacked profiles of a batch and its output buffers (see :class:`_Batch`),
        cached by the profiles (a tick's fleet is usually the last tick's): the key is the
        tuple of the profiles themselves, hashed and compared by identity and held, so it
        cannot be reused."""
        key = tuple(profiles)
        hit = self._stacks.get(key)
        if hit is not None:
            return hit
        out = _Batch(profiles)
        if len(self._stacks) >= 64:
            self._stacks.pop(next(iter(self._stacks)))
        self._stacks[key] = out
        return out

    def _joined(
        self, es: list[FloatArray], obs: list[FloatArray]
    ) -> tuple[FloatArray, npt.NDArray[np.int64], FloatArray, npt.NDArray[np.int64]]:
        """A batch's distinct obstacle tables (edge tables ``es`` and their obstacle rows
        ``obs``) joined: all edges, their offsets, all rows, their offsets. Cached by the
        identity of the row arrays (held; each comes with one edge table, see
        :meth:`_obstacle_table`): a tick's tables are usually the last tick's."""
        key = tuple(map(id, obs))
        hit = self._joins.get(key)
        if hit is not None and all(a is b for a, b in zip(hit[0], obs, strict=True)):
            return hit[1]
        if len(es) == 1:
            e_all, o_all = es[0], obs[0]
            e_off = np.array([0, len(e_all)], dtype=np.int64)
            o_off = np.array([0, len(o_all)], dtype=np.int64)
        else:
            e_off = np.zeros(len(es) + 1, dtype=np.int64)
            np.cumsum([len(e) for e in es], out=e_off[1:])
            o_off = np.zeros(len(obs) + 1, dtype=np.int64)
            np.cumsum([len(o) for o in obs], out=o_off[1:])
            e_all = np.concatenate(es)
            o_all = np.concatenate(obs)
        out = (e_all, e_off, o_all, o_off)
        if len(self._joins) >= 64:
            self._joins.pop(next(iter(self._joins)))
        self._joins[key] = (tuple(obs), out)
        return out

    def command_many(
        self, situations: Sequence[Situation], crowd: Crowd | None = None
    ) -> list[Command]:
        """``[self.command(s) for s in situations]`` in one compiled call (the same
        decisions, bit for bit). With ``crowd`` (see :class:`~uavfleet.avoidance.base.Crowd`)
        the neighbours are read from its table instead of each situation's tuple;
        ``last_scores`` then describes the last situation."""
        n = len(situations)
        if n == 0:
            return []
        if crowd is not None and len(crowd.own) != n:
            raise ValueError(f"crowd.own: {len(crowd.own)} rows for {n} situations")
        # one pass over the situations: head row, nominal command, profile, obstacle table
        heads: list[float] = []
        nominals: list[Command] = []
        profiles: list[_Profile] = []
        es: list[FloatArray] = []
        obs: list[FloatArray] = []
        o_idx: list[int] = []
        nb_rows: list[float] = []
        nb_counts: list[int] = []
        table_of = self._obstacle_table
        by_spec = self._by_spec
        # each distinct table once, known by its obstacle rows (a table of one polygon
        # shares that polygon's edge array with the tables of other velocities or flags)
        seen_tables: dict[int, int] = {}
        any_obstacles = False
        for sit in situations:
            st = sit.state
            wp = sit.waypoint
            nominal = sit.nominal
            if nominal is None:
                nominal = self._nominal(sit)
            px, py = st.position
            if wp is None:
                heads += (px, py, st.heading_rad, st.speed_mps, 0.0, 0.0, 0.0)
            else:
                heads += (px, py, st.heading_rad, st.speed_mps, wp[0], wp[1], 1.0)
            heads += (nominal.turn_rate_rad_s, nominal.speed_mps, 0.0)
            nominals.append(nominal)
            spec = sit.spec
            hit = by_spec.get(id(spec))
            if (
                hit is None
                or hit[0] is not spec
                or hit[1] is not sit.config
                or hit[2] != sit.dt_s
                or hit[3] != sit.margin_m
                or hit[4] != sit.separation_m
            ):
                p = self._profile(sit)
                if len(by_spec) >= _CACHE_SIZE:
                    by_spec.pop(next(iter(by_spec)))
                by_spec[id(spec)] = (spec, sit.config, sit.dt_s, sit.margin_m, sit.separation_m, p)
                profiles.append(p)
            else:
                profiles.append(hit[5])
            if sit.obstacles:
                any_obstacles = True
                e, ob = table_of(sit.obstacles)
                t = seen_tables.get(id(ob))
                if t is None:
                    t = seen_tables[id(ob)] = len(es)
                    es.append(e)
                    obs.append(ob)
                o_idx.append(t)
            else:
                o_idx.append(-1)
            if crowd is None:
                nbs = sit.neighbours
                for nb in nbs:
                    nb_rows += nb.position
                    nb_rows += nb.velocity
                nb_counts.append(len(nbs))
        batch = self._batch(profiles)
        if crowd is None:
            table = np.array(nb_rows, dtype=np.float64).reshape(-1, 4)
            own = batch.no_own
            nb_off = np.zeros(n + 1, dtype=np.int64)
            np.cumsum(nb_counts, out=nb_off[1:])
        else:
            table = crowd.table
            if table.dtype != np.float64 or not table.flags.c_contiguous or table.ndim != 2:
                table = np.ascontiguousarray(table, dtype=np.float64).reshape(-1, 4)
            own = crowd.own
            if own.dtype != np.int64 or not own.flags.c_contiguous:
                own = np.ascontiguousarray(own, dtype=np.int64)
            nb_off = _NO_OFFSETS
        # obstacle tables: each distinct one once; situation a reads number o_idx[a]
        if not any_obstacles:
            e_off = o_off = _ZERO_OFFSET
            e_all, o_all = _NO_EDGES, _NO_OBSTACLES
            oi = batch.no_obstacles
        else:
            e_all, e_off, o_all, o_off = self._joined(es, obs)
            oi = np.array(o_idx, dtype=np.int64)
        codes, ts = batch.codes, batch.ts
        # the previews: one array, written by the kernel and read-only after (module doc)
        xy = np.empty((n, batch.k1, 2))
        kern.decide_many(
            np.array(heads, dtype=np.float64).reshape(n, kern.X_HEAD),
            table,
            nb_off,
            own,
            crowd is not None,
            batch.W,
            batch.T,
            batch.pidx,
            e_all,
            e_off,
            o_all,
            o_off,
            oi,
            codes,
            ts,
            xy,
        )
        xy.flags.writeable = False
        if batch.same_k:
            k1 = batch.k1
            previews = [Preview(xy, a, k1) for a in range(n)]
        else:
            previews = [Preview(xy, a, p.k + 1) for a, p in enumerate(profiles)]
        code_list = codes.tolist()
        got = [
            Command(turn, speed, preview)
            if code >= 0
            else Command(nom.turn_rate_rad_s, nom.speed_mps, preview)
            for code, (turn, speed), nom, preview in zip(
                code_list, ts.tolist(), nominals, previews, strict=True
            )
        ]
        self._remember(situations[-1], code_list[-1], batch.w_last, profiles[-1])
        return got


class _Batch:
    """What stays the same for a batch of situations with the same profiles, in order:
    the distinct profiles' ``W`` buffers and candidate tables stacked in one array each,
    padded to the largest (``W``, ``T``), each situation's profile index in them
    (``pidx``), whether every profile has the largest sample count (``same_k``), the
    kernel's output buffers (read out before the call returns, so reused) and the
    constant inputs of a batch without obstacles or without per-situation neighbours."""

    def __init__(self, profiles: Sequence[_Profile]) -> None:
        self.profiles = tuple(profiles)  # held: the cache is keyed by their identity
        n = len(profiles)
        uniq = list({id(p): p for p in profiles}.values())
        shape = [max(p.T.shape[d] for p in uniq) for d in range(3)]
        tall = np.zeros((len(uniq), *shape))
        wp = np.zeros((len(uniq), max(len(p.W) for p in uniq)))
        for i, p in enumerate(uniq):
            a, b, c = p.T.shape
            tall[i, :a, :b, :c] = p.T
            wp[i, : len(p.W)] = p.W
        index = {id(p): i for i, p in enumerate(uniq)}
        self.pidx = np.array([index[id(p)] for p in profiles], dtype=np.int64)
        k_max = max(p.k for p in uniq)
        self.W, self.T = wp, tall
        self.same_k = all(p.k == k_max for p in uniq)
        self.w_last = wp[int(self.pidx[-1])]
        self.codes = np.empty(n, dtype=np.int64)
        self.ts = np.empty((n, 2))
        self.k1 = k_max + 1
        self.no_obstacles = np.full(n, -1, dtype=np.int64)
        self.no_own = np.full(n, -1, dtype=np.int64)


def warm_up() -> None:
    """Load the compiled kernel now rather than in the first tick (compiled the very first
    time, a few seconds; then loaded from numba's cache): one decision of each vehicle kind
    with a neighbour and an unknown obstacle runs every path of the kernel."""
    global _warm
    if _warm:
        return
    _warm = True
    from uavfleet.avoidance.base import Neighbour
    from uavfleet.world import UAVState

    av = PotentialFieldAvoider()
    square = Polygon([(5.0, -2.0), (9.0, -2.0), (9.0, 2.0), (5.0, 2.0)])
    for kind, speed in ((VehicleKind.FIXED_WING, 10.0), (VehicleKind.MULTIROTOR, 5.0)):
        spec = UAVSpec("w", (0.0, 0.0), 0.0, speed, kind, math.radians(40.0), 2.0)
        sit = Situation(
            state=UAVState("w", 0.0, (0.0, 0.0), 0.0, speed),
            spec=spec,
            waypoint=(50.0, 0.0),
            obstacles=(ObstacleView("o", square),),
            neighbours=(Neighbour("n", (8.0, 3.0), (-1.0, 0.0)),),
            margin_m=1.0,
        )
        av.command(sit)
        av.command_many([sit])
        av.command_many([sit], Crowd(np.array([[8.0, 3.0, -1.0, 0.0]]), np.array([-1])))


@AVOIDERS.register("potential_field")
def _make() -> PotentialFieldAvoider:
    return PotentialFieldAvoider()
