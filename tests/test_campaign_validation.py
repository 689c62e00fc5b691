"""A campaign is validated whole before it runs: every distinct scenario x override x
assigner is built and validated up front. A bad one is one report on stderr naming the
campaign file's field (``runs[1].overrides.environment.wind.speed_mps: ...``), exit status
2, no dask cluster started and nothing written (the output directory is not made).

The CLI cases run ``uavfleet campaign`` as a subprocess (what a user sees); the property
compares :func:`check_campaign` with an oracle that builds every run's scenario alone."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from uavfleet.campaign import build_scenario, check_campaign, load_campaign, parse_campaign
from uavfleet.errors import ScenarioError

ROOT = Path(__file__).parent.parent
SIM = ROOT / "scenarios" / "paper_simulation.yaml"  # 3 UAVs at 2 m/s
POPUPS = ROOT / "scenarios" / "paper_flight_popups.yaml"  # 2 UAVs at 15 m/s
GEN = {"uavs": 2, "tasks": 3, "obstacles": 2, "popups": 0, "seed": 3}
SRC = str(ROOT / "src")


def cli(*args: str, cwd: Path) -> subprocess.CompletedProcess[str]:
    env = dict(os.environ)
    env["PYTHONPATH"] = SRC + (os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH") else "")
    env.pop("UAVFLEET_SCHEDULER", None)
    return subprocess.run(
        [sys.executable, "-c", "from uavfleet.cli import main; main()", *args],
        cwd=cwd,
        env=env,
        capture_output=True,
        text=True,
        check=False,
    )


def entry(scenario: Path = SIM, **kw: Any) -> dict[str, Any]:
    return {"scenario": str(scenario), "seeds": [1], **kw}


# (campaign document or raw YAML text, the field every listed problem names, its message)
BAD: list[tuple[str, Any, str, str]] = [
    (
        "typo",
        {"runs": [entry(overrides={"sim.t_maxs": 200})]},
        "runs[0].overrides.sim.t_maxs",
        "unknown key; did you mean 't_max_s'?",
    ),
    (
        "wind-faster-than-the-uavs",
        {
            "runs": [
                entry(POPUPS, id="ok"),
                entry(id="windy", overrides={"environment": {"wind": {"speed_mps": 5}}}),
            ]
        },
        "runs[1].overrides.environment.wind.speed_mps",
        "5 m/s is not below uavs[0] (uav1)'s speed_mps 2 m/s",
    ),
    (
        "dotted-wind-on-a-generated-entry",
        {"runs": [{"generate": GEN, "overrides": {"environment.wind.speed_mps": 50}}]},
        "runs[0].overrides.environment.wind.speed_mps",
        "50 m/s is not below",
    ),
    (
        "unknown-assigner",
        {"runs": [entry(overrides={"assignment.algorithm": "greedy"})]},
        "runs[0].overrides.assignment.algorithm",
        "unknown assigner 'greedy' (known: ",
    ),
    (
        "nan",
        "runs:\n  - {scenario: %SIM%, seeds: [1], overrides: {sim.dt_s: .nan}}\n",
        "runs[0].overrides.sim.dt_s",
        "must be a finite number, got nan",
    ),
    (
        "infinite-horizon",
        "runs:\n  - {scenario: %SIM%, overrides: {sim.t_max_s: .inf}}\n",
        "runs[0].overrides.sim.t_max_s",
        "must be a finite number",
    ),
    (
        "too-many-ticks",
        {"runs": [entry(overrides={"sim.dt_s": 1e-6})]},
        "runs[0].overrides.sim.dt_s",
        "ticks over sim.t_max_s 400 s, at most",
    ),
    (
        "string-for-a-number",
        {"runs": [entry(overrides={"sim.t_max_s": "200"})]},
        "runs[0].overrides.sim.t_max_s",
        "",
    ),
    (
        "missing-scenario-file",
        {"runs": [{"scenario": "nowhere.yaml"}]},
        "runs[0].scenario",
        "nowhere.yaml: file not found",
    ),
    (
        "bad-key",
        {"runs": [entry(overrides={"sim..t_max_s": 1})]},
        "runs[0].overrides",
        "key 'sim..t_max_s': expected dotted field names",
    ),
    (
        "overlapping-keys",
        {"runs": [entry(overrides={"environment": {}, "environment.wind.speed_mps": 1})]},
        "runs[0].overrides",
        "key 'environment.wind.speed_mps' lies inside key 'environment'",
    ),
    (
        "too-many-override-keys",
        {"runs": [entry(overrides={f"k{i}": 1 for i in range(1001)})]},
        "runs[0].overrides",
        "at most 1000",
    ),
    (
        # one anchored mapping of overrides shared by two entries: both are named
        "anchor-shared-by-two-entries",
        "runs:\n"
        "  - {scenario: %SIM%, id: a, overrides: &bad {sim.dt_s: -1}}\n"
        "  - {scenario: %SIM%, id: b, overrides: *bad}\n",
        "runs[*].overrides.sim.dt_s",
        "",
    ),
    (
        "alias-bomb",
        "a: &a [1, 1, 1, 1, 1, 1, 1, 1, 1, 1]\n"
        + "".join(
            f"{c}: &{c} [{', '.join(['*' + p] * 10)}]\n"
            for p, c in zip("abcdefg", "bcdefgh", strict=True)
        )
        + "runs:\n  - {scenario: %SIM%, overrides: {x: *h}}\n",
        "",
        "expands (through aliases) to more than",
    ),
    (
        "deep-nesting",
        "runs:\n  - {scenario: %SIM%, overrides: {sim: " + "{a: " * 80 + "1" + "}" * 81 + "}\n",
        "",
        "deeper than 64 levels",
    ),
    ("a-billion-seeds", {"runs": [entry(seeds={"count": 10**9})]}, "runs[0].seeds.count", ""),
    (
        "seeds-count-1e9",
        "runs:\n  - {scenario: %SIM%, seeds: {count: 1e9}}\n",
        "runs[0].seeds.count",
        "valid integer",
    ),
    ("negative-count", {"runs": [entry(seeds={"count": -5})]}, "runs[0].seeds.count", ""),
    (
        "huge-start",
        {"runs": [entry(seeds={"start": 2**63, "count": 1})]},
        "runs[0].seeds.start",
        "",
    ),
    (
        "start-plus-count-overflows",
        {"runs": [entry(seeds={"start": 2**63 - 2, "count": 5})]},
        "runs[0].seeds",
        "the last seed must be at most 2**63 - 1",
    ),
    (
        "many-entries-times-seeds",
        {"runs": [entry(id=f"e{i}", seeds={"count": 100_000}) for i in range(2)]},
        "runs",
        "too many: 200000 runs, at most 100000",
    ),
]


@pytest.mark.parametrize(("doc", "field", "text"), [b[1:] for b in BAD], ids=[b[0] for b in BAD])
def test_a_bad_campaign_is_refused_before_anything_runs(
    doc: Any, field: str, text: str, tmp_path: Path
) -> None:
    spec = tmp_path / "campaign.yaml"
    if isinstance(doc, str):
        spec.write_text(doc.replace("%SIM%", json.dumps(str(SIM))), encoding="utf-8")
    else:
        spec.write_text(yaml.safe_dump(doc), encoding="utf-8")
    out = tmp_path / "out"
    p = cli("campaign", "campaign.yaml", "--out", "out", cwd=tmp_path)
    assert p.returncode == 2, p.stderr
    err = p.stderr
    assert "Traceback" not in err and "internal error" not in err, err
    assert p.stdout == ""
    assert not out.exists()  # nothing written, not even an empty directory
    assert "runs (" not in err  # no progress line: nothing started
    lines = err.strip().splitlines()
    assert lines[0].startswith("campaign.yaml"), err  # one report, headed by the campaign file
    problems = [ln.strip() for ln in lines[1:]] or [lines[0]]
    assert any(text in ln for ln in problems), err
    if field:
        heads = [ln.split(": ")[0] for ln in problems]
        if "*" in field:  # both entries named
            assert sorted(heads) == [field.replace("*", "0"), field.replace("*", "1")], err
        else:
            assert set(heads) == {field}, err


def test_a_good_campaign_passes_the_check_and_names_nothing(tmp_path: Path) -> None:
    """The shipped campaigns pass (the README runs them), and the
    checked spec is the parsed one, marked checked."""
    for name in ("example.yaml", "robustness.yaml", "uncertain_world.yaml"):
        path = ROOT / "scenarios" / "campaigns" / name
        unchecked = load_campaign(path, check=False)
        checked = load_campaign(path)
        assert checked.checked and not unchecked.checked
        assert checked.runs == unchecked.runs


def test_the_check_reads_each_file_once_and_leaves_its_data_alone(tmp_path: Path) -> None:
    """Overrides are applied to a copy: a nested override of one entry does not leak into
    another entry's scenario built from the same (cached) file contents."""
    spec = parse_campaign(
        {
            "runs": [
                {
                    "scenario": str(POPUPS),
                    "id": "a",
                    "overrides": {"environment.wind.speed_mps": 5},
                },
                {"scenario": str(POPUPS), "id": "b"},
            ]
        }
    )
    check_campaign(spec)
    a, b = (build_scenario(r) for r in spec.runs)
    assert a.environment.wind.speed_mps == 5 and b.environment.wind.speed_mps == 0


# -- property: the check agrees with building every run alone ------------------------------

VALUES = {
    "sim.dt_s": [0.1, 0.2, -1.0, float("nan"), "x"],
    "environment.wind.speed_mps": [0.0, 1.0, 5.0, 50.0],
    "assignment.algorithm": ["negotiation", "hungarian", "greedy"],
    "environment.comms.loss": [0.0, 0.1, 1.5],
}

overrides_st = st.dictionaries(st.sampled_from(sorted(VALUES)), st.integers(0, 4), max_size=3).map(
    lambda d: {k: VALUES[k][i % len(VALUES[k])] for k, i in d.items()}
)
entries_st = st.lists(
    st.tuples(st.sampled_from([SIM, POPUPS]), overrides_st, st.booleans()),
    min_size=1,
    max_size=3,
)


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(entries_st)
def test_check_fails_exactly_for_the_entries_whose_runs_fail_to_build(
    entries: list[tuple[Path, dict[str, Any], bool]],
) -> None:
    doc = {
        "runs": [
            {
                "scenario": str(path),
                "id": f"e{i}",
                "seeds": [1, 2],
                "overrides": ov,
                **(
                    {"algorithms": ["negotiation", "sequence"]}
                    if two_algs and "assignment.algorithm" not in ov
                    else {}
                ),
            }
            for i, (path, ov, two_algs) in enumerate(entries)
        ]
    }
    spec = parse_campaign(doc)
    bad_entries = set()
    for r in spec.runs:  # the oracle: every run's scenario built on its own, from the file
        try:
            build_scenario(r)
        except ScenarioError:
            bad_entries.add(r.entry)
    try:
        checked = check_campaign(spec, "c.yaml")
    except ScenarioError as exc:
        named = {int(p.path.split("]")[0].removeprefix("runs[")) for p in exc.problems}
        assert named == bad_entries, exc.report()
        for p in exc.problems:  # every problem is an override's field (the files are fine)
            head, _, key = p.path.partition(".overrides.")
            given_keys = doc["runs"][int(head.removeprefix("runs[").rstrip("]"))]["overrides"]
            assert any(key == k or key.startswith(k + ".") for k in given_keys), exc.report()
    else:
        assert bad_entries == set()
        assert checked.checked
