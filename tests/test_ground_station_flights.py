"""The ground station against simulated vehicles (threads, real MAVLink on loopback UDP):
its mission clock when ticks are slow, the pop-up flight, and bad telemetry mid-flight.

Waits are on readiness (the vehicles' first positions, the mission's end); the guards
are generous and only catch a hang.
"""

from __future__ import annotations

import itertools
import math
import threading
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest

pytest.importorskip("pymavlink")
pytest.importorskip("pymap3d")

from uavfleet.cli.app import run as cli
from uavfleet.io.geo import GeoOrigin
from uavfleet.link._mav import free_udp_port
from uavfleet.link.clock import MAX_SKIPPED_TICKS
from uavfleet.link.ground_station import GroundStation, ScaledClock
from uavfleet.link.sim_vehicle import SimVehicle, SimVehicleConfig, compass_deg
from uavfleet.scenario import load_scenario
from uavfleet.sim import events as ev
from uavfleet.sim.trace import read_run

ROOT = Path(__file__).parent.parent
NOFLY = ROOT / "scenarios" / "paper_flight_nofly.yaml"
POPUPS = ROOT / "scenarios" / "paper_flight_popups.yaml"
RATE = 10.0
POPUP_RATE = 5.0
"""The pop-up flight's: at 10x a loaded machine (load 25) could not keep the loop's
avoidance up with the aircraft (every tick's work skipped but one in a hundred)."""
GUARD_S = 300.0


class Vehicles:
    """One simulated aircraft per scenario UAV, each sending to its own port."""

    def __init__(
        self,
        scenario_path: Path,
        starts: dict[str, tuple[float, float]] | None = None,
        rate: float = RATE,
    ) -> None:
        """``starts``: where some vehicles really are (east-north m), not the scenario's;
        ``rate``: mission seconds per wall second (the ground station's too)."""
        self.scenario = load_scenario(scenario_path)
        o = self.scenario.origin
        assert o is not None
        origin = GeoOrigin(o.lat_deg, o.lon_deg, o.alt_m)
        self.ports = {u.id: free_udp_port() for u in self.scenario.uavs}
        self.sims: dict[str, SimVehicle] = {}
        for u in self.scenario.uavs:
            lat, lon = origin.point_to_geodetic(*(starts or {}).get(u.id, u.position))
            cfg = SimVehicleConfig(
                id=u.id, lat_deg=lat, lon_deg=lon, heading_deg=compass_deg(u.heading_rad),
                speed_mps=u.speed_mps, turn_rate_dps=math.degrees(u.max_turn_rate_rad_s),
            )  # fmt: skip
            url = f"udpout:127.0.0.1:{self.ports[u.id]}"
            self.sims[u.id] = SimVehicle(cfg, url, clock=ScaledClock(rate)).start()

    def urls(self) -> dict[str, str]:
        return {u: f"udpin:127.0.0.1:{p}" for u, p in self.ports.items()}

    def close(self) -> None:
        for v in self.sims.values():
            v.close()


@pytest.fixture
def nofly() -> Iterator[Vehicles]:
    v = Vehicles(NOFLY)
    try:
        yield v
    finally:
        v.close()


# -- the mission clock ---------------------------------------------------------------------


def test_slow_ticks_are_skipped_not_stretched() -> None:
    """Every tick's work made to take 4 ticks' worth of time: the loop warns once, skips
    the late ticks' work, and its mission time stays the vehicles' time, where a stretched
    clock would end 30 s of mission about 90 s behind.

    Judged by what the ground station's clock recorded at each tick whose work ran (its lag
    behind the vehicles' time, read in the tick's own hook), not by a wall-clock bound: on
    a loaded machine a tick may take any time, but a tick is only worked when it is at
    most one tick late, or after MAX_SKIPPED_TICKS skips in a row (the safety net, when
    even skipped ticks cannot keep up: seen at load 25 at 10x), so the lag never
    accumulates; a stretched clock's lag grows by 3 ticks at every tick. At 4x a tick has
    25 ms of wall time, so that the rule's first branch is exercised on a loaded machine."""
    rate = 4.0
    nofly = Vehicles(NOFLY, rate=rate)
    try:
        _slow_ticks(nofly, rate)
    finally:
        nofly.close()


def _slow_ticks(nofly: Vehicles, rate: float) -> None:
    sc = nofly.scenario
    dt = sc.sim.dt_s
    warnings: list[str] = []
    worked: list[tuple[float, float, int]] = []  # (t, lag, ticks skipped before it)
    holder: dict[str, GroundStation] = {}

    def slow(t: float) -> None:
        gc = holder["gs"].ground_clock
        assert gc is not None
        worked.append((t, gc.lag_s, gc.skipped_ticks))
        threading.Event().wait(4 * dt / rate)  # 4 ticks of wall time per tick

    # every tick reads every link, a skipped one too: (t, skipped so far, reads per link)
    reads = {u: 0 for u in nofly.urls()}
    ticks: list[tuple[float, int, dict[str, int]]] = []

    def observe(t: float, states: dict[str, Any], events: object) -> None:
        gc = holder["gs"].ground_clock
        if states and gc is not None:  # a tick (not the mission's last facts after them)
            ticks.append((t, gc.skipped_ticks, dict(reads)))

    with GroundStation(
        sc, nofly.urls(), rate=rate, t_max_s=30.0, connect_timeout_s=GUARD_S,
        warn=warnings.append, slow_hook=slow, lost_after_s=60.0, observer=observe,
    ) as gs:  # fmt: skip
        holder["gs"] = gs
        for uid, link in gs.links.items():
            link.poll = _counting(link.poll, reads, uid)  # type: ignore[method-assign]
        tr = gs.run()
    assert ticks[-1][1] > 0  # ticks were skipped ...
    for (t0, _, before), (t1, _, after) in itertools.pairwise(ticks):
        # ... and each of them read its links all the same
        if t1 > t0:
            assert all(after[u] > before[u] for u in reads), (t0, t1, before, after)
    clock = tr.summary["ground_station"]["clock"]
    assert len(warnings) == 1 and "behind the vehicles" in warnings[0]
    assert clock["worst_lag_s"] > dt and clock["late_ticks"] >= 1
    # most ticks' work was skipped: only those not yet a tick late ran
    assert clock["skipped_ticks"] > 0.5 * len(tr.times)
    assert len(worked) + clock["skipped_ticks"] >= len(tr.times) - 2
    # mission time = the vehicles' time: every tick whose work ran was at most a tick
    # behind them, unless the safety net forced it after a full run of skips
    assert worked
    skipped_before = 0
    for t, lag, skipped in worked:
        forced = skipped - skipped_before >= MAX_SKIPPED_TICKS
        assert lag <= dt + 1e-9 or forced, (t, lag, skipped - skipped_before)
        skipped_before = skipped
    assert tr.times[-1] == pytest.approx(30.0, abs=dt)
    # the trace is still a track: positions keep moving at the vehicles' speed. Its path
    # length, not the start-to-end distance: on a loaded machine few ticks command the
    # vehicle, which then circles its last go-to (a 45 m loiter radius), and a 15 m/s
    # aircraft circling for 30 s can end 60 m from where it started (seen at load 20)
    xy = tr.states[:, 0, :2]
    assert float(np.hypot(*np.diff(xy, axis=0).T).sum()) > 100.0


def _counting(poll: Callable[..., int], reads: dict[str, int], uid: str) -> Callable[..., int]:
    """The link's own poll, counting its calls in ``reads[uid]``."""

    def counted(*args: Any, **kwargs: Any) -> int:
        reads[uid] += 1
        return poll(*args, **kwargs)

    return counted


def test_the_clock_does_not_warn_when_on_time(nofly: Vehicles) -> None:
    warnings: list[str] = []
    with GroundStation(
        nofly.scenario, nofly.urls(), rate=1.0, t_max_s=1.0, connect_timeout_s=GUARD_S,
        warn=warnings.append, lost_after_s=60.0,
    ) as gs:  # fmt: skip
        # at --rate 1 a tick has 100 ms of wall time: only a very loaded machine is late
        tr = gs.run()
    clock = tr.summary["ground_station"]["clock"]
    # the last tick has no work to skip
    assert clock["late_ticks"] - 1 <= clock["skipped_ticks"] <= clock["late_ticks"]
    assert (len(warnings) == 1) == (clock["late_ticks"] > 0)


# -- the pop-up flight ---------------------------------------------------------------------


def test_popup_flight_over_mavlink_end_to_end(tmp_path: Path) -> None:
    """scenarios/paper_flight_popups.yaml flown with sim-vehicles: the pop-ups are sensed
    (they reach the avoider), the avoider's detours are sent to the autopilots as go-to
    commands and acknowledged, and the mission ends with every check point visited.

    Load: a vehicle is only declared lost after 60 mission s of silence (6 wall s at 10x:
    with the default 5 s, a loaded machine starving a vehicle's thread for half a second
    lost it), and the commands are counted once the vehicles have handled what the ground
    station says it sent (waiting on that, the guard only catches a hang), not at an
    instant when the last ones may still be in flight."""
    v = Vehicles(POPUPS, rate=POPUP_RATE)
    out = tmp_path / "popups"
    try:
        argv = ["ground-station", str(POPUPS), "--rate", str(POPUP_RATE), "--out", str(out)]
        argv += ["--quiet", "--no-picture", "--connect-timeout", str(GUARD_S)]
        argv += ["--lost-after", "60"]
        for uid, url in v.urls().items():
            argv += ["--link", f"{uid}={url}"]
        assert cli(argv) == 0
        sent = {
            uid: lk["commands_sent"]
            for uid, lk in read_run(out).summary["ground_station"]["links"].items()
        }
        deadline = time.monotonic() + GUARD_S
        while time.monotonic() < deadline and any(
            len(v.sims[u].stats.commands_accepted) < n for u, n in sent.items()
        ):
            threading.Event().wait(0.05)
        accepted = {u: list(s.stats.commands_accepted) for u, s in v.sims.items()}
    finally:
        v.close()
    tr = read_run(out)
    s = tr.summary
    why = {k: s.get(k) for k in ("tasks_open", "uavs_lost", "makespan_s")}
    why["clock"] = s["ground_station"]["clock"]
    assert s["mission_completed"] is True and s["tasks_open"] == [], why
    assert s["uavs_lost"] == [], why
    detected = {e.data.get("obstacle") for e in tr.events_of(ev.OBSTACLE_DETECTED)}
    assert detected & {"threat1", "threat2", "threat3", "threat4"}, detected
    links = s["ground_station"]["links"]
    assert sum(lk["detours_sent"] for lk in links.values()) >= 1, links
    for uid, lk in links.items():
        # every go-to and loiter the ground station sent was obeyed by the vehicle
        assert len(accepted[uid]) >= lk["commands_sent"] - 1, (uid, lk, accepted[uid])
        assert lk["system_id"] == int(uid[-1])


def test_sim_vehicle_and_ground_station_accept_the_popup_scenario() -> None:
    """It has an origin now: the CLI reads it (the ground station fails on the silent
    links, not on the scenario)."""
    argv = ["ground-station", str(POPUPS), "--quiet", "--connect-timeout", "0.2"]
    argv += ["--link", "uav1=udpin:127.0.0.1:" + str(free_udp_port())]
    argv += ["--link", "uav2=udpin:127.0.0.1:" + str(free_udp_port())]
    assert cli(argv) == 2  # no vehicles there
    assert load_scenario(POPUPS).origin is not None


# -- bad telemetry mid-flight --------------------------------------------------------------


def test_bad_origin_from_a_vehicle_is_dropped_and_counted(nofly: Vehicles, tmp_path: Path) -> None:
    """An unsigned ground station, and a vehicle that sends one CRC-valid GPS_GLOBAL_ORIGIN
    with latitude 2^31-1 (and a NaN local position): the flight goes on, the values are
    counted in the summary, the run directory is written."""
    sent = threading.Event()
    result: dict[str, Any] = {}
    v = nofly.sims["uav2"]

    def inject(t: float) -> None:
        if t >= 2.0 and not sent.is_set():
            with v._lock:  # the vehicle's own socket, address and system id
                v.conn.mav.gps_global_origin_send(2**31 - 1, 85430000, 400000, 0)
                v.conn.mav.local_position_ned_send(0, math.nan, 0.0, -100.0, 0.0, 0.0, 0.0)
            sent.set()

    with GroundStation(
        nofly.scenario, nofly.urls(), rate=RATE, t_max_s=20.0, connect_timeout_s=GUARD_S,
        slow_hook=inject, lost_after_s=60.0,
    ) as gs:  # fmt: skip
        result["trace"] = gs.run()
    tr = result["trace"]
    assert sent.is_set()
    gsum = tr.summary["ground_station"]
    # polled at every tick after the injection (18 mission s of ticks)
    assert gsum["links"]["uav2"]["bad_telemetry"] == {
        "GPS_GLOBAL_ORIGIN": 1,
        "LOCAL_POSITION_NED": 1,
    }
    assert gsum["bad_telemetry"] == 2
    assert tr.summary["uavs_lost"] == []
    from uavfleet import api

    api.write_outputs(tr, tmp_path / "run", picture=False)
    assert (tmp_path / "run" / "summary.json").exists()


# -- several vehicles on one endpoint ------------------------------------------------------


def test_one_endpoint_for_the_whole_fleet_behind_a_router() -> None:
    """Every --link at one address (as behind mavlink-router): the ground station tells
    the three vehicles apart by system id and flies the mission."""
    from test_link_security import Router

    gs_port = free_udp_port()
    router = Router(gs_port)
    sc = load_scenario(NOFLY)
    o = sc.origin
    assert o is not None
    origin = GeoOrigin(o.lat_deg, o.lon_deg, o.alt_m)
    sims = []
    try:
        for u in sc.uavs:
            lat, lon = origin.point_to_geodetic(*u.position)
            cfg = SimVehicleConfig(
                id=u.id, lat_deg=lat, lon_deg=lon, heading_deg=compass_deg(u.heading_rad),
                speed_mps=u.speed_mps, turn_rate_dps=math.degrees(u.max_turn_rate_rad_s),
            )  # fmt: skip
            url = f"udpout:127.0.0.1:{router.port}"
            sims.append(SimVehicle(cfg, url, clock=ScaledClock(RATE)).start())
        urls = {u.id: f"udpin:127.0.0.1:{gs_port}" for u in sc.uavs}
        with GroundStation(
            sc, urls, rate=RATE, t_max_s=400, connect_timeout_s=GUARD_S, lost_after_s=30.0
        ) as gs:
            tr = gs.run()
    finally:
        for v in sims:
            v.close()
        router.close()
    s = tr.summary
    assert s["mission_completed"] is True and s["tasks_completed"] == 6
    assert s["obstacle_intrusions"] == 0
    shared = s["ground_station"]["shared_endpoints"]
    assert next(iter(shared.values()))["vehicles"] == ["uav1", "uav2", "uav3"]
    for v in sims:
        assert v.stats.commands_accepted, v.config.id  # each obeyed its own commands


# -- vehicles that start where the scenario does not expect them --------------------------


def _fly(v: Vehicles, out: Path, *extra: str) -> tuple[int, str]:
    argv = ["ground-station", str(NOFLY), "--rate", str(RATE), "--out", str(out), "--quiet"]
    argv += ["--no-picture", "--connect-timeout", str(GUARD_S), "--lost-after", "60", *extra]
    for uid, url in v.urls().items():
        argv += ["--link", f"{uid}={url}"]
    return cli(argv), ""


def test_a_vehicle_starting_outside_the_area_grows_it_and_the_run_reads_back(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """uav1 on a "runway" 60 m west of and 30 m below area_m [0, 0, 800, 800]: the flight
    goes on, the area flown and written takes the start in (with a warning), and
    read_run (which validates scenario.yaml) reads the run directory back."""
    v = Vehicles(NOFLY, starts={"uav1": (-60.0, -30.0)})
    out = tmp_path / "run"
    try:
        code, _ = _fly(v, out, "--t-max", "5")
    finally:
        v.close()
    err = capsys.readouterr().err
    assert code == 0, err
    assert "uav1 started outside area_m [0, 0, 800, 800]" in err, err
    tr = read_run(out)  # refused before: "uavs[0].position: ... is outside area_m"
    assert tr.scenario is not None
    x0, y0, x1, y1 = tr.scenario.area_m
    ux, uy = tr.scenario.uavs[0].position
    assert (x1, y1) == (800, 800) and (x0, y0) == (min(0, ux), min(0, uy))
    assert ux < 0 or uy < 0  # it was outside area_m when the mission started
    # the start written is where the vehicle was (it flies on while the others connect)
    assert (ux, uy) == pytest.approx(tuple(tr.states[0, 0, :2]), abs=1e-3)  # csv: mm


def test_a_vehicle_starting_inside_an_obstacle_is_refused_before_any_command(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """A start the validator refuses even in a grown area (inside no-fly zone
    nofly_west): exit status 2 naming the vehicle's field, nothing written, and no
    vehicle was sent a command."""
    v = Vehicles(NOFLY, starts={"uav2": (150.0, 400.0)})
    out = tmp_path / "run"
    try:
        code, _ = _fly(v, out)
        accepted = {u: list(s.stats.commands_accepted) for u, s in v.sims.items()}
    finally:
        v.close()
    err = capsys.readouterr().err
    assert code == 2, err
    assert "uavs[1]" in err and "inside obstacle 'nofly_west'" in err, err
    assert "Traceback" not in err
    assert not out.exists()
    assert accepted == {"uav1": [], "uav2": [], "uav3": []}
