"""``uavfleet validate FILE...``: check scenario files and summarise them."""

from __future__ import annotations

import click

from uavfleet.api import load_scenario
from uavfleet.cli.app import app
from uavfleet.errors import ScenarioError
from uavfleet.scenario.validate import fmt
from uavfleet.world import Scenario


def summary(s: Scenario) -> str:
    """One short paragraph: name, counts, area and margin."""
    n = {
        "uavs": len(s.uavs),
        "tasks": len(s.tasks),
        "obstacles": len(s.obstacles),
        "popups": len(s.popups),
        "events": len(s.events),
    }
    counts = ", ".join(f"{v} {k}" for k, v in n.items())
    if s.area_m is not None:
        x0, y0, x1, y1 = s.area_m
        area = f"{fmt(x1 - x0)} m x {fmt(y1 - y0)} m ([{', '.join(fmt(v) for v in s.area_m)}])"
    else:
        area = "unbounded"
    out = f"{s.name}: {counts}\n  area {area}, margin {fmt(s.margin_m)} m"
    env = environment_line(s)
    return out + (f"\n  {env}" if env else "")


def environment_line(s: Scenario) -> str:
    """The disturbances that are on, in one line (empty when the world is perfect)."""
    e = s.environment
    parts: list[str] = []
    if e.wind.enabled:
        parts.append(
            f"wind {fmt(e.wind.speed_mps)} m/s from {fmt(e.wind.from_deg)} deg"
            + (f", gusts {fmt(e.wind.gust_mps)} m/s" if e.wind.gust_mps > 0 else "")
        )
    if e.navigation.enabled:
        parts.append(
            f"navigation noise {fmt(e.navigation.position_sigma_m)} m, "
            f"{fmt(e.navigation.heading_sigma_deg)} deg"
        )
    if e.comms.enabled:
        parts.append(f"message loss {fmt(e.comms.loss)}, latency {fmt(e.comms.latency_s)} s")
    if e.detection.enabled:
        parts.append(f"detection probability {fmt(e.detection.probability)}")
    return ("environment: " + "; ".join(parts)) if parts else ""


@app.command()
@click.argument("files", nargs=-1, required=True, metavar="FILE...")
@click.option("-q", "--quiet", is_flag=True, help="Print nothing for valid files.")
def validate(files: tuple[str, ...], quiet: bool) -> None:
    """Check scenario FILEs (YAML or JSON, schema_version 1).

    A valid file gets a short summary on stdout (name, counts of UAVs, tasks,
    obstacles, pop-ups and events, area and margin, the environment's disturbances
    when any is on). An invalid one gets every
    problem on stderr, each with its field path (such as uavs[2].position) and line.
    Exit status 0 when every file is valid, 2 otherwise.
    """
    errors: list[ScenarioError] = []
    for f in files:
        try:
            s = load_scenario(f)
        except ScenarioError as exc:
            errors.append(exc)
            continue
        if not quiet:
            click.echo(f"{f}: ok\n  {summary(s)}")
    if len(errors) == 1:
        raise errors[0]
    if errors:
        for earlier in errors[:-1]:
            click.echo(earlier.report(), err=True)
        raise errors[-1]
