"""MAVLink 2 signing: key files, and a rogue sender that cannot move a signed vehicle."""

from __future__ import annotations

import math
import os
import time
from collections.abc import Iterator
from pathlib import Path

import pytest

pytest.importorskip("pymavlink")

from uavfleet.cli import run
from uavfleet.io.geo import GeoOrigin
from uavfleet.link._mav import connect, free_udp_port, mavlink
from uavfleet.link.signing import KeyFileError, enable_signing, load_key, parse_key, write_key
from uavfleet.link.sim_vehicle import PLANE_MODE_GUIDED, SimVehicle, SimVehicleConfig
from uavfleet.link.vehicle_link import VehicleLink

KEY = bytes(range(32))
OTHER_KEY = bytes(range(100, 132))
ORIGIN = GeoOrigin(47.3968, 8.5430, 400.0)


def test_key_file_hex_and_raw(tmp_path: Path) -> None:
    hex_file = tmp_path / "hex.key"
    write_key(hex_file, KEY)
    assert os.stat(hex_file).st_mode & 0o777 == 0o600
    assert load_key(hex_file) == KEY
    raw = tmp_path / "raw.key"
    raw.write_bytes(OTHER_KEY)
    raw.chmod(0o600)
    assert load_key(raw) == OTHER_KEY
    assert parse_key(b"  " + KEY.hex().upper().encode() + b"\n") == KEY


@pytest.mark.parametrize("mode", [0o644, 0o640, 0o604, 0o666])
def test_key_file_readable_by_others_is_refused(tmp_path: Path, mode: int) -> None:
    f = tmp_path / "fleet.key"
    f.write_text(KEY.hex())
    f.chmod(mode)
    with pytest.raises(KeyFileError, match=f"permissions {mode:04o}.*chmod 600 fleet.key"):
        load_key(f)


@pytest.mark.parametrize("content", [b"", b"abc", b"zz" * 32, bytes(31), bytes(33)])
def test_key_file_with_wrong_content(tmp_path: Path, content: bytes) -> None:
    f = tmp_path / "bad.key"
    f.write_bytes(content)
    f.chmod(0o600)
    with pytest.raises(KeyFileError, match="32 raw bytes or 64 hex digits"):
        load_key(f)


def test_cli_refuses_a_world_readable_key(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    f = tmp_path / "fleet.key"
    f.write_text(KEY.hex())
    f.chmod(0o644)
    code = run(["sim-vehicle", "--lat", "47", "--lon", "8", "--key", str(f), "--duration", "1"])
    assert code == 2
    err = capsys.readouterr().err
    assert "fleet.key" in err and "0644" in err and "Traceback" not in err


@pytest.fixture
def signed_pair() -> Iterator[tuple[SimVehicle, VehicleLink]]:
    port = free_udp_port()
    link = VehicleLink("uav1", f"udpin:127.0.0.1:{port}", ORIGIN, key=KEY)
    cfg = SimVehicleConfig(lat_deg=47.3975, lon_deg=8.5445, telemetry_hz=10)
    sim = SimVehicle(cfg, f"udpout:127.0.0.1:{port}", key=KEY).start()
    try:
        link.wait_heartbeat(5.0)
        link.wait_telemetry(5.0)
        yield sim, link
    finally:
        sim.close()
        link.close()


def _sender(sim: SimVehicle, key: bytes | None, system: int) -> object:
    """A peer that talks straight to the vehicle's UDP port (it knows where it is)."""
    _host, port = sim.conn.port.getsockname()
    conn = connect(f"udpout:127.0.0.1:{port}", system, 190)
    if key is not None:
        enable_signing(conn, key)
    return conn


def _reposition(conn, lat: float, lon: float) -> None:  # type: ignore[no-untyped-def]
    mav = mavlink()
    conn.mav.command_int_send(
        1, 1, mav.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, mav.MAV_CMD_DO_REPOSITION, 0, 0,
        -1.0, 1, 0.0, math.nan, round(lat * 1e7), round(lon * 1e7), 100.0,
    )  # fmt: skip


def _wait(cond, timeout_s: float = 5.0) -> bool:  # type: ignore[no-untyped-def]
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if cond():
            return True
        time.sleep(0.02)
    return False


@pytest.mark.parametrize("rogue_key", [None, OTHER_KEY], ids=["unsigned", "wrong-key"])
def test_rogue_sender_cannot_move_the_vehicle(
    signed_pair: tuple[SimVehicle, VehicleLink], rogue_key: bytes | None
) -> None:
    sim, link = signed_pair
    assert sim.signing is not None
    before = sim.snapshot()
    rogue = _sender(sim, rogue_key, system=66)
    try:
        for _ in range(5):
            _reposition(rogue, 47.40, 8.55)
            time.sleep(0.02)
        assert _wait(lambda: sim.signing.rejected_by_type.get("COMMAND_INT", 0) >= 5)  # type: ignore[union-attr]
        # and the genuine ground station still works on the same vehicle afterwards
        link.goto((-500.0, 300.0))
        assert link.wait_ack(mavlink().MAV_CMD_DO_REPOSITION, 5.0) == mavlink().MAV_RESULT_ACCEPTED
    finally:
        rogue.close()  # type: ignore[attr-defined]
    _, mode, target = sim.snapshot()
    assert before[1] != PLANE_MODE_GUIDED and mode == PLANE_MODE_GUIDED
    lat, lon = sim.home.point_to_geodetic(*target)
    assert math.dist(ORIGIN.point_to_local(lat, lon), (-500.0, 300.0)) < 0.05
    assert sim.stats.commands_accepted == ["MAV_CMD_DO_REPOSITION"]
    assert link.signing is not None and link.signing.rejected == 0


def test_sender_with_the_right_key_is_accepted(signed_pair: tuple[SimVehicle, VehicleLink]) -> None:
    sim, _ = signed_pair
    friend = _sender(sim, KEY, system=200)
    try:
        _reposition(friend, 47.40, 8.55)
        assert _wait(lambda: sim.snapshot()[1] == PLANE_MODE_GUIDED)
    finally:
        friend.close()  # type: ignore[attr-defined]
    assert sim.signing is not None and sim.signing.rejected_by_type.get("COMMAND_INT", 0) == 0
    lat, lon = sim.home.point_to_geodetic(*sim.snapshot()[2])
    assert (lat, lon) == pytest.approx((47.40, 8.55), abs=1e-7)


def test_unsigned_vehicle_telemetry_is_ignored_by_a_signed_link() -> None:
    port = free_udp_port()
    with VehicleLink("uav1", f"udpin:127.0.0.1:{port}", ORIGIN, key=KEY) as link:
        sim = SimVehicle(SimVehicleConfig(), f"udpout:127.0.0.1:{port}").start()
        try:
            deadline = time.monotonic() + 1.5
            while time.monotonic() < deadline:
                link.poll()
                time.sleep(0.02)
        finally:
            sim.close()
        assert link.heartbeat is None and link.telemetry is None
        assert link.signing is not None and link.signing.rejected_by_type.get("HEARTBEAT", 0) >= 1
        assert link.signing.rejected_by_type.get("GLOBAL_POSITION_INT", 0) >= 3


def test_corrupt_signing_state_is_an_input_error(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    key_file = tmp_path / "fleet.key"
    write_key(key_file, KEY)
    state = tmp_path / "uav1.state.json"
    state.write_text("{not json")
    argv = ["sim-vehicle", "--lat", "47", "--lon", "8", "--key", str(key_file)]
    argv += ["--signing-state", str(state), "--duration", "1"]
    assert run(argv) == 2
    err = capsys.readouterr().err
    assert "signing state uav1.state.json: unreadable" in err and "Traceback" not in err


def test_signing_state_of_another_key_is_ignored(tmp_path: Path) -> None:
    from uavfleet.link.signing import Signer

    state = tmp_path / "s.json"
    a = connect("udpout:127.0.0.1:9", 1, 1)
    try:
        s1 = Signer(a, KEY, 0, state_path=state)
        s1.streams[(1, 255, 190)] = 123
        s1._dirty = True
        s1.save()
    finally:
        a.close()
    b = connect("udpout:127.0.0.1:9", 1, 1)
    try:
        assert Signer(b, KEY, 0, state_path=state).streams == {(1, 255, 190): 123}
        assert Signer(b, OTHER_KEY, 0, state_path=state).streams == {}
    finally:
        b.close()
