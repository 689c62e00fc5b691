"""Runs that keep what their set-up built out of the collector's full passes.

A simulation builds its maps, graph, trees and records before the clock starts; a full
(gen-2) collection of the whole process walks all of them again, 100-230 ms at 200 UAVs,
inside whatever step it falls in. :func:`frozen_setup` freezes them (``gc.freeze``) for
the call and gives them back (``gc.unfreeze``) when it returns or raises, so nothing stays
frozen across the runs of a campaign. Collection never changes a result.
"""

from __future__ import annotations

import functools
import gc
from collections.abc import Callable
from typing import TypeVar

T = TypeVar("T")


def frozen_setup(run: Callable[..., T]) -> Callable[..., T]:
    """``run`` with every object alive at its call left out of full collections until it
    returns (see the module doc)."""

    @functools.wraps(run)
    def frozen(*args: object, **kwargs: object) -> T:
        gc.freeze()
        try:
            return run(*args, **kwargs)
        finally:
            gc.unfreeze()

    return frozen
