"""Nastran bulk-data reader: field formats, continuations, INCLUDE, frames, refusals (docs/nastran.md)."""

import numpy as np
import pytest

from wingstore.config import ConfigError
from wingstore.nastran import NastranError, read_bdf
from wingstore.nastran.bdf import parse_real, read_bulk
from wingstore.nastran.f06 import read_f06
from wingstore.nastran.frames import frame_from_points

from pathlib import Path

BAH = Path(__file__).parent / "data" / "nastran_bah"


def _write(tmp_path, text, name="deck.bdf"):
    p = tmp_path / name
    p.parent.mkdir(parents=True, exist_ok=True)
    p.write_text(text)
    return p


def test_reals_in_every_nastran_spelling():
    for s, v in [("1.", 1.0), (".5", 0.5), ("-2.5E-3", -2.5e-3), ("1.0D+2", 100.0), ("1.0-3", 1e-3),
                 ("-7.+2", -700.0), ("+.25e1", 2.5), ("3E2", 300.0)]:
        assert parse_real(s) == pytest.approx(v, rel=1e-15), s
    for s in ("7", "abc", "1.0.0", "1_0.", "inf", "nan"):
        assert parse_real(s) is None, s


def test_fixed_free_large_field_and_continuations_give_the_same_cards(tmp_path):
    # the same four grids and one CONM2 written in each format
    def fx(*f):  # a fixed-format line: 8 columns a field
        return "".join(f"{x:<8s}" for x in f).rstrip() + "\n"

    def lg(first, *f):  # a large-field line: 8 columns, then 16 a field
        return f"{first:<8s}" + "".join(f"{x:>16s}" for x in f).rstrip() + "\n"

    fixed = (fx("GRID", "1", "0", "1.", "2.", "3.") + fx("GRID", "2", "", "1.-3", "-2.E0", ".5D+1")
             + fx("CONM2", "100", "1", "0", "1364.", ".1", "0.", "0.", "", "+C1")
             + fx("+C1", "1.", "0.", "2.E5", "3."))
    free = ("GRID,1,0,1.,2.,3.\n"
            "GRID,2,,1.-3,-2.E0,.5D+1\n"
            "CONM2,100,1,0,1364.,.1,0.,0.,,+C1\n"
            "+C1,1.,0.,2.E5,3.\n")
    large = (lg("GRID*", "1", "0", "1.", "2.") + lg("*", "3.")
             + lg("GRID*", "2", "", "1.-3", "-2.E0") + lg("*", ".5D+1")
             + lg("CONM2*", "100", "1", "0", "1364.") + lg("*", ".1", "0.", "0.", "")
             + lg("*", "1.", "0.", "2.E5", "3."))
    tabs = "GRID\t1\t0\t1.\t2.\t3.\nGRID\t2\t\t1.-3\t-2.E0\t.5D+1\nCONM2,100,1,0,1364.,.1,0.,0.,,+C1\n,1.,0.,2.E5,3.\n"
    decks = [read_bdf(_write(tmp_path, t, f"d{i}.bdf")) for i, t in enumerate((fixed, free, large, tabs))]
    for d in decks:
        assert np.allclose(d.positions, [[1.0, 2.0, 3.0], [1e-3, -2.0, 5.0]], rtol=0, atol=1e-15)
        (m,) = d.conm2
        assert m.mass == 1364.0 and np.allclose(m.offset, [0.1, 0, 0])
        # I11 = 1, I21 = 0, I22 = 2e5, I31 = 3 -> J13 = -I31 (Nastran's sign for products of inertia)
        assert m.inertia[0, 0] == 1.0 and m.inertia[1, 1] == 2e5 and m.inertia[0, 2] == -3.0 == m.inertia[2, 0]


def test_comments_and_case_control_are_kept_apart(tmp_path):
    d = read_bdf(_write(tmp_path, "SOL 145\nCEND\nSDAMPING = 7\nBEGIN BULK\n$ a comment\n"
                                  "GRID,1,,0.,0.,0. $ trailing comment\nTABDMP1,7,CRIT,,,,,,,+T\n"
                                  "+T,0.,.02,10.,.04,ENDT\nENDDATA\nGRID,2,,1.,1.,1.\n"))
    assert list(d.grid_ids) == [1]  # after ENDDATA nothing is read
    assert d.sol == "145" and d.case_control[0]["SDAM"] == "7"
    kind, xy = d.tabdmp1[7]
    assert kind == "CRIT" and np.allclose(xy, [[0, 0.02], [10, 0.04]])


def test_include_is_relative_to_the_including_file(tmp_path):
    _write(tmp_path, "INCLUDE 'more/b.inc'\nGRID,1,,1.,0.,0.\n", "sub/a.inc")
    _write(tmp_path, "GRID,2,,2.,0.,0.\n", "sub/more/b.inc")
    main = _write(tmp_path, "BEGIN BULK\nINCLUDE 'sub/a.inc'\nENDDATA\n")
    d = read_bdf(main)
    assert list(d.grid_ids) == [1, 2] and len(d.files) == 3


def test_missing_include_is_one_line_with_file_and_line(tmp_path):
    main = _write(tmp_path, "BEGIN BULK\nGRID,1,,1.,0.,0.\nINCLUDE 'nowhere.inc'\n")
    with pytest.raises(NastranError, match=r"deck\.bdf:3: INCLUDE: .*nowhere\.inc not found") as e:
        read_bdf(main)
    assert isinstance(e.value, ConfigError) and "\n" not in str(e.value)


def test_include_loop_is_refused(tmp_path):
    _write(tmp_path, "INCLUDE 'deck.bdf'\n", "a.inc")
    main = _write(tmp_path, "GRID,1,,1.,0.,0.\nINCLUDE 'a.inc'\n")
    with pytest.raises(NastranError, match="includes itself"):
        read_bdf(main)


@pytest.mark.parametrize("text, match", [
    ("GRID,1,,abc,0.,0.\n", r"deck\.bdf:1: GRID: field 3 \(X1\) 'ABC' is not a real number"),
    ("GRID,1,,0.,7,0.\n", r"deck\.bdf:1: GRID: field 4 \(X2\) '7' is not a real number \(write 7\.\)"),
    ("GRID,1,,0.,0.,0.\nGRID,1,,1.,0.,0.\n", r"deck\.bdf:2: GRID: GRID 1 defined twice \(also at .*deck\.bdf:1\)"),
    ("GRID,1,5,0.,0.,0.\n", r"deck\.bdf:1: GRID: CP 5 is not a defined coordinate system"),
    ("GRID,1,5,0.,0.,0.\nCORD3G,5,EQN,1\n", r"CP 5 is not a defined coordinate system \(CORD3G/CORD3R are not read\)"),
    ("GRID,1,,0.,0.,0.\nCAERO2,10,20,,4\n", r"deck\.bdf:2: CAERO2: slender bodies are not read"),
    ("GRID,1,,0.,0.,0.\nCAERO1,10,20,,4,2,,,1,+C\n+C,0.,0.,0.,1.,0.,1.,0.,1.\n", r"deck\.bdf:2: CAERO1: PAERO1 20 is not defined"),
    ("GRID,1,,0.,0.,0.\nSPLINE5,1,2\n", r"SPLINE5: attachment-flexibility splines are not read"),
    ("CORD2R,3,4,0.,0.,0.,0.,0.,1.,+C\n+C,1.,0.,0.\nCORD2R,4,3,0.,0.,0.,0.,0.,1.,+D\n+D,1.,0.,0.\n",
     r"coordinate system 3 is defined through itself"),
    ("CORD2R,3,,0.,0.,0.,0.,0.,1.,+C\n+C,0.,0.,2.\n", r"CORD2R: coordinate system 3: its three points do not define axes"),
    ("GRID,1,,0.,0.,0.,,,,,,,,9\n", r"GRID: more than 8 data fields on a free-field line"),
    ("GRID,1,,0.,0.,0.\nSET1,5,1,THRU\n", r"SET1: field 3 \(G\): THRU needs a number on each side"),
])
def test_malformed_or_unreadable_card_is_refused_in_one_line(tmp_path, text, match):
    with pytest.raises(NastranError, match=match) as e:
        read_bdf(_write(tmp_path, text))
    assert "\n" not in str(e.value)


def test_cards_the_import_does_not_need_are_not_interpreted(tmp_path):
    d = read_bdf(_write(tmp_path, "GRID,1,,0.,0.,0.\nCBAR,101,not-a-number,x,y\nPBAR,junk\nRBE2,2,3,123456,7\n"))
    assert list(d.grid_ids) == [1]


def test_op2_gets_a_pointer_to_what_is_read(tmp_path):
    p = tmp_path / "run.op2"
    p.write_bytes(b"\x00\x01")
    for reader in (read_bulk, read_f06):
        with pytest.raises(NastranError, match=r"run\.op2: OP2: .*F06.*OPPHIPA.*HDF5"):
            reader(p)


def test_frames_rectangular_cylindrical_spherical_and_cord1(tmp_path):
    # CORD2R 1: origin (1, 2, 3), z along basic y, x along basic -x  ->  y along basic z... (right-handed)
    # CORD2C 2 defined in CORD2R 1; CORD2S 3 in basic; CORD1R 4 on three grids
    text = ("CORD2R,1,,1.,2.,3.,1.,3.,3.,+A\n+A,0.,2.,3.\n"
            "CORD2C,2,1,0.,0.,1.,0.,0.,2.,+B\n+B,1.,0.,1.\n"
            "CORD2S,3,,0.,0.,0.,0.,0.,1.,+S\n+S,1.,0.,0.\n"
            "GRID,10,1,1.,2.,3.\nGRID,11,2,2.,90.,.5\nGRID,12,3,2.,90.,90.\nGRID,13,3,1.,0.,0.\n"
            "GRID,20,,0.,0.,0.\nGRID,21,,0.,0.,5.\nGRID,22,,0.,3.,0.\nCORD1R,4,20,21,22\nGRID,14,4,1.,0.,0.,4\n")
    d = read_bdf(_write(tmp_path, text))
    pos = {int(g): d.positions[i] for i, g in enumerate(d.grid_ids)}
    f1 = d.frames[1]
    ex, ey, ez = f1.axes.T
    assert np.allclose(ez, [0, 1, 0]) and np.allclose(ex, [-1, 0, 0]) and np.allclose(ey, np.cross(ez, ex))
    assert np.allclose(pos[10], [1, 2, 3] + 1 * ex + 2 * ey + 3 * ez)
    # cylindrical 2: origin at frame-1 point (0, 0, 1), axes of frame 1; R = 2, θ = 90°, z = .5
    o2 = f1.to_basic([0.0, 0.0, 1.0])
    assert np.allclose(pos[11], o2 + 2.0 * ey + 0.5 * ez)
    # spherical 3 = basic axes: R = 2, θ = 90° from z, φ = 90° -> (0, 2, 0); θ = 0 -> on z
    assert np.allclose(pos[12], [0, 2, 0], atol=1e-12) and np.allclose(pos[13], [0, 0, 1])
    # CORD1R on grids: origin 20, z toward 21, x-z plane through 22 -> x = basic y, y = -basic x
    assert np.allclose(d.frames[4].axes, [[0, -1, 0], [1, 0, 0], [0, 0, 1]])
    assert np.allclose(pos[14], [0, 1, 0])
    # a grid's displacement frame (CD): the columns of its basis
    assert np.allclose(d.displacement_basis(14), d.frames[4].axes)
    # cylindrical displacement directions at θ = 90°: e_R = frame y, e_θ = -frame x
    B = d.frames[2].basis_at(pos[11])
    assert np.allclose(B[:, 0], ey) and np.allclose(B[:, 1], -ex) and np.allclose(B[:, 2], ez)


def test_frame_from_points_is_orthonormal_and_right_handed():
    rng = np.random.default_rng(3)
    for _ in range(20):
        a, b, c = rng.normal(size=(3, 3))
        f = frame_from_points(1, "R", a, b, c)
        assert np.allclose(f.axes.T @ f.axes, np.eye(3), atol=1e-12) and np.isclose(np.linalg.det(f.axes), 1.0)


def test_flfact_thru_gives_the_velocities_nastran_ran(tmp_path):
    # FLFACT,6,30.,THRU,450.,30 in the BAH deck: the velocities Nastran printed in its FLUTTER SUMMARY
    d = read_bdf(BAH / "bah_plane.bdf")
    v_deck = np.array(d.flutter[502].velocity)
    f06 = read_f06(BAH / "bah_plane.f06")
    pts = f06.flutter_points(subcase=2)
    assert len(v_deck) == 30
    # F06 prints 8 significant digits
    assert np.allclose(pts[0].velocity, v_deck, rtol=1e-7)
    assert d.flutter[502].mach == (0.2,) and d.flutter[502].density_ratio == (1.0,)
