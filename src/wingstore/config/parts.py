"""The parts of the model: plate, store, sensors, freeplay, lattice, ROM, air and damping.

One frozen dataclass per case-file table (``[plate]``, ``[store]``, ``[sensors]``, ``[freeplay]``,
``[lattice]``, ``[rom]``, ``[air]``, ``[damping]``), each validating itself on construction; the lattice's
and the mesh's sizes are checked against the measured cost model of ``wingstore.sizes``.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass

from .. import paper
from ..sizes import lattice_estimate, plate_estimate
from .checks import _fields_valid, _in, _require, _require_size, _short, configuration

__all__ = ["Plate", "Store", "Sensor", "Freeplay", "Lattice", "ROM", "Air", "Damping", "check_theory", "PLATE_THEORIES",
           "CALIBRATED_YOUNGS_MODULUS", "MAX_PLATE_MODES", "MAX_IN_PLANE_MODES", "INPLANE_BASES", "PAPER_BODY_INTEGRALS",
           "STATION_TOL", "MAX_GAP_RATIO"]


#: Young's modulus of the Lucite plate [Pa], calibrated once.
#:
#: The paper gives no E for the plate.  With nu = 0.30, rho_m = 1190 kg/m^3 (PMMA
#: handbook values) and h = 1.47 mm, E was chosen so that the first plate-alone
#: frequency of the Argyris model on the 30-division mesh equals the paper's 4.39 Hz:
#: E = (2 pi f1)^2 rho_m h c^4 12 (1 - nu^2) / (h^3 lambda_1), with lambda_1 the
#: first nondimensional eigenvalue (omega^2 rho h c^4 / D) computed by
#: ``wingstore.structure.plate.plate_modes``; ``tests/test_structure.py`` re-derives it.
#: The result, 3.011 GPa, is close to the Duke companion paper's 3.3 GPa for PMMA.
CALIBRATED_YOUNGS_MODULUS = 3.0111e9


#: most transverse modes: the von Kármán factor grows like N⁴ (N = 40: 9e6 numbers per component set), and
#: modes above ~40 (several hundred Hz) are not resolved by the lattice nor by Δt = Δx/U
MAX_PLATE_MODES = 40
#: most in-plane modes of the paper's truncation (each is an eigenvector of the ~3800-DOF membrane)
MAX_IN_PLANE_MODES = 1500
#: the plate theories, one spelling each (``[plate] theory`` and the ``theory`` of the structure's own functions):
#: von Kármán's moderate rotations (the paper's) and the geometrically exact large-deflection theory
PLATE_THEORIES = ("von-karman", "large-deflection")
#: readings of the paper's in-plane expansion u = Σ a_m U_m, v = Σ b_n V_n (eqs 1–2) for the modal condensation
#: (``docs/model.md``): the mxy coupled in-plane modes, their x/y components as 2 × mxy separate functions, or the
#: mxy modes of the u-only and of the v-only in-plane problems
INPLANE_BASES = ("coupled", "components", "families")


@configuration
@dataclass(frozen=True, kw_only=True)
class Plate:
    """Lucite plate and its finite-element discretisation (``docs/model.md``, structure).

    ``condensation`` is how the in-plane field is eliminated from the von Kármán
    energy: ``"modal"`` — the paper's truncation to ``in_plane_modes`` (mxy)
    in-plane eigenmodes — or ``"exact"`` — the whole in-plane FE space, for which
    ``in_plane_modes`` is not used and must be ``None``.
    """

    thickness: float = 1.47e-3  #: h [m] (at the root when ``tip_thickness`` is set)
    #: thickness at the tip [m], varying linearly in y from ``thickness`` at the root; None: uniform
    tip_thickness: float | None = None
    youngs_modulus: float = CALIBRATED_YOUNGS_MODULUS  #: E [Pa]
    poisson: float = 0.30  #: nu [-]
    density: float = 1190.0  #: rho_m [kg/m^3]
    mesh_divisions: int = 30  #: n: about n^2 triangles (the 45° delta: n divisions along the root, n^2 triangles)
    n_modes: int = 10  #: nxy transverse modes kept
    condensation: str = "modal"  #: "modal" (mxy in-plane modes, the paper's) or "exact" (FE space)
    in_plane_modes: int | None = 200  #: mxy for the modal condensation; None with "exact"
    #: the modal condensation's in-plane functions (``INPLANE_BASES``): "coupled" (mxy in-plane modes, one
    #: amplitude each), "components" or "families" (2 × mxy separate u- and v-functions); "coupled" with "exact"
    inplane_basis: str = "coupled"
    #: "von-karman" (the paper's plate theory) or "large-deflection" (geometrically exact Kirchhoff–Love
    #: kinematics with the inertia of the slaved in-plane motion; ``wingstore.structure.large_deflection``)
    theory: str = "von-karman"

    def __post_init__(self) -> None:
        _fields_valid(self)
        _require(self.thickness > 0, "thickness", "must be positive")
        if self.tip_thickness is not None:
            r = self.tip_thickness / self.thickness
            _require(0.2 <= r <= 5.0, "tip_thickness", f"tip/root thickness ratio must lie in [0.2, 5] (got {r:.3g}): "
                     "the plate stays a thin Kirchhoff plate of slowly varying thickness")
        _require(self.youngs_modulus > 0, "youngs_modulus", "must be positive")
        _require(-1 < self.poisson < 0.5, "poisson", "must lie in (-1, 0.5)")
        _require(self.density > 0, "density", "must be positive")
        _require(self.mesh_divisions >= 4, "mesh_divisions", f"must be at least 4 (got {self.mesh_divisions})")
        _require_size(plate_estimate(self.mesh_divisions), "mesh_divisions")
        _in(self.n_modes, 1, MAX_PLATE_MODES, "n_modes", " (modes above ~40 are resolved neither by the lattice "
            "nor by the time step, and the von Kármán factor grows like N^4)")
        _require(self.condensation in ("exact", "modal"), "condensation", "must be 'exact' or 'modal'")
        check_theory(self.theory)
        _require(self.theory == "von-karman" or self.condensation == "exact", "condensation",
                 "the large-deflection theory condenses the in-plane field exactly: use condensation = 'exact'")
        _require(self.inplane_basis in INPLANE_BASES, "inplane_basis",
                 f"must be one of {', '.join(map(repr, INPLANE_BASES))} (got {self.inplane_basis!r})")
        if self.condensation == "modal":
            _require(self.in_plane_modes is not None, "in_plane_modes", "the modal condensation needs mxy")
            _in(self.in_plane_modes, 1, MAX_IN_PLANE_MODES, "in_plane_modes")
        else:
            _require(self.in_plane_modes is None, "in_plane_modes",
                     "is only used by condensation = 'modal' (the exact condensation keeps the whole in-plane space)")
            _require(self.inplane_basis == "coupled", "inplane_basis", "is only used by condensation = 'modal' "
                     "(the exact condensation keeps the whole in-plane space; leave it 'coupled')")

    @property
    def thickness_ratio(self) -> float:
        """h_tip / h_root (1 for a uniform plate)."""
        return 1.0 if self.tip_thickness is None else self.tip_thickness / self.thickness

    @property
    def bending_stiffness(self) -> float:
        """D = E h³ / (12 (1 - ν²)) [N m] (at the root)."""
        return self.youngs_modulus * self.thickness**3 / (12.0 * (1.0 - self.poisson**2))

    @property
    def mass_per_area(self) -> float:
        """m = ρ_m h [kg/m²] (at the root)."""
        return self.density * self.thickness


def check_theory(theory) -> str:
    """``theory`` when it is one of :data:`PLATE_THEORIES`, else a one-line :class:`ConfigError` naming them.

    Parameters
    ----------
    theory : str
        ``"von-karman"`` or ``"large-deflection"``.

    Returns
    -------
    str
        ``theory``.
    """
    _require(theory in PLATE_THEORIES, "theory",
             f"must be {' or '.join(map(repr, PLATE_THEORIES))} (got {_short(theory)})")
    return theory


#: Slender-body integrals of the paper (section IV): ∫S, ∫S(x-e1), ∫S(x-e1)².
PAPER_BODY_INTEGRALS = (3.045e-5, 4.58e-7, 7.657e-8)


@configuration
@dataclass(frozen=True, kw_only=True)
class Store:
    """External store under the wing (eqs 7–20, 27–28).

    ``span_fraction`` is y_s/b of the fore attachment p1 (b the semi-span; y_s/c on
    the 45° delta), which sits ``chord_fraction`` of the local chord behind the
    leading edge (0: on it, the paper's p1 = (y_s, y_s)); the aft attachment is
    p2 = p1 + (e2, 0).  ``body_integrals`` is ``"paper"`` (the
    paper's printed values), ``"geometric"`` (computed from the stated body) or a
    tuple of three floats [m³, m⁴, m⁵] with ∫S > 0, ∫S(x−e1)² > 0 and
    (∫S(x−e1))² ≤ ∫S ∫S(x−e1)² (Cauchy–Schwarz: any real body satisfies it).
    """

    span_fraction: float = paper.STORE_SPANS[0]  #: y_s / b (y_s / c on the 45° delta); default the paper's 0.29
    chord_fraction: float = 0.0  #: fore attachment behind the leading edge, in local chords
    e1: float = 0.127  #: store nose to pitch axis [m]
    e2: float = 0.10  #: fore to aft attachment [m]
    mass_store: float = 0.033  #: M1 [kg]
    mass_aft: float = 0.0055  #: M2 [kg]
    pitch_inertia: float = 0.4108e-4  #: J_beta [kg m²]
    spring: float = 35.77  #: k_s [N/m] acting at lever e2
    body_integrals: str | tuple[float, float, float] = "paper"
    tube_diameter: float = 0.0159  #: store tube outside diameter [m] (geometric option)
    tube_length: float = 0.136  #: store tube length [m]
    nose_length: float = 0.0254  #: paraboloidal nose length [m]
    #: the store's name in the outputs (``beta_<name>_deg`` with several stores); None: ``store1``, ``store2``, …
    #: in the order of the stores (``docs/conventions.md``, several stores)
    name: str | None = None
    #: this store's freeplay gap d = δ/h; None: the run's gap (``[freeplay] gap_ratio``, a sweep's ``gap_ratios``)
    gap_ratio: float | None = None
    #: this store's freeplay law ("continuous" | "literal"); None: ``[freeplay] law``
    freeplay_law: str | None = None

    def __post_init__(self) -> None:
        _fields_valid(self)
        bi = self.body_integrals
        _require(0 <= self.span_fraction < 1, "span_fraction", "store span y_s/b must lie in [0, 1)")
        _require(0 <= self.chord_fraction < 1, "chord_fraction", "must lie in [0, 1) local chords")
        for name in ("e2", "pitch_inertia", "tube_diameter", "tube_length", "nose_length"):
            _require(getattr(self, name) > 0, name, "must be positive")
        # zero mass and zero spring are accepted: such a store (with zero body integrals) leaves the wing unchanged
        for name in ("e1", "mass_store", "mass_aft", "spring"):
            _require(getattr(self, name) >= 0, name, "must be non-negative")
        if self.name is not None:
            _require(re.fullmatch(r"[A-Za-z][A-Za-z0-9_]{0,31}", self.name) is not None, "name",
                     f"must be a letter then letters, digits or _ (at most 32; it names outputs), got {self.name!r}")
        if self.gap_ratio is not None:
            _require(0 <= self.gap_ratio <= MAX_GAP_RATIO, "gap_ratio",
                     f"freeplay gap must lie in [0, {MAX_GAP_RATIO:g}] (got {self.gap_ratio!r})")
        _require(self.freeplay_law in (None, "continuous", "literal"), "freeplay_law",
                 "must be 'continuous' or 'literal'")
        if isinstance(bi, str):
            _require(bi in ("paper", "geometric"), "body_integrals", "must be 'paper', 'geometric' or three numbers")
        else:
            i0, i1, i2 = self.body_integrals
            _require(i0 >= 0 and i2 >= 0, "body_integrals", "int S and int S (x-e1)^2 must be non-negative")
            _require(i1 * i1 <= i0 * i2 * (1 + 1e-12), "body_integrals",
                     "(int S (x-e1))^2 must not exceed int S * int S (x-e1)^2 (no real body has that)")

    @property
    def pitch_frequency_hz(self) -> float:
        """Store pitch frequency on a rigid wing, √(k_s e2²/J_β)/2π [Hz]."""
        return math.sqrt(self.spring * self.e2**2 / self.pitch_inertia) / (2 * math.pi)

    def gap(self, run_gap_ratio: float, thickness: float) -> float:
        """This store's freeplay gap δ [m]: its own ``gap_ratio``, else the run's, times the plate thickness h."""
        return (run_gap_ratio if self.gap_ratio is None else self.gap_ratio) * thickness

    def law(self, run_law: str) -> str:
        """This store's freeplay law: its own ``freeplay_law``, else the run's (``[freeplay] law``)."""
        return run_law if self.freeplay_law is None else self.freeplay_law


@configuration
@dataclass(frozen=True, kw_only=True)
class Sensor:
    """A named point of the plate whose displacement w [m] and acceleration [m/s²] every time march records
    (``[sensors]`` of a case file: ``name = [x, y]``); the tip and the trailing edge's mid-span are always recorded.
    """

    name: str
    x: float  #: [m] from the apex, streamwise
    y: float  #: [m] from the root, spanwise

    def __post_init__(self) -> None:
        _fields_valid(self)
        _require(re.fullmatch(r"[A-Za-z][A-Za-z0-9_]{0,31}", self.name) is not None, "name",
                 f"must be a letter then letters, digits or _ (at most 32; it names outputs), got {self.name!r}")


#: closest two stores' stations may be [semi-spans]: closer is "two stores at one station" (refused)
STATION_TOL = 1e-6

#: largest gap ratio d = δ/h accepted (δ = 100 h is 15 cm for the paper's plate, beyond any store geometry)
MAX_GAP_RATIO = 100.0


@configuration
@dataclass(frozen=True, kw_only=True)
class Freeplay:
    """Freeplay at the aft attachment: gap δ = d·h (``docs/model.md``, freeplay).

    ``gap_ratio`` is the gap of a single run (``wingstore simulate``); a sweep's
    gaps are ``[sweep] gap_ratios`` (a case file sets one or the other).
    """

    gap_ratio: float = 0.0  #: d = δ/h
    law: str = "continuous"  #: "continuous" f = k(x - δ sign x) or "literal" eq 20 (k switched)

    def __post_init__(self) -> None:
        _fields_valid(self)
        _require(self.gap_ratio >= 0, "gap_ratio", "freeplay gap must be non-negative")
        _require(self.gap_ratio <= MAX_GAP_RATIO, "gap_ratio", f"must be at most {MAX_GAP_RATIO:g}")
        _require(self.law in ("continuous", "literal"), "law", "must be 'continuous' or 'literal'")


@configuration
@dataclass(frozen=True, kw_only=True)
class Lattice:
    """Time-domain vortex lattice (eqs 23–26)."""

    km: int = 15  #: elements along the root chord of the 45° delta (Δ = c/km; any planform: Δ = √(2S)/km)
    wake_rows: int = 35  #: wake elements behind the trailing edge per strip
    alpha: float = 0.99  #: relaxation of the last wake element, 0 < α ≤ 1
    pressure_point: str = "split"  #: "split" | "vortex" | "centre": where eq 26 evaluates ψ

    def __post_init__(self) -> None:
        _fields_valid(self)
        _require(self.km >= 2, "km", f"must be at least 2 (got {self.km})")
        _require(self.wake_rows >= 1, "wake_rows", f"must be at least 1 (got {self.wake_rows})")
        wake = self.km * self.wake_rows
        _require_size(lattice_estimate(self.n_vortices()), "wake_rows" if 2 * wake > self.n_vortices() else "km",
                      f"km = {self.km}, wake_rows = {self.wake_rows}: ")
        _require(0 < self.alpha <= 1, "alpha", "must lie in (0, 1]")
        _require(self.pressure_point in ("split", "vortex", "centre"), "pressure_point", "must be split|vortex|centre")

    def n_vortices(self) -> int:
        """Wing + wake vortices of the delta lattice: km(km+1)/2 + km·wake_rows."""
        return self.km * (self.km + 1) // 2 + self.km * self.wake_rows


@configuration
@dataclass(frozen=True, kw_only=True)
class ROM:
    """Aerodynamic eigenmode reduction (eqs 32–34)."""

    n_modes: int = 9  #: Ra
    #: the truncated modes: "static" (the paper's eq 34, consistent form), "rate" (static + the
    #: first-order term of the same expansion) or "none"; see ``wingstore.aero.rom``
    correction: str = "static"

    def __post_init__(self) -> None:
        _fields_valid(self)
        _require(self.n_modes >= 0, "n_modes", "must be non-negative")
        _require(self.correction in ("rate", "static", "none"), "correction", "must be 'rate', 'static' or 'none'")


@configuration
@dataclass(frozen=True, kw_only=True)
class Air:
    """The free stream (``[air]``)."""
    density: float = 1.225  #: ρ∞ [kg/m³] (not given by the paper)

    def __post_init__(self) -> None:
        _fields_valid(self)
        _require(self.density > 0, "density", "must be positive")


@configuration
@dataclass(frozen=True, kw_only=True)
class Damping:
    """Modal viscous damping; the paper has none (default zero)."""

    plate_ratio: float = 0.0  #: ζ of every plate mode
    store_ratio: float = 0.0  #: ζ of store pitch (on a rigid wing)

    def __post_init__(self) -> None:
        _fields_valid(self)
        _require(0 <= self.plate_ratio < 1, "plate_ratio", "must lie in [0, 1)")
        _require(0 <= self.store_ratio < 1, "store_ratio", "must lie in [0, 1)")
