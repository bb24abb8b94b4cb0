"""Seeds fitted from the march's own records (``simulate(..., record_modes=True)``) against seeds marched on
from the record's final state by the one-case reference step (``analysis.scheme``), which is how a record
without the modal channels is seeded."""

import numpy as np
import pytest

from wingstore.analysis.branches import wing_problem
from wingstore.analysis.branches.seeding import march_wing, periodicity, seed_orbit
from wingstore.analysis.simulate import simulate
from wingstore.config import Case, InitialCondition, ModelConfig
from wingstore.coupling import discrete_system
from wingstore.model import build_model


@pytest.fixture(scope="module")
def wing():
    return build_model(ModelConfig.preset("paper").with_store_span(0.68))


def test_modal_channels_are_the_state_displacements(wing):
    """The channels q1..qN follow the named sensors and end on the final state's modal displacements (float32
    records: 1e-6 of the largest displacement)."""
    cfg = wing.config
    hist = simulate([Case(store_span=0.68, speed=22.0, gap_ratio=0.5, ic=InitialCondition.paper(3))], config=cfg,
                    duration=0.5, record_modes=True)
    N = wing.wing.n_modes
    assert hist.sensor_names[-N:] == tuple(f"q{i + 1}" for i in range(N)) and hist.n_modal_channels == N
    q = hist.sensor_w[0][-N:]
    assert q.shape[1] == hist.tip_over_h[0].size
    x_end = hist.final_state[0][discrete_system(wing, 22.0, linear_spring=False).layout.q]
    assert np.abs(q[:, -1] - x_end).max() <= 1e-6 * np.abs(q).max()
    # the tip channel is the same combination of them (w_tip = ψ_tip · q)
    tip = wing.wing.psi_tip @ q / cfg.plate.thickness
    assert np.abs(tip - hist.tip_over_h[0]).max() <= 1e-5 * np.abs(tip).max()
    plain = simulate([Case(store_span=0.68, speed=22.0, gap_ratio=0.5, ic=InitialCondition.paper(3))], config=cfg,
                     duration=0.5)
    assert plain.sensor_names == () and plain.n_modal_channels == 0
    assert np.array_equal(plain.tip_over_h[0], hist.tip_over_h[0])


def test_seed_from_the_record_is_the_marched_on_seed(wing):
    """An LCO at 27 m/s, d = 0.5 (20 s from I.C.1): the seed from the record's last three periods and the seed
    from three more periods marched by the reference step converge to one orbit — amplitude and frequency are
    phase-invariant, so they agree to the Newton tolerance (1e-8 relative), and the record's phase is the
    final state's (the two unknown vectors agree to the fits' difference, 1e-3)."""
    problem = wing_problem(wing, 0.5)
    run = march_wing(wing, 0.5, [27.0], (1,), 20.0)[0]
    kind, _, period, _ = periodicity(run.tip_over_h, run.beta_deg, run.dt)
    assert kind == "periodic"
    hb_a, ya, msg_a = seed_orbit(problem, 27.0, run.final_state, period, 4, samples=run.xi)
    hb_b, yb, msg_b = seed_orbit(problem, 27.0, run.final_state, period, 4)
    assert ya is not None and yb is not None, (msg_a, msg_b)
    assert abs(hb_a.tip_rms(ya) / hb_b.tip_rms(yb) - 1) < 1e-8
    assert abs(hb_a.omega(ya) / hb_b.omega(yb) - 1) < 1e-8
    assert np.abs(ya - yb).max() < 1e-3 * np.abs(yb).max()


def test_named_sensors_are_not_taken_for_modes(wing):
    """A named sensor whose name looks like a modal channel (``q1``) stays a sensor: the modal channels are the
    last N, and the seed's displacements are ξ (the modes, then the store's pitch) whatever the sensors are."""
    import dataclasses

    from wingstore.analysis.branches.seeding import marched_runs
    from wingstore.config import Sensor

    cfg = dataclasses.replace(wing.config, sensors=(Sensor(name="q1", x=0.3, y=0.1),))
    hist = simulate([Case(store_span=0.68, speed=22.0, gap_ratio=0.5, ic=InitialCondition.paper(3))], config=cfg,
                    duration=0.5, record_modes=True)
    N = wing.wing.n_modes
    assert hist.n_modal_channels == N and len(hist.sensor_names) == N + 1
    xi = marched_runs(hist)[0].xi
    assert xi.shape[1] == N + 1
    x_end = hist.final_state[0][discrete_system(wing, 22.0, linear_spring=False).layout.q]
    assert np.abs(xi[-1, :N] - x_end).max() <= 1e-6 * np.abs(xi[:, :N]).max()
