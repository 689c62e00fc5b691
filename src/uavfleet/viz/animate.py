"""An animation of a whole mission: GIF through pillow, MP4 where ffmpeg is installed.

Each frame is the mission map (:class:`~uavfleet.viz.mission_map.MissionArtist`) at one
mission time, with a time stamp, the flown trails, pop-ups appearing when they do, and a
ticker naming the latest events. The mission's time span is squeezed into
``duration_s`` seconds of video at ``fps`` frames per second: frames are sampled evenly in
mission time (the trace's ticks are subsampled, never interpolated past the data).
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from uavfleet.errors import InputError
from uavfleet.sim import events as ev
from uavfleet.sim.trace import Trace
from uavfleet.viz._common import TraceView, fmt_time, new_figure, require_matplotlib
from uavfleet.viz.mission_map import MissionArtist

Progress = Callable[[int, int], None]
FORMATS = (".gif", ".mp4")
DEFAULT_MAX_DURATION_S = 15.0

_TICKER: dict[str, Callable[[Mapping[str, Any]], str]] = {
    ev.TASK_COMPLETED: lambda d: f"{d.get('uav')} completed {d.get('task')}",
    ev.OBSTACLE_APPEARED: lambda d: f"pop-up {d.get('obstacle')} appeared",
    ev.OBSTACLE_DETECTED: lambda d: f"{d.get('uav')} detected {d.get('obstacle')}",
    ev.UAV_LOST: lambda d: f"{d.get('uav')} lost",
    ev.TASK_ADDED: lambda d: f"task {d.get('task')} added",
    ev.TASK_UNREACHABLE: lambda d: f"task {d.get('task')} unreachable",
    ev.MISSION_COMPLETED: lambda d: "mission completed",
}


def ffmpeg_available() -> bool:
    """Whether matplotlib finds an ffmpeg executable (needed for MP4)."""
    require_matplotlib()
    from matplotlib import animation

    return bool(animation.writers.is_available("ffmpeg"))


def frame_times(
    trace: Trace,
    fps: float = 10.0,
    duration_s: float | None = None,
    max_frames: int | None = None,
) -> npt.NDArray[np.float64]:
    """Mission times (s) of the frames: evenly spaced from the first to the last tick.

    ``duration_s`` (video seconds) defaults to the mission span capped at 15 s; the count
    is ``fps * duration_s`` (at least 2, at most ``max_frames`` and the number of ticks)."""
    if fps <= 0 or not math.isfinite(fps):
        raise InputError(f"fps: must be a positive number, got {fps}")
    if duration_s is not None and (duration_s <= 0 or not math.isfinite(duration_s)):
        raise InputError(f"duration_s: must be a positive number of seconds, got {duration_s}")
    if len(trace.times) == 0:
        raise InputError("trace: no samples to animate (times is empty)")
    t0, t1 = float(trace.times[0]), float(trace.times[-1])
    span = t1 - t0
    dur = duration_s if duration_s is not None else min(max(span, 1.0), DEFAULT_MAX_DURATION_S)
    n = max(2, round(fps * dur))
    n = min(n, max(2, len(trace.times)))
    if max_frames is not None:
        n = max(2, min(n, max_frames))
    return np.linspace(t0, t1, n)


class MissionFrames:
    """One figure redrawn frame after frame: the mission map, a time stamp and a ticker."""

    def __init__(
        self,
        trace: Trace,
        size_px: tuple[int, int] = (800, 600),
        dpi: int = 100,
        *,
        trail_s: float | None = None,
    ) -> None:
        view = TraceView(trace)
        self.fig = new_figure(size_px, dpi)
        self.ax = self.fig.add_subplot(1, 1, 1)
        self.fig.subplots_adjust(left=0.09, right=0.78, bottom=0.09, top=0.92)
        self.artist = MissionArtist(view, self.ax, trail_s=trail_s)
        self.stamp = self.ax.text(
            0.01,
            0.99,
            "",
            transform=self.ax.transAxes,
            ha="left",
            va="top",
            fontsize=11,
            family="monospace",
            bbox={"fc": "white", "ec": "0.5", "alpha": 0.85, "pad": 2},
            zorder=10,
        )
        self.ticker = self.fig.text(0.78, 0.04, "", ha="left", va="bottom", fontsize=7, color="0.2")
        self.tick_events = [e for e in trace.events if e.type in _TICKER]
        self.window = max(1.0, (view.t_end - view.t0) / 20.0)

    def update(self, t_s: float) -> None:
        """Move the picture to mission time ``t_s`` (s)."""
        self.artist.update(t_s)
        self.stamp.set_text(fmt_time(t_s))
        recent = [e for e in self.tick_events if t_s - self.window < e.t_s <= t_s][-4:]
        self.ticker.set_text(
            "\n".join(f"{e.t_s:6.1f} s  {_TICKER[e.type](e.data)}" for e in recent)
        )


def animate_mission(
    trace: Trace,
    path: str | os.PathLike[str],
    *,
    fps: int = 10,
    duration_s: float | None = None,
    max_frames: int | None = None,
    size_px: tuple[int, int] = (800, 600),
    dpi: int = 100,
    trail_s: float | None = None,
    progress: Progress | None = None,
) -> Path:
    """Write an animation of ``trace`` to ``path`` (``.gif`` or ``.mp4``) and return it.

    ``trail_s`` keeps only the last seconds of each track (``None``: the whole track).
    ``progress(done, total)`` is called after every frame."""
    out = Path(path)
    suffix = out.suffix.lower()
    if suffix not in FORMATS:
        raise InputError(f"out: unsupported animation format {out.suffix!r} (use .gif or .mp4)")
    times = frame_times(trace, fps, duration_s, max_frames)
    require_matplotlib()
    from matplotlib import animation

    if suffix == ".mp4":
        if not animation.writers.is_available("ffmpeg"):
            raise InputError(
                "out: MP4 needs the ffmpeg program on PATH (not found); write a .gif instead"
            )
        writer: animation.AbstractMovieWriter = animation.FFMpegWriter(fps=fps, codec="h264")
    else:
        writer = animation.PillowWriter(fps=fps)
    out.parent.mkdir(parents=True, exist_ok=True)

    frames = MissionFrames(trace, size_px, dpi, trail_s=trail_s)
    fig = frames.fig
    total = len(times)
    tmp = out.with_name(f".{out.name}.partial{out.suffix}")
    try:
        with writer.saving(fig, str(tmp), dpi):
            for i, t in enumerate(times):
                frames.update(float(t))
                writer.grab_frame()
                if progress is not None:
                    progress(i + 1, total)
        os.replace(tmp, out)
    finally:
        tmp.unlink(missing_ok=True)
    return out


def save_frame_png(
    trace: Trace,
    path: str | os.PathLike[str],
    t_s: float | None = None,
    *,
    size_px: tuple[int, int] = (800, 600),
    dpi: int = 100,
    trail_s: float | None = None,
) -> Path:
    """Write the single animation frame at mission time ``t_s`` (s; the end when ``None``) as
    a PNG of exactly ``size_px`` pixels: the same picture as that frame of
    :func:`animate_mission` (time stamp, trails, event ticker)."""
    if len(trace.times) == 0:
        raise InputError("trace: no samples to draw (times is empty)")
    t = float(trace.times[-1]) if t_s is None else float(t_s)
    if not math.isfinite(t):
        raise InputError(f"t_s: must be a finite mission time in seconds, got {t_s}")
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    frames = MissionFrames(trace, size_px, dpi, trail_s=trail_s)
    frames.update(t)
    frames.fig.savefig(out, dpi=dpi, format="png")
    return out
