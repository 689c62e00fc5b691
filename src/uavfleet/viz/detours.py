"""Pop-up detours, like the paper's Fig. 10: where each pop-up was sensed and what it cost.

:func:`popup_detours` reads a trace and returns one :class:`PopUpDetour` per pop-up of the
scenario: when and by whom it was detected (``ObstacleDetected``), the replans that followed
(``PathPlanned`` with ``reason == "popup"`` at the detection time) with the length each added
over the rest of the path it replaced, the closest any UAV came to the pop-up's raw polygon
(at its position at each tick, so a moving pop-up is followed) and the intrusions into it
(``ObstacleIntrusion``). Distances are metres in the local east-north frame, times mission
seconds.

:func:`detour_figure` draws the mission map at the end with, on top, a star where each
pop-up was detected (in the detecting UAV's colour, a dotted line to the pop-up), the path
each replan abandoned (grey, dashed) and the one that replaced it (the UAV's colour, dotted),
and, for a moving pop-up, its outline at the moment it was detected.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt
import shapely
from shapely.geometry import LineString, Point, Polygon

from uavfleet.errors import InputError
from uavfleet.sim import events as ev
from uavfleet.sim.trace import Trace, TraceEvent
from uavfleet.viz._common import POPUP_FACE, TraceView, new_figure, polygon_path
from uavfleet.viz.mission_map import MissionArtist

if TYPE_CHECKING:
    from matplotlib.figure import Figure

ABANDONED_COLOUR = "#8c8c8c"


@dataclass(frozen=True)
class Replan:
    """One replan caused by a pop-up: the UAV, when (s), the new path (m) and its length (m),
    the rest of the path it replaced (m) and its length from the same position (m)."""

    uav: str
    t_s: float
    path: tuple[tuple[float, float], ...]
    length_m: float
    abandoned: tuple[tuple[float, float], ...]
    abandoned_m: float

    @property
    def detour_m(self) -> float:
        """Extra length flown because of the pop-up (m): new path minus the rest of the old."""
        return self.length_m - self.abandoned_m


@dataclass(frozen=True)
class PopUpDetour:
    """What one pop-up did to the mission (see the module doc)."""

    popup: str
    appears_s: float
    moving: bool
    detected_s: float | None
    detected_by: str | None
    detector_position: tuple[float, float] | None
    distance_at_detection_m: float | None
    replans: tuple[Replan, ...]
    min_clearance_m: float | None
    closest_uav: str | None
    intrusions: int

    @property
    def handled_by(self) -> str:
        """How the fleet reacted: a replan, the avoidance layer (moving), or nothing needed."""
        if self.detected_s is None:
            return "never sensed"
        if self.replans:
            n = len(self.replans)
            return f"replan ({n} UAV{'s' if n != 1 else ''})"
        if self.moving:
            return "avoidance layer (moving)"
        return "no replan: paths already clear"


def _remaining(
    path: npt.NDArray[np.float64], pos: tuple[float, float]
) -> tuple[tuple[tuple[float, float], ...], float]:
    """The rest of polyline ``path`` seen from ``pos`` (m): from ``pos`` to its nearest point
    on the path, then along the path to its end; and that length (m)."""
    if len(path) == 0:
        return ((pos,), 0.0)
    if len(path) == 1:
        end = (float(path[0, 0]), float(path[0, 1]))
        return ((pos, end), math.dist(pos, end))
    line = LineString(path)
    p = Point(pos)
    s = float(line.project(p))
    foot = line.interpolate(s)
    cum = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(path, axis=0).T))])
    after = [(float(x), float(y)) for (x, y), c in zip(path, cum, strict=True) if c > s + 1e-9]
    pts = (pos, (float(foot.x), float(foot.y)), *after)
    return (pts, float(p.distance(foot)) + float(line.length) - s)


def _min_clearance(trace: Trace, view: TraceView, pid: str) -> tuple[float | None, str | None]:
    """Closest approach (m) of any UAV to pop-up ``pid`` from its appearance on, and who."""
    pu = next((p for p in view.popups if p.id == pid), None)
    if pu is None or len(trace.times) == 0:
        return (None, None)
    poly0 = Polygon(pu.polygon_at(pu.appears_s))
    keep = trace.times >= pu.appears_s - 1e-9
    dt = np.maximum(0.0, trace.times[keep] - pu.appears_s)
    shift = np.outer(dt, np.asarray(pu.velocity_mps, dtype=float))
    best: tuple[float | None, str | None] = (None, None)
    for j, uid in enumerate(trace.uav_ids):
        xy = trace.states[keep, j, :2] - shift  # into the pop-up's frame at appears_s
        xy = xy[np.isfinite(xy).all(axis=1)]
        if len(xy) == 0:
            continue
        d = float(np.min(shapely.distance(shapely.points(xy), poly0)))
        if best[0] is None or d < best[0]:
            best = (d, uid)
    return best


def popup_detours(trace: Trace) -> list[PopUpDetour]:
    """One :class:`PopUpDetour` per pop-up of the trace, in the scenario's order."""
    view = TraceView(trace)
    detected: dict[str, TraceEvent] = {}
    for e in trace.events_of(ev.OBSTACLE_DETECTED):
        detected.setdefault(str(e.data.get("obstacle")), e)
    intrusions: dict[str, int] = {}
    for e in trace.events_of(ev.OBSTACLE_INTRUSION):
        oid = str(e.data.get("obstacle"))
        intrusions[oid] = intrusions.get(oid, 0) + 1
    # Replans follow their detection in the same instant; pair them by event order.
    replans: dict[str, list[Replan]] = {}
    last_plan: dict[str, npt.NDArray[np.float64]] = {}
    current: str | None = None
    current_t = -math.inf
    for e in trace.events:
        d = e.data
        if e.type == ev.OBSTACLE_DETECTED:
            current = str(d.get("obstacle"))
            current_t = e.t_s
        elif e.type == ev.PATH_PLANNED:
            uav = str(d.get("uav"))
            pts = np.asarray(d.get("path") or [], dtype=float).reshape(-1, 2)
            if (
                d.get("reason") == "popup"
                and current is not None
                and abs(e.t_s - current_t) < 1e-9
                and len(pts)
            ):
                start = (float(pts[0, 0]), float(pts[0, 1]))
                old = last_plan.get(uav, np.zeros((0, 2)))
                abandoned, abandoned_m = _remaining(old, start)
                length = d.get("length_m")
                new_m = (
                    float(length)
                    if length is not None
                    else float(np.sum(np.hypot(*np.diff(pts, axis=0).T)))
                )
                replans.setdefault(current, []).append(
                    Replan(
                        uav,
                        e.t_s,
                        tuple((float(x), float(y)) for x, y in pts),
                        new_m,
                        abandoned,
                        abandoned_m,
                    )
                )
            last_plan[uav] = pts
        elif e.t_s > current_t + 1e-9:
            current = None
    out: list[PopUpDetour] = []
    for pu in view.popups:
        de = detected.get(pu.id)
        det_s = de.t_s if de is not None else None
        by = None if de is None or de.data.get("uav") is None else str(de.data.get("uav"))
        pos: tuple[float, float] | None = None
        dist: float | None = None
        if de is not None and by is not None and by in trace.uav_ids:
            k = trace.at(de.t_s)
            x, y = trace.states[k, trace.uav_ids.index(by), :2]
            if math.isfinite(x) and math.isfinite(y):
                pos = (float(x), float(y))
                dist = float(pu.shape_at(de.t_s).distance(Point(pos)))
        clear, who = _min_clearance(trace, view, pu.id)
        out.append(
            PopUpDetour(
                popup=pu.id,
                appears_s=float(pu.appears_s),
                moving=pu.moving,
                detected_s=det_s,
                detected_by=by,
                detector_position=pos,
                distance_at_detection_m=dist,
                replans=tuple(replans.get(pu.id, [])),
                min_clearance_m=clear,
                closest_uav=who,
                intrusions=intrusions.get(pu.id, 0),
            )
        )
    return out


LABEL_PX = (125.0, 28.0)  # a detection label's box, about (width, height) in pixels


def _label_direction(
    ax: Any,
    at: tuple[float, float],
    away_from: tuple[float, float],
    blockers: list[Polygon],
    placed: list[Polygon],
) -> tuple[float, float]:
    """A unit direction (screen axes) to put a label beside point ``at`` (m): of eight
    compass directions, the one closest to pointing away from ``away_from`` whose label box
    covers no blocker and no earlier label (or the least covering one). The chosen box is
    appended to ``placed``."""
    to_px = ax.transData.transform
    to_data = ax.transData.inverted().transform
    x0, y0 = to_px(at)
    ax_, ay_ = to_px(away_from)
    away = math.atan2(y0 - ay_, x0 - ax_)
    w, h = LABEL_PX
    best: tuple[float, float, tuple[float, float], Polygon] | None = None
    for k in range(8):
        ang = k * math.pi / 4
        ux, uy = math.cos(ang), math.sin(ang)
        ox, oy = x0 + 19 * ux, y0 + 19 * uy  # 14 pt offset is about 19 px at 100 dpi
        bx0 = ox if ux >= -1e-9 else ox - w
        by0 = oy if uy >= -1e-9 else oy - h
        corners = [to_data(c) for c in ((bx0, by0), (bx0 + w, by0), (bx0 + w, by0 + h))]
        corners.append(to_data((bx0, by0 + h)))
        box = Polygon([(float(cx), float(cy)) for cx, cy in corners])
        cover = sum(box.intersection(b).area for b in [*blockers, *placed]) / max(box.area, 1e-12)
        turn = abs(math.remainder(ang - away, 2 * math.pi))
        key = (cover > 1e-3, cover, turn)
        if best is None or key < (best[0] > 1e-3, best[0], best[1]):
            best = (cover, turn, (ux, uy), box)
    assert best is not None
    placed.append(best[3])
    return best[2]


def detour_figure(trace: Trace, size_px: tuple[int, int] = (1200, 900), dpi: int = 100) -> Figure:
    """The mission map at the end with the pop-up detections and detours drawn over it."""
    if len(trace.times) == 0:
        raise InputError("trace: no samples to draw (times is empty)")
    from matplotlib.lines import Line2D
    from matplotlib.patches import PathPatch

    view = TraceView(trace)
    fig = new_figure(size_px, dpi)
    ax = fig.add_subplot(1, 1, 1)
    fig.subplots_adjust(left=0.08, right=0.78, bottom=0.08, top=0.93)
    t_end = float(trace.times[-1])
    artist = MissionArtist(view, ax, legend=True)
    artist.update(t_end)
    detours = popup_detours(trace)
    by_id = {p.id: p for p in view.popups}
    n_det = sum(1 for d in detours if d.detected_s is not None)
    n_rep = sum(len(d.replans) for d in detours)
    # what a detection label must not cover: obstacles and pop-ups (m), and earlier labels
    blockers = [*view.obstacle_shapes()]
    blockers += [p.shape_at(t_end) for p in view.popups if p.appears_s <= t_end]
    blockers += [
        p.shape_at(d.detected_s)
        for d in detours
        for p in view.popups
        if p.id == d.popup and d.detected_s is not None
    ]
    placed: list[Polygon] = []
    for d in detours:
        for r in d.replans:
            c = view.colours.get(r.uav, "0.3")
            ab = np.asarray(r.abandoned, dtype=float)
            ax.plot(ab[:, 0], ab[:, 1], color=ABANDONED_COLOUR, lw=1.4, ls=(0, (5, 3)), zorder=3.2)
            new = np.asarray(r.path, dtype=float)
            ax.plot(new[:, 0], new[:, 1], color=c, lw=1.6, ls=(0, (1, 1.5)), zorder=3.4)
        if d.detected_s is None or d.detector_position is None:
            continue
        pu = by_id[d.popup]
        shape = pu.shape_at(d.detected_s)
        if d.moving:
            ax.add_patch(
                PathPatch(polygon_path(shape), fc="none", ec=POPUP_FACE, lw=1.2, ls=":", zorder=2.6)
            )
        near = shapely.ops.nearest_points(Point(d.detector_position), shape)[1]
        px, py = d.detector_position
        c = view.colours.get(d.detected_by or "", "0.3")
        ax.plot([px, near.x], [py, near.y], color=c, lw=0.9, ls=":", zorder=3.5)
        ax.plot([px], [py], ls="none", marker="*", ms=15, color=c, mec="black", mew=0.6, zorder=8)
        ux, uy = _label_direction(ax, (px, py), (near.x, near.y), blockers, placed)
        ax.annotate(
            f"{d.popup} sensed by {d.detected_by}\nat t = {d.detected_s:.1f} s",
            (px, py),
            xytext=(14 * ux, 14 * uy),
            textcoords="offset points",
            ha="left" if ux >= 0 else "right",
            va="bottom" if uy >= 0 else "top",
            fontsize=7.5,
            zorder=9,
            bbox={"fc": "white", "ec": "0.6", "alpha": 0.85, "pad": 1.5, "lw": 0.5},
        )
    for pu in view.popups:
        if pu.appears_s > t_end:
            continue
        c = pu.shape_at(t_end).representative_point()
        ax.text(
            c.x,
            c.y,
            pu.id,
            ha="center",
            va="center",
            fontsize=8,
            color="white",
            fontweight="bold",
            zorder=8,
        )
    legend = ax.get_legend()
    handles: list[Any] = list(legend.legend_handles) if legend is not None else []
    labels = [t.get_text() for t in legend.get_texts()] if legend is not None else []
    extra = [
        (
            Line2D([], [], ls="none", marker="*", ms=11, color="0.6", mec="black"),
            "pop-up detected (UAV there)",
        ),
        (Line2D([], [], color=ABANDONED_COLOUR, lw=1.4, ls=(0, (5, 3))), "path before replan"),
        (Line2D([], [], color="0.3", lw=1.6, ls=(0, (1, 1.5))), "replanned path"),
    ]
    if any(d.moving and d.detected_s is not None for d in detours):
        extra.append(
            (Line2D([], [], color=POPUP_FACE, lw=1.2, ls=":"), "moving pop-up when sensed")
        )
    for h, lab in extra:
        handles.append(h)
        labels.append(lab)
    ax.legend(
        handles,
        labels,
        loc="upper left",
        bbox_to_anchor=(1.01, 1.0),
        fontsize=7,
        frameon=False,
        borderaxespad=0.0,
    )
    name = trace.scenario.name if trace.scenario is not None else "mission"
    ax.set_title(
        f"{name}: pop-up detours — {n_det} of {len(detours)} pop-ups sensed, "
        f"{n_rep} replan{'s' if n_rep != 1 else ''} (t = {t_end:.1f} s)",
        fontsize=10,
    )
    return fig


def save_detour_png(
    trace: Trace,
    path: str | os.PathLike[str],
    size_px: tuple[int, int] = (1200, 900),
    dpi: int = 100,
) -> Path:
    """Write :func:`detour_figure` as a PNG of exactly ``size_px`` pixels."""
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    detour_figure(trace, size_px, dpi).savefig(out, dpi=dpi, format="png")
    return out
