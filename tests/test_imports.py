"""The package's imports, read from its sources with ``ast`` (nothing is imported): no module
imports itself through others, and the benchmark and the sweeps stand side by side on
``tmdc_console.flights``, neither importing the other nor being imported by it.

An import inside a function runs later than the module's own, but a circle through it is a
circle all the same: one is allowed only where :data:`LAZY_CIRCLES` names it and says why."""

from __future__ import annotations

import ast
from collections.abc import Callable, Iterable
from pathlib import Path

PACKAGE = Path(__file__).resolve().parents[1] / "tmdc_console"

#: (importer, imported) -> why a circle may run through this in-function import. None today.
LAZY_CIRCLES: dict[tuple[str, str], str] = {}

#: circles between subpackages that stand today; a new one fails. None is left.
KNOWN_PACKAGE_CIRCLES: tuple[set[str], ...] = ()

#: subpackage -> subpackages it must never import (directly or through an in-function import)
BELOW = {
    "tmdc_console.flights": {"tmdc_console.bench", "tmdc_console.sweep"},
    "tmdc_console.bench": {"tmdc_console.sweep"},
    "tmdc_console.sweep": {"tmdc_console.bench"},
}


def modules() -> dict[str, tuple[Path, bool]]:
    """Dotted name -> (source file, is a package)."""
    out = {}
    for path in PACKAGE.rglob("*.py"):
        parts = list(path.relative_to(PACKAGE.parent).with_suffix("").parts)
        is_pkg = parts[-1] == "__init__"
        out[".".join(parts[:-1] if is_pkg else parts)] = (path, is_pkg)
    return out


def imports(mods: dict[str, tuple[Path, bool]]) -> dict[str, dict[str, set[str]]]:
    """importer -> imported -> {"eager", "lazy"}: the package's own modules only, imports under
    ``if TYPE_CHECKING:`` left out (they never run). ``from a import b`` is an import of the
    module ``a.b`` when there is one, else of ``a``."""
    graph: dict[str, dict[str, set[str]]] = {}
    for name, (path, is_pkg) in mods.items():
        pkg = name if is_pkg else name.rpartition(".")[0]
        edges = graph.setdefault(name, {})

        def add(target: str, how: str, name: str = name, edges: dict = edges) -> None:
            if target in mods and target != name:
                edges.setdefault(target, set()).add(how)

        def walk(node: ast.AST, how: str, pkg: str = pkg, add: Callable = add) -> None:
            for child in ast.iter_child_nodes(node):
                if isinstance(child, ast.If) and "TYPE_CHECKING" in ast.unparse(child.test):
                    for sub in child.orelse:
                        walk(ast.Module(body=[sub], type_ignores=[]), how)
                    continue
                if isinstance(child, ast.Import):
                    for alias in child.names:
                        add(alias.name, how)
                elif isinstance(child, ast.ImportFrom):
                    if child.level:
                        base = pkg.split(".")[: len(pkg.split(".")) - (child.level - 1)]
                        module = ".".join(base + ([child.module] if child.module else []))
                    else:
                        module = child.module or ""
                    for alias in child.names:
                        sub = f"{module}.{alias.name}"
                        add(sub if sub in mods else module, how)
                walk(child, "lazy" if isinstance(child, ast.FunctionDef | ast.AsyncFunctionDef | ast.Lambda) else how)

        walk(ast.parse(path.read_text(encoding="utf-8")), "eager")
    return graph


def circles(nodes: Iterable[str], successors: Callable[[str], Iterable[str]]) -> list[set[str]]:
    """The strongly connected components of more than one node (Tarjan, iterative)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    out: list[set[str]] = []
    for root in nodes:
        if root in index:
            continue
        work = [(root, iter(successors(root)))]
        index[root] = low[root] = len(index)
        stack.append(root)
        on_stack.add(root)
        while work:
            v, it = work[-1]
            w = next(it, None)
            if w is not None:
                if w not in index:
                    index[w] = low[w] = len(index)
                    stack.append(w)
                    on_stack.add(w)
                    work.append((w, iter(successors(w))))
                elif w in on_stack:
                    low[v] = min(low[v], index[w])
                continue
            work.pop()
            if work:
                low[work[-1][0]] = min(low[work[-1][0]], low[v])
            if low[v] == index[v]:
                comp = set()
                while True:
                    w = stack.pop()
                    on_stack.discard(w)
                    comp.add(w)
                    if w == v:
                        break
                if len(comp) > 1:
                    out.append(comp)
    return out


def subpackage(module: str) -> str:
    return ".".join(module.split(".")[:2])


def test_the_reader_sees_a_circle_and_lazy_imports():
    assert circles("abc", {"a": "b", "b": "c", "c": "a"}.get) == [{"a", "b", "c"}]
    assert circles("abcd", {"a": "b", "b": "c", "c": "", "d": "a"}.get) == []
    graph = imports(modules())
    # two the package has: a package's lazy export table is no import, an in-function import is one
    assert "lazy" in graph["tmdc_console.sweep.cli"]["tmdc_console.sweep.run"]
    assert graph["tmdc_console.flights.pool"]["tmdc_console.flights.batch"] == {"eager"}


def test_no_module_imports_itself_through_others():
    graph = imports(modules())
    for edge, why in LAZY_CIRCLES.items():
        assert why and graph[edge[0]].get(edge[1]) == {"lazy"}, f"{edge}: no such in-function import (drop it here)"
    found = circles(graph, lambda m: [t for t in graph[m] if (m, t) not in LAZY_CIRCLES])
    detail = [sorted(f"{a} -> {b} ({'/'.join(sorted(graph[a][b]))})" for a in c for b in graph[a] if b in c) for c in found]
    assert not found, f"import circles: {detail}"


def test_flights_bench_and_sweep_import_only_downwards():
    graph = imports(modules())
    wrong = sorted(
        f"{a} -> {b}" for a, targets in graph.items() for b in targets if subpackage(b) in BELOW.get(subpackage(a), set())
    )
    assert not wrong, wrong
    pkgs: dict[str, set[str]] = {}
    for a, targets in graph.items():
        pkgs.setdefault(subpackage(a), set()).update(subpackage(b) for b in targets if subpackage(b) != subpackage(a))
    new = [c for c in circles(pkgs, lambda p: pkgs.get(p, ())) if not any(c <= known for known in KNOWN_PACKAGE_CIRCLES)]
    assert not new, f"circles between subpackages: {new}"
