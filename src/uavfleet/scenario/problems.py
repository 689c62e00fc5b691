"""Error translation: pydantic errors → :class:`~uavfleet.errors.Problem` (file field paths,
plain messages), and the line of each problem's field in a YAML file.
"""

from __future__ import annotations

import difflib
import re
from collections.abc import Mapping
from typing import Any

from pydantic import ValidationError

from uavfleet.errors import Problem
from uavfleet.scenario.schema import SCHEMA_VERSION, keys_of, model_at


def format_loc(loc: tuple[int | str, ...]) -> str:
    """``('uavs', 2, 'speed_mps')`` → ``uavs[2].speed_mps``."""
    out = ""
    for part in loc:
        if isinstance(part, int):
            out += f"[{part}]"
        else:
            out += f".{part}" if out else str(part)
    return out


def _short(v: Any) -> str:
    r = repr(v)
    return r if len(r) <= 40 else r[:37] + "..."


_SHAPES = {
    "position": "[x, y]",
    "velocity_mps": "[vx, vy]",
    "area_m": "[xmin, ymin, xmax, ymax]",
}


def _shape_name(loc: tuple[int | str, ...]) -> str:
    for part in reversed(loc):
        if isinstance(part, str):
            if part in ("polygon", "holes"):
                return "[x, y]"
            return _SHAPES.get(part, "")
    return ""


def problems_of(exc: ValidationError) -> list[Problem]:
    """Map pydantic errors to problems with file field paths and plain messages."""
    out: list[Problem] = []
    seen: set[tuple[str, str]] = set()
    for err in exc.errors():
        loc = tuple(err["loc"])
        kind = err["type"]
        inp = err.get("input")
        ctx = err.get("ctx") or {}
        path = format_loc(loc)
        if kind == "extra_forbidden":
            key = str(loc[-1]) if loc else ""
            parent = model_at(loc[:-1])
            known = keys_of(parent) if parent is not None else []
            close = difflib.get_close_matches(key, known, n=1, cutoff=0.6)
            if close:
                msg = f"unknown key; did you mean '{close[0]}'?"
            elif known:
                msg = f"unknown key (known keys: {', '.join(known)})"
            else:
                msg = "unknown key"
        elif kind == "missing":
            if loc and isinstance(loc[-1], int):
                shape = _shape_name(loc)
                path = format_loc(loc[:-1])
                msg = f"too few numbers, expected {shape}" if shape else "missing item"
            elif loc == ("schema_version",):
                msg = f"required (this uavfleet reads schema_version {SCHEMA_VERSION})"
            else:
                msg = "required"
        elif kind in ("too_short", "too_long") and "actual_length" in ctx:
            shape = _shape_name(loc)
            n = ctx.get("actual_length")
            if shape:
                msg = f"expected {shape}, got {n} number{'s' if n != 1 else ''}"
            elif kind == "too_long" and "max_length" in ctx:
                msg = f"too many items: {n}, at most {ctx['max_length']}"
            else:
                msg = f"{err['msg'].lower()}"
        elif kind in ("float_type", "float_parsing"):
            msg = f"expected a number, got {_short(inp)}"
        elif kind in ("int_type", "int_parsing", "int_from_float"):
            msg = f"expected an integer, got {_short(inp)}"
        elif kind == "bool_type":
            msg = f"expected true or false, got {_short(inp)}"
        elif kind == "string_type":
            hint = f" (quote it: '{inp}')" if isinstance(inp, int | float) else ""
            msg = f"expected a string, got {_short(inp)}{hint}"
        elif kind == "string_too_short":
            msg = "must not be empty"
        elif kind == "string_too_long":
            n = len(inp) if isinstance(inp, str) else "?"
            msg = f"too long: {n} characters, at most {ctx.get('max_length', '?')}"
        elif kind == "value_error":
            msg = str(err["msg"]).removeprefix("Value error, ")
        elif kind == "finite_number":
            msg = f"must be a finite number, got {_short(inp)}"
        elif kind in ("list_type", "tuple_type"):
            shape = _shape_name(loc) if kind == "tuple_type" else ""
            msg = f"expected a list{' ' + shape if shape else ''}, got {_short(inp)}"
        elif kind in ("model_type", "dict_type", "model_attributes_type"):
            msg = f"expected a mapping of keys, got {_short(inp)}"
        elif kind in ("literal_error", "enum"):
            msg = f"must be one of {ctx.get('expected', '?')}, got {_short(inp)}"
        elif kind in ("greater_than", "greater_than_equal", "less_than", "less_than_equal"):
            op = {"greater_than": ">", "greater_than_equal": ">=", "less_than": "<"}.get(kind, "<=")
            bound = next(iter(ctx.values()), "?")
            msg = f"must be {op} {bound}, got {_short(inp)}"
        else:
            msg = str(err["msg"])
            msg = msg[:1].lower() + msg[1:]
        if (path, msg) not in seen:
            seen.add((path, msg))
            out.append(Problem(path, msg))
    return out


def with_line(p: Problem, lines: Mapping[str, int]) -> tuple[Problem, int]:
    """The problem with the line of its field (or of the nearest enclosing one) appended,
    and that line (0 when unknown, so file-level problems sort first)."""
    path = p.path
    while path:
        if path in lines:
            return Problem(p.path, f"{p.message} (line {lines[path]})", p.where), lines[path]
        cut = max(path.rfind("."), path.rfind("["))
        path = path[:cut] if cut > 0 else ""
    return p, 0


_TOKEN = re.compile(r"\[(\d+)\]|\.?([^.\[]+)")
_LABEL_MAX_CHARS = 40


def _label(node: Any) -> str:
    ident = node.get("id") if isinstance(node, Mapping) else None
    if not isinstance(ident, str) or not ident or len(ident) > _LABEL_MAX_CHARS:
        return ""
    if not ident.isprintable():
        return ""
    return f" ({ident})"


def labelled(p: Problem, data: Any) -> Problem:
    """``p`` shown with the id of every list element on its path, looked up in the file's
    data: ``tasks[0].position`` → ``tasks[0] (t1).position`` (elements without a short,
    printable string id keep their index only)."""
    out = ""
    node = data
    for m in _TOKEN.finditer(p.path):
        index, key = m.group(1), m.group(2)
        if index is not None:
            out += f"[{index}]"
            i = int(index)
            node = node[i] if isinstance(node, list) and i < len(node) else None
            out += _label(node)
        else:
            out += f".{key}" if out else key
            node = node.get(key) if isinstance(node, Mapping) else None
    if out == p.path:
        return p
    return Problem(p.path, p.message, out)
