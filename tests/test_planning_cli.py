"""``uavfleet plan``: output, JSON, and bad input mapped to exit status 2."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from uavfleet.cli import run
from uavfleet.planning import VisibilityGraphPlanner
from uavfleet.scenario import load_scenario

SCENARIO = str(Path(__file__).resolve().parents[1] / "scenarios" / "paper_simulation.yaml")


def test_plan_json_matches_the_oracle(capsys: pytest.CaptureFixture[str]) -> None:
    assert run(["plan", SCENARIO, "--from", "10,6", "--to", "106,108", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    s = load_scenario(SCENARIO)
    oracle = VisibilityGraphPlanner({o.id: o.shape() for o in s.obstacles}, margin_m=s.margin_m)
    expect = oracle.plan((10.0, 6.0), (106.0, 108.0))
    assert out["status"] == "exact"
    assert out["length_m"] == pytest.approx(expect.length, rel=1e-9)
    assert out["path"][0] == [10.0, 6.0] and out["path"][-1] == [106.0, 108.0]
    assert out["algorithm"] == "intersection"


def test_plan_text(capsys: pytest.CaptureFixture[str]) -> None:
    args = ["plan", SCENARIO, "--from", "10,6", "--to", "10,8", "--algorithm", "visibility_graph"]
    assert run(args) == 0
    out = capsys.readouterr().out.splitlines()
    assert out == ["status: exact", "length: 2 m", "  10, 6", "  10, 8"]


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--from", "10,x", "--to", "1,1"], "--from: expected X,Y"),
        (["--from", "10", "--to", "1,1"], "--from: expected X,Y"),
        (["--from", "1,1", "--to", "nan,1"], "--to: coordinates must be finite"),
        (["--from", "25,28", "--to", "1,1"], "--from: 25,28 lies inside"),
        (["--from", "1,1", "--to", "25,28"], "--to: 25,28 lies inside"),
        (["--from", "1,1", "--to", "2,2", "--algorithm", "nope"], "unknown planner 'nope'"),
    ],
)
def test_bad_input_exits_2(
    args: list[str], message: str, capsys: pytest.CaptureFixture[str]
) -> None:
    assert run(["plan", SCENARIO, *args]) == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err


def test_missing_scenario_exits_2(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert run(["plan", str(tmp_path / "none.yaml"), "--from", "1,1", "--to", "2,2"]) == 2
