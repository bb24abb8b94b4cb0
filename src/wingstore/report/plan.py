"""The report's resolution: the models it compares (``MODEL_NAMES``, their table columns) and the grids of every
study (:class:`Plan`, :func:`plan`: the paper's, or the quick run's)."""

from __future__ import annotations

from dataclasses import dataclass

from .. import paper
from ..config import Sweep


#: the models of the report: the reproduction, then the converged model and the large-deflection plate beside it
MODEL_NAMES = ("paper", "converged", "large-deflection")
#: the table's column of each model
COLUMNS = {"paper": "paper_method", "converged": "converged", "large-deflection": "large_deflection"}


@dataclass(frozen=True, kw_only=True)
class Plan:
    """Resolution of every study."""

    spans_linear: int  #: store locations for Figs. 3–4 over [0, 0.7]
    sweep: Sweep
    history_duration: float  #: [s]
    beta0_points: int  #: β(0) values over [0, 2]°
    beta0_duration: float  #: [s]
    vg_speeds: int
    #: Uf under α / wake-length changes and with the full lattice (the GAF errors of the ROM forms are
    #: always computed, they take milliseconds)
    aero_sensitivity: bool = False
    #: the grids resolve Up, the jumps and the β(0) interval (the paper's resolution)
    resolves_grids: bool = True
    label: str = "full"
    #: H of the bifurcation diagrams: orbit error ≈ 4e-4 with freeplay, 1e-6 without (``analysis.branches``); the
    #: Floquet multipliers (Hill's method, the cost of a diagram) cost ~ H³
    branch_harmonics: int = 8
    branch_stability_every: int = 4  #: Floquet multipliers at every k-th branch point
    branch_max_points: int = 200  #: most points of one branch
    #: most levels of the diagrams' marginal Floquet re-check (``lco_branches``' ``refine_levels``; None: its
    #: default)
    branch_refine_levels: int | None = None
    #: the (store span, gap) of the bifurcation diagrams (every model; seeded from marches at I.C.1-3)
    branch_cases: tuple = ((0.29, 0.0), (0.29, 0.5), (0.29, 1.0), (0.68, 0.0), (0.68, 0.5), (0.68, 1.0))
    basin_grid: int = 32  #: the basin map's initial conditions per axis
    #: the (store span, gap) whose Up and jump come from continuation (``analysis.transitions``; every model):
    #: the comparison table's
    transition_cases: tuple = tuple((s, d) for s in (0.42, 0.55, 0.68) for d in paper.GAPS)
    #: U/Uf range of the branches and step of the march that seeds them (I.C.1; I.C.1-3 for the diagrams)
    branch_range: tuple = (0.9, 1.6)
    seed_step: float = 0.05
    seed_duration: float = 20.0  #: [s] of each seeding record (its last quarter is classified)
    transition_tol: float = 0.002  #: U/Uf: the switches between attractors bisected by marching to this
    #: perturbed copies of I.C.1 that re-march each bisected switch (``analysis.transitions.march_path``'s round-off
    #: check; 0: none)
    roundoff_copies: int = 4
    beta0_tol: float = 0.01  #: [deg]: the beta(0) threshold bisected by marching to this
    #: the paper's truncations of the static study (in-plane modes mxy; 200 is the paper model's)
    static_mxy: tuple = (50, 200, 800)
    #: (key, value) pairs replacing entries of ``report.studies.EXPERIMENT_ENSEMBLE`` (none: the report's ensemble)
    experiment_ensemble: tuple = ()
    #: the readings table of the paper's in-plane expansion (``report.readings``; the full run only)
    inplane_readings: bool = False


def plan(quick: bool = False) -> Plan:
    """The paper's resolution, or (``quick``) fewer cases with the same record lengths."""
    if quick:
        ratios = (0.6, 0.9, 1.05, 1.2, 1.5)
        return Plan(spans_linear=15, sweep=Sweep(speed_ratios=ratios, batch_size=120), history_duration=10.0,
                    beta0_points=9, beta0_duration=10.0, vg_speeds=30, resolves_grids=False, label="quick",
                    branch_harmonics=4, branch_stability_every=10, branch_max_points=40, basin_grid=12,
                    seed_step=0.1, transition_tol=0.005)
    return Plan(spans_linear=36, sweep=Sweep(), history_duration=10.0, beta0_points=41, beta0_duration=10.0,
                vg_speeds=80, aero_sensitivity=True, inplane_readings=True)
