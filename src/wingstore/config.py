"""Frozen, keyword-only model description; SI units, radians inside.

Every physical parameter of the paper's model (Tang & Dowell 2006, made precise by
SPEC.md) lives in one of these dataclasses, with the paper's value as the default.
Each class validates itself on construction and raises :class:`ConfigError` naming
the offending parameter, so that bad input fails early with a one-line message.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field

__all__ = [
    "ConfigError",
    "Planform",
    "Plate",
    "Store",
    "Freeplay",
    "Lattice",
    "ROM",
    "Air",
    "Damping",
    "ModelConfig",
    "Integrator",
    "Sweep",
    "Study",
    "CALIBRATED_YOUNGS_MODULUS",
]


class ConfigError(ValueError):
    """Invalid model parameter; the message names the parameter."""


def _require(cond: bool, name: str, message: str) -> None:
    if not cond:
        raise ConfigError(f"{name}: {message}")


#: Young's modulus of the Lucite plate [Pa], calibrated once.
#:
#: The paper gives no E for the plate.  With nu = 0.30, rho_m = 1190 kg/m^3 and
#: h = 1.47 mm (SPEC §2), E was chosen so that the first plate-alone frequency of
#: the Argyris model on the 30-division mesh equals the paper's 4.39 Hz:
#: E = (2 pi f1)^2 rho_m h c^4 12 (1 - nu^2) / (h^3 lambda_1), with lambda_1 the
#: first nondimensional eigenvalue (omega^2 rho h c^4 / D) computed by
#: ``wingstore.structure.plate.plate_modes``; ``tests/test_structure.py`` re-derives it.
#: The result, 3.011 GPa, is close to the Duke companion paper's 3.3 GPa for PMMA.
CALIBRATED_YOUNGS_MODULUS = 3.0111e9


@dataclass(frozen=True, kw_only=True)
class Planform:
    """Semi-span 45° delta wing on the tunnel wall (SPEC §1).

    Axes: x streamwise from the apex, y spanwise from the root, z up.  The leading
    edge is x = y, the trailing edge x = c, the tip the point (c, c).
    """

    root_chord: float = 0.381  #: c [m]
    clamp_start: float = 0.0762  #: x where the partial root clamp begins [m]
    clamp_end: float = 0.3048  #: x where the root clamp ends [m]

    def __post_init__(self) -> None:
        _require(self.root_chord > 0, "root_chord", "must be positive")
        _require(0 <= self.clamp_start < self.clamp_end, "clamp_start", "must satisfy 0 <= clamp_start < clamp_end")
        _require(
            self.clamp_end <= self.root_chord + 1e-12,
            "clamp_end",
            f"clamp ({self.clamp_end - self.clamp_start:.4g} m) must lie within the root chord ({self.root_chord} m)",
        )

    @property
    def semi_span(self) -> float:
        """Semi-span b = c for the 45° delta [m]."""
        return self.root_chord

    @property
    def area(self) -> float:
        """True half-wing area c²/2 [m²]."""
        return 0.5 * self.root_chord**2


@dataclass(frozen=True, kw_only=True)
class Plate:
    """Lucite plate and its finite-element discretisation (SPEC §2)."""

    thickness: float = 1.47e-3  #: h [m]
    youngs_modulus: float = CALIBRATED_YOUNGS_MODULUS  #: E [Pa]
    poisson: float = 0.30  #: nu [-]
    density: float = 1190.0  #: rho_m [kg/m^3]
    mesh_divisions: int = 30  #: structured divisions along the root (n^2 triangles)
    n_modes: int = 10  #: nxy transverse modes kept
    in_plane_modes: int = 200  #: mxy in-plane modes for the paper's truncation
    condensation: str = "exact"  #: "exact" (FE space) or "modal" (mxy modes, the paper's)

    def __post_init__(self) -> None:
        _require(self.thickness > 0, "thickness", "must be positive")
        _require(self.youngs_modulus > 0, "youngs_modulus", "must be positive")
        _require(-1 < self.poisson < 0.5, "poisson", "must lie in (-1, 0.5)")
        _require(self.density > 0, "density", "must be positive")
        _require(self.mesh_divisions >= 4, "mesh_divisions", "must be at least 4")
        _require(self.n_modes >= 1, "n_modes", "must be at least 1")
        _require(self.in_plane_modes >= 1, "in_plane_modes", "must be at least 1")
        _require(self.condensation in ("exact", "modal"), "condensation", "must be 'exact' or 'modal'")

    @property
    def bending_stiffness(self) -> float:
        """D = E h³ / (12 (1 - ν²)) [N m]."""
        return self.youngs_modulus * self.thickness**3 / (12.0 * (1.0 - self.poisson**2))

    @property
    def mass_per_area(self) -> float:
        """m = ρ_m h [kg/m²]."""
        return self.density * self.thickness


#: Slender-body integrals of the paper (section IV): ∫S, ∫S(x-e1), ∫S(x-e1)².
PAPER_BODY_INTEGRALS = (3.045e-5, 4.58e-7, 7.657e-8)


@dataclass(frozen=True, kw_only=True)
class Store:
    """External store on the leading edge (SPEC §3, eqs 7–20, 27–28).

    ``span_fraction`` is y_s/c of the fore attachment p1 = (y_s, y_s); the aft
    attachment p2 = (y_s + e2, y_s).  ``body_integrals`` is ``"paper"`` (the
    paper's printed values), ``"geometric"`` (computed from the stated body) or a
    tuple of three floats [m³, m⁴, m⁵].
    """

    span_fraction: float = 0.29  #: y_s / c
    e1: float = 0.127  #: store nose to pitch axis [m]
    e2: float = 0.10  #: fore to aft attachment [m]
    e3: float = -0.021  #: not used by eqs 18–20 [m]
    mass_store: float = 0.033  #: M1 [kg]
    mass_aft: float = 0.0055  #: M2 [kg]
    pitch_inertia: float = 0.4108e-4  #: J_beta [kg m²]
    spring: float = 35.77  #: k_s [N/m] acting at lever e2
    body_integrals: str | tuple[float, float, float] = "paper"
    tube_diameter: float = 0.0159  #: store tube outside diameter [m] (geometric option)
    tube_length: float = 0.136  #: store tube length [m]
    nose_length: float = 0.0254  #: paraboloidal nose length [m]

    def __post_init__(self) -> None:
        _require(0 <= self.span_fraction < 1, "span_fraction", "store span y_s/c must lie in [0, 1)")
        for name in ("e2", "mass_store", "pitch_inertia", "spring", "tube_diameter", "tube_length", "nose_length"):
            _require(getattr(self, name) > 0, name, "must be positive")
        _require(self.mass_aft >= 0, "mass_aft", "must be non-negative")
        bi = self.body_integrals
        if isinstance(bi, str):
            _require(bi in ("paper", "geometric"), "body_integrals", "must be 'paper', 'geometric' or three numbers")
        else:
            _require(len(tuple(bi)) == 3, "body_integrals", "needs three numbers")
            object.__setattr__(self, "body_integrals", tuple(float(v) for v in bi))

    @property
    def pitch_frequency_hz(self) -> float:
        """Store pitch frequency on a rigid wing, √(k_s e2²/J_β)/2π [Hz]."""
        return math.sqrt(self.spring * self.e2**2 / self.pitch_inertia) / (2 * math.pi)


@dataclass(frozen=True, kw_only=True)
class Freeplay:
    """Freeplay at the aft attachment (SPEC §4): gap δ = d·h."""

    gap_ratio: float = 0.0  #: d = δ/h
    law: str = "continuous"  #: "continuous" f = k(x - δ sign x) or "literal" eq 20 (k switched)

    def __post_init__(self) -> None:
        _require(self.gap_ratio >= 0, "gap_ratio", "freeplay gap must be non-negative")
        _require(self.law in ("continuous", "literal"), "law", "must be 'continuous' or 'literal'")


@dataclass(frozen=True, kw_only=True)
class Lattice:
    """Time-domain vortex lattice (SPEC §5, eqs 23–26)."""

    km: int = 15  #: elements along the root chord (Δ = c/km)
    wake_rows: int = 35  #: wake elements behind the trailing edge per strip
    alpha: float = 0.99  #: relaxation of the last wake element, 0 < α ≤ 1
    pressure_point: str = "split"  #: "split" | "vortex" | "centre": where eq 26 evaluates ψ

    def __post_init__(self) -> None:
        _require(self.km >= 2, "km", "must be at least 2")
        _require(self.wake_rows >= 1, "wake_rows", "must be at least 1 (a positive wake length)")
        _require(0 < self.alpha <= 1, "alpha", "must lie in (0, 1]")
        _require(self.pressure_point in ("split", "vortex", "centre"), "pressure_point", "must be split|vortex|centre")


@dataclass(frozen=True, kw_only=True)
class ROM:
    """Aerodynamic eigenmode reduction (eqs 32–34)."""

    n_modes: int = 9  #: Ra
    #: the truncated modes: "rate" (static + first-order term, default), "static"
    #: (the paper's eq 34) or "none"; see ``wingstore.aero.rom``
    correction: str = "rate"

    def __post_init__(self) -> None:
        _require(self.n_modes >= 0, "n_modes", "must be non-negative")
        _require(self.correction in ("rate", "static", "none"), "correction", "must be 'rate', 'static' or 'none'")


@dataclass(frozen=True, kw_only=True)
class Air:
    density: float = 1.225  #: ρ∞ [kg/m³] (not given by the paper)

    def __post_init__(self) -> None:
        _require(self.density > 0, "density", "must be positive")


@dataclass(frozen=True, kw_only=True)
class Damping:
    """Modal viscous damping; the paper has none (default zero)."""

    plate_ratio: float = 0.0  #: ζ of every plate mode
    store_ratio: float = 0.0  #: ζ of store pitch (on a rigid wing)

    def __post_init__(self) -> None:
        _require(0 <= self.plate_ratio < 1, "plate_ratio", "must lie in [0, 1)")
        _require(0 <= self.store_ratio < 1, "store_ratio", "must lie in [0, 1)")


@dataclass(frozen=True, kw_only=True)
class ModelConfig:
    """The whole model; the defaults are the paper's configuration."""

    planform: Planform = field(default_factory=Planform)
    plate: Plate = field(default_factory=Plate)
    store: Store | None = field(default_factory=Store)
    freeplay: Freeplay = field(default_factory=Freeplay)
    lattice: Lattice = field(default_factory=Lattice)
    rom: ROM = field(default_factory=ROM)
    air: Air = field(default_factory=Air)
    damping: Damping = field(default_factory=Damping)

    def with_store_span(self, span_fraction: float | None) -> "ModelConfig":
        """Copy with the store moved (``None``: wing alone)."""
        if span_fraction is None:
            return dataclasses.replace(self, store=None)
        store = self.store or Store()
        return dataclasses.replace(self, store=dataclasses.replace(store, span_fraction=span_fraction))


@dataclass(frozen=True, kw_only=True)
class Integrator:
    """Settings of the nonlinear time march (``wingstore.analysis.simulate``)."""

    aero: str = "rom"  #: "rom" (Ra modes + [rom] correction), "rom-static", "rom-nocorr" or "full"
    plate_nonlinearity: bool = True  #: include the von Kármán force
    corrections: int = 2  #: fixed-point corrections of the midpoint force per step
    newton_tol: float = 1e-6  #: relative change that hands a step to Newton's method
    cubic_tol: float = 1e-4  #: relative singular-value cut of the von Kármán factor
    record_every: int = 1  #: keep every k-th step
    max_tip_over_h: float = 100.0  #: divergence bound on |w_tip|/h
    max_beta_deg: float = 45.0  #: divergence bound on |β| [deg]

    def __post_init__(self) -> None:
        _require(self.aero in ("rom", "rom-static", "rom-nocorr", "full"), "aero", "must be 'rom', 'rom-static', 'rom-nocorr' or 'full'")
        _require(self.corrections >= 1, "corrections", "must be at least 1")
        _require(self.newton_tol > 0, "newton_tol", "must be positive")
        _require(0 <= self.cubic_tol < 1, "cubic_tol", "must lie in [0, 1)")
        _require(self.record_every >= 1, "record_every", "must be at least 1")
        _require(self.max_tip_over_h > 0, "max_tip_over_h", "must be positive")
        _require(self.max_beta_deg > 0, "max_beta_deg", "must be positive")


def _ratios(lo: float, hi: float, n: int) -> tuple[float, ...]:
    return tuple(round(lo + (hi - lo) * k / (n - 1), 6) for k in range(n))


@dataclass(frozen=True, kw_only=True)
class Sweep:
    """A cartesian set of nonlinear cases: spans x gaps x speeds x initial conditions.

    The defaults are the paper's nonlinear study (Figs. 5, 8–10, 17–20): four store
    locations, five gaps, 30 speeds from 0.5 to 1.5 U/Uf and I.C.1–3, 10 s each.
    ``speeds`` [m/s], when given, replaces ``speed_ratios``.  ``beta0_deg`` adds
    initial conditions β(0) (all else zero) to the paper's ``initial_conditions``.
    """

    store_spans: tuple[float, ...] = (0.29, 0.42, 0.55, 0.68)
    gap_ratios: tuple[float, ...] = (0.0, 0.5, 1.0, 1.5, 2.0)
    speed_ratios: tuple[float, ...] = _ratios(0.5, 1.5, 30)
    speeds: tuple[float, ...] = ()
    initial_conditions: tuple[int, ...] = (1, 2, 3)
    beta0_deg: tuple[float, ...] = ()
    duration: float = 10.0  #: simulated time per case [s]
    transient: float = 0.5  #: fraction of each record discarded before the LCO metrics
    batch_size: int = 60  #: cases per batch handed to one worker

    def __post_init__(self) -> None:
        for name in ("store_spans", "gap_ratios", "speed_ratios", "speeds", "initial_conditions", "beta0_deg"):
            object.__setattr__(self, name, tuple(getattr(self, name)))
        _require(len(self.store_spans) > 0, "store_spans", "needs at least one store location")
        for s in self.store_spans:
            _require(0 <= s < 1, "store_spans", f"store span {s} must lie in [0, 1)")
        _require(len(self.gap_ratios) > 0, "gap_ratios", "needs at least one gap")
        _require(all(g >= 0 for g in self.gap_ratios), "gap_ratios", "freeplay gap must be non-negative")
        _require(len(self.speed_ratios) > 0 or len(self.speeds) > 0, "speed_ratios", "needs at least one speed")
        _require(all(r > 0 for r in self.speed_ratios), "speed_ratios", "must be positive")
        _require(all(u > 0 for u in self.speeds), "speeds", "must be positive")
        _require(all(i in (1, 2, 3) for i in self.initial_conditions), "initial_conditions",
                 "the paper's initial conditions are 1, 2 and 3")
        _require(len(self.initial_conditions) + len(self.beta0_deg) > 0, "initial_conditions",
                 "needs at least one initial condition")
        _require(self.duration > 0, "duration", "must be positive")
        _require(0 <= self.transient < 1, "transient", "must lie in [0, 1)")
        _require(self.batch_size >= 1, "batch_size", "must be at least 1")


@dataclass(frozen=True, kw_only=True)
class Study:
    """What a case file holds: the model, the integrator and a sweep."""

    model: ModelConfig = field(default_factory=ModelConfig)
    integrator: Integrator = field(default_factory=Integrator)
    sweep: Sweep = field(default_factory=Sweep)
