"""The tick's closeness tests: which UAVs have another closer than a distance, screened
with numpy over the whole fleet and decided exactly as :func:`~uavfleet.sim.state.dist`
says (numpy's and math's ``hypot`` may differ by an ulp: the UAVs about the distance are
measured again the loop's way). Frame and units: local east-north plane, metres."""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Protocol

import numpy as np
from numba import njit

from uavfleet.sim.state import dist

XY = tuple[float, float]

LOOP_UP_TO = 8
"""Up to this many UAVs, the closeness test loops over the fleet instead of screening it
with numpy."""


class Placed(Protocol):
    """Anything with a position (m): a :class:`~uavfleet.avoidance.base.Neighbour`, a
    :class:`~uavfleet.world.UAVState`."""

    @property
    def position(self) -> XY: ...


def crowded_all(seen: Sequence[Placed], xy: np.ndarray, r: float) -> list[bool]:
    """Per UAV (row of ``xy``, m), whether another is closer than ``r`` (m), as
    :func:`~uavfleet.sim.state.dist` says: the compiled nearest other decides all but the
    UAVs whose nearest is about ``r`` (it and math's hypot differ by a few ulps at most),
    which are measured again the loop's way."""
    xy = np.ascontiguousarray(xy, dtype=np.float64)
    lo = np.empty(len(xy))
    _nearest_other(xy, lo)
    above = r * (1.0 + 1e-9) + 1e-9
    below = r * (1.0 - 1e-9) - 1e-9
    out: list[bool] = (lo < below).tolist()
    for i in np.flatnonzero((lo >= below) & (lo < above)).tolist():
        p = seen[i].position
        d = np.hypot(xy[:, 0] - xy[i, 0], xy[:, 1] - xy[i, 1])
        cand = np.flatnonzero(d < above).tolist()
        out[i] = any(dist(seen[j].position, p) < r for j in cand if j != i)
    return out


@njit(cache=True)
def _nearest_other(xy, out):  # type: ignore[no-untyped-def]
    """``out[i]``: the distance (m) from point ``i`` of ``xy`` to the nearest other one
    (inf for a single point), from the squared distances: within a few ulps of
    ``math.hypot``'s."""
    n = xy.shape[0]
    for i in range(n):
        out[i] = math.inf
    for i in range(n):
        xi, yi = xy[i, 0], xy[i, 1]
        for j in range(i + 1, n):
            dx, dy = xi - xy[j, 0], yi - xy[j, 1]
            d2 = dx * dx + dy * dy
            if d2 < out[i]:
                out[i] = d2
            if d2 < out[j]:
                out[j] = d2
    for i in range(n):
        out[i] = math.sqrt(out[i])


def close_pairs(xy: np.ndarray, r: float) -> list[list[int]]:
    """Per UAV (row of ``xy``, m), the other UAVs that numpy finds within ``r`` (m) or
    about it: the candidates :func:`anyone_within` measures again."""
    d = np.hypot(xy[:, 0, None] - xy[None, :, 0], xy[:, 1, None] - xy[None, :, 1])
    ri, rj = np.nonzero(d < r * (1.0 + 1e-9) + 1e-9)
    out: list[list[int]] = [[] for _ in range(len(xy))]
    for a, b in zip(ri.tolist(), rj.tolist(), strict=True):
        if a != b:
            out[a].append(b)
    return out


def anyone_within(
    i: int,
    seen: Sequence[Placed],
    xy: np.ndarray,
    r: float,
    cand: Sequence[int] | None = None,
) -> bool:
    """Whether a UAV other than ``seen[i]`` is closer than ``r`` (m) to it, as
    :func:`~uavfleet.sim.state.dist` says: up to a few UAVs by the loop, else numpy
    screens the fleet (``cand``: its candidates from :func:`close_pairs`, if known) and
    only the UAVs near ``r`` are measured again."""
    p = seen[i].position
    if len(seen) <= LOOP_UP_TO:
        return any(dist(o.position, p) < r for j, o in enumerate(seen) if j != i)
    if cand is None:
        d = np.hypot(xy[:, 0] - p[0], xy[:, 1] - p[1])
        cand = np.flatnonzero(d < r * (1.0 + 1e-9) + 1e-9).tolist()
    return any(dist(seen[j].position, p) < r for j in cand if j != i)
