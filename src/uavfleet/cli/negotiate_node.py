"""``uavfleet negotiate-node``: one UAV's negotiation as its own process (experimental)."""

from __future__ import annotations

import json

import click

from uavfleet.cli.app import app


@click.command("negotiate-node")
@click.option("--id", "uav", required=True, help="This UAV's id.")
@click.option(
    "--costs",
    "costs_path",
    required=True,
    type=click.Path(dir_okay=False),
    help='JSON object {task: cost} of this UAV only (null or "inf": infeasible).',
)
@click.option(
    "--peers",
    multiple=True,
    help="Peers as ID=tcp/HOST:PORT, comma-separated or repeated (none: negotiate alone).",
)
@click.option("--listen", required=True, help="This node's endpoint, e.g. tcp/127.0.0.1:7447.")
@click.option("--session", default="default", show_default=True, help="Negotiation name.")
@click.option("--round-timeout", default=2.0, show_default=True, help="Seconds per round.")
@click.option("--startup-timeout", default=10.0, show_default=True, help="Seconds for hello.")
@click.option(
    "--decision-timeout",
    default=30.0,
    show_default=True,
    help="Seconds a node left without a quorum waits for the group's decision.",
)
@click.option(
    "--quorum",
    type=int,
    default=None,
    help="Smallest view [default: a majority of the fleet].",
)
@click.option("--trace", is_flag=True, help="One JSON line per stage on stderr.")
@click.option("--out", type=click.Path(dir_okay=False), help="Write the JSON result here too.")
def negotiate_node(
    uav: str,
    costs_path: str,
    peers: tuple[str, ...],
    listen: str,
    session: str,
    round_timeout: float,
    startup_timeout: float,
    decision_timeout: float,
    quorum: int | None,
    trace: bool,
    out: str | None,
) -> None:
    """Negotiate this UAV's task with its peers over the bus (paper §3); prints JSON."""
    from uavfleet.distributed.negotiation_node import (
        NodeConfig,
        load_costs,
        parse_peers,
        run_node,
    )

    cfg = NodeConfig(
        uav=uav,
        costs=load_costs(costs_path),
        peers=parse_peers(peers),
        listen=listen,
        session=session,
        round_timeout_s=round_timeout,
        startup_timeout_s=startup_timeout,
        decision_timeout_s=decision_timeout,
        quorum=quorum,
        trace=trace,
    )
    text = json.dumps(run_node(cfg).to_json(), sort_keys=True)
    if out is not None:
        from uavfleet.io.files import atomic_write_text

        atomic_write_text(out, text + "\n")
    click.echo(text)


app.add_command(negotiate_node)
