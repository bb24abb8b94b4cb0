"""General planform: the delta unchanged, geometry, stores anywhere, validity refusals, commands on new wings."""

import json

import numpy as np
import pytest
from conftest import run_cli

from wingstore.aero.lattice import planform_lattice, vortex_lattice
from wingstore.casefile import CaseFileError, loads_study
from wingstore.config import ConfigError, Lattice, ModelConfig, Planform, Plate, Store
from wingstore.geometry import accelerometer_point, plate_mesh, store_points, tip_point
from wingstore.structure.plate import plate_modes

C = 0.381
RECT = Planform(root_chord=C, tip_chord=C, semi_span=2 * C, sweep_deg=0.0, clamp_start=0.0, clamp_end=C)
SWEPT = Planform(root_chord=C, tip_chord=0.5 * C, semi_span=1.5 * C, sweep_deg=30.0, clamp_start=0.0, clamp_end=C)


# --- the paper's delta is today's mesh and lattice --------------------------------------------------------------

def test_delta_defaults_and_derived_geometry():
    p = Planform()
    assert p.is_paper_delta and p.half_span == p.root_chord and p.tip_le_x == p.root_chord
    assert p.area == 0.5 * C**2 and p.aspect_ratio == 4.0
    assert np.array_equal(tip_point(p), [C, C]) and np.array_equal(accelerometer_point(p), [C, C / 2])


def test_delta_mesh_is_the_structured_one():
    """Vertices (i/n, j/n), j <= i, n² right triangles of the legs 1/n: the mesh of the paper's model."""
    n = 12
    m = plate_mesh(Planform(), n)
    i, j = np.tril_indices(n + 1)
    assert np.array_equal(m.points, np.vstack([i / n, j / n]))
    P = m.points[:, m.triangles]
    area = 0.5 * ((P[0, 1] - P[0, 0]) * (P[1, 2] - P[1, 0]) - (P[0, 2] - P[0, 0]) * (P[1, 1] - P[1, 0]))
    assert m.triangles.shape[1] == n * n and np.allclose(np.abs(area), 0.5 / n**2, rtol=1e-12)


def test_general_mesher_would_move_the_delta(monkeypatch):
    """The row mesh on the delta has the same vertices but other diagonals: frequencies within 0.5 %, not equal.
    That is why the delta keeps its own mesh (today's numbers to round-off)."""
    a = plate_mesh(Planform(), 16)
    b = plate_mesh(Planform(), 16, paper_delta=False)
    assert {tuple(v) for v in a.points.T.round(12)} == {tuple(v) for v in b.points.T.round(12)}
    fa = plate_modes(Planform(), Plate(mesh_divisions=16), n_modes=5).omega
    from wingstore.structure import plate as plate_module

    monkeypatch.setattr(plate_module, "plate_mesh", lambda p, n: plate_mesh(p, n, paper_delta=False))
    fb = plate_modes(Planform(), Plate(mesh_divisions=16), n_modes=5).omega
    rel = np.abs(fb / fa - 1)
    assert rel.max() < 5e-3 and rel.max() > 1e-8


def test_delta_lattice_kept_and_general_lattice_agrees_to_round_off():
    p, lat = Planform(), Lattice()
    a = planform_lattice(p, lat)
    b = planform_lattice(p, lat, paper_delta=False)
    assert (a.n_wing, a.n_wake) == (120, 525) and np.isclose(a.area.sum(), p.area, rtol=1e-14)
    for f in ("strip", "x_vortex", "x_colloc", "x_centre", "area", "strip_y", "strip_te"):
        assert np.allclose(getattr(a, f), getattr(b, f), rtol=0, atol=1e-15 * C), f


# --- geometry of other planforms --------------------------------------------------------------------------------

@pytest.mark.parametrize("p", [RECT, SWEPT], ids=["rectangle", "swept-tapered"])
def test_mesh_and_lattice_cover_the_planform(p):
    m = plate_mesh(p, 12)
    P = m.points[:, m.triangles] * C
    area = 0.5 * np.abs((P[0, 1] - P[0, 0]) * (P[1, 2] - P[1, 0]) - (P[0, 2] - P[0, 0]) * (P[1, 1] - P[1, 0]))
    assert np.isclose(area.sum(), p.area, rtol=1e-12) and area.min() > 0.05 * area.mean()
    assert p.contains(*(m.points * C)).all()
    g = planform_lattice(p, Lattice(km=10, wake_rows=5))
    assert np.isclose(g.area.sum(), p.area, rtol=1e-12)
    assert p.contains(g.x_vortex, g.y_mid).all() and p.contains(g.x_colloc, g.y_mid).all()
    assert np.allclose(g.strip_te, p.trailing_edge(g.strip_y.mean(axis=1)))
    z = np.abs(vortex_lattice(g).eigenvalues())
    assert z.max() < 1.0  # the lattice is stable on this planform too


def test_sensors_follow_the_planform():
    assert np.allclose(tip_point(SWEPT), [SWEPT.tip_le_x + 0.5 * C, 1.5 * C])
    assert np.allclose(accelerometer_point(SWEPT), [SWEPT.trailing_edge(0.75 * C), 0.75 * C])


def test_store_anywhere_on_the_planform():
    s = Store(span_fraction=0.5, chord_fraction=0.25)
    p = store_points(RECT, s)
    assert np.allclose(p, [[0.25 * C, 0.25 * C + s.e2], [C, C]])
    q = store_points(SWEPT, s)
    y = 0.75 * C
    assert np.allclose(q[:, 0], [SWEPT.leading_edge(y) + 0.25 * SWEPT.chord(y), y])
    with pytest.raises(ConfigError, match="behind the trailing edge"):
        ModelConfig(planform=RECT, store=Store(span_fraction=0.5, chord_fraction=0.9))


def test_thickness_taper_uniform_is_no_taper():
    a = plate_modes(RECT, Plate(mesh_divisions=8), n_modes=3).omega
    b = plate_modes(RECT, Plate(mesh_divisions=8, tip_thickness=Plate().thickness), n_modes=3).omega
    assert np.allclose(a, b, rtol=1e-8)


# --- validity: refused before any work, one line, file:line:key ------------------------------------------------

@pytest.mark.parametrize("text,where", [
    ("[planform]\nroot_chord = 0.4\ntip_chord = -0.1\n", "case.toml:3: planform.tip_chord"),
    ("[planform]\nsweep_deg = 80.0\n", "case.toml:2: planform.sweep_deg"),
    ("[planform]\nclamp_end = 0.5\n", "case.toml:2: planform.clamp_end"),
    ("[planform]\ntip_chord = 0.001\n", "case.toml:2: planform.tip_chord"),
    ("[planform]\ntip_chord = 0.381\nsweep_deg = 0.0\nsemi_span = 0.05\n", "case.toml:4: planform.semi_span"),
    ("[planform]\ntip_chord = 0.381\nsemi_span = 0.762\nsweep_deg = 0.0\n[store]\nchord_fraction = 0.9\n",
     "case.toml:6: store.chord_fraction"),  # e2 fits a chord only with the fore attachment further forward
    ("[planform]\ntip_chord = 0.381\nsemi_span = 1.524\nsweep_deg = 0.0\n[lattice]\nkm = 40\n",
     "case.toml:6: lattice.km"),
    ("[[store]]\nspan_fraction = 0.29\n[[store]]\nspan_fraction = 0.29\n", "case.toml:4: store.span_fraction"),
    ("[plate]\ntip_thickness = 1e-5\n", "case.toml:2: plate.tip_thickness"),
    ("[store]\nspan_fraction = 0.29\n[sweep]\nstore_spans = [0.29, 0.8]\n", "case.toml:4: sweep.store_spans: 0.8"),
])
def test_bad_planforms_refused_in_one_line(text, where):
    with pytest.raises(CaseFileError) as e:
        loads_study(text, name="case.toml")
    msg = str(e.value)
    assert msg.startswith(where) and "\n" not in msg


def test_one_store_array_table_is_the_store_table():
    a = loads_study("[[store]]\nspan_fraction = 0.42\n").model.store
    b = loads_study("[store]\nspan_fraction = 0.42\n").model.store
    assert a == b and a.span_fraction == 0.42


def test_new_keys_round_trip_through_the_case_file():
    from wingstore.casefile import dumps_study
    from wingstore.config import Study

    text = ("[planform]\nroot_chord = 0.3\ntip_chord = 0.15\nsemi_span = 0.5\nsweep_deg = 20.0\nclamp_start = 0.0\n"
            "clamp_end = 0.3\n[plate]\ntip_thickness = 1e-3\n[store]\nspan_fraction = 0.4\nchord_fraction = 0.2\n")
    st = loads_study(text)
    assert st.model.planform.tip_chord == 0.15 and st.model.plate.tip_thickness == 1e-3
    assert loads_study(dumps_study(st)) == st
    assert loads_study(dumps_study(Study())) == Study()  # semi_span = None (the delta's b = c) stays omitted


# --- the commands on new wings (small sizes) ---------------------------------------------------------------------

SMALL = "[plate]\nmesh_divisions = 8\nn_modes = 4\nin_plane_modes = 20\n[lattice]\nkm = 6\nwake_rows = 8\n" \
        "[rom]\nn_modes = 4\n"


@pytest.mark.parametrize("planform", [
    "[planform]\ntip_chord = 0.381\nsemi_span = 0.762\nsweep_deg = 0.0\nclamp_start = 0.0\nclamp_end = 0.381\n",
    "[planform]\ntip_chord = 0.19\nsemi_span = 0.57\nsweep_deg = 30.0\nclamp_start = 0.0\nclamp_end = 0.381\n",
], ids=["rectangle", "swept-tapered"])
def test_modes_and_aero_commands(tmp_path, planform):
    case = tmp_path / "w.toml"
    # each command takes the keys it uses (every other key is refused): the plate and store for modes, the lattice
    # and its ROM for aero
    case.write_text(planform + "[plate]\nmesh_divisions = 8\nn_modes = 4\n[store]\nspan_fraction = 0.5\n"
                    "chord_fraction = 0.2\n")
    r = run_cli("modes", "--case", case, "--json")
    assert r.returncode == 0, r.stderr
    f = json.loads(r.stdout)["plate_frequencies_hz"]
    assert len(f) == 4 and np.all(np.diff(f) > 0) and f[0] > 0
    case.write_text(planform + "[lattice]\nkm = 6\nwake_rows = 8\n[rom]\nn_modes = 4\n")
    r = run_cli("aero", "--case", case, "--json")
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    assert 1.5 < out["steady_lift_slope_per_rad"] < 5.0 and out["max_abs_eigenvalue"] < 1.0


def test_tapered_plate_refuses_the_nonlinear_plate():
    """The membrane of a tapered plate is not implemented: refused in one line rather than silently uniform."""
    from wingstore.model import build_model

    cfg = ModelConfig(planform=RECT, plate=Plate(mesh_divisions=6, n_modes=3, tip_thickness=1e-3,
                                                 in_plane_modes=10), lattice=Lattice(km=4, wake_rows=4), store=None)
    m = build_model(cfg)
    assert m.wing.modes.n_modes == 3
    with pytest.raises(ConfigError, match="^plate.tip_thickness: the nonlinear plate"):
        m.cubic


@pytest.mark.parametrize("p", [Planform(root_chord=C, tip_chord=C, semi_span=0.5, sweep_deg=0.0, clamp_start=0.0,
                                        clamp_end=C), SWEPT], ids=["rectangle", "swept-tapered"])
def test_flutter_rom_matches_full_lattice(p):
    """A store off the leading edge (y_s = 0.6 b, 10 % chord) on new wings, small sizes: the rate-corrected
    ROM's flutter speed within 1 % of the full lattice's (measured 0.11 % and 0.02 %; the paper's static ROM
    is 1.2 % and 1.8 % high here)."""
    from wingstore.analysis.flutter import flutter_speed
    from wingstore.config import ROM
    from wingstore.model import build_model

    cfg = ModelConfig(planform=p, plate=Plate(mesh_divisions=10, n_modes=6, in_plane_modes=30),
                      lattice=Lattice(km=8, wake_rows=16), rom=ROM(n_modes=9, correction="rate"),
                      store=Store(span_fraction=0.6, chord_fraction=0.1))
    m = build_model(cfg)
    rom, full = flutter_speed(m), flutter_speed(m, full_lattice=True)
    assert rom.speed is not None and full.speed is not None and 2.0 < full.speed < 60.0
    assert abs(rom.speed / full.speed - 1) < 0.01
