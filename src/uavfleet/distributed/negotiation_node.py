"""One UAV's negotiation (paper §3, Fig. 1) as its own process on a message bus (experimental).

The node knows only its own cost row (``{task: cost}``, inf or null: infeasible) and the ids
and endpoints of its peers. It runs the unchanged :class:`~uavfleet.assignment.negotiation.
NegotiationAgent` and replaces the in-process driver by messages on a :class:`~uavfleet.
distributed.bus.Bus` under ``uavfleet/negotiation/<session>/<uav id>``.

Protocol (JSON objects; every node publishes exactly one message per round):

- round 0, *hello*: ``{"uav", "round": 0, "bid": null, "tasks", "alive"}``; a start barrier
  that also checks that every node negotiates over the same task ids;
- round k >= 1, one exchange of the in-process driver: ``"bid"`` is ``[task, cost]`` or null
  (nothing to bid this round: holding a task or none left).

A barrier per round: a node waits until it holds the round-k message of every peer it still
counts as alive, then applies the claim rule to all bids of the round (its own included).
The negotiation ends after the first round in which nobody bids; every node sees the same
bids, so all end in the same round with a conflict-free assignment. A peer silent past the
timeout (``startup_timeout_s`` for the hello, ``round_timeout_s`` after) is treated as lost
for the rest of the negotiation, as the original authors' code drops UAVs that report no
position; its messages are ignored from then on. Each message lists the sender's alive set: a
node that learns a peer has dropped it stops with no task (``excluded``) rather than risk a
double claim. A lost peer's standing claim is not released (its task waits for the next
event-triggered negotiation). While waiting, a node republishes its current message every
``resend_s`` (connections may still be coming up); a message from a peer still in an older
round gets that round's own message republished in reply (once per peer and round). Duplicates are ignored.

Counting matches :func:`~uavfleet.assignment.negotiation.negotiate_detailed`: ``exchanges``
rounds with a bid broadcast, ``rounds`` of them resolving a conflict, ``messages`` bids and
``deliveries`` their receptions by alive peers. ``broadcasts`` and ``resends`` count what
this node actually put on the bus (hello and empty rounds included). Times are wall-clock
seconds.
"""

from __future__ import annotations

import contextlib
import json
import math
import sys
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from uavfleet.assignment.negotiation import (
    Bid,
    ExchangeLog,
    NegotiationAgent,
    exchange_log,
    label_key,
)
from uavfleet.distributed.bus import Bus, Message, check_endpoint
from uavfleet.errors import InputError, UAVFleetError

KEY_ROOT = "uavfleet/negotiation"
VERSION = 1


@dataclass(frozen=True)
class NodeConfig:
    """What one node is told: its id, its own costs, its peers (id -> endpoint), its endpoint.

    Timeouts and the resend period are wall-clock seconds; ``linger_s`` is how long a
    finished node keeps answering peers still in an older round.
    """

    uav: str
    costs: Mapping[str, float]
    peers: Mapping[str, str]
    listen: str
    session: str = "default"
    round_timeout_s: float = 2.0
    startup_timeout_s: float = 10.0
    resend_s: float = 0.1
    linger_s: float = 0.3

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
        for name in ("round_timeout_s", "startup_timeout_s", "resend_s"):
            v = getattr(self, name)
            if not (isinstance(v, int | float) and math.isfinite(v) and v > 0):
                raise InputError(f"{name}: must be a positive number of seconds, got {v!r}")
        if not (math.isfinite(self.linger_s) and self.linger_s >= 0):
            raise InputError(f"linger_s: must be >= 0 s, got {self.linger_s!r}")
        for t, c in self.costs.items():
            if not isinstance(t, str) or not t:
                raise InputError(f"costs: task id {t!r} must be a non-empty string")
            if isinstance(c, bool) or not isinstance(c, int | float) or math.isnan(c) or c < 0:
                raise InputError(f"costs[{t}]: {c!r} is not a cost (a number >= 0, or inf)")


@dataclass(frozen=True)
class NodeResult:
    """How one node ended: its task (None: loiter or excluded) and what it saw."""

    uav: str
    task: str | None
    cost: float | None
    exchanges: int
    rounds: int
    messages: int
    deliveries: int
    lost: tuple[str, ...]
    excluded: bool
    broadcasts: int
    resends: int
    log: tuple[ExchangeLog, ...] = field(default=())

    def to_json(self) -> dict[str, Any]:
        """A JSON-ready dict (the log with lists for tuples)."""
        return {
            "uav": self.uav,
            "task": self.task,
            "cost": self.cost,
            "exchanges": self.exchanges,
            "rounds": self.rounds,
            "messages": self.messages,
            "deliveries": self.deliveries,
            "lost": list(self.lost),
            "excluded": self.excluded,
            "broadcasts": self.broadcasts,
            "resends": self.resends,
            "log": [
                {
                    "index": e.index,
                    "bids": [list(b) for b in e.bids],
                    "conflicts": {str(t): list(us) for t, us in e.conflicts.items()},
                    "winners": {str(t): u for t, u in e.winners.items()},
                    "displaced": list(e.displaced),
                }
                for e in self.log
            ],
        }


class _Excluded(Exception):
    pass


class _Node:
    def __init__(self, cfg: NodeConfig, bus: Bus) -> None:
        self.cfg = cfg
        self.bus = bus
        self.fleet = sorted([cfg.uav, *cfg.peers], key=label_key)
        self.rank = {u: i for i, u in enumerate(self.fleet)}
        self.tasks = sorted(cfg.costs, key=label_key)
        self.trank = {t: j for j, t in enumerate(self.tasks)}
        self.alive = set(self.fleet)
        self.lost: list[str] = []
        self.inbox: dict[int, dict[str, Mapping[str, Any]]] = {}
        self.mine: dict[int, dict[str, Any]] = {}
        self.current = 0
        self.answered: set[tuple[str, int]] = set()
        self.broadcasts = 0
        self.resends = 0
        self.key = f"{KEY_ROOT}/{cfg.session}/{cfg.uav}"

    # -- transport ----------------------------------------------------------------------
    def _send(self, k: int, resend: bool) -> None:
        body = dict(self.mine[k])
        body["alive"] = sorted(self.alive, key=label_key)
        self.bus.publish(self.key, body)
        if resend:
            self.resends += 1

    def _handle(self, msg: Message) -> None:
        b = msg.body
        sender, k = b.get("uav"), b.get("round")
        if b.get("v") != VERSION or not isinstance(sender, str) or not isinstance(k, int):
            return
        if sender == self.cfg.uav or sender not in self.alive:
            return  # own echo, a stranger, or a peer already given up on
        alive = b.get("alive")
        if isinstance(alive, list) and self.cfg.uav not in alive:
            raise _Excluded
        if k < self.current and k in self.mine and (sender, k) not in self.answered:
            self.answered.add((sender, k))  # once: two lingering nodes must not ping-pong
            self._send(k, resend=True)  # the peer may have missed ours
        self.inbox.setdefault(k, {}).setdefault(sender, b)

    def _exchange(self, k: int, body: dict[str, Any], timeout: float) -> dict[str, Any]:
        """Publish this round's message, wait for the alive peers' ones; sender -> body."""
        self.current = k
        self.mine[k] = {"v": VERSION, "uav": self.cfg.uav, "round": k, **body}
        self._send(k, resend=False)
        self.broadcasts += 1
        now = time.monotonic()
        deadline, resend_at = now + timeout, now + self.cfg.resend_s
        while True:
            have = self.inbox.get(k, {})
            missing = self.alive - {self.cfg.uav} - set(have)
            if not missing:
                break
            now = time.monotonic()
            if now >= deadline:
                for u in sorted(missing, key=label_key):
                    self.alive.discard(u)
                    self.lost.append(u)
                break
            if now >= resend_at:
                self._send(k, resend=True)
                resend_at = now + self.cfg.resend_s
            msg = self.bus.receive(min(deadline, resend_at) - now)
            if msg is not None:
                self._handle(msg)
        got = {u: b for u, b in self.inbox.get(k, {}).items() if u in self.alive}
        got[self.cfg.uav] = self.mine[k]
        return got

    def _linger(self) -> None:
        end = time.monotonic() + self.cfg.linger_s
        self.current += 1
        while (left := end - time.monotonic()) > 0:
            msg = self.bus.receive(left)
            if msg is not None:
                with contextlib.suppress(_Excluded):
                    self._handle(msg)

    # -- the negotiation ----------------------------------------------------------------
    def _bids_of(self, k: int, got: Mapping[str, Mapping[str, Any]]) -> list[Bid]:
        bids = []
        for u, b in got.items():
            raw = b.get("bid")
            if raw is None:
                continue
            ok = isinstance(raw, list) and len(raw) == 2 and raw[0] in self.trank
            if not ok or isinstance(raw[1], bool) or not isinstance(raw[1], int | float):
                raise InputError(f"peer {u}: round {k}: malformed bid {raw!r}")
            bids.append(Bid(self.rank[u], self.trank[raw[0]], float(raw[1])))
        bids.sort(key=lambda b: b.uav)  # the in-process driver's order: by fleet rank
        return bids

    def run(self) -> NodeResult:
        cfg = self.cfg
        agent = NegotiationAgent(self.rank[cfg.uav], [cfg.costs[t] for t in self.tasks])
        monitor: dict[int, tuple[float, int]] = {}
        log: list[ExchangeLog] = []
        messages = deliveries = rounds = 0
        excluded = False
        try:
            hello = self._exchange(0, {"bid": None, "tasks": self.tasks}, cfg.startup_timeout_s)
            for u, b in hello.items():
                if b.get("tasks") != self.tasks:
                    raise InputError(
                        f"peer {u}: negotiates over tasks {b.get('tasks')!r}, "
                        f"this node over {self.tasks!r}"
                    )
            k = 0
            while True:
                k += 1
                bid = agent.propose()
                body = {"bid": None if bid is None else [self.tasks[bid.task], bid.cost]}
                bids = self._bids_of(k, self._exchange(k, body, cfg.round_timeout_s))
                if not bids:
                    break
                messages += len(bids)
                deliveries += len(bids) * (len(self.alive) - 1)
                agent.observe(bids)
                entry = exchange_log(len(log) + 1, bids, monitor, self.fleet, self.tasks)
                rounds += bool(entry.conflicts)
                log.append(entry)
            self._linger()
        except _Excluded:
            excluded = True
        task = None if excluded or agent.task is None else self.tasks[agent.task]
        return NodeResult(
            uav=cfg.uav,
            task=task,
            cost=None if task is None else cfg.costs[task],
            exchanges=len(log),
            rounds=rounds,
            messages=messages,
            deliveries=deliveries,
            lost=tuple(self.lost),
            excluded=excluded,
            broadcasts=self.broadcasts,
            resends=self.resends,
            log=tuple(log),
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


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m uavfleet.distributed.negotiation_node`` = ``uavfleet negotiate-node``."""
    from uavfleet.distributed.cli import negotiate_node

    try:
        negotiate_node.main(
            args=list(argv) if argv is not None else None,
            prog_name="negotiation_node",
            standalone_mode=False,
        )
    except UAVFleetError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except Exception as exc:  # click usage errors carry their own exit code
        show = getattr(exc, "show", None)
        if callable(show):
            show()
            return int(getattr(exc, "exit_code", 2))
        raise
    return 0


if __name__ == "__main__":
    sys.exit(main())
