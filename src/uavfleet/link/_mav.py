"""Loading pymavlink (the ``mavlink`` extra) for MAVLink 2 with the ArduPilot dialect.

pymavlink chooses the wire protocol from the ``MAVLINK20`` environment variable when
``mavutil`` is imported; uavfleet only speaks MAVLink 2 (signing needs it), so the
variable is set before the first import.
"""

from __future__ import annotations

import contextlib
import os
import socket
from typing import Any

from uavfleet.errors import MissingExtraError

DIALECT = "ardupilotmega"


def mavutil() -> Any:
    """The ``pymavlink.mavutil`` module, set up for MAVLink 2 (``ardupilotmega`` dialect)."""
    os.environ.setdefault("MAVLINK20", "1")
    try:
        from pymavlink import mavutil as mu
    except ImportError as exc:
        raise MissingExtraError("pymavlink", "mavlink") from exc
    if getattr(mu, "mavlink", None) is None or mu.mavlink.WIRE_PROTOCOL_VERSION != "2.0":
        os.environ["MAVLINK20"] = "1"
        mu.set_dialect(DIALECT)
    return mu


def mavlink() -> Any:
    """The MAVLink 2 message module (constants such as ``MAV_CMD_DO_REPOSITION``)."""
    return mavutil().mavlink


_udpin_class: Any = None


def _locked_udpin() -> Any:
    """pymavlink's ``udpin`` socket, made to talk only to the peers it is locked to (the
    class is built on first use).

    pymavlink 2.4.50's ``udpin`` sends everything it writes to every address that ever sent
    it a datagram, so one datagram from anywhere makes it copy its (signed) command stream
    there. This one sends nothing until :meth:`lock_peer` names a peer (the owner calls it
    once a vehicle has authenticated), then only to the locked peers. With ``exclusive``
    (one vehicle on the socket), datagrams from other addresses are then dropped unread and
    counted in ``foreign_datagrams``; several vehicles on one socket (``exclusive`` False)
    are told apart by system id by the owner. ``last_src`` is the address of the datagram
    the last returned message came from.
    """
    global _udpin_class
    if _udpin_class is not None:
        return _udpin_class
    mu = mavutil()

    class LockedUDPIn(mu.mavudp):  # type: ignore[misc, name-defined]
        def __init__(self, device: str, exclusive: bool = True, **kw: Any) -> None:
            super().__init__(device, input=True, **kw)
            self.peers: list[tuple[str, int]] = []
            self.exclusive = exclusive
            self.last_src: tuple[str, int] | None = None
            self._datagram_src: tuple[str, int] | None = None
            self.foreign_datagrams = 0

        @property
        def peer(self) -> tuple[str, int] | None:
            return self.peers[0] if self.peers else None

        def lock_peer(self, addr: tuple[str, int]) -> None:
            if addr not in self.peers:
                self.peers.append(addr)

        def release_peer(self, addr: tuple[str, int] | None = None) -> None:
            """Forget ``addr`` (None: every peer)."""
            if addr is None:
                self.peers.clear()
            elif addr in self.peers:
                self.peers.remove(addr)

        def recv(self, n: int | None = None) -> Any:
            while True:
                try:
                    data, addr = self.port.recvfrom(mu.UDP_MAX_PACKET_LEN)
                except OSError:
                    return b""
                if self.exclusive and self.peers and addr not in self.peers:
                    self.foreign_datagrams += 1
                    continue
                self._datagram_src = addr
                return data

        def write(self, buf: Any) -> None:
            for addr in self.peers:
                with contextlib.suppress(OSError):  # as pymavlink: an error is a lost packet
                    self.port.sendto(buf, addr)

        def recv_msg(self) -> Any:
            # Messages still buffered from the previous datagram first, so that last_src
            # always names the datagram a message came from.
            self.pre_message()
            src = self._datagram_src
            m = self.mav.parse_char(b"")
            if m is None:
                s = self.recv()
                src = self._datagram_src
                if len(s) > 0:
                    m = self.mav.parse_char(s)
            if m is not None:
                self.last_src = src
                self.post_message(m)
            return m

    _udpin_class = LockedUDPIn
    return LockedUDPIn


def connect(url: str, source_system: int, source_component: int, exclusive: bool = True) -> Any:
    """A pymavlink connection (``udpin:HOST:PORT`` / ``udpout:HOST:PORT`` / ...), MAVLink 2.

    ``udpin`` gives a socket that answers only the peers it is locked to (see
    :func:`_locked_udpin`; ``exclusive``: one vehicle on it); the owner of the connection
    decides when to lock it.
    """
    mu = mavutil()
    if url.startswith("udpin:"):
        conn = _locked_udpin()(
            url[len("udpin:") :],
            exclusive=exclusive,
            source_system=source_system,
            source_component=source_component,
        )
    else:
        conn = mu.mavlink_connection(
            url,
            source_system=source_system,
            source_component=source_component,
            dialect=DIALECT,
            autoreconnect=False,
        )
    conn.WIRE_PROTOCOL_VERSION = "2.0"
    return conn


def lock_peer(conn: Any, addr: Any) -> bool:
    """Lock a ``udpin`` connection to ``addr`` when it has no peer yet (no-op for other
    kinds); True if it locked now."""
    if getattr(conn, "peer", "n/a") is None and addr is not None:
        conn.lock_peer(addr)
        return True
    return False


def system_id_for(uav_id: str, fallback: int = 1) -> int:
    """The MAVLink system id of vehicle ``uav_id``: its trailing number when that is in
    1..250 (``uav3`` -> 3), else ``fallback``. 255 and the 251..254 range are left to
    ground stations and companions."""
    digits = ""
    for ch in reversed(uav_id):
        if not ch.isdigit():
            break
        digits = ch + digits
    if digits and 1 <= int(digits) <= 250:
        return int(digits)
    return fallback


def free_udp_port(host: str = "127.0.0.1") -> int:
    """A UDP port on ``host`` that is free right now (for tests and demos)."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind((host, 0))
        port: int = s.getsockname()[1]
        return port
