"""What the fleet knows of the pop-up obstacles, and when it learns it (sensing).

A pop-up *appears* at its scheduled time; it becomes *known* when a UAV senses it (within
``sensor_range_m``, and on each sensing tick only with the ``environment.detection``
probability: ``detects(uav)`` draws it), or at once when sensing is off (detection
probability then plays no part). With ``share_detections`` a
detection is everybody's; without, each UAV knows only what it sensed itself. This piece
owns the per-pop-up records and returns what happened as :class:`Detection` values; the
simulator decides what follows (a static pop-up joins the planner's map, paths it blocks
are replanned), so nothing here calls back into the loop.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np
import shapely
from shapely.geometry import Polygon

from uavfleet.avoidance.base import ObstacleView
from uavfleet.sim import events as ev
from uavfleet.sim.trace import TraceEvent
from uavfleet.world import PopUp, SimConfig

XY = tuple[float, float]

_FAR_TOL_M = 1e-6
"""A UAV is left out of a pop-up's sensing only when its distance bound is this much (m)
beyond the range (far above GEOS' rounding)."""


@dataclass
class PopUpTrack:
    """One pop-up through the run (mutable, owned by :class:`Knowledge`; ``grown`` and
    ``in_planner`` are set by the simulator when it adds the pop-up to the planner)."""

    popup: PopUp
    appeared: bool = False
    known: bool = False
    in_planner: bool = False
    seen_by: set[str] = field(default_factory=set)
    grown: Polygon | None = None  # inflated footprint, once in the planner's map
    _shapes: dict[float, Polygon] = field(default_factory=dict, repr=False, compare=False)
    """The last shapes built (:meth:`shape_at`), by time: one for a static pop-up."""

    def shape_at(self, t_s: float) -> Polygon:
        """``popup.shape_at(t_s)``, built once per time (a tick asks for the same times
        several times: its views, its sensing, the next tick's measurements) and once in
        all for a static pop-up (its drawn ring plus zero times any time: the same
        floats, and shapely geometries are immutable)."""
        p = self.popup
        key = 0.0 if not p.moving else t_s
        got = self._shapes.get(key)
        if got is None:
            got = p.shape_at(t_s)
            if len(self._shapes) >= 2:  # a moving one: the two latest times
                del self._shapes[next(iter(self._shapes))]
            self._shapes[key] = got
        return got


@dataclass(frozen=True)
class Detection:
    """``uav`` (None: sensing is off, known on appearing) learnt of ``track`` at ``t_s``;
    ``first``: nobody knew it before (it is news for the planner)."""

    t_s: float
    track: PopUpTrack
    uav: str | None
    first: bool

    def event(self) -> TraceEvent:
        p = self.track.popup
        data = {
            "obstacle": p.id,
            "uav": self.uav,
            "polygon": [list(v) for v in p.polygon_at(self.t_s)],
            "moving": p.moving,
        }
        return TraceEvent(self.t_s, ev.OBSTACLE_DETECTED, data)


class Knowledge:
    """The pop-ups of a run and who knows which (see the module doc)."""

    def __init__(self, popups: Sequence[PopUp], cfg: SimConfig) -> None:
        self.cfg = cfg
        self.tracks = {p.id: PopUpTrack(p) for p in sorted(popups, key=lambda p: p.id)}
        self._far: dict[tuple[str, str], tuple[float, float, float, float]] = {}
        """Per (pop-up, UAV), when and where (s, m) sensing last measured their distance,
        and that distance (m): a lower bound of it later (see :meth:`sense`)."""

    def appear(self, t: float, pid: str) -> tuple[TraceEvent, Detection | None]:
        """Pop-up ``pid`` appears at ``t``: its event, and a detection when sensing is off."""
        tr = self.tracks[pid]
        tr.appeared = True
        p = tr.popup
        data = {
            "obstacle": pid,
            "polygon": [list(v) for v in p.polygon_at(t)],
            "velocity_mps": list(p.velocity_mps),
        }
        appeared = TraceEvent(t, ev.OBSTACLE_APPEARED, data)
        return appeared, (None if self.cfg.sensing else self._learn(t, tr, None))

    def _learn(self, t: float, tr: PopUpTrack, uid: str | None) -> Detection:
        first = not tr.known
        tr.known = True
        if uid is not None:
            tr.seen_by.add(uid)
        return Detection(t, tr, uid, first)

    def sense(
        self,
        t: float,
        positions: Mapping[str, XY],
        detects: Callable[[str], bool] | None = None,
    ) -> Iterator[Detection]:
        """The detections at ``t`` of the UAVs at ``positions`` (id -> m, visiting order),
        one at a time: the caller acts on each before the next is looked for. A UAV in
        range of a pop-up it does not know detects it when ``detects(uav)`` says so (one
        draw per UAV per pop-up in range per tick; None: always)."""
        if not self.cfg.sensing or not positions:
            return
        rng = self.cfg.sensor_range_m
        share = self.cfg.share_detections
        ids = list(positions)
        far = self._far
        for tr in self.tracks.values():
            if not tr.appeared or (tr.known and (share or tr.seen_by.issuperset(ids))):
                continue  # nobody left to learn it
            p = tr.popup
            drift = math.hypot(*p.velocity_mps)
            # a UAV whose distance to the pop-up, measured earlier, less what both moved
            # since (distances are 1-Lipschitz), is still beyond the range cannot sense it
            # now: it is not measured (and draws nothing, as before)
            ask: list[str] = []
            for uid in ids:
                if tr.known and (share or uid in tr.seen_by):
                    continue
                anc = far.get((p.id, uid))
                if anc is not None:
                    t0, x0, y0, gap0 = anc
                    x, y = positions[uid]
                    low = gap0 - math.hypot(x - x0, y - y0) - drift * (t - t0) - _FAR_TOL_M
                    if low > rng:
                        continue
                ask.append(uid)
            if not ask:
                continue
            shape = tr.shape_at(t)
            pts = shapely.points(np.array([positions[u] for u in ask], dtype=np.float64))
            # the same GEOS distances as one shape.distance(Point(p)) per UAV, in one call
            gaps = dict(zip(ask, shapely.distance(shape, pts).tolist(), strict=True))
            for uid in ask:
                x, y = positions[uid]
                far[(p.id, uid)] = (t, x, y, gaps[uid])
            for uid in ask:
                if tr.known and (share or uid in tr.seen_by):
                    continue
                if gaps[uid] <= rng and (detects is None or detects(uid)):
                    yield self._learn(t, tr, uid)

    def knows(self, uid: str, tr: PopUpTrack) -> bool:
        """Whether ``uid`` knows ``tr``: everybody once it is known and detections are
        shared (or sensing is off), else only the UAVs that sensed it themselves."""
        return tr.known and (self.cfg.share_detections or not self.cfg.sensing or uid in tr.seen_by)

    def knows_all(self, tr: PopUpTrack) -> bool:
        """Whether every UAV knows ``tr`` (:meth:`knows` for any of them)."""
        return tr.known and (self.cfg.share_detections or not self.cfg.sensing)

    def views(self, t: float) -> list[tuple[PopUpTrack, ObstacleView]]:
        """Pop-ups known so far, at their position at ``t``, as the avoider sees them."""
        return [
            (
                tr,
                ObstacleView(
                    id=tr.popup.id,
                    polygon=tr.shape_at(t),
                    velocity=tr.popup.velocity_mps,
                    known=tr.in_planner,
                ),
            )
            for tr in self.tracks.values()
            if tr.appeared and tr.known
        ]

    def shapes(self, t: float) -> dict[str, Polygon]:
        """Every pop-up that has appeared, id -> its shape at ``t`` (known or not)."""
        return {pid: tr.shape_at(t) for pid, tr in self.tracks.items() if tr.appeared}
