"""The planform: the straight-edged semi-span on the tunnel wall, and the sizes of its mesh and lattice.

:class:`Planform` (``docs/model.md``, geometry) and the counts the model's checks need without building
anything: the plate mesh's rows and triangles (:func:`mesh_rows`, :func:`plate_triangles`) and the
lattice's strips and vortices (:func:`lattice_strips`, :func:`lattice_vortices`).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

from .checks import _fields_valid, _require, check_value, configuration

__all__ = ["Planform", "mesh_rows", "plate_triangles", "lattice_strips", "lattice_vortices", "MAX_SWEEP_DEG",
           "MAX_TAPER", "MIN_CROPPED_TIP", "ASPECT_RATIO_RANGE", "MAX_PLATE_TRIANGLES", "MAX_VORTICES"]


#: limits of the general planform the plate mesh and the stair-step lattice resolve (``docs/model.md``)
MAX_SWEEP_DEG = 65.0  #: |leading-edge| and |trailing-edge| sweep [deg]
MAX_TAPER = 2.0  #: tip chord / root chord
MIN_CROPPED_TIP = 0.05  #: smallest cropped tip chord / root chord (below it: a pointed tip, tip_chord = 0)
ASPECT_RATIO_RANGE = (0.5, 20.0)  #: full-wing aspect ratio (2b)² / (2 S)


@configuration
@dataclass(frozen=True, kw_only=True)
class Planform:
    """Straight-edged semi-span planform on the tunnel wall (``docs/model.md``, geometry).

    Axes: x streamwise from the apex (the root's leading edge), y spanwise from the
    root, z up.  The corners are the apex (0, 0), the root's trailing edge (c, 0),
    the tip's trailing edge (x_t + c_t, b) and the tip's leading edge (x_t, b) with
    x_t = b tan Λ: a trapezoid (a triangle for c_t = 0), convex by construction.
    The defaults are the paper's 45° delta: c_t = 0, b = c, Λ = 45°, whose leading
    edge is x = y, trailing edge x = c and tip the point (c, c).
    """

    root_chord: float = 0.381  #: c [m]
    tip_chord: float = 0.0  #: c_t [m]; 0 is a pointed tip
    semi_span: float | None = None  #: b [m]; None: equal to the root chord (the 45° delta)
    sweep_deg: float = 45.0  #: leading-edge sweep Λ [deg], positive aft
    clamp_start: float = 0.0762  #: x where the partial root clamp begins [m]
    clamp_end: float = 0.3048  #: x where the root clamp ends [m]

    def __post_init__(self) -> None:
        _fields_valid(self)
        c = self.root_chord
        _require(c > 0, "root_chord", "must be positive")
        _require(self.semi_span is None or self.semi_span > 0, "semi_span", "must be positive")
        _require(self.tip_chord >= 0, "tip_chord", "must be non-negative (a negative tip chord makes the "
                 "planform's edges cross)")
        _require(self.tip_chord == 0 or self.tip_chord >= MIN_CROPPED_TIP * c, "tip_chord",
                 f"a cropped tip shorter than {MIN_CROPPED_TIP:g} root chords ({MIN_CROPPED_TIP * c:.4g} m) is not "
                 "resolved by the plate mesh nor the lattice: use tip_chord = 0 (a pointed tip)")
        _require(self.tip_chord <= MAX_TAPER * c, "tip_chord",
                 f"taper ratio tip/root must be at most {MAX_TAPER:g} (got {self.tip_chord / c:.3g})")
        _require(abs(self.sweep_deg) <= MAX_SWEEP_DEG, "sweep_deg",
                 f"leading-edge sweep must lie in [-{MAX_SWEEP_DEG:g}, {MAX_SWEEP_DEG:g}] deg: the sheared "
                 f"plate elements and the stair-step lattice degrade beyond (got {self.sweep_deg!r})")
        te = math.degrees(math.atan2(self.tip_le_x + self.tip_chord - c, self.half_span))
        _require(abs(te) <= MAX_SWEEP_DEG, "sweep_deg",
                 f"the trailing edge's sweep ({te:.1f} deg) must lie in [-{MAX_SWEEP_DEG:g}, {MAX_SWEEP_DEG:g}] deg")
        lo, hi = ASPECT_RATIO_RANGE
        _require(lo <= self.aspect_ratio <= hi, "semi_span",
                 f"full-wing aspect ratio (2b)^2/(2S) = {self.aspect_ratio:.3g} must lie in [{lo:g}, {hi:g}]")
        _require(0 <= self.clamp_start < self.clamp_end, "clamp_start", "must satisfy 0 <= clamp_start < clamp_end")
        _require(
            self.clamp_end <= c + 1e-12,
            "clamp_end",
            f"the clamp [{self.clamp_start:.4g}, {self.clamp_end:.4g}] m must lie on the root chord [0, {c}] m",
        )

    def with_clamp_length(self, length: float) -> "Planform":
        """A copy whose root clamp is ``length`` [m] long, centred where this one is centred.

        Parameters
        ----------
        length : float
            Clamp length [m]; the clamp must stay on the root chord [0, c].

        Returns
        -------
        Planform

        Raises
        ------
        ConfigError
            ``clamp_length: ...`` when the centred clamp would leave the root chord.
        """
        mid = 0.5 * (self.clamp_start + self.clamp_end)
        longest = 2.0 * min(mid, self.root_chord - mid)
        length = check_value("clamp_length", length, "float", 0.0, longest * (1 + 1e-12), lo_open=True,
                             why=f" m (centred at x = {mid:.4g} m on the root chord [0, {self.root_chord:g}] m)")
        return dataclasses.replace(self, clamp_start=max(mid - 0.5 * length, 0.0),
                                   clamp_end=min(mid + 0.5 * length, self.root_chord))

    @property
    def half_span(self) -> float:
        """Semi-span b [m]: ``semi_span``, or the root chord when that is None (the 45° delta)."""
        return self.root_chord if self.semi_span is None else self.semi_span

    @property
    def tip_le_x(self) -> float:
        """x_t = b tan Λ, the tip's leading edge [m]."""
        if self.sweep_deg == 45.0:  # exact for the paper's delta (tan 45° rounds to 0.9999999999999999)
            return self.half_span
        return self.half_span * math.tan(math.radians(self.sweep_deg))

    @property
    def is_paper_delta(self) -> bool:
        """The 45° delta with b = c (any c): the paper's planform, meshed and latticed as published."""
        return self.tip_chord == 0 and self.sweep_deg == 45.0 and self.half_span == self.root_chord

    def leading_edge(self, y):
        """x of the leading edge at span station ``y`` [m]."""
        return self.tip_le_x * (y / self.half_span)

    def trailing_edge(self, y):
        """x of the trailing edge at span station ``y`` [m]."""
        c = self.root_chord
        return c + (self.tip_le_x + self.tip_chord - c) * (y / self.half_span)

    def chord(self, y):
        """Local chord at span station ``y`` [m]."""
        return self.root_chord + (self.tip_chord - self.root_chord) * (y / self.half_span)

    def contains(self, x, y, tol: float = 1e-9):
        """Whether points (x, y) [m] lie on the closed planform (``tol`` relative to the root chord)."""
        t = tol * self.root_chord
        inside_span = (y >= -t) & (y <= self.half_span + t)
        return inside_span & (x >= self.leading_edge(y) - t) & (x <= self.trailing_edge(y) + t)

    @property
    def vertices(self) -> tuple[tuple[float, float], ...]:
        """Corners (x, y) [m], counter-clockwise from the apex (the tip's two coincide for c_t = 0)."""
        b, xt = self.half_span, self.tip_le_x
        return ((0.0, 0.0), (self.root_chord, 0.0), (xt + self.tip_chord, b), (xt, b))

    @property
    def area(self) -> float:
        """True half-wing area S = (c + c_t) b / 2 [m²] (c²/2 for the 45° delta)."""
        if self.is_paper_delta:
            return 0.5 * self.root_chord**2
        return 0.5 * (self.root_chord + self.tip_chord) * self.half_span

    @property
    def element_scale(self) -> float:
        """L = √(2S) [m]: the plate element size is L/``mesh_divisions`` and the lattice's Δx is L/km,
        so that the mesh has about n² triangles and the lattice about km²/2 wing elements on any planform
        (L = c on the 45° delta: its c/n and c/km)."""
        if self.is_paper_delta:
            return self.root_chord
        return math.sqrt(2.0 * self.area)

    @property
    def aspect_ratio(self) -> float:
        """Full-wing aspect ratio (2b)² / (2S) [-] (4 for the 45° delta)."""
        return 2.0 * self.half_span**2 / self.area

    def store_attachments(self, span_fraction: float, chord_fraction: float, e2: float) -> tuple[tuple, tuple]:
        """Fore and aft attachment points p1, p2 (x, y) [m] of a store at y_s = span_fraction · b whose fore
        attachment sits ``chord_fraction`` of the local chord behind the leading edge; p2 = p1 + (e2, 0)."""
        y = span_fraction * self.half_span
        x1 = self.leading_edge(y) + chord_fraction * self.chord(y)
        return (x1, y), (x1 + e2, y)

    def store_off_wing(self, span_fraction: float, chord_fraction: float, e2: float) -> str | None:
        """Why a store with these stations is not on the planform (a one-line reason), or None."""
        p1, p2 = self.store_attachments(span_fraction, chord_fraction, e2)
        if not self.contains(*p1):
            return f"the store's fore attachment ({p1[0]:.4g}, {p1[1]:.4g}) m lies off the planform"
        if not self.contains(*p2):
            return (f"the store's aft attachment ({p2[0]:.4g}, {p2[1]:.4g}) m lies behind the trailing edge "
                    f"(x = {self.trailing_edge(p2[1]):.4g} m there)")
        return None


#: most plate triangles on any planform: the 80-division delta's 80² (≈ 1.5 GB to assemble and factor) and headroom
MAX_PLATE_TRIANGLES = 7200
#: most lattice vortices (wing + wake) on any planform: the km = 40 delta's 2220, rounded up
MAX_VORTICES = 2400


def mesh_rows(planform: Planform, divisions: int) -> list[tuple[float, int]]:
    """Spanwise rows (y [m], chordwise intervals) of the general plate mesh (``geometry.plate_mesh``).

    The element size is h = L/divisions (L = ``Planform.element_scale``, the root chord on the
    delta); rows are b/round(b/h) apart (at least 2) and each row's chord is cut into
    round(chord/h) intervals (at least 1; 0 at a pointed tip).
    """
    b = planform.half_span
    h = planform.element_scale / divisions
    n_rows = max(2, round(b / h))
    rows = []
    for j in range(n_rows + 1):
        y = b * j / n_rows
        ch = planform.chord(y)
        rows.append((y, 0 if (j == n_rows and planform.tip_chord == 0) else max(1, round(ch / h))))
    return rows


def plate_triangles(planform: Planform, divisions: int) -> int:
    """Number of plate triangles: one per row interval (divisions² on the 45° delta, either mesh)."""
    r = mesh_rows(planform, divisions)
    return sum(m0 + m1 for (_, m0), (_, m1) in zip(r[:-1], r[1:]))


def lattice_strips(planform: Planform, km: int) -> list[tuple[float, float, int]]:
    """Strips (y0, y1 [m], elements) of the general lattice (``aero.lattice.planform_lattice``).

    Elements are Δx = L/km long (L = ``Planform.element_scale``: c/km on the delta), counted back
    from the trailing edge at mid-strip; the one at the leading edge takes what is left, between
    Δx/2 and 3Δx/2 (the whole strip if shorter than Δx), so a strip has max(1, round(chord/Δx)) elements (the 45° delta: km strips, km - j elements).
    """
    b = planform.half_span
    d = planform.element_scale / km
    n = max(2, round(b / d))
    out = []
    for k in range(n):
        y0, y1 = b * k / n, b * (k + 1) / n
        v = planform.chord(0.5 * (y0 + y1)) / d
        out.append((y0, y1, max(1, math.floor(v + 0.5 + 1e-9))))
    return out


def lattice_vortices(planform: Planform, lattice: "Lattice") -> int:
    """Wing + wake vortices of the lattice on ``planform``."""
    strips = lattice_strips(planform, lattice.km)
    return sum(m for _, _, m in strips) + len(strips) * lattice.wake_rows
