"""Task assignment (paper §3)."""

from uavfleet.assignment.base import (
    ASSIGNERS,
    Agent,
    Assigner,
    Assignment,
    AssignmentProblem,
    CostOracle,
)

__all__ = ["ASSIGNERS", "Agent", "Assigner", "Assignment", "AssignmentProblem", "CostOracle"]
