"""All of the paper at once: every paper scenario run, then ``paper.md`` (:func:`reproduce`)."""

from __future__ import annotations

import os
from collections.abc import Callable, Sequence
from pathlib import Path

from uavfleet.errors import InputError
from uavfleet.reproduce.constants import SCENARIO_KEYS, SIMULATION
from uavfleet.reproduce.markdown import write_paper_md
from uavfleet.reproduce.mavlink_flight import DEFAULT_RATE, fly_popups_over_mavlink
from uavfleet.reproduce.planners import PlannerComparison, compare_planners
from uavfleet.reproduce.runs import (
    Reproduction,
    ScenarioRun,
    _spec,
    find_scenario_dir,
    prepare_out,
    run_paper_scenario,
)


def reproduce(
    out: str | os.PathLike[str],
    *,
    scenarios: Sequence[str] = SCENARIO_KEYS,
    scenario_dir: str | os.PathLike[str] | None = None,
    animate: bool = False,
    animation_max_frames: int | None = None,
    progress: Callable[[str, float, str], None] | None = None,
    planning: bool = True,
    mavlink: bool = False,
    mavlink_rate: float = DEFAULT_RATE,
) -> Reproduction:
    """Run the paper scenarios ``scenarios`` and write their run directories and
    ``out/paper.md``. ``progress(scenario, fraction, stage)`` reports each one's work.
    With ``planning``, also compare the paper's path planner with the exact one
    (:func:`run_planner_comparison`: ``out/planning/candidates.png`` and a section of
    ``paper.md``). With ``mavlink``, also fly the pop-up scenario over MAVLink with
    ``uavfleet sim-vehicle`` and ``uavfleet ground-station`` processes at ``mavlink_rate``
    (:func:`~uavfleet.reproduce.mavlink_flight.fly_popups_over_mavlink`; progress reported
    as scenario ``"mavlink"``)."""
    if not scenarios:
        raise InputError("scenarios: at least one paper scenario is needed")
    for k in scenarios:
        _spec(k)
    root = prepare_out(out)
    runs: list[ScenarioRun] = []
    for key in scenarios:

        def one(frac: float, stage: str, key: str = key) -> None:
            if progress is not None:
                progress(key, frac, stage)

        runs.append(
            run_paper_scenario(
                key,
                root,
                scenario_dir=scenario_dir,
                animate=animate,
                animation_max_frames=animation_max_frames,
                progress=one,
            )
        )
    flight = None
    if mavlink:

        def fly(frac: float, stage: str) -> None:
            if progress is not None:
                progress("mavlink", frac, stage)

        flight = fly_popups_over_mavlink(
            root, scenario_dir=scenario_dir, rate=mavlink_rate, progress=fly
        )
    cmp = run_planner_comparison(root, scenario_dir=scenario_dir) if planning else None
    md = write_paper_md(root, runs, cmp, flight)
    return Reproduction(root, tuple(runs), md, cmp, flight)


def run_planner_comparison(
    out: str | os.PathLike[str], *, scenario_dir: str | os.PathLike[str] | None = None
) -> PlannerComparison:
    """The path-planning comparison on the paper simulation's map (and random maps), its
    Fig. 3 written to ``out/planning/candidates.png``."""
    from uavfleet import api

    root = prepare_out(out)
    src = Path(scenario_dir) if scenario_dir is not None else find_scenario_dir()
    path = src / _spec(SIMULATION).file
    if not path.is_file():
        raise InputError(f"scenario: {path} not found")
    return compare_planners(api.load_scenario(path), root / "planning")
