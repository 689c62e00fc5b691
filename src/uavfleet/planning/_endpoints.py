"""The endpoints of a plan or a cost matrix as the planners take them: checked points
(:func:`as_point`, an :class:`InputError` naming the field) in the obstacle map's local
frame (:meth:`ObstacleMap.to_local`); a cost matrix's many endpoints in one array step
when they are plainly valid (:func:`local_endpoints`)."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from uavfleet.errors import InputError
from uavfleet.geometry import ObstacleMap
from uavfleet.world import Point


def as_point(p: object, name: str) -> Point:
    """``p`` as a finite (x, y) float pair (m); :class:`InputError` naming ``name`` if not."""
    try:
        seq = list(p)  # type: ignore[call-overload]
        if len(seq) != 2:
            raise ValueError
        x, y = float(seq[0]), float(seq[1])
    except (TypeError, ValueError):
        raise InputError(f"{name}: expected a point (x, y) in metres, got {p!r}") from None
    if not (math.isfinite(x) and math.isfinite(y)):
        raise InputError(f"{name}: coordinates must be finite, got ({x}, {y})")
    return (x, y)


def _local_many(om: ObstacleMap, points: Sequence[object]) -> list[Point] | None:
    """``points`` in ``om``'s local frame as :func:`local_endpoints` checks them one by one,
    or None when any of them needs that check (not a finite pair, or too far out)."""
    if not len(points):
        return []
    try:
        arr = np.asarray(points, dtype=np.float64)
    except (TypeError, ValueError):
        return None
    if arr.ndim != 2 or arr.shape[1] != 2 or not np.isfinite(arr).all():
        return None
    loc = arr - np.asarray(om.origin, dtype=np.float64)
    if not (np.abs(loc).max() <= om.local_limit_m):
        return None
    return [(x, y) for x, y in loc.tolist()]


def local_endpoints(
    om: ObstacleMap, origins: Sequence[object], destinations: Sequence[object]
) -> tuple[list[Point], list[Point]]:
    """``origins`` and ``destinations`` of a cost matrix checked (:func:`as_point`, named
    ``origins[k]`` / ``destinations[k]``) and in ``om``'s local frame (m).

    All points at once when they are plainly valid (finite pairs within the map's local
    limit: the same subtraction as :meth:`ObstacleMap.to_local`, so the same floats);
    otherwise point by point, so the error names the first bad one."""
    fast = _local_many(om, origins), _local_many(om, destinations)
    if fast[0] is not None and fast[1] is not None:
        return fast[0], fast[1]
    os_ = [
        om.to_local(as_point(p, f"origins[{k}]"), f"origins[{k}]") for k, p in enumerate(origins)
    ]
    ds = [
        om.to_local(as_point(p, f"destinations[{k}]"), f"destinations[{k}]")
        for k, p in enumerate(destinations)
    ]
    return os_, ds
