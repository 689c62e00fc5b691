"""The product's front door: load, plan, simulate, write. The CLI is a thin shell on this.

>>> from uavfleet import api
>>> s = api.load_scenario("scenarios/paper_simulation.yaml")  # doctest: +SKIP
>>> trace = api.simulate(s, seed=1)                              # doctest: +SKIP
>>> api.write_outputs(trace, "out/paper")                        # doctest: +SKIP
"""

from __future__ import annotations

import os
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

from uavfleet.planning import Planner, PlanResult
from uavfleet.scenario import load_scenario as _load_scenario
from uavfleet.scenario import parse_scenario as _parse_scenario
from uavfleet.sim import Trace, components, read_run, write_run
from uavfleet.sim.engine import ProgressFn, Simulator
from uavfleet.sim.rundir import check_out_dir, staged_run_dir
from uavfleet.world import Point, Scenario

__all__ = [
    "check_out_dir",
    "load_scenario",
    "make_planner",
    "parse_scenario",
    "plan_path",
    "read_run",
    "simulate",
    "simulator",
    "write_outputs",
]


def load_scenario(path: str | os.PathLike[str]) -> Scenario:
    """Read and validate a scenario file, its algorithm names included (an unknown
    ``planning.algorithm`` is a :class:`~uavfleet.errors.ScenarioError` naming the field)."""
    scenario = _load_scenario(path)
    components.ensure_valid(scenario, source=str(path))
    return scenario


def parse_scenario(data: Mapping[str, Any], source: str | None = None) -> Scenario:
    """:func:`load_scenario` for an already-loaded mapping."""
    scenario = _parse_scenario(data, source=source)
    components.ensure_valid(scenario, source=source)
    return scenario


def make_planner(scenario: Scenario, algorithm: str | None = None) -> Planner:
    """A planner over the scenario's known obstacles, inflated by its margin."""
    return components.make_planner(scenario, scenario.sim.seed, algorithm)


def plan_path(
    scenario: Scenario, start: Point, goal: Point, algorithm: str | None = None
) -> PlanResult:
    """Shortest admissible path from ``start`` to ``goal`` (m) among the scenario's obstacles."""
    return make_planner(scenario, algorithm).plan(start, goal, budget_s=scenario.planning.budget_s)


def simulator(scenario: Scenario, *, seed: int | None = None, **options: Any) -> Simulator:
    """A :class:`~uavfleet.sim.engine.Simulator` for one run, its algorithms built by
    :func:`uavfleet.sim.components.build` from the scenario and ``seed``; ``options`` are
    the simulator's (``clock``, ``drivers``, ``monitor``, ``progress``, or a ready
    ``planner``, ``assigner``, ``avoider``, ``costs`` or ``components``)."""
    return Simulator(scenario, seed=seed, **options)


def simulate(
    scenario: Scenario,
    *,
    seed: int | None = None,
    progress: ProgressFn | None = None,
    **options: Any,
) -> Trace:
    """Run the whole mission; ``seed`` defaults to the scenario's ``sim.seed``."""
    return simulator(scenario, seed=seed, progress=progress, **options).run()


def write_outputs(
    trace: Trace,
    out_dir: str | os.PathLike[str],
    *,
    picture: bool = True,
    animation: bool = False,
    animation_progress: Callable[[int, int], None] | None = None,
) -> Path:
    """Write the run directory (trajectory.csv, events.jsonl, summary.json, scenario.yaml),
    mission.png when matplotlib is installed and ``picture`` is set, and animation.gif with
    ``animation``. The directory is replaced whole (:mod:`uavfleet.sim.rundir`): readers see
    the previous run or this one, never a mix, and no file of the previous run stays."""
    out = Path(out_dir)
    with staged_run_dir(out) as stage:
        write_run(trace, stage)
        if picture:
            try:
                from uavfleet.viz.mission_map import save_mission_png
            except ImportError:
                pass
            else:
                save_mission_png(trace, stage / "mission.png")
        if animation:
            from uavfleet.viz import animate_mission

            animate_mission(trace, stage / "animation.gif", progress=animation_progress)
    return out
