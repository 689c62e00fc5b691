"""The random scenario generator and `uavfleet generate`."""

from __future__ import annotations

import itertools
import math
from pathlib import Path

import pytest
import shapely
from hypothesis import given, settings
from hypothesis import strategies as st
from shapely import affinity
from shapely.geometry import Point

from uavfleet.cli import run
from uavfleet.errors import InputError
from uavfleet.geometry import ObstacleMap
from uavfleet.scenario import (
    check_scenario,
    load_scenario,
    parse_scenario,
    scenario_to_dict,
    scenario_to_yaml,
)
from uavfleet.scenario.generate import generate_scenario
from uavfleet.sim.fairness import fair_popups


@settings(max_examples=60, deadline=None)
@given(
    uavs=st.integers(1, 6),
    tasks=st.integers(0, 15),
    obstacles=st.integers(0, 15),
    popups=st.integers(0, 5),
    seed=st.integers(0, 2**32 - 1),
    kind=st.sampled_from(["fixed_wing", "multirotor"]),
    margin=st.sampled_from([0.0, 1.0, 2.0, 5.0]),
)
def test_generated_scenarios_always_validate(
    uavs: int, tasks: int, obstacles: int, popups: int, seed: int, kind: str, margin: float
) -> None:
    s = generate_scenario(uavs, tasks, obstacles, popups, seed, kind=kind, margin=margin)
    assert check_scenario(s) == []
    assert (len(s.uavs), len(s.tasks), len(s.obstacles), len(s.popups)) == (
        uavs,
        tasks,
        obstacles,
        popups,
    )
    assert parse_scenario(scenario_to_dict(s)) == s
    # inflated obstacles never merge, so the free space has no pockets
    m = ObstacleMap({o.id: o.polygon for o in s.obstacles}, margin=s.margin_m)
    assert len(m.components) == obstacles
    assert all(len(c.polygon.interiors) == 0 for c in m.components)
    # pop-ups keep a few turn radii (plus the margin) from every start and task
    r = max(max(u.min_turn_radius_m for u in s.uavs), 2.0)
    points = [Point(u.position) for u in s.uavs] + [Point(t.position) for t in s.tasks]
    for p in s.popups:
        shape = p.shape_at(p.appears_s)
        assert min((shape.distance(q) for q in points), default=math.inf) >= 3 * r + s.margin_m
        if p.moving:
            speed = math.hypot(*p.velocity_mps)
            assert 0 < speed <= 0.3 * min(u.speed_mps for u in s.uavs) + 0.01
            later = affinity.translate(shape, p.velocity_mps[0] * 60, p.velocity_mps[1] * 60)
            swept = shapely.convex_hull(shapely.union(shape, later))
            assert min((swept.distance(q) for q in points), default=math.inf) >= 3 * r
    # starts and tasks are in free space with clearance
    for u in s.uavs:
        assert m.index.clearance(u.position) >= max(2 * u.min_turn_radius_m, 3.0) - 1e-9
    for t in s.tasks:
        assert m.index.is_free(t.position)


def test_same_seed_same_scenario_other_seed_other_scenario() -> None:
    a = generate_scenario(3, 10, 10, 3, seed=11)
    assert a == generate_scenario(3, 10, 10, 3, seed=11)
    assert a != generate_scenario(3, 10, 10, 3, seed=12)


def test_area_grows_with_the_counts() -> None:
    small = generate_scenario(2, 5, 5, 0, seed=1).area_m
    big = generate_scenario(20, 100, 100, 10, seed=1).area_m
    assert small is not None and big is not None
    assert (big[2] - big[0]) > 2 * (small[2] - small[0])


def test_moving_fraction_is_respected() -> None:
    s = generate_scenario(2, 4, 4, 8, seed=3, moving_fraction=0.5)
    assert sum(p.moving for p in s.popups) == 4
    s = generate_scenario(2, 4, 4, 8, seed=3, moving_fraction=0.0)
    assert not any(p.moving for p in s.popups)


def test_obstacles_look_like_buildings_and_zones() -> None:
    s = generate_scenario(2, 2, 30, 0, seed=5)
    kinds = {o.id.rstrip("0123456789") for o in s.obstacles}
    assert kinds == {"building", "nofly"}
    counts = {len(o.polygon) for o in s.obstacles if o.id.startswith("building")}
    assert counts <= {4, 6} and counts  # rectangles and L-shapes
    for a, b in itertools.combinations(s.obstacles, 2):
        assert a.shape().distance(b.shape()) >= 2 * s.margin_m


def test_bad_arguments() -> None:
    with pytest.raises(InputError, match="uavs: must be >= 1"):
        generate_scenario(0, 1, 1, 1, seed=0)
    with pytest.raises(InputError, match="too small"):
        generate_scenario(10, 50, 50, 0, seed=0, area=(0, 0, 40, 40))
    with pytest.raises(InputError, match="area"):
        generate_scenario(1, 1, 1, 0, seed=0, area=(0, 0, -5, 10))


def test_cli_generate_to_stdout_and_file(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    args = ["generate", "--uavs", "3", "--tasks", "6", "--obstacles", "5", "--popups", "2"]
    assert run([*args, "--seed", "4"]) == 0
    text, err = capsys.readouterr()
    assert text.startswith("schema_version: 1\n")  # the progress goes to stderr only
    assert "checking pop-ups by simulation: 0/2 pop-ups (0 %)" in err
    assert "checking pop-ups by simulation: 2/2 pop-ups (100 %) done in" in err
    out = tmp_path / "g.yaml"
    assert run([*args, "--seed", "4", "--out", str(out)]) == 0
    capsys.readouterr()
    assert out.read_text() == text
    assert load_scenario(out) == fair_popups(generate_scenario(3, 6, 5, 2, seed=4), seed=4)
    assert run([*args, "--seed", "4", "--no-fair"]) == 0
    assert capsys.readouterr().out == scenario_to_yaml(generate_scenario(3, 6, 5, 2, seed=4))
    assert run(["validate", str(out)]) == 0
    assert list(tmp_path.iterdir()) == [out]  # no temporary file left behind


def test_cli_generate_errors_leave_nothing_behind(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "g.yaml"
    out.write_text("keep me\n")
    code = run(["generate", "--uavs", "30", "--area", "0", "0", "30", "30", "--out", str(out)])
    assert code == 2
    assert "too small" in capsys.readouterr().err
    assert out.read_text() == "keep me\n"
    assert run(["generate", "--out", str(tmp_path / "no" / "dir.yaml")]) == 2
    assert "cannot write" in capsys.readouterr().err
    assert run(["generate", "--uavs", "0"]) == 2
    assert sorted(p.name for p in tmp_path.iterdir()) == ["g.yaml"]
