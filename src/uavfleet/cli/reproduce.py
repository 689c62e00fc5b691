"""``uavfleet reproduce --out DIR``: the paper's three experiments rerun and compared.

Runs the shipped paper scenarios one after the other (the progress of each on stderr), writes a run
directory per scenario under DIR with its figures and HTML report, compares the paper's
path planner (Algorithm 1) with the exact one (``DIR/planning/``, Fig. 3), then
``DIR/paper.md``, which sets uavfleet's numbers beside the paper's. Bad input (DIR is a file, the scenarios
are missing) exits 2 with a one-line message.
"""

from __future__ import annotations

from pathlib import Path

import click

from uavfleet.cli.app import app
from uavfleet.cli.progress import Progress as WorkProgress
from uavfleet.reproduce import SCENARIO_KEYS, Progress


def _bar_progress(bar: WorkProgress) -> Progress:
    """A ``progress(fraction, stage)`` callback that moves ``bar`` (its share, 0..1)."""

    def progress(frac: float, stage: str) -> None:
        bar.update(frac, detail=stage)

    return progress


@app.command()
@click.option(
    "--out",
    "out",
    required=True,
    type=click.Path(path_type=Path),
    help="Directory to write (created): one run directory per scenario and paper.md.",
)
@click.option("--quiet", is_flag=True, help="No progress.")
@click.option(
    "--animate", is_flag=True, help="Also write animation.gif in each run (slow) and embed it."
)
@click.option(
    "--scenario",
    "scenarios",
    multiple=True,
    type=click.Choice(SCENARIO_KEYS),
    help="Run only this paper scenario (repeatable).  [default: all three]",
)
@click.option(
    "--with-mavlink",
    "mavlink",
    is_flag=True,
    help="Also fly the pop-up flight over MAVLink (sim-vehicle and ground-station "
    "processes on loopback UDP, --rate 5: about a minute) and add its table to paper.md.",
)
def reproduce(
    out: Path, quiet: bool, animate: bool, scenarios: tuple[str, ...], mavlink: bool
) -> None:
    """Rerun the paper's simulation and flight experiments and write OUT/paper.md, which
    compares uavfleet's numbers with the paper's (negotiations, tasks per UAV, compute
    time per event against the tick, Table 2, pop-up detours, the paper's path planner
    against the exact one), with the figures of each run and Fig. 3. With --with-mavlink,
    the pop-up flight also flies through the ground station and simulated autopilots."""
    from uavfleet import reproduce as rp

    keys = scenarios or SCENARIO_KEYS
    root = rp.prepare_out(out)
    rp.find_scenario_dir()  # fail before any work when the scenarios are missing
    runs = []
    for key in keys:
        with WorkProgress(key, 1.0, "", hidden=quiet) as bar:
            runs.append(
                rp.run_paper_scenario(key, root, animate=animate, progress=_bar_progress(bar))
            )
    flight = None
    if mavlink:
        with WorkProgress("pop-up flight over MAVLink", 1.0, "", hidden=quiet) as bar:
            flight = rp.fly_popups_over_mavlink(root, progress=_bar_progress(bar))
    with WorkProgress("path planners", 1.0, "", hidden=quiet) as bar:
        cmp = rp.run_planner_comparison(root)
        bar.update(1.0)
    md = rp.write_paper_md(root, runs, cmp, flight)
    for r in runs:
        s = r.trace.summary
        click.echo(
            f"{r.spec.key}: {s.get('tasks_completed')}/{s.get('tasks_total')} tasks, "
            f"{s.get('assignments')} assignments, makespan {s.get('makespan_s')} s -> "
            f"{r.run_dir}/"
        )
    for g in cmp.rows:
        click.echo(
            f"paper planner on {g.map}: length ratio median {g.median_ratio:.4f}, max "
            f"{g.max_ratio:.4f} over {g.detours} detours, {g.time_ratio:.1f}x the exact time"
        )
    if flight is not None:
        s = flight.summary
        clock = s.get("ground_station", {}).get("clock", {})
        click.echo(
            f"pop-up flight over MAVLink: {s.get('tasks_completed')}/{s.get('tasks_total')} "
            f"tasks, {len(flight.popups_met())}/{flight.popups_total()} pop-ups met, "
            f"{s.get('margin_breaches')} margin breaches, worst lag "
            f"{clock.get('worst_lag_s')} s -> {flight.run_dir}/"
        )
    click.echo(f"wrote {md}")
