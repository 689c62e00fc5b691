"""The one place that builds a run's algorithms (:mod:`uavfleet.sim.components`): every
registered spec builds from ``(config, seed)``, the run's seed reaches the algorithms
that use one, and an unknown name is a validation error naming its field."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import pytest
import yaml

from uavfleet import api
from uavfleet.assignment.base import ASSIGNERS
from uavfleet.avoidance.base import AVOIDERS
from uavfleet.cli.app import run as cli
from uavfleet.errors import InputError, ScenarioError
from uavfleet.planning.base import PLANNERS
from uavfleet.sim import components
from uavfleet.world import AssignmentConfig, AvoidanceConfig, PlanningConfig

ROOT = Path(__file__).resolve().parents[1]
PAPER = ROOT / "scenarios" / "paper_simulation.yaml"

components.register_defaults()


@pytest.mark.parametrize("name", ASSIGNERS.names())
def test_every_assigner_spec_builds_from_config_and_seed(name: str):
    a = ASSIGNERS.make(name, AssignmentConfig(algorithm=name), 3)
    assert callable(a.assign)
    assert ASSIGNERS.spec(name).name == name


@pytest.mark.parametrize("name", AVOIDERS.names())
def test_every_avoider_spec_builds_from_config_and_seed(name: str):
    assert callable(AVOIDERS.make(name, AvoidanceConfig(algorithm=name), 3).command)


@pytest.mark.parametrize("name", PLANNERS.names())
def test_every_planner_spec_builds_over_the_obstacles_and_margin(name: str):
    sq = [(0.0, 0.0), (10.0, 0.0), (10.0, 10.0), (0.0, 10.0)]
    p = PLANNERS.make(name, PlanningConfig(algorithm=name), 0, obstacles={"o": sq}, margin_m=1.5)
    r = p.plan((-5.0, 5.0), (15.0, 5.0))
    assert r.ok
    ys = [y for _, y in r.path]
    assert min(ys) <= -1.5 + 1e-6 or max(ys) >= 11.5 - 1e-6  # around the margin, not through


@pytest.mark.parametrize("seed", [0, 5, 123456])
def test_the_run_seed_reaches_the_sequence_planner(seed: int):
    sc = api.load_scenario(PAPER)
    sc = dataclasses.replace(
        sc, assignment=dataclasses.replace(sc.assignment, algorithm="sequence")
    )
    assert components.build(sc, seed).assigner.seed == seed  # type: ignore[attr-defined]
    sim = api.simulator(sc, seed=seed)
    assert sim.assigner.seed == seed  # type: ignore[attr-defined]


def test_build_uses_given_parts_and_asks_the_given_planner_for_costs():
    sc = api.load_scenario(PAPER)
    planner = components.make_planner(sc, 0, "visibility_graph")
    c = components.build(sc, 0, planner=planner)
    assert c.planner is planner
    assert c.costs.planner is planner  # type: ignore[attr-defined]
    euclid = dataclasses.replace(
        sc, assignment=dataclasses.replace(sc.assignment, cost="euclidean")
    )
    assert type(components.build(euclid, 0).costs).__name__ == "EuclideanCosts"


def _bad_file(tmp_path: Path, **algorithms: str) -> Path:
    data = yaml.safe_load(PAPER.read_text(encoding="utf-8"))
    for block, name in algorithms.items():
        data.setdefault(block, {})["algorithm"] = name
    p = tmp_path / "bad.yaml"
    p.write_text(yaml.safe_dump(data), encoding="utf-8")
    return p


def test_unknown_algorithms_are_each_named_by_field(tmp_path: Path):
    p = _bad_file(tmp_path, assignment="auction", planning="rrt", avoidance="orca")
    with pytest.raises(ScenarioError) as exc:
        api.load_scenario(p)
    paths = [pr.path for pr in exc.value.problems]
    assert paths == ["assignment.algorithm", "planning.algorithm", "avoidance.algorithm"]
    assert "'rrt'" in str(exc.value) and "intersection" in str(exc.value)


@pytest.mark.parametrize("block", ["assignment", "planning", "avoidance"])
def test_uavfleet_validate_and_run_refuse_an_unknown_algorithm(
    block: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
):
    p = _bad_file(tmp_path, **{block: "nope"})
    assert cli(["validate", str(p)]) == 2
    assert f"{block}.algorithm" in capsys.readouterr().err
    assert cli(["run", str(p), "--out", str(tmp_path / "out"), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert f"{block}.algorithm" in err and "internal error" not in err
    assert not (tmp_path / "out").exists()


def test_an_unknown_name_asked_of_a_registry_names_the_known_ones():
    with pytest.raises(InputError, match=r"known: .*negotiation"):
        ASSIGNERS.spec("auction")
    assert "negotiation" in ASSIGNERS and "auction" not in ASSIGNERS
