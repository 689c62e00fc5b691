"""The task-assignment protocol (paper §3): who flies to which task, decided at an event."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Protocol, runtime_checkable

import numpy as np
import numpy.typing as npt

from uavfleet.registry import Registry
from uavfleet.world import AssignmentConfig, Point, Task


@runtime_checkable
class CostOracle(Protocol):
    """Travel distances (m) between points; inf where no admissible path exists.

    The api wires this to a path planner (length around the known obstacles) or to the
    straight-line distance. Assigners never import a planner themselves.
    """

    def costs(
        self, origins: Sequence[Point], destinations: Sequence[Point]
    ) -> npt.NDArray[np.float64]: ...


@dataclass(frozen=True)
class Agent:
    """A UAV as the assigner sees it at the event: where it is and what it can do."""

    id: str
    position: Point
    capabilities: frozenset[str] = frozenset()
    current_task: str | None = None
    speed_mps: float = 1.0
    excluded_tasks: frozenset[str] = frozenset()
    """Tasks this agent reported unreachable (no path, or no progress): cost inf for it."""


@dataclass(frozen=True)
class AssignmentProblem:
    """Agents taking part (alive ones, sorted by id) and the open tasks at time ``t_s``.

    ``previous_routes`` (optional): the routes of the previous event's assignment with
    completed tasks removed; sequence planners warm-start from them (others ignore them).
    """

    agents: tuple[Agent, ...]
    tasks: tuple[Task, ...]
    config: AssignmentConfig = field(default_factory=AssignmentConfig)
    t_s: float = 0.0
    trigger: str = "mission_start"
    previous_routes: Mapping[str, tuple[str, ...]] = field(default_factory=dict)


@dataclass(frozen=True)
class Assignment:
    """The outcome of one negotiation event.

    ``tasks[uav]`` is the task the UAV flies to now (None: loiter). Sequence planners also
    give ``routes[uav]``, the whole ordered list it intends to fly (first = ``tasks[uav]``).
    ``rounds``/``messages`` count the negotiation's exchange; ``compute_s`` its wall time.
    """

    tasks: Mapping[str, str | None]
    routes: Mapping[str, tuple[str, ...]] = field(default_factory=dict)
    costs: Mapping[str, float] = field(default_factory=dict)
    rounds: int = 0
    messages: int = 0
    compute_s: float = 0.0
    capped: bool = False
    """True when a time cap cut the search short (the result then depends on machine speed)."""
    comms: Mapping[str, float | int | bool] | None = None
    """Over a lossy link (see :mod:`uavfleet.assignment.lossy`): ``epochs``, ``messages``,
    ``lost``, ``duration_s`` (mission time the exchange took) and ``complete`` (False when
    a UAV stayed unreached: negotiate again soon). None for a perfect link."""


@runtime_checkable
class Assigner(Protocol):
    def assign(self, problem: AssignmentProblem, costs: CostOracle) -> Assignment: ...


ASSIGNERS: Registry[Assigner] = Registry("assigner")
