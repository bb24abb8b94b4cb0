"""PK root tracking by shape (the modal assurance criterion) where frequencies cross, and on the BAH model against
Nastran's FLUTTER SUMMARY; the boxes' doublet loads written out, and against Nastran's SOL 145 flutter point."""

from pathlib import Path

import numpy as np
import pytest

from wingstore.nastran.f06 import read_f06
from wingstore.nastran.modal import import_nastran
from wingstore.nastran.pk import flutter_crossings, mac, pk_matrices
from wingstore.nastran.vlm import gaf, ring_lattice

BAH = Path(__file__).parent / "data" / "nastran_bah"


def _crossing_case():
    """Two uncoupled modes, 3 Hz and 2 Hz: the first loses stiffness q c as the speed rises (its frequency falls
    through the second's near 10 m/s), both gain the same aerodynamic damping. Q(k) = diag(c, 0) + i k D makes the
    PK roots independent of k, so each mode's root is the root of its own quadratic
    p² + b p + (ω_r² − q c_r) = 0, b = −ρ V REFC D_r / 4 (the PK damping term q REFC/(2Vk) Q_I)."""
    om2 = np.array([(2 * np.pi * 3.0) ** 2, (2 * np.pi * 2.0) ** 2])
    c = np.array([4.0, 0.0])
    d = np.array([-0.5, -0.5])
    Q = lambda k: np.diag(c) + 1j * k * np.diag(d)  # noqa: E731
    return np.eye(2), np.diag(om2), np.zeros((2, 2)), Q, om2, c, d


def test_roots_keep_their_mode_where_frequencies_cross():
    """Velocities 1-13 m/s in steps of 2: between 9 and 11 m/s the falling root (2.21 -> 1.69 Hz) passes the
    2 Hz root, nearer to it than to its own next value. Each followed root must be its own mode's exact root at
    every speed (to the PK iteration's tolerance), its shape that mode."""
    M, K, C, Q, om2, c, d = _crossing_case()
    rho, refc = 1.0, 1.0
    v = np.arange(1.0, 14.0, 2.0)
    res = pk_matrices(M, K, C, Q, refc, v, rho)
    order = np.argsort(om2)  # roots are numbered by natural frequency: root 0 is the 2 Hz mode
    for r, mode in enumerate(order):
        b = -rho * v * refc * d[mode] / 4
        kq = om2[mode] - 0.5 * rho * v ** 2 * c[mode]
        exact = -b / 2 + 1j * np.sqrt(kq - b ** 2 / 4)
        assert np.allclose(res.eigenvalue[:, r], exact, rtol=1e-9), r
        assert np.all(mac(np.eye(2)[mode], res.vector[:, r, :].T) > 1 - 1e-12)
    # the frequencies did cross: the 3 Hz mode's root ends below the 2 Hz mode's
    assert res.frequency[0, 1] > res.frequency[0, 0] and res.frequency[-1, 1] < res.frequency[-1, 0]


def test_mac_is_one_for_parallel_vectors_and_zero_for_orthogonal():
    a = np.array([1.0, 2.0j, -1.0])
    assert mac(a, np.stack([(2 - 1j) * a, np.array([2.0, 0.0, 2.0])], axis=1)) == pytest.approx([1.0, 0.0])


@pytest.fixture(scope="module")
def bah():
    ac = import_nastran(BAH / "modes_f06" / "BAH_Plane.bdf", BAH / "modes_f06" / "BAH_Plane.f06")
    return ac, ring_lattice(ac)


@pytest.fixture(scope="module")
def bah_sweep(bah):
    """The deck's own PK sweep (bah_plane.f06, subcase 2: 30 velocities 30-450 m/s, ρ = 1.225 kg/m³) on the deck's
    228 boxes, all ten modes; Q(k) tabulated from 0 to 15 (the 32 Hz root at 30 m/s has k = 13.4)."""
    from wingstore.nastran.pk import pk_sweep

    ac, lat = bah
    pts = read_f06(BAH / "bah_plane.f06").flutter_points(subcase=2)
    k_grid = np.concatenate([[0.0], np.geomspace(2e-3, 15.0, 24)])
    return pk_sweep(ac, lat, pts[0].velocity, 1.225, k_grid=k_grid), pts


def test_doublet_influence_is_the_sum_of_each_horseshoes_sheet(bah):
    """Column i of the doublet influence matrix, written out: the rings behind box i's bound segment in its strip
    with the potential jump exp(-iω(x_j - x_i)/U), then the strip's wake from its start; at k = 0 the doublet and
    the ring loads give the same Q (the rings telescope into horseshoes either way)."""
    ac, lat = bah
    k = 0.3
    w = 2 * k / lat.refc
    xq = lat.quarter[:, 0]
    n = len(xq)
    A = np.zeros((n, n), complex)
    wake = lat.W_wake @ np.exp(-1j * w * lat.xi) + lat.W_tail * np.exp(-1j * w * lat.xi_end)
    for i in range(n):
        for j in range(i, n):
            if lat.strip[j] != lat.strip[i]:
                break
            A[:, i] += lat.A_bound[:, j] * np.exp(-1j * w * (lat.x_ring[j] - xq[i]))
        s = lat.strip[i]
        A[:, i] += wake[:, s] * np.exp(-1j * w * (lat.x_wake[s] - xq[i]))
    assert np.abs(lat.aic_doublet(k) - A).max() < 1e-12 * np.abs(A).max()
    q0 = gaf(ac, lat, 0.0)
    assert np.abs(gaf(ac, lat, 0.0, load="ring") - q0).max() < 1e-12 * np.abs(q0).max()


def test_bah_flutter_within_5_percent_of_nastran_on_the_decks_boxes(bah_sweep):
    """Nastran SOL 145, PK, M = 0.2: 394.0 m/s, 3.178 Hz on the root from 3.75 Hz. The boxes' doublet loads on the
    deck's own boxes: measured 405.5 m/s (+2.9 %), 3.167 Hz (-0.3 %); the chordwise-converged lattice gives
    402.8 m/s (docs/validation.md), so the rest is not the box count. Bound: the required 5 %; frequency 2 %."""
    res, _ = bah_sweep
    (vf, ff, root), = flutter_crossings(res)
    assert root == 3
    assert abs(vf / 394.0 - 1) < 0.05 and abs(ff / 3.178 - 1) < 0.02


def test_bah_roots_keep_their_shape_and_follow_nastrans_summary(bah_sweep):
    """Over the 30 velocities every root's shape correlates with its own at the previous velocity (MAC > 0.98;
    measured ≥ 0.991), no two roots share an eigenvalue, and the elastic roots (Nastran's POINTs 3-8: bending,
    torsion, in-plane, tail) have Nastran's frequencies within 1 % (measured 0.42 %) at every velocity; the flutter
    root's damping is within 0.015 of Nastran's (measured 0.0088; the ring loads: 0.017)."""
    res, pts = bah_sweep
    for r in range(10):
        m = [mac(res.vector[i - 1, r], res.vector[i, r][:, None])[0] for i in range(1, len(res.velocity))]
        assert min(m) > 0.98, r
    for i in range(len(res.velocity)):
        p = res.eigenvalue[i]
        assert np.min(np.abs(p[:, None] - p[None, :]) + np.eye(10) * 1e9) > 1e-6
    for r in range(2, 8):
        assert np.allclose(res.frequency[:, r], pts[r].frequency, rtol=0.01), r
    assert np.abs(res.damping[:, 3] - pts[3].damping).max() < 0.015
