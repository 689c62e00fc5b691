"""Running one paper scenario: its run directory with its figures and report
(:func:`run_paper_scenario`), and where the scenarios and the output live."""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

from uavfleet.errors import InputError
from uavfleet.reproduce.constants import (
    FLIGHT_NOFLY,
    FLIGHT_POPUPS,
    PAPER_SCENARIOS,
    SCENARIO_KEYS,
    SIMULATION,
    PaperScenario,
    Progress,
)
from uavfleet.reproduce.facts import snapshot_plan
from uavfleet.reproduce.figures import _caption_snapshots
from uavfleet.reproduce.planners import PlannerComparison
from uavfleet.sim.events import TASK_ADDED, TASK_COMPLETED
from uavfleet.sim.trace import Trace, TraceEvent

if TYPE_CHECKING:
    from uavfleet.reproduce.mavlink_flight import MavlinkFlight


@dataclass(frozen=True)
class ScenarioRun:
    """One reproduced scenario: its trace, run directory and the files written there
    (name → path)."""

    spec: PaperScenario
    scenario_file: Path
    run_dir: Path
    trace: Trace
    files: Mapping[str, Path] = field(default_factory=dict)
    snapshot_times_s: tuple[float, ...] = ()
    snapshot_times_are_paper: bool = True


@dataclass(frozen=True)
class Reproduction:
    """Everything :func:`~uavfleet.reproduce.reproduce` wrote: the runs in order,
    ``paper.md``, the path-planning comparison and the pop-up flight over MAVLink (each
    None when not asked for)."""

    out: Path
    runs: tuple[ScenarioRun, ...]
    paper_md: Path
    planning: PlannerComparison | None = None
    mavlink: MavlinkFlight | None = None


def find_scenario_dir() -> Path:
    """The directory of the shipped scenarios: ``./scenarios`` or the one beside the
    source tree."""
    here = Path(__file__).resolve()
    for base in (Path.cwd(), *here.parents):
        d = base / "scenarios"
        if all((d / s.file).is_file() for s in PAPER_SCENARIOS):
            return d
    raise InputError("the paper scenarios were not found (looked for ./scenarios/paper_*.yaml)")


def _spec(key: str) -> PaperScenario:
    for s in PAPER_SCENARIOS:
        if s.key == key:
            return s
    raise InputError(
        f"scenario: unknown paper scenario {key!r} (one of {', '.join(SCENARIO_KEYS)})"
    )


def prepare_out(out: str | os.PathLike[str]) -> Path:
    """Create the output directory ``out`` (or accept an existing one); a clear
    :class:`InputError` when it is a file or cannot be created."""
    d = Path(out)
    if d.exists() and not d.is_dir():
        raise InputError(f"out: {d} exists and is not a directory")
    try:
        d.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise InputError(f"out: cannot create directory {d} ({exc.strerror or exc})") from exc
    return d


def run_paper_scenario(
    key: str,
    out: str | os.PathLike[str],
    *,
    scenario_dir: str | os.PathLike[str] | None = None,
    animate: bool = False,
    animation_max_frames: int | None = None,
    progress: Progress | None = None,
) -> ScenarioRun:
    """Simulate paper scenario ``key`` and write ``out/key/`` with its figures and report."""
    from uavfleet import api
    from uavfleet.viz.mission_map import snapshots_figure
    from uavfleet.viz.report import write_report
    from uavfleet.viz.timing import save_timing_png

    spec = _spec(key)
    root = prepare_out(out)
    src = Path(scenario_dir) if scenario_dir is not None else find_scenario_dir()
    path = src / spec.file
    if not path.is_file():
        raise InputError(f"scenario: {path} not found")

    def say(frac: float, stage: str) -> None:
        if progress is not None:
            progress(min(1.0, max(0.0, frac)), stage)

    scenario = api.load_scenario(path)
    sim_share = 0.4 if animate else 0.55

    tasks = [len(scenario.tasks), 0]  # known (grows with TaskAdded), completed

    def observe(t: float, states: object, events: Sequence[TraceEvent]) -> None:
        # measured against the work (tasks done), not against t_max_s
        for e in events:
            tasks[1] += e.type == TASK_COMPLETED
            tasks[0] += e.type == TASK_ADDED
        say(sim_share * tasks[1] / max(tasks[0], 1), "simulating")

    trace = api.simulate(scenario, observer=observe)
    run_dir = root / spec.key
    say(sim_share, "writing the run")
    api.write_outputs(trace, run_dir)
    files: dict[str, Path] = {}
    for name in ("trajectory.csv", "events.jsonl", "summary.json", "scenario.yaml", "mission.png"):
        if (run_dir / name).is_file():
            files[name] = run_dir / name
    step = (1.0 - sim_share) / (6 if animate else 4)
    frac = sim_share + step
    say(frac, "timing chart")
    files["timing.png"] = save_timing_png(trace, run_dir / "timing.png")
    times: list[float] = []
    paper_times = True
    frac += step
    if key == SIMULATION:
        say(frac, "snapshots")
        times, paper_times = snapshot_plan(trace)
        fig = snapshots_figure(trace, times)
        _caption_snapshots(fig, times, paper_times, trace, 11)
        fig.savefig(run_dir / "snapshots.png", dpi=100, format="png")
        files["snapshots.png"] = run_dir / "snapshots.png"
    elif key == FLIGHT_NOFLY:
        say(frac, "Table 2")
        from uavfleet.viz.assignment_table import assignment_table

        md = run_dir / "table2.md"
        md.write_text(assignment_table(trace).to_markdown(), encoding="utf-8")
        files["table2.md"] = md
    elif key == FLIGHT_POPUPS:
        say(frac, "detours")
        from uavfleet.viz.detours import save_detour_png

        files["detours.png"] = save_detour_png(trace, run_dir / "detours.png")
    frac += step
    if animate:
        from uavfleet.viz.animate import animate_mission

        a0, a_share = frac, 2 * step

        def aprog(done: int, total: int) -> None:
            say(a0 + a_share * done / max(total, 1), "animating")

        files["animation.gif"] = animate_mission(
            trace, run_dir / "animation.gif", max_frames=animation_max_frames, progress=aprog
        )
        frac += 2 * step
    say(frac, "report")
    files["report.html"] = write_report(run_dir, trace=trace)
    say(1.0, "done")
    return ScenarioRun(
        spec=spec,
        scenario_file=path,
        run_dir=run_dir,
        trace=trace,
        files=files,
        snapshot_times_s=tuple(times),
        snapshot_times_are_paper=paper_times,
    )
