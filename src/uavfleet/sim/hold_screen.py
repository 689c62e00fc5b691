"""One-distance screens of a holding circle ahead of the flyable verifier: a full circle
whose centre is far from every obstacle is clear, one that passes nearer than the margin
to the obstacle nearest its centre is refused; anything else is left to the verifier
(:meth:`~uavfleet.sim.flyable.FlyablePlans.hold` asks them first). Both only decide what
the verifier would decide (tested against it in ``tests/test_hold_screen.py``).
"""

from __future__ import annotations

import math

from uavfleet.planning._verify import ShapelyVerifier
from uavfleet.planning.dubins import Arc


def surely_clear(v: ShapelyVerifier, arc: Arc) -> bool:
    """Whether the verifier ``v`` certainly finds ``arc`` clear, from one distance: the
    polygons it checks an arc as (:meth:`ShapelyVerifier.arc_region`; the compiled verifier
    gives its verdicts, refusing more only within 1e-9 m of the margin) lie within
    ``radius / cos(step / 2)`` of the centre (``step`` the arc's chord angle, at most
    10 degrees), so with the nearest obstacle farther from the centre than that plus the
    margin (and a slack far above GEOS' rounding), none comes within the margin. False
    decides nothing (the verifier is asked)."""
    if not v.polygons:
        return True
    if v.margin <= _SURE_MIN_MARGIN_M:  # below it, the verifier checks shrunk polygons
        return False
    bound = arc.radius / math.cos(0.5 * arc.chord_angle(v.chord_error_m))
    return v.point_clearance(arc.center) > (bound + v.margin) * (1.0 + 1e-9) + 1e-6


def surely_blocked(v: ShapelyVerifier, arc: Arc) -> bool:
    """Whether the verifier ``v`` certainly refuses the full circle ``arc``, from one
    distance: with ``rho`` the distance of its centre to the nearest obstacle, the circle
    passes within ``|rho - radius|`` of it (the circle's point towards the obstacle's
    nearest point), and the polygons the verifier checks contain the circle; nearer than
    the margin (less a slack far above GEOS' rounding), it is refused. False decides
    nothing."""
    if not v.polygons or v.margin <= _SURE_MIN_MARGIN_M:
        return False
    if abs(abs(arc.sweep) - 2.0 * math.pi) > 1e-12:  # not a full circle: the bound needs one
        return False
    gap = abs(v.point_clearance(arc.center) - arc.radius)
    return gap < v.margin - 1e-6 - 1e-9 * arc.radius


_SURE_MIN_MARGIN_M = 1e-3
"""The least margin (m) at which :func:`surely_clear` screens (far above the verifier's
graze tolerance, below which it checks polygons shrunk by it)."""
