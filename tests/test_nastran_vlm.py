"""The ring lattice on CAERO1 boxes (docs/nastran.md): the steady limit equals the project's planar horseshoe
lattice, the 2-D limit equals Theodorsen, and PK flutter of the BAH model against Nastran's SOL 145."""

import dataclasses
from pathlib import Path

import numpy as np
import pytest
from scipy.special import hankel2

from wingstore.aero.lattice import horseshoe_kernel
from wingstore.nastran.modal import import_nastran
from wingstore.nastran.vlm import gaf, ring_lattice, segment_velocity

BAH = Path(__file__).parent / "data" / "nastran_bah"


@pytest.fixture(scope="module")
def bah():
    return import_nastran(BAH / "modes_f06" / "BAH_Plane.bdf", BAH / "modes_f06" / "BAH_Plane.f06")


def _rect(ac, chord, semispan, ns, nc, *, spacing="cos"):
    """The BAH aircraft's data with one rectangular panel in its aerodynamic frame (z = 0) instead."""
    A, o = ac.aero_axes, ac.aero_origin
    if spacing == "cos":  # finer toward the tip, where the load falls to zero
        y = semispan * np.sin(0.5 * np.pi * np.linspace(0.0, 1.0, ns + 1))
    else:
        y = np.linspace(0.0, semispan, ns + 1)
    x = np.linspace(0.0, chord, nc + 1)
    corners = []
    for s in range(ns):
        for c in range(nc):
            corners.append([[x[c], y[s], 0], [x[c + 1], y[s], 0], [x[c + 1], y[s + 1], 0], [x[c], y[s + 1], 0]])
    corners = np.array(corners, dtype=float) @ A.T + o  # aero -> basic
    nb = ns * nc
    return dataclasses.replace(
        ac, box_id=np.arange(nb) + 1, box_panel=np.full(nb, 1), box_corners=corners,
        box_centre=corners.mean(axis=1), box_normal=np.tile(A[:, 2], (nb, 1)), box_spline=np.ones(nb, int),
        panel_id=np.array([1]), panel_nspan=np.array([ns]), panel_nchord=np.array([nc]), refc=chord), y, x


def test_segment_velocity_is_biot_savart():
    # an infinitely long line (a long segment): |v| = 1/(2π h), direction by the right-hand rule
    v = segment_velocity(np.array([0.0, 0.0, 2.0]), np.array([-1e6, 0.0, 0.0]), np.array([1e6, 0.0, 0.0]))
    assert np.allclose(v, [0.0, -1.0 / (4 * np.pi), 0.0], rtol=1e-9)
    # on the segment's line: zero (no singular self-induction)
    assert np.all(segment_velocity(np.array([2.0, 0, 0]), np.zeros(3), np.array([1.0, 0, 0])) == 0.0)


def test_steady_rings_equal_the_projects_planar_horseshoes(bah):
    """At k = 0 the wake rings carry the trailing ring's strength: rings telescope into horseshoes with their
    bound segments on the rings' leading segments. The ring influence matrix times the strip-wise running sum
    must equal the horseshoe matrix built with wingstore.aero.lattice.horseshoe_kernel (planar, wall image)."""
    ac, y, x = _rect(bah, 1.0, 3.0, 6, 4, spacing="lin")
    lat = ring_lattice(ac)
    A0 = lat.aic(0.0).real
    nc = 4
    L = np.zeros_like(A0)  # Γ_ring = running sum of horseshoe strengths along each strip
    for s in range(6):
        for c in range(nc):
            L[s * nc + c, s * nc:s * nc + c + 1] = 1.0
    cp = lat.colloc
    xb = lat.quarter[:, 0]
    ya = np.repeat(y[:-1], nc)
    yb = np.repeat(y[1:], nc)
    H = horseshoe_kernel(cp[:, None, 0], cp[:, None, 1], xb[None, :], ya[None, :], yb[None, :])
    H += horseshoe_kernel(cp[:, None, 0], cp[:, None, 1], xb[None, :], -yb[None, :], -ya[None, :])
    # horseshoe_kernel gives the upward (+z) velocity; the aerodynamic frame's normal is +z
    assert np.allclose(A0 @ L, H, rtol=1e-9, atol=1e-11)


def test_two_dimensional_limit_is_theodorsen(bah):
    """A rectangular wing of aspect ratio 40 (semi-span 20 chords with SYMXZ) plunging: the lift of the root
    strip per unit span tends to Theodorsen's L/q = h (2π k² - 4π i k C(k)), b the semichord, k = ωb/U.
    Measured with 8 boxes a chord, the boxes' doublet loads: 0.9 %, 1.8 %, 1.9 % at k = 0.05, 0.1, 0.2 (3.0 % at
    0.5); the ring loads: 1.2 %, 2.4 %, 3.2 % (5.8 %). Tolerances 2.5 % and 3.5 % up to twice the BAH flutter
    reduced frequency (k = 0.1): the aspect ratio's own 3-D effect and the chordwise discretisation."""
    chord = 1.0
    ac, y, x = _rect(bah, chord, 20.0, 30, 8)
    nb = len(ac.box_id)
    lat = ring_lattice(ac)
    # mode 0: plunge of the whole wing (1 m along the normal); mode 1: the root strip only, to weigh its load
    motion = np.zeros((2, nb, 6))
    motion[0, :, :3] = ac.box_normal
    motion[1, :8, :3] = ac.box_normal[:8]
    ac2 = dataclasses.replace(ac, box_motion=motion, mode=np.array([1, 2]))
    width = y[1] - y[0]
    for load, tol in (("doublet", 0.025), ("ring", 0.035)):
        for k in (0.05, 0.1, 0.2):
            Q = gaf(ac2, lat, k, load=load)
            lift = Q[1, 0] / width  # force along the normal (up) per unit span and unit plunge h (up)
            C = hankel2(1, k) / (hankel2(1, k) + 1j * hankel2(0, k))
            # Theodorsen, h up: L = -πρb²ḧ - 2πρUbC(k)ḣ, so L/q = 2πk² - 4πikC(k) per unit h (b = REFC/2)
            theo = 2 * np.pi * k ** 2 - 4j * np.pi * k * C
            assert abs(lift - theo) < tol * abs(theo), (load, k)


def test_bah_pk_flutter_on_the_decks_boxes(bah):
    """Nastran SOL 145, PK, M = 0.2, rho = 1.225 (bah_plane.f06): V_f = 394.0 m/s, f_f = 3.178 Hz on the root
    that starts at 3.75 Hz. The lattice on the deck's own 228 boxes with the SPLINE2 box motions and the boxes'
    doublet loads, all ten modes (rigid plunge and pitch included), PK as Nastran: measured 406.0 m/s (+3.0 %),
    3.168 Hz (-0.3 %); the ring loads gave 416.1 m/s (+5.6 %). Bound: the required 5 %. Velocities near the
    flutter point only."""
    from wingstore.nastran.pk import flutter_crossings, pk_sweep

    lat = ring_lattice(bah)
    res = pk_sweep(bah, lat, np.linspace(360.0, 450.0, 4), 1.225, k_grid=np.concatenate([[0.0], np.geomspace(2e-3, 1.5, 16)]))
    (vf, ff, root), *_ = flutter_crossings(res)
    assert root == 3  # the fourth mode's root (3.75 Hz at rest)
    assert abs(vf / 394.0 - 1) < 0.05 and abs(ff / 3.178 - 1) < 0.02


@pytest.mark.slow
def test_bah_pk_vg_curves_follow_nastrans_summary(bah):
    """The whole sweep of the deck (30 velocities, 30-450 m/s): every elastic root's frequency within 3 % of
    Nastran's FLUTTER SUMMARY and the flutter root's damping within 0.02 of it at every velocity."""
    from wingstore.nastran.f06 import read_f06
    from wingstore.nastran.pk import pk_sweep

    pts = read_f06(BAH / "bah_plane.f06").flutter_points(subcase=2)
    v = pts[0].velocity
    res = pk_sweep(bah, ring_lattice(bah), v, 1.225)
    for r in (2, 3, 5, 6, 7):  # elastic bending/torsion roots (the in-plane mode 5 and rigid roots aside)
        assert np.allclose(res.frequency[:, r], pts[r].frequency, rtol=0.03), r
    assert np.abs(res.damping[:, 3] - pts[3].damping).max() < 0.02


@pytest.mark.slow
def test_bah_pk_flutter_within_5_percent_with_the_chordwise_boxes_halved(tmp_path):
    """The same deck with CAERO1 NCHORD doubled (wing 20 x 20, tail 7 x 8 boxes; the splines' box ranges widened,
    the tail renumbered past the wing's boxes): measured 404.4 m/s (+2.6 %), 3.169 Hz (-0.3 %) with 10 m/s velocity
    steps (the ring loads: 409.5 m/s) against Nastran's 394.0 m/s, 3.178 Hz, the required 5 % bound."""
    import shutil

    from wingstore.nastran.pk import flutter_crossings, pk_sweep

    for f in (BAH / "modes_f06").iterdir():
        shutil.copy(f, tmp_path)
    aero = (tmp_path / "bah_Paero.dat").read_text()
    aero = aero.replace("CAERO1,601,701,2,20,10,", "CAERO1,601,701,2,20,20,")
    aero = aero.replace("CAERO1,901,701,3,7,4,", "CAERO1,5001,701,3,7,8,")
    (tmp_path / "bah_Paero.dat").write_text(aero)
    spl = (tmp_path / "bah_Pinterface.dat").read_text()
    spl = spl.replace("SPLINE2,801,601,601,800,", "SPLINE2,801,601,601,1000,")
    spl = spl.replace("SPLINE2,802,901,901,928,", "SPLINE2,802,5001,5001,5056,")
    (tmp_path / "bah_Pinterface.dat").write_text(spl)
    ac = import_nastran(tmp_path / "BAH_Plane.bdf", tmp_path / "BAH_Plane.f06")
    assert len(ac.box_id) == 456
    res = pk_sweep(ac, ring_lattice(ac), np.linspace(360.0, 450.0, 4), 1.225,
                   k_grid=np.concatenate([[0.0], np.geomspace(2e-3, 1.5, 16)]))
    (vf, ff, root), *_ = flutter_crossings(res)
    assert root == 3 and abs(vf / 394.0 - 1) < 0.05 and abs(ff / 3.178 - 1) < 0.02
