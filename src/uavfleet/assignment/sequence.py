"""A sequence planner: whole ordered task lists per UAV that minimise the mission time.

Owns :class:`SequenceAssigner` (registered ``"sequence"``). Where the paper's negotiation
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
2. ``DEFAULT_ITERATIONS`` steps of ruin and recreate under simulated annealing (after SISR, Christiaens & Vanden Berghe,
   2020): remove strings of consecutive tasks from the routes around a seed task (half the
   time a task of the critical route; the routes are the seed's nearest neighbours'), and
   reinsert the removed tasks one by one at their cheapest position over the whole plan
   (random, farthest- or closest-first order; 1 % of positions skipped at random). Every
   position is an edge of one flat edge array, so one insertion is a single vectorised
   O(1)-per-position delta over precomputed distance matrices. A plan is accepted when
   its objective is below the current one plus ``-T ln U``; ``T`` falls geometrically from
   0.2 % to 0.01 % of the starting objective over the event's iterations (low: an event
   has only ~100 iterations, and the next event goes on from its result). The best plan
   seen (the warm start included) is kept, so an event never returns a worse plan than
   the one it started from;
3. 2-opt on every route of the best plan (and the local search again on small instances).

Distances between tasks are assumed symmetric (2-opt reverses route segments).

Determinism: the result depends only on the input and ``seed``: the iteration count is
fixed and the random stream of an event is seeded from ``seed``, the number of UAVs and
tasks and the event time ``t_s`` (ms). The time budget (``budget_s``, else
``config.budget_s``) is only a safety cap on the search (the travel-cost queries before
it do not count): the search stops when it is spent, and only then does the machine's
speed change the result (``Assignment.capped`` says so).
``DEFAULT_ITERATIONS`` is sized to take well under the default 50 ms at 20 UAVs x 200
tasks (benchmarks/task_assignment.py prints the times).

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
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from uavfleet.assignment.base import ASSIGNERS, Assignment, AssignmentProblem, CostOracle
from uavfleet.assignment.costs import capable
from uavfleet.errors import InputError
from uavfleet.world import Point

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
DEFAULT_ITERATIONS = 100
_SMALL = 500  # n x m up to this: the critical-route local search before and after
_SA_TIE = 0.01  # weight of the mean route time in the annealing's acceptance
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

    def insert_all(self, st: _State, pending: list[int]) -> list[int]:
        """Regret-2 insertion of ``pending``; returns the tasks no UAV can take."""
        if not pending:
            return []
        J = np.asarray(pending, dtype=np.intp)
        DJ = self.D[:, J]  # task -> pending task (m), gathered once
        SJ = self.S[:, J]
        blocked = ~self.cap[:, J]
        n, nj = self.n, len(J)
        inv = 1.0 / self.v
        alive = np.ones(nj, dtype=bool)
        delta = np.empty((n, nj))
        pos = np.empty((n, nj), dtype=np.intp)

        def rows(k: int) -> None:
            seq = st.routes[k]
            if not seq:
                delta[k] = SJ[k]
                pos[k] = 0
            else:
                a = np.asarray(seq, dtype=np.intp)
                out = np.empty((len(a) + 1, nj))
                out[0] = SJ[k] + DJ[a[0]] - self.S[k, a[0]]
                if len(a) > 1:
                    out[1:-1] = DJ[a[:-1]] + DJ[a[1:]] - self.D[a[:-1], a[1:]][:, None]
                out[-1] = DJ[a[-1]]
                delta[k] = out.min(0)
                pos[k] = out.argmin(0)
            delta[k, blocked[k]] = math.inf

        for k in range(n):
            rows(k)
        dropped: list[int] = []
        for _ in range(len(J)):
            if 2 * int(alive.sum()) < nj and nj > 16:  # drop the placed columns
                keep = np.flatnonzero(alive)
                J, DJ, SJ, blocked = J[keep], DJ[:, keep], SJ[:, keep], blocked[:, keep]
                delta, pos, alive = delta[:, keep], pos[:, keep], alive[keep]
                nj = len(J)
            mk = float((st.length * inv).max()) if n else 0.0
            scaled = delta * inv[:, None]
            cost = np.maximum(st.length[:, None] * inv[:, None] + scaled, mk)
            cost += self.w * scaled
            cost[:, ~alive] = math.inf
            if n > 1:
                two = np.partition(cost, 1, axis=0)[:2]
                best, second = two[0], two[1]
            else:
                best = cost[0]
                second = np.full_like(best, math.inf)
            with np.errstate(invalid="ignore"):
                regret = np.where(np.isfinite(second), second - best, 1e18)
            regret = np.where(np.isfinite(best), regret, -math.inf)
            regret[~alive] = -math.inf
            c = int(np.argmax(regret))
            if not math.isfinite(regret[c]):
                dropped += [int(J[i]) for i in np.flatnonzero(alive)]
                break
            k = int(np.argmin(cost[:, c]))
            st.routes[k].insert(int(pos[k, c]), int(J[c]))
            st.length[k] += delta[k, c]
            alive[c] = False
            rows(k)
        return dropped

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
        self, st: _State, deadline: float, routes: Sequence[int] | None = None
    ) -> None:
        for k in range(self.n) if routes is None else list(routes):
            self.two_opt(st, k)
        while time.perf_counter() < deadline:
            mv = self.best_critical_move(st)
            if mv is None:
                break
            a, b = self.apply(st, mv[1])
            self.two_opt(st, a)
            self.two_opt(st, b)


class _Lns:
    """Ruin (string removal around a seed) and recreate (greedy insertion with blinks).

    After Christiaens & Vanden Berghe's SISR, on the min-max objective: every insertion
    position of the whole plan is one edge ``(prev, next)`` of a flat edge list, so the cost
    of inserting a task everywhere is one vectorised expression. Node ids: tasks ``0..m-1``,
    UAV ``k``'s start ``m + k``, the open route end ``m + n`` (0 m from everything), and
    ``m + n + 1`` for retired edges (infinitely far from every task).
    """

    def __init__(self, solver: _Solver, rng: np.random.Generator) -> None:
        self.s = solver
        self.rng = rng
        n, m = solver.n, solver.m
        self.end = m + n
        self.dead = m + n + 1
        X = np.full((m + n + 2, m + n + 2), math.inf)
        X[:m, :m] = solver.D
        X[m : m + n, :m] = solver.S
        X[:, self.end] = 0.0
        self.X = X
        self.XT = np.ascontiguousarray(X.T)
        self.pen: F64 | None = (
            None if solver.cap.all() else np.where(solver.cap.T, 0.0, math.inf)
        )  # task x agent: inf where the agent cannot take the task
        k = min(m - 1, _NEIGHBOURS)
        if k >= 1:
            part = np.argpartition(solver.D + np.diag(np.full(m, math.inf)), k - 1, axis=1)[:, :k]
            rows = np.take_along_axis(solver.D, part, axis=1)
            self.near = np.take_along_axis(part, np.argsort(rows, axis=1, kind="stable"), axis=1)
        else:
            self.near = np.zeros((m, 0), dtype=np.intp)
        self.near_l = self.near.tolist()

    # -- flat edges ------------------------------------------------------------------
    def recreate(self, st: _State, pending: list[int], blink: bool = True) -> set[int] | None:
        """Insert ``pending`` one by one at the cheapest position (min-max cost, some
        positions skipped at random); the routes changed, or None if a task fits nowhere.

        Edges live in preallocated arrays: an insertion appends its two new edges and
        retires the old one to the ``dead`` node (infinitely far from every task)."""
        s = self.s
        m, dead, end = s.m, self.dead, self.end
        cap = sum(len(r) for r in st.routes) + s.n + 2 * len(pending)
        Pl: list[int] = []
        Nl: list[int] = []
        Rl: list[int] = []
        for k, r in enumerate(st.routes):
            Pl.append(m + k)
            Pl += r
            Nl += r
            Nl.append(end)
            Rl += [k] * (len(r) + 1)
        E = len(Pl)
        P = np.empty(cap, dtype=np.intp)
        N = np.empty(cap, dtype=np.intp)
        R = np.empty(cap, dtype=np.intp)
        P[:E], N[:E], R[:E] = Pl, Nl, Rl
        X, XT = self.X, self.XT
        PN = np.empty(cap)
        PN[:E] = X[P[:E], N[:E]]
        inv = 1.0 / s.v
        IV = np.empty(cap)
        IV[:E] = inv.take(R[:E])
        w = s.w
        length = st.length
        t = length * inv
        mk = float(t.max())
        touched: set[int] = set()
        pen = self.pen
        # blinks for every insertion drawn at once: +inf at the skipped positions
        if blink:
            blinks = np.where(self.rng.random((len(pending), cap)) < _BLINK, math.inf, 0.0)
        else:
            blinks = np.zeros((1, cap))
        buf = np.empty(cap)
        for i, j in enumerate(pending):
            Re = R[:E]
            delta = XT[j].take(P[:E])
            delta += X[j].take(N[:E])
            delta -= PN[:E]
            nd = delta * IV[:E]
            cost = t.take(Re)
            cost += nd
            np.maximum(cost, mk, out=cost)
            nd *= w
            cost += nd
            if pen is not None:
                cost += pen[j].take(Re)
            tried = np.add(cost, blinks[i if blink else 0, :E], out=buf[:E])
            e = int(np.argmin(tried))
            if not tried[e] < math.inf:
                e = int(np.argmin(cost))
                if not cost[e] < math.inf:
                    return None
            k = int(Re[e])
            a, b = int(P[e]), int(N[e])
            route = st.routes[k]
            route.insert(0 if a >= m else route.index(a) + 1, j)
            length[k] += float(delta[e])
            t[k] = length[k] * inv[k]
            mk = max(mk, float(t[k]))
            touched.add(k)
            P[E], N[E], PN[E], R[E], IV[E] = a, j, X[a, j], k, inv[k]
            P[E + 1], N[E + 1], PN[E + 1], R[E + 1], IV[E + 1] = j, b, X[j, b], k, inv[k]
            P[e], N[e], PN[e] = dead, end, 0.0
            E += 2
        return touched

    def ruin(self, st: _State) -> tuple[_State, list[int]]:
        """Remove strings of consecutive tasks from the routes near a seed task."""
        s, rng = self.s, self.rng
        routes = st.routes
        card = [len(r) for r in routes if r]
        routed = sum(card)
        if routed == 0:
            return _State([list(r) for r in routes], st.length.copy()), []
        where: dict[int, int] = {}
        for k, r in enumerate(routes):
            for j in r:
                where[j] = k
        t = st.length / s.v
        c = int(np.argmax(t))
        if routes[c] and rng.random() < _CRITICAL_SEED:
            seed = routes[c][int(rng.integers(len(routes[c])))]
        else:
            seed = list(where)[int(rng.integers(routed))]
        ls_max = min(float(_MAX_STRING), routed / max(1, len(card)))
        ks_max = 4.0 * _AVG_REMOVED / (1.0 + ls_max) - 1.0
        ks = int(rng.uniform(1.0, ks_max + 1.0))
        new_routes = [list(r) for r in routes]
        removed: list[int] = []
        ruined: set[int] = set()
        for j in [seed, *self.near_l[seed]]:
            if len(ruined) >= ks:
                break
            owner = where.get(j)
            if owner is None or owner in ruined:
                continue
            r = new_routes[owner]
            if j not in r:
                continue
            ell = int(rng.uniform(1.0, min(float(len(r)), ls_max) + 1.0))
            i = r.index(j)
            lo = int(rng.integers(max(0, i - ell + 1), min(i, len(r) - ell) + 1))
            removed.extend(r[lo : lo + ell])
            del r[lo : lo + ell]
            ruined.add(owner)
        length = st.length.copy()
        for k in ruined:
            length[k] = s.route_length(k, new_routes[k])
        return _State(new_routes, length), removed

    def order(self, removed: list[int], st: _State) -> list[int]:
        """SISR's insertion orders: random, far from / close to the nearest start."""
        u = self.rng.random()
        if u < 0.5:
            return [removed[i] for i in self.rng.permutation(len(removed))]
        m = self.s.m
        home = self.X[m : m + self.s.n, removed].min(axis=0)
        idx = np.argsort(-home if u < 0.85 else home, kind="stable")
        return [removed[i] for i in idx]


@ASSIGNERS.register("sequence")
class SequenceAssigner:
    """Ordered task lists per UAV minimising the makespan (module docstring).

    ``iterations``: ruin-and-recreate steps per event (default ``DEFAULT_ITERATIONS``,
    with the time cap); given explicitly, exactly that many and no time cap. ``budget_s``
    overrides ``config.budget_s`` (s of wall time per event), the safety cap of the
    default. ``seed`` (>= 0) seeds the perturbations.
    """

    def __init__(
        self, budget_s: float | None = None, iterations: int | None = None, seed: int = 0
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
        self._memo = _DistanceMemo()

    def assign(self, problem: AssignmentProblem, costs: CostOracle) -> Assignment:
        t0 = time.perf_counter()
        budget = self.budget_s if self.budget_s is not None else problem.config.budget_s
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
        deadline = math.inf if self.iterations is not None else time.perf_counter() + budget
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
        lns = _Lns(solver, rng)
        st = self._construct(solver, lns, st, pending)
        small = solver.n * solver.m <= _SMALL
        if small:
            solver.local_search(st, deadline)
        iterations = self.iterations if self.iterations is not None else DEFAULT_ITERATIONS
        st, capped = self._anneal(solver, lns, st, iterations, deadline)
        for k in range(solver.n):
            solver.two_opt(st, k)
        if small:
            solver.local_search(st, deadline)
        routes = {a.id: tuple(tasks[j].id for j in st.routes[k]) for k, a in enumerate(agents)}
        first = {u: (r[0] if r else None) for u, r in routes.items()}
        return Assignment(
            tasks=first,
            routes=routes,
            costs={a.id: float(st.length[k]) for k, a in enumerate(agents)},
            rounds=1,
            messages=len(agents),
            compute_s=time.perf_counter() - t0,
            capped=capped or time.perf_counter() >= deadline,
        )

    @staticmethod
    def _construct(solver: _Solver, lns: _Lns, st: _State, pending: list[int]) -> _State:
        """Insert the tasks missing from the warm start: regret-2 insertion for a few, the
        cheap greedy insertion (farthest from the fleet first) for many."""
        if len(pending) <= _REGRET_MAX:
            solver.insert_all(st, pending)
            return st
        feasible = [j for j in pending if solver.cap[:, j].any()]
        home = solver.S[:, feasible].min(axis=0)
        order = [feasible[i] for i in np.argsort(-home, kind="stable")]
        trial = _State([list(r) for r in st.routes], st.length.copy())
        touched = lns.recreate(trial, order, blink=False)
        if touched is None:  # some pair unreachable on the way: the careful insertion
            solver.insert_all(st, pending)
            return st
        for k in touched:
            trial.length[k] = solver.route_length(k, trial.routes[k])
        return trial

    @staticmethod
    def _anneal(
        solver: _Solver, lns: _Lns, st: _State, iterations: int, deadline: float
    ) -> tuple[_State, bool]:
        """Ruin and recreate under simulated annealing on the objective: the best plan, and
        whether the deadline cut the iterations short."""
        if iterations <= 0 or sum(len(r) for r in st.routes) < 2:
            return st, time.perf_counter() >= deadline
        rng = lns.rng
        sa_w = _SA_TIE / max(1, solver.n)

        def accept_value(length: F64) -> float:
            t = length / solver.v
            return float(t.max() + sa_w * t.sum())

        cur, f_cur = st, accept_value(st.length)
        best, f_best = cur, solver.objective(st.length)
        t0, tf = _T0 * f_cur, _TF * f_cur
        for it in range(iterations):
            if time.perf_counter() >= deadline:
                return best, True
            temp = t0 * (tf / t0) ** (it / iterations)
            trial, removed = lns.ruin(cur)
            touched = lns.recreate(trial, lns.order(removed, trial)) if removed else None
            if touched is None:
                continue
            for k in touched:  # exact lengths (no drift from summed deltas)
                trial.length[k] = solver.route_length(k, trial.routes[k])
            f = accept_value(trial.length)
            if f < f_cur - temp * math.log(1.0 - rng.random()):
                cur, f_cur = trial, f
                fb = solver.objective(trial.length)
                if fb < f_best - _IMPROVE:
                    best, f_best = trial, fb
        return best, False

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
