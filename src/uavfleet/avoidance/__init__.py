"""Real-time collision avoidance (paper §5)."""

from uavfleet.avoidance.base import (
    AVOIDERS,
    Avoider,
    Command,
    Neighbour,
    ObstacleView,
    Situation,
)

__all__ = ["AVOIDERS", "Avoider", "Command", "Neighbour", "ObstacleView", "Situation"]
