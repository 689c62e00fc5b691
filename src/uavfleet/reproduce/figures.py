"""The figures ``reproduce`` draws beyond the viz layer's own: the Fig. 5 snapshot captions."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from uavfleet.reproduce.constants import PAPER
from uavfleet.sim.trace import Trace


def snapshot_caption(times: Sequence[float], paper_times: bool, trace: Trace) -> str:
    """The title of the Fig. 5 snapshot grid, saying which times were used and why."""
    name = trace.scenario.name if trace.scenario is not None else "mission"
    ts = ", ".join(f"{t:g}" for t in times)
    if paper_times:
        return f"{name}: Fig. 5 snapshots at the paper's t = {ts} s"
    paper = ", ".join(f"{t:g}" for t in PAPER["sim_snapshot_times_s"])
    span = float(trace.times[-1] - trace.times[0]) if len(trace.times) else 0.0
    return (
        f"{name}: Fig. 5 snapshots at t = {ts} s — the paper's {paper} s scaled to our "
        f"{span:g} s mission"
    )


def _caption_snapshots(
    fig: Any, times: Sequence[float], paper_times: bool, trace: Trace, fontsize: float
) -> None:
    """Title the snapshot grid and, when the times are scaled, name the paper's time in
    each panel's title."""
    fig.suptitle(snapshot_caption(times, paper_times, trace), fontsize=fontsize)
    if paper_times:
        return
    for ax, t, tp in zip(fig.axes, times, PAPER["sim_snapshot_times_s"], strict=False):
        ax.set_title(f"t = {t:g} s  (paper: {tp:g} s)", fontsize=fontsize - 1)
