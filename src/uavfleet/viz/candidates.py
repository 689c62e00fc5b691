"""Candidate paths and the chosen path of one query, like the paper's Fig. 3.

Two panels on the same map: the paper's Algorithm 1 (:class:`~uavfleet.planning.PaperPlanner`:
every candidate segment it put in the open list, thin and solid; the waypoints it expanded,
bolder; the points ``x_m`` where a line first met an obstacle, crosses) and the exact
:class:`~uavfleet.planning.IntersectionPlanner` (the corners its lazy A* closed, each joined
to the corner it was reached from). The path each planner returns is dashed, as the paper
draws its solved path. Coordinates in metres, local east-north frame.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from shapely.geometry import Polygon

from uavfleet.planning.paper import Search
from uavfleet.viz._common import MARGIN_EDGE, OBSTACLE_FACE, new_figure, polygon_path
from uavfleet.world import Point, Scenario

if TYPE_CHECKING:
    from matplotlib.figure import Figure

CANDIDATE_COLOUR = "#9ecae1"
TREE_COLOUR = "#1f77b4"
PATH_COLOUR = "#d62728"
HIT_COLOUR = "#ff7f0e"


@dataclass(frozen=True)
class CandidateSearches:
    """The two searches of one query (start and goal in m) drawn by :func:`candidates_figure`."""

    start: Point
    goal: Point
    paper: Search
    exact: Search


def searches(scenario: Scenario, start: Point, goal: Point) -> CandidateSearches:
    """Run both planners over ``scenario``'s known obstacles (inflated by its margin)."""
    from uavfleet.geometry import geometry_of
    from uavfleet.planning import IntersectionPlanner, PaperPlanner
    from uavfleet.planning.paper import exact_search

    g = geometry_of(scenario)  # the scenario's one inflated map, a copy for each planner
    paper = PaperPlanner(g.planner_map()).search(start, goal)
    exact = exact_search(IntersectionPlanner(g.planner_map()), start, goal)
    return CandidateSearches(start, goal, paper, exact)


def _panel(
    ax: Any,
    raws: list[Polygon],
    inflated: list[Polygon],
    s: Search,
    start: Point,
    goal: Point,
    title: str,
) -> None:
    from matplotlib.collections import LineCollection
    from matplotlib.patches import PathPatch

    for p in inflated:
        ax.add_patch(PathPatch(polygon_path(p), facecolor="none", edgecolor=MARGIN_EDGE, lw=0.8))
    for p in raws:
        ax.add_patch(PathPatch(polygon_path(p), facecolor=OBSTACLE_FACE, edgecolor="none"))
    if s.candidates:
        ax.add_collection(
            LineCollection(s.candidates, colors=CANDIDATE_COLOUR, linewidths=0.8, zorder=2)
        )
    if s.tree:
        ax.add_collection(LineCollection(s.tree, colors=TREE_COLOUR, linewidths=1.4, zorder=3))
    if s.hits:
        hx, hy = zip(*s.hits, strict=True)
        ax.plot(hx, hy, "x", color=HIT_COLOUR, ms=5, mew=1.2, zorder=4, label="$x_m$")
    r = s.result
    if r.path:
        px, py = zip(*r.path, strict=True)
        ax.plot(px, py, "--", color=PATH_COLOUR, lw=2.2, zorder=5, label="chosen path")
    ax.plot(*start, "o", color="black", ms=7, zorder=6)
    ax.plot(*goal, "*", color="black", ms=12, zorder=6)
    ax.annotate("start", start, textcoords="offset points", xytext=(6, 4), fontsize=9)
    ax.annotate("goal", goal, textcoords="offset points", xytext=(6, 4), fontsize=9)
    ax.set_title(title, fontsize=10)
    ax.set_aspect("equal")
    ax.grid(True, lw=0.3, alpha=0.5)
    ax.set_xlabel("east (m)")


def candidates_figure(
    raws: list[Polygon],
    inflated: list[Polygon],
    found: CandidateSearches,
    size_px: tuple[int, int] = (1400, 720),
    dpi: int = 100,
) -> Figure:
    """The two panels (paper left, exact right) over the raw obstacles (grey) and their
    inflated, merged margins (outlined)."""
    from matplotlib.lines import Line2D

    fig = new_figure(size_px, dpi)
    axes = fig.subplots(1, 2, sharex=True, sharey=True)
    pr, er = found.paper.result, found.exact.result
    ptitle = (
        f"paper's Algorithm 1: {pr.length:.1f} m, {len(found.paper.candidates)} candidate "
        f"segments, {len(found.paper.tree)} waypoints expanded"
        + (" (exact fallback)" if found.paper.fallback else "")
    )
    etitle = f"exact planner: {er.length:.1f} m, {len(found.exact.tree)} corners closed"
    _panel(axes[0], raws, inflated, found.paper, found.start, found.goal, ptitle)
    _panel(axes[1], raws, inflated, found.exact, found.start, found.goal, etitle)
    axes[0].set_ylabel("north (m)")
    handles = [
        Line2D([], [], color=CANDIDATE_COLOUR, lw=0.8, label="candidate segments"),
        Line2D([], [], color=TREE_COLOUR, lw=1.4, label="search tree (expanded)"),
        Line2D([], [], color=PATH_COLOUR, lw=2.2, ls="--", label="chosen path"),
        Line2D([], [], color=HIT_COLOUR, marker="x", ls="", label="first hit $x_m$"),
    ]
    gap = (pr.length / er.length - 1) * 100 if er.ok and pr.ok and er.length > 0 else 0.0
    fig.legend(handles=handles, loc="lower center", ncol=4, fontsize=9, frameon=False)
    fig.suptitle(
        f"Candidate paths and chosen path (paper Fig. 3): the paper's path is {gap:.1f} % longer",
        fontsize=11,
    )
    fig.subplots_adjust(left=0.05, right=0.99, top=0.9, bottom=0.12, wspace=0.08)
    return fig


def save_candidates_png(
    scenario: Scenario,
    out: str | os.PathLike[str],
    start: Point,
    goal: Point,
    size_px: tuple[int, int] = (1400, 720),
    dpi: int = 100,
) -> tuple[Path, CandidateSearches]:
    """Run both searches over ``scenario`` from ``start`` to ``goal`` (m), write the figure
    to ``out`` (PNG) and return its path and the searches."""
    from uavfleet.geometry import geometry_of

    found = searches(scenario, start, goal)
    raws = [o.shape() for o in scenario.obstacles]
    inflated = list(geometry_of(scenario).merged)
    fig = candidates_figure(raws, inflated, found, size_px, dpi)
    path = Path(out)
    fig.savefig(path, dpi=dpi, format="png")
    return path, found
