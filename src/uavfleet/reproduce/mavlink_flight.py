"""The paper's second flight (§8, Fig. 10) flown over MAVLink, as the README walks through
it: one ``uavfleet sim-vehicle`` process per UAV and one ``uavfleet ground-station``
process, MAVLink 2 on loopback UDP, simulated time running ``rate`` times faster than the
clock (:func:`fly_popups_over_mavlink`).

What it measures comes from the ground station's run directory (its summary and events):
tasks done, pop-ups sensed ("met"), the minimum clearance to any obstacle, margin
breaches, the go-to and detour commands sent and the loop's worst lag behind the
vehicles' clock. The processes are waited on by readiness (the ground station waits for
every vehicle's first position; the mission ends when every task is done); the wall-clock
limits are only guards against a hang. Units: metres, mission seconds, wall seconds.
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
import threading
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import IO, Any

from uavfleet.errors import InputError
from uavfleet.reproduce.constants import FLIGHT_POPUPS
from uavfleet.reproduce.runs import _spec, find_scenario_dir, prepare_out
from uavfleet.sim.trace import Trace

MAVLINK_DIR = "paper_flight_popups_mavlink"
"""The flight's run directory under the reproduction's output."""

DEFAULT_RATE = 5.0
"""Mission seconds per wall second (the README's ``--rate 5``)."""

_TASKS = re.compile(r"tasks (\d+)/(\d+) done")


@dataclass(frozen=True)
class MavlinkFlight:
    """The pop-up flight as flown over MAVLink: its run directory and trace, the rate,
    the wall time of the ground station's process (s) and its log."""

    run_dir: Path
    trace: Trace
    rate: float
    wall_s: float
    log: Path

    @property
    def summary(self) -> Mapping[str, Any]:
        return self.trace.summary

    def popups_met(self) -> tuple[str, ...]:
        """The pop-ups some UAV sensed during the flight, in the scenario's order."""
        from uavfleet.sim import events as ev

        sensed = {str(e.data.get("obstacle")) for e in self.trace.events_of(ev.OBSTACLE_DETECTED)}
        sc = self.trace.scenario
        ids = [p.id for p in sc.popups] if sc is not None else sorted(sensed)
        return tuple(p for p in ids if p in sensed)

    def popups_total(self) -> int:
        sc = self.trace.scenario
        return len(sc.popups) if sc is not None else len(self.popups_met())


def _command(*args: str) -> list[str]:
    return [sys.executable, "-m", "uavfleet.cli", *args]


def _env() -> dict[str, str]:
    """This process's environment, with this package importable by the children."""
    env = dict(os.environ)
    pkg_root = str(Path(__file__).resolve().parents[2])  # the directory holding uavfleet/
    env["PYTHONPATH"] = os.pathsep.join(p for p in (pkg_root, env.get("PYTHONPATH")) if p)
    return env


def _pump(stream: IO[str], log: IO[str], on_line: Callable[[str], None]) -> None:
    for line in stream:
        log.write(line)
        log.flush()
        on_line(line)


def fly_popups_over_mavlink(
    out: str | os.PathLike[str],
    *,
    scenario_dir: str | os.PathLike[str] | None = None,
    rate: float = DEFAULT_RATE,
    guard_s: float = 900.0,
    progress: Callable[[float, str], None] | None = None,
) -> MavlinkFlight:
    """Fly ``paper_flight_popups.yaml`` with ``uavfleet sim-vehicle`` processes and a
    ``uavfleet ground-station`` process and write ``out/paper_flight_popups_mavlink/``.

    ``rate``: mission seconds per wall second, shared by the vehicles and the ground
    station. ``guard_s``: wall seconds after which a flight that has not ended is stopped
    (a hang, not a budget). ``progress(fraction, stage)``: tasks done of the tasks.
    Raises :class:`InputError` when the scenario is missing or the flight fails (the
    ground station's log is named)."""
    from uavfleet.link._mav import free_udp_port
    from uavfleet.scenario import load_scenario
    from uavfleet.sim.trace import read_run

    root = prepare_out(out)
    src = Path(scenario_dir) if scenario_dir is not None else find_scenario_dir()
    path = (src / _spec(FLIGHT_POPUPS).file).resolve()
    if not path.is_file():
        raise InputError(f"scenario: {path} not found")
    scenario = load_scenario(path)
    run_dir = root / MAVLINK_DIR
    logs = root / f"{MAVLINK_DIR}.logs"
    logs.mkdir(parents=True, exist_ok=True)
    say = progress if progress is not None else (lambda frac, stage: None)
    env = _env()
    ports = {u.id: free_udp_port() for u in scenario.uavs}
    vehicles: list[subprocess.Popen[bytes]] = []
    files: list[IO[Any]] = []
    try:
        for uid, port in ports.items():
            vlog = open(logs / f"sim-vehicle-{uid}.log", "wb")  # noqa: SIM115 - closed below
            files.append(vlog)
            vargs = ["sim-vehicle", "--scenario", str(path), "--id", uid]
            vargs += ["--port", str(port), "--rate", f"{rate:g}", "--duration", f"{guard_s:g}"]
            vehicles.append(
                subprocess.Popen(_command(*vargs), stdout=vlog, stderr=subprocess.STDOUT, env=env)
            )
        argv = ["ground-station", str(path), "--rate", f"{rate:g}", "--out", str(run_dir)]
        argv += ["--connect-timeout", f"{guard_s:g}", "--json"]
        for uid, port in ports.items():
            argv += ["--link", f"{uid}=udpin:127.0.0.1:{port}"]
        log_path = logs / "ground-station.log"
        say(0.0, "waiting for the vehicles")
        t0 = time.monotonic()
        with open(log_path, "w", encoding="utf-8") as glog:
            gs = subprocess.Popen(
                _command(*argv),
                stdout=subprocess.PIPE,
                stderr=subprocess.PIPE,
                env=env,
                text=True,
            )

            def on_status(line: str) -> None:
                m = _TASKS.search(line)
                if m:
                    done, total = int(m[1]), int(m[2])
                    say(0.95 * done / max(total, 1), f"flying over MAVLink, {done}/{total} tasks")

            assert gs.stdout is not None and gs.stderr is not None
            pumps = [
                threading.Thread(target=_pump, args=(gs.stderr, glog, on_status), daemon=True),
                threading.Thread(
                    target=_pump, args=(gs.stdout, glog, lambda _l: None), daemon=True
                ),
            ]
            for p in pumps:
                p.start()
            try:
                code = gs.wait(timeout=guard_s + 60.0)
            except subprocess.TimeoutExpired:
                gs.kill()
                gs.wait()
                code = -1
            for p in pumps:
                p.join()
        wall = time.monotonic() - t0
    finally:
        for v in vehicles:
            if v.poll() is None:
                v.terminate()
        for v in vehicles:
            try:
                v.wait(timeout=30.0)
            except subprocess.TimeoutExpired:
                v.kill()
                v.wait()
        for f in files:
            f.close()
    if code != 0 or not (run_dir / "summary.json").is_file():
        raise InputError(
            f"mavlink flight: the ground station ended with status {code}; see {log_path}"
        )
    say(1.0, "done")
    return MavlinkFlight(run_dir, read_run(run_dir), rate, wall, log_path)


__all__ = ["DEFAULT_RATE", "MAVLINK_DIR", "MavlinkFlight", "fly_popups_over_mavlink"]
