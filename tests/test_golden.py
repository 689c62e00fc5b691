"""Golden runs: every shipped scenario (``scenarios/*.yaml``) flown end to end with its
own seed; the deterministic part of its summary, its event counts and its trace
fingerprint must equal the checked-in ``tests/golden/<name>.json``.

A change of behaviour shows here first. When it is intended, regenerate (and review the
diff in the commit)::

    UAVFLEET_REGEN_GOLDEN=1 python -m pytest tests/test_golden.py
"""

from __future__ import annotations

import json
import os
from collections import Counter
from pathlib import Path
from typing import Any

import pytest

from uavfleet import api

ROOT = Path(__file__).resolve().parents[1]
GOLDEN = Path(__file__).resolve().parent / "golden"
SCENARIOS = sorted((ROOT / "scenarios").glob("*.yaml"))
# measured wall-clock figures: not deterministic
_MEASURED = ("assignment_ms", "planning_ms", "wall_s")


def golden_record(path: Path) -> dict[str, Any]:
    """What is compared for one scenario: summary (minus measured times), how many events
    of each type, and the trace fingerprint."""
    scenario = api.load_scenario(path)
    if any(u.dynamics == "jsbsim" for u in scenario.uavs):
        pytest.importorskip("jsbsim")
    trace = api.simulate(scenario)
    summary = {k: v for k, v in trace.summary.items() if k not in _MEASURED}
    counts = Counter(e.type for e in trace.events)
    return {
        "summary": summary,
        "event_counts": dict(sorted(counts.items())),
        "fingerprint": trace.fingerprint(),
    }


def test_every_shipped_scenario_has_a_golden_file():
    assert SCENARIOS, "no shipped scenarios found"
    if os.environ.get("UAVFLEET_REGEN_GOLDEN"):
        pytest.skip("regenerating")
    missing = [p.stem for p in SCENARIOS if not (GOLDEN / f"{p.stem}.json").is_file()]
    assert not missing, f"no golden file for {missing}: regenerate (module docstring)"


@pytest.mark.parametrize("path", SCENARIOS, ids=[p.stem for p in SCENARIOS])
def test_shipped_scenario_matches_its_golden_run(path: Path):
    got = json.loads(json.dumps(golden_record(path)))  # tuples -> lists, as stored
    gold = GOLDEN / f"{path.stem}.json"
    if os.environ.get("UAVFLEET_REGEN_GOLDEN"):
        gold.write_text(json.dumps(got, indent=2) + "\n", encoding="utf-8")
        return
    if not gold.is_file():
        pytest.fail(f"{gold.name} missing: regenerate (module docstring)")
    want = json.loads(gold.read_text(encoding="utf-8"))
    assert got["summary"] == want["summary"]
    assert list(got["summary"]) == list(want["summary"]), "summary key order (summary.json bytes)"
    assert got["event_counts"] == want["event_counts"]
    assert got["fingerprint"] == want["fingerprint"]
