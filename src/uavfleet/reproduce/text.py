"""Small Markdown helpers of ``paper.md``: tables and number formats."""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from uavfleet.reproduce.runs import ScenarioRun
from uavfleet.sim.trace import Trace


def _md_table(header: Sequence[str], rows: Sequence[Sequence[str]]) -> str:
    def cell(s: str) -> str:
        return s.replace("|", "\\|")

    lines = ["| " + " | ".join(cell(h) for h in header) + " |"]
    lines.append("|" + "|".join("---" for _ in header) + "|")
    lines += ["| " + " | ".join(cell(c) for c in r) + " |" for r in rows]
    return "\n".join(lines) + "\n"


def _ordinal(n: int) -> str:
    suffix = "th" if 10 <= n % 100 <= 20 else {1: "st", 2: "nd", 3: "rd"}.get(n % 10, "th")
    return f"{n}{suffix}"


def _ms(v: float | None) -> str:
    return "—" if v is None or not math.isfinite(v) else f"{v:.2f} ms"


def _m(v: Any) -> str:
    return "—" if v is None else f"{float(v):.2f} m"


def _same(a: Any, b: Any) -> str:
    return "same" if a == b else "differs"


def _rel(run: ScenarioRun, name: str, root: Path) -> str:
    return Path(os.path.relpath(run.files[name], root)).as_posix()


def _split(counts: Sequence[int]) -> str:
    return "/".join(str(c) for c in counts)


def _ids(trace: Trace) -> list[str]:
    return list(trace.uav_ids)
