"""Disk cache of the model build."""

import dataclasses
import os
import subprocess
import sys
import time

import numpy as np

from wingstore import cache
from wingstore.config import ModelConfig, Plate
from wingstore.model import _wing_key


def test_key_changes_with_every_input():
    base = _wing_key(ModelConfig())
    other = _wing_key(dataclasses.replace(ModelConfig(), plate=Plate(thickness=1.5e-3)))
    assert cache.cache_key("wing", base) == cache.cache_key("wing", _wing_key(ModelConfig()))
    assert cache.cache_key("wing", base) != cache.cache_key("wing", other)
    # the store, gap and air do not enter the wing, so they must not change its key
    moved = ModelConfig().with_store_span(0.6)
    assert cache.cache_key("wing", _wing_key(moved)) == cache.cache_key("wing", base)


def test_second_process_loads_from_disk(tmp_path):
    """A second run with the same inputs reuses the build; loading takes <= 0.6 s (an order of magnitude below a
    cold build's 20-60 s).  Measured for the wing and its factor (27 MB read and SHA-256-checked): 0.30-0.54 s with
    this machine's two cores shared by eight jobs, of which the read and the digest are 0.11 and 0.09 s.

    The build then load on a coarse wing in an empty cache (the same code path at a twentieth of the cost); the
    load time on the default wing in this run's cache (built there by the run's first user of the paper's model,
    or by the first process here)."""
    code = ("import sys, time; from wingstore.config import ModelConfig, Plate, Lattice; "
            "from wingstore.model import build_wing, plate_force; "
            "cfg = ModelConfig(plate=Plate(mesh_divisions=12), lattice=Lattice(km=8, wake_rows=16)) "
            "if sys.argv[1] == 'coarse' else ModelConfig(); "
            "t=time.perf_counter(); w=build_wing(cfg); f=plate_force(w, cfg.plate); "
            "print(time.perf_counter()-t, f.factor.shape[0])")

    def run(which, env=None):
        r = subprocess.run([sys.executable, "-c", code, which], env=env, capture_output=True, text=True, check=True)
        return r.stdout.split()

    env = {**os.environ, "WINGSTORE_CACHE_DIR": str(tmp_path), "WINGSTORE_CACHE": "on"}
    t1, r1 = run("coarse", env)
    assert len(list(tmp_path.glob("*.npz"))) == 2  # the wing and its (paper) von Karman factor
    t2, r2 = run("coarse", env)
    assert r1 == r2
    assert float(t2) < float(t1)
    if cache.enabled():
        run("default")  # loads it (or builds it, in a run of this test alone)
        t3, _ = run("default")
        assert float(t3) <= 0.6, (t1, t2, t3)


def test_corrupt_entry_is_rebuilt(tmp_path, monkeypatch):
    monkeypatch.setenv("WINGSTORE_CACHE_DIR", str(tmp_path))
    monkeypatch.setenv("WINGSTORE_CACHE", "on")
    from wingstore.structure.vonkarman import CubicPlateForce

    (tmp_path / "abc.npz").write_bytes(b"not an archive")
    assert cache.load("abc") is None
    f = CubicPlateForce(factor=np.ones((1, 2, 2)), condensation="exact", in_plane_modes=None)
    cache.store("abc", f)
    np.testing.assert_array_equal(cache.load("abc", CubicPlateForce).factor, f.factor)
    t = time.perf_counter()
    assert cache.load("missing") is None
    assert time.perf_counter() - t < 0.1


_RACE = """
import os, sys, time
import numpy as np
from wingstore import cache
from wingstore.structure.vonkarman import CubicPlateForce

here, me = sys.argv[1], sys.argv[2]
open(os.path.join(here, "ready-" + me), "w").close()
while sum(n.startswith("ready-") for n in os.listdir(here)) < 2:  # both processes at the call together
    time.sleep(0.01)

def build():
    with open(os.path.join(here, "builds"), "a") as f:
        f.write(me + "\\n")
    time.sleep(0.5)  # long enough for the other process to ask for the same entry meanwhile
    P = np.arange(18.0).reshape(2, 3, 3)
    return CubicPlateForce(factor=P + P.transpose(0, 2, 1), condensation="exact", in_plane_modes=None)

print(cache.load_or_build("race", CubicPlateForce, build).factor.sum())
"""


def test_two_processes_build_an_entry_once(tmp_path):
    """Two processes that need the same missing entry at the same moment: one builds it, the other waits for it
    and loads what the first stored (without the lock both would build: each reaches the call before the other's
    0.5 s build ends)."""
    env = {**os.environ, "WINGSTORE_CACHE_DIR": str(tmp_path / "cache"), "WINGSTORE_CACHE": "on"}
    procs = [subprocess.Popen([sys.executable, "-c", _RACE, str(tmp_path), str(i)], env=env, stdout=subprocess.PIPE,
                              stderr=subprocess.PIPE, text=True) for i in range(2)]
    outs = [p.communicate(timeout=120) for p in procs]
    assert all(p.returncode == 0 for p in procs), [o[1] for o in outs]
    assert len((tmp_path / "builds").read_text().split()) == 1
    assert outs[0][0] == outs[1][0] == f"{2 * np.arange(18.0).sum()}\n"


def test_a_linked_build_lock_is_not_followed(tmp_path, monkeypatch, caplog):
    """A lock file planted as a link is not opened through it: the entry is built without the lock, the link's
    target untouched."""
    import logging

    from wingstore.structure.vonkarman import CubicPlateForce

    d = tmp_path / "cache"
    d.mkdir(mode=0o700)
    target = tmp_path / "elsewhere"
    target.write_text("keep")
    os.symlink(target, d / ".linked.lock")
    monkeypatch.setenv("WINGSTORE_CACHE_DIR", str(d))
    monkeypatch.setenv("WINGSTORE_CACHE", "on")
    P = np.ones((1, 2, 2))
    with caplog.at_level(logging.WARNING, logger="wingstore.cache"):
        f = cache.load_or_build("linked", CubicPlateForce,
                                lambda: CubicPlateForce(factor=P, condensation="exact", in_plane_modes=None))
    assert f.factor.sum() == 4.0 and target.read_text() == "keep"
    assert "no build lock" in caplog.text
    assert cache.load("linked", CubicPlateForce) is not None


def test_an_entry_computes_the_same_bits_wherever_its_arrays_lie():
    """The paper's wing as the cache gives it, and the same wing encoded with a header of another length (its build
    time written with more digits: every array at another byte offset in the entry): the flutter speed at
    y_s/c = 0.29 bit for bit, and so with the cache off (each build is returned as its entry decoded).  When the
    decoded arrays were views at the entry's offsets, the paper's wing read 18.33024972833229 and 18.33024972833358
    m/s from two entries that differed only in that length."""
    from wingstore.analysis.flutter import flutter_speed
    from wingstore.model import AeroelasticModel, WingModel, build_wing, wing_store_structure

    cfg = ModelConfig().with_store_span(0.29)
    key = cache.cache_key("wing", _wing_key(cfg))

    def uf(wing):
        structure = wing_store_structure(wing.modes, cfg.planform, cfg.stores)
        return flutter_speed(AeroelasticModel(config=cfg, wing=wing, structure=structure)).speed

    wing = build_wing(cfg)
    offsets = []
    speeds = []
    for seconds in (1.0, 1.0 + 1 / 3):  # "1.0" and "1.3333333333333333": 15 bytes more before the arrays
        data = cache.encode(key, dataclasses.replace(wing, build_seconds=seconds))
        base = np.frombuffer(data, np.uint8).ctypes.data
        offsets.append(tuple((a.ctypes.data - base) % 64 for a in cache._npz_arrays(data).values()))
        speeds.append(uf(cache.decode(data, key, WingModel)))
    assert offsets[0] != offsets[1]  # the arrays do lie at other alignments in the two entries
    assert speeds[0] == speeds[1] == uf(wing), speeds
