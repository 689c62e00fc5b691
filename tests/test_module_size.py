"""No module of ``uavfleet`` over ~500 lines without the reason written at its top.

A module longer than :data:`LIMIT` lines must say in its docstring why it is one piece: a
paragraph naming it "one module" (``Why one module: ...``, ``One module: ...``) and giving
the reason in at least :data:`MIN_WORDS` words. Split it instead where the seams are plain.
"""

from __future__ import annotations

import ast
import re
from pathlib import Path

import pytest

import uavfleet

SRC = Path(uavfleet.__file__).resolve().parent
LIMIT = 500
MIN_WORDS = 20
_MARKER = re.compile(r"\bone\s+module\b", re.IGNORECASE)  # across a line break too

PENDING: dict[str, str] = {}
"""Modules over the limit without their reason yet, each with why it is waiting. The test
fails once one of them is under the limit or has its reason: then drop it from here."""


def _lines(path: Path) -> int:
    return len(path.read_text(encoding="utf-8").splitlines())


def why_one_module(source: str) -> str | None:
    """The docstring paragraph that says why the module is one piece, or None."""
    doc = ast.get_docstring(ast.parse(source)) or ""
    for para in re.split(r"\n\s*\n", doc):
        if _MARKER.search(para) and len(para.split()) >= MIN_WORDS:
            return para
    return None


def _long_modules() -> list[Path]:
    return sorted(p for p in SRC.rglob("*.py") if _lines(p) > LIMIT)


def test_the_marker_is_found_and_a_bare_one_is_not():
    ok = '"""Title.\n\nWhy one module: ' + "the pieces share one state " * 4 + '."""\n'
    assert why_one_module(ok) is not None
    assert why_one_module('"""Title.\n\nWhy one module: short."""\n') is None
    assert why_one_module('"""Title.\n\n' + "no reason given at all here " * 5 + '"""') is None
    assert why_one_module("x = 1\n") is None


def test_there_are_long_modules_to_check():
    assert len(_long_modules()) >= 5  # the scan sees the source tree


@pytest.mark.parametrize("path", _long_modules(), ids=lambda p: str(p.relative_to(SRC)))
def test_a_long_module_says_why_it_is_one_piece(path: Path):
    rel = path.relative_to(SRC).as_posix()
    if rel in PENDING:
        pytest.skip(f"pending: {PENDING[rel]}")
    reason = why_one_module(path.read_text(encoding="utf-8"))
    assert reason is not None, (
        f"{rel}: {_lines(path)} lines and no paragraph at its top saying why it is one "
        "module (write one, or split it)"
    )


@pytest.mark.parametrize("rel", sorted(PENDING))
def test_pending_modules_are_still_pending(rel: str):
    path = SRC / rel
    assert path.is_file(), f"{rel} is gone: drop it from PENDING"
    assert _lines(path) > LIMIT, f"{rel} is under {LIMIT} lines now: drop it from PENDING"
    assert why_one_module(path.read_text(encoding="utf-8")) is None, (
        f"{rel} has its reason now: drop it from PENDING"
    )
