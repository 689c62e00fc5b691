"""The path-planning protocol: one query in, one result with a status out."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from enum import StrEnum
from typing import Protocol, runtime_checkable

import numpy as np
import numpy.typing as npt

from uavfleet.geometry import ObstacleMap
from uavfleet.geometry.obstacle_map import PolygonLike
from uavfleet.registry import Registry
from uavfleet.world import Point


class PlanStatus(StrEnum):
    """Outcome of a query. Only EXACT carries a path."""

    EXACT = "exact"
    NO_PATH = "no_path"
    INVALID_START = "invalid_start"
    INVALID_GOAL = "invalid_goal"
    TIMEOUT = "timeout"


@dataclass(frozen=True)
class PlanResult:
    """``path``: vertices (m) from start to goal (empty unless EXACT); ``length`` (m, inf
    without a path); ``expanded``: search nodes expanded; ``elapsed_s``: wall time."""

    status: PlanStatus
    path: tuple[Point, ...] = ()
    length: float = float("inf")
    expanded: int = 0
    elapsed_s: float = 0.0

    @property
    def ok(self) -> bool:
        return self.status is PlanStatus.EXACT


@runtime_checkable
class Planner(Protocol):
    """Shortest admissible paths among the obstacles of :attr:`obstacle_map`."""

    obstacle_map: ObstacleMap

    def plan(self, start: Point, goal: Point, budget_s: float | None = None) -> PlanResult:
        """Shortest free path from ``start`` to ``goal``; TIMEOUT once ``budget_s`` is spent."""
        ...

    def lengths(
        self, origins: Sequence[Point], destinations: Sequence[Point]
    ) -> npt.NDArray[np.float64]:
        """Matrix ``[i, j]`` of shortest path lengths (m) origin i → destination j; inf where
        there is no path (or an endpoint is not free)."""
        ...

    def add_obstacle(self, oid: str, polygon: PolygonLike) -> None:
        """Add a (raw, not inflated) obstacle; the next plan sees it."""
        ...

    def remove_obstacle(self, oid: str) -> None: ...


PLANNERS: Registry[Planner] = Registry("planner")
