"""Following a flyable path (lines and arcs) on its curvature, not by chasing waypoints.

Frame and units: local east-north plane, metres, seconds, radians (CCW from east).

Each tick, :class:`ArcTracker` projects the vehicle onto the path near its last progress
(arc length ``s``, never more than ``back_m`` backwards, so a path that passes near itself
is not short-cut), then commands the turn rate

    w = Δψ_path / dt  +  k_h · wrap(ψ_path − atan(e / L) − h)

* the feed-forward ``Δψ_path / dt``: the path's heading change over the arc length the
  vehicle flies in the coming tick (``v dt``), i.e. ``v / R`` on an arc of radius ``R`` and
  the exact share when a line meets an arc mid-tick (optionally read ``lead_s`` seconds
  ahead, so an aircraft that must roll into a bank starts rolling before the arc);
* the feedback: heading error toward a desired heading that closes the signed cross-track
  error ``e`` (m, > 0 left of the path) over the distance ``L`` (``lookahead_m``).

Clipped to the vehicle's turn-rate limit by the kinematics. A tracker is a frozen value:
``command`` returns the new tracker with the command.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

from uavfleet.planning.dubins import Arc, FlyablePath, Line
from uavfleet.vehicles.kinematics import wrap_angle
from uavfleet.world import Command, Point, UAVSpec, UAVState


@dataclass(frozen=True)
class Projection:
    """The path point nearest the vehicle: arc length ``s`` (m), the point (m), the path
    heading there (rad) and the signed cross-track error (m, > 0 left of the path)."""

    s: float
    point: Point
    heading: float
    cross_track_m: float


def project(path: FlyablePath, p: Point, s_min: float, s_max: float) -> Projection:
    """The point of ``path`` nearest ``p`` (m) with arc length in ``[s_min, s_max]`` (m)."""
    off = path.offset_list()
    total = off[-1]
    s_min, s_max = max(0.0, s_min), min(total, s_max)
    best: tuple[float, float] | None = None  # (distance, s)
    for i, g in enumerate(path.segments):
        a, b = off[i], off[i + 1]
        if b < s_min or a > s_max:
            continue
        lo, hi = max(0.0, s_min - a), min(g.length, s_max - a)
        if isinstance(g, Line):
            n = g.length
            if n > 0.0:
                ux, uy = (g.b[0] - g.a[0]) / n, (g.b[1] - g.a[1]) / n
                u = (p[0] - g.a[0]) * ux + (p[1] - g.a[1]) * uy
            else:
                u = 0.0
        else:
            u = _arc_local(g, p)
            if not lo <= u <= hi:  # a full turn: its start and its end are the same point
                c = 2.0 * math.pi * g.radius
                if lo <= u - c <= hi:
                    u -= c
                elif lo <= u + c <= hi:
                    u += c
        u = min(max(u, lo), hi)
        qx, qy, _ = g.pose(u)
        d = math.hypot(p[0] - qx, p[1] - qy)
        if best is None or d < best[0] - 1e-12:
            best = (d, a + u)
    s = s_min if best is None else best[1]
    x, y, h = path.pose_at(s)
    e = math.cos(h) * (p[1] - y) - math.sin(h) * (p[0] - x)
    return Projection(s, (x, y), h, e)


def _arc_local(arc: Arc, p: Point) -> float:
    """Arc length (m, unclipped, may be negative or beyond the arc) of the arc point at the
    polar angle of ``p``, measured the short way from the arc's middle."""
    ang = math.atan2(p[1] - arc.center[1], p[0] - arc.center[0])
    mid = arc.start_angle + 0.5 * arc.sweep
    rel = wrap_angle(ang - mid) * arc.direction  # along the direction of travel
    return (rel + 0.5 * abs(arc.sweep)) * arc.radius


def heading_change(path: FlyablePath, s0: float, s1: float) -> float:
    """Total heading change (rad, signed, unwrapped) of ``path`` between arc lengths
    ``s0 <= s1`` (m): the integral of the curvature (0 past the end)."""
    off = path.offset_list()
    out = 0.0
    for i, g in enumerate(path.segments):
        a, b = off[i], off[i + 1]
        lo, hi = max(a, s0), min(b, s1)
        if hi > lo:
            out += g.curvature * (hi - lo)
    return out


@dataclass(frozen=True)
class ArcTracker:
    """Progress along ``path`` (``s``, m) and the guidance gains: ``lookahead_m`` (m) and
    ``heading_gain_per_s`` (1/s); ``back_m`` (m) how far back the projection may look and
    ``window_m`` (m) how far ahead."""

    path: FlyablePath
    s: float = 0.0
    lookahead_m: float = 20.0
    heading_gain_per_s: float = 1.5
    back_m: float = 1.0
    window_m: float = 50.0
    lead_s: float = 0.0

    @classmethod
    def start(
        cls,
        path: FlyablePath,
        spec: UAVSpec,
        turn_radius_m: float,
        *,
        lookahead_radii: float = 1.0,
        lead_s: float = 0.0,
    ) -> ArcTracker:
        """A tracker at the beginning of ``path`` with gains scaled to the vehicle:
        ``L = lookahead_radii * turn_radius_m`` and ``k_h = 2 v / L``, a projection window
        of ``4 R + 4 v`` (m) ahead; ``lead_s`` (s): how early the feed-forward anticipates a
        change of curvature (0 for the kinematic model, whose turn rate changes at once;
        a fraction of the roll-in time for an aircraft that must bank first)."""
        v = spec.speed_mps
        r = max(turn_radius_m, 1e-6)
        look = max(lookahead_radii * r, 1e-6)
        return cls(path, 0.0, look, 2.0 * v / look, 0.05 * r, 4.0 * r + 4.0 * v, lead_s)

    def advanced(self, s: float) -> ArcTracker:
        """This tracker with progress ``s`` (m): what the constructor with the same gains
        gives, without the frozen dataclass's per-field ``__init__`` (its fields are plain
        values, no ``__post_init__``)."""
        new = object.__new__(ArcTracker)
        new.__dict__.update(self.__dict__)
        new.__dict__["s"] = s
        return new

    @property
    def done(self) -> bool:
        """True once the progress reached the end of the path (within 1e-6 m)."""
        return self.s >= self.path.length - 1e-6

    def locate(self, position: Point) -> Projection:
        """Where ``position`` (m) projects on the path near the current progress."""
        return project(self.path, position, self.s - self.back_m, self.s + self.window_m)

    def command(self, spec: UAVSpec, state: UAVState, dt_s: float) -> tuple[ArcTracker, Command]:
        """The tracker after the vehicle reached ``state`` and the command for the next
        tick of ``dt_s`` (s)."""
        pr = self.locate(state.position)
        v = state.speed_mps if state.speed_mps > 0.0 else spec.speed_mps
        s_ff = pr.s + v * self.lead_s
        ff = heading_change(self.path, s_ff, s_ff + v * dt_s) / dt_s
        desired = pr.heading - math.atan(pr.cross_track_m / self.lookahead_m)
        w = ff + self.heading_gain_per_s * wrap_angle(desired - state.heading_rad)
        lim = spec.max_turn_rate_rad_s
        w = max(-lim, min(lim, w))
        nxt = ArcTracker(
            self.path,
            max(self.s, pr.s),
            self.lookahead_m,
            self.heading_gain_per_s,
            self.back_m,
            self.window_m,
            self.lead_s,
        )
        return nxt, Command(w, spec.speed_mps)


VehicleStep = Callable[[UAVState, Command, float], UAVState]


def fly_path(
    tracker: ArcTracker,
    spec: UAVSpec,
    state: UAVState,
    step: VehicleStep,
    dt_s: float,
    max_steps: int | None = None,
) -> tuple[list[UAVState], ArcTracker]:
    """Fly the tracker's path from ``state`` with a vehicle ``step(state, command, dt_s)``
    (the kinematic fixed-wing's or a JSBSim aircraft's), one tick of ``dt_s`` (s) at a time,
    until the end of the path (or ``max_steps`` ticks; default: the path's flight time
    plus 50 %, plus 100 ticks). Returns the states (the first is ``state``) and the
    final tracker."""
    if dt_s <= 0.0:
        raise ValueError(f"dt_s: must be positive, got {dt_s}")
    if max_steps is None:
        max_steps = int(1.5 * tracker.path.length / (spec.speed_mps * dt_s)) + 100
    states = [state]
    for _ in range(max_steps):
        tracker, cmd = tracker.command(spec, state, dt_s)
        if tracker.done:
            break
        state = step(state, cmd, dt_s)
        states.append(state)
    return states, tracker
