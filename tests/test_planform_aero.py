"""Steady lift of general planforms: the lattice against an independent vortex-ring VLM (``planform_reference``).

The reference is Katz & Plotkin's vortex-ring lattice (Low-Speed Aerodynamics, 2nd ed., §12.3) on the true
swept/tapered panels with cosine spanwise spacing and mid-angle collocation; on the rectangles it converges
spanwise to seven digits by 24 strips (on the swept wing, whose root is a kink of the full wing's edges, to
about 0.1 %), and chordwise at second order, so 8 and 16 chordwise panels Richardson-extrapolated are a
reference to about 1e-3 or better (C_Lα = 2.474, 3.612, 4.586 /rad for the AR 2, 4, 8 rectangles,
3.590 /rad for the swept tapered wing).  wingstore's lattice (uniform strips, stair-step edges) converges at
first order in km; at km = 20 it is within 3 % of the reference for every planform here, and its
Richardson extrapolation from km = 20, 40 within 0.3 %.
"""

import numpy as np
import pytest

from planform_reference import ring_vlm_lift_slope
from wingstore.aero.lattice import planform_lattice, vortex_lattice
from wingstore.aero.steady import steady_lift_slope
from wingstore.config import Lattice, Planform

#: (root chord, tip chord, semi-span, LE sweep): full-wing AR 2, 4, 8 rectangles; a swept tapered wing (AR 4)
WINGS = {"AR2": (1.0, 1.0, 1.0, 0.0), "AR4": (1.0, 1.0, 2.0, 0.0), "AR8": (1.0, 1.0, 4.0, 0.0),
         "swept-tapered": (1.0, 0.5, 1.5, 30.0)}


def _planform(c, ct, b, sweep):
    return Planform(root_chord=c, tip_chord=ct, semi_span=b, sweep_deg=sweep, clamp_start=0.0, clamp_end=c)


def _reference(c, ct, b, sweep, n_span=24):
    r8 = ring_vlm_lift_slope(c, ct, b, sweep, 8, n_span)[0]
    r16 = ring_vlm_lift_slope(c, ct, b, sweep, 16, n_span)[0]
    return r16 + (r16 - r8) / 3  # second-order chordwise convergence


def _lattice(p, km):
    return vortex_lattice(planform_lattice(p, Lattice(km=km, wake_rows=1)))


def _slope(p, km):
    return steady_lift_slope(_lattice(p, km), p.area, march=False)


def test_reference_vlm_converged():
    c, ct, b, s = WINGS["swept-tapered"]
    a, bb = ring_vlm_lift_slope(c, ct, b, s, 8, 12)[0], ring_vlm_lift_slope(c, ct, b, s, 8, 24)[0]
    assert abs(a / bb - 1) < 2e-3  # spanwise: 12 -> 24 -> 48 strips change it 0.1 %, 0.06 % (the root kink)
    # the 2-D limit: an AR-40 rectangle approaches 2π from below (finite span)
    assert 0.9 < ring_vlm_lift_slope(1.0, 1.0, 20.0, 0.0, 4, 24)[0] / (2 * np.pi) < 0.95


@pytest.mark.parametrize("name", list(WINGS))
def test_lift_slope_within_three_percent_and_converging(name):
    p = _planform(*WINGS[name])
    ref = _reference(*WINGS[name])
    v20, v40 = _slope(p, 20), _slope(p, 40)
    assert abs(v20 / ref - 1) < 0.03 and abs(v40 / ref - 1) < abs(v20 / ref - 1)  # converging to it
    assert abs((2 * v40 - v20) / ref - 1) < 0.003  # first-order Richardson extrapolation


def test_span_loading_shape():
    """The normalised span loading c c_l / (c̄ C_L) of the swept tapered wing within 3 % of the reference's
    over the inner 90 % of the span (the tip strip differs by construction: uniform vs cosine strips)."""
    c, ct, b, s = WINGS["swept-tapered"]
    p = _planform(c, ct, b, s)
    lat = _lattice(p, 30)
    g = lat.geometry
    gam = np.linalg.solve(lat.A + lat.B, lat.input_matrix @ -np.ones(g.n_wing))[: g.n_wing]
    strip = np.bincount(g.strip, weights=gam * g.dx)  # Γ/U per strip
    y = g.strip_y.mean(axis=1)
    cla = steady_lift_slope(lat, p.area, march=False)
    cbar = p.area / b
    load = 2 * strip / (cbar * cla)
    _, yr, lr = ring_vlm_lift_slope(c, ct, b, s, 16, 24)
    sel = y < 0.9 * b
    assert np.abs(load[sel] - np.interp(y[sel], yr, lr)).max() < 0.03 * load.max()


@pytest.mark.slow
@pytest.mark.parametrize("name", list(WINGS))
def test_lift_slope_refinement_study(name):
    """km = 10, 15, 20, 30, 40: monotone first-order convergence to the reference."""
    p = _planform(*WINGS[name])
    ref = _reference(*WINGS[name])
    e = np.array([_slope(p, k) / ref - 1 for k in (10, 15, 20, 30, 40)])
    assert np.all(e > 0) and np.all(np.diff(e) < 0) and e[-1] < 0.015
