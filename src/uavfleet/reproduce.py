"""The paper's experiments reproduced: run its three scenarios, draw its figures, compare.

:func:`reproduce` runs the shipped scenarios ``paper_simulation`` (§7, Figs. 5–6),
``paper_flight_nofly`` (§8, Figs. 8–9, Table 2) and ``paper_flight_popups`` (§8, Fig. 10),
writes one run directory per scenario under ``out`` (trajectory, events, summary,
``mission.png``, ``timing.png``, ``report.html`` and the scenario's own figure:
``snapshots.png``, ``table2.md`` or ``detours.png``) and ``out/paper.md``, a document that
sets uavfleet's numbers beside the paper's.

Every uavfleet number in ``paper.md`` is computed here from the traces (the functions
:func:`negotiation_facts`, :func:`tasks_completed_by`, :func:`table2`,
:func:`~uavfleet.viz.detours.popup_detours`); only the paper's own figures are constants
(:data:`PAPER`). Same scenarios and seeds give the same files, except the measured
compute times (``*_ms``) and what is drawn from them (``timing.png``, the reports).

Units: metres in each scenario's local east-north frame, mission seconds, wall-clock
milliseconds for compute times.
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from uavfleet import __version__
from uavfleet.errors import InputError
from uavfleet.sim import events as ev
from uavfleet.sim.trace import Trace

Progress = Callable[[float, str], None]
"""``progress(fraction_done, stage)``: fraction in [0, 1] of one scenario's work."""


@dataclass(frozen=True)
class PaperScenario:
    """A shipped scenario that reproduces one experiment of the paper."""

    key: str
    file: str
    title: str
    paper_ref: str


SIMULATION = "paper_simulation"
FLIGHT_NOFLY = "paper_flight_nofly"
FLIGHT_POPUPS = "paper_flight_popups"

PAPER_SCENARIOS: tuple[PaperScenario, ...] = (
    PaperScenario(SIMULATION, "paper_simulation.yaml", "Simulation", "§7, Figs. 5 and 6"),
    PaperScenario(
        FLIGHT_NOFLY,
        "paper_flight_nofly.yaml",
        "Flight test 1: no-fly zone",
        "§8, Figs. 8 and 9, Table 2",
    ),
    PaperScenario(
        FLIGHT_POPUPS, "paper_flight_popups.yaml", "Flight test 2: pop-up threats", "§8, Fig. 10"
    ),
)
SCENARIO_KEYS = tuple(s.key for s in PAPER_SCENARIOS)

# The paper's published numbers (Moon, Oh and Shim, §7–8). Nothing of ours is typed here.
PAPER: Mapping[str, Any] = {
    "sim_uavs": 3,
    "sim_obstacles": 10,
    "sim_tasks": 10,
    "sim_margin_m": 2.0,
    "sim_negotiations": 10,
    "sim_fig6_peaks": 9,
    "sim_swaps_at": (5, 9),
    "sim_max_negotiation_s": 0.9,
    "sim_max_negotiation_k": 1,
    "sim_snapshot_times_s": (10.0, 60.0, 120.0, 185.0),
    # UAV #n -> the tasks it was assigned (the paper lists them by number)
    "sim_tasks_per_uav": {"UAV #1": (4, 7, 9), "UAV #2": (5, 6, 8), "UAV #3": (1, 2, 3, 10)},
    "nofly_uavs": 3,
    "nofly_tasks": 6,
    # Table 2: step -> (UAV #1, UAV #2, UAV #3)
    "table2": (
        ("TASK 1", "TASK 5", "TASK 3"),
        ("TASK 3", "TASK 6", "TASK 5"),
        ("TASK 6", "TASK 4", "TASK 3"),
        ("TASK 6", "TASK 4", "TASK 2"),
        ("TASK 2", "Finish", "TASK 4"),
        ("TASK 2", "Finish", "Finish"),
    ),
    "nofly_idle_uavs": ("UAV #2",),
    "popups_uavs": 2,
    "popups_threats": 4,
    "popups_nofly_zones": 1,
}


# -- facts read from a trace -----------------------------------------------------------------


@dataclass(frozen=True)
class NegotiationFacts:
    """The negotiations of one run.

    ``compute_ms``: measured compute time (ms) of each negotiation, in order; ``times_s``:
    their mission times (s); ``swaps``: numbers (1-based) of the negotiations in which a UAV
    gave up a task it held and had not finished for another one; ``tick_s``: the
    simulator's tick (s), the paper's "iteration time"."""

    count: int
    tasks: int
    times_s: tuple[float, ...]
    compute_ms: tuple[float, ...]
    swaps: tuple[int, ...]
    tick_s: float | None

    @property
    def during_mission(self) -> int:
        """Negotiations after the first (the first runs before the UAVs set off)."""
        return max(0, self.count - 1)

    @property
    def max_ms(self) -> float | None:
        return max(self.compute_ms) if self.compute_ms else None

    @property
    def max_k(self) -> int | None:
        """Number (1-based) of the slowest negotiation."""
        if not self.compute_ms:
            return None
        return 1 + max(range(len(self.compute_ms)), key=lambda i: self.compute_ms[i])

    @property
    def in_flight_max_ms(self) -> float | None:
        return max(self.compute_ms[1:]) if len(self.compute_ms) > 1 else None


def negotiation_facts(trace: Trace) -> NegotiationFacts:
    """Count, compute times and task swaps of the ``NegotiationHeld`` events of ``trace``."""
    negs = list(trace.events_of(ev.NEGOTIATION_HELD))
    done_at: dict[str, float] = {}
    for e in trace.events_of(ev.TASK_COMPLETED):
        done_at.setdefault(str(e.data.get("task")), e.t_s)
    swaps: list[int] = []
    prev: Mapping[str, Any] = {}
    for k, e in enumerate(negs, start=1):
        cur: Mapping[str, Any] = e.data.get("assignment") or {}
        swapped = False
        for uav, held in prev.items():
            if held is None:
                continue
            finished = held in done_at and done_at[held] <= e.t_s + 1e-9
            new = cur.get(uav)
            if not finished and new is not None and new != held:
                swapped = True
        if swapped:
            swaps.append(k)
        prev = cur
    tasks = len(trace.scenario.tasks) if trace.scenario is not None else 0
    tasks += sum(1 for _ in trace.events_of(ev.TASK_ADDED))
    ms = []
    for e in negs:
        v = e.data.get("compute_ms")
        ms.append(float(v) if v is not None else math.nan)
    return NegotiationFacts(
        count=len(negs),
        tasks=tasks,
        times_s=tuple(e.t_s for e in negs),
        compute_ms=tuple(ms),
        swaps=tuple(swaps),
        tick_s=trace.scenario.sim.dt_s if trace.scenario is not None else None,
    )


def tasks_completed_by(trace: Trace) -> dict[str, list[str]]:
    """UAV id → the tasks it completed, in order (from the ``TaskCompleted`` events)."""
    out: dict[str, list[str]] = {u: [] for u in trace.uav_ids}
    for e in trace.events_of(ev.TASK_COMPLETED):
        out.setdefault(str(e.data.get("uav")), []).append(str(e.data.get("task")))
    return out


def table2(trace: Trace) -> list[tuple[int, float, tuple[str, ...]]]:
    """The assignment history as (step, mission time (s), one cell per UAV), like Table 2."""
    from uavfleet.viz.assignment_table import assignment_table

    return [(r.step, r.t_s, r.cells) for r in assignment_table(trace).rows]


def handovers(
    rows: Sequence[Sequence[str]], uavs: Sequence[str]
) -> list[tuple[int, str, str, str]]:
    """Tasks passed from one UAV to another between consecutive steps of an assignment table.

    ``rows``: one sequence of cells per step (one cell per UAV, in ``uavs`` order; a cell
    is a task id, or a marker such as *Finish*). Returns (step, task, from UAV, to UAV) for
    every task held by one UAV at a step and by another at the next step (1-based step of
    the new holder). Works the same on the paper's Table 2 and on ours."""
    markers = {"Finish", "—", "lost", ""}
    out: list[tuple[int, str, str, str]] = []
    prev: dict[str, str] = {}
    for k, cells in enumerate(rows, start=1):
        cur = {c: u for u, c in zip(uavs, cells, strict=True) if c not in markers}
        for task, holder in sorted(cur.items()):
            before = prev.get(task)
            if before is not None and before != holder:
                out.append((k, task, before, holder))
        prev = cur
    return out


def snapshot_plan(trace: Trace) -> tuple[list[float], bool]:
    """The Fig. 5 snapshot times (s) for ``trace`` and whether they are the paper's own.

    The paper's t = 10, 60, 120, 185 s when the mission lasts that long; otherwise the same
    fractions (10/185, 60/185, 120/185, 1) of our mission's span."""
    paper = list(PAPER["sim_snapshot_times_s"])
    if len(trace.times) == 0:
        return (paper, True)
    t0, t1 = float(trace.times[0]), float(trace.times[-1])
    if t1 >= paper[-1]:
        return (paper, True)
    span = t1 - t0
    return ([round(t0 + span * t / paper[-1], 1) for t in paper], False)


# -- running ---------------------------------------------------------------------------------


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
    """Everything :func:`reproduce` wrote: the runs in order and ``paper.md``."""

    out: Path
    runs: tuple[ScenarioRun, ...]
    paper_md: Path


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

    def sim_progress(t: float, total: float) -> None:
        say(sim_share * min(1.0, t / max(total, 1e-9)), "simulating")

    trace = api.simulate(scenario, progress=sim_progress)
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


def snapshot_caption(times: Sequence[float], paper_times: bool, trace: Trace) -> str:
    """The title of the Fig. 5 snapshot grid, saying which times were used and why."""
    name = trace.scenario.name if trace.scenario is not None else "mission"
    ts = ", ".join(f"{t:g}" for t in times)
    if paper_times:
        return f"{name}: Fig. 5 snapshots at the paper's t = {ts} s"
    paper = ", ".join(f"{t:g}" for t in PAPER["sim_snapshot_times_s"])
    span = float(trace.times[-1] - trace.times[0]) if len(trace.times) else 0.0
    return (
        f"{name}: Fig. 5 snapshots at t = {ts} s — the paper's {paper} s scaled to our "
        f"{span:g} s mission"
    )


def _caption_snapshots(
    fig: Any, times: Sequence[float], paper_times: bool, trace: Trace, fontsize: float
) -> None:
    """Title the snapshot grid and, when the times are scaled, name the paper's time in
    each panel's title."""
    fig.suptitle(snapshot_caption(times, paper_times, trace), fontsize=fontsize)
    if paper_times:
        return
    for ax, t, tp in zip(fig.axes, times, PAPER["sim_snapshot_times_s"], strict=False):
        ax.set_title(f"t = {t:g} s  (paper: {tp:g} s)", fontsize=fontsize - 1)


def reproduce(
    out: str | os.PathLike[str],
    *,
    scenarios: Sequence[str] = SCENARIO_KEYS,
    scenario_dir: str | os.PathLike[str] | None = None,
    animate: bool = False,
    animation_max_frames: int | None = None,
    progress: Callable[[str, float, str], None] | None = None,
) -> Reproduction:
    """Run the paper scenarios ``scenarios`` and write their run directories and
    ``out/paper.md``. ``progress(scenario, fraction, stage)`` reports each one's work."""
    if not scenarios:
        raise InputError("scenarios: at least one paper scenario is needed")
    for k in scenarios:
        _spec(k)
    root = prepare_out(out)
    runs: list[ScenarioRun] = []
    for key in scenarios:

        def one(frac: float, stage: str, key: str = key) -> None:
            if progress is not None:
                progress(key, frac, stage)

        runs.append(
            run_paper_scenario(
                key,
                root,
                scenario_dir=scenario_dir,
                animate=animate,
                animation_max_frames=animation_max_frames,
                progress=one,
            )
        )
    md = write_paper_md(root, runs)
    return Reproduction(root, tuple(runs), md)


# -- paper.md --------------------------------------------------------------------------------


def _md_table(header: Sequence[str], rows: Sequence[Sequence[str]]) -> str:
    def cell(s: str) -> str:
        return s.replace("|", "\\|")

    lines = ["| " + " | ".join(cell(h) for h in header) + " |"]
    lines.append("|" + "|".join("---" for _ in header) + "|")
    lines += ["| " + " | ".join(cell(c) for c in r) + " |" for r in rows]
    return "\n".join(lines) + "\n"


def _ordinal(n: int) -> str:
    suffix = "th" if 10 <= n % 100 <= 20 else {1: "st", 2: "nd", 3: "rd"}.get(n % 10, "th")
    return f"{n}{suffix}"


def _ms(v: float | None) -> str:
    return "—" if v is None or not math.isfinite(v) else f"{v:.2f} ms"


def _m(v: Any) -> str:
    return "—" if v is None else f"{float(v):.2f} m"


def _same(a: Any, b: Any) -> str:
    return "same" if a == b else "differs"


def _rel(run: ScenarioRun, name: str, root: Path) -> str:
    return Path(os.path.relpath(run.files[name], root)).as_posix()


def _split(counts: Sequence[int]) -> str:
    return "/".join(str(c) for c in counts)


def _ids(trace: Trace) -> list[str]:
    return list(trace.uav_ids)


def _simulation_md(run: ScenarioRun, root: Path) -> tuple[str, list[str]]:
    tr = run.trace
    s = tr.summary
    f = negotiation_facts(tr)
    done = tasks_completed_by(tr)
    ids = _ids(tr)
    sc = tr.scenario
    n_obst = len(sc.obstacles) if sc is not None else 0
    margin = sc.margin_m if sc is not None else None
    swaps = ", ".join(_ordinal(k) for k in f.swaps) or "none"
    paper_swaps = ", ".join(_ordinal(k) for k in PAPER["sim_swaps_at"])
    tick_ms = None if f.tick_s is None else 1000.0 * f.tick_s
    in_flight = f.in_flight_max_ms
    first_ms = f.compute_ms[0] if f.compute_ms else None
    below = "yes" if in_flight is not None and tick_ms is not None and in_flight < tick_ms else "no"
    rows = [
        ["UAVs", str(PAPER["sim_uavs"]), str(len(ids)), _same(PAPER["sim_uavs"], len(ids))],
        [
            "obstacles",
            str(PAPER["sim_obstacles"]),
            str(n_obst),
            _same(PAPER["sim_obstacles"], n_obst),
        ],
        ["tasks", str(PAPER["sim_tasks"]), str(f.tasks), _same(PAPER["sim_tasks"], f.tasks)],
        [
            "obstacle margin",
            _m(PAPER["sim_margin_m"]),
            _m(margin),
            _same(PAPER["sim_margin_m"], margin),
        ],
        [
            "negotiations held",
            str(PAPER["sim_negotiations"]),
            str(f.count),
            _same(PAPER["sim_negotiations"], f.count),
        ],
        [
            "negotiations during the mission (peaks in Fig. 6)",
            str(PAPER["sim_fig6_peaks"]),
            str(f.during_mission),
            _same(PAPER["sim_fig6_peaks"], f.during_mission),
        ],
        [
            "negotiations that swapped a held task",
            f"{len(PAPER['sim_swaps_at'])} ({paper_swaps})",
            f"{len(f.swaps)} ({swaps})",
            _same(tuple(PAPER["sim_swaps_at"]), f.swaps),
        ],
        [
            "maximum negotiation compute",
            f"{1000 * PAPER['sim_max_negotiation_s']:.2f} ms (0.9 s)",
            _ms(f.max_ms),
            "differs",
        ],
        [
            "compute of the first negotiation (before the mission)",
            f"{1000 * PAPER['sim_max_negotiation_s']:.2f} ms (0.9 s)",
            _ms(first_ms),
            _same(1000 * PAPER["sim_max_negotiation_s"], first_ms),
        ],
        [
            "slowest negotiation",
            _ordinal(PAPER["sim_max_negotiation_k"]),
            _ordinal(f.max_k) if f.max_k is not None else "—",
            _same(PAPER["sim_max_negotiation_k"], f.max_k),
        ],
        [
            "maximum compute of a negotiation during the mission",
            "below the iteration time",
            f"{_ms(in_flight)} (tick {tick_ms:g} ms: below = {below})"
            if tick_ms is not None
            else _ms(in_flight),
            "same" if below == "yes" else "differs",
        ],
        [
            "tasks completed",
            str(PAPER["sim_tasks"]),
            str(s.get("tasks_completed")),
            _same(PAPER["sim_tasks"], s.get("tasks_completed")),
        ],
        ["mission time", "≥ 185 s (Fig. 5)", f"{float(s.get('makespan_s', 0.0)):g} s", "differs"],
        [
            "minimum clearance to obstacles",
            "not reported",
            _m(s.get("min_obstacle_clearance_m")),
            "—",
        ],
        ["obstacle intrusions", "none shown", str(s.get("obstacle_intrusions")), "—"],
    ]
    paper_tpu: Mapping[str, Sequence[int]] = PAPER["sim_tasks_per_uav"]
    tpu_rows = []
    paper_names = list(paper_tpu)
    for i in range(max(len(paper_names), len(ids))):
        pn = paper_names[i] if i < len(paper_names) else ""
        pt = paper_tpu.get(pn, ())
        uid = ids[i] if i < len(ids) else ""
        ours = done.get(uid, [])
        tpu_rows.append(
            [
                pn,
                ", ".join(f"task {t}" for t in pt),
                str(len(pt)) if pn else "",
                uid,
                ", ".join(ours),
                str(len(ours)) if uid else "",
            ]
        )
    paper_split = _split([len(v) for v in paper_tpu.values()])
    our_split = _split([len(done.get(u, [])) for u in ids])
    times = ", ".join(f"{t:g}" for t in run.snapshot_times_s)
    if run.snapshot_times_are_paper:
        snap_note = f"Snapshots at the paper's times, t = {times} s."
    else:
        snap_note = (
            f"Snapshots at t = {times} s: our mission lasts "
            f"{float(tr.times[-1] - tr.times[0]):g} s, shorter than the paper's 185 s, so the "
            "panels are at the same fractions of our mission (10/185, 60/185, 120/185 and the "
            "end) as the paper's t = 10, 60, 120, 185 s."
        )
    text = [
        f"## {run.spec.title} ({run.spec.paper_ref})",
        "",
        f"Scenario `{run.scenario_file.name}`, seed {tr.seed}; run directory "
        f"[`{run.spec.key}/`]({run.spec.key}/) "
        f"([report]({_rel(run, 'report.html', root)})).",
        "",
        _md_table(("quantity", "paper", "uavfleet", "comparison"), rows),
        f"Tasks per UAV: paper {paper_split}, uavfleet {our_split} "
        f"({_same(paper_split, our_split)}).",
        "",
        _md_table(
            ("paper UAV", "paper tasks", "paper count", "uavfleet UAV", "uavfleet tasks", "count"),
            tpu_rows,
        ),
        f"![Fig. 5: snapshots]({_rel(run, 'snapshots.png', root)})",
        "",
        snap_note,
        "",
        f"![Fig. 6: compute time against mission time]({_rel(run, 'timing.png', root)})",
        "",
        "Compute time against mission time (the paper's Fig. 6): negotiations on top, every "
        "path plan below.",
        "",
    ]
    notes = [
        (
            f"**Negotiations.** uavfleet held {f.count} negotiations for {f.tasks} tasks, "
            f"the paper {PAPER['sim_negotiations']} for {PAPER['sim_tasks']}: one when the "
            "mission starts and one after every completed task but the last. A held, "
            f"unfinished task changed hands in {len(f.swaps)} of ours ({swaps}) and in "
            f"{len(PAPER['sim_swaps_at'])} of the paper's ({paper_swaps}); which tasks are "
            "swapped, and when, depends on where the tasks and obstacles are, and the paper "
            "does not publish its layout."
        ),
        (
            f"**Compute time.** Our slowest negotiation took {_ms(f.max_ms)}, the paper's "
            f"{PAPER['sim_max_negotiation_s']} s; "
            + (
                "both were the 1st; "
                if f.max_k == PAPER["sim_max_negotiation_k"]
                else f"ours was the {_ordinal(f.max_k or 0)} (the 1st took {_ms(first_ms)}), "
                "theirs the 1st; "
            )
            + "the first negotiation also fills the path-cost cache before the UAVs set off. "
            + "The gap is our "
            "machine and implementation (Python with vectorised shapely and cached path costs, "
            "not the authors' code and computer); only the ratio to the iteration time "
            "compares: our in-flight negotiations stay "
            + ("below" if below == "yes" else "above")
            + " one simulator tick."
        ),
        (
            f"**Tasks per UAV** are {our_split} against the paper's {paper_split}"
            + (
                ""
                if our_split == paper_split
                else " (the same split, by other UAVs)"
                if sorted(our_split.split("/")) == sorted(paper_split.split("/"))
                else ""
            )
            + ". Our task numbers name our own task points, so task 4 here is not the "
            "paper's task 4; only the counts compare."
        ),
    ]
    return ("\n".join(text), notes)


def _nofly_md(run: ScenarioRun, root: Path) -> tuple[str, list[str]]:
    tr = run.trace
    s = tr.summary
    rows2 = table2(tr)
    ids = _ids(tr)
    paper_rows: Sequence[Sequence[str]] = PAPER["table2"]
    n = max(len(paper_rows), len(rows2))
    body = []
    for i in range(n):
        p = paper_rows[i] if i < len(paper_rows) else ("",) * 3
        if i < len(rows2):
            _step, t, cells = rows2[i]
            ours = [f"{t:.1f}", *cells]
        else:
            ours = ["", *[""] * len(ids)]
        body.append([f"Step {i + 1}", *p, *ours])
    header = (
        "Step",
        "paper UAV #1",
        "paper UAV #2",
        "paper UAV #3",
        "uavfleet t (s)",
        *ids,
    )
    done = tasks_completed_by(tr)
    idle = [u for u in ids if not done.get(u)]
    f = negotiation_facts(tr)
    paper_uavs = [f"UAV #{i + 1}" for i in range(len(paper_rows[0]))]
    paper_ho = handovers(paper_rows, paper_uavs)
    our_ho = handovers([c for _, _, c in rows2], ids)

    def ho_text(hs: Sequence[tuple[int, str, str, str]]) -> str:
        if not hs:
            return "0"
        return f"{len(hs)} (" + "; ".join(f"{t} {a}→{b} at step {k}" for k, t, a, b in hs) + ")"

    rows = [
        ["UAVs", str(PAPER["nofly_uavs"]), str(len(ids)), _same(PAPER["nofly_uavs"], len(ids))],
        [
            "check points",
            str(PAPER["nofly_tasks"]),
            str(f.tasks),
            _same(PAPER["nofly_tasks"], f.tasks),
        ],
        [
            "assignment steps (negotiations)",
            str(len(paper_rows)),
            str(len(rows2)),
            _same(len(paper_rows), len(rows2)),
        ],
        [
            "UAVs that completed no task",
            ", ".join(PAPER["nofly_idle_uavs"]),
            ", ".join(idle) or "none",
            _same(len(PAPER["nofly_idle_uavs"]), len(idle)),
        ],
        [
            "tasks completed",
            str(PAPER["nofly_tasks"]),
            str(s.get("tasks_completed")),
            _same(PAPER["nofly_tasks"], s.get("tasks_completed")),
        ],
        [
            "tasks handed from one UAV to another",
            str(len(paper_ho)),
            str(len(our_ho)),
            _same(len(paper_ho), len(our_ho)),
        ],
        ["maximum negotiation compute", "not reported", _ms(f.max_ms), "—"],
        [
            "minimum clearance to the no-fly zone",
            "not reported",
            _m(s.get("min_obstacle_clearance_m")),
            "—",
        ],
        ["no-fly-zone intrusions", "none shown", str(s.get("obstacle_intrusions")), "—"],
    ]
    done_rows = [[u, ", ".join(done.get(u, [])) or "none", str(len(done.get(u, [])))] for u in ids]
    text = [
        f"## {run.spec.title} ({run.spec.paper_ref})",
        "",
        f"Scenario `{run.scenario_file.name}`, seed {tr.seed}; run directory "
        f"[`{run.spec.key}/`]({run.spec.key}/) "
        f"([report]({_rel(run, 'report.html', root)}), [Table 2]({_rel(run, 'table2.md', root)})).",
        "",
        _md_table(("quantity", "paper", "uavfleet", "comparison"), rows),
        "Table 2 beside ours: one step per negotiation; a cell is the task the UAV flies to "
        "after it, *Finish* when no task is left for it.",
        "",
        _md_table(header, body),
        f"Hand-overs in the paper's table: {ho_text(paper_ho)}. In ours: {ho_text(our_ho)}.",
        "",
        "Tasks each UAV completed (uavfleet):",
        "",
        _md_table(("UAV", "tasks completed", "count"), done_rows),
        f"![Fig. 8: flight test with a no-fly zone]({_rel(run, 'mission.png', root)})",
        "",
    ]
    notes = [
        (
            "**Table 2.** The paper's check points and launch positions are only drawn in "
            "Fig. 8, not published, so ours are our own, and the steps (which UAV takes which "
            "check point, and when) follow from them. We held "
            f"{len(rows2)} negotiations for {f.tasks} check points; the paper lists "
            f"{len(paper_rows)} steps (its text says all tasks were done at a 7th). In both, "
            "tasks change hands while the UAVs fly: the negotiation reruns after every "
            f"completion from the UAVs' new positions ({len(paper_ho)} hand-overs in the "
            f"paper's table, {len(our_ho)} in ours). "
            + (
                f"In the paper UAV #2 never completed a task; here {', '.join(idle)} did not."
                if idle
                else "In the paper UAV #2 never completed a task (it was outbid at every "
                "step); with our layout every UAV is the cheapest bidder for some check point "
                "at least once."
            )
        ),
    ]
    return ("\n".join(text), notes)


def _popups_md(run: ScenarioRun, root: Path) -> tuple[str, list[str]]:
    from uavfleet.viz.detours import popup_detours

    tr = run.trace
    s = tr.summary
    sc = tr.scenario
    dets = popup_detours(tr)
    ids = _ids(tr)
    sensed = [d for d in dets if d.detected_s is not None]
    n_rep = sum(len(d.replans) for d in dets)
    intr = sum(d.intrusions for d in dets)
    clear = [d.min_clearance_m for d in dets if d.min_clearance_m is not None]
    margin = sc.margin_m if sc is not None else None
    n_nofly = len(sc.obstacles) if sc is not None else 0
    rows = [
        [
            "UAVs",
            str(PAPER["popups_uavs"]),
            str(len(ids)),
            _same(PAPER["popups_uavs"], len(ids)),
        ],
        [
            "pop-up threats",
            str(PAPER["popups_threats"]),
            str(len(dets)),
            _same(PAPER["popups_threats"], len(dets)),
        ],
        [
            "known no-fly zones",
            str(PAPER["popups_nofly_zones"]),
            str(n_nofly),
            _same(PAPER["popups_nofly_zones"], n_nofly),
        ],
        ["pop-ups sensed", "not reported", f"{len(sensed)} of {len(dets)}", "—"],
        ["replans after a detection", "not reported", str(n_rep), "—"],
        [
            "minimum clearance to a pop-up",
            "not reported",
            f"{_m(min(clear) if clear else None)} (margin {_m(margin)})",
            "—",
        ],
        [
            "minimum clearance to any obstacle",
            "not reported",
            _m(s.get("min_obstacle_clearance_m")),
            "—",
        ],
        [
            "pop-up intrusions",
            "none shown in Fig. 10",
            str(intr),
            "same" if intr == 0 else "differs",
        ],
        [
            "all intrusions (no-fly zone and pop-ups)",
            "none shown in Fig. 10",
            str(s.get("obstacle_intrusions")),
            "same" if s.get("obstacle_intrusions") == 0 else "differs",
        ],
        [
            "tasks completed",
            "all",
            f"{s.get('tasks_completed')} of {s.get('tasks_total')}",
            "same" if s.get("tasks_completed") == s.get("tasks_total") else "differs",
        ],
    ]
    prow = []
    for d in dets:
        detour = ", ".join(f"{r.uav} {r.detour_m:+.2f} m" for r in d.replans) or "—"
        prow.append(
            [
                d.popup,
                f"{d.appears_s:g}",
                "yes" if d.moving else "no",
                "—" if d.detected_s is None else f"{d.detected_s:.1f}",
                d.detected_by or "—",
                "—" if d.distance_at_detection_m is None else f"{d.distance_at_detection_m:.1f}",
                d.handled_by,
                detour,
                "—" if d.min_clearance_m is None else f"{d.min_clearance_m:.2f}",
                d.closest_uav or "—",
                str(d.intrusions),
            ]
        )
    header = (
        "pop-up",
        "appears (s)",
        "moving",
        "sensed at (s)",
        "by",
        "range when sensed (m)",
        "reaction",
        "detour",
        "min clearance (m)",
        "closest UAV",
        "intrusions",
    )
    rng = sc.sim.sensor_range_m if sc is not None else None
    text = [
        f"## {run.spec.title} ({run.spec.paper_ref})",
        "",
        f"Scenario `{run.scenario_file.name}`, seed {tr.seed}; run directory "
        f"[`{run.spec.key}/`]({run.spec.key}/) "
        f"([report]({_rel(run, 'report.html', root)})).",
        "",
        _md_table(("quantity", "paper", "uavfleet", "comparison"), rows),
        "Each pop-up: when it appeared and was first sensed, by which UAV and from how far, how "
        "the fleet reacted, the length each replan added over the rest of the path it replaced, "
        "and the closest any UAV came to the pop-up's polygon (at its position at the time).",
        "",
        _md_table(header, prow),
        f"![Fig. 10: pop-up detours]({_rel(run, 'detours.png', root)})",
        "",
        "Stars: where each pop-up was first sensed (the UAV's position; the dotted line runs "
        "to the pop-up). Grey dashed: the path a replan abandoned; dotted in the UAV's "
        "colour: the path that replaced it.",
        "",
    ]
    notes = [
        (
            "**Pop-ups.** The paper shows Fig. 10 without numbers, so the rows above have "
            "nothing to compare with but the picture: no intrusion and every task done. Our "
            "threat shapes and times are our own. A UAV senses a pop-up within "
            f"{f'{rng:g} m' if rng is not None else 'its sensor range'} in every direction "
            "(the authors' code used a forward wedge of about 20 m, ±30°); a static pop-up "
            "joins the planner's map and every UAV whose remaining path crosses its margin "
            "replans, while a moving one is left to the potential-field avoidance layer "
            "(paper §6). A pop-up that no remaining path crosses needs no replan, which is why "
            f"{len(sensed) - sum(1 for d in sensed if d.replans)} of the {len(sensed)} sensed "
            "pop-ups caused none."
        ),
    ]
    return ("\n".join(text), notes)


def render_paper_md(runs: Sequence[ScenarioRun], root: str | os.PathLike[str]) -> str:
    """The text of ``paper.md`` for ``runs`` (links relative to ``root``)."""
    base = Path(root)
    parts = [
        "# uavfleet beside the paper",
        "",
        "Moon, Oh and Shim, *An Integral Framework of Task Assignment and Path Planning for "
        "Multiple Unmanned Aerial Vehicles in Dynamic Environments*: its simulation (§7) and "
        "its two flight experiments (§8) rerun with uavfleet "
        f"{__version__} by `uavfleet reproduce`.",
        "",
        "Every uavfleet number below is computed from the run directories beside this file. "
        "Measured compute times (ms) change from run to run; everything else is the same for "
        "the same scenarios and seeds. *comparison*: *same* when our value equals the "
        "paper's, *differs* otherwise (explained at the end), *—* when the paper gives no "
        "number.",
        "",
    ]
    parts += ["| scenario | paper | run | report |", "|---|---|---|---|"]
    for r in runs:
        parts.append(
            f"| {r.spec.title} | {r.spec.paper_ref} | [`{r.spec.key}/`]({r.spec.key}/) | "
            f"[report.html]({_rel(r, 'report.html', base)}) |"
        )
    parts.append("")
    notes: list[str] = []
    for r in runs:
        if r.spec.key == SIMULATION:
            body, n = _simulation_md(r, base)
        elif r.spec.key == FLIGHT_NOFLY:
            body, n = _nofly_md(r, base)
        else:
            body, n = _popups_md(r, base)
        parts.append(body)
        notes += n
    parts += ["## Why the numbers differ", ""]
    general = [
        "**Obstacles and task points.** The paper draws its obstacles and task points but "
        "does not publish them; our scenarios place their own, of similar number, size and "
        "spread. Everything that depends on the layout (which UAV takes which task, the order, "
        "the mission time, the swaps) can only agree in kind, not in detail.",
        "**Margins.** We inflate obstacles by the margin and merge overlapping margins "
        "(buffer and union); the authors' code offset each polygon separately, which leaves "
        "dead ends where margins overlap. Paths here therefore never squeeze between two "
        "obstacles whose margins touch.",
        "**Kinematics.** Our UAVs are simulated fixed-wing aircraft: constant airspeed, a "
        "bounded turn rate, and a loiter circle when they have no task (as the paper's "
        "aircraft loiter before their first task). The paper's simulation used “simple "
        "kinematic equations” and its flight tests real aircraft in wind with GPS noise and "
        "modem delays; the speeds and field sizes in our scenarios are our choice, so mission "
        "times differ.",
        "**Machine.** Compute times are measured on this machine with this Python "
        "implementation; the paper's come from its own hardware and code, so only orders of "
        "magnitude and the ratio to the iteration time compare.",
    ]
    parts += [f"- {p}" for p in [*notes, *general]]
    parts.append("")
    return "\n".join(parts)


def write_paper_md(out: str | os.PathLike[str], runs: Sequence[ScenarioRun]) -> Path:
    """Write ``out/paper.md`` for ``runs`` and return its path."""
    root = prepare_out(out)
    path = root / "paper.md"
    tmp = path.with_name(".paper.md.partial")
    try:
        tmp.write_text(render_paper_md(runs, root), encoding="utf-8")
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)
    return path


# -- README images ---------------------------------------------------------------------------

README_IMAGE_SIZE = (900, 700)


def write_readme_images(
    out: str | os.PathLike[str] = "docs/images",
    *,
    scenario_dir: str | os.PathLike[str] | None = None,
) -> list[Path]:
    """Regenerate the README's pictures of the paper simulation in ``out``:
    ``paper_simulation.png`` (the map at the end), ``paper_simulation_frame.png`` (one
    animation frame half-way through) and ``paper_simulation_snapshots.png`` (Fig. 5)."""
    from uavfleet import api
    from uavfleet.viz.animate import save_frame_png
    from uavfleet.viz.mission_map import save_mission_png, snapshots_figure

    root = prepare_out(out)
    src = Path(scenario_dir) if scenario_dir is not None else find_scenario_dir()
    trace = api.simulate(api.load_scenario(src / _spec(SIMULATION).file))
    paths = [
        save_mission_png(trace, root / "paper_simulation.png", size_px=README_IMAGE_SIZE),
        save_frame_png(
            trace,
            root / "paper_simulation_frame.png",
            float(trace.times[0] + 0.5 * (trace.times[-1] - trace.times[0])),
            size_px=README_IMAGE_SIZE,
        ),
    ]
    times, paper_times = snapshot_plan(trace)
    fig = snapshots_figure(trace, times)
    _caption_snapshots(fig, times, paper_times, trace, 11)
    snap = root / "paper_simulation_snapshots.png"
    fig.savefig(snap, dpi=100, format="png")
    paths.append(snap)
    for p in paths:
        _shrink_png(p)
    return paths


def _shrink_png(path: Path, colours: int = 256) -> None:
    """Re-save a PNG with an adaptive palette of ``colours`` (flat plots lose nothing
    visible; the file shrinks to about a half). Deterministic."""
    from PIL import Image

    with Image.open(path) as im:
        pal = im.convert("RGB").quantize(
            colors=colours, method=Image.Quantize.MEDIANCUT, dither=Image.Dither.NONE
        )
    pal.save(path, format="PNG", optimize=True)


if __name__ == "__main__":  # python -m uavfleet.reproduce [DIR]: the README images
    import sys

    for p in write_readme_images(sys.argv[1] if len(sys.argv) > 1 else "docs/images"):
        print(f"wrote {p}")
