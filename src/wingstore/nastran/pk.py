"""PK flutter on an imported aircraft with the ring lattice's generalised forces (as Nastran's PK method).

At each velocity V and for each root, the modal equations

    [M p² - q (REFC/(2Vk)) Q_I(k) p + K - q Q_R(k)] u = 0,     q = ½ρV²,  k = Im(p) REFC/(2V),

are solved for p with Q = Q_R + iQ_I taken at the root's own reduced frequency, iterating k to
agreement (the MSC Aeroelastic Analysis User's Guide's PK method); M = diag(generalised masses),
K = diag(generalised mass ω²), no structural damping unless the modal file holds it. Nastran's damping
g = 2 Re(p)/Im(p) (twice the damping ratio) and frequency Im(p)/2π are reported. Roots are followed
from the natural frequencies at the first velocity, each to the nearest root at the next.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from .modal import ImportedAircraft
from .vlm import RingLattice, gaf

__all__ = ["PKResult", "gaf_table", "pk_sweep", "flutter_crossings", "deck_flutter"]


@dataclasses.dataclass(frozen=True, eq=False)
class PKResult:
    """V-g / V-f data: velocity (n_V,) [m/s]; damping g, frequency [Hz], kfreq: (n_V, n_roots)."""

    velocity: np.ndarray
    damping: np.ndarray
    frequency: np.ndarray
    kfreq: np.ndarray
    density: float


def gaf_table(ac: ImportedAircraft, lat: RingLattice, k_grid=None):
    """Q(k) on a grid of reduced frequencies, interpolated by a cubic spline in k (as Nastran interpolates
    between its MKAERO reduced frequencies); returns a function k -> Q (n_modes, n_modes) complex."""
    from scipy.interpolate import CubicSpline

    if k_grid is None:
        k_grid = np.concatenate([[0.0], np.geomspace(2e-3, 20.0, 40)])
    k_grid = np.asarray(k_grid, dtype=float)
    Qs = np.array([gaf(ac, lat, float(k)) for k in k_grid])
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
    from 0 to 20, geometric above 0.002).
    """
    v = np.asarray(velocities, dtype=float)
    n = ac.n_modes
    Mg = np.diag(ac.generalized_mass)
    om = 2 * np.pi * ac.frequency_hz
    Kg = np.diag(ac.generalized_mass * om ** 2)
    Cg = np.diag(2 * ac.modal_damping * ac.generalized_mass * om)
    Minv = np.linalg.inv(Mg)
    Q = gaf_table(ac, lat, k_grid)

    def roots(V, k):
        q = 0.5 * density * V * V
        Qk = Q(k)
        B = Cg - q * lat.refc / (2 * V * k) * Qk.imag
        K = Kg - q * Qk.real
        S = np.block([[np.zeros((n, n)), np.eye(n)], [-Minv @ K, -Minv @ B]])
        return np.linalg.eigvals(S)

    prev = 1j * np.maximum(om, 1e-6)
    g_out = np.zeros((len(v), n))
    f_out = np.zeros((len(v), n))
    k_out = np.zeros((len(v), n))
    for iv, V in enumerate(v):
        cur = np.empty(n, complex)
        for r in range(n):
            p_ref = prev[r]
            k = max(abs(p_ref.imag) * lat.refc / (2 * V), k_min)
            p = p_ref
            for _ in range(max_iter):
                lam = roots(V, k)
                lam = lam[lam.imag >= -1e-12]
                p = lam[np.argmin(np.abs(lam - p_ref))]
                k_new = max(abs(p.imag) * lat.refc / (2 * V), k_min)
                p_ref = p
                if abs(k_new - k) <= tol * max(k, 1e-3):
                    k = k_new
                    break
                k = k_new
            cur[r] = p
            k_out[iv, r] = k if abs(p.imag) > 0 else 0.0
        prev = cur
        f_out[iv] = np.abs(cur.imag) / (2 * np.pi)
        with np.errstate(divide="ignore", invalid="ignore"):
            g_out[iv] = np.where(np.abs(cur.imag) > 1e-9, 2 * cur.real / np.abs(cur.imag), 0.0)
    return PKResult(velocity=v, damping=g_out, frequency=f_out, kfreq=k_out, density=density)


def flutter_crossings(res: PKResult, g_clear: float = 1e-3) -> list[tuple[float, float, int]]:
    """(velocity, frequency, root) where a root's damping rises through zero from below -g_clear, by velocity."""
    out = []
    for r in range(res.damping.shape[1]):
        g, f = res.damping[:, r], res.frequency[:, r]
        for i in np.flatnonzero((g[:-1] < -g_clear) & (g[1:] >= 0) & (f[:-1] > 0)):
            s = -g[i] / (g[i + 1] - g[i])
            out.append((float(res.velocity[i] + s * (res.velocity[i + 1] - res.velocity[i])),
                        float(f[i] + s * (f[i + 1] - f[i])), r))
    return sorted(out)


def deck_flutter(ac: ImportedAircraft, sid: int, lat: RingLattice | None = None) -> dict:
    """Run a FLUTTER card of the deck (PK): every density ratio (times RHOREF) over its velocities.

    Nastran's PK points need not be matched: the lattice is incompressible, so the card's Mach numbers are not
    used (the result says so); a negative FLFACT velocity (Nastran's request to print eigenvectors) counts as its
    magnitude. Returns ``{"densities": [...], "results": [PKResult ...], "crossings": [...], "note": str}``.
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
    out = {"densities": [], "results": [], "crossings": []}
    for ratio in card["density_ratio"]:
        rho = float(ratio) * ac.rhoref
        res = pk_sweep(ac, lat, v, rho)
        out["densities"].append(rho)
        out["results"].append(res)
        out["crossings"].append(flutter_crossings(res))
    out["note"] = (f"Mach numbers {card['mach']} of FLUTTER {sid} not matched: the vortex lattice is incompressible "
                   "(velocities run as given)")
    return out
