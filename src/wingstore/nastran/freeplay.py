"""Freeplay in a spring of an imported model, acting through the spring's modal participation (docs/nastran.md).

The user names the spring: a CELAS element of the deck (``spring_id``), or two grids and a component
(``(g1, c1, g2, c2)``; g2 = 0 is ground). Its participation in mode k is a_k = φ_k(g1, c1) − φ_k(g2, c2), so the
spring's deflection is x_s = Σ a_k η_k. The modes are those of the deck with the spring at its nominal stiffness k;
the freeplay correction is the difference between the freeplay law (the project's :class:`~wingstore.nonlinear.
FreeplayLaw`) and the linear spring already in the modes, applied through a:

    Q_k = −a_k (f(x_s) − k x_s).

In the describing-function view (one harmonic, the law's own :meth:`FreeplayLaw.describing_function`), an LCO of
amplitude A is the linear system with the spring's stiffness k_eq = k N(A/δ), N from 0 (inside the gap) to 1: its
modal stiffness is K + (k_eq − k) a aᵀ. Modes computed with the spring engaged describe the spring-free state
poorly (the free state's deflection at the spring needs many of them); the standard remedies are a fictitious
mass m_f at the spring (modes of M + m_f a aᵀ, the mass removed again in modal coordinates: Karpel & Wieseman) or
the modes of both states (engaged and free) together, M-orthonormalised. :func:`reduced_basis` makes each basis
from the physical M, K and the spring vector of a structure whose matrices are known.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import scipy.linalg as sla

from ..config import ConfigError
from .modal import ImportedAircraft

__all__ = ["spring_participation", "freeplay_correction", "reduced_basis", "describing_lco", "SpringSystem",
           "spring_system", "freeplay_lco_summary", "BASES"]

#: the bases :func:`reduced_basis` makes
BASES = ("engaged", "fictitious-mass", "both-states")


def spring_participation(ac: ImportedAircraft, spring=None, *, grids=None) -> tuple[np.ndarray, float | None]:
    """The spring's modal participation a (n_modes,) and its stiffness (None where named by grids).

    Parameters
    ----------
    ac : ImportedAircraft
        The modes (6-DOF shapes in basic; a spring's components are taken in basic, as the modes are stored).
    spring : int, optional
        A CELAS id of the deck.
    grids : (g1, c1, g2, c2), optional
        Two grids and their components 1-6 (g2 = 0: ground) instead of a CELAS.
    """
    if (spring is None) == (grids is None):
        raise ConfigError("spring: name a CELAS id or two grids and components (one of them)")
    k = None
    if spring is not None:
        ids = [int(s) for s in ac.spring_id]
        if int(spring) not in ids:
            raise ConfigError(f"spring: CELAS {spring} is not in the modal file (springs: {ids})")
        i = ids.index(int(spring))
        grids = tuple(int(v) for v in ac.spring_dofs[i])
        k = float(ac.spring_stiffness[i])
    g1, c1, g2, c2 = (int(v) for v in grids)
    index = {int(p): j for j, p in enumerate(ac.point_id)}

    def phi(g, c):
        if g == 0:
            return np.zeros(ac.n_modes)
        if g not in index:
            raise ConfigError(f"spring: grid {g} has no mode shape in the modal file")
        if not 1 <= c <= 6:
            raise ConfigError(f"spring: component {c} of grid {g} must be 1-6")
        return ac.mode_shape[:, index[g], c - 1] / np.sqrt(ac.generalized_mass)

    return phi(g1, c1) - phi(g2, c2), k


def freeplay_correction(law, a: np.ndarray, eta: np.ndarray, gap: float) -> np.ndarray:
    """Modal force of the freeplay correction, −a (f(x_s) − k x_s) with x_s = a·η (η (..., n_modes)).

    ``law`` is a :class:`~wingstore.nonlinear.FreeplayLaw` whose stiffness is the spring's nominal one (the one in
    the modes).
    """
    x = np.asarray(eta) @ a
    return -(law.force(x, gap) - law.stiffness * x)[..., None] * a


def reduced_basis(M: np.ndarray, K: np.ndarray, a: np.ndarray, k: float, n: int, kind: str = "engaged",
                  fictitious_mass: float | None = None) -> np.ndarray:
    """n basis vectors (columns) for a structure of mass M and stiffness K (the spring k a aᵀ engaged in K).

    ``engaged``: the n lowest modes of (K, M); ``fictitious-mass``: the n lowest modes of (K, M + m_f a aᵀ) with
    m_f = ``fictitious_mass`` (default 100 times the largest diagonal of M over a·a); ``both-states``: the
    ⌈n/2⌉ lowest engaged and ⌊n/2⌋ lowest spring-free modes (K − k a aᵀ), M-orthonormalised (a free mode the
    engaged ones span is dropped: then fewer than n columns).
    """
    if kind not in BASES:
        raise ConfigError(f"basis: unknown basis {kind!r} (known: {', '.join(BASES)})")
    if kind == "engaged":
        return sla.eigh(K, M)[1][:, :n]
    if kind == "fictitious-mass":
        mf = fictitious_mass if fictitious_mass is not None else 100.0 * np.max(np.diag(M)) / float(a @ a)
        return sla.eigh(K, M + mf * np.outer(a, a))[1][:, :n]
    ne = (n + 1) // 2
    V = np.hstack([sla.eigh(K, M)[1][:, :ne], sla.eigh(K - k * np.outer(a, a), M)[1][:, :n - ne]])
    # M-orthonormalised; a free mode the engaged ones already span (to 1e-10) adds nothing and is dropped
    g, U = np.linalg.eigh(V.T @ M @ V)
    keep = g > 1e-10 * g.max()
    return V @ (U[:, keep] / np.sqrt(g[keep]))


def describing_lco(M, K, C, rfa, a: np.ndarray, law, gap: float, speed: float, density: float, *,
                   ratios=(0.0, 1.0), tol: float = 1e-4):
    """The describing-function LCO at ``speed``: the spring's equivalent stiffness k_eq = r k for which the linear
    state space (:func:`wingstore.nastran.timedomain.state_space`, stiffness K + (k_eq − k) a aᵀ) has a root of
    zero growth, found by bisection in r between ``ratios`` (the growth must change sign between them), and the
    amplitude A of the spring deflection where the law's describing function equals it (N(A) = r, A > δ).

    Returns ``(r, A)`` (A [m]); None where the growth does not change sign between the two ratios.
    """
    from scipy.optimize import brentq

    from .timedomain import state_space

    k = law.stiffness
    aa = np.outer(a, a)

    def growth(r):
        return float(np.linalg.eigvals(state_space(M, K + (r * k - k) * aa, C, rfa, speed, density).S).real.max())

    lo, hi = ratios
    g_lo, g_hi = growth(lo), growth(hi)
    if np.sign(g_lo) == np.sign(g_hi):
        return None
    while hi - lo > tol:
        mid = 0.5 * (lo + hi)
        g = growth(mid)
        if np.sign(g) == np.sign(g_lo):
            lo, g_lo = mid, g
        else:
            hi = mid
    r = 0.5 * (lo + hi)
    amp = brentq(lambda A: float(law.describing_function(np.array([A]), gap)[0]) - r, gap * (1 + 1e-9), gap * 1e6)
    return r, float(amp)


#: The lowest stiffness ratio k_eq/k :meth:`SpringSystem.lcos` scans: with the spring exactly free a mode of zero
#: stiffness (the store's pitch) has a pair of real roots of round-off size (±1e-6 to 2e-6 1/s on the exported
#: plate), whose growth has no sign; an LCO below it would lie within 0.2 % of the gap.
R_MIN = 1e-3


@dataclasses.dataclass(frozen=True, eq=False)
class SpringSystem:
    """An imported aircraft with a named spring, in its (mass-normalised) modal coordinates: mass ``M``, stiffness
    ``K`` (the spring engaged at ``stiffness``), damping ``C`` (n, n), the spring's participation ``a`` (n,), the
    rational approximation ``rfa`` of the ring lattice's Q(k) and the reference density ``rhoref``."""

    M: np.ndarray
    K: np.ndarray
    C: np.ndarray
    a: np.ndarray
    stiffness: float
    rfa: object
    rhoref: float

    def law(self, law: str = "continuous"):
        """The project's freeplay law of the spring at its nominal stiffness."""
        from ..nonlinear import FreeplayLaw

        return FreeplayLaw(stiffness=self.stiffness, law=law)

    def flutter_speed(self, speeds, density: float | None = None, stiffness_ratio: float = 1.0):
        """The linear flutter speed with the spring at ``stiffness_ratio`` times its stiffness (0: free)."""
        from .timedomain import flutter_speed_ss

        K = self.K + (stiffness_ratio - 1.0) * self.stiffness * np.outer(self.a, self.a)
        return flutter_speed_ss(self.M, K, self.C, self.rfa, density or self.rhoref, speeds)

    def lco(self, speed: float, gap: float, density: float | None = None, ratios=(0.0, 1.0)):
        """The describing-function LCO (:func:`describing_lco`): (k_eq/k, amplitude of the spring deflection [m])."""
        return describing_lco(self.M, self.K, self.C, self.rfa, self.a, self.law(), gap, speed,
                              density or self.rhoref, ratios=ratios)

    def growth(self, speed: float, stiffness_ratio: float, density: float | None = None) -> float:
        """Largest growth rate [1/s] of the linear state space with the spring at ``stiffness_ratio`` times k."""
        from .timedomain import state_space

        K = self.K + (stiffness_ratio - 1.0) * self.stiffness * np.outer(self.a, self.a)
        return float(np.linalg.eigvals(state_space(self.M, K, self.C, self.rfa, speed,
                                                   density or self.rhoref).S).real.max())

    def lcos(self, speed: float, gap: float, density: float | None = None, n: int = 21) -> list[dict]:
        """Every describing-function LCO at ``speed``: the growth scanned at n stiffness ratios in [R_MIN, 1], each sign
        change refined (:func:`describing_lco`); stable where the growth falls through zero as the ratio (and with
        it the amplitude) rises. Returns ``[{"stiffness_ratio", "amplitude_m", "stable"}, ...]`` by amplitude."""
        r = np.linspace(R_MIN, 1.0, n)
        g = np.array([self.growth(speed, x, density) for x in r])
        out = []
        for i in np.flatnonzero(np.sign(g[:-1]) != np.sign(g[1:])):
            res = self.lco(speed, gap, density, ratios=(r[i], r[i + 1]))
            if res is not None:
                out.append({"stiffness_ratio": res[0], "amplitude_m": res[1], "stable": bool(g[i] > 0 > g[i + 1])})
        return out

    def branches(self, speeds, gap: float, density: float | None = None, n: int = 21) -> list[dict]:
        """The describing-function LCO branches over ``speeds`` [m/s]: every LCO of :meth:`lcos` at each speed,
        ``[{"speed_m_s", "stiffness_ratio", "amplitude_m", "stable", "branch"}, ...]`` by speed, then amplitude.

        ``branch`` joins the LCOs of consecutive speeds: an LCO continues the branch of the previous speed's LCO of
        the same stability nearest in stiffness ratio (each taken once); otherwise it starts a new branch. The
        time-domain analogue of ``wingstore branches`` for a spring of an imported aircraft (the harmonic balance
        with Floquet stability of the built-in wing needs its discrete-time lattice).
        """
        rows, last, n_branch = [], [], 0
        for v in np.asarray(speeds, dtype=float):
            here = [dict(c, speed_m_s=float(v)) for c in self.lcos(float(v), gap, density, n)]
            free = list(last)
            for c in here:
                same = [p for p in free if p["stable"] == c["stable"]]
                if same:
                    p = min(same, key=lambda p: abs(p["stiffness_ratio"] - c["stiffness_ratio"]))
                    c["branch"] = p["branch"]
                    free.remove(p)
                else:
                    c["branch"], n_branch = n_branch, n_branch + 1
            rows += here
            last = here
        return rows

    # the studies in the project's scheme (``wingstore.nastran.studies``; docs/nastran.md)
    def branches_hb(self, gap: float, speed_range, harmonics: int = 9, **kw):
        """Harmonic-balance LCO branches with Floquet stability (:func:`wingstore.nastran.studies.branches_hb`)."""
        from .studies import branches_hb

        return branches_hb(self, gap, speed_range, harmonics, **kw)

    def sweep(self, speeds, gaps, x0_over_gap=(5.0,), duration: float = 20.0, **kw):
        """A marched sweep over speeds × gaps × initial deflections (:func:`wingstore.nastran.studies.sweep`)."""
        from .studies import sweep

        return sweep(self, speeds, gaps, x0_over_gap, duration, **kw)

    def basins(self, speed: float, gap: float, amplitudes, modes=None, duration: float = 20.0, **kw):
        """The attractor of each start on a grid of two modes' amplitudes (``studies.basins``)."""
        from .studies import basins

        return basins(self, speed, gap, amplitudes, modes, duration, **kw)

    def clearance(self, gap, limit: float, **kw):
        """P(LCO above ``limit``) and the allowable freeplay (:func:`wingstore.nastran.studies.clearance`)."""
        from .studies import clearance

        return clearance(self, gap, limit, **kw)

    def simulate(self, speed: float, gap: float, eta0, duration: float, density: float | None = None, **kw):
        """Time march with the freeplay correction (:func:`wingstore.nastran.timedomain.march`)."""
        from .timedomain import march, state_space

        law = self.law()
        ss = state_space(self.M, self.K, self.C, self.rfa, speed, density or self.rhoref)
        return march(ss, lambda e: freeplay_correction(law, self.a, e, gap), self.a, eta0, duration, **kw)


def spring_system(ac: ImportedAircraft, spring=None, *, grids=None, stiffness: float | None = None, n_modes=None,
                  fictitious_mass: float = 0.0, lat=None, k_fit=None, lags=None, load: str = "ring",
                  modes=None) -> SpringSystem:
    """The modal model of an imported aircraft with a named spring (CELAS ``spring`` or ``grids``; docs/nastran.md).

    Parameters
    ----------
    ac : ImportedAircraft
        Modes computed with the spring engaged at its nominal stiffness, or (``fictitious_mass`` > 0) with a
        fictitious mass m_f [kg] on the spring's deflection as well: it is removed in modal coordinates,
        M = I − m_f a aᵀ (the modes are orthonormal with it).
    stiffness : float, optional
        The spring's nominal stiffness (required where it is named by grids; a CELAS gives its own).
    n_modes : int, optional
        Keep the first n modes.
    modes : sequence of int, optional
        Keep these modes (0-based indices into the file's modes, instead of ``n_modes``): e.g. the elastic modes
        of a free aircraft without its rigid-body ones (the body held in plunge and pitch).
    lat : RingLattice, optional
        The lattice on the file's panels (default built here).
    k_fit, lags
        Reduced frequencies of the rational fit (default 0 and 24 from 0.001 to 3; the lattice is solved at each)
        and its lags
        (:data:`wingstore.nastran.timedomain.DEFAULT_LAGS`).
    load : str
        The boxes' loads whose Q(k) is fitted (:func:`wingstore.nastran.vlm.gaf`). Default ``"ring"``: Roger's
        fit of the doublet loads on the exported plate (8 boxes a chord) leaves its 89 Hz root weakly unstable
        (growth 0.1-0.3 1/s at 4-16 m/s, where that root's k = 6-26 lies far above the fit's k <= 3), while PK on
        the same loads is stable there (docs/nastran.md).
    """
    from .timedomain import DEFAULT_LAGS, rational_gaf
    from .vlm import gaf, ring_lattice

    if modes is not None:
        if n_modes is not None:
            raise ConfigError("modes: give either modes or n_modes, not both")
        sel = np.asarray(modes, dtype=int).ravel()
        if sel.size == 0 or len(set(sel.tolist())) != sel.size or sel.min() < 0 or sel.max() >= ac.n_modes:
            raise ConfigError(f"modes: distinct indices in [0, {ac.n_modes - 1}] (got {list(sel)})")
        n = sel.size
    else:
        n = ac.n_modes if n_modes is None else int(n_modes)
        if not 1 <= n <= ac.n_modes:
            raise ConfigError(f"n_modes: must lie in [1, {ac.n_modes}] (got {n_modes})")
        sel = np.arange(n)
    a, k_celas = spring_participation(ac, spring, grids=grids)
    k = k_celas if k_celas is not None else stiffness
    if k is None or not k > 0:
        raise ConfigError("stiffness: give the spring's nominal stiffness (positive) where it is named by grids")
    a = a[sel]
    om = 2 * np.pi * np.asarray(ac.frequency_hz, float)[sel]
    M = np.eye(n) - fictitious_mass * np.outer(a, a)
    K = np.diag(om ** 2)
    C = np.diag(2 * np.asarray(ac.modal_damping, float)[sel] * om)
    lat = lat if lat is not None else ring_lattice(ac)
    s = 1.0 / np.sqrt(np.asarray(ac.generalized_mass, float)[sel])
    k_fit = np.concatenate([[0.0], np.geomspace(1e-3, 3.0, 24)]) if k_fit is None else np.asarray(k_fit, float)
    from ..threads import one_blas_thread

    with one_blas_thread():
        table = {float(x): gaf(ac, lat, float(x), load=load) for x in k_fit}
    rfa = rational_gaf(lambda kk: (table[float(kk)][np.ix_(sel, sel)] * s[:, None]) * s[None, :], k_fit, lat.refc,
                       DEFAULT_LAGS if lags is None else lags)
    return SpringSystem(M=M, K=K, C=C, a=a, stiffness=float(k), rfa=rfa, rhoref=float(ac.rhoref))


def freeplay_lco_summary(ac: ImportedAircraft, *, spring=None, grids=None, stiffness=None, gap: float, speed: float,
                         density: float | None = None, n_modes=None, fictitious_mass: float = 0.0,
                         duration: float = 0.0, x0: float = 5.0, branches=None, modes=None) -> dict:
    """What ``wingstore freeplay-lco`` reports (docs/nastran.md): the flutter speeds with the spring engaged and
    free (scanned from 0.2 to 2 times ``speed``), every describing-function LCO at ``speed``, for
    ``duration`` > 0 [s] the amplitude of a march from the spring deflected ``x0`` gaps along its participation
    (the minimum-norm modal displacement that gives it) and, for ``branches = (lo, hi, n)``, the LCO branches
    (:meth:`SpringSystem.branches`) at n speeds from lo to hi [m/s]. ``modes``: the modes kept (0-based indices,
    instead of ``n_modes``; :func:`spring_system`)."""
    import time

    if not gap > 0:
        raise ConfigError("gap: must be positive")
    if not speed > 0:
        raise ConfigError("speed: must be positive")
    if density is not None and not density > 0:
        raise ConfigError("density: must be positive")
    if duration < 0:
        raise ConfigError("duration: must not be negative")
    if branches is not None:
        lo, hi, n_speeds = branches
        if not (0 < lo < hi) or int(n_speeds) < 2:
            raise ConfigError(f"branches: expected 0 < LO < HI and N >= 2 (got {lo:g} {hi:g} {n_speeds})")
    t0 = time.perf_counter()
    sysm = spring_system(ac, spring, grids=grids, stiffness=stiffness, n_modes=n_modes,
                         fictitious_mass=fictitious_mass, modes=modes)
    speeds = np.linspace(0.2 * speed, 2.0 * speed, 46)
    out = {"modes": int(sysm.M.shape[0]), "spring_stiffness": sysm.stiffness, "gap": gap, "speed_m_s": speed,
           "density_kg_m3": density or sysm.rhoref, "rfa_fit_error": sysm.rfa.fit_error,
           "note": "incompressible vortex lattice on the file's panels (no Mach number); Roger's approximation "
                   "of Q(k); describing function of the project's freeplay law"}
    for key, ratio in (("flutter_speed_engaged_m_s", 1.0), ("flutter_speed_free_m_s", 0.0)):
        try:
            out[key] = sysm.flutter_speed(speeds, density, stiffness_ratio=ratio)
        except ValueError:
            out[key] = None  # unstable already at the lowest speed scanned
    out["lcos"] = [dict(c, amplitude_over_gap=c["amplitude_m"] / gap) for c in sysm.lcos(speed, gap, density)]
    if duration > 0:
        eta0 = sysm.a * (x0 * gap / float(sysm.a @ sysm.a))
        run = sysm.simulate(speed, gap, eta0, duration, density)
        out["march"] = {"status": run.status, "duration_s": duration, "amplitude_over_gap": run.amplitude(0.2) / gap}
    if branches is not None:
        rows = sysm.branches(np.linspace(branches[0], branches[1], int(branches[2])), gap, density)
        out["branches"] = [dict(r, amplitude_over_gap=r["amplitude_m"] / gap) for r in rows]
    out["seconds"] = time.perf_counter() - t0
    return out
