"""A tiny JSON message bus over eclipse-zenoh (experimental; needs the ``bus`` extra).

Every :class:`Bus` is one zenoh session in *peer* mode with multicast scouting off: it
listens on explicit TCP endpoints (``tcp/127.0.0.1:PORT``) and connects to the endpoints of
the peers it is told about, so nothing leaves the machine unless an endpoint says so.
Messages are JSON objects (UTF-8) published under a key expression; received messages are
queued and read with :meth:`Bus.receive` (a timeout in seconds, wall clock).
"""

from __future__ import annotations

import contextlib
import json
import queue
import socket
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from types import TracebackType
from typing import Any

from uavfleet.errors import InputError, require

LEASE_MS = 60_000


def free_port(host: str = "127.0.0.1") -> int:
    """A TCP port on ``host`` that was free a moment ago (the OS picks it)."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind((host, 0))
        return int(s.getsockname()[1])


def tcp_endpoint(port: int, host: str = "127.0.0.1") -> str:
    """The zenoh locator of a TCP endpoint, e.g. ``tcp/127.0.0.1:7447``."""
    return f"tcp/{host}:{port}"


def check_endpoint(value: str, field: str) -> str:
    """Validate a ``tcp/HOST:PORT`` locator; raises InputError naming ``field``."""
    proto, sep, rest = value.partition("/")
    host, colon, port = rest.rpartition(":")
    if proto != "tcp" or not sep or not colon or not host or not port.isdigit():
        raise InputError(f"{field}: {value!r} is not an endpoint of the form tcp/HOST:PORT")
    if not 0 < int(port) < 65536:
        raise InputError(f"{field}: port {port} out of range 1..65535")
    return value


@dataclass(frozen=True)
class Message:
    """A received message: the key it was published under and its decoded JSON body."""

    key: str
    body: Mapping[str, Any]


def _json_bytes(body: Mapping[str, Any]) -> bytes:
    try:
        return json.dumps(body, separators=(",", ":"), sort_keys=True, allow_nan=False).encode()
    except ValueError as exc:  # inf / nan anywhere in the body
        raise InputError(f"message: not representable in JSON ({exc})") from exc


class Bus:
    """One zenoh peer session: publish JSON objects, receive those under ``subscribe``.

    ``listen``: endpoints this peer accepts connections on; ``connect``: peers' endpoints.
    Connection attempts to a peer that is not up yet are retried every 50–500 ms by zenoh.
    Own publications are delivered to own subscriptions too (filter them by key).
    """

    def __init__(
        self,
        listen: Sequence[str],
        connect: Sequence[str] = (),
        subscribe: str | None = None,
    ) -> None:
        zenoh: Any = require("zenoh", "bus")
        for i, e in enumerate(listen):
            check_endpoint(e, f"listen[{i}]")
        for i, e in enumerate(connect):
            check_endpoint(e, f"connect[{i}]")
        conf = zenoh.Config()
        conf.insert_json5("mode", '"peer"')
        conf.insert_json5("scouting/multicast/enabled", "false")
        conf.insert_json5("listen/endpoints", json.dumps(list(listen)))
        conf.insert_json5("connect/endpoints", json.dumps(list(connect)))
        # the link lease: a session that heard nothing from a peer for this long closes the
        # link and drops what is still queued from it, on waking from a stop too (SIGSTOP):
        # 60 s instead of zenoh's 10 s, so that a node paused for a while still reads what
        # its peers said meanwhile (liveness is judged by the application's own timeouts)
        conf.insert_json5("transport/link/tx/lease", str(LEASE_MS))
        conf.insert_json5(
            "connect/retry",
            '{"period_init_ms": 50, "period_max_ms": 500, "period_increase_factor": 2}',
        )
        self._queue: queue.Queue[Message] = queue.Queue()
        self._close_error: type[BaseException] = zenoh.ZError
        self._session: Any = zenoh.open(conf)
        self._subscriber: Any = None
        self._closed = False
        if subscribe is not None:
            self._subscriber = self._session.declare_subscriber(subscribe, self._on_sample)

    def _on_sample(self, sample: Any) -> None:
        # runs on a zenoh thread: decode and hand over; undecodable messages are dropped
        try:
            body = json.loads(sample.payload.to_bytes())
        except (ValueError, UnicodeDecodeError):
            return
        if isinstance(body, dict):
            self._queue.put(Message(str(sample.key_expr), body))

    def publish(self, key: str, body: Mapping[str, Any]) -> None:
        """Send one JSON object under ``key`` (non-finite floats are refused)."""
        self._session.put(key, _json_bytes(body))

    def receive(self, timeout: float) -> Message | None:
        """The next queued message, waiting at most ``timeout`` s; None if none came."""
        try:
            return self._queue.get(timeout=max(0.0, timeout))
        except queue.Empty:
            return None

    def close(self) -> None:
        """Undeclare the subscription and close the session (idempotent).

        A peer that is stopped (SIGSTOP) cannot acknowledge the close: zenoh then gives up
        after its own timeout and the session is dropped all the same.
        """
        if self._closed:
            return
        self._closed = True
        if self._subscriber is not None:
            self._subscriber.undeclare()
        with contextlib.suppress(self._close_error):
            self._session.close()

    def __enter__(self) -> Bus:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()
