"""A simulated vehicle (thread or subprocess) and the ground-side VehicleLink over loopback UDP."""

from __future__ import annotations

import math
import subprocess
import sys
import time
from collections.abc import Iterator

import pytest

pytest.importorskip("pymavlink")
pytest.importorskip("pymap3d")

from uavfleet.io.geo import GeoOrigin
from uavfleet.link._mav import free_udp_port, mavlink
from uavfleet.link.sim_vehicle import (
    PLANE_MODE_GUIDED,
    PLANE_MODE_LOITER,
    SimVehicle,
    SimVehicleConfig,
    compass_deg,
    enu_heading_rad,
)
from uavfleet.link.vehicle_link import LinkError, VehicleLink

ORIGIN = GeoOrigin(47.3968, 8.5430, 400.0)
START = (47.3975, 8.5445)


def run_until(link: VehicleLink, cond, timeout_s: float = 10.0) -> bool:  # type: ignore[no-untyped-def]
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        link.poll()
        if cond():
            return True
        link.conn.select(0.02)
    return False


@pytest.fixture
def pair() -> Iterator[tuple[SimVehicle, VehicleLink]]:
    port = free_udp_port()
    link = VehicleLink("uav1", f"udpin:127.0.0.1:{port}", ORIGIN)
    cfg = SimVehicleConfig(lat_deg=START[0], lon_deg=START[1], heading_deg=90.0, telemetry_hz=10)
    sim = SimVehicle(cfg, f"udpout:127.0.0.1:{port}").start()
    try:
        yield sim, link
    finally:
        sim.close()
        link.close()


def test_heartbeat_says_fixed_wing_ardupilot(pair: tuple[SimVehicle, VehicleLink]) -> None:
    _, link = pair
    link.wait_heartbeat(5.0)
    mav = mavlink()
    assert link.heartbeat.type == mav.MAV_TYPE_FIXED_WING
    assert link.heartbeat.autopilot == mav.MAV_AUTOPILOT_ARDUPILOTMEGA
    assert link.heartbeat.custom_mode == PLANE_MODE_LOITER
    assert link.target_system == 1
    assert link.silent_for_s() < 5.0 and not link.is_lost(5.0)


def test_position_converts_to_local_metres(pair: tuple[SimVehicle, VehicleLink]) -> None:
    sim, link = pair
    link.wait_heartbeat(5.0)
    tel = link.wait_telemetry(5.0)
    # where the sim really is, from its own state, placed in the mission frame independently
    state, _, _ = sim.snapshot()
    lat, lon = sim.home.point_to_geodetic(*state.position)
    want = ORIGIN.point_to_local(lat, lon)
    # the start point is about 113 m east and 78 m north of the origin
    assert math.dist(ORIGIN.point_to_local(*START), (113.5, 77.8)) < 1.0
    # the aircraft moves at 15 m/s; telemetry is at most a few ticks old
    assert math.dist(tel.position_m, want) < 15.0 * 0.5
    assert tel.alt_m == pytest.approx(100.0)
    assert tel.speed_mps == pytest.approx(15.0, abs=0.01)
    assert link.state() is not None


def test_goto_moves_toward_the_target_and_is_acked(pair: tuple[SimVehicle, VehicleLink]) -> None:
    sim, link = pair
    link.wait_heartbeat(5.0)
    link.wait_telemetry(5.0)
    target = (-600.0, 400.0)
    link.goto(target)
    assert link.wait_ack(mavlink().MAV_CMD_DO_REPOSITION, 5.0) == mavlink().MAV_RESULT_ACCEPTED
    assert run_until(link, lambda: link.heartbeat.custom_mode == PLANE_MODE_GUIDED, 5.0)
    # the vehicle's own target, placed in the mission frame, is where we asked
    _, mode, own_target = sim.snapshot()
    assert mode == PLANE_MODE_GUIDED
    lat, lon = sim.home.point_to_geodetic(*own_target)
    assert math.dist(ORIGIN.point_to_local(lat, lon), target) < 0.05
    d0 = math.dist(link.telemetry.position_m, target)  # type: ignore[union-attr]
    # after turning (at most 180 deg at 30 deg/s) it closes in on the target
    assert run_until(link, lambda: math.dist(link.telemetry.position_m, target) < d0 - 60.0, 20.0)  # type: ignore[union-attr]
    # a new command replaces the old one: loiter where it is
    link.loiter()
    assert link.wait_ack(mavlink().MAV_CMD_NAV_LOITER_UNLIM, 5.0) == mavlink().MAV_RESULT_ACCEPTED
    assert sim.snapshot()[1] == PLANE_MODE_LOITER


def test_position_target_message_also_steers(pair: tuple[SimVehicle, VehicleLink]) -> None:
    sim, link = pair
    link.wait_heartbeat(5.0)
    link.goto((300.0, -200.0), method="position_target")
    assert run_until(link, lambda: sim.snapshot()[1] == PLANE_MODE_GUIDED, 5.0)
    lat, lon = sim.home.point_to_geodetic(*sim.snapshot()[2])
    assert math.dist(ORIGIN.point_to_local(lat, lon), (300.0, -200.0)) < 0.05
    assert "SET_POSITION_TARGET_GLOBAL_INT" in sim.stats.commands_accepted


def test_unsupported_command_is_nacked(pair: tuple[SimVehicle, VehicleLink]) -> None:
    _, link = pair
    link.wait_heartbeat(5.0)
    mav = mavlink()
    link.conn.mav.command_long_send(1, 1, mav.MAV_CMD_NAV_LAND, 0, 0, 0, 0, 0, 0, 0, 0)
    assert link.wait_ack(mav.MAV_CMD_NAV_LAND, 5.0) == mav.MAV_RESULT_UNSUPPORTED


def test_silence_is_detected_after_the_vehicle_stops(pair: tuple[SimVehicle, VehicleLink]) -> None:
    sim, link = pair
    link.wait_heartbeat(5.0)
    sim.close()
    assert run_until(link, lambda: link.is_lost(0.5), 5.0)


def test_no_heartbeat_times_out() -> None:
    with VehicleLink("ghost", f"udpin:127.0.0.1:{free_udp_port()}", ORIGIN) as link:
        with pytest.raises(LinkError, match="no heartbeat"):
            link.wait_heartbeat(0.3)
        with pytest.raises(LinkError, match="no vehicle heard"):
            link.goto((0.0, 0.0))


def test_heading_conventions() -> None:
    assert compass_deg(0.0) == pytest.approx(90.0)
    assert compass_deg(math.pi / 2) == pytest.approx(0.0)
    assert enu_heading_rad(180.0) == pytest.approx(-math.pi / 2)
    for h in (0.0, 45.0, 181.0, 359.0):
        assert compass_deg(enu_heading_rad(h)) == pytest.approx(h)


def test_cli_sim_vehicle_subprocess_talks_mavlink() -> None:
    port = free_udp_port()
    with VehicleLink("uav7", f"udpin:127.0.0.1:{port}", ORIGIN) as link:
        proc = subprocess.Popen(
            [sys.executable, "-c", "from uavfleet.cli import main; main()", "sim-vehicle", "--id", "uav7",
             "--port", str(port), "--lat", str(START[0]), "--lon", str(START[1]),
             "--system-id", "7", "--duration", "60"],
            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
        )  # fmt: skip
        try:
            link.wait_heartbeat(20.0)
            tel = link.wait_telemetry(5.0)
            assert link.target_system == 7
            assert math.dist(tel.position_m, ORIGIN.point_to_local(*START)) < 60.0
        finally:
            proc.terminate()
            _, err = proc.communicate(timeout=10)
        assert proc.returncode == 0, err
        assert "stopped after" in err and "Traceback" not in err


def test_cli_sim_vehicle_bad_start_point_exit_2(capsys: pytest.CaptureFixture[str]) -> None:
    from uavfleet.cli import run

    assert run(["sim-vehicle", "--lat", "95", "--lon", "8"]) == 2
    assert "--lat" in capsys.readouterr().err
