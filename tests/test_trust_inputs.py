"""Every key honoured or refused, by every command; provenance that is what ran; branches under the same limits.

One function (``wingstore.casefile.resolve_inputs``) turns a case file plus the command line into what a command
runs.  The tests below check, for every command and every key, that a key the command uses reaches the run's
objects and a key it cannot use is refused with ``file:line: table.key``; that the saved NetCDF records the
effective configuration (after the command line's overrides) and every field of the JSON output; that
``branches`` refuses what every other command refuses; and that case-file errors keep their line numbers
(dotted keys, inline tables, a UTF-8 byte-order mark).

The command-line runs use a tiny model (8-division mesh, 4 plate modes, km = 6) and records of a fraction of a
second: they check plumbing, not physics, and run in the test process (no interpreter start-up per run).
"""

import json
import math

import numpy as np
import pytest
import xarray as xr

from wingstore.casefile import CaseFileError, loads_study, read_study, resolve_inputs, used_keys
from wingstore.config import InitialCondition, Integrator, ModelConfig, Sweep


def run_cli(*args, capsys=None):
    """The command line in this process: (exit status, stdout, stderr)."""
    from wingstore.cli import main

    code = 0
    try:
        main([str(a) for a in args])
    except SystemExit as exc:
        code = exc.code if isinstance(exc.code, int) else 1
    out, err = capsys.readouterr()
    return code, out, err


def one_line_error(code, err, *names):
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert code == 2, (code, err[-2000:])
    assert len(lines) == 1 and "Traceback" not in err, err[-2000:]
    for n in names:
        assert n in lines[0], (n, lines[0])
    return lines[0]


# ---------------------------------------------------------------------------------------------------------------
# every key, every command

#: every key of a case file with a value that differs from the preset's (model "converged": so that the paper's
#: modal condensation and its mxy are non-default); the axes of [sweep] have one value each, so that the single-run
#: commands can take them (the speed-ratio and beta0 variants follow)
FULL = {
    "planform": {"root_chord": 0.4, "clamp_start": 0.08, "clamp_end": 0.3},
    "plate": {"thickness": 1.5e-3, "youngs_modulus": 3.1e9, "poisson": 0.31, "density": 1200.0,
              "mesh_divisions": 8, "n_modes": 4, "condensation": "modal", "in_plane_modes": 50},
    "store": {"span_fraction": 0.3, "e1": 0.12, "e2": 0.11, "mass_store": 0.034, "mass_aft": 0.006,
              "pitch_inertia": 0.42e-4, "spring": 36.0, "body_integrals": "geometric", "tube_diameter": 0.016,
              "tube_length": 0.14, "nose_length": 0.026},
    "freeplay": {"gap_ratio": 0.7, "law": "literal"},
    "lattice": {"km": 6, "wake_rows": 10, "alpha": 0.95, "pressure_point": "vortex"},
    "rom": {"n_modes": 5, "correction": "static"},
    "air": {"density": 1.2},
    "damping": {"plate_ratio": 0.01, "store_ratio": 0.02},
    "integrator": {"plate_nonlinearity": False, "corrections": 3, "newton_tol": 1e-7, "newton_iterations": 25,
                   "newton_residual": 1e-11, "plate_law_tol": 2e-4, "record_every": 2, "max_tip_over_h": 50.0,
                   "max_beta_deg": 40.0},
    "sweep": {"store_spans": [0.3], "gap_ratios": [0.7], "speeds": [21.0], "initial_conditions": [2],
              "duration": 0.5, "transient": 0.4, "batch_size": 7},
}
#: the keys FULL cannot hold together with the rest (two speeds, two initial conditions, a theory that needs the
#: exact condensation): each is tried alone
ALONE = {("sweep", "speed_ratios"): [0.9], ("sweep", "beta0_deg"): [1.5], ("plate", "theory"): "large-deflection"}
COMMANDS = ("modes", "aero", "flutter", "simulate", "branches", "basins", "sweep")
FLAGS = {"modes": {}, "modes --backbone": {"backbone": True}, "flutter --full": {"full_lattice": True}}


def _toml(value) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return json.dumps(value)
    if isinstance(value, list):
        return "[" + ", ".join(_toml(v) for v in value) + "]"
    return repr(value)


def _text(tables: dict, head: str = 'model = "converged"\n') -> str:
    out = head
    for t, kv in tables.items():
        out += f"\n[{t}]\n" + "".join(f"{k} = {_toml(v)}\n" for k, v in kv.items())
    return out


def _effective(inputs, table, key):
    """The value a run uses for ``table.key``."""
    st = inputs.study
    if table in ("integrator", "sweep"):
        return getattr(getattr(st, table), key)
    return getattr(getattr(st.model, table), key)


def _same(a, b) -> bool:
    if isinstance(b, list):
        return tuple(a) == tuple(b)
    return a == b


def _alone_text(table, key, value):
    extra = {("sweep", "beta0_deg"): "initial_conditions = []\n",
             ("plate", "theory"): 'condensation = "exact"\n'}.get((table, key), "")
    head = "" if (table, key) == ("plate", "theory") else 'model = "converged"\n'
    return f"{head}\n[{table}]\n{extra}{key} = {_toml(value)}\n"


@pytest.mark.parametrize("label", [*COMMANDS, "modes --backbone", "flutter --full"])
def test_every_key_is_honoured_or_refused(label):
    """Each key the command uses reaches the run's objects with the file's value; each key it cannot use, alone
    in a file, is refused in one line naming the file, the line and the key."""
    command = label.split()[0]
    flags = FLAGS.get(label, {})
    used = used_keys(command, **flags)
    full_used = {t: {k: v for k, v in kv.items() if k in used.get(t, ())} for t, kv in FULL.items()}
    full_used = {t: kv for t, kv in full_used.items() if kv}
    inputs = resolve_inputs(command, text=_text(full_used), name="c.toml", **flags)
    for t, kv in full_used.items():
        for k, v in kv.items():
            assert _same(_effective(inputs, t, k), v), (label, t, k, _effective(inputs, t, k), v)
    if "store" in full_used:
        assert inputs.store_spans == (0.3,)
    if command in ("simulate", "basins"):
        assert inputs.speed == 21.0 and inputs.duration == 0.5 and inputs.gap_ratio == 0.7
    if command == "simulate":
        assert inputs.ic == InitialCondition.paper(2)
    # the keys FULL cannot hold together
    for (t, k), v in ALONE.items():
        text = _alone_text(t, k, v)
        if k in used.get(t, ()):
            opts = {"speed": 20.0} if command == "simulate" and k != "speed_ratios" else {}
            got = resolve_inputs(command, text=text, name="c.toml", options=opts, **flags)
            assert _same(_effective(got, t, k), v), (label, t, k)
            if k == "speed_ratios" and command == "simulate":
                assert got.speed_ratio == 0.9 and got.speed is None
            if k == "beta0_deg" and command == "simulate":
                assert got.ic.beta_deg == 1.5 and got.ic.tip_over_h == 0.0
        else:
            with pytest.raises(CaseFileError) as exc:
                resolve_inputs(command, text=text, name="c.toml", **flags)
            # the first key of the file the command does not use (a companion key may come first)
            line, key = next((n, ln.split(" = ")[0]) for n, ln in enumerate(text.splitlines(), 1)
                             if " = " in ln and not ln.startswith("model")
                             and ln.split(" = ")[0] not in used.get(t, ()))
            assert str(exc.value).startswith(f"c.toml:{line}: {t}.{key}: "), str(exc.value)
    # every other key the command does not use
    for t, kv in FULL.items():
        for k, v in kv.items():
            if k in used.get(t, ()):
                continue
            with pytest.raises(CaseFileError) as exc:
                resolve_inputs(command, text=f'model = "converged"\n[{t}]\n{k} = {_toml(v)}\n', name="c.toml",
                               **flags)
            msg = str(exc.value)
            assert msg.startswith(f"c.toml:3: {t}.{k}: ") and f"wingstore {command}" in msg and "\n" not in msg, msg


def test_the_printed_case_file_runs_with_every_command():
    """``config --print`` writes every key at its default: a key equal to the preset's changes nothing and is
    never refused."""
    from wingstore.casefile import dumps_study
    from wingstore.config import Study

    text = dumps_study(Study())
    for command in COMMANDS:
        inputs = resolve_inputs(command, text=text, name="p.toml", options={"speed": 20.0})
        assert inputs.study.model == ModelConfig() or command in ("basins", "branches", "simulate")


def test_single_run_commands_refuse_a_sweep_axis_of_several_values():
    text = "[sweep]\nstore_spans = [0.29, 0.68]\n"
    for command in ("modes", "simulate", "branches", "basins"):
        with pytest.raises(CaseFileError, match=r"^c.toml:2: sweep.store_spans: .*one store location"):
            resolve_inputs(command, text=text, name="c.toml")
    # the command line overrides the file's axis
    got = resolve_inputs("simulate", text=text, name="c.toml", options={"store_span": [0.42], "speed": 20.0})
    assert got.store_spans == (0.42,)
    # flutter runs them all, the sweep too
    assert resolve_inputs("flutter", text=text, name="c.toml").store_spans == (0.29, 0.68)
    with pytest.raises(CaseFileError, match=r"^c.toml:4: sweep.gap_ratios: conflicts with freeplay.gap_ratio"):
        resolve_inputs("sweep", text="[freeplay]\ngap_ratio = 0.5\n[sweep]\ngap_ratios = [1.0, 2.0]\n", name="c.toml")


def test_sweep_of_a_file_that_sets_only_the_store_span():
    """[store] span_fraction is the sweep's store location when [sweep] store_spans is not set (as [freeplay]
    gap_ratio is its gap)."""
    st = loads_study("[store]\nspan_fraction = 0.42\n")
    assert st.sweep.store_spans == (0.42,)
    st = loads_study("[store]\nspan_fraction = 0.42\n[sweep]\nstore_spans = [0.42, 0.55]\n")
    assert st.sweep.store_spans == (0.42, 0.55)


def test_precedence_preset_command_default_file_command_line():
    """basins and branches keep their own defaults (y_s/c = 0.68; basins d = 0.5 at 26 m/s, every 2nd step kept)
    where the file sets nothing; the file's keys beat them; the command line beats the file."""
    b = resolve_inputs("basins")
    assert b.store_spans == (0.68,) and b.gap_ratio == 0.5 and b.speed == 26.0 and b.integrator.record_every == 2
    f = resolve_inputs("basins", text="[store]\nspan_fraction = 0.42\n[freeplay]\ngap_ratio = 1.0\n"
                                      "[sweep]\nspeeds = [20.0]\nduration = 3.0\n[integrator]\nrecord_every = 1\n")
    assert f.store_spans == (0.42,) and f.gap_ratio == 1.0 and f.speed == 20.0 and f.duration == 3.0
    assert f.integrator.record_every == 1
    c = resolve_inputs("basins", text="[store]\nspan_fraction = 0.42\n", options={"store_span": [0.55],
                                                                                  "gap_ratio": 0.25})
    assert c.store_spans == (0.55,) and c.gap_ratio == 0.25 and c.study.model.store.span_fraction == 0.55


# ---------------------------------------------------------------------------------------------------------------
# the command line on a tiny model

TINY = ("[plate]\nmesh_divisions = 8\nn_modes = 4\n[lattice]\nkm = 6\nwake_rows = 10\n[rom]\nn_modes = 5\n"
        "[store]\nspan_fraction = 0.42\n[freeplay]\ngap_ratio = 1.0\n")


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    path = tmp_path_factory.mktemp("tiny") / "tiny.toml"
    path.write_text(TINY + "[sweep]\nduration = 10.0\nspeeds = [30.0]\ninitial_conditions = [2]\n")
    return path


def test_simulate_save_is_what_ran_and_holds_every_json_field(tiny, tmp_path, capsys):
    """simulate --case f --gap 2 --duration 0.7 --save x.nc: the saved case file is the effective one (gap 2,
    0.7 s, the file's speed and initial condition), every JSON field is in the NetCDF, and the saved case file
    run again gives the same result."""
    nc = tmp_path / "x.nc"
    code, out, err = run_cli("simulate", "--case", tiny, "--gap", "2", "--duration", "0.7", "--save", nc, "--json",
                             "--quiet", capsys=capsys)
    assert code == 0, err
    res = json.loads(out)
    assert res["gap_ratio"] == 2.0 and res["duration_s"] == 0.7 and res["speed_m_s"] == 30.0 and res["ic"] == "IC2"
    assert res["store_span"] == 0.42
    with xr.open_dataset(nc) as ds:
        attrs = dict(ds.attrs)
    st = loads_study(attrs["case_file"])
    assert st.model.freeplay.gap_ratio == 2.0 and st.sweep.duration == 0.7 and st.sweep.gap_ratios == (2.0,)
    assert st.sweep.speeds == (30.0,) and st.sweep.initial_conditions == (2,) and st.model.plate.n_modes == 4
    assert attrs["input_case_file"] == tiny.read_text()
    assert json.loads(attrs["result_json"]) == res
    for k, v in res.items():  # every scalar field, also as its own attribute
        if isinstance(v, (str, int, float)) and not isinstance(v, bool):
            assert attrs[k] == v or (isinstance(v, float) and math.isclose(attrs[k], v, rel_tol=1e-15)), k
        elif v is None:
            assert attrs[k] == "null", k
    for key in ("classification", "validity", "lyapunov_exponent_per_s", "lyapunov_error_per_s", "status"):
        assert key in attrs
    again = tmp_path / "again.toml"
    again.write_text(attrs["case_file"])
    code, out2, err = run_cli("simulate", "--case", again, "--json", "--quiet", capsys=capsys)
    assert code == 0, err
    assert json.loads(out2) == {k: v for k, v in res.items() if k != "saved"}


def test_basins_take_the_case_file(tiny, tmp_path, capsys):
    """basins --case: the file's store span, gap, speed, duration and [integrator] (a bound of 1e-6 h stops every
    run: all diverged); the saved map records the effective case file and every JSON field."""
    path = tmp_path / "b.toml"
    path.write_text(TINY + "[sweep]\nduration = 0.3\nspeeds = [30.0]\n[integrator]\nmax_tip_over_h = 1e-6\n")
    nc = tmp_path / "m.nc"
    code, out, err = run_cli("basins", "--case", path, "--grid", "2", "--json", "--quiet", "--save", nc,
                             capsys=capsys)
    assert code == 0, err
    res = json.loads(out)
    assert res["store_span"] == 0.42 and res["gap_ratio"] == 1.0 and res["speed_m_s"] == 30.0
    assert [a["kind"] for a in res["attractors"]] == ["diverged"] and res["attractors"][0]["count"] == 4
    with xr.open_dataset(nc) as ds:
        assert ds.attrs["duration_s"] == 0.3 and ds.attrs["store_span"] == 0.42
        st = loads_study(ds.attrs["case_file"])
        assert json.loads(ds.attrs["result_json"]) == res
    assert st.integrator.max_tip_over_h == 1e-6 and st.sweep.duration == 0.3 and st.model.freeplay.gap_ratio == 1.0


def test_branches_take_the_case_file_and_stay_in_the_speed_range(tmp_path, capsys):
    """branches --case: the file's store span, gap and [integrator] plate_nonlinearity (recorded by the branch
    problem itself) and max_tip_over_h (the linear plate's branch, the neutral oscillation at Uf of any amplitude,
    stops at the first point beyond 0.5 h); every point lies in --speed-range and carries a validity flag."""
    path = tmp_path / "br.toml"
    path.write_text("[store]\nspan_fraction = 0.42\n[integrator]\nplate_nonlinearity = false\nmax_tip_over_h = 0.5\n")
    nc = tmp_path / "b.nc"
    code, out, err = run_cli("branches", "--case", path, "--speed-range", "20", "23", "--harmonics", "2",
                             "--stability-every", "0", "--json", "--save", nc, capsys=capsys)
    assert code == 0, err
    res = json.loads(out)
    assert res["store_span"] == 0.42 and res["gap_ratio"] == 0.0
    with xr.open_dataset(nc) as ds:
        assert ds.attrs["plate_nonlinearity"] == 0 and ds.attrs["store_span"] == 0.42
        assert loads_study(ds.attrs["case_file"]).integrator.plate_nonlinearity is False
        assert json.loads(ds.attrs["result_json"]) == res
    for b in res["branches"]:
        assert all(20.0 <= u <= 23.0 for u in b["speed_m_s"]), b["speed_m_s"]
        assert len(b["validity"]) == len(b["speed_m_s"])
        w = b["w_tip_rms_over_h"]
        assert b["stop_reason"] == "max_amplitude" and max(w[:-1]) <= 0.5 < w[-1]


def test_branch_points_in_range_exactly_and_flagged(model_068):
    """The speed range is honoured exactly: a range below the onset gives no point (the branch of the von Karman
    plate is supercritical: it is born at Uf = 25.66 m/s and goes up), a range that starts above the onset gives
    points inside it only; every point is judged by the rule of a time march (``wingstore.analysis.lco.validity``),
    and the points of the linear plate's branch (the neutral oscillation at Uf, of any amplitude) beyond the
    slender-body pitch range are flagged."""
    from wingstore.analysis.branches import lco_branches
    from wingstore.analysis.lco import MAX_STORE_PITCH_DEG, validity

    below = lco_branches(model_068, 0.0, (20.0, 24.0), harmonics=2, stability=False)
    assert int(below["n_points"].sum()) == 0 and below["onset_speed_m_s"] > 25.6
    above = lco_branches(model_068, 0.0, (25.8, 26.5), harmonics=2, stability=False, max_points=15)
    n = int(above["n_points"][0])
    u = above["speed_m_s"].values[0, :n]
    assert n > 0 and u.min() >= 25.8 and u.max() <= 26.5
    linear = lco_branches(model_068, 0.0, (25.0, 26.5), harmonics=2, stability=False, plate_nonlinearity=False,
                          max_points=25, ds_max=1.0)
    n = int(linear["n_points"][0])
    beta, tip = linear["beta_peak_deg"].values[0, :n], linear["w_tip_peak_over_h"].values[0, :n]
    val = linear["validity"].values[0, :n]
    cfg = model_068.config
    assert list(val) == [validity(w, b, cfg.plate.thickness, cfg.planform.root_chord) for w, b in zip(tip, beta)]
    assert all((("store pitch" in v) == (b > MAX_STORE_PITCH_DEG)) for v, b in zip(val, beta))
    assert any(b > MAX_STORE_PITCH_DEG for b in beta) and val[0] == "ok"


BAD_BRANCHES = [
    (("branches", "--speed-range", "50", "200"), ("speed_range", "Mach")),
    (("branches", "--speed-range", "2", "3"), ("speed_range", "steps per period")),
    (("branches", "--gap", "101"), ("gap_ratio", "100")),
    (("branches", "--gap", "-1"), ("gap_ratio",)),
    (("branches", "--stability-every", "0", "--gap", "1e9"), ("gap_ratio",)),
    (("branches", "--speed-range", "30", "20"), ("speed_range",)),
    (("basins", "--gap", "101", "--grid", "2"), ("gap_ratio",)),
    (("basins", "--speed", "500", "--grid", "2"), ("Mach",)),
    (("simulate",), ("speed",)),  # no speed on the command line nor in a case file
]


@pytest.mark.parametrize("args,names", BAD_BRANCHES, ids=[" ".join(a) for a, _ in BAD_BRANCHES])
def test_branches_and_basins_under_the_same_limits(args, names, capsys):
    one_line_error(*run_cli(*args, capsys=capsys)[::2], *names)


# ---------------------------------------------------------------------------------------------------------------
# case-file line numbers

BAD_CASE_LINES = [
    ("dotted key", "# a comment\nstore.span_fraction = 0.9\n", "c.toml:2: store.span_fraction"),
    ("dotted key in a table", "[plate]\nthickness = 1e-3\n\n[store]\nx.y = 1\n", "c.toml:5: store.x: "),
    ("inline table", "\n\nplate = { thickness = -1.0, n_modes = 4 }\n", "c.toml:3: plate.thickness: must be"),
    ("inline table, second key", "\nplate = { thickness = 1e-3, n_modes = 0 }\n", "c.toml:2: plate.n_modes"),
    ("e2 past the chord", "[store]\n\ne2 = 1.0\n", "c.toml:3: store.e2: "),
    ("e2 moves the aft point off the wing", "[store]\ne2 = 0.3\n", "c.toml:2: store.e2: "),
    ("span past the aft limit", "[store]\ne2 = 0.2\nspan_fraction = 0.6\n", "c.toml:3: store.span_fraction: "),
]


@pytest.mark.parametrize("label,text,start", BAD_CASE_LINES, ids=[b[0] for b in BAD_CASE_LINES])
def test_case_file_errors_keep_their_line(label, text, start, tmp_path, capsys):
    with pytest.raises(CaseFileError) as exc:
        loads_study(text, name="c.toml")
    assert str(exc.value).startswith(start) and "\n" not in str(exc.value), str(exc.value)
    path = tmp_path / "c.toml"
    path.write_text(text)
    one_line_error(*run_cli("config", "--check", path, capsys=capsys)[::2], start.split(": ", 1)[1])


def test_byte_order_mark_is_accepted(tmp_path):
    path = tmp_path / "bom.toml"
    path.write_bytes(b"\xef\xbb\xbf[plate]\nthickness = 1.5e-3\n")
    study, _ = read_study(path)
    assert study.model.plate.thickness == 1.5e-3
    path.write_bytes(b"\xef\xbb\xbf[plate]\nthickness = -1.5e-3\n")
    with pytest.raises(CaseFileError, match=rf"^{path}:2: plate.thickness"):
        read_study(path)
    assert loads_study("\ufeff[sweep]\nduration = 2.0\n").sweep == Sweep(duration=2.0)


def test_effective_configuration_round_trips():
    """The case file of what ran parses back to exactly what ran (the provenance is loadable)."""
    inputs = resolve_inputs("simulate", text=TINY, name="t.toml", options={"gap_ratio": 2.0, "duration": 0.7,
                                                                           "speed": 30.0, "beta0": 1.0})
    again = loads_study(inputs.case_file)
    assert again == inputs.study
    assert again.sweep.beta0_deg == (1.0,) and again.sweep.initial_conditions == ()
    assert inputs.integrator == Integrator() and np.isclose(inputs.study.model.freeplay.gap_ratio, 2.0)


def test_a_continuation_that_cannot_start_is_one_line(monkeypatch, capsys):
    """A numerical failure of the continuation (``ContinuationError``) ends in one line with its reason and exit
    status 1, not a traceback (the branch code raises it where the first orbit does not converge)."""
    import wingstore.analysis.branches as br

    def fail(*args, **kwargs):
        raise br.ContinuationError("continuation: the first orbit next to the onset did not converge")

    monkeypatch.setattr(br, "lco_branches", fail)
    code, _, err = run_cli("branches", "--stability-every", "0", capsys=capsys)
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert code == 1 and len(lines) == 1 and "Traceback" not in err and "first orbit" in lines[0], err
