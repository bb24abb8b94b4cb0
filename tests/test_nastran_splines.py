"""Splines (docs/nastran.md): exact for rigid and linear fields, the plate spline against SciPy's thin-plate RBF
(an independent implementation), the beam spline against Hermite cubic and linear interpolation."""

import numpy as np
import pytest
from scipy.interpolate import CubicHermiteSpline, RBFInterpolator

from wingstore.nastran import NastranError, read_bdf
from wingstore.nastran.aero import box_layouts
from wingstore.nastran.splines import box_motion, spline_matrices

# a panel in a tilted aerodynamic frame (so no axis is trivially aligned); grids scattered near the panel
_AERO = "CORD2R,7,,1.,-2.,.5,1.3,-2.2,1.4,+A\n+A,2.,-1.8,.6\nAEROS,7,,2.,10.,20.,1\n"
_PANEL = "PAERO1,1\nCAERO1,1001,1,7,6,5,,,1,+C\n+C,0.,0.,0.,2.,.4,3.,0.,1.2\n"


def _grids(rng, n, spread=0.3):
    pts = np.column_stack([rng.uniform(-0.3, 2.5, n), rng.uniform(-0.2, 3.2, n), rng.normal(0, spread, n)])
    return "".join(f"GRID,{i + 1},7,{x:.6f},{y:.6f},{z:.6f}\n" for i, (x, y, z) in enumerate(pts))


def _deck(tmp_path, body):
    p = tmp_path / "s.bdf"
    p.write_text(_AERO + _PANEL + body)
    return read_bdf(p)


def _motion(deck, U):
    lay = {lay.eid: lay for lay in box_layouts(deck)}
    return box_motion(deck, lay, deck.grid_ids, U), lay


def _rigid(deck, rng):
    t, th = rng.normal(size=3), rng.normal(size=3) * 0.1
    x0 = rng.normal(size=3)
    U = np.concatenate([t + np.cross(th, deck.positions - x0), np.tile(th, (len(deck.grid_ids), 1))], axis=1)
    return U[None], t, th, x0


def _exact_box(lay, t, th, x0, normal):
    xc = np.concatenate([lay[e].centres.reshape(-1, 3) for e in sorted(lay)])
    u = t + np.cross(th, xc - x0)
    return u @ normal, th


@pytest.mark.parametrize("card", ["SPLINE1,5,1001,1001,1030,9,{dz}", "SPLINE4,5,1001,77,,9,{dz}\nAELIST,77,1001,THRU,1030"])
@pytest.mark.parametrize("dz", [0.0, 0.5])
def test_plate_spline_is_exact_for_rigid_motion(tmp_path, card, dz):
    rng = np.random.default_rng(1)
    deck = _deck(tmp_path, _grids(rng, 12) + "SET1,9,1,THRU,12\n" + card.format(dz=f"{dz:.1f}") + "\n")
    U, t, th, x0 = _rigid(deck, rng)
    (ids, mot, done), lay = _motion(deck, U)
    n = lay[1001].normal
    w, _ = _exact_box(lay, t, th, x0, n)
    assert done.all()
    assert np.allclose(mot[0, :, :3] @ n, w, atol=1e-11)
    # the surface's rotations: the in-plane components of θ (about the panel's x and y axes)
    assert np.allclose(mot[0, :, 3:], th - (th @ n) * n, atol=1e-11)


def test_plate_spline_equals_scipys_thin_plate_rbf(tmp_path):
    """w = a + b·x + Σ F K(r), K = r² ln r² /16π, w_i = w(x_i) + DZ F_i: SciPy's thin_plate_spline kernel is
    r² ln r = (8π) K, so its ``smoothing`` is 8π DZ; the same interpolant, to round-off."""
    rng = np.random.default_rng(2)
    for dz in (0.0, 0.05):
        deck = _deck(tmp_path, _grids(rng, 15) + f"SET1,9,1,THRU,15\nSPLINE1,5,1001,1001,1030,9,{dz:.2f}\n")
        w_grid = rng.normal(size=15)
        (sm,) = spline_matrices(deck, {lay.eid: lay for lay in box_layouts(deck)})
        lay = box_layouts(deck)[0]
        n = lay.normal
        U = np.zeros((1, 15, 6))
        U[0, :, :3] = w_grid[:, None] * n
        (_, mot, _), _ = _motion(deck, U)
        # the panel plane's coordinates (x along the aerodynamic x axis)
        ex = deck.aero_frame.axes[:, 0]
        ey = np.cross(n, ex)
        loc = lambda p: np.column_stack([(p - lay.corners[0, 0]) @ ex, (p - lay.corners[0, 0]) @ ey])  # noqa: E731
        rbf = RBFInterpolator(loc(deck.positions), w_grid, kernel="thin_plate_spline", degree=1,
                              smoothing=8 * np.pi * dz)
        xc = lay.centres.reshape(-1, 3)
        assert np.allclose(mot[0, :, :3] @ n, rbf(loc(xc)), atol=1e-9)
        # slope: -∂w/∂x is the rotation about the panel's y axis (finite difference of the RBF)
        h = 1e-5
        dwdx = (rbf(loc(xc + h * ex)) - rbf(loc(xc - h * ex))) / (2 * h)
        assert np.allclose(mot[0, :, 3:] @ ey, -dwdx, atol=1e-6)


def _beam_deck(tmp_path, ys, xs, extra=""):
    grids = "".join(f"GRID,{i + 1},,{x:.6f},{y:.6f},0.\n" for i, (x, y) in enumerate(zip(xs, ys)))
    text = ("CORD2R,2,,0.,0.,0.,0.,0.,-1.,+A\n+A,-1.,0.,-1.\nAERO,2,1.,4.,1.225,1\nPAERO1,1\n"
            "CAERO1,1001,1,2,12,4,,,1,+C\n+C,-3.,-1.,0.,5.,-2.,9.,0.,3.\n" + grids
            + f"SET1,9,1,THRU,{len(ys)}\n" + extra)
    p = tmp_path / "b.bdf"
    p.write_text(text)
    return read_bdf(p)


@pytest.mark.parametrize("dz, dthx, dthy", [(0.0, 0.0, 0.0), (1.0, 0.0, 0.0), (0.3, 0.2, 0.1), (0.0, -1.0, 0.0)])
def test_beam_spline_is_exact_for_rigid_motion_with_offset_grids(tmp_path, dz, dthx, dthy):
    rng = np.random.default_rng(4)
    ys = np.array([0.0, 1.5, 3.1, 5.0, 6.2])
    xs = rng.uniform(-1.0, 1.0, 5)  # off the axis: the rigid arms matter
    deck = _beam_deck(tmp_path, ys, xs, f"SPLINE2,5,1001,1001,1048,9,{dz:.1f},1.,0,+S\n+S,{dthx:.1f},{dthy:.1f},,BOTH\n")
    U, t, th, x0 = _rigid(deck, rng)
    (ids, mot, done), lay = _motion(deck, U)
    w, _ = _exact_box(lay, t, th, x0, np.array([0.0, 0.0, 1.0]))
    assert done.all()
    assert np.allclose(mot[0, :, 2], w, atol=1e-10)
    assert np.allclose(mot[0, :, 3], th[0], atol=1e-10) and np.allclose(mot[0, :, 4], th[1], atol=1e-10)


def test_beam_spline_is_the_hermite_cubic_between_grids_and_linear_beyond(tmp_path):
    """With DZ = DTHX = DTHY = 0 and grids on the axis, the infinite-beam spline is C¹ piecewise cubic
    through w and w' at the grids (so the Hermite cubic) and, with balanced loads, straight beyond the last grid;
    the torsion is piecewise linear through θ and constant beyond."""
    ys = np.array([0.0, 1.2, 2.9, 4.1, 6.0])
    w, dw = np.sin(ys) + 0.1 * ys ** 2, np.cos(ys) + 0.2 * ys
    th = np.cos(1.3 * ys)
    deck = _beam_deck(tmp_path, ys, np.zeros(5), "SPLINE2,5,1001,1001,1048,9,0.,1.,0,+S\n+S,0.,0.,,BOTH\n")
    U = np.zeros((1, 5, 6))
    U[0, :, 2], U[0, :, 3], U[0, :, 4] = w, dw, th  # w along basic z; R1 = dw/dy; R2 = torsion
    (ids, mot, done), lay = _motion(deck, U)
    xc = lay[1001].centres.reshape(-1, 3)
    yb, xb = xc[:, 1], xc[:, 0]
    herm = CubicHermiteSpline(ys, w, dw)
    lo, hi = ys[0], ys[-1]
    assert (yb < lo).any() and (yb > hi).any()  # the panel reaches past the grids on both sides
    yc = np.clip(yb, lo, hi)
    w_axis = np.where(yb < lo, w[0] + dw[0] * (yb - lo), np.where(yb > hi, w[-1] + dw[-1] * (yb - hi), herm(yc)))
    slope = np.where(yb < lo, dw[0], np.where(yb > hi, dw[-1], herm(yc, 1)))
    theta = np.interp(yb, ys, th)
    assert np.allclose(mot[0, :, 4], theta, atol=1e-10)
    assert np.allclose(mot[0, :, 3], slope, atol=1e-10)
    assert np.allclose(mot[0, :, 2], w_axis - xb * theta, atol=1e-10)


def test_a_spline_whose_grids_do_not_determine_it_is_refused(tmp_path):
    # two grids on the axis and no rotation attachment: the torsion is undetermined
    deck = _beam_deck(tmp_path, np.array([0.0, 2.0]), np.zeros(2),
                      "SPLINE2,5,1001,1001,1048,9,0.,1.,0,+S\n+S,-1.,-1.,,BOTH\n")
    with pytest.raises(NastranError, match=r"b\.bdf:\d+: SPLINE2: the spline's grids do not determine it"):
        _motion(deck, np.zeros((1, 2, 6)))


def test_set2_picks_the_grids_inside_its_prism(tmp_path):
    rng = np.random.default_rng(5)
    deck = _deck(tmp_path, _grids(rng, 40, spread=0.5) + "SET2,9,1001,0.,.5,0.,1.,.3,-.3\n"
                 "SPLINE1,5,1001,1001,1030,9\n")
    lay = box_layouts(deck)[0]
    (sp,) = deck.splines
    from wingstore.nastran.deck import panel_geometry

    geo = panel_geometry(deck.caero[1001], deck.aero_frame)
    s, c, z = geo.fractions(deck.positions)
    inside = (s >= 0) & (s <= 0.5) & (c >= 0) & (c <= 1) & (z <= 0.3) & (z >= -0.3)
    assert sorted(sp.grids) == sorted(int(g) for g in deck.grid_ids[inside]) and 3 <= len(sp.grids) < 40
    assert lay.box_ids.shape == (6, 5)


def test_a_box_range_outside_the_panel_is_refused(tmp_path):
    rng = np.random.default_rng(6)
    with pytest.raises(NastranError, match=r"SPLINE1: boxes 1001 to 1099 are not boxes of CAERO1 1001"):
        _deck(tmp_path, _grids(rng, 5) + "SET1,9,1,THRU,5\nSPLINE1,5,1001,1001,1099,9\n")
