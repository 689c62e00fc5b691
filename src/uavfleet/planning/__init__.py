"""Path planning among polygon obstacles (paper §4).

>>> from uavfleet.planning import make_planner
>>> p = make_planner("intersection", [[(0, 0), (10, 0), (10, 10), (0, 10)]], margin_m=0.0)
>>> r = p.plan((-5, 5), (15, 5))
>>> r.status.value, round(r.length, 3), len(r.path)
('exact', 24.142, 4)
"""

from uavfleet.geometry import DEFAULT_MARGIN_M
from uavfleet.planning._common import ObstaclesLike, margin_keyword
from uavfleet.planning.base import PLANNERS, Planner, PlanResult, PlanStatus
from uavfleet.planning.intersection import IntersectionPlanner
from uavfleet.planning.paper import PaperPlanner
from uavfleet.planning.visibility_graph import VisibilityGraphPlanner
from uavfleet.world import PlanningConfig


def make_planner(
    name: str,
    obstacles: ObstaclesLike = (),
    margin_m: float = DEFAULT_MARGIN_M,
    *,
    margin: float | None = None,
) -> Planner:
    """The registered planner ``name`` over ``obstacles`` inflated by ``margin_m`` (m)
    (``margin``: its old name, deprecated), with the default planning configuration and
    seed 0; :class:`~uavfleet.errors.InputError` naming the known planners if ``name`` is
    unknown. Built through the registry's spec, as a run builds its planner from a
    scenario (:func:`uavfleet.sim.components.make_planner`)."""
    margin_m = margin_keyword(margin_m, margin, "make_planner")
    return PLANNERS.make(
        name, PlanningConfig(algorithm=name), 0, obstacles=obstacles, margin_m=margin_m
    )


__all__ = [
    "PLANNERS",
    "IntersectionPlanner",
    "PaperPlanner",
    "PlanResult",
    "PlanStatus",
    "Planner",
    "VisibilityGraphPlanner",
    "make_planner",
]
