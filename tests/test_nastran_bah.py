"""The BAH wing with its tail (public MSC Nastran example, tests/data/nastran_bah): modes, masses, frames,
splined box motions against Nastran's own printed box displacements, the flutter summary, the modal file."""

import json
import time
from pathlib import Path

import numpy as np
import pytest

from wingstore.io.results import missing_metadata
from wingstore.nastran import NastranError, read_bdf
from wingstore.nastran.f06 import read_f06
from wingstore.nastran.modal import (conm2_mass_matrix, import_nastran, modal_dataset, printed_box_agreement,
                                     read_modal, write_modal)

BAH = Path(__file__).parent / "data" / "nastran_bah"
DECK = BAH / "modes_f06" / "BAH_Plane.bdf"
MODES = BAH / "modes_f06" / "BAH_Plane.f06"
# frequencies of the REAL EIGENVALUES table [Hz] (the data README's reference numbers, 5 digits)
F_REF = [0.0, 0.0, 2.4540, 3.7540, 8.7026, 9.0022, 14.5067, 22.1591, 24.2532, 32.0906]
# the F06 prints 7 significant digits: a product of two printed numbers is good to about 1e-6
PRINT = 1e-6


@pytest.fixture(scope="module")
def ac():
    return import_nastran(DECK, MODES)


def test_license_notice_is_kept_beside_the_data():
    text = (BAH / "LICENSE-pyNastran.md").read_text()
    assert "Steven Doyle" in text and "Redistribution" in text


def test_ten_modes_read_with_the_eigenvalue_table_frequencies(ac):
    assert ac.n_modes == 10 and list(ac.mode) == list(range(1, 11))
    assert np.allclose(ac.frequency_hz, F_REF, rtol=0, atol=5e-5)
    # the eigenvector headers print the frequency again: the same numbers
    shapes = read_f06(MODES).mode_shapes()
    assert np.allclose([s.cycles for s in shapes], ac.frequency_hz, rtol=1e-7)
    assert np.allclose(ac.generalized_mass, 1.0) and np.all(ac.modal_damping == 0.0)
    assert ac.mode_shape.shape == (10, 20, 6) and list(ac.point_id) == list(range(1, 21))


def test_phi_T_M_phi_is_identity_with_the_decks_conm2_masses(ac):
    """The stick model's mass is lumped in 11 CONM2: 7864.8 kg with I22 = 2e5 kg m² at the root axis point,
    and the wing masses at the forward and aft points (tied by RBE2 to the axis points); no offsets."""
    deck = read_bdf(DECK)
    assert len(deck.conm2) == 11 and sum(c.mass for c in deck.conm2) == pytest.approx(18947.36, rel=1e-12)
    M = conm2_mass_matrix(deck, ac.point_id)
    Phi = ac.mode_shape.reshape(10, -1)
    gm = Phi @ M @ Phi.T
    assert np.abs(gm - np.eye(10)).max() < PRINT


def test_conm2_offset_and_inertia_enter_the_mass_matrix_as_a_rigid_body(tmp_path):
    # an offset mass seen from its grid: the rigid motion u = t + θ × r has kinetic energy ½ m |u|² + ½ θᵀJθ
    p = tmp_path / "m.bdf"
    p.write_text("GRID,1,,0.,0.,0.\nCORD2R,5,,0.,0.,0.,0.,0.,1.,+C\n+C,0.,1.,0.\n"
                 "CONM2,1,1,5,3.,.2,-.4,.7,,+M\n+M,2.,.1,3.,.2,.3,4.\n")
    deck = read_bdf(p)
    M = conm2_mass_matrix(deck, [1])
    T = deck.frames[5].axes
    r = T @ np.array([0.2, -0.4, 0.7])
    J = T @ np.array([[2.0, -0.1, -0.2], [-0.1, 3.0, -0.3], [-0.2, -0.3, 4.0]]) @ T.T
    rng = np.random.default_rng(0)
    for _ in range(5):
        q = rng.normal(size=6)
        v = q[:3] + np.cross(q[3:], r)
        assert q @ M @ q == pytest.approx(3.0 * v @ v + q[3:] @ J @ q[3:], rel=1e-12)


def test_aero_frame_flips_x_and_z_and_the_tail_is_half_a_metre_below(ac):
    assert np.allclose(ac.aero_axes, np.diag([-1.0, 1.0, -1.0]))
    assert ac.refc == 4.0 and ac.rhoref == 1.225 and ac.symxz == 1
    wing, tail = ac.box_panel == 601, ac.box_panel == 901
    assert wing.sum() == 200 and tail.sum() == 28
    # CAERO1 601 point 1 is (-2, 0, 0) in ACSID 2 -> basic (2, 0, 0); the tail's (-2, 0, 0) in CORD2R 3
    # (origin (-13, 0, -0.5), x and z flipped) -> basic (-11, 0, -0.5)
    assert np.allclose(ac.box_corners[wing][0, 0], [2.0, 0.0, 0.0])
    assert np.allclose(ac.box_corners[tail][0, 0], [-11.0, 0.0, -0.5])
    assert np.allclose(ac.box_centre[wing][:, 2], 0.0) and np.allclose(ac.box_centre[tail][:, 2], -0.5)
    # chords run along the aerodynamic x axis, i.e. toward basic -x; the wing tip chord is 2.5 m at y = 12.7 m
    tip = ac.box_corners[wing].reshape(20, 10, 4, 3)[-1]
    assert np.isclose(tip[0, 3, 0] - tip[-1, 2, 0], 2.5) and np.allclose(tip[:, 3, 1], 12.7)


def test_box_centres_move_as_nastran_prints_them_in_the_rigid_modes(ac):
    """Modes 1 and 2 are rigid (plunge and pitch): every point moves u = t + θ × (x - x_1). The motion of grid 1
    at our box centres must equal what Nastran printed at its aerodynamic points (independent of the spline)."""
    x1 = ac.point_xyz[0]
    for k in (0, 1):
        t, th = ac.mode_shape[k, 0, :3], ac.mode_shape[k, 0, 3:]
        rigid = t + np.cross(th, ac.box_centre - x1)
        w_rigid = np.einsum("bi,bi->b", rigid, ac.box_normal)
        w_print = np.einsum("bi,bi->b", ac.box_motion_printed[k, :, :3], ac.box_normal)
        assert np.abs(w_rigid - w_print).max() < PRINT * np.abs(w_print).max()


def test_spline2_box_motions_equal_nastrans_printed_aerodynamic_points(ac):
    """SPLINE2 (beam spline with rotational attachment, DZ = 0 on the wing, DZ = 1 on the tail) carried to the
    228 box centres: the normal displacement and the pitch rotation Nastran printed with PARAM,OPPHIPA,1, for all
    ten modes, within the print precision (worst 4.4e-7 of each mode's largest value)."""
    assert np.all(ac.box_spline > 0)
    assert printed_box_agreement(ac) < PRINT


def test_flutter_summary_has_nastrans_pk_flutter_point():
    """SOL 145 PK at M = 0.2, rho = 1.225 (subcase 2): damping crosses zero between 392.07 and 406.55 m/s on the
    branch that starts at 3.75 Hz; V_f = 394.0 m/s, f_f = 3.178 Hz (the data README, read from this F06)."""
    pts = read_f06(BAH / "bah_plane.f06").flutter_points(subcase=2)
    assert len(pts) == 10 and all(p.mach == 0.2 and p.method == "PK" for p in pts)
    found = []
    for p in pts:
        g, v, f = p.damping, p.velocity, p.frequency
        # a crossing from clear damping (g < -1e-3: not the in-plane mode's round-off of +-1e-5) into growth
        for i in np.flatnonzero((g[:-1] < -1e-3) & (g[1:] >= 0) & (f[:-1] > 0.5)):
            s = -g[i] / (g[i + 1] - g[i])
            found.append((v[i] + s * (v[i + 1] - v[i]), f[i] + s * (f[i + 1] - f[i]), f[0]))
    vf, ff, f0 = min(found)
    assert vf == pytest.approx(394.0, abs=0.5) and ff == pytest.approx(3.178, abs=0.005)
    assert f0 == pytest.approx(3.75, abs=0.05)


def test_an_f06_without_eigenvectors_is_refused_with_what_to_print():
    with pytest.raises(NastranError, match=r"bah_plane\.f06: no REAL EIGENVECTOR tables .*DISP\(PRINT\)=ALL.*OPPHIPA"):
        import_nastran(BAH / "bah_plane.bdf", BAH / "bah_plane.f06")


def test_modal_file_is_documented_and_round_trips(ac, tmp_path):
    ds = modal_dataset(ac)
    assert missing_metadata(ds) == []
    out = write_modal(ac, tmp_path / "aircraft.nc")
    back = read_modal(out)
    for name in ("point_xyz", "mode_shape", "frequency_hz", "box_corners", "box_motion", "aero_axes",
                 "spline_points", "box_id"):
        assert np.array_equal(getattr(back, name), getattr(ac, name), equal_nan=True), name
    assert back.symxz == 1 and list(back.spline_kind) == ["SPLINE2", "SPLINE2"]
    assert json.loads(back.attrs["flutter_cards_json"])["501"]["method"] == "PK"


def test_import_budget():
    t0 = time.perf_counter()
    import_nastran(DECK, MODES)
    assert time.perf_counter() - t0 < 5.0


def test_cli_import_nastran(tmp_path):
    from wingstore.cli import main

    out = tmp_path / "aircraft.nc"
    main(["import-nastran", str(DECK), "--modes", str(MODES), "--out", str(out), "--json"])
    assert out.exists()
    assert read_modal(out).n_modes == 10


def test_cli_refuses_a_bad_deck_in_one_line_and_writes_nothing(tmp_path, capsys):
    from wingstore.cli import main

    bad = tmp_path / "bad.bdf"
    bad.write_text("BEGIN BULK\nGRID,1,,0.,x,0.\n")
    out = tmp_path / "aircraft.nc"
    with pytest.raises(SystemExit) as e:
        main(["import-nastran", str(bad), "--modes", str(MODES), "--out", str(out)])
    err = capsys.readouterr().err.strip()
    assert e.value.code == 2 and not out.exists()
    assert err.count("\n") == 0 and "bad.bdf:2: GRID: field 4 (X2) 'X' is not a real number" in err


def test_cli_refuses_a_flutter_card_the_deck_does_not_have(tmp_path, capsys):
    from wingstore.cli import main

    with pytest.raises(SystemExit) as e:
        main(["import-nastran", str(DECK), "--modes", str(MODES), "--out", str(tmp_path / "a.nc"), "--flutter", "7"])
    err = capsys.readouterr().err.strip()
    assert e.value.code == 2 and err.count("\n") == 0 and "FLUTTER 7 is not in the deck (FLUTTER cards: [501])" in err


@pytest.mark.slow
def test_cli_runs_the_decks_mach_02_flutter_card_on_the_same_models_modes(tmp_path, capsys):
    """bah_plane.bdf (FLUTTER 502: PK, M = 0.2, 30-450 m/s) is the same model as the modes run's deck (its INCLUDEd
    structure, aerodynamics and splines are identical files): its modes come from that run's F06. Measured
    405.5 m/s (+2.9 %, as test_bah_pk_flutter_on_the_decks_boxes; bound: the required 5 %)."""
    from wingstore.cli import main

    main(["import-nastran", str(BAH / "bah_plane.bdf"), "--modes", str(MODES), "--out", str(tmp_path / "a.nc"),
          "--flutter", "502", "--json"])
    out = json.loads(capsys.readouterr().out)
    assert "not matched" in out["flutter_note"]
    (c,) = out["flutter"][0]["crossings"]
    assert c["mode"] == 4 and abs(c["speed_m_s"] / 394.0 - 1) < 0.05


def _write_msc_h5(path, f06):
    """The BAH modes written in MSC's HDF5 layout (the tables an MSC run writes with MDLPRM,HDF5)."""
    import h5py

    shapes = f06.mode_shapes()
    tab = f06.eigenvalue_table()
    vdt = np.dtype([(c, "<i8" if c in ("ID", "DOMAIN_ID") else "<f8") for c in
                    ("ID", "X", "Y", "Z", "RX", "RY", "RZ", "DOMAIN_ID")])
    rows = []
    for d, s in enumerate(shapes, start=1):
        for pid, v in zip(s.point_ids, s.values):
            rows.append((pid, *v, d))
    ddt = np.dtype([("ID", "<i8"), ("SUBCASE", "<i8"), ("STEP", "<i8"), ("ANALYSIS", "<i8"),
                    ("TIME_FREQ_EIGR", "<f8"), ("EIGI", "<f8"), ("MODE", "<i8")])
    doms = [(d, 1, 0, 2, tab.eigenvalue[d - 1], 0.0, s.mode) for d, s in enumerate(shapes, start=1)]
    doms.append((99, 1, 0, 2, 0.0, 0.0, 0))
    edt = np.dtype([("MODE", "<i8"), ("ORDER", "<i8"), ("EIGEN", "<f8"), ("OMEGA", "<f8"), ("FREQ", "<f8"),
                    ("MASS", "<f8"), ("STIFF", "<f8"), ("DOMAIN_ID", "<i8")])
    eig = [(m, m, e, r, c, g, k, 99) for m, e, r, c, g, k in zip(tab.mode, tab.eigenvalue, tab.radians, tab.cycles,
                                                                  tab.generalized_mass, tab.generalized_stiffness)]
    with h5py.File(path, "w") as f:
        f.create_dataset("/NASTRAN/RESULT/NODAL/EIGENVECTOR", data=np.array(rows, dtype=vdt))
        f.create_dataset("/NASTRAN/RESULT/DOMAINS", data=np.array(doms, dtype=ddt))
        f.create_dataset("/NASTRAN/RESULT/SUMMARY/EIGENVALUE", data=np.array(eig, dtype=edt))


def test_hdf5_modes_import_as_the_f06_ones(ac, tmp_path):
    """MSC's HDF5 tables (written here in MSC's layout from the F06's numbers: no MSC HDF5 file of this model
    is public) give the same aircraft as the F06."""
    h5 = tmp_path / "bah.h5"
    _write_msc_h5(h5, read_f06(MODES))
    b = import_nastran(DECK, h5)
    assert np.array_equal(b.mode_shape, ac.mode_shape) and np.array_equal(b.frequency_hz, ac.frequency_hz)
    assert np.array_equal(b.box_motion_printed, ac.box_motion_printed, equal_nan=True)
    with pytest.raises(NastranError, match=r"bah\.h5: no /NASTRAN/RESULT/DOMAINS"):
        import h5py

        with h5py.File(h5, "w") as f:
            f.create_dataset("/NASTRAN/RESULT/NODAL/EIGENVECTOR", data=np.zeros(3))
        import_nastran(DECK, h5)
