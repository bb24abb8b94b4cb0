"""The batched engine: a lane's result does not depend on the lanes beside it, and a run compiles only the
plate law of its own theory."""

import json
import os
import subprocess
import sys

import numpy as np
import pytest

from wingstore.analysis.simulate import simulate
from wingstore.config import Case, InitialCondition, Integrator, ModelConfig

#: the step solved to round-off, so every lane takes the same iterations alone and in the batch
TIGHT = Integrator(newton_tol=1e-12)


@pytest.mark.parametrize("name", ["converged", "large-deflection"])
def test_lane_alone_equals_lane_in_a_mixed_batch(name):
    """In one work unit, lanes resting on the gap, decaying, and marching at large amplitude (Newton steps) take
    the batched paths — Γ_s f as one GEMM per group block while at least a quarter of the lanes iterate, the force
    of all iterating lanes in one call — while a case marched alone takes the per-lane path (one row).  The two
    evaluate the same sums in other orders, so they agree to round-off: 1e-6 of each record's amplitude, the
    float32 precision of the records (the records are 0.4 s long, too short for round-off to grow visibly)."""
    cfg = ModelConfig.preset(name)
    amps = (0.001, 0.3, 3.0, 20.0)
    cases = [Case(store_span=0.68, speed=30.0 if k % 2 else 22.0, gap_ratio=(k % 3) * 1.0,
                  ic=InitialCondition(tip_over_h=amps[k % 4])) for k in range(8)]
    batch = simulate(cases, config=cfg, integrator=TIGHT, duration=0.4)
    assert batch.work[:, 1].sum() > 0  # Newton ran in the batch
    for k, c in enumerate(cases):
        alone = simulate([c], config=cfg, integrator=TIGHT, duration=0.4)
        a, b = np.asarray(batch.tip_over_h[k]), np.asarray(alone.tip_over_h[0])
        assert batch.status[k] == alone.status[0] and a.shape == b.shape
        assert np.allclose(a, b, rtol=0, atol=1e-6 * np.abs(b).max()), (k, np.abs(a - b).max() / np.abs(b).max())


_PROBE = """
import json
from numba.core import types
from wingstore import forcelaws
from wingstore.analysis import engine
from wingstore.analysis.simulate import simulate
from wingstore.config import Case, ModelConfig
simulate([Case(store_span=0.68, speed=25.0)], config=ModelConfig.preset("converged"), duration=0.02)


def parts(sig):
    for t in sig:
        if isinstance(t, types.BaseNamedTuple) and "law" in t.fields:
            t = t.types[t.fields.index("law")]
        if isinstance(t, types.BaseNamedTuple) and "K6" in t.fields:
            yield [str(t.types[t.fields.index(k)]) for k in ("K6", "inertia")]


laws = [x for d in (engine.advance, forcelaws.nonlinear_force_rows) for sig in d.signatures for x in parts(sig)]
print(json.dumps({"advance": len(engine.advance.signatures), "laws": laws,
                  "sextic_K6": [str(s[1]) for s in forcelaws._sextic_force.signatures],
                  "pair_inertia": [str(s[4]) for s in forcelaws._pair_force.signatures]}))
"""


def test_von_karman_run_compiles_nothing_of_the_large_deflection_law():
    """A fresh process marching the von Kármán plate has one specialisation of the kernel, whose plate law types
    the sextic and the inertia as absent (``None``): numba compiled, or loaded from its cache, no code for them."""
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(p for p in sys.path if p)}
    out = subprocess.run([sys.executable, "-c", _PROBE], env=env, capture_output=True, text=True, check=True)
    sigs = json.loads(out.stdout.strip().splitlines()[-1])
    assert sigs["advance"] == 1
    # the plate law in every signature of the kernel and of the force rows: the sextic and the inertia typed none
    assert sigs["laws"] and all(p == ["none", "none"] for p in sigs["laws"])
    # and the law's parts, where compiled on their own (a cache hit loads them inside the kernel instead)
    assert set(sigs["pair_inertia"]) <= {"none"} and set(sigs["sextic_K6"]) <= {"none"}
