"""Periodic orbits with several stores: harmonic balance, continuation, onsets, Floquet stability, seeding and
basins with one freeplay spring per store, each with its own gap (``docs/model.md``, harmonic balance; several
stores).

Checks: a store of zero mass, body and spring added beside the first leaves the branch unchanged to round-off;
an LCO of a two-store wing with freeplay on both stores found by harmonic balance against the package's march
(its numba engine, run from the orbit's displacements), to the truncation error of the harmonic balance at that
H; its Floquet stability against the march (the stable orbit is reached); the onset of every engaged / free
combination of the springs against the linear flutter speed of the system with exactly the engaged springs; the
rest points of each side combination against where the march comes to rest; seeded branches, basins named by any
store's pitch, and ``wingstore branches`` / ``wingstore basins`` on a two-store case file.  Small models (seconds
to build): these are properties of the formulation, not of the resolution.
"""

import dataclasses
import math

import numpy as np
import pytest
from scipy.optimize import minimize_scalar

from conftest import run_cli
from wingstore.analysis.branches import (Branch, HarmonicBalance, continue_branch, lco_branches, onset, rest_point,
                                         wing_problem)
from wingstore.analysis.branches.onset import side_patterns
from wingstore.analysis.floquet import floquet_multipliers, orbit_states, resize
from wingstore.config import (Case, ConfigError, Damping, InitialCondition, Integrator, Lattice, ModelConfig, Plate,
                              Store)

SMALL = ModelConfig(plate=Plate(mesh_divisions=8, n_modes=4, in_plane_modes=20),
                    lattice=Lattice(km=6, wake_rows=8)).with_store_span(0.68)
#: zero mass, zero body, zero spring and no gap: nothing couples it to the wing (its pitch inertia stays)
GHOST = Store(span_fraction=0.45, mass_store=0.0, mass_aft=0.0, spring=0.0, body_integrals=(0.0, 0.0, 0.0),
              gap_ratio=0.0, name="ghost")
#: two stores with freeplay on both (the first at the run's gap d = 0.5, the outer at its own 0.45), damped so that
#: the stable LCO's Floquet growth is well negative (-1.6 1/s) and a march settles on it in seconds
TWO = dataclasses.replace(SMALL, damping=Damping(plate_ratio=0.02, store_ratio=0.1)).with_stores(
    [Store(span_fraction=0.68), Store(span_fraction=0.45, gap_ratio=0.45, name="outer")])
U_LCO = 26.95  #: the stable orbit of TWO's engaged branch (A = 0.47 h; both springs leave contact in each period)


def _model(cfg):
    from wingstore.model import build_model

    return build_model(cfg)


@pytest.fixture(scope="module")
def two():
    return _model(TWO)


# --------------------------------------------------------------------------------------------- (a) the ghost


def test_store_of_zero_mass_body_and_spring_leaves_the_branch_unchanged():
    """The paper's store at 0.68 c alone and with GHOST beside it (d = 0.5, von Kármán plate, H = 4, 10 points
    with their Floquet multipliers): the same onset, points, amplitudes, frequencies, grazing and stability to
    round-off (1e-9: the two balances differ only by the ghost's decoupled rows, eliminated by a larger bordered
    solve; measured 6e-12), the ghost's pitch identically 0, and every multiplier of the single store among the
    two-store ones (1e-7, measured 2e-10; the ghost adds its free rotation's |ρ| = 1 pair).  Its pitch is held
    by nothing, so its mean is pinned at 0 (``branches.problem.free_dofs``; the balance's DC row of it reads 0 = 0 otherwise)."""
    one, ghost = _model(SMALL), _model(SMALL.with_stores([SMALL.store, GHOST]))
    kw = dict(plate_nonlinearity=True, max_points=10, starts=("engaged",), n_multipliers=12)
    a = lco_branches(one, 0.5, (20.0, 34.0), 4, **kw)
    b = lco_branches(ghost, 0.5, (20.0, 34.0), 4, **kw)
    assert int(a.n_points[0]) == int(b.n_points[0]) == 10
    assert abs(float(b.onset_speed_m_s) / float(a.onset_speed_m_s) - 1) < 1e-9
    for k in ("speed_m_s", "w_tip_rms_over_h", "beta_rms_deg", "beta_mean_deg", "frequency_hz", "x_min_over_gap",
              "x_max_over_gap"):
        x, y = a[k].values[0], b[k].values[0]
        assert np.abs(x - y).max() <= 1e-9 * np.abs(x).max(), k
    assert np.all(b["beta_rms_ghost_deg"].values[0] == 0.0)
    assert np.array_equal(a["n_unstable"].values, b["n_unstable"].values) and a.sizes["grazing"] == b.sizes["grazing"]
    ra = a["multiplier_real"].values[0] + 1j * a["multiplier_imag"].values[0]
    rb = b["multiplier_real"].values[0] + 1j * b["multiplier_imag"].values[0]
    for j in range(10):
        for r in ra[j][np.isfinite(ra[j])][:6]:  # the single store's largest ones
            assert np.abs(rb[j] - r).min() < 1e-7


# --------------------------------------------------------------------------------------------- (b, c) LCO vs march


def _fit(x: np.ndarray, dt: float, omega: float, harmonics: int = 10):
    """Mean-square amplitude sqrt(c0² + ½Σ(a_k² + b_k²)) and frequency [Hz] of samples x at steps dt, by least squares
    on 1, cos kωt, sin kωt with ω refined (written for this test)."""
    t = np.arange(x.size) * dt

    def fit(om):
        E = np.column_stack([np.ones_like(t)] + [f(k * om * t) for k in range(1, harmonics + 1)
                                                 for f in (np.cos, np.sin)])
        c, *_ = np.linalg.lstsq(E, x, rcond=None)
        return float(np.linalg.norm(E @ c - x)), c

    r = minimize_scalar(lambda om: fit(om)[0], bounds=(0.99 * omega, 1.01 * omega), method="bounded",
                        options=dict(xatol=1e-12 * omega))
    res, c = fit(r.x)
    return math.sqrt(c[0] ** 2 + 0.5 * np.sum(c[1:] ** 2)), r.x / (2 * np.pi), res / np.linalg.norm(x - x.mean())


@pytest.fixture(scope="module")
def lco(two):
    """The stable LCO of TWO at U_LCO on its engaged branch (H = 8), the same orbit at H = 16, and a 30 s march
    of the package's engine from the H = 8 orbit's displacements at its tip maximum (velocities and aerodynamic
    states zero), fitted over its second half."""
    from wingstore.analysis.simulate import simulate

    p = wing_problem(two, 0.5, True)
    br = continue_branch(p, onset(p), 8, (20.0, 34.0), max_points=20, locate_folds=False)
    hb, y = br.hb, br.at_speed(U_LCO)
    h16 = HarmonicBalance(p, 16, hb.omega_ref, hb.speed_ref)
    y16 = Branch(hb=h16, start=br.start, points=[], folds=[], stop_reason="", weights=br.weights).solve(
        resize(hb, y, h16), U_LCO)
    X = orbit_states(hb, y, np.linspace(0, 2 * np.pi, 721)[:-1])[:, p.displacement]
    xi = X[int(np.argmax(X @ p.tip))]
    N = two.wing.n_modes
    ic = InitialCondition(q=tuple(xi[:N]), store_betas_deg=tuple(np.degrees(xi[N:])))
    hist = simulate([Case(store_span=0.68, speed=U_LCO, gap_ratio=0.5, ic=ic)], config=TWO, duration=30.0,
                    integrator=Integrator(plate_nonlinearity=True, record_every=1))
    dt = float(hist.dt[0])
    i0 = int(15.0 / dt)
    out = hb.outputs(y)
    om = 2 * np.pi * out["frequency_hz"]
    march = {"w": _fit(np.asarray(hist.tip_over_h[0], float)[i0:], dt, om),
             "outer": _fit(np.asarray(hist.betas_deg[0][1], float)[i0:], dt, om)}
    return dict(p=p, hb=hb, y=y, out=out, out16=h16.outputs(y16), march=march, status=hist.status[0])


def test_two_store_lco_matches_the_march_to_the_truncation_error(lco):
    """Freeplay on both stores (each spring's deflection crosses its own gap edge in every period: x_s/δ_s from
    0.99 to 1.16) and the von Kármán plate.  The harmonic balance is of the march's own map (aerodynamic states
    eliminated exactly per harmonic), so the march differs from the H = 8 orbit by that orbit's truncation only:
    its w_tip rms and frequency lie within 1.5 times the H = 8 → 16 change (measured 1.9e-5 and 2.2e-6; the
    march's differences 1.7e-5 and 2.4e-6) plus 5e-6 (the engine's Newton tolerance 1e-6 and float32 records),
    and they are the H = 16 orbit's to a third of that change (measured 2e-6 and 2e-7): the difference is the
    truncation, not a modelling gap.  The outer store's pitch rms likewise (truncation 3.7e-7, march 3e-8)."""
    out, o16, m = lco["out"], lco["out16"], lco["march"]
    assert lco["status"] == "ok"
    assert out["x_min_over_gap"] < 1 < out["x_max_over_gap"] and out["x_min_over_gap_outer"] < 1 < out[
        "x_max_over_gap_outer"]  # both springs leave and regain contact: freeplay active on both stores
    for key, (amp, freq, _) in (("w_tip_rms_over_h", m["w"]), ("beta_rms_outer_deg", m["outer"])):
        e_amp = abs(o16[key] / out[key] - 1)
        e_f = abs(o16["frequency_hz"] / out["frequency_hz"] - 1)
        assert abs(amp / out[key] - 1) <= 1.5 * e_amp + 5e-6, key
        assert abs(freq / out["frequency_hz"] - 1) <= 1.5 * e_f + 5e-6, key
        if key == "w_tip_rms_over_h":
            assert e_amp > 5e-6 and abs(amp / o16[key] - 1) <= e_amp / 3
            assert abs(freq / o16["frequency_hz"] - 1) <= e_f / 3


def test_two_store_lco_floquet_stability_agrees_with_the_march(lco):
    """Hill's method with both springs' contact integrals: the trivial multiplier is 1 to round-off (1e-9; measured
    4e-13), every other one inside the unit circle (largest growth -1.6 1/s), and the march started off the orbit
    (zero velocities) settles on it: after 15 s (e^{-1.6 · 15} ≈ 4e-11 of the start's offset) its second half is a
    periodic orbit at the harmonic balance's frequency (least-squares residual with 10 harmonics below 1e-3,
    measured 1.5e-4: the fit's truncation) with its amplitude (previous test)."""
    hb, y = lco["hb"], lco["y"]
    fr = floquet_multipliers(hb, y)
    assert fr.trivial_error < 1e-9
    growth = np.log(np.abs(fr.nontrivial())).max() * hb.omega(y) / (2 * np.pi)
    assert growth < -0.5
    assert lco["march"]["w"][2] < 1e-3


# --------------------------------------------------------------------------------------------- (d) onsets, rest points


def _oscillatory_onset(model, near: float) -> float:
    """The speed where the largest real part of the oscillatory roots λ = ln z / Δt of the linear map Φ (every
    spring of ``model`` in K: ``coupling.discrete_system``'s linear system) crosses 0, by Brent's method within
    ±0.5 m/s of ``near`` (written for this test; the package's flutter search also stops at static divergence,
    which a store freed of its spring shows at every speed)."""
    from scipy.optimize import brentq

    from wingstore.coupling import discrete_system

    def sigma(U):
        sy = discrete_system(model, U)
        lam = np.log(np.linalg.eigvals(sy.Phi).astype(complex)) / sy.dt
        return float(lam.real[lam.imag > 2 * np.pi * 0.05].max())

    return brentq(sigma, near - 0.5, near + 0.5, xtol=1e-10, rtol=1e-13)


def test_onset_of_every_side_combination_is_the_flutter_speed_of_its_engaged_springs():
    """Without the plate term each spring is linear on its engaged side and absent inside its gap, so the
    linearisation about the rest point of a side combination is the linear system with exactly the engaged
    springs: the onset (``onset(sides=…)``, the tangent map about the rest point, springs left out of the linear
    map and taken from the force's Jacobian) must be the linear flutter speed of the system with the engaged
    springs in K — for (+,+) and (+,-) ``flutter.flutter_speed`` of the full model (1e-6 relative: its Brent
    tolerance 1e-5 m/s; measured 1.4e-9), for (+,0), (0,+) and (0,0) the oscillatory onset of the linear map of the
    model whose free stores have no spring (1e-8: both Brent to 1e-10; measured 2e-14).  The stores undamped
    here: a store's modal damping scales with its spring, so removing the spring would change more than the
    spring."""
    from wingstore.analysis.flutter import flutter_speed

    cfg = dataclasses.replace(TWO, damping=Damping(plate_ratio=0.02))  # no store damping: it scales with the spring
    two = _model(cfg)
    p = wing_problem(two, 0.5, False)
    pats = {k: side_patterns(p, k) for k in ("engaged", "inside", "mixed")}
    assert pats == {"engaged": [(1, 1), (1, -1)], "inside": [(0, 0)], "mixed": [(1, 0), (0, 1)]}
    uf = flutter_speed(two)
    for sides in ((1, 1), (1, -1)):
        o = onset(p, sides=sides)
        assert o.sides == sides and abs(o.speed / uf.speed - 1) < 1e-6
        assert abs(o.frequency_hz / uf.frequency_hz - 1) < 1e-5
    for sides in ((1, 0), (0, 1), (0, 0)):
        o = onset(p, sides=sides)
        stores = [s if sg else dataclasses.replace(s, spring=0.0) for s, sg in zip(cfg.stores, sides)]
        ref = _oscillatory_onset(_model(cfg.with_stores(stores)), o.speed)
        assert o.sides == sides and abs(o.speed / ref - 1) < 1e-8, (sides, o.speed, ref)


def test_rest_point_of_each_side_combination_is_where_the_march_rests(two):
    """Below flutter (15 m/s) the damped march from initial pitches beyond each store's gap on chosen sides comes
    to rest with each store on a gap edge; ``rest_point(sides=…)`` of the sides it settled on (a static Newton
    solve with both springs) gives that rest to 1e-6 deg (float32 records, measured 6e-8); two different side
    patterns from two initial states (the stores' sides are independent)."""
    from wingstore.analysis.simulate import simulate

    p = wing_problem(two, 0.5, True)
    h = TWO.plate.thickness
    gaps = np.array([0.5 * h, 0.45 * h]) / np.array([s.e2 for s in TWO.stores])
    ics = [InitialCondition(store_betas_deg=tuple(1.05 * np.degrees(sg * gaps))) for sg in ([1, -1], [1, 1])]
    hist = simulate([Case(store_span=0.68, speed=15.0, gap_ratio=0.5, ic=ic) for ic in ics], config=TWO,
                    duration=6.0)
    seen = set()
    for b in hist.betas_deg:
        end = np.asarray(b, float)[:, -50:]
        assert end.std(axis=1).max() < 1e-5
        sides = tuple(int(v) for v in np.sign(end[:, -1]))
        seen.add(sides)
        xi = rest_point(p, 15.0, sides)
        assert xi is not None and np.abs(np.degrees(xi[4:]) - end[:, -1]).max() < 1e-6
    assert len(seen) == 2


# --------------------------------------------------------------------------------------------- seeding, basins, CLI


def test_seeded_branch_on_a_two_store_wing(two):
    """The march at U_LCO from the paper's I.C.3 (β = 1° on the first store, the outer at rest) reaches a stable
    LCO; seeding refines it by harmonic balance (both springs) and finds it on a branch traced from an onset —
    the one with the stores on opposite gap edges (``sides +-``, one of the two all-engaged combinations traced),
    so no new branch is continued: the refined orbit's rms and frequency those of the record (2 %: SEED_TOL of the
    seeding, the record's last quarter; measured 3e-4 and 6e-8) and of that branch at that speed (1e-3: linear
    interpolation between its points)."""
    ds = lco_branches(two, 0.5, (26.5, 27.2), 8, starts=("engaged",), max_points=40, stability_every=10,
                      seed=True, seed_speeds=[U_LCO], seed_ics=(3,), seed_duration=20.0, seed_lyapunov=False,
                      locate=False)
    assert list(ds["branch_start"].values) == ["engaged", "sides +-"]
    assert ds.sizes["marched"] == 1 and str(ds["marched_kind"].values[0]) == "periodic"
    i = int(ds["marched_branch"].values[0])
    assert i == 1 and not bool(ds["marched_seeded"].values[0])
    a, f = float(ds["marched_hb_w_tip_rms_over_h"][0]), float(ds["marched_hb_frequency_hz"][0])
    assert abs(a / float(ds["marched_w_tip_rms_over_h"][0]) - 1) < 0.02
    assert abs(f / float(ds["marched_frequency_hz"][0]) - 1) < 0.02
    n = int(ds.n_points[i])
    U, A = ds.speed_m_s.values[i, :n], ds.w_tip_rms_over_h.values[i, :n]
    j = int(np.flatnonzero((U[:-1] - U_LCO) * (U[1:] - U_LCO) <= 0)[0])
    assert abs(np.interp(U_LCO, U[j:j + 2], A[j:j + 2]) / a - 1) < 1e-3
    assert "beta_rms_outer_deg" in ds and "x_max_over_gap_outer" in ds and "onset_about" in ds


def test_basins_axis_is_any_stores_pitch(two):
    """``beta0_store`` puts the β(0) axis on the named store (its name or ``beta_outer``), the others starting at
    rest: below flutter each run comes to rest, and the map's outer-store mean pitch is that of the same run
    marched directly with β_outer(0) = β0 (1e-6 deg: float32 records), a rest point of one of the side
    combinations (``rest_point``, 1e-5 deg: the record's second half still settling), mirrored for -β0 at
    w(0) = 0 (the forces are odd); an unknown name is refused in one line."""
    from wingstore.analysis.basins import basin_map
    from wingstore.analysis.simulate import simulate

    p = wing_problem(two, 0.5, True)
    rests = [np.degrees(x[5]) for s in ((1, 1), (1, -1), (-1, 1), (-1, -1))
             if (x := rest_point(p, 15.0, s)) is not None]
    hist = simulate([Case(store_span=0.68, speed=15.0, gap_ratio=0.5, ic=InitialCondition(store_betas_deg=(0.0, b)))
                     for b in (-1.5, 1.5)], config=TWO, duration=6.0, integrator=Integrator(record_every=2))
    direct = [float(np.asarray(b, float)[1, b.shape[1] // 2:].mean()) for b in hist.betas_deg]
    for name in ("outer", "beta_outer"):
        ds = basin_map(TWO, store_span=0.68, speed=15.0, gap_ratio=0.5, beta0_deg=(-1.5, 1.5), tip0_over_h=(0, 0.01),
                       grid=2, duration=6.0, beta0_store=name)
        assert ds.attrs["beta0_store"] == "outer"
        b = ds["beta_mean_deg"].values  # (beta0, tip0): the outer store's mean pitch
        assert np.abs(b[:, 0] - direct).max() < 1e-6 and abs(b[0, 0] + b[1, 0]) < 1e-6
        for v in b.ravel():
            assert min(abs(v - r) for r in rests) < 1e-5
    with pytest.raises(ConfigError, match="^beta0_store: no store named 'inner'"):
        basin_map(TWO, store_span=0.68, speed=15.0, grid=2, duration=1.0, beta0_store="inner")


CASE = """[plate]
mesh_divisions = 8
n_modes = 4
in_plane_modes = 20
[lattice]
km = 6
wake_rows = 8
[damping]
plate_ratio = 0.02
store_ratio = 0.1
[[store]]
span_fraction = 0.68
[[store]]
span_fraction = 0.45
gap_ratio = 0.45
name = "outer"
"""


def test_cli_branches_and_basins_on_a_two_store_case_file(tmp_path):
    """``wingstore branches`` and ``wingstore basins`` on a two-store case file at a small size (in this process):
    the branch from the engaged onset with its stability and the outer store's pitch by name, and a 2 x 2 basin
    map on the outer store's pitch."""
    import json

    case = tmp_path / "two.toml"
    case.write_text(CASE)
    r = run_cli("branches", "--case", case, "--gap", "0.5", "--speed-range", "26.2", "26.4", "--harmonics", "4",
                "--stability-every", "3", "--json", "--save", tmp_path / "b.nc")
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    assert out["branches"] and out["branches"][0]["start"] == "engaged" and out["onset_speed_m_s"] > 26
    assert any(s is not None for s in out["branches"][0]["stable"])
    assert len(out["branches"][0]["beta_rms_outer_deg"]) == len(out["branches"][0]["speed_m_s"])
    import xarray as xr

    with xr.open_dataset(tmp_path / "b.nc") as ds:
        assert "beta_rms_outer_deg" in ds and ds["beta_rms_outer_deg"].attrs["units"] == "deg"
    r = run_cli("basins", "--case", case, "--speed", "15", "--gap", "0.5", "--grid", "2", "--duration", "1",
                "--beta0-store", "outer", "--json", "--quiet")
    assert r.returncode == 0, r.stderr
    assert json.loads(r.stdout)["n_cases"] == 4
