"""Aerodynamic checks: lattice, 2-D limit (Wagner, Theodorsen), ROM."""

import numpy as np
import pytest
from scipy.special import hankel2

from wingstore.aero.lattice import delta_lattice, rectangular_lattice, vortex_lattice
from wingstore.analysis.rom_accuracy import FLUTTER_K, gaf_errors
from wingstore.aero.slender_body import body_integrals, slender_body_matrices
from wingstore.aero.steady import indicial_lift, steady_lift_slope
from wingstore.config import ROM, Lattice, Planform, Store


def test_sizes_and_true_area():
    g = delta_lattice(Planform(), Lattice())
    assert (g.n_wing, g.n_wake) == (120, 525)
    assert np.isclose(g.area.sum(), Planform().area)


def test_lift_slope_converges_and_is_near_helmbold():
    vals = [steady_lift_slope(vortex_lattice(delta_lattice(Planform(), Lattice(km=k, wake_rows=round(35 * k / 15)))),
                              Planform().area, march=False) for k in (10, 15, 20, 30)]
    d = np.diff(vals)
    assert np.all(d < 0) and np.all(np.abs(d[1:]) < np.abs(d[:-1]) * 1.5)
    # Helmbold with mid-chord sweep (AR 4, tan Λ½ = 0.5): 3.64 /rad.  Lattice theory for a 45° delta
    # sits below it (the lifting-line-based formula overestimates low-AR deltas); 10 % bound.
    assert abs(vals[-1] / 3.64 - 1) < 0.10


def test_marched_steady_lift_equals_direct_solve():
    lat = vortex_lattice(delta_lattice(Planform(), Lattice()))
    a = steady_lift_slope(lat, Planform().area, march=True)
    b = steady_lift_slope(lat, Planform().area, march=False)
    assert abs(a / b - 1) < 1e-6


def test_lattice_is_stable(wing):
    z = wing.eigen.z
    assert np.abs(z).max() < 1.0
    # the relaxed last wake elements put one eigenvalue per strip at z = alpha
    assert np.sum(np.abs(z - 0.99) < 1e-6) == 14 or np.sum(np.abs(z - 0.99) < 1e-6) == 15


@pytest.fixture(scope="module")
def strip_wing():
    """Rectangular wing, semi-span 20 c on the wall (AR 40): the 2-D limit at the root strip."""
    geo = rectangular_lattice(1.0, 20.0, km=10, n_strips=6, wake_rows=400, alpha=1.0)
    return vortex_lattice(geo)


def test_wagner_indicial_lift(strip_wing):
    geo = strip_wing.geometry
    L = indicial_lift(strip_wing, 400, mask=geo.strip == 0)
    s = (np.arange(400) + 0.5) * geo.dx / 0.5  # semichords travelled at t+1/2
    phi = 1 - 0.165 * np.exp(-0.0455 * s) - 0.335 * np.exp(-0.3 * s)  # Jones' approximation to Wagner
    Lss = L[-1] / phi[-1]
    # about half the steady lift right after the start (first step holds the apparent-mass impulse)
    assert 0.5 < L[1] / Lss < 0.62
    sel = (s > 1) & (s < 40)
    # 4 %: chordwise discretisation c/10 and the finite (AR 40) span
    assert np.abs(L[sel] / Lss - phi[sel]).max() < 0.04


@pytest.mark.parametrize("k", [0.05, 0.1, 0.2, 0.3, 0.5])
def test_theodorsen_plunge(strip_wing, k):
    """Harmonic plunge: lattice lift vs Theodorsen, |L| within 3.5 %, phase within 2.5°."""
    geo = strip_wing.geometry
    b = 0.5
    th = k * geo.dx / b
    z = np.exp(1j * th)
    w_hat = np.full(geo.n_wing, 1j * k / b)  # ŵ = ḣ/U for h = 1 (m) e^{iωt}
    g = strip_wing.frequency_response(z, w_hat)[0]
    nw = geo.n_wing
    kj = geo.dx * geo.width * 0.5 * (z + 1) * g[:nw]
    am = geo.area * (strip_wing.strip_cumsum @ ((z - 1) * g[:nw]))
    mask = geo.strip == 0
    L = ((kj + am) * mask).sum() / (0.5 * (1 + z)) / (geo.strip_y[0, 1] - geo.strip_y[0, 0])
    C = hankel2(1, k) / (hankel2(1, k) + 1j * hankel2(0, k))
    L_th = np.pi * b**2 * (k / b) ** 2 - 2 * np.pi * b * C * (1j * k / b)
    assert abs(abs(L) / abs(L_th) - 1) < 0.035
    assert abs(np.degrees(np.angle(L / L_th))) < 2.5


def test_rom_reproduces_full_lattice_gafs_over_flutter_range(wing):
    """Ra = 9 + the (rate-)corrected static correction: within 2 % up to k = 0.75
    (measured 1.02 % there); the paper's static-only form and the bare truncation are
    visibly worse (measured 4.65 % and 49 % at k = 0.75)."""
    err = gaf_errors(wing, ROM(), FLUTTER_K)
    assert err["rate"].max() < 0.02, err["rate"]
    assert np.all(err["static"] > 2 * err["rate"])
    assert np.all(err["none"] > 5 * err["static"])


def test_rom_correction_orders(wing):
    """Moment matching at z = 1: the static correction's error is O(k), the rate
    correction's O(k²) (halving k from 0.1 to 0.05 divides them by ≈ 2 and ≈ 4)."""
    err = gaf_errors(wing, ROM(), np.array([0.05, 0.1]), corrections=("rate", "static"))
    assert 1.7 < err["static"][1] / err["static"][0] < 2.3
    assert 3.4 < err["rate"][1] / err["rate"][0] < 4.6


def test_slender_body_signs():
    M, C, K = slender_body_matrices(Store(), 1.225, 25.0)
    assert np.allclose(M, M.T) and np.all(np.linalg.eigvalsh(M) > 0)  # added mass opposes acceleration
    assert np.allclose(C, -C.T)  # gyroscopic
    # Munk moment softens the pitch spring by ~6 % at 25 m/s (an independent estimate: ρU²∫S / (k_s e2²))
    s = Store()
    assert abs(-K[1, 1] / (s.spring * s.e2**2) - 0.065) < 0.005
    g = body_integrals(Store(body_integrals="geometric"))
    assert abs(g.I0 / 2.8e-5 - 1) < 0.01
