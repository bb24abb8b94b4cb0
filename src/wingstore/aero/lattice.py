"""Discrete-time vortex lattice of the wing and its wake (eqs 23–26, Hall's method).

Elements and vortices
    The wing is cut into spanwise strips of width Δy and chordwise elements of
    length Δx = c/km.  Each element carries a horseshoe vortex: a spanwise bound
    segment at the element's quarter-chord and two trailing legs to x = +∞ in the
    plane z = 0.  The collocation point is at the three-quarter-chord, mid-strip.
    Each strip's wake holds ``wake_rows`` elements of the same length behind its
    trailing edge.  Superposed horseshoes are the paper's point-vortex
    description: with α = 1 the wake conserves the strip circulation and the
    trailing legs beyond the last element cancel; with α < 1 the starting vortex
    fades and the steady solution tends to the steady horseshoe lattice.
    The tunnel wall y = 0 is a symmetry plane: every horseshoe has its mirror image.

Delta-wing diagonal
    The 45° leading edge cuts the first element of every strip in half.  That
    element is given its true (half-square) area and true local chord Δx/2 at
    mid-strip: its vortex and collocation point sit at the local quarter- and
    three-quarter-chord, so the lattice covers the true planform (area c²/2).

Any other planform (``planform_lattice``)
    The same construction: strips of width ≈ Δx at their mid-span chord, elements
    Δx long from the trailing edge forward, the leading one between Δx/2 and
    3Δx/2.  Bound vortices stay spanwise (a swept edge is a staircase of strips,
    as the delta's is), converging to the swept sheet as the strips narrow.

Nondimensional form (eq 24)
    With Γ = U Δx γ̂ and w = U ŵ the equations A γ̂ⁿ⁺¹ + B γ̂ⁿ = ŵⁿ⁺¹ do not depend
    on U when Δt = Δx/U.  Rows of the wing: ŵ = Σ K̂ γ̂ (eq 23).  Rows of the wake,
    per strip: Kelvin sheds the change of the strip's bound circulation into the
    first element; elements move one row per step; the last one relaxes as
    Γ_N^{t+1} = Γ_{N-1}^t + α Γ_N^t.

Loads (eqs 25–26)
    ΔP_j Δx Δy = ρ U Γ_j^{t+½} Δy + ρ A_j (G_j^{t+1} - G_j^t)/Δt with G_j the strip's
    bound circulation up to element j.  In nondimensional strengths that is
    F_j = ρ U² [Δx Δy ½(γ̂ⁿ⁺¹ + γ̂ⁿ)_j + A_j (Ĝⁿ⁺¹ - Ĝⁿ)_j].  Eq 26 leaves "the jth
    point" open: ``pressure_point="split"`` (default) applies the Kutta–Joukowski
    part at the bound vortex (where the lumped-vortex model puts it, which makes
    the steady flat-plate moment exact) and the apparent-mass part at the element
    centre; ``"vortex"`` and ``"centre"`` put both at one point.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from ..config import Lattice, Planform, lattice_strips

__all__ = ["LatticeGeometry", "VortexLattice", "vortex_lattice", "planform_lattice", "delta_lattice",
           "rectangular_lattice", "horseshoe_kernel"]


@dataclass(frozen=True, kw_only=True, eq=False)
class LatticeGeometry:
    """Element positions [m]; wing elements first, strip by strip, root to tip."""

    dx: float  #: Δx, element length (and the distance a wake vortex moves per step) [m]
    strip_y: np.ndarray  #: (n_strips, 2) spanwise edges of each strip
    strip_te: np.ndarray  #: (n_strips,) trailing-edge x of each strip
    strip: np.ndarray  #: (n_wing,) strip index of each wing element
    x_vortex: np.ndarray  #: (n_wing,)
    x_colloc: np.ndarray  #: (n_wing,)
    x_centre: np.ndarray  #: (n_wing,)
    area: np.ndarray  #: (n_wing,) true element areas [m²]
    wake_rows: int
    alpha: float

    @property
    def n_wing(self) -> int:
        """Number of bound (wing) vortices."""
        return self.strip.size

    @property
    def n_strips(self) -> int:
        """Number of chordwise strips of the lattice."""
        return self.strip_y.shape[0]

    @property
    def n_wake(self) -> int:
        """Number of wake vortices (strips x wake rows)."""
        return self.n_strips * self.wake_rows

    @property
    def n_vortices(self) -> int:
        """Wing and wake vortices together: the size of the lattice's state."""
        return self.n_wing + self.n_wake

    @property
    def y_mid(self) -> np.ndarray:
        """Mid-strip y of each wing element."""
        return self.strip_y[self.strip].mean(axis=1)

    @property
    def width(self) -> np.ndarray:
        """Δy of each wing element."""
        sy = self.strip_y[self.strip]
        return sy[:, 1] - sy[:, 0]

    def wake_index(self, strip: int, row: int) -> int:
        """Index in the vortex vector of wake element ``row`` of ``strip``."""
        return self.n_wing + strip * self.wake_rows + row

    def all_vortices(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """x, y1, y2 of every bound/shed segment (wing then wake)."""
        W = self.wake_rows
        xw = (self.strip_te[:, None] + self.dx * (np.arange(W)[None, :] + 0.25)).ravel()
        yw = np.repeat(self.strip_y, W, axis=0)
        sy = self.strip_y[self.strip]
        x = np.concatenate([self.x_vortex, xw])
        return x, np.concatenate([sy[:, 0], yw[:, 0]]), np.concatenate([sy[:, 1], yw[:, 1]])

    @property
    def points_vortex(self) -> np.ndarray:
        """(2, n_wing) x, y of the bound vortices [m]."""
        return np.vstack([self.x_vortex, self.y_mid])

    @property
    def points_colloc(self) -> np.ndarray:
        """(2, n_wing) x, y of the collocation points [m]."""
        return np.vstack([self.x_colloc, self.y_mid])

    @property
    def points_centre(self) -> np.ndarray:
        """(2, n_wing) x, y of the element centres [m]."""
        return np.vstack([self.x_centre, self.y_mid])


def _freeze(*arrays):
    for a in arrays:
        a.setflags(write=False)


def delta_lattice(planform: Planform, lattice: Lattice) -> LatticeGeometry:
    """The paper's lattice on the 45° delta: km(km+1)/2 wing elements."""
    km = lattice.km
    c = planform.root_chord
    d = c / km
    strip, xv, xc, xm, area = [], [], [], [], []
    for j in range(km):
        for i in range(j, km):
            if i == j:  # half element under the leading edge: local chord d/2 at mid-strip
                x0, ch, a = (j + 0.5) * d, 0.5 * d, 0.5 * d * d
            else:
                x0, ch, a = i * d, d, d * d
            strip.append(j)
            xv.append(x0 + 0.25 * ch)
            xc.append(x0 + 0.75 * ch)
            xm.append(x0 + 0.5 * ch)
            area.append(a)
    sy = np.column_stack([np.arange(km) * d, (np.arange(km) + 1) * d])
    arrays = [np.array(strip), np.array(xv), np.array(xc), np.array(xm), np.array(area), sy, np.full(km, c)]
    return _geometry(d, arrays, lattice)


def _geometry(d: float, arrays: list, lattice: Lattice) -> LatticeGeometry:
    """The (frozen) geometry from [strip, x_vortex, x_colloc, x_centre, area, strip_y, strip_te]."""
    _freeze(*arrays)
    strip, xv, xc, xm, area, sy, te = arrays
    return LatticeGeometry(dx=d, strip_y=sy, strip_te=te, strip=strip, x_vortex=xv, x_colloc=xc, x_centre=xm,
                           area=area, wake_rows=lattice.wake_rows, alpha=lattice.alpha)


def planform_lattice(planform: Planform, lattice: Lattice, *, paper_delta: bool = True) -> LatticeGeometry:
    """The lattice on any planform of ``wingstore.config.Planform`` (the paper's on the 45° delta).

    Strips of width about Δx = L/km (``Planform.element_scale``; c/km on the delta) span the
    semi-span (``config.lattice_strips``); each strip is treated at its mid-span chord, from the
    leading edge x_le to the trailing edge x_te there (straight edges: the strip's true area is
    that chord times its width).
    Its elements are Δx long, counted forward from the trailing edge; the leading one takes
    the rest of the chord, between Δx/2 and 3Δx/2 (the paper's half element on the delta).
    Every element carries its vortex and collocation point at its own quarter- and
    three-quarter chord; the wake behind each strip's trailing edge is ``wake_rows`` × Δx.
    On the paper's delta this is :func:`delta_lattice` to round-off; ``paper_delta=False``
    builds it by the general construction anyway (for the test that says so).
    """
    if paper_delta and planform.is_paper_delta:
        return delta_lattice(planform, lattice)
    d = planform.element_scale / lattice.km
    strips = lattice_strips(planform, lattice.km)
    strip, x0s, chs = [], [], []
    te = np.empty(len(strips))
    for s_, (y0, y1, m) in enumerate(strips):
        ym = 0.5 * (y0 + y1)
        xle, xte = planform.leading_edge(ym), planform.trailing_edge(ym)
        te[s_] = xte
        fronts = np.concatenate([[xle], xte - d * np.arange(m - 1, 0, -1)])  # the leading one takes the rest
        lengths = np.diff(np.concatenate([fronts, [xte]]))
        strip += [s_] * m
        x0s.append(fronts)
        chs.append(lengths)
    x0, ch = np.concatenate(x0s), np.concatenate(chs)
    strip = np.array(strip)
    sy = np.array([[y0, y1] for y0, y1, _ in strips])
    width = (sy[:, 1] - sy[:, 0])[strip]
    arrays = [strip, x0 + 0.25 * ch, x0 + 0.75 * ch, x0 + 0.5 * ch, ch * width, sy, te]
    return _geometry(d, arrays, lattice)


def rectangular_lattice(
    chord: float, semi_span: float, km: int, n_strips: int, wake_rows: int, alpha: float = 1.0
) -> LatticeGeometry:
    """A rectangular wing on the wall (for the 2-D limit checks)."""
    d = chord / km
    sy = np.linspace(0.0, semi_span, n_strips + 1)
    sy = np.column_stack([sy[:-1], sy[1:]])
    strip = np.repeat(np.arange(n_strips), km)
    x0 = np.tile(np.arange(km) * d, n_strips)
    width = (sy[:, 1] - sy[:, 0])[strip]
    arrays = [strip, x0 + 0.25 * d, x0 + 0.75 * d, x0 + 0.5 * d, width * d, sy, np.full(n_strips, chord)]
    _freeze(*arrays)
    return LatticeGeometry(
        dx=d,
        strip_y=arrays[5],
        strip_te=arrays[6],
        strip=arrays[0],
        x_vortex=arrays[1],
        x_colloc=arrays[2],
        x_centre=arrays[3],
        area=arrays[4],
        wake_rows=wake_rows,
        alpha=alpha,
    )


def horseshoe_kernel(xp, yp, x0, ya, yb) -> np.ndarray:
    """Upward velocity at points (xp, yp) per unit circulation of planar horseshoes.

    Bound segment from (x0, ya) to (x0, yb), ya < yb, trailing legs to x = +∞;
    positive circulation is lifting (downwash behind).  Broadcasting inputs;
    result has units 1/m.
    """
    dx = xp - x0
    da = yp - ya
    db = yp - yb
    ra = np.hypot(dx, da)
    rb = np.hypot(dx, db)
    bound = -(da / ra - db / rb) / dx
    legs = (1.0 + dx / rb) / db - (1.0 + dx / ra) / da
    return (bound + legs) / (4.0 * np.pi)


@dataclass(frozen=True, kw_only=True, eq=False)
class VortexLattice:
    """The U-independent matrices of eq 24 and the load operators of eqs 25–26."""

    geometry: LatticeGeometry
    A: np.ndarray  #: (n_v, n_v)
    B: np.ndarray  #: (n_v, n_v)

    @property
    def n(self) -> int:
        """Number of vortices (the size of A, B and E)."""
        return self.A.shape[0]

    @cached_property
    def strip_cumsum(self) -> np.ndarray:
        """S with Ĝ = S γ̂_wing: bound circulation from the leading edge to each element."""
        g = self.geometry
        n = g.n_wing
        S = np.zeros((n, n))
        for s in range(g.n_strips):
            idx = np.flatnonzero(g.strip == s)
            S[np.ix_(idx, idx)] = np.tril(np.ones((idx.size, idx.size)))
        return S

    @cached_property
    def static_inverse(self) -> np.ndarray:
        """(A + B)⁻¹ restricted to wing collocation inputs: (n_v, n_wing)."""
        return np.linalg.solve(self.A + self.B, self.input_matrix)

    @cached_property
    def static_rate(self) -> np.ndarray:
        """H1 = (A+B)⁻¹ B (A+B)⁻¹ P: the first-order term of the transfer in u = 1 - z⁻¹
        about steady flow (see ``aero.rom``), (n_v, n_wing)."""
        return np.linalg.solve(self.A + self.B, self.B @ self.static_inverse)

    @cached_property
    def input_matrix(self) -> np.ndarray:
        """Places ŵ at collocation points into the n_v equations: (n_v, n_wing)."""
        P = np.zeros((self.n, self.geometry.n_wing))
        P[np.arange(self.geometry.n_wing), np.arange(self.geometry.n_wing)] = 1.0
        return P

    def load_matrices(self, at_vortex: np.ndarray, at_centre: np.ndarray, pressure_point: str = "split"):
        """Generalised-force operators: Q/(ρU²) = Fp γ̂ⁿ⁺¹ + Fm γ̂ⁿ (eq 26 with eq 25).

        Parameters
        ----------
        at_vortex, at_centre
            Shape functions at the bound vortices and element centres, (n_wing, N).
        pressure_point
            ``"split"``, ``"vortex"`` or ``"centre"`` (see the module docstring).

        Returns
        -------
        Fp, Fm : ndarray (N, n_v)
        """
        g = self.geometry
        if pressure_point == "vortex":
            at_centre = at_vortex
        elif pressure_point == "centre":
            at_vortex = at_centre
        kj = 0.5 * (g.dx * g.width)[:, None] * at_vortex  # (n_wing, N)
        am = (g.area[:, None] * at_centre).T @ self.strip_cumsum  # (N, n_wing)
        Fp = np.zeros((at_vortex.shape[1], self.n))
        Fm = np.zeros_like(Fp)
        Fp[:, : g.n_wing] = kj.T + am
        Fm[:, : g.n_wing] = kj.T - am
        return Fp, Fm

    def eigenvalues(self) -> np.ndarray:
        """Eigenvalues z of the free lattice, (z A + B) x = 0."""
        import scipy.linalg as sla

        return sla.eigvals(-self.B, self.A)

    def frequency_response(self, z: complex | np.ndarray, w_hat: np.ndarray) -> np.ndarray:
        """γ̂ for harmonic downwash ŵⁿ = w_hat zⁿ: (z A + B) γ̂ = z P w_hat."""
        z = np.atleast_1d(np.asarray(z, complex))
        out = np.empty((z.size, self.n) + w_hat.shape[1:], complex)
        rhs = self.input_matrix @ w_hat
        for i, zi in enumerate(z):
            out[i] = np.linalg.solve(zi * self.A + self.B, zi * rhs)
        return out


def vortex_lattice(geometry: LatticeGeometry) -> VortexLattice:
    """Assemble A and B of eq 24 (vectorised Biot–Savart with the wall image)."""
    g = geometry
    x, y1, y2 = g.all_vortices()
    xp, yp = g.x_colloc[:, None], g.y_mid[:, None]
    K = horseshoe_kernel(xp, yp, x[None, :], y1[None, :], y2[None, :])
    K += horseshoe_kernel(xp, yp, x[None, :], -y2[None, :], -y1[None, :])  # wall image
    n = g.n_vortices
    A = np.zeros((n, n))
    B = np.zeros((n, n))
    A[: g.n_wing] = K * g.dx  # nondimensional kernel K̂ = K Δx
    W = g.wake_rows
    for s in range(g.n_strips):
        bound = np.flatnonzero(g.strip == s)
        for r in range(W):
            i = g.wake_index(s, r)
            A[i, i] = 1.0
            if r == 0:
                A[i, bound] = 1.0
                B[i, bound] = -1.0
            else:
                B[i, i - 1] = -1.0
            if r == W - 1:
                B[i, i] -= g.alpha
    for a in (A, B):
        a.setflags(write=False)
    return VortexLattice(geometry=g, A=A, B=B)
