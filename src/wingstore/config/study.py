"""What is run on a model: initial conditions, cases, the integrator's settings, sweeps and studies.

:class:`InitialCondition` and :class:`Case` describe one nonlinear run, :class:`Integrator` the time
march's settings, :class:`Sweep` a cartesian set of cases (the paper's study points by default, from
``wingstore.paper``) and :class:`Study` what a case file holds.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

from .. import paper
from .checks import ConfigError, _fields_valid, _in, _is_bool, _require, configuration
from .modelconfig import ModelConfig
from .parts import MAX_GAP_RATIO

__all__ = ["InitialCondition", "Case", "Integrator", "Sweep", "Study", "check_divergence_bound", "MAX_SPEED",
           "MAX_SWEEP_CASES"]


#: Highest airspeed the model accepts [m/s]: the vortex lattice is incompressible, valid to
#: Mach ≈ 0.3 (0.3 × 340.3 m/s at sea level).
MAX_SPEED = 102.0


@configuration
@dataclass(frozen=True, kw_only=True)
class InitialCondition:
    """Initial structural state; aerodynamic states start at rest (γ(0) = 0).

    ``tip_over_h``: tip displacement w(0)/h given to the first plate mode (the
    paper's I.C.1 says "zero elsewhere", which a modal model cannot do: the first
    mode scaled to that tip value is used).  ``beta_deg``: β(0) of the (first) store.  ``q``: explicit
    modal displacements [m·√kg] (override ``tip_over_h``).  ``store_betas_deg``: β(0) of every store, in
    their order (overrides ``beta_deg``).  The paper's three are :meth:`InitialCondition.paper` (values in
    ``wingstore.paper.INITIAL_CONDITION_VALUES``).
    """

    tip_over_h: float = 0.0
    beta_deg: float = 0.0
    q: tuple[float, ...] | None = None
    name: str = "custom"
    store_betas_deg: tuple[float, ...] | None = None

    def __post_init__(self) -> None:
        _fields_valid(self)
        _require(abs(self.beta_deg) < 90, "beta0", "initial store pitch must lie in (-90, 90) deg")
        _require(all(abs(b) < 90 for b in self.store_betas_deg or ()), "store_betas_deg",
                 "initial store pitch must lie in (-90, 90) deg")
        _require(abs(self.tip_over_h) <= 1e4, "tip_over_h", "must lie in [-1e4, 1e4] plate thicknesses")

    @classmethod
    def paper(cls, number: int) -> "InitialCondition":
        """The paper's I.C.1 (w_tip/h = 0.001), I.C.2 (β = 0.5°) or I.C.3 (β = 1.0°).

        Parameters
        ----------
        number : int
            1, 2 or 3 (``wingstore.paper.INITIAL_CONDITION_VALUES``).

        Returns
        -------
        InitialCondition

        Raises
        ------
        ConfigError
            ``ic: ...`` for any other number.
        """
        if _is_bool(number) or number not in paper.INITIAL_CONDITION_VALUES:
            raise ConfigError("ic: the paper's initial conditions are 1, 2 and 3")
        return cls(**paper.INITIAL_CONDITION_VALUES[number])

    def scaled(self, factor: float) -> "InitialCondition":
        """This initial condition with every displacement and angle multiplied by ``factor`` (the round-off
        check's copies, ``wingstore.analysis.roundoff``, are ``scaled(1 + eps)``)."""
        return dataclasses.replace(self, tip_over_h=self.tip_over_h * factor, beta_deg=self.beta_deg * factor,
                       q=None if self.q is None else tuple(v * factor for v in self.q),
                       store_betas_deg=None if self.store_betas_deg is None else
                       tuple(b * factor for b in self.store_betas_deg))


@configuration
@dataclass(frozen=True, kw_only=True)
class Case:
    """One nonlinear run: store location (None: no store), airspeed, gap ratio, initial condition.

    With several stores, ``store_span`` is the first store's station (None removes every store) and
    ``gap_ratio`` the gap of every store without its own ``Store.gap_ratio``.
    """

    store_span: float | None
    speed: float  #: U [m/s]
    gap_ratio: float = 0.0  #: d = δ/h
    ic: InitialCondition = field(default_factory=InitialCondition)

    def __post_init__(self) -> None:
        _fields_valid(self)
        if self.store_span is not None:
            _require(0 <= self.store_span < 1, "store_span", "store span y_s/c must lie in [0, 1)")
        _require(0 < self.speed <= MAX_SPEED, "speed", f"must lie in (0, {MAX_SPEED:g}] m/s (the lattice is "
                 f"incompressible: Mach <= 0.3; got {self.speed!r})")
        _require(0 <= self.gap_ratio <= MAX_GAP_RATIO, "gap_ratio", f"freeplay gap must lie in [0, {MAX_GAP_RATIO:g}]")


@configuration
@dataclass(frozen=True, kw_only=True)
class Integrator:
    """Settings of the nonlinear time march (``wingstore.analysis.simulate``): the time step's solve and records.

    The step is the implicit midpoint rule; :class:`wingstore.analysis.scheme.MidpointStep` is its reference
    implementation (plain NumPy, one case, these settings) and the compiled engine (``wingstore.analysis.engine``)
    its fast batched one, tested against it.  The aerodynamic model marched is the configuration's ROM (``[rom]``).
    """

    plate_nonlinearity: bool = True  #: include the plate's nonlinear force (von Kármán or large-deflection)
    corrections: int = 2  #: fixed-point corrections of the midpoint force per step
    newton_tol: float = 1e-6  #: relative change of the force that counts as converged (else Newton)
    newton_iterations: int = 20  #: most Newton iterations per step
    newton_residual: float = 1e-12  #: Newton stops when ``max |f − f_NL(f)| <= this * max(|f_NL|, k_s h)``
    #: relative energy share below which a component of the plate's nonlinear law (the von Kármán cubic or the
    #: large-deflection quintic) is dropped
    plate_law_tol: float = 1e-4
    record_every: int = 1  #: keep every k-th step
    max_tip_over_h: float = 100.0  #: divergence bound on ``|w_tip|/h``
    max_beta_deg: float = 45.0  #: divergence bound on ``|β|`` [deg]

    def __post_init__(self) -> None:
        _fields_valid(self)
        _in(self.corrections, 1, 50, "corrections")
        _require(0 < self.newton_tol < 1, "newton_tol", "must lie in (0, 1)")
        _in(self.newton_iterations, 1, 200, "newton_iterations")
        _require(0 < self.newton_residual <= 1e-3, "newton_residual", "must lie in (0, 1e-3]")
        _require(0 <= self.plate_law_tol < 1, "plate_law_tol", "must lie in [0, 1)")
        _in(self.record_every, 1, 10**6, "record_every")
        _require(self.max_tip_over_h > 0, "max_tip_over_h", "must be positive")
        _require(0 < self.max_beta_deg <= 180, "max_beta_deg", "must lie in (0, 180]")

    @property
    def cubic_tol(self) -> float:
        """Deprecated name of :attr:`plate_law_tol` (kept for one release: it governs the quintic law too)."""
        return self.plate_law_tol


#: most cases of one sweep (a sanity bound: 10^6 cases of 10 s are weeks on a workstation)
MAX_SWEEP_CASES = 10**6


@configuration
@dataclass(frozen=True, kw_only=True)
class Sweep:
    """A cartesian set of nonlinear cases: spans x gaps x speeds x initial conditions.

    The defaults are the paper's nonlinear study (Figs. 5, 8–10, 17–20): four store
    locations, five gaps, 30 speeds from 0.5 to 1.5 U/Uf and I.C.1–3, 10 s each.
    ``speeds`` [m/s], when given, replaces ``speed_ratios``.  ``beta0_deg`` adds
    initial conditions β(0) (all else zero) to the paper's ``initial_conditions``.
    """

    store_spans: tuple[float, ...] = paper.STORE_SPANS
    gap_ratios: tuple[float, ...] = paper.GAPS
    speed_ratios: tuple[float, ...] = paper.SPEED_RATIOS
    speeds: tuple[float, ...] = ()
    initial_conditions: tuple[int, ...] = tuple(paper.INITIAL_CONDITION_VALUES)
    beta0_deg: tuple[float, ...] = ()
    duration: float = paper.RECORD_LENGTH_S  #: simulated time per case [s]
    transient: float = 0.5  #: fraction of each record discarded before the LCO metrics
    batch_size: int = 60  #: cases per batch handed to one worker

    def __post_init__(self) -> None:
        _fields_valid(self)
        _require(len(self.store_spans) > 0, "store_spans", "needs at least one store location")
        for s in self.store_spans:
            _require(0 <= s < 1, "store_spans", f"store span {s} must lie in [0, 1)")
        _require(len(self.gap_ratios) > 0, "gap_ratios", "needs at least one gap")
        _require(all(0 <= g <= MAX_GAP_RATIO for g in self.gap_ratios), "gap_ratios",
                 f"freeplay gap must lie in [0, {MAX_GAP_RATIO:g}]")
        _require(len(self.speed_ratios) > 0 or len(self.speeds) > 0, "speed_ratios", "needs at least one speed")
        _require(all(0 < r <= 10 for r in self.speed_ratios), "speed_ratios", "must lie in (0, 10]")
        _require(all(0 < u <= MAX_SPEED for u in self.speeds), "speeds",
                 f"must lie in (0, {MAX_SPEED:g}] m/s (incompressible lattice: Mach <= 0.3)")
        _require(all(i in (1, 2, 3) for i in self.initial_conditions), "initial_conditions",
                 "the paper's initial conditions are 1, 2 and 3")
        _require(all(abs(b) < 90 for b in self.beta0_deg), "beta0_deg", "must lie in (-90, 90) deg")
        _require(len(self.initial_conditions) + len(self.beta0_deg) > 0, "initial_conditions",
                 "needs at least one initial condition")
        _require(0 < self.duration <= 3600, "duration", "must lie in (0, 3600] s")
        _require(0 <= self.transient < 1, "transient", "must lie in [0, 1)")
        _in(self.batch_size, 1, 100_000, "batch_size")
        _require(self.n_cases <= MAX_SWEEP_CASES, "sweep", f"{self.n_cases} cases; at most {MAX_SWEEP_CASES}")

    @property
    def n_cases(self) -> int:
        """Number of cases: spans x gaps x speeds x initial conditions."""
        speeds = len(self.speeds) if self.speeds else len(self.speed_ratios)
        return (len(self.store_spans) * len(self.gap_ratios) * speeds
                * (len(self.initial_conditions) + len(self.beta0_deg)))


_UNSET = object()


@configuration
@dataclass(frozen=True, kw_only=True, init=False)
class Study:
    """What a case file holds: the model configuration, the integrator and a sweep.

    Parameters
    ----------
    config : ModelConfig
        The model (the case file's model tables); default the paper's configuration.
    integrator : Integrator
        The settings of the nonlinear time march (``[integrator]``).
    sweep : Sweep
        The cases of ``wingstore sweep`` and a single run's record length (``[sweep]``).
    model : ModelConfig, optional
        Deprecated spelling of ``config`` (kept for one release; it wins when both are given, as
        ``dataclasses.replace(study, model=...)`` passes both).
    """

    config: ModelConfig = field(default_factory=ModelConfig)
    integrator: Integrator = field(default_factory=Integrator)
    sweep: Sweep = field(default_factory=Sweep)

    def __init__(self, *, config=_UNSET, integrator=_UNSET, sweep=_UNSET, model=_UNSET) -> None:
        if model is not _UNSET:  # the deprecated spelling
            config = model
        object.__setattr__(self, "config", ModelConfig() if config is _UNSET else config)
        object.__setattr__(self, "integrator", Integrator() if integrator is _UNSET else integrator)
        object.__setattr__(self, "sweep", Sweep() if sweep is _UNSET else sweep)
        self.__post_init__()

    def __post_init__(self) -> None:
        _fields_valid(self)
        check_divergence_bound(self.integrator, self.config)

    @property
    def model(self) -> ModelConfig:
        """Deprecated alias of :attr:`config` (kept for one release)."""
        return self.config

    def record(self) -> dict:
        """Every input as plain values (``dataclasses.asdict``), the model under its original key ``"model"``.

        The digests of sweeps and clearance studies are taken of this form, so they did not change when the
        field was renamed to ``config``.
        """
        out = dataclasses.asdict(self)
        out["model"] = out.pop("config")
        return out


def check_divergence_bound(integrator: Integrator, config: ModelConfig) -> None:
    """``integrator.max_tip_over_h`` h must not exceed the root chord c of ``config``.

    A tip deflection of one chord (an average slope of 45° from root to tip) is far beyond every plate
    theory of the model — von Kármán's moderate rotations end at 0.1 c, the large-deflection model's
    verified range at 0.2 c (``wingstore.analysis.lco.validity``) — so a larger divergence bound only lets
    a diverging record grow past the single-precision range of its samples (3.4e38) instead of stopping it.
    """
    h, c = config.plate.thickness, config.planform.root_chord
    _require(integrator.max_tip_over_h * h <= c, "integrator.max_tip_over_h",
             f"must be at most c/h = {c / h:.4g} (got {integrator.max_tip_over_h:g}: a divergence bound beyond a "
             f"tip deflection of one root chord, {c:g} m, where no plate theory of the model holds)")
