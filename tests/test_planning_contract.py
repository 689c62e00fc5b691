"""The Planner contract, run over every registered planner."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

import uavfleet.planning  # noqa: F401  (registers the planners)
from uavfleet.errors import InputError, UAVFleetError
from uavfleet.planning import PLANNERS, Planner, PlanStatus, make_planner
from uavfleet.planning.random_maps import map_side, random_obstacles, random_points

NAMES = PLANNERS.names()
N_OBS = 15


@pytest.fixture(scope="module")
def world() -> tuple[list, list]:
    rng = np.random.default_rng(7)
    obs = random_obstacles(N_OBS, rng)
    pts = random_points(60, rng, map_side(N_OBS))
    return obs, pts


@pytest.fixture(scope="module", params=NAMES)
def planner(request: pytest.FixtureRequest, world: tuple[list, list]) -> Planner:
    return make_planner(request.param, world[0], margin_m=2.0)


def _queries(planner: Planner, pts: list) -> list[tuple]:
    idx = planner.obstacle_map.index
    free = [p for p in pts if idx.is_free(p)]
    return list(zip(free[::2], free[1::2], strict=False))


def _plen(path: tuple) -> float:
    return sum(math.dist(a, b) for a, b in itertools.pairwise(path))


def test_registry_has_both() -> None:
    assert {"intersection", "visibility_graph"} <= set(NAMES)


def test_is_a_planner(planner: Planner) -> None:
    assert isinstance(planner, Planner)


def test_paths_start_end_free_and_measured(planner: Planner, world: tuple[list, list]) -> None:
    idx = planner.obstacle_map.index
    qs = _queries(planner, world[1])
    assert len(qs) >= 15
    n_detour = 0
    for a, b in qs:
        r = planner.plan(a, b)
        assert r.status is PlanStatus.EXACT, (a, b, r.status)
        assert r.path[0] == a and r.path[-1] == b
        p = np.asarray(r.path)
        assert idx.segments_free(p[:-1], p[1:]).all()
        assert r.length == pytest.approx(_plen(r.path), rel=1e-12)
        assert r.length >= math.dist(a, b) - 1e-9
        n_detour += len(r.path) > 2
    assert n_detour >= 3  # the map makes the planner work


def test_reversal_gives_the_same_length(planner: Planner, world: tuple[list, list]) -> None:
    # a planner that is not shortest (``shortest = False``) may differ by direction, but
    # neither direction beats the exact planner
    exact = make_planner("visibility_graph", world[0], margin_m=2.0)
    for a, b in _queries(planner, world[1])[:12]:
        f, r = planner.plan(a, b), planner.plan(b, a)
        if getattr(type(planner), "shortest", True):
            assert f.length == pytest.approx(r.length, rel=1e-9)
        else:
            best = exact.plan(a, b).length
            assert min(f.length, r.length) >= best * (1 - 1e-9)


def test_lengths_matrix_matches_plans(planner: Planner, world: tuple[list, list]) -> None:
    qs = _queries(planner, world[1])
    origins = [a for a, _ in qs[:4]] + [(-1e3, -1e3)]
    dests = [b for _, b in qs[:6]]
    m = planner.lengths(origins, dests)
    assert m.shape == (5, 6)
    for i, o in enumerate(origins):
        for j, d in enumerate(dests):
            assert m[i, j] == pytest.approx(planner.plan(o, d).length, rel=1e-9)


def test_budget_zero_times_out_and_none_does_not(
    planner: Planner, world: tuple[list, list]
) -> None:
    a, b = _queries(planner, world[1])[0]
    assert planner.plan(a, b, budget_s=0.0).status is PlanStatus.TIMEOUT
    assert planner.plan(a, b, budget_s=60.0).status is PlanStatus.EXACT
    assert planner.plan(a, b).status is PlanStatus.EXACT


def test_invalid_endpoints_are_statuses(planner: Planner) -> None:
    c = planner.obstacle_map.polygons[0].representative_point()
    inside = (c.x, c.y)
    out = (-500.0, -500.0)
    r = planner.plan(inside, out)
    assert r.status is PlanStatus.INVALID_START and not r.ok and r.path == ()
    assert r.length == math.inf
    assert planner.plan(out, inside).status is PlanStatus.INVALID_GOAL


def test_bad_point_is_a_clear_error(planner: Planner) -> None:
    with pytest.raises(InputError, match="start"):
        planner.plan((math.nan, 0.0), (1.0, 1.0))
    with pytest.raises(InputError, match="goal"):
        planner.plan((0.0, 0.0), (1.0,))  # type: ignore[arg-type]


@pytest.mark.parametrize("name", NAMES)
def test_add_and_remove_obstacle(name: str) -> None:
    p = make_planner(name, {"a": [(0, 0), (10, 0), (10, 10), (0, 10)]}, margin_m=1.0)
    a, b = (20.0, -20.0), (20.0, 30.0)
    assert p.plan(a, b).length == pytest.approx(50.0)
    p.add_obstacle("wall", [(10, 4), (30, 4), (30, 6), (10, 6)])
    r = p.plan(a, b)
    assert r.ok and r.length > 50.0 + 1.0
    assert p.obstacle_map.index.segments_free(np.asarray(r.path[:-1]), np.asarray(r.path[1:])).all()
    p.remove_obstacle("wall")
    assert p.plan(a, b).length == pytest.approx(50.0)
    with pytest.raises(UAVFleetError, match="ghost"):
        p.remove_obstacle("ghost")


@pytest.mark.parametrize("name", NAMES)
def test_bad_obstacles_name_the_field(name: str) -> None:
    with pytest.raises(InputError, match=r"obstacles\[1\]"):
        make_planner(name, [[(0, 0), (1, 0), (1, 1)], [(0, 0), (1, 1)]], margin_m=0.0)
    with pytest.raises(InputError, match="margin_m"):
        make_planner(name, [], margin_m=-1.0)


def test_unknown_planner_is_a_clear_error() -> None:
    with pytest.raises(InputError, match="known: "):
        make_planner("nope", [])


def _build(name: str, obs: list, **kw: float) -> Planner:
    if name == "flyable":
        from uavfleet.planning.flyable import FlyablePlanner

        return FlyablePlanner(obs, turn_radius_m=3.0, **kw)  # type: ignore[return-value]
    return PLANNERS.get(name)(obs, **kw)  # type: ignore[no-any-return]


@pytest.mark.parametrize("name", [*NAMES, "flyable"])
def test_old_margin_keyword_warns_and_plans_the_same(name: str) -> None:
    obs = [[(0, 0), (10, 0), (10, 10), (0, 10)], [(20, -5), (24, -5), (24, 30), (20, 30)]]
    with pytest.warns(FutureWarning, match="'margin' is deprecated, use 'margin_m'") as got:
        old = _build(name, obs, margin=3.5)
    assert [w.filename for w in got] == [__file__]  # points at the caller
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        new = _build(name, obs, margin_m=3.5)
    default = _build(name, obs)
    assert old.obstacle_map.margin == new.obstacle_map.margin == 3.5
    assert default.obstacle_map.margin != 3.5  # the keyword was not ignored
    for a, b in [((-8.0, 5.0), (30.0, 5.0)), ((5.0, -8.0), (5.0, 40.0))]:
        if name == "flyable":
            ro, rn = old.plan(a, 0.0, b), new.plan(a, 0.0, b)  # type: ignore[call-arg]
        else:
            ro, rn = old.plan(a, b), new.plan(a, b)
        assert ro.status == rn.status and ro.length == rn.length and ro.path == rn.path
        assert ro.length > math.dist(a, b)  # the obstacles are in the way


def test_make_planner_old_margin_keyword_warns() -> None:
    with pytest.warns(FutureWarning, match="make_planner") as got:
        p = make_planner("intersection", [[(0, 0), (1, 0), (1, 1)]], margin=0.25)
    assert [w.filename for w in got] == [__file__]
    assert p.obstacle_map.margin == 0.25
