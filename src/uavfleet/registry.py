"""A tiny registry of named implementations, one per protocol (planners, assigners, avoiders).

Each entry is a :class:`Spec` (as Gymnasium's ``EnvSpec``): a name, the implementation's
factory, and a ``make(config, seed, **context)`` that builds it from the scenario's
configuration block of its layer and the run's seed, so both reach every algorithm.
``context`` carries what a layer needs besides (a planner's obstacles and margin_m).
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
        self._plugins_loaded = False
        self._broken: dict[str, str] = {}  # plugin name -> why it did not load

    @property
    def group(self) -> str:
        """The entry-point group third-party packages register in (``uavfleet.assigners``)."""
        return f"uavfleet.{self.role}s"

    def load_plugins(self) -> None:
        """Register the implementations other installed packages declare as entry points in
        :attr:`group` (once per process; a built-in name wins over a plugin's). An entry
        point names a class; it is built with its ``from_config(config, seed, **context)``
        when it has one, else as ``cls(**context)``. A plugin that fails to import is kept
        aside and named in the error when it is asked for."""
        if self._plugins_loaded:
            return
        self._plugins_loaded = True
        from importlib.metadata import entry_points

        for ep in sorted(entry_points(group=self.group), key=lambda e: e.name):
            if ep.name in self._items:
                continue
            try:
                obj = ep.load()
            except Exception as exc:  # a broken third-party package must not break ours
                self._broken[ep.name] = f"{ep.value}: {type(exc).__name__}: {exc}"
                continue
            maker = getattr(obj, "from_config", None)
            self._items[ep.name] = Spec(
                ep.name, obj, maker if callable(maker) else _default_maker(obj)
            )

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
        if name not in self._items:
            self.load_plugins()
        try:
            return self._items[name]
        except KeyError:
            if name in self._broken:
                raise InputError(
                    f"{self.role} plugin {name!r} failed to load ({self._broken[name]})"
                ) from None
            known = ", ".join(self.names()) or "none"
            raise InputError(f"unknown {self.role} {name!r} (known: {known})") from None

    def get(self, name: str) -> Callable[..., T]:
        """The factory (class) registered as ``name``."""
        return self.spec(name).factory

    def make(self, name: str, config: Any, seed: int, **context: Any) -> T:
        """Build ``name`` for a run: ``spec(name).make(config, seed, **context)``."""
        return self.spec(name).make(config, seed, **context)

    def names(self) -> list[str]:
        """Every registered name, plugins included."""
        self.load_plugins()
        return sorted(self._items)

    def __contains__(self, name: object) -> bool:
        if name not in self._items:
            self.load_plugins()
        return name in self._items

    def broken(self) -> dict[str, str]:
        """Plugins that failed to load, and why."""
        self.load_plugins()
        return dict(self._broken)
