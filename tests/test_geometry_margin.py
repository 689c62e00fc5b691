"""One obstacle geometry per run: a copied map behaves like a freshly inflated one and
stays independent of the original; validation, the planner, the simulator and the
drawing code of a run read the same inflated polygons."""

from __future__ import annotations

import dataclasses

import numpy as np
import shapely
import shapely.affinity
from hypothesis import given, settings
from hypothesis import strategies as st
from shapely.geometry import Polygon

from uavfleet import api
from uavfleet.geometry import MarginGeometry, ObstacleMap, geometry_of, inflate_one
from uavfleet.sim.engine import Simulator
from uavfleet.viz._common import TraceView

coord = st.integers(-30, 30)


@st.composite
def boxes(draw: st.DrawFn) -> dict[str, Polygon]:
    n = draw(st.integers(0, 5))
    out: dict[str, Polygon] = {}
    for i in range(n):
        x, y = draw(coord), draw(coord)
        w, h = draw(st.integers(1, 8)), draw(st.integers(1, 8))
        out[f"o{i}"] = shapely.box(x, y, x + w, y + h)
    return out


def _same(a: ObstacleMap, b: ObstacleMap) -> None:
    assert [c.sources for c in a.components] == [c.sources for c in b.components]
    assert all(p.equals_exact(q, 0.0) for p, q in zip(a.polygons, b.polygons, strict=True))


@settings(max_examples=60, deadline=None)
@given(boxes(), st.sampled_from([0.0, 0.5, 2.0]), boxes())
def test_a_copied_map_answers_like_a_new_one_and_changes_alone(
    obstacles: dict[str, Polygon], margin: float, extra: dict[str, Polygon]
):
    g = MarginGeometry(obstacles, margin_m=margin)
    copy = g.planner_map()
    _same(copy, ObstacleMap(obstacles, margin=margin))
    before = list(g.map.polygons)
    fresh = ObstacleMap(obstacles, margin=margin)
    for oid, p in extra.items():  # pop-ups join the planner's copy only
        copy.add(f"pop-{oid}", p)
        fresh.add(f"pop-{oid}", p)
    _same(copy, fresh)
    assert list(g.map.polygons) == before and len(g.map) == len(obstacles)
    pts = np.random.default_rng(len(extra)).uniform(-35, 45, size=(200, 2))
    assert (copy.index.are_free(pts) == fresh.index.are_free(pts)).all()
    for oid in list(extra)[:2]:
        copy.remove(f"pop-{oid}")
        fresh.remove(f"pop-{oid}")
    _same(copy, fresh)


def test_grow_is_the_one_inflation_of_a_late_shape():
    g = MarginGeometry({}, margin_m=1.5)
    p = shapely.box(0, 0, 4, 3)
    assert g.grow(p).equals_exact(inflate_one(p, 1.5), 0.0)


def test_one_scenario_object_has_one_geometry_shared_by_the_run():
    sc = api.load_scenario("scenarios/paper_flight_nofly.yaml")
    g = geometry_of(sc)
    assert geometry_of(sc) is g  # validation already built it: the load and the run share it
    other = dataclasses.replace(sc, margin_m=sc.margin_m + 1.0)
    assert geometry_of(other) is not g and geometry_of(other).margin_m == sc.margin_m + 1.0
    sim = Simulator(sc)
    assert sim.geometry is g
    pm = sim.planner.obstacle_map
    assert pm is not g.map  # the planner adds pop-ups to its own copy
    _same(pm, g.map)
    trace = sim.run()
    assert [p.wkb for p in TraceView(trace).margin_shapes()] == [p.wkb for p in g.merged]


def test_a_map_gives_back_its_inflation_of_one_obstacle_in_world_coordinates():
    box = shapely.box(0, 0, 4, 3)
    near = ObstacleMap({"a": box}, margin=1.5)
    want = inflate_one(box, 1.5 + near.tol, near.quad_segs, near.tol)
    assert near.inflated("a").equals_exact(want, 0.0)
    far = ObstacleMap({"a": shapely.affinity.translate(box, 5e6, -3e6)}, margin=1.5)
    assert far.origin != (0.0, 0.0)  # built in a local frame
    back = shapely.affinity.translate(far.inflated("a"), -5e6, 3e6)
    assert back.equals_exact(want, 1e-6)
    near.add("p", shapely.box(10, 10, 11, 11))  # a pop-up joining: its own inflation
    assert near.inflated("p").equals_exact(
        inflate_one(shapely.box(10, 10, 11, 11), 1.5 + near.tol, near.quad_segs, near.tol), 0.0
    )


def test_a_learnt_popup_is_inflated_once_by_the_planner_and_the_engine_reuses_it():
    sc = api.load_scenario("scenarios/paper_flight_popups.yaml")
    sim = Simulator(sc)
    sim.run()
    grown = {pid: tr.grown for pid, tr in sim.knowledge.tracks.items() if tr.grown is not None}
    assert grown  # static pop-ups were learnt in this scenario
    for pid, g in grown.items():
        assert g is not None and g.equals(sim.planner.obstacle_map.inflated(pid))
