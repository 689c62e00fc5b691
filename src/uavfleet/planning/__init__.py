"""Path planning among polygon obstacles (paper §4)."""

from uavfleet.planning.base import PLANNERS, Planner, PlanResult, PlanStatus

__all__ = ["PLANNERS", "PlanResult", "PlanStatus", "Planner"]
