"""The library owns the logic, the callers only format; the study points are written once; the renamed names keep
their old spelling for one release.  Everything here is checked without building a model (a few seconds)."""

import ast
import dataclasses
from pathlib import Path

import pytest

import wingstore as ws
from wingstore import paper
from wingstore.casefile import CaseFileError, loads_study
from wingstore.config import ConfigError, InitialCondition, Integrator, ModelConfig, Planform, Study, Sweep

ROOT = Path(__file__).resolve().parents[1]
PKG = ROOT / "src" / "wingstore"


def _imports(path: Path, top_level_only: bool):
    """(module, name, the function it sits in or None) of every ``from . import`` / ``import`` in ``path``."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    out = []

    def visit(nodes, func):
        for node in nodes:
            if isinstance(node, ast.ImportFrom):
                out.append(("." * node.level + (node.module or ""), [a.name for a in node.names], func))
            elif isinstance(node, ast.Import):
                out.append((None, [a.name for a in node.names], func))
            elif isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)) and not top_level_only:
                visit(node.body, node.name)
            elif hasattr(node, "body") and not isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
                visit(node.body, func)

    visit(tree.body, None)
    return out


def test_paper_imports_nothing_from_config():
    """paper.py is plain data: no import of the package, at module level or inside a function (the deprecated
    ``initial_condition`` and ``INITIAL_CONDITIONS`` are set on it by ``wingstore.config.compat``)."""
    imports = _imports(PKG / "paper.py", top_level_only=False)
    top = [mod for mod, _, func in imports if func is None and mod != "__future__"]
    assert not top, f"module-level imports in paper.py: {top}"
    inside = [(mod, func) for mod, _, func in imports if func is not None]
    assert not inside, f"imports inside functions of paper.py: {inside}"


def test_the_sweep_defaults_are_the_papers_study_points():
    sw = Sweep()
    assert sw.store_spans == paper.STORE_SPANS and sw.gap_ratios == paper.GAPS
    assert sw.speed_ratios == paper.SPEED_RATIOS and sw.duration == paper.RECORD_LENGTH_S
    # the paper's speed grid, written independently: 30 points, 0.5 to 1.5 U/Uf, evenly spaced (Figs. 5, 8-10)
    assert len(paper.SPEED_RATIOS) == 30 and paper.SPEED_RATIOS[0] == 0.5 and paper.SPEED_RATIOS[-1] == 1.5
    assert max(abs(b - a - 1 / 29) for a, b in zip(paper.SPEED_RATIOS, paper.SPEED_RATIOS[1:])) < 1e-6
    assert sw.initial_conditions == (1, 2, 3)
    assert ModelConfig().store.span_fraction == paper.STORE_SPANS[0]


def test_the_papers_initial_conditions_are_built_by_config():
    ic2 = InitialCondition.paper(2)
    assert (ic2.beta_deg, ic2.tip_over_h, ic2.name) == (0.5, 0.0, "IC2")  # section IV.B.3: beta(0) = 0.5 deg
    assert InitialCondition.paper(1).tip_over_h == 0.001
    with pytest.warns(DeprecationWarning, match=r"InitialCondition\.paper\(n\)"):
        assert paper.initial_condition(3) == InitialCondition.paper(3)  # the deprecated shim
    with pytest.warns(DeprecationWarning, match=r"INITIAL_CONDITIONS is deprecated"):
        assert paper.INITIAL_CONDITIONS[1] == InitialCondition.paper(1)
    for bad in (0, 4, True, "1"):
        with pytest.raises(ConfigError, match=r"^ic: "):
            InitialCondition.paper(bad)


def test_the_cli_is_a_thin_caller():
    """cli.py reaches the numerics only through the system object (and one exception type for its message)."""
    text = (PKG / "cli.py").read_text(encoding="utf-8")
    # 16 commands, most of each its click options: under the package's module limit of ~600 lines
    assert len(text.splitlines()) < 600
    allowed_deep = {("..analysis.branches", "ContinuationError"), (".analysis.branches", "ContinuationError")}
    for mod, names, _ in _imports(PKG / "cli.py", top_level_only=False):
        if mod is None:
            continue
        for stage in (".analysis", ".model", ".structure", ".aero", ".coupling", ".nonlinear", ".forcelaws"):
            if mod.startswith(stage):
                assert all((mod, n) in allowed_deep for n in names), (mod, names)


def test_no_sweep_module_over_600_lines():
    for path in (PKG / "sweep").glob("*.py"):
        assert len(path.read_text(encoding="utf-8").splitlines()) <= 600, path


def test_the_clamp_length_uses_the_cases_planform():
    paper_pf = Planform()
    p = paper_pf.with_clamp_length(0.2)
    assert p.clamp_start == pytest.approx(0.1905 - 0.1) and p.clamp_end == pytest.approx(0.1905 + 0.1)
    with pytest.raises(ConfigError, match=r"^clamp_length: .*\(0, 0\.381\]"):
        paper_pf.with_clamp_length(0.5)
    # a larger wing: a clamp longer than the paper's whole root chord fits, centred on its own clamp
    big = Planform(root_chord=0.8, clamp_start=0.2, clamp_end=0.6)
    q = big.with_clamp_length(0.6)
    assert (q.clamp_start, q.clamp_end) == pytest.approx((0.1, 0.7))
    with pytest.raises(ConfigError, match=r"^clamp_length: "):
        big.with_clamp_length(0.81)
    for bad in (0.0, -0.1, float("nan"), "0.2", True):
        with pytest.raises(ConfigError, match=r"^clamp_length: "):
            paper_pf.with_clamp_length(bad)


def test_the_python_api_refuses_bad_input_before_any_work(monkeypatch):
    wing = ws.WingStore.preset("paper", store_span=0.68)

    def no_work(self):
        raise AssertionError("the model was built before the input was checked")

    monkeypatch.setattr(type(wing), "flutter", no_work)
    for kwargs, name in (({"speed_ratio": 11.0}, "speed_ratio"), ({"speed_ratio": [1.0, "x"]}, "speed_ratio"),
                         ({"speed_ratio": 1.0, "gap_ratio": -1.0}, "gap_ratio"), ({"speed_ratio": 1.0, "ic": 4}, "ic"),
                         ({"speed": 200.0}, "speed"), ({"speed": 20.0, "speed_ratio": 1.0}, "speed")):
        with pytest.raises(ConfigError, match=rf"^{name}: "):
            wing.cases(**kwargs)
    with pytest.raises(ConfigError, match=r"^stability_every: "):
        wing.branches(stability_every=-1)


def test_study_config_and_its_deprecated_spelling():
    cfg = ModelConfig(store=None)
    assert Study(model=cfg) == Study(config=cfg) and Study(config=cfg).model is cfg
    assert dataclasses.replace(Study(), model=cfg).config is cfg
    assert [f.name for f in dataclasses.fields(Study)] == ["config", "integrator", "sweep"]


def test_the_sweep_digest_did_not_change_with_the_rename():
    """A sweep directory written before the rename resumes: the digest is of the same record, built here by hand
    the way it was built before (``dataclasses.asdict`` of a Study whose first field was ``model``)."""
    from wingstore import __version__
    from wingstore.sweep import _digest, study_digest

    st = Study(config=ModelConfig(store=None), sweep=Sweep(store_spans=(0.5,), speeds=(20.0,)))
    before = {"model": dataclasses.asdict(st.config), "integrator": dataclasses.asdict(st.integrator),
              "sweep": dataclasses.asdict(st.sweep)}
    assert study_digest(st) == _digest(__version__, before)


def test_plate_law_tol_and_its_deprecated_spellings():
    assert Integrator(plate_law_tol=2e-4).cubic_tol == 2e-4
    st = loads_study("[integrator]\ncubic_tol = 3e-4\n")
    assert st.integrator.plate_law_tol == 3e-4
    with pytest.raises(CaseFileError, match=r"<case>:2: integrator\.cubic_tol: the deprecated name"):
        loads_study("[integrator]\ncubic_tol = 3e-4\nplate_law_tol = 1e-4\n")
    with pytest.raises(CaseFileError, match=r"plate_law_tol"):
        loads_study("[integrator]\nplate_law_tol = 2.0\n")


def test_the_json_keeps_the_old_frequency_key_beside_the_new():
    from wingstore.results import DEPRECATED_KEYS, _with_aliases

    assert DEPRECATED_KEYS == {"lco_frequency_hz": "frequency_hz"}
    assert _with_aliases({"frequency_hz": 9.2, "x": 1}) == {"frequency_hz": 9.2, "x": 1, "lco_frequency_hz": 9.2}
    from wingstore.sweep import RESULT_COLUMNS

    assert "frequency_hz" in RESULT_COLUMNS and "lco_frequency_hz" not in RESULT_COLUMNS
