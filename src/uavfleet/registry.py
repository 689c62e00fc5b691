"""A tiny registry of named implementations, one per protocol (planners, assigners, avoiders).

Each entry is a :class:`Spec` (as Gymnasium's ``EnvSpec``): a name, the implementation's
factory, and a ``make(config, seed, **context)`` that builds it from the scenario's
configuration block of its layer and the run's seed, so both reach every algorithm.
``context`` carries what a layer needs besides (a planner's obstacles and margin).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Generic, TypeVar

from uavfleet.errors import InputError

T = TypeVar("T")

Maker = Callable[..., T]
"""``(config, seed, **context) -> implementation``."""


def _default_maker(factory: Callable[..., T]) -> Maker[T]:
    """Ignore the config and seed: the factory takes only the context (as keywords)."""

    def make(config: Any, seed: int, **context: Any) -> T:
        return factory(**context)

    return make


@dataclass(frozen=True)
class Spec(Generic[T]):
    """A registered implementation: ``factory`` (its class, as registered) and ``maker``,
    which builds it from ``(config, seed, **context)``."""

    name: str
    factory: Callable[..., T]
    maker: Maker[T]

    def make(self, config: Any, seed: int, **context: Any) -> T:
        return self.maker(config, seed, **context)


class Registry(Generic[T]):
    """Maps a name (as used in scenario files: ``planning.algorithm: intersection``) to a
    :class:`Spec`. Registration order is kept; :meth:`names` is sorted for stable listings."""

    def __init__(self, role: str) -> None:
        self.role = role
        self._items: dict[str, Spec[T]] = {}

    def register(
        self, name: str, make: Maker[T] | None = None
    ) -> Callable[[Callable[..., T]], Callable[..., T]]:
        """Decorator registering a factory under ``name``; ``make(config, seed, **context)``
        builds it for a run (default: ``factory(**context)``, config and seed unused)."""

        def deco(factory: Callable[..., T]) -> Callable[..., T]:
            if name in self._items:
                raise ValueError(f"{self.role} {name!r} registered twice")
            self._items[name] = Spec(name, factory, make or _default_maker(factory))
            return factory

        return deco

    def spec(self, name: str) -> Spec[T]:
        """The spec of ``name``; :class:`InputError` naming the known ones if unknown."""
        try:
            return self._items[name]
        except KeyError:
            known = ", ".join(self.names()) or "none"
            raise InputError(f"unknown {self.role} {name!r} (known: {known})") from None

    def get(self, name: str) -> Callable[..., T]:
        """The factory (class) registered as ``name``."""
        return self.spec(name).factory

    def make(self, name: str, config: Any, seed: int, **context: Any) -> T:
        """Build ``name`` for a run: ``spec(name).make(config, seed, **context)``."""
        return self.spec(name).make(config, seed, **context)

    def names(self) -> list[str]:
        return sorted(self._items)

    def __contains__(self, name: object) -> bool:
        return name in self._items
