"""Mission upload/download with the MAVLink mission protocol, against our simulated vehicle,
a bare vehicle-side server (lossy or legacy), and MAVSDK's MissionRawServer."""

from __future__ import annotations

import threading
import time
from collections.abc import Iterator
from typing import Any

import pytest

pytest.importorskip("pymavlink")

from uavfleet.io.geo import GeoOrigin
from uavfleet.link._mav import connect, free_udp_port, lock_peer
from uavfleet.link.mission_protocol import (
    FENCE,
    MISSION,
    MissionItem,
    MissionServer,
    MissionTransferError,
    download_mission,
    upload_mission,
    waypoint_items,
)
from uavfleet.link.sim_vehicle import SimVehicle, SimVehicleConfig
from uavfleet.link.vehicle_link import VehicleLink

ORIGIN = GeoOrigin(47.3968, 8.5430, 400.0)


def fifty_items() -> list[MissionItem]:
    pts = [(47.3968 + 1e-4 * (i % 10), 8.5430 + 1e-4 * (i // 10), 80.0 + i) for i in range(50)]
    return waypoint_items(pts, acceptance_radius_m=5.0)


@pytest.fixture
def pair() -> Iterator[tuple[SimVehicle, VehicleLink]]:
    port = free_udp_port()
    link = VehicleLink("uav1", f"udpin:127.0.0.1:{port}", ORIGIN)
    sim = SimVehicle(
        SimVehicleConfig(mission_drop_once=(7, 31)), f"udpout:127.0.0.1:{port}"
    ).start()
    try:
        link.wait_heartbeat(5.0)
        yield sim, link
    finally:
        sim.close()
        link.close()


def test_upload_50_items_to_the_sim_vehicle_and_download_them(
    pair: tuple[SimVehicle, VehicleLink],
) -> None:
    sim, link = pair
    items = fifty_items()
    report = link.upload_mission(items, timeout_s=0.3)
    assert report.items == 50
    assert sim.missions.dropped == 2  # items 7 and 31 were lost once, and sent again
    assert sim.missions.missions[MISSION] == items
    assert link.download_mission() == items
    # telemetry kept flowing into the link during the transfer
    assert link.telemetry is not None


def test_fence_upload_is_kept_apart_from_the_mission(pair: tuple[SimVehicle, VehicleLink]) -> None:
    sim, link = pair
    link.upload_mission(fifty_items()[:3], timeout_s=0.3)
    fence = [MissionItem(seq=i, command=5003, x=473968000 + i, y=85430000) for i in range(4)]
    link.upload_mission(fence, mission_type=FENCE, timeout_s=0.3)
    assert len(sim.missions.missions[MISSION]) == 3
    assert [it.command for it in sim.missions.missions[FENCE]] == [5003] * 4
    assert all(it.mission_type == FENCE for it in link.download_mission(FENCE))


def test_empty_upload_clears_the_mission(pair: tuple[SimVehicle, VehicleLink]) -> None:
    sim, link = pair
    link.upload_mission(fifty_items()[:5], timeout_s=0.3)
    link.upload_mission([], timeout_s=0.3)
    assert sim.missions.missions[MISSION] == []
    assert link.download_mission() == []


class BareServer:
    """A vehicle that is nothing but a MissionServer and a heartbeat (thread)."""

    def __init__(self, port: int, **kw: Any) -> None:
        self.conn = connect(f"udpout:127.0.0.1:{port}", 3, 1)
        self.server = MissionServer(self.conn, request_timeout_s=0.2, **kw)
        self.stop = threading.Event()
        self.thread = threading.Thread(target=self.loop, daemon=True)
        self.thread.start()

    def loop(self) -> None:
        next_hb = 0.0
        while not self.stop.is_set():
            if time.monotonic() >= next_hb:
                self.conn.mav.heartbeat_send(1, 3, 0, 0, 4)
                next_hb = time.monotonic() + 0.5
            while (msg := self.conn.recv_msg()) is not None:
                self.server.handle(msg)
            self.server.tick()
            self.conn.select(0.01)

    def close(self) -> None:
        self.stop.set()
        self.thread.join(5)
        self.conn.close()


def _ground(port: int) -> Any:
    gcs = connect(f"udpin:127.0.0.1:{port}", 255, 190)
    assert gcs.recv_match(type="HEARTBEAT", blocking=True, timeout=5) is not None
    lock_peer(gcs, gcs.last_src)  # a udpin socket answers the peer it is locked to
    return gcs


def test_legacy_mission_request_gets_float_items() -> None:
    port = free_udp_port()
    gcs = connect(f"udpin:127.0.0.1:{port}", 255, 190)
    srv = BareServer(port, legacy_requests=True)
    try:
        assert gcs.recv_match(type="HEARTBEAT", blocking=True, timeout=5) is not None
        lock_peer(gcs, gcs.last_src)  # a udpin socket answers the peer it is locked to
        items = fifty_items()
        upload_mission(gcs, items, 3, 1, timeout_s=0.3)
        got = srv.server.missions[MISSION]
        # MISSION_ITEM carries float32 degrees: half an ulp at 47 deg is 1.9e-6 deg (~0.2 m),
        # which is why the _INT messages exist
        assert len(got) == 50
        for a, b in zip(got, items, strict=True):
            assert a.frame == b.frame and a.command == b.command and a.z == b.z
            assert abs(a.x - b.x) <= 20 and abs(a.y - b.y) <= 20
        assert download_mission(gcs, 3, 1, timeout_s=0.3) == got
    finally:
        srv.close()
        gcs.close()


def test_silent_vehicle_times_out_with_a_clear_error() -> None:
    port = free_udp_port()
    srv = BareServer(port)
    gcs = _ground(port)
    srv.close()  # the vehicle goes away after its heartbeat
    try:
        with pytest.raises(MissionTransferError, match="no answer from system 3 after 2 resends"):
            upload_mission(gcs, fifty_items(), 3, 1, timeout_s=0.1, retries=2)
        with pytest.raises(MissionTransferError, match="download: no answer"):
            download_mission(gcs, 3, 1, timeout_s=0.1, retries=1)
    finally:
        gcs.close()


def test_refused_upload_names_the_result() -> None:
    port = free_udp_port()
    srv = BareServer(port)
    gcs = _ground(port)
    try:
        with pytest.raises(MissionTransferError, match="MAV_MISSION_UNSUPPORTED"):
            upload_mission(gcs, fifty_items()[:2], 3, 1, mission_type=7, timeout_s=0.3)
    finally:
        srv.close()
        gcs.close()


def test_mavsdk_mission_raw_server_accepts_our_50_item_upload() -> None:
    mavsdk = pytest.importorskip("mavsdk")
    from mavsdk.plugins.mission_raw_server import MissionRawServer

    port = free_udp_port()
    link = VehicleLink("px4", f"udpin:127.0.0.1:{port}", ORIGIN)
    vehicle = mavsdk.Mavsdk(
        mavsdk.Configuration.create_with_component_type(mavsdk.ComponentType.AUTOPILOT)
    )
    received: list[Any] = []
    done = threading.Event()

    def on_mission(result: Any, plan: Any, _ud: Any) -> None:
        received.append((result, plan.mission_items))
        done.set()

    try:
        assert int(vehicle.add_any_connection(f"udpout://127.0.0.1:{port}")) == 0
        server = MissionRawServer(vehicle.server_component())
        server.subscribe_incoming_mission(on_mission)
        link.wait_heartbeat(10.0)
        items = fifty_items()
        report = link.upload_mission(items, timeout_s=1.0)
        assert report.items == 50
        assert done.wait(5.0)
        result, got = received[0]
        assert result.name == "SUCCESS"
        assert len(got) == 50
        for theirs, ours in zip(got, items, strict=True):
            assert (theirs.seq, theirs.command, theirs.frame) == (
                ours.seq,
                ours.command,
                ours.frame,
            )
            assert (theirs.x, theirs.y) == (ours.x, ours.y)
            assert theirs.z == pytest.approx(ours.z)
            assert theirs.param2 == pytest.approx(5.0)
    finally:
        link.close()
        vehicle.destroy()
