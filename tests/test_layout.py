"""The package's layout: no import cycle among its modules, no module over the size a reader can hold.

Both checks read the source with ``ast`` (nothing is imported), so they take well under a second.  Every
import counts, also one inside a function: a lazy import hides a cycle from the interpreter, not from a reader.
"""

import ast
from pathlib import Path

PACKAGE = Path(__file__).resolve().parents[1] / "src" / "wingstore"

#: most lines of one module: ~600 lines is what a reader takes in as one piece; 650 leaves room for a docstring
MAX_LINES = 650

#: modules still over MAX_LINES, each split by its own piece of work (remove a line when its module is split)
LONG_MODULES = set()

#: import cycles still present (sorted module names of one strongly connected set), each owned elsewhere
KNOWN_CYCLES: set = set()


def _modules(root: Path) -> dict:
    """Dotted name -> (path, whether it is a package's ``__init__``) of every module under ``root``."""
    out = {}
    for p in sorted(root.rglob("*.py")):
        parts = list(p.relative_to(root.parent).with_suffix("").parts)
        init = parts[-1] == "__init__"
        out[".".join(parts[:-1] if init else parts)] = (p, init)
    return out


def import_graph(root: Path = PACKAGE) -> dict:
    """Module -> the package modules it imports (anywhere in its source).

    ``import a.b.c`` and ``from a.b import c`` also import the packages ``a`` and ``a.b``; a module's own parent
    packages are left out (they are always imported before it, so they close no cycle).
    """
    mods = _modules(root)
    top = root.name
    graph = {m: set() for m in mods}
    for m, (path, init) in mods.items():
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.Import):
                targets = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                if node.level:
                    base = m.split(".") if init else m.split(".")[:-1]
                    base = base[: len(base) - (node.level - 1)]
                    name = ".".join(base + ([node.module] if node.module else []))
                else:
                    name = node.module
                targets = [name] + [f"{name}.{a.name}" for a in node.names]
            else:
                continue
            for t in targets:
                parts = t.split(".")
                if parts[0] != top:
                    continue
                for i in range(2, len(parts) + 1):
                    q = ".".join(parts[:i])
                    if q in mods and q != m and not m.startswith(q + "."):
                        graph[m].add(q)
    return graph


def cycles(graph: dict) -> list:
    """The strongly connected sets of more than one module (Tarjan's algorithm), each as a sorted tuple."""
    index, low, stack, on, out = {}, {}, [], set(), []

    def visit(v):
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in sorted(graph[v]):
            if w not in index:
                visit(w)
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
                out.append(tuple(sorted(comp)))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return out


def test_the_cycle_finder_finds_a_cycle_and_a_lazy_one(tmp_path):
    """The checker itself, on a made-up package: a → b → a through a function-level import is a cycle, a
    package's ``__init__`` importing its own submodule is not, and a submodule importing its sibling through
    the package is an edge to the sibling only."""
    pkg = tmp_path / "pkg"
    (pkg / "sub").mkdir(parents=True)
    (pkg / "__init__.py").write_text("")
    (pkg / "a.py").write_text("from .b import f\n")
    (pkg / "b.py").write_text("def f():\n    from . import a\n")
    (pkg / "c.py").write_text("import pkg.sub.y\n")
    (pkg / "sub" / "__init__.py").write_text("from .x import g\nfrom .y import h\n")
    (pkg / "sub" / "x.py").write_text("from .y import h\n")
    (pkg / "sub" / "y.py").write_text("h = 1\n")
    g = import_graph(pkg)
    assert cycles(g) == [("pkg.a", "pkg.b")]
    assert g["pkg.sub.x"] == {"pkg.sub.y"}
    assert g["pkg.c"] == {"pkg.sub", "pkg.sub.y"}


def test_no_import_cycle():
    """No two modules of the package import each other, directly or through others (the known cycles, owned
    elsewhere, excepted; a known cycle that is gone must leave the list)."""
    found = set(cycles(import_graph()))
    assert not found - KNOWN_CYCLES, f"import cycles: {sorted(found - KNOWN_CYCLES)}"
    assert not KNOWN_CYCLES - found, f"no longer cycles, remove from KNOWN_CYCLES: {sorted(KNOWN_CYCLES - found)}"


def test_no_module_over_the_limit():
    """Every module has at most MAX_LINES lines (the listed long modules excepted; one that got short enough must
    leave the list)."""
    lengths = {p.relative_to(PACKAGE).as_posix(): len(p.read_text(encoding="utf-8").splitlines())
               for p in PACKAGE.rglob("*.py")}
    long = {name for name, n in lengths.items() if n > MAX_LINES}
    assert not long - LONG_MODULES, {name: lengths[name] for name in sorted(long - LONG_MODULES)}
    assert not LONG_MODULES - long, f"now short enough, remove from LONG_MODULES: {sorted(LONG_MODULES - long)}"
