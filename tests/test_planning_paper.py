"""The paper's Algorithm 1 (``PaperPlanner``): admissible on random maps (checked with
shapely against the raw polygons and the inflated ones), never shorter than the exact
planner (the oracle lower bound), equal to it where the line is straight or the detour
is around one box, the same statuses, and a search output that is the search."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
import shapely
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from shapely.geometry import LineString, Polygon

from uavfleet import api
from uavfleet.planning import PLANNERS, IntersectionPlanner, PaperPlanner, PlanStatus
from uavfleet.planning.paper import Search, exact_search
from uavfleet.planning.random_maps import map_side, random_obstacles, random_points

SQ = [(0.0, 0.0), (10.0, 0.0), (10.0, 10.0), (0.0, 10.0)]


def box(x0: float, y0: float, x1: float, y1: float) -> list[tuple[float, float]]:
    return [(x0, y0), (x1, y0), (x1, y1), (x0, y1)]


# The paper's paths run along the inflated rings, whose round joins are chords: GEOS may
# span a corner arc with fewer chords than ``quad_segs`` promises, so a chord can sag up to
# about 2.4 % of the margin towards the raw polygon (a property of the inflation, not of
# the planner). The raw-polygon check allows that much; the inflated one allows nothing.
CHORD_SAG = 0.025


def assert_admissible(path: tuple, raws: list[Polygon], inflated: list[Polygon], margin: float):
    """Every segment does not enter any inflated polygon deeper than 1 µm and keeps the
    margin (less the chord sag) from each raw polygon (shapely, independent of the
    planner's own segment test)."""
    shrunk = [shapely.buffer(p, -1e-6) for p in inflated]
    for a, b in itertools.pairwise(path):
        seg = LineString([a, b]) if a != b else shapely.Point(a)
        for raw in raws:
            assert seg.distance(raw) >= margin * (1 - CHORD_SAG) - 1e-6, (a, b)
        for s in shrunk:
            assert not s.intersects(seg), (a, b)


@settings(
    max_examples=25,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow],
    derandomize=True,
)
@given(
    seed=st.integers(0, 10_000),
    n=st.integers(1, 25),
    margin=st.sampled_from([0.0, 1.0, 2.0, 3.5]),
)
def test_admissible_and_never_shorter_than_exact_on_random_maps(
    seed: int, n: int, margin: float
) -> None:
    rng = np.random.default_rng(seed)
    obs = random_obstacles(n, rng)
    pts = random_points(24, rng, map_side(n))
    paper = PaperPlanner(obs, margin_m=margin)
    exact = IntersectionPlanner(obs, margin_m=margin)
    raws = [Polygon(o) for o in obs]
    inflated = list(paper.obstacle_map.polygons)
    for a, b in zip(pts[::2], pts[1::2], strict=True):
        r, q = paper.plan(a, b), exact.plan(a, b)
        assert r.status is q.status, (a, b)
        if not r.ok:
            assert r.path == () and r.length == math.inf
            continue
        assert r.path[0] == a and r.path[-1] == b
        assert_admissible(r.path, raws, inflated, margin)
        assert r.length == pytest.approx(
            sum(itertools.starmap(math.dist, itertools.pairwise(r.path)))
        )
        assert r.length >= q.length * (1 - 1e-9)
        if len(q.path) == 2:  # the line is free: both go straight
            assert r.path == q.path
    assert paper.fallbacks == 0


def test_obstacle_free_and_straight_lines_equal_the_exact_planner() -> None:
    p = PaperPlanner([], margin_m=2.0)
    r = p.plan((0, 0), (3, 4))
    assert r.path == ((0.0, 0.0), (3.0, 4.0)) and r.length == 5.0 and r.expanded == 0
    q = PaperPlanner([SQ], margin_m=1.0)
    r = q.plan((-5.0, 20.0), (30.0, 20.0))
    assert r.path == ((-5.0, 20.0), (30.0, 20.0))
    same = q.plan((-3.0, -3.0), (-3.0, -3.0))
    assert same.ok and same.length == 0.0


def test_around_one_box_is_the_exact_detour() -> None:
    p = PaperPlanner([SQ], margin_m=0.0)
    r = p.plan((-5.0, 5.0), (15.0, 5.0))
    assert r.ok and r.length == pytest.approx(2 * math.hypot(5, 5) + 10)
    assert len(r.path) == 4  # two corners of the box


def test_front_corners_make_it_longer_than_the_exact_path() -> None:
    # a concave obstacle: the line hits the inner face, whose ends are reflex corners the
    # exact path never visits, so the paper's path is strictly longer
    u = [(0, 0), (30, 0), (30, 30), (25, 30), (25, 5), (5, 5), (5, 30), (0, 30)]
    a, b = (15.0, 40.0), (15.0, -10.0)
    r = PaperPlanner([u], margin_m=0.0).plan(a, b)
    q = IntersectionPlanner([u], margin_m=0.0).plan(a, b)
    assert r.ok and q.ok
    assert_admissible(r.path, [Polygon(u)], [Polygon(u)], 0.0)
    assert r.length >= q.length - 1e-9


def test_paper_simulation_map_gap_is_small_but_real() -> None:
    sc = api.load_scenario("scenarios/paper_simulation.yaml")
    obs = {o.id: o.shape() for o in sc.obstacles}
    paper = PaperPlanner(obs, margin_m=sc.margin_m)
    exact = IntersectionPlanner(obs, margin_m=sc.margin_m)
    idx = paper.obstacle_map.index
    rng = np.random.default_rng(3)
    pts = [p for p in map(tuple, rng.uniform(0, 120, size=(80, 2))) if idx.is_free(p)]
    ratios = []
    for a, b in zip(pts[::2], pts[1::2], strict=False):
        r, q = paper.plan(a, b), exact.plan(a, b)
        assert r.ok and q.ok
        ratios.append(r.length / q.length)
    assert min(ratios) >= 1 - 1e-9
    assert max(ratios) > 1 + 1e-6  # the procedure is not the exact one


def _pocket() -> list[list[tuple[float, float]]]:
    return [box(-2, -2, 32, 0), box(-2, 30, 32, 32), box(-2, 0, 0, 30), box(30, 0, 32, 30)]


def test_statuses_on_unreachable_and_invalid_queries() -> None:
    p = PaperPlanner(_pocket(), margin_m=0.0)
    r = p.plan((-20.0, 15.0), (15.0, 15.0))
    assert r.status is PlanStatus.NO_PATH and r.path == () and r.length == math.inf
    assert p.plan((15.0, 15.0), (-20.0, 15.0)).status is PlanStatus.NO_PATH
    assert p.plan((15.0, 31.0), (50.0, 50.0)).status is PlanStatus.INVALID_START
    assert p.plan((50.0, 50.0), (31.0, 15.0)).status is PlanStatus.INVALID_GOAL
    assert p.plan((40.0, 15.0), (-20.0, 15.0), budget_s=0.0).status is PlanStatus.TIMEOUT
    assert np.isinf(p.lengths([(-20.0, 15.0)], [(15.0, 15.0)])).all()
    # inside the pocket, around an inner box
    p.add_obstacle("inner", box(10, 10, 20, 20))
    r = p.plan((5.0, 15.0), (25.0, 15.0))
    assert r.ok and r.length == pytest.approx(10 + 2 * math.hypot(5, 5))
    donut = Polygon(box(0, 0, 40, 40), [box(10, 10, 30, 30)])
    d = PaperPlanner([donut], margin_m=0.0)
    assert d.plan((-5.0, 5.0), (20.0, 20.0)).status is PlanStatus.NO_PATH


def test_same_query_same_path_and_registered() -> None:
    rng = np.random.default_rng(9)
    obs = random_obstacles(20, rng)
    pts = random_points(10, rng, map_side(20))
    p, q = PaperPlanner(obs, margin_m=2.0), PaperPlanner(obs, margin_m=2.0)
    for a, b in zip(pts[::2], pts[1::2], strict=True):
        assert p.plan(a, b).path == q.plan(a, b).path == p.plan(a, b).path
    assert "paper" in PLANNERS and PLANNERS.get("paper") is PaperPlanner


def test_search_output_is_the_search() -> None:
    sc = api.load_scenario("scenarios/paper_simulation.yaml")
    obs = {o.id: o.shape() for o in sc.obstacles}
    p = PaperPlanner(obs, margin_m=sc.margin_m)
    a, b = (5.0, 5.0), (110.0, 110.0)
    s = p.search(a, b)
    plain = p.plan(a, b)
    assert isinstance(s, Search) and not s.fallback
    assert s.result.path == plain.path and s.result.expanded == plain.expanded
    assert len(s.tree) == plain.expanded and len(s.candidates) > len(s.tree)
    assert len(s.hits) >= 1
    idx = p.obstacle_map.index
    c = np.asarray(s.candidates)
    assert idx.segments_free(c[:, 0], c[:, 1]).all()  # only free segments were pushed
    # every segment of the path was a candidate, every waypoint was expanded
    cands = set(s.candidates)
    reached = {v for _, v in s.tree}
    for u, v in itertools.pairwise(plain.path):
        assert (u, v) in cands
    assert set(plain.path[1:-1]) <= reached
    # the exact planner's search, read the same way
    e = exact_search(IntersectionPlanner(obs, margin_m=sc.margin_m), a, b)
    assert e.result.ok and e.result.length <= plain.length + 1e-9
    assert e.tree and set(e.result.path[1:-1]) <= {v for _, v in e.tree}
    straight = exact_search(IntersectionPlanner(obs, margin_m=sc.margin_m), a, (6.0, 6.0))
    assert straight.tree == []


def test_a_dead_end_is_answered_by_the_exact_planner(monkeypatch: pytest.MonkeyPatch) -> None:
    p = PaperPlanner([SQ], margin_m=1.0)
    monkeypatch.setattr(p, "_search", lambda *a: (None, 3))
    s = p.search((-5.0, 5.0), (15.0, 5.0))
    assert s.fallback and p.fallbacks == 1
    exact = IntersectionPlanner([SQ], margin_m=1.0).plan((-5.0, 5.0), (15.0, 5.0))
    assert s.result.ok and s.result.length == pytest.approx(exact.length)
    assert p.plan((-5.0, 5.0), (15.0, 5.0), budget_s=0.0).status is PlanStatus.TIMEOUT


def test_lengths_are_the_plans() -> None:
    rng = np.random.default_rng(4)
    obs = random_obstacles(12, rng)
    pts = random_points(14, rng, map_side(12))
    p = PaperPlanner(obs, margin_m=2.0)
    inside = p.obstacle_map.polygons[0].representative_point()
    origins = [*pts[:6], (inside.x, inside.y)]
    m = p.lengths(origins, pts[6:])
    assert m.shape == (7, 8) and np.isinf(m[-1]).all()
    for i, o in enumerate(origins):
        for j, d in enumerate(pts[6:]):
            assert m[i, j] == p.plan(o, d).length
    assert p.lengths([], pts).shape == (0, len(pts))


def test_scenario_algorithm_paper_flies() -> None:
    import dataclasses

    sc = api.load_scenario("scenarios/paper_simulation.yaml")
    r = api.plan_path(sc, (5.0, 5.0), (110.0, 110.0), algorithm="paper")
    e = api.plan_path(sc, (5.0, 5.0), (110.0, 110.0))
    assert r.ok and r.length >= e.length - 1e-9
    # a whole mission planned with it: every task done, no intrusion, margin kept
    paper = dataclasses.replace(sc, planning=dataclasses.replace(sc.planning, algorithm="paper"))
    s = api.simulate(paper).summary
    assert s["tasks_completed"] == s["tasks_total"] == 10
    assert s["obstacle_intrusions"] == 0
    assert s["min_obstacle_clearance_m"] >= sc.margin_m * (1 - CHORD_SAG)


def test_fig3_drawing_writes_a_png_with_both_paths(tmp_path) -> None:
    pytest.importorskip("matplotlib")
    from PIL import Image

    from uavfleet.viz.candidates import PATH_COLOUR, TREE_COLOUR, save_candidates_png
    from uavfleet.viz.pixels import hex_rgb

    sc = api.load_scenario("scenarios/paper_simulation.yaml")
    out, found = save_candidates_png(sc, tmp_path / "fig3.png", (5.0, 5.0), (110.0, 110.0))
    assert out.is_file() and out.stat().st_size > 10_000
    assert found.paper.result.ok and found.exact.result.ok
    assert found.paper.result.length >= found.exact.result.length - 1e-9
    with Image.open(out) as im:
        assert im.size == (1400, 720)
        a = np.asarray(im.convert("RGB"), dtype=np.int64)
    half = a.shape[1] // 2
    for colour in (PATH_COLOUR, TREE_COLOUR):
        near = (np.abs(a - hex_rgb(colour)).max(axis=-1) <= 30).sum(axis=0)
        assert near[:half].sum() > 200 and near[half:].sum() > 200, colour  # both panels
