"""The negotiation that asks only the pairs it needs (``negotiate_lazy``) against the one
over the whole cost matrix (``cost_matrix`` then ``negotiate_counts``): the same tasks,
the same costs bit for bit, the same rounds, exchanges and messages; on seeded matrices
with ties, infeasible pairs, capabilities and exclusions (an oracle that answers NaN
outside what it was asked, so reading an unasked pair shows), and on the planner's own
lengths over events with moving UAVs, pop-ups and new tasks. The pieces under it
(``lengths_masked``/``pair_lengths``, ``PlannerCosts.pair_costs``,
``FlyableCosts.pair_costs``, ``dubins_pairs``) give the whole matrix's numbers on the pairs they are asked."""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt
import pytest
from shapely.geometry import box

from uavfleet.assignment import _exchange
from uavfleet.assignment.base import Agent, AssignmentProblem
from uavfleet.assignment.costs import EuclideanCosts, PlannerCosts, cost_matrix
from uavfleet.assignment.negotiation import (
    NegotiationAssigner,
    negotiate_counts,
    negotiate_lazy,
)
from uavfleet.planning import IntersectionPlanner
from uavfleet.planning.random_maps import map_side, random_obstacles, random_points
from uavfleet.sim.flyable_costs import FlyableCosts, dubins_pairs, dubins_to_points
from uavfleet.world import AssignmentConfig, Point, Task, UAVSpec, VehicleKind

Matrix = npt.NDArray[np.float64]


class MatrixOracle:
    """Travel costs from a fixed matrix (rows: ``origins`` in order, columns: the
    destinations in order), never below the straight line; ``costs_masked`` answers NaN
    outside the mask and counts the pairs asked."""

    def __init__(self, origins: list[Point], dests: list[Point], d: Matrix) -> None:
        self.o = {p: i for i, p in enumerate(origins)}
        self.t = {p: j for j, p in enumerate(dests)}
        self.d = d
        self.asked = 0

    def _sub(self, origins: list[Point], dests: list[Point]) -> Matrix:
        return self.d[np.ix_([self.o[p] for p in origins], [self.t[p] for p in dests])]

    def costs(self, origins: list[Point], dests: list[Point]) -> Matrix:
        return np.array(self._sub(origins, dests), copy=True)

    def costs_masked(self, origins: list[Point], dests: list[Point], mask: object) -> Matrix:
        m = np.asarray(mask, dtype=bool)
        self.asked += int(m.sum())
        return np.where(m, self._sub(origins, dests), math.nan)

    def pair_costs(self, origins: list[Point], dests: list[Point]) -> object:
        return lambda mask: self.costs_masked(origins, dests, mask)

    def path(self, a: Point, b: Point) -> tuple[Point, ...]:
        return (a, b)


def _problem(rng: np.random.Generator, n: int, m: int) -> tuple[AssignmentProblem, Matrix]:
    """A problem with ``n`` UAVs and ``m`` tasks on a small integer grid (ties in the
    straight distances), typed tasks, exclusions, and path lengths at or above the
    straight line (some exactly on it, some inf, some rounded to ties)."""
    side = float(rng.integers(3, 40))
    pos = [(float(x), float(y)) for x, y in rng.integers(0, int(side), (n + m, 2))]
    # distinct points (the oracle is keyed by point)
    seen: set[Point] = set()
    pts: list[Point] = []
    for p in pos:
        while p in seen:
            p = (p[0] + 0.5 + float(rng.integers(0, 3)), p[1] + 0.25)
        seen.add(p)
        pts.append(p)
    types = ["cam", "drop", None]
    tasks = tuple(
        Task(id=f"t{k:02d}", position=pts[n + k], type=types[int(rng.integers(0, 3))])
        for k in range(m)
    )
    agents = []
    for i in range(int(n)):
        caps = frozenset(t for t in ("cam", "drop") if rng.random() < 0.7)
        excl = frozenset(t.id for t in tasks if rng.random() < 0.05)
        agents.append(
            Agent(
                id=f"u{int(rng.integers(0, 1000)):03d}-{i}",
                position=pts[i],
                capabilities=caps,
                excluded_tasks=excl,
            )
        )
    rng.shuffle(agents)  # not in id order
    a = np.asarray([ag.position for ag in agents])
    b = np.asarray([t.position for t in tasks])
    straight = np.hypot(a[:, None, 0] - b[None, :, 0], a[:, None, 1] - b[None, :, 1])
    kind = rng.random(straight.shape)
    d = np.where(kind < 0.3, straight, straight * (1.0 + rng.random(straight.shape)))
    d = np.where((kind > 0.5) & (kind < 0.7), np.ceil(d), d)  # ties
    d = np.where(kind > 0.97, math.inf, d)
    cfg = AssignmentConfig(
        w_d=float(rng.choice([1.0, 0.5, 2.0, 0.0])),
        w_c=float(rng.choice([1.0, 0.0, 3.0])),
        character_costs={"cam": float(rng.integers(0, 5)), "drop": 2.5},
    )
    return AssignmentProblem(agents=tuple(agents), tasks=tasks, config=cfg, t_s=0.0), d


def _full(problem: AssignmentProblem, oracle: object) -> object:
    j, _ = cost_matrix(problem, oracle)  # type: ignore[arg-type]
    return negotiate_counts(
        j, uavs=[a.id for a in problem.agents], tasks=[t.id for t in problem.tasks]
    )


def _same_result(a: object, b: object) -> None:
    for f in ("assignment", "rounds", "exchanges", "messages", "deliveries"):
        assert getattr(a, f) == getattr(b, f), f
    ca, cb = a.costs, b.costs  # type: ignore[attr-defined]
    assert list(ca) == list(cb)
    assert all(np.float64(ca[k]).tobytes() == np.float64(cb[k]).tobytes() for k in ca)


@pytest.mark.parametrize("seed", range(300))
def test_lazy_equals_the_whole_matrix_on_seeded_problems(seed: int) -> None:
    rng = np.random.default_rng(9100 + seed)
    n, m = int(rng.integers(1, 14)), int(rng.integers(1, 30))
    problem, d = _problem(rng, n, m)
    origins = [a.position for a in problem.agents]
    dests = [t.position for t in problem.tasks]
    oracle = MatrixOracle(origins, dests, d)
    got = negotiate_lazy(problem, oracle, chunk=int(rng.integers(1, 5)))
    assert got is not None
    _same_result(got, _full(problem, oracle))
    assert oracle.asked <= n * m


def test_lazy_asks_few_pairs_when_tasks_are_many() -> None:
    """The point of it: with many more tasks than UAVs, most pairs are never asked."""
    rng = np.random.default_rng(4)
    pts = [(float(x), float(y)) for x, y in rng.uniform(0, 1000, (220, 2))]
    agents = tuple(Agent(id=f"u{i:02d}", position=pts[i]) for i in range(20))
    tasks = tuple(Task(id=f"t{k:03d}", position=pts[20 + k]) for k in range(200))
    problem = AssignmentProblem(agents=agents, tasks=tasks, config=AssignmentConfig(), t_s=0.0)
    straight = EuclideanCosts().costs(pts[:20], pts[20:])
    oracle = MatrixOracle(pts[:20], pts[20:], straight * 1.2)
    got = negotiate_lazy(problem, oracle)
    assert got is not None
    _same_result(got, _full(problem, oracle))
    assert oracle.asked < 0.25 * 20 * 200


def test_lazy_declines_without_pairs_or_with_negative_distance_weight() -> None:
    rng = np.random.default_rng(1)
    problem, d = _problem(rng, 3, 4)
    oracle = MatrixOracle(
        [a.position for a in problem.agents], [t.position for t in problem.tasks], d
    )
    plain = EuclideanCosts()
    del_masked = type("NoPairs", (), {"costs": plain.costs, "path": plain.path})()
    assert negotiate_lazy(problem, del_masked) is None  # type: ignore[arg-type]
    neg = AssignmentProblem(
        agents=problem.agents,
        tasks=problem.tasks,
        config=AssignmentConfig(w_d=-1.0),
        t_s=0.0,
    )
    assert negotiate_lazy(neg, oracle) is None
    # the assigner then takes the whole matrix: the same answer either way
    a = NegotiationAssigner().assign(neg, oracle)
    j, _ = cost_matrix(neg, oracle)
    b = negotiate_counts(j, uavs=[x.id for x in neg.agents], tasks=[t.id for t in neg.tasks])
    assert a.tasks == {str(u): t for u, t in b.assignment.items()}


def test_lazy_kernel_state_starts_clean_and_finishes() -> None:
    """Fully known: one call, the same as the compiled whole-matrix driver."""
    rng = np.random.default_rng(3)
    for _ in range(50):
        n, m = int(rng.integers(1, 9)), int(rng.integers(1, 12))
        mat = np.where(rng.random((n, m)) < 0.1, np.inf, rng.integers(1, 6, (n, m)).astype(float))
        order = np.ascontiguousarray(np.argsort(mat, axis=1, kind="stable"), dtype=np.int64)
        cnt = np.isfinite(mat).sum(axis=1).astype(np.int64)
        task, rounds, ex, msgs = _exchange.exchanges(mat, order, cnt)
        t2 = np.full(n, -1, dtype=np.int64)
        counts = np.zeros(3, dtype=np.int64)
        done = _exchange.lazy_exchanges(
            mat,
            np.ones((n, m), dtype=np.bool_),
            np.zeros((n, m)),
            np.zeros((n, m), dtype=np.bool_),
            t2,
            np.full(m, np.inf),
            np.full(m, -1, dtype=np.int64),
            counts,
            np.zeros((n, m), dtype=np.bool_),
            4,
        )
        assert done
        assert t2.tolist() == task.tolist()
        assert counts.tolist() == [rounds, ex, msgs]


def _planner_costs(obs: dict[str, object]) -> tuple[IntersectionPlanner, PlannerCosts]:
    ip = IntersectionPlanner(obs, margin_m=2.0)
    return ip, PlannerCosts(ip)


@pytest.mark.parametrize("seed", range(6))
def test_lazy_on_the_planners_lengths_over_events(seed: int) -> None:
    """Two planners on the same map, one asked for whole matrices, one for pairs: over
    events with moved UAVs, a pop-up and a new task, the same assignments and costs bit
    for bit, the asked pairs' lengths equal the whole matrix's, and the same trees kept."""
    rng = np.random.default_rng(7700 + seed)
    n_obs = int(rng.integers(10, 25))
    obs = {f"o{k}": p for k, p in enumerate(random_obstacles(n_obs, rng, spacing=40.0))}
    side = map_side(n_obs, 40.0)
    pts = random_points(70, rng, side)
    ip_full, full = _planner_costs(obs)
    ip_lazy, lazy = _planner_costs(obs)
    task_pts = pts[12:]
    full.prepare(task_pts, 12)
    lazy.prepare(task_pts, 12)
    tasks = [Task(id=f"t{k:02d}", position=p) for k, p in enumerate(task_pts)]
    uav = pts[:12]
    cfg = AssignmentConfig()
    for step in range(6):
        if step == 2:
            pop = box(side * 0.3, side * 0.3, side * 0.5, side * 0.45)
            for ip, pc in ((ip_full, full), (ip_lazy, lazy)):
                ip.add_obstacle("pop", pop)
                pc.refresh()
        if step == 4:
            tasks.append(Task(id="t99", position=random_points(1, rng, side)[0]))
        agents = tuple(Agent(id=f"u{i:02d}", position=p) for i, p in enumerate(uav))
        problem = AssignmentProblem(agents=agents, tasks=tuple(tasks), config=cfg, t_s=float(step))
        got = negotiate_lazy(problem, lazy)
        assert got is not None
        _same_result(got, _full(problem, full))
        # the pairs asked so far answer as the whole matrix
        o, d = list(uav), [t.position for t in tasks]
        mask = rng.random((len(o), len(d))) < 0.3
        part = lazy.costs_masked(o, d, mask)
        whole = full.costs(o, d)
        assert np.array_equal(part[mask], whole[mask])
        assert sorted(ip_full._graph._trees) == sorted(ip_lazy._graph._trees)
        assert ip_full._graph.active == ip_lazy._graph.active  # the same choice, same call
        # drop a few tasks, move the UAVs a little
        tasks = [t for t in tasks if rng.random() > 0.15] or tasks[:1]
        uav = [(x + float(rng.normal()) * 3, y + float(rng.normal()) * 3) for x, y in uav]


@pytest.mark.parametrize("min_pairs", [1, 256, 10_000])
def test_first_event_starts_the_trees_when_the_whole_matrix_would(min_pairs: int) -> None:
    """The first query of a map decides whether the trees are used from the pairs the
    whole matrix would search: the lazy side makes the same choice (from a few blocked
    lines) and then answers the same, asking fewer pairs."""
    rng = np.random.default_rng(31)
    obs = {f"o{k}": p for k, p in enumerate(random_obstacles(30, rng, spacing=35.0))}
    side = map_side(30, 35.0)
    pts = random_points(110, rng, side)
    ips = [IntersectionPlanner(obs, margin_m=2.0, graph_min_pairs=min_pairs) for _ in "ab"]
    full, lazy = (PlannerCosts(ip) for ip in ips)
    agents = tuple(Agent(id=f"u{i:02d}", position=p) for i, p in enumerate(pts[:20]))
    tasks = tuple(Task(id=f"t{k:02d}", position=p) for k, p in enumerate(pts[20:]))
    problem = AssignmentProblem(agents=agents, tasks=tasks, config=AssignmentConfig(), t_s=0.0)
    got = negotiate_lazy(problem, lazy)
    assert got is not None
    _same_result(got, _full(problem, full))
    assert ips[0]._graph.active == ips[1]._graph.active == (min_pairs <= 256)
    assert ips[0].searched_pairs == ips[1].searched_pairs
    if ips[1]._graph.active:
        kept = sum(int(np.isfinite(r).sum()) for r in lazy._rows.values())
        assert kept < 0.5 * len(agents) * len(tasks)


def test_lengths_masked_waits_for_the_trees_and_then_matches() -> None:
    rng = np.random.default_rng(12)
    obs = {f"o{k}": p for k, p in enumerate(random_obstacles(15, rng, spacing=40.0))}
    side = map_side(15, 40.0)
    pts = random_points(60, rng, side)
    ip = IntersectionPlanner(obs, margin_m=2.0, graph_min_pairs=100_000)
    ref = IntersectionPlanner(obs, margin_m=2.0, graph_min_pairs=1)
    o, d = pts[:20], pts[20:]
    mask = rng.random((20, 40)) < 0.4
    assert ip.lengths_masked(o, d, mask) is None  # the trees are not in use yet
    whole = ref.lengths(o, d)
    ip.graph_min_pairs = 1
    ip.lengths(o, d)
    o2 = [(x + 1.5, y - 0.5) for x, y in o]
    part = ip.lengths_masked(o2, d, mask)
    assert part is not None
    assert np.array_equal(part[mask], ref.lengths(o2, d)[mask])
    assert np.isinf(part[~mask]).all()
    assert whole.shape == part.shape


def test_flyable_costs_masked_equal_the_matrix_on_the_asked_pairs() -> None:
    rng = np.random.default_rng(5)
    obs = {f"o{k}": p for k, p in enumerate(random_obstacles(12, rng, spacing=40.0))}
    side = map_side(12, 40.0)
    pts = random_points(40, rng, side)
    o, d = pts[:10], pts[10:]
    whole_ip, part_ip = (
        IntersectionPlanner(obs, margin_m=2.0),
        IntersectionPlanner(obs, margin_m=2.0),
    )
    whole = FlyableCosts(PlannerCosts(whole_ip), None)  # type: ignore[arg-type]
    part = FlyableCosts(PlannerCosts(part_ip), None)  # type: ignore[arg-type]
    for c in (whole, part):
        c.costs(pts[30:], pts[:30])  # the trees in use on both
    spec = UAVSpec("f", (0.0, 0.0), 0.0, 18.0, VehicleKind.FIXED_WING)
    poses = {p: (spec, float(rng.uniform(-3, 3))) for p in o[::2]}
    whole.observe_poses(poses)
    part.observe_poses(poses)
    mask = rng.random((10, 30)) < 0.5
    got = part.costs_masked(o, d, mask)
    want = whole.costs(o, d)
    assert np.array_equal(got[mask], want[mask])
    assert (want[::2] >= whole.base.costs(o, d)[::2]).all()


def test_dubins_pairs_equal_the_matrix_bit_for_bit() -> None:
    rng = np.random.default_rng(0)
    for trial in range(300):
        k, n = int(rng.integers(1, 40)), int(rng.integers(1, 300))
        p = rng.uniform(-500, 500, (k, 2))
        h = rng.uniform(-7, 7, k)
        r = rng.uniform(5, 80, k)
        g = rng.uniform(-500, 500, (n, 2))
        if trial % 3 == 0:  # goals near the poses: inside turning circles too
            g[: n // 2] = p[rng.integers(0, k, n // 2)] + rng.normal(0, 30, (n // 2, 2))
        whole = dubins_to_points(p, h, r, g)
        ii, jj = np.nonzero(rng.random((k, n)) < rng.random())
        assert np.array_equal(dubins_pairs(p[ii], h[ii], r[ii], g[jj]), whole[ii, jj])
