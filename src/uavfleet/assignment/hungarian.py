"""The optimal one-task-per-UAV matching per event (scipy's ``linear_sum_assignment``).

Objective: first assign as many UAVs as feasibly possible, then minimise the sum of the
Eq. 1 costs ``J`` over the assigned pairs. Infeasible pairs (``J = inf``) are replaced by a
penalty larger than any feasible matching's total, so the solver never prefers one, and
are dropped from the result.
"""

from __future__ import annotations

import time

import numpy as np
import numpy.typing as npt
from scipy.optimize import linear_sum_assignment

from uavfleet.assignment.base import ASSIGNERS, Assignment, AssignmentProblem, CostOracle
from uavfleet.assignment.costs import cost_matrix


def optimal_matching(costs: npt.ArrayLike) -> dict[int, int]:
    """``{row: column}`` of a maximum-cardinality, then minimum-sum matching over the
    finite entries of ``costs`` (rows: UAVs, columns: tasks; ``inf``: infeasible)."""
    mat = np.asarray(costs, dtype=np.float64)
    if mat.size == 0:
        return {}
    finite = np.isfinite(mat)
    if not finite.any():
        return {}
    vals = mat[finite]
    k = min(mat.shape)
    # larger than (max - min) summed over any k pairs: one more feasible pair always wins
    penalty = (float(vals.max()) - float(vals.min()) + 1.0) * (k + 1) + abs(float(vals.max()))
    filled = np.where(finite, mat, penalty)
    rows, cols = linear_sum_assignment(filled)
    return {int(r): int(c) for r, c in zip(rows, cols, strict=True) if finite[r, c]}


@ASSIGNERS.register("hungarian")
class HungarianAssigner:
    """Optimal one-task matching per event on the Eq. 1 costs (baseline for the negotiation)."""

    def assign(self, problem: AssignmentProblem, costs: CostOracle) -> Assignment:
        t0 = time.perf_counter()
        j, _ = cost_matrix(problem, costs)
        match = optimal_matching(j)
        tasks: dict[str, str | None] = {a.id: None for a in problem.agents}
        won: dict[str, float] = {}
        for r, c in match.items():
            uid = problem.agents[r].id
            tasks[uid] = problem.tasks[c].id
            won[uid] = float(j[r, c])
        return Assignment(tasks=tasks, costs=won, compute_s=time.perf_counter() - t0)
