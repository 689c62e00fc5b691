"""Semantic checks of a scenario: everything a well-typed file can still get wrong.

:func:`check_scenario` returns every problem at once, each located by the field path of
the scenario file (``uavs[2].position``, ``sim.dt_s``, ``events[0].task.type``), so the
same messages serve files and scenarios built in code. :func:`validate_scenario` raises
them as one :class:`~uavfleet.errors.ScenarioError`.

Checks: polygons (at least 3 distinct points, finite, non-zero area, not
self-intersecting); duplicate ids (UAVs; tasks including ``task_added`` events;
obstacles and pop-ups share one namespace); UAVs and tasks outside the inflated
obstacles (margin ``margin_m``, merged as the planners see them) and inside ``area_m``;
UAVs and tasks inside an enclosed pocket of merged obstacles unless everything is in
the same region; task types some UAV can serve; positive speeds, turn rates, time steps
and budgets; events that name known UAVs.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence

import shapely
from shapely.geometry import Point as ShapelyPoint
from shapely.geometry import Polygon

from uavfleet.errors import Problem, ScenarioError
from uavfleet.geometry import ObstacleMap, inflation_radius
from uavfleet.world import Point, Ring, Scenario, Task, TaskAddedEvent, UAVLostEvent


def fmt(x: float) -> str:
    """A number for a message: short, no trailing zeros."""
    return f"{x:.6g}"


def _fmt_xy(p: Sequence[float]) -> str:
    return "(" + ", ".join(fmt(v) for v in p) + ")"


def _finite(*xs: float) -> bool:
    try:
        return all(math.isfinite(x) for x in xs)
    except TypeError:
        return False


def _distinct(ring: Ring) -> list[Point]:
    """The ring's vertices without consecutive repeats or the closing vertex."""
    out: list[Point] = []
    for p in ring:
        if not out or p != out[-1]:
            out.append(p)
    if len(out) > 1 and out[0] == out[-1]:
        out.pop()
    return out


def check_ring(ring: Ring, path: str) -> list[Problem]:
    """Problems of one polygon ring (m): too few points, non-finite, zero area, self-crossing."""
    for i, p in enumerate(ring):
        if len(p) != 2 or not _finite(*p):
            return [Problem(f"{path}[{i}]", f"coordinates must be finite numbers, got {p!r}")]
    pts = _distinct(ring)
    if len(pts) < 3:
        return [Problem(path, f"a polygon needs at least 3 distinct points, got {len(pts)}")]
    if _collinear(pts):
        return [Problem(path, "zero area (all points on one line)")]
    poly = Polygon(pts)
    if not poly.is_valid:
        return [Problem(path, _validity_message(poly))]
    return []


def _collinear(pts: Sequence[Point]) -> bool:
    """True when every vertex lies on one line (to a relative tolerance of 1e-12)."""
    x0, y0 = pts[0]
    xs = [p[0] for p in pts]
    ys = [p[1] for p in pts]
    extent = max(max(xs) - min(xs), max(ys) - min(ys))
    if extent == 0.0:
        return True
    # the vertex farthest from the first fixes the line's direction
    far = max(pts, key=lambda p: (p[0] - x0) ** 2 + (p[1] - y0) ** 2)
    dx, dy = far[0] - x0, far[1] - y0
    norm = math.hypot(dx, dy)
    return all(abs(dx * (y - y0) - dy * (x - x0)) / norm <= 1e-12 * extent for x, y in pts)


def _validity_message(poly: Polygon) -> str:
    reason = str(shapely.is_valid_reason(poly))
    where = ""
    if "[" in reason and reason.endswith("]"):
        coords = reason[reason.index("[") + 1 : -1].split()
        try:
            where = " near " + _fmt_xy([float(c) for c in coords])
        except ValueError:
            where = ""
        reason = reason[: reason.index("[")]
    if "self-intersection" in reason.lower():
        return "self-intersecting (edges cross)" + where
    return f"invalid polygon: {reason.strip().lower()}{where}"


class _Checker:
    def __init__(self, s: Scenario) -> None:
        self.s = s
        self.problems: list[Problem] = []

    def add(self, path: str, message: str) -> None:
        self.problems.append(Problem(path, message))

    def positive(self, path: str, value: float, *, strict: bool = True, unit: str = "") -> None:
        ok = _finite(value) and (value > 0 if strict else value >= 0)
        if not ok:
            op = ">" if strict else ">="
            self.add(path, f"must be {op} 0{unit}, got {fmt(value)}")

    # -- the checks ---------------------------------------------------------------------
    def run(self) -> list[Problem]:
        s = self.s
        if s.schema_version != 1:
            self.add("schema_version", f"unsupported version {s.schema_version}; expected 1")
        if not s.name:
            self.add("name", "must not be empty")
        self.positive("margin_m", s.margin_m, strict=False, unit=" m")
        self.area()
        self.configs()
        valid_obstacles = self.polygons()
        self.ids()
        self.uavs()
        self.tasks()
        self.events()
        self.placement(valid_obstacles)
        return self.problems

    def area(self) -> None:
        a = self.s.area_m
        if a is None:
            return
        if len(a) != 4 or not _finite(*a):
            self.add("area_m", f"expected 4 finite numbers [xmin, ymin, xmax, ymax], got {a!r}")
            return
        if not a[0] < a[2]:
            self.add("area_m", f"xmin ({fmt(a[0])}) must be < xmax ({fmt(a[2])})")
        if not a[1] < a[3]:
            self.add("area_m", f"ymin ({fmt(a[1])}) must be < ymax ({fmt(a[3])})")

    def configs(self) -> None:
        s = self.s
        a, p, v, m = s.assignment, s.planning, s.avoidance, s.sim
        self.positive("assignment.w_d", a.w_d, strict=False)
        self.positive("assignment.w_c", a.w_c, strict=False)
        self.positive("assignment.budget_s", a.budget_s, unit=" s")
        if a.cost not in ("planner", "euclidean"):
            self.add("assignment.cost", f"must be 'planner' or 'euclidean', got {a.cost!r}")
        for k in sorted(a.character_costs):
            self.positive(f"assignment.character_costs.{k}", a.character_costs[k], strict=False)
        self.positive("planning.budget_s", p.budget_s, unit=" s")
        self.positive("avoidance.horizon_s", v.horizon_s, unit=" s")
        if v.candidates < 1:
            self.add("avoidance.candidates", f"must be >= 1, got {v.candidates}")
        self.positive("avoidance.c_obstacle", v.c_obstacle, strict=False)
        self.positive("avoidance.w_waypoint", v.w_waypoint, strict=False)
        self.positive("avoidance.w_obstacle", v.w_obstacle, strict=False)
        self.positive("avoidance.w_uav", v.w_uav, strict=False)
        self.positive("avoidance.influence_m", v.influence_m, unit=" m")
        self.positive("sim.dt_s", m.dt_s, unit=" s")
        self.positive("sim.t_max_s", m.t_max_s, unit=" s")
        if _finite(m.dt_s, m.t_max_s) and 0 < m.t_max_s < m.dt_s:
            self.add("sim.t_max_s", f"must be >= sim.dt_s ({fmt(m.dt_s)} s)")
        self.positive("sim.task_radius_m", m.task_radius_m, unit=" m")
        self.positive("sim.separation_m", m.separation_m, strict=False, unit=" m")
        self.positive("sim.sensor_range_m", m.sensor_range_m, unit=" m")
        self.positive("sim.stall_timeout_s", m.stall_timeout_s, unit=" s")

    def polygons(self) -> list[int]:
        """Check every obstacle and pop-up polygon; return the indices of valid obstacles."""
        valid: list[int] = []
        for i, o in enumerate(self.s.obstacles):
            path = f"obstacles[{i}]"
            found = check_ring(o.polygon, f"{path}.polygon")
            for j, h in enumerate(o.holes):
                found += check_ring(h, f"{path}.holes[{j}]")
            if not found and o.holes and not o.shape().is_valid:
                found.append(Problem(f"{path}.holes", _validity_message(o.shape())))
            if o.floor_m is not None and o.ceiling_m is not None and not o.floor_m < o.ceiling_m:
                found.append(
                    Problem(
                        f"{path}.ceiling_m",
                        f"must be above floor_m ({fmt(o.floor_m)} m), got {fmt(o.ceiling_m)} m",
                    )
                )
            self.problems += found
            if not found:
                valid.append(i)
        for i, pu in enumerate(self.s.popups):
            path = f"popups[{i}]"
            self.problems += check_ring(pu.polygon, f"{path}.polygon")
            if not _finite(pu.appears_s) or pu.appears_s < 0:
                self.add(f"{path}.appears_s", f"must be >= 0 s, got {fmt(pu.appears_s)}")
            if len(pu.velocity_mps) != 2 or not _finite(*pu.velocity_mps):
                self.add(f"{path}.velocity_mps", "must be two finite numbers [vx, vy]")
        return valid

    def ids(self) -> None:
        s = self.s
        _dups(self, ((f"uavs[{i}].id", u.id) for i, u in enumerate(s.uavs)))
        tasks = [(f"tasks[{i}].id", t.id) for i, t in enumerate(s.tasks)]
        tasks += [
            (f"events[{i}].task.id", e.task.id)
            for i, e in enumerate(s.events)
            if isinstance(e, TaskAddedEvent)
        ]
        _dups(self, tasks)
        zones = [(f"obstacles[{i}].id", o.id) for i, o in enumerate(s.obstacles)]
        zones += [(f"popups[{i}].id", p.id) for i, p in enumerate(s.popups)]
        _dups(self, zones)

    def uavs(self) -> None:
        if not self.s.uavs:
            self.add("uavs", "at least one UAV is required")
        for i, u in enumerate(self.s.uavs):
            path = f"uavs[{i}]"
            if not u.id:
                self.add(f"{path}.id", "must not be empty")
            if len(u.position) != 2 or not _finite(*u.position):
                self.add(f"{path}.position", "must be two finite numbers [x, y]")
            if not _finite(u.heading_rad):
                self.add(f"{path}.heading_deg", "must be a finite number")
            self.positive(f"{path}.speed_mps", u.speed_mps, unit=" m/s")
            if not (_finite(u.max_turn_rate_rad_s) and u.max_turn_rate_rad_s > 0):
                deg = math.degrees(u.max_turn_rate_rad_s) if _finite(u.max_turn_rate_rad_s) else 0
                self.add(f"{path}.max_turn_rate_dps", f"must be > 0 deg/s, got {fmt(deg)}")
            self.positive(f"{path}.max_accel_mps2", u.max_accel_mps2, unit=" m/s^2")

    def _task(self, t: Task, path: str, capable: set[str]) -> None:
        if not t.id:
            self.add(f"{path}.id", "must not be empty")
        if len(t.position) != 2 or not _finite(*t.position):
            self.add(f"{path}.position", "must be two finite numbers [x, y]")
        if t.type is not None and t.type not in capable:
            have = ", ".join(f"'{c}'" for c in sorted(capable)) or "none"
            self.add(f"{path}.type", f"no UAV has capability '{t.type}' (UAV capabilities: {have})")

    def tasks(self) -> None:
        capable = {c for u in self.s.uavs for c in u.capabilities}
        for i, t in enumerate(self.s.tasks):
            self._task(t, f"tasks[{i}]", capable)
        for i, e in enumerate(self.s.events):
            if isinstance(e, TaskAddedEvent):
                self._task(e.task, f"events[{i}].task", capable)

    def events(self) -> None:
        known = sorted({u.id for u in self.s.uavs})
        for i, e in enumerate(self.s.events):
            if not _finite(e.at_s) or e.at_s < 0:
                self.add(f"events[{i}].at_s", f"must be >= 0 s, got {fmt(e.at_s)}")
            if isinstance(e, UAVLostEvent) and e.uav not in known:
                self.add(
                    f"events[{i}].uav",
                    f"unknown UAV '{e.uav}' (known: {', '.join(known) or 'none'})",
                )

    def placement(self, valid_obstacles: list[int]) -> None:
        """UAVs and tasks: inside ``area_m``, outside inflated obstacles, not in a pocket."""
        s = self.s
        points: list[tuple[str, Point]] = [
            (f"uavs[{i}].position", u.position) for i, u in enumerate(s.uavs)
        ]
        points += [(f"tasks[{i}].position", t.position) for i, t in enumerate(s.tasks)]
        points += [
            (f"events[{i}].task.position", e.task.position)
            for i, e in enumerate(s.events)
            if isinstance(e, TaskAddedEvent)
        ]
        points = [(p, xy) for p, xy in points if len(xy) == 2 and _finite(*xy)]
        a = s.area_m
        if a is not None and len(a) == 4 and _finite(*a) and a[0] < a[2] and a[1] < a[3]:
            for path, (x, y) in points:
                if not (a[0] <= x <= a[2] and a[1] <= y <= a[3]):
                    area = "[" + ", ".join(fmt(v) for v in a) + "]"
                    self.add(path, f"{_fmt_xy((x, y))} is outside area_m {area}")
        if not valid_obstacles or not (_finite(s.margin_m) and s.margin_m >= 0):
            return
        omap = ObstacleMap(
            {str(i): s.obstacles[i].shape() for i in valid_obstacles}, margin=s.margin_m
        )
        idx = omap.index
        comps = omap.components
        radius = inflation_radius(s.margin_m)
        margin_txt = f" (with the {fmt(s.margin_m)} m margin)" if s.margin_m > 0 else ""
        regions: dict[str, tuple[int, int] | None] = {}
        for path, xy in points:
            ci = idx.containing(xy)
            if ci is not None:
                self.add(path, self._inside_message(xy, comps[ci].sources, radius, margin_txt))
                continue
            regions[path] = _pocket_of(xy, [c.polygon for c in comps])
        if len(set(regions.values())) > 1:
            for path, reg in regions.items():
                if reg is None:
                    continue
                names = ", ".join(
                    f"'{self.s.obstacles[int(k)].id}'"
                    for k in sorted(comps[reg[0]].sources, key=int)
                )
                self.add(
                    path,
                    f"inside an enclosed pocket of obstacle(s) {names}{margin_txt}, "
                    "unreachable from outside",
                )

    def _inside_message(
        self, xy: Point, sources: Iterable[str], radius: float, margin_txt: str
    ) -> str:
        pt = ShapelyPoint(xy)
        near = sorted((self.s.obstacles[int(k)].shape().distance(pt), int(k)) for k in sources)
        close = [(d, k) for d, k in near if d <= radius + 1e-9] or near[:1]
        d0, k0 = close[0]
        name = self.s.obstacles[k0].id
        if d0 == 0.0:
            return f"{_fmt_xy(xy)} is inside obstacle '{name}'"
        return f"{_fmt_xy(xy)} is inside obstacle '{name}'{margin_txt}: {d0:.2f} m from its edge"


def _pocket_of(xy: Point, polygons: Sequence[Polygon]) -> tuple[int, int] | None:
    """The innermost hole (component index, ring index) of a merged polygon that holds
    ``xy``, or None when ``xy`` is in the outer free space."""
    pt = ShapelyPoint(xy)
    best: tuple[float, tuple[int, int]] | None = None
    for ci, poly in enumerate(polygons):
        for hi, ring in enumerate(poly.interiors):
            hole = Polygon(ring)
            if hole.contains(pt) and (best is None or hole.area < best[0]):
                best = (hole.area, (ci, hi))
    return None if best is None else best[1]


def _dups(chk: _Checker, items: Iterable[tuple[str, str]]) -> None:
    seen: dict[str, str] = {}
    for path, oid in items:
        if oid in seen:
            chk.add(path, f"duplicate id '{oid}' (first used at {seen[oid]})")
        else:
            seen[oid] = path


def check_scenario(s: Scenario) -> list[Problem]:
    """Every semantic problem of ``s``, in file order within each kind of check."""
    return _Checker(s).run()


def validate_scenario(s: Scenario, source: str | None = None) -> Scenario:
    """Return ``s`` unchanged, or raise :class:`ScenarioError` listing every problem."""
    problems = check_scenario(s)
    if problems:
        raise ScenarioError(problems, source=source)
    return s
