"""Reading input files (scenarios, campaigns): YAML or JSON text → plain data, safely.

Everything here is a resource limit, and a limit is validation too: a file that breaks
one gets a :class:`~uavfleet.errors.ScenarioError` naming it, never a hang or a crash.

- at most :data:`MAX_FILE_BYTES` are read (``/dev/zero`` or a FIFO cannot exhaust memory);
- lists and mappings nest at most :data:`MAX_DEPTH` deep (a scenario needs about 6), so
  ``[[[[...`` ends in a message, not a ``RecursionError``;
- YAML aliases (``&a`` / ``*a``) are allowed, but the document they expand to may hold at
  most :data:`MAX_NODES` values and be at most :data:`MAX_DEPTH` deep: an alias bomb
  (each level ten aliases of the previous one) is refused before anything expands it;
  a recursive alias is refused too;
- YAML keys must be strings (YAML 1.1 reads ``yes:`` or ``1:`` as a boolean or a number);
  duplicate keys are errors (PyYAML would silently keep the last one);
- numbers in standard scientific notation (``1e-1``, ``2E+5``) are numbers: YAML 1.1, and
  so PyYAML, wants a dot and a signed exponent (``1.0e-1``) and reads ``1e-1`` as text;
- dates stay text (``2024-01-01`` is a valid id, and ``2024-13-45`` is no crash).

The safe loader builds only plain values (no ``!!python/...`` tags).
"""

from __future__ import annotations

import json
import os
import re
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import yaml

from uavfleet.errors import Problem, ScenarioError

MAX_FILE_BYTES = 4 * 1024 * 1024
"""Largest input file read (bytes): 4 MiB holds about 20 000 ten-vertex obstacles."""
MAX_DEPTH = 64
"""Deepest nesting of lists and mappings (each level counts, scalars too)."""
MAX_NODES = 2_000_000
"""Most values (scalars, lists, mappings) a YAML document may expand to through aliases."""

_SCIENTIFIC = re.compile(r"^[-+]?(?:[0-9][0-9_]*(?:\.[0-9_]*)?|\.[0-9][0-9_]*)[eE][-+]?[0-9]+$")
_TIMESTAMP = "tag:yaml.org,2002:timestamp"
_MERGE = "tag:yaml.org,2002:merge"


class _PyLoader(yaml.SafeLoader):
    """PyYAML's pure-Python safe loader, with the nesting limit checked while composing."""

    def __init__(self, stream: str) -> None:
        super().__init__(stream)
        self._depth = 0

    def compose_node(self, parent: yaml.Node | None, index: Any) -> yaml.Node | None:
        if self._depth >= MAX_DEPTH:
            mark = self.peek_event().start_mark  # type: ignore[no-untyped-call]
            raise yaml.composer.ComposerError(
                None, None, f"nested deeper than {MAX_DEPTH} levels", mark
            )
        self._depth += 1
        try:
            return super().compose_node(parent, index)
        finally:
            self._depth -= 1


class _CLoader(yaml.CSafeLoader):
    """libyaml's safe loader (several times faster). libyaml refuses more than 1000
    nesting levels itself and composes without Python recursion; the nesting limit is
    then checked on the node graph (:func:`_check_expansion`) before construction."""


def _kind(x: Any) -> str:
    if isinstance(x, bool):
        return "true or false"
    if isinstance(x, int | float):
        return "a number"
    if x is None:
        return "null"
    return f"a {type(x).__name__}"


def _construct_mapping(loader: yaml.SafeLoader, node: yaml.MappingNode) -> dict[Any, Any]:
    seen: dict[Any, int] = {}
    for key_node, _ in node.value:
        if key_node.tag == _MERGE:
            continue  # ``<<: *base``: merged keys may be overridden by the node's own
        key = loader.construct_object(key_node)
        if not isinstance(key, str):
            raise yaml.constructor.ConstructorError(
                None,
                None,
                f"key {key_node.value!r} is not a string (YAML reads it as {_kind(key)}; quote it)",
                key_node.start_mark,
            )
        first = seen.get(key)
        if first is not None:
            raise yaml.constructor.ConstructorError(
                None,
                None,
                f"duplicate key {key!r} (first at line {first})",
                key_node.start_mark,
            )
        seen[key] = key_node.start_mark.line + 1
    loader.flatten_mapping(node)
    out = loader.construct_mapping(node)
    for k in out:
        if not isinstance(k, str):  # from a merged mapping
            raise yaml.constructor.ConstructorError(
                None, None, f"key {k!r} is not a string (quote it)", node.start_mark
            )
    return out


for _cls in (_PyLoader, _CLoader):
    # dates stay strings; scientific notation without a dot is a float
    _cls.yaml_implicit_resolvers = {
        ch: [(tag, rx) for tag, rx in rs if tag != _TIMESTAMP]
        for ch, rs in yaml.SafeLoader.yaml_implicit_resolvers.items()
    }
    _cls.add_implicit_resolver("tag:yaml.org,2002:float", _SCIENTIFIC, list("-+0123456789."))
    _cls.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG, _construct_mapping)

SafeLoader: type[yaml.SafeLoader] | type[yaml.CSafeLoader] = (
    _CLoader if yaml.__with_libyaml__ else _PyLoader
)
"""The loader used: libyaml's when PyYAML was built with it, else the pure-Python one."""


def _children(node: yaml.Node) -> Iterator[yaml.Node]:
    if isinstance(node, yaml.MappingNode):
        for k, v in node.value:
            yield k
            yield v
    elif isinstance(node, yaml.SequenceNode):
        yield from node.value


def _check_expansion(root: yaml.Node) -> str | None:
    """Why the document under ``root`` is too big once its aliases are expanded (values
    above :data:`MAX_NODES`, depth above :data:`MAX_DEPTH`, or a cycle), or None.

    Linear in the number of distinct nodes: each node's expanded size and depth are
    computed once, iteratively (no recursion)."""
    size: dict[int, int] = {}
    depth: dict[int, int] = {}
    on_path: set[int] = set()
    stack: list[tuple[yaml.Node, bool]] = [(root, False)]
    while stack:
        node, done = stack.pop()
        k = id(node)
        if done:
            on_path.discard(k)
            kids = list(_children(node))
            size[k] = 1 + sum(size[id(c)] for c in kids)
            depth[k] = 1 + max((depth[id(c)] for c in kids), default=0)
            line = node.start_mark.line + 1
            if size[k] > MAX_NODES:
                return (
                    f"the value at line {line} expands (through aliases) to more than "
                    f"{MAX_NODES} values"
                )
            if depth[k] > MAX_DEPTH:
                return (
                    f"the value at line {line} nests (through aliases) deeper than "
                    f"{MAX_DEPTH} levels"
                )
            continue
        if k in size:
            continue
        if k in on_path:
            return f"recursive alias: the value at line {node.start_mark.line + 1} contains itself"
        on_path.add(k)
        stack.append((node, True))
        stack.extend((c, False) for c in _children(node) if id(c) not in size)
    return None


def compose(text: str, loader_class: Any = None) -> yaml.Node | None:
    """The YAML node graph of ``text`` (one document; aliases not expanded).

    Raises :class:`yaml.YAMLError`."""
    loader = (loader_class or SafeLoader)(text)
    try:
        return loader.get_single_node()
    finally:
        loader.dispose()


def load_yaml(text: str, loader_class: Any = None) -> Any:
    """The data of YAML ``text`` within the limits of the module doc (``loader_class``:
    :data:`SafeLoader` by default). Raises :class:`yaml.YAMLError` or :class:`Refused`."""
    loader = (loader_class or SafeLoader)(text)
    try:
        node = loader.get_single_node()
        if node is None:
            return None
        why = _check_expansion(node)
        if why is not None:
            raise Refused(f"YAML: {why}")
        try:
            return loader.construct_document(node)
        except (ValueError, TypeError, OverflowError) as exc:  # e.g. an int of 5000 digits
            raise Refused(f"YAML error: cannot read a value: {exc}") from None
    finally:
        loader.dispose()


class Refused(Exception):
    """A file refused by a rule of this module (the message says which)."""


def _json_pairs(pairs: list[tuple[str, Any]]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for k, v in pairs:
        if k in out:
            raise ValueError(f"duplicate key {k!r}")
        out[k] = v
    return out


def _json_depth(data: Any) -> int:
    """Nesting depth of parsed JSON (iterative)."""
    deepest = 0
    stack: list[tuple[Any, int]] = [(data, 1)]
    while stack:
        x, d = stack.pop()
        deepest = max(deepest, d)
        if isinstance(x, dict):
            stack.extend((v, d + 1) for v in x.values())
        elif isinstance(x, list):
            stack.extend((v, d + 1) for v in x)
    return deepest


def _load_json(text: str) -> Any:
    try:
        data = json.loads(text, object_pairs_hook=_json_pairs)
    except json.JSONDecodeError as exc:
        raise Refused(
            f"JSON syntax error at line {exc.lineno}, column {exc.colno}: {exc.msg}"
        ) from None
    except RecursionError:
        raise Refused(f"JSON: nested deeper than {MAX_DEPTH} levels") from None
    except ValueError as exc:  # a duplicate key, an int of 5000 digits
        raise Refused(f"JSON: {exc}") from None
    if _json_depth(data) > MAX_DEPTH:
        raise Refused(f"JSON: nested deeper than {MAX_DEPTH} levels")
    return data


def is_json(path: Path, text: str) -> bool:
    """JSON by extension (``.json``), YAML by extension (``.yaml``/``.yml``), else by content."""
    ext = path.suffix.lower()
    if ext == ".json":
        return True
    if ext in (".yaml", ".yml"):
        return False
    return text.lstrip().startswith("{")


def read_text(path: str | os.PathLike[str]) -> str:
    """The UTF-8 text of a file of at most :data:`MAX_FILE_BYTES`.

    Raises :class:`ScenarioError` for a missing, unreadable, too big or non-UTF-8 file."""
    p = Path(path)
    src = str(path)

    def fail(msg: str) -> ScenarioError:
        return ScenarioError([Problem("", msg)], source=src)

    try:
        with p.open("rb") as f:
            raw = f.read(MAX_FILE_BYTES + 1)
    except FileNotFoundError:
        raise fail("file not found") from None
    except IsADirectoryError:
        raise fail("is a directory, not a file") from None
    except PermissionError:
        raise fail("permission denied") from None
    except OSError as exc:
        raise fail(f"cannot read: {exc.strerror or exc}") from None
    if len(raw) > MAX_FILE_BYTES:
        raise fail(f"too big: more than {MAX_FILE_BYTES // (1024 * 1024)} MiB")
    try:
        return raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise fail(f"not UTF-8 text (byte {exc.start})") from None


def parse_text(text: str, *, as_json: bool, source: str | None = None) -> Any:
    """The data of YAML or JSON ``text`` (None for an empty YAML document).

    Raises :class:`ScenarioError` for a syntax error or a broken limit."""

    def fail(msg: str) -> ScenarioError:
        return ScenarioError([Problem("", msg)], source=source)

    try:
        return _load_json(text) if as_json else load_yaml(text)
    except Refused as exc:
        raise fail(str(exc)) from None
    except yaml.MarkedYAMLError as exc:
        raise fail(yaml_message(exc)) from None
    except yaml.YAMLError as exc:
        raise fail(f"YAML error: {exc}") from None


def read_data(path: str | os.PathLike[str]) -> tuple[Any, str, bool]:
    """The parsed contents of a YAML or JSON file, its text and whether it is JSON.

    Raises :class:`ScenarioError` for a missing/unreadable/too big file, a syntax error,
    a broken limit (see the module doc) or an empty file.
    """
    text = read_text(path)
    as_json = is_json(Path(path), text)
    data = parse_text(text, as_json=as_json, source=str(path))
    if data is None:
        raise ScenarioError([Problem("", "the file is empty")], source=str(path))
    return data, text, as_json


def yaml_message(exc: yaml.MarkedYAMLError) -> str:
    """A PyYAML error as one line: kind, line and column, what went wrong."""
    mark = exc.problem_mark or exc.context_mark
    where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark else ""
    what = exc.problem or exc.context or "invalid YAML"
    if exc.context and exc.problem:
        ctx = exc.context
        cm = exc.context_mark
        if cm is not None and (mark is None or cm.line != mark.line):
            ctx += f" started at line {cm.line + 1}"
        what = f"{exc.problem} ({ctx})"
    constructing = isinstance(exc, yaml.constructor.ConstructorError | yaml.composer.ComposerError)
    if "maximum nesting depth" in (exc.problem or ""):  # libyaml's own limit (1000 levels)
        what, constructing = f"nested deeper than {MAX_DEPTH} levels", True
    kind = "YAML error" if constructing else "YAML syntax error"
    return f"{kind}{where}: {what}"


def yaml_lines(text: str) -> dict[str, int]:
    """Field path → 1-based line of its key (mappings) or item (sequences).

    Iterative; a node reached again through an alias is not walked again (fields
    below it take the line of the alias), so this is linear in the file's size."""
    out: dict[str, int] = {}
    try:
        root = compose(text)
    except yaml.YAMLError:
        return out
    if root is None:
        return out
    seen: set[int] = set()
    stack: list[tuple[yaml.Node, str]] = [(root, "")]
    while stack:
        node, prefix = stack.pop()
        if isinstance(node, yaml.ScalarNode) or id(node) in seen:
            continue
        seen.add(id(node))
        if isinstance(node, yaml.MappingNode):
            items = [
                (f"{prefix}.{k.value}" if prefix else str(k.value), k, v) for k, v in node.value
            ]
        else:
            items = [(f"{prefix}[{i}]", v, v) for i, v in enumerate(node.value)]
        for path, _at, child in reversed(items):
            stack.append((child, path))
        for path, at, _ in items:
            out.setdefault(path, at.start_mark.line + 1)
    return out


__all__ = [
    "MAX_DEPTH",
    "MAX_FILE_BYTES",
    "MAX_NODES",
    "SafeLoader",
    "compose",
    "is_json",
    "parse_text",
    "read_data",
    "read_text",
    "yaml_lines",
    "yaml_message",
]
