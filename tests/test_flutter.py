"""Coupled system and linear flutter."""

import dataclasses

import numpy as np
import pytest

from wingstore.analysis.flutter import flutter_speed, vg_sweep
from wingstore.config import Air, ModelConfig
from wingstore.coupling import discrete_system
from wingstore.model import build_model


def test_zero_speed_reproduces_structure(model_029):
    """At U → 0 (ρ∞ → 0) the coupled roots are the wing/store natural frequencies (0.1 %)."""
    cfg = dataclasses.replace(model_029.config, air=Air(density=1e-9))
    m = build_model(cfg)
    lam = discrete_system(m, 50.0).continuous_eigenvalues
    f = np.sort(np.abs(lam.imag[lam.imag > 1.0]) / (2 * np.pi))
    f0 = m.structure.natural_frequencies()[0]
    # trapezoidal frequency warping (ωΔt)²/12 is 0.14 % at 42 Hz with Δt = 0.5 ms
    for fk in f0[:6]:
        assert np.min(np.abs(f - fk)) / fk < 2e-3


def test_time_step_convergence_second_order(model_029):
    """Structure-only trapezoidal frequency error shrinks 4x when Δt halves."""
    cfg = dataclasses.replace(model_029.config, air=Air(density=1e-9))
    m = build_model(cfg)
    f0 = m.structure.natural_frequencies()[0][3]
    errs = []
    for U in (10.0, 20.0):
        lam = discrete_system(m, U).continuous_eigenvalues
        f = np.abs(lam.imag) / (2 * np.pi)
        errs.append(np.min(np.abs(f - f0)))
    assert 3.0 < errs[0] / errs[1] < 5.0


@pytest.fixture(scope="module")
def converged():
    base = ModelConfig.preset("converged")
    return {s: build_model(base.with_store_span(s)) for s in (0.29, 0.68)}


def test_flutter_against_paper(model_029, model_068, converged):
    """Paper: Uf = 20 m/s at y/c = 0.29 and ≈ 24.6 m/s at 0.68 (experiment 24.4).  We report, not tune:
    regression values of both models (docs/validation.md) — the paper's method (the eq 34 static ROM, the
    default model) 18.33 and 25.66 m/s, the converged model (rate-corrected ROM) 17.48 and 25.65 m/s, to
    0.1 % (the root finder's tolerance is 1e-5 m/s; 0.1 % leaves room for BLAS round-off in the ROM)."""
    r29, r68 = flutter_speed(model_029), flutter_speed(model_068)
    assert model_029.name == "paper" and r29.model == "paper"
    assert abs(r29.speed / 18.33 - 1) < 1e-3 and abs(r68.speed / 25.66 - 1) < 1e-3
    c29, c68 = flutter_speed(converged[0.29]), flutter_speed(converged[0.68])
    assert c29.model == "converged"
    assert abs(c29.speed / 17.48 - 1) < 1e-3 and abs(c68.speed / 25.65 - 1) < 1e-3
    for r in (r29, r68, c29, c68):
        assert abs(r.speed / 22.0 - 1) < 0.25  # the paper's 20 and 24.6 m/s, within the gaps documented
        assert r.resolved
    assert 9.5 < r29.frequency_hz < 12.5 and 7.0 < r68.frequency_hz < 8.5
    assert r29.frequency_hz > r68.frequency_hz  # flutter frequency falls root -> tip


def test_rom_matches_full_lattice_at_068(converged):
    rom = flutter_speed(converged[0.68])
    # the scan from 24 m/s brackets the root in [25, 26] m/s as the scan from 20 m/s did (no growth at 20-25 m/s
    # on its 1 m/s grid): the same root from fewer full-lattice eigenproblems
    full = flutter_speed(converged[0.68], speed_range=(24.0, 28.0), full_lattice=True)
    assert abs(rom.speed / full.speed - 1) < 0.01


def test_rom_matches_full_lattice_at_029(model_029, converged):
    """Ra = 9 + rate correction (converged model) vs the full lattice at the hardest location (the 11.3 Hz
    root at k ≈ 0.75): within 1 % (measured 0.00 %); the paper's static-only correction (the paper model)
    misses by 4.9 %, which the last assertion records."""
    rom = flutter_speed(converged[0.29])
    full = flutter_speed(converged[0.29], speed_range=(16.0, 20.0), full_lattice=True)  # [17, 18] m/s, as from 12
    static = flutter_speed(model_029)
    assert abs(rom.speed / full.speed - 1) < 0.01
    assert abs(rom.frequency_hz / full.frequency_hz - 1) < 0.01
    assert static.speed / full.speed - 1 > 0.03


def test_no_flutter_in_range_is_reported(model_029):
    r = flutter_speed(model_029, speed_range=(2.0, 10.0))
    assert r.speed is None and "no flutter" in r.message


def test_vg_tracks_structural_roots(model_029):
    vg = vg_sweep(model_029, np.linspace(2, 30, 15))
    assert vg.eigenvalues.shape == (15, model_029.n_dof)
    # one root goes unstable between 18 and 20 m/s, the rest stay damped
    assert vg.eigenvalues.real[-1].max() > 0 and vg.eigenvalues.real[0].max() < 0.05


def test_wing_alone_flutter():
    r = flutter_speed(build_model(ModelConfig().with_store_span(None)))
    assert r.store_span is None
    assert r.speed is None or r.speed > 10


def test_flutter_speed_insensitive_to_wake_relaxation_and_length():
    """The defaults α = 0.99 and 35 wake rows (the paper gives neither α nor a study): with the converged ROM,
    Uf at y/c = 0.29 moves by less than 1 % for α = 0.95 or 25 rows (measured 0.01 % and 0.5 %), so the choices
    are converged for flutter.  (With the static-only ROM α = 0.95 moved it 5.9 %, a ROM error.)"""
    from wingstore.analysis.rom_accuracy import wake_sensitivity

    r = wake_sensitivity(ModelConfig.preset("converged"), spans=(0.29,), alphas=(0.95, 0.99), wake_rows=(25,))
    ref = r["alpha"][1, 0]
    assert abs(r["alpha"][0, 0] / ref - 1) < 0.01
    assert abs(r["wake_rows"][0, 0] / ref - 1) < 0.01
