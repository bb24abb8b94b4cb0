"""Plate modes on general planforms against an independent Rayleigh–Ritz solution (``planform_reference``).

λ = ω b² √(ρh/D), b the semi-span (the plate's length from its clamped root), ν = 0.3, the whole
root clamped.  The Ritz solution (global Legendre polynomials times (y/b)², degree 18) converges from
above; its changes from degree 14 to 18 are below 1e-4 relative for the first five modes, so it is a
reference an order of magnitude tighter than the 0.5 % and 1 % tolerances below.
"""

import numpy as np
import pytest

from planform_reference import ritz_cantilever
from wingstore.config import Planform, Plate
from wingstore.structure.plate import plate_modes

NU = 0.3
#: Leissa, "The free vibration of rectangular plates", J. Sound Vib. 31 (1973) 257–293, C-F-F-F square, ν = 0.3
LEISSA_SQUARE = np.array([3.4917, 8.5246, 21.429, 27.331, 31.111])


def _planform(chord, tip, span, sweep):
    return Planform(root_chord=chord, tip_chord=tip, semi_span=span, sweep_deg=sweep, clamp_start=0.0,
                    clamp_end=chord)


def _fe_lambda(planform, n, thickness_ratio=1.0, n_modes=5):
    plate = Plate(poisson=NU, mesh_divisions=n, tip_thickness=None if thickness_ratio == 1.0 else
                  Plate().thickness * thickness_ratio)
    m = plate_modes(planform, plate, n_modes=n_modes)
    return m.omega * planform.half_span**2 * np.sqrt(plate.mass_per_area / plate.bending_stiffness)


@pytest.fixture(scope="module")
def ritz():
    cache = {}

    def get(c, ct, b, sweep, ratio=1.0, degree=18):
        key = (c, ct, b, sweep, ratio, degree)
        if key not in cache:
            cache[key] = ritz_cantilever(c, ct, b, sweep, NU, degree=degree, thickness_ratio=ratio)[:5]
        return cache[key]

    return get


def test_ritz_reference_converged_and_near_leissa(ritz):
    hi, lo = ritz(1.0, 1.0, 1.0, 0.0), ritz(1.0, 1.0, 1.0, 0.0, degree=14)
    assert np.all(lo >= hi) and np.abs(lo / hi - 1).max() < 1e-4  # Ritz bounds from above, converged
    # Leissa's 1973 values are 36-term beam-function Ritz upper bounds: 0.5–0.7 % above the converged ones
    rel = LEISSA_SQUARE / hi - 1
    assert np.all(rel > 0) and rel.max() < 0.008


@pytest.mark.parametrize("span", [1.0, 2.0])
def test_rectangular_cantilever_within_half_percent(ritz, span):
    """Aspect ratio b/c = 1 and 2: the first five λ at the default resolution within 0.5 %."""
    c = 0.381
    fe = _fe_lambda(_planform(c, c, span * c, 0.0), 30)
    ref = ritz(1.0, 1.0, span, 0.0)
    assert np.abs(fe / ref - 1).max() < 0.005


def test_swept_tapered_cantilever_within_one_percent(ritz):
    """Taper 0.5, 30° leading-edge sweep, b = 1.5 c: the first five λ within 1 % (default resolution)."""
    c = 0.381
    fe = _fe_lambda(_planform(c, 0.5 * c, 1.5 * c, 30.0), 30)
    assert np.abs(fe / ritz(1.0, 0.5, 1.5, 30.0) - 1).max() < 0.01


def test_thickness_taper_against_ritz(ritz):
    """Linear thickness taper h_tip = h_root/2 on the rectangle b = c: D ∝ h³, ρh ∝ h, within 0.5 %."""
    c = 0.381
    fe = _fe_lambda(_planform(c, c, c, 0.0), 20, thickness_ratio=0.5)
    ref = ritz(1.0, 1.0, 1.0, 0.0, ratio=0.5, degree=14)
    assert np.abs(fe / ref - 1).max() < 0.005
    # and the taper matters: the uniform plate's λ differ by far more than the tolerance
    assert np.abs(ritz(1.0, 1.0, 1.0, 0.0, degree=14) / ref - 1).max() > 0.05


def test_mesh_convergence_fast(ritz):
    """The error falls under refinement (n = 8, 16) on the swept tapered plate."""
    c = 0.381
    p = _planform(c, 0.5 * c, 1.5 * c, 30.0)
    ref = ritz(1.0, 0.5, 1.5, 30.0)
    e = [np.abs(_fe_lambda(p, n) / ref - 1).max() for n in (8, 16)]
    assert e[1] < 0.5 * e[0]


@pytest.mark.slow
@pytest.mark.parametrize("shape", [(1.0, 1.0, 0.0), (1.0, 2.0, 0.0), (0.5, 1.5, 30.0)])
def test_mesh_convergence_study(ritz, shape):
    """n = 10, 20, 30, 40: the FE λ (conforming, bounds from above) fall monotonically, their changes shrink,
    and they stay within 2e-4 of the degree-20 Ritz values (on the swept plate the FE at n >= 20 is the lower,
    i.e. better, of the two: Ritz converges slowly there because of the swept root's corners)."""
    tip, span, sweep = shape
    c = 0.381
    p = _planform(c, tip * c, span * c, sweep)
    ref = ritz(1.0, tip, span, sweep, degree=20)
    lam = np.array([_fe_lambda(p, n) for n in (10, 20, 30, 40)])
    d = np.abs(np.diff(lam, axis=0)).max(axis=1)
    assert np.all(np.diff(lam, axis=0) < 1e-9 * lam[0]) and np.all(np.diff(d) < 0)
    assert np.abs(lam[-1] / ref - 1).max() < 2e-4
