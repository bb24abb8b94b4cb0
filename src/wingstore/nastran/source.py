"""A modal file as the structure of a case: ``[structure] source = "aircraft.nc"`` (docs/nastran.md).

The file's modes replace the plate's finite-element modes; everything else is the case's own — the planform's
vortex lattice and its ROM, the store (its mass, pitch inertia and aft spring attached to the file's modes at the
store's points), the air and the damping. The file's points must lie in the plate's plane of the project's axes
(x aft from the apex, y along the span, z = 0 up; the basic frame of a file ``modes --export`` writes).

:class:`ModalPlate` gives the modes where the analyses read them: at a point the file holds (within 1e-9 of the
root chord) its own values, ψ = T3, ∂ψ/∂x = −R2, ∂ψ/∂y = R1; elsewhere the infinite-plate spline of T3 through
all the file's points (:func:`wingstore.nastran.splines.plate_spline`, the kernel of SPLINE1/SPLINE4) and its
gradient. Each mode is divided by the square root of its generalised mass (the project's modes are
mass-normalised, docs/conventions.md).
"""

from __future__ import annotations

import dataclasses
import hashlib
from functools import cached_property, lru_cache
from pathlib import Path

import numpy as np

from ..config import ConfigError
from .modal import ImportedAircraft, read_modal
from .splines import plate_spline

__all__ = ["ModalPlate", "modal_plate", "model_on_source", "case_structure_source", "aircraft_refusal",
           "PLANE_TOL"]

#: the file's points may lie this far (relative to the root chord) off the plate's plane z = 0
PLANE_TOL = 1e-6
#: a query point within this distance (relative to the root chord) of a file point takes the file's values
MATCH_TOL = 1e-9


@dataclasses.dataclass(frozen=True, eq=False)
class ModalPlate:
    """Mass-normalised transverse modes read from a modal file, evaluated as :class:`PlateModes` are.

    ``xy`` (n_points, 2) [m]; ``w``, ``wx``, ``wy`` (n_points, n_modes): ψ and its slopes at the file's points;
    ``omega`` (n_modes,) [rad/s].
    """

    omega: np.ndarray
    xy: np.ndarray
    w: np.ndarray
    wx: np.ndarray
    wy: np.ndarray
    root_chord: float
    source: str
    digest: str

    @property
    def n_modes(self) -> int:
        """Number of modes."""
        return self.omega.size

    @property
    def frequencies_hz(self) -> np.ndarray:
        """Natural frequencies [Hz]."""
        return self.omega / (2 * np.pi)

    @cached_property
    def _tree(self):
        from scipy.spatial import cKDTree

        return cKDTree(self.xy)

    def evaluate(self, xy: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """ψ, ∂ψ/∂x, ∂ψ/∂y at points ``xy`` (2, n) [m]; each (n, n_modes)."""
        q = np.asarray(xy, dtype=float).T
        d, j = self._tree.query(q)
        hit = d <= MATCH_TOL * self.root_chord
        psi = np.empty((len(q), self.n_modes))
        gx, gy = np.empty_like(psi), np.empty_like(psi)
        psi[hit], gx[hit], gy[hit] = self.w[j[hit]], self.wx[j[hit]], self.wy[j[hit]]
        if (~hit).any():
            W, Gx, Gy = plate_spline(self.xy / self.root_chord, q[~hit] / self.root_chord)
            psi[~hit], gx[~hit], gy[~hit] = W @ self.w, Gx @ self.w / self.root_chord, Gy @ self.w / self.root_chord
        return psi, gx, gy


def modal_plate(ac: ImportedAircraft, root_chord: float, *, source: str = "", digest: str = "") -> ModalPlate:
    """The modes of an imported aircraft as plate modes in the project's axes (refused where they cannot be)."""
    z = ac.point_xyz[:, 2]
    if np.abs(z).max() > PLANE_TOL * root_chord:
        raise ConfigError(f"structure.source: {source}: its points are not in the plate's plane z = 0 of the "
                          f"project's axes (|z| up to {np.abs(z).max():.3g} m)")
    if np.any(ac.generalized_mass <= 0):
        raise ConfigError(f"structure.source: {source}: a mode has a non-positive generalised mass")
    s = 1.0 / np.sqrt(ac.generalized_mass)
    shape = ac.mode_shape * s[:, None, None]
    return ModalPlate(omega=2 * np.pi * np.asarray(ac.frequency_hz, float), xy=ac.point_xyz[:, :2].copy(),
                      w=shape[:, :, 2].T.copy(), wx=-shape[:, :, 4].T.copy(), wy=shape[:, :, 3].T.copy(),
                      root_chord=float(root_chord), source=source, digest=digest)


@lru_cache(maxsize=8)
def _plate_from(path: str, digest: str, root_chord: float) -> ModalPlate:
    return modal_plate(read_modal(path), root_chord, source=path, digest=digest)


@lru_cache(maxsize=16)
def _wing_on(plate: ModalPlate, config):
    from ..model import build_wing, wing_with_modes

    return wing_with_modes(build_wing(config), plate)


def aircraft_refusal(source, study: str, root_chord: float) -> str | None:
    """The one-line reason ``study`` cannot run on the modal file ``source`` where it is an aircraft with lifting
    surfaces of its own (its points not in the plate's plane, as the BAH wing with its tail 0.5 m below), or None.

    Every study of a case runs on the built-in plate — the case's planform, its vortex lattice of one streamwise
    box length in the plane z = 0 and its discrete-time ROM, the engine — with the file's modes in place of the
    plate's; an aircraft's own panels fit none of it. Its flutter (PK on its panels) and its freeplay (in a spring
    of its own: describing-function LCOs over speed, time marches, and with ``freeplay-study`` the
    harmonic-balance branches with Floquet stability, sweeps, basins and clearance on the aircraft's own map,
    ``wingstore.nastran.studies``) run from the file itself (docs/nastran.md).
    """
    ac = read_modal(source)
    z = ac.point_xyz[:, 2]
    if np.abs(z).max() <= PLANE_TOL * root_chord:
        return None
    panels = ", ".join(str(int(e)) for e in ac.panel_id)
    return (f"structure.source: {source}: {study} runs on the built-in plate (the case's planform, lattice and ROM "
            f"with the file's modes), and this is an aircraft with its own lifting surfaces (CAERO1 {panels}; its "
            f"points not in the plate's plane z = 0: up to {np.abs(z).max():.3g} m off): run its PK flutter with "
            f"`wingstore import-nastran DECK --modes F06 --flutter SID` and its freeplay with `wingstore freeplay-lco "
            f"{Path(source).name} --spring EID` (a CELAS of the deck, or --grids G1 C1 G2 C2 --stiffness K; "
            f"`wingstore freeplay-study {Path(source).name} harmonic-balance|sweep|basins|clearance` runs those "
            f"studies on the aircraft's own panels)")


def model_on_source(source, config):
    """The :class:`~wingstore.model.AeroelasticModel` of ``config`` with the modes of the modal file ``source``
    (memoised on the file's contents and the configuration)."""
    from ..model import AeroelasticModel, _wing_key
    from ..structure.store import wing_store_structure
    from ..threads import one_blas_thread

    path = Path(source)
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise ConfigError(f"structure.source: {source}: cannot read ({exc.strerror})") from None
    digest = hashlib.sha256(data).hexdigest()
    plate = _plate_from(str(path), digest, float(config.planform.root_chord))
    wing = _wing_on(plate, _wing_key(config))
    with one_blas_thread():
        structure = wing_store_structure(plate, config.planform, config.store)
    return AeroelasticModel(config=config, wing=wing, structure=structure)


def case_structure_source(case_file) -> Path | None:
    """The ``[structure] source`` of a case file (relative to the file's folder), or None.

    ``[structure]`` holds one key, ``source``; any other key is refused naming the file, line and key.
    """
    if case_file is None:
        return None
    import tomllib

    from ..casefile import CaseFileError, _locate, _read_text

    text = _read_text(case_file)
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise CaseFileError(f"{case_file}: {exc}") from None
    table = data.get("structure")
    if table is None:
        return None

    def where(key):
        line = _locate(text, "structure", key)
        return f"{case_file}:{line}: " if line else f"{case_file}: "

    if not isinstance(table, dict):
        raise CaseFileError(f"{where(None)}structure: expected a table [structure]")
    for k in table:
        if k != "source":
            raise CaseFileError(f"{where(k)}structure.{k}: unknown key (known: source)")
    src = table.get("source")
    if src is None:
        return None
    if not isinstance(src, str) or not src:
        raise CaseFileError(f"{where('source')}structure.source: expected the path of a modal file (a string)")
    p = Path(src)
    if not p.is_absolute():
        p = Path(case_file).parent / p
    if not p.exists():
        raise CaseFileError(f"{where('source')}structure.source: {src}: not found")
    return p
