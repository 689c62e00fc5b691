"""The one exception root of uavfleet and its children.

Expected outcomes (no path, an unassigned task) are values, never exceptions.
Exceptions are for bad input and broken contracts; the CLI maps
:class:`UAVFleetError` subclasses to exit status 2 and anything else to 1.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass


class UAVFleetError(Exception):
    """Root of every error uavfleet raises on purpose."""


@dataclass(frozen=True)
class Problem:
    """One thing wrong with an input, located by a field path such as ``uavs[2].position``."""

    path: str
    message: str
    where: str = ""
    """The path as shown, naming list elements by id too (``tasks[0] (t1).position``);
    empty: ``path``."""

    def __str__(self) -> str:
        at = self.where or self.path
        return f"{at}: {self.message}" if at else self.message


class ScenarioError(UAVFleetError):
    """A scenario (or any input file) is invalid; carries every problem found at once."""

    def __init__(self, problems: Iterable[Problem], source: str | None = None) -> None:
        self.problems: tuple[Problem, ...] = tuple(problems)
        self.source = source
        head = f"{source}: " if source else ""
        lines = [str(p) for p in self.problems] or ["invalid input"]
        super().__init__(head + "; ".join(lines))

    def report(self) -> str:
        """Human-readable multi-line listing, one problem per line."""
        head = f"{self.source}: " if self.source else ""
        n = len(self.problems)
        lines = [f"{head}{n} problem{'s' if n != 1 else ''}:"]
        lines += [f"  {p}" for p in self.problems]
        return "\n".join(lines)


class InputError(UAVFleetError):
    """A bad command-line argument or API argument (not a scenario file)."""


class MissingExtraError(UAVFleetError):
    """An optional dependency is not installed."""

    def __init__(self, module: str, extra: str) -> None:
        super().__init__(
            f"this feature needs the optional package '{module}': "
            f"install it with  pip install 'uavfleet[{extra}]'"
        )
        self.module = module
        self.extra = extra


def require(module: str, extra: str) -> object:
    """Import ``module`` or raise :class:`MissingExtraError` naming the extra to install."""
    import importlib

    try:
        return importlib.import_module(module)
    except ImportError as exc:
        raise MissingExtraError(module, extra) from exc
