"""The negotiation over a lossy, late link (assignment/lossy.py): never two UAVs on one
task whatever is lost, the lossless outcome once messages get through, same seed -> same
result; and the simulator's use of it."""

from __future__ import annotations

import math
from collections import Counter
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from uavfleet.assignment.lossy import negotiate_lossy
from uavfleet.assignment.negotiation import NegotiationAssigner, negotiate
from uavfleet.environment import CommsConfig, LossyChannel, SeedTree

LOSSES = (0.0, 0.1, 0.5, 0.9)


def channel(loss: float, seed: int, latency_s: float = 0.2) -> LossyChannel[Any]:
    return LossyChannel(CommsConfig(loss=loss, latency_s=latency_s), SeedTree(seed).rng("comms"))


@st.composite
def problems(draw: Any) -> tuple[np.ndarray, dict[int, int | None]]:
    """A cost matrix (some entries infeasible, ties possible) and current tasks."""
    n = draw(st.integers(1, 6))
    m = draw(st.integers(0, 8))
    cost = st.one_of(st.sampled_from([math.inf, 1.0, 2.0]), st.floats(0, 100, allow_nan=False))
    mat = np.array([[draw(cost) for _ in range(m)] for _ in range(n)]).reshape(n, m)
    cur: dict[int, int | None] = {}
    free = list(range(m))
    for i in range(n):  # each UAV flies a different task now, or none
        j = draw(st.sampled_from([None, *free])) if free else None
        cur[i] = j
        if j is not None:
            free.remove(j)
    return mat, cur


def flown(assignment: dict[Any, Any]) -> list[Any]:
    return [t for t in assignment.values() if t is not None]


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(problems(), st.sampled_from(LOSSES), st.integers(0, 2**32), st.integers(1, 6))
def test_never_two_uavs_on_a_task_even_when_the_budget_runs_out(
    p: tuple[np.ndarray, dict[int, int | None]], loss: float, seed: int, max_epochs: int
) -> None:
    mat, cur = p
    r = negotiate_lossy(mat, channel(loss, seed), current=cur, max_epochs=max_epochs)
    tasks = flown(dict(r.assignment))
    assert len(tasks) == len(set(tasks)), r
    ground = flown(dict(r.ground))
    assert len(ground) == len(set(ground)), r
    for u, t in r.assignment.items():
        # a UAV flies what the ground's table gives it, its current task, or nothing
        assert t is None or t == r.ground[u] or t == cur[u], (u, t, r)
        if t is not None:
            assert math.isfinite(mat[u, t]) or t == cur[u]


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(problems(), st.sampled_from(LOSSES), st.integers(0, 2**32))
def test_once_messages_get_through_the_outcome_is_the_lossless_one(
    p: tuple[np.ndarray, dict[int, int | None]], loss: float, seed: int
) -> None:
    mat, cur = p
    r = negotiate_lossy(mat, channel(loss, seed), current=cur, max_epochs=5000)
    assert r.complete, r
    assert dict(r.assignment) == negotiate(mat)  # the greedy/stable matching, ties included
    assert dict(r.ground) == dict(r.assignment)
    # the property itself: an open task any loitering UAV could fly is not left behind
    n, m = mat.shape
    taken = set(flown(dict(r.assignment)))
    for j in range(m):
        if j not in taken:
            for i in range(n):
                assert not (r.assignment[i] is None and math.isfinite(mat[i, j])), (i, j, r)


@pytest.mark.parametrize("loss", LOSSES)
def test_many_seeds_per_loss_rate(loss: float) -> None:
    """A sweep besides hypothesis: 200 seeds per loss rate, 5 x 7 problems with ties."""
    incomplete = 0
    for seed in range(200):
        rng = np.random.default_rng(seed)
        mat = rng.integers(1, 6, size=(5, 7)).astype(float)
        mat[rng.random((5, 7)) < 0.2] = math.inf
        r = negotiate_lossy(mat, channel(loss, seed))
        tasks = flown(dict(r.assignment))
        assert len(tasks) == len(set(tasks))
        if r.complete:
            assert dict(r.assignment) == negotiate(mat)
        else:
            incomplete += 1
    if loss <= 0.5:
        assert incomplete == 0  # 400 epochs per phase are plenty up to 50 % loss


def test_loss_costs_messages_and_epochs() -> None:
    mat = np.random.default_rng(3).random((5, 8)) * 100
    seen = {}
    for loss in LOSSES:
        r = negotiate_lossy(mat, channel(loss, 1), max_epochs=5000)
        assert r.complete
        seen[loss] = (r.epochs, r.messages, r.lost)
    assert seen[0.0][2] == 0
    assert seen[0.0][0] < seen[0.5][0] < seen[0.9][0]
    assert seen[0.1][2] > 0


def test_a_dead_link_keeps_every_uav_on_its_task() -> None:
    mat = np.array([[1.0, 5.0, 3.0], [2.0, 1.0, 9.0]])
    r = negotiate_lossy(mat, channel(1.0, 0), current={0: 1, 1: None}, max_epochs=20)
    assert not r.complete
    assert dict(r.assignment) == {0: 1, 1: None}
    assert dict(r.ground) == {0: 1, 1: None}
    assert r.lost == r.messages > 0


def test_a_uav_never_heard_keeps_its_task_and_nobody_else_takes_it() -> None:
    """uav 0 is cheapest for task 0 but it flies task 1; if the ground never hears uav 0,
    task 1 stays its own and uav 1 may not take it."""
    mat = np.array([[1.0, 2.0], [3.0, 1.0]])

    class DeafTo0(LossyChannel[Any]):
        def send(self, t_s: float, message: Any) -> bool:
            if getattr(message, "uav", None) == 0:
                self.sent += 1
                self.dropped += 1
                return False
            return super().send(t_s, message)

    ch = DeafTo0(CommsConfig(loss=0.0, latency_s=0.1), SeedTree(0).rng("c"))
    r = negotiate_lossy(mat, ch, current={0: 1, 1: None}, max_epochs=10)
    assert dict(r.assignment) == {0: 1, 1: 0}
    assert not r.complete


def test_same_seed_same_result_and_seeds_matter() -> None:
    mat = np.random.default_rng(5).random((4, 6)) * 100
    a = negotiate_lossy(mat, channel(0.5, 11))
    b = negotiate_lossy(mat, channel(0.5, 11))
    assert a == b
    runs = {negotiate_lossy(mat, channel(0.5, s)).epochs for s in range(10)}
    assert len(runs) > 1  # the losses follow the seed


def test_latency_is_two_per_epoch_of_mission_time() -> None:
    mat = np.random.default_rng(2).random((3, 4))
    r = negotiate_lossy(mat, channel(0.1, 4, latency_s=0.25), t0_s=10.0)
    assert r.duration_s == pytest.approx(r.epochs * 0.5)
    assert r.complete and dict(r.assignment) == negotiate(mat)


def test_labels_and_bad_budget() -> None:
    r = negotiate_lossy(
        {"u2": {"A": 1.0, "B": 2.0}, "u1": {"A": 1.5, "B": 9.0}},
        channel(0.1, 0),
        current={"u1": "A"},
    )
    assert dict(r.assignment) == {"u1": "B", "u2": "A"}
    with pytest.raises(ValueError, match="max_epochs"):
        negotiate_lossy(np.ones((1, 1)), channel(0.1, 0), max_epochs=0)


# -- the assigner and the simulator ----------------------------------------------------------


def test_assigner_without_a_lossy_link_is_the_paper_negotiation() -> None:
    from uavfleet.assignment.base import Agent, AssignmentProblem
    from uavfleet.assignment.costs import EuclideanCosts
    from uavfleet.world import Task

    prob = AssignmentProblem(
        agents=(Agent("u1", (0.0, 0.0)), Agent("u2", (10.0, 0.0))),
        tasks=(Task("a", (1.0, 0.0)), Task("b", (9.0, 0.0)), Task("c", (50.0, 0.0))),
    )
    plain = NegotiationAssigner().assign(prob, EuclideanCosts())
    perfect = NegotiationAssigner(channel=channel(0.0, 0, latency_s=0.0))
    lossy = NegotiationAssigner(channel=channel(0.5, 0))
    assert plain.comms is None
    assert perfect.assign(prob, EuclideanCosts()).comms is None
    got = lossy.assign(prob, EuclideanCosts())
    assert dict(got.tasks) == dict(plain.tasks) == {"u1": "a", "u2": "b"}
    assert got.comms is not None and got.comms["complete"] is True


def _decisions(trace: Any) -> list[tuple[float, str, dict[str, Any]]]:
    """Every event but its wall-clock timings."""
    return [
        (e.t_s, e.type, {k: v for k, v in e.data.items() if not k.endswith("_ms")})
        for e in trace.events
    ]


def _held(trace: Any) -> list[dict[str, Any]]:
    return [e.data["assignment"] for e in trace.events if e.type == "AssignmentHeld"]


@pytest.mark.parametrize("loss", [0.1, 0.5])
def test_a_lossy_mission_completes_without_double_assignment(loss: float) -> None:
    from uavfleet import api

    scenario = api.load_scenario("scenarios/paper_simulation.yaml")
    runs = []
    for _ in range(2):
        assigner = NegotiationAssigner(channel=channel(loss, 7))
        runs.append(api.simulate(scenario, seed=7, assigner=assigner))
    trace = runs[0]
    s = trace.summary
    assert s["tasks_completed"] == s["tasks_total"]
    for held in _held(trace):
        c = Counter(t for t in held.values() if t is not None)
        assert all(v == 1 for v in c.values()), held
    comms = [e.data["comms"] for e in trace.events if e.type == "AssignmentHeld"]
    assert comms and sum(c["lost"] for c in comms) > 0
    assert _decisions(runs[1]) == _decisions(trace)  # same seed, same run
    assert np.array_equal(runs[1].states, trace.states, equal_nan=True)


def test_an_unreached_uav_makes_the_simulator_ask_again() -> None:
    from uavfleet import api

    scenario = api.load_scenario("scenarios/paper_simulation.yaml")
    assigner = NegotiationAssigner(channel=channel(0.9, 3), max_epochs=2)
    trace = api.simulate(scenario, seed=3, assigner=assigner)
    held = [e for e in trace.events if e.type == "AssignmentHeld"]
    assert any(not e.data["comms"]["complete"] for e in held)
    assert any(e.data["trigger"] == "comms_retry" for e in held)
    for e in held:
        c = Counter(t for t in e.data["assignment"].values() if t is not None)
        assert all(v == 1 for v in c.values())


# -- central assigners, awards over the lossy link -------------------------------------------


@st.composite
def central_problems(draw: Any) -> Any:
    from uavfleet.assignment.base import Agent, AssignmentProblem
    from uavfleet.world import Task

    n, m = draw(st.integers(1, 5)), draw(st.integers(0, 7))
    xy = st.tuples(st.floats(0, 100), st.floats(0, 100))
    tasks = tuple(Task(f"t{j}", draw(xy)) for j in range(m))
    free = [t.id for t in tasks]
    agents = []
    for i in range(n):
        cur = draw(st.sampled_from([None, *free])) if free else None
        if cur is not None:
            free.remove(cur)
        agents.append(Agent(f"u{i}", draw(xy), current_task=cur))
    return AssignmentProblem(agents=tuple(agents), tasks=tasks)


@pytest.mark.parametrize("name", ["hungarian", "sequence"])
@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(prob=central_problems(), loss=st.sampled_from(LOSSES), seed=st.integers(0, 2**32))
def test_central_assigners_over_the_link(name: str, prob: Any, loss: float, seed: int) -> None:
    from uavfleet.assignment.base import ASSIGNERS
    from uavfleet.assignment.costs import EuclideanCosts
    from uavfleet.assignment.lossy import OverLossyLink
    from uavfleet.sim.components import register_defaults
    from uavfleet.world import AssignmentConfig

    register_defaults()
    inner = ASSIGNERS.make(name, AssignmentConfig(), 1)
    want = inner.assign(prob, EuclideanCosts())
    for max_epochs, must_complete in ((2, False), (5000, True)):
        got = OverLossyLink(inner, channel(loss, seed), max_epochs).assign(prob, EuclideanCosts())
        flown_ = [t for t in got.tasks.values() if t is not None]
        assert len(flown_) == len(set(flown_)), got
        assert got.comms is not None
        current = {a.id: a.current_task for a in prob.agents}
        for u, t in got.tasks.items():
            assert (
                t is None or t == want.tasks.get(u) or t == current[u] or not got.comms["complete"]
            )
        if must_complete:
            assert got.comms["complete"]
            assert dict(got.tasks) == {a.id: want.tasks.get(a.id) for a in prob.agents}
            for u, r in got.routes.items():
                assert r[0] == got.tasks[u]


def test_a_dead_link_keeps_central_awards_from_nobody() -> None:
    from uavfleet.assignment.base import Agent, AssignmentProblem
    from uavfleet.assignment.costs import EuclideanCosts
    from uavfleet.assignment.hungarian import HungarianAssigner
    from uavfleet.assignment.lossy import OverLossyLink
    from uavfleet.world import Task

    prob = AssignmentProblem(
        agents=(Agent("u1", (0.0, 0.0), current_task="b"), Agent("u2", (9.0, 0.0))),
        tasks=(Task("a", (1.0, 0.0)), Task("b", (9.0, 0.0))),
    )
    got = OverLossyLink(HungarianAssigner(), channel(1.0, 0), 10).assign(prob, EuclideanCosts())
    assert dict(got.tasks) == {"u1": "b", "u2": None}
    assert got.comms is not None and got.comms["complete"] is False


def test_components_hand_the_run_s_lossy_link_to_the_assigner() -> None:
    from types import SimpleNamespace

    from uavfleet.assignment.lossy import OverLossyLink
    from uavfleet.environment import EnvironmentConfig
    from uavfleet.sim.components import comms_channel, make_assigner
    from uavfleet.world import AssignmentConfig

    def scen(alg: str, loss: float) -> Any:
        env = EnvironmentConfig(comms=CommsConfig(loss=loss, latency_s=0.2))
        return SimpleNamespace(assignment=AssignmentConfig(algorithm=alg), environment=env)

    assert comms_channel(scen("negotiation", 0.0), 1) is not None  # latency alone is a link
    calm = SimpleNamespace(assignment=AssignmentConfig(), environment=EnvironmentConfig())
    assert comms_channel(calm, 1) is None
    neg = make_assigner(scen("negotiation", 0.1), 1)  # type: ignore[arg-type]
    assert isinstance(neg, NegotiationAssigner) and neg.channel is not None
    assert neg.channel.config.loss == 0.1
    hun = make_assigner(scen("hungarian", 0.1), 1)  # type: ignore[arg-type]
    assert isinstance(hun, OverLossyLink)
    plain = make_assigner(calm, 1)  # type: ignore[arg-type]
    assert isinstance(plain, NegotiationAssigner) and plain.channel is None
    # the channel's losses follow the run's seed tree: same seed, same draws
    a, b = comms_channel(scen("negotiation", 0.5), 7), comms_channel(scen("negotiation", 0.5), 7)
    assert a is not None and b is not None
    assert [a.send(0.0, k) for k in range(50)] == [b.send(0.0, k) for k in range(50)]
