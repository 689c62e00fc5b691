"""Semantic checks of a scenario: everything a well-typed file can still get wrong.

(One module: every check reads the same scenario and adds to one list of problems, and
the bounds below sit beside the checks that apply them.)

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

Bounds: every number must also be physically sane and every run affordable, so that
what validates can be planned and simulated (and no check here overflows, divides by a
subnormal or feeds GEOS an infinity). The limits are the constants below; each message
names its field and the limit: coordinates within ``±COORD_MAX_M`` in the local frame,
lengths (margin, radii, ranges) up to ``LENGTH_MAX_M``, speeds up to ``SPEED_MAX_MPS``,
times up to ``TIME_MAX_S``, at most ``MAX_TICKS`` ticks ``sim.t_max_s / sim.dt_s`` and
``MAX_UAV_TICKS`` UAV-ticks (the simulator keeps ``BYTES_PER_UAV_TICK`` bytes of state
per UAV per tick), and counts of UAVs, tasks, zones and vertices (``MAX_*``). These
resource checks come first: a scenario over a count limit gets no geometric checks.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence

import shapely
from shapely.geometry import Point as ShapelyPoint
from shapely.geometry import Polygon

from uavfleet.errors import Problem, ScenarioError
from uavfleet.geometry import ObstacleMap, geometry_of, inflation_radius
from uavfleet.world import (
    Dynamics,
    Point,
    Ring,
    Scenario,
    Task,
    TaskAddedEvent,
    UAVLostEvent,
    UAVSpec,
    VehicleKind,
)

COORD_MAX_M = 1e7
"""Largest |x| or |y| (m) in the local frame: 10 000 km, beyond any mission; float spacing
there is still 2 nm, far below the geometric tolerances."""
LENGTH_MAX_M = 1e5
"""Largest margin, task radius, separation, sensor range or influence distance (m)."""
SPEED_MAX_MPS = 1000.0
"""Largest UAV speed or pop-up speed (m/s, about Mach 3)."""
ACCEL_MAX_MPS2 = 1000.0
"""Largest UAV acceleration (m/s^2, about 100 g)."""
TURN_RATE_MAX_DPS = 3600.0
"""Largest UAV turn rate (deg/s, ten turns a second)."""
HEADING_MAX_DEG = 3600.0
"""Largest |heading_deg| (ten turns; headings wrap, but 1e300 degrees has no precision)."""
TIME_MAX_S = 1e7
"""Largest simulated time (s, about 116 days): t_max, event times, appearances, timeouts."""
BUDGET_MAX_S = 3600.0
"""Largest planning or assignment budget and avoidance horizon (s)."""
WEIGHT_MAX = 1e6
"""Largest cost weight or character cost (dimensionless or m-equivalent)."""
CANDIDATES_MAX = 1001
"""Most potential-field candidates per UAV per tick."""
MAX_TICKS = 10_000_000
"""Most simulation ticks (``sim.t_max_s / sim.dt_s``)."""
BYTES_PER_UAV_TICK = 33
"""Trace memory per UAV per tick (4 float64 state values and an alive flag)."""
MAX_UAV_TICKS = 20_000_000
"""Most UAVs x ticks: 20 million UAV-ticks are 0.6 GiB of trace state."""
SEED_MAX = 2**63 - 1
"""Largest seed (seeds are non-negative)."""
MAX_UAVS = 1000
MAX_TASKS = 10_000
"""Most tasks, those of ``task_added`` events included."""
MAX_ZONES = 10_000
"""Most obstacles and pop-ups together."""
MAX_EVENTS = 10_000
MAX_RING_VERTICES = 10_000
MAX_VERTICES = 1_000_000
"""Most polygon vertices in the whole scenario."""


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
        if not (abs(p[0]) <= COORD_MAX_M and abs(p[1]) <= COORD_MAX_M):
            msg = f"{_fmt_xy(p)} is outside ±{fmt(COORD_MAX_M)} m (the local frame)"
            return [Problem(f"{path}[{i}]", msg)]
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
    # in units of the extent (subnormal coordinates neither underflow nor divide by 0)
    rel = [((x - x0) / extent, (y - y0) / extent) for x, y in pts]
    # the vertex farthest from the first fixes the line's direction (at least 1/2 away)
    dx, dy = max(rel, key=lambda p: p[0] * p[0] + p[1] * p[1])
    norm = math.hypot(dx, dy)
    return all(abs(dx * y - dy * x) / norm <= 1e-12 for x, y in rel)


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
        self._index_of: dict[str, int] = {}  # obstacle map key -> index in s.obstacles
        self.problems: list[Problem] = []

    def add(self, path: str, message: str) -> None:
        self.problems.append(Problem(path, message))

    def positive(self, path: str, value: float, *, strict: bool = True, unit: str = "") -> None:
        ok = _finite(value) and (value > 0 if strict else value >= 0)
        if not ok:
            op = ">" if strict else ">="
            self.add(path, f"must be {op} 0{unit}, got {fmt(value)}")

    def at_most(self, path: str, value: float, limit: float, unit: str = "") -> None:
        """``value`` must be <= ``limit`` (only checked when finite: the caller reports
        non-finite and negative values)."""
        if _finite(value) and value > limit:
            self.add(path, f"must be <= {fmt(limit)}{unit}, got {fmt(value)}")

    def within(self, path: str, value: float, lo: float, hi: float, unit: str = "") -> None:
        if not _finite(value):
            self.add(path, f"must be a finite number, got {value!r}")
        elif not lo <= value <= hi:
            self.add(path, f"must be in [{fmt(lo)}, {fmt(hi)}]{unit}, got {fmt(value)}")

    def point(self, path: str, p: Sequence[float], what: str = "two finite numbers [x, y]") -> bool:
        """A local-frame point: two finite numbers within ±COORD_MAX_M. True when fine."""
        if len(p) != 2 or not _finite(*p):
            self.add(path, f"must be {what}")
            return False
        if not (abs(p[0]) <= COORD_MAX_M and abs(p[1]) <= COORD_MAX_M):
            self.add(path, f"{_fmt_xy(p)} is outside ±{fmt(COORD_MAX_M)} m (the local frame)")
            return False
        return True

    def limits(self) -> bool:
        """Counts within the MAX_* limits; False (and problems) when one is exceeded."""
        s = self.s
        added = sum(isinstance(e, TaskAddedEvent) for e in s.events)
        rings = [o.polygon for o in s.obstacles] + [h for o in s.obstacles for h in o.holes]
        rings += [p.polygon for p in s.popups]
        before = len(self.problems)
        for path, n, limit, what in (
            ("uavs", len(s.uavs), MAX_UAVS, "UAVs"),
            ("tasks", len(s.tasks) + added, MAX_TASKS, "tasks (with those of task_added events)"),
            ("obstacles", len(s.obstacles) + len(s.popups), MAX_ZONES, "obstacles and pop-ups"),
            ("events", len(s.events), MAX_EVENTS, "events"),
            ("obstacles", sum(len(r) for r in rings), MAX_VERTICES, "polygon vertices in all"),
        ):
            if n > limit:
                self.add(path, f"too many: {n} {what}, at most {limit}")
        for i, o in enumerate(s.obstacles):
            for j, r in enumerate((o.polygon, *o.holes)):
                if len(r) > MAX_RING_VERTICES:
                    where = f"obstacles[{i}]." + ("polygon" if j == 0 else f"holes[{j - 1}]")
                    self.add(where, f"too many vertices: {len(r)}, at most {MAX_RING_VERTICES}")
        for i, p in enumerate(s.popups):
            if len(p.polygon) > MAX_RING_VERTICES:
                self.add(
                    f"popups[{i}].polygon",
                    f"too many vertices: {len(p.polygon)}, at most {MAX_RING_VERTICES}",
                )
        return len(self.problems) == before

    # -- the checks ---------------------------------------------------------------------
    def run(self) -> list[Problem]:
        s = self.s
        if not self.limits():
            return self.problems
        if s.schema_version != 1:
            self.add("schema_version", f"unsupported version {s.schema_version}; expected 1")
        if not s.name:
            self.add("name", "must not be empty")
        self.positive("margin_m", s.margin_m, strict=False, unit=" m")
        self.at_most("margin_m", s.margin_m, LENGTH_MAX_M, " m")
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
        if not all(abs(v) <= COORD_MAX_M for v in a):
            self.add("area_m", f"must lie within ±{fmt(COORD_MAX_M)} m (the local frame)")
            return
        if not a[0] < a[2]:
            self.add("area_m", f"xmin ({fmt(a[0])}) must be < xmax ({fmt(a[2])})")
        if not a[1] < a[3]:
            self.add("area_m", f"ymin ({fmt(a[1])}) must be < ymax ({fmt(a[3])})")

    def configs(self) -> None:
        s = self.s
        a, p, v, m = s.assignment, s.planning, s.avoidance, s.sim
        self.positive("assignment.w_d", a.w_d, strict=False)
        self.at_most("assignment.w_d", a.w_d, WEIGHT_MAX)
        self.positive("assignment.w_c", a.w_c, strict=False)
        self.at_most("assignment.w_c", a.w_c, WEIGHT_MAX)
        if a.cost not in ("planner", "euclidean"):
            self.add("assignment.cost", f"must be 'planner' or 'euclidean', got {a.cost!r}")
        for k in sorted(a.character_costs):
            path = f"assignment.character_costs.{k}"
            self.positive(path, a.character_costs[k], strict=False)
            self.at_most(path, a.character_costs[k], WEIGHT_MAX)
        self.positive("planning.budget_s", p.budget_s, unit=" s")
        self.at_most("planning.budget_s", p.budget_s, BUDGET_MAX_S, " s")
        self.positive("avoidance.horizon_s", v.horizon_s, unit=" s")
        self.at_most("avoidance.horizon_s", v.horizon_s, BUDGET_MAX_S, " s")
        if not 1 <= v.candidates <= CANDIDATES_MAX:
            self.add(
                "avoidance.candidates", f"must be in [1, {CANDIDATES_MAX}], got {v.candidates}"
            )
        for key in ("c_obstacle", "w_waypoint", "w_obstacle", "w_uav"):
            self.positive(f"avoidance.{key}", getattr(v, key), strict=False)
            self.at_most(f"avoidance.{key}", getattr(v, key), WEIGHT_MAX)
        self.positive("avoidance.influence_m", v.influence_m, unit=" m")
        self.at_most("avoidance.influence_m", v.influence_m, LENGTH_MAX_M, " m")
        self.positive("sim.dt_s", m.dt_s, unit=" s")
        self.positive("sim.t_max_s", m.t_max_s, unit=" s")
        self.at_most("sim.t_max_s", m.t_max_s, TIME_MAX_S, " s")
        if _finite(m.dt_s, m.t_max_s) and 0 < m.t_max_s < m.dt_s:
            self.add("sim.t_max_s", f"must be >= sim.dt_s ({fmt(m.dt_s)} s)")
        elif _finite(m.dt_s, m.t_max_s) and m.dt_s > 0 and 0 < m.t_max_s <= TIME_MAX_S:
            self.ticks(m.dt_s, m.t_max_s)
        self.positive("sim.task_radius_m", m.task_radius_m, unit=" m")
        self.at_most("sim.task_radius_m", m.task_radius_m, LENGTH_MAX_M, " m")
        self.positive("sim.separation_m", m.separation_m, strict=False, unit=" m")
        self.at_most("sim.separation_m", m.separation_m, LENGTH_MAX_M, " m")
        self.positive("sim.sensor_range_m", m.sensor_range_m, unit=" m")
        self.at_most("sim.sensor_range_m", m.sensor_range_m, LENGTH_MAX_M, " m")
        self.positive("sim.stall_timeout_s", m.stall_timeout_s, unit=" s")
        self.at_most("sim.stall_timeout_s", m.stall_timeout_s, TIME_MAX_S, " s")
        if not 0 <= m.seed <= SEED_MAX:
            self.add("sim.seed", f"must be in [0, 2**63 - 1], got {m.seed}")
        self.environment()

    def environment(self) -> None:
        """``environment:`` values within their physical ranges, and a steady wind every
        UAV can fly against: at or above a UAV's airspeed a fixed-wing is blown backwards
        and a multirotor cannot hold a track into the wind."""
        from uavfleet.environment import config_problems

        env = self.s.environment
        bad = config_problems(env)
        for path, msg in bad:
            self.add(path, msg)
        if any(p == "environment.wind.speed_mps" for p, _ in bad):
            return
        w = env.wind.speed_mps
        for i, u in enumerate(self.s.uavs):
            if w > 0 and _finite(u.speed_mps) and w >= u.speed_mps:
                self.add(
                    "environment.wind.speed_mps",
                    f"{fmt(w)} m/s is not below uavs[{i}] ({u.id})'s speed_mps "
                    f"{fmt(u.speed_mps)} m/s: it could not make way against the wind",
                )

    def ticks(self, dt_s: float, t_max_s: float) -> None:
        """The run must be affordable: ticks and UAV-ticks within their limits."""
        n = math.floor(t_max_s / dt_s + 1e-9) + 1
        if n > MAX_TICKS:
            self.add(
                "sim.dt_s",
                f"{fmt(dt_s)} s gives {n} ticks over sim.t_max_s {fmt(t_max_s)} s, "
                f"at most {MAX_TICKS}",
            )
            return
        cells = n * len(self.s.uavs)
        if cells > MAX_UAV_TICKS:
            gib = cells * BYTES_PER_UAV_TICK / 2**30
            limit = MAX_UAV_TICKS * BYTES_PER_UAV_TICK / 2**30
            self.add(
                "sim.dt_s",
                f"{n} ticks x {len(self.s.uavs)} UAVs = {cells} UAV-ticks "
                f"({gib:.1f} GiB of trace), at most {MAX_UAV_TICKS} ({limit:.1f} GiB); "
                "raise sim.dt_s or lower sim.t_max_s",
            )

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
            self.at_most(f"{path}.appears_s", pu.appears_s, TIME_MAX_S, " s")
            if len(pu.velocity_mps) != 2 or not _finite(*pu.velocity_mps):
                self.add(f"{path}.velocity_mps", "must be two finite numbers [vx, vy]")
            elif not math.hypot(*pu.velocity_mps) <= SPEED_MAX_MPS:
                speed = math.hypot(*pu.velocity_mps)
                self.add(
                    f"{path}.velocity_mps",
                    f"speed {fmt(speed)} m/s, at most {fmt(SPEED_MAX_MPS)} m/s",
                )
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
            self.point(f"{path}.position", u.position)
            if not _finite(u.heading_rad):
                self.add(f"{path}.heading_deg", "must be a finite number")
            elif abs(u.heading_rad) > math.radians(HEADING_MAX_DEG):
                deg = math.degrees(u.heading_rad)
                self.add(
                    f"{path}.heading_deg",
                    f"must be in [-{fmt(HEADING_MAX_DEG)}, {fmt(HEADING_MAX_DEG)}], got {fmt(deg)}",
                )
            self.positive(f"{path}.speed_mps", u.speed_mps, unit=" m/s")
            self.at_most(f"{path}.speed_mps", u.speed_mps, SPEED_MAX_MPS, " m/s")
            if not (_finite(u.max_turn_rate_rad_s) and u.max_turn_rate_rad_s > 0):
                deg = math.degrees(u.max_turn_rate_rad_s) if _finite(u.max_turn_rate_rad_s) else 0
                self.add(f"{path}.max_turn_rate_dps", f"must be > 0 deg/s, got {fmt(deg)}")
            elif u.max_turn_rate_rad_s > math.radians(TURN_RATE_MAX_DPS) * (1 + 1e-12):
                deg = math.degrees(u.max_turn_rate_rad_s)
                self.add(
                    f"{path}.max_turn_rate_dps",
                    f"must be <= {fmt(TURN_RATE_MAX_DPS)} deg/s, got {fmt(deg)}",
                )
            self.positive(f"{path}.max_accel_mps2", u.max_accel_mps2, unit=" m/s^2")
            self.at_most(f"{path}.max_accel_mps2", u.max_accel_mps2, ACCEL_MAX_MPS2, " m/s^2")
            self.turn_radius(u, path)
            if u.dynamics is Dynamics.JSBSIM:
                self._jsbsim(u, path)
            elif u.aircraft is not None:
                self.add(f"{path}.aircraft", "only for dynamics: jsbsim (this UAV is kinematic)")

    def turn_radius(self, u: UAVSpec, path: str) -> None:
        """``min_turn_radius_m``: a fixed-wing's declared tightest turn (m), positive, within
        ``LENGTH_MAX_M`` and not below ``speed / max_turn_rate`` (the kinematics turn that
        tight, so a smaller radius would be a plan the aircraft is told it can fly but the
        limits say it cannot be held to)."""
        r = u.turn_radius_m
        if r is None:
            return
        key = f"{path}.min_turn_radius_m"
        if u.kind is VehicleKind.MULTIROTOR:
            self.add(key, f"only for kind: fixed_wing ({u.id!r} is a multirotor: it hovers)")
            return
        if not (_finite(r) and r > 0):
            self.add(key, f"must be > 0 m, got {fmt(r)} (UAV {u.id!r})")
            return
        if r > LENGTH_MAX_M:
            self.add(key, f"must be <= {fmt(LENGTH_MAX_M)} m, got {fmt(r)} (UAV {u.id!r})")
            return
        v, w = u.speed_mps, u.max_turn_rate_rad_s
        if not (_finite(v, w) and v > 0 and w > 0):
            return  # reported on speed_mps / max_turn_rate_dps
        least = v / w
        if r < least * (1.0 - 1e-9):
            self.add(
                key,
                f"{fmt(r)} m is below speed_mps / max_turn_rate = {fmt(least)} m for UAV "
                f"{u.id!r} ({fmt(v)} m/s at {fmt(math.degrees(w))} deg/s turns no tighter); "
                "raise min_turn_radius_m or max_turn_rate_dps",
            )

    def _jsbsim(self, u: UAVSpec, path: str) -> None:
        """A JSBSim UAV: a fixed-wing naming an aircraft our autopilot flies, at a speed it
        is tuned for, turning as that aircraft does (the turn rate is not the file's to
        choose: a value that disagrees by more than 1 % is refused, not overridden)."""
        from uavfleet.vehicles import aircraft as ac

        if u.kind is not VehicleKind.FIXED_WING:
            self.add(f"{path}.kind", "dynamics: jsbsim flies fixed-wing aircraft only")
            return
        why = ac.problem(u.aircraft)
        if why is not None or u.aircraft is None:
            self.add(f"{path}.aircraft", why or "required")
            return
        t = ac.AIRCRAFT[u.aircraft]
        v = u.speed_mps
        if not (_finite(v) and t.min_speed_mps <= v <= t.max_speed_mps):
            self.add(
                f"{path}.speed_mps",
                f"the {t.name} flies at {fmt(t.min_speed_mps)}-{fmt(t.max_speed_mps)} m/s "
                f"(airspeed), got {fmt(v)}",
            )
            return
        w = ac.turn_rate_rad_s(v)
        r = ac.turn_radius_m(v)
        if u.turn_radius_m is not None and not abs(u.turn_radius_m - r) <= 0.01 * r:
            self.add(
                f"{path}.min_turn_radius_m",
                f"a jsbsim UAV's turn radius is its aircraft's: the {t.name} at {fmt(v)} m/s "
                f"turns on {r:.4g} m; leave the key out, got {fmt(u.turn_radius_m)}",
            )
        if _finite(u.max_turn_rate_rad_s) and abs(u.max_turn_rate_rad_s - w) > 0.01 * w:
            self.add(
                f"{path}.max_turn_rate_dps",
                f"a jsbsim UAV turns as its aircraft does: the {t.name} at {fmt(v)} m/s, "
                f"banking at most {fmt(ac.MAX_BANK_DEG)} deg, turns at "
                f"{math.degrees(w):.3g} deg/s (radius {ac.turn_radius_m(v):.4g} m); leave "
                f"the key out, got {fmt(math.degrees(u.max_turn_rate_rad_s))}",
            )

    def _task(self, t: Task, path: str, capable: set[str]) -> None:
        if not t.id:
            self.add(f"{path}.id", "must not be empty")
        self.point(f"{path}.position", t.position)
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
            self.at_most(f"events[{i}].at_s", e.at_s, TIME_MAX_S, " s")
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
        points = [
            (p, xy)
            for p, xy in points
            if len(xy) == 2 and _finite(*xy) and max(abs(xy[0]), abs(xy[1])) <= COORD_MAX_M
        ]
        a = s.area_m
        if a is not None and len(a) == 4 and _finite(*a) and a[0] < a[2] and a[1] < a[3]:
            for path, (x, y) in points:
                if not (a[0] <= x <= a[2] and a[1] <= y <= a[3]):
                    area = "[" + ", ".join(fmt(v) for v in a) + "]"
                    self.add(path, f"{_fmt_xy((x, y))} is outside area_m {area}")
        if not valid_obstacles or not (_finite(s.margin_m) and 0 <= s.margin_m <= LENGTH_MAX_M):
            return
        ids = [o.id for o in s.obstacles]
        if valid_obstacles == list(range(len(ids))) and len(set(ids)) == len(ids):
            # the run's own geometry (built here once, shared with the planner and drawing)
            omap = geometry_of(s).map
            self._index_of = {oid: i for i, oid in enumerate(ids)}
        else:  # some obstacles are broken: the scenario will not run, map the others
            omap = ObstacleMap(
                {str(i): s.obstacles[i].shape() for i in valid_obstacles}, margin=s.margin_m
            )
            self._index_of = {str(i): i for i in valid_obstacles}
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
                    f"'{self.s.obstacles[i].id}'"
                    for i in sorted(self._index_of[k] for k in comps[reg[0]].sources)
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
        near = sorted(
            (self.s.obstacles[i].shape().distance(pt), i)
            for i in (self._index_of[k] for k in sources)
        )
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
