"""Seeded random scenarios that always validate.

:func:`generate_scenario` draws, from ``numpy.random.default_rng(seed)`` only:

- obstacles that look like buildings (rotated rectangles and L-shapes) and no-fly zones
  (convex-ish star polygons), each kept ``corridor`` metres beyond its margin from every
  other obstacle and from the edge of the area, so inflated obstacles never merge and
  the free space is one connected region (no enclosed pockets);
- UAV starts and tasks in free space, with clearance from the inflated obstacles of at
  least a turn diameter (starts) or a turn radius (tasks), apart from each other, each
  UAV heading roughly towards the middle of the area;
- pop-up threat zones kept at least ``3 * R + margin`` (``R`` the largest minimum turn
  radius, at least 2 m) clear of every UAV start and task, over the first
  ``sweep_s`` seconds of their motion for the moving ones (speed 10-30 % of the
  slowest UAV), so a fixed-wing that detects one at sensor range can turn away.

Without ``area`` the square area grows with the counts so that density stays sane
(about a third of the area is covered by obstacles and their corridors). When the
random placement runs out of attempts the area is enlarged by 20 % and the draw
continues with the same generator, so the result depends on the inputs only.
Coordinates are rounded to centimetres, headings to whole degrees.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import shapely
from shapely import affinity
from shapely.geometry import Point as ShapelyPoint
from shapely.geometry import Polygon, box

from uavfleet.errors import InputError
from uavfleet.geometry import DEFAULT_MARGIN_M, ObstacleIndex, inflate_one
from uavfleet.scenario.validate import (
    COORD_MAX_M,
    LENGTH_MAX_M,
    MAX_TASKS,
    MAX_UAVS,
    MAX_ZONES,
    SEED_MAX,
    SPEED_MAX_MPS,
    validate_scenario,
)
from uavfleet.world import (
    DEFAULT_TURN_RATE_RAD_S,
    Obstacle,
    PopUp,
    Ring,
    Scenario,
    SimConfig,
    Task,
    UAVSpec,
    VehicleKind,
)

Area = tuple[float, float, float, float]


class _Retry(Exception):
    """Placement ran out of attempts in the current area."""


def _ring(poly: Polygon) -> Ring:
    """Exterior vertices (counter-clockwise, not closed), rounded to 1 cm."""
    poly = shapely.geometry.polygon.orient(poly, 1.0)
    coords = list(poly.exterior.coords)[:-1]
    return tuple((round(float(x), 2), round(float(y), 2)) for x, y in coords)


def _building(rng: np.random.Generator, size: float) -> Polygon:
    """A rotated rectangle or L-shape about the origin, about ``size`` m across."""
    w = size * rng.uniform(0.5, 1.0)
    h = size * rng.uniform(0.3, 0.8)
    if rng.random() < 0.5:
        shape = box(-w / 2, -h / 2, w / 2, h / 2)
    else:
        t = rng.uniform(0.35, 0.55)  # arm thickness as a fraction
        a = box(-w / 2, -h / 2, w / 2, -h / 2 + t * h)
        b = box(-w / 2, -h / 2, -w / 2 + t * w, h / 2)
        shape = Polygon(shapely.union(a, b).simplify(0.0).exterior)
    return affinity.rotate(shape, float(rng.uniform(0.0, 180.0)), origin=(0, 0))


def _zone(rng: np.random.Generator, size: float, k_min: int = 5, k_max: int = 9) -> Polygon:
    """A convex-ish star polygon about the origin, radius about ``size / 2`` m."""
    k = int(rng.integers(k_min, k_max + 1))
    gaps = rng.uniform(0.6, 1.4, size=k)
    ang = np.cumsum(gaps) / gaps.sum() * 2 * math.pi + rng.uniform(0, 2 * math.pi)
    r = size / 2 * rng.uniform(0.75, 1.0, size=k)
    return Polygon(np.column_stack([r * np.cos(ang), r * np.sin(ang)]))


def _sample_xy(rng: np.random.Generator, area: Area, inset: float) -> tuple[float, float]:
    x0, y0, x1, y1 = area
    x = rng.uniform(x0 + inset, x1 - inset)
    y = rng.uniform(y0 + inset, y1 - inset)
    return (round(float(x), 2), round(float(y), 2))


def generate_scenario(
    uavs: int,
    tasks: int,
    obstacles: int,
    popups: int,
    seed: int,
    *,
    area: Sequence[float] | None = None,
    margin: float = DEFAULT_MARGIN_M,
    moving_fraction: float = 0.25,
    kind: VehicleKind | str = VehicleKind.FIXED_WING,
    speed_mps: float = 5.0,
    max_turn_rate_dps: float | None = None,
    obstacle_size_m: float = 20.0,
    corridor_m: float = 3.0,
    sweep_s: float = 60.0,
    name: str | None = None,
    sim: SimConfig | None = None,
) -> Scenario:
    """A random scenario (see the module doc); same arguments, same scenario.

    ``area``: ``[xmin, ymin, xmax, ymax]`` (m), or None to size it from the counts;
    ``margin``: safety margin (m); ``moving_fraction``: share of pop-ups that move;
    ``kind``, ``speed_mps``, ``max_turn_rate_dps``: the (identical) UAVs;
    ``obstacle_size_m``: typical obstacle extent (m); ``corridor_m``: free gap kept
    between inflated obstacles (m); ``sweep_s``: how long (s) a moving pop-up must stay
    clear of starts and tasks. Raises :class:`InputError` for impossible arguments or
    when a given ``area`` is too small for the counts.
    """
    _check_args(uavs, tasks, obstacles, popups, margin, speed_mps, moving_fraction)
    _check_more(seed, kind, area)
    vkind = VehicleKind(kind)
    turn = (
        math.radians(max_turn_rate_dps)
        if max_turn_rate_dps is not None
        else DEFAULT_TURN_RATE_RAD_S[vkind]
    )
    if not (math.isfinite(turn) and turn > 0):
        raise InputError(f"max_turn_rate_dps: must be > 0, got {max_turn_rate_dps}")
    radius = speed_mps / turn if vkind is VehicleKind.FIXED_WING else 0.0
    rng = np.random.default_rng(seed)
    if area is None:
        cur = _auto_area(uavs, tasks, obstacles, popups, margin, radius, obstacle_size_m)
        grow = True
    else:
        if len(area) != 4 or not (area[0] < area[2] and area[1] < area[3]):
            raise InputError(f"area: expected [xmin, ymin, xmax, ymax] with min < max, got {area}")
        cur = (float(area[0]), float(area[1]), float(area[2]), float(area[3]))
        grow = False
    for _ in range(30):
        try:
            s = _draw(
                rng,
                cur,
                uavs=uavs,
                tasks=tasks,
                obstacles=obstacles,
                popups=popups,
                margin=margin,
                moving_fraction=moving_fraction,
                kind=vkind,
                speed=speed_mps,
                turn=turn,
                radius=radius,
                size=obstacle_size_m,
                corridor=corridor_m,
                sweep_s=sweep_s,
                name=name or f"random-u{uavs}-t{tasks}-o{obstacles}-p{popups}-s{seed}",
                seed=seed,
                sim=sim or SimConfig(),
            )
        except _Retry:
            if not grow:
                raise InputError(
                    f"area: {list(cur)} is too small for {uavs} UAVs, {tasks} tasks, "
                    f"{obstacles} obstacles and {popups} pop-ups; enlarge it or omit it"
                ) from None
            x0, y0, x1, y1 = cur
            cur = (x0, y0, x0 + (x1 - x0) * 1.2, y0 + (y1 - y0) * 1.2)
            cur = tuple(round(v, 1) for v in cur)  # type: ignore[assignment]
            continue
        return validate_scenario(s, source="generated scenario")
    raise InputError("could not place everything even after enlarging the area 30 times")


def _check_more(seed: int, kind: VehicleKind | str, area: Sequence[float] | None) -> None:
    problems = []
    if isinstance(seed, bool) or not isinstance(seed, int | np.integer):
        problems.append(f"seed: must be an integer, got {seed!r}")
    elif not 0 <= seed <= SEED_MAX:
        problems.append(f"seed: must be in [0, 2**63 - 1], got {seed}")
    kinds = [k.value for k in VehicleKind]
    if kind not in kinds:
        problems.append(f"kind: must be one of {', '.join(kinds)}, got {kind!r}")
    if area is not None:
        try:
            ok = len(area) == 4 and all(
                math.isfinite(float(v)) and abs(float(v)) <= COORD_MAX_M for v in area
            )
        except (TypeError, ValueError):
            ok = False
        if not ok:
            problems.append(
                f"area: expected 4 finite numbers [xmin, ymin, xmax, ymax] within "
                f"±{COORD_MAX_M:g} m, got {area!r}"
            )
    if problems:
        raise InputError("; ".join(problems))


def _check_args(
    uavs: int,
    tasks: int,
    obstacles: int,
    popups: int,
    margin: float,
    speed: float,
    moving_fraction: float,
) -> None:
    problems = []
    if uavs < 1:
        problems.append(f"uavs: must be >= 1, got {uavs}")
    elif uavs > MAX_UAVS:
        problems.append(f"uavs: must be <= {MAX_UAVS}, got {uavs}")
    for n, v in (("tasks", tasks), ("obstacles", obstacles), ("popups", popups)):
        if v < 0:
            problems.append(f"{n}: must be >= 0, got {v}")
    if tasks > MAX_TASKS:
        problems.append(f"tasks: must be <= {MAX_TASKS}, got {tasks}")
    if obstacles + popups > MAX_ZONES:
        problems.append(f"obstacles + popups: at most {MAX_ZONES}, got {obstacles + popups}")
    if not (math.isfinite(margin) and 0 <= margin <= LENGTH_MAX_M):
        problems.append(f"margin: must be in [0, {LENGTH_MAX_M:g}] m, got {margin}")
    if not (math.isfinite(speed) and 0 < speed <= SPEED_MAX_MPS):
        problems.append(f"speed_mps: must be in (0, {SPEED_MAX_MPS:g}] m/s, got {speed}")
    if not 0.0 <= moving_fraction <= 1.0:
        problems.append(f"moving_fraction: must be in [0, 1], got {moving_fraction}")
    if problems:
        raise InputError("; ".join(problems))


def _auto_area(
    uavs: int, tasks: int, obstacles: int, popups: int, margin: float, radius: float, size: float
) -> Area:
    """A square (m) whose side grows with the counts, anchored at the origin."""
    obstacle_fp = (size + 2 * margin + 3.0) ** 2 / 0.35
    point_fp = (2 * max(radius, 3.0) + 2 * margin) ** 2 * 2.0
    popup_fp = (size * 0.6 + 2 * (3 * max(radius, 2.0) + margin)) ** 2 * 0.5
    total = obstacles * obstacle_fp + (uavs + tasks) * point_fp + popups * popup_fp
    side = max(100.0, math.sqrt(total))
    side = math.ceil(side / 10.0) * 10.0
    return (0.0, 0.0, side, side)


def _draw(
    rng: np.random.Generator,
    area: Area,
    *,
    uavs: int,
    tasks: int,
    obstacles: int,
    popups: int,
    margin: float,
    moving_fraction: float,
    kind: VehicleKind,
    speed: float,
    turn: float,
    radius: float,
    size: float,
    corridor: float,
    sweep_s: float,
    name: str,
    seed: int,
    sim: SimConfig,
) -> Scenario:
    x0, y0, x1, y1 = area
    side = min(x1 - x0, y1 - y0)
    gap = 2 * margin + corridor  # raw-to-raw distance that keeps inflated ones apart
    border = margin + corridor
    inner = box(x0 + border, y0 + border, x1 - border, y1 - border)
    placed: list[Polygon] = []
    obs: list[Obstacle] = []
    attempts = 0
    while len(obs) < obstacles:
        attempts += 1
        if attempts > 200 + 60 * obstacles:
            raise _Retry
        sz = float(min(size * rng.uniform(0.6, 1.4), side / 3))
        is_building = bool(rng.random() < 0.7)
        shape = _building(rng, sz) if is_building else _zone(rng, sz)
        cx, cy = _sample_xy(rng, area, 0.0)
        poly = Polygon(_ring(affinity.translate(shape, cx, cy)))
        if not poly.is_valid or not inner.contains(poly):
            continue
        if any(poly.distance(p) < gap for p in placed):
            continue
        placed.append(poly)
        kind_name = "building" if is_building else "nofly"
        obs.append(Obstacle(id=f"{kind_name}{len(obs) + 1}", polygon=_ring(poly)))
    index = ObstacleIndex([inflate_one(p, margin) for p in placed])

    def clear_of_obstacles(xy: tuple[float, float], need: float) -> bool:
        return index.is_free(xy) and index.clearance(xy) >= need

    r_eff = max(radius, 2.0)
    sep = max(sim.separation_m, 1.0)
    start_clear = max(2 * radius, 3.0)
    task_clear = max(radius, 2.0, sim.task_radius_m)
    inset = margin + 1.0
    cx, cy = (x0 + x1) / 2, (y0 + y1) / 2

    uav_specs: list[UAVSpec] = []
    attempts = 0
    while len(uav_specs) < uavs:
        attempts += 1
        if attempts > 200 + 100 * uavs:
            raise _Retry
        xy = _sample_xy(rng, area, inset)
        if not clear_of_obstacles(xy, start_clear):
            continue
        if any(math.dist(xy, u.position) < 4 * sep + 2 * radius for u in uav_specs):
            continue
        toward = math.degrees(math.atan2(cy - xy[1], cx - xy[0]))
        heading = round(toward + float(rng.uniform(-45, 45))) % 360
        uav_specs.append(
            UAVSpec(
                id=f"uav{len(uav_specs) + 1}",
                position=xy,
                heading_rad=math.radians(heading),
                speed_mps=float(speed),
                kind=kind,
                max_turn_rate_rad_s=turn,
            )
        )

    task_list: list[Task] = []
    attempts = 0
    while len(task_list) < tasks:
        attempts += 1
        if attempts > 200 + 100 * tasks:
            raise _Retry
        xy = _sample_xy(rng, area, inset)
        if not clear_of_obstacles(xy, task_clear):
            continue
        if any(math.dist(xy, t.position) < 4 * sim.task_radius_m + 2.0 for t in task_list):
            continue
        if any(math.dist(xy, u.position) < 2 * sim.task_radius_m + 2.0 for u in uav_specs):
            continue
        task_list.append(Task(id=f"t{len(task_list) + 1}", position=xy))

    keep_clear = [ShapelyPoint(u.position) for u in uav_specs]
    keep_clear += [ShapelyPoint(t.position) for t in task_list]
    clear_d = 3 * r_eff + margin
    pops: list[PopUp] = []
    n_moving = round(popups * moving_fraction)
    moving_flags = [i < n_moving for i in range(popups)]
    rng.shuffle(moving_flags)
    horizon = max(side / speed, 30.0)  # about the time to cross the area
    attempts = 0
    while len(pops) < popups:
        attempts += 1
        if attempts > 300 + 100 * popups:
            raise _Retry
        sz = float(min(size * rng.uniform(0.4, 0.9), side / 4))
        px, py = _sample_xy(rng, area, 0.0)
        poly = Polygon(_ring(affinity.translate(_zone(rng, sz, 5, 8), px, py)))
        if not poly.is_valid or not inner.contains(poly):
            continue
        if any(poly.distance(p) < gap for p in placed):
            continue
        if any(poly.distance(q.shape_at(q.appears_s)) < gap for q in pops):
            continue
        vel = (0.0, 0.0)
        if moving_flags[len(pops)]:
            vmag = speed * float(rng.uniform(0.1, 0.3))
            ang = float(rng.uniform(0, 2 * math.pi))
            vel = (round(vmag * math.cos(ang), 2), round(vmag * math.sin(ang), 2))
            if vel == (0.0, 0.0):
                vel = (0.01, 0.0)
        swept = poly
        if vel != (0.0, 0.0):
            moved = affinity.translate(poly, vel[0] * sweep_s, vel[1] * sweep_s)
            swept = shapely.convex_hull(shapely.union(poly, moved))
        if any(swept.distance(p) < clear_d for p in keep_clear):
            continue
        appears = round(float(rng.uniform(0.1, 1.0)) * horizon, 1)
        pops.append(
            PopUp(
                id=f"threat{len(pops) + 1}",
                polygon=_ring(poly),
                appears_s=appears,
                velocity_mps=vel,
            )
        )

    return Scenario(
        name=name,
        description=(
            f"Random scenario (uavfleet generate --uavs {uavs} --tasks {tasks} "
            f"--obstacles {obstacles} --popups {popups} --seed {seed})."
        ),
        margin_m=float(margin),
        uavs=tuple(uav_specs),
        tasks=tuple(task_list),
        obstacles=tuple(obs),
        popups=tuple(pops),
        area_m=area,
        sim=sim,
    )
