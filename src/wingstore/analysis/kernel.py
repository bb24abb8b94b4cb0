"""Compiled time-marching kernel (numba): every case its own loop, cases in parallel.

The same scheme as the NumPy engine of ``wingstore.analysis.simulate`` — the
linear recursion xⁿ⁺¹ = Φ xⁿ + Γ f^{n+½}, the nonlinear force at the midpoint,
an extrapolated predictor, fixed-point corrections, Newton's method where the
fixed point has not converged — written as plain loops over a few cases of one
linear system at a time (the "lanes" of :func:`march`), so that their matrices
(Φ, Γ, the von Kármán factor: ~30 kB) stay in cache for the whole record, the
lane loop vectorises, and ``prange`` spreads the work units over the cores.  Chosen by measurement over the batched NumPy engine:
see ``benchmarks/run.py`` (both are timed there, with the per-case reference loop).
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

__all__ = ["march"]


@njit(cache=True, fastmath=False)
def _stress(xi, P, m, pq):
    """pq = P_m q and the generalised membrane stress s_m = qᵀ P_m q (returned)."""
    N = P.shape[1]
    s = 0.0
    for i in range(N):
        acc = 0.0
        for j in range(N):
            acc += P[m, i, j] * xi[j]
        pq[i] = acc
        s += acc * xi[i]
    return s


@njit(cache=True, fastmath=False)
def _force(xi, P, a, gap, k_s, literal, has_cubic, has_spring, out):
    """out = f_NL(ξ) = -F_N(q) - a f_s(aᵀξ) (see ``wingstore.nonlinear``)."""
    nd = xi.size
    R, N = P.shape[0], P.shape[1]
    for i in range(nd):
        out[i] = 0.0
    if has_cubic:
        pq = np.empty(N)
        for m in range(R):
            s = _stress(xi, P, m, pq)
            for i in range(N):
                out[i] -= 2.0 * s * pq[i]
    if has_spring:
        x = 0.0
        for i in range(nd):
            x += a[i] * xi[i]
        if literal:
            f = k_s * x if abs(x) >= gap else 0.0
        else:
            f = k_s * (x - min(max(x, -gap), gap))
        for i in range(nd):
            out[i] -= f * a[i]


@njit(cache=True, fastmath=False)
def _jacobian(xi, P, a, gap, k_s, has_cubic, has_spring, J):
    nd = xi.size
    R, N = P.shape[0], P.shape[1]
    for i in range(nd):
        for j in range(nd):
            J[i, j] = 0.0
    if has_cubic:
        pq = np.empty(N)
        for m in range(R):
            s = _stress(xi, P, m, pq)
            for i in range(N):
                for j in range(N):
                    J[i, j] -= 4.0 * pq[i] * pq[j] + 2.0 * s * P[m, i, j]
    if has_spring:
        x = 0.0
        for i in range(nd):
            x += a[i] * xi[i]
        if abs(x) > gap:
            for i in range(nd):
                for j in range(nd):
                    J[i, j] -= k_s * a[i] * a[j]


@njit(cache=True, fastmath={"contract"})
def _force_lanes(mid, act, k, Pf, a, gaps, k_s, literal, has_cubic, has_spring, wq, wpq, wfo, s):
    """:func:`_force` for the lanes ``act[:k]`` of ``mid`` (nd, L); returns their forces as a
    contiguous (nd, k) view of ``wfo`` (column j is lane ``act[j]``).

    Only the listed lanes are computed: they are gathered into the first k columns
    of the work arrays ``wq`` (nd, L), ``wpq`` (R·N, L), ``wfo`` (nd, L), viewed as
    contiguous (·, k) blocks, so that all P_m q of those lanes are one small GEMM
    (BLAS through ``np.dot``, ``Pf`` the von Kármán factor flattened to (R·N, N))
    and every other loop runs over the lanes innermost (SIMD).
    """
    nd = mid.shape[0]
    N = Pf.shape[1]
    R = Pf.shape[0] // N
    L = mid.shape[1]
    fk = wfo.ravel()[: nd * k].reshape((nd, k))
    if k == L:  # every lane (act is the identity): no gather
        qk = mid
    else:
        qk = wq.ravel()[: nd * k].reshape((nd, k))
        for i in range(nd):
            for j in range(k):
                qk[i, j] = mid[i, act[j]]
    for i in range(nd):
        for j in range(k):
            fk[i, j] = 0.0
    if has_cubic:
        pqk = wpq.ravel()[: R * N * k].reshape((R * N, k))
        np.dot(Pf, qk[:N], pqk)  # (R·N, k): P_m q for every m and lane
        for m in range(R):
            for j in range(k):
                s[j] = 0.0
            for i in range(N):
                for j in range(k):
                    s[j] += pqk[m * N + i, j] * qk[i, j]
            for i in range(N):
                for j in range(k):
                    fk[i, j] -= 2.0 * s[j] * pqk[m * N + i, j]
    if has_spring:
        for j in range(k):
            s[j] = 0.0
        for i in range(nd):
            for j in range(k):
                s[j] += a[i] * qk[i, j]  # x_s = aᵀξ
        for j in range(k):
            x = s[j]
            gap = gaps[act[j]]
            if literal:
                s[j] = k_s * x if abs(x) >= gap else 0.0
            else:
                s[j] = k_s * (x - min(max(x, -gap), gap))
        for i in range(nd):
            for j in range(k):
                fk[i, j] -= s[j] * a[i]
    return fk


@njit(cache=True, fastmath=False)
def _newton(x, xlin, mid, Gd, P, a, gap, k_s, literal, has_cubic, has_spring, f, work):
    """Newton on ξ_mid = ½(ξⁿ + ξ_lin + Γ_d f(ξ_mid)) for one case (1-D arrays); leaves f = f(ξ_mid)."""
    nd = mid.size
    base = 0.5 * (x + xlin)
    res = np.empty(nd)
    J = np.empty((nd, nd))
    M = np.empty((nd, nd))
    for _ in range(20):
        _force(mid, P, a, gap, k_s, literal, has_cubic, has_spring, f)
        work[0] += 1
        big = 1e-12
        for i in range(nd):
            acc = 0.0
            for j in range(nd):
                acc += Gd[i, j] * f[j]
            res[i] = mid[i] - base[i] - 0.5 * acc
            big = max(big, abs(mid[i]))
        done = True
        for i in range(nd):
            if abs(res[i]) > 1e-12 * big:
                done = False
        if done:
            break
        _jacobian(mid, P, a, gap, k_s, has_cubic, has_spring, J)
        work[1] += 1
        for i in range(nd):
            for j in range(nd):
                acc = 0.0
                for k in range(nd):
                    acc += Gd[i, k] * J[k, j]
                M[i, j] = (1.0 if i == j else 0.0) - 0.5 * acc
        delta = np.linalg.solve(M, res)
        for i in range(nd):
            mid[i] -= delta[i]
    _force(mid, P, a, gap, k_s, literal, has_cubic, has_spring, f)
    work[0] += 1


@njit(cache=True, fastmath={"contract"})
def _record(rec, cases, alive, k, x, x_prev, psi_tip, psi_acc, off, d0, N, h, dt, has_store, with_accel, buf):
    """Sample k of every live lane: w_tip/h, ẇ_tip/h, β, β̇ [deg, deg/s], accelerometer [m/s²].

    The sums over modes run with the lane loop innermost, into ``buf`` (3, L).
    """
    L = x.shape[1]
    for r in range(3):
        for lane in range(L):
            buf[r, lane] = 0.0
    for i in range(N):
        pt = psi_tip[i]
        pa = psi_acc[i] / dt
        for lane in range(L):
            buf[0, lane] += pt * x[d0 + i, lane]
            buf[1, lane] += pt * x[off + i, lane]
            buf[2, lane] += pa * (x[off + i, lane] - x_prev[off + i, lane])
    for lane in range(L):
        c = cases[lane]
        if c < 0 or not alive[lane]:
            continue
        rec[0, c, k] = buf[0, lane] / h
        rec[1, c, k] = buf[1, lane] / h
        if has_store:
            rec[2, c, k] = np.degrees(x[d0 + N, lane])
            rec[3, c, k] = np.degrees(x[off + N, lane])
        if with_accel:
            rec[4, c, k] = buf[2, lane]


@njit(parallel=True, cache=True, fastmath={"contract"})
def march(Phi, Gam, unit_group, unit_cases, P, A, gaps, k_s, literal, has_cubic, has_spring, X0, steps,
          record_every, check, psi_tip, psi_acc, dts, h, corrections, newton_tol, f_ref, max_tip, max_beta, off, N,
          has_store, rec, status, last_ok, work):
    """March every case; fills ``rec`` (5, n_cases, n_rec) float32, ``status`` (1: diverged), ``last_ok``.

    Work units: up to L cases of one group (same Φ, Γ, Δt and number of steps),
    ``unit_cases`` (U, L) with -1 padding.  A unit's cases march in lock-step as
    the lanes of (n, L) arrays, the lane loop innermost so that it compiles to
    SIMD; units run in parallel (``prange``).  Per step: predictor
    f = 2 f^{n-½} - f^{n-3/2}; up to ``corrections + 1`` midpoint evaluations, a
    lane freezing its force once it changes by at most ``newton_tol`` x
    max(|f|, ``f_ref``); Newton's method (per lane) where it has not.

    ``work[c]`` counts (force evaluations, Jacobian evaluations) of case c, so
    the benchmark counts the floating-point work actually done.
    ``off`` is the index of the first velocity entry (the number of aerodynamic
    states); velocities are x[off:off+nd], displacements x[off+nd:off+2nd].
    """
    n = X0.shape[1]
    nd = Gam.shape[2]
    L = unit_cases.shape[1]
    for u in prange(unit_cases.shape[0]):
        g = unit_group[u]
        a = A[g]
        dt = dts[g]
        d0 = off + nd
        x = np.zeros((n, L))
        Ph = np.ascontiguousarray(Phi[g])
        Gm = np.ascontiguousarray(Gam[g])
        Gd = np.ascontiguousarray(Gam[g, d0:d0 + nd, :])
        Pf = np.ascontiguousarray(P.reshape(P.shape[0] * P.shape[1], P.shape[2]))
        wq = np.empty((nd, L))  # work arrays of _force_lanes
        wpq = np.empty((Pf.shape[0], L))
        wfo = np.empty((nd, L))
        xlin = np.empty((n, L))
        xn = np.empty((n, L))
        gf = np.empty((nd, L))
        act = np.empty(L, dtype=np.int64)
        scale = np.empty(L)
        change = np.empty(L)
        rbuf = np.empty((3, L))
        f = np.empty((nd, L))
        f_old = np.empty((nd, L))
        f_prev = np.empty((nd, L))
        f_prev2 = np.empty((nd, L))
        mid = np.empty((nd, L))
        sl = np.empty(L)
        gl = np.zeros(L)
        alive = np.zeros(L, dtype=np.bool_)
        done = np.zeros(L, dtype=np.bool_)
        wl = np.zeros((L, 2), dtype=np.int64)
        nsteps = 0
        for lane in range(L):
            c = unit_cases[u, lane]
            if c >= 0:
                alive[lane] = True
                gl[lane] = gaps[c]
                nsteps = steps[c]
                for i in range(n):
                    x[i, lane] = X0[c, i]
        cases_u = unit_cases[u]
        pt, pa = psi_tip[g], psi_acc[g]
        # record 0 (no acceleration yet) and the first force
        _record(rec, cases_u, alive, 0, x, x, pt, pa, off, d0, N, h, dt, has_store, False, rbuf)
        for i in range(nd):
            for lane in range(L):
                mid[i, lane] = x[d0 + i, lane]
        for lane in range(L):
            act[lane] = lane
        f_prev[:, :] = _force_lanes(mid, act, L, Pf, a, gl, k_s, literal, has_cubic, has_spring, wq, wpq, wfo, sl)
        f_prev2[:, :] = f_prev
        for step in range(1, nsteps + 1):
            np.dot(Ph, x, xlin)
            for i in range(nd):
                for lane in range(L):
                    f[i, lane] = 2.0 * f_prev[i, lane] - f_prev2[i, lane]
            for lane in range(L):
                done[lane] = not alive[lane]
            for it in range(max(1, corrections) + 1):
                # the lanes still iterating: only their forces are evaluated
                k = 0
                for lane in range(L):
                    if not done[lane]:
                        act[k] = lane
                        k += 1
                if k == 0:
                    break
                np.dot(Gd, f, gf)
                for i in range(nd):
                    r = d0 + i
                    for lane in range(L):
                        mid[i, lane] = 0.5 * (x[r, lane] + xlin[r, lane] + gf[i, lane])
                fk = _force_lanes(mid, act, k, Pf, a, gl, k_s, literal, has_cubic, has_spring, wq, wpq, wfo, sl)
                for j in range(k):
                    scale[j] = f_ref
                    change[j] = 0.0
                for i in range(nd):
                    for j in range(k):
                        v = fk[i, j]
                        lane = act[j]
                        scale[j] = max(scale[j], abs(v))
                        change[j] = max(change[j], abs(v - f[i, lane]))
                        f[i, lane] = v
                all_done = True
                for j in range(k):
                    lane = act[j]
                    wl[lane, 0] += 1
                    if change[j] <= newton_tol * scale[j]:
                        done[lane] = True
                    else:
                        all_done = False
                if all_done:
                    break
            for lane in range(L):
                if not done[lane]:
                    _newton(x[d0:d0 + nd, lane].copy(), xlin[d0:d0 + nd, lane].copy(), mid[:, lane].copy(),
                            Gd, P, a, gl[lane], k_s, literal, has_cubic, has_spring,
                            f_old[:, lane], wl[lane])
                    for i in range(nd):
                        f[i, lane] = f_old[i, lane]
            np.dot(Gm, f, xn)
            for i in range(n):
                for lane in range(L):
                    xn[i, lane] += xlin[i, lane]
            f_prev2[:, :] = f_prev
            f_prev[:, :] = f
            if step % record_every == 0:
                _record(rec, cases_u, alive, step // record_every, xn, x, pt, pa, off, d0, N, h, dt, has_store, True,
                        rbuf)
            x, xn = xn, x
            if step % check == 0:
                k = step // record_every
                for lane in range(L):
                    c = unit_cases[u, lane]
                    if c < 0 or not alive[lane]:
                        continue
                    t = rec[0, c, k]
                    bad = (not np.isfinite(t)) or abs(t) > max_tip
                    if has_store and abs(rec[2, c, k]) > max_beta:
                        bad = True
                    if bad:  # stop the case: zero its lane, keep the others marching
                        status[c] = 1
                        last_ok[c] = max(0, k - check // record_every)
                        alive[lane] = False
                        for i in range(n):
                            x[i, lane] = 0.0
                        for i in range(nd):
                            f_prev[i, lane] = 0.0
                            f_prev2[i, lane] = 0.0
        for lane in range(L):
            c = unit_cases[u, lane]
            if c >= 0:
                work[c, 0] = wl[lane, 0]
                work[c, 1] = wl[lane, 1]
