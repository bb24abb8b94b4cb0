"""The batched build of per-sample linear systems (``wingstore.coupling.discrete_systems``) against the direct
one-by-one build (``discrete_system``), and a clearance batch of per-sample systems against one march per sample
(docs/model.md, freeplay clearance)."""

import dataclasses

import numpy as np

from wingstore.analysis.simulate import _groups, simulate
from wingstore.config import Case, InitialCondition, Integrator, ModelConfig, Store
from wingstore.coupling import discrete_system, discrete_systems
from wingstore.model import build_model

CFG = ModelConfig().with_store_span(0.68)


def _configs():
    """Configurations a clearance draws per sample: the store's mass, inertia, spring and damping, the air density
    and the plate damping; the base; and a second store (another state size in the same batch)."""
    st, air, dmp = CFG.store, CFG.air, CFG.damping
    out = [CFG]
    for k in range(4):
        out.append(dataclasses.replace(CFG, store=dataclasses.replace(
            st, mass_store=st.mass_store * (0.9 + 0.07 * k), pitch_inertia=st.pitch_inertia * (1.1 - 0.05 * k),
            spring=st.spring * (0.8 + 0.15 * k))))
    out.append(dataclasses.replace(CFG, air=dataclasses.replace(air, density=1.1)))
    out.append(dataclasses.replace(CFG, damping=dataclasses.replace(dmp, store_ratio=0.02, plate_ratio=0.03)))
    out.append(CFG.with_stores([CFG.store, Store(span_fraction=0.29, gap_ratio=0.5)]))
    return out


def test_batched_build_equals_the_direct_build():
    """Every Φ, Γ, L1, L0, S and Δt of the batch equals the direct build's bit for bit (the same expressions for
    the shared aerodynamic blocks and the same LAPACK solve per system: no tolerance is needed, and any
    reordering of the arithmetic would show here as a last-bit difference)."""
    models = [build_model(c) for c in _configs()]
    for speed in (22.0, 26.0):
        for linear_spring in (False, True):
            batch = discrete_systems(models, speed, linear_spring=linear_spring)
            assert len(batch) == len(models)
            for m, b in zip(models, batch):
                d = discrete_system(m, speed, linear_spring=linear_spring)
                assert b.layout == d.layout and b.dt == d.dt and b.speed == d.speed
                for name in ("L1", "L0", "S", "Phi", "Gamma"):
                    np.testing.assert_array_equal(getattr(b, name), getattr(d, name), err_msg=name)
                assert not b.L1.flags.writeable
    assert discrete_systems([], 22.0) == []


def test_march_groups_use_the_batched_systems():
    """``simulate``'s groups hold the batched systems, equal to the direct build, in the order of their cases."""
    cfgs = _configs()[:5]
    cases = [Case(store_span=0.68, speed=u, gap_ratio=0.5, ic=InitialCondition(beta_deg=0.5))
             for u in (22.0, 26.0) for _ in cfgs]
    glist = _groups(cases, CFG, Integrator(), configs=cfgs * 2)
    assert len(glist) == 10
    for g in glist:
        for i in g.index:  # each group is its cases' configuration and speed
            assert g.model.config == (cfgs * 2)[i].with_store_span(0.68) and g.system.speed == cases[i].speed
        d = discrete_system(g.model, g.system.speed, linear_spring=False)
        np.testing.assert_array_equal(g.system.Phi, d.Phi)
        np.testing.assert_array_equal(g.system.Gamma, d.Gamma)
    # and a batch of distinct systems marches each case as it marches alone: the same systems; the trial states
    # of a unit of distinct systems are formed per lane (axpy), a lone case's by a one-row GEMM, which round
    # differently
    together = simulate(cases[:3], config=CFG, configs=cfgs[:3], integrator=Integrator(plate_nonlinearity=False),
                        duration=0.5)
    for k in range(3):
        alone = simulate([cases[k]], config=cfgs[k], integrator=Integrator(plate_nonlinearity=False), duration=0.5)
        b = alone.tip_over_h[0]
        # float32 records: a few units of their last place (6e-8 relative); a wrong system (another store mass
        # or inertia) changes them by orders of magnitude more
        np.testing.assert_allclose(together.tip_over_h[k], b, rtol=0, atol=5e-7 * np.abs(b).max())
