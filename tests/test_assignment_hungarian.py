"""Hungarian matching against a brute-force oracle (all permutations, n <= 7)."""

from __future__ import annotations

import itertools
import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from uavfleet.assignment import Agent, AssignmentProblem, EuclideanCosts
from uavfleet.assignment.hungarian import HungarianAssigner, optimal_matching
from uavfleet.world import Task


def brute_force(mat: np.ndarray) -> tuple[int, float]:
    """(most feasible pairs, least total cost among those) over every injective matching."""
    n, m = mat.shape
    best = (0, 0.0)
    if n <= m:
        for perm in itertools.permutations(range(m), n):
            pairs = [(i, perm[i]) for i in range(n)]
            best = _better(best, mat, pairs)
    else:
        for perm in itertools.permutations(range(n), m):
            pairs = [(perm[j], j) for j in range(m)]
            best = _better(best, mat, pairs)
    return best


def _better(best: tuple[int, float], mat: np.ndarray, pairs) -> tuple[int, float]:
    ok = [(i, j) for i, j in pairs if math.isfinite(mat[i, j])]
    cand = (len(ok), sum(mat[i, j] for i, j in ok))
    if cand[0] > best[0] or (cand[0] == best[0] and cand[1] < best[1] - 1e-9):
        return cand
    return best


mats = st.integers(1, 6).flatmap(
    lambda n: st.integers(1, 7).flatmap(
        lambda m: st.lists(
            st.lists(
                st.one_of(
                    st.floats(0.0, 100.0, allow_nan=False),
                    st.integers(0, 3).map(float),
                    st.just(math.inf),
                ),
                min_size=m,
                max_size=m,
            ),
            min_size=n,
            max_size=n,
        )
    )
)


@settings(max_examples=200, deadline=None)
@given(mats)
def test_hungarian_equals_brute_force(rows):
    mat = np.array(rows, dtype=float)
    match = optimal_matching(mat)
    assert len(set(match.values())) == len(match)
    assert all(math.isfinite(mat[i, j]) for i, j in match.items())
    count, total = brute_force(mat)
    assert len(match) == count
    assert math.isclose(sum(mat[i, j] for i, j in match.items()), total, abs_tol=1e-7)


def test_hungarian_beats_greedy_where_greedy_strands_a_task():
    agents = (Agent("u1", (0.0, 0.0), frozenset({"camera"})), Agent("u2", (1.0, 0.0)))
    tasks = (Task("t1", (1.0, 0.0), "camera"), Task("t2", (0.0, 0.5)))
    a = HungarianAssigner().assign(AssignmentProblem(agents, tasks), EuclideanCosts())
    assert dict(a.tasks) == {"u1": "t1", "u2": "t2"}
    assert a.costs["u2"] == math.hypot(1.0, 0.5)
