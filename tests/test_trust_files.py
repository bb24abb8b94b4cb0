"""Files, caches and sweeps that cannot be turned against the user, and are trusted only once checked.

The model cache holds data (NumPy arrays and a JSON tree of plain values), never code, and every entry is checked
against its key and a content digest before use; locks and outputs are never written through a symbolic link; a
sweep trusts a batch file only when its stored cases are the expanded rows and its data match their digest; a
damaged ``study.json`` is refused in one line; stopping a sweep cannot hang; the model build gives the same bits
with or without the cache.
"""

import dataclasses
import logging
import os
import re
import stat
import subprocess
import sys
import threading
import time
from concurrent.futures import Future
from pathlib import Path

import numpy as np
import pytest
import xarray as xr

from wingstore import cache
from wingstore.casefile import loads_study
from wingstore.config import ConfigError, ModelConfig, Planform, Plate
from wingstore.io.files import OutputError, atomic_write, check_writable

SRC = Path(__file__).resolve().parents[1] / "src" / "wingstore"

# one store location, 2 speeds x 1 gap x 1 I.C. = 2 cases, in batches of one; the flutter speed is given
# (uf below), so a sweep costs two 0.3 s marches
TINY = """
[sweep]
store_spans = [0.68]
gap_ratios = [0.5]
speeds = [15.0, 28.0]
initial_conditions = [1]
duration = 0.3
transient = 0.1
batch_size = 1
"""
UF = {0.68: 25.6}

# a protocol-0 pickle that runs `touch MARKER` when unpickled, written out by hand
_PAYLOAD = "cposix\nsystem\n(S'touch {marker}'\ntR."


def _small_force():
    """A tiny cached object: a von Karman factor of 3 modes and rank 2."""
    from wingstore.structure.vonkarman import CubicPlateForce

    rng = np.random.default_rng(7)
    P = rng.standard_normal((2, 3, 3))
    return CubicPlateForce(factor=P + P.transpose(0, 2, 1), condensation="exact", in_plane_modes=None)


@pytest.fixture
def cache_in(tmp_path, monkeypatch):
    d = tmp_path / "cache"
    monkeypatch.setenv("WINGSTORE_CACHE_DIR", str(d))
    monkeypatch.setenv("WINGSTORE_CACHE", "on")
    return d


# --- the model cache ------------------------------------------------------------------------------

def test_planted_pickle_is_never_executed(cache_in, tmp_path, caplog):
    """A pickle planted under an entry's name (old or new suffix) runs nothing; it is refused and named."""
    from wingstore.model import WingModel, _wing_key

    key = cache.cache_key("wing", _wing_key(ModelConfig()))
    marker = tmp_path / "pwned"
    cache_in.mkdir(mode=0o700)
    for suffix in (".pkl", ".npz"):
        (cache_in / f"{key}{suffix}").write_text(_PAYLOAD.format(marker=marker))
    with caplog.at_level(logging.WARNING, logger="wingstore.cache"):
        assert cache.load(key, WingModel) is None
    assert not marker.exists(), "the cache executed a planted file"
    assert any(f"{key}.npz" in r.getMessage() for r in caplog.records), caplog.text


def test_numpy_object_arrays_are_refused(cache_in, caplog):
    """An .npz whose member is an object array (a pickle inside) is refused, not unpickled."""
    import io

    cache_in.mkdir(mode=0o700)
    buf = io.BytesIO()
    np.savez(buf, header=np.array([{"x": 1}], dtype=object))
    (cache_in / "k1.npz").write_bytes(buf.getvalue())
    with caplog.at_level(logging.WARNING, logger="wingstore.cache"):
        assert cache.load("k1") is None
    assert "k1.npz" in caplog.text


def test_cache_directory_is_private_whatever_the_umask(cache_in):
    old = os.umask(0o002)
    try:
        cache.store("k2", _small_force())
    finally:
        os.umask(old)
    assert stat.S_IMODE(cache_in.stat().st_mode) == 0o700
    (entry,) = cache_in.glob("k2.*")
    assert stat.S_IMODE(entry.stat().st_mode) & 0o077 == 0, oct(entry.stat().st_mode)
    # a group-writable directory left by an older version is made private again
    cache_in.chmod(0o775)
    cache.store("k3", _small_force())
    assert stat.S_IMODE(cache_in.stat().st_mode) == 0o700


def test_entry_round_trips_and_damage_is_refused(cache_in, caplog):
    from wingstore.structure.large_deflection import LargeDeflectionROM
    from wingstore.structure.vonkarman import CubicPlateForce

    f = _small_force()
    cache.store("k4", f)
    g = cache.load("k4", CubicPlateForce)
    assert isinstance(g, CubicPlateForce) and g.condensation == "exact" and g.in_plane_modes is None
    assert g.factor.tobytes() == f.factor.tobytes()
    (entry,) = cache_in.glob("k4.*")
    with caplog.at_level(logging.WARNING, logger="wingstore.cache"):
        # another type than the caller expects
        assert cache.load("k4", LargeDeflectionROM) is None
        assert "k4" in caplog.text and "CubicPlateForce" in caplog.text
        assert not entry.exists() and entry.with_name(entry.name + ".refused").exists()  # kept aside
        caplog.clear()
        cache.store("k4", f)
        # an entry copied under another key
        (cache_in / entry.name.replace("k4", "k5")).write_bytes(entry.read_bytes())
        assert cache.load("k5", CubicPlateForce) is None
        assert "k5" in caplog.text
        caplog.clear()
        # eight bytes changed in the data
        data = bytearray(entry.read_bytes())
        i = data.find(f.factor.tobytes()[:16])
        assert i > 0
        data[i:i + 8] = b"\x00" * 8
        entry.write_bytes(bytes(data))
        assert cache.load("k4", CubicPlateForce) is None
        assert "damaged" in caplog.text and entry.name in caplog.text
        caplog.clear()
        # the same change in an archive rewritten whole (its zip checksums valid): the digest catches it
        cache.store("k4", f)
        with np.load(entry) as z:
            arrays = {k: z[k] for k in z.files}
        arrays["a0"] = arrays["a0"].copy()
        arrays["a0"].flat[0] += 1.0
        np.savez(entry, **arrays)
        assert cache.load("k4", CubicPlateForce) is None
        assert "digest" in caplog.text and entry.name in caplog.text
    # refused entries are rebuilt: a new store replaces the damaged one
    cache.store("k4", f)
    assert cache.load("k4", CubicPlateForce).factor.tobytes() == f.factor.tobytes()


def test_only_known_types_are_stored_or_loaded(cache_in, caplog):
    """Anything but the model's own dataclasses (and their arrays) is not written: the format has no way to
    name an arbitrary class."""
    with caplog.at_level(logging.WARNING, logger="wingstore.cache"):
        cache.store("k6", {"x": 1})
    assert not list(cache_in.glob("k6.*"))


def test_wing_round_trips_bit_for_bit(wing):
    """The whole wing (plate modes with their mesh and sparse matrices, lattice, eigenvectors, operators and the
    lattice's precomputed solves) comes back with the same bits; the scikit-fem basis is rebuilt from the mesh."""
    from wingstore.model import WingModel

    data = cache.encode("kw", wing)
    t = time.perf_counter()
    back = cache.decode(data, "kw", WingModel)
    assert time.perf_counter() - t < 0.5  # measured 0.10 s for the 27 MB entry, most of it the SHA-256, with this
    # machine's 2 cores shared by 8 jobs; a cold build takes 20-60 s
    assert cache.array_digest(back) == cache.array_digest(wing)
    assert back.config == wing.config
    np.testing.assert_array_equal(back.lattice.static_rate, wing.lattice.static_rate)
    assert (back.modes.stiffness != wing.modes.stiffness).nnz == 0
    pts = np.array([[0.2, 0.3], [0.05, 0.1]])
    np.testing.assert_array_equal(back.modes.evaluate(pts)[0], wing.modes.evaluate(pts)[0])


def test_source_loads_no_code():
    """No pickle, eval/exec, yaml.load, allow_pickle=True or shell=True anywhere in the package."""
    bad = re.compile(r"\bimport\s+(c?pickle|marshal|shelve|dill|cloudpickle)\b|\bpickle\.(loads?|dumps?)\b|"
                     r"allow_pickle\s*=\s*True|\beval\(|\bexec\(|yaml\.load\(|shell\s*=\s*True")
    hits = [f"{p.relative_to(SRC)}:{i}: {ln.strip()}" for p in sorted(SRC.rglob("*.py"))
            for i, ln in enumerate(p.read_text().splitlines(), 1) if bad.search(ln)]
    assert not hits, hits


# --- files that cannot be redirected -------------------------------------------------------------

def test_sweep_lock_is_not_followed(tmp_path):
    from wingstore.sweep import run_sweep

    study = loads_study(TINY)
    victim = tmp_path / "victim.txt"
    victim.write_text("precious")
    out = tmp_path / "out"
    out.mkdir()
    (out / ".wingstore.lock").symlink_to(victim)
    with pytest.raises((OutputError, ConfigError), match=r"\.wingstore\.lock.*symbolic link"):
        run_sweep(study, out, uf=UF)
    assert victim.read_text() == "precious"
    assert not (out / "study.json").exists()
    (out / ".wingstore.lock").unlink()
    os.mkfifo(out / ".wingstore.lock")
    with pytest.raises((OutputError, ConfigError), match=r"\.wingstore\.lock.*not a regular file"):
        run_sweep(study, out, uf=UF)


def test_outputs_are_not_written_through_links(tmp_path):
    victim = tmp_path / "victim.txt"
    victim.write_text("precious")
    link = tmp_path / "x.nc"
    link.symlink_to(victim)
    with pytest.raises(OutputError, match="symbolic link"):
        atomic_write(link, b"data")
    with pytest.raises(OutputError, match="symbolic link"):
        check_writable(link, what="save")
    assert victim.read_text() == "precious" and link.is_symlink()
    fifo = tmp_path / "f.nc"
    os.mkfifo(fifo)
    with pytest.raises(OutputError, match="not a regular file"):
        atomic_write(fifo, b"data")


# --- sweeps -----------------------------------------------------------------------------------------

def test_damaged_batch_is_recomputed(tmp_path, caplog):
    """A batch whose stored case column or data changed (its header intact) is recomputed, and the log says so."""
    from wingstore.io.results import write_dataset
    from wingstore.sweep import run_sweep

    study = loads_study(TINY)
    out = tmp_path / "out"
    ref = run_sweep(study, out, uf=UF).load()
    b0, b1 = sorted((out / "batches").glob("batch-*.nc"))
    for path, column, value in ((b0, "store_span", -14.72), (b1, "w_tip_rms_over_h", 3.0)):
        with xr.open_dataset(path, engine="h5netcdf") as ds:
            bad = ds.load()
        bad[column].values[0] = value
        write_dataset(bad, path)
    with caplog.at_level(logging.WARNING, logger="wingstore.sweep"):
        again = run_sweep(study, out, uf=UF).load()
    assert caplog.text.count("recomputing") == 2, caplog.text
    assert b0.name in caplog.text and b1.name in caplog.text
    np.testing.assert_array_equal(again["store_span"].values, ref["store_span"].values)
    np.testing.assert_array_equal(again["w_tip_rms_over_h"].values, ref["w_tip_rms_over_h"].values)


def test_batch_of_other_rows_is_recomputed(tmp_path, caplog):
    """The same study digest and case numbers but other speeds in the file (a build whose flutter speed differs):
    the stored case columns are compared with the expanded rows."""
    from wingstore.sweep import run_sweep

    study = loads_study(TINY.replace("speeds = [15.0, 28.0]", "speed_ratios = [0.6, 1.1]"))
    out = tmp_path / "out"
    run_sweep(study, out, uf=UF)
    with caplog.at_level(logging.WARNING, logger="wingstore.sweep"):
        again = run_sweep(study, out, uf={0.68: UF[0.68] * (1 + 1e-11)})
    assert caplog.text.count("recomputing") == 2, caplog.text
    np.testing.assert_array_equal(again["flutter_speed"].values, UF[0.68] * (1 + 1e-11))


@pytest.mark.parametrize("text", ["[1]", '"x"', "null", '{"study_dig', "\xff\xfe"])
def test_damaged_study_json_is_refused_or_replaced(tmp_path, text):
    from wingstore.sweep import run_sweep

    study = loads_study(TINY)
    out = tmp_path / "out"
    out.mkdir()
    (out / "study.json").write_text(text, encoding="latin-1")
    with pytest.raises(ConfigError) as exc:
        run_sweep(study, out, uf=UF)
    msg = str(exc.value)
    assert "\n" not in msg and "study.json" in msg and "--replace" in msg, msg
    ds = run_sweep(study, out, uf=UF, replace=True)
    assert ds.sizes["case"] == 2


def test_bad_scheduler_is_refused_before_any_work(tmp_path, monkeypatch):
    from wingstore import sweep

    def no_flutter(study):
        raise AssertionError("flutter speeds computed before the scheduler was checked")

    monkeypatch.setattr(sweep.cases, "flutter_speeds", no_flutter)
    out = tmp_path / "out"
    with pytest.raises(ConfigError, match="scheduler"):
        sweep.run_sweep(loads_study(TINY), out, scheduler="notaurl")
    assert not (out / ".wingstore.lock").exists() and not (out / "study.json").exists()


class _StuckExecutor:
    """Runs every batch at once in this process; ``shutdown`` never returns by itself (a Dask executor whose only
    worker was killed)."""

    def __init__(self, release: threading.Event, interrupt: bool = False):
        self.release, self.interrupt = release, interrupt

    def submit(self, fn, *args):
        fut = Future()
        fut.set_result(fn(*args))
        return fut

    def shutdown(self, wait=True, **kw):
        if self.interrupt:
            raise KeyboardInterrupt
        self.release.wait()


def test_stuck_executor_shutdown_cannot_hang(tmp_path, monkeypatch):
    from wingstore import sweep

    release = threading.Event()
    monkeypatch.setattr(sweep.executors, "_executor", lambda *a, **k: (_StuckExecutor(release), None))
    monkeypatch.setattr(sweep.executors, "SHUTDOWN_WAIT_S", 1.0)
    result = {}
    t = threading.Thread(target=lambda: result.update(ds=sweep.run_sweep(loads_study(TINY), tmp_path / "o", 1,
                                                                         uf=UF)), daemon=True)
    t0 = time.monotonic()
    t.start()
    t.join(120)
    release.set()
    assert "ds" in result, "the sweep hung in the executor's shutdown"
    assert (tmp_path / "o" / "sweep.nc").exists()
    assert time.monotonic() - t0 < 120


def test_ctrl_c_while_stopping_says_what_was_kept(tmp_path, monkeypatch):
    from wingstore import sweep

    monkeypatch.setattr(sweep.executors, "_executor", lambda *a, **k: (_StuckExecutor(threading.Event(), True), None))
    with pytest.raises(sweep.SweepInterrupted, match=r"2 of 2 batches.*sweep\.nc"):
        sweep.run_sweep(loads_study(TINY), tmp_path / "o", 1, uf=UF)
    assert (tmp_path / "o" / "sweep.nc").exists()


def test_progress_bars_only_on_a_terminal(tmp_path, capsys):
    """stderr captured (not a terminal): no progress bar, whatever ``progress`` says."""
    from wingstore.report import studies
    from wingstore.sweep import run_sweep

    run_sweep(loads_study(TINY), tmp_path / "o", uf=UF, progress=True)
    assert "case" not in capsys.readouterr().err
    with studies._bar(3, "x", True) as bar:
        assert bar.disable


# --- the model build gives the same bits, with or without the cache ---------------------------------

_SMALL = dict(planform=Planform(), plate=Plate(mesh_divisions=8, n_modes=4))


def test_plate_modes_are_bit_reproducible():
    """ARPACK starts from a fixed vector: two solves give the same bits (a random start moved the 11th digit)."""
    from wingstore.structure.plate import plate_modes

    a, b = plate_modes(**_SMALL), plate_modes(**_SMALL)
    assert a.vectors.tobytes() == b.vectors.tobytes() and a.omega.tobytes() == b.omega.tobytes()


def test_small_wing_build_is_the_same_with_any_thread_count():
    """The build runs on one BLAS thread whatever the caller allows: builds under 1 and 2 threads agree."""
    from threadpoolctl import threadpool_limits

    from wingstore.config import Lattice
    from wingstore.model import _assemble_wing, _wing_key

    key = _wing_key(ModelConfig(plate=Plate(mesh_divisions=8, n_modes=4), lattice=Lattice(km=6, wake_rows=12),
                                rom=dataclasses.replace(ModelConfig().rom, n_modes=20)))
    with threadpool_limits(1):
        one = _assemble_wing(key)
    with threadpool_limits(2):
        two = _assemble_wing(key)
    assert cache.array_digest(one) == cache.array_digest(two)


@pytest.mark.slow
def test_build_is_bit_reproducible_with_or_without_the_cache(tmp_path):
    """Two cold builds of the paper's wing in fresh processes (cache off, different BLAS thread counts) and one
    loaded from the cache: the same array digest and the same flutter speed to the last bit."""
    code = ("from wingstore import cache; from wingstore.model import build_wing, build_model; "
            "from wingstore.config import ModelConfig; from wingstore.analysis.flutter import flutter_speed; "
            "print(cache.array_digest(build_wing()), "
            "repr(flutter_speed(build_model(ModelConfig().with_store_span(0.68))).speed))")
    outs = []
    for env in ({"WINGSTORE_CACHE": "off", "OPENBLAS_NUM_THREADS": "1"},
                {"WINGSTORE_CACHE": "off", "OPENBLAS_NUM_THREADS": "2"},
                {"WINGSTORE_CACHE": "on", "WINGSTORE_CACHE_DIR": str(tmp_path)},
                {"WINGSTORE_CACHE": "on", "WINGSTORE_CACHE_DIR": str(tmp_path)}):
        r = subprocess.run([sys.executable, "-c", code], env={**os.environ, **env}, capture_output=True, text=True,
                           timeout=600)
        assert r.returncode == 0, r.stderr
        outs.append(r.stdout.split())
    assert all(o == outs[0] for o in outs), outs
