"""Several stores: each with its own station, spring, gap and law (``docs/model.md``, several stores).

Checks: a store of zero mass, spring and body is no store (modes, flutter, a march); two identical stores listed
in either order give the same results with their pitches swapped, and the odd force laws give mirrored histories
for mirrored initial states; each store's freeplay rest point against an independent static solve; the paper's
default case through the list path against the numbers of the single-store code; bad input in one line.
"""

import dataclasses

import numpy as np
import pytest
from scipy.optimize import fsolve

from wingstore.casefile import CaseFileError, dumps_study, loads_study
from wingstore.config import (Case, ConfigError, Damping, InitialCondition, Lattice, ModelConfig, Plate, Sensor,
                              Store)

#: a small model (seconds to build): the store checks are properties of the synthesis, not of the resolution
SMALL = ModelConfig(plate=Plate(mesh_divisions=8, n_modes=4, in_plane_modes=20), lattice=Lattice(km=6, wake_rows=8))
#: a store of zero mass, zero spring and zero body (its pitch inertia stays: its β is then a free rotation)
GHOST = Store(span_fraction=0.55, mass_store=0.0, mass_aft=0.0, spring=0.0, body_integrals=(0.0, 0.0, 0.0),
              name="ghost")


def _model(cfg):
    from wingstore.model import build_model

    return build_model(cfg)


def _vibration_hz(model):
    f = model.structure.natural_frequencies()[0]
    return f[f > 1e-6]


def test_massless_store_is_no_store_modes_and_flutter():
    """Adding GHOST beside the paper's store leaves every wing/store frequency (round-off: the ghost's rows of
    K are zero and of M only J) and the flutter speed unchanged (within twice Brent's xtol of 1e-5 m/s: the two
    searches refine the same root); GHOST alone is the wing alone."""
    from wingstore.analysis.flutter import flutter_speed

    one, two = _model(SMALL), _model(SMALL.with_stores([SMALL.store, GHOST]))
    assert two.n_dof == one.n_dof + 1
    f1, f2 = _vibration_hz(one), _vibration_hz(two)
    assert f2.size == f1.size and np.allclose(f2, f1, rtol=1e-10, atol=0)
    u1, u2 = flutter_speed(one), flutter_speed(two)
    assert u1.speed is not None and abs(u2.speed - u1.speed) < 2e-5
    assert abs(u2.frequency_hz - u1.frequency_hz) < 1e-4 * u1.frequency_hz
    assert u2.participation["store_pitch_ghost"] == 0.0
    alone, ghost = _model(SMALL.with_store_span(None)), _model(SMALL.with_stores([GHOST]))
    assert np.allclose(_vibration_hz(ghost), alone.wing.modes.frequencies_hz, rtol=1e-10, atol=0)


def test_massless_store_is_no_store_in_the_march():
    """The same march with and without GHOST: the tip and the store's pitch agree to the records' float32
    round-off, and the ghost never moves."""
    from wingstore.analysis.simulate import simulate

    case = Case(store_span=0.29, speed=18.0, gap_ratio=0.5, ic=InitialCondition(beta_deg=1.0))
    a = simulate([case], config=SMALL, duration=1.0)
    b = simulate([case], config=SMALL.with_stores([SMALL.store, GHOST]), duration=1.0)
    wa, wb = np.asarray(a.tip_over_h[0]), np.asarray(b.tip_over_h[0])
    assert wa.shape == wb.shape and np.abs(wa - wb).max() <= 1e-6 * np.abs(wa).max()
    assert np.abs(np.asarray(a.beta_deg[0]) - b.betas_deg[0][0]).max() <= 1e-6
    assert np.all(b.betas_deg[0][1] == 0.0) and b.store_names == ("store1", "ghost")


def test_two_stores_listed_either_way_are_one_system():
    """Two identical stores at 0.29 and 0.55 b listed in either order: the same frequencies and flutter speed
    (the synthesis is a sum over stores) and the same march with the two pitches swapped."""
    from wingstore.analysis.flutter import flutter_speed
    from wingstore.analysis.simulate import simulate

    s1, s2 = Store(span_fraction=0.29), Store(span_fraction=0.55)
    ab, ba = SMALL.with_stores([s1, s2]), SMALL.with_stores([s2, s1])
    ma, mb = _model(ab), _model(ba)
    assert np.allclose(_vibration_hz(ma), _vibration_hz(mb), rtol=1e-10, atol=0)
    assert abs(flutter_speed(ma).speed - flutter_speed(mb).speed) < 2e-5
    ic_ab = InitialCondition(store_betas_deg=(1.0, -0.5))
    ic_ba = InitialCondition(store_betas_deg=(-0.5, 1.0))
    ha = simulate([Case(store_span=0.29, speed=20.0, gap_ratio=0.5, ic=ic_ab)], config=ab, duration=1.0)
    hb = simulate([Case(store_span=0.55, speed=20.0, gap_ratio=0.5, ic=ic_ba)], config=ba, duration=1.0)
    wa, wb = np.asarray(ha.tip_over_h[0]), np.asarray(hb.tip_over_h[0])
    assert np.abs(wa - wb).max() <= 1e-5 * np.abs(wa).max()
    assert np.abs(ha.betas_deg[0] - hb.betas_deg[0][::-1]).max() <= 1e-5 * np.abs(ha.betas_deg[0]).max()


def test_mirrored_initial_state_gives_the_mirrored_march():
    """The plate's and every store's freeplay force are odd (each gap is ±δ_s): the initial state −x0 gives
    −x(t), with two stores of different gaps and laws; to float32 round-off of the records."""
    from wingstore.analysis.simulate import simulate

    cfg = SMALL.with_stores([Store(span_fraction=0.29, gap_ratio=0.5),
                             Store(span_fraction=0.55, gap_ratio=1.5, freeplay_law="literal", name="outer")])
    cases = [Case(store_span=0.29, speed=22.0, gap_ratio=0.0,
                  ic=InitialCondition(tip_over_h=s * 2.0, store_betas_deg=(s * 1.0, -s * 0.7))) for s in (1, -1)]
    h = simulate(cases, config=cfg, duration=1.5)
    w = [np.asarray(x) for x in h.tip_over_h]
    assert np.abs(w[0]).max() > 0.1 and np.abs(w[0] + w[1]).max() <= 1e-5 * np.abs(w[0]).max()
    assert np.abs(h.betas_deg[0] + h.betas_deg[1]).max() <= 1e-5 * np.abs(h.betas_deg[0]).max()


def _static_rest(model, speed, gaps, sides):
    """The rest point with store s's spring engaged on side ``sides[s]`` (±1), solved statically — written
    for this test: ξ = G (f_plate(ξ) − Σ_s k_s a_s (a_sᵀξ − σ_s δ_s)), G = [(I − Φ)⁻¹ Γ] the steady gain of
    the linear map at ``speed`` (no time march, and the spring written here as the engaged linear law)."""
    from wingstore.coupling import discrete_system
    from wingstore.nonlinear import forces_of

    sysm = discrete_system(model, speed, linear_spring=False)
    lay = sysm.layout
    G = np.linalg.solve(np.eye(lay.size) - sysm.Phi, sysm.Gamma)[lay.displacement]
    plate = forces_of(model)  # its springs kept out by an infinite gap: the plate's force only
    st = model.structure

    def residual(xi):
        spring = sum(s.spring * a * (a @ xi - sg * d) for s, a, sg, d in zip(st.stores, st.spring_vectors, sides, gaps))
        return xi - G @ (plate(xi, np.inf) - spring)

    xi = fsolve(residual, np.zeros(lay.n_dof), xtol=1e-13)
    assert np.abs(residual(xi)).max() < 1e-12
    return xi


def test_freeplay_rest_point_of_each_store_independently():
    """Two stores with their own gaps (d = 0.5 and 1.5) and spacings (e2 = 0.10, 0.08 m), damped so that the
    march settles: from initial pitches on chosen sides, each store comes to rest at its own ±δ_s/e2_s — the
    static solve's point for the sides it settled on (to 1e-6 deg: the float32 records and the residual motion
    after 6 s), two different side patterns from two initial states, each beyond its gap by the rigid-wing Munk
    factor 1/(1 − ρU²I0/(k_s e2_s²)) (within 0.3 %: the wing's flexibility under the steady load, which that
    estimate leaves out)."""
    from wingstore.analysis.simulate import simulate

    cfg = dataclasses.replace(SMALL, damping=Damping(plate_ratio=0.05, store_ratio=0.1)).with_stores(
        [Store(span_fraction=0.29, gap_ratio=0.5), Store(span_fraction=0.55, e2=0.08, gap_ratio=1.5, name="outer")])
    m = _model(cfg)
    h, U, rho = cfg.plate.thickness, 15.0, cfg.air.density
    gaps = np.array([0.5 * h, 1.5 * h])
    e2 = np.array([s.e2 for s in cfg.stores])
    ics = [InitialCondition(store_betas_deg=tuple(1.02 * np.degrees(sg * gaps / e2))) for sg in ([1, -1], [1, 1])]
    hist = simulate([Case(store_span=0.29, speed=U, gap_ratio=0.0, ic=ic) for ic in ics], config=cfg, duration=6.0)
    patterns = set()
    N = m.wing.n_modes
    for b in hist.betas_deg:
        end = b[:, -50:].astype(float)
        assert end.std(axis=1).max() < 1e-5  # at rest
        sides = np.sign(end[:, -1])
        patterns.add(tuple(sides))
        rest = np.degrees(_static_rest(m, U, gaps, sides)[N:])
        assert np.abs(end[:, -1] - rest).max() < 1e-6  # float32 records: ~1e-7 at 1.6 deg (measured 5e-8)
        munk = 1.0 / (1.0 - rho * U**2 * 3.045e-5 / (np.array([s.spring for s in cfg.stores]) * e2**2))
        assert np.allclose(np.abs(rest), np.degrees(gaps / e2) * munk, rtol=3e-3)
    assert len(patterns) == 2  # the stores' sides are independent of each other


def test_default_case_through_the_list_path_unchanged():
    """Regression numbers of the single-store code (main at 674d54a, before the list path), computed there by
    the same calls: the paper's flutter speed at y_s/c = 0.29 and a 0.5 s march (d = 0.5, β(0) = 1°, 20 m/s);
    the list path reproduces them bit for bit on one machine (1e-12 allows another BLAS's rounding)."""
    from wingstore.analysis.flutter import flutter_speed
    from wingstore.analysis.simulate import simulate

    cfg = ModelConfig()
    assert cfg.stores == (cfg.store,) and cfg.other_stores == ()
    assert abs(flutter_speed(_model(cfg)).speed - 18.33024972833229) < 1e-12 * 18.3
    h = simulate([Case(store_span=0.29, speed=20.0, gap_ratio=0.5, ic=InitialCondition(beta_deg=1.0))], config=cfg,
                 duration=0.5)
    w, b = np.asarray(h.tip_over_h[0], float), np.asarray(h.beta_deg[0], float)
    assert w.size == 395 and abs(w.sum() - 3.3797986623540055) < 1e-9 and abs(b.sum() + 4.65937673560984) < 1e-9


def test_named_sensors_record_w_and_acceleration():
    """A sensor placed at the tip records the tip's displacement (w_tip/h × h) and one at the trailing edge's
    mid-span the accelerometer's acceleration: the same modal sums as the default channels."""
    from wingstore.analysis.simulate import simulate
    from wingstore.geometry import accelerometer_point, tip_point

    p = SMALL.planform
    (xt, yt), (xa, ya) = tip_point(p), accelerometer_point(p)
    cfg = dataclasses.replace(SMALL, sensors=(Sensor(name="tip", x=xt, y=yt), Sensor(name="te", x=xa, y=ya)))
    h = simulate([Case(store_span=0.29, speed=18.0, gap_ratio=0.5, ic=InitialCondition(tip_over_h=1.0))],
                 config=cfg, duration=2.0)
    w, a = h.sensor_w[0], h.sensor_accel[0]
    tip = np.asarray(h.tip_over_h[0], float) * cfg.plate.thickness
    assert h.sensor_names == ("tip", "te") and np.allclose(w[0], tip, rtol=1e-5, atol=1e-6 * np.abs(tip).max())
    acc = np.asarray(h.accel[0], float)
    assert np.allclose(a[1], acc, rtol=1e-5, atol=1e-5 * np.abs(acc).max())
    from wingstore.analysis.lco import lco_metrics

    met = lco_metrics(h)
    assert met.named["w_rms_tip_m"][0] > 0 and "accel_rms_te_m_s2" in met.row(0)


TWO = """[[store]]
span_fraction = 0.29
[[store]]
span_fraction = 0.55
name = "outer"
e2 = 0.08
[sensors]
mid = [0.30, 0.10]
"""


def test_two_store_case_file_round_trip_and_api():
    from wingstore import WingStore

    st = loads_study(TWO, "two.toml")
    m = st.model
    assert [s.span_fraction for s in m.stores] == [0.29, 0.55] and m.store_names == ("store1", "outer")
    assert loads_study(dumps_study(st)) == st
    ws = WingStore.preset("paper", stores=[{"span_fraction": 0.29}, Store(span_fraction=0.55, name="outer", e2=0.08)],
                          sensors={"mid": (0.30, 0.10)})
    assert ws.config == m and "2 stores" in repr(ws)
    assert ws.replace(store_span=0.42).stores[1] == m.stores[1]  # store_span moves the first store only
    assert WingStore.preset("paper", store_span=0.42).store_span == 0.42  # one store as before


@pytest.mark.parametrize("text,where", [
    (TWO.replace("0.55", "0.29"), "two.toml:4: store.span_fraction"),  # two stores at one station
    (TWO.replace("span_fraction = 0.55", "span_fraction = 0.95"), "two.toml:4: store.span_fraction"),  # off
    (TWO.replace("e2 = 0.08", "e2 = 0.5"), "two.toml:6: store.e2"),  # aft attachment off every chord
    (TWO.replace('name = "outer"', 'name = "store1"'), "two.toml:5: store.name"),  # outputs need distinct names
    (TWO.replace("e2 = 0.08", "spring = -1.0"), "two.toml:6: store.spring"),
    (TWO.replace("[0.30, 0.10]", "[0.30, 0.50]"), "two.toml:8: sensors.mid"),  # off the planform
    (TWO + "[sweep]\nstore_spans = [0.29, 0.55]\n", "two.toml:10: sweep.store_spans: 0.55"),  # onto store 2
])
def test_bad_store_input_refused_in_one_line(text, where):
    with pytest.raises(CaseFileError) as e:
        loads_study(text, name="two.toml")
    msg = str(e.value)
    assert msg.startswith(where) and "\n" not in msg


def test_several_stores_refused_where_one_spring_is_carried():
    """The one-spring accessors of the forces (``freeplay``, ``spring_vector``) refuse two stores in one line (the
    harmonic balance takes every store's spring: ``tests/test_branches_stores.py``)."""
    from wingstore.nonlinear import forces_of

    f = forces_of(_model(SMALL.with_stores([Store(span_fraction=0.29), Store(span_fraction=0.55)])))
    with pytest.raises(ConfigError, match="^store: this analysis carries one store's freeplay spring"):
        f.freeplay


# --- every command on a two-store case file (small sizes) -----------------------------------------------------------

STORES = "[[store]]\nspan_fraction = 0.29\n[[store]]\nspan_fraction = 0.55\nname = \"outer\"\ne2 = 0.08\n"
PLATE = "[plate]\nmesh_divisions = 8\nn_modes = 4\n"
MARCH = PLATE + "in_plane_modes = 20\n[lattice]\nkm = 6\nwake_rows = 8\n" + STORES + "[sensors]\nmid = [0.30, 0.10]\n"


def _cli(*args):
    import subprocess
    import sys

    return subprocess.run([sys.executable, "-m", "wingstore.cli", *args], capture_output=True, text=True, timeout=300)


def test_every_command_accepts_a_two_store_case_file():
    """The fast counterpart of the next test: what each command would run from its two-store file (no
    subprocess, nothing built)."""
    from wingstore.casefile import resolve_inputs

    files = {"modes": PLATE + STORES, "aero": "[lattice]\nkm = 6\n",
             "flutter": PLATE + "[lattice]\nkm = 6\nwake_rows = 8\n" + STORES}
    for command in ("modes", "aero", "flutter", "simulate", "basins", "branches", "sweep"):
        opts = {"speed": 15.0} if command in ("simulate", "basins") else {}
        run = resolve_inputs(command, text=files.get(command, MARCH), name="two.toml", options=opts)
        if command != "aero":
            assert [s.span_fraction for s in run.model.stores] == [0.29, 0.55], command
    assert resolve_inputs("simulate", text=MARCH, options={"speed": 15.0}).model.sensors[0].name == "mid"


@pytest.mark.slow
def test_every_command_on_a_two_store_case_file(tmp_path):
    """Each command takes the keys it uses (``wingstore.casefile.used_keys``), so each gets its file; the
    harmonic balance (``branches``) takes both stores' springs (~20 s of CPU in subprocesses)."""
    import json

    import xarray as xr

    case = tmp_path / "two.toml"
    case.write_text(PLATE + STORES)
    r = _cli("modes", "--case", str(case), "--json")
    assert r.returncode == 0, r.stderr
    assert len(json.loads(r.stdout)["wing_store_frequencies_hz"]) == 6  # 4 plate modes + 2 store pitches
    case.write_text("[lattice]\nkm = 6\nwake_rows = 8\n")
    r = _cli("aero", "--case", str(case), "--json")
    assert r.returncode == 0, r.stderr
    case.write_text(PLATE + "[lattice]\nkm = 6\nwake_rows = 8\n" + STORES)
    r = _cli("flutter", "--case", str(case), "--json")
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    assert 10 < out["flutter_speed_m_s"] < 60 and "store_pitch_outer" in out["critical_mode"]
    case.write_text(MARCH)
    nc = tmp_path / "run.nc"
    r = _cli("simulate", "--case", str(case), "--speed", "15", "--gap", "0.5", "--duration", "2", "--json",
             "--quiet", "--save", str(nc))
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    assert out["beta_rms_outer_deg"] is not None and out["w_rms_mid_m"] is not None
    ds = xr.open_dataset(nc)
    for v in ("beta_store1", "beta_outer", "beta_rate_outer", "w_mid", "accel_mid"):
        assert v in ds and "units" in ds[v].attrs
    assert ds.attrs["beta_peak_outer_deg"] > 0
    r = _cli("basins", "--case", str(case), "--speed", "15", "--grid", "2", "--duration", "1", "--json", "--quiet")
    assert r.returncode == 0, r.stderr
    sweep = tmp_path / "sweep.toml"
    sweep.write_text(MARCH + "[sweep]\nstore_spans = [0.29]\ngap_ratios = [0.5]\nspeeds = [15.0]\n"
                     "initial_conditions = [1]\nduration = 2.0\n")
    r = _cli("sweep", str(sweep), "--out", str(tmp_path / "out"), "--workers", "0", "--quiet")
    assert r.returncode == 0, r.stderr
    r = _cli("branches", "--case", str(case), "--speed-range", "18", "20", "--harmonics", "4", "--stability-every",
             "0", "--json")
    assert r.returncode == 0, r.stderr
    assert "onset_speed_m_s" in json.loads(r.stdout)
