"""The project's import graph and its cycles: ``python -m planners.tools.import_graph [ROOT]``.

Reads the sources of ``mm_fac`` and ``planners`` below ``ROOT`` (default: this checkout) as
text, without importing them, and prints every import cycle: the strongly connected
components of the graph "module -> every project module it imports", imports inside
functions included (a function-level import hides a cycle from Python, not from this graph),
``from package import name`` counting as an import of the package's ``__init__`` unless
``name`` is a module. ``tests/test_layout.py`` asserts there is none and that every import goes
down the layers.
"""

from __future__ import annotations

import ast
import pathlib
import sys
from collections.abc import Iterable, Mapping, Sequence

from planners.cli.options import Parser

__all__ = ["PACKAGES", "cycles", "import_graph", "imports", "main", "module_paths"]

PACKAGES = ("mm_fac", "planners")
"""The packages whose modules make the graph."""


def module_paths(root: pathlib.Path, packages: Sequence[str] = PACKAGES
                 ) -> dict[str, pathlib.Path]:
    """``{dotted module name: source path}`` of every ``.py`` file of ``packages``."""
    found = {}
    for top in packages:
        for path in sorted((root / top).rglob("*.py")):
            parts = path.relative_to(root).with_suffix("").parts
            found[".".join(parts[:-1] if parts[-1] == "__init__" else parts)] = path
    return found


def imports(module: str, tree: ast.AST, modules: Mapping[str, pathlib.Path]) -> set[str]:
    """The project modules ``module`` (its syntax ``tree``) names in an import, at any depth."""
    is_package = modules.get(module, pathlib.Path()).name == "__init__.py"
    package = module if is_package else module.rpartition(".")[0]
    found = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found |= {a.name for a in node.names if a.name in modules}
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                parts = package.split(".")
                parts = parts[:len(parts) - node.level + 1]
                base = ".".join(parts + ([base] if base else []))
            for alias in node.names:
                if f"{base}.{alias.name}" in modules:
                    found.add(f"{base}.{alias.name}")  # a module: `from package import module`
                elif base in modules:
                    found.add(base)
    found.discard(module)
    return found


def import_graph(modules: Mapping[str, pathlib.Path]) -> dict[str, set[str]]:
    """``{module: the project modules it imports}`` of ``modules`` (:func:`module_paths`)."""
    return {m: imports(m, ast.parse(p.read_text(), filename=str(p)), modules)
            for m, p in modules.items()}


def cycles(graph: Mapping[str, Iterable[str]]) -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan), each sorted."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    on_stack: set[str] = set()
    stack: list[str] = []
    found: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in graph.get(v, ()):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                found.append(sorted(component))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return found


def main(argv: Sequence[str] | None = None) -> int:
    """Print the cycles of the checkout ``ROOT``; exit code 1 if there is one."""
    parser = Parser(prog="python -m planners.tools.import_graph",
                    description=__doc__.splitlines()[0])
    parser.add_argument("root", nargs="?", default=str(pathlib.Path(__file__).parents[2]),
                        metavar="ROOT", help="a checkout of the project (default: this one)")
    args = parser.parse_args(argv)
    modules = module_paths(pathlib.Path(args.root))
    found = cycles(import_graph(modules))
    print(f"{len(modules)} modules, {len(found)} import cycle(s)")
    for component in found:
        print("  " + " <-> ".join(component))
    return 1 if found else 0


if __name__ == "__main__":
    sys.exit(main())
