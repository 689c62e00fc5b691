"""Semantic validation on core values (uavfleet.scenario.validate)."""

from __future__ import annotations

import math
from dataclasses import replace

import pytest

from uavfleet.errors import ScenarioError
from uavfleet.scenario import check_scenario, validate_scenario
from uavfleet.scenario.validate import check_ring
from uavfleet.world import (
    Obstacle,
    PopUp,
    Scenario,
    SimConfig,
    Task,
    TaskAddedEvent,
    UAVLostEvent,
    UAVSpec,
)

BOX = ((20.0, 20.0), (40.0, 20.0), (40.0, 40.0), (20.0, 40.0))
# four walls whose 2 m margins merge into a ring around the square 2..18 x 82..98
WALLS = (
    Obstacle("s", ((0, 80), (20, 80), (20, 82), (0, 82))),
    Obstacle("n", ((0, 98), (20, 98), (20, 100), (0, 100))),
    Obstacle("w", ((0, 80), (2, 80), (2, 100), (0, 100))),
    Obstacle("e", ((18, 80), (20, 80), (20, 100), (18, 100))),
)


def base(**over: object) -> Scenario:
    s = Scenario(
        name="v",
        margin_m=2.0,
        uavs=(UAVSpec("u1", (5.0, 5.0), 0.0, 5.0),),
        tasks=(Task("t1", (60.0, 60.0)),),
        obstacles=(Obstacle("hangar", BOX),),
        area_m=(0.0, 0.0, 100.0, 100.0),
    )
    return replace(s, **over)  # type: ignore[arg-type]


def paths(s: Scenario) -> list[str]:
    return [p.path for p in check_scenario(s)]


def test_base_is_valid_and_returned_unchanged() -> None:
    s = base()
    assert check_scenario(s) == []
    assert validate_scenario(s) is s


def test_every_problem_is_reported_at_once() -> None:
    s = base(
        margin_m=-1.0,
        uavs=(
            UAVSpec("u1", (30.0, 30.0), 0.0, 0.0),
            UAVSpec("u1", (500.0, 5.0), 0.0, 5.0, max_turn_rate_rad_s=-1.0),
        ),
        tasks=(Task("t1", (60.0, 60.0), type="camera"), Task("t1", (1.0, 1.0))),
        events=(UAVLostEvent(-1.0, "ghost"),),
        sim=SimConfig(dt_s=0.0, task_radius_m=-2.0),
    )
    got = paths(s)
    for expected in [
        "margin_m",
        "sim.dt_s",
        "sim.task_radius_m",
        "uavs[1].id",
        "tasks[1].id",
        "uavs[0].speed_mps",
        "uavs[1].max_turn_rate_dps",
        "tasks[0].type",
        "events[0].at_s",
        "events[0].uav",
        "uavs[1].position",
    ]:
        assert expected in got, expected
    with pytest.raises(ScenarioError) as ei:
        validate_scenario(s, source="x.yaml")
    assert ei.value.source == "x.yaml" and len(ei.value.problems) == len(got)
    assert ei.value.report().startswith(f"x.yaml: {len(got)} problems:")


def test_inside_versus_within_margin_messages() -> None:
    s = base(uavs=(UAVSpec("u1", (30.0, 30.0), 0.0, 5.0),), tasks=(Task("t1", (41.5, 30.0)),))
    msgs = {p.path: p.message for p in check_scenario(s)}
    assert msgs["uavs[0].position"] == "(30, 30) is inside obstacle 'hangar'"
    assert msgs["tasks[0].position"] == (
        "(41.5, 30) is inside obstacle 'hangar' (with the 2 m margin): 1.50 m from its edge"
    )
    # just outside the margin (the inflation circumscribes the true margin)
    assert paths(base(tasks=(Task("t1", (42.2, 30.0)),))) == []


def test_zero_margin_boundary_is_free() -> None:
    assert paths(base(margin_m=0.0, tasks=(Task("t1", (40.0, 30.0)),))) == []


def test_pocket_is_a_problem_unless_everything_is_in_it() -> None:
    inside = Task("t2", (10.0, 90.0))
    s = base(obstacles=(Obstacle("hangar", BOX), *WALLS), tasks=(Task("t1", (60.0, 60.0)), inside))
    msgs = {p.path: p.message for p in check_scenario(s)}
    assert list(msgs) == ["tasks[1].position"]
    assert "enclosed pocket of obstacle(s) 's', 'n', 'w', 'e'" in msgs["tasks[1].position"]
    together = base(
        obstacles=WALLS,
        uavs=(UAVSpec("u1", (8.0, 88.0), 0.0, 5.0),),
        tasks=(inside, Task("t3", (12.0, 92.0))),
    )
    assert check_scenario(together) == []


def test_an_obstacle_hole_is_a_pocket_too() -> None:
    ring = Obstacle(
        "donut",
        ((0.0, 0.0), (60.0, 0.0), (60.0, 60.0), (0.0, 60.0)),
        holes=(((10.0, 10.0), (50.0, 10.0), (50.0, 50.0), (10.0, 50.0)),),
    )
    s = base(
        obstacles=(ring,),
        uavs=(UAVSpec("u1", (80.0, 80.0), 0.0, 5.0),),
        tasks=(Task("t1", (30.0, 30.0)),),
    )
    assert paths(s) == ["tasks[0].position"]
    bad_hole = replace(ring, holes=(((70.0, 70.0), (80.0, 70.0), (80.0, 80.0)),))
    assert "obstacles[0].holes" in paths(base(obstacles=(bad_hole,)))


def test_area_checks() -> None:
    assert paths(base(area_m=(10.0, 0.0, 0.0, 100.0))) == ["area_m"]
    assert paths(base(tasks=(Task("t1", (100.0, 100.0)),))) == []  # the boundary is inside
    assert paths(base(tasks=(Task("t1", (100.5, 50.0)),))) == ["tasks[0].position"]


def test_added_tasks_are_checked_like_tasks() -> None:
    ev = TaskAddedEvent(10.0, Task("t1", (30.0, 30.0), type="lidar"))
    got = paths(base(events=(ev,)))
    assert got == ["events[0].task.id", "events[0].task.type", "events[0].task.position"]


def test_obstacle_and_popup_ids_share_a_namespace() -> None:
    p = PopUp("hangar", ((70.0, 10.0), (80.0, 10.0), (75.0, 20.0)), appears_s=3.0)
    assert paths(base(popups=(p,))) == ["popups[0].id"]


@pytest.mark.parametrize(
    ("ring", "message"),
    [
        (((0, 0), (1, 1)), "a polygon needs at least 3 distinct points, got 2"),
        (((0, 0), (1, 1), (0, 0)), "a polygon needs at least 3 distinct points, got 2"),
        (((0, 0), (1, 1), (2, 2), (3, 3)), "zero area (all points on one line)"),
        (((0, 0), (2, 2), (2, 0), (0, 2)), "self-intersecting (edges cross) near (1, 1)"),
    ],
)
def test_ring_problems(ring: tuple[tuple[float, float], ...], message: str) -> None:
    assert [p.message for p in check_ring(ring, "obstacles[0].polygon")] == [message]


def test_non_finite_vertex_is_located() -> None:
    probs = check_ring(((0, 0), (1, math.inf), (0, 1)), "popups[3].polygon")
    assert [p.path for p in probs] == ["popups[3].polygon[1]"]


def test_closed_and_open_rings_are_both_fine() -> None:
    assert check_ring(BOX, "p") == []
    assert check_ring((*BOX, BOX[0]), "p") == []
