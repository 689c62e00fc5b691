"""One MAVLink address serving several vehicles (behind mavlink-router or MAVProxy)."""

from __future__ import annotations

import os
from typing import Any

from uavfleet.link._mav import connect
from uavfleet.link.signing import SigningStats, enable_signing
from uavfleet.link.vehicle_link import (
    _MAV_TYPE_GCS,
    GCS_COMPONENT_ID,
    GCS_SYSTEM_ID,
    LinkError,
    VehicleLink,
)


class SharedEndpoint:
    """One MAVLink address serving several vehicles, as behind mavlink-router or MAVProxy:
    one socket (and one signing state), messages handed to the :class:`VehicleLink` of
    their source system id. Each link still locks to the address its vehicle
    authenticated from (behind a router, all of them the router's); commands go to every
    locked address and each vehicle obeys only those addressed to its system id.
    Messages from a system id no link expects are counted in :attr:`unrouted`.
    """

    def __init__(
        self,
        url: str,
        key: bytes | None = None,
        link_id: int = 0,
        source_system: int = GCS_SYSTEM_ID,
        source_component: int = GCS_COMPONENT_ID,
        signing_state: str | os.PathLike[str] | None = None,
    ) -> None:
        self.url = url
        try:
            self.conn = connect(url, source_system, source_component, exclusive=False)
        except OSError as exc:
            raise LinkError(f"{url}: cannot open it: {exc.strerror or exc}") from None
        self.signing: SigningStats | None = (
            enable_signing(self.conn, key, link_id, state_path=signing_state)
            if key is not None
            else None
        )
        self.links: dict[int, VehicleLink] = {}
        self.unrouted = 0
        self.bad_messages = 0

    def add(self, link: VehicleLink) -> None:
        if link.system_id is None:
            raise LinkError(f"link {link.uav_id}: a shared endpoint needs the vehicle's system id")
        other = self.links.get(link.system_id)
        if other is not None:
            raise LinkError(
                f"links {other.uav_id} and {link.uav_id} on {self.url} are both system "
                f"{link.system_id}: a shared endpoint tells vehicles apart by system id"
            )
        self.links[link.system_id] = link

    def remove(self, link: VehicleLink) -> None:
        if self.links.get(link.system_id or -1) is link:
            del self.links[link.system_id or -1]
        if not self.links:
            signer = getattr(self.conn, "uavfleet_signer", None)
            if signer is not None:
                signer.save()
            self.conn.close()

    def uses(self, addr: tuple[str, int]) -> bool:
        """True when some link on this endpoint is locked to ``addr``."""
        return any(lk.peer_addr == addr for lk in self.links.values())

    def dispatch(self, msg: Any) -> None:
        """Hand one message to the link of its source system."""
        if msg.get_type() == "BAD_DATA":
            self.bad_messages += 1
            return
        link = self.links.get(msg.get_srcSystem())
        if link is None:
            if not (msg.get_type() == "HEARTBEAT" and int(msg.type) == _MAV_TYPE_GCS):
                self.unrouted += 1
            return
        link.handle(msg)

    def pump(self, max_messages: int = 1000) -> int:
        """Read and dispatch whatever has arrived (at most ``max_messages``); never blocks."""
        signer = getattr(self.conn, "uavfleet_signer", None)
        if signer is not None:
            signer.now()  # outgoing timestamps follow the wall clock
        n = 0
        while n < max_messages:
            msg = self.conn.recv_msg()
            if msg is None:
                break
            self.dispatch(msg)
            n += 1
        return n
