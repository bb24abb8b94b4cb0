"""The compiled march gives bit for bit the stored records of the engine: compile-time changes move no arithmetic.

``tests/data/compile_records.npz`` holds, for the cases below, the march's problem and initial state (every
array of :class:`~wingstore.analysis.engine.Problem`, its plate law and :class:`~wingstore.analysis.engine.State`)
and the state the march ended in, as the engine of the commit that evaluates the plate force with the rows
innermost produced them (``wingstore.forcelaws._pair_force``; until then the file held the records of commit
3d6b57b, before the kernel's compile-time changes, which the rows-innermost law meets within the round-off
tolerance below: its transposed GEMM sums in another order); written by running this file as a script with that
commit's ``src`` first on ``PYTHONPATH``::

    PYTHONPATH=<checkout>/src python tests/test_compile_results.py --write tests/data/compile_records.npz

The test marches the stored problem (not a model built again: a model build's last bits vary with the BLAS
threads' timing) with the engine of this checkout.  The compile-time changes moved no arithmetic operation, so
every float32 record sample, every status, record length and force/Jacobian evaluation count and every float64
end state must be equal bit for bit.  That holds where the BLAS rounds the kernel's matrix products as the
reference machine's did; the file keeps a fingerprint of that BLAS (a digest of products of the kernel's shapes),
and where this machine's BLAS gives other bits the comparison falls back to the engine's round-off tolerance:
1e-6 of each record's amplitude (the float32 records carry 6e-8; these short cases grow a last-bit difference of
the products far less than that in their 0.25 s) and the evaluation counts within 2 %.
"""

from __future__ import annotations

import hashlib
import json
import sys
from pathlib import Path

import numpy as np
import pytest
from scipy.linalg import blas

from wingstore.analysis import engine
from wingstore.config import Case, InitialCondition, Integrator, ModelConfig
from wingstore.forcelaws import PlateLaw, plate_law

DATA = Path(__file__).parent / "data" / "compile_records.npz"
DURATION = 0.25  # [s] simulated: every path of the kernel is taken well within it
#: the engine the stored records come from
REFERENCE = "rows-innermost plate force (after 3bc03cf)"

#: theory -> (model preset, plate force on, cases (store span, speed [m/s], gap ratio, initial tip [h])): decaying,
#: resting on the gap, large-amplitude starts that need Newton's method (two speeds: two linear systems in one
#: unit), the modes recorded as sensor channels (von Kármán), and (no plate force, far above flutter) a case that
#: diverges
CASES = {
    "von-karman": ("paper", True, [(0.29, 15.0, 0.5, 0.5), (0.29, 25.0, 0.0, 8.0), (0.29, 25.0, 1.0, 20.0)]),
    "large-deflection": ("large-deflection", True, [(0.68, 20.0, 0.5, 1.0), (0.68, 30.0, 0.0, 20.0)]),
    "linear": ("paper", False, [(0.29, 15.0, 1.5, 0.5), (0.29, 60.0, 0.0, 5.0)]),
}
_STATE_OUT = ("rec", "status", "last", "work", "X_end", "step", "alive")


def _problem(theory: str):
    """The engine's problem and initial state of ``theory``'s cases, built by this checkout's simulate."""
    from wingstore.analysis.simulate import _groups, _problem as build

    preset, plate, rows = CASES[theory]
    cases = tuple(Case(store_span=s, speed=u, gap_ratio=d, ic=InitialCondition(tip_over_h=a)) for s, u, d, a in rows)
    config, integrator = ModelConfig.preset(preset), Integrator(plate_nonlinearity=plate)
    p, s, _ = build(cases, _groups(cases, config, integrator), integrator, DURATION, config,
                    record_modes=theory == "von-karman")
    return p, s


def _flatten(prefix: str, tup) -> dict[str, np.ndarray]:
    """Every field of a NamedTuple (nested: the plate law) as arrays; None fields are left out."""
    out = {}
    for name, v in zip(tup._fields, tup):
        if isinstance(v, tuple):
            out |= _flatten(f"{prefix}{name}.", v)
        elif v is not None:
            out[prefix + name] = np.array(v)  # a copy: the state is marched afterwards
    return out


def _rebuild(cls, prefix: str, z: dict):
    """The NamedTuple ``cls`` from :func:`_flatten`'s arrays, scalars back to Python's int, float and bool."""
    vals = {}
    for name in cls._fields:
        key = prefix + name
        if name == "law":
            # without a plate nonlinearity, this checkout's empty law (its types: those the march without the
            # plate force compiles, the plate code skipped at run time)
            vals[name] = _rebuild(PlateLaw, key + ".", z) if key + ".Kq" in z else plate_law(int(z[key + ".N"]))
        elif key not in z:
            vals[name] = None
        else:
            a = z[key]
            vals[name] = a.item() if a.ndim == 0 else np.array(a)  # writable copies (the state is marched)
    return cls(**vals)


def blas_fingerprint() -> str:
    """SHA-256 of the bits of float64 GEMMs of the kernel's shapes (64 lanes; state 40, force 11, pair
    coefficients 55 and 110) on fixed operands, through SciPy's BLAS (the library numba's ``np.dot`` calls)."""
    rng = np.random.default_rng(20261217)
    out = []
    for m, k, n in ((64, 40, 40), (64, 11, 40), (64, 55, 55), (64, 55, 110), (11, 55, 55), (3, 11, 22)):
        out.append(blas.dgemm(1.0, rng.standard_normal((m, k)), rng.standard_normal((k, n))).ravel())
    return hashlib.sha256(np.concatenate(out).tobytes()).hexdigest()


@pytest.fixture(scope="module")
def reference():
    with np.load(DATA) as z:
        return {k: z[k] for k in z.files}


def test_reference_provenance(reference):
    """The stored problems say where they came from and are this file's cases."""
    info = json.loads(str(reference["provenance"]))
    assert info["commit"] == REFERENCE and info["duration"] == DURATION
    assert info["cases"] == {k: [list(r) for r in v[2]] for k, v in CASES.items()}


@pytest.mark.parametrize("theory", list(CASES))
def test_march_bit_for_bit(theory, reference):
    """The march of the stored problem ends in the reference's state bit for bit (on another BLAS: to its
    round-off, see the module docstring)."""
    z = {k[len(theory) + 1:]: v for k, v in reference.items() if k.startswith(theory + "/")}
    p = _rebuild(engine.Problem, "p.", z)
    rec0 = z["s.rec"]
    z["s.rec"] = np.zeros(z["end.rec"].shape, dtype=rec0.dtype)
    z["s.rec"][:, :, :1] = rec0
    s = _rebuild(engine.State, "s.", z)
    engine.march(p, s)
    if theory == "linear":  # the paths the cases were chosen to take
        assert not z["end.status"].all()
    assert z["end.work"][:, 1].sum() > 0 or theory == "linear"
    same_blas = blas_fingerprint() == str(reference["blas_fingerprint"])
    for name in _STATE_OUT:
        ref, got = z["end." + name], np.asarray(getattr(s, name))
        assert ref.shape == got.shape and ref.dtype == got.dtype, name
        if same_blas or name in ("status", "last", "step", "alive"):
            assert np.array_equal(ref, got), f"{theory} {name}: differs (max {np.max(np.abs(ref - got))})"
        elif name == "work":
            assert np.allclose(ref, got, rtol=0.02, atol=1), name
        else:
            scale = np.abs(ref).max(axis=-1, keepdims=True) + 1e-30
            assert np.all(np.abs(ref - got) <= 1e-6 * scale), name


def test_no_plate_force_shares_the_von_karman_specialisation():
    """The law without a plate nonlinearity has numba's types of a von Kármán law (a quartic alone), not of its
    own, and a large-deflection law (quartic, sextic, inertia) has others: a march without the plate force reuses
    the von Kármán kernel, and the test that the von Kármán kernel holds no large-deflection code still bites."""
    from numba import typeof

    rng = np.random.default_rng(1)
    N, npair = 4, 10
    quartic = plate_law(N, Pw=rng.standard_normal((3, npair)))
    large = plate_law(N, Pw=rng.standard_normal((3, npair)), P6=rng.standard_normal((2, 4)), tri=[[0, 0, 0], [0, 1, 2],
                      [1, 1, 3], [2, 3, 3]], S=rng.standard_normal((2, N, N)))
    assert typeof(plate_law(N)) == typeof(quartic)
    assert typeof(large) != typeof(quartic)
    assert not np.any(plate_law(N).Kq) and plate_law(N).Kq.shape == (npair, npair)


if __name__ == "__main__":
    if len(sys.argv) != 3 or sys.argv[1] != "--write":
        sys.exit("usage: python tests/test_compile_results.py --write FILE.npz")
    arrays = {}
    for theory in CASES:
        p, s = _problem(theory)
        state = _flatten("s.", s)
        state["s.rec"] = state["s.rec"][:, :, :1]  # the first samples; the rest is zeros until marched
        arrays |= {f"{theory}/{k}": v for k, v in (_flatten("p.", p) | state).items()}
        engine.march(p, s)
        arrays |= {f"{theory}/end.{k}": np.asarray(getattr(s, k)) for k in _STATE_OUT}
    info = {"commit": REFERENCE, "duration": DURATION, "cases": {k: [list(r) for r in v[2]] for k, v in CASES.items()},
            "written_by": "tests/test_compile_results.py --write, with the commit's src first on PYTHONPATH"}
    np.savez_compressed(sys.argv[2], provenance=np.array(json.dumps(info)), blas_fingerprint=np.array(blas_fingerprint()),
                        **arrays)
    print(len(arrays), "arrays,", sum(v.nbytes for v in arrays.values()), "bytes")
