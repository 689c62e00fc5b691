"""The paper's negotiation (§3, Fig. 1) over a link that loses and delays messages.

The in-process driver (:func:`~uavfleet.assignment.negotiation.negotiate_detailed`) assumes
every bid reaches everybody at once. Over a lossy link (``environment.comms``: each message
lost with probability ``loss``, delivered after ``latency_s``) a lost bid could leave two
UAVs each believing it holds a task, or a task nobody flies. This module runs the same
negotiation with **the ground station as the single writer of awards**: UAVs bid to the
ground, the ground alone applies the claim rule (lowest ``(cost, uav id)`` wins) and tells
each UAV what it holds, and every message is retransmitted until it is acknowledged, for a
bounded number of epochs.

An epoch is one round trip: the ground sends a downlink message to every UAV it still needs
to hear from, each UAV that received one answers on the uplink, the ground processes the
answers. With latency ``L`` an epoch lasts ``2 L`` s of mission time (:attr:`duration_s`).
Three phases, each of at most ``max_epochs`` epochs:

1. **join**: the ground announces the negotiation; a UAV that hears it releases its current
   task and answers. A UAV the ground never heard from keeps flying its current task, and
   the ground holds that task for it (nobody else can win it), so the two never overlap.
2. **bid**: the ground sends each joined UAV a numbered state (what it holds, the last bid
   of it the ground processed, and the standing claims); the UAV answers with its bid: its
   pending bid again (a retransmission, same sequence number) until the ground's state says
   it was processed, then the next task in its own cost order it could still win, or
   nothing (it holds a task, or nothing is left for it). The ground applies each fresh bid
   once (duplicates are ignored), so a lost bid or a lost answer only costs an epoch. The
   phase ends when every joined UAV has acknowledged its latest state with nothing to bid.
3. **go**: the ground sends each UAV its final award until acknowledged. A UAV flies only
   an award it received in this phase; a joined UAV that never hears its award loiters.

Guarantees (tested over many seeds and loss rates):

- never two UAVs on one task, whatever is lost and however small ``max_epochs`` is: the
  ground's table is one-to-one, a UAV flies only what the ground's final table gives it (or
  its current task, which the ground then held for it);
- when the phases complete (every UAV heard from; almost surely with enough epochs) the
  outcome is exactly the lossless negotiation's: this is deferred acceptance with UAVs
  proposing in their own cost order, whose stable outcome does not depend on the order in
  which proposals arrive; so no reachable open task is left while a UAV loiters;
- deterministic: the losses are drawn from the channel's generator (from the run's seed).

When a phase runs out of epochs the result says so (:attr:`LossyNegotiation.complete` is
False); the simulator then negotiates again a little later. The simulator applies the
outcome at the time of the event that triggered the negotiation; the mission time the
exchange would take (:attr:`LossyNegotiation.duration_s`, with the epochs, messages and
losses) is reported in the ``AssignmentHeld`` event's ``comms``, not waited for.
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from uavfleet.assignment.base import Assigner, Assignment, AssignmentProblem, CostOracle
from uavfleet.assignment.labels import CostsInput, Label
from uavfleet.assignment.labels import normalise as _normalise

if TYPE_CHECKING:
    from uavfleet.environment import LossyChannel

DEFAULT_MAX_EPOCHS = 400
"""Epochs per phase before the ground gives up on a silent UAV (at 10 % loss a round trip
fails with probability 0.19; at 90 % loss, 0.99: then even 400 epochs may not be enough)."""

_INF_CLAIM = -math.inf  # the ground's hold on the current task of a UAV it never heard


@dataclass(frozen=True)
class _Down:
    uav: int
    phase: str  # "join" | "bid" | "go"
    version: int
    task: int | None
    heard_seq: int
    claims: Mapping[int, tuple[float, int]]


@dataclass(frozen=True)
class _Up:
    uav: int
    phase: str
    version: int
    bid: tuple[int, int, float] | None  # (seq, task, cost)


@dataclass(frozen=True)
class LossyNegotiation:
    """The outcome: ``assignment[uav]`` is what the UAV flies (task or None),
    ``ground[uav]`` the ground's final table, ``complete`` whether every phase finished
    (every UAV heard from and informed)."""

    assignment: Mapping[Label, Label | None]
    costs: Mapping[Label, float]
    ground: Mapping[Label, Label | None]
    complete: bool
    epochs: int
    rounds: int
    messages: int
    lost: int
    duration_s: float


class _Uav:
    """One UAV's side: its own cost order and what the ground last told it."""

    def __init__(self, rank: int, row: Sequence[float], current: int | None) -> None:
        self.rank = rank
        self.row = [float(c) for c in row]
        arr = np.asarray(self.row, dtype=np.float64)
        self.order = [int(j) for j in np.argsort(arr, kind="stable") if math.isfinite(arr[j])]
        self.ptr = 0
        self.current = current
        self.joined = False
        self.version = -1
        self.held: int | None = None
        self.claims: Mapping[int, tuple[float, int]] = {}
        self.seq = 0  # sequence number of the last bid sent
        self.pending: int | None = None  # task of an unresolved bid
        self.go: int | None = None
        self.got_go = False

    def on_down(self, m: _Down) -> _Up:
        if m.phase == "join":
            self.joined = True
            return _Up(self.rank, "join", m.version, None)
        if m.phase == "go":
            self.got_go, self.go = True, m.task
            return _Up(self.rank, "go", m.version, None)
        if m.version > self.version:
            self.version, self.claims = m.version, m.claims
            was_held, self.held = self.held, m.task
            if self.pending is not None and m.heard_seq >= self.seq:
                if self.held != self.pending:
                    self.ptr += 1  # lost the bid: claims only get cheaper, lost for good
                self.pending = None
            elif was_held is not None and self.held is None:
                self.ptr += 1  # outbid on a standing claim
        return _Up(self.rank, "bid", self.version, self._bid())

    def flies(self) -> int | None:
        """What the UAV flies after the exchange: its award if it heard it, nothing if it
        released its task and never heard its award, else its current task."""
        if self.got_go:
            return self.go
        return None if self.joined else self.current

    def _bid(self) -> tuple[int, int, float] | None:
        if self.pending is not None:  # not processed yet: send it again, same number
            return (self.seq, self.pending, self.row[self.pending])
        if self.held is not None:
            return None
        while self.ptr < len(self.order):
            j = self.order[self.ptr]
            c = self.row[j]
            held = self.claims.get(j)
            if held is None or (c, self.rank) < held:
                self.seq += 1
                self.pending = j
                return (self.seq, j, c)
            self.ptr += 1
        return None


class _Link:
    """The ground's side of the link: epochs of downlink then uplink over ``channel``, the
    mission clock ``t`` advancing by the latency each way."""

    def __init__(self, channel: LossyChannel[Any], agents: Sequence[_Uav], t0_s: float) -> None:
        self.channel, self.agents, self.t, self.epochs = channel, agents, t0_s, 0
        self.latency = float(channel.config.latency_s)

    def exchange(self, targets: list[int], make: Callable[[int], _Down]) -> list[_Up]:
        """One epoch: downlink to ``targets``, the UAVs' answers on the uplink."""
        ch = self.channel
        self.epochs += 1
        for i in targets:
            ch.send(self.t, make(i))
        self.t += self.latency
        downs = [m for m in ch.deliver(self.t) if isinstance(m, _Down)]
        for m in sorted(downs, key=lambda m: m.uav):
            ch.send(self.t, self.agents[m.uav].on_down(m))
        self.t += self.latency
        ups = [m for m in ch.deliver(self.t) if isinstance(m, _Up)]
        return sorted(ups, key=lambda m: m.uav)

    def join(self, max_epochs: int) -> list[bool]:
        """Phase 1: which UAVs the ground heard join (they released their current task)."""
        joined = [False] * len(self.agents)
        for _ in range(max_epochs):
            todo = [i for i, ok in enumerate(joined) if not ok]
            if not todo:
                break
            for m in self.exchange(todo, lambda i: _Down(i, "join", 0, None, 0, {})):
                joined[m.uav] = True
        return joined

    def go(self, award: Sequence[int | None], max_epochs: int) -> list[bool]:
        """Phase 3: send each UAV its award until acknowledged; which ones acknowledged."""
        informed = [False] * len(self.agents)
        for _ in range(max_epochs):
            todo = [i for i, ok in enumerate(informed) if not ok]
            if not todo:
                break
            for m in self.exchange(todo, lambda i: _Down(i, "go", 0, award[i], 0, {})):
                if m.phase == "go":
                    informed[m.uav] = True
        return informed


def negotiate_lossy(
    costs: CostsInput,
    channel: LossyChannel[Any],
    *,
    uavs: Sequence[Label] | None = None,
    tasks: Sequence[Label] | None = None,
    current: Mapping[Label, Label | None] | None = None,
    t0_s: float = 0.0,
    max_epochs: int = DEFAULT_MAX_EPOCHS,
) -> LossyNegotiation:
    """Run the negotiation over ``channel`` (see the module docstring).

    ``costs`` as for :func:`~uavfleet.assignment.negotiation.negotiate_detailed`;
    ``current[uav]``: the task it flies now (it keeps it if the ground never reaches it);
    ``t0_s``: mission time (s) at which the negotiation starts (the channel's clock).
    """
    if max_epochs < 1:
        raise ValueError(f"max_epochs: must be at least 1, got {max_epochs}")
    mat, u_labels, t_labels = _normalise(costs, uavs, tasks)
    n = len(u_labels)
    tpos = {t: j for j, t in enumerate(t_labels)}
    cur = current or {}

    def now(u: Label) -> int | None:
        tid = cur.get(u)
        return None if tid is None else tpos.get(tid)

    agents = [_Uav(i, mat[i].tolist(), now(u)) for i, u in enumerate(u_labels)]
    sent0, lost0 = channel.sent, channel.dropped
    rounds = 0

    # the ground's state
    holder: list[int | None] = [None] * n
    claims: dict[int, tuple[float, int]] = {}
    version = [0] * n
    heard_seq = [0] * n
    acked = [-1] * n  # last version each UAV acknowledged with nothing to bid

    link = _Link(channel, agents, t0_s)
    exchange = link.exchange

    # 1. join
    joined = link.join(max_epochs)
    for i in range(n):
        if not joined[i] and agents[i].current is not None:
            j = agents[i].current
            assert j is not None
            holder[i] = j
            claims[j] = (_INF_CLAIM, i)

    # 2. bid
    for _ in range(max_epochs):
        todo = [i for i in range(n) if joined[i] and acked[i] < version[i]]
        if not todo:
            break
        snapshot = dict(claims)

        def state(i: int, snapshot: Mapping[int, tuple[float, int]] = snapshot) -> _Down:
            return _Down(i, "bid", version[i], holder[i], heard_seq[i], snapshot)

        ups = exchange(todo, state)
        fresh: dict[int, list[tuple[float, int]]] = {}
        for m in ups:
            i = m.uav
            if m.phase != "bid":
                continue
            if m.bid is None:
                if m.version == version[i]:
                    acked[i] = version[i]
                continue
            seq, j, c = m.bid
            if seq <= heard_seq[i]:
                continue  # a retransmission of a bid already applied
            heard_seq[i] = seq
            version[i] += 1
            if holder[i] is None:
                fresh.setdefault(j, []).append((c, i))
        contested = False
        for j in sorted(fresh):
            parties = sorted(fresh[j] + ([claims[j]] if j in claims else []))
            contested |= len(parties) > 1
            _, w = parties[0]
            old = claims.get(j)
            if old is not None and old[1] != w:
                holder[old[1]] = None
                version[old[1]] += 1
            claims[j] = parties[0]
            if holder[w] != j:
                holder[w] = j
                version[w] += 1
        rounds += contested
    bid_done = all(acked[i] == version[i] for i in range(n) if joined[i])

    # 3. go
    informed = link.go(holder, max_epochs)

    flies: dict[Label, Label | None] = {}
    won: dict[Label, float] = {}
    for a in agents:
        u = u_labels[a.rank]
        j = a.flies()
        flies[u] = None if j is None else t_labels[j]
        if j is not None:
            won[u] = a.row[j]
    ground: dict[Label, Label | None] = {}
    for i, h in enumerate(holder):
        ground[u_labels[i]] = None if h is None else t_labels[h]
    return LossyNegotiation(
        assignment=flies,
        costs=won,
        ground=ground,
        complete=all(joined) and bid_done and all(informed),
        epochs=link.epochs,
        rounds=rounds,
        messages=channel.sent - sent0,
        lost=channel.dropped - lost0,
        duration_s=link.t - t0_s,
    )


class OverLossyLink:
    """Any assigner run at the ground station (``hungarian``, ``sequence``, a plugin) with
    its awards sent over a lossy link: the join and go phases of the module docstring
    around a central decision. UAVs the ground never heard keep their current task (it is
    taken out of the problem for the others); the assigner decides for the rest; a UAV
    that never hears its award loiters. Never two UAVs on one task; when every message
    gets through, exactly the inner assigner's decision."""

    def __init__(
        self, inner: Assigner, channel: LossyChannel[Any], max_epochs: int | None = None
    ) -> None:
        self.inner = inner
        self.channel = channel
        self.max_epochs = max_epochs or DEFAULT_MAX_EPOCHS

    def assign(self, problem: AssignmentProblem, costs: CostOracle) -> Assignment:
        t0 = time.perf_counter()
        ch = self.channel
        sent0, lost0 = ch.sent, ch.dropped
        ids = [t.id for t in problem.tasks]
        tpos = {tid: j for j, tid in enumerate(ids)}
        agents = [
            _Uav(i, [], tpos.get(a.current_task) if a.current_task is not None else None)
            for i, a in enumerate(problem.agents)
        ]
        link = _Link(ch, agents, problem.t_s)
        joined = link.join(self.max_epochs)
        kept = {agents[i].current for i in range(len(agents)) if not joined[i]} - {None}
        sub = dataclasses.replace(
            problem,
            agents=tuple(a for i, a in enumerate(problem.agents) if joined[i]),
            tasks=tuple(t for j, t in enumerate(problem.tasks) if j not in kept),
        )
        inner = self.inner.assign(sub, costs) if sub.agents else Assignment(tasks={})
        award: list[int | None] = []
        for i, a in enumerate(problem.agents):
            tid = inner.tasks.get(a.id) if joined[i] else None
            award.append(
                tpos.get(tid) if tid is not None else (None if joined[i] else agents[i].current)
            )
        informed = link.go(award, self.max_epochs)
        tasks: dict[str, str | None] = {}
        routes: dict[str, tuple[str, ...]] = {}
        won: dict[str, float] = {}
        for i, a in enumerate(problem.agents):
            j = agents[i].flies()
            tasks[a.id] = None if j is None else ids[j]
            if j is None:
                continue
            if joined[i] and a.id in inner.routes:
                routes[a.id] = tuple(inner.routes[a.id])
            elif inner.routes:  # a route planner's UAV kept its task: that task alone
                routes[a.id] = (ids[j],)
            if joined[i] and a.id in inner.costs:
                won[a.id] = inner.costs[a.id]
        return Assignment(
            tasks=tasks,
            routes=routes,
            costs=won,
            rounds=inner.rounds,
            messages=inner.messages,
            compute_s=time.perf_counter() - t0,
            capped=inner.capped,
            comms={
                "epochs": link.epochs,
                "messages": ch.sent - sent0,
                "lost": ch.dropped - lost0,
                "duration_s": round(link.t - problem.t_s, 6),
                "complete": all(joined) and all(informed),
            },
        )
