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
        pts = None  # every UAV as a point, made once per call when a pop-up needs them
        for tr in self.tracks.values():
            if not tr.appeared or (tr.known and (share or tr.seen_by.issuperset(ids))):
                continue  # nobody left to learn it
            shape = tr.popup.shape_at(t)
            if pts is None:
                pts = shapely.points(np.array([positions[u] for u in ids], dtype=np.float64))
            # the same GEOS distances as one shape.distance(Point(p)) per UAV, in one call
            gaps = shapely.distance(shape, pts).tolist()
            for uid, gap in zip(ids, gaps, strict=True):
                if tr.known and (share or uid in tr.seen_by):
                    continue
                if gap <= rng and (detects is None or detects(uid)):
                    yield self._learn(t, tr, uid)

    def knows(self, uid: str, tr: PopUpTrack) -> bool:
        """Whether ``uid`` knows ``tr``: everybody once it is known and detections are
        shared (or sensing is off), else only the UAVs that sensed it themselves."""
        return tr.known and (self.cfg.share_detections or not self.cfg.sensing or uid in tr.seen_by)

    def views(self, t: float) -> list[tuple[PopUpTrack, ObstacleView]]:
        """Pop-ups known so far, at their position at ``t``, as the avoider sees them."""
        return [
            (
                tr,
                ObstacleView(
                    id=tr.popup.id,
                    polygon=tr.popup.shape_at(t),
                    velocity=tr.popup.velocity_mps,
                    known=tr.in_planner,
                ),
            )
            for tr in self.tracks.values()
            if tr.appeared and tr.known
        ]

    def shapes(self, t: float) -> dict[str, Polygon]:
        """Every pop-up that has appeared, id -> its shape at ``t`` (known or not)."""
        return {pid: tr.popup.shape_at(t) for pid, tr in self.tracks.items() if tr.appeared}
