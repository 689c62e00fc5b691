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
from uavfleet.assignment.mission import MissionEvent, MissionResult, run_mission
from uavfleet.assignment.negotiation import (
    NegotiationAgent,
    NegotiationAssigner,
    NegotiationResult,
    negotiate,
    negotiate_detailed,
)
from uavfleet.assignment.sequence import SequenceAssigner

__all__ = [
    "ASSIGNERS",
    "Agent",
    "Assigner",
    "Assignment",
    "AssignmentProblem",
    "CostOracle",
    "EuclideanCosts",
    "HungarianAssigner",
    "MissionEvent",
    "MissionResult",
    "NegotiationAgent",
    "NegotiationAssigner",
    "NegotiationResult",
    "PlannerCosts",
    "SequenceAssigner",
    "cost_matrix",
    "negotiate",
    "negotiate_detailed",
    "optimal_matching",
    "run_mission",
]
