"""The paper's negotiation-based task assignment (§3, Fig. 1) as a message exchange.

Each UAV is a :class:`NegotiationAgent`, a small pure state machine that knows only its own
cost row (it "calculates the cost individually", Fig. 1) and what it has heard. A
synchronous driver (:func:`negotiate_detailed`) runs exchanges until nobody has anything
left to say; a later process-per-UAV version replaces the driver by a message bus and keeps
the agents unchanged.

One exchange:

1. every agent without a task that still has a task it could win broadcasts
   ``Bid(uav, task, cost)`` to all other agents (one message, ``n - 1`` deliveries);
2. every agent applies the same rule to the bids it received and to the standing claims it
   knows: a task goes to the lowest ``(cost, uav id)``. No extra message is needed because
   every agent sees the same bids. A bid that wins becomes the standing claim on the task;
   a bidder that loses, or a standing holder that is outbid ("forced to choose a task other
   than A", §3), drops that task for good and bids again in the next exchange.

An agent never bids on a task whose standing claim it cannot beat and never bids ``inf``
(infeasible); an agent with no task left loiters (``None``). The process ends after the
first exchange in which nobody bids. Costs are ``J`` of Eq. 1 (any unit, lower is better).

Counting: ``exchanges`` is the number of bid broadcasts rounds; ``rounds`` counts the
exchanges in which at least one conflict (two parties for one task) had to be resolved, i.e.
the "negotiations" of Fig. 1 (its final, uncontested choice of task B is the third
exchange but no negotiation). ``messages`` counts broadcasts (one per bid), ``deliveries``
point-to-point receptions.

Tie-breaks are total and deterministic: pairs are ordered by ``(cost, uav id, task id)``
(ids ordered as sorted labels: ints before strings, each in natural order). An agent picks
among equal costs the lower task id; a task goes among equal costs to the lower uav id.

Equivalence: this is deferred acceptance with UAVs proposing, and both sides rank by the
same pair order, so the outcome is the unique stable matching, which is exactly the greedy
matching that takes the cheapest remaining feasible ``(cost, uav id, task id)`` pair first
(tested, ties included). It is not the minimum-sum matching in general.
"""

from __future__ import annotations

import functools
import math
import time
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from uavfleet.assignment.base import (
    ASSIGNERS,
    Assignment,
    AssignmentProblem,
    CostOracle,
)
from uavfleet.assignment.costs import character_costs, cost_matrix
from uavfleet.assignment.labels import CostsInput, Label, label_key
from uavfleet.assignment.labels import normalise as _normalise

if TYPE_CHECKING:
    from uavfleet.environment import LossyChannel


@dataclass(frozen=True, order=True)
class Bid:
    """A broadcast: ``uav`` claims ``task`` at ``cost``. Internally uav/task are ranks."""

    uav: int
    task: int
    cost: float


class NegotiationAgent:
    """One UAV's side of the negotiation; pure (state changes only in propose/observe).

    ``rank`` is the UAV's position in the sorted fleet ids and ``row[j]`` its own cost for the
    task of rank ``j`` (inf: infeasible). Its knowledge of the others is only what it heard.
    """

    def __init__(self, rank: int, row: Sequence[float]) -> None:
        self.rank = rank
        self.row = [float(c) for c in row]
        arr = np.asarray(self.row, dtype=np.float64)
        order = np.argsort(arr, kind="stable")
        self._order = order[np.isfinite(arr[order])].tolist()
        self._ptr = 0
        self._claims: dict[int, tuple[float, int]] = {}
        self._pending: int | None = None
        self.task: int | None = None

    def propose(self) -> Bid | None:
        """The bid to broadcast this exchange, or None (holding a task, or nothing left)."""
        if self.task is not None:
            return None
        while self._ptr < len(self._order):
            j = self._order[self._ptr]
            c = self.row[j]
            held = self._claims.get(j)
            if held is None or (c, self.rank) < held:
                self._pending = j
                return Bid(self.rank, j, c)
            self._ptr += 1  # claims only get cheaper: this task is lost for good
        return None

    def observe(self, bids: Sequence[Bid]) -> None:
        """Receive every bid of the exchange (own included) and apply the claim rule."""
        for b in bids:
            key = (b.cost, b.uav)
            held = self._claims.get(b.task)
            if held is None or key < held:
                self._claims[b.task] = key
        if self._pending is not None:
            if self._claims[self._pending][1] == self.rank:
                self.task = self._pending
            else:
                self._ptr += 1
            self._pending = None
        elif self.task is not None and self._claims[self.task][1] != self.rank:
            self.task = None  # outbid on a standing claim
            self._ptr += 1


@dataclass(frozen=True)
class ExchangeLog:
    """One exchange: bids broadcast, contested tasks with all their parties (best first),
    the winner of every task bid on, and the agents that lost a bid or a standing claim."""

    index: int
    bids: tuple[tuple[Label, Label, float], ...]
    conflicts: Mapping[Label, tuple[Label, ...]]
    winners: Mapping[Label, Label]
    displaced: tuple[Label, ...]


@dataclass(frozen=True)
class NegotiationResult:
    """``assignment[uav]`` = task or None; ``costs[uav]`` the cost of the claimed task."""

    assignment: Mapping[Label, Label | None]
    costs: Mapping[Label, float]
    log: tuple[ExchangeLog, ...] = field(default=())
    rounds: int = 0
    exchanges: int = 0
    messages: int = 0
    deliveries: int = 0


def exchange_log(
    index: int,
    bids: Sequence[Bid],
    monitor: dict[int, tuple[float, int]],
    u_labels: Sequence[Label],
    t_labels: Sequence[Label],
) -> ExchangeLog:
    """The log entry of one exchange, as any observer of the broadcast bids writes it: who
    contested what (with the standing claim from ``monitor``, best first), the winner of
    every task bid on, and who was displaced. ``monitor`` (task -> best (cost, uav) so far)
    is updated in place. Used by the in-process driver and by each distributed node."""
    parties: dict[int, list[tuple[float, int]]] = {}
    for b in bids:
        parties.setdefault(b.task, []).append((b.cost, b.uav))
    conflicts: dict[Label, tuple[Label, ...]] = {}
    winners: dict[Label, Label] = {}
    displaced: list[int] = []
    for task in sorted(parties):
        ps = list(parties[task])
        if task in monitor:
            ps.append(monitor[task])
        ps.sort()
        monitor[task] = ps[0]
        winners[t_labels[task]] = u_labels[ps[0][1]]
        if len(ps) > 1:
            conflicts[t_labels[task]] = tuple(u_labels[u] for _, u in ps)
            displaced += [u for _, u in ps[1:]]
    return ExchangeLog(
        index=index,
        bids=tuple((u_labels[b.uav], t_labels[b.task], b.cost) for b in bids),
        conflicts=conflicts,
        winners=winners,
        displaced=tuple(u_labels[u] for u in sorted(displaced)),
    )


def negotiate_detailed(
    costs: CostsInput,
    uavs: Sequence[Label] | None = None,
    tasks: Sequence[Label] | None = None,
) -> NegotiationResult:
    """Run the negotiation and keep the per-exchange log (see the module docstring).

    ``costs``: ``{uav: {task: cost}}`` (missing entries are infeasible) or a UAV x task
    matrix with optional ``uavs``/``tasks`` labels (default: row/column indices).
    """
    mat, u_labels, t_labels = _normalise(costs, uavs, tasks)
    n = len(u_labels)
    agents = [NegotiationAgent(i, mat[i].tolist()) for i in range(n)]
    monitor: dict[int, tuple[float, int]] = {}  # the bus' view, for the log only
    log: list[ExchangeLog] = []
    messages = deliveries = rounds = 0
    while True:
        bids = [b for a in agents if (b := a.propose()) is not None]
        if not bids:
            break
        messages += len(bids)
        deliveries += len(bids) * (n - 1)
        for a in agents:
            a.observe(bids)
        entry = exchange_log(len(log) + 1, bids, monitor, u_labels, t_labels)
        rounds += bool(entry.conflicts)
        log.append(entry)
    assignment: dict[Label, Label | None] = {}
    won: dict[Label, float] = {}
    for a in agents:
        u = u_labels[a.rank]
        assignment[u] = None if a.task is None else t_labels[a.task]
        if a.task is not None:
            won[u] = a.row[a.task]
    return NegotiationResult(
        assignment=assignment,
        costs=won,
        log=tuple(log),
        rounds=rounds,
        exchanges=len(log),
        messages=messages,
        deliveries=deliveries,
    )


def negotiate_counts(
    costs: CostsInput,
    uavs: Sequence[Label] | None = None,
    tasks: Sequence[Label] | None = None,
) -> NegotiationResult:
    """:func:`negotiate_detailed`'s outcome and counts (assignment, costs, rounds,
    exchanges, messages, deliveries) without its per-exchange log, in time linear in the
    bids rather than in agents x bids.

    The same exchanges, run once for everybody: every agent hears every bid and applies the
    same rule, so every agent's view of the standing claims is the one shared map kept
    here, and an agent's state is its pointer into its own cost order and its task. A
    claim's holder always holds its task, so the agents outbid in an exchange are exactly
    the previous holders of the claims that changed. Compiled
    (:mod:`uavfleet.assignment._exchange`); tested equal to :func:`negotiate_detailed`
    (ties and infeasible pairs included)."""
    from uavfleet.assignment import _exchange

    mat, u_labels, t_labels = _normalise(costs, uavs, tasks)
    n = len(u_labels)
    mat = np.ascontiguousarray(mat, dtype=np.float64).reshape(n, len(t_labels))
    order = np.ascontiguousarray(np.argsort(mat, axis=1, kind="stable"), dtype=np.int64)
    cnt = np.isfinite(mat).sum(axis=1).astype(np.int64)  # inf sorts last: finite first
    task, rounds, exchanges, messages = _exchange.exchanges(mat, order, cnt)
    return _result(task, mat, u_labels, t_labels, (rounds, exchanges, messages))


def _result(
    task: np.ndarray,
    mat: np.ndarray,
    u_labels: Sequence[Label],
    t_labels: Sequence[Label],
    counts: Iterable[Any],
) -> NegotiationResult:
    """The exchanges' outcome as a result: ``task[i]`` the column UAV ``i`` won (-1:
    none), its cost from ``mat``, and ``counts`` (rounds, exchanges, messages)."""
    assignment: dict[Label, Label | None] = {}
    won: dict[Label, float] = {}
    for i, ti in enumerate(task.tolist()):
        assignment[u_labels[i]] = None if ti < 0 else t_labels[ti]
        if ti >= 0:
            won[u_labels[i]] = float(mat[i, ti])
    rounds, exchanges, messages = (int(x) for x in counts)
    return NegotiationResult(
        assignment=assignment,
        costs=won,
        rounds=rounds,
        exchanges=exchanges,
        messages=messages,
        deliveries=messages * (len(u_labels) - 1),
    )


_known_key = functools.lru_cache(maxsize=1 << 16, typed=True)(label_key)


def _label_key(label: Label) -> tuple[int, int, str]:
    """:func:`label_key`, remembered per id (a run asks for the same ids at every event;
    typed, so ``True`` is not taken for ``1``)."""
    try:
        return _known_key(label)
    except TypeError:  # unhashable: label_key says what is wrong with it
        return label_key(label)


LAZY_CHUNK = 8
"""Pairs an agent asks for at once in :func:`negotiate_lazy` (doubled at every ask)."""
_LB_REL, _LB_ABS = 1e-9, 1e-6
"""The straight distance is shrunk by this much (relative, m) to bound path lengths
that are sums of segments from below whatever their rounding."""


def negotiate_lazy(
    problem: AssignmentProblem, oracle: CostOracle, chunk: int = LAZY_CHUNK
) -> NegotiationResult | None:
    """:func:`negotiate_counts` of Eq. 1 for ``problem`` (what ``cost_matrix`` gives it),
    asking ``oracle`` only for the pairs the exchanges need: the same outcome, costs and
    counts. None (ask the whole matrix) when the oracle cannot answer pairs
    (``pair_costs``: a function of the mask) or ``w_d`` is negative.

    Why it is the same: ``oracle.pair_costs`` gives lengths no shorter than the straight
    line (a path around obstacles, a turn), so ``w_d * |a - t| + w_c * J_character`` bounds
    ``J`` from below, and an agent's bid needs the exact cost only of the tasks whose
    bound is not above its best known bid and whose claim the bound would beat
    (:func:`uavfleet.assignment._exchange.lazy_exchanges`). The exact costs asked are the
    same numbers as the matrix's (the oracle's, then Eq. 1 elementwise)."""
    from uavfleet.assignment import _exchange

    open_pairs = getattr(oracle, "pair_costs", None)
    cfg = problem.config
    if open_pairs is None or not cfg.w_d >= 0.0:
        return None
    agents, tasks = problem.agents, problem.tasks
    ak = [_label_key(a.id) for a in agents]
    tk = [_label_key(t.id) for t in tasks]
    ur = sorted(range(len(agents)), key=ak.__getitem__)
    tr = sorted(range(len(tasks)), key=tk.__getitem__)
    if len({a.id for a in agents}) != len(agents) or len({t.id for t in tasks}) != len(tasks):
        return None  # the matrix path reports the duplicate
    n, m = len(agents), len(tasks)
    origins = [agents[i].position for i in ur]
    dests = [tasks[j].position for j in tr]
    char = character_costs([agents[i] for i in ur], [tasks[j] for j in tr], cfg)
    a = np.asarray(origins, dtype=np.float64).reshape(-1, 2)
    b = np.asarray(dests, dtype=np.float64).reshape(-1, 2)
    far = np.hypot(a[:, None, 0] - b[None, :, 0], a[:, None, 1] - b[None, :, 1])
    with np.errstate(invalid="ignore"):  # 0 * inf where w_c is 0: that pair is known
        extra = np.where(np.isinf(char), 0.0, cfg.w_c * char)
    lb = cfg.w_d * np.maximum(far * (1.0 - _LB_REL) - _LB_ABS, 0.0) + extra
    known = np.isinf(char)
    mat = np.full((n, m), np.inf)
    lost = np.zeros((n, m), dtype=np.bool_)
    task = np.full(n, -1, dtype=np.int64)
    ccost = np.full(m, np.inf)
    cuav = np.full(m, -1, dtype=np.int64)
    counts = np.zeros(3, dtype=np.int64)
    want = np.zeros((n, m), dtype=np.bool_)
    size = max(1, int(chunk))
    ask = None
    while not _exchange.lazy_exchanges(
        mat, known, np.ascontiguousarray(lb), lost, task, ccost, cuav, counts, want, size
    ):
        ii, jj = np.nonzero(want)
        if ask is None:
            ask = open_pairs(origins, dests)
        dist = np.asarray(ask(want), dtype=np.float64)[ii, jj]
        ch = char[ii, jj]
        with np.errstate(invalid="ignore"):
            j = cfg.w_d * dist + np.where(np.isinf(ch), 0.0, cfg.w_c * ch)
        mat[ii, jj] = np.where(np.isinf(ch) | ~np.isfinite(dist), math.inf, j)
        known[ii, jj] = True
        want[ii, jj] = False
        size *= 2
    u_labels = [agents[i].id for i in ur]
    t_labels = [tasks[j].id for j in tr]
    return _result(task, mat, u_labels, t_labels, counts)


def negotiate(
    costs: CostsInput,
    uavs: Sequence[Label] | None = None,
    tasks: Sequence[Label] | None = None,
) -> dict[Label, Label | None]:
    """``{uav: task or None}`` from the paper's negotiation (see the module docstring).

    >>> negotiate({"u1": {"A": 1.0, "B": 2.0}, "u2": {"A": 1.5, "B": 9.0}})
    {'u1': 'A', 'u2': 'B'}
    """
    return dict(negotiate_detailed(costs, uavs, tasks).assignment)


@ASSIGNERS.register("negotiation")
class NegotiationAssigner:
    """The paper's assigner: one task per UAV, costs of Eq. 1 from the injected oracle.

    Every UAV of the problem takes part, busy ones included (their current task is open
    again and they bid from where they are); spare UAVs get ``None`` (loiter).

    ``channel``: the link the messages travel (``environment.comms``, a
    :class:`~uavfleet.environment.LossyChannel`); when it loses or delays messages the
    negotiation runs with the ground as the single writer of awards, acknowledgements and
    retransmission (:mod:`uavfleet.assignment.lossy`, at most ``max_epochs`` round trips
    per phase). None or a perfect link: the exchange of the module docstring.
    """

    def __init__(
        self, channel: LossyChannel[Any] | None = None, max_epochs: int | None = None
    ) -> None:
        self.channel = channel
        self.max_epochs = max_epochs

    def assign(self, problem: AssignmentProblem, costs: CostOracle) -> Assignment:
        t0 = time.perf_counter()
        ch = self.channel
        if (ch is None or not ch.config.enabled) and problem.agents and problem.tasks:
            lazy = negotiate_lazy(problem, costs)
            if lazy is not None:
                return self._assignment(lazy, t0)
        j, _ = cost_matrix(problem, costs)
        uavs = [a.id for a in problem.agents]
        tasks = [t.id for t in problem.tasks]
        ch = self.channel
        if ch is not None and ch.config.enabled:
            from uavfleet.assignment.lossy import DEFAULT_MAX_EPOCHS, negotiate_lossy

            lossy = negotiate_lossy(
                j,
                ch,
                uavs=uavs,
                tasks=tasks,
                current={a.id: a.current_task for a in problem.agents},
                t0_s=problem.t_s,
                max_epochs=self.max_epochs or DEFAULT_MAX_EPOCHS,
            )
            return Assignment(
                tasks={
                    str(u): (None if t is None else str(t)) for u, t in lossy.assignment.items()
                },
                costs={str(u): c for u, c in lossy.costs.items()},
                rounds=lossy.rounds,
                messages=lossy.messages,
                compute_s=time.perf_counter() - t0,
                comms={
                    "epochs": lossy.epochs,
                    "messages": lossy.messages,
                    "lost": lossy.lost,
                    "duration_s": round(lossy.duration_s, 6),
                    "complete": lossy.complete,
                },
            )
        res = negotiate_counts(j, uavs=uavs, tasks=tasks)
        return self._assignment(res, t0)

    def _assignment(self, res: NegotiationResult, t0: float) -> Assignment:
        return Assignment(
            tasks={str(u): (None if t is None else str(t)) for u, t in res.assignment.items()},
            costs={str(u): c for u, c in res.costs.items()},
            rounds=res.rounds,
            messages=res.messages,
            compute_s=time.perf_counter() - t0,
        )
