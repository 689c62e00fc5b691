"""``uavfleet campaign``: run a batch campaign on a dask.distributed cluster."""

from __future__ import annotations

import sys
from collections.abc import Mapping
from typing import Any

import click

from uavfleet.cli.app import app


@app.command()
@click.argument("spec", type=click.Path(dir_okay=False))
@click.option(
    "--out", "-o", "out_dir", required=True, type=click.Path(file_okay=False), help="Output dir."
)
@click.option(
    "--workers",
    type=click.IntRange(min=1),
    default=2,
    show_default=True,
    help="Worker processes of the local cluster (ignored with --scheduler).",
)
@click.option(
    "--scheduler",
    default=None,
    metavar="ADDR",
    help="Use an existing dask.distributed cluster (tcp://host:port) instead of a local one.",
)
@click.option("--quiet", "-q", is_flag=True, help="No progress bar and no summary table.")
def campaign(spec: str, out_dir: str, workers: int, scheduler: str | None, quiet: bool) -> None:
    """Run every run of the campaign file SPEC (YAML/JSON) as one dask.distributed task.

    Each run writes OUT/<run id>/ (trajectory.csv, events.jsonl, summary.json,
    scenario.yaml); OUT/campaign.csv and OUT/campaign.json hold one row per run. A failing
    run is recorded as failed with its error (status column, and listed on stderr) and the
    others carry on; the exit status is 0 once the campaign ran, 2 for a bad SPEC. With
    --scheduler the workers must see OUT and the scenario files at the same paths.
    """
    from uavfleet.campaign import load_campaign, run_campaign, summary_table

    c = load_campaign(spec)
    bar: Any
    with click.progressbar(
        length=len(c.runs),
        label=f"{c.name}: {len(c.runs)} runs",
        file=sys.stderr,
        hidden=quiet,
    ) as bar:

        def progress(done: int, total: int, row: Mapping[str, Any]) -> None:
            bar.update(1)

        result = run_campaign(c, out_dir, scheduler=scheduler, workers=workers, progress=progress)
    if not quiet:
        click.echo(summary_table(result.rows))
    for r in result.failed:
        click.echo(f"failed: {r['id']}: {r['error']}", err=True)
    click.echo(
        f"wrote {result.csv_path} and {result.json_path}: {len(result.rows)} runs, "
        f"{len(result.failed)} failed",
        err=True,
    )
