"""Build the speed-independent pieces of the model once and pass them along.

``build_wing`` makes everything that does not depend on the store or the speed
(plate modes, von Kármán force, the lattice and its eigen-decomposition, the
reduced aerodynamics and the modal load/downwash operators); ``build_model`` adds
the store.  Both are memoised on their (frozen, hashable) inputs, and the wing is
also kept in the content-hash disk cache of ``wingstore.cache``.
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass, replace
from functools import cached_property, lru_cache

import numpy as np

from . import cache
from .aero.lattice import VortexLattice, delta_lattice, vortex_lattice
from .aero.rom import AeroStateSpace, LatticeEigen, full_state_space, lattice_eigen, reduced_state_space
from .config import ConfigError, ModelConfig
from .geometry import accelerometer_point, tip_point
from .structure.plate import PlateModes, plate_modes
from .structure.store import WingStoreStructure, wing_store_structure
from .structure.vonkarman import CubicPlateForce, von_karman_force

__all__ = ["WingModel", "AeroelasticModel", "build_wing", "build_model"]

log = logging.getLogger(__name__)


@dataclass(frozen=True, kw_only=True, eq=False)
class WingModel:
    """Store- and speed-independent part of the model."""

    config: ModelConfig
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

    @cached_property
    def cubic(self) -> CubicPlateForce:
        """The condensed von Kármán force (built on first use)."""
        t = time.perf_counter()
        f = von_karman_force(self.modes)
        log.info("von Kármán condensation (%s) in %.2f s", f.condensation, time.perf_counter() - t)
        return f

    def aero(self, kind: str = "rom") -> AeroStateSpace:
        """``"rom"`` (Ra modes + the configured correction), ``"rom-static"`` (the paper's
        static correction), ``"rom-nocorr"`` or ``"full"``."""
        return _aero(self, kind)

    @property
    def n_modes(self) -> int:
        return self.modes.n_modes


@lru_cache(maxsize=16)
def _aero(wing: WingModel, kind: str) -> AeroStateSpace:
    if kind == "full":
        return full_state_space(wing.lattice)
    correction = {"rom": wing.config.rom.correction, "rom-static": "static", "rom-nocorr": "none"}.get(kind)
    if correction is None:
        raise ConfigError(f"aero: unknown aerodynamic model {kind!r} (rom, rom-static, rom-nocorr, full)")
    if wing.lattice.geometry.alpha >= 1.0:
        raise ConfigError("alpha: the ROM's static correction needs alpha < 1 (with alpha = 1 the steady wake "
                          "problem (A + B) is singular); use the full lattice for alpha = 1")
    ra = wing.config.rom.n_modes
    if ra > wing.lattice.n:
        raise ConfigError(f"n_modes: Ra = {ra} is larger than the lattice ({wing.lattice.n} vortices)")
    return reduced_state_space(wing.lattice, wing.eigen, ra, correction=correction)


def _wing_key(config: ModelConfig) -> ModelConfig:
    """The part of the configuration the wing depends on (store, gap, air, damping removed)."""
    base = ModelConfig()
    return replace(base, planform=config.planform, plate=config.plate, lattice=config.lattice, rom=config.rom)


@lru_cache(maxsize=8)
def _build_wing(key: ModelConfig) -> WingModel:
    digest = cache.cache_key("wing", key)
    wing = cache.load(digest)
    if isinstance(wing, WingModel):
        return wing
    wing = _assemble_wing(key)
    # part of what the cache saves: every process then works with the same bits (the
    # solves behind the ROM's static and rate corrections round differently with the
    # BLAS thread count, and a chaotic LCO amplifies 1e-16 into 1e-8)
    _ = wing.cubic, wing.lattice.static_inverse, wing.lattice.static_rate
    cache.store(digest, wing)
    return wing


def _assemble_wing(key: ModelConfig) -> WingModel:
    t0 = time.perf_counter()
    modes = plate_modes(key.planform, key.plate)
    geom = delta_lattice(key.planform, key.lattice)
    lat = vortex_lattice(geom)
    eig = lattice_eigen(lat)
    psi_c, dpx_c, _ = modes.evaluate(geom.points_colloc)
    psi_v = modes.evaluate(geom.points_vortex)[0]
    psi_m = modes.evaluate(geom.points_centre)[0]
    Fp, Fm = lat.load_matrices(psi_v, psi_m, key.lattice.pressure_point)
    pts = np.column_stack([tip_point(key.planform), accelerometer_point(key.planform)])
    psi_pts = modes.evaluate(pts)[0]
    wing = WingModel(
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
    log.info("wing model built in %.2f s", wing.build_seconds)
    return wing


def build_wing(config: ModelConfig | None = None) -> WingModel:
    """Plate modes, lattice, eigen-decomposition and modal operators (memoised)."""
    return _build_wing(_wing_key(config or ModelConfig()))


@dataclass(frozen=True, kw_only=True, eq=False)
class AeroelasticModel:
    """Wing + store (or none) + air + damping: everything but the speed."""

    config: ModelConfig
    wing: WingModel
    structure: WingStoreStructure

    @property
    def has_store(self) -> bool:
        return self.structure.has_store

    @property
    def n_dof(self) -> int:
        return self.structure.n_dof


def build_model(config: ModelConfig | None = None) -> AeroelasticModel:
    """The aeroelastic model of ``config`` (paper's configuration by default; memoised)."""
    return _build_model(config or ModelConfig())


@lru_cache(maxsize=64)
def _build_model(config: ModelConfig) -> AeroelasticModel:
    wing = build_wing(config)
    structure = wing_store_structure(wing.modes, config.planform, config.store)
    return AeroelasticModel(config=config, wing=wing, structure=structure)
