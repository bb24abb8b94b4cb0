"""An imported aircraft with lifting surfaces of its own (the BAH wing with its tail) as a case's structure: every
study of a case (sweep and branches included) runs on the built-in plate, so each refuses it in one line naming
what does not fit and what runs on it instead (docs/nastran.md); nothing is written."""

from pathlib import Path

import pytest

from wingstore.config import ConfigError
from wingstore.nastran.modal import import_nastran, write_modal

BAH = Path(__file__).parent / "data" / "nastran_bah"


@pytest.fixture(scope="module")
def case(tmp_path_factory):
    d = tmp_path_factory.mktemp("bah")
    write_modal(import_nastran(BAH / "modes_f06" / "BAH_Plane.bdf", BAH / "modes_f06" / "BAH_Plane.f06"), d / "bah.nc")
    (d / "case.toml").write_text('[structure]\nsource = "bah.nc"\n')
    return d / "case.toml"


def _one_line(capsys, argv):
    from wingstore.cli import main

    with pytest.raises(SystemExit) as e:
        main(argv)
    err = capsys.readouterr().err.strip()
    assert e.value.code == 2 and err.count("\n") == 0, err
    return err


@pytest.mark.parametrize("argv", [["sweep", "{case}", "--out", "{out}"], ["branches", "--case", "{case}"],
                                  ["flutter", "--case", "{case}"]])
def test_cli_refuses_an_imported_aircraft_in_one_line(case, tmp_path, capsys, argv):
    out = tmp_path / "sweep"
    err = _one_line(capsys, [a.format(case=case, out=out) for a in argv])
    assert f"structure.source: {case.parent / 'bah.nc'}: {argv[0]} runs on the built-in plate" in err
    assert "own lifting surfaces (CAERO1 601, 901; its points not in the plate's plane z = 0: up to 0.5 m off)" in err
    assert "wingstore freeplay-lco bah.nc --spring EID" in err and "--flutter SID" in err
    assert not out.exists()


def test_api_refuses_branches_and_sweep_on_an_imported_aircraft(case, tmp_path):
    import wingstore as ws

    w = ws.WingStore.from_case(case)
    with pytest.raises(ConfigError, match=r"branches runs on the built-in plate .* own lifting surfaces"):
        w.branches()
    with pytest.raises(ConfigError, match=r"sweep runs on the built-in plate .* own lifting surfaces"):
        w.sweep(tmp_path / "sweep")
    assert not (tmp_path / "sweep").exists()


def test_freeplay_on_the_bah_deck_needs_a_spring_of_the_deck(case, capsys):
    """The BAH deck has no CELAS: its freeplay cannot be named by a CELAS id (a spring named by grids must be in the
    structure the modes were computed with, which the file cannot tell)."""
    err = _one_line(capsys, ["freeplay-lco", str(case.parent / "bah.nc"), "--spring", "5", "--gap", "1e-3",
                             "--speed", "300"])
    assert "spring: CELAS 5 is not in the modal file (springs: [])" in err
