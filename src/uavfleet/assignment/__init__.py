"""Task assignment (paper §3): protocol, Eq. 1 costs, the paper's negotiation and baselines."""

from uavfleet.assignment.base import (
    ASSIGNERS,
    Agent,
    Assigner,
    Assignment,
    AssignmentProblem,
    CostOracle,
)
from uavfleet.assignment.costs import EuclideanCosts, PlannerCosts, cost_matrix
from uavfleet.assignment.hungarian import HungarianAssigner, optimal_matching
from uavfleet.assignment.negotiation import (
    NegotiationAgent,
    NegotiationAssigner,
    NegotiationResult,
    negotiate,
    negotiate_detailed,
)

__all__ = [
    "ASSIGNERS",
    "Agent",
    "Assigner",
    "Assignment",
    "AssignmentProblem",
    "CostOracle",
    "EuclideanCosts",
    "HungarianAssigner",
    "NegotiationAgent",
    "NegotiationAssigner",
    "NegotiationResult",
    "PlannerCosts",
    "cost_matrix",
    "negotiate",
    "negotiate_detailed",
    "optimal_matching",
]
