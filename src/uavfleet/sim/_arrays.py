"""Rows of Python floats as a numpy table in one pass: what ``np.array(rows,
dtype=np.float64)`` gives (the same floats), without numpy's inspection of each row, which
costs more than the copy for the tick's small per-UAV tables."""

from __future__ import annotations

import itertools
from collections.abc import Iterable, Sequence

import numpy as np


def float_rows(rows: Iterable[Sequence[float]], n: int, k: int) -> np.ndarray:
    """``np.array(list(rows), dtype=np.float64).reshape(n, k)`` for ``n`` rows of ``k``
    numbers each."""
    flat = np.fromiter(itertools.chain.from_iterable(rows), dtype=np.float64, count=n * k)
    return flat.reshape(n, k)


def xy_array(points: Sequence[Sequence[float]]) -> np.ndarray:
    """``np.array(points, dtype=np.float64).reshape(-1, 2)`` for a sequence of pairs."""
    return float_rows(points, len(points), 2)
