"""An aircraft imported from Nastran, and its neutral modal NetCDF file.

:func:`import_nastran` joins a deck (:func:`~wingstore.nastran.deck.read_bdf`) and its modes (an
F06 with REAL EIGENVECTOR tables): the structural grids with their positions and 6-DOF mode shapes
in the basic frame, the frequencies, generalised masses and modal damping, every CAERO1 panel
with its boxes, the splines and the box motions they give, the symmetry and reference values.
:func:`modal_dataset` / :func:`write_modal` write it as a documented NetCDF file (every variable
with ``units`` and ``long_name``); :func:`read_modal` reads it back.
"""

from __future__ import annotations

import dataclasses
import json
import logging
from pathlib import Path

import numpy as np

from .aero import box_layouts
from .bdf import NastranError
from .deck import Deck, read_bdf
from .f06 import read_modes
from .splines import box_motion

__all__ = ["ImportedAircraft", "import_nastran", "modal_dataset", "write_modal", "read_modal",
           "conm2_mass_matrix", "printed_box_agreement", "MODAL_FORMAT"]

log = logging.getLogger(__name__)

MODAL_FORMAT = "wingstore-modal-1"
DOF = ("T1", "T2", "T3", "R1", "R2", "R3")


@dataclasses.dataclass(frozen=True, eq=False)
class ImportedAircraft:
    """A modal model with lifting surfaces (SI, basic frame unless said otherwise).

    Shapes: ``mode_shape`` (n_modes, n_points, 6) [m, rad per unit modal coordinate];
    ``box_motion`` (n_modes, n_boxes, 6) the splined box-centre motions; ``box_motion_printed``
    the same as printed in the F06 (``PARAM,OPPHIPA,1``; NaN where not printed); ``box_corners``
    (n_boxes, 4, 3) the corners in the order (inboard leading, inboard trailing, outboard
    trailing, outboard leading).
    """

    point_id: np.ndarray
    point_xyz: np.ndarray
    mode: np.ndarray
    frequency_hz: np.ndarray
    generalized_mass: np.ndarray
    modal_damping: np.ndarray
    mode_shape: np.ndarray
    box_id: np.ndarray
    box_panel: np.ndarray
    box_centre: np.ndarray
    box_corners: np.ndarray
    box_normal: np.ndarray
    box_spline: np.ndarray
    box_motion: np.ndarray
    box_motion_printed: np.ndarray
    panel_id: np.ndarray
    panel_nspan: np.ndarray
    panel_nchord: np.ndarray
    panel_igid: np.ndarray
    spline_id: np.ndarray
    spline_kind: np.ndarray
    spline_points: np.ndarray
    aero_origin: np.ndarray
    aero_axes: np.ndarray
    refc: float
    refb: float
    refs: float
    rhoref: float
    symxz: int
    symxy: int
    spring_id: np.ndarray
    spring_stiffness: np.ndarray
    spring_dofs: np.ndarray
    attrs: dict

    @property
    def n_modes(self) -> int:
        """Number of modes imported."""
        return len(self.mode)


def _to_basic(deck: Deck, grid: int, v6: np.ndarray) -> np.ndarray:
    T = deck.displacement_basis(grid)
    return np.concatenate([v6[..., :3] @ T.T, v6[..., 3:] @ T.T], axis=-1)


def _modal_damping(deck: Deck, subcase: int, freq: np.ndarray) -> tuple[np.ndarray, str]:
    cc = deck.case_control
    sdamp = cc.get(subcase, {}).get("SDAM", cc.get(0, {}).get("SDAM"))
    if sdamp is None:
        return np.zeros_like(freq), "none (no SDAMPING in the case control)"
    try:
        tid = int(sdamp)
    except ValueError:
        raise NastranError(f"{deck.files[0]}: SDAMPING = {sdamp}: only a TABDMP1 id is read") from None
    if tid not in deck.tabdmp1:
        raise NastranError(f"{deck.files[0]}: SDAMPING = {tid}: TABDMP1 {tid} is not defined")
    kind, xy = deck.tabdmp1[tid]
    y = np.interp(freq, xy[:, 0], xy[:, 1])
    zeta = {"G": y / 2.0, "CRIT": y, "Q": np.where(y > 0, 1.0 / (2.0 * np.where(y > 0, y, 1.0)), 0.0)}[kind]
    return zeta, f"TABDMP1 {tid} ({kind}), linear in frequency, end values held outside the table"


def import_nastran(deck_path, modes_path, *, subcase: int | None = None) -> ImportedAircraft:
    """Read a deck and its modes into an :class:`ImportedAircraft`.

    Parameters
    ----------
    deck_path : path
        The BDF (its INCLUDEs relative to it).
    modes_path : path
        An F06 with REAL EIGENVALUES and REAL EIGENVECTOR tables, or MSC's HDF5 output (``.h5``); an OP2 is
        refused with a pointer.
    subcase : int, optional
        The subcase whose eigenvectors are used (default: the first that has them).

    Raises
    ------
    NastranError
        One line naming the file, line and card (or table) that cannot be read.
    """
    deck = read_bdf(deck_path)
    f06 = read_modes(modes_path)
    shapes = f06.mode_shapes(subcase)
    sc = shapes[0].subcase
    table = f06.eigenvalue_table(sc if any(t.subcase == sc for t in f06.eigenvalues) else None)
    tmode = {int(m): k for k, m in enumerate(table.mode)}
    missing = [s.mode for s in shapes if s.mode not in tmode]
    if missing:
        raise NastranError(f"{f06.path}: eigenvectors {missing} have no row in the REAL EIGENVALUES table")
    rows = [tmode[s.mode] for s in shapes]
    mode = np.array([s.mode for s in shapes], dtype=int)
    freq = table.cycles[rows]
    gm = table.generalized_mass[rows]

    printed = set(int(p) for p in shapes[0].point_ids)
    for s in shapes[1:]:
        if set(int(p) for p in s.point_ids) != printed:
            raise NastranError(f"{f06.path}:{s.line}: eigenvector {s.mode} prints other points than "
                               f"eigenvector {shapes[0].mode}")
    gids = np.array([g for g in deck.grid_ids if int(g) in printed], dtype=int)
    if len(gids) == 0:
        raise NastranError(f"{f06.path}: no grid of the deck is printed in the eigenvectors")
    U = np.array([s.of(gids) for s in shapes])
    U = np.stack([_to_basic(deck, int(g), U[:, i, :]) for i, g in enumerate(gids)], axis=1)
    xyz = deck.positions[[deck.index_of(int(g)) for g in gids]]

    layouts = {lay.eid: lay for lay in box_layouts(deck)}
    box_ids, motion, splined = box_motion(deck, layouts, gids, U)
    A = deck.aero_frame.axes
    bprinted = np.full_like(motion, np.nan)
    have = [i for i, b in enumerate(box_ids) if int(b) in printed]
    if have:
        P = np.array([s.of(box_ids[have]) for s in shapes])  # aero frame
        bprinted[:, have, :3] = P[..., :3] @ A.T
        bprinted[:, have, 3:] = P[..., 3:] @ A.T
    known = set(int(g) for g in deck.grid_ids) | set(int(b) for b in box_ids)
    others = sorted(printed - known)

    corners, centres, panel_of, normals = [], [], [], []
    for e in sorted(layouts):
        lay = layouts[e]
        c = lay.corners
        q = np.stack([c[:-1, :-1], c[:-1, 1:], c[1:, 1:], c[1:, :-1]], axis=2)  # (nspan, nchord, 4, 3)
        corners.append(q.reshape(-1, 4, 3))
        centres.append(lay.centres.reshape(-1, 3))
        panel_of.append(np.full(lay.box_ids.size, e))
        normals.append(np.tile(lay.normal, (lay.box_ids.size, 1)))
    bindex = {int(b): i for i, b in enumerate(box_ids)}
    box_spline = np.zeros(len(box_ids), dtype=int)
    splines = [s for s in deck.splines if s.usage in ("DISP", "BOTH")]
    gpos = {int(g): i for i, g in enumerate(gids)}
    sp_points = np.zeros((len(splines), len(gids)), dtype=np.int8)
    for k, s in enumerate(splines):
        box_spline[[bindex[b] for b in s.boxes]] = s.eid
        sp_points[k, [gpos[g] for g in s.grids]] = 1
    zeta, damping_note = _modal_damping(deck, sc, freq)
    springs = sorted(deck.springs.values(), key=lambda s: s.eid)
    attrs = {
        "format": MODAL_FORMAT,
        "source_deck": str(deck_path), "source_modes": str(modes_path), "subcase": int(sc),
        "eigenvalue_table": table.label or "REAL EIGENVALUES",
        "frames": "positions, mode shapes and box motions in the deck's basic frame; aero_axes gives the "
                  "aerodynamic frame (ACSID)",
        "units": "the deck's own units, taken as SI (m, kg, s, N)",
        "modal_damping": damping_note,
        "acsid": int(deck.acsid), "sol": deck.sol,
        "printed_points_not_in_deck": json.dumps(others),
        "flutter_cards_json": json.dumps({str(k): dataclasses.asdict(v) for k, v in deck.flutter.items()}),
        "mkaero_json": json.dumps(deck.mkaero),
        "wtmass": deck.params.get("WTMASS", "1.0"),
    }
    from .. import __version__

    attrs["wingstore_version"] = __version__
    return ImportedAircraft(
        point_id=gids, point_xyz=xyz, mode=mode, frequency_hz=freq, generalized_mass=gm, modal_damping=zeta,
        mode_shape=U, box_id=box_ids, box_panel=np.concatenate(panel_of), box_centre=np.concatenate(centres),
        box_corners=np.concatenate(corners), box_normal=np.concatenate(normals), box_spline=box_spline,
        box_motion=motion, box_motion_printed=bprinted,
        panel_id=np.array(sorted(layouts), dtype=int),
        panel_nspan=np.array([deck.caero[e].nspan for e in sorted(layouts)], dtype=int),
        panel_nchord=np.array([deck.caero[e].nchord for e in sorted(layouts)], dtype=int),
        panel_igid=np.array([deck.caero[e].igid for e in sorted(layouts)], dtype=int),
        spline_id=np.array([s.eid for s in splines], dtype=int),
        spline_kind=np.array([s.kind for s in splines], dtype=str), spline_points=sp_points,
        aero_origin=deck.aero_frame.origin, aero_axes=A, refc=deck.refc, refb=deck.refb, refs=deck.refs,
        rhoref=deck.rhoref, symxz=deck.symxz, symxy=deck.symxy,
        spring_id=np.array([s.eid for s in springs], dtype=int),
        spring_stiffness=np.array([s.k for s in springs], dtype=float),
        spring_dofs=np.array([[s.g1, s.c1, s.g2, s.c2] for s in springs], dtype=int).reshape(-1, 4),
        attrs=attrs)


def printed_box_agreement(ac: ImportedAircraft) -> float | None:
    """Largest difference between the splined and the printed box motions, relative to each mode's largest
    printed value: the normal displacement and the rotation about the aerodynamic y axis (the two components
    Nastran prints for a lifting-surface box); None where the F06 prints no box."""
    have = ~np.isnan(ac.box_motion_printed[0, :, 0])
    if not have.any():
        return None
    ey = ac.aero_axes[:, 1]
    worst = 0.0
    for part in (lambda m: np.einsum("kbi,bi->kb", m[:, have, :3], ac.box_normal[have]),
                 lambda m: m[:, have, 3:] @ ey):
        a, b = part(ac.box_motion), part(ac.box_motion_printed)
        scale = np.maximum(np.abs(b).max(axis=1), 1e-300)
        worst = max(worst, float((np.abs(a - b).max(axis=1) / scale).max()))
    return worst


def conm2_mass_matrix(deck: Deck, grid_ids) -> np.ndarray:
    """The (6n, 6n) mass matrix of the deck's CONM2 masses on ``grid_ids`` (basic frame, 6 DOF a grid).

    A CONM2 of mass m with centre offset r from its grid and inertia J about its centre gives, for
    the grid's (u, θ): [[m I, -m S], [m S, J + m SᵀS]] with S = [r×] (the kinetic energy of the
    offset mass, ½ m |u + θ × r|² + ½ θᵀ J θ). Raises where the deck holds masses of other kinds.
    """
    if deck.mass_cards:
        raise NastranError(f"{deck.files[0]}: the mass matrix holds more than CONM2 masses "
                           f"({', '.join(deck.mass_cards)}); only CONM2 is assembled")
    index = {int(g): i for i, g in enumerate(grid_ids)}
    M = np.zeros((6 * len(index), 6 * len(index)))
    for c in deck.conm2:
        if c.grid not in index:
            raise NastranError(f"{deck.files[0]}: CONM2 {c.eid}: GRID {c.grid} is not among the points")
        i = index[c.grid]
        r = c.offset
        S = np.array([[0.0, -r[2], r[1]], [r[2], 0.0, -r[0]], [-r[1], r[0], 0.0]])
        b = np.zeros((6, 6))
        b[:3, :3] = c.mass * np.eye(3)
        b[:3, 3:] = -c.mass * S
        b[3:, :3] = c.mass * S
        b[3:, 3:] = c.inertia + c.mass * S.T @ S
        M[6 * i:6 * i + 6, 6 * i:6 * i + 6] += b
    return M


def modal_dataset(ac: ImportedAircraft):
    """The neutral modal file as an ``xarray.Dataset`` (every variable with units and long_name)."""
    import xarray as xr

    def v(dims, data, units, name):
        return (dims, np.asarray(data), {"units": units, "long_name": name})

    data = {
        "point_xyz": v(("point", "xyz"), ac.point_xyz, "m", "structural point position (basic frame)"),
        "frequency": v(("mode",), ac.frequency_hz, "Hz", "natural frequency"),
        "generalized_mass": v(("mode",), ac.generalized_mass, "kg m2 (mode-shape units squared)",
                              "generalised mass phi^T M phi of each mode as printed"),
        "modal_damping": v(("mode",), ac.modal_damping, "1", "modal damping ratio (fraction of critical)"),
        "mode_shape": v(("mode", "point", "dof"), ac.mode_shape, "m or rad per unit modal coordinate",
                        "6-DOF mode shape of each point (T1-T3, R1-R3 in the basic frame)"),
        "box_panel": v(("box",), ac.box_panel, "1", "CAERO1 panel id of each box"),
        "box_centre": v(("box", "xyz"), ac.box_centre, "m", "box centre (mean of its corners, basic frame)"),
        "box_corners": v(("box", "corner", "xyz"), ac.box_corners, "m",
                         "box corners: inboard leading, inboard trailing, outboard trailing, outboard leading"),
        "box_normal": v(("box", "xyz"), ac.box_normal, "1", "unit normal of the box's panel (basic frame)"),
        "box_spline": v(("box",), ac.box_spline, "1", "id of the spline that moves the box (0: none)"),
        "box_motion": v(("mode", "box", "dof"), ac.box_motion, "m or rad per unit modal coordinate",
                        "box-centre motion from the deck's splines (basic frame)"),
        "box_motion_printed": v(("mode", "box", "dof"), ac.box_motion_printed, "m or rad per unit modal coordinate",
                                "box-centre motion printed by Nastran (PARAM,OPPHIPA), basic frame; NaN: not printed"),
        "panel_nspan": v(("panel",), ac.panel_nspan, "1", "spanwise boxes of the panel"),
        "panel_nchord": v(("panel",), ac.panel_nchord, "1", "chordwise boxes of the panel"),
        "panel_igid": v(("panel",), ac.panel_igid, "1", "interference group of the panel"),
        "spline_kind": v(("spline",), ac.spline_kind, "1", "spline card (SPLINE1, SPLINE2, SPLINE4)"),
        "spline_points": v(("spline", "point"), ac.spline_points, "1", "1 where the spline reads the point"),
        "aero_origin": v(("xyz",), ac.aero_origin, "m", "origin of the aerodynamic frame (ACSID) in basic"),
        "aero_axes": v(("xyz", "axis"), ac.aero_axes, "1",
                       "aerodynamic frame axes in basic (columns x, y, z; x is the flow direction)"),
        "refc": v((), ac.refc, "m", "reference chord REFC"),
        "refb": v((), ac.refb, "m", "reference span REFB (NaN: not given)"),
        "refs": v((), ac.refs, "m2", "reference area REFS (NaN: not given)"),
        "rhoref": v((), ac.rhoref, "kg m-3", "reference density RHOREF"),
        "symxz": v((), ac.symxz, "1", "symmetry about the aerodynamic x-z plane: 1 symmetric, -1 antisymmetric, 0 none"),
        "symxy": v((), ac.symxy, "1", "symmetry about the aerodynamic x-y plane (ground effect)"),
        "spring_stiffness": v(("spring",), ac.spring_stiffness, "N/m or N m/rad", "scalar spring stiffness (CELAS)"),
        "spring_dofs": v(("spring", "end"), ac.spring_dofs, "1", "spring ends: grid 1, component 1, grid 2, component 2"),
    }
    coords = {
        "point": v(("point",), ac.point_id, "1", "GRID id"),
        "mode": v(("mode",), ac.mode, "1", "mode number"),
        "box": v(("box",), ac.box_id, "1", "aerodynamic box id"),
        "panel": v(("panel",), ac.panel_id, "1", "CAERO1 id"),
        "spline": v(("spline",), ac.spline_id, "1", "spline id"),
        "spring": v(("spring",), ac.spring_id, "1", "CELAS id"),
        "dof": v(("dof",), np.array(DOF), "1", "degree of freedom"),
        "xyz": v(("xyz",), np.array(["x", "y", "z"]), "1", "basic-frame component"),
        "axis": v(("axis",), np.array(["x", "y", "z"]), "1", "aerodynamic-frame axis"),
        "corner": v(("corner",), np.arange(4), "1", "box corner"),
        "end": v(("end",), np.array(["g1", "c1", "g2", "c2"]), "1", "spring end field"),
    }
    return xr.Dataset(data, coords=coords, attrs=dict(ac.attrs, Conventions="CF-1.8"))


def write_modal(ac: ImportedAircraft, path) -> Path:
    """Write the neutral modal NetCDF file atomically."""
    from ..io.results import write_dataset

    return write_dataset(modal_dataset(ac), path)


def read_modal(path) -> ImportedAircraft:
    """Read a neutral modal file written by :func:`write_modal`."""
    import xarray as xr

    try:
        with xr.open_dataset(path, engine="h5netcdf") as ds:
            ds = ds.load()
    except FileNotFoundError:
        raise NastranError(f"{path}: not found") from None
    except OSError as exc:
        raise NastranError(f"{path}: not a NetCDF file ({exc})") from None
    if ds.attrs.get("format") != MODAL_FORMAT:
        raise NastranError(f"{path}: not a wingstore modal file (format {ds.attrs.get('format')!r})")
    g = lambda k: ds[k].values  # noqa: E731
    return ImportedAircraft(
        point_id=g("point"), point_xyz=g("point_xyz"), mode=g("mode"), frequency_hz=g("frequency"),
        generalized_mass=g("generalized_mass"), modal_damping=g("modal_damping"), mode_shape=g("mode_shape"),
        box_id=g("box"), box_panel=g("box_panel"), box_centre=g("box_centre"), box_corners=g("box_corners"),
        box_normal=g("box_normal"), box_spline=g("box_spline"), box_motion=g("box_motion"),
        box_motion_printed=g("box_motion_printed"), panel_id=g("panel"), panel_nspan=g("panel_nspan"),
        panel_nchord=g("panel_nchord"), panel_igid=g("panel_igid"), spline_id=g("spline"),
        spline_kind=g("spline_kind").astype(str), spline_points=g("spline_points"), aero_origin=g("aero_origin"),
        aero_axes=g("aero_axes"), refc=float(g("refc")), refb=float(g("refb")), refs=float(g("refs")),
        rhoref=float(g("rhoref")), symxz=int(g("symxz")), symxy=int(g("symxy")), spring_id=g("spring"),
        spring_stiffness=g("spring_stiffness"), spring_dofs=g("spring_dofs"),
        attrs={k: ds.attrs[k] for k in ds.attrs if k != "Conventions"})
