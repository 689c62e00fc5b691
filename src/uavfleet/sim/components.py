"""The one place that turns a scenario and a seed into a run's algorithms: the planner, the
assigner, the avoider and the cost oracle the assigner asks for travel costs.

Each layer's registry holds specs built with ``(config, seed)`` (see
:mod:`uavfleet.registry`): the scenario's ``assignment:``, ``planning:`` and ``avoidance:``
blocks and the run's seed reach every algorithm, and a name nobody registered is a
validation problem naming its field (:func:`check`), found when the scenario is loaded.

>>> from uavfleet.world import Scenario, UAVSpec, Task
>>> u = UAVSpec("u", (0.0, 0.0), heading_rad=0.0, speed_mps=2.0)
>>> s = Scenario(name="d", margin_m=1.0, uavs=(u,), tasks=(Task("t", (5.0, 0.0)),))
>>> c = build(s, seed=1)
>>> type(c.planner).__name__, type(c.assigner).__name__, type(c.avoider).__name__
('IntersectionPlanner', 'NegotiationAssigner', 'PotentialFieldAvoider')
>>> check(s)
[]
"""

from __future__ import annotations

import inspect
from dataclasses import dataclass
from typing import Any

from uavfleet.assignment.base import ASSIGNERS, Assigner, CostOracle
from uavfleet.avoidance.base import AVOIDERS, Avoider
from uavfleet.environment import LossyChannel, SeedTree
from uavfleet.errors import Problem, ScenarioError
from uavfleet.geometry import geometry_of
from uavfleet.planning.base import PLANNERS, Planner
from uavfleet.world import Scenario

COST_ORACLES = ("planner", "euclidean")
"""Values of ``assignment.cost``: planned path lengths, or straight lines."""


def register_defaults() -> None:
    """Import the modules whose last lines register the built-in implementations."""
    import uavfleet.assignment.hungarian
    import uavfleet.assignment.negotiation
    import uavfleet.assignment.sequence
    import uavfleet.avoidance.potential_field
    import uavfleet.planning.intersection
    import uavfleet.planning.visibility_graph  # noqa: F401


@dataclass(frozen=True)
class Components:
    """A run's algorithms (build with :func:`build`; replace one with :meth:`replace`)."""

    planner: Planner
    assigner: Assigner
    avoider: Avoider
    costs: CostOracle

    def replace(
        self,
        *,
        planner: Planner | None = None,
        assigner: Assigner | None = None,
        avoider: Avoider | None = None,
        costs: CostOracle | None = None,
    ) -> Components:
        """A copy with the given parts swapped (``None``: keep)."""
        return Components(
            planner=self.planner if planner is None else planner,
            assigner=self.assigner if assigner is None else assigner,
            avoider=self.avoider if avoider is None else avoider,
            costs=self.costs if costs is None else costs,
        )


def check(scenario: Scenario) -> list[Problem]:
    """Problems with the scenario's algorithm names: one per unknown name, naming the field
    and the known names."""
    register_defaults()
    problems: list[Problem] = []
    for path, name, registry in (
        ("assignment.algorithm", scenario.assignment.algorithm, ASSIGNERS),
        ("planning.algorithm", scenario.planning.algorithm, PLANNERS),
        ("avoidance.algorithm", scenario.avoidance.algorithm, AVOIDERS),
    ):
        if name not in registry:
            why = registry.broken().get(name)
            known = ", ".join(registry.names())
            problems.append(
                Problem(
                    path,
                    f"{registry.role} plugin {name!r} failed to load ({why})"
                    if why
                    else f"unknown {registry.role} {name!r} (known: {known})",
                )
            )
    if scenario.assignment.cost not in COST_ORACLES:
        problems.append(
            Problem(
                "assignment.cost",
                f"unknown cost {scenario.assignment.cost!r} (known: {', '.join(COST_ORACLES)})",
            )
        )
    return problems


def ensure_valid(scenario: Scenario, source: str | None = None) -> None:
    """:class:`ScenarioError` listing :func:`check`'s problems, if any."""
    problems = check(scenario)
    if problems:
        raise ScenarioError(problems, source=source)


def make_planner(scenario: Scenario, seed: int, algorithm: str | None = None) -> Planner:
    """The scenario's planner (or ``algorithm``) over its known obstacles, inflated by its
    ``margin_m`` (m): a copy of the run's one inflated map (:func:`geometry_of`), which
    the planner may change as pop-ups join it."""
    register_defaults()
    return PLANNERS.make(
        algorithm or scenario.planning.algorithm,
        scenario.planning,
        seed,
        obstacles=geometry_of(scenario).planner_map(),
        margin_m=scenario.margin_m,
    )


def comms_channel(scenario: Scenario, seed: int) -> LossyChannel[Any] | None:
    """The link of the run's assignment messages (``environment.comms``), drawing its losses
    from the run's seed tree (stream ``comms/assignment``); None for a perfect link."""
    env = getattr(scenario, "environment", None)
    comms = getattr(env, "comms", None)
    if comms is None or not comms.enabled:
        return None
    return LossyChannel(comms, SeedTree(seed).rng("comms/assignment"))


def make_assigner(scenario: Scenario, seed: int) -> Assigner:
    """The scenario's assigner. When ``environment.comms`` is on, one whose factory takes a
    ``channel`` (the negotiation) gets the run's lossy link (:func:`comms_channel`); any
    other decides at the ground and sends its awards over that link
    (:class:`~uavfleet.assignment.lossy.OverLossyLink`)."""
    register_defaults()
    name = scenario.assignment.algorithm
    channel = comms_channel(scenario, seed)
    if channel is not None:
        spec = ASSIGNERS.spec(name)
        try:
            takes = "channel" in inspect.signature(spec.factory).parameters
        except (TypeError, ValueError):
            takes = False
        if takes:
            return ASSIGNERS.make(name, scenario.assignment, seed, channel=channel)
        from uavfleet.assignment.lossy import OverLossyLink

        return OverLossyLink(ASSIGNERS.make(name, scenario.assignment, seed), channel)
    return ASSIGNERS.make(name, scenario.assignment, seed)


def make_costs(scenario: Scenario, planner: Planner) -> CostOracle:
    """The cost oracle ``assignment.cost`` asks for, over ``planner``.

    In a steady wind: least flight times around the planner's obstacles, in still-air
    metres (:mod:`uavfleet.assignment.wind_costs`). Otherwise the planner's lengths; with
    flyable plans and a fixed-wing in the fleet, its UAV-to-task legs from the
    fixed-wings' poses (:class:`~uavfleet.sim.flyable_costs.FlyableCosts`). The two are not
    stacked: the turn correction is a ground length, the wind costs are times, and in a
    wind the time term is the larger difference."""
    from uavfleet.assignment.costs import EuclideanCosts, PlannerCosts

    if scenario.assignment.cost == "planner":
        from uavfleet.assignment.wind_costs import wind_costs

        timed = wind_costs(scenario, planner.obstacle_map)
        if timed is not None:
            return timed
        costs: CostOracle = PlannerCosts(planner)
        if scenario.planning.flyable and any(u.min_turn_radius_m > 0 for u in scenario.uavs):
            from uavfleet.sim.flyable import FlyablePlans
            from uavfleet.sim.flyable_costs import FlyableCosts

            costs = FlyableCosts(costs, FlyablePlans.of(scenario))
        return costs
    return EuclideanCosts()


def build(
    scenario: Scenario,
    seed: int | None = None,
    *,
    planner: Planner | None = None,
    assigner: Assigner | None = None,
    avoider: Avoider | None = None,
    costs: CostOracle | None = None,
) -> Components:
    """Planner, assigner, avoider and cost oracle for one run of ``scenario`` with ``seed``
    (default: the scenario's ``sim.seed``); a part given is used as is (the default cost
    oracle then asks the given planner). Unknown names raise :class:`ScenarioError`."""
    ensure_valid(scenario)
    s = scenario.sim.seed if seed is None else int(seed)
    if planner is None:
        planner = make_planner(scenario, s)
    if assigner is None:
        assigner = make_assigner(scenario, s)
    if avoider is None:
        avoider = AVOIDERS.make(scenario.avoidance.algorithm, scenario.avoidance, s)
    if costs is None:
        costs = make_costs(scenario, planner)
    return Components(planner=planner, assigner=assigner, avoider=avoider, costs=costs)
