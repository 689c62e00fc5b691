"""The MAVLink mission protocol: ground-side upload and download, and a vehicle-side server.

Upload: ``MISSION_COUNT`` → the vehicle asks for each item with ``MISSION_REQUEST_INT``
(older autopilots: ``MISSION_REQUEST``, answered with a float ``MISSION_ITEM``) → we send
``MISSION_ITEM_INT`` → the vehicle ends with ``MISSION_ACK``. Download:
``MISSION_REQUEST_LIST`` → ``MISSION_COUNT`` → we request each item → ``MISSION_ACK``.
Lost messages are handled by timeouts and a bounded number of resends on both sides.

Positions in items are integers of 1e-7 degrees (``x`` latitude, ``y`` longitude) and
``z`` metres in the item's frame (default: relative to home, ``GLOBAL_RELATIVE_ALT_INT``).
"""

from __future__ import annotations

import functools
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from typing import Any

from uavfleet.errors import UAVFleetError
from uavfleet.link._mav import mavlink

MISSION = 0  # MAV_MISSION_TYPE_MISSION
FENCE = 1  # MAV_MISSION_TYPE_FENCE
RALLY = 2  # MAV_MISSION_TYPE_RALLY

MAV_CMD_NAV_WAYPOINT = 16
MAV_FRAME_GLOBAL_RELATIVE_ALT_INT = 6
MAV_FRAME_GLOBAL_RELATIVE_ALT = 3
_INT_FRAME_OF = {0: 5, 3: 6, 10: 11}  # float frame → its _INT twin (same meaning, int lat/lon)
_FLOAT_FRAME_OF = {v: k for k, v in _INT_FRAME_OF.items()}

MAV_MISSION_ACCEPTED = 0
MAV_MISSION_UNSUPPORTED = 3
MAV_MISSION_INVALID_SEQUENCE = 13
MAV_MISSION_OPERATION_CANCELLED = 15

MISSION_TYPES = ("MISSION_COUNT", "MISSION_REQUEST_INT", "MISSION_REQUEST", "MISSION_ACK")


class MissionTransferError(UAVFleetError):
    """A mission upload or download failed: the vehicle refused it or stopped answering."""


@dataclass(frozen=True)
class MissionItem:
    """One mission item, field for field as MAVLink's ``MISSION_ITEM_INT``."""

    seq: int
    command: int = MAV_CMD_NAV_WAYPOINT
    frame: int = MAV_FRAME_GLOBAL_RELATIVE_ALT_INT
    current: int = 0
    autocontinue: int = 1
    param1: float = 0.0
    param2: float = 0.0
    param3: float = 0.0
    param4: float = 0.0
    x: int = 0
    y: int = 0
    z: float = 0.0
    mission_type: int = MISSION

    @property
    def lat_deg(self) -> float:
        return self.x / 1e7

    @property
    def lon_deg(self) -> float:
        return self.y / 1e7

    @classmethod
    def from_message(cls, msg: Any) -> MissionItem:
        """From a received ``MISSION_ITEM_INT`` or (float degrees) ``MISSION_ITEM``."""
        is_int = msg.get_type() == "MISSION_ITEM_INT"
        frame = int(msg.frame) if is_int else _INT_FRAME_OF.get(int(msg.frame), int(msg.frame))
        return cls(
            seq=int(msg.seq),
            command=int(msg.command),
            frame=frame,
            current=int(msg.current),
            autocontinue=int(msg.autocontinue),
            param1=float(msg.param1),
            param2=float(msg.param2),
            param3=float(msg.param3),
            param4=float(msg.param4),
            x=int(msg.x) if is_int else round(float(msg.x) * 1e7),
            y=int(msg.y) if is_int else round(float(msg.y) * 1e7),
            z=float(msg.z),
            mission_type=int(getattr(msg, "mission_type", MISSION)),
        )

    def send_int(self, conn: Any, target_system: int, target_component: int) -> None:
        conn.mav.mission_item_int_send(
            target_system, target_component, self.seq, self.frame, self.command,
            self.current, self.autocontinue, self.param1, self.param2, self.param3,
            self.param4, self.x, self.y, self.z, self.mission_type,
        )  # fmt: skip

    def send_float(self, conn: Any, target_system: int, target_component: int) -> None:
        """As a legacy ``MISSION_ITEM`` (lat/lon as float degrees), for ``MISSION_REQUEST``."""
        conn.mav.mission_item_send(
            target_system, target_component, self.seq,
            _FLOAT_FRAME_OF.get(self.frame, self.frame), self.command, self.current,
            self.autocontinue, self.param1, self.param2, self.param3, self.param4,
            self.x / 1e7, self.y / 1e7, self.z, self.mission_type,
        )  # fmt: skip


def waypoint_items(
    points: Sequence[tuple[float, float, float]],
    acceptance_radius_m: float = 0.0,
    mission_type: int = MISSION,
) -> list[MissionItem]:
    """``NAV_WAYPOINT`` items through ``(lat_deg, lon_deg, alt_m relative to home)`` points."""
    return [
        MissionItem(
            seq=i,
            current=1 if i == 0 else 0,
            param2=acceptance_radius_m,
            x=round(lat * 1e7),
            y=round(lon * 1e7),
            z=float(alt),
            mission_type=mission_type,
        )
        for i, (lat, lon, alt) in enumerate(points)
    ]


@dataclass
class TransferReport:
    """How a transfer went: items moved and how many resends it needed."""

    items: int
    resends: int = 0


def _result_name(code: int) -> str:
    enum = mavlink().enums.get("MAV_MISSION_RESULT", {})
    entry = enum.get(code)
    return entry.name if entry is not None else str(code)


class _Receiver:
    """Reads a connection until a wanted message from the target arrives or time runs out;
    everything else goes to ``on_other`` (so telemetry is not lost during a transfer)."""

    def __init__(
        self,
        conn: Any,
        target_system: int,
        mission_type: int,
        on_other: Callable[[Any], None] | None,
        clock: Callable[[], float],
    ) -> None:
        self.conn = conn
        self.target_system = target_system
        self.mission_type = mission_type
        self.on_other = on_other
        self.clock = clock

    def next(self, wanted: Sequence[str], timeout_s: float) -> Any:
        deadline = self.clock() + timeout_s
        while True:
            left = deadline - self.clock()
            if left <= 0:
                return None
            msg = self.conn.recv_match(blocking=True, timeout=left)
            if msg is None:
                continue
            kind = msg.get_type()
            if (
                kind in wanted
                and msg.get_srcSystem() == self.target_system
                and int(getattr(msg, "mission_type", MISSION)) == self.mission_type
            ):
                return msg
            if self.on_other is not None and kind != "BAD_DATA":
                self.on_other(msg)


def upload_mission(
    conn: Any,
    items: Sequence[MissionItem],
    target_system: int,
    target_component: int,
    mission_type: int = MISSION,
    timeout_s: float = 1.0,
    retries: int = 5,
    on_other: Callable[[Any], None] | None = None,
    clock: Callable[[], float] = time.monotonic,
) -> TransferReport:
    """Upload ``items`` (renumbered 0..n-1, given ``mission_type``) to a vehicle.

    Each wait lasts ``timeout_s`` (s); after a silent wait the last message is sent again,
    at most ``retries`` times in a row. Raises :class:`MissionTransferError` when the
    vehicle refuses the mission (naming the ``MAV_MISSION_RESULT``) or stops answering.
    """
    items = [replace(it, seq=i, mission_type=mission_type) for i, it in enumerate(items)]
    rx = _Receiver(conn, target_system, mission_type, on_other, clock)
    report = TransferReport(items=len(items))

    def send_count() -> None:
        conn.mav.mission_count_send(target_system, target_component, len(items), mission_type)

    resend: Callable[[], None] = send_count
    send_count()
    silent = 0
    requested: set[int] = set()
    while True:
        msg = rx.next(("MISSION_REQUEST_INT", "MISSION_REQUEST", "MISSION_ACK"), timeout_s)
        if msg is None:
            silent += 1
            if silent > retries:
                raise MissionTransferError(
                    f"mission upload: no answer from system {target_system} after "
                    f"{retries} resends ({len(requested)}/{len(items)} items requested)"
                )
            report.resends += 1
            resend()
            continue
        silent = 0
        kind = msg.get_type()
        if kind == "MISSION_ACK":
            if int(msg.type) != 0:  # MAV_MISSION_ACCEPTED
                raise MissionTransferError(
                    f"mission upload refused by system {target_system}: {_result_name(int(msg.type))}"
                )
            if len(requested) < len(items):
                # An ACK before every item was asked for would mean a different mission.
                raise MissionTransferError(
                    f"mission upload: vehicle accepted after {len(requested)} of {len(items)} items"
                )
            return report
        seq = int(msg.seq)
        if not 0 <= seq < len(items):
            raise MissionTransferError(
                f"mission upload: vehicle asked for item {seq} of {len(items)}"
            )
        requested.add(seq)
        item = items[seq]
        send = item.send_int if kind == "MISSION_REQUEST_INT" else item.send_float
        resend = functools.partial(send, conn, target_system, target_component)
        resend()


def _has_seq(seq: int, msg: Any) -> bool:
    return int(msg.seq) == seq


def download_mission(
    conn: Any,
    target_system: int,
    target_component: int,
    mission_type: int = MISSION,
    timeout_s: float = 1.0,
    retries: int = 5,
    on_other: Callable[[Any], None] | None = None,
    clock: Callable[[], float] = time.monotonic,
) -> list[MissionItem]:
    """Download the vehicle's mission (or fence / rally points) of ``mission_type``."""
    rx = _Receiver(conn, target_system, mission_type, on_other, clock)

    def ask(send: Callable[[], None], wanted: tuple[str, ...], check: Callable[[Any], bool]) -> Any:
        for _ in range(retries + 1):
            send()
            deadline = clock() + timeout_s
            while (left := deadline - clock()) > 0:
                msg = rx.next((*wanted, "MISSION_ACK"), left)
                if msg is None:
                    break
                if msg.get_type() == "MISSION_ACK" and int(msg.type) != 0:
                    raise MissionTransferError(
                        f"mission download refused by system {target_system}: "
                        f"{_result_name(int(msg.type))}"
                    )
                if msg.get_type() in wanted and check(msg):
                    return msg
        raise MissionTransferError(
            f"mission download: no answer from system {target_system} after {retries} resends"
        )

    count_msg = ask(
        lambda: conn.mav.mission_request_list_send(target_system, target_component, mission_type),
        ("MISSION_COUNT",),
        lambda m: True,
    )
    items = []
    for seq in range(int(count_msg.count)):
        msg = ask(
            functools.partial(
                conn.mav.mission_request_int_send,
                target_system,
                target_component,
                seq,
                mission_type,
            ),
            ("MISSION_ITEM_INT", "MISSION_ITEM"),
            functools.partial(_has_seq, seq),
        )
        items.append(MissionItem.from_message(msg))
    conn.mav.mission_ack_send(target_system, target_component, 0, mission_type)
    return items


@dataclass
class _Upload:
    peer: tuple[int, int]
    count: int
    items: list[MissionItem] = field(default_factory=list)
    last_request_s: float = 0.0
    resends: int = 0


class MissionServer:
    """The vehicle side of the mission protocol, driven by :meth:`handle` and :meth:`tick`.

    Stores one list of items per mission type. ``drop_once`` holds item numbers whose first
    arrival is ignored (to exercise the resend paths in tests); ``legacy_requests`` asks
    with ``MISSION_REQUEST`` instead of ``MISSION_REQUEST_INT``.
    """

    def __init__(
        self,
        conn: Any,
        request_timeout_s: float = 0.5,
        max_resends: int = 5,
        drop_once: Sequence[int] = (),
        legacy_requests: bool = False,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        self.conn = conn
        self.legacy_requests = legacy_requests
        self.request_timeout_s = request_timeout_s
        self.max_resends = max_resends
        self.missions: dict[int, list[MissionItem]] = {MISSION: [], FENCE: [], RALLY: []}
        self.completed_uploads = 0
        self.dropped = 0
        self._uploads: dict[int, _Upload] = {}
        self._drop = set(drop_once)
        self._clock = clock

    def _request(self, up: _Upload, mission_type: int) -> None:
        ts, tc = up.peer
        if self.legacy_requests:  # as older autopilots do: the answer is a float MISSION_ITEM
            self.conn.mav.mission_request_send(ts, tc, len(up.items), mission_type)
        else:
            self.conn.mav.mission_request_int_send(ts, tc, len(up.items), mission_type)
        up.last_request_s = self._clock()

    def handle(self, msg: Any) -> bool:
        """Process one message; True if it belonged to the mission protocol."""
        kind = msg.get_type()
        mtype = int(getattr(msg, "mission_type", MISSION))
        peer = (msg.get_srcSystem(), msg.get_srcComponent())
        mav = self.conn.mav
        if kind == "MISSION_COUNT":
            if mtype not in self.missions:
                mav.mission_ack_send(*peer, MAV_MISSION_UNSUPPORTED, mtype)
                return True
            up = _Upload(peer, int(msg.count))
            if up.count == 0:
                self.missions[mtype] = []
                self.completed_uploads += 1
                mav.mission_ack_send(*peer, 0, mtype)
                return True
            self._uploads[mtype] = up
            self._request(up, mtype)
            return True
        if kind in ("MISSION_ITEM_INT", "MISSION_ITEM"):
            up_or_none = self._uploads.get(mtype)
            if up_or_none is None:
                return True
            up = up_or_none
            item = MissionItem.from_message(msg)
            if item.seq == len(up.items) and item.seq in self._drop:
                self._drop.discard(item.seq)
                self.dropped += 1
                return True
            if item.seq != len(up.items):
                self._request(up, mtype)  # out of order: ask again for the one we need
                return True
            up.items.append(item)
            up.resends = 0
            if len(up.items) == up.count:
                self.missions[mtype] = up.items
                del self._uploads[mtype]
                self.completed_uploads += 1
                mav.mission_ack_send(*peer, 0, mtype)
            else:
                self._request(up, mtype)
            return True
        if kind == "MISSION_REQUEST_LIST":
            mav.mission_count_send(*peer, len(self.missions.get(mtype, [])), mtype)
            return True
        if kind in ("MISSION_REQUEST_INT", "MISSION_REQUEST"):
            stored = self.missions.get(mtype, [])
            seq = int(msg.seq)
            if not 0 <= seq < len(stored):
                mav.mission_ack_send(*peer, MAV_MISSION_INVALID_SEQUENCE, mtype)
            elif kind == "MISSION_REQUEST_INT":
                stored[seq].send_int(self.conn, *peer)
            else:
                stored[seq].send_float(self.conn, *peer)
            return True
        if kind == "MISSION_CLEAR_ALL":
            types = list(self.missions) if mtype == 255 else [mtype]
            for t in types:
                self.missions[t] = []
            mav.mission_ack_send(*peer, 0, mtype)
            return True
        return bool(kind == "MISSION_ACK")

    def tick(self) -> None:
        """Ask again for an item that did not arrive in time; give up after ``max_resends``."""
        now = self._clock()
        for mtype, up in list(self._uploads.items()):
            if now - up.last_request_s < self.request_timeout_s:
                continue
            if up.resends >= self.max_resends:
                del self._uploads[mtype]
                self.conn.mav.mission_ack_send(*up.peer, MAV_MISSION_OPERATION_CANCELLED, mtype)
                continue
            up.resends += 1
            self._request(up, mtype)
