"""Build the speed-independent pieces of the model once and pass them along.

``build_wing`` makes everything that depends only on the planform, the plate's
material and mesh and the lattice (plate modes, the lattice and its
eigen-decomposition, the modal load/downwash operators); ``build_model`` adds the
store, the von Kármán force of the configured condensation and the reduced
aerodynamics of the configured ROM.  Everything is memoised on its (frozen,
hashable) inputs, and the wing and each von Kármán factor are also kept in the
content-hash disk cache of ``wingstore.cache``, so the ``paper`` and ``converged``
models share one wing.

The build is bit-reproducible: the same inputs give the same bits whether or not a
cache entry existed, so a sweep resumed after the cache was lost cannot mix two
builds.  Its eigen-solves start from a fixed vector (ARPACK's default start is
random) and every build runs on one BLAS thread (:func:`wingstore.threads.one_blas_thread`:
LAPACK rounds differently with other thread counts).
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass, replace
from functools import cached_property, lru_cache

import numpy as np

from . import cache
from .aero.lattice import VortexLattice, planform_lattice, vortex_lattice
from .aero.rom import AeroStateSpace, LatticeEigen, full_state_space, lattice_eigen, reduced_state_space
from .config import ROM, ConfigError, ModelConfig, Plate
from .geometry import accelerometer_point, tip_point
from .structure.plate import PlateModes, plate_modes
from .structure.store import WingStoreStructure, wing_store_structure
from .structure.vonkarman import CubicPlateForce, von_karman_force
from .threads import one_blas_thread

__all__ = ["WingModel", "AeroelasticModel", "build_wing", "build_model", "plate_force", "large_deflection",
           "aero_state_space", "wing_with_modes"]

log = logging.getLogger(__name__)


@dataclass(frozen=True, kw_only=True, eq=False)
class WingModel:
    """Store-, speed-, condensation- and ROM-independent part of the model."""

    config: ModelConfig  #: the wing's own inputs (planform, plate material and mesh, lattice)
    modes: PlateModes
    lattice: VortexLattice
    eigen: LatticeEigen
    psi_colloc: np.ndarray  #: ψ at collocation points (n_wing, N)
    dpsi_dx_colloc: np.ndarray  #: ∂ψ/∂x there [1/m]
    load_plus: np.ndarray  #: Fp, Q/(ρU²) = Fp γ̂ⁿ⁺¹ + Fm γ̂ⁿ, (N, n_v) [m²]
    load_minus: np.ndarray
    psi_tip: np.ndarray  #: ψ at the tip (N,)
    psi_accel: np.ndarray  #: ψ at the trailing-edge mid-span accelerometer (N,)
    build_seconds: float

    @property
    def n_modes(self) -> int:
        """Number of retained transverse plate modes."""
        return self.modes.n_modes


def _wing_key(config: ModelConfig) -> ModelConfig:
    """The part of the configuration the wing depends on (store, gap, air, damping, plate theory, condensation and
    ROM removed)."""
    return _wing_key_of(config.planform, config.plate, config.lattice)


@lru_cache(maxsize=32)
def _wing_key_of(planform, plate, lattice) -> ModelConfig:
    """:func:`_wing_key` memoised on the three parts it reads (a clearance builds a model per sample, each
    validating two new configurations here otherwise)."""
    base = ModelConfig()
    plate = replace(plate, condensation="exact", in_plane_modes=None, inplane_basis="coupled", theory="von-karman")
    return replace(base, planform=planform, plate=plate, lattice=lattice)


@lru_cache(maxsize=8)
def _build_wing(key: ModelConfig) -> WingModel:
    return cache.load_or_build(cache.cache_key("wing", key), WingModel, lambda: _assemble_wing(key))


def _assemble_wing(key: ModelConfig) -> WingModel:
    """The wing of ``key``, built on one BLAS thread (the same bits in every process)."""
    from .sizes import lattice_estimate, plate_estimate

    for est in (plate_estimate(key.plate.mesh_divisions), lattice_estimate(key.lattice.n_vortices())):
        if est.seconds > 60:  # accepted (under wingstore.sizes.MAX_BUILD_SECONDS), but said before the wait
            log.warning("building %s (once: the result is cached)", est)
    with one_blas_thread():
        wing = _assemble(key)
        # part of what the cache saves: the solves behind the ROM's static and rate corrections (a chaotic
        # LCO amplifies 1e-16 into 1e-8)
        if wing.lattice.geometry.alpha < 1.0:  # with alpha = 1, A + B is singular (the ROM refuses it)
            _ = wing.lattice.static_inverse, wing.lattice.static_rate
    return wing


def _assemble(key: ModelConfig) -> WingModel:
    t0 = time.perf_counter()
    modes = plate_modes(key.planform, key.plate)
    geom = planform_lattice(key.planform, key.lattice)
    lat = vortex_lattice(geom)
    eig = lattice_eigen(lat)
    wing = _with_modes(key, modes, lat, eig, t0)
    log.info("wing model built in %.2f s", wing.build_seconds)
    return wing


def _with_modes(key: ModelConfig, modes, lat: VortexLattice, eig: LatticeEigen, t0: float) -> WingModel:
    """The wing of ``key`` from its lattice and ``modes``: the modes at the lattice's points and its load operators."""
    geom = lat.geometry
    psi_c, dpx_c, _ = modes.evaluate(geom.points_colloc)
    psi_v = modes.evaluate(geom.points_vortex)[0]
    psi_m = modes.evaluate(geom.points_centre)[0]
    Fp, Fm = lat.load_matrices(psi_v, psi_m, key.lattice.pressure_point)
    pts = np.column_stack([tip_point(key.planform), accelerometer_point(key.planform)])
    psi_pts = modes.evaluate(pts)[0]
    return WingModel(
        config=key,
        modes=modes,
        lattice=lat,
        eigen=eig,
        psi_colloc=psi_c,
        dpsi_dx_colloc=dpx_c,
        load_plus=Fp,
        load_minus=Fm,
        psi_tip=psi_pts[0],
        psi_accel=psi_pts[1],
        build_seconds=time.perf_counter() - t0,
    )


def wing_with_modes(wing: WingModel, modes) -> WingModel:
    """``wing`` (its planform, lattice and lattice eigen-decomposition) with other transverse modes: any object
    with ``omega``, ``n_modes`` and ``evaluate`` as :class:`~wingstore.structure.plate.PlateModes` has them
    (``wingstore.nastran.source.ModalPlate``: modes read from a modal file)."""
    with one_blas_thread():
        return _with_modes(wing.config, modes, wing.lattice, wing.eigen, time.perf_counter())


def build_wing(config: ModelConfig | None = None) -> WingModel:
    """Plate modes, lattice, eigen-decomposition and modal operators (memoised)."""
    return _build_wing(_wing_key(config or ModelConfig()))


def _refuse_taper(wing: WingModel) -> None:
    if wing.config.plate.tip_thickness is not None and wing.config.plate.thickness_ratio != 1.0:
        raise ConfigError("plate.tip_thickness: the nonlinear plate (membrane) of a tapered plate is not "
                          "implemented; a tapered plate has the linear analyses only (modes, aero, flutter)")


@lru_cache(maxsize=8)
def plate_force(wing: WingModel, plate: Plate) -> CubicPlateForce:
    """The condensed von Kármán force of ``wing``'s modes with ``plate``'s condensation (memoised, disk-cached)."""
    _refuse_taper(wing)
    digest = cache.cache_key("von-karman", {"wing": wing.config, "condensation": plate.condensation,
                                            "in_plane_modes": plate.in_plane_modes,
                                            "inplane_basis": plate.inplane_basis})

    def build():
        t = time.perf_counter()
        with one_blas_thread():
            f = von_karman_force(wing.modes, plate)
        log.info("von Kármán condensation (%s) in %.2f s", f.condensation, time.perf_counter() - t)
        return f

    return cache.load_or_build(digest, CubicPlateForce, build)


@lru_cache(maxsize=4)
def large_deflection(wing: WingModel):
    """The large-deflection plate model of ``wing``'s modes (memoised, disk-cached: its build is the slowest
    of the model's; ``docs/validation.md``)."""
    _refuse_taper(wing)
    from .structure.large_deflection import LargeDeflectionROM, large_deflection_model

    digest = cache.cache_key("large-deflection", {"wing": wing.config})

    def build():
        t = time.perf_counter()
        with one_blas_thread():
            rom = large_deflection_model(wing.modes)
        log.info("large-deflection plate model in %.2f s", time.perf_counter() - t)
        return rom

    return cache.load_or_build(digest, LargeDeflectionROM, build)


@lru_cache(maxsize=32)
def aero_state_space(wing: WingModel, rom: ROM | None) -> AeroStateSpace:
    """The configured eigenmode ROM of ``wing``'s lattice, or the whole lattice for ``rom=None`` (memoised)."""
    if rom is None:
        with one_blas_thread():
            return full_state_space(wing.lattice)
    if rom.correction != "none" and wing.lattice.geometry.alpha >= 1.0:
        raise ConfigError("alpha: the ROM's corrections need alpha < 1 (with alpha = 1 the steady wake "
                          "problem (A + B) is singular); use [rom] correction = 'none' or the full lattice")
    with one_blas_thread():  # the same bits whoever asks first (a flutter solve, a march, the CLI's aero)
        return reduced_state_space(wing.lattice, wing.eigen, rom.n_modes, correction=rom.correction)


@dataclass(frozen=True, kw_only=True, eq=False)
class AeroelasticModel:
    """Wing + store (or none) + air + damping + the configured plate force and ROM: everything but the speed."""

    config: ModelConfig
    wing: WingModel
    structure: WingStoreStructure

    @property
    def has_store(self) -> bool:
        """Whether the wing carries a store."""
        return self.structure.has_store

    @cached_property
    def psi_sensors(self) -> np.ndarray:
        """(M, N) the plate modes at the named sensors (``ModelConfig.sensors``; (0, N) without)."""
        sn = self.config.sensors
        if not sn:
            return np.zeros((0, self.wing.n_modes))
        return self.wing.modes.evaluate(np.array([[x.x for x in sn], [x.y for x in sn]]))[0]

    @property
    def n_stores(self) -> int:
        """Number of stores (each with its own pitch β)."""
        return self.structure.n_stores

    @property
    def n_dof(self) -> int:
        """Structural degrees of freedom (plate modes and the stores' pitches)."""
        return self.structure.n_dof

    @property
    def name(self) -> str:
        """The named model (``paper``, ``converged``) or ``custom``."""
        return self.config.model_name

    @property
    def cubic(self) -> CubicPlateForce:
        """The condensed von Kármán force of the configured condensation."""
        return plate_force(self.wing, self.config.plate)

    @property
    def plate_model(self):
        """The plate's nonlinear model of the configured theory: the von Kármán force (:attr:`cubic`) or the
        large-deflection model (``wingstore.structure.large_deflection.LargeDeflectionROM``)."""
        if self.config.plate.theory == "large-deflection":
            return large_deflection(self.wing)
        return self.cubic

    def aero(self, full_lattice: bool = False) -> AeroStateSpace:
        """The configured ROM (``[rom]``), or the whole lattice."""
        return aero_state_space(self.wing, None if full_lattice else self.config.rom)


def build_model(config: ModelConfig | None = None) -> AeroelasticModel:
    """The aeroelastic model of ``config`` (paper's configuration by default; memoised)."""
    return _build_model(config or ModelConfig())


@lru_cache(maxsize=64)
def _build_model(config: ModelConfig) -> AeroelasticModel:
    wing = build_wing(config)
    with one_blas_thread():
        structure = wing_store_structure(wing.modes, config.planform, config.stores)
    return AeroelasticModel(config=config, wing=wing, structure=structure)
