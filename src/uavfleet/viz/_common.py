"""Shared helpers of the viz layer: lazy matplotlib, colours, and what a trace says at time t.

Everything here reads a :class:`~uavfleet.sim.trace.Trace` (and its scenario, when it has
one); nothing reaches back into the simulator. Coordinates are metres in the local
east-north frame; times are seconds of mission time.

Matplotlib is imported lazily (the ``viz`` extra); figures are built with
:class:`matplotlib.figure.Figure` directly on the Agg canvas, never through pyplot, so no
global figure state is kept between calls.
"""

from __future__ import annotations

import math
import re
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt
import shapely
from shapely.geometry import MultiPolygon, Polygon

from uavfleet.errors import MissingExtraError
from uavfleet.sim import events as ev
from uavfleet.sim.trace import Trace, TraceEvent
from uavfleet.world import PopUp, Task

if TYPE_CHECKING:
    from matplotlib.figure import Figure
    from matplotlib.path import Path as MplPath

# Colours of the fixed layers (RGB hex); tests sample pixels against these.
OBSTACLE_FACE = "#6e6e6e"
MARGIN_EDGE = "#303030"
POPUP_FACE = "#d62728"
POPUP_TRAIL = "#f4b6b6"
TASK_OPEN = "#1f1f1f"
TASK_DONE = "#2ca02c"
LOST_COLOUR = "#000000"
TAB10 = (
    "#1f77b4",
    "#ff7f0e",
    "#9467bd",
    "#8c564b",
    "#e377c2",
    "#17becf",
    "#bcbd22",
    "#7f7f7f",
    "#393b79",
    "#637939",
)
# Above this many UAVs the legend shows one colour-range entry instead of one per UAV.
LEGEND_MAX_UAVS = 10
# Above this many tasks the task markers carry no number.
LABEL_MAX_TASKS = 40


def require_matplotlib() -> Any:
    """Import matplotlib with the Agg backend or raise :class:`MissingExtraError` (``viz``)."""
    try:
        import matplotlib
    except ImportError as exc:
        raise MissingExtraError("matplotlib", "viz") from exc
    try:
        import PIL  # noqa: F401
    except ImportError as exc:
        raise MissingExtraError("pillow", "viz") from exc
    matplotlib.use("Agg", force=False)
    return matplotlib


def new_figure(size_px: tuple[int, int], dpi: int = 100) -> Figure:
    """An Agg-backed figure of exactly ``size_px`` (width, height) pixels when saved at ``dpi``."""
    require_matplotlib()
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    w, h = size_px
    fig = Figure(figsize=(w / dpi, h / dpi), dpi=dpi)
    FigureCanvasAgg(fig)
    return fig


def uav_colours(n: int) -> list[str]:
    """One distinct colour per UAV: tab10 up to ten, evenly spaced on a colour map beyond."""
    if n <= len(TAB10):
        return list(TAB10[:n])
    require_matplotlib()
    from matplotlib import colormaps
    from matplotlib.colors import to_hex

    cmap = colormaps["turbo"]
    return [to_hex(cmap(0.05 + 0.9 * k / max(1, n - 1))) for k in range(n)]


def polygon_path(poly: Polygon | MultiPolygon) -> MplPath:
    """A matplotlib path of a (multi)polygon with its holes (m)."""
    require_matplotlib()
    from matplotlib.path import Path as MplPath

    parts = list(poly.geoms) if isinstance(poly, MultiPolygon) else [poly]
    verts: list[tuple[float, float]] = []
    codes: list[int] = []
    for p in parts:
        if p.is_empty:
            continue
        for ring in (p.exterior, *p.interiors):
            xy = list(ring.coords)
            if len(xy) < 3:
                continue
            verts.extend((float(x), float(y)) for x, y in xy)
            codes.append(int(MplPath.MOVETO))
            codes.extend([int(MplPath.LINETO)] * (len(xy) - 2))
            codes.append(int(MplPath.CLOSEPOLY))
    if not verts:
        return MplPath(np.zeros((1, 2)), [MplPath.MOVETO])
    return MplPath(np.asarray(verts, dtype=float), codes)


def swept_polygon(popup: PopUp, t_s: float) -> Polygon | MultiPolygon:
    """The region a translating pop-up has covered between ``appears_s`` and ``t_s`` (m).

    Exact for a pure translation: the union of both end positions and of each edge's sweep
    (the convex hull of the edge at the start and at the end)."""
    a = popup.polygon_at(popup.appears_s)
    b = popup.polygon_at(t_s)
    pieces = [Polygon(a), Polygon(b)]
    n = len(a)
    for i in range(n):
        j = (i + 1) % n
        pieces.append(shapely.MultiPoint([a[i], a[j], b[i], b[j]]).convex_hull)
    merged = shapely.union_all([shapely.make_valid(p) for p in pieces])
    polys = [g for g in getattr(merged, "geoms", [merged]) if isinstance(g, Polygon)]
    return polys[0] if len(polys) == 1 else MultiPolygon(polys)


def task_label(task_id: str, index: int) -> str:
    """A short label: the trailing number of the id (``task7`` → ``7``), else the id."""
    m = re.search(r"(\d+)$", task_id)
    if m:
        return m.group(1)
    return task_id if len(task_id) <= 6 else str(index + 1)


@dataclass(frozen=True)
class PlannedPath:
    """The latest plan of one UAV: vertices (m) and when it was made (s)."""

    t_s: float
    task: str | None
    points: npt.NDArray[np.float64]


class TraceView:
    """Read-only indexes over a trace for drawing it at any time ``t``.

    Built once per trace (O(events)); every query afterwards is cheap, which the animation
    relies on (one query per frame)."""

    def __init__(self, trace: Trace) -> None:
        self.trace = trace
        sc = trace.scenario
        self.scenario = sc
        self.t0 = float(trace.times[0]) if len(trace.times) else 0.0
        self.t_end = float(trace.times[-1]) if len(trace.times) else 0.0
        self.colours = dict(zip(trace.uav_ids, uav_colours(len(trace.uav_ids)), strict=True))
        tasks: dict[str, tuple[Task, float]] = {}
        if sc is not None:
            for t in sc.tasks:
                tasks[t.id] = (t, -math.inf)
        self.completed: dict[str, float] = {}
        self.lost: dict[str, float] = {}
        self.plans: dict[str, list[PlannedPath]] = {u: [] for u in trace.uav_ids}
        self.appeared: dict[str, TraceEvent] = {}
        self.detected: dict[str, float] = {}
        for e in trace.events:
            d = e.data
            if e.type == ev.TASK_ADDED:
                tid = str(d.get("task"))
                pos = d.get("position")
                if tid not in tasks and pos is not None:
                    ttype = d.get("task_type")
                    task = Task(tid, (float(pos[0]), float(pos[1])), ttype)
                    tasks[tid] = (task, e.t_s)
                elif tid in tasks:
                    tasks[tid] = (tasks[tid][0], e.t_s)
            elif e.type == ev.TASK_COMPLETED:
                self.completed.setdefault(str(d.get("task")), e.t_s)
            elif e.type == ev.UAV_LOST:
                self.lost.setdefault(str(d.get("uav")), e.t_s)
            elif e.type == ev.PATH_PLANNED:
                uav = str(d.get("uav"))
                pts = np.asarray(d.get("path") or [], dtype=float).reshape(-1, 2)
                ptask = d.get("task")
                self.plans.setdefault(uav, []).append(
                    PlannedPath(e.t_s, None if ptask is None else str(ptask), pts)
                )
            elif e.type == ev.OBSTACLE_APPEARED:
                self.appeared.setdefault(str(d.get("obstacle")), e)
            elif e.type == ev.OBSTACLE_DETECTED:
                self.detected.setdefault(str(d.get("obstacle")), e.t_s)
        if sc is not None:
            for e2 in sc.events:
                task2 = getattr(e2, "task", None)
                if isinstance(task2, Task) and task2.id not in tasks:
                    tasks[task2.id] = (task2, float(e2.at_s))
        self.tasks = tasks
        self.popups: list[PopUp] = list(sc.popups) if sc is not None else []
        known = {p.id for p in self.popups}
        # Pop-ups only known from the events (a run without its scenario file).
        for oid, e in self.appeared.items():
            if oid in known:
                continue
            poly = e.data.get("polygon") or []
            vel = e.data.get("velocity_mps") or (0.0, 0.0)
            if len(poly) >= 3:
                self.popups.append(
                    PopUp(
                        oid,
                        tuple((float(x), float(y)) for x, y in poly),
                        e.t_s,
                        (float(vel[0]), float(vel[1])),
                    )
                )
        self._plan_times = {u: [p.t_s for p in ps] for u, ps in self.plans.items()}

    # -- static layers ----------------------------------------------------------------------

    def obstacle_shapes(self) -> list[Polygon]:
        if self.scenario is None:
            return []
        return [o.shape() for o in self.scenario.obstacles]

    def margin_shapes(self) -> list[Polygon]:
        """Known obstacles inflated by the scenario margin and merged (m): the run's own
        inflated map (:func:`~uavfleet.geometry.geometry_of`), not a second inflation."""
        from uavfleet.geometry import geometry_of

        if self.scenario is None or not self.scenario.obstacles or self.scenario.margin_m <= 0:
            return []
        return list(geometry_of(self.scenario).merged)

    @property
    def margin_m(self) -> float:
        return self.scenario.margin_m if self.scenario is not None else 0.0

    def extent(self) -> tuple[float, float, float, float]:
        """(xmin, ymin, xmax, ymax) in metres: the scenario's area when everything lies in
        it, else everything drawn (tracks, obstacles, margins, tasks, pop-ups) padded by 3 %."""
        xs: list[float] = []
        ys: list[float] = []
        area = self.scenario.area_m if self.scenario is not None else None
        pos = self.trace.states[..., :2].reshape(-1, 2)
        pos = pos[np.isfinite(pos).all(axis=1)]
        if len(pos):
            xs += [float(pos[:, 0].min()), float(pos[:, 0].max())]
            ys += [float(pos[:, 1].min()), float(pos[:, 1].max())]
        for p in self.obstacle_shapes() + self.margin_shapes():
            b = p.bounds
            xs += [b[0], b[2]]
            ys += [b[1], b[3]]
        for task, _ in self.tasks.values():
            xs.append(task.position[0])
            ys.append(task.position[1])
        for pu in self.popups:
            for tt in (pu.appears_s, max(pu.appears_s, self.t_end)):
                b = Polygon(pu.polygon_at(tt)).bounds
                xs += [b[0], b[2]]
                ys += [b[1], b[3]]
        if area is not None:
            # the scenario's area, grown to whatever was flown or drawn outside it
            ax0, ay0, ax1, ay1 = (float(v) for v in area)
            x0, x1 = min([ax0, *xs]), max([ax1, *xs])
            y0, y1 = min([ay0, *ys]), max([ay1, *ys])
            if (x0, y0, x1, y1) == (ax0, ay0, ax1, ay1):
                return (ax0, ay0, ax1, ay1)
        elif not xs:
            return (-1.0, -1.0, 1.0, 1.0)
        else:
            x0, x1, y0, y1 = min(xs), max(xs), min(ys), max(ys)
        pad = 0.03 * max(x1 - x0, y1 - y0, 1.0)
        return (x0 - pad, y0 - pad, x1 + pad, y1 + pad)

    # -- state at time t --------------------------------------------------------------------

    def index_at(self, t_s: float) -> int:
        return self.trace.at(t_s)

    def track_until(self, uav: str, t_s: float) -> npt.NDArray[np.float64]:
        """(k, 2) flown positions (m) up to ``t_s``, NaN rows dropped."""
        k = self.index_at(t_s)
        j = self.trace.uav_ids.index(uav)
        xy = self.trace.states[: k + 1, j, :2]
        return xy[np.isfinite(xy).all(axis=1)]

    def pose_at(self, uav: str, t_s: float) -> tuple[float, float, float] | None:
        """(x, y, heading) of a UAV alive at ``t_s``; ``None`` when it is lost or not started."""
        k = self.index_at(t_s)
        j = self.trace.uav_ids.index(uav)
        if not self.trace.alive[k, j] or self.trace.times[k] > t_s + 1e-9:
            return None
        x, y, h, _ = self.trace.states[k, j]
        return (float(x), float(y), float(h))

    def is_lost(self, uav: str, t_s: float) -> bool:
        lt = self.lost.get(uav)
        return lt is not None and lt <= t_s

    def last_position(self, uav: str, t_s: float) -> tuple[float, float] | None:
        xy = self.track_until(uav, t_s)
        return (float(xy[-1, 0]), float(xy[-1, 1])) if len(xy) else None

    def plan_at(self, uav: str, t_s: float) -> PlannedPath | None:
        """The latest PathPlanned of ``uav`` at or before ``t_s`` (or ``None``)."""
        import bisect

        times = self._plan_times.get(uav, [])
        i = bisect.bisect_right(times, t_s + 1e-9) - 1
        return self.plans[uav][i] if i >= 0 else None

    def tasks_at(self, t_s: float) -> list[tuple[int, Task, bool]]:
        """Tasks known at ``t_s`` as (index, task, done)."""
        out = []
        for i, (task, known_from) in enumerate(self.tasks.values()):
            if known_from <= t_s:
                done_t = self.completed.get(task.id)
                out.append((i, task, done_t is not None and done_t <= t_s))
        return out

    def sensed(self, popup_id: str, t_s: float) -> bool:
        """Whether the fleet knows the pop-up at ``t_s``: detected by then, or (when the run
        records no detection of it at all) from its appearance on."""
        if not self.detected:
            return True
        dt = self.detected.get(popup_id)
        return dt is not None and dt <= t_s

    def popups_at(self, t_s: float) -> list[PopUp]:
        return [p for p in self.popups if p.appears_s <= t_s]

    def events_until(self, t_s: float, types: Iterable[str]) -> list[TraceEvent]:
        want = set(types)
        return [e for e in self.trace.events if e.type in want and e.t_s <= t_s]


def heading_marker(heading_rad: float) -> list[tuple[float, float]]:
    """Vertices of an arrowhead marker pointing along ``heading_rad`` (CCW from east)."""
    c, s = math.cos(heading_rad), math.sin(heading_rad)
    shape: Sequence[tuple[float, float]] = ((1.0, 0.0), (-0.7, 0.6), (-0.35, 0.0), (-0.7, -0.6))
    return [(c * x - s * y, s * x + c * y) for x, y in shape] + [(c, s)]


def fmt_time(t_s: float) -> str:
    return f"t = {t_s:.1f} s"
