"""The paper's experiments reproduced: run its three scenarios, draw its figures, compare.

:func:`reproduce` runs the shipped scenarios ``paper_simulation`` (§7, Figs. 5–6),
``paper_flight_nofly`` (§8, Figs. 8–9, Table 2) and ``paper_flight_popups`` (§8, Fig. 10),
writes one run directory per scenario under ``out`` (trajectory, events, summary,
``mission.png``, ``timing.png``, ``report.html`` and the scenario's own figure:
``snapshots.png``, ``table2.md`` or ``detours.png``) and ``out/paper.md``, a document that
sets uavfleet's numbers beside the paper's.

Every uavfleet number in ``paper.md`` is computed here from the traces (the functions
:func:`assignment_facts`, :func:`tasks_completed_by`, :func:`table2`,
:func:`~uavfleet.viz.detours.popup_detours`, :func:`event_computes`) and, for path
planning, by running the paper's planner and the exact one on the same queries
(:func:`compare_planners`, ``out/planning/candidates.png``); only the paper's own figures
are constants (:data:`PAPER`). Same scenarios and seeds give the same files, except the measured
compute times (``*_ms``) and what is drawn from them (``timing.png``, the reports).

Units: metres in each scenario's local east-north frame, mission seconds, wall-clock
milliseconds for compute times.

The package's pieces, each importing only those above it:

- :mod:`~uavfleet.reproduce.constants`: the paper's numbers (:data:`PAPER`) and scenarios
- :mod:`~uavfleet.reproduce.facts`: what a trace says (negotiations, event compute times)
- :mod:`~uavfleet.reproduce.figures`: captions of the Fig. 5 snapshots
- :mod:`~uavfleet.reproduce.planners`: the paper's path planner against the exact one
- :mod:`~uavfleet.reproduce.runs`: running one scenario (:func:`run_paper_scenario`)
- :mod:`~uavfleet.reproduce.mavlink_flight`: the pop-up flight over MAVLink, in processes
  (:func:`fly_popups_over_mavlink`, optional)
- :mod:`~uavfleet.reproduce.text`, :mod:`~uavfleet.reproduce.section_simulation`,
  :mod:`~uavfleet.reproduce.section_flights`, :mod:`~uavfleet.reproduce.section_mavlink`,
  :mod:`~uavfleet.reproduce.section_planning`,
  :mod:`~uavfleet.reproduce.markdown`: ``paper.md``
- :mod:`~uavfleet.reproduce.experiments`: all of it (:func:`reproduce`)
- :mod:`~uavfleet.reproduce.readme_images`: the README's pictures
"""

from uavfleet.reproduce.constants import (
    FLIGHT_NOFLY,
    FLIGHT_POPUPS,
    PAPER,
    PAPER_SCENARIOS,
    SCENARIO_KEYS,
    SIMULATION,
    PaperScenario,
    Progress,
)
from uavfleet.reproduce.experiments import reproduce, run_planner_comparison
from uavfleet.reproduce.facts import (
    AssignmentFacts,
    EventCompute,
    assignment_facts,
    event_computes,
    handovers,
    snapshot_plan,
    table2,
    tasks_completed_by,
)
from uavfleet.reproduce.figures import snapshot_caption
from uavfleet.reproduce.markdown import render_paper_md, write_paper_md
from uavfleet.reproduce.mavlink_flight import MavlinkFlight, fly_popups_over_mavlink
from uavfleet.reproduce.planners import GapRow, PlannerComparison, compare_planners
from uavfleet.reproduce.readme_images import (
    FIXED_WING_PANEL_SIZE,
    README_IMAGE_SIZE,
    write_fixed_wing_image,
    write_readme_images,
)
from uavfleet.reproduce.runs import (
    Reproduction,
    ScenarioRun,
    find_scenario_dir,
    prepare_out,
    run_paper_scenario,
)

__all__ = [
    "FIXED_WING_PANEL_SIZE",
    "FLIGHT_NOFLY",
    "FLIGHT_POPUPS",
    "PAPER",
    "PAPER_SCENARIOS",
    "README_IMAGE_SIZE",
    "SCENARIO_KEYS",
    "SIMULATION",
    "AssignmentFacts",
    "EventCompute",
    "GapRow",
    "MavlinkFlight",
    "PaperScenario",
    "PlannerComparison",
    "Progress",
    "Reproduction",
    "ScenarioRun",
    "assignment_facts",
    "compare_planners",
    "event_computes",
    "find_scenario_dir",
    "fly_popups_over_mavlink",
    "handovers",
    "prepare_out",
    "render_paper_md",
    "reproduce",
    "run_paper_scenario",
    "run_planner_comparison",
    "snapshot_caption",
    "snapshot_plan",
    "table2",
    "tasks_completed_by",
    "write_fixed_wing_image",
    "write_paper_md",
    "write_readme_images",
]
