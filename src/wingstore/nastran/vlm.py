"""A frequency-domain vortex-ring lattice on the CAERO1 boxes, and its generalised aerodynamic forces.

Why not the project's discrete-time lattice (:mod:`wingstore.aero.lattice`): its time step is the
time the flow takes over one element (Δt = Δx/U), so every element of every strip must have the same
streamwise length Δx, the wing and its wake lie in the plane z = 0 and the only image is the wall
y = 0. The deck's boxes have their own chords (the BAH wing's boxes run from 0.57 m at the root to
0.25 m at the tip, the tail's from 0.88 to 0.5 m) and the tail is 0.5 m below the wing. This lattice
is therefore written in the frequency domain, where the wake needs no common time step; its
mathematics is the same Biot-Savart law, in 3-D.

Elements (Katz & Plotkin, Low-Speed Aerodynamics, ch. 12-13): each box carries a vortex ring whose
leading segment lies on the box's quarter-chord line and whose trailing segment lies on the next
box's quarter-chord line (a quarter of the last box's chord behind the trailing edge); the
collocation point is at the box's three-quarter chord, mid-span. Behind each strip a wake of rings of
graded length (fine at the trailing edge) carries the trailing ring's strength delayed by the
convection time to its middle, Γ_w(ξ) = Γ_TE exp(-iω(ξ + Δx/2)/U) with ξ from the trailing ring's
trailing segment and Δx the last box's chord (:data:`TE_LAG`), out to ``wake_length``, closed by a
horseshoe to infinity. All in the
aerodynamic frame (x along the flow), each panel's wake in its own plane. SYMXZ = 1 adds the mirror
image about y = 0 with the circulation that gives the same lift (SYMXZ = -1: opposite lift).

Boundary condition: the induced normal velocity at a collocation point is ḣ + U ∂h/∂x, with h the
box's normal displacement and ∂h/∂x = -θ_y (its rotation about the panel's y axis).

Loads, two ways (:func:`gaf`). The doublet loads (default), as the doublet-lattice method: the unknown of
box i is an oscillating horseshoe, its bound segment on the quarter-chord line (strength γ_i) with the
sheet it sheds, whose potential jump γ_i exp(-iω(x - x_i)/U) lies on each ring behind it in its strip
(taken at the ring's middle) and on the strip's wake (:meth:`RingLattice.aic_doublet`); Δp = ρ(U∂/∂x +
iω)Δφ vanishes on that sheet, so the load of box i is ρ U γ_i l_y on its quarter-chord line (l_y the
segment's spanwise length). The ring loads: the ring strengths Γ_j are the unknowns (:meth:`RingLattice.aic`)
and Δp A = ρ U (Γ_j - Γ_{j-1}) l_y + ρ iω Δφ A (Kutta-Joukowski on the ring's leading segment, applied at
the quarter chord; the unsteady term at the box centre, Δφ the jump averaged over the box). The two are
one matrix at k = 0; the ring loads converge more slowly with the chordwise boxes (docs/validation.md).
Generalised force matrix, per dynamic pressure q = ½ρU²: Q_ij(k) = Σ_boxes h_i F_j / q, with the
reduced frequency k = ω REFC / (2U). Incompressible: the Mach number does not enter.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from .modal import ImportedAircraft

__all__ = ["RingLattice", "ring_lattice", "wake_edges", "segment_velocity", "gaf", "TE_LAG"]


def segment_velocity(p: np.ndarray, a: np.ndarray, b: np.ndarray, core: float = 1e-9) -> np.ndarray:
    """Velocity at points ``p`` (..., 3) induced by unit-circulation segments a → b (..., 3); b = inf: none.

    Biot-Savart for a straight segment; zero on the segment's line (within ``core`` relative).
    """
    r1 = p - a
    r2 = p - b
    c = np.cross(r1, r2)
    c2 = np.sum(c * c, axis=-1)
    n1 = np.linalg.norm(r1, axis=-1)
    n2 = np.linalg.norm(r2, axis=-1)
    r0 = b - a
    L2 = np.sum(r0 * r0, axis=-1)
    with np.errstate(divide="ignore", invalid="ignore"):
        f = np.sum(r0 * (r1 / n1[..., None] - r2 / n2[..., None]), axis=-1) / (4 * np.pi * c2)
    f = np.where(c2 > (core ** 2) * np.maximum(L2, 1e-300) * np.maximum(n1 * n2, 1e-300), f, 0.0)
    return c * f[..., None]


def _semi_infinite(p: np.ndarray, a: np.ndarray, d: np.ndarray, core: float = 1e-9) -> np.ndarray:
    """Velocity of unit-circulation semi-infinite lines from a along unit d (the limit b → a + ∞ d)."""
    r1 = p - a
    c = np.cross(d, r1)
    c2 = np.sum(c * c, axis=-1)
    n1 = np.linalg.norm(r1, axis=-1)
    with np.errstate(divide="ignore", invalid="ignore"):
        f = (1.0 + np.sum(d * r1, axis=-1) / n1) / (4 * np.pi * c2)
    f = np.where(c2 > (core ** 2) * np.maximum(n1 * n1, 1e-300), f, 0.0)
    return c * f[..., None]


def _ring(p, q):
    """Velocity at points p (n, 1, 3) of unit rings with corners q (1, m, 4, 3), ordered so the ring lifts."""
    v = 0.0
    for k in range(4):
        v = v + segment_velocity(p, q[:, :, k], q[:, :, (k + 1) % 4])
    return v


@dataclasses.dataclass(frozen=True, eq=False)
class RingLattice:
    """The lattice in the aerodynamic frame: the k-independent influence parts and the box data."""

    refc: float
    symxz: int
    colloc: np.ndarray      #: (n, 3) collocation points
    normal: np.ndarray      #: (n, 3) box normals
    ey: np.ndarray          #: (n, 3) panel in-plane y axes
    quarter: np.ndarray     #: (n, 3) quarter-chord mid-span points (KJ force points)
    centre: np.ndarray      #: (n, 3) box centres (motion reference, unsteady-force points)
    ly: np.ndarray          #: (n,) spanwise length of each ring's leading segment
    area: np.ndarray        #: (n,) box areas
    upstream: np.ndarray    #: (n,) index of the box ahead in the strip (-1 at the leading edge)
    A_bound: np.ndarray     #: (n, n) normal velocity at collocation points per unit ring strength
    W_wake: np.ndarray      #: (n, n_strips, n_w) wake-ring influences
    W_tail: np.ndarray      #: (n, n_strips) closing horseshoes
    xi: np.ndarray          #: (n_w,) wake-ring mid distances [m]
    xi_end: float
    te_box: np.ndarray      #: (n_strips,) trailing box of each strip
    te_lag: np.ndarray      #: (n_strips,) extra convection distance of the shed vorticity [m]
    strip: np.ndarray       #: (n,) strip of each box
    x_ring: np.ndarray      #: (n,) streamwise position of each ring's middle [m]
    x_wake: np.ndarray      #: (n_strips,) streamwise position of each strip's wake start [m]

    def _wake(self, w: float) -> np.ndarray:
        """Normal velocity at the collocation points of each strip's wake, per unit strength at its start
        (n, n_strips)."""
        ph = np.exp(-1j * w * self.xi)
        n, m, nw = self.W_wake.shape
        W = self.W_wake.reshape(n * m, nw)  # two real matrix-vector products (a real @ complex product is slow)
        return (W @ ph.real + 1j * (W @ ph.imag)).reshape(n, m) + self.W_tail * np.exp(-1j * w * self.xi_end)

    def aic(self, k: float) -> np.ndarray:
        """Normal-velocity influence matrix at reduced frequency k of the ring strengths (complex, (n, n))."""
        w = 2.0 * k / self.refc
        A = self.A_bound.astype(complex)
        A[:, self.te_box] += self._wake(w) * np.exp(-1j * w * self.te_lag)[None, :]
        return A

    def aic_doublet(self, k: float) -> np.ndarray:
        """Normal-velocity influence matrix at reduced frequency k of the boxes' oscillating horseshoes (complex,
        (n, n)): column i is the bound segment of box i with the sheet it sheds, the potential jump
        exp(-iω(x - x_i)/U) on every ring behind it in its strip and on the strip's wake (module docstring)."""
        w = 2.0 * k / self.refc
        xq = self.quarter[:, 0]
        # column i: Σ_{j >= i in i's strip} A_bound[:, j] exp(-iω(x_j - x_i)/U); a strip's boxes are consecutive,
        # so a running sum from the last box back, less the sum beyond the strip's trailing box
        B = self.A_bound * np.exp(-1j * w * self.x_ring)[None, :]
        C = np.zeros((B.shape[0], B.shape[1] + 1), complex)
        C[:, :-1] = np.cumsum(B[:, ::-1], axis=1)[:, ::-1]
        A = (C[:, :-1] - C[:, self.te_box[self.strip] + 1]) * np.exp(1j * w * xq)[None, :]
        A += self._wake(w)[:, self.strip] * np.exp(-1j * w * (self.x_wake[self.strip] - xq))[None, :]
        return A


def wake_edges(first: float, step: float, length: float, growth: float = 1.15) -> np.ndarray:
    """Wake-ring edges behind the trailing ring [m]: from ``first`` growing by ``growth`` up to ``step``, out to
    ``length`` (the near wake is graded: piecewise-constant rings misplace the shed vorticity by half a ring)."""
    edges, x, h = [0.0], 0.0, first
    while x < length:
        x += h
        edges.append(x)
        h = min(h * growth, step)
    return np.array(edges)


#: Delay of the shed vorticity beyond its distance from the trailing ring's trailing segment, in last-box chords.
#: The project's discrete-time lattice (wingstore.aero.lattice, eq 24) puts a wake vortex at TE + (r + 1/4)Δx
#: with the bound-circulation change of the half step r + 1/2: its delay exceeds its distance from the trailing
#: edge by Δx/4, i.e. from the trailing segment (at TE + Δx/4) by Δx/2. The harmonic wake takes the same delay;
#: without it the 2-D plunge lift is 10 % off Theodorsen at k = 0.2 with 8 boxes a chord (3 % with it).
TE_LAG = 0.5


def ring_lattice(ac: ImportedAircraft, wake_first: float | None = None, wake_step: float | None = None,
                 wake_length: float | None = None) -> RingLattice:
    """Build the lattice on every panel of an imported aircraft (in its aerodynamic frame).

    The wake rings start at ``wake_first`` (default REFC/200) and grow by 15 % a ring to ``wake_step``
    (default REFC/8), out to ``wake_length`` (default 25 REFC), then a horseshoe to infinity. On the BAH
    model the flutter speed moves 0.01 % when the first two are halved and 0.02 % when the wake is twice as
    long (docs/validation.md).
    """
    A = ac.aero_axes
    o = ac.aero_origin
    to_a = lambda x: (x - o) @ A  # noqa: E731
    edges = wake_edges(wake_first or ac.refc / 200.0, wake_step or ac.refc / 8.0,
                       wake_length or 25.0 * ac.refc)
    n_w = len(edges) - 1
    ex = np.array([1.0, 0.0, 0.0])
    rings, colloc, quarter, centre, normal, eys, ly, area, upstream, te_box, wake_q, tail_q, te_lag = (
        [] for _ in range(13))
    strip, x_ring, x_wake = [], [], []
    start = 0
    for e, ns, nc in zip(ac.panel_id, ac.panel_nspan, ac.panel_nchord):
        sel = np.flatnonzero(ac.box_panel == e)
        cor = to_a(ac.box_corners[sel]).reshape(ns, nc, 4, 3)  # il, it, ot, ol
        n = ac.box_normal[sel[0]] @ A
        for s in range(ns):
            for c in range(nc):
                il, it, ot, ol = cor[s, c]
                ch_i, ch_o = it - il, ot - ol
                qi, qo = il + 0.25 * ch_i, ol + 0.25 * ch_o
                if c + 1 < nc:
                    nil, nit, not_, nol = cor[s, c + 1]
                    ti, to = nil + 0.25 * (nit - nil), nol + 0.25 * (not_ - nol)
                else:
                    ti, to = it + 0.25 * ch_i, ot + 0.25 * ch_o
                rings.append([qi, qo, to, ti])
                colloc.append(0.5 * (il + 0.75 * ch_i + ol + 0.75 * ch_o))
                quarter.append(0.5 * (qi + qo))
                centre.append(0.25 * (il + it + ot + ol))
                normal.append(n)
                eys.append(np.cross(n, ex))
                ly.append(float((qo - qi) @ np.cross(n, ex)))
                d1, d2 = ot - il, ol - it
                area.append(0.5 * float(np.linalg.norm(np.cross(d1, d2))))
                upstream.append(start + s * nc + c - 1 if c > 0 else -1)
                strip.append(len(te_box))
                x_ring.append(0.25 * float(qi[0] + qo[0] + to[0] + ti[0]))
            x_wake.append(0.5 * float(ti[0] + to[0]))
            te_box.append(start + s * nc + nc - 1)
            last = cor[s, -1]
            c_last = 0.5 * float(np.linalg.norm(last[1] - last[0]) + np.linalg.norm(last[2] - last[3]))
            te_lag.append(TE_LAG * c_last)
            ti, to = rings[-1][3], rings[-1][2]
            steps = edges
            wake_q.append([[ti + a * ex, to + a * ex, to + b * ex, ti + b * ex] for a, b in zip(steps[:-1], steps[1:])])
            tail_q.append((ti + steps[-1] * ex, to + steps[-1] * ex))
        start += ns * nc
    rings = np.array(rings)
    colloc, normal = np.array(colloc), np.array(normal)
    P = colloc[:, None, :]

    def influence(q):
        v = _ring(P, q[None])
        if ac.symxz != 0:
            m = q * np.array([1.0, -1.0, 1.0])
            v = v - ac.symxz * _ring(P, m[None])
        return np.einsum("nmk,nk->nm", v, normal)

    A_bound = influence(rings)
    wq = np.array(wake_q)  # (n_strips, n_w, 4, 3)
    W = influence(wq.reshape(-1, 4, 3)).reshape(len(colloc), len(te_box), n_w)
    tq = np.array(tail_q)  # (n_strips, 2, 3): the horseshoe's bound segment and legs to +x infinity
    def horseshoe(a, b, sign):
        v = segment_velocity(P, a[None], b[None]) + _semi_infinite(P, b[None], ex) - _semi_infinite(P, a[None], ex)
        return sign * v
    v = horseshoe(tq[:, 0], tq[:, 1], 1.0)
    if ac.symxz != 0:
        mirror = np.array([1.0, -1.0, 1.0])
        v = v - ac.symxz * horseshoe(tq[:, 0] * mirror, tq[:, 1] * mirror, 1.0)
    W_tail = np.einsum("nmk,nk->nm", v, normal)
    return RingLattice(refc=ac.refc, symxz=ac.symxz, colloc=colloc, normal=normal, ey=np.array(eys),
                       quarter=np.array(quarter), centre=np.array(centre), ly=np.array(ly), area=np.array(area),
                       upstream=np.array(upstream), A_bound=A_bound, W_wake=W, W_tail=W_tail,
                       xi=0.5 * (edges[:-1] + edges[1:]), xi_end=float(edges[-1]), te_box=np.array(te_box),
                       te_lag=np.array(te_lag), strip=np.array(strip), x_ring=np.array(x_ring),
                       x_wake=np.array(x_wake))


def _box_modes(ac: ImportedAircraft, lat: RingLattice):
    """Normal displacement h at the box centres and slope ∂h/∂x = -θ_y, per mode: (n_boxes, n_modes) each."""
    A = ac.aero_axes
    t = ac.box_motion[:, :, :3] @ A        # aero frame
    r = ac.box_motion[:, :, 3:] @ A
    h = np.einsum("mbk,bk->bm", t, lat.normal)
    slope = -np.einsum("mbk,bk->bm", r, lat.ey)
    return h, slope


def gaf(ac: ImportedAircraft, lat: RingLattice, k: float, *, load: str = "doublet") -> np.ndarray:
    """Generalised aerodynamic force matrix Q(k) per dynamic pressure (n_modes, n_modes) [m² per modal unit²].

    ``load="doublet"`` (default): the unknowns are the boxes' oscillating horseshoes, the load of box i is
    ρU γ_i l_y on its quarter-chord line, as in the doublet-lattice method (module docstring). ``load="ring"``:
    the unknowns are the ring strengths, with the ring loads ρU(Γ_j − Γ_{j−1}) l_y + ρ iω Δφ A (kept for the
    comparison in docs/validation.md; it converges more slowly with the chordwise boxes).
    """
    if load not in ("doublet", "ring"):
        raise ValueError(f"load: {load!r} is not 'doublet' or 'ring'")
    h, s = _box_modes(ac, lat)
    w = 2.0 * k / lat.refc
    x = np.array([1.0, 0.0, 0.0])  # the flow direction in the aerodynamic frame
    d_cp = (lat.colloc - lat.centre) @ x
    d_qc = (lat.quarter - lat.centre) @ x
    rhs = 1j * w * (h + d_cp[:, None] * s) + s        # ḣ/U + ∂h/∂x at the collocation points
    h_qc = h + d_qc[:, None] * s
    if load == "doublet":
        g = np.linalg.solve(lat.aic_doublet(k), rhs)  # γ/U [m]
        return h_qc.T @ (2.0 * g * lat.ly[:, None])
    g = np.linalg.solve(lat.aic(k), rhs)              # Γ/U [m]
    up = np.where(lat.upstream >= 0, lat.upstream, 0)
    g_up = np.where((lat.upstream >= 0)[:, None], g[up], 0.0)
    f_kj = 2.0 * (g - g_up) * lat.ly[:, None]         # force / q at the quarter chord
    # the potential jump over the box: the previous ring's strength on its first quarter, its own on the rest
    f_un = 2.0 * 1j * w * (0.75 * g + 0.25 * g_up) * lat.area[:, None]  # force / q at the centre
    return h_qc.T @ f_kj + h.T @ f_un
