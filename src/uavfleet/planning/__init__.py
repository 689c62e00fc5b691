"""Path planning among polygon obstacles (paper §4)."""

from uavfleet.planning.base import PLANNERS, PlanResult, Planner, PlanStatus

__all__ = ["PLANNERS", "PlanResult", "PlanStatus", "Planner"]
