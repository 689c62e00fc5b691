"""`uavfleet reproduce --with-mavlink`: the pop-up flight flown by real `sim-vehicle` and
`ground-station` processes over loopback UDP, and its table in paper.md checked against
the run directory read back from disk (summary.json, events.jsonl).

The flight is waited on by readiness (the ground station waits for the vehicles' first
positions and ends with the mission); the module guard only catches a hang."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

pytest.importorskip("pymavlink")
pytest.importorskip("pymap3d")
pytest.importorskip("matplotlib")

from test_reproduce import _kv, _section, _table_with
from uavfleet import reproduce as rp
from uavfleet.cli import run
from uavfleet.reproduce.mavlink_flight import MAVLINK_DIR

RATE = 5.0


@pytest.fixture(scope="module")
def flown(tmp_path_factory: pytest.TempPathFactory):
    out = tmp_path_factory.mktemp("paper-mavlink")
    seen: dict[str, list[tuple[float, str]]] = {}

    def progress(key: str, frac: float, stage: str) -> None:
        seen.setdefault(key, []).append((frac, stage))

    result = rp.reproduce(
        out,
        scenarios=[rp.FLIGHT_POPUPS],
        planning=False,
        mavlink=True,
        mavlink_rate=RATE,
        progress=progress,
    )
    return result, seen


def test_the_flight_ran_in_processes_and_wrote_its_run(flown) -> None:
    result, seen = flown
    flight = result.mavlink
    assert flight is not None and flight.run_dir == result.out / MAVLINK_DIR
    for name in ("trajectory.csv", "events.jsonl", "summary.json", "scenario.yaml"):
        assert (flight.run_dir / name).stat().st_size > 0
    logs = flight.log.parent
    assert sorted(p.name for p in logs.iterdir()) == [
        "ground-station.log",
        "sim-vehicle-uav1.log",
        "sim-vehicle-uav2.log",
    ]
    # the ground station's status lines were read while it flew: progress by tasks done
    fracs = [f for f, _ in seen["mavlink"]]
    assert fracs == sorted(fracs) and fracs[-1] == 1.0
    assert any("tasks" in stage for _, stage in seen["mavlink"])
    assert "tasks 0/4 done" in flight.log.read_text(encoding="utf-8")


def test_paper_md_table_is_the_run_directory(flown) -> None:
    result, _ = flown
    md = result.paper_md.read_text(encoding="utf-8")
    sec = _section(md, "The pop-up flight over MAVLink")
    table = _kv(_table_with(sec, "quantity", "over MAVLink"))
    run_dir = result.out / MAVLINK_DIR
    s = json.loads((run_dir / "summary.json").read_text(encoding="utf-8"))
    events = [json.loads(x) for x in (run_dir / "events.jsonl").read_text().splitlines() if x]
    sensed = {e["obstacle"] for e in events if e["type"] == "ObstacleDetected"}
    popups = {"threat1", "threat2", "threat3", "threat4"}
    ours = {k: v["over MAVLink"] for k, v in table.items()}
    assert ours["tasks done"] == f"{s['tasks_completed']} of {s['tasks_total']}"
    assert ours["pop-ups met (sensed by a UAV)"] == f"{len(sensed & popups)} of 4"
    assert ours["margin breaches"] == str(s["margin_breaches"])
    assert ours["obstacle intrusions"] == str(s["obstacle_intrusions"])
    assert ours["minimum clearance to any obstacle"].startswith(
        f"{s['min_obstacle_clearance_m']:.2f} m"
    )
    clock = s["ground_station"]["clock"]
    assert ours["ground-station lag behind the vehicles, worst"].startswith(
        f"{clock['worst_lag_s']:.2f} s"
    )
    links = s["ground_station"]["links"]
    for uid, lk in links.items():
        assert (
            f"{uid} {lk['commands_sent']} ({lk['detours_sent']})"
            in ours["go-to commands sent (of which detours)"]
        )
    # the simulated column is the simulated run of the same scenario
    sim = json.loads((result.out / rp.FLIGHT_POPUPS / "summary.json").read_text())
    simulated = {k: v["simulated (above)"] for k, v in table.items()}
    assert simulated["tasks done"] == f"{sim['tasks_completed']} of {sim['tasks_total']}"
    assert simulated["margin breaches"] == str(sim["margin_breaches"])
    # what the flight must show whatever the machine's load: the mission flown to the end
    # over MAVLink, the pop-ups sensed, detours commanded
    assert s["mission_completed"] is True and s["tasks_completed"] == s["tasks_total"] == 4
    assert sensed & popups
    assert sum(lk["detours_sent"] for lk in links.values()) >= 1
    assert f"[`{MAVLINK_DIR}/`]({MAVLINK_DIR}/)" in sec


def test_cli_offers_the_flight(capsys: pytest.CaptureFixture[str]) -> None:
    assert run(["reproduce", "--help"]) == 0
    assert "--with-mavlink" in capsys.readouterr().out


def test_without_the_flag_there_is_no_flight_section(tmp_path: Path) -> None:
    md = rp.render_paper_md([], tmp_path)
    assert "over MAVLink" not in md
