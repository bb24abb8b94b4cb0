"""The one time step (``wingstore.analysis.scheme``) and its fast implementation, the compiled batched engine."""

import numpy as np
import pytest

from wingstore.analysis.scheme import MidpointStep, march
from wingstore.analysis.simulate import _force_scale, simulate, simulate_reference
from wingstore.config import Case, InitialCondition, Integrator, ModelConfig
from wingstore.coupling import discrete_system
from wingstore.model import build_model
from wingstore.nonlinear import forces_of

DURATION = 0.3  #: s: 367 steps at 31 m/s

#: at y_s/c = 0.68 and 31 m/s (above the linear flutter speed): I.C.2 with δ = 2h moves the spring deflection
#: x_s = aᵀξ through both gap edges (contact made and lost, Newton steps included); I.C.1 with δ = h/2 stays
#: inside the gap (no contact: only the plate's force acts)
CONTACT = Case(store_span=0.68, speed=31.0, gap_ratio=2.0, ic=InitialCondition.paper(2))
NO_CONTACT = Case(store_span=0.68, speed=31.0, gap_ratio=0.5, ic=InitialCondition.paper(1))


def _spring_deflection_over_gap(cfg, case, X):
    m = build_model(cfg.with_store_span(case.store_span))
    lay = discrete_system(m, case.speed, linear_spring=False).layout
    return X[:, lay.displacement] @ m.structure.spring_vector / (case.gap_ratio * cfg.plate.thickness)


@pytest.mark.parametrize("name", ["paper", "large-deflection"])
@pytest.mark.parametrize("integrator", [Integrator(newton_tol=1e-12), Integrator()], ids=["tight", "default"])
def test_engine_is_the_reference_step(name, integrator):
    """The compiled engine and the reference step (plain NumPy, one case: ``simulate_reference`` marches with
    :class:`MidpointStep`) give the same full states after 367 steps, to round-off, with and without freeplay
    contact, for the von Kármán plate and for the large-deflection plate (its inertia: the rate-dependent force),
    with the step solved tightly and with the default settings.  Tolerance 1e-11 of the state's size: both follow
    the same predictor and fixed-point iterates (summed in another order), their Newton iterations (chord method
    with difference quotients in the engine, exact Jacobians here) stop at a residual of ``newton_residual``
    (1e-12) of the force scale; measured ≤ 3.3e-14."""
    cfg = ModelConfig.preset(name)
    cases = [CONTACT, NO_CONTACT]
    hist = simulate(cases, config=cfg, integrator=integrator, duration=DURATION)
    for k, case in enumerate(cases):
        tip, X = simulate_reference(case, DURATION, config=cfg, integrator=integrator, return_states=True)
        assert hist.status[k] == "ok" and len(tip) == len(hist.tip_over_h[k]) == 368
        xs = np.abs(_spring_deflection_over_gap(cfg, case, X))
        if case is CONTACT:
            assert xs.max() > 1.2 and xs.min() < 1.0  # contact made and lost
        else:
            assert xs.max() < 0.5  # never in contact
        err = np.abs(hist.final_state[k] - X[-1]).max() / np.abs(X[-1]).max()
        assert err < 1e-11, (case, err)
    assert hist.work[0, 1] > 0  # the contact case took Newton steps in the engine


def test_reference_step_solves_the_midpoint_equation():
    """Independent of any march: each reference step's force is the force law at the step's own midpoint state,
    f = f_NL(½(ξⁿ + ξⁿ⁺¹), ½(ξ̇ⁿ + ξ̇ⁿ⁺¹), (ξ̇ⁿ⁺¹ − ξ̇ⁿ)/Δt), and the new state is Φxⁿ + Γf — checked from the
    states alone for the large-deflection plate (whose force depends on all three) through contact.  Tolerance
    1e-10 of the force scale: Newton stops at a residual of 1e-12 of it, and the check recomputes the state from
    xⁿ and xⁿ⁺¹ (round-off of Φxⁿ, ~1e-16 of the state, amplified by the force's stiffness); measured 2.1e-13."""
    cfg = ModelConfig.preset("large-deflection").with_store_span(CONTACT.store_span)
    m = build_model(cfg)
    sy = discrete_system(m, CONTACT.speed, linear_spring=False)
    lay = sy.layout
    forces = forces_of(m)
    gap = CONTACT.gap_ratio * cfg.plate.thickness
    step = MidpointStep.of(sy, lambda q, v, a: forces(q, gap, velocity=v, acceleration=a),
                           lambda q, v, a: forces.jacobian(q, gap, velocity=v, acceleration=a, all_three=True),
                           Integrator(newton_tol=1e-12), _force_scale(m, forces))
    _, X0 = simulate_reference(CONTACT, DURATION, config=ModelConfig.preset("large-deflection"),
                               integrator=Integrator(newton_tol=1e-12), return_states=True)
    X = march(step, X0[0], X0.shape[0] - 1)
    assert np.array_equal(X, X0)  # simulate_reference marches with this step
    d, v = lay.displacement, lay.velocity
    G = sy.Gamma
    f_ref = _force_scale(m, forces)
    worst = 0.0
    for n in range(0, X.shape[0] - 1, 7):
        x, y = X[n], X[n + 1]
        f = forces(0.5 * (x[d] + y[d]), gap, velocity=0.5 * (x[v] + y[v]), acceleration=(y[v] - x[v]) / sy.dt)
        # y = Φx + Γf: the force the step applied, from the states (least squares on the structural rows)
        applied = np.linalg.lstsq(G[lay.velocity.start:], (y - sy.Phi @ x)[lay.velocity.start:], rcond=None)[0]
        worst = max(worst, np.abs(applied - f).max() / max(np.abs(f).max(), f_ref))
    assert worst < 1e-10, worst
