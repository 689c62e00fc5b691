"""``uavfleet generate``: write a seeded random scenario that validates."""

from __future__ import annotations

import click

from uavfleet.cli.app import app
from uavfleet.cli.progress import Progress
from uavfleet.geometry import DEFAULT_MARGIN_M
from uavfleet.scenario import scenario_to_yaml, write_atomic
from uavfleet.scenario.generate import generate_scenario
from uavfleet.scenario.validate import MAX_TASKS, MAX_UAVS, SEED_MAX
from uavfleet.world import VehicleKind


@app.command()
@click.option(
    "--uavs", type=click.IntRange(1, MAX_UAVS), default=3, show_default=True, help="UAVs."
)
@click.option(
    "--tasks", type=click.IntRange(0, MAX_TASKS), default=10, show_default=True, help="Tasks."
)
@click.option(
    "--obstacles",
    type=click.IntRange(min=0),
    default=10,
    show_default=True,
    help="Known obstacles (buildings and no-fly zones).",
)
@click.option(
    "--popups", type=click.IntRange(min=0), default=0, show_default=True, help="Pop-up threats."
)
@click.option(
    "--seed",
    type=click.IntRange(0, SEED_MAX),
    default=0,
    show_default=True,
    help="Random seed (0 to 2**63 - 1).",
)
@click.option(
    "--area",
    type=(float, float, float, float),
    default=None,
    metavar="XMIN YMIN XMAX YMAX",
    help="Field bounds (m); default: sized from the counts.",
)
@click.option(
    "--margin", type=float, default=DEFAULT_MARGIN_M, show_default=True, help="Safety margin (m)."
)
@click.option(
    "--kind",
    type=click.Choice([k.value for k in VehicleKind]),
    default=VehicleKind.FIXED_WING.value,
    show_default=True,
    help="Vehicle kind of every UAV.",
)
@click.option("--speed", type=float, default=5.0, show_default=True, help="UAV speed (m/s).")
@click.option(
    "--moving-fraction",
    type=click.FloatRange(0.0, 1.0),
    default=0.25,
    show_default=True,
    help="Share of pop-ups that move.",
)
@click.option("--name", default=None, help="Scenario name (default: from the counts and seed).")
@click.option(
    "--out",
    "-o",
    type=click.Path(dir_okay=False, writable=False),
    default=None,
    help="Write the YAML here (atomically) instead of to stdout.",
)
@click.option(
    "--fair/--no-fair",
    default=True,
    show_default=True,
    help="Move pop-up appearance times, checked by simulation, so that none appears "
    "where a UAV cannot turn or brake away from it.",
)
@click.option("--quiet", is_flag=True, help="No progress (the fairness check's, on stderr).")
def generate(
    uavs: int,
    tasks: int,
    obstacles: int,
    popups: int,
    seed: int,
    area: tuple[float, float, float, float] | None,
    margin: float,
    kind: str,
    speed: float,
    moving_fraction: float,
    name: str | None,
    out: str | None,
    fair: bool,
    quiet: bool,
) -> None:
    """Generate a random scenario (YAML, schema_version 1) that always validates.

    Obstacles look like buildings (rotated rectangles, L-shapes) and no-fly zones;
    UAV starts and tasks lie in free space; pop-up threats keep a few turn radii clear of
    starts and tasks, and some move. By default each pop-up's appearance time is then
    checked by simulation (--no-fair to skip): none appears where a UAV is too close to
    turn or brake away from it (one simulation per pop-up; its progress goes to stderr).
    The same arguments give the same file.
    """
    s = generate_scenario(
        uavs,
        tasks,
        obstacles,
        popups,
        seed,
        area=area,
        margin=margin,
        moving_fraction=moving_fraction,
        kind=kind,
        speed_mps=speed,
        name=name,
    )
    if fair and s.popups:
        from uavfleet.sim.fairness import fair_popups

        label = "checking pop-ups by simulation"
        with Progress(label, len(s.popups), "pop-ups", hidden=quiet) as bar:
            s = fair_popups(s, seed=seed, progress=lambda i, n: bar.update(i, n))
    text = scenario_to_yaml(s)
    if out is None:
        click.echo(text, nl=False)
        return
    write_atomic(out, text)
    click.echo(
        f"wrote {out}: {len(s.uavs)} uavs, {len(s.tasks)} tasks, {len(s.obstacles)} obstacles, "
        f"{len(s.popups)} popups in {s.area_m}",
        err=True,
    )
