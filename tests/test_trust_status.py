"""Every status true, every input checked, every size refusal an estimate.

* a record with a non-finite sample is ``diverged`` whatever its length, a diverged run reports no LCO
  metric, validity judges a non-finite peak as out of range, and the divergence bound is bounded by the
  root chord;
* basins call too-short runs unclassified, and a Lyapunov exponent from too few renormalisations is
  ``null`` with the reason;
* the lattice and mesh refusals come from the measured cost model of ``wingstore.sizes``;
* the Python API names the bad parameter of every misuse in the table below.
"""

import math
import subprocess
import sys
import warnings

import numpy as np
import pytest

from wingstore.config import (
    ROM,
    Air,
    Case,
    ConfigError,
    Damping,
    Freeplay,
    InitialCondition,
    Integrator,
    Lattice,
    ModelConfig,
    Planform,
    Plate,
    Store,
    Study,
    Sweep,
)

H = 1.47e-3


# -- every status true ---------------------------------------------------------------------------------------

def test_a_non_finite_sample_makes_the_record_diverged(monkeypatch):
    """Samples are single precision: a channel that overflows while the double-precision state stays finite
    (here injected into the engine's record half-way through) must not leave a record ``ok``.  The record
    ends before its first non-finite sample and its metrics are none."""
    from wingstore.analysis import engine
    from wingstore.analysis.lco import lco_metrics
    from wingstore.analysis.simulate import simulate

    march = engine.march
    seen = {}

    def overflowing(p, s, **kw):
        march(p, s, **kw)
        seen["n"] = int(s.last[0]) + 1
        s.rec[4, 0, seen["n"] // 2:seen["n"]] = np.inf  # the acceleration channel overflows

    monkeypatch.setattr(engine, "march", overflowing)
    hist = simulate([Case(store_span=0.29, speed=20.0, ic=InitialCondition(tip_over_h=1.0))], duration=0.3)
    assert hist.status == ["diverged"]
    assert len(hist.tip_over_h[0]) == seen["n"] // 2
    assert all(np.isfinite(v[0]).all() for v in (hist.tip_over_h, hist.accel, hist.beta_deg))
    met = lco_metrics(hist)
    assert met.classification == ["diverged"] and met.validity[0].startswith("diverged")


def test_validity_judges_non_finite_values_out_of_range():
    from wingstore.analysis.lco import validity

    assert validity(1.0, 1.0, H, 0.381) == "ok"  # independent check of the rule itself
    assert "not finite" in validity(math.inf, 1.0, H, 0.381)
    assert "not finite" in validity(1.0, math.nan, H, 0.381)


def test_a_diverged_run_reports_no_lco_metrics():
    """The linear plate above flutter (0.29, 40 m/s: Uf = 18.3 m/s) grows until the bound stops it: no rms,
    frequency or class but ``diverged``, and every metric ``null`` in the row the CLI prints."""
    from wingstore.analysis.lco import lco_metrics
    from wingstore.analysis.simulate import simulate

    hist = simulate([Case(store_span=0.29, speed=40.0, ic=InitialCondition(tip_over_h=1.0))], duration=1.5,
                    integrator=Integrator(plate_nonlinearity=False))
    assert hist.status == ["diverged"]
    met = lco_metrics(hist)
    row = met.row(0)
    assert row["classification"] == "diverged" and row["validity"].startswith("diverged")
    for key in ("w_tip_rms_over_h", "w_tip_peak_over_h", "frequency_hz", "beta_rms_deg", "accel_rms_m_s2"):
        assert row[key] is None, key


def test_the_divergence_bound_is_bounded_by_the_chord(tmp_path):
    """max_tip_over_h = 1e300 (the bound that let a record fill with inf) is refused in one line, from Python
    and from a case file; c/h = 259 for the paper's plate is the largest bound accepted."""
    from wingstore.analysis.simulate import simulate

    with pytest.raises(ConfigError, match=r"^integrator\.max_tip_over_h: must be at most c/h = 259\.2"):
        Study(integrator=Integrator(max_tip_over_h=1e300))
    Study(integrator=Integrator(max_tip_over_h=0.381 / H))
    with pytest.raises(ConfigError, match="max_tip_over_h"):
        simulate([Case(store_span=None, speed=100.0)], integrator=Integrator(max_tip_over_h=1e300), duration=2)
    case = tmp_path / "f.toml"
    case.write_text("[integrator]\nplate_nonlinearity = false\nmax_tip_over_h = 1e300\n")
    r = subprocess.run([sys.executable, "-m", "wingstore.cli", "simulate", "--case", str(case), "--store-span",
                        "none", "--speed", "100", "--duration", "2", "--json", "--quiet"],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 2 and "max_tip_over_h" in r.stderr and r.stderr.count("\n") == 1, r.stderr


@pytest.mark.slow
def test_an_overflowing_record_is_diverged_even_with_an_unbounded_limit(monkeypatch):
    """The wing alone at 100 m/s (5 Uf), linear plate, 2 s, with the chord bound switched off: the
    records overflow single precision, and the run is ``diverged`` with finite records and no metric."""
    from wingstore.analysis import simulate as sim
    from wingstore.analysis.lco import lco_metrics

    monkeypatch.setattr(sim, "check_divergence_bound", lambda *a: None)
    hist = sim.simulate([Case(store_span=None, speed=100.0, ic=InitialCondition(tip_over_h=1.0))], duration=2.0,
                        integrator=Integrator(plate_nonlinearity=False, max_tip_over_h=1e300))
    assert hist.status == ["diverged"]
    assert np.isfinite(hist.tip_over_h[0]).all() and np.isfinite(hist.accel[0]).all()
    met = lco_metrics(hist)
    assert met.classification == ["diverged"] and np.isnan(met.w_tip_rms_over_h[0])


def test_basins_call_too_short_runs_unclassified():
    """0.05 s is 0.1 period of the first mode after the transient: no class, no rest point, no warning."""
    from wingstore.analysis.basins import basin_map

    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)
        ds = basin_map(ModelConfig(), grid=2, duration=0.05)
    labels = [str(v) for v in ds["label"].values]
    assert list(ds["kind"].values) == ["unclassified"] and int(ds["count"].values[0]) == 4
    assert all("nan" not in lab for lab in labels) and "too short" in labels[0]


def test_a_lyapunov_exponent_from_too_few_renormalisations_is_null():
    """0.05 s at 20 m/s is 40 steps, 4 rounds of 10: the exponent is null, and the row says why."""
    from wingstore.analysis.lco import lco_metrics
    from wingstore.analysis.lyapunov import MIN_ROUNDS, exponent_from_logs
    from wingstore.analysis.simulate import simulate

    hist = simulate([Case(store_span=0.29, speed=20.0, ic=InitialCondition(tip_over_h=1.0))], duration=0.05,
                    lyapunov=True)
    assert np.isnan(hist.lyapunov[0]) and hist.lyapunov_rounds[0] < MIN_ROUNDS
    row = lco_metrics(hist).row(0)
    assert row["lyapunov_exponent_per_s"] is None and row["lyapunov_error_per_s"] is None
    assert f"at least {MIN_ROUNDS}" in row["lyapunov_note"]
    # the estimator itself: a constant log-growth of 0.1 per round of 0.5 s is 0.2 1/s with enough rounds
    lam, err = exponent_from_logs(np.full(int(MIN_ROUNDS / 0.8) + 1, 0.1), 0.5)
    assert lam == pytest.approx(0.2) and err == pytest.approx(0.0, abs=1e-12)
    lam, err = exponent_from_logs(np.full(MIN_ROUNDS, 0.1), 0.5)  # 25 after the discarded fifth
    assert np.isnan(lam) and np.isnan(err)


# -- measured size estimates ---------------------------------------------------------------------------------

def test_the_lattice_and_mesh_refusals_are_estimates():
    """km = 40 with 200 wake rows (8820 vortices) is refused with its estimated time and memory; km = 40 with
    the paper's 35 rows (2220 vortices, minutes) is accepted; so is the 80-division mesh, and a 400-division
    one is refused with its estimate."""
    from wingstore.sizes import lattice_estimate

    with pytest.raises(ConfigError, match=r"^wake_rows: .*8820 vortices.* h of CPU.*GiB"):
        Lattice(km=40, wake_rows=200)
    Lattice(km=40, wake_rows=35)
    assert lattice_estimate(8820).seconds > 3600 > lattice_estimate(2220).seconds
    Plate(mesh_divisions=80)
    with pytest.raises(ConfigError, match=r"^mesh_divisions: .*GiB"):
        Plate(mesh_divisions=2000)


def _measure(kind, *args):
    code = ("import json, resource, sys, time\n"
            "from wingstore.buildcost import measure_build\n"
            "print(json.dumps(measure_build(sys.argv[1], *map(int, sys.argv[2:]))))\n")
    r = subprocess.run([sys.executable, "-c", code, kind, *map(str, args)], capture_output=True, text=True,
                       check=True, timeout=900)
    import json

    return json.loads(r.stdout.strip().splitlines()[-1])


@pytest.mark.slow
@pytest.mark.parametrize("kind, args", [("lattice", (18, 40)), ("plate", (70,))])
def test_the_cost_model_matches_a_fresh_measurement(kind, args):
    """A build measured now, in a fresh process, against the fitted estimate: memory within a factor 1.3
    (the peak resident set is what the fit was made of) and CPU time within a factor 2 (CPU time on a
    shared machine varies with the other processes' cache pressure; the fit's own scatter is < 15 %)."""
    from wingstore.sizes import lattice_estimate, plate_estimate

    got = _measure(kind, *args)
    est = lattice_estimate(Lattice(km=args[0], wake_rows=args[1]).n_vortices()) if kind == "lattice" \
        else plate_estimate(args[0])
    assert 1 / 1.3 <= got["peak_bytes"] / est.bytes <= 1.3, (got, est)
    assert 0.5 <= got["cpu_seconds"] / est.seconds <= 2.0, (got, est)


# -- the Python API validates its inputs ----------------------------------------------------------------------

def _sim(**kw):
    from wingstore.analysis.simulate import simulate

    args = {"cases": [Case(store_span=0.29, speed=20.0)], "duration": 0.02} | kw
    return simulate(args.pop("cases"), **args)


def _lco(**kw):
    from wingstore.analysis.lco import lco_metrics

    return lco_metrics(**({"hist": []} | kw))


def _basins(**kw):
    from wingstore.analysis.basins import basin_map

    return basin_map(ModelConfig(), **({"grid": 2, "duration": 0.02} | kw))


def _branches(built, **kw):
    from wingstore.analysis.branches import lco_branches

    return lco_branches(kw.pop("model_or_problem", built), **kw)


def _flutter(built, **kw):
    from wingstore.analysis.flutter import flutter_speed

    return flutter_speed(kw.pop("model", built), **kw)


#: (parameter the message must name, misuse)
MISUSE = [
    ("root_chord", lambda m: Planform(root_chord="0.381")),
    ("root_chord", lambda m: Planform(root_chord=True)),
    ("clamp_start", lambda m: Planform(clamp_start=None)),
    ("clamp_end", lambda m: Planform(clamp_end=[0.3])),
    ("thickness", lambda m: Plate(thickness="1e-3")),
    ("mesh_divisions", lambda m: Plate(mesh_divisions=30.5)),
    ("mesh_divisions", lambda m: Plate(mesh_divisions=30.0)),
    ("mesh_divisions", lambda m: Plate(mesh_divisions=3)),
    ("n_modes", lambda m: Plate(n_modes=True)),
    ("n_modes", lambda m: Plate(n_modes=10.0)),
    ("poisson", lambda m: Plate(poisson="0.3")),
    ("density", lambda m: Plate(density=None)),
    ("condensation", lambda m: Plate(condensation=1)),
    ("in_plane_modes", lambda m: Plate(in_plane_modes=200.5)),
    ("in_plane_modes", lambda m: Plate(in_plane_modes=True)),
    ("theory", lambda m: Plate(theory=None)),
    ("youngs_modulus", lambda m: Plate(youngs_modulus=float("nan"))),
    ("span_fraction", lambda m: Store(span_fraction="0.29")),
    ("e1", lambda m: Store(e1=None)),
    ("e2", lambda m: Store(e2=True)),
    ("mass_store", lambda m: Store(mass_store=[0.03])),
    ("spring", lambda m: Store(spring=-1.0)),
    ("body_integrals", lambda m: Store(body_integrals=(1e-5, 1e-7))),
    ("body_integrals", lambda m: Store(body_integrals=("a", "b", "c"))),
    ("body_integrals", lambda m: Store(body_integrals=5)),
    ("gap_ratio", lambda m: Freeplay(gap_ratio="0.5")),
    ("gap_ratio", lambda m: Freeplay(gap_ratio=True)),
    ("law", lambda m: Freeplay(law=1)),
    ("km", lambda m: Lattice(km=15.0)),
    ("km", lambda m: Lattice(km=True)),
    ("km", lambda m: Lattice(km="15")),
    ("wake_rows", lambda m: Lattice(wake_rows=35.5)),
    ("wake_rows", lambda m: Lattice(km=40, wake_rows=200)),
    ("alpha", lambda m: Lattice(alpha="0.99")),
    ("pressure_point", lambda m: Lattice(pressure_point=None)),
    ("n_modes", lambda m: ROM(n_modes=9.5)),
    ("n_modes", lambda m: ROM(n_modes=True)),
    ("correction", lambda m: ROM(correction=None)),
    ("density", lambda m: Air(density="1.2")),
    ("plate_ratio", lambda m: Damping(plate_ratio=True)),
    ("store_ratio", lambda m: Damping(store_ratio="0")),
    ("plate", lambda m: ModelConfig(plate=Planform())),
    ("store", lambda m: ModelConfig(store="none")),
    ("lattice", lambda m: ModelConfig(lattice=None)),
    ("tip_over_h", lambda m: InitialCondition(tip_over_h="1")),
    ("beta_deg", lambda m: InitialCondition(beta_deg=True)),
    ("q", lambda m: InitialCondition(q=(1.0, "a"))),
    ("q", lambda m: InitialCondition(q="abc")),
    ("name", lambda m: InitialCondition(name=3)),
    ("ic", lambda m: Case(store_span=0.29, speed=20.0, ic="IC1")),
    ("speed", lambda m: Case(store_span=0.29, speed="20")),
    ("speed", lambda m: Case(store_span=0.29, speed=True)),
    ("store_span", lambda m: Case(store_span="none", speed=20.0)),
    ("gap_ratio", lambda m: Case(store_span=0.29, speed=20.0, gap_ratio=True)),
    ("plate_nonlinearity", lambda m: Integrator(plate_nonlinearity=1)),
    ("corrections", lambda m: Integrator(corrections=2.5)),
    ("record_every", lambda m: Integrator(record_every=True)),
    ("newton_iterations", lambda m: Integrator(newton_iterations="20")),
    ("max_tip_over_h", lambda m: Integrator(max_tip_over_h="100")),
    ("plate_law_tol", lambda m: Integrator(plate_law_tol=None)),
    ("store_spans", lambda m: Sweep(store_spans="0.29")),
    ("store_spans", lambda m: Sweep(store_spans=(0.29, "0.4"))),
    ("initial_conditions", lambda m: Sweep(initial_conditions=(1.0,))),
    ("initial_conditions", lambda m: Sweep(initial_conditions=(True,))),
    ("duration", lambda m: Sweep(duration="10")),
    ("batch_size", lambda m: Sweep(batch_size=60.0)),
    ("speeds", lambda m: Sweep(speeds=5.0)),
    ("config", lambda m: Study(config=None)),
    ("config", lambda m: Study(model=None)),  # the deprecated spelling reaches the same check
    ("integrator", lambda m: Study(integrator="x")),
    ("sweep", lambda m: Study(sweep={})),
    ("max_tip_over_h", lambda m: Study(integrator=Integrator(max_tip_over_h=1e300))),
    ("cases", lambda m: _sim(cases=Case(store_span=0.29, speed=20.0))),
    ("cases", lambda m: _sim(cases=["IC1"])),
    ("duration", lambda m: _sim(duration="1")),
    ("duration", lambda m: _sim(duration=True)),
    ("config", lambda m: _sim(config="paper")),
    ("integrator", lambda m: _sim(integrator={})),
    ("lyapunov", lambda m: _sim(lyapunov=1)),
    ("progress", lambda m: _sim(progress=5)),
    ("hist", lambda m: _lco()),
    ("transient", lambda m: _lco(hist=_sim(), transient=1.5)),
    ("transient", lambda m: _lco(hist=_sim(), transient="0.5")),
    ("grid", lambda m: _basins(grid=4.0)),
    ("grid", lambda m: _basins(grid=True)),
    ("beta0_deg", lambda m: _basins(beta0_deg=(2.0, -2.0))),
    ("tip0_over_h", lambda m: _basins(tip0_over_h=(1.0,))),
    ("duration", lambda m: _basins(duration="1")),
    ("store_span", lambda m: _basins(store_span=None)),
    ("speed", lambda m: _basins(speed=200.0)),
    ("gap_ratio", lambda m: _basins(gap_ratio=-1.0)),
    ("speed_range", lambda m: _branches(m, speed_range=(34.0, 18.0))),
    ("speed_range", lambda m: _branches(m, speed_range=(18.0, 200.0))),
    ("harmonics", lambda m: _branches(m, harmonics=2.5)),
    ("harmonics", lambda m: _branches(m, harmonics=True)),
    ("gap_ratio", lambda m: _branches(m, gap_ratio="0")),
    ("gap_ratio", lambda m: _branches(m, gap_ratio=1e9)),
    ("stability_every", lambda m: _branches(m, stability_every=0)),
    ("stability_harmonics", lambda m: _branches(m, harmonics=10, stability_harmonics=30)),
    ("starts", lambda m: _branches(m, starts=("sideways",))),
    ("plate_nonlinearity", lambda m: _branches(m, plate_nonlinearity=1)),
    ("model_or_problem", lambda m: _branches(m, model_or_problem="paper")),
    ("speed_range", lambda m: _flutter(m, speed_range=(60.0, 2.0))),
    ("step", lambda m: _flutter(m, step=0.0)),
    ("step", lambda m: _flutter(m, step="1")),
    ("full_lattice", lambda m: _flutter(m, full_lattice=1)),
    ("model", lambda m: _flutter(m, model=None)),
]


def test_the_misuse_table_is_large():
    assert len(MISUSE) >= 74


@pytest.mark.parametrize("param, misuse", MISUSE, ids=[f"{i}-{p}" for i, (p, _) in enumerate(MISUSE)])
def test_the_python_api_names_the_bad_parameter(param, misuse, model_068):
    """Each misuse raises a one-line ConfigError whose leading name is the parameter, before any work."""
    with pytest.raises(ConfigError) as exc:
        misuse(model_068)
    msg = str(exc.value)
    assert "\n" not in msg
    head = msg.split(":", 1)[0]
    assert head == param or head.endswith("." + param), msg


def test_an_attachment_spacing_longer_than_any_chord_blames_e2():
    """The Python API names the key that is wrong: no store location fits an e2 longer than the root chord."""
    from wingstore.config import ConfigError, ModelConfig, Store

    with pytest.raises(ConfigError, match=r"^store\.e2: "):
        ModelConfig(store=Store(e2=1.0))
    with pytest.raises(ConfigError, match=r"^store\.span_fraction: "):  # e2 fits; the location does not
        ModelConfig(store=Store(span_fraction=0.9))


def test_the_divergence_bound_against_the_chord_names_its_line(tmp_path):
    from wingstore.casefile import CaseFileError, load_study

    path = tmp_path / "c.toml"
    path.write_text("[integrator]\nplate_nonlinearity = false\nmax_tip_over_h = 1e300\n")
    with pytest.raises(CaseFileError, match=r"c\.toml:3: integrator\.max_tip_over_h: must be at most c/h"):
        load_study(path)
