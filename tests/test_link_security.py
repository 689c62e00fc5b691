"""The MAVLink link's weakest packets: each attack against a real MAVLink peer over loopback
UDP (the simulated vehicle, the ground station's VehicleLink), genuine packets made by
pymavlink and forged ones crafted with pymavlink too.

- cross-vehicle replay: a signed command for uav1 sent to uav2;
- a stranger's datagram to the ground station's ``udpin`` port;
- timestamp poisoning: a wrong-key packet stamped in the future;
- replay after a restart (persisted timestamps) and the 60 s window for new streams;
- out-of-range telemetry (latitude 2^31-1, NaN) from the vehicle itself.
"""

from __future__ import annotations

import math
import select
import socket
import threading
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

pytest.importorskip("pymavlink")
pytest.importorskip("pymap3d")

from hypothesis import given, settings
from hypothesis import strategies as st

from uavfleet.io.geo import GeoOrigin
from uavfleet.link._mav import connect, free_udp_port, lock_peer, mavlink, system_id_for
from uavfleet.link.signing import (
    EPOCH_2015_UNIX_S,
    TICKS_PER_S,
    Signer,
    enable_signing,
    wall_timestamp,
)
from uavfleet.link.sim_vehicle import PLANE_MODE_GUIDED, SimVehicle, SimVehicleConfig
from uavfleet.link.vehicle_link import VehicleLink

KEY = bytes(range(32))
WRONG_KEY = bytes(range(50, 82))
ORIGIN = GeoOrigin(47.3968, 8.5430, 400.0)
GUARD_S = 20.0  # generous: only guards against a hang on a loaded machine


def _wait(cond: Any, what: str, timeout_s: float = GUARD_S, poll: Any = None) -> None:
    deadline = time.monotonic() + timeout_s
    while not cond():
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out waiting for {what}")
        if poll is not None:
            poll()
        time.sleep(0.01)


def _reposition_msg(mav_obj: Any, target_system: int, lat: float, lon: float) -> Any:
    mav = mavlink()
    return mav_obj.command_int_encode(
        target_system, 1, mav.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, mav.MAV_CMD_DO_REPOSITION,
        0, 0, -1.0, 1, 0.0, math.nan, round(lat * 1e7), round(lon * 1e7), 100.0,
    )  # fmt: skip


def _vehicle_port(v: SimVehicle) -> int:
    _wait(lambda: v.conn.port.getsockname()[1] != 0, "the vehicle's socket to be bound")
    port: int = v.conn.port.getsockname()[1]
    return port


def _udp_send(port: int, data: bytes) -> None:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.sendto(data, ("127.0.0.1", port))


class Pair:
    """A signed (or unsigned) simulated vehicle and the ground station's link to it."""

    def __init__(self, uid: str, key: bytes | None, state: Path | None = None) -> None:
        self.port = free_udp_port()
        self.link = VehicleLink(
            uid, f"udpin:127.0.0.1:{self.port}", ORIGIN, key=key, link_id=system_id_for(uid),
            system_id=system_id_for(uid),
        )  # fmt: skip
        cfg = SimVehicleConfig(id=uid, lat_deg=47.3975, lon_deg=8.5445, telemetry_hz=20)
        self.vehicle = SimVehicle(
            cfg, f"udpout:127.0.0.1:{self.port}", key=key, signing_state=state
        ).start()
        self.link.wait_telemetry(GUARD_S)

    def close(self) -> None:
        self.vehicle.close()
        self.link.close()


@pytest.fixture
def two_signed() -> Iterator[tuple[Pair, Pair]]:
    a = Pair("uav1", KEY)
    try:
        b = Pair("uav2", KEY)
        try:
            yield a, b
        finally:
            b.close()
    finally:
        a.close()


# -- cross-vehicle replay ------------------------------------------------------------------


def test_vehicles_get_distinct_system_ids() -> None:
    assert [system_id_for(u) for u in ("uav1", "uav3", "uav12", "alpha", "x0", "u251")] == [
        1, 3, 12, 1, 1, 1,
    ]  # fmt: skip
    assert SimVehicleConfig(id="uav3").mav_system_id == 3
    assert SimVehicleConfig(id="uav3", system_id=9).mav_system_id == 9


def test_signed_command_for_uav1_replayed_to_uav2_is_not_obeyed(
    two_signed: tuple[Pair, Pair],
) -> None:
    a, b = two_signed
    assert a.vehicle.system_id == 1 and b.vehicle.system_id == 2
    # the ground station's genuine, signed command for uav1 (bytes as they go on the wire)
    buf = bytes(_reposition_msg(a.link.conn.mav, 1, 47.40, 8.55).pack(a.link.conn.mav))
    a.link.conn.write(buf)
    # ... captured and replayed to uav2, and a broadcast (target 0) signed by a key holder
    _udp_send(_vehicle_port(b.vehicle), buf)
    bcast = bytes(_reposition_msg(b.link.conn.mav, 0, 47.40, 8.55).pack(b.link.conn.mav))
    _udp_send(_vehicle_port(b.vehicle), bcast)
    _wait(lambda: a.vehicle.snapshot()[1] == PLANE_MODE_GUIDED, "uav1 to obey its command")
    # readiness: uav2 answers a genuine command sent after the replay, so it has read both
    b.link.goto((-100.0, 50.0))
    _wait(lambda: b.vehicle.stats.commands_accepted, "uav2 to obey its own command")
    assert b.vehicle.stats.commands_accepted == ["MAV_CMD_DO_REPOSITION"]
    lat, lon = b.vehicle.home.point_to_geodetic(*b.vehicle.snapshot()[2])
    assert math.dist(ORIGIN.point_to_local(lat, lon), (-100.0, 50.0)) < 0.05
    assert a.vehicle.stats.commands_accepted == ["MAV_CMD_DO_REPOSITION"]


def test_link_ignores_another_system_on_its_port(two_signed: tuple[Pair, Pair]) -> None:
    """uav2's genuine signed telemetry, replayed to uav1's link, is not uav1's."""
    a, _b = two_signed
    tel = a.link.telemetry
    assert tel is not None
    fake = connect(f"udpout:127.0.0.1:{a.port}", 2, 1)
    try:
        enable_signing(fake, KEY, 0)
        # a key holder claiming to be system 2, on uav1's port (from another address too)
        for _ in range(5):
            fake.mav.global_position_int_send(0, 474000000, 85500000, 0, 100000, 0, 0, 0, 0)
        _wait(
            lambda: a.link.conn.foreign_datagrams >= 5 or a.link.foreign_messages >= 5,
            "the link to see the stranger's packets",
            poll=a.link.poll,
        )
    finally:
        fake.close()
    now = a.link.telemetry
    assert now is not None and abs(now.lat_deg - 47.4) > 1e-3


# -- udpin answers only the authenticated vehicle ------------------------------------------


def _drain(sock: socket.socket) -> list[bytes]:
    got = []
    while select.select([sock], [], [], 0.2)[0]:
        got.append(sock.recv(4096))
    return got


@pytest.mark.parametrize("key", [KEY, None], ids=["signed", "unsigned"])
def test_udpin_does_not_copy_its_stream_to_a_stranger(key: bytes | None) -> None:
    port = free_udp_port()
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as stranger:
        stranger.bind(("127.0.0.1", 0))
        link = VehicleLink("uav1", f"udpin:127.0.0.1:{port}", ORIGIN, key=key, system_id=1)
        # one datagram before the vehicle is there, a CRC-valid heartbeat as someone else
        probe = connect(f"udpout:127.0.0.1:{port}", 7, 1)
        probe.port.close()
        probe.port = stranger
        probe.mav.heartbeat_send(1, 3, 0, 0, 0)
        link.poll()
        vehicle = SimVehicle(
            SimVehicleConfig(lat_deg=47.3975, lon_deg=8.5445), f"udpout:127.0.0.1:{port}", key=key
        ).start()
        try:
            link.wait_heartbeat(GUARD_S)
            stranger.sendto(b"\xfd\x00hello", ("127.0.0.1", port))  # and one after
            link.poll()
            for _ in range(3):
                link.send_heartbeat()
            link.goto((100.0, 100.0))
            assert link.wait_ack(mavlink().MAV_CMD_DO_REPOSITION, GUARD_S) is not None
            assert _drain(stranger) == []
            assert link.conn.peer[1] == vehicle.conn.port.getsockname()[1]
            assert link.conn.foreign_datagrams >= 1
        finally:
            vehicle.close()
            link.close()


def test_wrong_key_packet_does_not_lock_the_peer() -> None:
    port = free_udp_port()
    link = VehicleLink("uav1", f"udpin:127.0.0.1:{port}", ORIGIN, key=KEY, system_id=1)
    rogue = connect(f"udpout:127.0.0.1:{port}", 1, 1)
    try:
        enable_signing(rogue, WRONG_KEY)
        rogue.mav.heartbeat_send(1, 3, 0, 0, 0)
        _wait(lambda: link.signing is not None and link.signing.rejected >= 1, "the reject",
              poll=link.poll)  # fmt: skip
        assert link.conn.peer is None and link.heartbeat is None
    finally:
        rogue.close()
        link.close()


# -- timestamp poisoning -------------------------------------------------------------------


def _forged(conn_sys: int, conn_comp: int, link_id: int, stamp: int, key: bytes) -> Any:
    """A pymavlink sender signing as stream (link_id, conn_sys, conn_comp) from ``stamp``."""
    c = connect("udpout:127.0.0.1:9", conn_sys, conn_comp)
    c.setup_signing(key, sign_outgoing=True, link_id=link_id, initial_timestamp=stamp)
    return c


def test_wrong_key_future_packet_does_not_lock_out_the_ground_station() -> None:
    """The vehicle side: a forged command in the ground station's stream, stamped a day
    ahead, then the ground station's genuine command must still be obeyed."""
    p = Pair("uav1", KEY)
    try:
        link_id = p.link.conn.mav.signing.link_id
        future = wall_timestamp(time.time()) + 86400 * TICKS_PER_S
        forger = _forged(255, 190, link_id, future, WRONG_KEY)
        try:
            buf = bytes(_reposition_msg(forger.mav, 1, 47.41, 8.56).pack(forger.mav))
        finally:
            forger.close()
        _udp_send(_vehicle_port(p.vehicle), buf)
        assert p.vehicle.signing is not None
        _wait(lambda: p.vehicle.signing.rejected_by_type.get("COMMAND_INT", 0) >= 1, "reject")  # type: ignore[union-attr]
        p.link.goto((-300.0, 200.0))
        assert (
            p.link.wait_ack(mavlink().MAV_CMD_DO_REPOSITION, GUARD_S)
            == mavlink().MAV_RESULT_ACCEPTED
        )
        assert p.vehicle.signing.rejected_by_reason == {"bad_signature": 1}
    finally:
        p.close()


def test_wrong_key_future_heartbeat_does_not_drop_the_vehicle() -> None:
    """The ground-station side, at the parser (a forged packet from the vehicle's own
    address cannot be sent on loopback): the genuine stream keeps being accepted."""
    gs = connect("udpout:127.0.0.1:9", 255, 190)
    vehicle = _forged(1, 1, 0, wall_timestamp(time.time()), KEY)
    forger = _forged(1, 1, 0, wall_timestamp(time.time()) + 86400 * TICKS_PER_S, WRONG_KEY)
    try:
        stats = enable_signing(gs, KEY, 1)
        hb = mavlink().MAVLink_heartbeat_message(1, 3, 0, 0, 4, 3)
        got = []
        for sender in (vehicle, forger, vehicle, vehicle):
            m = gs.mav.parse_char(bytes(hb.pack(sender.mav)))
            got.append(m.get_type() if m is not None else None)
        assert got == ["HEARTBEAT", "BAD_DATA", "HEARTBEAT", "HEARTBEAT"]
        assert stats.rejected_by_reason == {"bad_signature": 1}
    finally:
        for c in (gs, vehicle, forger):
            c.close()


# -- timestamps: the signing rules, as a property against an oracle -----------------------

_NOW = wall_timestamp(1_800_000_000.0)  # a fixed wall time (2027) for the property


@settings(max_examples=60, deadline=None)
@given(
    st.lists(
        st.tuples(
            st.booleans(),  # signed with the right key
            st.integers(0, 2),  # link id of the stream
            st.integers(-90 * TICKS_PER_S, 90 * TICKS_PER_S),  # stamp relative to now
        ),
        min_size=1,
        max_size=25,
    )
)
def test_signer_accepts_exactly_what_the_rules_allow(
    packets: list[tuple[bool, int, int]],
) -> None:
    gs = connect("udpout:127.0.0.1:9", 255, 190)
    senders = []
    try:
        signer = Signer(gs, KEY, 9, wall=lambda: _NOW / TICKS_PER_S + EPOCH_2015_UNIX_S)
        local = int(gs.mav.signing.timestamp)
        last: dict[int, int] = {}
        hb = mavlink().MAVLink_heartbeat_message(1, 3, 0, 0, 4, 3)
        for good, link_id, rel in packets:
            stamp = _NOW + rel
            c = _forged(1, 1, link_id, stamp, KEY if good else WRONG_KEY)
            senders.append(c)
            m = gs.mav.parse_char(bytes(hb.pack(c.mav)))
            accepted = m is not None and m.get_type() == "HEARTBEAT"
            # the oracle: the MAVLink 2 signing rules, state moved only by accepted packets
            if not good:
                want = False
            elif link_id in last:
                want = stamp > last[link_id]
            else:
                want = stamp + 60 * TICKS_PER_S >= local
            assert accepted == want, (good, link_id, rel, last, local)
            if want:
                last[link_id] = stamp
                local = max(local, stamp)
        assert signer.streams == {(k, 1, 1): v for k, v in last.items()}
    finally:
        for c in [gs, *senders]:
            c.close()


# -- replay after a restart ----------------------------------------------------------------


def test_replay_after_a_restart_is_refused(tmp_path: Path) -> None:
    """A command the vehicle obeyed before it restarted is refused after, although it is
    only seconds old (inside the 60 s window for a new stream): the vehicle keeps its
    streams' timestamps (here in a state file)."""
    state = tmp_path / "uav1.signing.json"
    p = Pair("uav1", KEY, state=state)
    try:
        captured = bytes(_reposition_msg(p.link.conn.mav, 1, 47.41, 8.56).pack(p.link.conn.mav))
        p.link.conn.write(captured)
        _wait(lambda: p.vehicle.stats.commands_accepted, "the first command")
        port = p.port
        link = p.link
        p.vehicle.close()
        assert state.exists()
        # the vehicle restarts on the same port; the attacker replays the capture
        v2 = SimVehicle(
            SimVehicleConfig(id="uav1", lat_deg=47.3975, lon_deg=8.5445),
            f"udpout:127.0.0.1:{port}",
            key=KEY,
            signing_state=state,
        ).start()
        try:
            _udp_send(_vehicle_port(v2), captured)
            assert v2.signing is not None
            _wait(lambda: v2.signing.rejected_by_type.get("COMMAND_INT", 0) >= 1, "the refusal")  # type: ignore[union-attr]
            assert v2.signing.rejected_by_reason == {"replayed": 1}
            assert v2.stats.commands_accepted == []
            # and the ground station's next genuine command is obeyed
            link.poll()  # what the old vehicle sent before it stopped
            link.release_peer()  # the restarted vehicle sends from a new port
            _wait(lambda: link.conn.peer is not None, "the link to lock", poll=link.poll)
            link.goto((50.0, 50.0))
            _wait(lambda: v2.stats.commands_accepted, "the genuine command", poll=link.poll)
        finally:
            v2.close()
    finally:
        p.link.close()


def test_a_new_stream_older_than_a_minute_is_refused() -> None:
    """A capture 65 s old, to a vehicle that never saw its stream."""
    port = free_udp_port()
    v = SimVehicle(SimVehicleConfig(id="uav1"), f"udpout:127.0.0.1:{port}", key=KEY).start()
    old = _forged(255, 190, 4, wall_timestamp(time.time() - 65.0), KEY)
    fresh = _forged(255, 190, 5, wall_timestamp(time.time() - 5.0), KEY)
    try:
        vport = _vehicle_port(v)
        _udp_send(vport, bytes(_reposition_msg(old.mav, 1, 47.41, 8.56).pack(old.mav)))
        _udp_send(vport, bytes(_reposition_msg(fresh.mav, 1, 47.42, 8.57).pack(fresh.mav)))
        _wait(lambda: v.stats.commands_accepted, "the fresh command")
        assert v.signing is not None and v.signing.rejected_by_reason == {"stale": 1}
        lat, lon = v.home.point_to_geodetic(*v.snapshot()[2])
        assert (lat, lon) == pytest.approx((47.42, 8.57), abs=1e-6)
    finally:
        old.close()
        fresh.close()
        v.close()


def test_a_board_without_a_clock_keeps_its_timestamp(tmp_path: Path) -> None:
    """A vehicle whose wall clock restarts at 1970 (no RTC) would take any old capture as a
    new stream; its stored timestamp keeps it in the present."""
    state = tmp_path / "v.json"
    gs = connect("udpout:127.0.0.1:9", 1, 1)
    Signer(gs, KEY, 0, state_path=state).save()
    gs.close()
    board = connect("udpout:127.0.0.1:9", 1, 1)
    old = _forged(255, 190, 1, wall_timestamp(time.time() - 65.0), KEY)
    try:
        stats = enable_signing(board, KEY, 0, state_path=state, wall=lambda: 0.0)
        hb = mavlink().MAVLink_heartbeat_message(6, 8, 0, 0, 4, 3)
        m = board.mav.parse_char(bytes(hb.pack(old.mav)))
        assert m is not None and m.get_type() == "BAD_DATA"
        assert stats.rejected_by_reason == {"stale": 1}
    finally:
        board.close()
        old.close()


# -- bad telemetry -------------------------------------------------------------------------


def test_out_of_range_telemetry_is_dropped_and_counted() -> None:
    """From the vehicle itself (its address, its system id): CRC-valid but impossible
    values never reach the mission, and never end the link."""
    port = free_udp_port()
    link = VehicleLink("uav1", f"udpin:127.0.0.1:{port}", ORIGIN, system_id=1)
    v = connect(f"udpout:127.0.0.1:{port}", 1, 1)
    try:
        v.mav.heartbeat_send(1, 3, 0, 0, 4)
        v.mav.gps_global_origin_send(473968000, 85430000, 400000, 0)
        v.mav.global_position_int_send(0, 473975000, 85445000, 500000, 100000, 0, 0, 0, 9000)
        _wait(lambda: link.telemetry is not None, "the first position", poll=link.poll)
        good = link.telemetry
        v.mav.gps_global_origin_send(2**31 - 1, 85430000, 400000, 0)
        v.mav.gps_global_origin_send(473968000, -(2**31), 400000, 0)
        v.mav.global_position_int_send(0, 2**31 - 1, 85445000, 0, 100000, 0, 0, 0, 0)
        v.mav.global_position_int_send(0, 473975000, 2**31 - 1, 0, 100000, 0, 0, 0, 0)
        v.mav.global_position_int_send(0, 473975000, 85445000, 0, -(2**31), 0, 0, 0, 0)
        v.mav.local_position_ned_send(0, math.nan, 0.0, -100.0, 0.0, 0.0, 0.0)
        v.mav.local_position_ned_send(0, 1e30, 0.0, -100.0, 0.0, 0.0, 0.0)
        v.mav.vfr_hud_send(math.nan, math.inf, 90, 50, 500.0, 0.0)
        v.mav.heartbeat_send(1, 3, 0, 0, 4)  # readiness: the last one sent
        n_hb = [0]
        orig = link.handle

        def counting(msg: Any) -> None:
            if msg.get_type() == "HEARTBEAT":
                n_hb[0] += 1
            orig(msg)

        link.handle = counting  # type: ignore[method-assign]
        _wait(lambda: n_hb[0] >= 1, "the last heartbeat", poll=link.poll)
        assert link.bad_telemetry == {
            "GPS_GLOBAL_ORIGIN": 2,
            "GLOBAL_POSITION_INT": 3,
            "LOCAL_POSITION_NED": 2,
            "VFR_HUD": 1,
        }
        assert link.telemetry == good
        assert link._vehicle_origin == GeoOrigin(47.3968, 8.543, 400.0)
    finally:
        v.close()
        link.close()


def test_lock_peer_only_locks_once() -> None:
    port = free_udp_port()
    c = connect(f"udpin:127.0.0.1:{port}", 255, 190)
    try:
        assert c.peer is None
        assert lock_peer(c, ("127.0.0.1", 1)) is True
        assert lock_peer(c, ("127.0.0.1", 2)) is False and c.peer == ("127.0.0.1", 1)
    finally:
        c.close()
    out = connect("udpout:127.0.0.1:9", 255, 190)
    try:
        assert lock_peer(out, ("127.0.0.1", 1)) is False
    finally:
        out.close()


# -- several vehicles on one endpoint (behind a router) -------------------------------------


class Router:
    """A minimal mavlink-router stand-in: vehicles send to its port; it forwards every
    datagram to the ground station from one socket, and the ground station's datagrams
    to every vehicle it has heard. So all vehicles reach the ground station from one
    address, told apart only by system id."""

    def __init__(self, gs_port: int) -> None:
        self.gs = ("127.0.0.1", gs_port)
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        self.port: int = self.sock.getsockname()[1]
        self.vehicles: set[tuple[str, int]] = set()
        self._stop = False
        self.thread = threading.Thread(target=self._run, daemon=True)
        self.thread.start()

    def _run(self) -> None:
        while not self._stop:
            if not select.select([self.sock], [], [], 0.05)[0]:
                continue
            try:
                data, addr = self.sock.recvfrom(65535)
            except OSError:
                return
            if addr == self.gs:
                for v in self.vehicles:
                    self.sock.sendto(data, v)
            else:
                self.vehicles.add(addr)
                self.sock.sendto(data, self.gs)

    def close(self) -> None:
        self._stop = True
        self.thread.join(timeout=5)
        self.sock.close()


@pytest.mark.parametrize("key", [KEY, None], ids=["signed", "unsigned"])
def test_three_vehicles_behind_one_router_are_told_apart(key: bytes | None) -> None:
    from uavfleet.link.endpoint import SharedEndpoint

    port = free_udp_port()
    url = f"udpin:127.0.0.1:{port}"
    ep = SharedEndpoint(url, key=key, link_id=1)
    links = {
        u: VehicleLink(u, url, ORIGIN, system_id=system_id_for(u), endpoint=ep)
        for u in ("uav1", "uav2", "uav3")
    }
    router = Router(port)
    starts = {"uav1": (47.3975, 8.5445), "uav2": (47.3990, 8.5400), "uav3": (47.3950, 8.5480)}
    vehicles = {
        u: SimVehicle(
            SimVehicleConfig(id=u, lat_deg=la, lon_deg=lo), f"udpout:127.0.0.1:{router.port}",
            key=key,
        ).start()
        for u, (la, lo) in starts.items()
    }  # fmt: skip
    try:
        for u, lk in links.items():
            tel = lk.wait_telemetry(GUARD_S)
            # each link sees its own vehicle (they are hundreds of metres apart)
            assert (tel.lat_deg, tel.lon_deg) == pytest.approx(starts[u], abs=5e-4), u
            assert lk.target_system == system_id_for(u)
        assert {lk.peer_addr for lk in links.values()} == {("127.0.0.1", router.port)}
        links["uav2"].goto((-200.0, 100.0))
        assert links["uav2"].wait_ack(mavlink().MAV_CMD_DO_REPOSITION, GUARD_S) == 0
        # only uav2 moved: the others heard the command (the router copies it) and ignored it
        links["uav3"].goto((300.0, -100.0))
        assert links["uav3"].wait_ack(mavlink().MAV_CMD_DO_REPOSITION, GUARD_S) == 0
        assert vehicles["uav1"].stats.commands_accepted == []
        assert vehicles["uav2"].stats.commands_accepted == ["MAV_CMD_DO_REPOSITION"]
        assert vehicles["uav3"].stats.commands_accepted == ["MAV_CMD_DO_REPOSITION"]
        lat, lon = vehicles["uav2"].home.point_to_geodetic(*vehicles["uav2"].snapshot()[2])
        assert math.dist(ORIGIN.point_to_local(lat, lon), (-200.0, 100.0)) < 0.05
        # a mission upload to one of them while the others keep talking
        from uavfleet.link.mission_protocol import waypoint_items

        items = waypoint_items([(47.40, 8.55, 100.0), (47.401, 8.551, 100.0)])
        links["uav1"].upload_mission(items, timeout_s=0.5)
        assert vehicles["uav1"].missions.missions[0] == items
        assert (
            0 not in vehicles["uav2"].missions.missions or not vehicles["uav2"].missions.missions[0]
        )
    finally:
        for v in vehicles.values():
            v.close()
        router.close()
        for lk in links.values():
            lk.close()
    assert ep.conn.port.fileno() == -1  # closed with the last link


def test_shared_endpoint_needs_distinct_system_ids() -> None:
    from uavfleet.link.endpoint import SharedEndpoint
    from uavfleet.link.vehicle_link import LinkError

    url = f"udpin:127.0.0.1:{free_udp_port()}"
    ep = SharedEndpoint(url)
    a = VehicleLink("a", url, ORIGIN, system_id=4, endpoint=ep)
    try:
        with pytest.raises(LinkError, match="both system 4"):
            VehicleLink("b", url, ORIGIN, system_id=4, endpoint=ep)
        with pytest.raises(LinkError, match="needs the vehicle's system id"):
            VehicleLink("c", url, ORIGIN, endpoint=ep)
    finally:
        a.close()


def test_listening_vehicle_answers_one_ground_station_then_the_next() -> None:
    """A vehicle on udpin locks to the ground station that talked first; a second one is
    not answered while the first is active, and is once the first has been silent for
    PEER_TIMEOUT_S (a restarted ground station comes from a new port)."""
    port = free_udp_port()
    v = SimVehicle(SimVehicleConfig(id="uav1"), f"udpin:127.0.0.1:{port}").start()
    first = VehicleLink("uav1", f"udpout:127.0.0.1:{port}", ORIGIN, system_id=1)
    second = None
    try:
        _wait(
            lambda: first.heartbeat is not None,
            "the vehicle to answer",
            poll=lambda: (first.send_heartbeat(), first.poll()),
        )
        first.poll()
        second = VehicleLink("uav1", f"udpout:127.0.0.1:{port}", ORIGIN, system_id=1)
        second.send_heartbeat()
        first.goto((10.0, 10.0))  # readiness: the vehicle has read what came before
        assert first.wait_ack(mavlink().MAV_CMD_DO_REPOSITION, GUARD_S) is not None
        second.poll()
        assert second.heartbeat is None and v.conn.foreign_datagrams >= 1
        first.close()
        _wait(lambda: v.conn.peer is None, "the vehicle to forget the first", timeout_s=60.0)
        _wait(lambda: second.heartbeat is not None, "the vehicle to answer the second",
              poll=lambda: (second.send_heartbeat(), second.poll()))  # fmt: skip
    finally:
        first.close()
        if second is not None:
            second.close()
        v.close()


def test_outgoing_timestamps_follow_the_wall_clock() -> None:
    """A sender that hears nothing still stamps its packets with the wall clock (10 µs
    units since 2015-01-01 UTC), so a peer that restarts later takes it for a new stream
    inside the 60 s window."""
    wall = [1_800_000_000.0]
    c = connect("udpout:127.0.0.1:9", 1, 1)
    try:
        signer = Signer(c, KEY, 0, wall=lambda: wall[0])
        hb = mavlink().MAVLink_heartbeat_message(1, 3, 0, 0, 4, 3)
        first = bytes(hb.pack(c.mav))
        wall[0] += 3600.0  # an hour of sending, nothing received
        signer.now()
        later = bytes(hb.pack(c.mav))
        stamp = [int.from_bytes(b[-12:-6], "little") for b in (first, later)]
        assert stamp[0] == wall_timestamp(1_800_000_000.0)
        assert stamp[1] == wall_timestamp(1_800_003_600.0)
        assert wall_timestamp(EPOCH_2015_UNIX_S + 1.5) == 150_000
    finally:
        c.close()
