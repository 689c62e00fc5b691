"""``uavfleet campaign``: run a batch campaign on a dask.distributed cluster."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import click

from uavfleet.cli.app import app
from uavfleet.cli.progress import Progress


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
    envvar="UAVFLEET_SCHEDULER",
    show_envvar=True,
    help="Use an existing dask.distributed cluster (tcp://host:port) instead of a local one.",
)
@click.option(
    "--batch",
    type=click.IntRange(min=1),
    default=None,
    help="Runs per dask task (default: about four tasks per worker, at most 50 runs each).",
)
@click.option("--quiet", "-q", is_flag=True, help="No progress and no summary table.")
@click.option(
    "--report/--no-report",
    default=True,
    show_default=True,
    help="Write OUT/report.html (success rates, distributions, worst runs; needs matplotlib).",
)
@click.option(
    "--allow-failures",
    is_flag=True,
    help="Exit 0 even when some runs failed (default: exit status 1 if any run failed).",
)
def campaign(
    spec: str,
    out_dir: str,
    workers: int,
    scheduler: str | None,
    batch: int | None,
    quiet: bool,
    report: bool,
    allow_failures: bool,
) -> None:
    """Run every run of the campaign file SPEC (YAML/JSON) as one dask.distributed task.

    Each run writes OUT/<run id>/ (trajectory.csv, events.jsonl, summary.json,
    scenario.yaml); OUT/campaign.csv and OUT/campaign.json hold one row per run. A failing
    run is recorded as failed with its error (status column, and listed on stderr) and the
    others carry on; the exit status is 0 when every run ran, 1 when some failed (0 with
    --allow-failures), 2 for a bad SPEC: every scenario it flies (each entry's file or
    generator with its overrides, for each assigner) is validated before anything runs,
    and a problem is named by SPEC's field, nothing written. OUT/report.html shows, per scenario and assigner,
    the success rate with a 95 % interval, distributions and the worst runs. With
    --scheduler the workers must see OUT and the scenario files at the same paths.
    """
    from uavfleet.campaign import load_campaign, run_campaign, summary_table

    c = load_campaign(spec)
    failed = [0]
    with Progress(c.name, len(c.runs), "runs", hidden=quiet) as bar:

        def progress(done: int, total: int, row: Mapping[str, Any]) -> None:
            failed[0] += row.get("status") != "ok"
            bar.update(done, total, f"{failed[0]} failed" if failed[0] else None)

        result = run_campaign(
            c, out_dir, scheduler=scheduler, workers=workers, progress=progress, batch=batch
        )
    if not quiet:
        click.echo(summary_table(result.rows))
    for r in result.failed:
        click.echo(f"failed: {r['id']}: {r['error']}", err=True)
    written = f"{result.csv_path} and {result.json_path}"
    if report:
        from uavfleet.errors import MissingExtraError

        try:
            from uavfleet.viz.campaign_report import write_campaign_report

            written += f" and {write_campaign_report(out_dir, c.name)}"
        except MissingExtraError as exc:
            click.echo(f"no report.html: {exc}", err=True)
    click.echo(f"wrote {written}: {len(result.rows)} runs, {len(result.failed)} failed", err=True)
    if result.failed and not allow_failures:
        raise click.exceptions.Exit(1)


@app.command("campaign-report")
@click.argument("out_dir", type=click.Path(file_okay=False))
@click.option(
    "--png",
    "png",
    type=click.Path(dir_okay=False),
    default=None,
    help="Also write the robustness picture (success rate with its interval, clearance CDF).",
)
def campaign_report(out_dir: str, png: str | None) -> None:
    """Write OUT_DIR/report.html for a campaign's output directory (from campaign.csv):
    success rate with a 95 % interval, distributions of makespan, separation and obstacle
    clearance per scenario and assigner, and the worst runs linked for replay."""
    from uavfleet.viz.campaign_report import write_campaign_report, write_robustness_png

    click.echo(f"wrote {write_campaign_report(out_dir)}")
    if png is not None:
        click.echo(f"wrote {write_robustness_png(out_dir, png)}")
