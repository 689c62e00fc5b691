"""``watch``: a scenario's simulation or a run directory on the live map, at a chosen speed."""

from __future__ import annotations

import math
from pathlib import Path
from typing import TYPE_CHECKING

import click

from uavfleet.cli.app import app

if TYPE_CHECKING:
    from uavfleet.sim.trace import Trace


def serve_trace(trace: Trace, bind: str, speed: float, *, stay: bool = True) -> None:
    """Serve the live map of ``trace`` on ``bind`` (HOST:PORT) and replay it at ``speed``;
    with ``stay``, keep serving after the end until Ctrl-C."""
    import threading

    from uavfleet.errors import InputError
    from uavfleet.web.app import LiveServer, parse_bind
    from uavfleet.web.feed import LiveFeed
    from uavfleet.web.replay import replay

    if trace.scenario is None:
        raise InputError("the run has no scenario.yaml: the live map needs the scenario")
    host, port = parse_bind(bind)
    feed = LiveFeed(trace.scenario)
    server = LiveServer(feed, host, port).start()
    click.echo(f"live map at {server.url}  (Ctrl-C to stop)", err=True)
    try:
        replay(trace, feed, speed=speed)
        click.echo("replay finished", err=True)
        if stay:
            threading.Event().wait()
    except KeyboardInterrupt:
        pass
    finally:
        server.stop()


@app.command("watch")
@click.argument("source", type=click.Path(exists=False, path_type=Path))
@click.option(
    "--web",
    "bind",
    default="127.0.0.1:8080",
    show_default=True,
    metavar="HOST:PORT",
    help="Where to serve the page (port 0: any free port, printed).",
)
@click.option(
    "--speed",
    type=click.FloatRange(min=0.0, min_open=True),
    default=1.0,
    show_default=True,
    help="Mission seconds per wall-clock second (e.g. 10 for ten times real time).",
)
@click.option("--seed", type=click.IntRange(min=0), help="Seed when SOURCE is a scenario.")
@click.option(
    "--exit-at-end", is_flag=True, help="Stop serving when the replay ends (default: stay)."
)
def watch(source: Path, bind: str, speed: float, seed: int | None, exit_at_end: bool) -> None:
    """Show SOURCE on a live map in the browser: a run directory (replayed) or a scenario
    file (simulated first, then shown at --speed). The page draws obstacles with their
    margins, pop-ups once known, tasks open and done, each UAV's position, heading,
    planned path and track, link state, the assignment and the event log; a scenario with
    an origin is drawn in lat/lon. Everything the page needs is served by this process.

    \b
    Examples:
      uavfleet watch scenarios/paper_simulation.yaml --speed 5 --web 127.0.0.1:8080
      uavfleet watch out/popups --speed 10
    """
    from uavfleet import api

    if source.is_dir():
        trace = api.read_run(source)
    else:
        trace = api.simulate(api.load_scenario(source), seed=seed)
    serve_trace(trace, bind, speed if math.isfinite(speed) else math.inf, stay=not exit_at_end)
