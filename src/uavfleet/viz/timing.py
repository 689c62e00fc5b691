"""Compute time against mission time, like the paper's Fig. 6.

Top panel: each assignment's measured compute time (``AssignmentHeld.compute_ms``, ms)
at its mission time (s), drawn as a peak, with the events that triggered work marked by
vertical lines (task completed, pop-up appeared or detected, UAV lost, task added).
Bottom panel: the planning time of every (re)plan (``PathPlanned.compute_ms``, ms) in the
planning UAV's colour; failed plans (status other than exact/approximate) marked ×.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import TYPE_CHECKING, Any

from uavfleet.sim import events as ev
from uavfleet.sim.trace import Trace
from uavfleet.viz._common import LEGEND_MAX_UAVS, TraceView, new_figure

if TYPE_CHECKING:
    from matplotlib.figure import Figure

ASSIGNMENT_COLOUR = "#1f77b4"
EVENT_STYLES: dict[str, tuple[str, str, str]] = {
    # type: (colour, line style, legend label)
    ev.TASK_COMPLETED: ("#2ca02c", ":", "task completed"),
    ev.OBSTACLE_APPEARED: ("#d62728", "--", "pop-up appeared"),
    ev.OBSTACLE_DETECTED: ("#ff7f0e", "--", "pop-up detected"),
    ev.UAV_LOST: ("#000000", "-", "UAV lost"),
    ev.TASK_ADDED: ("#9467bd", "-.", "task added"),
}
OK_STATUSES = {"exact", "approximate", "ok", "EXACT", "APPROXIMATE"}


def _ms(v: Any) -> float | None:
    try:
        return None if v is None else float(v)
    except (TypeError, ValueError):
        return None


def timing_figure(trace: Trace, size_px: tuple[int, int] = (1200, 800), dpi: int = 100) -> Figure:
    """The two-panel timing chart of ``trace`` on a figure of ``size_px`` pixels."""
    view = TraceView(trace)
    fig = new_figure(size_px, dpi)
    ax_n, ax_p = fig.subplots(2, 1, sharex=True)
    fig.subplots_adjust(left=0.08, right=0.80, bottom=0.08, top=0.93, hspace=0.12)

    negs = [(e.t_s, _ms(e.data.get("compute_ms"))) for e in trace.events_of(ev.ASSIGNMENT_HELD)]
    negs_ok = [(t, m) for t, m in negs if m is not None]
    if negs_ok:
        ts = [t for t, _ in negs_ok]
        ms = [m for _, m in negs_ok]
        ax_n.vlines(ts, 0.0, ms, color=ASSIGNMENT_COLOUR, lw=1.2, zorder=3)
        ax_n.plot(
            ts,
            ms,
            ls="none",
            marker="o",
            color=ASSIGNMENT_COLOUR,
            ms=5 if len(ms) <= 100 else 2.5,
            zorder=4,
        )
        k = max(range(len(ms)), key=lambda i: ms[i])
        right_half = len(trace.times) > 0 and ts[k] > 0.5 * float(trace.times[-1])
        ax_n.annotate(
            f"max {ms[k]:.3g} ms at t = {ts[k]:.1f} s",
            (ts[k], ms[k]),
            xytext=(-6 if right_half else 6, 4),
            textcoords="offset points",
            ha="right" if right_half else "left",
            fontsize=8,
        )
        ax_n.set_ylim(0.0, max(ms) * 1.18)
    else:
        ax_n.text(0.5, 0.5, "no assignments", transform=ax_n.transAxes, ha="center")
    ax_n.set_ylabel("assignment compute [ms]")
    name = trace.scenario.name if trace.scenario is not None else "mission"
    ax_n.set_title(f"{name}: compute time against mission time ({len(negs)} assignments)")

    from matplotlib.lines import Line2D

    handles: list[Any] = [
        Line2D([], [], color=ASSIGNMENT_COLOUR, marker="o", lw=1.2, label="assignment")
    ]
    for etype, (colour, ls, label) in EVENT_STYLES.items():
        times = sorted({e.t_s for e in trace.events_of(etype)})
        if not times:
            continue
        alpha = 0.8 if len(times) <= 50 else 0.35
        lw = 1.0 if len(times) <= 50 else 0.5
        for ax in (ax_n, ax_p):
            ax.vlines(
                times,
                0,
                1,
                transform=ax.get_xaxis_transform(),
                colors=colour,
                linestyles=ls,
                lw=lw,
                alpha=alpha,
                zorder=1,
            )
        handles.append(Line2D([], [], color=colour, ls=ls, lw=1.0, label=f"{label} ({len(times)})"))
    ax_n.legend(handles=handles, loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8)

    plans = list(trace.events_of(ev.PATH_PLANNED))
    by_uav: dict[str, list[tuple[float, float, bool]]] = {}
    for e in plans:
        m = _ms(e.data.get("compute_ms"))
        if m is None:
            continue
        ok = str(e.data.get("status", "exact")) in OK_STATUSES
        by_uav.setdefault(str(e.data.get("uav")), []).append((e.t_s, m, ok))
    p_handles: list[Any] = []
    pms = 4.0 if len(plans) <= 200 else 2.0
    for uid in trace.uav_ids:
        pts = by_uav.get(uid, [])
        if not pts:
            continue
        c = view.colours[uid]
        good = [(t, m) for t, m, ok in pts if ok]
        bad = [(t, m) for t, m, ok in pts if not ok]
        if good:
            ax_p.plot(*zip(*good, strict=True), ls="none", marker="o", ms=pms, color=c, zorder=3)
        if bad:
            ax_p.plot(*zip(*bad, strict=True), ls="none", marker="x", ms=6, color=c, zorder=3)
        if len(trace.uav_ids) <= LEGEND_MAX_UAVS:
            p_handles.append(Line2D([], [], ls="none", marker="o", color=c, label=uid))
    if not by_uav:
        ax_p.text(0.5, 0.5, "no plans recorded", transform=ax_p.transAxes, ha="center")
    else:
        vals = [m for pts in by_uav.values() for _, m, _ in pts]
        top, low = max(vals), min(vals)
        if low > 0 and top / low > 30:
            # plans span orders of magnitude (a cold first plan, cached replans): log scale
            ax_p.set_yscale("log")
            ax_p.set_ylim(low / 1.5, top * 1.5)
        else:
            ax_p.set_ylim(0.0, top * 1.15 if top > 0 else 1.0)
    if len(trace.uav_ids) > LEGEND_MAX_UAVS:
        p_handles.append(
            Line2D([], [], ls="none", marker="o", color="0.4", label="plan (colour = UAV)")
        )
    p_handles.append(Line2D([], [], ls="none", marker="x", color="0.4", label="no path / timeout"))
    ax_p.legend(handles=p_handles, loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8)
    ax_p.set_ylabel("planning compute per plan [ms]")
    ax_p.set_xlabel("mission time [s]")
    ax_p.set_title(f"{len(plans)} plans", fontsize=9)
    if len(trace.times):
        t0, t1 = float(trace.times[0]), float(trace.times[-1])
        pad = 0.02 * max(t1 - t0, 1.0)
        ax_p.set_xlim(t0 - pad, t1 + pad)
    for ax in (ax_n, ax_p):
        ax.grid(True, color="#e6e6e6", lw=0.5)
        ax.set_axisbelow(True)
    return fig


def save_timing_png(
    trace: Trace,
    path: str | os.PathLike[str],
    size_px: tuple[int, int] = (1200, 800),
    dpi: int = 100,
) -> Path:
    """Write the timing chart as a PNG of exactly ``size_px`` pixels."""
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    timing_figure(trace, size_px, dpi).savefig(out, dpi=dpi, format="png")
    return out
