"""Campaigns on a real dask.distributed cluster (2 worker processes on 127.0.0.1).

The oracle for every row is the same run simulated in this process with ``api.simulate``
on a scenario built independently (``dataclasses.replace`` for the assigner)."""

from __future__ import annotations

import csv
import dataclasses
import json
import logging
import re
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
import yaml

from uavfleet import api
from uavfleet.campaign import (
    CSV_HEADER,
    RunSpec,
    batches,
    execute_batch,
    load_campaign,
    parse_campaign,
    run_campaign,
)
from uavfleet.cli import run
from uavfleet.errors import ScenarioError
from uavfleet.scenario.generate import generate_scenario
from uavfleet.sim.fairness import fair_popups
from uavfleet.world import Scenario

distributed = pytest.importorskip("distributed")

ROOT = Path(__file__).parent.parent
POPUPS = ROOT / "scenarios" / "paper_flight_popups.yaml"
GEN = {"uavs": 2, "tasks": 3, "obstacles": 2, "popups": 1, "seed": 3}


@pytest.fixture(scope="module")
def cluster() -> Iterator[Any]:
    c = distributed.LocalCluster(
        n_workers=2,
        threads_per_worker=1,
        processes=True,
        dashboard_address=None,
        silence_logs=logging.ERROR,
    )
    try:
        yield c
    finally:
        c.close()


def write_spec(tmp: Path, doc: Any) -> Path:
    p = tmp / "campaign.yaml"
    p.write_text(yaml.safe_dump(doc), encoding="utf-8")
    return p


def read_rows(path: Path) -> dict[str, dict[str, str]]:
    with path.open(encoding="utf-8", newline="") as f:
        rows = list(csv.DictReader(f))
    return {r["id"]: r for r in rows}


def oracle_paper(alg: str, seed: int) -> dict[str, Any]:
    s = api.load_scenario(POPUPS)
    s = dataclasses.replace(s, assignment=dataclasses.replace(s.assignment, algorithm=alg))
    return dict(api.simulate(s, seed=seed).summary)


def oracle_generated(seed: int) -> dict[str, Any]:
    s: Scenario = generate_scenario(
        GEN["uavs"], GEN["tasks"], GEN["obstacles"], GEN["popups"], GEN["seed"]
    )
    s = fair_popups(s, seed=GEN["seed"])
    return dict(api.simulate(s, seed=seed).summary)


def deterministic(summary: dict[str, Any]) -> dict[str, Any]:
    return {k: v for k, v in summary.items() if not k.endswith("_ms") and k != "wall_s"}


def test_campaign_on_cluster_matches_in_process_runs_and_records_failures(
    cluster: Any,
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """A run that fails on its worker is a row, and the campaign carries on. (A missing
    scenario file is refused before anything runs, see test_campaign_validation.py; here
    the up-front check is switched off so that the file goes missing "after" it.)"""
    import uavfleet.campaign as campaign_mod

    monkeypatch.setattr(
        campaign_mod,
        "check_campaign",
        lambda spec, source=None: dataclasses.replace(spec, checked=True),
    )
    (tmp_path / "scen").mkdir()
    (tmp_path / "scen" / "popups.yaml").write_text(POPUPS.read_text(encoding="utf-8"))
    spec = write_spec(
        tmp_path / "scen",
        {
            "name": "small",
            "runs": [
                {
                    "scenario": "popups.yaml",
                    "seeds": [1],
                    "algorithms": ["negotiation", "hungarian"],
                },
                {"generate": GEN, "seeds": [2], "id": "gen"},
                {"scenario": "missing.yaml", "seeds": [1]},
            ],
        },
    )
    out = tmp_path / "out"
    code = run(["campaign", str(spec), "--out", str(out), "--scheduler", cluster.scheduler_address])
    _, err = capsys.readouterr()
    assert code == 1  # a run failed: the campaign says so in its exit status
    assert "failed: missing-s1" in err and "file not found" in err
    # progress in runs done (stderr is not a terminal here: plain lines, no \r)
    assert "small: 0/4 runs (0 %)" in err and "\r" not in err
    assert re.search(r"^small: 4/4 runs \(100 %\) 1 failed done in \d+:\d\d$", err, re.M)
    assert (out / "report.html").is_file()

    rows = read_rows(out / "campaign.csv")
    assert list(rows) == [
        "popups-s1-negotiation",
        "popups-s1-hungarian",
        "gen-s2",
        "missing-s1",
    ]
    with (out / "campaign.csv").open(encoding="utf-8") as f:
        assert tuple(next(csv.reader(f))) == CSV_HEADER
    expected = {
        "popups-s1-negotiation": oracle_paper("negotiation", 1),
        "popups-s1-hungarian": oracle_paper("hungarian", 1),
        "gen-s2": oracle_generated(2),
    }
    for rid, summary in expected.items():
        r = rows[rid]
        assert r["status"] == "ok", r
        assert r["error"] == ""
        assert int(r["tasks_completed"]) == summary["tasks_completed"]
        assert int(r["tasks_total"]) == summary["tasks_total"]
        assert float(r["makespan_s"]) == summary["makespan_s"]
        assert float(r["min_separation_m"]) == summary["min_separation_m"]
        assert int(r["intrusions"]) == summary["obstacle_intrusions"]
        assert float(r["assignment_ms_max"]) >= 0.0
        # the run directory written by the worker holds the same mission
        on_disk = json.loads((out / rid / "summary.json").read_text(encoding="utf-8"))
        assert deterministic(on_disk) == deterministic(json.loads(json.dumps(summary)))
        assert (out / rid / "trajectory.csv").is_file()
    assert rows["popups-s1-hungarian"]["algorithm"] == "hungarian"
    assert rows["gen-s2"]["algorithm"] == "negotiation"  # the scenario's own
    # the two assigners really ran: their missions differ
    assert rows["popups-s1-negotiation"]["makespan_s"] != rows["popups-s1-hungarian"]["makespan_s"]

    bad = rows["missing-s1"]
    assert bad["status"] == "failed"
    assert "file not found" in bad["error"] and "missing.yaml" in bad["error"]
    assert bad["makespan_s"] == ""
    assert not (out / "missing-s1").exists()

    doc = json.loads((out / "campaign.json").read_text(encoding="utf-8"))
    assert doc["runs"] == 4 and doc["failed"] == 1
    assert doc["by_algorithm"]["hungarian"]["median_makespan_s"] == float(
        rows["popups-s1-hungarian"]["makespan_s"]
    )
    assert [r["id"] for r in doc["rows"]] == list(rows)


def test_same_spec_same_rows_on_a_default_local_cluster(cluster: Any, tmp_path: Path) -> None:
    spec = parse_campaign({"runs": [{"generate": GEN, "seeds": [1, 4]}]}, base_dir=tmp_path)
    a = run_campaign(spec, tmp_path / "a", workers=1)  # its own LocalCluster, shut down after
    b = run_campaign(spec, tmp_path / "b", scheduler=cluster.scheduler_address)
    noisy = {"assignment_ms_max", "wall_s"}
    strip = [{k: v for k, v in r.items() if k not in noisy} for r in a.rows]
    assert strip == [{k: v for k, v in r.items() if k not in noisy} for r in b.rows]
    assert [r["makespan_s"] for r in a.rows] == [
        oracle_generated(1)["makespan_s"],
        oracle_generated(4)["makespan_s"],
    ]


def test_spec_expansion_ids_overrides_and_paths(tmp_path: Path) -> None:
    spec = parse_campaign(
        {
            "runs": [
                {"scenario": "a/x.yaml", "seeds": [3, 4], "algorithms": ["sequence", "hungarian"]},
                {"scenario": "x.yaml", "id": "other", "overrides": {"sim.t_max_s": 50}},
            ]
        },
        base_dir=tmp_path,
    )
    assert [r.id for r in spec.runs] == [
        "x-s3-sequence",
        "x-s3-hungarian",
        "x-s4-sequence",
        "x-s4-hungarian",
        "other-s0",
    ]
    assert spec.runs[0].scenario == str(tmp_path / "a" / "x.yaml")
    assert spec.runs[1].overrides == {"assignment.algorithm": "hungarian"}
    assert spec.runs[4].overrides == {"sim.t_max_s": 50}
    assert spec.runs[4].algorithm is None


def test_example_campaign_is_valid() -> None:
    spec = load_campaign(ROOT / "scenarios" / "campaigns" / "example.yaml")
    assert len(spec.runs) >= 18
    assert {r.algorithm for r in spec.runs} == {"negotiation", "hungarian", "sequence"}
    for r in spec.runs:
        if r.scenario is not None:
            assert Path(r.scenario).is_file()


BAD_SPECS = [
    ({"runs": []}, "runs"),
    ({"runs": [{"scenario": "x.yaml", "seed": [1]}]}, "runs[0].seed: unknown field"),
    ({"runs": [{"scenario": "x.yaml", "seeds": []}]}, "runs[0].seeds"),
    ({"runs": [{"scenario": "x.yaml", "seeds": ["one"]}]}, "runs[0].seeds[0]"),
    ({"runs": [{"seeds": [1]}]}, "runs[0]: give exactly one of"),
    ({"runs": [{"scenario": "x.yaml", "generate": {}}]}, "runs[0]: give exactly one of"),
    ({"runs": [{"generate": {"uavs": 0}}]}, "runs[0].generate.uavs"),
    ({"runs": [{"scenario": "x.yaml", "algorithms": ["greedy"]}]}, "runs[0].algorithms[0]"),
    ({"runs": [{"scenario": "x.yaml"}, {"scenario": "x.yaml"}]}, "run id 'x-s0' occurs 2"),
    (
        {
            "runs": [
                {
                    "scenario": "x.yaml",
                    "overrides": {"assignment.algorithm": "hungarian"},
                    "algorithms": ["sequence"],
                }
            ]
        },
        "runs[0].overrides",
    ),
    ([1, 2], "expected a mapping"),
    ({"runs": [{"scenario": "x.yaml"}], "workers": 3}, "workers: unknown field"),
]


@pytest.mark.parametrize(("doc", "text"), BAD_SPECS, ids=[t for _, t in BAD_SPECS])
def test_bad_spec_exits_2_naming_the_field(
    doc: Any, text: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    spec = write_spec(tmp_path, doc)
    code = run(["campaign", str(spec), "--out", str(tmp_path / "out")])
    _, err = capsys.readouterr()
    assert code == 2
    assert text in err
    assert "Traceback" not in err
    assert not (tmp_path / "out").exists()
    with pytest.raises(ScenarioError):
        load_campaign(spec)


def test_missing_spec_file_exits_2(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert run(["campaign", str(tmp_path / "nope.yaml"), "--out", str(tmp_path / "o")]) == 2
    assert "file not found" in capsys.readouterr().err


# -- seeds: {count}, batches, disturbance columns ------------------------------------------


def test_seed_ranges_expand_like_the_explicit_list(tmp_path: Path) -> None:
    def seeds(s: Any) -> list[int]:
        spec = parse_campaign({"runs": [{"scenario": "x.yaml", "seeds": s}]}, base_dir=tmp_path)
        return [r.seed for r in spec.runs]

    assert seeds({"count": 3}) == [0, 1, 2] == seeds([0, 1, 2])
    assert seeds({"start": 10, "count": 2}) == [10, 11]
    spec = parse_campaign(
        {"runs": [{"scenario": "x.yaml", "seeds": {"count": 2}, "algorithms": ["hungarian"]}]},
        base_dir=tmp_path,
    )
    assert [r.id for r in spec.runs] == ["x-s0-hungarian", "x-s1-hungarian"]


SEED_SPECS = [
    ({"count": 0}, "runs[0].seeds.count: Input should be greater than or equal to 1"),
    ({"count": 100_001}, "runs[0].seeds.count: Input should be less than or equal to 100000"),
    ({"count": "3"}, "runs[0].seeds.count: Input should be a valid integer"),
    ({"count": 2.0}, "runs[0].seeds.count: Input should be a valid integer"),
    ({"start": -1, "count": 2}, "runs[0].seeds.start"),
    ({"cnt": 3}, "runs[0].seeds.cnt: unknown field"),
    ({"start": 2**63 - 1, "count": 2}, "runs[0].seeds: start + count - 1"),
    ("many", "runs[0].seeds: Input should be a valid list"),
]


@pytest.mark.parametrize(("seeds", "text"), SEED_SPECS, ids=[str(s) for s, _ in SEED_SPECS])
def test_bad_seed_ranges_name_the_field(
    seeds: Any, text: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    spec = write_spec(tmp_path, {"runs": [{"scenario": "x.yaml", "seeds": seeds}]})
    assert run(["campaign", str(spec), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert text in err, err
    assert "list[" not in err and "function-after" not in err  # no pydantic internals
    assert not (tmp_path / "out").exists()


def test_too_many_runs_is_refused_before_expanding_them(tmp_path: Path) -> None:
    doc = {
        "runs": [
            {"scenario": "x.yaml", "id": f"e{i}", "seeds": {"count": 100_000}}
            for i in range(1000)  # 10**8 runs: refused at once, not built
        ]
    }
    with pytest.raises(ScenarioError, match=r"too many: 100000000 runs, at most 100000"):
        parse_campaign(doc, base_dir=tmp_path)


def test_batches_keep_sources_together_and_lose_no_run(tmp_path: Path) -> None:
    spec = parse_campaign(
        {
            "runs": [
                {
                    "generate": GEN,
                    "seeds": {"count": 7},
                    "algorithms": ["negotiation", "hungarian"],
                },
                {"generate": {**GEN, "seed": 4}, "seeds": {"count": 3}},
            ]
        },
        base_dir=tmp_path,
    )
    for size in (1, 2, 3, 50):
        bs = batches(spec.runs, size)
        assert sorted(r.id for b in bs for r in b) == sorted(r.id for r in spec.runs)
        for b in bs:
            assert 1 <= len(b) <= size
            assert len({json.dumps([r.generate, r.overrides], sort_keys=True) for r in b}) == 1


def test_rows_do_not_depend_on_batching_or_workers(cluster: Any, tmp_path: Path) -> None:
    spec = parse_campaign(
        {
            "runs": [
                {"generate": GEN, "seeds": {"count": 5}, "algorithms": ["negotiation", "hungarian"]}
            ]
        },
        base_dir=tmp_path,
    )
    noisy = {"assignment_ms_max", "wall_s"}
    got = []
    for k, size in enumerate((1, 3, None)):
        res = run_campaign(
            spec, tmp_path / f"o{k}", scheduler=cluster.scheduler_address, batch=size
        )
        got.append([{c: v for c, v in r.items() if c not in noisy} for r in res.rows])
    assert got[0] == got[1] == got[2]
    assert [r["id"] for r in got[0]] == [r.id for r in spec.runs]
    assert [r["makespan_s"] for r in got[0][::2]] == [
        oracle_generated(s)["makespan_s"] for s in range(5)
    ]
    for r in got[0]:  # a perfect world: no disturbance in effect, no message sent over a link
        assert (r["wind_mps"], r["gust_mps"], r["position_sigma_m"], r["comms_loss"]) == (
            0,
            0,
            0,
            0,
        )
        assert (r["messages"], r["messages_lost"]) == (0, 0)


def test_scheduler_from_the_environment(
    cluster: Any,
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
) -> None:
    spec = write_spec(tmp_path, {"runs": [{"generate": GEN, "seeds": {"count": 2}}]})
    monkeypatch.setenv("UAVFLEET_SCHEDULER", cluster.scheduler_address)
    code = run(["campaign", str(spec), "--out", str(tmp_path / "out"), "-q", "--no-report"])
    assert code == 0, capsys.readouterr().err
    assert len(read_rows(tmp_path / "out" / "campaign.csv")) == 2
    monkeypatch.setenv("UAVFLEET_SCHEDULER", "tcp://127.0.0.1:9")  # nobody there
    code = run(["campaign", str(spec), "--out", str(tmp_path / "o2"), "-q", "--no-report"])
    assert code == 2
    assert "scheduler: cannot connect" in capsys.readouterr().err


def test_an_edited_scenario_file_is_built_again(tmp_path: Path) -> None:
    """The worker's scenario cache is keyed by the file's size and modification time."""
    import os

    path = tmp_path / "s.yaml"
    path.write_text(POPUPS.read_text(encoding="utf-8"), encoding="utf-8")
    r = RunSpec("a", 1, str(path))
    first = execute_batch([r], str(tmp_path / "out"))[0]
    data = yaml.safe_load(path.read_text(encoding="utf-8"))
    data["tasks"] = data["tasks"][:1]
    path.write_text(yaml.safe_dump(data), encoding="utf-8")
    os.utime(path, ns=(1, 1))
    second = execute_batch([r], str(tmp_path / "out"))[0]
    assert (first["tasks_total"], second["tasks_total"]) == (
        len(yaml.safe_load(POPUPS.read_text())["tasks"]),
        1,
    )


def test_robustness_campaign_is_valid() -> None:
    c = load_campaign(ROOT / "scenarios" / "campaigns" / "robustness.yaml")
    assert len(c.runs) == 400
    assert {r.algorithm for r in c.runs} == {"negotiation", "hungarian"}
    assert sorted({r.seed for r in c.runs}) == list(range(100))
    env = c.runs[0].overrides["environment"]
    assert env["wind"]["speed_mps"] == 5 and env["comms"]["loss"] == 0.1
    assert env["navigation"]["position_sigma_m"] == 1.0


@pytest.mark.parametrize("name", ["robustness.yaml", "uncertain_world.yaml", "example.yaml"])
def test_shipped_campaign_runs_build_valid_scenarios(name: str) -> None:
    """Every distinct scenario a shipped campaign flies (its overrides applied) passes
    validation: a campaign whose every run fails (a wind the aircraft cannot fly against,
    say) is caught here rather than after hours of runs."""
    from uavfleet.campaign import build_scenario

    c = load_campaign(ROOT / "scenarios" / "campaigns" / name)
    seen = {}
    for r in c.runs:
        key = repr((r.scenario, r.generate, sorted(r.overrides.items())))
        if key not in seen:
            seen[key] = build_scenario(r)
    assert seen
