"""V-g / V-f tables in the layout of Nastran's FLUTTER SUMMARY, and the curves beside Nastran's (docs/nastran.md):
the BAH deck's FLUTTER 502 (PK, M = 0.2, density ratio 1) run on the ring lattice, written as a summary, read back
by the same F06 reader that reads Nastran's summary, and its crossing compared with the one in Nastran's F06."""

import json
from pathlib import Path

import numpy as np
import pytest

from wingstore.nastran.f06 import read_f06
from wingstore.nastran.modal import import_nastran
from wingstore.nastran.pk import deck_flutter
from wingstore.nastran.vg import nastran_crossings, reference_points

BAH = Path(__file__).parent / "data" / "nastran_bah"
DECK = BAH / "bah_plane.bdf"  # FLUTTER 501 (M = 0) and 502 (M = 0.2); the same model as the modes run's deck
MODES = BAH / "modes_f06" / "BAH_Plane.f06"
NASTRAN_F06 = BAH / "bah_plane.f06"  # Nastran's own SOL 145 output of this deck
# reduced frequencies of the GAF table: the flutter root's k is about 0.07 here (k = ω REFC / 2V)
K_GRID = np.concatenate([[0.0], np.geomspace(2e-3, 1.5, 16)])


@pytest.fixture(scope="module")
def ac():
    return import_nastran(DECK, MODES)


@pytest.fixture(scope="module")
def run(ac):
    """The deck's FLUTTER 502 at its velocities from 350 to 450 m/s (7 of its 30)."""
    return deck_flutter(ac, 502, velocity_range=(350.0, 450.0), k_grid=K_GRID)


def test_summary_is_read_back_by_the_f06_reader(ac, run, tmp_path):
    """The table is Nastran's layout: the F06 reader finds one POINT per mode with the Mach number, density ratio
    and method of the card, and every column equal to the sweep's numbers to the 8 printed digits."""
    res = run["results"][0]
    text = res.summary(mach=run["mach"][0], density_ratio=run["density_ratios"][0], modes=ac.mode, subcase=2)
    f06 = tmp_path / "wingstore.f06"
    f06.write_text(text)
    pts = read_f06(f06).flutter_points(subcase=2)
    assert [p.point for p in pts] == list(range(1, 11))
    assert all(p.mach == 0.2 and p.density_ratio == 1.0 and p.method == "PK" for p in pts)
    for r, p in enumerate(pts):
        assert np.allclose(p.velocity, res.velocity, rtol=1e-7)
        assert np.allclose(p.damping, res.damping[:, r], rtol=1e-7, atol=1e-30)
        assert np.allclose(p.frequency, res.frequency[:, r], rtol=1e-7, atol=1e-30)
        assert np.allclose(p.kfreq, np.round(res.kfreq[:, r], 4), atol=1e-12)
        assert np.allclose(p.eigenvalue, res.eigenvalue[:, r], rtol=1e-7, atol=1e-30)
        # the printed columns are consistent with each other as in Nastran's: g = 2 Re p / Im p, f = Im p / 2π
        live = p.frequency > 1e-3
        assert np.allclose(p.damping[live], 2 * p.eigenvalue.real[live] / p.eigenvalue.imag[live], rtol=1e-6)
        assert np.allclose(p.frequency, p.eigenvalue.imag / (2 * np.pi), rtol=1e-6)


def test_crossing_of_the_summary_against_nastrans_parsed_summary(ac, run, tmp_path):
    """Nastran's FLUTTER SUMMARY (parsed from bah_plane.f06, subcase 2): the damping of point 4 rises through zero
    at 394.0 m/s, 3.178 Hz. The same crossing found in our summary (read back from its text) is on point 4 too,
    at 405.5 m/s, 3.168 Hz: +2.9 %, -0.3 % (bounds: the required 5 %, and 2 %)."""
    nas = reference_points(read_f06(NASTRAN_F06).flutter_points(), density_ratio=1.0, mach=0.2)
    assert len(nas) == 10
    (v_n, f_n, point_n), *_ = nastran_crossings(nas)
    assert point_n == 4 and v_n == pytest.approx(394.0, abs=0.5) and f_n == pytest.approx(3.178, abs=0.005)
    f06 = tmp_path / "ours.f06"
    f06.write_text(run["results"][0].summary(mach=0.2, density_ratio=1.0, modes=ac.mode))
    (v, f, point), *_ = nastran_crossings(read_f06(f06).flutter_points())
    assert point == point_n
    assert abs(v / v_n - 1) < 0.05 and abs(f / f_n - 1) < 0.02


def test_vg_curves_are_drawn_beside_nastrans_points(run, tmp_path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    nas = reference_points(read_f06(NASTRAN_F06).flutter_points(), density_ratio=1.0, mach=0.2)
    res = run["results"][0]
    fig = res.plot(reference=nas, roots=[2, 3])
    ax_g, ax_f = fig.axes
    # two roots: our line and Nastran's markers in each panel (plus the g = 0 line in the V-g panel)
    assert len(ax_g.lines) == 5 and len(ax_f.lines) == 4
    ours, theirs = ax_g.lines[2], ax_g.lines[3]
    assert np.array_equal(ours.get_ydata(), res.damping[:, 3])
    assert np.array_equal(theirs.get_ydata(), nas[3].damping) and theirs.get_marker() == "o"
    fig.savefig(tmp_path / "vg.png")
    plt.close(fig)
    assert (tmp_path / "vg.png").stat().st_size > 1000


@pytest.mark.slow
def test_cli_writes_the_summary_and_the_figure_with_nastrans_crossing(tmp_path, capsys):
    """The command's files (about 10 s: the full GAF table of 41 reduced frequencies; the tests above are its fast
    counterpart on the library calls)."""
    from wingstore.cli import main

    summary, png = tmp_path / "vg.f06", tmp_path / "vg.png"
    main(["import-nastran", str(DECK), "--modes", str(MODES), "--out", str(tmp_path / "a.nc"), "--flutter", "502",
          "--velocity-range", "380", "425", "--summary", str(summary), "--vg-plot", str(png),
          "--reference", str(NASTRAN_F06), "--json"])
    out = json.loads(capsys.readouterr().out)
    (ref,) = out["reference"]
    assert ref["points"] == 10 and ref["crossings"][0]["point"] == 4
    assert ref["crossings"][0]["speed_m_s"] == pytest.approx(394.0, abs=0.5)
    pts = read_f06(summary).flutter_points()
    assert len(pts) == 10 and list(pts[0].velocity) == pytest.approx([392.06897, 406.55172, 421.03448])
    assert png.stat().st_size > 1000 and out["vg_plot"] == [str(png)]


def test_cli_refuses_summary_without_flutter(tmp_path, capsys):
    from wingstore.cli import main

    with pytest.raises(SystemExit) as e:
        main(["import-nastran", str(DECK), "--modes", str(MODES), "--out", str(tmp_path / "a.nc"),
              "--summary", str(tmp_path / "s.f06")])
    err = capsys.readouterr().err.strip()
    assert e.value.code == 2 and "need --flutter SID" in err and not (tmp_path / "a.nc").exists()
