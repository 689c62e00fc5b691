"""``uavfleet animate DIR`` and ``uavfleet report DIR``: pictures of a run directory.

Both read a run directory written by ``uavfleet run`` (trajectory.csv, events.jsonl,
summary.json, scenario.yaml), show their progress on stderr while they work (frames drawn, report parts written), and exit 2 with
a one-line message when DIR is not a readable run directory.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import click

from uavfleet.cli.app import app
from uavfleet.cli.progress import Progress
from uavfleet.errors import InputError, UAVFleetError


def load_run(run_dir: Path) -> Any:
    """The trace of ``run_dir``; any unreadable content becomes an :class:`InputError`."""
    from uavfleet.sim.trace import read_run

    if not run_dir.exists():
        raise InputError(f"{run_dir}: no such run directory")
    if not run_dir.is_dir():
        raise InputError(
            f"{run_dir}: not a directory (expected a run directory from 'uavfleet run')"
        )
    try:
        return read_run(run_dir)
    except UAVFleetError:
        raise
    except (ValueError, KeyError, IndexError, TypeError, json.JSONDecodeError) as exc:
        raise InputError(f"{run_dir}: cannot read the run ({type(exc).__name__}: {exc})") from exc


def _size(text: str) -> tuple[int, int]:
    try:
        w, h = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise InputError(f"--size: expected WIDTHxHEIGHT in pixels, got {text!r}") from None
    if not (64 <= w <= 4000 and 64 <= h <= 4000):
        raise InputError(f"--size: each side must be 64..4000 px, got {text!r}")
    return (w, h)


def make_animation(
    trace: Any,
    out: Path,
    *,
    fps: int,
    duration_s: float | None,
    max_frames: int | None,
    size_px: tuple[int, int],
    trail_s: float | None,
    quiet: bool,
) -> Path:
    from uavfleet.viz.animate import animate_mission, frame_times

    total = len(frame_times(trace, fps, duration_s, max_frames))
    with Progress(f"animating {out.name}", total, "frames", hidden=quiet) as bar:

        def progress(i: int, n: int) -> None:
            bar.update(i, n)

        return animate_mission(
            trace,
            out,
            fps=fps,
            duration_s=duration_s,
            max_frames=max_frames,
            size_px=size_px,
            trail_s=trail_s,
            progress=progress,
        )


@app.command()
@click.argument("run_dir", metavar="DIR", type=click.Path(path_type=Path))
@click.option(
    "--out",
    type=click.Path(dir_okay=False, path_type=Path),
    default=None,
    help="Animation file, .gif or .mp4 (MP4 needs ffmpeg).  [default: DIR/animation.gif]",
)
@click.option(
    "--fps", type=click.IntRange(1, 60), default=10, show_default=True, help="Frames per second."
)
@click.option(
    "--duration",
    "duration_s",
    type=click.FloatRange(min=0.1),
    default=None,
    help="Length of the video (s).  [default: the mission span, at most 15 s]",
)
@click.option("--max-frames", type=click.IntRange(min=2), default=None, help="Cap on frames.")
@click.option("--size", default="800x600", show_default=True, help="Frame size WIDTHxHEIGHT (px).")
@click.option(
    "--trail",
    "trail_s",
    type=click.FloatRange(min=0.0),
    default=None,
    help="Show only the last S seconds of each track.  [default: whole track]",
)
@click.option("--quiet", is_flag=True, help="No progress bar.")
def animate(
    run_dir: Path,
    out: Path | None,
    fps: int,
    duration_s: float | None,
    max_frames: int | None,
    size: str,
    trail_s: float | None,
    quiet: bool,
) -> None:
    """Animate the mission in run directory DIR (time stamp, trails, pop-ups appearing)."""
    size_px = _size(size)
    trace = load_run(run_dir)
    target = out if out is not None else run_dir / "animation.gif"
    path = make_animation(
        trace,
        target,
        fps=fps,
        duration_s=duration_s,
        max_frames=max_frames,
        size_px=size_px,
        trail_s=trail_s,
        quiet=quiet,
    )
    click.echo(f"wrote {path}")


@app.command()
@click.argument("run_dir", metavar="DIR", type=click.Path(path_type=Path))
@click.option(
    "--out",
    type=click.Path(dir_okay=False, path_type=Path),
    default=None,
    help="Report file.  [default: DIR/report.html]",
)
@click.option(
    "--animation/--no-animation",
    default=None,
    help="--animation: also make DIR/animation.gif (when missing) and embed it; "
    "--no-animation: leave any animation out.  [default: embed DIR/animation.gif if present]",
)
@click.option("--quiet", is_flag=True, help="No progress bar.")
def report(run_dir: Path, out: Path | None, animation: bool | None, quiet: bool) -> None:
    """Write DIR/report.html: one self-contained page with the scenario, the summary, the
    mission map, snapshots, compute times, the assignment table and the event log."""
    from uavfleet.viz.report import REPORT_PARTS, write_report

    trace = load_run(run_dir)
    if animation is True and not (run_dir / "animation.gif").is_file():
        make_animation(
            trace,
            run_dir / "animation.gif",
            fps=10,
            duration_s=None,
            max_frames=None,
            size_px=(800, 600),
            trail_s=None,
            quiet=quiet,
        )
    with Progress("writing the report", REPORT_PARTS, "parts", hidden=quiet) as bar:

        def progress(label: str, i: int, n: int) -> None:
            bar.update(i, n, label)

        path = write_report(
            run_dir, trace=trace, out=out, progress=progress, embed_animation=animation is not False
        )
    click.echo(f"wrote {path}")
