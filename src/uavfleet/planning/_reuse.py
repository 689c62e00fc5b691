"""What a pair query found of its destinations, for the next query from the same list.

An assignment event asks for the open tasks; the next event asks for the same tasks
less the ones done since (or more, when tasks are added): the same position tuples,
mostly. :class:`LastPoints` keeps the last list of points with what was derived from it
(floats, columns, arrays, free tests) and says, for a new list, where each of its points
sits in the last one, when every one of them is one of the last list's own objects
(identity: a tuple of numbers never changes, so what was derived from it still holds
for the same key, e.g. the same map version). Then the caller selects those entries
instead of deriving them again: the same numbers, element by element.
"""

from __future__ import annotations

from collections.abc import Callable, Hashable, Sequence
from typing import Any

import numpy as np
import numpy.typing as npt

from uavfleet.geometry import ObstacleMap
from uavfleet.planning._endpoints import local_endpoints
from uavfleet.world import Point

Destinations = tuple[
    list[Point], npt.NDArray[np.float64], npt.NDArray[np.bool_], npt.NDArray[np.int64]
]
"""A pair query's destinations in the local frame, as an ``(n, 2)`` array (m), whether
each is free and its free region."""


class LastPoints:
    """The last list of points (tuples) with a key and a value derived from it. A caller
    whose new list was found in it need not keep the new one (a part of the kept list):
    the kept one still answers for every later list made of its points."""

    def __init__(self) -> None:
        self._points: list[object] = []
        self._at: dict[int, int] = {}
        self._key: Hashable = None
        self.value: Any = None
        """What was derived from the last list (None: nothing kept)."""

    def find(self, points: Sequence[object], key: Hashable) -> npt.NDArray[np.intp] | None:
        """Where each of ``points`` is in the last list, when the key is the last one's
        and every point is an object of that list (identity), else None."""
        if self.value is None or key != self._key:
            return None
        at = self._at
        try:  # the kept list holds its points alive: no other object has one of their ids
            idx = [at[id(p)] for p in points]
        except KeyError:
            return None
        return np.asarray(idx, dtype=np.intp).reshape(-1)

    def keep(self, points: Sequence[object], key: Hashable, value: Any) -> None:
        """Remember ``points`` (kept only when every one is a tuple) with ``key`` and
        ``value``."""
        pts = list(points)
        if not all(type(p) is tuple for p in pts):
            self.value = None
            self._points, self._at = [], {}
            return
        self._points = pts
        self._at = {id(p): k for k, p in enumerate(pts)}
        self._key = key
        self.value = value


def kept_destinations(
    memo: LastPoints,
    key: Hashable,
    om: ObstacleMap,
    destinations: Sequence[Point],
    check: Callable[[list[Point], npt.NDArray[np.float64]], tuple[Any, Any]],
) -> Destinations:
    """The destinations of a pair query in ``om``'s local frame (:func:`local_endpoints`,
    its errors naming the bad one), as an array, and ``check``'s answer for them (free,
    region); the entries of the list kept in ``memo`` when every destination is one of
    its points and ``key`` (the map as the answers were found on) is the same."""
    idx = memo.find(destinations, key)
    if idx is not None:
        last, xy, ok, reg = memo.value
        return ([last[k] for k in idx.tolist()], xy[idx].reshape(-1, 2), ok[idx], reg[idx])
    _, ds = local_endpoints(om, (), destinations)
    dxy = np.asarray(ds, dtype=float)
    d_ok, d_reg = check(ds, dxy)
    found = (ds, dxy, d_ok, d_reg)
    memo.keep(destinations, key, found)
    return found
