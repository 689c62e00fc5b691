"""``uavfleet plan SCENARIO --from X,Y --to X,Y``: one shortest path among the scenario's
known obstacles (inflated by its margin), printed as vertices (m) and length (m).

Exit status: 0 with a result (the status says exact, no_path or timeout), 2 for bad input
(an unreadable scenario, a malformed point, an endpoint inside an inflated obstacle).
"""

from __future__ import annotations

import json
import math

import click

from uavfleet import api
from uavfleet.cli.app import app
from uavfleet.errors import InputError
from uavfleet.planning import PLANNERS, PlanStatus
from uavfleet.world import Point


def parse_point(text: str, option: str) -> Point:
    """``"X,Y"`` (m) as a point; :class:`InputError` naming ``option`` otherwise."""
    parts = text.split(",")
    try:
        if len(parts) != 2:
            raise ValueError
        x, y = float(parts[0]), float(parts[1])
    except ValueError:
        msg = f"{option}: expected X,Y in metres (such as 10,-5.5), got {text!r}"
        raise InputError(msg) from None
    if not (math.isfinite(x) and math.isfinite(y)):
        raise InputError(f"{option}: coordinates must be finite, got {text!r}")
    return (x, y)


def _fmt(v: float) -> str:
    return f"{v:.3f}".rstrip("0").rstrip(".") if math.isfinite(v) else "inf"


@app.command("plan")
@click.argument("scenario", metavar="SCENARIO")
@click.option("--from", "start", required=True, metavar="X,Y", help="Start point (m).")
@click.option("--to", "goal", required=True, metavar="X,Y", help="Goal point (m).")
@click.option("--json", "as_json", is_flag=True, help="Print one JSON object instead.")
@click.option(
    "--algorithm",
    default=None,
    metavar="NAME",
    help="Planner (default: the scenario's planning.algorithm, normally intersection).",
)
def plan(scenario: str, start: str, goal: str, as_json: bool, algorithm: str | None) -> None:
    """Shortest admissible path from --from to --to among the obstacles of SCENARIO.

    Coordinates are metres in the scenario's local east-north frame. The path keeps the
    scenario's margin from every known obstacle (pop-ups are ignored).
    """
    a = parse_point(start, "--from")
    b = parse_point(goal, "--to")
    s = api.load_scenario(scenario)
    if algorithm is not None and algorithm not in PLANNERS:
        PLANNERS.get(algorithm)  # raises with the known names
    r = api.plan_path(s, a, b, algorithm)
    if r.status is PlanStatus.INVALID_START:
        raise InputError(f"--from: {start} lies inside an obstacle or its {s.margin_m} m margin")
    if r.status is PlanStatus.INVALID_GOAL:
        raise InputError(f"--to: {goal} lies inside an obstacle or its {s.margin_m} m margin")
    if as_json:
        out = {
            "status": r.status.value,
            "length_m": r.length if math.isfinite(r.length) else None,
            "path": [list(p) for p in r.path],
            "algorithm": algorithm or s.planning.algorithm,
            "elapsed_s": r.elapsed_s,
        }
        click.echo(json.dumps(out))
        return
    click.echo(f"status: {r.status.value}")
    click.echo(f"length: {_fmt(r.length)} m")
    for x, y in r.path:
        click.echo(f"  {_fmt(x)}, {_fmt(y)}")
