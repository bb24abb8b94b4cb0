"""Freeplay LCO on an imported aircraft (docs/nastran.md): the built-in wing/store structure written as a modal file
with its aft spring as a CELAS (``plate_aircraft(coupled=True)``), read back, and run with the freeplay in that
spring — the rational approximation of the ring lattice's Q(k) against PK, the time march against the
describing-function LCO, and how the LCO converges with the number of modes (engaged, fictitious mass, both
states). The store's slender-body aerodynamics are not in the file, so these speeds are not the native model's."""

import numpy as np
import pytest

from wingstore.config import ModelConfig
from wingstore.model import build_model
from wingstore.nastran.export import STORE_SPRING, plate_aircraft
from wingstore.nastran.freeplay import describing_lco, reduced_basis, spring_system
from wingstore.nastran.modal import read_modal, write_modal
from wingstore.nastran.timedomain import rational_gaf
from wingstore.nastran.vlm import gaf, ring_lattice
from wingstore.nonlinear import FreeplayLaw

GAP = 1e-4  # [m]; the freeplay system is piecewise linear: amplitudes scale with the gap
SPEED = 17.0  # [m/s], between the lowest flutter speed with the spring partly engaged and the engaged one
K_FIT = np.concatenate([[0.0], np.geomspace(1e-3, 3.0, 24)])


@pytest.fixture(scope="module")
def case(tmp_path_factory):
    native = build_model(ModelConfig())
    path = write_modal(plate_aircraft(native, coupled=True), tmp_path_factory.mktemp("lco") / "coupled.nc")
    ac = read_modal(path)
    lat = ring_lattice(ac)
    return native, ac, lat, spring_system(ac, STORE_SPRING, lat=lat, k_fit=K_FIT)


def test_the_files_celas_is_the_store_spring_of_eq_20(case):
    """The CELAS between the store's aft grid and the plate at p2 sees eq 20's x_s: its participation in the coupled
    modes V is Vᵀa (a the structure's spring vector) to round-off, with the store's stiffness."""
    native, ac, lat, sys = case
    f, V = native.structure.natural_frequencies()
    assert np.allclose(ac.frequency_hz, f, rtol=1e-12)
    assert np.abs(sys.a - V.T @ native.structure.spring_vector).max() < 1e-12 * np.abs(sys.a).max()
    assert sys.stiffness == native.config.store.spring and sys.rfa.fit_error < 2e-3


def test_rational_approximation_flutter_speed_against_pk(case):
    """The state space of Roger's approximation (4 lags, fitted to k = 3: fit error 6e-4) against PK iterated on the
    lattice's Q(k) itself: 18.02 against 17.89 m/s (+0.7 %); bound 1.5 % (the two methods' interpolations in k)."""
    from wingstore.nastran.pk import gaf_table, pk_matrices, flutter_crossings

    native, ac, lat, sys = case
    u_ss = sys.flutter_speed(np.linspace(8.0, 40.0, 33))
    # the same loads as the fit (spring_system's default: the ring loads)
    res = pk_matrices(sys.M, sys.K, sys.C, gaf_table(ac, lat, load="ring"), lat.refc, np.linspace(8.0, 40.0, 25),
                      1.225)
    u_pk = flutter_crossings(res)[0][0]
    assert abs(u_ss / u_pk - 1) < 0.015


def test_time_march_on_the_imported_aircraft_settles_on_the_describing_function_lco(case):
    """At 17 m/s the spring engaged (18.0 m/s) and free (18.3 m/s) are stable, partly engaged (k_eq/k = 0.3-0.5) the
    structure flutters: a stable LCO at k_eq/k = 0.637, A = 3.46 δ (describing function) and an unstable one at
    A = 1.26 δ. The march from the store pitched to x_s = 5 δ settles at 3.39 δ after 2.5 s (measured): within 5 %
    of the one-harmonic prediction (bound: the harmonics the describing function leaves out and the transient)."""
    native, ac, lat, sys = case
    speeds = np.linspace(8.0, 40.0, 33)
    assert sys.flutter_speed(speeds) > SPEED and sys.flutter_speed(speeds, stiffness_ratio=0.0) > SPEED
    assert sys.flutter_speed(speeds, stiffness_ratio=0.4) < SPEED
    r, amp = sys.lco(SPEED, GAP, ratios=(0.5, 1.0))
    assert r == pytest.approx(0.637, abs=2e-3) and amp / GAP == pytest.approx(3.457, rel=2e-3)
    st = native.structure
    V = st.natural_frequencies()[1]
    xi = np.zeros(ac.n_modes)
    xi[-1] = 5 * GAP / native.config.store.e2  # the store pitched: x_s = 5 δ
    run = sys.simulate(SPEED, GAP, V.T @ st.mass @ xi, 2.5)
    assert run.status == "ok"
    assert abs(run.amplitude(0.2) / amp - 1) < 0.05


def test_lco_convergence_with_the_number_of_modes_and_the_remedies(case):
    """The describing-function LCOs at 17 m/s from reduced bases of the 11-DOF structure (the reference: all of them).
    The stable LCO (k_eq/k = 0.64: mostly engaged) converges with the engaged modes: 3.44 δ with 6 (−0.5 %). The
    unstable one (k_eq/k = 0.11: the spring nearly free) does not: 2.22 δ with 4 engaged modes, none found with 5 or
    6, 1.39 δ with 8 (+10 %), against 1.26 δ; the modes of both states give 1.2595 δ (−0.1 %) with 8 asked (6
    independent vectors); the fictitious mass 1.34 δ (+6.6 %) with 6. Bounds: the measured values with margin."""
    native, ac, lat, sys = case
    st = native.structure
    M, K, a, k = st.mass, st.stiffness, st.spring_vector, st.store.spring
    plate = plate_aircraft(native)  # the same boxes: the same lattice
    Qp = {float(x): gaf(plate, lat, float(x), load="ring") for x in K_FIT}  # spring_system's loads
    n = M.shape[0]

    def Q(x):
        q = np.zeros((n, n), complex)
        q[:-1, :-1] = Qp[float(x)]
        return q

    law = FreeplayLaw(stiffness=k)

    def lcos(kind, m):
        B = reduced_basis(M, K, a, k, m, kind)
        rfa = rational_gaf(lambda x: B.T @ Q(x) @ B, K_FIT, lat.refc)
        Mr, Kr, ar = B.T @ M @ B, B.T @ K @ B, B.T @ a
        out = [describing_lco(Mr, Kr, np.zeros_like(Mr), rfa, ar, law, GAP, SPEED, 1.225, ratios=r)
               for r in ((0.5, 1.0), (0.1, 0.5))]
        return [None if o is None else o[1] / GAP for o in out]

    hi_ref, lo_ref = lcos("engaged", n)
    assert hi_ref == pytest.approx(3.457, rel=2e-3) and lo_ref == pytest.approx(1.2605, rel=2e-3)
    hi6, lo6 = lcos("engaged", 6)
    assert abs(hi6 / hi_ref - 1) < 0.01 and lo6 is None
    assert abs(lcos("engaged", 8)[1] / lo_ref - 1) > 0.05
    assert abs(lcos("both-states", 8)[1] / lo_ref - 1) < 0.01
    assert abs(lcos("fictitious-mass", 6)[1] / lo_ref - 1) < 0.1


def test_a_fictitious_mass_modes_file_gives_the_bases_lco(case, tmp_path):
    """The remedy from files: the coupled modes computed with a fictitious mass m_f on the spring's deflection,
    written and read back, with the mass removed in modal coordinates (M = I − m_f a aᵀ): with all 11 modes the
    same LCOs as the structure itself (a complete basis: to the bisection's tolerance); with 6, the fictitious-mass
    basis's (reduced_basis) to round-off."""
    native, ac, lat, sys = case
    st = native.structure
    M, K, a, k = st.mass, st.stiffness, st.spring_vector, st.store.spring
    mf = 100.0 * np.max(np.diag(M)) / float(a @ a)
    fm = read_modal(write_modal(plate_aircraft(native, coupled=True, fictitious_mass=mf), tmp_path / "fm.nc"))
    full = spring_system(fm, STORE_SPRING, lat=lat, k_fit=K_FIT, fictitious_mass=mf)
    for ratios, ref in (((0.5, 1.0), sys.lco(SPEED, GAP, ratios=(0.5, 1.0))),
                        ((0.1, 0.5), sys.lco(SPEED, GAP, ratios=(0.1, 0.5)))):
        got = full.lco(SPEED, GAP, ratios=ratios)
        assert abs(got[0] - ref[0]) < 2e-4 and abs(got[1] / ref[1] - 1) < 1e-3
    six = spring_system(fm, STORE_SPRING, lat=lat, k_fit=K_FIT, fictitious_mass=mf, n_modes=6)
    B = reduced_basis(M, K, a, k, 6, "fictitious-mass")
    # (each basis vector up to its sign)
    assert np.allclose(np.abs(six.M), np.abs(B.T @ M @ B), atol=1e-9)
    assert np.allclose(np.abs(six.a), np.abs(B.T @ a), rtol=1e-8)


def test_cli_freeplay_lco_on_the_modal_file(case, tmp_path, capsys):
    """wingstore freeplay-lco on the coupled file: both LCOs at 17 m/s (the stable one at 3.46 δ, the unstable one
    at 1.26 δ, as above), the flutter speeds engaged and free, and a short march (2 s from the spring deflected 5 δ along
    its participation: 3.28 δ measured, still settling; within 10 %)."""
    from wingstore.cli import main

    native, ac, lat, sys = case
    nc = write_modal(ac, tmp_path / "coupled.nc")
    main(["freeplay-lco", str(nc), "--spring", str(STORE_SPRING), "--gap", "1e-4", "--speed", "17",
          "--duration", "2", "--branches", "16", "18", "3", "--json"])
    import json

    out = json.loads(capsys.readouterr().out)
    lo, hi = out["lcos"]
    assert not lo["stable"] and hi["stable"]
    assert lo["amplitude_over_gap"] == pytest.approx(1.26, rel=0.01)
    assert hi["amplitude_over_gap"] == pytest.approx(3.457, rel=0.01)
    assert out["flutter_speed_engaged_m_s"] == pytest.approx(18.02, rel=0.01)
    assert out["march"]["status"] == "ok" and abs(out["march"]["amplitude_over_gap"] / 3.457 - 1) < 0.1
    # --branches 16 18 3: the stable and unstable branch at 16, 17, 18 m/s, as SpringSystem.branches (test below)
    assert [(b["speed_m_s"], b["stable"]) for b in out["branches"]] == [(v, s) for v in (16.0, 17.0, 18.0)
                                                                        for s in (False, True)]
    assert out["branches"][3]["amplitude_over_gap"] == pytest.approx(3.457, rel=0.01)


def test_cli_freeplay_lco_refuses_an_unnamed_spring_in_one_line(case, tmp_path, capsys):
    from wingstore.cli import main

    nc = write_modal(case[1], tmp_path / "coupled.nc")
    for extra, msg in (([], "spring: name a CELAS id or two grids and components (one of them)"),
                       (["--spring", "5"], "spring: CELAS 5 is not in the modal file (springs: [900001])"),
                       (["--grids", "1", "3", "0", "0"], "stiffness: give the spring's nominal stiffness")):
        with pytest.raises(SystemExit) as e:
            main(["freeplay-lco", str(nc), "--gap", "1e-4", "--speed", "17"] + extra)
        err = capsys.readouterr().err.strip()
        assert e.value.code == 2 and err.count("\n") == 0 and msg in err, err


def test_lco_branches_over_speed_scale_with_the_gap_and_end_at_the_engaged_flutter_speed(case):
    """The describing-function branches (SpringSystem.branches) at 10-18.5 m/s: none at 10 m/s (below the onset),
    an unstable and a stable branch from 12 to 18 m/s, none at 18.5 m/s (above the engaged and the free flutter
    speeds, 18.02 and 18.31 m/s). The system is piecewise linear, so with twice the gap every LCO sits at the same
    stiffness ratio with twice the amplitude (to the root finder's tolerance). The stable branch's k_eq/k rises
    with the speed toward 1 (the spring engaged all the cycle) as the speed nears the engaged flutter speed:
    0.498, 0.544, 0.594, 0.637, 0.959 at 12, 14, 16, 17, 18 m/s (measured); and at 17 m/s its amplitude is the
    3.46 δ the time march settles near (test above)."""
    native, ac, lat, sys = case
    speeds = [10.0, 12.0, 14.0, 16.0, 17.0, 18.0, 18.5]
    rows = sys.branches(speeds, GAP)
    twice = sys.branches(speeds, 2 * GAP)
    assert [(r["speed_m_s"], r["branch"], r["stable"]) for r in rows] == \
        [(r["speed_m_s"], r["branch"], r["stable"]) for r in twice]
    for a, b in zip(rows, twice):
        assert a["stiffness_ratio"] == b["stiffness_ratio"] and b["amplitude_m"] == pytest.approx(2 * a["amplitude_m"],
                                                                                                  rel=1e-7)
    assert {r["speed_m_s"] for r in rows} == {12.0, 14.0, 16.0, 17.0, 18.0}
    stable = [r for r in rows if r["stable"]]
    assert len({r["branch"] for r in stable}) == 1 and len({r["branch"] for r in rows}) == 2
    ratio = [r["stiffness_ratio"] for r in stable]
    assert np.all(np.diff(ratio) > 0) and ratio[-1] > 0.95
    at17 = next(r for r in stable if r["speed_m_s"] == 17.0)
    assert at17["amplitude_m"] / GAP == pytest.approx(3.457, rel=2e-3)
    assert sys.flutter_speed(np.linspace(8.0, 40.0, 33)) == pytest.approx(18.02, abs=0.01)
