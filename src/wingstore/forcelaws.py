"""The one definition of each nonlinear force law, compiled (numba).

Every user of a force law — the time-marching engine, the NumPy-facing objects of
``wingstore.nonlinear`` and ``wingstore.structure.vonkarman`` (harmonic balance,
static solves, checks) — calls these functions, so there is exactly one place where
each law is written.  Batches are rows: ``xi`` has shape (k, n_dof), one case per
row, C-contiguous float64; the plate laws act on its first N entries (the modal
amplitudes q), the spring on all of it.

Freeplay at the aft attachment (eq 20 and ``docs/model.md``): with the spring's
relative deflection x_s = aᵀξ and gap δ,

    continuous (default)  f_s = k_s (x_s − clip(x_s, −δ, δ))   (rest points at ±δ)
    literal (eq 20 read literally)  f_s = k_s x_s for |x_s| ≥ δ, 0 inside

and the generalised force on ξ is −a f_s.

Plate (:class:`PlateLaw`).  The nonlinear potential is written as weighted squares of
linear forms in the monomials of q:

    V = ½ Σ_m λ_m s_m²,   s = Pw η,     η_p = q_i q_j  (pairs p = (i, j), i ≤ j)
      + ½ Σ_m μ_m t_m²,   t = P6 ζ,     ζ_r = q_a q_b q_c (triples of the first n6 modes)

— von Kármán (eqs 4, 18–22 condensed, ``wingstore.structure.vonkarman``) is the quartic
part with λ = 1 (its Pw the PSD factor of the condensed membrane energy, weighted 2 on
off-diagonal pairs); the large-deflection plate (``wingstore.structure.large_deflection``)
has an indefinite quartic (the eigen-split of its Gram matrix) and a sextic.  The force is
F = ∂V/∂q: for a batch one GEMM per degree with the symmetric matrix of the weighted forms,
T = η K4, K4 = Pwᵀ diag(λ) Pw (the coefficients ∂V/∂η; fewer products than the two GEMMs
through the forms for every model here, and one wider BLAS call), and a scatter through ∂η/∂q;
the sextic likewise with K6 = P6ᵀ diag(μ) P6.  The batch is evaluated with the rows innermost: q is transposed
to (mode, row), so the loops over the monomials and the scatter run over the rows at unit stride (vectorised), and
the GEMM is the transposed product K4ᵀ ηᵀ (:func:`_pair_force`).  The slaved in-plane motion of the
large-deflection plate adds the kinetic energy T_NL = 2 Σ_m (q̇ᵀ S_m q)², i.e. the mass
ΔM(q) = 4 Σ_m (S_m q)(S_m q)ᵀ and the generalised inertia force

    f_I = −[ΔM(q) q̈ + 4 Σ_m (S_m q)(q̇ᵀ S_m q̇)] = −4 Σ_m (S_m q) [(S_m q)·q̈ + (S_m q̇)·q̇],

evaluated with the velocity and acceleration of the step (``wingstore.analysis.engine``).  Its pair
coefficients 4 Σ_m c_m S_m join the quartic's in the same GEMM (the rows [η | ρ], ρ the pair products of
c_m = Σ_p S_m[p] ρ_p, against [K4; 4 Suᵀ Su D], D halving the diagonal pairs), so one scatter serves both.

One compiled specialisation per plate theory: the parts a theory lacks are ``None`` in its
:class:`PlateLaw` (``K6`` and ``inertia`` for the von Kármán plate), and numba prunes the code that reads them,
so a run compiles (or loads from its cache) only the law of the theory it uses.  The law without any plate
nonlinearity (:func:`plate_law` ``(N)``) has the von Kármán law's types (a zero ``Kq``): a march without the
plate force skips the plate code at run time and shares that specialisation.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit

__all__ = ["PlateLaw", "plate_law", "force_work", "jacobian_work", "freeplay_force", "freeplay_slope",
           "add_plate_force", "add_plate_jacobian", "plate_energy_rows", "nonlinear_force_rows",
           "nonlinear_jacobian_row", "plate_force", "plate_jacobians", "plate_energies"]


class PlateLaw(NamedTuple):
    """A plate's nonlinear potential and inertia in the layouts of the compiled laws (N modes)."""

    PwT: np.ndarray  #: (npair, r4) quartic forms, transposed
    Pw: np.ndarray  #: (r4, npair)
    lam: np.ndarray  #: (r4,) their weights λ
    iu: np.ndarray  #: (npair,) i of each pair
    ju: np.ndarray  #: (npair,) j ≥ i
    P6T: np.ndarray  #: (ntri, r6) sextic forms, transposed
    P6: np.ndarray  #: (r6, ntri)
    mu: np.ndarray  #: (r6,) their weights μ
    tri: np.ndarray  #: (ntri, 3) the triples (a ≤ b ≤ c)
    SuT: np.ndarray  #: (npair, rS): SuT[p, m] = S_m[i_p, j_p] (the inertia's bilinear forms, transposed)
    Su: np.ndarray  #: (rS, npair)
    ST: np.ndarray  #: (N, rS·N): ST[i, m·N + j] = S_m[j, i] (every S_m q of one row: q @ ST)
    S2: np.ndarray  #: (rS, N·N): S2[m, i·N + j] = S_m[i, j]
    N: int
    has_sextic: bool
    has_inertia: bool
    Kq: np.ndarray  #: (npair or 2 npair, npair) [K4; 4 Suᵀ Su D] (the pair coefficients' GEMM; zero without either)
    K6: np.ndarray | None  #: (ntri, ntri) P6ᵀ diag(μ) P6, or None without a sextic
    inertia: np.ndarray | None  #: Su again where the plate has the inertia, else None (selects the code)


def plate_law(N: int, Pw=None, lam=None, P6=None, mu=None, tri=None, S=None) -> PlateLaw:
    """Assemble a :class:`PlateLaw`; missing parts are empty (``plate_law(N)``: no plate nonlinearity)."""
    iu, ju = np.triu_indices(N)
    npair = iu.size
    Pw = np.zeros((0, npair)) if Pw is None else np.asarray(Pw, float)
    lam = np.ones(Pw.shape[0]) if lam is None else np.asarray(lam, float)
    tri = np.zeros((0, 3), dtype=np.int64) if tri is None else np.asarray(tri, dtype=np.int64)
    P6 = np.zeros((0, tri.shape[0])) if P6 is None else np.asarray(P6, float)
    mu = np.ones(P6.shape[0]) if mu is None else np.asarray(mu, float)
    S = np.zeros((0, N, N)) if S is None else np.asarray(S, float)
    rS = S.shape[0]
    Su = S[:, iu, ju]
    has_sextic, has_inertia = P6.shape[0] > 0, rS > 0
    # without any plate nonlinearity Kq is zero, not None: the law then has the von Kármán law's types and a march
    # without the plate force (``has_plate`` false: the plate code skipped at run time) shares that
    # specialisation of the kernel instead of compiling one of its own
    Kq = (Pw.T * lam) @ Pw
    if has_inertia:
        Kq = np.vstack([Kq, 4.0 * (Su.T @ Su) * np.where(iu == ju, 0.5, 1.0)])
    Kq = np.ascontiguousarray(Kq)
    K6 = np.ascontiguousarray((P6.T * mu) @ P6) if has_sextic else None
    return PlateLaw(PwT=np.ascontiguousarray(Pw.T), Pw=np.ascontiguousarray(Pw), lam=np.ascontiguousarray(lam),
                    iu=iu.astype(np.int64), ju=ju.astype(np.int64), P6T=np.ascontiguousarray(P6.T),
                    P6=np.ascontiguousarray(P6), mu=np.ascontiguousarray(mu), tri=np.ascontiguousarray(tri),
                    SuT=np.ascontiguousarray(Su.T), Su=np.ascontiguousarray(Su),
                    ST=np.ascontiguousarray(S.reshape(rS * N, N).T), S2=np.ascontiguousarray(S.reshape(rS, N * N)),
                    N=int(N), has_sextic=has_sextic, has_inertia=has_inertia, Kq=Kq, K6=K6,
                    inertia=np.ascontiguousarray(Su) if has_inertia else None)


def force_work(law, k: int) -> tuple:
    """Work arrays of :func:`nonlinear_force_rows` for up to ``k`` rows, flat (each call uses the leading part it
    needs): the monomials and the pair coefficients, the triples and their coefficients, by (monomial, row); the
    rows' q, q̇, q̈ transposed to (mode, row); the force so transposed, and one row of sums."""
    npair = law.iu.size
    ntri = law.tri.shape[0]
    m = 0 if law.Kq is None else law.Kq.shape[0]
    return tuple(np.empty(c * k) for c in (m, npair, ntri, ntri, 3 * law.N, law.N + 1))


def jacobian_work(law) -> tuple:
    """Work arrays of :func:`nonlinear_jacobian_row`."""
    r4, npair = law.Pw.shape
    r6, ntri = law.P6.shape
    N = law.N
    rS = law.Su.shape[0]
    return (np.empty((r4, N)), np.empty(r4), np.empty(npair), np.empty((r6, N)), np.empty(r6), np.empty(ntri),
            np.empty(rS * N), np.empty(rS * N), np.empty(rS * N), np.empty(rS))


@njit(cache=True, nogil=True, error_model="numpy", no_cfunc_wrapper=True)
def freeplay_force(x, gap, k, literal):
    """Spring force f_s(x_s) [N] for relative deflection ``x`` [m], gap δ [m], stiffness k [N/m]."""
    if literal:
        return k * x if abs(x) >= gap else 0.0
    return k * (x - min(max(x, -gap), gap))


@njit(cache=True, nogil=True, error_model="numpy", no_cfunc_wrapper=True)
def freeplay_slope(x, gap, k):
    """df_s/dx_s (the kink taken one-sided: 0 at |x| = δ)."""
    return k if abs(x) > gap else 0.0


@njit(cache=True, nogil=True, error_model="numpy", no_cfunc_wrapper=True)
def _lanes(xi, N, buf, at):
    """The first N columns of the rows ``xi`` (k, ·) transposed into ``buf[at·N·k:]`` as a (N, k) array."""
    k = xi.shape[0]
    X = buf[at * N * k: (at + 1) * N * k].reshape((N, k))
    for j in range(k):
        for i in range(N):
            X[i, j] = xi[j, i]
    return X


@njit(cache=True, nogil=True, error_model="numpy", no_cfunc_wrapper=True)
def _add_lanes(O, out):
    """out[:, :N] += Oᵀ for the (N, k) force ``O`` of k rows."""
    for j in range(O.shape[1]):
        for i in range(O.shape[0]):
            out[j, i] += O[i, j]


@njit(cache=True, nogil=True, error_model="numpy", no_cfunc_wrapper=True)
def _pair_force(xi, xd, xa, Kq, inertia, N, work, out):
    """out[:, :N] += the force of the pair coefficients t = [η | ρ] Kq (the quartic and the inertia): −Σ_p t_p ∂η_p/∂q.

    The rows innermost: q (and with the inertia q̇, q̈) transposed to (mode, row), the monomials formed as
    (pair, row), their coefficients as one GEMM Kqᵀ [η | ρ]ᵀ, the scatter as (mode, row): every loop over the
    pairs i ≤ l (``np.triu_indices(N)`` order) runs over the rows at unit stride, where the rows' own loops over
    i ≤ l run 1 to N times each (64 rows of the von Kármán law, called from Python: 29.3 µs with those, 22.8 µs
    so; ``docs/validation.md``, engine section)."""
    if Kq is None:
        return
    mono, t, _, _, xT, oT = work
    k = xi.shape[0]
    npair = N * (N + 1) // 2
    X = _lanes(xi, N, xT, 0)
    E = mono[: Kq.shape[0] * k].reshape((Kq.shape[0], k))
    p = 0
    for i in range(N):
        for l in range(i, N):
            for j in range(k):
                E[p, j] = X[i, j] * X[l, j]
            p += 1
    if inertia is not None:
        # ρ_p: the pair products of c_m = qᵀ S_m q̈ + q̇ᵀ S_m q̇ = Σ_p S_m[i, l] ρ_p
        V = _lanes(xd, N, xT, 1)
        A = _lanes(xa, N, xT, 2)
        for i in range(N):
            for j in range(k):
                E[p, j] = X[i, j] * A[i, j] + V[i, j] * V[i, j]
            p += 1
            for l in range(i + 1, N):
                for j in range(k):
                    E[p, j] = X[i, j] * A[l, j] + X[l, j] * A[i, j] + 2.0 * V[i, j] * V[l, j]
                p += 1
    T = t[: npair * k].reshape((npair, k))
    np.dot(Kq.T, E, T)  # ∂V/∂η and the inertia's 4 Σ_m c_m S_m (diagonal pairs halved)
    O = oT[: N * k].reshape((N, k))
    acc = oT[N * k: (N + 1) * k]
    for i in range(N):
        for j in range(k):
            O[i, j] = 0.0
    p = 0
    for i in range(N):
        for j in range(k):
            acc[j] = 2.0 * T[p, j] * X[i, j]
        p += 1
        for l in range(i + 1, N):
            for j in range(k):
                c = T[p, j]
                acc[j] += c * X[l, j]
                O[l, j] -= c * X[i, j]
            p += 1
        for j in range(k):
            O[i, j] -= acc[j]
    _add_lanes(O, out)


@njit(cache=True, nogil=True, error_model="numpy", no_cfunc_wrapper=True)
def _sextic_force(xi, K6, tri, N, work, out):
    """out[:, :N] −= ∂V6/∂q with the coefficients t6 = ζ K6 of the triples (rows innermost, as :func:`_pair_force`)."""
    if K6 is None:
        return
    _, _, zeta, t6, xT, oT = work
    k = xi.shape[0]
    ntri = tri.shape[0]
    X = _lanes(xi, N, xT, 0)
    Z = zeta[: ntri * k].reshape((ntri, k))
    for r in range(ntri):
        a, b, c = tri[r, 0], tri[r, 1], tri[r, 2]
        for j in range(k):
            Z[r, j] = X[a, j] * X[b, j] * X[c, j]
    T6 = t6[: ntri * k].reshape((ntri, k))
    np.dot(K6.T, Z, T6)  # ∂V/∂ζ
    O = oT[: N * k].reshape((N, k))
    for i in range(N):
        for j in range(k):
            O[i, j] = 0.0
    for r in range(ntri):
        a, b, c = tri[r, 0], tri[r, 1], tri[r, 2]
        for j in range(k):
            w = T6[r, j]
            O[a, j] -= w * X[b, j] * X[c, j]
            O[b, j] -= w * X[a, j] * X[c, j]
            O[c, j] -= w * X[a, j] * X[b, j]
    _add_lanes(O, out)


@njit(cache=True, nogil=True, error_model="numpy", no_cfunc_wrapper=True)
def add_plate_force(xi, xd, xa, law, out, work):
    """out[:, :N] += the plate's nonlinear generalised force −∂V/∂q + f_I for the rows q = xi[:, :N] with
    velocities ``xd`` and accelerations ``xa`` (used by the inertia part only); ``work`` from :func:`force_work`."""
    _pair_force(xi, xd, xa, law.Kq, law.inertia, law.N, work, out)
    _sextic_force(xi, law.K6, law.tri, law.N, work, out)


@njit(cache=True, nogil=True, error_model="numpy", no_cfunc_wrapper=True)
def _forms_transposed(P, s, t):
    """t = Pᵀ s (the coefficients ∂V/∂(monomial) of weighted squares of the forms P)."""
    for p in range(P.shape[1]):
        acc = 0.0
        for m in range(P.shape[0]):
            acc += s[m] * P[m, p]
        t[p] = acc


@njit(cache=True, nogil=True, error_model="numpy", no_cfunc_wrapper=True)
def _subtract_weighted_gram(w, B, N, Jq):
    """Jq[:N, :N] -= Bᵀ diag(w) B (the Gauss–Newton part of the Hessian of ½ Σ w_m s_m²)."""
    for i in range(N):
        for l in range(N):
            acc = 0.0
            for m in range(w.shape[0]):
                acc += w[m] * B[m, i] * B[m, l]
            Jq[i, l] -= acc


@njit(cache=True, nogil=True, error_model="numpy", no_cfunc_wrapper=True)
def add_plate_jacobian(xi, xd, xa, law, Jq, Jv, Ja, work):
    """Add the plate force's derivatives at one row to Jq = ∂f/∂q, Jv = ∂f/∂q̇, Ja = ∂f/∂q̈ ((n_dof, n_dof), the
    q block); ``work`` from :func:`jacobian_work`."""
    B, s, t, B6, s6, t6, u, v, w, c = work
    N = law.N
    iu, ju = law.iu, law.ju
    r4, npair = law.Pw.shape
    # (plain loops throughout: the Jacobian is rare — the march's Newton keeps its factorised matrix — and every
    # np.dot would add to the compile time of a fresh install)
    if r4 > 0:
        # V4 = ½ Σ λ s², s = Pw η:  ∇²V = Bᵀ diag(λ) B + Σ_p (∂V/∂η_p) ∇²η_p,  B = Pw ∂η/∂q
        for m in range(r4):
            acc = 0.0
            for i in range(N):
                B[m, i] = 0.0
            for p in range(npair):
                i, l = iu[p], ju[p]
                cf = law.Pw[m, p]
                acc += cf * xi[i] * xi[l]
                if i == l:
                    B[m, i] += 2.0 * cf * xi[i]
                else:
                    B[m, i] += cf * xi[l]
                    B[m, l] += cf * xi[i]
            s[m] = law.lam[m] * acc
        _forms_transposed(law.Pw, s, t)
        _subtract_weighted_gram(law.lam, B, N, Jq)
        for p in range(npair):
            i, l = iu[p], ju[p]
            if i == l:
                Jq[i, i] -= 2.0 * t[p]
            else:
                Jq[i, l] -= t[p]
                Jq[l, i] -= t[p]
    if law.has_sextic:
        tri = law.tri
        r6, ntri = law.P6.shape
        for m in range(r6):
            acc = 0.0
            for i in range(N):
                B6[m, i] = 0.0
            for r in range(ntri):
                a, b, cc = tri[r, 0], tri[r, 1], tri[r, 2]
                cf = law.P6[m, r]
                acc += cf * xi[a] * xi[b] * xi[cc]
                B6[m, a] += cf * xi[b] * xi[cc]
                B6[m, b] += cf * xi[a] * xi[cc]
                B6[m, cc] += cf * xi[a] * xi[b]
            s6[m] = law.mu[m] * acc
        _forms_transposed(law.P6, s6, t6)
        _subtract_weighted_gram(law.mu, B6, N, Jq)
        for r in range(ntri):
            a, b, cc = tri[r, 0], tri[r, 1], tri[r, 2]
            wt = t6[r]
            Jq[a, b] -= wt * xi[cc]
            Jq[b, a] -= wt * xi[cc]
            Jq[a, cc] -= wt * xi[b]
            Jq[cc, a] -= wt * xi[b]
            Jq[b, cc] -= wt * xi[a]
            Jq[cc, b] -= wt * xi[a]
    if law.has_inertia:
        # f_I = −4 W q, W = Σ_m c_m S_m, c_m = (S_m q)·q̈ + (S_m q̇)·q̇:
        # ∂/∂q̈ = −4 UᵀU, ∂/∂q̇ = −8 UᵀV, ∂/∂q = −4 (W + UᵀA) with the rows U = S_m q, V = S_m q̇, A = S_m q̈
        rS = law.Su.shape[0]
        ST = law.ST
        for m in range(rS):
            cm = 0.0
            for j in range(N):
                au = 0.0
                av = 0.0
                aa = 0.0
                for i in range(N):
                    sv = ST[i, m * N + j]  # S_m[j, i]
                    au += sv * xi[i]
                    av += sv * xd[i]
                    aa += sv * xa[i]
                u[m * N + j] = au
                v[m * N + j] = av
                w[m * N + j] = aa
                cm += au * xa[j] + av * xd[j]
            c[m] = cm
        for i in range(N):
            for l in range(N):
                sw_ = 0.0
                uu = 0.0
                uv = 0.0
                ua = 0.0
                for m in range(rS):
                    sw_ += c[m] * ST[l, m * N + i]
                    uu += u[m * N + i] * u[m * N + l]
                    uv += u[m * N + i] * v[m * N + l]
                    ua += u[m * N + i] * w[m * N + l]
                Ja[i, l] -= 4.0 * uu
                Jv[i, l] -= 8.0 * uv
                Jq[i, l] -= 4.0 * (sw_ + ua)


@njit(cache=True, nogil=True, error_model="numpy", no_cfunc_wrapper=True)
def plate_energy_rows(xi, xd, law, V, T):
    """V[j] = the plate's nonlinear potential ½ Σ λ s² + ½ Σ μ t² and T[j] = the kinetic energy of its slaved
    in-plane motion 2 Σ_m (q̇ᵀ S_m q)² [J], for the rows q = xi[:, :N] with velocities q̇ = xd[:, :N]."""
    N = law.N
    iu, ju, tri = law.iu, law.ju, law.tri
    r4, npair = law.Pw.shape
    r6, ntri = law.P6.shape
    rS = law.S2.shape[0]
    for j in range(xi.shape[0]):
        x, v = xi[j], xd[j]
        acc = 0.0
        for m in range(r4):
            s = 0.0
            for p in range(npair):
                s += law.Pw[m, p] * x[iu[p]] * x[ju[p]]
            acc += 0.5 * law.lam[m] * s * s
        for m in range(r6):
            t = 0.0
            for r in range(ntri):
                t += law.P6[m, r] * x[tri[r, 0]] * x[tri[r, 1]] * x[tri[r, 2]]
            acc += 0.5 * law.mu[m] * t * t
        V[j] = acc
        acc = 0.0
        for m in range(rS):
            c = 0.0
            for i in range(N):
                for l in range(N):
                    c += v[i] * law.S2[m, i * N + l] * x[l]
            acc += 2.0 * c * c
        T[j] = acc


@njit(cache=True, nogil=True, error_model="numpy", no_cfunc_wrapper=True)
def nonlinear_force_rows(xi, xd, xa, a, gaps, law, k_s, literal, has_plate, has_spring, out, work):
    """out = f_NL = plate force (−∂V/∂q + f_I) − Σ_s a_s f_s(a_sᵀξ) for the rows of ``xi`` (k, n_dof), velocities
    ``xd`` and accelerations ``xa`` (same shape; read only with the inertia part).

    ``a`` (k, S, n_dof) is each row's spring vector of each store, ``gaps`` (k, S) their gaps [m], ``k_s`` (S,)
    the stores' stiffnesses [N/m] and ``literal`` (S,) their laws; ``work`` from :func:`force_work` (k rows).
    """
    k, nd = xi.shape
    for j in range(k):
        for i in range(nd):
            out[j, i] = 0.0
    if has_plate:  # add_plate_force's two parts called here directly (one level less to compile)
        _pair_force(xi, xd, xa, law.Kq, law.inertia, law.N, work, out)
        _sextic_force(xi, law.K6, law.tri, law.N, work, out)
    if has_spring:  # the stores' freeplay springs, one after the other (eq 20 per store)
        for j in range(k):
            for st in range(a.shape[1]):
                x = 0.0
                for i in range(nd):
                    x += a[j, st, i] * xi[j, i]
                f = freeplay_force(x, gaps[j, st], k_s[st], literal[st])
                for i in range(nd):
                    out[j, i] -= f * a[j, st, i]


@njit(cache=True, nogil=True, error_model="numpy", no_cfunc_wrapper=True)
def nonlinear_jacobian_row(xi, xd, xa, a, gap, law, k_s, has_plate, has_spring, Jq, Jv, Ja, work):
    """∂f_NL/∂ξ, ∂f_NL/∂ξ̇ and ∂f_NL/∂ξ̈ ((n_dof, n_dof) each, overwritten) at one row (``a`` (S, n_dof), ``gap``
    (S,), ``k_s`` (S,): each store's spring); ``work`` from :func:`jacobian_work`."""
    nd = xi.shape[0]
    for i in range(nd):
        for j in range(nd):
            Jq[i, j] = 0.0
            Jv[i, j] = 0.0
            Ja[i, j] = 0.0
    if has_plate:
        add_plate_jacobian(xi, xd, xa, law, Jq, Jv, Ja, work)
    if has_spring:
        for st in range(a.shape[0]):
            x = 0.0
            for i in range(nd):
                x += a[st, i] * xi[i]
            kk = freeplay_slope(x, gap[st], k_s[st])
            if kk != 0.0:
                for i in range(nd):
                    for j in range(nd):
                        Jq[i, j] -= kk * a[st, i] * a[st, j]


# --- NumPy-facing evaluations of the plate law (arrays (..., N)) -----------------------------------------------


def _rows(law, *arrays):
    """Writable C-contiguous (k, N) copies of q and its rates (zeros for None): the types the kernel uses, so
    the law compiles once."""
    q = np.asarray(arrays[0], float)
    k = int(np.prod(q.shape[:-1], dtype=np.int64))
    out = [np.array(q.reshape(k, law.N), order="C")]
    for a in arrays[1:]:
        out.append(np.zeros_like(out[0]) if a is None else
                   np.array(np.broadcast_to(np.asarray(a, float), q.shape).reshape(k, law.N), order="C"))
    return q.shape, out


def plate_force(law: PlateLaw, q, qdot=None, qddot=None) -> np.ndarray:
    """The plate's nonlinear generalised force −∂V/∂q + f_I (..., N) at q with the rates q̇, q̈ (zero if not
    given: the potential's force alone)."""
    shape, (x, v, a) = _rows(law, q, qdot, qddot)
    out = np.zeros_like(x)
    add_plate_force(x, v, a, law, out, force_work(law, x.shape[0]))
    return out.reshape(shape)


def plate_jacobians(law: PlateLaw, q, qdot=None, qddot=None):
    """(∂f/∂q, ∂f/∂q̇, ∂f/∂q̈) of :func:`plate_force`, each (..., N, N); −∂f/∂q̈ is the modal mass ΔM(q)."""
    shape, (x, v, a) = _rows(law, q, qdot, qddot)
    N = law.N
    J = np.zeros((3, x.shape[0], N, N))
    work = jacobian_work(law)
    for k in range(x.shape[0]):
        add_plate_jacobian(x[k], v[k], a[k], law, J[0, k], J[1, k], J[2, k], work)
    J = J.reshape((3,) + shape + (N,))
    return J[0], J[1], J[2]


def plate_energies(law: PlateLaw, q, qdot=None):
    """(V, T_NL) (...) [J]: the nonlinear potential at q and the kinetic energy of the slaved in-plane motion at
    (q, q̇) (zero without q̇)."""
    shape, (x, v) = _rows(law, q, qdot)
    V, T = np.empty(x.shape[0]), np.empty(x.shape[0])
    plate_energy_rows(x, v, law, V, T)
    return V.reshape(shape[:-1]), T.reshape(shape[:-1])
