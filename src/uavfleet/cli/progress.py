"""Progress of long commands, measured against the work itself (tasks done, frames drawn,
runs done, pop-ups checked), never against a time limit such as ``t_max_s``.

On a terminal, one line redrawn in place: label, bar, ``done/total unit``, percentage and
an estimate of the time left (from the work done so far). Anywhere else (a pipe, a log
file, CI), plain lines with no carriage returns and no escape codes: one when the work
starts, one each time another tenth of it is done, and one when it ends with the time it
took. Both go to stderr so that stdout stays clean for results (``--json``, YAML).
"""

from __future__ import annotations

import sys
import time
from types import TracebackType
from typing import IO

BAR_WIDTH = 24
"""Characters of the terminal bar."""

STEPS = 10
"""Off a terminal: one line per ``1 / STEPS`` of the work."""


def _is_terminal(stream: IO[str]) -> bool:
    try:
        return bool(stream.isatty())
    except (AttributeError, ValueError):  # closed or not a real file
        return False


def _clock(seconds: float) -> str:
    s = max(0, round(seconds))
    return (
        f"{s // 3600}:{s // 60 % 60:02d}:{s % 60:02d}" if s >= 3600 else f"{s // 60}:{s % 60:02d}"
    )


class Progress:
    """Progress of ``total`` units of work (``unit``: "frames", "runs", …), shown on
    ``stream`` (default stderr) unless ``hidden``.

    An empty ``unit`` shows the share done alone (for work measured in fractions).
    Use as a context manager; call :meth:`update` with the work done so far (it never
    moves backwards) and, when the total changes (a task added mid-mission), the new
    total. ``detail`` adds a short note to the line (mission time, the current stage).
    The line is redrawn on a terminal at most every ``min_interval_s`` seconds (a display
    throttle only: the work and its result do not depend on it).
    """

    def __init__(
        self,
        label: str,
        total: float,
        unit: str,
        *,
        hidden: bool = False,
        stream: IO[str] | None = None,
        min_interval_s: float = 0.1,
    ) -> None:
        self.label = label
        self.total = max(float(total), 0.0)
        self.unit = unit
        self.hidden = hidden
        self.stream: IO[str] = stream if stream is not None else sys.stderr
        self.terminal = _is_terminal(self.stream)
        self.min_interval_s = min_interval_s
        self.done = 0.0
        self.detail = ""
        self._start = time.monotonic()
        self._last_draw = -1e9
        self._step = 0  # tenths reported off a terminal
        self._width = 0  # of the last terminal line, to blank its leftovers
        self._closed = False

    # -- the work -----------------------------------------------------------------
    def fraction(self) -> float:
        """Share of the work done, in [0, 1] (1 when there is no work)."""
        if self.total <= 0:
            return 1.0
        return min(1.0, max(0.0, self.done / self.total))

    def update(self, done: float, total: float | None = None, detail: str | None = None) -> None:
        """``done`` units of work are done (of ``total``, when it changed)."""
        if total is not None:
            self.total = max(float(total), 0.0)
        self.done = max(self.done, float(done))
        if detail is not None:
            self.detail = detail
        self._show(final=False)

    def advance(self, n: float = 1.0, detail: str | None = None) -> None:
        """``n`` more units of work are done."""
        self.update(self.done + n, detail=detail)

    # -- display ------------------------------------------------------------------
    def _count(self) -> str:
        def num(v: float) -> str:
            return f"{v:.0f}" if float(v).is_integer() else f"{v:.1f}"

        return f"{num(min(self.done, self.total))}/{num(self.total)} {self.unit}"

    def _line(self, final: bool) -> str:
        return f"{self.label}: {self._rest(final)}"

    def _rest(self, final: bool) -> str:
        """The line after the label: the count, the share, the detail, the time."""
        frac = self.fraction()
        elapsed = time.monotonic() - self._start
        pct = min(100, int(100 * frac + 1e-9))  # rounded down: 99.5 % of the work is not 100 %
        parts = [f"{pct} %"]
        if self.unit:
            parts = [self._count(), f"({pct} %)"]
        if self.detail:
            parts.append(self.detail)
        if final:
            parts.append(f"done in {_clock(elapsed)}")
        elif 0 < frac < 1 and elapsed > 1.0:
            parts.append(f"about {_clock(elapsed * (1 - frac) / frac)} left")
        return " ".join(parts)

    def _show(self, final: bool) -> None:
        if self.hidden or self._closed:
            return
        if self.terminal:
            now = time.monotonic()
            if not final and now - self._last_draw < self.min_interval_s:
                return
            self._last_draw = now
            frac = self.fraction()
            fill = round(BAR_WIDTH * frac)
            bar = "#" * fill + "-" * (BAR_WIDTH - fill)
            text = f"{self.label} [{bar}] {self._rest(final)}"
            pad = " " * max(0, self._width - len(text))
            self._width = len(text)
            self.stream.write("\r" + text + pad + ("\n" if final else ""))
            self.stream.flush()
            return
        step = int(STEPS * self.fraction() + 1e-9)
        if final or self._step < step < STEPS:  # all done: the final line says so
            self._step = step
            self.stream.write(self._line(final) + "\n")
            self.stream.flush()

    def __enter__(self) -> Progress:
        if not self.hidden:
            if self.terminal:
                self._show(final=False)
            else:
                self.stream.write(self._line(False) + "\n")
                self.stream.flush()
        return self

    def __exit__(
        self,
        kind: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        if kind is None:
            self._show(final=True)
        elif self.terminal and not self.hidden and not self._closed:
            self.stream.write("\n")  # leave the partial line; the error goes below it
            self.stream.flush()
        self._closed = True


__all__ = ["Progress"]
