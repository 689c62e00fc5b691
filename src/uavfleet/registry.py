"""A tiny registry of named implementations, one per protocol (planners, assigners, avoiders)."""

from __future__ import annotations

from collections.abc import Callable
from typing import Generic, TypeVar

from uavfleet.errors import InputError

T = TypeVar("T")


class Registry(Generic[T]):
    """Maps a name (as used in scenario files: ``planning.algorithm: intersection``) to a
    factory. Registration order is kept; :meth:`names` is sorted for stable listings."""

    def __init__(self, role: str) -> None:
        self.role = role
        self._items: dict[str, Callable[..., T]] = {}

    def register(self, name: str) -> Callable[[Callable[..., T]], Callable[..., T]]:
        def deco(factory: Callable[..., T]) -> Callable[..., T]:
            if name in self._items:
                raise ValueError(f"{self.role} {name!r} registered twice")
            self._items[name] = factory
            return factory

        return deco

    def get(self, name: str) -> Callable[..., T]:
        try:
            return self._items[name]
        except KeyError:
            known = ", ".join(self.names()) or "none"
            raise InputError(f"unknown {self.role} {name!r} (known: {known})") from None

    def names(self) -> list[str]:
        return sorted(self._items)

    def __contains__(self, name: object) -> bool:
        return name in self._items
