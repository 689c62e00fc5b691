"""The path-planning section of ``paper.md`` (§4, Algorithm 1, Fig. 3): the paper's
planner against the exact one."""

from __future__ import annotations

import os
from pathlib import Path

from uavfleet.reproduce.planners import FIG3_GOAL, FIG3_START, PlannerComparison
from uavfleet.reproduce.text import _md_table


def _planning_md(cmp: PlannerComparison, root: Path) -> tuple[str, list[str]]:
    """The path-planning section: the paper's Algorithm 1 against the exact planner."""
    rows = [
        [
            r.map,
            str(r.obstacles),
            str(r.queries),
            str(r.detours),
            str(r.longer),
            f"{r.median_ratio:.4f}",
            f"{r.max_ratio:.4f}",
            f"{r.paper_ms:.2f}",
            f"{r.exact_ms:.2f}",
            f"{r.time_ratio:.2f}",
            str(r.fallbacks),
        ]
        for r in cmp.rows
    ]
    gap = 100 * (cmp.fig3_paper_m / cmp.fig3_exact_m - 1) if cmp.fig3_exact_m > 0 else 0.0
    text = [
        "## Path planning (§4, Algorithm 1, Fig. 3)",
        "",
        "The same start/goal pairs (both ends free; the table counts only the *detours*, "
        "pairs whose straight line is blocked) through the paper's Algorithm 1 as printed "
        "(`planning.algorithm: paper`) and through uavfleet's exact planner "
        "(`intersection`, the default). Length ratio: the paper's path over the shortest "
        "one; times: median compute per query, measured in this run.",
        "",
        _md_table(
            (
                "map",
                "obstacles",
                "pairs",
                "detours",
                "paper longer",
                "length ratio, median",
                "length ratio, max",
                "paper median (ms)",
                "exact median (ms)",
                "time ratio paper/exact",
                "dead ends (exact fallback)",
            ),
            rows,
        ),
    ]
    if cmp.figure is not None:
        rel = Path(os.path.relpath(cmp.figure, root)).as_posix()
        text += [
            f"![Fig. 3: candidate paths and the chosen path]({rel})",
            "",
        ]
    text += [
        f"Fig. 3 redrawn on the paper simulation's map, from {FIG3_START} to {FIG3_GOAL}: "
        f"the paper's procedure put {cmp.fig3_candidates} candidate segments in its open "
        f"list and expanded {cmp.fig3_expanded} waypoints for a {cmp.fig3_paper_m:.2f} m "
        f"path; the exact planner closed {cmp.fig3_closed} corners for {cmp.fig3_exact_m:.2f} m "
        f"({gap:.1f} % shorter than the paper's).",
        "",
    ]
    notes = [
        (
            "**Path planning.** The paper's waypoints are the two ends of the obstacle edge "
            'the line to the goal crosses first (its "boundary point[s] of [the] detected '
            'edge"), searched by A* with Eqs. 3-4; its paths therefore pass the front '
            "corners of each obstacle, and walk round rounded margins corner by corner, where "
            "the shortest path runs straight to a tangent corner. Where Algorithm 1 is silent "
            "we read it so that every path stays admissible: a candidate hidden behind another "
            "obstacle is replaced by the ends of the edge that hides it, an expanded waypoint "
            "is never expanded again (no cycles), and a dead end would be answered by the "
            'exact planner (counted above). The paper claims A* over these nodes finds "the '
            'globally optimal path"; over its own nodes it does, but those nodes do not '
            "always contain the shortest path, which is the length gap in the table."
        ),
    ]
    return ("\n".join(text), notes)
