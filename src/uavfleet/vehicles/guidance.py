"""Path following: which vertex of the planned path to fly to now, and how to turn to it.

Frame and units: local east-north plane, metres, seconds, radians (CCW from east).

:class:`PathFollower` is a small frozen value: ``update(position)`` returns a new follower
with the target advanced, never mutates. A vertex counts as reached when the vehicle is
within ``acceptance_m`` of it, or when it is *passed*: the vehicle's projection onto the
segment leading to it lies beyond it (the vertex is behind the vehicle along the segment).
The passing rule lets a fixed-wing that cannot turn tightly enough to touch a corner carry
on to the next leg instead of circling back. The final vertex (the task) has no passing
rule: it is done only within ``acceptance_m``.

:func:`heading_command` is the plain guidance used without avoidance: a proportional turn
rate on the heading error, clipped to the vehicle's limit (see its docstring).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

from uavfleet.vehicles.kinematics import wrap_angle
from uavfleet.world import Command, Point, UAVSpec, UAVState, VehicleKind

DEFAULT_GAIN_PER_S = 2.0


@dataclass(frozen=True)
class PathFollower:
    """Progress along a path of vertices (m). ``index`` is the vertex flown to next;
    ``index == len(path)`` once the final vertex has been reached (``done``)."""

    path: tuple[Point, ...]
    index: int = 1
    acceptance_m: float = 2.0

    @classmethod
    def start(cls, path: Sequence[Point], acceptance_m: float = 2.0) -> PathFollower:
        """A follower at the beginning of ``path`` (vertex 0 is where the vehicle is, so the
        first target is vertex 1; a one-vertex path targets that vertex)."""
        if not path:
            raise ValueError("path: must have at least one vertex")
        if acceptance_m <= 0.0:
            raise ValueError(f"acceptance_m: must be positive, got {acceptance_m}")
        verts = tuple((float(x), float(y)) for x, y in path)
        return cls(verts, 1 if len(verts) > 1 else 0, acceptance_m)

    @property
    def done(self) -> bool:
        """True once the final vertex was reached within ``acceptance_m``."""
        return self.index >= len(self.path)

    @property
    def target(self) -> Point:
        """The vertex to fly to now (the final vertex once done)."""
        return self.path[min(self.index, len(self.path) - 1)]

    @property
    def is_final(self) -> bool:
        """True when the target is the last vertex."""
        return self.index >= len(self.path) - 1

    def update(self, position: Point) -> PathFollower:
        """The follower after the vehicle reached ``position`` (m): skips every vertex
        reached or passed, in order."""
        i = self.index
        n = len(self.path)
        while i < n:
            tx, ty = self.path[i]
            if math.hypot(position[0] - tx, position[1] - ty) <= self.acceptance_m:
                i += 1
                continue
            if i < n - 1 and i > 0 and _passed(self.path[i - 1], self.path[i], position):
                i += 1
                continue
            break
        return self if i == self.index else PathFollower(self.path, i, self.acceptance_m)

    def carrot(self, position: Point, lookahead_m: float) -> Point:
        """The point to steer for to fly the *leg* to the target, not merely to reach the
        target (m): on the segment from the previous vertex to the target, ``lookahead_m``
        beyond the vehicle's projection onto it (the target itself once that is nearer).
        Steering for it closes a cross-track error (wind, gusts, navigation noise) over
        about the lookahead, where steering for the vertex would fly a new straight line
        from wherever the vehicle was pushed to."""
        i = min(self.index, len(self.path) - 1)
        if i == 0:
            return self.path[0]
        a, b = self.path[i - 1], self.path[i]
        ex, ey = b[0] - a[0], b[1] - a[1]
        n = math.hypot(ex, ey)
        if n == 0.0:
            return b
        ux, uy = ex / n, ey / n
        s = (position[0] - a[0]) * ux + (position[1] - a[1]) * uy + lookahead_m
        if s >= n:
            return b
        s = max(s, 0.0)
        return (a[0] + s * ux, a[1] + s * uy)


def _passed(a: Point, b: Point, p: Point) -> bool:
    """True when the projection of ``p`` onto the segment ``a``-``b`` lies beyond ``b``."""
    ex, ey = b[0] - a[0], b[1] - a[1]
    ll = ex * ex + ey * ey
    if ll == 0.0:
        return True
    return ((p[0] - a[0]) * ex + (p[1] - a[1]) * ey) / ll >= 1.0


def heading_command(
    spec: UAVSpec,
    state: UAVState,
    target: Point,
    *,
    gain_per_s: float = DEFAULT_GAIN_PER_S,
    stop_at_target: bool = False,
) -> Command:
    """Plain guidance toward ``target`` (m): turn rate ``gain * heading_error`` (rad/s),
    clipped to ``±spec.max_turn_rate_rad_s``.

    Fixed-wing: full airspeed; when the target lies inside the circle of the tightest turn
    toward it (unreachable by turning, it would orbit forever) it flies straight until the
    target is outside that circle. Multirotor: speed ``spec.speed_mps * max(0, cos(error))``
    (turns toward the target before moving off), and with ``stop_at_target`` limited to the
    stopping distance ``sqrt(2 a d)`` so it comes to a hover on the target.
    """
    dx, dy = target[0] - state.position[0], target[1] - state.position[1]
    d = math.hypot(dx, dy)
    if d < 1e-9:
        return Command(0.0, 0.0 if spec.kind is VehicleKind.MULTIROTOR else spec.speed_mps)
    err = wrap_angle(math.atan2(dy, dx) - state.heading_rad)
    lim = spec.max_turn_rate_rad_s
    w = max(-lim, min(lim, gain_per_s * err))
    if spec.kind is VehicleKind.FIXED_WING:
        r = spec.min_turn_radius_m
        side = 1.0 if err >= 0.0 else -1.0
        cx = state.position[0] - side * r * math.sin(state.heading_rad)
        cy = state.position[1] + side * r * math.cos(state.heading_rad)
        if math.hypot(target[0] - cx, target[1] - cy) < r:
            w = 0.0
        return Command(w, spec.speed_mps)
    v = spec.speed_mps * max(0.0, math.cos(err))
    if stop_at_target:
        v = min(v, math.sqrt(2.0 * spec.max_accel_mps2 * d))
    return Command(w, v)


def follow(
    spec: UAVSpec,
    state: UAVState,
    follower: PathFollower,
    *,
    gain_per_s: float = DEFAULT_GAIN_PER_S,
) -> tuple[PathFollower, Command]:
    """One tick of plain path following: update the follower with the vehicle's position,
    then steer to its target (a multirotor stops on the final vertex)."""
    nxt = follower.update(state.position)
    cmd = heading_command(
        spec, state, nxt.target, gain_per_s=gain_per_s, stop_at_target=nxt.is_final
    )
    return nxt, cmd
