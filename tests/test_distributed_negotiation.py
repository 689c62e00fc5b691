"""The paper's negotiation across processes: real zenoh peers in real subprocesses (loopback).

Each UAV runs ``python -m uavfleet.cli negotiate-node`` with only its own cost row; the
results must equal the in-process driver's over the agreed view (assignment, rounds,
messages, log), and every node must end with the same view, a paused one included.
"""

from __future__ import annotations

import contextlib
import json
import math
import os
import queue
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Iterator, Mapping
from importlib.util import find_spec
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from uavfleet.assignment import negotiate_detailed
from uavfleet.cli import run
from uavfleet.distributed.bus import Bus, Message, free_port, tcp_endpoint
from uavfleet.distributed.negotiation_node import (
    NodeConfig,
    _Node,
    load_costs,
    parse_peers,
)
from uavfleet.errors import InputError, MissingExtraError

needs_zenoh = pytest.mark.skipif(
    find_spec("zenoh") is None,
    reason="eclipse-zenoh is not installed (pip install 'uavfleet[bus]')",
)

FIG1 = {
    "UAV1": {"A": 40.68, "B": 47.10, "C": 44.00},
    "UAV2": {"A": 40.96, "B": 46.30, "C": 41.60},
    "UAV3": {"A": 48.20, "B": 45.76, "C": 42.09},
}


class Fleet:
    """Starts one node process per UAV; every process is killed and reaped in teardown.

    Each node traces its stages to stderr (``--trace``); ``pause`` stops one node with
    SIGSTOP when it traces a given stage and continues it (SIGCONT) when the others are
    ready: all decided without it (it wakes while they still answer with the decision), or
    one of them has timed out on it (it resumes in the middle of the others' view change) or
    decided.
    """

    def __init__(self, tmp: Path) -> None:
        self.tmp = tmp
        self.procs: list[subprocess.Popen[str]] = []
        self.stopped: list[int] = []

    def start(
        self,
        rows: Mapping[str, Mapping[str, float]],
        kill: tuple[str, ...] = (),
        startup_timeout: float = 20.0,
        round_timeout: float = 5.0,
        pause: tuple[str, Mapping[str, Any], str] | None = None,
    ) -> dict[str, dict[str, Any]]:
        ends = {u: tcp_endpoint(free_port()) for u in rows}
        procs: dict[str, subprocess.Popen[str]] = {}
        events: queue.Queue[tuple[str, dict[str, Any]]] = queue.Queue()
        errs: dict[str, list[str]] = {u: [] for u in rows}
        outs: dict[str, Path] = {}
        for u, row in rows.items():
            path = self.tmp / f"{u}.json"
            path.write_text(json.dumps(row))
            peers = ",".join(f"{p}={e}" for p, e in ends.items() if p != u)
            cmd = [sys.executable, "-m", "uavfleet.cli", "negotiate-node", "--trace"]
            cmd += ["--id", u, "--costs", str(path), "--listen", ends[u], "--peers", peers]
            cmd += ["--startup-timeout", str(startup_timeout)]
            cmd += ["--round-timeout", str(round_timeout), "--session", self.tmp.name]
            outs[u] = self.tmp / f"{u}.out"
            with outs[u].open("w") as stdout:
                p = subprocess.Popen(cmd, stdout=stdout, stderr=subprocess.PIPE, text=True)
            self.procs.append(p)
            procs[u] = p
            if u in kill:  # before it could even import zenoh, let alone say hello
                p.kill()
            threading.Thread(target=_read_trace, args=(u, p, events, errs[u]), daemon=True).start()
        if pause is not None:
            self._pause(procs, events, *pause)
        out = {}
        for u, p in procs.items():
            p.wait(timeout=120)
            if u in kill:
                continue
            assert p.returncode == 0, "".join(errs[u])
            out[u] = json.loads(outs[u].read_text())
        return out

    def _pause(
        self,
        procs: Mapping[str, subprocess.Popen[str]],
        events: queue.Queue[tuple[str, dict[str, Any]]],
        target: str,
        when: Mapping[str, Any],
        resume: str,
    ) -> None:
        decided: set[str] = set()  # the nodes that traced their decision
        while True:  # the stage to stop the target at
            u, ev = events.get(timeout=120)
            if ev.get("stage") == "decided":
                decided.add(u)
            if u == target and all(ev.get(k) == v for k, v in when.items()):
                break
            assert not (u == target and ev.get("stage") == "decided"), f"never reached {when}"
        os.kill(procs[target].pid, signal.SIGSTOP)
        self.stopped.append(procs[target].pid)
        if resume == "others-done":  # every other node has decided without it
            while not set(procs) - {target} <= decided:
                u, ev = events.get(timeout=120)
                if ev.get("stage") == "decided":
                    decided.add(u)
        else:  # "view-change": as soon as another node has timed out on it (or decided)
            while True:
                u, ev = events.get(timeout=120)
                stage = str(ev.get("stage"))
                if u != target and (stage.endswith("-timeout") or stage == "decided"):
                    break
        os.kill(procs[target].pid, signal.SIGCONT)
        self.stopped.remove(procs[target].pid)

    def close(self) -> None:
        for pid in self.stopped:
            os.kill(pid, signal.SIGCONT)
        for p in self.procs:
            if p.poll() is None:
                p.kill()
            p.wait()


def _read_trace(
    uav: str,
    p: subprocess.Popen[str],
    events: queue.Queue[tuple[str, dict[str, Any]]],
    lines: list[str],
) -> None:
    assert p.stderr is not None
    for line in p.stderr:
        lines.append(line)
        with contextlib.suppress(ValueError):
            ev = json.loads(line)
            if isinstance(ev, dict):
                events.put((uav, ev))


@pytest.fixture
def fleet(tmp_path: Path) -> Iterator[Fleet]:
    f = Fleet(tmp_path)
    try:
        yield f
    finally:
        f.close()


def log_as_json(res: Any) -> list[dict[str, Any]]:
    return [
        {
            "index": e.index,
            "bids": [list(b) for b in e.bids],
            "conflicts": {t: list(us) for t, us in e.conflicts.items()},
            "winners": dict(e.winners),
            "displaced": list(e.displaced),
        }
        for e in res.log
    ]


def assert_same_as_in_process(
    results: Mapping[str, Mapping[str, Any]], rows: Mapping[str, Mapping[str, float]]
) -> None:
    ref = negotiate_detailed(rows)
    assert {u: r["task"] for u, r in results.items()} == dict(ref.assignment)
    for u, r in results.items():
        assert r["cost"] == ref.costs.get(u)
        assert (r["rounds"], r["exchanges"]) == (ref.rounds, ref.exchanges)
        assert (r["messages"], r["deliveries"]) == (ref.messages, ref.deliveries)
        assert r["log"] == log_as_json(ref)
        assert not r["excluded"]


@needs_zenoh
def test_fig1_across_three_processes(fleet: Fleet) -> None:
    res = fleet.start(FIG1)
    assert {u: r["task"] for u, r in res.items()} == {"UAV1": "A", "UAV2": "C", "UAV3": "B"}
    assert all(r["rounds"] == 2 and r["messages"] == 5 for r in res.values())
    assert all(r["lost"] == [] for r in res.values())
    assert_same_as_in_process(res, FIG1)


@needs_zenoh
def test_seeded_random_5x8_equals_in_process(fleet: Fleet) -> None:
    rng = np.random.default_rng(20261213)
    mat = rng.uniform(10.0, 100.0, size=(5, 8))
    mat[rng.random((5, 8)) < 0.15] = math.inf  # some infeasible pairs travel as null
    rows = {f"u{i}": {f"t{j}": float(mat[i, j]) for j in range(8)} for i in range(5)}
    res = fleet.start(rows)
    assert_same_as_in_process(res, rows)
    tasks = [r["task"] for r in res.values() if r["task"] is not None]
    assert len(tasks) == len(set(tasks)) == 5


@needs_zenoh
def test_a_peer_killed_before_the_first_round_is_dropped(fleet: Fleet) -> None:
    # UAV1 would win A; killed, it never says hello, so the others drop it after the
    # start-up timeout and negotiate A between themselves.
    res = fleet.start(FIG1, kill=("UAV1",), startup_timeout=6.0)
    assert set(res) == {"UAV2", "UAV3"}
    assert all(r["lost"] == ["UAV1"] and r["view"] == ["UAV2", "UAV3"] for r in res.values())
    tasks = [r["task"] for r in res.values()]
    assert None not in tasks and len(set(tasks)) == 2
    survivors = {u: FIG1[u] for u in ("UAV2", "UAV3")}
    assert_same_as_in_process(res, survivors)
    assert res["UAV2"]["task"] == "A"


def assert_agreed(
    results: Mapping[str, Mapping[str, Any]],
    rows: Mapping[str, Mapping[str, float]],
    healthy: tuple[str, ...],
) -> None:
    """Every node decided the same view and assignment, which the in-process driver over
    that view reproduces; no task twice, every task to a member of the view (a majority
    of the fleet); the ``healthy`` nodes all in it."""
    views = {tuple(r["view"]) for r in results.values() if r["decided"]}
    assert all(r["decided"] for r in results.values()), results
    assert len(views) == 1, views
    (view,) = views
    assert len(view) > len(rows) / 2
    assert set(healthy) <= set(view), (healthy, view)
    assignment = results[view[0]]["assignment"]
    assert all(r["assignment"] == assignment for r in results.values())
    assert {r["epoch"] for r in results.values()} == {results[view[0]]["epoch"]}
    tasks = [t for t in assignment.values() if t is not None]
    assert len(tasks) == len(set(tasks))
    assert set(assignment) == set(view)
    for u, r in results.items():
        assert r["task"] == assignment.get(u)
        assert r["excluded"] == (u not in view)
        assert r["lost"] == [v for v in sorted(rows) if v not in view]
    assert_same_as_in_process({u: results[u] for u in view}, {u: rows[u] for u in view})


ROWS_4X6 = {
    f"u{i}": {f"t{j}": float(c) for j, c in enumerate(row)}
    for i, row in enumerate(np.random.default_rng(11).uniform(5.0, 50.0, size=(4, 6)))
}

# (rows, node to pause, the stage it is stopped at, when it is continued)
PAUSES = [
    (FIG1, "UAV1", {"stage": "vc", "epoch": 0}, "view-change"),
    (FIG1, "UAV1", {"stage": "round", "round": 1}, "others-done"),
    (FIG1, "UAV2", {"stage": "round", "round": 2}, "others-done"),
    (FIG1, "UAV3", {"stage": "round", "round": 3}, "others-done"),
    (FIG1, "UAV2", {"stage": "commit"}, "others-done"),
    (FIG1, "UAV1", {"stage": "round", "round": 1}, "view-change"),
    (FIG1, "UAV3", {"stage": "round", "round": 2}, "view-change"),
    (FIG1, "UAV2", {"stage": "commit"}, "view-change"),
    (ROWS_4X6, "u0", {"stage": "round", "round": 2}, "others-done"),
    (ROWS_4X6, "u3", {"stage": "round", "round": 1}, "view-change"),
]


@needs_zenoh
@pytest.mark.parametrize(("rows", "target", "when", "resume"), PAUSES)
def test_a_paused_node_never_splits_the_views(
    fleet: Fleet,
    rows: Mapping[str, Mapping[str, float]],
    target: str,
    when: Mapping[str, Any],
    resume: str,
) -> None:
    # issue #11: a node stopped past the round timeout made healthy nodes exclude each other
    res = fleet.start(rows, round_timeout=1.0, pause=(target, when, resume))
    assert set(res) == set(rows)
    # stopped until the others are done, the node cannot have held anybody up; continued
    # mid-way, it may be back in the view while a peer that was waiting on it is out
    healthy = tuple(u for u in rows if u != target) if resume == "others-done" else ()
    assert_agreed(res, rows, healthy=healthy)


@needs_zenoh
def test_bus_round_trip_between_two_sessions() -> None:
    a_end, b_end = tcp_endpoint(free_port()), tcp_endpoint(free_port())
    with Bus([a_end], [b_end], "t/rt/*") as a, Bus([b_end], [a_end], "t/rt/*") as b:
        got = None
        for _ in range(100):  # the subscription may still be propagating: publish again
            a.publish("t/rt/a", {"x": 1.5, "y": [1, "s"]})
            got = b.receive(0.1)
            if got is not None:
                break
        assert got is not None and got.key == "t/rt/a"
        assert got.body == {"x": 1.5, "y": [1, "s"]}
        with pytest.raises(InputError, match="JSON"):
            a.publish("t/rt/a", {"bid": ["A", math.inf]})


def test_missing_zenoh_names_the_extra(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setitem(sys.modules, "zenoh", None)  # import zenoh now raises ImportError
    with pytest.raises(MissingExtraError, match=r"uavfleet\[bus\]"):
        Bus([tcp_endpoint(free_port())])


def test_bad_inputs_name_the_field(tmp_path: Path) -> None:
    with pytest.raises(InputError, match=r"peers: 'uav2' must be ID=tcp/HOST:PORT"):
        parse_peers(["uav2"])
    with pytest.raises(InputError, match=r"peers\[uav2\]"):
        parse_peers(["uav2=udp/127.0.0.1:1"])
    with pytest.raises(InputError, match="given twice"):
        parse_peers(["a=tcp/127.0.0.1:1", "a=tcp/127.0.0.1:2"])
    assert parse_peers(["a=tcp/127.0.0.1:1,b=tcp/127.0.0.1:2"]) == {
        "a": "tcp/127.0.0.1:1",
        "b": "tcp/127.0.0.1:2",
    }
    bad = tmp_path / "bad.json"
    bad.write_text('{"A": "cheap"}')
    with pytest.raises(InputError, match=r"costs\[A\]"):
        load_costs(bad)
    ok = tmp_path / "ok.json"
    ok.write_text('{"A": 1, "B": null, "C": "inf"}')
    assert load_costs(ok) == {"A": 1.0, "B": math.inf, "C": math.inf}
    with pytest.raises(InputError, match="listen"):
        NodeConfig(uav="u", costs={"A": 1.0}, peers={}, listen="127.0.0.1:7447")
    with pytest.raises(InputError, match="round_timeout_s"):
        NodeConfig(uav="u", costs={"A": 1.0}, peers={}, listen="tcp/h:1", round_timeout_s=0)
    with pytest.raises(InputError, match="quorum"):
        NodeConfig(uav="u", costs={"A": 1.0}, peers={}, listen="tcp/h:1", quorum=2)
    with pytest.raises(InputError, match="own id"):
        NodeConfig(uav="u", costs={"A": 1.0}, peers={"u": "tcp/h:2"}, listen="tcp/h:1")
    status = run(["negotiate-node", "--id", "u", "--costs", str(bad), "--listen", "tcp/h:1"])
    assert status == 2


def _bus_config(
    u: str,
    rows: dict[str, dict[str, float]],
    *,
    round_s: float,
    startup_s: float,
    linger_s: float,
    decision_s: float,
) -> NodeConfig:
    """UAV ``u``'s node on the in-memory bus (its addresses are never dialled), every other
    UAV of ``rows`` its peer, resending every 50 ms, with these timeouts."""
    return NodeConfig(
        uav=u,
        costs=rows[u],
        peers={p: "tcp/127.0.0.1:1" for p in rows if p != u},
        listen="tcp/127.0.0.1:1",
        round_timeout_s=round_s,
        startup_timeout_s=startup_s,
        resend_s=0.05,
        linger_s=linger_s,
        decision_timeout_s=decision_s,
    )


class _Router:
    """An in-memory bus shared by node threads: every publication is queued for every node
    (reliable, in order per sender, like zenoh over TCP); a node may be 'stopped' for a
    while at its n-th publication (its thread sleeps, its queue keeps filling)."""

    def __init__(self) -> None:
        self.queues: dict[str, queue.Queue[Message]] = {}

    def bus(self, uav: str, stop_at: int | None, stop_s: float) -> _ThreadBus:
        self.queues[uav] = queue.Queue()
        return _ThreadBus(self, uav, stop_at, stop_s)


class _ThreadBus:
    def __init__(self, router: _Router, uav: str, stop_at: int | None, stop_s: float) -> None:
        self.router, self.uav, self.stop_at, self.stop_s = router, uav, stop_at, stop_s
        self.sent = 0

    def publish(self, key: str, body: Mapping[str, Any]) -> None:
        data = json.loads(json.dumps(body))
        for q in self.router.queues.values():
            q.put(Message(key, data))
        self.sent += 1
        if self.sent == self.stop_at:
            time.sleep(self.stop_s)  # stopped: nothing runs, the queue fills

    def receive(self, timeout: float) -> Message | None:
        try:
            return self.router.queues[self.uav].get(timeout=max(0.0, timeout))
        except queue.Empty:
            return None


@pytest.mark.parametrize("seed", range(12))
def test_views_agree_under_random_stops_in_threads(seed: int) -> None:
    # safety does not depend on timing: with short timeouts, one or two nodes stopped at a
    # random publication for a random while, every node that decides decides the same
    rng = np.random.default_rng(seed)
    n = int(rng.integers(3, 6))
    mat = rng.uniform(5.0, 50.0, size=(n, n + 1))
    rows = {f"u{i}": {f"t{j}": float(c) for j, c in enumerate(r)} for i, r in enumerate(mat)}
    router = _Router()
    stopped = {str(u) for u in rng.choice(sorted(rows), size=int(rng.integers(1, 3)))}
    nodes = {}
    for u in rows:
        cfg = _bus_config(u, rows, round_s=0.3, startup_s=2.0, linger_s=0.5, decision_s=3.0)
        stop_at = int(rng.integers(1, 12)) if u in stopped else None
        bus = router.bus(u, stop_at, float(rng.uniform(0.2, 1.5)))
        nodes[u] = _Node(cfg, bus)  # type: ignore[arg-type]
    results: dict[str, Any] = {}
    threads = [
        threading.Thread(target=lambda u=u: results.__setitem__(u, nodes[u].run())) for u in rows
    ]
    for t in threads:
        t.start()
    for t in threads:
        t.join(timeout=120)
    assert set(results) == set(rows)
    decided = {u: r for u, r in results.items() if r.decided}
    assert (
        len({(r.view, r.epoch, tuple(sorted(r.assignment.items()))) for r in decided.values()}) <= 1
    )
    for r in results.values():
        if not r.decided:
            assert r.task is None  # an undecided node never takes a task
    if decided:
        r0 = next(iter(decided.values()))
        assert r0.view is not None and len(r0.view) > n / 2
        tasks = [t for t in r0.assignment.values() if t is not None]
        assert len(tasks) == len(set(tasks))
        ref = negotiate_detailed({u: rows[u] for u in r0.view})
        assert dict(r0.assignment) == dict(ref.assignment)
        assert r0.log == ref.log and r0.messages == ref.messages


class _SlowWakeBus(_ThreadBus):
    """Like :class:`_ThreadBus`, but stopped for ``stop_s`` in its first wait for a message
    (where a node spends its time), after which the backlog arrives gradually, one message
    every ``trickle_s`` (a transport's threads deliver what the socket buffered after the
    process has woken, not all at once)."""

    def __init__(self, router: _Router, uav: str, stop_s: float, trickle_s: float) -> None:
        super().__init__(router, uav, None, stop_s)
        router.queues[uav] = queue.Queue()
        self.trickle_s = trickle_s
        self.woke_at: float | None = None
        self.since_wake = 0

    def receive(self, timeout: float) -> Message | None:
        if self.woke_at is None:
            time.sleep(self.stop_s)  # stopped: nothing runs, the queue fills
            self.woke_at = time.monotonic()
        due = self.woke_at + self.trickle_s * (self.since_wake + 1)
        wait = due - time.monotonic()
        if wait > timeout:
            time.sleep(max(0.0, timeout))
            return None
        time.sleep(max(0.0, wait))
        self.since_wake += 1
        return super().receive(timeout)


def test_a_node_woken_past_its_budget_still_reads_the_decision() -> None:
    # stopped right after its hello for longer than its whole budget (start-up + decision
    # timeouts) while the others decided without it: woken, it must get the time to read
    # what its peers said meanwhile, which arrives gradually, not give up at once
    router = _Router()
    nodes = {}
    for u in FIG1:
        cfg = _bus_config(u, FIG1, round_s=0.3, startup_s=1.0, linger_s=0.2, decision_s=2.0)
        if u == "UAV1":
            bus: _ThreadBus = _SlowWakeBus(router, u, stop_s=4.0, trickle_s=0.005)
        else:
            bus = router.bus(u, None, 0.0)
        nodes[u] = _Node(cfg, bus)  # type: ignore[arg-type]
    results: dict[str, Any] = {}
    threads = [
        threading.Thread(target=lambda u=u: results.__setitem__(u, nodes[u].run())) for u in FIG1
    ]
    for t in threads:
        t.start()
    for t in threads:
        t.join(timeout=120)
    assert set(results) == set(FIG1)
    assert all(r.decided for r in results.values()), results["UAV1"]
    assert {r.view for r in results.values()} == {("UAV2", "UAV3")}
    assert results["UAV1"].excluded and results["UAV1"].task is None
    assert len({tuple(sorted(r.assignment.items())) for r in results.values()}) == 1


class _LossyThreadBus(_ThreadBus):
    """Like :class:`_ThreadBus`, but each delivery to another node is lost with probability
    ``loss`` (seeded): the node must live on its resends and view changes."""

    def __init__(self, router: _Router, uav: str, loss: float, rng: np.random.Generator) -> None:
        super().__init__(router, uav, None, 0.0)
        self.loss, self.rng = loss, rng

    def publish(self, key: str, body: Mapping[str, Any]) -> None:
        data = json.loads(json.dumps(body))
        for u, q in self.router.queues.items():
            if u == self.uav or self.rng.random() >= self.loss:
                q.put(Message(key, data))
        self.sent += 1


@pytest.mark.parametrize("loss", [0.1, 0.5])
@pytest.mark.parametrize("seed", range(3))
def test_lost_messages_never_split_the_decision_nor_double_a_task(seed: int, loss: float) -> None:
    # safety under message loss: every node that decides decides the same, no task is taken
    # twice, a node out of the view takes none; with the whole fleet in the view the result
    # is the in-process negotiation's
    rng = np.random.default_rng(seed)
    n = int(rng.integers(3, 5))
    mat = rng.uniform(5.0, 50.0, size=(n, n + 1))
    rows = {f"u{i}": {f"t{j}": float(c) for j, c in enumerate(r)} for i, r in enumerate(mat)}
    router = _Router()
    nodes = {}
    for k, u in enumerate(rows):
        cfg = _bus_config(u, rows, round_s=0.5, startup_s=3.0, linger_s=1.0, decision_s=10.0)
        router.queues[u] = queue.Queue()
        bus = _LossyThreadBus(router, u, loss, np.random.default_rng([seed, k]))
        nodes[u] = _Node(cfg, bus)  # type: ignore[arg-type]
    results: dict[str, Any] = {}
    threads = [
        threading.Thread(target=lambda u=u: results.__setitem__(u, nodes[u].run())) for u in rows
    ]
    for t in threads:
        t.start()
    for t in threads:
        t.join(timeout=120)
    assert set(results) == set(rows)
    decided = [r for r in results.values() if r.decided]
    assert len({(r.view, r.epoch, tuple(sorted(r.assignment.items()))) for r in decided}) <= 1
    tasks = [r.task for r in results.values() if r.task is not None]
    assert len(tasks) == len(set(tasks))
    for u, r in results.items():
        if not r.decided or u not in r.view:
            assert r.task is None
    full = [r for r in decided if set(r.view) == set(rows)]
    if full:
        assert dict(full[0].assignment) == dict(negotiate_detailed(rows).assignment)
