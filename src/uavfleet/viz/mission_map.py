"""The mission map at a chosen time (the paper's Fig. 5), and a grid of such snapshots.

Drawn from a :class:`~uavfleet.sim.trace.Trace` only: known obstacles filled with their
inflated margins outlined; pop-ups from the moment they appear (moving ones at their
position at ``t`` with a faint swept trail); tasks numbered (done ones filled green); each
UAV's flown track up to ``t`` in its own colour and its current planned path (the latest
``PathPlanned`` of that UAV at or before ``t``) dashed; UAV markers pointing along their
heading; lost UAVs marked ×. Axes in metres (x east, y north), equal aspect.

The drawing is split into a static layer (built once) and a :class:`MissionArtist` whose
:meth:`~MissionArtist.update` moves every time-dependent artist, which lets the animation
redraw hundreds of frames without rebuilding the figure.

Why one module (about 500 lines): the single map and the snapshot grid are both drawn by
one :class:`MissionArtist` (most of the file), and the moving pop-up encounters are
annotations of its axes; what is around it only places it on figures and writes them.
"""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from uavfleet.errors import InputError
from uavfleet.sim import events as ev
from uavfleet.sim.trace import Trace
from uavfleet.viz._common import (
    LABEL_MAX_TASKS,
    LEGEND_MAX_UAVS,
    LOST_COLOUR,
    MARGIN_EDGE,
    OBSTACLE_FACE,
    POPUP_FACE,
    POPUP_TRAIL,
    TASK_DONE,
    TASK_OPEN,
    TraceView,
    fmt_time,
    heading_marker,
    new_figure,
    polygon_path,
    require_matplotlib,
    swept_polygon,
    task_label,
)

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

PAPER_SNAPSHOT_TIMES = (10.0, 60.0, 120.0, 185.0)
BREACH_COLOUR = "#ff8c00"  # margin breaches: orange triangles


def _sizes(n_uavs: int, n_tasks: int) -> dict[str, float]:
    """Marker sizes and line widths shrinking with the fleet and task counts (points)."""
    crowd = max(n_uavs / 10.0, n_tasks / 50.0, 1.0)
    scale = 1.0 / np.sqrt(crowd)
    return {
        "track_lw": max(0.6, 1.8 * scale),
        "plan_lw": max(0.5, 1.2 * scale),
        "uav_ms": max(5.0, 12.0 * scale),
        "task_ms": max(2.5, 8.0 * scale),
        "lost_ms": max(6.0, 12.0 * scale),
        "track_alpha": 1.0 if crowd <= 1.0 else 0.75,
    }


class MissionArtist:
    """The mission map on one axes: static layers now, moving layers on :meth:`update`."""

    def __init__(
        self,
        view: TraceView,
        ax: Axes,
        *,
        legend: bool = True,
        title: bool = True,
        trail_s: float | None = None,
    ) -> None:
        require_matplotlib()
        from matplotlib.lines import Line2D
        from matplotlib.patches import PathPatch

        self.view = view
        self.ax = ax
        self.trail_s = trail_s
        self._title = title
        ids = view.trace.uav_ids
        sz = _sizes(len(ids), len(view.tasks))
        self.sizes = sz
        x0, y0, x1, y1 = view.extent()
        ax.set_xlim(x0, x1)
        ax.set_ylim(y0, y1)
        ax.set_aspect("equal", adjustable="box")
        ax.set_xlabel("x (east) [m]")
        ax.set_ylabel("y (north) [m]")
        ax.grid(True, color="#e6e6e6", lw=0.5, zorder=0)
        ax.set_axisbelow(True)

        for poly in view.obstacle_shapes():
            ax.add_patch(PathPatch(polygon_path(poly), fc=OBSTACLE_FACE, ec="none", lw=0, zorder=2))
        for poly in view.margin_shapes():
            ax.add_patch(
                PathPatch(polygon_path(poly), fc="none", ec=MARGIN_EDGE, lw=0.8, ls="--", zorder=2)
            )

        self.popup_patches: list[tuple[Any, Any, Any, Any]] = []
        for pu in view.popups:
            trail = PathPatch(
                polygon_path(swept_polygon(pu, pu.appears_s)),
                fc=POPUP_TRAIL,
                ec="none",
                alpha=0.6,
                zorder=1.5,
                visible=False,
            )
            body = PathPatch(
                polygon_path(pu.shape_at(pu.appears_s)),
                fc=POPUP_FACE,
                ec="none",
                alpha=0.85,
                zorder=2.5,
                visible=False,
            )
            margin = PathPatch(
                polygon_path(pu.shape_at(pu.appears_s)),
                fc="none",
                ec=POPUP_FACE,
                lw=0.8,
                ls="--",
                zorder=2.5,
                visible=False,
            )
            ax.add_patch(trail)
            ax.add_patch(body)
            ax.add_patch(margin)
            self.popup_patches.append((pu, trail, body, margin))

        (self.tasks_open,) = ax.plot(
            [], [], ls="none", marker="o", mfc="white", mec=TASK_OPEN, ms=sz["task_ms"], zorder=4
        )
        (self.tasks_done,) = ax.plot(
            [], [], ls="none", marker="o", mfc=TASK_DONE, mec=TASK_DONE, ms=sz["task_ms"], zorder=4
        )
        self.task_labels: dict[str, Any] = {}
        if len(view.tasks) <= LABEL_MAX_TASKS:
            for i, (task, _) in enumerate(view.tasks.values()):
                self.task_labels[task.id] = ax.annotate(
                    task_label(task.id, i),
                    task.position,
                    xytext=(4, 4),
                    textcoords="offset points",
                    fontsize=8 if len(view.tasks) <= 15 else 6,
                    color=TASK_OPEN,
                    zorder=6,
                    visible=False,
                )

        self.tracks: dict[str, Any] = {}
        self.plans: dict[str, Any] = {}
        self.markers: dict[str, Any] = {}
        self.lost: dict[str, Any] = {}
        for uid in ids:
            c = view.colours[uid]
            (self.tracks[uid],) = ax.plot(
                [], [], color=c, lw=sz["track_lw"], alpha=sz["track_alpha"], zorder=3
            )
            (self.plans[uid],) = ax.plot(
                [], [], color=c, lw=sz["plan_lw"], ls=(0, (4, 3)), alpha=0.9, zorder=3
            )
            (self.markers[uid],) = ax.plot(
                [], [], ls="none", color=c, mec="black", mew=0.4, ms=sz["uav_ms"], zorder=7
            )
            (self.lost[uid],) = ax.plot(
                [],
                [],
                ls="none",
                marker="X",
                color=c,
                mec=LOST_COLOUR,
                mew=0.8,
                ms=sz["lost_ms"],
                zorder=7,
            )
        # where a UAV flew closer to an obstacle than the margin (MarginBreached events)
        self._breach_events = [
            e for e in view.trace.events if e.type == ev.MARGIN_BREACHED and "position" in e.data
        ]
        (self.breaches,) = ax.plot(
            [],
            [],
            ls="none",
            marker="^",
            mfc=BREACH_COLOUR,
            mec="black",
            mew=0.4,
            ms=sz["task_ms"],
            zorder=6.5,
        )
        if legend:
            self._legend(Line2D)
        self.title_text = ax.set_title("") if title else None

    def _legend(self, line2d: Any) -> None:
        from matplotlib.patches import Patch

        view = self.view
        handles: list[Any] = []
        ids = view.trace.uav_ids
        if len(ids) <= LEGEND_MAX_UAVS:
            handles += [line2d([], [], color=view.colours[u], lw=2, label=u) for u in ids]
        elif ids:
            first, last = ids[0], ids[-1]
            mid = ids[len(ids) // 2]
            handles.append(
                line2d([], [], color=view.colours[first], lw=2, label=f"{first} … ({len(ids)})")
            )
            handles.append(line2d([], [], color=view.colours[mid], lw=2, label=f"… {mid} …"))
            handles.append(line2d([], [], color=view.colours[last], lw=2, label=f"… {last}"))
        handles.append(line2d([], [], color="0.3", lw=1.2, ls=(0, (4, 3)), label="planned path"))
        if view.obstacle_shapes():
            handles.append(Patch(fc=OBSTACLE_FACE, label="obstacle"))
        if view.margin_shapes():
            handles.append(
                Patch(fc="none", ec=MARGIN_EDGE, ls="--", label=f"margin {view.margin_m:g} m")
            )
        if view.popups:
            handles.append(Patch(fc=POPUP_FACE, alpha=0.85, label="pop-up"))
            if view.detected:
                handles.append(
                    Patch(fc=POPUP_FACE, alpha=0.3, hatch="///", label="pop-up, not yet sensed")
                )
            if any(p.moving for p in view.popups):
                handles.append(Patch(fc=POPUP_TRAIL, alpha=0.6, label="pop-up swept"))
        if view.tasks:
            handles.append(
                line2d([], [], ls="none", marker="o", mfc="white", mec=TASK_OPEN, label="task")
            )
            handles.append(
                line2d(
                    [], [], ls="none", marker="o", mfc=TASK_DONE, mec=TASK_DONE, label="task done"
                )
            )
        if self._breach_events:
            handles.append(
                line2d(
                    [],
                    [],
                    ls="none",
                    marker="^",
                    mfc=BREACH_COLOUR,
                    mec="black",
                    label=f"margin breach ({len(self._breach_events)})",
                )
            )
        if view.lost:
            handles.append(
                line2d(
                    [], [], ls="none", marker="X", color="0.6", mec=LOST_COLOUR, label="UAV lost"
                )
            )
        self.ax.legend(
            handles=handles,
            loc="upper left",
            bbox_to_anchor=(1.01, 1.0),
            fontsize=7,
            frameon=False,
            borderaxespad=0.0,
        )

    def update(self, t_s: float) -> None:
        """Move every time-dependent artist to mission time ``t_s`` (s)."""
        view = self.view
        for pu, trail, body, margin in self.popup_patches:
            shown = pu.appears_s <= t_s
            for p in (trail, body, margin):
                p.set_visible(shown)
            if not shown:
                continue
            shape = pu.shape_at(t_s)
            body.set_path(polygon_path(shape))
            # not yet sensed by any UAV: drawn pale and hatched
            known = view.sensed(pu.id, t_s)
            body.set_alpha(0.85 if known else 0.3)
            body.set_hatch(None if known else "///")
            if view.margin_m > 0 and view.scenario is not None:
                from uavfleet.geometry import geometry_of, polygons_of

                grown = geometry_of(view.scenario).grow(shape)
                margin.set_path(polygon_path(polygons_of(grown)[0]))
            else:
                margin.set_visible(False)
            if pu.moving and t_s > pu.appears_s:
                trail.set_path(polygon_path(swept_polygon(pu, t_s)))
            else:
                trail.set_visible(False)

        hits = [e.data["position"] for e in self._breach_events if e.t_s <= t_s]
        self.breaches.set_data([p[0] for p in hits], [p[1] for p in hits])

        tasks = view.tasks_at(t_s)
        done = [t.position for _, t, d in tasks if d]
        open_ = [t.position for _, t, d in tasks if not d]
        self.tasks_open.set_data([p[0] for p in open_], [p[1] for p in open_])
        self.tasks_done.set_data([p[0] for p in done], [p[1] for p in done])
        shown_tasks = {t.id for _, t, _ in tasks}
        for tid, label in self.task_labels.items():
            label.set_visible(tid in shown_tasks)

        for uid in view.trace.uav_ids:
            xy = view.track_until(uid, t_s)
            if self.trail_s is not None and len(xy):
                k = view.index_at(t_s)
                k0 = view.index_at(t_s - self.trail_s)
                xy = xy[max(0, len(xy) - (k - k0) - 1) :]
            self.tracks[uid].set_data(xy[:, 0], xy[:, 1])
            lost = view.is_lost(uid, t_s)
            pose = None if lost else view.pose_at(uid, t_s)
            plan = None if lost else view.plan_at(uid, t_s)
            if plan is not None and plan.task is not None:
                done_t = view.completed.get(plan.task)
                if done_t is not None and done_t <= t_s:
                    plan = None  # its task is done: the plan is history, not intent
            if plan is not None and len(plan.points) >= 2:
                self.plans[uid].set_data(plan.points[:, 0], plan.points[:, 1])
            else:
                self.plans[uid].set_data([], [])
            marker = self.markers[uid]
            if pose is not None:
                marker.set_data([pose[0]], [pose[1]])
                marker.set_marker(heading_marker(pose[2]))
            else:
                marker.set_data([], [])
            last = view.last_position(uid, t_s) if lost else None
            if last is not None:
                self.lost[uid].set_data([last[0]], [last[1]])
            else:
                self.lost[uid].set_data([], [])
        if self.title_text is not None:
            name = view.scenario.name if view.scenario is not None else "mission"
            self.title_text.set_text(f"{name} — {fmt_time(t_s)}")


def _resolve_t(trace: Trace, t_s: float | None) -> float:
    if len(trace.times) == 0:
        raise InputError("trace: no samples to draw (times is empty)")
    if t_s is None:
        return float(trace.times[-1])
    return float(t_s)


def plot_mission(
    trace: Trace,
    t_s: float | None = None,
    ax: Axes | None = None,
    *,
    legend: bool = True,
    view: TraceView | None = None,
) -> Axes:
    """Draw the mission map at mission time ``t_s`` (s; the end when ``None``) on ``ax``
    (a new 1200×900 px figure when ``None``) and return the axes."""
    t = _resolve_t(trace, t_s)
    if ax is None:
        fig = new_figure((1200, 900))
        ax = fig.add_subplot(1, 1, 1)
        fig.subplots_adjust(left=0.08, right=0.80, bottom=0.08, top=0.93)
    view = view or TraceView(trace)
    artist = MissionArtist(view, ax, legend=legend)
    artist.update(t)
    draw_moving_popup_encounters(ax, view, t)
    return ax


def popup_encounters(view: TraceView, t_s: float) -> list[tuple[str, str, float, float]]:
    """``(popup id, uav, time, distance)`` of each UAV's closest approach to each moving
    pop-up between the pop-up's appearance and ``t_s`` (s), from the trace's ticks."""
    import shapely

    trace = view.trace
    out: list[tuple[str, str, float, float]] = []
    for pu in view.popups:
        if not pu.moving or pu.appears_s > t_s:
            continue
        ks = np.nonzero((trace.times >= pu.appears_s) & (trace.times <= t_s + 1e-9))[0]
        if len(ks) == 0:
            continue
        shapes = np.array([pu.shape_at(float(trace.times[k])) for k in ks], dtype=object)
        for j, uid in enumerate(trace.uav_ids):
            xy = trace.states[ks, j, :2]
            ok = np.all(np.isfinite(xy), axis=1) & trace.alive[ks, j]
            if not ok.any():
                continue
            d = shapely.distance(shapely.points(xy[ok]), shapes[ok])
            i = int(np.argmin(d))
            out.append((pu.id, uid, float(trace.times[int(ks[ok][i])]), float(d[i])))
    return out


def draw_moving_popup_encounters(ax: Axes, view: TraceView, t_s: float) -> None:
    """A still map shows a moving pop-up where it is at ``t_s``, which a track it crossed
    earlier seems to enter: also outline it where it was when each UAV came closest,
    labelled with that time and the UAVs. Only UAVs that came within sensor range (or three
    margins) of it count: a far one's closest approach says nothing."""
    from matplotlib.patches import PathPatch

    by_id = {p.id: p for p in view.popups}
    sc = view.trace.scenario
    near = max(sc.sim.sensor_range_m, 3.0 * sc.margin_m) if sc is not None else math.inf
    met: dict[tuple[str, float], list[str]] = {}
    for pid, uid, tc, d in popup_encounters(view, t_s):
        if d <= near:
            met.setdefault((pid, tc), []).append(uid)
    for (pid, tc), uids in sorted(met.items()):
        shape = by_id[pid].shape_at(tc)
        ax.add_patch(
            PathPatch(
                polygon_path(shape),
                fc="none",
                ec=POPUP_FACE,
                lw=0.9,
                ls=":",
                zorder=2.4,
                gid=f"popup-encounter:{pid}:{','.join(uids)}:{tc:.3f}",
            )
        )
        _, _, maxx, maxy = shape.bounds
        ax.annotate(
            f"{pid} @ {tc:.0f} s ({', '.join(uids)})",
            (maxx, maxy),
            fontsize=6,
            color=POPUP_FACE,
            ha="left",
            va="bottom",
            zorder=2.4,
        )


def mission_figure(
    trace: Trace, t_s: float | None = None, size_px: tuple[int, int] = (1200, 900), dpi: int = 100
) -> Figure:
    """A figure of ``size_px`` pixels holding the mission map at ``t_s`` (s)."""
    fig = new_figure(size_px, dpi)
    ax = fig.add_subplot(1, 1, 1)
    fig.subplots_adjust(left=0.08, right=0.80, bottom=0.08, top=0.93)
    plot_mission(trace, t_s, ax)
    return fig


def save_mission_png(
    trace: Trace,
    path: str | os.PathLike[str],
    t_s: float | None = None,
    size_px: tuple[int, int] = (1200, 900),
    dpi: int = 100,
) -> Path:
    """Write the mission map at ``t_s`` (s) as a PNG of exactly ``size_px`` pixels."""
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig = mission_figure(trace, t_s, size_px, dpi)
    fig.savefig(out, dpi=dpi, format="png")
    return out


def snapshot_times(trace: Trace, times: Sequence[float] = PAPER_SNAPSHOT_TIMES) -> list[float]:
    """``times`` when they all fall inside the mission, else four evenly spread times (s)."""
    if len(trace.times) == 0:
        return list(times)
    t0, t1 = float(trace.times[0]), float(trace.times[-1])
    if times and all(t0 <= t <= t1 for t in times):
        return list(times)
    return [float(t0 + f * (t1 - t0)) for f in (0.05, 1 / 3, 2 / 3, 1.0)]


def snapshots_figure(
    trace: Trace,
    times: Sequence[float] = PAPER_SNAPSHOT_TIMES,
    panel_px: tuple[int, int] = (700, 560),
    dpi: int = 100,
) -> Figure:
    """A grid of mission maps at ``times`` (s): two columns for four panels, like Fig. 5."""
    if not times:
        raise InputError("times: at least one snapshot time is needed")
    n = len(times)
    ncols = 1 if n == 1 else 2 if n in (2, 4) else 3
    nrows = -(-n // ncols)
    w, h = panel_px
    fig = new_figure((w * ncols + 160, h * nrows), dpi)
    view = TraceView(trace)
    axes = [fig.add_subplot(nrows, ncols, i + 1) for i in range(n)]
    for i, (ax, t) in enumerate(zip(axes, times, strict=True)):
        MissionArtist(view, ax, legend=(i == ncols - 1)).update(float(t))
        ax.set_title(fmt_time(float(t)), fontsize=10)
    right = 1.0 - 150.0 / (w * ncols + 160)
    fig.subplots_adjust(left=0.06, right=right, bottom=0.06, top=0.94, wspace=0.25, hspace=0.25)
    name = trace.scenario.name if trace.scenario is not None else "mission"
    fig.suptitle(f"{name}: snapshots", fontsize=12)
    return fig


def save_snapshots(
    trace: Trace,
    path: str | os.PathLike[str],
    times: Sequence[float] = PAPER_SNAPSHOT_TIMES,
    panel_px: tuple[int, int] = (700, 560),
    dpi: int = 100,
) -> Path:
    """Write a PNG grid of mission maps at ``times`` (s), the paper's Fig. 5 by default."""
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig = snapshots_figure(trace, times, panel_px, dpi)
    fig.savefig(out, dpi=dpi, format="png")
    return out
