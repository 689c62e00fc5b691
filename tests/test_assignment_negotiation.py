"""The paper's negotiation: Fig. 1, the greedy-matching equivalence, properties."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from uavfleet.assignment import (
    ASSIGNERS,
    Agent,
    AssignmentProblem,
    EuclideanCosts,
    NegotiationAssigner,
    negotiate,
    negotiate_detailed,
)
from uavfleet.assignment.negotiation import negotiate_counts
from uavfleet.errors import InputError, UAVFleetError
from uavfleet.world import AssignmentConfig, Task

FIG1 = {
    "UAV1": {"A": 40.68, "B": 47.10, "C": 44.00},
    "UAV2": {"A": 40.96, "B": 46.30, "C": 41.60},
    "UAV3": {"A": 48.20, "B": 45.76, "C": 42.09},
}


def greedy(mat: np.ndarray) -> dict[int, int | None]:
    """Oracle: take the cheapest remaining finite (cost, uav, task) pair until none is left."""
    n, m = mat.shape
    pairs = sorted(
        (mat[i, j], i, j) for i in range(n) for j in range(m) if math.isfinite(mat[i, j])
    )
    out: dict[int, int | None] = dict.fromkeys(range(n))
    used: set[int] = set()
    for _, i, j in pairs:
        if out[i] is None and j not in used:
            out[i] = j
            used.add(j)
    return out


def test_fig1_ends_as_in_the_paper_after_two_negotiations():
    res = negotiate_detailed(FIG1)
    assert dict(res.assignment) == {"UAV1": "A", "UAV2": "C", "UAV3": "B"}
    assert res.rounds == 2
    first, second, third = res.log
    assert first.bids == (("UAV1", "A", 40.68), ("UAV2", "A", 40.96), ("UAV3", "C", 42.09))
    assert dict(first.conflicts) == {"A": ("UAV1", "UAV2")}
    assert first.winners["A"] == "UAV1" and first.winners["C"] == "UAV3"
    assert second.bids == (("UAV2", "C", 41.60),)
    assert dict(second.conflicts) == {"C": ("UAV2", "UAV3")}
    assert second.displaced == ("UAV3",)
    assert third.bids == (("UAV3", "B", 45.76),) and not third.conflicts
    assert res.exchanges == 3 and res.messages == 5 and res.deliveries == 10
    assert dict(res.costs) == {"UAV1": 40.68, "UAV2": 41.60, "UAV3": 45.76}


def test_matrix_input_with_labels_and_default_labels():
    mat = [[40.68, 47.10, 44.00], [40.96, 46.30, 41.60], [48.20, 45.76, 42.09]]
    assert negotiate(mat, uavs=["UAV1", "UAV2", "UAV3"], tasks=["A", "B", "C"]) == {
        "UAV1": "A",
        "UAV2": "C",
        "UAV3": "B",
    }
    assert negotiate(np.array(mat)) == {0: 0, 1: 2, 2: 1}


def test_spare_uavs_loiter_and_infeasible_is_never_taken():
    out = negotiate({"a": {"t": 1.0}, "b": {"t": 2.0}, "c": {"t": math.inf}})
    assert out == {"a": "t", "b": None, "c": None}


def test_ties_go_to_lower_uav_then_lower_task():
    assert negotiate({"b": {"x": 1.0, "y": 1.0}, "a": {"x": 1.0, "y": 1.0}}) == {"a": "x", "b": "y"}


@pytest.mark.parametrize(
    "bad",
    [
        [1.0, 2.0],
        [[math.nan]],
        [[-math.inf]],
    ],
)
def test_bad_matrices_are_input_errors(bad):
    with pytest.raises(InputError):
        negotiate(bad)


def test_label_count_mismatch_names_the_field():
    with pytest.raises(UAVFleetError, match="tasks"):
        negotiate([[1.0, 2.0]], tasks=["a"])


def _cost_rows(max_uavs: int, min_tasks: int, max_tasks: int, max_cost: int):  # type: ignore[no-untyped-def]
    """Cost matrices (rows of UAVs, columns of tasks) of whole costs up to ``max_cost``,
    ties likely, some pairs infeasible (inf)."""
    return st.integers(1, max_uavs).flatmap(
        lambda n: st.integers(min_tasks, max_tasks).flatmap(
            lambda m: st.lists(
                st.lists(
                    st.one_of(st.integers(0, max_cost).map(float), st.just(math.inf)),
                    min_size=m,
                    max_size=m,
                ),
                min_size=n,
                max_size=n,
            )
        )
    )


costs_st = _cost_rows(6, 1, 7, 5)


@settings(max_examples=200, deadline=None)
@given(costs_st)
def test_negotiation_equals_greedy_cheapest_pair_first_even_with_ties(rows):
    mat = np.array(rows, dtype=float)
    res = negotiate_detailed(mat)
    assert dict(res.assignment) == greedy(mat)
    taken = [t for t in res.assignment.values() if t is not None]
    assert len(taken) == len(set(taken))
    for u, t in res.assignment.items():
        if t is not None:
            assert math.isfinite(mat[u, t])
    # maximality: no idle UAV has a feasible free task
    for u, t in res.assignment.items():
        if t is None:
            assert all(not math.isfinite(mat[u, j]) or j in taken for j in range(mat.shape[1]))
    assert res.messages == sum(len(e.bids) for e in res.log)
    assert negotiate_detailed(mat) == res


big_costs_st = _cost_rows(30, 0, 40, 8)


@settings(max_examples=300, deadline=None)
@given(st.one_of(costs_st, big_costs_st))
def test_counting_driver_equals_the_agents_exchange_for_exchange(rows):
    """The assigner's driver (one shared claim map) against the agents' own exchange: the
    same assignment, costs and counts, ties and infeasible pairs included."""
    mat = np.array(rows, dtype=float).reshape(len(rows), -1)
    slow = negotiate_detailed(mat)
    fast = negotiate_counts(mat)
    assert dict(fast.assignment) == dict(slow.assignment)
    assert dict(fast.costs) == dict(slow.costs)
    assert (fast.rounds, fast.exchanges, fast.messages, fast.deliveries) == (
        slow.rounds,
        slow.exchanges,
        slow.messages,
        slow.deliveries,
    )


def test_counting_driver_on_random_real_costs_and_labels():
    rng = np.random.default_rng(7)
    for trial in range(40):
        n, m = int(rng.integers(1, 60)), int(rng.integers(1, 120))
        mat = rng.uniform(0.0, 100.0, (n, m)).round(int(rng.integers(0, 3)))
        mat[rng.random((n, m)) < 0.1] = math.inf
        uavs = [f"u{k}" for k in rng.permutation(n)]
        tasks = [int(k) if trial % 2 else f"t{k}" for k in rng.permutation(m)]
        slow = negotiate_detailed(mat, uavs=uavs, tasks=tasks)
        fast = negotiate_counts(mat, uavs=uavs, tasks=tasks)
        assert dict(fast.assignment) == dict(slow.assignment)
        assert dict(fast.costs) == dict(slow.costs)
        assert (fast.rounds, fast.messages, fast.deliveries) == (
            slow.rounds,
            slow.messages,
            slow.deliveries,
        )


def test_assigner_respects_capabilities_and_is_registered():
    agents = (
        Agent("u1", (0.0, 0.0), frozenset({"camera"})),
        Agent("u2", (1.0, 0.0)),
    )
    tasks = (Task("t1", (1.0, 0.0), "camera"), Task("t2", (0.0, 0.5)))
    p = AssignmentProblem(agents, tasks, AssignmentConfig(character_costs={"camera": 100.0}))
    a = ASSIGNERS.get("negotiation")().assign(p, EuclideanCosts())
    # greedy: u1's cheapest is t2 (0.5 m); u2 cannot do t1, so t1 waits (Hungarian would not)
    assert dict(a.tasks) == {"u1": "t2", "u2": None}
    assert a.costs["u1"] == pytest.approx(0.5)
    p2 = AssignmentProblem(agents, tasks[:1], p.config)
    a2 = NegotiationAssigner().assign(p2, EuclideanCosts())
    assert dict(a2.tasks) == {"u1": "t1", "u2": None}
    assert a2.costs["u1"] == pytest.approx(1.0 + 100.0)
    assert ASSIGNERS.get("negotiation") is NegotiationAssigner  # the registered one
