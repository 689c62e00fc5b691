"""A sequence planner: whole ordered task lists per UAV that minimise the mission time.

Owns :class:`SequenceAssigner` (registered ``"sequence"``); one module because the
construction, the numpy local search and the driver of the compiled annealing share the
solver state (the compiled kernels themselves are in :mod:`uavfleet.assignment._kernel`).
Where the paper's negotiation
gives each UAV one task per event, this plans every UAV's full route (an open route from
its current position through its tasks; it does not return) and minimises the makespan
``max_k L_k / v_k`` (``L_k``: route length in m along the oracle distances, ``v_k``: speed
in m/s), with ``0.01 * mean_k L_k / v_k`` added to break ties towards shorter routes.
Capabilities are hard constraints (a typed task only goes to a UAV with that type);
``J_character`` of Eq. 1 does not enter the makespan.

Algorithm, per event:

1. start from ``problem.previous_routes`` (the last event's plan, completed tasks removed,
   so most of the plan survives an event) and insert every task not in it: regret-2
   insertion (cost: makespan increase plus the tie-break term) for up to ``_REGRET_MAX``
   tasks, else greedy cheapest insertion, farthest-from-the-fleet first (the cold start);
   on small instances (``n * m <= _SMALL``) a local search follows: 2-opt inside each
   route and relocate / swap / tail exchange (2-opt*) between the critical (longest)
   route and every other, best improvement;
2. ``default_iterations(n, m)`` steps of ruin and recreate under simulated annealing
   (after SISR, Christiaens & Vanden Berghe, 2020): remove strings of consecutive tasks
   from the routes around a seed task (half the time a task of the critical route; the
   routes are the seed's nearest neighbours'), reinsert the removed tasks one by one at
   their cheapest position (random, farthest- or closest-first order; 1 % of positions
   skipped at random), then 2-opt every route that changed. The positions tried are all
   of the plan's on small plans, and on large ones (``granularity``) every route's first
   and last and those next to the task's 20 nearest tasks, where nearly every best
   insertion lies: at 20 x 200 that is 80 positions instead of 220. A plan is
   accepted when its objective is below the current one plus ``-T ln U``; ``T`` falls
   geometrically from 0.2 % to 0.01 % of the starting objective over the event's
   iterations (low: the next event goes on from this one's result); a cold start (no task
   of the plan known from the last event: the mission's first plan, made before take-off)
   runs ``_COLD_FACTOR`` (4) times as many steps. The best plan seen
   (the warm start included) is kept, so an event never returns a worse plan than the
   one it started from. This loop is compiled (numba, :mod:`uavfleet.assignment._kernel`):
   a step costs about 6 microseconds at 20 UAVs x 200 tasks, so an event affords some
   2500 of them where the same loop in numpy afforded about 100;
3. 2-opt on every route of the best plan (and the local search again on small instances).

Distances between tasks are assumed symmetric (2-opt reverses route segments).

Determinism: the result depends only on the input and ``seed``, never on the machine or
its load: the work per event is a step budget (``default_iterations``, a function of the
instance's size), and the random streams of an event are seeded from ``seed``, the number
of UAVs and tasks and the event time ``t_s`` (ms). There is no wall-clock cap by default
(``config.budget_s`` is not read). ``budget_s``, given to the constructor, opts in to one
as a safety net: the search then stops when that much wall time is spent (the
travel-cost queries before it do not count), and the result, which then depends on the
machine's speed, says so (``Assignment.capped``). ``default_iterations`` is sized to take
about 15 ms per event at 20 UAVs x 200 tasks (benchmarks/task_assignment.py prints the
times).

Decentralising it: every step only needs the shared state (UAV positions and speeds, open
tasks, the previous plan), which each UAV already broadcasts once per event. As the
result is deterministic, every UAV computes the same plan locally and flies its own route
(implicit coordination); the UAVs then exchange a digest of the plan and fall back to the
negotiation if digests differ. The counts reported per event are that scheme's: one
round, ``n`` state broadcasts.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from uavfleet.assignment import _kernel
from uavfleet.assignment.base import (
    ASSIGNERS,
    Agent,
    Assignment,
    AssignmentProblem,
    CostOracle,
)
from uavfleet.assignment.costs import EuclideanCosts, capable
from uavfleet.errors import InputError
from uavfleet.world import Point, Task

F64 = npt.NDArray[np.float64]
TIE_WEIGHT = 0.01
_IMPROVE = 1e-9
_NEIGHBOURS = 40  # neighbour list length per task (string removal around a seed)
_AVG_REMOVED = 10.0  # SISR: average number of tasks removed per ruin
_MAX_STRING = 10  # SISR: longest string removed from one route
_BLINK = 0.01  # probability of skipping an insertion position (SISR's blinks)
_CRITICAL_SEED = 0.5  # probability that the ruin seed lies on the critical route
_T0 = 0.002  # simulated annealing temperature, start and end, relative to the objective
_TF = 0.0001
_EVALS = 500_000  # step-cost units per event (default_iterations)
_MIN_ITERATIONS = 200
_PER_TASK = 100
_MAX_ITERATIONS = 10_000
_SMALL = 500  # n x m up to this: the critical-route local search before and after
_GRANULAR = 20  # granular insertions: around each task's G nearest (granularity)
_SA_TIE = 0.01  # weight of the mean route time in the annealing's acceptance
_CHUNK = 256  # iterations between two looks at the clock
_COLD_FACTOR = 4  # a cold start's steps, in default_iterations (the mission's first plan)
_REGRET_MAX = 300  # more pending tasks than this: greedy insertion instead of regret-2


class _DistanceMemo:
    """Task-to-task distances, reused across events while the task set only shrinks."""

    def __init__(self) -> None:
        self.key: tuple[int, object] | None = None
        self.index: dict[Point, int] = {}
        self.matrix: F64 = np.zeros((0, 0))

    def get(self, oracle: CostOracle, points: Sequence[Point]) -> F64:
        key = (id(oracle), getattr(oracle, "version", None))
        if key == self.key and all(p in self.index for p in points):
            idx = np.fromiter((self.index[p] for p in points), dtype=np.intp, count=len(points))
            return self.matrix[np.ix_(idx, idx)]
        mat = np.asarray(oracle.costs(points, points), dtype=np.float64)
        self.key = key
        self.index = {p: i for i, p in enumerate(points)}
        self.matrix = mat
        return mat


Move = tuple[str, int, int, int, int]  # (kind, critical route, its position, other, position)


@dataclass
class _State:
    """Routes (lists of task indices per agent) with their lengths (m)."""

    routes: list[list[int]]
    length: F64


class _Solver:
    def __init__(self, start: F64, dist: F64, speed: F64, cap: npt.NDArray[np.bool_]) -> None:
        self.S = np.where(cap, start, math.inf)  # agent -> task (m)
        self.D = dist  # task -> task (m)
        self.v = speed
        self.cap = cap & np.isfinite(self.S)
        self.n, self.m = self.S.shape
        self.w = TIE_WEIGHT / max(1, self.n)

    # -- evaluation ------------------------------------------------------------------
    def route_length(self, k: int, seq: Sequence[int]) -> float:
        if not seq:
            return 0.0
        a = np.asarray(seq, dtype=np.intp)
        return float(self.S[k, a[0]] + self.D[a[:-1], a[1:]].sum())

    def objective(self, length: F64) -> float:
        t = length / self.v
        return float(t.max() + self.w * t.sum()) if len(t) else 0.0

    # -- insertion -------------------------------------------------------------------
    def insertion(self, k: int, seq: Sequence[int], tasks: F64 | npt.NDArray[np.intp]) -> F64:
        """Matrix (positions x tasks) of the length increase of inserting each task."""
        J = np.asarray(tasks, dtype=np.intp)
        if not seq:
            out = self.S[k, J][None, :].copy()
        else:
            a = np.asarray(seq, dtype=np.intp)
            first = self.S[k, J] + self.D[J, a[0]] - self.S[k, a[0]]
            rows = [first[None, :]]
            if len(a) > 1:
                mid = (
                    self.D[np.ix_(a[:-1], J)]
                    + self.D[np.ix_(a[1:], J)]
                    - self.D[a[:-1], a[1:]][:, None]
                )
                rows.append(mid)
            rows.append(self.D[a[-1], J][None, :])
            out = np.vstack(rows)
        out[:, ~self.cap[k, J]] = math.inf
        return np.asarray(out, dtype=np.float64)

    # -- intra-route -----------------------------------------------------------------
    def _node_matrix(self, k: int, seq: Sequence[int]) -> F64:
        """Distances among [start, tasks..., open end] (open end: 0 from everything)."""
        a = np.asarray(seq, dtype=np.intp)
        L = len(a)
        M = np.zeros((L + 2, L + 2))
        M[0, 1 : L + 1] = self.S[k, a]
        M[1 : L + 1, 1 : L + 1] = self.D[np.ix_(a, a)]
        return M

    def two_opt(self, st: _State, k: int) -> bool:
        seq = st.routes[k]
        changed = False
        while len(seq) >= 2:
            L = len(seq)
            M = self._node_matrix(k, seq)
            i, j = np.triu_indices(L + 1, 1)
            keep = i >= 1
            i, j = i[keep], j[keep]
            delta = M[i - 1, j] + M[i, j + 1] - M[i - 1, i] - M[j, j + 1]
            b = int(np.argmin(delta))
            if delta[b] >= -_IMPROVE * max(1.0, st.length[k]):
                break
            ii, jj = int(i[b]), int(j[b])
            seq[ii - 1 : jj] = seq[ii - 1 : jj][::-1]
            st.length[k] = self.route_length(k, seq)
            changed = True
        return changed

    # -- inter-route -----------------------------------------------------------------
    def _removal_gain(self, k: int, seq: Sequence[int]) -> F64:
        M = self._node_matrix(k, seq)
        p = np.arange(1, len(seq) + 1)
        return np.asarray(M[p - 1, p] + M[p, p + 1] - M[p - 1, p + 1], dtype=np.float64)

    def best_critical_move(self, st: _State) -> tuple[float, Move] | None:
        t = st.length / self.v
        c = int(np.argmax(t))
        cs = st.routes[c]
        if not cs:
            return None
        f0 = self.objective(st.length)
        best: tuple[float, Move] | None = None
        ca = np.asarray(cs, dtype=np.intp)
        gain_c = self._removal_gain(c, cs)
        Mc = self._node_matrix(c, cs)
        Lc = len(cs)
        total_t = float(t.sum())
        order = np.argsort(-t)
        for k in range(self.n):
            if k == c:
                continue
            others = next((float(t[o]) for o in order if o != c and o != k), 0.0)
            ks = st.routes[k]
            ka = np.asarray(ks, dtype=np.intp)
            base_sum = total_t - t[c] - t[k]
            # relocate a task of c into k
            ins = self.insertion(k, ks, ca)
            d_k = ins.min(0)
            new_c = (st.length[c] - gain_c) / self.v[c]
            new_k = (st.length[k] + d_k) / self.v[k]
            f = np.maximum(np.maximum(new_c, new_k), others) + self.w * (base_sum + new_c + new_k)
            p = int(np.argmin(f))
            if f[p] < f0 - _IMPROVE and (best is None or f[p] < best[0]):
                best = (float(f[p]), ("relocate", c, p, k, int(ins[:, p].argmin())))
            if not ks:
                continue
            Mk = self._node_matrix(k, ks)
            Lk = len(ks)
            pc = np.arange(1, Lc + 1)
            pk = np.arange(1, Lk + 1)
            # swap: task at c[p] <-> k[q]; replacement cost in each route
            prev_c = np.concatenate([[-1], ca[:-1]])
            next_c = np.concatenate([ca[1:], [-1]])
            prev_k = np.concatenate([[-1], ka[:-1]])
            next_k = np.concatenate([ka[1:], [-1]])
            rep_c = (
                self._replace(c, prev_c, next_c, ka) - (Mc[pc - 1, pc] + Mc[pc, pc + 1])[:, None]
            )  # (Lc, Lk): put k[q] at c's position p
            rep_k = (
                self._replace(k, prev_k, next_k, ca) - (Mk[pk - 1, pk] + Mk[pk, pk + 1])[:, None]
            )  # (Lk, Lc)
            new_c2 = (st.length[c] + rep_c) / self.v[c]
            new_k2 = (st.length[k] + rep_k.T) / self.v[k]
            f2 = np.maximum(np.maximum(new_c2, new_k2), others) + self.w * (
                base_sum + new_c2 + new_k2
            )
            idx = int(np.argmin(f2))
            if f2.flat[idx] < f0 - _IMPROVE and (best is None or f2.flat[idx] < best[0]):
                best = (float(f2.flat[idx]), ("swap", c, idx // Lk, k, idx % Lk))
            # tail exchange (2-opt*): c[:p] + k[q:], k[:q] + c[p:]
            f3, move = self._tail_exchange(st, c, k, others, base_sum)
            if f3 < f0 - _IMPROVE and (best is None or f3 < best[0]):
                best = (f3, move)
        return best

    def _replace(
        self,
        k: int,
        prev: npt.NDArray[np.intp],
        nxt: npt.NDArray[np.intp],
        new: npt.NDArray[np.intp],
    ) -> F64:
        """(positions x new tasks): length of prev->new->next links in route k."""
        into = np.where(
            (prev < 0)[:, None], self.S[k, new][None, :], self.D[np.maximum(prev, 0)][:, new]
        )
        out = np.where((nxt < 0)[:, None], 0.0, self.D[np.maximum(nxt, 0)][:, new])
        res = into + out
        res[:, ~self.cap[k, new]] = math.inf
        return np.asarray(res, dtype=np.float64)

    def _prefix(self, k: int, seq: Sequence[int]) -> F64:
        a = np.asarray(seq, dtype=np.intp)
        if not len(a):
            return np.zeros(1)
        legs = np.concatenate([[self.S[k, a[0]]], self.D[a[:-1], a[1:]]])
        return np.concatenate([[0.0], np.cumsum(legs)])

    def _tail_exchange(
        self, st: _State, c: int, k: int, others: float, base_sum: float
    ) -> tuple[float, Move]:
        cs, ks = st.routes[c], st.routes[k]
        ca, ka = np.asarray(cs, dtype=np.intp), np.asarray(ks, dtype=np.intp)
        Pc, Pk = self._prefix(c, cs), self._prefix(k, ks)  # length of the first p nodes
        # suffix within the tail (excluding link into it): Pc[-1] - Pc[p+1] for tail c[p:]
        Lc, Lk = len(ca), len(ka)
        # tails start at p in 0..Lc (p == Lc: empty tail)
        tail_c = np.concatenate([Pc[-1] - Pc[1:], [0.0]])  # internal length of c[p:]
        tail_k = np.concatenate([Pk[-1] - Pk[1:], [0.0]])
        # capability of the receiving agent for whole tails
        ok_c_for_k = np.concatenate([np.flip(np.cumprod(np.flip(self.cap[k, ca]))), [1]]).astype(
            bool
        )
        ok_k_for_c = np.concatenate([np.flip(np.cumprod(np.flip(self.cap[c, ka]))), [1]]).astype(
            bool
        )
        # link from the last kept node of c (or c's start) to the first node of k's tail
        last_c = np.concatenate([[-1], ca])  # kept prefix c[:p] ends at index p-1
        last_k = np.concatenate([[-1], ka])
        first_k = np.concatenate([ka, [-1]])
        first_c = np.concatenate([ca, [-1]])
        link_c = self._link(c, last_c, first_k)  # (Lc+1, Lk+1)
        link_k = self._link(k, last_k, first_c)  # (Lk+1, Lc+1)
        new_c = (Pc[:, None] + link_c + tail_k[None, :]) / self.v[c]
        new_k = (Pk[:, None] + link_k + tail_c[None, :]) / self.v[k]
        new_k = new_k.T  # (Lc+1, Lk+1): [p, q]
        feas = ok_k_for_c[None, :] & ok_c_for_k[:, None]
        f = np.maximum(np.maximum(new_c, new_k), others) + self.w * (base_sum + new_c + new_k)
        f = np.where(feas, f, math.inf)
        f[Lc, Lk] = math.inf  # both tails empty: no change
        idx = int(np.argmin(f))
        return float(f.flat[idx]), ("tails", c, idx // (Lk + 1), k, idx % (Lk + 1))

    def _link(self, k: int, last: npt.NDArray[np.intp], first: npt.NDArray[np.intp]) -> F64:
        fi = np.maximum(first, 0)
        from_start = self.S[k, fi][None, :]
        from_task = self.D[np.maximum(last, 0)][:, fi]
        out = np.where((last < 0)[:, None], from_start, from_task)
        out = np.where((first < 0)[None, :], 0.0, out)
        return np.asarray(out, dtype=np.float64)

    def apply(self, st: _State, move: Move) -> tuple[int, int]:
        kind, c, p, k, q = move
        cs, ks = st.routes[c], st.routes[k]
        if kind == "relocate":
            task = cs.pop(p)
            ks.insert(q, task)
        elif kind == "swap":
            cs[p], ks[q] = ks[q], cs[p]
        else:
            st.routes[c], st.routes[k] = cs[:p] + ks[q:], ks[:q] + cs[p:]
        st.length[c] = self.route_length(c, st.routes[c])
        st.length[k] = self.route_length(k, st.routes[k])
        return c, k

    def local_search(
        self,
        st: _State,
        deadline: float = math.inf,
        clock: Callable[[], float] = time.perf_counter,
        routes: Sequence[int] | None = None,
    ) -> bool:
        """2-opt, then the best critical-route move until none improves; True when the
        (opt-in) deadline stopped it first."""
        for k in range(self.n) if routes is None else list(routes):
            self.two_opt(st, k)
        while True:
            if deadline < math.inf and clock() >= deadline:
                return True
            mv = self.best_critical_move(st)
            if mv is None:
                return False
            a, b = self.apply(st, mv[1])
            self.two_opt(st, a)
            self.two_opt(st, b)


def _neighbours(dist: F64) -> npt.NDArray[np.int64]:
    """Each task's ``_NEIGHBOURS`` nearest other tasks, nearest first (ties by index)."""
    m = dist.shape[0]
    k = min(m - 1, _NEIGHBOURS)
    if k < 1:
        return np.zeros((m, 0), dtype=np.int64)
    part = np.argpartition(dist + np.diag(np.full(m, math.inf)), k - 1, axis=1)[:, :k]
    rows = np.take_along_axis(dist, part, axis=1)
    near = np.take_along_axis(part, np.argsort(rows, axis=1, kind="stable"), axis=1)
    return np.ascontiguousarray(near, dtype=np.int64)


_Arrays = tuple[npt.NDArray[np.int64], npt.NDArray[np.int64], F64, npt.NDArray[np.int64]]


def _to_arrays(solver: _Solver, st: _State) -> _Arrays:
    """The plan as the kernel's arrays: routes ``R[k, :cnt[k]]``, lengths, owners."""
    n, m = solver.n, solver.m
    R = np.zeros((n, max(1, m)), dtype=np.int64)
    cnt = np.zeros(n, dtype=np.int64)
    owner = np.full(m, -1, dtype=np.int64)
    for k, r in enumerate(st.routes):
        R[k, : len(r)] = r
        cnt[k] = len(r)
        owner[r] = k
    length = np.array(
        [_kernel.route_length(solver.S, solver.D, R, cnt, k) for k in range(n)], dtype=np.float64
    )
    return R, cnt, length, owner


def _from_arrays(R: npt.NDArray[np.int64], cnt: npt.NDArray[np.int64], length: F64) -> _State:
    routes = [[int(j) for j in R[k, : cnt[k]]] for k in range(len(cnt))]
    return _State(routes, np.array(length, dtype=np.float64))


def granularity(n: int, m: int) -> int:
    """Neighbours per task that the insertions look around (0: every position): granular
    once the plan has many more positions than that (``m >= 2 n + 100``)."""
    return _GRANULAR if m >= 2 * n + 100 else 0


def default_iterations(n: int, m: int) -> int:
    """Ruin-and-recreate steps per event for ``n`` UAVs and ``m`` tasks, sized to a
    near-constant time per event (about 15 ms on the benchmark machine). A step's cost was
    measured as about ``33 + u`` units with ``u = 2 n + P + (m / n)^2 / 2``: ``P`` the
    positions an insertion evaluates (``m``, or ``2 n + 2 G`` when granular), the last
    term the 2-opt of the changed routes. The count is ``_EVALS / (33 + u)``, clipped to
    [``_MIN_ITERATIONS``, ``min(_MAX_ITERATIONS, _PER_TASK * m)``] (about 2500 at 20 x
    200, 1050 at 50 x 1000)."""
    g = granularity(n, m)
    positions = 2 * n + 2 * g if g else m
    u = 2 * n + positions + (m / max(1, n)) ** 2 / 2
    its = int(_EVALS // (33 + u))
    return int(min(_MAX_ITERATIONS, _PER_TASK * m, max(_MIN_ITERATIONS, its)))


_warm = False


def warm_up() -> None:
    """Load the compiled kernels now rather than in the first event: about 0.2-0.3 s once
    per process (a few seconds the very first time, compiling them). Every
    :class:`SequenceAssigner` calls it when it is made, so the first event's time is the
    planner's own."""
    global _warm
    if _warm:
        return
    _warm = True  # before the assigner below, whose constructor calls this again
    agents = (Agent("a", (0.0, 0.0), speed_mps=1.0), Agent("b", (3.0, 0.0), speed_mps=1.0))
    tasks = tuple(Task(f"t{i}", (float(i), 1.0 + i % 2)) for i in range(4))
    SequenceAssigner(iterations=20).assign(AssignmentProblem(agents, tasks), EuclideanCosts())
    # the greedy construction (many tasks at once) is the one kernel that did not run
    solver = _Solver(np.ones((1, 2)), np.zeros((2, 2)), np.ones(1), np.ones((1, 2), dtype=bool))
    R, cnt, length, owner = _to_arrays(solver, _State([[]], np.zeros(1)))
    _kernel.recreate(
        solver.S, solver.D, R, cnt, length, owner, np.ones(1), 0.0, np.arange(2), 2, 0.0,
        np.zeros(1, dtype=np.bool_),
    )  # fmt: skip


@ASSIGNERS.register("sequence", make=lambda config, seed: SequenceAssigner(seed=seed % 2**31))
class SequenceAssigner:
    """Ordered task lists per UAV minimising the makespan (module docstring).

    ``iterations``: ruin-and-recreate steps per event (default ``default_iterations``).
    ``budget_s`` (s of wall time per event; default None: no cap) opts in to a safety cap
    read from ``clock`` (s, monotonic); when it cuts the search short the result says so
    (``capped``) and depends on the machine's speed. ``seed`` (>= 0) seeds the
    perturbations.
    """

    def __init__(
        self,
        budget_s: float | None = None,
        iterations: int | None = None,
        seed: int = 0,
        clock: Callable[[], float] = time.perf_counter,
    ) -> None:
        if budget_s is not None and not budget_s >= 0:
            raise InputError(f"budget_s: must be >= 0, got {budget_s}")
        if iterations is not None and iterations < 0:
            raise InputError(f"iterations: must be >= 0, got {iterations}")
        if seed < 0:
            raise InputError(f"seed: must be >= 0, got {seed}")
        self.budget_s = budget_s
        self.iterations = iterations
        self.seed = seed
        self.clock = clock
        self._memo = _DistanceMemo()
        warm_up()

    def assign(self, problem: AssignmentProblem, costs: CostOracle) -> Assignment:
        t0 = time.perf_counter()
        agents, tasks = problem.agents, problem.tasks
        empty: dict[str, str | None] = {a.id: None for a in agents}
        if not agents or not tasks:
            return Assignment(
                tasks=empty, routes={a.id: () for a in agents}, messages=len(agents), rounds=1
            )
        start = np.asarray(
            costs.costs([a.position for a in agents], [t.position for t in tasks]), dtype=np.float64
        )
        dist = self._memo.get(costs, [t.position for t in tasks])
        # the cap covers the search, not the travel-cost queries (path planning) before it
        clock = self.clock
        deadline = math.inf if self.budget_s is None else clock() + self.budget_s
        if all(t.type is None for t in tasks) and not any(a.excluded_tasks for a in agents):
            cap = np.ones((len(agents), len(tasks)), dtype=bool)
        else:
            cap = np.array([[capable(a, t) for t in tasks] for a in agents], dtype=bool)
        speed = np.array([a.speed_mps for a in agents], dtype=np.float64)
        solver = _Solver(start, dist, speed, cap)
        st = self._warm_start(solver, problem)
        placed = {j for r in st.routes for j in r}
        pending = [j for j in range(len(tasks)) if j not in placed]
        # a fresh stream per event (the same perturbations every event would be wasted),
        # derived from the shared state only, so every UAV can derive it too
        rng = np.random.default_rng(
            [self.seed, len(agents), len(tasks), round(problem.t_s * 1000.0) % 2**32]
        )
        _kernel.seed_stream(int(rng.integers(2**31)))
        cold = len(pending) == solver.m  # nothing to go on from: the mission's first plan
        st = self._construct(solver, st, pending)
        small = solver.n * solver.m <= _SMALL
        early = small and solver.local_search(st, deadline, clock)
        if self.iterations is not None:
            iterations = self.iterations
        else:  # the first plan, with nothing to go on from, sets the course: more steps
            iterations = default_iterations(solver.n, solver.m) * (_COLD_FACTOR if cold else 1)
        st, capped = self._anneal(solver, st, iterations, deadline, clock)
        capped |= early
        if small:
            capped |= solver.local_search(st, deadline, clock)
        routes = {a.id: tuple(tasks[j].id for j in st.routes[k]) for k, a in enumerate(agents)}
        first = {u: (r[0] if r else None) for u, r in routes.items()}
        return Assignment(
            tasks=first,
            routes=routes,
            costs={a.id: float(st.length[k]) for k, a in enumerate(agents)},
            rounds=1,
            messages=len(agents),
            compute_s=time.perf_counter() - t0,
            capped=capped,
        )

    @staticmethod
    def _construct(solver: _Solver, st: _State, pending: list[int]) -> _State:
        """Insert the tasks missing from the warm start: regret-2 insertion for up to
        ``_REGRET_MAX`` of them, else cheapest insertion, farthest from the fleet first
        (the regret insertion takes over if that gets stuck on an unreachable pair)."""
        if not pending:
            return st
        R, cnt, length, owner = _to_arrays(solver, st)
        inv = 1.0 / solver.v
        if len(pending) > _REGRET_MAX:
            feasible = [j for j in pending if solver.cap[:, j].any()]
            home = solver.S[:, feasible].min(axis=0)
            order = np.array(
                [feasible[i] for i in np.argsort(-home, kind="stable")], dtype=np.int64
            )
            trial = (R.copy(), cnt.copy(), length.copy(), owner.copy())
            touched = np.zeros(solver.n, dtype=np.bool_)
            tR, tcnt, tlength, towner = trial
            if _kernel.recreate(
                solver.S, solver.D, tR, tcnt, tlength, towner, inv, solver.w,
                order, len(order), 0.0, touched,
            ):  # fmt: skip
                for k in np.flatnonzero(touched):
                    tlength[k] = _kernel.route_length(solver.S, solver.D, tR, tcnt, k)
                return _from_arrays(tR, tcnt, tlength)
        _kernel.regret_insert(
            solver.S, solver.D, R, cnt, length, owner, inv, solver.w,
            np.asarray(pending, dtype=np.int64),
        )  # fmt: skip
        for r in range(solver.n):
            length[r] = _kernel.route_length(solver.S, solver.D, R, cnt, r)
        return _from_arrays(R, cnt, length)

    @staticmethod
    def _anneal(
        solver: _Solver,
        st: _State,
        iterations: int,
        deadline: float,
        clock: Callable[[], float],
    ) -> tuple[_State, bool]:
        """Ruin and recreate under simulated annealing on the objective (compiled, in
        :mod:`uavfleet.assignment._kernel`), then 2-opt on every route of the best plan:
        that plan, and whether the deadline cut the iterations short (the clock is read
        every ``_CHUNK`` iterations)."""
        R, cnt, length, owner = _to_arrays(solver, st)
        inv = np.ascontiguousarray(1.0 / solver.v, dtype=np.float64)
        w = solver.w
        capped = False
        best = (R, cnt, length, owner)
        if iterations > 0 and int(cnt.sum()) >= 2:
            sa_w = _SA_TIE / max(1, solver.n)
            home = np.ascontiguousarray(solver.S.min(axis=0), dtype=np.float64)
            near = _neighbours(solver.D)
            g = float(granularity(solver.n, solver.m))
            params = np.array([_AVG_REMOVED, _MAX_STRING, _BLINK, _CRITICAL_SEED, _T0, _TF, 1.0, g])
            f_cur = float(_kernel.objective(length, inv, sa_w))
            state = np.array([f_cur, float(_kernel.objective(length, inv, w)), f_cur])
            scratch = (R.copy(), cnt.copy(), length.copy(), owner.copy())
            best = (R.copy(), cnt.copy(), length.copy(), owner.copy())
            for it0 in range(0, iterations, _CHUNK):
                if deadline < math.inf and clock() >= deadline:
                    capped = True
                    break
                _kernel.anneal(
                    solver.S, solver.D, inv, w, sa_w, near, home, params,
                    R, cnt, length, owner, *scratch, *best,
                    state, it0, min(it0 + _CHUNK, iterations), iterations,
                )  # fmt: skip
        BR, bcnt, blength, _ = best
        for k in range(solver.n):
            _kernel.two_opt(solver.S, solver.D, BR, bcnt, blength, k)
        return _from_arrays(BR, bcnt, blength), capped

    @staticmethod
    def _warm_start(solver: _Solver, problem: AssignmentProblem) -> _State:
        index = {t.id: j for j, t in enumerate(problem.tasks)}
        used: set[int] = set()
        routes: list[list[int]] = []
        for k, a in enumerate(problem.agents):
            seq: list[int] = []
            for tid in problem.previous_routes.get(a.id, ()):
                j = index.get(tid)
                if j is not None and j not in used and solver.cap[k, j]:
                    seq.append(j)
                    used.add(j)
            routes.append(seq)
        length = np.array(
            [solver.route_length(k, r) for k, r in enumerate(routes)], dtype=np.float64
        )
        return _State(routes, length)
