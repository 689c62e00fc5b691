"""Third-party implementations through entry points: the example plugin package
(tests/plugin_example, installed into the test venv by `make test`) is usable by name from a
scenario file, and a broken plugin is named in a clear error instead of breaking the rest."""

from __future__ import annotations

from pathlib import Path

import pytest

from uavfleet import api
from uavfleet.assignment.base import ASSIGNERS
from uavfleet.cli import run
from uavfleet.registry import Registry
from uavfleet.scenario import load_scenario

pytest.importorskip("uavfleet_example_plugin", reason="make test installs tests/plugin_example")

ROOT = Path(__file__).resolve().parent.parent
PAPER = ROOT / "scenarios" / "paper_simulation.yaml"


def _with(tmp_path: Path, **sections: dict[str, str]) -> Path:
    import yaml

    data = yaml.safe_load(PAPER.read_text(encoding="utf-8"))
    for key, value in sections.items():
        data.setdefault(key, {}).update(value)
    out = tmp_path / "s.yaml"
    out.write_text(yaml.safe_dump(data), encoding="utf-8")
    return out


def test_plugins_are_listed_beside_the_built_ins() -> None:
    assert {"nearest", "negotiation"} <= set(ASSIGNERS.names())
    from uavfleet.avoidance.base import AVOIDERS
    from uavfleet.planning.base import PLANNERS

    assert "example_visibility" in PLANNERS.names() and "cautious" in AVOIDERS.names()


def test_a_scenario_flies_with_all_three_plugins_by_name(tmp_path: Path) -> None:
    path = _with(
        tmp_path,
        assignment={"algorithm": "nearest"},
        planning={"algorithm": "example_visibility"},
        avoidance={"algorithm": "cautious"},
    )
    assert run(["validate", str(path)]) == 0
    s = load_scenario(path)
    sim = api.simulator(s, seed=1)
    names = {type(sim.assigner).__name__, type(sim.planner).__name__, type(sim.avoider).__name__}
    assert names == {"NearestTaskAssigner", "ExamplePlanner", "CautiousAvoider"}
    trace = sim.run()
    assert trace.summary["tasks_completed"] == trace.summary["tasks_total"]
    assert trace.summary["obstacle_intrusions"] == 0
    # the nearest-task rule really decided: each first assignment is the UAV's nearest
    # task among those not taken by a UAV earlier in id order (by planner length)
    first = {}
    for e in trace.events_of("TaskAssigned"):
        if e.t_s == 0.0:
            first[e.data["uav"]] = e.data["task"]
    planner = api.simulator(s, seed=1).planner
    taken: set[str] = set()
    for u in sorted(s.uavs, key=lambda u: u.id):
        best = min(
            (t for t in s.tasks if t.id not in taken),
            key=lambda t: (planner.plan(u.position, t.position).length, t.id),
        )
        assert first[u.id] == best.id
        taken.add(best.id)


def test_a_broken_plugin_is_named_not_fatal(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    dist = tmp_path / "broken_plugin-0.1.dist-info"
    dist.mkdir()
    (dist / "METADATA").write_text("Metadata-Version: 2.1\nName: broken-plugin\nVersion: 0.1\n")
    (dist / "entry_points.txt").write_text(
        "[uavfleet.assigners]\nbroken = no_such_module_here:Thing\n"
    )
    monkeypatch.syspath_prepend(str(tmp_path))
    reg: Registry[object] = Registry("assigner")
    assert "broken" not in reg.names()
    assert "no_such_module_here" in reg.broken()["broken"]
    from uavfleet.errors import InputError

    with pytest.raises(InputError, match="plugin 'broken' failed to load"):
        reg.spec("broken")
    assert "nearest" in reg.names()  # the good plugin still loads
