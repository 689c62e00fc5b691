"""What the exact planner buys over the paper's Algorithm 1 (§4): the same queries through
:class:`~uavfleet.planning.PaperPlanner` and :class:`~uavfleet.planning.IntersectionPlanner`
on the paper simulation's map and on seeded random maps, and the Fig. 3 picture.

Lengths (m) and everything counted are the same for the same scenario and seeds; the
compute times (ms, wall clock, each query timed alone on planners built once per map, so
the exact planner's caches warm up as it goes, as in a mission) change from run to run.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from uavfleet.errors import MissingExtraError
from uavfleet.planning import IntersectionPlanner, PaperPlanner
from uavfleet.planning._common import ObstaclesLike
from uavfleet.planning.random_maps import map_side, random_obstacles
from uavfleet.world import Point, Scenario

# The Fig. 3 query on the paper simulation's map: corner to corner, across all ten obstacles.
FIG3_START: Point = (5.0, 5.0)
FIG3_GOAL: Point = (110.0, 110.0)
# Random maps of the comparison: (obstacles, seed).
RANDOM_MAPS: tuple[tuple[int, int], ...] = ((15, 1), (40, 2))
QUERIES = 30  # start/goal pairs per map
QUERY_SEED = 2024


@dataclass(frozen=True)
class GapRow:
    """One map: ``queries`` pairs with both endpoints free, ``detours`` of them with the
    straight line blocked; over the detours, the paper's length / the exact length
    (median and max; ``longer``: how many are longer by more than 1e-9), the median compute
    time of each planner (ms) and their ratio, and the dead ends the exact planner
    answered (``fallbacks``)."""

    map: str
    obstacles: int
    margin_m: float
    queries: int
    detours: int
    longer: int
    median_ratio: float
    max_ratio: float
    paper_ms: float
    exact_ms: float
    fallbacks: int

    @property
    def time_ratio(self) -> float:
        return self.paper_ms / self.exact_ms if self.exact_ms > 0 else float("nan")


@dataclass(frozen=True)
class PlannerComparison:
    """The gap table's rows, and the Fig. 3 picture (None without matplotlib) with its
    query's lengths (m) and search sizes."""

    rows: tuple[GapRow, ...]
    figure: Path | None
    fig3_paper_m: float
    fig3_exact_m: float
    fig3_candidates: int
    fig3_expanded: int
    fig3_closed: int


def free_queries(
    planner: PaperPlanner, lo: Point, hi: Point, n: int, seed: int
) -> list[tuple[Point, Point]]:
    """``n`` start/goal pairs drawn uniformly in the box ``lo``-``hi`` (m) with both ends
    free, from ``seed``."""
    rng = np.random.default_rng(seed)
    idx = planner.obstacle_map.index
    out: list[tuple[Point, Point]] = []
    while len(out) < n:
        a, b = (tuple(float(v) for v in rng.uniform(lo, hi)) for _ in range(2))
        pa, pb = (a[0], a[1]), (b[0], b[1])
        if idx.is_free(pa) and idx.is_free(pb):
            out.append((pa, pb))
    return out


def gap_row(
    name: str,
    obstacles: ObstaclesLike,
    margin: float,
    queries: Sequence[tuple[Point, Point]],
) -> GapRow:
    """Run ``queries`` through both planners over ``obstacles`` (see :class:`GapRow`)."""
    paper = PaperPlanner(obstacles, margin_m=margin)
    exact = IntersectionPlanner(paper.obstacle_map)
    ratios: list[float] = []
    pms: list[float] = []
    ems: list[float] = []
    for a, b in queries:
        t0 = time.perf_counter()
        r = paper.plan(a, b)
        t1 = time.perf_counter()
        q = exact.plan(a, b)
        t2 = time.perf_counter()
        if not (r.ok and q.ok) or len(q.path) <= 2:
            continue
        ratios.append(r.length / q.length)
        pms.append(1e3 * (t1 - t0))
        ems.append(1e3 * (t2 - t1))
    arr = np.asarray(ratios) if ratios else np.ones(1)
    return GapRow(
        map=name,
        obstacles=len(paper.obstacle_map),
        margin_m=margin,
        queries=len(queries),
        detours=len(ratios),
        longer=int(np.sum(arr > 1 + 1e-9)) if ratios else 0,
        median_ratio=float(np.median(arr)),
        max_ratio=float(np.max(arr)),
        paper_ms=float(np.median(pms)) if pms else 0.0,
        exact_ms=float(np.median(ems)) if ems else 0.0,
        fallbacks=paper.fallbacks,
    )


def compare_planners(scenario: Scenario, out: Path | None) -> PlannerComparison:
    """The gap table on ``scenario``'s map (its known obstacles and margin) and on
    :data:`RANDOM_MAPS`, and the Fig. 3 picture written to ``out/candidates.png`` when
    ``out`` is given and matplotlib is installed."""
    obs = {o.id: o.shape() for o in scenario.obstacles}
    margin = scenario.margin_m
    x0, y0, x1, y1 = scenario.area_m if scenario.area_m is not None else (0, 0, 120, 120)
    probe = PaperPlanner(obs, margin_m=margin)
    rows = [
        gap_row(
            f"{scenario.name} (the paper's simulation)",
            obs,
            margin,
            free_queries(probe, (x0, y0), (x1, y1), QUERIES, QUERY_SEED),
        )
    ]
    for n, seed in RANDOM_MAPS:
        rng = np.random.default_rng(seed)
        ring = random_obstacles(n, rng)
        side = map_side(n)
        p = PaperPlanner(ring, margin_m=margin)
        rows.append(
            gap_row(
                f"random, seed {seed}",
                ring,
                margin,
                free_queries(p, (0.0, 0.0), (side, side), QUERIES, QUERY_SEED),
            )
        )
    from uavfleet.viz.candidates import CandidateSearches, save_candidates_png, searches

    figure: Path | None = None
    found: CandidateSearches | None = None
    if out is not None:
        try:
            out.mkdir(parents=True, exist_ok=True)
            figure, found = save_candidates_png(
                scenario, out / "candidates.png", FIG3_START, FIG3_GOAL
            )
        except MissingExtraError:  # pragma: no cover - without the viz extra
            figure = None
    if found is None:
        found = searches(scenario, FIG3_START, FIG3_GOAL)
    return PlannerComparison(
        rows=tuple(rows),
        figure=figure,
        fig3_paper_m=found.paper.result.length,
        fig3_exact_m=found.exact.result.length,
        fig3_candidates=len(found.paper.candidates),
        fig3_expanded=len(found.paper.tree),
        fig3_closed=len(found.exact.tree),
    )
