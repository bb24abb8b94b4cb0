"""Clearance on a two-store wing: a degenerate distribution gives the deterministic march of the same two-store
configuration exactly (the sampled runs go through the same engine batch as ``simulate``)."""

import numpy as np

from wingstore.analysis.lco import lco_metrics
from wingstore.analysis.simulate import simulate
from wingstore.clearance import loads_clearance, run_clearance
from wingstore.config import Case, InitialCondition

TWO_STORES = """
[plate]
mesh_divisions = 8
n_modes = 4
in_plane_modes = 20
[lattice]
km = 6
wake_rows = 8
[[store]]
span_fraction = 0.29
[[store]]
span_fraction = 0.55
name = "outer"
e2 = 0.08
[uncertain]
"freeplay.gap_ratio" = { dist = "uniform", low = 0.5, high = 0.5 }
[clearance]
speeds = [15.0]
limits = { beta_rms_deg = 0.05 }
samples = 4
sampler = "random"
duration = 2.0
beta0_deg = 0.4
"""


def test_degenerate_clearance_of_a_two_store_wing_is_the_march(tmp_path):
    """Zero-width gap on both stores' shared gap ratio: every sample's w_tip rms equals one deterministic
    ``simulate`` of the two-store model bit for bit, and P is 0 or 1 accordingly."""
    cs = loads_clearance(TWO_STORES)
    res = run_clearance(cs, tmp_path / "out", figures=False)
    cfg = cs.study.model
    assert len(cfg.stores) == 2
    case = Case(store_span=cfg.store.span_fraction, speed=15.0, gap_ratio=0.5, ic=InitialCondition(beta_deg=0.4))
    ref = lco_metrics(simulate([case], config=cfg, duration=2.0), transient=0.5)
    got = res.dataset["w_tip_rms_over_h"].values[:, 0]
    assert np.all(got == ref.w_tip_rms_over_h[0])
    p = res["limits"]["beta_rms_deg"]["probability"][0]
    assert p == float(ref.beta_rms_deg[0] > 0.05)
