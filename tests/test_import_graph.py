"""No import cycle among uavfleet's modules, and the shell (cli, link, web, distributed,
campaign) builds simulations only through :mod:`uavfleet.api`.

The graph is read from the source with :mod:`ast`: an edge for every ``import`` of a
uavfleet module, at module level and inside functions (a lazy import is still a
dependency), but not under ``if TYPE_CHECKING:``. ``from package import name`` points at
``package.name`` when that is a module, else at the package itself. A package is not an
edge of its own modules (Python runs ``__init__`` first, that is not a cycle).
"""

from __future__ import annotations

import ast
from collections.abc import Iterable, Iterator, Mapping
from pathlib import Path

import pytest

import uavfleet

Graph = Mapping[str, frozenset[str]]


def modules_of(root: Path) -> dict[str, Path]:
    """Dotted name -> file for every module of the package at ``root``."""
    out: dict[str, Path] = {}
    for p in sorted(root.rglob("*.py")):
        parts = list(p.relative_to(root.parent).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts.pop()
        out[".".join(parts)] = p
    return out


def _imports(name: str, path: Path, known: Mapping[str, Path]) -> set[str]:
    package = name.split(".") if path.name == "__init__.py" else name.split(".")[:-1]
    out: set[str] = set()

    def visit(nodes: Iterable[ast.AST]) -> None:
        for n in nodes:
            if isinstance(n, ast.If) and "TYPE_CHECKING" in ast.unparse(n.test):
                visit(n.orelse)
                continue
            if isinstance(n, ast.Import):
                out.update(a.name for a in n.names if a.name in known)
            elif isinstance(n, ast.ImportFrom):
                base = n.module or ""
                if n.level:
                    up = package[: len(package) - (n.level - 1)]
                    base = ".".join([*up, *([n.module] if n.module else [])])
                for a in n.names:
                    sub = f"{base}.{a.name}"
                    if sub in known:
                        out.add(sub)
                    elif base in known:
                        out.add(base)
            visit(ast.iter_child_nodes(n))

    visit(ast.parse(path.read_text(encoding="utf-8")).body)
    out.discard(name)
    return out


def import_graph(root: Path) -> dict[str, frozenset[str]]:
    known = modules_of(root)
    return {m: frozenset(_imports(m, p, known)) for m, p in known.items()}


def cycles(graph: Graph) -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan), sorted."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on: set[str] = set()
    found: list[list[str]] = []

    def strong(v: str) -> None:  # recursion depth: the longest import chain (small)
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in sorted(graph.get(v, ())):
            if w not in index:
                strong(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                found.append(sorted(comp))

    for v in sorted(graph):
        if v not in index:
            strong(v)
    return sorted(found)


def _chain(graph: Graph, comp: list[str]) -> Iterator[str]:
    for v in comp:
        for w in sorted(graph[v]):
            if w in comp:
                yield f"{v} -> {w}"


def test_uavfleet_has_no_import_cycle():
    graph = import_graph(Path(uavfleet.__file__).parent)
    assert len(graph) > 50 and sum(map(len, graph.values())) > 100  # the graph was read
    found = cycles(graph)
    assert not found, "\n".join(line for c in found for line in _chain(graph, c))


def test_the_check_finds_a_cycle_through_a_lazy_import(tmp_path: Path):
    pkg = tmp_path / "pkg"
    (pkg / "sub").mkdir(parents=True)
    (pkg / "__init__.py").write_text("from pkg.a import A\n")
    (pkg / "a.py").write_text("from pkg.sub import b\nA = 1\n")
    (pkg / "sub" / "__init__.py").write_text("")
    (pkg / "sub" / "b.py").write_text(
        "from typing import TYPE_CHECKING\n"
        "if TYPE_CHECKING:\n    from pkg import a as typed\n"
        "def f():\n    from .. import a\n    return a\n"
    )
    (pkg / "c.py").write_text("import pkg.a\n")
    graph = import_graph(pkg)
    assert graph["pkg.sub.b"] == {"pkg.a"}  # the relative import, not the typing one
    assert cycles(graph) == [["pkg.a", "pkg.sub.b"]]
    (pkg / "sub" / "b.py").write_text("if TYPE_CHECKING:\n    from pkg import a\n")
    assert cycles(import_graph(pkg)) == []


@pytest.mark.parametrize(
    ("graph", "want"),
    [
        ({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}, [["a", "b", "c"]]),
        ({"a": {"b"}, "b": set(), "c": {"d"}, "d": {"c"}}, [["c", "d"]]),
        ({"a": {"b"}, "b": {"c"}, "c": set()}, []),
    ],
)
def test_cycles_on_small_graphs(graph: dict[str, set[str]], want: list[list[str]]):
    assert cycles({k: frozenset(v) for k, v in graph.items()}) == want


SHELL = (
    "uavfleet.cli",
    "uavfleet.link",
    "uavfleet.web",
    "uavfleet.distributed",
    "uavfleet.campaign",
)
_BUILDERS = {
    "uavfleet.sim": {"Simulator", "simulate", "engine", "components"},
    "uavfleet.sim.engine": {"Simulator", "simulate"},
    "uavfleet.sim.components": None,  # any name: the shell asks the api for parts
}


def simulation_builders(source: str) -> list[str]:
    """Imports in ``source`` of what builds a simulation other than :mod:`uavfleet.api`."""
    out: list[str] = []
    for n in ast.walk(ast.parse(source)):
        if isinstance(n, ast.ImportFrom) and n.module in _BUILDERS:
            allowed = _BUILDERS[n.module]
            out += [f"{n.module}.{a.name}" for a in n.names if allowed is None or a.name in allowed]
        elif isinstance(n, ast.Import):
            out += [
                a.name
                for a in n.names
                if a.name in ("uavfleet.sim.engine", "uavfleet.sim.components")
            ]
    return sorted(out)


def test_the_api_is_the_only_way_the_shell_builds_a_simulation():
    root = Path(uavfleet.__file__).parent
    shell = {m: p for m, p in modules_of(root).items() if m.startswith(SHELL)}
    assert any(m.startswith("uavfleet.cli.") for m in shell)  # the shell was found
    found = {m: simulation_builders(p.read_text(encoding="utf-8")) for m, p in shell.items()}
    assert {m: b for m, b in found.items() if b} == {}


def test_the_shell_check_sees_a_hand_built_simulator():
    assert simulation_builders("from uavfleet.sim.engine import ObserverFn\n") == []
    assert simulation_builders(
        "def f():\n    from uavfleet.sim.engine import Simulator, ObserverFn\n"
        "from uavfleet.sim import components\nimport uavfleet.sim.components\n"
    ) == ["uavfleet.sim.components", "uavfleet.sim.components", "uavfleet.sim.engine.Simulator"]
