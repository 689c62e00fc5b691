"""``uavfleet run`` and ``uavfleet demo``: simulate a mission and write its run directory."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import click

from uavfleet.cli.app import app
from uavfleet.cli.progress import Progress
from uavfleet.errors import InputError
from uavfleet.scenario.validate import SEED_MAX


def find_shipped(name: str) -> Path:
    """A shipped scenario: ``./scenarios/NAME`` or the one beside the source tree."""
    here = Path(__file__).resolve()
    for base in (Path.cwd(), *here.parents):
        p = base / "scenarios" / name
        if p.is_file():
            return p
    raise InputError(f"shipped scenario {name!r} not found (looked in ./scenarios)")


def format_summary(summary: dict[str, Any]) -> str:
    """The summary as aligned ``key: value`` lines for a terminal."""
    lines = []
    for key in (
        "scenario",
        "seed",
        "mission_completed",
        "tasks_total",
        "tasks_completed",
        "tasks_unreachable",
        "makespan_s",
        "distance_m",
        "loiter_distance_m",
        "tasks_per_uav",
        "uavs_lost",
        "min_separation_m",
        "min_obstacle_clearance_m",
        "obstacle_intrusions",
        "margin_breaches",
        "assignments",
        "assignment_ms",
        "planning_ms",
        "planning_timeouts",
        "wall_s",
    ):
        if key not in summary:
            continue
        v = summary[key]
        if isinstance(v, dict):
            v = ", ".join(
                f"{k}={_fmt(x)}" for k, x in v.items() if not (key.endswith("_ms") and k == "count")
            )
        elif isinstance(v, list):
            v = ", ".join(map(str, v)) or "none"
        lines.append(f"  {key:<26} {_fmt(v)}")
    return "\n".join(lines)


def _fmt(v: object) -> str:
    if isinstance(v, float):
        return f"{v:.4g}" if abs(v) < 1e4 else f"{v:.1f}"
    if isinstance(v, list):
        return "[" + ", ".join(map(str, v)) + "]"
    return str(v)


def simulate_and_write(
    scenario_path: Path,
    out: Path,
    seed: int | None,
    quiet: bool,
    picture: bool,
    animate: bool = False,
    web: str | None = None,
    speed: float = 1.0,
) -> dict[str, Any]:
    """Simulate and write the run directory. Progress is measured against the work: tasks
    done of the tasks known (``t_max_s`` is a limit, not a length, and is only shown
    beside the mission time). With ``web`` (HOST:PORT) the mission is flown at
    ``speed`` × real time and shown on a live map while it runs."""
    from uavfleet import api
    from uavfleet.sim import events as ev

    scenario = api.load_scenario(scenario_path)
    api.check_out_dir(out)  # an unusable --out is found before the simulation, not after
    server = feed = None
    if web is not None:
        from uavfleet.web.app import LiveServer, parse_bind
        from uavfleet.web.feed import LiveFeed

        host, port = parse_bind(web)
        feed = LiveFeed(scenario)
        server = LiveServer(feed, host, port).start()
        click.echo(f"live map at {server.url} ({speed:g}x real time)", err=True)
    try:
        tasks = [len(scenario.tasks), 0]  # total (grows with TaskAdded), completed
        with Progress(f"simulating {scenario.name}", tasks[0], "tasks", hidden=quiet) as bar:

            def observe(t: float, states: Any, events: Any) -> None:
                for e in events:
                    if e.type == ev.TASK_COMPLETED:
                        tasks[1] += 1
                    elif e.type == ev.TASK_ADDED:
                        tasks[0] += 1
                if feed is not None:
                    feed.update(t, states, events)
                bar.update(tasks[1], tasks[0], f"mission time {t:.0f} s")

            options: dict[str, Any] = {"observer": observe}
            if web is not None:
                from uavfleet.sim.clock import WallClock

                options["clock"] = WallClock(speed)
            trace = api.simulate(scenario, seed=seed, **options)
        if animate:
            from uavfleet.viz.animate import frame_times

            frames = len(frame_times(trace, 10, None, None))  # animate_mission's defaults
            with Progress("drawing the animation", frames, "frames", hidden=quiet) as abar:
                api.write_outputs(
                    trace,
                    out,
                    picture=picture,
                    animation=True,
                    animation_progress=lambda i, n: abar.update(i, n),
                )
        else:
            api.write_outputs(trace, out, picture=picture)
        if server is not None:
            import contextlib
            import threading

            with contextlib.suppress(KeyboardInterrupt):  # Ctrl-C from here on ends cleanly
                click.echo(
                    f"mission over; the live map stays at {server.url} (Ctrl-C to stop)",
                    err=True,
                )
                threading.Event().wait()
    finally:
        if server is not None:
            server.stop()
    return dict(trace.summary)


@app.command()
@click.argument("scenario", type=click.Path(dir_okay=False, path_type=Path))
@click.option(
    "--out",
    "out",
    required=True,
    type=click.Path(file_okay=False, path_type=Path),
    help="Run directory to write.",
)
@click.option(
    "--seed",
    type=click.IntRange(0, SEED_MAX),
    default=None,
    help="Random seed, 0 to 2**63 - 1 (default: the scenario's sim.seed).",
)
@click.option("--json", "as_json", is_flag=True, help="Print the summary as JSON.")
@click.option("--quiet", is_flag=True, help="No progress bar.")
@click.option("--no-picture", is_flag=True, help="Do not draw mission.png.")
@click.option("--animate", is_flag=True, help="Also write OUT/animation.gif.")
@click.option(
    "--web",
    metavar="HOST:PORT",
    help="Watch it on a live map served here (e.g. 127.0.0.1:8080), flown at --speed.",
)
@click.option(
    "--speed",
    type=click.FloatRange(min=0.0, min_open=True, max=1e6),
    default=1.0,
    show_default=True,
    help="With --web: mission seconds per wall-clock second.",
)
def run(
    scenario: Path,
    out: Path,
    seed: int | None,
    as_json: bool,
    quiet: bool,
    no_picture: bool,
    animate: bool,
    web: str | None,
    speed: float,
) -> None:
    """Simulate SCENARIO's whole mission and write OUT/trajectory.csv, events.jsonl,
    summary.json, scenario.yaml and mission.png (and animation.gif with --animate).
    With --web, watch it live in a browser while it flies at --speed."""
    summary = simulate_and_write(scenario, out, seed, quiet, not no_picture, animate, web, speed)
    if as_json:
        click.echo(json.dumps(summary, indent=2))
    else:
        click.echo(f"wrote {out}/")
        click.echo(format_summary(summary))


@app.command()
@click.option(
    "--out",
    "out",
    default=Path("out/demo"),
    show_default=True,
    type=click.Path(file_okay=False, path_type=Path),
)
@click.option("--quiet", is_flag=True, help="No progress bar.")
def demo(out: Path, quiet: bool) -> None:
    """Fly the paper's simulation scenario (3 UAVs, 10 obstacles, 10 tasks) and, with the
    jsbsim extra, three light aircraft in JSBSim (jsbsim_fixed_wing.yaml, about 10 s of
    CPU), and print their summaries."""
    import importlib.util

    path = find_shipped("paper_simulation.yaml")
    summary = simulate_and_write(path, out / "paper_simulation", None, quiet, True)
    click.echo(f"paper simulation ({path.name}) -> {out / 'paper_simulation'}/")
    click.echo(format_summary(summary))
    if importlib.util.find_spec("jsbsim") is None:
        click.echo("(the JSBSim mission needs the jsbsim extra: pip install 'uavfleet[jsbsim]')")
        return
    path = find_shipped("jsbsim_fixed_wing.yaml")
    summary = simulate_and_write(path, out / "jsbsim_fixed_wing", None, quiet, True)
    click.echo(f"JSBSim fixed-wing mission ({path.name}) -> {out / 'jsbsim_fixed_wing'}/")
    click.echo(format_summary(summary))
