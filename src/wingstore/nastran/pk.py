"""PK flutter on an imported aircraft with the ring lattice's generalised forces (as Nastran's PK method).

At each velocity V and for each root, the modal equations

    [M p² - q (REFC/(2Vk)) Q_I(k) p + K - q Q_R(k)] u = 0,     q = ½ρV²,  k = Im(p) REFC/(2V),

are solved for p with Q = Q_R + iQ_I taken at the root's own reduced frequency, iterating k to
agreement (the MSC Aeroelastic Analysis User's Guide's PK method); M = diag(generalised masses),
K = diag(generalised mass ω²), no structural damping unless the modal file holds it. Nastran's damping
g = 2 Re(p)/Im(p) (twice the damping ratio) and frequency Im(p)/2π are reported. Roots are followed
from the natural modes at the first velocity, each to the root at the next velocity whose shape correlates
best with its own (the modal assurance criterion, :func:`mac`), so that they keep their identity where
frequencies cross.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from .modal import ImportedAircraft
from .vlm import RingLattice, gaf

__all__ = ["PKResult", "gaf_table", "pk_sweep", "pk_matrices", "mac", "flutter_crossings", "deck_flutter"]


@dataclasses.dataclass(frozen=True, eq=False)
class PKResult:
    """V-g / V-f data of one density: velocity (n_V,) [m/s]; damping g, frequency [Hz], reduced frequency
    k = ω REFC/(2V) and the root p = (g/2 + i) ω [1/s]: (n_V, n_roots), root r followed from mode r."""

    velocity: np.ndarray
    damping: np.ndarray
    frequency: np.ndarray
    kfreq: np.ndarray
    density: float
    eigenvalue: np.ndarray | None = None
    vector: np.ndarray | None = None  #: (n_V, n_roots, n_modes) complex: each root's shape (modal coordinates)

    def summary(self, *, mach: float = 0.0, density_ratio: float | None = None, rhoref: float | None = None,
                modes=None, subcase: int = 1, title: str = "wingstore") -> str:
        """The sweep as Nastran prints it: one FLUTTER SUMMARY page per root (:func:`.vg.flutter_summary`)."""
        from .vg import flutter_summary

        return flutter_summary(self, mach=mach, density_ratio=density_ratio, rhoref=rhoref, modes=modes,
                               subcase=subcase, title=title)

    def plot(self, ax=None, *, reference=None, roots=None):
        """V-g and V-f curves (two axes), with Nastran's FLUTTER SUMMARY points beside them (:func:`.vg.plot_vg`)."""
        from .vg import plot_vg

        return plot_vg(self, ax=ax, reference=reference, roots=roots)


def gaf_table(ac: ImportedAircraft, lat: RingLattice, k_grid=None, *, load: str = "doublet"):
    """Q(k) on a grid of reduced frequencies, interpolated by a cubic spline in k (as Nastran interpolates
    between its MKAERO reduced frequencies); returns a function k -> Q (n_modes, n_modes) complex. ``load``:
    the boxes' loads (:func:`.vlm.gaf`)."""
    from scipy.interpolate import CubicSpline

    if k_grid is None:
        k_grid = np.concatenate([[0.0], np.geomspace(2e-3, 20.0, 40)])
    k_grid = np.asarray(k_grid, dtype=float)
    from ..threads import one_blas_thread

    with one_blas_thread():  # small matrices: threads only contend (41 k: 1.1 s, with two threads 3.5-12 s, loaded)
        Qs = np.array([gaf(ac, lat, float(k), load=load) for k in k_grid])
    re, im = CubicSpline(k_grid, Qs.real, axis=0), CubicSpline(k_grid, Qs.imag, axis=0)
    kmax = float(k_grid[-1])

    def Q(k):
        if k > kmax:
            raise ValueError(f"k: {k:.3g} beyond the GAF table (k <= {kmax:g}); widen k_grid")
        return re(k) + 1j * im(k)

    return Q


def pk_sweep(ac: ImportedAircraft, lat: RingLattice, velocities, density: float, *, k_min: float = 1e-4,
             tol: float = 1e-7, max_iter: int = 60, k_grid=None) -> PKResult:
    """Follow every structural root over ``velocities`` [m/s] at air density ``density`` [kg/m³].

    The generalised forces come from :func:`gaf_table` on ``k_grid`` (default 41 reduced frequencies
    from 0 to 20, geometric above 0.002); the structure is the file's: diagonal generalised masses,
    stiffnesses m ω² and modal damping 2ζmω.
    """
    om = 2 * np.pi * ac.frequency_hz
    M = np.diag(ac.generalized_mass)
    K = np.diag(ac.generalized_mass * om ** 2)
    C = np.diag(2 * ac.modal_damping * ac.generalized_mass * om)
    return pk_matrices(M, K, C, gaf_table(ac, lat, k_grid), lat.refc, velocities, density, k_min=k_min, tol=tol,
                       max_iter=max_iter)


def mac(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Modal assurance criterion |aᴴb|² / (aᴴa · bᴴb) of vector ``a`` (n,) against each column of ``b`` (n, m)."""
    a = np.asarray(a, dtype=complex)
    b = np.asarray(b, dtype=complex)
    num = np.abs(a.conj() @ b) ** 2
    den = np.real(a.conj() @ a) * np.real(np.sum(b.conj() * b, axis=0))
    return num / np.maximum(den, 1e-300)


#: Two candidate roots whose correlation (MAC) with a root's shape at the previous velocity differ by less than
#: this are told apart by their distance from its eigenvalue there instead (a repeated or nearly repeated root).
MAC_TIE = 0.02


def pk_matrices(M, K, C, Q, refc: float, velocities, density: float, *, k_min: float = 1e-4, tol: float = 1e-7,
                max_iter: int = 60) -> PKResult:
    """The PK method (module docstring) for any structure: mass ``M``, stiffness ``K``, damping ``C`` (n, n) and
    ``Q(k)`` the generalised aerodynamic forces per dynamic pressure in the same coordinates; roots followed from
    the structure's own at the first velocity.

    Root tracking: each root is followed from one velocity to the next by its shape, the root whose
    eigenvector correlates best (largest :func:`mac`) with its eigenvector at the previous velocity; where
    two candidates correlate equally well (within :data:`MAC_TIE`) the one nearer its previous eigenvalue.
    Ordering by frequency, or taking the nearest eigenvalue, swaps roots where frequencies cross. Two roots
    that converge on one eigenvalue are separated: the one that correlates less with it takes the best
    of the others. The shapes (displacement part of the eigenvectors) are returned in ``PKResult.vector``.
    """
    v = np.asarray(velocities, dtype=float)
    M, K, C = (np.asarray(a, dtype=float) for a in (M, K, C))
    n = M.shape[0]
    Minv = np.linalg.inv(M)

    def roots(V, k):
        q = 0.5 * density * V * V
        Qk = Q(k)
        B = C - q * refc / (2 * V * k) * Qk.imag
        Kq = K - q * Qk.real
        S = np.block([[np.zeros((n, n)), np.eye(n)], [-Minv @ Kq, -Minv @ B]])
        lam, X = np.linalg.eig(S)
        up = lam.imag >= -1e-12
        return lam[up], X[:n, up]

    def pick(lam, U, p_ref, u_ref, banned):
        m = mac(u_ref, U)
        for p_b, u_b in banned:  # an eigenvalue another root holds
            m = np.where((np.abs(lam - p_b) <= 1e-6 * (abs(p_b) + 1.0)) & (mac(u_b, U) > 0.9), -1.0, m)
        near = m >= m.max() - MAC_TIE
        j = np.flatnonzero(near)[np.argmin(np.abs(lam[near] - p_ref))]
        return lam[j], U[:, j]

    def follow(V, p_ref, u_ref, banned=()):
        k = max(abs(p_ref.imag) * refc / (2 * V), k_min)
        p, u = p_ref, u_ref
        for _ in range(max_iter):
            p, u = pick(*roots(V, k), p_ref, u_ref, banned)
            k_new = max(abs(p.imag) * refc / (2 * V), k_min)
            done = abs(k_new - k) <= tol * max(k, 1e-3)
            k = k_new
            if done:
                break
        return p, u, (k if abs(p.imag) > 0 else 0.0)

    lam0, X0 = np.linalg.eig(Minv @ K)
    order = np.argsort(lam0.real)
    om = np.sqrt(np.maximum(lam0.real[order], 0.0))
    prev = 1j * np.maximum(om, 1e-6)
    prev_u = X0[:, order].astype(complex)
    g_out = np.zeros((len(v), n))
    f_out = np.zeros((len(v), n))
    k_out = np.zeros((len(v), n))
    p_out = np.zeros((len(v), n), complex)
    u_out = np.zeros((len(v), n, n), complex)
    for iv, V in enumerate(v):
        cur = np.empty(n, complex)
        cur_u = np.empty((n, n), complex)
        for r in range(n):
            cur[r], cur_u[:, r], k_out[iv, r] = follow(V, prev[r], prev_u[:, r])
        for _ in range(n):  # two roots on one eigenvalue: the worse-correlated one moves to another
            same = [(a, b) for a in range(n) for b in range(a + 1, n)
                    if abs(cur[a] - cur[b]) <= 1e-6 * (abs(cur[a]) + 1.0)
                    and mac(cur_u[:, a], cur_u[:, b, None])[0] > 0.9]
            if not same:
                break
            a, b = same[0]
            worse = a if mac(prev_u[:, a], cur_u[:, a, None])[0] < mac(prev_u[:, b], cur_u[:, b, None])[0] else b
            held = [(cur[r], cur_u[:, r]) for r in range(n) if r != worse]
            cur[worse], cur_u[:, worse], k_out[iv, worse] = follow(V, prev[worse], prev_u[:, worse], held)
        prev, prev_u = cur, cur_u
        p_out[iv] = cur.real + 1j * np.abs(cur.imag)
        u_out[iv] = cur_u.T
        f_out[iv] = np.abs(cur.imag) / (2 * np.pi)
        with np.errstate(divide="ignore", invalid="ignore"):
            g_out[iv] = np.where(np.abs(cur.imag) > 1e-9, 2 * cur.real / np.abs(cur.imag), 0.0)
    return PKResult(velocity=v, damping=g_out, frequency=f_out, kfreq=k_out, density=density, eigenvalue=p_out,
                    vector=u_out)


def flutter_crossings(res: PKResult, g_clear: float = 1e-3) -> list[tuple[float, float, int]]:
    """(velocity, frequency, root) where a root's damping rises through zero from below -g_clear, by velocity
    (:func:`.vg.vg_crossings` on each root)."""
    from .vg import vg_crossings

    out = [(v, f, r) for r in range(res.damping.shape[1])
           for v, f in vg_crossings(res.velocity, res.damping[:, r], res.frequency[:, r], g_clear=g_clear)]
    return sorted(out)


def deck_flutter(ac: ImportedAircraft, sid: int, lat: RingLattice | None = None, *, velocity_range=None,
                 k_grid=None) -> dict:
    """Run a FLUTTER card of the deck (PK): every density ratio (times RHOREF) over its velocities.

    Nastran's PK points need not be matched: the lattice is incompressible, so the card's Mach numbers are not
    used (the result says so); a negative FLFACT velocity (Nastran's request to print eigenvectors) counts as its
    magnitude. ``velocity_range`` (lo, hi) [m/s] keeps the card's velocities inside it; ``k_grid`` is
    :func:`gaf_table`'s. Returns ``{"densities": [...], "density_ratios": [...], "mach": [...], "results":
    [PKResult ...], "crossings": [...], "note": str}``.
    """
    import json

    from .bdf import NastranError
    from .vlm import ring_lattice

    cards = json.loads(ac.attrs.get("flutter_cards_json", "{}"))
    if str(sid) not in cards:
        raise NastranError(f"{ac.attrs.get('source_deck', 'deck')}: FLUTTER {sid} is not in the deck "
                           f"(FLUTTER cards: {sorted(int(k) for k in cards)})")
    card = cards[str(sid)]
    if card["method"] not in ("PK", "PKNL"):
        raise NastranError(f"FLUTTER {sid}: METHOD {card['method']}: only PK (and PKNL) points are run")
    lat = lat or ring_lattice(ac)
    v = np.unique(np.abs(np.array(card["velocity"], dtype=float)))
    if velocity_range is not None:
        v = v[(v >= velocity_range[0]) & (v <= velocity_range[1])]
        if len(v) == 0:
            raise NastranError(f"FLUTTER {sid}: no velocity of the card lies in {tuple(velocity_range)} m/s")
    out = {"densities": [], "density_ratios": [], "mach": list(card["mach"]), "results": [], "crossings": []}
    for ratio in card["density_ratio"]:
        rho = float(ratio) * ac.rhoref
        res = pk_sweep(ac, lat, v, rho, k_grid=k_grid)
        out["densities"].append(rho)
        out["density_ratios"].append(float(ratio))
        out["results"].append(res)
        out["crossings"].append(flutter_crossings(res))
    out["note"] = (f"Mach numbers {card['mach']} of FLUTTER {sid} not matched: the vortex lattice is incompressible "
                   "(velocities run as given)")
    return out
