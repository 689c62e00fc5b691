"""An example uavfleet plugin.

Each entry point names a class. uavfleet builds it for a run with the class's
``from_config(config, seed, **context)`` when it has one (``config``: the scenario's section
of that layer, e.g. ``AssignmentConfig``; ``seed``: the run's seed; ``context``: what the
layer needs, such as a planner's ``obstacles`` and ``margin_m``), otherwise as
``cls(**context)``.
"""

from __future__ import annotations

import math
from typing import Any

from uavfleet.assignment import Assignment, AssignmentProblem, CostOracle
from uavfleet.avoidance.potential_field import PotentialFieldAvoider
from uavfleet.planning.visibility_graph import VisibilityGraphPlanner


class NearestTaskAssigner:
    """Each UAV, in id order, takes the nearest task nobody took yet (no negotiation)."""

    def __init__(self, seed: int = 0) -> None:
        self.seed = seed

    @classmethod
    def from_config(cls, config: Any, seed: int, **context: Any) -> NearestTaskAssigner:
        return cls(seed)

    def assign(self, problem: AssignmentProblem, costs: CostOracle) -> Assignment:
        agents = sorted(problem.agents, key=lambda a: a.id)
        tasks = list(problem.tasks)
        c = costs.costs([a.position for a in agents], [t.position for t in tasks])
        taken: set[int] = set()
        out: dict[str, str | None] = {}
        cost: dict[str, float] = {}
        for i, a in enumerate(agents):

            def allowed(j: int, a: Any = a, i: int = i) -> bool:
                t = tasks[j]
                return (
                    j not in taken
                    and math.isfinite(c[i, j])
                    and t.id not in a.excluded_tasks  # reported unreachable by this UAV
                    and (t.type is None or t.type in a.capabilities)
                )

            best = min(
                (j for j in range(len(tasks)) if allowed(j)),
                key=lambda j: (c[i, j], tasks[j].id),
                default=None,
            )
            out[a.id] = None if best is None else tasks[best].id
            if best is not None:
                taken.add(best)
                cost[a.id] = float(c[i, best])
        return Assignment(tasks=out, costs=cost)


class ExamplePlanner(VisibilityGraphPlanner):
    """The built-in visibility-graph planner under a plugin's name."""


class CautiousAvoider(PotentialFieldAvoider):
    """The built-in potential field, registered by a plugin."""
