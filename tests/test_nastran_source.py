"""The built-in plate's modes exported as a neutral modal file (``modes --export``) and run again as a case's
structure (``[structure] source``): the round trip gives the native model's flutter speed (docs/nastran.md)."""

import dataclasses
import json

import numpy as np
import pytest

from wingstore.analysis.flutter import flutter_speed
from wingstore.config import ModelConfig
from wingstore.io.results import missing_metadata
from wingstore.model import build_model
from wingstore.nastran.export import plate_aircraft
from wingstore.nastran.modal import modal_dataset, read_modal, write_modal
from wingstore.nastran.source import model_on_source


@pytest.fixture(scope="module")
def native():
    return build_model(ModelConfig())  # the paper's configuration: the store at y_s/c = 0.29


def _case(tmp_path, source, extra=""):
    p = tmp_path / "case.toml"
    p.write_text(f'[structure]\nsource = "{source}"\n{extra}')
    return p


@pytest.mark.slow
def test_cli_round_trip_gives_the_native_flutter_speed(tmp_path, capsys):
    """modes --export, then flutter on [structure] source: the file holds the modes at the points the lattice and
    the store read them (as Nastran prints the aerodynamic points), so the round trip is exact to the NetCDF's
    float64 (measured -1.4e-8); bound 0.1 %."""
    from wingstore.cli import main

    nc = tmp_path / "plate.nc"
    main(["modes", "--export", str(nc), "--json"])
    out = json.loads(capsys.readouterr().out)
    assert out["exported"] == str(nc) and read_modal(nc).n_modes == 10
    main(["flutter", "--json"])
    ref = json.loads(capsys.readouterr().out)
    case = _case(tmp_path, "plate.nc")  # relative to the case file's folder
    main(["flutter", "--case", str(case), "--json"])
    got = json.loads(capsys.readouterr().out)
    assert abs(got["flutter_speed_m_s"] / ref["flutter_speed_m_s"] - 1) < 1e-3
    assert abs(got["flutter_frequency_hz"] / ref["flutter_frequency_hz"] - 1) < 1e-3
    assert got["structure_source"] == str(case.parent / "plate.nc")
    main(["modes", "--case", str(case), "--json"])
    m = json.loads(capsys.readouterr().out)
    assert m["structure_source"] == str(case.parent / "plate.nc")
    assert np.allclose(m["plate_frequencies_hz"], out["plate_frequencies_hz"], rtol=1e-12)


def test_round_trip_through_the_spline_alone(native, tmp_path):
    """A modal file holding only the plate mesh's 496 vertices: every value the lattice and the store read comes
    from the infinite-plate spline of T3 through them (ψ within 0.8 %, ∂ψ/∂x within 3 % of each mode's largest
    value at the collocation points). Uf measured -0.029 % of the native model; bound 0.1 % (the round trip's)."""
    ac = plate_aircraft(native)
    nv = native.wing.modes.mesh.points.shape[1]
    sub = dataclasses.replace(ac, point_id=ac.point_id[:nv], point_xyz=ac.point_xyz[:nv],
                              mode_shape=ac.mode_shape[:, :nv], spline_points=ac.spline_points[:, :nv])
    nc = write_modal(sub, tmp_path / "vertices.nc")
    m = model_on_source(nc, native.config)
    u0, u1 = flutter_speed(native).speed, flutter_speed(m).speed
    assert abs(u1 / u0 - 1) < 1e-3
    # the whole file (the lattice's and the store's points too: their own values, no spline): exact to float64
    full = model_on_source(write_modal(ac, tmp_path / "all.nc"), native.config)
    assert abs(flutter_speed(full).speed / u0 - 1) < 1e-6
    # the spline is an interpolant: at the vertices it returns the file's values
    psi = m.wing.modes.evaluate(native.wing.modes.mesh.points[:, :7] * native.wing.modes.mesh.scale + 1e-7)[0]
    assert np.allclose(psi, native.wing.modes.evaluate(native.wing.modes.mesh.points[:, :7] *
                                                       native.wing.modes.mesh.scale + 1e-7)[0],
                       atol=1e-4 * np.abs(ac.mode_shape[:, :, 2]).max())


def test_exported_file_is_documented_and_its_modes_mass_normalised(native, tmp_path):
    ac = plate_aircraft(native)
    assert missing_metadata(modal_dataset(ac)) == []
    back = read_modal(write_modal(ac, tmp_path / "p.nc"))
    assert np.array_equal(back.mode_shape, ac.mode_shape) and np.all(back.generalized_mass == 1.0)
    # T3, R1 = dψ/dy, R2 = -dψ/dx at the vertices are the plate's own (its Argyris interpolation)
    xy = native.wing.modes.mesh.points * native.wing.modes.mesh.scale
    psi, dx, dy = native.wing.modes.evaluate(xy)
    n = xy.shape[1]
    assert np.allclose(back.mode_shape[:, :n, 2].T, psi) and np.allclose(back.mode_shape[:, :n, 4].T, -dx)
    assert np.allclose(back.mode_shape[:, :n, 3].T, dy)
    # a file's modes of generalised mass m_k come in divided by sqrt(m_k): the same model
    scaled = dataclasses.replace(ac, mode_shape=ac.mode_shape * 3.0, generalized_mass=np.full(ac.n_modes, 9.0))
    m = model_on_source(write_modal(scaled, tmp_path / "s.nc"), native.config)
    assert np.allclose(m.structure.natural_frequencies()[0], native.structure.natural_frequencies()[0], rtol=1e-9)


def test_source_refusals(native, tmp_path, capsys):
    from wingstore.cli import main

    ac = plate_aircraft(native)
    write_modal(ac, tmp_path / "plate.nc")
    for extra, argv, msg in (
            ("", ["simulate", "--speed", "20"], "structure.source: simulate on a modal file needs [integrator] "
                                                "plate_nonlinearity = false"),
            ("", ["branches"], "structure.source: branches does not run on a modal file"),
            ("", ["modes", "--backbone"], "structure.source: --backbone needs the plate's own modes"),
            ("tolerance = 1\n", ["flutter"], "case.toml:3: structure.tolerance: unknown key (known: source)")):
        case = _case(tmp_path, "plate.nc", extra)
        with pytest.raises(SystemExit) as e:
            main(argv + ["--case", str(case)])
        err = capsys.readouterr().err.strip()
        assert e.value.code == 2 and err.count("\n") == 0 and msg in err, err
    case = _case(tmp_path, "missing.nc")
    with pytest.raises(SystemExit):
        main(["flutter", "--case", str(case)])
    assert "case.toml:2: structure.source: missing.nc: not found" in capsys.readouterr().err
    # a file whose points are not in the plate's plane (the BAH stick model's are, but another's may not be)
    off = dataclasses.replace(ac, point_xyz=ac.point_xyz + [0.0, 0.0, 0.01])
    write_modal(off, tmp_path / "off.nc")
    with pytest.raises(SystemExit):
        main(["flutter", "--case", str(_case(tmp_path, "off.nc"))])
    assert "not in the plate's plane z = 0" in capsys.readouterr().err


def test_the_same_freeplay_lco_on_the_exported_modes(native, tmp_path):
    """simulate on [structure] source (the plate's nonlinear force off: it needs the plate's own modes) against the
    native model with the same settings, at one freeplay point (U = 17 m/s, d = 0.5, I.C. 1, 1 s): the records agree
    to 1e-6 of their range (the modes agree to the NetCDF's float64; the march amplifies round-off a little)."""
    from wingstore.analysis.simulate import simulate
    from wingstore.config import Case, InitialCondition, Integrator

    nc = write_modal(plate_aircraft(native), tmp_path / "plate.nc")
    cases = [Case(store_span=0.29, speed=17.0, gap_ratio=0.5, ic=InitialCondition.paper(1))]
    it = Integrator(plate_nonlinearity=False)
    a = simulate(cases, config=native.config, integrator=it, duration=1.0)
    b = simulate(cases, config=native.config, integrator=it, duration=1.0,
                 build=lambda c: model_on_source(nc, c))
    assert a.status[0] == b.status[0] == "ok"
    for name in ("tip_over_h", "beta_deg"):
        x, y = np.asarray(getattr(a, name)), np.asarray(getattr(b, name))
        assert x.shape == y.shape and np.abs(x - y).max() < 1e-6 * np.abs(x).max(), name


def test_the_python_api_runs_on_a_source_and_refuses_what_needs_the_plate(native, tmp_path):
    """``WingStore.from_case`` of a case with ``[structure] source``: modes and flutter run on the file's modes
    (the round trip of the whole file is exact to float64, as above: bound 1e-9 relative), and the studies that
    need the plate's own modes refuse it in one line."""
    import wingstore as ws
    from wingstore.config import ConfigError

    write_modal(plate_aircraft(native), tmp_path / "plate.nc")
    w = ws.WingStore.from_case(_case(tmp_path, "plate.nc", "[store]\nspan_fraction = 0.29\n"))
    assert w.structure_source is not None and w.structure_source.endswith("plate.nc")
    np.testing.assert_allclose(w.modes().wing_store_frequencies_hz,
                               native.structure.natural_frequencies()[0], rtol=1e-9)
    with pytest.raises(ConfigError, match="structure.source: branches does not run on a modal file"):
        w.branches(gap_ratio=0.5, speed_range=(20.0, 30.0))