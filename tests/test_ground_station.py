"""The ground station against real MAVLink peers on loopback: simulated vehicles as
subprocesses (``uavfleet sim-vehicle``) or threads, time sped up with --rate.

Every process and socket a test opens is closed in a ``finally`` or fixture teardown.
"""

from __future__ import annotations

import math
import os
import subprocess
import sys
import threading
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest

pytest.importorskip("pymavlink")
pytest.importorskip("pymap3d")

from uavfleet.cli.app import run as cli
from uavfleet.errors import InputError
from uavfleet.link._mav import connect, free_udp_port, mavlink
from uavfleet.link.ground_station import GroundStation, ScaledClock, parse_link
from uavfleet.link.signing import enable_signing, write_key
from uavfleet.link.sim_vehicle import SimVehicle, SimVehicleConfig, compass_deg
from uavfleet.scenario import load_scenario
from uavfleet.sim import events as ev
from uavfleet.sim.trace import read_run

ROOT = Path(__file__).parent.parent
SCENARIO = ROOT / "scenarios" / "paper_flight_nofly.yaml"
RATE = 10.0
IDS = ("uav1", "uav2", "uav3")
GUARD_S = 300.0
"""Wall seconds a test waits for something to be ready: only a guard against a hang (a
loaded machine takes over 10 s to start a vehicle process)."""


class Fleet:
    """``uavfleet sim-vehicle`` subprocesses, one per UAV, each sending to its own port."""

    def __init__(self, ports: dict[str, int], key_file: Path | None = None) -> None:
        self.ports = ports
        self.key_file = key_file
        self.procs: dict[str, subprocess.Popen[str]] = {}

    def start(self, uid: str) -> None:
        cmd = [
            sys.executable, "-c", "from uavfleet.cli import main; main()", "sim-vehicle",
            "--scenario", str(SCENARIO),
            "--id", uid, "--port", str(self.ports[uid]), "--rate", str(RATE),
            "--duration", "90",
        ]  # fmt: skip
        if self.key_file is not None:
            cmd += ["--key", str(self.key_file)]
        self.procs[uid] = subprocess.Popen(
            cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True
        )

    def kill(self, uid: str) -> None:
        p = self.procs.pop(uid)
        p.kill()
        p.wait(timeout=10)
        if p.stderr is not None:
            p.stderr.close()

    def close(self) -> None:
        for uid in list(self.procs):
            self.kill(uid)


@pytest.fixture
def fleet() -> Iterator[Fleet]:
    f = Fleet({u: free_udp_port() for u in IDS})
    try:
        for uid in IDS:
            f.start(uid)
        yield f
    finally:
        f.close()


def _links(f: Fleet) -> list[str]:
    out = []
    for uid in IDS:
        out += ["--link", f"{uid}=udpin:127.0.0.1:{f.ports[uid]}"]
    return out


def test_three_vehicles_fly_the_nofly_mission_end_to_end(fleet: Fleet, tmp_path: Path) -> None:
    out = tmp_path / "flight"
    argv = ["ground-station", str(SCENARIO), *_links(fleet), "--rate", str(RATE)]
    argv += ["--out", str(out), "--quiet", "--t-max", "400", "--connect-timeout", str(GUARD_S)]
    # not about losses: 3 wall seconds of silence (a loaded machine stalls processes)
    argv += ["--lost-after", "30"]
    assert cli(argv) == 0
    tr = read_run(out)
    s = tr.summary
    assert s["mission_completed"] is True
    assert s["tasks_completed"] == 6 and s["tasks_open"] == []
    assert s["obstacle_intrusions"] == 0
    assert not list(tr.events_of(ev.OBSTACLE_INTRUSION))
    assert s["uavs_lost"] == [] and not list(tr.events_of(ev.UAV_LOST))
    links = s["ground_station"]["links"]
    assert set(links) == set(IDS) and all(v["commands_sent"] >= 1 for v in links.values())
    assert s["ground_station"]["rate"] == RATE
    # the trace is a real track: every vehicle heard at (nearly) every tick, moving at its speed
    assert tr.alive.all()
    for j in range(len(IDS)):
        xy = tr.states[:, j, :2]
        step = math.hypot(*(xy[-1] - xy[0]))
        assert step > 50.0
    (out / "mission.png").stat()
    assert cli(["report", str(out), "--quiet"]) == 0
    assert (out / "report.html").stat().st_size > 1000


def _wait(pred: Any, gs: GroundStation, timeout_s: float, what: str) -> None:
    deadline = time.monotonic() + timeout_s
    while not pred():
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out waiting for {what}; events: {gs.events[-5:]}")
        time.sleep(0.02)


def test_killed_vehicle_is_lost_its_task_taken_over_and_rejoins(fleet: Fleet) -> None:
    sc = load_scenario(SCENARIO)
    urls = {u: f"udpin:127.0.0.1:{fleet.ports[u]}" for u in IDS}
    result: dict[str, Any] = {}
    comeback: SimVehicle | None = None

    def events(kind: str) -> list[Any]:
        return [e for e in gs.events if e.type == kind]

    with GroundStation(
        sc, urls, rate=RATE, lost_after_s=5.0, t_max_s=400, connect_timeout_s=GUARD_S
    ) as gs:
        th = threading.Thread(target=lambda: result.setdefault("trace", gs.run()), daemon=True)
        th.start()
        try:
            # kill a vehicle early, while it holds a task
            def holder() -> str | None:
                sim = gs._sim
                if sim is None or gs.mission_time() <= 5.0:
                    return None
                return next((u for u in ("uav3", "uav2", "uav1") if sim.uavs[u].task), None)

            _wait(lambda: holder() is not None, gs, GUARD_S, "t=5 s with a task held")
            victim = holder()
            assert victim is not None
            fleet.kill(victim)
            _wait(lambda: events(ev.UAV_LOST), gs, GUARD_S, "UAVLost")
            held = events(ev.UAV_LOST)[0].data["task"]
            # bring it back (a fresh aircraft on the same link) once its task went to another
            _wait(
                lambda: any(
                    e.data["task"] == held and e.data["uav"] != victim
                    for e in events(ev.TASK_ASSIGNED)
                    if e.t_s >= events(ev.UAV_LOST)[0].t_s
                ),
                gs,
                GUARD_S,
                f"{held} taken over",
            )
            assert th.is_alive(), "the mission ended before the vehicle could come back"
            spec = next(u for u in sc.uavs if u.id == victim)
            assert sc.origin is not None
            from uavfleet.io.geo import GeoOrigin

            lat, lon = GeoOrigin(sc.origin.lat_deg, sc.origin.lon_deg).point_to_geodetic(
                *spec.position
            )
            cfg = SimVehicleConfig(id=victim, lat_deg=lat, lon_deg=lon, speed_mps=15.0)
            comeback = SimVehicle(
                cfg, f"udpout:127.0.0.1:{fleet.ports[victim]}", clock=ScaledClock(RATE)
            ).start()
            _wait(lambda: events(ev.UAV_REJOINED), gs, GUARD_S, "UAVRejoined")
            th.join(timeout=GUARD_S)
        finally:
            gs.stop("test over")
            th.join(timeout=10)
            if comeback is not None:
                comeback.close()
    tr = result["trace"]
    (lost,) = tr.events_of(ev.UAV_LOST)
    assert lost.data["uav"] == victim
    held = lost.data["task"]
    assert held is not None
    neg = next(e for e in tr.events_of(ev.ASSIGNMENT_HELD) if e.t_s >= lost.t_s)
    assert neg.data["trigger"] == "uav_lost" and victim not in neg.data["assignment"]
    (back,) = tr.events_of(ev.UAV_REJOINED)
    assert back.data == {"uav": victim} and back.t_s > lost.t_s
    # events at the same tick share one negotiation: the rejoin is one of its triggers
    rejoin_neg = next(
        e for e in tr.events_of(ev.ASSIGNMENT_HELD) if "uav_rejoined" in e.data["triggers"]
    )
    assert rejoin_neg.t_s == back.t_s and victim in rejoin_neg.data["assignment"]
    taken = [
        e
        for e in tr.events_of(ev.TASK_ASSIGNED)
        # the take-over is what the test waits for before restarting the vehicle, so it
        # comes no later than the rejoin (the same tick when the restart is quick)
        if e.data["task"] == held and lost.t_s <= e.t_s <= back.t_s and e.data["uav"] != victim
    ]
    assert taken, (
        f"{held} was not given to another UAV after {victim} was lost",
        lost.t_s,
        back.t_s,
        [
            (e.t_s, e.type, e.data.get("uav"), e.data.get("task"))
            for e in tr.events
            if e.type in (ev.TASK_ASSIGNED, ev.UAV_LOST, ev.UAV_REJOINED, ev.TASK_COMPLETED)
        ],
    )
    done = {e.data["task"]: e.data["uav"] for e in tr.events_of(ev.TASK_COMPLETED)}
    assert held in done
    assert tr.summary["mission_completed"] is True and tr.summary["obstacle_intrusions"] == 0
    j = tr.uav_ids.index(victim)
    k = tr.at(lost.t_s)
    assert not tr.alive[k + 1, j] and tr.alive[-1, j], (
        k,
        tr.times[k - 2 : k + 3].tolist(),
        tr.alive[k - 2 : k + 3, j].tolist(),
        lost.t_s,
        back.t_s,
    )


# -- signing -------------------------------------------------------------------------------


class Rogue:
    """Keeps telling every vehicle to fly far away, and the ground station that uav1 is
    somewhere else: unsigned, and signed with a wrong key."""

    def __init__(self, vehicle_addrs: list[tuple[str, int]], gs_port: int) -> None:
        self.far = (47.5, 8.7)
        self.conns = []
        for host, port in vehicle_addrs:
            self.conns.append(connect(f"udpout:{host}:{port}", 1, 1))
            signed = connect(f"udpout:{host}:{port}", 255, 190)
            enable_signing(signed, bytes(range(32)))  # the wrong key
            self.conns.append(signed)
        self.spoof = connect(f"udpout:127.0.0.1:{gs_port}", 1, 1)
        self._stop = threading.Event()
        self.sent = 0
        self.thread = threading.Thread(target=self._run, daemon=True)

    def _run(self) -> None:
        mav = mavlink()
        while not self._stop.is_set():
            for c in self.conns:
                c.mav.command_int_send(
                    1, 1, mav.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, mav.MAV_CMD_DO_REPOSITION, 0, 0,
                    -1.0, 1, 0.0, math.nan, round(self.far[0] * 1e7), round(self.far[1] * 1e7),
                    100.0,
                )  # fmt: skip
                c.mav.set_mode_send(1, 1, 12)
                self.sent += 2
            self.spoof.mav.global_position_int_send(
                0, round(self.far[0] * 1e7), round(self.far[1] * 1e7), 0, 100000, 0, 0, 0, 0
            )
            time.sleep(0.05)

    def close(self) -> None:
        self._stop.set()
        self.thread.join(timeout=5)
        for c in [*self.conns, self.spoof]:
            c.close()


def test_rogue_without_the_key_cannot_move_a_vehicle(tmp_path: Path) -> None:
    sc = load_scenario(SCENARIO)
    assert sc.origin is not None
    key = os.urandom(32)
    key_file = tmp_path / "fleet.key"
    write_key(key_file, key)
    from uavfleet.io.geo import GeoOrigin

    origin = GeoOrigin(sc.origin.lat_deg, sc.origin.lon_deg, sc.origin.alt_m)
    ports = {u.id: free_udp_port() for u in sc.uavs}
    vehicles: list[SimVehicle] = []
    rogue = None
    try:
        for u in sc.uavs:
            lat, lon = origin.point_to_geodetic(*u.position)
            cfg = SimVehicleConfig(
                id=u.id, lat_deg=lat, lon_deg=lon, heading_deg=compass_deg(u.heading_rad),
                speed_mps=u.speed_mps, turn_rate_dps=math.degrees(u.max_turn_rate_rad_s),
            )  # fmt: skip
            url = f"udpout:127.0.0.1:{ports[u.id]}"
            vehicles.append(SimVehicle(cfg, url, key=key, clock=ScaledClock(RATE)).start())
        urls = {u: f"udpin:127.0.0.1:{p}" for u, p in ports.items()}
        with GroundStation(
            sc, urls, key=key, rate=RATE, t_max_s=400, connect_timeout_s=GUARD_S,
            lost_after_s=30.0,  # not about losses (a loaded machine stalls processes)
        ) as gs:  # fmt: skip
            # a udpout socket is bound at its first send: wait for it, or the rogue would
            # aim at port 0 and the test would prove nothing
            deadline = time.monotonic() + 10.0
            while time.monotonic() < deadline and any(
                v.conn.port.getsockname()[1] == 0 for v in vehicles
            ):
                time.sleep(0.05)
            addrs = [v.conn.port.getsockname() for v in vehicles]
            assert all(port != 0 for _, port in addrs)
            rogue = Rogue(addrs, ports["uav1"])
            rogue.thread.start()
            tr = gs.run()
    finally:
        if rogue is not None:
            rogue.close()
        for v in vehicles:
            v.close()
    assert rogue.sent > 20
    s = tr.summary
    assert s["mission_completed"] is True and s["obstacle_intrusions"] == 0
    # nobody flew off toward the rogue's point (13 km away): every position stays near the field
    assert float(np.nanmax(abs(tr.states[:, :, :2]))) < 1500.0
    for v in vehicles:
        assert v.signing is not None and v.signing.rejected > 0
        assert v.signing.rejected_by_type.get("COMMAND_INT", 0) > 0
        assert v.signing.rejected_by_type.get("SET_MODE", 0) > 0
        # what the vehicle obeyed came from the ground station: its target is not far away
        _, _, target = v.snapshot()
        assert math.hypot(*target) < 2000.0
    gs_links = s["ground_station"]["links"]
    assert s["ground_station"]["signed"] is True
    # the spoofed positions for uav1: refused by signing, or (once the link is locked to
    # the vehicle's address) dropped unread as a stranger's datagrams
    uav1 = gs_links["uav1"]
    assert uav1["rejected_by_type"].get("GLOBAL_POSITION_INT", 0) + uav1["foreign_datagrams"] > 0


# -- bad input ----------------------------------------------------------------------------


def test_bad_links_and_scenarios_are_input_errors(tmp_path: Path) -> None:
    sc = load_scenario(SCENARIO)
    with pytest.raises(InputError, match="no --link for uav3"):
        GroundStation(sc, {"uav1": "udpin:127.0.0.1:1", "uav2": "udpin:127.0.0.1:2"})
    with pytest.raises(InputError, match="no such UAV in the scenario: uav9"):
        GroundStation(sc, {"uav9": "udpin:127.0.0.1:1"})
    with pytest.raises(InputError, match="--link: expected UAV=ADDRESS"):
        parse_link("udpin:127.0.0.1:14551")
    no_origin = ROOT / "scenarios" / "paper_simulation.yaml"
    assert load_scenario(no_origin).origin is None
    assert cli(["ground-station", str(no_origin), "--link", "uav1=udpin:127.0.0.1:9"]) == 2


def test_ground_station_cli_names_silent_vehicles(capsys: pytest.CaptureFixture[str]) -> None:
    ports = [free_udp_port() for _ in IDS]
    argv = ["ground-station", str(SCENARIO), "--quiet", "--connect-timeout", "0.5"]
    for uid, p in zip(IDS, ports, strict=True):
        argv += ["--link", f"{uid}=udpin:127.0.0.1:{p}"]
    assert cli(argv) == 2
    err = capsys.readouterr().err
    assert "no position from uav1, uav2, uav3" in err and "Traceback" not in err


def test_world_readable_key_is_refused(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    key_file = tmp_path / "k"
    key_file.write_text("00" * 32)
    key_file.chmod(0o644)
    argv = ["ground-station", str(SCENARIO), "--key", str(key_file)]
    for uid in IDS:
        argv += ["--link", f"{uid}=udpin:127.0.0.1:{free_udp_port()}"]
    assert cli(argv) == 2
    assert "chmod 600" in capsys.readouterr().err


def test_system_ids_are_distinct_and_checked(capsys: pytest.CaptureFixture[str]) -> None:
    from uavfleet.link.ground_station import resolve_system_ids

    assert resolve_system_ids(["uav1", "uav2", "uav3"], {}) == {"uav1": 1, "uav2": 2, "uav3": 3}
    # no number in the id: its place in the scenario
    assert resolve_system_ids(["alpha", "bravo"], {}) == {"alpha": 1, "bravo": 2}
    assert resolve_system_ids(["uav1", "uav2"], {"uav2": 7}) == {"uav1": 1, "uav2": 7}
    with pytest.raises(InputError, match="a1 and b1 would both be MAVLink system 1"):
        resolve_system_ids(["a1", "b1"], {})
    with pytest.raises(InputError, match="no such UAV in the scenario: uav9"):
        resolve_system_ids(["uav1"], {"uav9": 3})
    with pytest.raises(InputError, match=r"must be 1\.\.254"):
        resolve_system_ids(["uav1"], {"uav1": 255})
    argv = ["ground-station", str(SCENARIO), "--quiet", "--system-id", "uav1=two"]
    for uid in IDS:
        argv += ["--link", f"{uid}=udpin:127.0.0.1:{free_udp_port()}"]
    assert cli(argv) == 2
    err = capsys.readouterr().err
    assert "--system-id: expected UAV=N" in err and "Traceback" not in err
    argv[argv.index("uav1=two")] = "uav1=2"
    assert cli(argv) == 2
    assert "uav1 and uav2 would both be MAVLink system 2" in capsys.readouterr().err


def test_help_states_the_heading_conventions(capsys: pytest.CaptureFixture[str]) -> None:
    assert cli(["sim-vehicle", "--help"]) == 0
    text = " ".join(capsys.readouterr().out.split())
    assert "clockwise from north" in text and "counter-clockwise from east" in text
    assert cli(["ground-station", "--help"]) == 0
    text = " ".join(capsys.readouterr().out.split())
    assert "counter-clockwise from east" in text and "clockwise from north" in text
    assert cli(["export", "--help"]) == 0
    text = " ".join(capsys.readouterr().out.split())
    assert "--upload uav1=udpin:127.0.0.1:14551" in text
