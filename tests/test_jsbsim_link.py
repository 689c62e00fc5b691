"""JSBSim aircraft over MAVLink: ``uavfleet sim-vehicle --dynamics jsbsim`` processes flown
by a real ground station (loopback UDP, time sped up with --rate), and the sim-vehicle's
checks of its JSBSim options.

Waits are on readiness (the ground station waits for every vehicle's first position, then
for the mission's end); the guard only catches a hang.
"""

from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("jsbsim")
pytest.importorskip("pymavlink")
pytest.importorskip("pymap3d")

from uavfleet.cli.app import run as cli
from uavfleet.link._mav import free_udp_port
from uavfleet.link.sim_vehicle import SimVehicle, SimVehicleConfig
from uavfleet.scenario import load_scenario
from uavfleet.sim import events as ev
from uavfleet.sim.trace import read_run

ROOT = Path(__file__).parent
SCENARIO = ROOT / "data" / "jsbsim_link.yaml"
RATE = 10.0
GUARD_S = 300.0


def test_ground_station_flies_jsbsim_sim_vehicles_end_to_end(tmp_path: Path) -> None:
    sc = load_scenario(SCENARIO)
    ports = {u.id: free_udp_port() for u in sc.uavs}
    procs: dict[str, subprocess.Popen[str]] = {}
    out = tmp_path / "flight"
    try:
        for uid, port in ports.items():
            cmd = [
                sys.executable, "-c", "from uavfleet.cli import main; main()", "sim-vehicle",
                "--scenario", str(SCENARIO), "--id", uid, "--port", str(port),
                "--rate", str(RATE), "--duration", "200",
            ]  # fmt: skip
            procs[uid] = subprocess.Popen(
                cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
            )
        argv = ["ground-station", str(SCENARIO), "--rate", str(RATE), "--out", str(out)]
        argv += ["--quiet", "--no-picture", "--connect-timeout", str(GUARD_S)]
        argv += ["--lost-after", "30"]  # not about losses: a loaded machine stalls processes
        for uid, port in ports.items():
            argv += ["--link", f"{uid}=udpin:127.0.0.1:{port}"]
        assert cli(argv) == 0
    finally:
        errs = {}
        for uid, p in procs.items():
            p.terminate()
            _, errs[uid] = p.communicate(timeout=30)
    for uid, err in errs.items():
        spec = sc.uav(uid)
        assert f"{uid}: JSBSim {spec.aircraft} at" in err, err
        assert "Traceback" not in err
    tr = read_run(out)
    s = tr.summary
    assert s["mission_completed"] is True and s["tasks_open"] == []
    assert s["tasks_completed"] == len(sc.tasks)
    assert s["obstacle_intrusions"] == 0 and not list(tr.events_of(ev.OBSTACLE_INTRUSION))
    assert s["uavs_lost"] == []
    # the reported speeds are the aircraft's: JSBSim's airspeed hold about the scenario's
    # speed (the track's own length is not checked: telemetry arrives unevenly on a loaded
    # machine)
    for u in sc.uavs:
        v = tr.states[:, tr.uav_ids.index(u.id), 3]
        assert float(np.median(v[np.isfinite(v)])) == pytest.approx(u.speed_mps, rel=0.05)


def test_jsbsim_sim_vehicle_flies_the_aircraft_and_reports_its_altitude() -> None:
    """In process: the vehicle's state is the JSBSim aircraft's (trimmed at the start, its
    turn rate the aircraft's), and its altitude hold follows a go-to's altitude."""
    cfg = SimVehicleConfig(
        id="uav1", lat_deg=47.26, lon_deg=11.35, alt_m=300.0, home_amsl_m=580.0,
        heading_deg=90.0, speed_mps=30.0, dynamics="jsbsim", aircraft="J3Cub",
    )  # fmt: skip
    v = SimVehicle(cfg, f"udpout:127.0.0.1:{free_udp_port()}")
    try:
        assert v.jsbsim is not None
        assert v.spec.min_turn_radius_m == pytest.approx(v.jsbsim.turn_radius_m, rel=1e-12)
        assert v.jsbsim.altitude_m == pytest.approx(880.0, abs=1.0)
        assert v.state.heading_rad == pytest.approx(0.0, abs=0.01)  # compass 90 = east
        v._goto_geodetic(47.26, 11.36, 350.0)
        for _ in range(1200):  # 60 s at the vehicle's 20 Hz physics: a 50 m climb
            v.state = v.jsbsim.step(v._guidance(), 0.05)
        # the airspeed swings by up to 5 m/s during the climb (the Cub has little power
        # to spare) and is back within 10 % a minute later; the altitude within 20 m
        assert v.jsbsim.altitude_m == pytest.approx(930.0, abs=20.0)
        assert v.state.speed_mps == pytest.approx(30.0, rel=0.1)
    finally:
        v.close()


def test_kinematic_sim_vehicle_keeps_its_own_turn_rate() -> None:
    v = SimVehicle(SimVehicleConfig(turn_rate_dps=25.0), f"udpout:127.0.0.1:{free_udp_port()}")
    try:
        assert v.jsbsim is None
        assert math.degrees(v.spec.max_turn_rate_rad_s) == pytest.approx(25.0)
    finally:
        v.close()


@pytest.mark.parametrize(
    ("args", "field"),
    [
        (["--dynamics", "jsbsim", "--aircraft", "c310"], "--aircraft"),
        (["--dynamics", "jsbsim", "--aircraft", "nope"], "--aircraft"),
        (["--dynamics", "jsbsim", "--speed", "15"], "--speed"),
        (["--dynamics", "jsbsim", "--turn-rate-dps", "20"], "--turn-rate-dps"),
        (["--aircraft", "J3Cub"], "--aircraft"),
    ],
)
def test_bad_jsbsim_options_exit_2_naming_the_option(
    args: list[str], field: str, capsys: pytest.CaptureFixture[str]
) -> None:
    assert cli(["sim-vehicle", "--lat", "47", "--lon", "8", "--duration", "0.1", *args]) == 2
    err = capsys.readouterr().err
    assert f"error: {field}:" in err and "Traceback" not in err
