"""Freeplay clearance: homogeneity, exact answers, interval coverage and width, Sobol indices, allowable gap,
bad input (docs/model.md, freeplay clearance)."""

import dataclasses
import json
import math

import numpy as np
import pytest
import xarray as xr

from wingstore.analysis.lco import lco_metrics
from wingstore.analysis.simulate import simulate
from wingstore.casefile import CaseFileError
from wingstore.clearance import loads_clearance, run_clearance
from wingstore.clearance.run import design
from wingstore.clearance.stats import crossing, probability
from wingstore.config import Case, ConfigError, InitialCondition, Integrator, ModelConfig

SPAN = 0.68
LINEAR = Integrator(plate_nonlinearity=False)
CFG = ModelConfig().with_store_span(SPAN)

HEAD = """
[store]
span_fraction = 0.68
[integrator]
plate_nonlinearity = false
"""


def _case(uncertain: str, clearance: str) -> str:
    return HEAD + "[uncertain]\n" + uncertain + "\n[clearance]\n" + clearance


def _run(case, beta0=0.5, gap=1.0, speed=20.0, duration=2.0, config=CFG, integrator=LINEAR):
    c = Case(store_span=SPAN, speed=speed, gap_ratio=gap, ic=InitialCondition(beta_deg=beta0))
    return simulate([c], config=config, integrator=integrator, duration=duration)


def test_response_is_homogeneous_in_the_gap():
    """Linear plate, freeplay, initial disturbance scaled with the gap: the whole record scales with the gap."""
    d = 0.37
    h1 = _run(None, beta0=0.5, gap=1.0)
    hd = _run(None, beta0=0.5 * d, gap=d)
    for ch in ("tip_over_h", "beta_deg", "accel"):
        a, b = getattr(h1, ch)[0], getattr(hd, ch)[0]
        scale = np.abs(a).max()
        # the records are float32 (engine.CHANNELS): relative 1e-6 is their resolution; the step's convergence
        # tests (newton_tol 1e-6 of max(|f|, k_s h)) are not scale-free either, which stays below it here
        np.testing.assert_allclose(b / d, a, rtol=0, atol=2e-6 * scale)
    m1, md = lco_metrics(h1), lco_metrics(hd)
    assert md.w_tip_rms_over_h[0] == pytest.approx(d * m1.w_tip_rms_over_h[0], rel=1e-5)


def test_per_case_configurations_equal_separate_marches():
    """One march with a configuration per case (store spring, mass, damping, density) = one march per case."""
    base = CFG
    cfgs = [dataclasses.replace(base, store=dataclasses.replace(base.store, spring=base.store.spring * 1.2)),
            dataclasses.replace(base, store=dataclasses.replace(base.store, mass_store=base.store.mass_store * 0.9)),
            dataclasses.replace(base, damping=dataclasses.replace(base.damping, store_ratio=0.02),
                                air=dataclasses.replace(base.air, density=1.1)),
            base]
    cases = [Case(store_span=SPAN, speed=22.0, gap_ratio=0.5, ic=InitialCondition(beta_deg=0.5))] * 4
    together = simulate(cases, config=base, configs=cfgs, integrator=LINEAR, duration=1.0)
    for k, cfg in enumerate(cfgs):
        alone = simulate([cases[k]], config=cfg, integrator=LINEAR, duration=1.0)
        a, b = together.tip_over_h[k], alone.tip_over_h[0]
        # the spring enters through a rescaled spring vector (√(k/k_s)): the same force to rounding; the records
        # are float32 (a few units of their last place, 6e-8 relative, may differ); a 1 % error in a spring,
        # mass or density changes them by orders of magnitude more
        np.testing.assert_allclose(a, b, rtol=0, atol=5e-7 * np.abs(b).max())
    with pytest.raises(ConfigError, match="configs"):
        simulate(cases[:1], config=base, configs=[dataclasses.replace(base, plate=dataclasses.replace(
            base.plate, thickness=1e-3))], integrator=LINEAR, duration=0.5)


def test_degenerate_distribution_is_the_deterministic_run(tmp_path):
    """Zero-width distributions: every sample is the deterministic ``simulate`` result, bit for bit; P is 0 or 1."""
    text = _case('"freeplay.gap_ratio" = { dist = "uniform", low = 0.5, high = 0.5 }\n'
                 '"store.mass_store" = { dist = "normal", mean = 0.033, std = 0.0 }\n',
                 "speeds = [22.0]\nlimits = { w_tip_rms_over_h = 0.01 }\nsamples = 8\nsampler = 'random'\n"
                 "duration = 2.0\nbeta0_deg = 0.4\n")
    cs = loads_clearance(text)
    assert not cs.homogeneous  # the initial disturbance is not per unit gap: the gap is run directly
    res = run_clearance(cs, tmp_path / "out", figures=False)
    cfg = dataclasses.replace(CFG, store=dataclasses.replace(CFG.store, mass_store=0.033))
    ref = lco_metrics(_run(None, beta0=0.4, gap=0.5, speed=22.0, duration=2.0, config=cfg), transient=0.5)
    got = res.dataset["w_tip_rms_over_h"].values[:, 0]
    assert np.all(got == ref.w_tip_rms_over_h[0])
    assert res["limits"]["w_tip_rms_over_h"]["probability"][0] in (0.0, 1.0)
    assert res["limits"]["w_tip_rms_over_h"]["probability"][0] == float(ref.w_tip_rms_over_h[0] > 0.01)


def _unit_amplitude(speed=20.0, duration=2.0):
    """A1: w_tip rms / h at d = 1 (I.C. beta0 = 0.5 deg per unit gap), one deterministic run."""
    return float(lco_metrics(_run(None, beta0=0.5, gap=1.0, speed=speed, duration=duration)).w_tip_rms_over_h[0])


EXACT = ('"freeplay.gap_ratio" = {{ dist = "uniform", low = {a}, high = {b} }}\n',
         "speeds = [20.0]\nlimits = {{ w_tip_rms_over_h = {L} }}\nsamples = {n}\nsampler = '{sampler}'\n"
         "replicates = 16\nseed = {seed}\nduration = 2.0\nbeta0_deg = 0.5\nic_per_unit_gap = true\n")


def _exact_text(a, b, L, n, sampler, seed):
    return _case(EXACT[0].format(a=a, b=b), EXACT[1].format(L=L, n=n, sampler=sampler, seed=seed))


def test_exact_homogeneous_answer(tmp_path):
    """Gap uniform on [a, b], all else fixed, homogeneous: P(w > L) = P(d > L / A1) — inside the 95 % interval,
    for each sampler; the run's estimate is the design's indicator mean (the same samples)."""
    a1 = _unit_amplitude()
    a, b = 0.0, 2.0
    L = 1.3 * a1  # P = (b - L/A1)/(b - a) = 0.35
    exact = (b - L / a1) / (b - a)
    for sampler in ("random", "lhs", "sobol"):
        cs = loads_clearance(_exact_text(a, b, L, 256, sampler, 3))
        assert cs.homogeneous
        res = run_clearance(cs, tmp_path / sampler, figures=False)
        lim = res["limits"]["w_tip_rms_over_h"]
        assert lim["ci_low"][0] <= exact <= lim["ci_high"][0], (sampler, lim)
        d = res.dataset["input_freeplay.gap_ratio"].values
        assert lim["probability"][0] == pytest.approx(np.mean(d * a1 > L), abs=1e-12)
        # the allowable gap: P(d A1 > L) < p* for every d below L / A1, and not above it
        ag = res["allowable_gap_ratio"]
        assert ag["value"][0] == pytest.approx(L / a1, rel=1e-4)  # float32 records: A1 to ~1e-6


def _coverage(sampler: str, seeds, n: int, a1: float) -> float:
    a, b, L = 0.0, 2.0, 1.3 * a1
    exact = (b - L / a1) / (b - a)
    hits = 0
    for seed in seeds:
        cs = loads_clearance(_exact_text(a, b, L, n, sampler, seed))
        d = design(cs)
        p, lo, hi = probability(d.values[:, 0] * a1 > L, sampler, d.replicate)
        hits += lo <= exact <= hi
    return hits / len(seeds)


def test_interval_coverage_few_seeds():
    """Fast counterpart of the 40-seed study: 10 seeds, at least 8 intervals hold the exact value
    (P(Bin(10, 0.95) <= 7) = 1.2 %)."""
    a1 = _unit_amplitude()
    for sampler in ("random", "lhs", "sobol"):
        assert _coverage(sampler, range(10), 256, a1) >= 0.8, sampler


@pytest.mark.slow
def test_interval_coverage_40_seeds():
    """40 seeds: the fraction holding the exact value is consistent with 95 % (>= 35/40: P(Bin(40, 0.95) <= 34)
    = 1.4 %) — Wilson is near nominal; lhs's is conservative (Owen's N - 1 bound)."""
    a1 = _unit_amplitude()
    for sampler in ("random", "lhs", "sobol"):
        assert _coverage(sampler, range(40), 1024, a1) >= 35 / 40, sampler


def _width(sampler, n, seeds, a1):
    a, b, L = 0.0, 2.0, 1.3 * a1
    w = []
    for seed in seeds:
        d = design(loads_clearance(_exact_text(a, b, L, n, sampler, seed)))
        _, lo, hi = probability(d.values[:, 0] * a1 > L, sampler, d.replicate)
        w.append(hi - lo)
    return float(np.mean(w))


def test_interval_width_falls_with_n():
    """Width at N = 256, 1024, 4096: N^-1/2 for random sampling (slope -0.5 within 0.05), faster for
    scrambled Sobol (a step in one input: RQMC's error falls as N^-1 there)."""
    a1 = _unit_amplitude()
    ns = np.array([256, 1024, 4096])
    seeds = range(4)
    slopes = {}
    for sampler in ("random", "sobol"):
        w = np.array([_width(sampler, int(n), seeds, a1) for n in ns])
        slopes[sampler] = np.polyfit(np.log(ns), np.log(w), 1)[0]
    assert slopes["random"] == pytest.approx(-0.5, abs=0.05)
    assert slopes["sobol"] < -0.65, slopes


def test_sobol_indices_dummy_and_gap(tmp_path):
    """Homogeneous case, the gap the only input that enters: the gap's total index is 1 within its interval,
    a dummy input's indices are 0 within theirs."""
    text = _case('"freeplay.gap_ratio" = { dist = "uniform", low = 0.2, high = 2.0 }\n'
                 '"dummy.unused" = { dist = "normal", mean = 0.0, std = 1.0 }\n',
                 "speeds = [20.0]\nlimits = { w_tip_rms_over_h = 1.0 }\nsamples = 32\nsampler = 'sobol'\n"
                 "replicates = 4\nduration = 2.0\nbeta0_deg = 0.5\nic_per_unit_gap = true\nsobol_samples = 256\n")
    res = run_clearance(loads_clearance(text), tmp_path / "out", sobol=True, figures=False)
    r = res["sobol"]["0"]
    gap, dummy = r["inputs"].index("freeplay.gap_ratio"), r["inputs"].index("dummy.unused")
    assert abs(r["ST"][gap] - 1.0) <= max(r["ST_conf"][gap], 0.05)
    assert abs(r["S1"][gap] - 1.0) <= max(r["S1_conf"][gap], 0.05)
    for key in ("S1", "ST"):
        assert abs(r[key][dummy]) <= r[f"{key}_conf"][dummy] + 1e-12


def test_allowable_gap_homogeneity_equals_gap_sampling(tmp_path):
    """The air density (0.9-1.5 kg/m³) scales the store's aerodynamic load at its rest angle ±δ/e2, hence the
    wing-tip offset, so P(w_tip rms/h > 0.1) rises gradually with the gap: the allowable gap by homogeneity
    (one run per sample at d = 1) and by running every sample at each gap of a grid agree within their bands,
    and the grid's exceedance probabilities are the homogeneous ones at the grid gaps."""
    grid = [0.8, 1.0, 1.1, 1.2, 1.3, 1.4, 1.6, 2.0]
    unc = ('"freeplay.gap_ratio" = { dist = "uniform", low = 0.0, high = 2.0 }\n'
           '"air.density" = { dist = "uniform", low = 0.9, high = 1.5 }\n'
           '"store.spring" = { dist = "uniform", low = 5000.0, high = 7000.0 }\n')
    clr = ("speeds = [22.0]\nlimits = { w_tip_rms_over_h = 0.1 }\nsamples = 48\nsampler = 'random'\n"
           "duration = 2.0\nbeta0_deg = 0.5\nic_per_unit_gap = true\np_star = 0.2\n")
    hom = run_clearance(loads_clearance(_case(unc, clr + "allowable_gap = 'homogeneity'\n")), tmp_path / "h",
                        figures=False)
    grd = run_clearance(loads_clearance(_case(unc, clr + f"allowable_gap = 'grid'\ngap_grid = {grid}\n")),
                        tmp_path / "g", figures=False)
    h, g = hom["allowable_gap_ratio"], grd["allowable_gap_ratio"]
    assert h["ci_low"][0] < h["ci_high"][0]  # a band, not a jump: the density spreads the critical gaps
    lo = max(h["ci_low"][0], g["ci_low"][0] or 0.0)
    hi = min(h["ci_high"][0] or math.inf, g["ci_high"][0] or math.inf)
    assert lo <= hi, (h, g)
    assert g["value"][0] <= h["value"][0] <= (g["ci_high"][0] or math.inf)
    crit = hom.dataset["critical_gap_ratio"].values[:, 0]
    direct = np.array(g["probability"][0])
    # every grid run is in clearance.nc, and the summary's probabilities are its exceedance means (random sampling)
    with xr.open_dataset(tmp_path / "g" / "clearance.nc") as ds:
        assert ds["grid_exceeds_w_tip_rms_over_h"].dims == ("sample", "speed", "gap_grid")
        np.testing.assert_array_equal(ds["gap_grid"].values, grid)
        np.testing.assert_allclose(ds["grid_exceeds_w_tip_rms_over_h"].values[:, 0, :].mean(axis=0), direct,
                                   rtol=0, atol=1e-12)
    scaled = np.array([np.mean(crit < x) for x in grid])
    # the store resting against the gap edge chatters: its rms moves by ~1e-3 relative with the rounding of
    # the march (batch width, Newton path), so a sample that close to a grid gap may fall either side
    near = np.array([np.sum(np.abs(crit / x - 1) < 2e-3) for x in grid])
    # and a chattering record of 2 s whose last quarters happen to grow by the 1.4 ratios of the "growing" class
    # (counted as exceeding every limit) is the same rounding-level event: at most a few of the 384 grid runs
    runs = grd.runs
    growing = runs["classification"].values == "growing"
    assert growing.sum() <= 3
    gi = runs["grid_index"].values
    near = near + np.array([np.sum(growing & (gi == k)) for k in range(len(grid))])
    assert np.all(np.abs(direct - scaled) * 48 <= near + 1e-9), (direct, scaled, near)
    assert ((direct > 0) & (direct < 1)).sum() >= 3  # the comparison is not trivial


def test_crossing_of_a_known_distribution():
    """Critical gaps g_i* = 1/u_i (u uniform): P(g* < g) = 1 - 1/g, so P < p* up to g = 1/(1 - p*)."""
    u = np.random.default_rng(5).random(20000)
    r = crossing(1.0 / u, "random", None, 0.1)
    assert r["ci_low"] <= 1 / 0.9 <= r["ci_high"]
    assert r["value"] == pytest.approx(1 / 0.9, rel=0.01)


def test_empty_uncertain_runs_the_deterministic_case(tmp_path, caplog):
    """No [uncertain]: one run per speed — the file's case (I.C.1 by default, gap 0.5) — and it says so."""
    text = (HEAD + "[freeplay]\ngap_ratio = 0.5\n[clearance]\nspeeds = [22.0]\nlimits = { beta_rms_deg = 0.1 }\n"
            "samples = 64\nduration = 2.0\n")
    res = run_clearance(loads_clearance(text), tmp_path / "out", figures=False)
    assert res["deterministic"] and res["n_samples"] == 1 and "deterministic" in res["note"]
    assert "deterministic" in caplog.text
    case = Case(store_span=SPAN, speed=22.0, gap_ratio=0.5, ic=InitialCondition.paper(1))
    ref = lco_metrics(simulate([case], config=CFG, integrator=LINEAR, duration=2.0))
    assert res.dataset["beta_rms_deg"].values[0, 0] == ref.beta_rms_deg[0]
    assert res["limits"]["beta_rms_deg"]["probability"][0] == float(ref.beta_rms_deg[0] > 0.1)


@pytest.mark.parametrize("uncertain, clearance, message", [
    ('"freeplay.gap_ratio" = { dist = "normal", mean = 0.5, std = 0.5 }', "", r"c.toml:7: uncertain.freeplay."
     r"gap_ratio: the normal distribution puts probability 0.159 outside the valid range \[0, 100\]"),
    ('"store.mass_store" = { dist = "uniform", low = -0.01, high = 0.05 }', "", r"c.toml:7: uncertain.store."
     r"mass_store: .* outside the valid range \(0, inf\) kg"),
    ('"damping.store_ratio" = { dist = "triang", low = 0.5, mode = 1.0, high = 1.0 }', "",
     r"c.toml:7: uncertain.damping.store_ratio: the triang distribution has support \[0.5, 1\], reaching outside the valid range \[0, 1\)"),
    ('"plate.thickness" = { dist = "uniform", low = 1e-3, high = 2e-3 }', "", r"c.toml:7: uncertain.plate."
     r"thickness: not an uncertain parameter"),
    ('"store.spring" = { dist = "gamma", a = 1.0 }', "", r"c.toml:7: uncertain.store.spring: dist: unknown"),
    ('"store.spring" = { dist = "uniform", low = 1.0 }', "", r"c.toml:7: uncertain.store.spring: uniform: needs"),
    ('"store.spring" = { dist = "uniform", low = 1.0, high = 2.0 }', "sampler = 'halton'\n",
     r"c.toml:12: clearance.sampler: must be one of"),
    ('"store.spring" = { dist = "uniform", low = 1.0, high = 2.0 }', "limits = { flutter = 1.0 }\n",
     r"c.toml:13: clearance.limits: unknown limit 'flutter'"),
])
def test_bad_input_names_file_line_key(uncertain, clearance, message):
    base = "speeds = [22.0]\nsamples = 16\n" + ("" if "sampler" in clearance else "sampler = 'random'\n")
    text = _case(uncertain + "\n", base + clearance)
    with pytest.raises(CaseFileError, match=message):
        loads_clearance(text, name="c.toml")


def test_too_many_samples_refused_with_estimate(tmp_path):
    text = _case('"store.spring" = { dist = "uniform", low = 5000.0, high = 7000.0 }\n',
                 "speeds = [20.0, 22.0, 24.0]\nsamples = 500000\nsampler = 'random'\n")
    cs = loads_clearance(text)
    with pytest.raises(ConfigError, match=r"samples: 1500000 runs of 10 s .*core-hours.*at most 1000000"):
        run_clearance(cs, tmp_path / "out")
    assert not (tmp_path / "out").exists()  # refused before any work


def test_cli_json_keys(tmp_path):
    from click.testing import CliRunner

    from wingstore.cli import cli

    p = tmp_path / "c.toml"
    p.write_text(_exact_text(0.0, 2.0, 0.05, 32, "sobol", 1))
    r = CliRunner().invoke(cli, ["clearance", str(p), "--out", str(tmp_path / "o"), "--json", "--workers", "0",
                                 "--quiet", "--samples", "64"])
    assert r.exit_code == 0, r.output
    out = json.loads(r.output)
    for k in ("model", "n_samples", "n_diverged", "speeds_m_s", "p_lco"):
        assert k in out
    lim = out["limits"]["w_tip_rms_over_h"]
    assert {"threshold", "probability", "ci_low", "ci_high"} <= set(lim)
    assert set(out["quantiles"]["w_tip_rms_over_h"]) == {"p50", "p90", "p99"}
    assert {"p_star", "value", "ci_low", "ci_high"} <= set(out["allowable_gap_ratio"])
    assert out["n_samples"] == 64
    for f in ("clearance.nc", "summary.json", "clearance.html", "figures/exceedance.png",
              "figures/allowable_gap.png", "sweep.nc"):
        assert (tmp_path / "o" / f).exists(), f
    import xarray as xr

    from wingstore.io.results import missing_metadata

    with xr.open_dataset(tmp_path / "o" / "clearance.nc", engine="h5netcdf") as ds:
        assert ds.sizes["sample"] == 64 and not missing_metadata(ds)


def test_cli_bad_input_is_one_line_exit_2(tmp_path, capsys):
    from wingstore.cli import main

    p = tmp_path / "c.toml"
    p.write_text(_case('"freeplay.gap_ratio" = { dist = "normal", mean = 0.5, std = 0.5 }\n', "speeds = [22.0]\n"))
    with pytest.raises(SystemExit) as exc:
        main(["clearance", str(p), "--out", str(tmp_path / "o"), "--quiet"])
    assert exc.value.code == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and f"{p}:7: uncertain.freeplay.gap_ratio:" in err
    assert not (tmp_path / "o").exists()
