"""The fleet of one tick as its avoider sees it (:class:`FleetView`, the base of
:class:`~uavfleet.sim.flight.Flight`): the others as each UAV sees them (built on first
use, once per UAV and tick), who is closer than a distance to whom (the fleet screened
once per tick and distance), and each UAV's :class:`~uavfleet.avoidance.base.Situation`.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np

from uavfleet.avoidance.base import Neighbour, ObstacleView, Situation
from uavfleet.sim import _values, closeness
from uavfleet.sim.disturbances import Disturbances
from uavfleet.sim.state import UAVRecord, dist
from uavfleet.world import Command, Scenario, SimConfig, UAVState

XY = tuple[float, float]
Heard = Callable[[int, str], tuple[Neighbour, ...]]
"""With a lossy position link: what UAV ``i`` (id) heard of the others this tick."""


class FleetView:
    """This tick's fleet (set by :meth:`_view` at each tick; read by the closeness test and
    the situations): its states, and as the avoider sees it (built on first use, see
    :attr:`_seen`)."""

    scenario: Scenario
    cfg: SimConfig
    disturbances: Disturbances

    def _view(self, ids: Sequence[str], fleet: list[UAVState], heard: Heard | None) -> None:
        """The tick's fleet: the live UAVs' ids and states (in visiting order) and, with a
        lossy position link, what each heard of the others."""
        self._fleet = fleet
        self._heard = heard
        self._seen_list: list[Neighbour] | None = None
        self._xy: np.ndarray | None = None
        self._seen_at = {uid: i for i, uid in enumerate(ids)}
        self._nb: list[tuple[Neighbour, ...] | None] = [None] * len(ids)  # built on demand
        self._close: dict[float, list[bool]] = {}  # "anyone closer than r", by r

    @property
    def _seen(self) -> list[Neighbour]:
        """This tick's fleet as the others see it (with a perfect link), in visiting order:
        built on first use, once per tick."""
        seen = self._seen_list
        if seen is None:
            seen = self._seen_list = _values.fleet_neighbours(self._seen_at, self._fleet)
        return seen

    @property
    def _seen_xy(self) -> np.ndarray:
        """This tick's fleet's positions as an ``(n, 2)`` array (m), built on first use."""
        xy = self._xy
        if xy is None:
            xy = self._xy = np.array([st.position for st in self._fleet], dtype=np.float64)
        return xy

    def _neighbours(self, i: int) -> tuple[Neighbour, ...]:
        """The other UAVs of this tick as UAV ``i`` (its index in the tick's fleet) sees
        them: every other one, or with a lossy position link what it heard. Built on first
        use, at most once per UAV per tick, and only for the UAVs that ask (an avoider
        situation, a closeness test over what was heard)."""
        nb = self._nb[i]
        if nb is None:
            seen, heard = self._seen, self._heard
            nb = (*seen[:i], *seen[i + 1 :]) if heard is None else heard(i, seen[i].id)
            self._nb[i] = nb
        return nb

    def _crowded(self, u: UAVRecord, r: float) -> bool:
        """Another UAV of this tick is closer than ``r`` (m) to ``u``."""
        i = self._seen_at[u.id]
        fleet = self._fleet
        if self._heard is not None:  # what it has heard of the others
            p = fleet[i].position
            return any(dist(n.position, p) < r for n in self._neighbours(i))
        if len(fleet) <= closeness.LOOP_UP_TO:
            p = fleet[i].position
            return any(dist(o.position, p) < r for j, o in enumerate(fleet) if j != i)
        crowded = self._close.get(r)
        if crowded is None:  # the whole fleet once per tick and distance
            crowded = self._close[r] = self._crowded_all(fleet, self._seen_xy, r)
        return crowded[i]

    _crowded_all = staticmethod(closeness.crowded_all)
    _close_pairs = staticmethod(closeness.close_pairs)
    _anyone_within = staticmethod(closeness.anyone_within)

    def _situation(
        self,
        u: UAVRecord,
        s: UAVState,
        waypoint: XY | None,
        near: tuple[ObstacleView, ...],
        dt: float,
        nominal: Command | None = None,
    ) -> Situation:
        """What the avoider sees this tick: the one place a :class:`Situation` is built
        (``nominal``: plain guidance's command, when it is not steering for ``waypoint``)."""
        return _values.situation(
            s,
            self.disturbances.guidance_spec(u.spec, s),
            waypoint,
            near,
            self._neighbours(self._seen_at[u.id]),
            dt,
            self.scenario.margin_m + self.disturbances.navigation_allowance_m,
            self.cfg.separation_m + self.disturbances.separation_allowance_m,
            self.scenario.avoidance,
            nominal,
        )

    def _situation_of(
        self, dt: float
    ) -> Callable[
        [UAVRecord, UAVState, XY | None, tuple[ObstacleView, ...], int, Command | None],
        Situation,
    ]:
        """:meth:`_situation` for this tick's UAV number ``i``, with the tick's constants
        read once: ``situation(u, s, waypoint, near, i, nominal)`` is
        ``self._situation(u, s, waypoint, near, dt, nominal=nominal)`` (the same object)."""
        d = self.disturbances
        guidance = None if d.wind is None else d.guidance_spec  # (else the spec itself)
        margin = self.scenario.margin_m + d.navigation_allowance_m
        separation = self.cfg.separation_m + d.separation_allowance_m
        config, build, neighbours = self.scenario.avoidance, _values.situation, self._neighbours

        def situation(
            u: UAVRecord,
            s: UAVState,
            waypoint: XY | None,
            near: tuple[ObstacleView, ...],
            i: int,
            nominal: Command | None,
        ) -> Situation:
            spec = u.spec if guidance is None else guidance(u.spec, s)
            nb = neighbours(i)
            return build(s, spec, waypoint, near, nb, dt, margin, separation, config, nominal)

        return situation
