"""Loading pymavlink (the ``mavlink`` extra) for MAVLink 2 with the ArduPilot dialect.

pymavlink chooses the wire protocol from the ``MAVLINK20`` environment variable when
``mavutil`` is imported; uavfleet only speaks MAVLink 2 (signing needs it), so the
variable is set before the first import.
"""

from __future__ import annotations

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


def connect(url: str, source_system: int, source_component: int) -> Any:
    """A pymavlink connection (``udpin:HOST:PORT`` / ``udpout:HOST:PORT`` / ...), MAVLink 2."""
    mu = mavutil()
    conn = mu.mavlink_connection(
        url,
        source_system=source_system,
        source_component=source_component,
        dialect=DIALECT,
        autoreconnect=False,
    )
    conn.WIRE_PROTOCOL_VERSION = "2.0"
    return conn


def free_udp_port(host: str = "127.0.0.1") -> int:
    """A UDP port on ``host`` that is free right now (for tests and demos)."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind((host, 0))
        port: int = s.getsockname()[1]
        return port
