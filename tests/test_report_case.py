"""``wingstore report case.toml --out DIR``: the figures and tables of any wing (``wingstore.report.case``)."""

import csv
import json

import pytest

SMALL = "[plate]\nmesh_divisions = 8\nn_modes = 4\nin_plane_modes = 20\n[lattice]\nkm = 6\nwake_rows = 8\n"


def test_report_of_a_two_store_wing(tmp_path):
    """Small sizes, few cases: every figure and table, the bifurcation diagram with both stores' springs (4
    harmonics, up to 1.05 U_f, at the last gap given: d = 0 here — with the freeplay, d = 0.5, its 18 stability
    changes cost 33 of the test's 66 CPU-s, and the two-store freeplay branches are checked in
    test_branches_stores.py); the tables hold the result objects' numbers."""
    from wingstore import WingStore
    from wingstore.report.case import case_report

    case = tmp_path / "two.toml"
    case.write_text(SMALL + "[[store]]\nspan_fraction = 0.29\n[[store]]\nspan_fraction = 0.55\nname = \"outer\"\n")
    rep = case_report(case, tmp_path / "rep", speed_ratios=(0.9, 1.05), gap_ratios=(0.5, 0.0), duration=2.0,
                      stations=2, harmonics=4)
    for f in ("modes.png", "frequencies.csv", "vg.png", "flutter.json", "boundary.png", "boundary.csv",
              "amplitude.png", "lco.csv", "history.png", "bifurcation.png", "index.md"):
        assert f in rep.files and (tmp_path / "rep" / f).stat().st_size > 0
    uf = WingStore.from_case(case).flutter().speed_m_s
    assert json.loads((tmp_path / "rep" / "flutter.json").read_text())["flutter_speed_m_s"] == pytest.approx(uf)
    rows = list(csv.DictReader((tmp_path / "rep" / "lco.csv").open()))
    assert len(rows) == 4 and {float(r["gap_ratio"]) for r in rows} == {0.0, 0.5} and "beta_rms_outer_deg" in rows[0]


@pytest.mark.slow
def test_report_command_of_a_one_store_wing(tmp_path):
    """The command, with the defaults, on one store: the bifurcation diagram too (~11 s of CPU)."""
    import subprocess
    import sys

    case = tmp_path / "one.toml"
    case.write_text(SMALL + "[store]\nspan_fraction = 0.42\n[freeplay]\ngap_ratio = 0.5\n")
    r = subprocess.run([sys.executable, "-m", "wingstore.cli", "report", str(case), "--out", str(tmp_path / "rep")],
                       capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    assert (tmp_path / "rep" / "bifurcation.png").stat().st_size > 0 and "index.md" in r.stdout
