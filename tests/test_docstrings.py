"""Every public name of the package has a docstring, the API reference names every exported name, and no
docstring quotes a measured timing (those live in docs/validation.md).

Public: not underscore-prefixed, in a module that is not underscore-prefixed, under ``src/wingstore`` — every
function, class and method of a public class (nested classes included), read with ``ast`` (nothing imported,
so the check is fast and sees the files as written).  A failure lists every offender as ``path:line: name``,
one a line, so that a merge's new names can be fixed from the list.
"""

import ast
import functools
import re
from pathlib import Path

import wingstore as ws

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "src" / "wingstore"

#: public names known to lack a docstring, by qualified name (module-independent, so that a move keeps the
#: entry): the modules of another refactor of this round (``analysis/branches``, ``analysis/floquet``), not
#: edited here.  The list may only shrink: an entry that now has a docstring, or no longer exists, fails
#: ``test_the_pending_list_only_shrinks``.
PENDING: set = set()

#: a measured computing time in prose: "~0.5 ms", "takes 5 s", "1.0 s per point", "131 s in this process",
#: "6-10x faster", "measured ... 3 s" (a physical duration such as "10 s records" is none of these)
TIMING = re.compile(
    r"~\s*\d[\d.]*\s*(ms|µs|us|s)\b"
    r"|\b(takes?|took|taking)\s+(about\s+|~\s*)?\d[\d.]*\s*(ms|µs|s|seconds|minutes|min|h)\b"
    r"|\b\d[\d.–-]*\s*(ms|µs|s|seconds|minutes)\s+(on|per|in)\s+(\d+|two|one|this|a|each)\s+"
    r"(cores?|process(es)?|machine|laptop|workstation|CPUs?)\b"
    r"|\b\d[\d.–-]*\s*(×|x)\s+faster"
    r"|\b(ms|s) per (point|Newton|iteration|case|step|run)\b"
    r"|\bmeasured\b[^.]{0,60}\b\d[\d.]*\s*(ms|µs|s)\b", re.I)

#: modules of other refactors of this round whose docstrings still quote timings (path prefixes under
#: src/wingstore); may only shrink, like PENDING
PENDING_TIMINGS = ("analysis/branches", "analysis/floquet", "analysis/engine",
                   "structure/kirchhoff_love.py")


@functools.lru_cache(maxsize=1)
def _modules():
    """(path relative to src/wingstore, parsed tree) of every public module."""
    out = []
    for path in sorted(PACKAGE.rglob("*.py")):
        rel = path.relative_to(PACKAGE)
        if any(part.startswith("_") and part != "__init__.py" for part in rel.parts):
            continue
        out.append((rel, ast.parse(path.read_text(encoding="utf-8"), filename=str(path))))
    return tuple(out)


def _public_definitions():
    """(relative path, line, qualified name, has a docstring) of every public function, class and method."""
    out = []

    def walk(rel, body, prefix):
        for node in body:
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
                if node.name.startswith("_"):
                    continue
                out.append((rel, node.lineno, prefix + node.name, bool(ast.get_docstring(node))))
                if isinstance(node, ast.ClassDef):
                    walk(rel, node.body, f"{prefix}{node.name}.")

    for rel, tree in _modules():
        walk(rel, tree.body, "")
    return out


def test_every_public_name_has_a_docstring():
    missing = [f"src/wingstore/{rel}:{line}: {name}" for rel, line, name, doc in _public_definitions()
               if not doc and name not in PENDING]
    assert not missing, (f"{len(missing)} public names without a docstring (numpydoc; docs/conventions.md):\n"
                         + "\n".join(missing))


def test_the_pending_list_only_shrinks():
    defs = {name: doc for _, _, name, doc in _public_definitions()}
    stale = sorted(n for n in PENDING if n not in defs or defs[n])
    assert not stale, "remove from PENDING (documented now, or gone): " + ", ".join(stale)


def test_every_exported_name_is_in_the_api_reference():
    text = (ROOT / "docs" / "api.rst").read_text(encoding="utf-8")
    absent = [n for n in ws.__all__ if not re.search(rf"\bwingstore\.{re.escape(n)}\b", text)]
    assert not absent, "names of wingstore.__all__ missing from docs/api.rst: " + ", ".join(absent)


def _timings():
    hits = []
    for rel, tree in _modules():
        for node in ast.walk(tree):
            if isinstance(node, (ast.Module, ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
                doc = ast.get_docstring(node) or ""
                for m in TIMING.finditer(doc):
                    where = f"src/wingstore/{rel}:{getattr(node, 'lineno', 1)}: {getattr(node, 'name', '<module>')}"
                    hits.append((str(rel), f"{where}: ...{doc[max(0, m.start() - 30):m.end() + 10]!r}"))
    return hits


def test_no_docstring_quotes_a_measured_timing():
    hits = [h for rel, h in _timings() if not rel.startswith(PENDING_TIMINGS)]
    assert not hits, "measured timings belong in docs/validation.md, not in docstrings:\n" + "\n".join(hits)


def test_the_timing_pattern_catches_timings_and_spares_durations():
    """The guard itself: it finds the phrasings the package used to have and none of its physical durations."""
    for s in ("finding the libraries takes ~0.5 ms", "Hill's method 1.0 s per point at H = 15",
              "the six took 131 s in this process", "6–10× faster", "tangent 0.5–0.8 s, factorisation 0.4 s per "
              "iteration", "measured: the build needs 12 s"):
        assert TIMING.search(s), s
    for s in ("10 s records", "an e-folding time of 20 s", "within 0.25 s of Ctrl-C", "duration = 10.0 s",
              "σ > 0.05 s⁻¹", "reached within 10 s"):
        assert not TIMING.search(s), s


def test_the_timing_pending_list_only_shrinks():
    with_timings = {rel for rel, _ in _timings()}
    stale = [p for p in PENDING_TIMINGS if not any(r.startswith(p) for r in with_timings)]
    assert not stale, "remove from PENDING_TIMINGS (no timing left there): " + ", ".join(stale)
