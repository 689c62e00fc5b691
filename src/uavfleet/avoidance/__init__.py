"""Real-time collision avoidance (paper §5)."""

from uavfleet.avoidance.base import (
    AVOIDERS,
    Avoider,
    Neighbour,
    ObstacleView,
    Situation,
)
from uavfleet.avoidance.potential_field import PotentialFieldAvoider
from uavfleet.world import Command

__all__ = [
    "AVOIDERS",
    "Avoider",
    "Command",
    "Neighbour",
    "ObstacleView",
    "PotentialFieldAvoider",
    "Situation",
]
