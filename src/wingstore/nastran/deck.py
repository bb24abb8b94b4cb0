"""The cards of a flutter deck, interpreted: grids and frames in the basic frame, aerodynamic panels,
splines, sets, reference values, masses, springs and the flutter points.

:func:`interpret` reads exactly the cards below and leaves every other card unread (elements,
properties, constraints: the modes come from the F06). A card that the import needs and cannot read
— a malformed field, a reference to a missing card, a lifting surface or spline of a kind it does
not read — is a :class:`~wingstore.nastran.bdf.NastranError` naming the file, line and card.

========  =====================================================================
GRID      ID, CP, X1-X3, CD (positions resolved to basic, CD kept for the modes)
CORD1R/C/S, CORD2R/C/S   frames (resolved through their RID or grids)
CAERO1    panel: CP, NSPAN/NCHORD or LSPAN/LCHORD (AEFACT), points 1 and 4, chords
PAERO1    must exist for each CAERO1 (bodies are not read)
SPLINE1/SPLINE4   surface splines (IPS) on a box range / an AELIST
SPLINE2   beam spline: DZ, DTOR, CID, DTHX, DTHY
SET1/SET2, AELIST, AEFACT
AERO/AEROS  ACSID, REFC, RHOREF (AERO), REFB/REFS (AEROS), SYMXZ, SYMXY
CONM2     point masses with offsets and inertias; PARAM,WTMASS applied
CELAS1/CELAS2 (+PELAS)   scalar springs (for freeplay)
FLUTTER/FLFACT/MKAERO1/MKAERO2   the deck's flutter points
TABDMP1   modal damping table (used where the case control selects it with SDAMPING)
PARAM     kept as text (WTMASS scales the CONM2 masses)
========  =====================================================================
"""

from __future__ import annotations

import dataclasses
import re

import numpy as np

from .bdf import BulkData, Card, read_bulk
from .frames import BASIC, Frame, frame_from_points

__all__ = ["Deck", "interpret", "read_bdf", "Caero1", "Spline", "Conm2", "Spring", "Flutter"]

# lifting-surface and spline cards that exist in Nastran but are not read: refused where present
_UNREAD_AERO = {"CAERO2": "slender bodies", "CAERO3": "supersonic panels", "CAERO4": "strip theory",
                "CAERO5": "piston theory", "CAERO7": "ZONA panels", "SPLINE3": "constraint splines",
                "SPLINE5": "attachment-flexibility splines", "SPLINE6": "3-D finite-element splines",
                "SPLINE7": "beam finite-element splines", "SPLRELX": "spline relaxation"}


@dataclasses.dataclass(frozen=True, eq=False)
class Caero1:
    """A CAERO1 panel: corner points in basic [m] and its box divisions (fractions 0..1)."""

    eid: int
    pid: int
    cp: int
    igid: int
    p1: np.ndarray
    p4: np.ndarray
    chord12: float
    chord43: float
    span_div: np.ndarray
    chord_div: np.ndarray
    card: Card

    @property
    def nspan(self) -> int:
        """Boxes along the span."""
        return len(self.span_div) - 1

    @property
    def nchord(self) -> int:
        """Boxes along the chord."""
        return len(self.chord_div) - 1

    @property
    def box_ids(self) -> np.ndarray:
        """Box ids, chordwise fastest: ``eid + i_chord + nchord * i_span`` (shape (nspan, nchord))."""
        return self.eid + np.arange(self.nspan * self.nchord).reshape(self.nspan, self.nchord)


@dataclasses.dataclass(frozen=True, eq=False)
class Spline:
    """A spline: ``kind`` 'SPLINE1', 'SPLINE2' or 'SPLINE4', the boxes it moves, the grids it reads."""

    kind: str
    eid: int
    caero: int
    boxes: tuple[int, ...]
    grids: tuple[int, ...]
    dz: float
    usage: str
    method: str = "IPS"
    dtor: float = 1.0
    cid: int = 0
    dthx: float = 0.0
    dthy: float = 0.0
    card: Card | None = None


@dataclasses.dataclass(frozen=True, eq=False)
class Conm2:
    """A CONM2: mass [kg] at ``grid``, centre ``offset`` from the grid [m], inertia about the centre [kg m²] (basic)."""

    eid: int
    grid: int
    mass: float
    offset: np.ndarray
    inertia: np.ndarray


@dataclasses.dataclass(frozen=True, eq=False)
class Spring:
    """A scalar spring (CELAS1/CELAS2): stiffness [N/m or N m/rad] between (g1, c1) and (g2, c2); g2 = 0 grounds it."""

    eid: int
    k: float
    g1: int
    c1: int
    g2: int
    c2: int
    ge: float


@dataclasses.dataclass(frozen=True, eq=False)
class Flutter:
    """A FLUTTER card with its FLFACT lists: density ratios, Mach numbers, velocities [m/s] (or reduced frequencies)."""

    sid: int
    method: str
    density_ratio: tuple[float, ...]
    mach: tuple[float, ...]
    velocity: tuple[float, ...]


@dataclasses.dataclass(frozen=True, eq=False)
class Deck:
    """An interpreted flutter deck (SI assumed: the deck's own units, which must be consistent)."""

    grid_ids: np.ndarray
    positions: np.ndarray
    grid_cd: np.ndarray
    frames: dict
    caero: dict
    splines: tuple[Spline, ...]
    acsid: int
    refc: float
    refb: float
    refs: float
    rhoref: float
    symxz: int
    symxy: int
    conm2: tuple[Conm2, ...]
    springs: dict
    flutter: dict
    mkaero: tuple[tuple[float, float], ...]
    params: dict
    case_control: dict
    sol: str
    files: tuple[str, ...]
    mass_cards: tuple[str, ...]
    tabdmp1: dict

    @property
    def aero_frame(self) -> Frame:
        """The aerodynamic coordinate frame (the AERO card's ACSID)."""
        return self.frames[self.acsid]

    def index_of(self, grid: int) -> int:
        """Row of GRID ``grid`` in :attr:`grid_ids` (``KeyError`` if the deck has no such grid)."""
        i = int(np.searchsorted(self.grid_ids, grid))
        if i >= len(self.grid_ids) or self.grid_ids[i] != grid:
            raise KeyError(grid)
        return i

    def displacement_basis(self, grid: int) -> np.ndarray:
        """(3, 3) columns: the directions of T1, T2, T3 (and R1, R2, R3) of ``grid`` in basic."""
        i = self.index_of(grid)
        return self.frames[int(self.grid_cd[i])].basis_at(self.positions[i])


def _unique(cards, key_field: int, label: str, what: str) -> dict:
    out: dict[int, Card] = {}
    for c in cards:
        k = c.int(key_field, label)
        if k in out:
            o = out[k]
            raise c.error(f"{what} {k} defined twice (also at {o.file}:{o.line})")
        out[k] = c
    return out


def _case_control(lines) -> tuple[dict, str]:
    """{subcase (0 = global): {KEY: value}} for ``KEY = value`` lines after CEND, and the SOL."""
    sol, out, sub, after = "", {0: {}}, 0, False
    for _f, _ln, text in lines:
        t = text.strip().upper()
        if not after:
            m = re.match(r"^SOL\s+(\S+)", t)
            if m:
                sol = m.group(1)
            if t.startswith("CEND"):
                after = True
            continue
        m = re.match(r"^SUBCASE\s+(\d+)", t)
        if m:
            sub = int(m.group(1))
            out.setdefault(sub, {})
            continue
        m = re.match(r"^([A-Z0-9]+)\s*(\([^)]*\))?\s*=\s*(.*)$", t)
        if m:
            out[sub][m.group(1)[:4]] = m.group(3).strip()
    return out, sol


class _Resolver:
    """Frames and grid positions in basic, resolved on demand (CORD1 needs grids, grids need frames)."""

    def __init__(self, bulk: BulkData):
        self.grid_cards = _unique(bulk.get("GRID"), 1, "ID", "GRID")
        self.cord_cards: dict[int, tuple[Card, int]] = {}
        for name in ("CORD2R", "CORD2C", "CORD2S"):
            for c in bulk.get(name):
                self._add_cord(c.int(1, "CID"), c, 0)
        for name in ("CORD1R", "CORD1C", "CORD1S"):
            for c in bulk.get(name):
                self._add_cord(c.int(1, "CIDA"), c, 1)
                if not c.blank(5):
                    self._add_cord(c.int(5, "CIDB"), c, 5)
        self.others = {n: bulk.get(n) for n in ("CORD3G", "CORD3R") if bulk.get(n)}
        self.frames: dict[int, Frame] = {0: BASIC}
        self.pos: dict[int, np.ndarray] = {}
        self.busy: set = set()

    def _add_cord(self, cid: int, card: Card, at: int):
        if cid == 0:
            raise card.error("CID 0 is the basic frame and cannot be redefined")
        if cid in self.cord_cards:
            o = self.cord_cards[cid][0]
            raise card.error(f"coordinate system {cid} defined twice (also at {o.file}:{o.line})")
        self.cord_cards[cid] = (card, at)

    def frame(self, cid: int, user: Card, what: str) -> Frame:
        if cid in self.frames:
            return self.frames[cid]
        if cid not in self.cord_cards:
            extra = " (CORD3G/CORD3R are not read)" if self.others else ""
            raise user.error(f"{what} {cid} is not a defined coordinate system{extra}")
        key = ("C", cid)
        card, at = self.cord_cards[cid]
        if key in self.busy:
            raise card.error(f"coordinate system {cid} is defined through itself")
        self.busy.add(key)
        kind = card.name[-1]
        if card.name.startswith("CORD2"):
            rid = card.int(2, "RID", 0)
            ref = self.frame(rid, card, "RID")
            pts = [ref.to_basic([card.real(k, lab, 0.0) for k, lab in zip(range(s, s + 3), labs)])
                   for s, labs in ((3, ("A1", "A2", "A3")), (6, ("B1", "B2", "B3")), (9, ("C1", "C2", "C3")))]
        else:
            pts = [self.position(card.int(at + k, f"G{k}"), card) for k in (1, 2, 3)]
        fr = frame_from_points(cid, kind, *pts)
        if fr is None:
            raise card.error(f"coordinate system {cid}: its three points do not define axes "
                             "(coincident or collinear)")
        self.busy.discard(key)
        self.frames[cid] = fr
        return fr

    def position(self, gid: int, user: Card) -> np.ndarray:
        if gid in self.pos:
            return self.pos[gid]
        if gid not in self.grid_cards:
            raise user.error(f"GRID {gid} is not defined")
        card = self.grid_cards[gid]
        key = ("G", gid)
        if key in self.busy:
            raise card.error(f"GRID {gid} is placed through a frame defined by itself")
        self.busy.add(key)
        cp = card.int(2, "CP", 0)
        fr = self.frame(cp, card, "CP")
        x = fr.to_basic([card.real(3, "X1", 0.0), card.real(4, "X2", 0.0), card.real(5, "X3", 0.0)])
        self.busy.discard(key)
        self.pos[gid] = x
        return x


def _aefact(bulk: BulkData) -> dict:
    out = {}
    for sid, c in _unique(bulk.get("AEFACT"), 1, "SID", "AEFACT").items():
        out[sid] = (np.array([c.real(i, f"D{i - 1}") for i in range(2, c.n_fields() + 1)]), c)
    return out


def _divisions(card: Card, n: int, lid: int, aefact: dict, label: str) -> np.ndarray:
    if n > 0:
        return np.linspace(0.0, 1.0, n + 1)
    if lid <= 0:
        raise card.error(f"{label}: give the number of boxes or an AEFACT id")
    if lid not in aefact:
        raise card.error(f"{label}: AEFACT {lid} is not defined")
    d, ac = aefact[lid]
    if len(d) < 2 or abs(d[0]) > 1e-9 or abs(d[-1] - 1.0) > 1e-9 or np.any(np.diff(d) <= 0):
        raise ac.error("division points must rise from 0.0 to 1.0")
    return d


def _flfact(card: Card) -> tuple[float, ...]:
    if card.raw(3) == "THRU":
        f1, fnf, nf = card.real(2, "F1"), card.real(4, "FNF"), card.int(5, "NF")
        fmid = card.real(6, "FMID", (f1 + fnf) / 2.0)
        if nf < 2:
            raise card.error("field 5 (NF) must be at least 2")
        i = np.arange(1, nf + 1)
        num = f1 * (fnf - fmid) * (nf - i) + fnf * (fmid - f1) * (i - 1)
        den = (fnf - fmid) * (nf - i) + (fmid - f1) * (i - 1)
        return tuple(float(v) for v in num / den)
    return tuple(card.real(i, f"F{i - 1}") for i in range(2, card.n_fields() + 1))


def interpret(bulk: BulkData) -> Deck:
    """Interpret the cards the import needs (module docstring); refuse what it cannot read."""
    for name, what in _UNREAD_AERO.items():
        if bulk.get(name):
            c = bulk.get(name)[0]
            raise c.error(f"{what} are not read (lifting surfaces: CAERO1; splines: SPLINE1, SPLINE2, SPLINE4)")
    res = _Resolver(bulk)
    ids = np.array(sorted(res.grid_cards), dtype=int)
    positions = np.array([res.position(int(g), res.grid_cards[int(g)]) for g in ids]).reshape(-1, 3)
    cd = np.array([res.grid_cards[int(g)].int(6, "CD", 0) for g in ids], dtype=int)
    for g, c in zip(ids, cd):
        res.frame(int(c), res.grid_cards[int(g)], "CD")
    for cid in res.cord_cards:
        res.frame(cid, res.cord_cards[cid][0], "CID")

    # reference values and the aerodynamic frame
    aero = bulk.get("AERO")
    aeros = bulk.get("AEROS")
    for cards in (aero, aeros):
        if len(cards) > 1:
            raise cards[1].error(f"{cards[1].name} given twice (also at {cards[0].file}:{cards[0].line})")
    acsid, refc, refb, refs, rhoref, symxz, symxy = 0, float("nan"), float("nan"), float("nan"), float("nan"), 0, 0
    if aero:
        a = aero[0]
        acsid = a.int(1, "ACSID", 0)
        refc = a.real(3, "REFC")
        rhoref = a.real(4, "RHOREF", 1.0)
        symxz, symxy = a.int(5, "SYMXZ", 0), a.int(6, "SYMXY", 0)
        res.frame(acsid, a, "ACSID")
    if aeros:
        a = aeros[0]
        acs = a.int(1, "ACSID", 0)
        if aero and acs != acsid:
            raise a.error(f"ACSID {acs} differs from the AERO card's {acsid}")
        acsid = acs
        refc = a.real(3, "REFC", refc)
        refb, refs = a.real(4, "REFB", float("nan")), a.real(5, "REFS", float("nan"))
        symxz, symxy = a.int(6, "SYMXZ", symxz), a.int(7, "SYMXY", symxy)
        res.frame(acsid, a, "ACSID")
    afr = res.frames[acsid]
    if afr.kind != "R":
        raise (aero or aeros)[0].error(f"ACSID {acsid} must be a rectangular frame")

    # panels
    aefact = _aefact(bulk)
    paero1 = _unique(bulk.get("PAERO1"), 1, "PID", "PAERO1")
    caero: dict[int, Caero1] = {}
    boxes_seen: dict[int, int] = {}
    for eid, c in _unique(bulk.get("CAERO1"), 1, "EID", "CAERO1").items():
        pid = c.int(2, "PID")
        if pid not in paero1:
            raise c.error(f"PAERO1 {pid} is not defined")
        cp = c.int(3, "CP", 0)
        fr = res.frame(cp, c, "CP")
        nspan, nchord = c.int(4, "NSPAN", 0), c.int(5, "NCHORD", 0)
        lspan, lchord = c.int(6, "LSPAN", 0), c.int(7, "LCHORD", 0)
        sd = _divisions(c, nspan, lspan, aefact, "NSPAN/LSPAN")
        cdv = _divisions(c, nchord, lchord, aefact, "NCHORD/LCHORD")
        p1 = fr.to_basic([c.real(9, "X1"), c.real(10, "Y1"), c.real(11, "Z1")])
        p4 = fr.to_basic([c.real(13, "X4"), c.real(14, "Y4"), c.real(15, "Z4")])
        x12, x43 = c.real(12, "X12"), c.real(16, "X43")
        if x12 < 0 or x43 < 0 or x12 + x43 <= 0:
            raise c.error("the chords X12 and X43 must not be negative, nor both zero")
        panel = Caero1(eid=eid, pid=pid, cp=cp, igid=c.int(8, "IGID", 0), p1=p1, p4=p4, chord12=x12,
                       chord43=x43, span_div=sd, chord_div=cdv, card=c)
        for b in panel.box_ids.ravel():
            if int(b) in boxes_seen:
                raise c.error(f"box {int(b)} is also a box of CAERO1 {boxes_seen[int(b)]}")
            boxes_seen[int(b)] = eid
        if int(panel.box_ids.min()) in res.grid_cards or any(int(b) in res.grid_cards for b in panel.box_ids.ravel()):
            raise c.error("its box ids collide with GRID ids")
        caero[eid] = panel

    # sets
    set1 = {sid: c.ints_thru(2, "G") for sid, c in _unique(bulk.get("SET1"), 1, "SID", "SET1").items()}
    set2 = _unique(bulk.get("SET2"), 1, "SID", "SET2")
    aelist = {sid: c.ints_thru(2, "E") for sid, c in _unique(bulk.get("AELIST"), 1, "SID", "AELIST").items()}

    def grids_of(setg: int, card: Card) -> tuple[int, ...]:
        if setg in set1:
            gl = set1[setg]
        elif setg in set2:
            gl = _set2_grids(set2[setg], caero, ids, positions, afr)
        else:
            raise card.error(f"SETG {setg} is not a SET1 or SET2")
        for g in gl:
            if g not in res.grid_cards:
                raise card.error(f"SETG {setg}: GRID {g} is not defined")
        if not gl:
            raise card.error(f"SETG {setg} holds no grids")
        return tuple(int(g) for g in gl)

    def panel_of(card: Card) -> Caero1:
        e = card.int(2, "CAERO")
        if e not in caero:
            raise card.error(f"CAERO {e} is not a CAERO1 panel")
        return caero[e]

    splines: list[Spline] = []
    for c in bulk.get("SPLINE1"):
        p = panel_of(c)
        b1, b2 = c.int(3, "BOX1"), c.int(4, "BOX2")
        splines.append(Spline(kind="SPLINE1", eid=c.int(1, "EID"), caero=p.eid, boxes=_box_range(c, p, b1, b2),
                              grids=grids_of(c.int(5, "SETG"), c), dz=c.real(6, "DZ", 0.0),
                              method=_ips(c, c.str(7, "METH", "IPS")), usage=_usage(c, 8), card=c))
    for c in bulk.get("SPLINE4"):
        p = panel_of(c)
        lid = c.int(3, "AELIST")
        if lid not in aelist:
            raise c.error(f"AELIST {lid} is not defined")
        for b in aelist[lid]:
            if b not in set(int(v) for v in p.box_ids.ravel()):
                raise c.error(f"AELIST {lid}: box {b} is not a box of CAERO1 {p.eid}")
        splines.append(Spline(kind="SPLINE4", eid=c.int(1, "EID"), caero=p.eid, boxes=tuple(aelist[lid]),
                              grids=grids_of(c.int(5, "SETG"), c), dz=c.real(6, "DZ", 0.0),
                              method=_ips(c, c.str(7, "METH", "IPS")), usage=_usage(c, 8), card=c))
    for c in bulk.get("SPLINE2"):
        p = panel_of(c)
        cid = c.int(8, "CID", 0)
        if res.frame(cid, c, "CID").kind != "R":
            raise c.error(f"CID {cid} must be a rectangular frame")
        splines.append(Spline(kind="SPLINE2", eid=c.int(1, "EID"), caero=p.eid,
                              boxes=_box_range(c, p, c.int(3, "ID1"), c.int(4, "ID2")),
                              grids=grids_of(c.int(5, "SETG"), c), dz=c.real(6, "DZ", 0.0),
                              dtor=c.real(7, "DTOR", 1.0), cid=cid, dthx=c.real(9, "DTHX", 0.0),
                              dthy=c.real(10, "DTHY", 0.0), usage=_usage(c, 12), card=c))

    # masses
    wtmass = 1.0
    params = {}
    for c in bulk.get("PARAM"):
        params[c.str(1, "N")] = c.raw(2)
    if "WTMASS" in params:
        wtmass = bulk.get("PARAM")[[c.raw(1) for c in bulk.get("PARAM")].index("WTMASS")].real(2, "WTMASS")
    conm2 = []
    for eid, c in _unique(bulk.get("CONM2"), 1, "EID", "CONM2").items():
        g = c.int(2, "G")
        gpos = res.position(g, c)
        cid = c.int(3, "CID", 0)
        off = np.array([c.real(k, f"X{k - 4}", 0.0) for k in (5, 6, 7)])
        i11, i21, i22, i31, i32, i33 = (c.real(k, lab, 0.0) for k, lab in
                                        zip(range(9, 15), ("I11", "I21", "I22", "I31", "I32", "I33")))
        J = np.array([[i11, -i21, -i31], [-i21, i22, -i32], [-i31, -i32, i33]])
        if cid == -1:  # X are the basic coordinates of the mass centre; inertia in basic
            offset, Jb = off - gpos, J
        else:
            fr = res.frame(cid, c, "CID")
            T = fr.basis_at(gpos)
            offset, Jb = T @ off, T @ J @ T.T
        conm2.append(Conm2(eid=eid, grid=g, mass=wtmass * c.real(4, "M"), offset=offset, inertia=wtmass * Jb))
    other_mass = tuple(sorted(n for n in ("CONM1", "CMASS1", "CMASS2", "CMASS3", "CMASS4") if bulk.get(n)))
    rho_mats = tuple(f"MAT1 {c.int(1, 'MID')}" for c in bulk.get("MAT1") if not c.blank(5) and c.real(5, "RHO") != 0.0)

    # springs
    pelas = {}
    for c in bulk.get("PELAS"):
        for base in (0, 4):
            if not c.blank(base + 1):
                pelas[c.int(base + 1, "PID")] = (c.real(base + 2, "K"), c.real(base + 3, "GE", 0.0))
    springs = {}
    for c in bulk.get("CELAS1"):
        pid = c.int(2, "PID")
        if pid not in pelas:
            raise c.error(f"PELAS {pid} is not defined")
        k, ge = pelas[pid]
        springs[c.int(1, "EID")] = Spring(eid=c.int(1, "EID"), k=k, g1=c.int(3, "G1"), c1=c.int(4, "C1", 0),
                                          g2=c.int(5, "G2", 0), c2=c.int(6, "C2", 0), ge=ge)
    for c in bulk.get("CELAS2"):
        springs[c.int(1, "EID")] = Spring(eid=c.int(1, "EID"), k=c.real(2, "K"), g1=c.int(3, "G1"),
                                          c1=c.int(4, "C1", 0), g2=c.int(5, "G2", 0), c2=c.int(6, "C2", 0),
                                          ge=c.real(7, "GE", 0.0))

    # flutter points
    flfact = {sid: _flfact(c) for sid, c in _unique(bulk.get("FLFACT"), 1, "SID", "FLFACT").items()}
    flutter = {}
    for sid, c in _unique(bulk.get("FLUTTER"), 1, "SID", "FLUTTER").items():
        lists = []
        for k, lab in ((3, "DENS"), (4, "MACH"), (5, "RFREQ")):
            f = c.int(k, lab)
            if f not in flfact:
                raise c.error(f"field {k} ({lab}): FLFACT {f} is not defined")
            lists.append(flfact[f])
        flutter[sid] = Flutter(sid=sid, method=c.str(2, "METHOD"), density_ratio=lists[0], mach=lists[1],
                               velocity=lists[2])
    mk = []
    for c in bulk.get("MKAERO1"):
        ms = [c.real(i, f"M{i}") for i in range(1, 9) if not c.blank(i)]
        ks = [c.real(i, f"K{i - 8}") for i in range(9, 17) if not c.blank(i)]
        mk.extend((m, k) for m in ms for k in ks)
    for c in bulk.get("MKAERO2"):
        for i in range(1, c.n_fields() + 1, 2):
            mk.append((c.real(i, "MI"), c.real(i + 1, "KI")))

    tabdmp1 = {}
    for tid, c in _unique(bulk.get("TABDMP1"), 1, "TID", "TABDMP1").items():
        kind = c.str(2, "TYPE", "G")
        if kind not in ("G", "CRIT", "Q"):
            raise c.error(f"field 2 (TYPE) {kind!r} is not G, CRIT or Q")
        xy, i = [], 9
        while c.raw(i) != "ENDT":
            if i > c.n_fields():
                raise c.error("the table must end with ENDT")
            xy.append((c.real(i, f"f{(i - 7) // 2}"), c.real(i + 1, f"g{(i - 7) // 2}")))
            i += 2
        if not xy:
            raise c.error("the table is empty")
        tabdmp1[tid] = (kind, np.array(xy))

    case, sol = _case_control(bulk.case_control)
    return Deck(grid_ids=ids, positions=positions, grid_cd=cd, frames=dict(res.frames), caero=caero,
                splines=tuple(splines), acsid=acsid, refc=refc, refb=refb, refs=refs, rhoref=rhoref,
                symxz=symxz, symxy=symxy, conm2=tuple(conm2), springs=springs, flutter=flutter,
                mkaero=tuple(mk), params=params, case_control=case, sol=sol, files=bulk.files,
                mass_cards=other_mass + rho_mats, tabdmp1=tabdmp1)


def read_bdf(path) -> Deck:
    """Read a deck (:func:`wingstore.nastran.bdf.read_bulk`) and interpret its cards (:func:`interpret`)."""
    return interpret(read_bulk(path))


def _usage(card: Card, i: int) -> str:
    u = card.str(i, "USAGE", "BOTH")
    if u not in ("FORCE", "DISP", "BOTH"):
        raise card.error(f"field {i} (USAGE) {u!r} is not FORCE, DISP or BOTH")
    return u


def _ips(card: Card, meth: str) -> str:
    if meth not in ("IPS", "TPS"):
        raise card.error(f"METH {meth}: only the infinite-plate spline (IPS, TPS) is read")
    return meth


def _box_range(card: Card, panel: Caero1, b1: int, b2: int) -> tuple[int, ...]:
    ids = panel.box_ids
    lo, hi = int(ids.min()), int(ids.max())
    if not (lo <= b1 <= hi and lo <= b2 <= hi) or b2 < b1:
        raise card.error(f"boxes {b1} to {b2} are not boxes of CAERO1 {panel.eid} ({lo} to {hi})")
    # a box range is the rectangle of boxes between the two corner boxes (MSC's definition)
    s1, c1 = divmod(b1 - panel.eid, panel.nchord)
    s2, c2 = divmod(b2 - panel.eid, panel.nchord)
    if c2 < c1:
        raise card.error(f"boxes {b1} to {b2}: the last box is ahead of the first")
    return tuple(int(v) for v in ids[s1:s2 + 1, c1:c2 + 1].ravel())


def _set2_grids(card: Card, caero: dict, ids: np.ndarray, positions: np.ndarray, afr: Frame) -> list[int]:
    """Grids inside the SET2 prism: the sub-panel (SP1..SP2 span, CH1..CH2 chord fractions) of a CAERO1,
    between ZMIN and ZMAX along its normal (MSC: blank ZMAX/ZMIN means no limit)."""
    macro = card.int(2, "MACRO")
    if macro not in caero:
        raise card.error(f"MACRO {macro} is not a CAERO1 panel (bodies are not read)")
    p = caero[macro]
    sp1, sp2, ch1, ch2 = (card.real(k, lab) for k, lab in zip(range(3, 7), ("SP1", "SP2", "CH1", "CH2")))
    zmax, zmin = card.real(7, "ZMAX", np.inf), card.real(8, "ZMIN", -np.inf)
    geo = panel_geometry(p, afr)
    out = []
    for g, x in zip(ids, positions):
        s, c, z = geo.fractions(x)
        if sp1 <= s <= sp2 and ch1 <= c <= ch2 and (zmin <= z <= zmax):
            out.append(int(g))
    return out


@dataclasses.dataclass(frozen=True, eq=False)
class PanelGeometry:
    """A CAERO1 panel's local frame: x along the aerodynamic x axis, n its normal, y in-plane."""

    p1: np.ndarray
    ex: np.ndarray
    ey: np.ndarray
    ez: np.ndarray
    y4: float
    x4: float
    c1: float
    c4: float

    def local(self, xb) -> np.ndarray:
        """Basic-frame points ``xb`` (..., 3) [m] in the panel's frame (origin p1, axes ex, ey, ez)."""
        d = np.asarray(xb, dtype=float) - self.p1
        return np.stack([d @ self.ex, d @ self.ey, d @ self.ez], axis=-1)

    def fractions(self, xb):
        """(span fraction, chord fraction, normal distance [m]) of a basic point."""
        x, y, z = np.moveaxis(self.local(xb), -1, 0)
        s = y / self.y4
        xle = s * self.x4
        ch = self.c1 + s * (self.c4 - self.c1)
        return s, (x - xle) / ch, z


def panel_geometry(p: Caero1, afr: Frame) -> PanelGeometry:
    """The local frame of a panel: its edges 1-2 and 4-3 run along the aerodynamic x axis."""
    ex = afr.axes[:, 0]
    d = p.p4 - p.p1
    ey = d - (d @ ex) * ex
    ny = np.linalg.norm(ey)
    if ny == 0.0:
        raise p.card.error("points 1 and 4 lie on one streamwise line")
    ey = ey / ny
    ez = np.cross(ex, ey)
    return PanelGeometry(p1=p.p1, ex=ex, ey=ey, ez=ez, y4=float(d @ ey), x4=float(d @ ex), c1=p.chord12,
                         c4=p.chord43)
