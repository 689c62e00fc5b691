"""One UAV's negotiation (paper §3, Fig. 1) as its own process on a message bus (experimental).

The node knows only its own cost row (``{task: cost}``, inf or null: infeasible) and the ids
and endpoints of its peers. It runs the unchanged :class:`~uavfleet.assignment.negotiation.
NegotiationAgent` and replaces the in-process driver by messages on a :class:`~uavfleet.
distributed.bus.Bus` under ``uavfleet/negotiation/<session>/<uav id>``.

Membership is agreed, never guessed: the negotiation runs in *epochs*, each over a *view*
(a set of members agreed by all of them), and the result is decided only when every member
of the view has confirmed it. A slow, paused or dead peer can cost an epoch, never a split.

Messages (JSON objects, every one tagged with its sender, ``"t"`` its type and ``"epoch"``):

- ``vc`` (view change; epoch 0 is the start-up *hello*): ``{"prop", "committed", "tasks"}``,
  the members the sender still proposes and the value it has committed to (or null). A node
  intersects its proposal with every proposal of a peer it proposes that contains it, and
  drops a peer that proposes without it or stays silent past the timeout
  (``startup_timeout_s`` in epoch 0, ``round_timeout_s`` after). The view change ends when
  every proposed member proposes exactly the node's own proposal: that is the epoch's view.
  A view must hold at least ``quorum`` members (default: a majority of the fleet), so two
  disjoint groups can never both decide; a node left without a quorum is *out*: it never
  takes a task, adopts the group's decision when it comes, and proposes the peers it hears
  from anew for the next epoch once they are a quorum (a late node rejoins this way);
  after ``startup_timeout_s + decision_timeout_s`` of its own running time in all (time it
  was stopped does not count) it gives up, undecided.
- ``round`` ``{"view", "round", "bid"}``: exchange k of the in-process driver among the
  view's members (``bid`` ``[task, cost]`` or null). It ends after the first round in
  which nobody bids; every member saw the same bids, so all hold the same *value*: the
  view, the assignment, the counters and the log.
- ``commit`` ``{"view", "value"}``: a member holds that value; ``decided``
  ``{"value"}``: every member of the view committed to it; final.

A node abandons its epoch (and starts the view change of the next, without the silent
members) when a member stays silent past ``round_timeout_s``, when a member is seen in a
later epoch or with another view; it then commits nothing more in the old epoch. Safety, as
in Paxos: a decision needs the commit of every member of a quorum view; a view change
completes only with the reports of all its members, so it sees a commit of every earlier
decided value and adopts the latest committed one instead of negotiating again (one
``round`` exchange without bids confirms the view before the commit). At most one view per
epoch gets commits, because committing needs a round message from every member. Any
``decided`` message is adopted at once, late nodes included: a node paused past the
timeout wakes, reads what it missed and ends with the group's decision (out of its view).

While waiting, a node republishes its current message every ``resend_s`` and answers a
peer still in an older stage of the same epoch with its own message of that stage (once per
peer and stage). A decided node keeps answering with the decision for ``linger_s`` or until
every peer said it has decided.

Counting matches :func:`~uavfleet.assignment.negotiation.negotiate_detailed` over the view:
``exchanges`` rounds with a bid broadcast, ``rounds`` of them resolving a conflict,
``messages`` bids and ``deliveries`` their receptions by the other members. ``broadcasts``
and ``resends`` count what this node actually put on the bus. Times are wall-clock seconds
(timeouts are the only use of the clock; the outcome over a given view is deterministic).

One module: the view change, the rounds, the commit and the transport handling share one
node state (inboxes per epoch and stage, the commit reported to later view changes), and
the safety argument above spans all of them.
"""

from __future__ import annotations

import json
import math
import sys
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from uavfleet.assignment.labels import label_key
from uavfleet.assignment.negotiation import (
    Bid,
    ExchangeLog,
    NegotiationAgent,
    exchange_log,
)
from uavfleet.distributed.bus import Bus, Message, check_endpoint
from uavfleet.errors import InputError

KEY_ROOT = "uavfleet/negotiation"
VERSION = 2
_STALL_S = 0.25  # a wait that overran by more than this (s): this process was stalled

Body = dict[str, Any]


@dataclass(frozen=True)
class NodeConfig:
    """What one node is told: its id, its own costs, its peers (id -> endpoint), its endpoint.

    Timeouts and the resend period are wall-clock seconds; ``linger_s`` is how long a
    decided node keeps answering peers that have not confirmed the decision;
    ``decision_timeout_s`` how long a node without a quorum waits for the group's decision;
    ``quorum`` the smallest view (None: a majority of the fleet; below it, two groups that
    cannot hear each other may both decide). ``trace``: print one JSON line per stage to
    stderr (for tests and debugging).
    """

    uav: str
    costs: Mapping[str, float]
    peers: Mapping[str, str]
    listen: str
    session: str = "default"
    round_timeout_s: float = 2.0
    startup_timeout_s: float = 10.0
    resend_s: float = 0.1
    linger_s: float = 2.0
    decision_timeout_s: float = 30.0
    quorum: int | None = None
    trace: bool = False

    def __post_init__(self) -> None:
        if not self.uav or "/" in self.uav or "*" in self.uav:
            raise InputError(f"id: {self.uav!r} must be non-empty without '/' or '*'")
        if self.uav in self.peers:
            raise InputError(f"peers: contains the node's own id {self.uav!r}")
        for p in self.peers:
            if not p or "/" in p or "*" in p:
                raise InputError(f"peers: id {p!r} must be non-empty without '/' or '*'")
        check_endpoint(self.listen, "listen")
        for p, e in self.peers.items():
            check_endpoint(e, f"peers[{p}]")
        if not self.session or "/" in self.session or "*" in self.session:
            raise InputError(f"session: {self.session!r} must be non-empty without '/' or '*'")
        for name in ("round_timeout_s", "startup_timeout_s", "resend_s", "decision_timeout_s"):
            v = getattr(self, name)
            if not (isinstance(v, int | float) and math.isfinite(v) and v > 0):
                raise InputError(f"{name}: must be a positive number of seconds, got {v!r}")
        if not (math.isfinite(self.linger_s) and self.linger_s >= 0):
            raise InputError(f"linger_s: must be >= 0 s, got {self.linger_s!r}")
        n = len(self.peers) + 1
        q = self.quorum
        if q is not None and (isinstance(q, bool) or not isinstance(q, int) or not 1 <= q <= n):
            raise InputError(f"quorum: must be a whole number in 1..{n} (the fleet), got {q!r}")
        for t, c in self.costs.items():
            if not isinstance(t, str) or not t:
                raise InputError(f"costs: task id {t!r} must be a non-empty string")
            if isinstance(c, bool) or not isinstance(c, int | float) or math.isnan(c) or c < 0:
                raise InputError(f"costs[{t}]: {c!r} is not a cost (a number >= 0, or inf)")

    @property
    def fleet_quorum(self) -> int:
        """The smallest view: ``quorum`` or a majority of the fleet."""
        return self.quorum if self.quorum is not None else (len(self.peers) + 1) // 2 + 1


@dataclass(frozen=True)
class NodeResult:
    """How one node ended: the decided view and its task (None: loiter, out or undecided).

    ``view`` is the agreed membership the assignment was negotiated over (None: no decision
    reached this node); ``excluded`` is true when the node is not in it; ``epoch`` the epoch
    whose negotiation was decided (a later epoch may have confirmed it). Counters and log are those of the negotiation over ``view``.
    """

    uav: str
    task: str | None
    cost: float | None
    view: tuple[str, ...] | None
    epoch: int | None
    exchanges: int
    rounds: int
    messages: int
    deliveries: int
    lost: tuple[str, ...]
    excluded: bool
    broadcasts: int
    resends: int
    assignment: Mapping[str, str | None] = field(default_factory=dict)
    log: tuple[ExchangeLog, ...] = field(default=())

    @property
    def decided(self) -> bool:
        """Whether the group's decision reached this node."""
        return self.view is not None

    def to_json(self) -> dict[str, Any]:
        """A JSON-ready dict (the log with lists for tuples)."""
        return {
            "uav": self.uav,
            "task": self.task,
            "cost": self.cost,
            "view": None if self.view is None else list(self.view),
            "epoch": self.epoch,
            "decided": self.decided,
            "assignment": dict(self.assignment),
            "exchanges": self.exchanges,
            "rounds": self.rounds,
            "messages": self.messages,
            "deliveries": self.deliveries,
            "lost": list(self.lost),
            "excluded": self.excluded,
            "broadcasts": self.broadcasts,
            "resends": self.resends,
            "log": [log_entry_json(e) for e in self.log],
        }


def log_entry_json(e: ExchangeLog) -> dict[str, Any]:
    """One exchange as JSON (lists for tuples)."""
    return {
        "index": e.index,
        "bids": [list(b) for b in e.bids],
        "conflicts": {str(t): list(us) for t, us in e.conflicts.items()},
        "winners": {str(t): u for t, u in e.winners.items()},
        "displaced": list(e.displaced),
    }


def _log_entry(raw: Mapping[str, Any]) -> ExchangeLog:
    return ExchangeLog(
        index=int(raw["index"]),
        bids=tuple((str(u), str(t), float(c)) for u, t, c in raw["bids"]),
        conflicts={str(t): tuple(us) for t, us in raw["conflicts"].items()},
        winners={str(t): str(u) for t, u in raw["winners"].items()},
        displaced=tuple(raw["displaced"]),
    )


class _Abandon(Exception):
    """The epoch is over for this node: start the view change ``(epoch, proposal)``."""

    def __init__(self, epoch: int, prop: set[str]) -> None:
        super().__init__(epoch)
        self.epoch = epoch
        self.prop = prop


class _Decided(Exception):
    """A decision arrived (it is final: adopt it)."""


class _NoQuorum(Exception):
    """This node's proposal fell below the quorum: it is out of every view."""

    def __init__(self, epoch: int) -> None:
        super().__init__(epoch)
        self.epoch = epoch


def _nothing() -> None:
    pass


# stage order inside an epoch (a peer in an earlier stage gets our message of that stage)
_VC, _ROUND, _COMMIT = 0, 1, 2


class _Node:
    def __init__(self, cfg: NodeConfig, bus: Bus) -> None:
        self.cfg = cfg
        self.bus = bus
        self.me = cfg.uav
        self.fleet = sorted([cfg.uav, *cfg.peers], key=label_key)
        self.quorum = cfg.fleet_quorum
        self.tasks = sorted(cfg.costs, key=label_key)
        self.trank = {t: j for j, t in enumerate(self.tasks)}
        self.key = f"{KEY_ROOT}/{cfg.session}/{cfg.uav}"
        self.epoch = 0
        self.stage: tuple[int, int] = (_VC, 0)
        self.current: Body | None = None
        self.sent: dict[tuple[int, int, int], Body] = {}
        self.answered: set[tuple[str, int, int, int]] = set()
        self.vcs: dict[int, dict[str, Body]] = {}
        self.round_msgs: dict[tuple[int, int], dict[str, Body]] = {}
        self.commits: dict[int, dict[str, Body]] = {}
        self.committed: list[Any] | None = None  # [epoch, view, value]
        self.decision: tuple[int, Body] | None = None  # (epoch, value)
        self.confirmed: set[str] = set()  # peers known to hold the decision
        self.heard_at: dict[str, float] = {}  # when each peer was last heard from
        self.top: dict[str, int] = {}  # the latest epoch each peer was seen in
        self.told: dict[str, float] = {}  # when each peer was last answered with the decision
        self.stalled_s = 0.0  # wall time this process was not running (stopped, starved)
        self.broadcasts = 0
        self.resends = 0

    # -- transport ----------------------------------------------------------------------
    def _trace(self, **what: Any) -> None:
        if self.cfg.trace:
            print(json.dumps({"uav": self.me, **what}), file=sys.stderr, flush=True)

    def _publish(self, body: Body, resend: bool) -> None:
        self.bus.publish(self.key, body)
        self.broadcasts += not resend
        self.resends += resend

    def _say(self, t: str, stage: tuple[int, int], **fields: Any) -> None:
        """Make ``body`` this node's current message (of ``stage`` in this epoch); send it."""
        body: Body = {"v": VERSION, "uav": self.me, "t": t, "epoch": self.epoch, **fields}
        self.stage = stage
        self.current = body
        self.sent[(self.epoch, *stage)] = body
        self._publish(body, resend=False)

    def _handle(self, msg: Message) -> None:
        b = dict(msg.body)
        s, t, e = b.get("uav"), b.get("t"), b.get("epoch")
        if b.get("v") != VERSION or not isinstance(s, str) or not isinstance(e, int):
            return
        if s == self.me or s not in self.fleet:
            return  # own echo or a stranger
        self.heard_at[s] = time.monotonic()
        if t == "decided":
            value = b.get("value")
            if isinstance(value, dict):
                self.confirmed.add(s)
                if self.decision is None:
                    self.decision = (e, value)
                    raise _Decided
            return
        if self.decision is not None:
            self._answer_decided(s)  # it has not heard of the decision yet
            return
        if t == "vc":
            self.vcs.setdefault(e, {})[s] = b
            stage = (_VC, 0)
        elif t == "round" and isinstance(b.get("round"), int):
            self.round_msgs.setdefault((e, b["round"]), {}).setdefault(s, b)
            stage = (_ROUND, b["round"])
        elif t == "commit":
            self.commits.setdefault(e, {}).setdefault(s, b)
            stage = (_COMMIT, 0)
        else:
            return
        self.top[s] = max(e, self.top.get(s, e))
        if e == self.epoch and stage < self.stage:
            mine = self.sent.get((e, *stage))
            if mine is not None and (s, e, *stage) not in self.answered:
                self.answered.add((s, e, *stage))  # once: two lagging nodes must not ping-pong
                self._publish(mine, resend=True)

    def _answer_decided(self, s: str) -> None:
        now = time.monotonic()
        if self.current is not None and now >= self.told.get(s, -math.inf) + self.cfg.resend_s:
            self.told[s] = now  # at most once per resend period and peer
            self._publish(self.current, resend=True)

    def _wait(self, done: Callable[[], bool], deadline: float, check: Callable[[], None]) -> bool:
        """Receive until ``done()`` (True) or the deadline (False); ``check`` may abandon.

        Time this process itself was not running (stopped, or starved of CPU: a wait
        that overran by more than ``_STALL_S``) moves the deadline on: a node never
        suspects its peers of its own stall."""
        resend_at = time.monotonic() + self.cfg.resend_s
        while True:
            check()
            if done():
                return True
            now = time.monotonic()
            if now >= deadline:
                # drain what already arrived before concluding that anybody is silent
                while (msg := self.bus.receive(0.0)) is not None:
                    self._handle(msg)
                check()
                return done()
            if now >= resend_at and self.current is not None:
                self._publish(self.current, resend=True)
                resend_at = now + self.cfg.resend_s
            wake = min(deadline, resend_at)
            msg = self.bus.receive(wake - now)
            overrun = time.monotonic() - wake
            if overrun > _STALL_S:
                deadline += overrun
                self.stalled_s += overrun
            if msg is not None:
                self._handle(msg)

    def _ahead(self, members: set[str] | list[str]) -> int:
        """The latest epoch any of ``members`` was seen in (-1: none)."""
        return max((self.top.get(s, -1) for s in members if s != self.me), default=-1)

    # -- view change --------------------------------------------------------------------
    def _view_change(self, epoch: int, prop: set[str]) -> tuple[list[str], list[Any] | None]:
        """Agree on the members of ``epoch``: (view, latest commit reported) or abandon."""
        self.epoch = epoch
        prop = set(prop) | {self.me}
        timeout = self.cfg.startup_timeout_s if epoch == 0 else self.cfg.round_timeout_s
        said: set[str] | None = None
        deadline = time.monotonic() + timeout
        self._trace(stage="vc", epoch=epoch, prop=sorted(prop, key=label_key))

        def settle() -> None:
            nonlocal said, deadline
            changed = True
            while changed:
                changed = False
                for s, b in self.vcs.get(epoch, {}).items():
                    if s not in prop or s == self.me:
                        continue
                    theirs = b.get("prop")
                    theirs_set = set(theirs) if isinstance(theirs, list) else set()
                    if b.get("tasks") != self.tasks:
                        raise InputError(
                            f"peer {s}: negotiates over tasks {b.get('tasks')!r}, "
                            f"this node over {self.tasks!r}"
                        )
                    new = prop & theirs_set if self.me in theirs_set else prop - {s}
                    if new != prop:
                        prop.intersection_update(new)
                        changed = True
            if len(prop) < self.quorum:
                raise _NoQuorum(epoch)
            if said != prop:
                said = set(prop)
                self._say(
                    "vc",
                    (_VC, 0),
                    prop=sorted(prop, key=label_key),
                    committed=self.committed,
                    tasks=self.tasks,
                )
                deadline = max(deadline, time.monotonic() + self.cfg.resend_s)
            ahead = self._ahead(prop)
            if ahead > epoch:  # a proposed member has moved on: follow it
                raise _Abandon(ahead, set(prop))

        def agreed() -> bool:
            got = self.vcs.get(epoch, {})
            return all(
                s == self.me or (s in got and set(got[s].get("prop") or ()) == prop) for s in prop
            )

        while not self._wait(agreed, deadline, settle):
            got = self.vcs.get(epoch, {})
            silent = {
                s
                for s in prop
                if s != self.me and (s not in got or set(got[s].get("prop") or ()) != prop)
            }
            self._trace(stage="vc-timeout", epoch=epoch, silent=sorted(silent, key=label_key))
            prop -= silent
            deadline = time.monotonic() + timeout
        view = sorted(prop, key=label_key)
        got = self.vcs.get(epoch, {})
        reports = [self.committed] + [got[s].get("committed") for s in view if s != self.me]
        best: list[Any] | None = None
        for r in reports:
            if not (isinstance(r, list) and len(r) == 3 and isinstance(r[0], int)):
                continue
            if best is None or r[0] > best[0]:
                best = r
        return view, best

    # -- one epoch over an agreed view --------------------------------------------------
    def _exchange(self, view: list[str], k: int, bid: list[Any] | None) -> dict[str, Body]:
        epoch = self.epoch
        self._say("round", (_ROUND, k), view=view, round=k, bid=bid)
        self._trace(stage="round", epoch=epoch, round=k)
        have = self.round_msgs.setdefault((epoch, k), {})
        self._await(view, lambda: have, "round")
        return {**{s: have[s] for s in view if s != self.me}, self.me: self.current or {}}

    def _await(self, view: list[str], box: Callable[[], Mapping[str, Body]], what: str) -> None:
        """Wait for a message of every member (tagged with this view); abandon otherwise."""
        epoch = self.epoch

        def check() -> None:
            ahead = self._ahead(view)
            if ahead > epoch:  # a member has moved on: follow it
                raise _Abandon(ahead, set(view))
            for s in view:
                b = box().get(s)
                if b is not None and b.get("view") != view:  # same epoch, another view
                    theirs = b.get("view")
                    other = set(theirs) if isinstance(theirs, list) else set()
                    new = set(view) & other if self.me in other else set(view) - {s}
                    raise _Abandon(epoch + 1, new)
            for s, b in self.vcs.get(epoch, {}).items():  # a member still changing views
                if s in view and b.get("prop") != view:
                    raise _Abandon(epoch + 1, set(view) - {s})

        def done() -> bool:
            got = box()
            return all(s == self.me or s in got for s in view)

        if not self._wait(done, time.monotonic() + self.cfg.round_timeout_s, check):
            silent = {s for s in view if s != self.me and s not in box()}
            self._trace(stage=f"{what}-timeout", epoch=epoch, silent=sorted(silent))
            raise _Abandon(epoch + 1, set(view) - silent)

    def _negotiate(self, view: list[str]) -> Body:
        """The paper's exchanges among ``view``; the value every member ends with."""
        rank = {u: i for i, u in enumerate(view)}
        agent = NegotiationAgent(rank[self.me], [self.cfg.costs[t] for t in self.tasks])
        monitor: dict[int, tuple[float, int]] = {}
        log: list[ExchangeLog] = []
        messages = deliveries = rounds = k = 0
        while True:
            k += 1
            bid = agent.propose()
            got = self._exchange(view, k, None if bid is None else [self.tasks[bid.task], bid.cost])
            bids = self._bids_of(k, got, rank)
            if not bids:
                break
            messages += len(bids)
            deliveries += len(bids) * (len(view) - 1)
            agent.observe(bids)
            entry = exchange_log(len(log) + 1, bids, monitor, view, self.tasks)
            rounds += bool(entry.conflicts)
            log.append(entry)
        # every member saw the same bids: the winners of the log are the assignment
        held: dict[str, str] = {}
        for entry in log:
            for t, u in entry.winners.items():
                held[str(t)] = str(u)
        assignment: dict[str, str | None] = {u: None for u in view}
        for t, u in held.items():
            assignment[u] = t
        return {
            "view": view,
            "epoch": self.epoch,
            "assignment": assignment,
            "exchanges": len(log),
            "rounds": rounds,
            "messages": messages,
            "deliveries": deliveries,
            "log": [log_entry_json(e) for e in log],
        }

    def _bids_of(self, k: int, got: Mapping[str, Body], rank: Mapping[str, int]) -> list[Bid]:
        bids = []
        for u, b in got.items():
            raw = b.get("bid")
            if raw is None:
                continue
            ok = isinstance(raw, list) and len(raw) == 2 and raw[0] in self.trank
            if not ok or isinstance(raw[1], bool) or not isinstance(raw[1], int | float):
                raise InputError(f"peer {u}: round {k}: malformed bid {raw!r}")
            bids.append(Bid(rank[u], self.trank[raw[0]], float(raw[1])))
        bids.sort(key=lambda b: b.uav)  # the in-process driver's order: by fleet rank
        return bids

    def _epoch(self, view: list[str], adopt: list[Any] | None) -> Body:
        if adopt is None:
            value = self._negotiate(view)
        else:  # a value may have been decided already: confirm the view, then commit it
            self._exchange(view, 1, None)
            value = adopt[2]
        self.committed = [self.epoch, view, value]
        self._say("commit", (_COMMIT, 0), view=view, value=value)
        self._trace(stage="commit", epoch=self.epoch)
        box = self.commits.setdefault(self.epoch, {})
        self._await(view, lambda: box, "commit")
        for s in view:
            if s != self.me and box[s].get("value") != value:
                raise InputError(f"peer {s}: epoch {self.epoch}: commits another value")
        return value

    def _linger(self) -> None:
        """Say the decision; answer with it until every peer confirmed it or ``linger_s``
        (a peer out of the view, or paused, learns the decision this way)."""
        assert self.decision is not None
        epoch, value = self.decision
        self.epoch = epoch
        self._say("decided", (_COMMIT + 1, 0), value=value)
        self._trace(stage="decided", epoch=epoch)
        others = set(self.fleet) - {self.me}
        self._wait(lambda: others <= self.confirmed, time.monotonic() + self.cfg.linger_s, _nothing)

    # -- the whole negotiation ----------------------------------------------------------
    def run(self) -> NodeResult:
        epoch, prop = 0, set(self.fleet)
        # the budget runs while this process runs: a node stopped past it must still get
        # the time to read what its peers said meanwhile (the decision) when it wakes
        give_up = time.monotonic() + self.cfg.startup_timeout_s + self.cfg.decision_timeout_s
        try:
            while True:
                try:
                    view, adopt = self._view_change(epoch, prop)
                    value = self._epoch(view, adopt)
                    self.decision = (self.epoch, value)
                    break
                except _Abandon as ab:
                    epoch, prop = max(ab.epoch, self.epoch + 1), ab.prop
                except _NoQuorum:
                    self._trace(stage="out", epoch=self.epoch)
                    heard = self._wait_for_peers(give_up)
                    if heard is None:
                        break
                    epoch, prop = self.epoch + 1, heard
        except _Decided:
            pass
        if self.decision is not None:
            self._linger()
        return self._result()

    def _wait_for_peers(self, give_up: float) -> set[str] | None:
        """Out of every view (no quorum): never take a task; wait for the group's decision
        or for a quorum of peers heard from anew, to propose them in the next epoch (a late
        node rejoins this way). None: neither came before ``give_up``."""
        since = time.monotonic()

        def fresh() -> set[str]:
            return {s for s, t in self.heard_at.items() if t >= since} | {self.me}

        # the last message is still resent: a decided peer answers it with the decision.
        # The time this node was stopped or starved moves the budget on (see _wait), so
        # a node woken past it still reads what its peers sent meanwhile.
        deadline = give_up + self.stalled_s
        if not self._wait(lambda: len(fresh()) >= self.quorum, deadline, _nothing):
            return None
        return fresh()

    def _result(self) -> NodeResult:
        if self.decision is None:
            return NodeResult(
                uav=self.me,
                task=None,
                cost=None,
                view=None,
                epoch=None,
                exchanges=0,
                rounds=0,
                messages=0,
                deliveries=0,
                lost=(),
                excluded=True,
                broadcasts=self.broadcasts,
                resends=self.resends,
            )
        _, value = self.decision
        epoch = int(value["epoch"])  # where it was negotiated (it may be decided later)
        view = tuple(str(u) for u in value["view"])
        assignment = {
            str(u): (None if t is None else str(t)) for u, t in value["assignment"].items()
        }
        task = assignment.get(self.me)
        return NodeResult(
            uav=self.me,
            task=task,
            cost=None if task is None else self.cfg.costs[task],
            view=view,
            epoch=epoch,
            exchanges=int(value["exchanges"]),
            rounds=int(value["rounds"]),
            messages=int(value["messages"]),
            deliveries=int(value["deliveries"]),
            lost=tuple(u for u in self.fleet if u not in view),
            excluded=self.me not in view,
            broadcasts=self.broadcasts,
            resends=self.resends,
            assignment=assignment,
            log=tuple(_log_entry(e) for e in value["log"]),
        )


def run_node(cfg: NodeConfig) -> NodeResult:
    """Open the bus, negotiate with the peers, close the bus; this node's result."""
    with Bus(
        listen=[cfg.listen],
        connect=[cfg.peers[p] for p in sorted(cfg.peers, key=label_key)],
        subscribe=f"{KEY_ROOT}/{cfg.session}/*",
    ) as bus:
        return _Node(cfg, bus).run()


def load_costs(path: str | Path) -> dict[str, float]:
    """Read a node's cost row: a JSON object ``{task id: cost}`` (null or "inf": infeasible)."""
    p = Path(path)
    try:
        raw = json.loads(p.read_text(encoding="utf-8"))
    except OSError as exc:
        raise InputError(f"costs: cannot read {p}: {exc.strerror}") from exc
    except ValueError as exc:
        raise InputError(f"costs: {p} is not JSON: {exc}") from exc
    if not isinstance(raw, dict) or not raw:
        raise InputError(f"costs: {p} must hold a non-empty JSON object {{task: cost}}")
    out: dict[str, float] = {}
    for t, c in raw.items():
        if c is None or c == "inf":
            out[t] = math.inf
        elif isinstance(c, bool) or not isinstance(c, int | float):
            raise InputError(f'costs[{t}]: {c!r} is not a number (null or "inf": infeasible)')
        else:
            out[t] = float(c)
    return out


def parse_peers(specs: Sequence[str]) -> dict[str, str]:
    """``["uav2=tcp/127.0.0.1:7448,uav3=tcp/..."]`` (comma-separated, repeatable) -> dict."""
    peers: dict[str, str] = {}
    for spec in specs:
        for item in filter(None, (s.strip() for s in spec.split(","))):
            uav, sep, endpoint = item.partition("=")
            if not sep or not uav:
                raise InputError(f"peers: {item!r} must be ID=tcp/HOST:PORT")
            if uav in peers:
                raise InputError(f"peers: id {uav!r} given twice")
            peers[uav] = check_endpoint(endpoint, f"peers[{uav}]")
    return peers
