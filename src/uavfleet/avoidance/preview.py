"""The path a command expects to fly, kept as the avoider's output array until read.

A decision's ``Command.preview`` used to be a tuple of ``K + 1`` ``(x, y)`` tuples (22 for a
multirotor), built per vehicle per tick and almost never read in a simulation (the
ground-station driver reads its length and last two points, plots and tests the rest). Those
young containers were most of what a batched decision allocated, and they set off the
garbage collector's young-generation pass inside the call about every tick. A
:class:`Preview` stands for that tuple: one object holding a row of a read-only float array
(a batch's previews share one array), materialising the tuples only when iterated or
sliced. It compares and hashes equal to the tuple it stands for, pickles to an equal
preview, and converts to a ``(K + 1, 2)`` array for numpy without making tuples.
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from typing import Any, overload

import numpy as np
import numpy.typing as npt

Point = tuple[float, float]


class Preview(Sequence[Point]):
    """An immutable sequence of ``n`` ``(x, y)`` float points: ``xy[row, :n]`` of a float64
    array of shape ``(m, >= n, 2)`` that nobody writes after (the constructor does not copy).
    Equal to, and hashed as, ``tuple(self)``."""

    __slots__ = ("_n", "_pts", "_row", "_xy")

    def __init__(self, xy: npt.NDArray[np.float64], row: int, n: int) -> None:
        self._xy = xy
        self._row = row
        self._n = n
        self._pts: tuple[Point, ...] | None = None

    @classmethod
    def of(cls, points: Sequence[Point]) -> Preview:
        """A preview of the given points (copied)."""
        arr = np.array(points, dtype=np.float64).reshape(1, -1, 2)
        arr.flags.writeable = False
        return cls(arr, 0, arr.shape[1])

    def points(self) -> tuple[Point, ...]:
        """The tuple this preview stands for (built once, on first use)."""
        p = self._pts
        if p is None:
            p = self._pts = tuple(map(tuple, self._xy[self._row, : self._n].tolist()))
        return p

    def __len__(self) -> int:
        return self._n

    @overload
    def __getitem__(self, i: int) -> Point: ...

    @overload
    def __getitem__(self, i: slice) -> tuple[Point, ...]: ...

    def __getitem__(self, i: int | slice) -> Point | tuple[Point, ...]:
        if isinstance(i, slice):
            return self.points()[i]
        p = self._pts
        if p is not None:
            return p[i]
        j = i.__index__()
        if j < 0:
            j += self._n
        if not 0 <= j < self._n:
            raise IndexError("preview index out of range")
        x, y = self._xy[self._row, j].tolist()
        return (x, y)

    def __iter__(self) -> Iterator[Point]:
        return iter(self.points())

    def __reversed__(self) -> Iterator[Point]:
        return reversed(self.points())

    def __contains__(self, value: object) -> bool:
        return value in self.points()

    def __eq__(self, other: object) -> bool:
        if isinstance(other, Preview):
            return self is other or self.points() == other.points()
        if isinstance(other, tuple):
            return self.points() == other
        return NotImplemented

    def __hash__(self) -> int:
        return hash(self.points())

    def __repr__(self) -> str:
        return f"Preview({self.points()!r})"

    def __array__(self, dtype: Any = None, copy: Any = None) -> npt.NDArray[Any]:
        return np.array(self._xy[self._row, : self._n], dtype=dtype)

    def __reduce__(self) -> tuple[Any, ...]:
        return (_restore, (self._xy[self._row, : self._n].copy(),))


def _restore(xy: npt.NDArray[np.float64]) -> Preview:
    arr = np.ascontiguousarray(xy, dtype=np.float64).reshape(1, -1, 2)
    arr.flags.writeable = False
    return Preview(arr, 0, arr.shape[1])
