"""The paper's published numbers and the shipped scenarios that reproduce its experiments.

Only the paper's own figures are typed here (Moon, Oh and Shim, §7-8); nothing of ours.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

Progress = Callable[[float, str], None]
"""``progress(fraction_done, stage)``: fraction in [0, 1] of one scenario's work."""


@dataclass(frozen=True)
class PaperScenario:
    """A shipped scenario that reproduces one experiment of the paper."""

    key: str
    file: str
    title: str
    paper_ref: str


SIMULATION = "paper_simulation"
FLIGHT_NOFLY = "paper_flight_nofly"
FLIGHT_POPUPS = "paper_flight_popups"

PAPER_SCENARIOS: tuple[PaperScenario, ...] = (
    PaperScenario(SIMULATION, "paper_simulation.yaml", "Simulation", "§7, Figs. 5 and 6"),
    PaperScenario(
        FLIGHT_NOFLY,
        "paper_flight_nofly.yaml",
        "Flight test 1: no-fly zone",
        "§8, Figs. 8 and 9, Table 2",
    ),
    PaperScenario(
        FLIGHT_POPUPS, "paper_flight_popups.yaml", "Flight test 2: pop-up threats", "§8, Fig. 10"
    ),
)
SCENARIO_KEYS = tuple(s.key for s in PAPER_SCENARIOS)

# The paper's published numbers (Moon, Oh and Shim, §7–8). Nothing of ours is typed here.
PAPER: Mapping[str, Any] = {
    "sim_uavs": 3,
    "sim_obstacles": 10,
    "sim_tasks": 10,
    "sim_margin_m": 2.0,
    "sim_assignments": 10,
    "sim_fig6_peaks": 9,
    "sim_swaps_at": (5, 9),
    "sim_max_assignment_s": 0.9,
    "sim_max_assignment_k": 1,
    "sim_snapshot_times_s": (10.0, 60.0, 120.0, 185.0),
    # UAV #n -> the tasks it was assigned (the paper lists them by number)
    "sim_tasks_per_uav": {"UAV #1": (4, 7, 9), "UAV #2": (5, 6, 8), "UAV #3": (1, 2, 3, 10)},
    "nofly_uavs": 3,
    "nofly_tasks": 6,
    # Table 2: step -> (UAV #1, UAV #2, UAV #3)
    "table2": (
        ("TASK 1", "TASK 5", "TASK 3"),
        ("TASK 3", "TASK 6", "TASK 5"),
        ("TASK 6", "TASK 4", "TASK 3"),
        ("TASK 6", "TASK 4", "TASK 2"),
        ("TASK 2", "Finish", "TASK 4"),
        ("TASK 2", "Finish", "Finish"),
    ),
    "nofly_idle_uavs": ("UAV #2",),
    "popups_uavs": 2,
    "popups_threats": 4,
    "popups_nofly_zones": 1,
}
