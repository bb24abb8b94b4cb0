"""The batched time-marching engine: one problem object, one scheme, compiled (numba).

Scheme (``docs/model.md``, time marching).  The linear part is the trapezoidal /
lattice recursion of ``wingstore.coupling``, xⁿ⁺¹ = Φ xⁿ + Γ f^{n+½}; the nonlinear
generalised force is evaluated at the midpoint ξ^{n+½} = ½(ξⁿ + ξⁿ⁺¹), which makes
the step the implicit midpoint rule: second order, symplectic, and for the undamped
structure without air its energy error stays bounded.  The implicit equation

    ξ_mid = ½ (ξⁿ + ξ_lin + Γ_d f(ξ_mid)),     ξ_lin = (Φ xⁿ)_d,

is solved per case by fixed-point iteration — predictor f = 2 f^{n−½} − f^{n−3/2},
then up to ``corrections`` further evaluations, a case freezing its force once it
changes by at most ``newton_tol`` × max(|f|, f_ref) — and, where that has not
converged (large amplitudes stiffen the plate until the iteration no longer
contracts), by Newton's method on the same equation — the chord method: each case
keeps its factorised Newton matrix I − ∂f/∂f_trial from step to step and renews it
when an iteration fails to cut the residual tenfold, the matrix formed by forward
differences of the force (n_dof rows in one batched call; the step's state is
linear in the trial force, so the quotients carry the stiffness, the velocity and
the inertia dependence alike).  The force is the one definition in
``wingstore.forcelaws``; nothing else is compiled into the step.

Batching.  A work unit holds up to ``LANES`` cases (its lanes, one row of its (L, n)
state each).  Lanes may belong to different linear systems (a store location and a
speed: a *group*): the unit's lanes are sorted by group, the linear part is one small
GEMM per group block (as are the trial states Γ_s f of an iteration, when at least a
quarter of the lanes iterate), and the plate force of every still-iterating lane of
the unit is one GEMM per degree of the plate law, which all groups share.  So a study
of many speeds with few cases each — the paper's — runs with full-width force
products, not one narrow unit per speed.  Groups are ordered by speed so a unit's lanes need similar
numbers of steps (Δt = Δx/U).

Specialisation.  The kernel is compiled once per plate theory, on first use: the parts of the plate law a
theory lacks are ``None`` in its :class:`~wingstore.forcelaws.PlateLaw`, a different type to numba, which prunes
the code that would read them (the von Kármán kernel holds no sextic and no inertia, and nothing of the
large-deflection kernel is compiled or loaded by a von Kármán run); a march without the plate force has the
von Kármán law's types (``wingstore.forcelaws.plate_law``) and shares that kernel.  With ``Problem.profile`` the
kernel adds the processor cycles of its stages (:data:`STAGES`) to ``State.cycles`` (``benchmarks/run.py`` prints
the split); the timers are compiled only then (:func:`advance`'s ``cycles`` argument, None otherwise).

Time slices.  :func:`march` advances every unit by a slice of steps per call of the
compiled kernel (``nogil``), the units of a slice spread over threads, the slice
length adapted to ~0.25 s; between slices it reports progress and can be
interrupted (Ctrl-C acts within a slice, and a cooperative ``stop`` event too).
The state lives in :class:`State` between slices, so a march can be resumed,
inspected or modified (the Lyapunov estimator renormalises a perturbed lane there).

Stores.  Each of the S stores has its own freeplay spring (its spring vector, gap, stiffness and law: the
loop over stores in ``wingstore.forcelaws.nonlinear_force_rows``) and its own pitch β_s, recorded in its own
channels (:func:`channels`), as are the named sensors' displacement and acceleration.

Divergence.  After every step each case is checked: a non-finite state, |w_tip| >
``max_tip_over_h`` h or any store's |β| > ``max_beta_deg`` stops it with status ``diverged``;
its record ends at the last sample before that, never padded with NaN.
"""

from __future__ import annotations

import math
import time
from concurrent.futures import ThreadPoolExecutor
from typing import NamedTuple

import numpy as np
from llvmlite import ir
from numba import njit, types
from numba.core import cgutils
from numba.extending import intrinsic

from ..forcelaws import PlateLaw, force_work, nonlinear_force_rows
from ..threads import one_blas_thread

__all__ = ["LANES", "Problem", "State", "new_state", "march", "advance", "counted_flops", "CHANNELS", "channels"]

#: cases per work unit (rows of its GEMMs)
LANES = 64
#: recorded channels: w_tip/h, ẇ_tip/h [1/s], β [deg], β̇ [deg/s], acceleration at (c, c/2) [m/s²]
CHANNELS = ("tip", "tip_rate", "beta", "beta_rate", "accel")


def channels(n_stores: int, n_sensors: int) -> tuple[str, ...]:
    """Every recorded channel: :data:`CHANNELS` (``beta``: the first store's), then the other stores' pitch
    (``beta:1`` …, [deg]) and pitch rates (``beta_rate:1`` …, [deg/s]), then each sensor's displacement
    (``w:0`` …, [m]) and acceleration (``a:0`` …, [m/s²])."""
    more = max(n_stores - 1, 0)
    return (CHANNELS + tuple(f"beta:{k + 1}" for k in range(more)) + tuple(f"beta_rate:{k + 1}" for k in range(more))
            + tuple(f"w:{k}" for k in range(n_sensors)) + tuple(f"a:{k}" for k in range(n_sensors)))


#: the kernel's stages, timed when ``Problem.profile`` is set (:func:`stage_split`)
STAGES = ("aerodynamics", "solve", "force", "record")


@intrinsic
def _cycles(typingctx):
    """The processor's cycle counter (``llvm.readcyclecounter``): the stage timers' clock."""
    def codegen(context, builder, signature, args):
        fn = cgutils.get_or_insert_function(builder.module, ir.FunctionType(ir.IntType(64), []),
                                            "llvm.readcyclecounter")
        return builder.call(fn, [])
    return types.int64(), codegen


@njit(cache=True, nogil=True, error_model="numpy", no_cfunc_wrapper=True)
def _tick(cycles, stage, since):
    """Add the cycles from ``since`` to now to ``stage``; returns now."""
    now = _cycles()
    cycles[stage] += now - since
    return now


class Problem(NamedTuple):
    """Everything the kernel reads (immutable during a march)."""

    PhiT: np.ndarray  #: (G, n, n) Φᵀ of each group
    GamT: np.ndarray  #: (G, nd, n) Γᵀ
    GsT: np.ndarray  #: (G, nd, 2 nd) the structural (velocity, displacement) rows of Γ, transposed
    law: PlateLaw  #: the plate's nonlinearity (``wingstore.forcelaws``; empty without it)
    A: np.ndarray  #: (C, S, nd) spring vector of each case's stores (S = 1, zeros, without a store)
    gaps: np.ndarray  #: (C, S) [m]
    steps: np.ndarray  #: (C,) steps to march
    unit_cases: np.ndarray  #: (U, L) case of each lane, -1 for none
    lane_group: np.ndarray  #: (U, L) group of each lane
    block_start: np.ndarray  #: (U, L + 1) first lane of each group block of a unit
    block_group: np.ndarray  #: (U, L) group of each block
    n_blocks: np.ndarray  #: (U,)
    psi_tip: np.ndarray  #: (N,)
    psi_acc: np.ndarray  #: (N,)
    psi_sensors: np.ndarray  #: (M, N) ψ at the named sensors (M may be 0)
    dts: np.ndarray  #: (G,) [s]
    n_aero: int
    N: int
    has_store: bool
    n_stores: int  #: S (its pitches are the last S displacements)
    has_plate: bool
    has_spring: bool
    literal: np.ndarray  #: (S,) bool: each store's law is eq 20 read literally
    k_s: np.ndarray  #: (S,) [N/m]
    h: float
    f_ref: float
    newton_tol: float
    newton_residual: float
    max_tip: float  #: [h]
    max_beta: float  #: [rad]
    record_every: int
    corrections: int
    newton_iterations: int
    profile: bool = False  #: accumulate the cycles of each stage (:data:`STAGES`) in ``State.cycles``


class State(NamedTuple):
    """What changes during a march; every array is owned by one march."""

    X: np.ndarray  #: (U, L, n) state of every lane
    F1: np.ndarray  #: (U, L, nd) f^{n-½}
    F2: np.ndarray  #: (U, L, nd) f^{n-3/2}
    alive: np.ndarray  #: (U, L) still marching
    step: np.ndarray  #: (U,) steps done
    rec: np.ndarray  #: (channels, C, n_rec) float32 records (:func:`channels`)
    status: np.ndarray  #: (C,) 0 ok, 1 diverged
    last: np.ndarray  #: (C,) index of the last valid record sample
    work: np.ndarray  #: (C, 2) force and Jacobian evaluations
    LU: np.ndarray  #: (U, L, nd, nd) each lane's factorised Newton matrix (the chord method)
    PIV: np.ndarray  #: (U, L, nd) its pivots
    has_lu: np.ndarray  #: (U, L) whether it exists
    rprev: np.ndarray  #: (U, L) the lane's last Newton residual
    X_end: np.ndarray  #: (C, n) state at each case's last step (or where it diverged)
    cycles: np.ndarray  #: (4,) int64 processor cycles per stage (:data:`STAGES`) when ``Problem.profile`` is set


@njit(cache=True, nogil=True, error_model="numpy", no_cfunc_wrapper=True)
def _lu_factor(M, piv):
    """LU factorisation in place with partial pivoting (row swaps in ``piv``) of a small dense M.

    Written here rather than through ``np.linalg``: numba's LAPACK binding alone costs ~4 s of compile
    time on a fresh install, for an n_dof x n_dof (11 x 11) system.
    """
    n = M.shape[0]
    for k in range(n):
        p = k
        big = abs(M[k, k])
        for i in range(k + 1, n):
            if abs(M[i, k]) > big:
                big = abs(M[i, k])
                p = i
        piv[k] = p
        if p != k:
            for j in range(n):
                M[k, j], M[p, j] = M[p, j], M[k, j]
        pv = M[k, k] if M[k, k] != 0.0 else 1e-300
        for i in range(k + 1, n):
            m = M[i, k] / pv
            M[i, k] = m
            if m != 0.0:
                for j in range(k + 1, n):
                    M[i, j] -= m * M[k, j]


@njit(cache=True, nogil=True, error_model="numpy", no_cfunc_wrapper=True)
def _lu_solve(M, piv, r, out):
    """out = M⁻¹ r from :func:`_lu_factor`'s M and piv (r is overwritten)."""
    n = r.size
    for k in range(n):
        p = piv[k]
        if p != k:
            r[k], r[p] = r[p], r[k]
        for i in range(k + 1, n):
            r[i] -= M[i, k] * r[k]
    for i in range(n - 1, -1, -1):
        acc = r[i]
        for j in range(i + 1, n):
            acc -= M[i, j] * out[j]
        out[i] = acc / (M[i, i] if M[i, i] != 0.0 else 1e-300)


@njit(cache=True, nogil=True, error_model="numpy", no_cfunc_wrapper=True)
def _trial(j, lane, sv, G, dh, di, bd, bv, ba, idt, nd, q, qv, qa, inertia):
    """Row j of the step's state under a trial force f: the midpoint displacements ``q`` and, where the plate has
    the inertia (``inertia`` not None, else that code is not compiled), the velocities ``qv`` and accelerations
    ``qa`` = (ξ̇ⁿ⁺¹ − ξ̇ⁿ)/Δt.

    ``sv`` (2 nd) is [Γ_v f | Γ_d f] (the structural rows of Γ f), ``bd``, ``bv``, ``ba`` the lane's parts of the
    step that do not depend on f; ``dh`` ≠ 0 adds ``dh`` × the trial force's component ``di`` (a difference
    quotient of the Newton matrix; ``G`` the lane's Γ_sᵀ)."""
    if dh == 0.0:
        for i in range(nd):
            q[j, i] = bd[lane, i] + 0.5 * sv[nd + i]
    else:
        for i in range(nd):
            q[j, i] = bd[lane, i] + 0.5 * (sv[nd + i] + dh * G[di, nd + i])
    if inertia is not None:
        for i in range(nd):
            av = sv[i] + dh * G[di, i]
            qv[j, i] = bv[lane, i] + 0.5 * av
            qa[j, i] = ba[lane, i] + av * idt


def work_arrays(p: Problem) -> tuple:
    """One thread's work arrays for :func:`advance`: the force law's for L rows and for the n_dof rows of the
    Newton matrix's difference quotients."""
    return force_work(p.law, p.unit_cases.shape[1]), force_work(p.law, p.GamT.shape[1])


@njit(cache=True, nogil=True, error_model="numpy", no_cfunc_wrapper=True)
def advance(p, s, units, max_steps, work, jwork, cycles=None):
    """Advance each unit of ``units`` by up to ``max_steps`` steps (or until all its lanes end); ``work``, ``jwork``
    from :func:`work_arrays` (one pair per thread); ``cycles`` (``State.cycles``) accumulates the processor cycles
    of each stage (:data:`STAGES`) — an argument, so that without it (left out) numba compiles no timer code.

    One function on purpose: every separately compiled function that calls the step costs seconds of
    compile time on a fresh install.
    """
    L = p.unit_cases.shape[1]
    n = p.PhiT.shape[1]
    nd = p.GamT.shape[1]
    N = p.N
    off = p.n_aero
    d0 = off + nd
    xlin = np.empty((L, n))
    xn = np.empty((L, n))
    gf = np.empty((L, n))
    f = np.empty((L, nd))
    q = np.empty((L, nd))
    qv = np.empty((L, nd))
    qa = np.empty((L, nd))
    S = p.A.shape[1]
    ag = np.empty((L, S, nd))
    gg = np.empty((L, S))
    fk = np.empty((L, nd))
    act = np.empty(L, dtype=np.int64)
    bd = np.empty((L, nd))
    bv = np.empty((L, nd))
    ba = np.empty((L, nd))
    inertia = p.law.inertia
    stage = np.empty(4, dtype=np.int64)  # the stages' indices (variables, not literals: one compiled _tick)
    for i in range(4):  # (a loop, not np.arange: one compiled function less)
        stage[i] = i
    zero = stage[0]
    # Newton's work arrays (the rows of the difference quotients)
    qJ = np.empty((nd, nd))
    qvJ = np.empty((nd, nd))
    qaJ = np.empty((nd, nd))
    agJ = np.empty((nd, S, nd))
    ggJ = np.empty((nd, S))
    fJ = np.empty((nd, nd))
    S2 = np.empty((L, 2 * nd))
    for lane in range(L):  # zeros (a loop, not np.zeros: one compiled function less)
        for i in range(2 * nd):
            S2[lane, i] = 0.0
    res = np.empty(nd)
    delta = np.empty(nd)
    fo = np.empty(nd)
    for ui in range(units.size):
        u = units[ui]
        x = s.X[u]
        F1 = s.F1[u]
        F2 = s.F2[u]
        alive = s.alive[u]
        LU, PIV, fresh, rprev = s.LU[u], s.PIV[u], s.has_lu[u], s.rprev[u]
        st = s.step[u]
        for _ in range(max_steps):
            running = False
            for lane in range(L):
                if alive[lane]:
                    running = True
            if not running:
                break
            st += 1
            tc = _cycles() if cycles is not None else 0
            for b in range(p.n_blocks[u]):
                lo, hi = p.block_start[u, b], p.block_start[u, b + 1]
                np.dot(x[lo:hi], p.PhiT[p.block_group[u, b]], xlin[lo:hi])
            if cycles is not None:
                tc = _tick(cycles, stage[0], tc)
            # predictor f = 2 f^{n-1/2} - f^{n-3/2}; the parts of the step's state that do not depend on f
            k = 0
            for lane in range(L):
                if not alive[lane]:
                    for i in range(nd):
                        f[lane, i] = 0.0
                    continue
                act[k] = lane
                k += 1
                idt = 1.0 / p.dts[p.lane_group[u, lane]]
                for i in range(nd):
                    f[lane, i] = 2.0 * F1[lane, i] - F2[lane, i]
                    bd[lane, i] = 0.5 * (x[lane, d0 + i] + xlin[lane, d0 + i])
                    bv[lane, i] = 0.5 * (x[lane, off + i] + xlin[lane, off + i])
                    ba[lane, i] = (xlin[lane, off + i] - x[lane, off + i]) * idt
            # Up to ``corrections + 1`` fixed-point iterations f = f_NL(state of the step under f), then Newton's
            # method on the force, in lock-step over the lanes not yet converged,
            # r(f) = f − f_NL(ξ_mid(f), ξ̇_mid(f), ξ̈(f)) = 0, started from the last iterate. One evaluation site for
            # both phases (each call site of the force law costs compile time on a fresh install).
            newton = False
            it = 0
            while k > 0:
                # S2[lane] = [Γ_v f | Γ_d f]: one small GEMM per group block when at least a quarter of the lanes
                # iterate (the others' rows come along) and the unit is one block or its blocks average four lanes
                # or more, else per iterating lane in axpy form (a unit of distinct systems — a clearance with the
                # store uncertain — would otherwise make a one-row GEMM call per lane, iterating or not)
                if 4 * k >= L and (p.n_blocks[u] == 1 or 4 * p.n_blocks[u] <= L):
                    for b in range(p.n_blocks[u]):
                        lo, hi = p.block_start[u, b], p.block_start[u, b + 1]
                        np.dot(f[lo:hi], p.GsT[p.block_group[u, b]], S2[lo:hi])
                else:
                    for j in range(k):
                        lane = act[j]
                        Gs = p.GsT[p.lane_group[u, lane]]
                        for i in range(2 * nd):
                            S2[lane, i] = 0.0
                        for l in range(nd):
                            fl = f[lane, l]
                            for i in range(2 * nd):
                                S2[lane, i] += fl * Gs[l, i]
                for j in range(k):
                    lane = act[j]
                    g = p.lane_group[u, lane]
                    _trial(j, lane, S2[lane], p.GsT[g], 0.0, zero, bd, bv, ba, 1.0 / p.dts[g], nd, q, qv, qa, inertia)
                    c = p.unit_cases[u, lane]
                    for r in range(S):  # the case's stores' springs
                        for i in range(nd):
                            ag[j, r, i] = p.A[c, r, i]
                        gg[j, r] = p.gaps[c, r]
                if cycles is not None:
                    tc = _tick(cycles, stage[1], tc)
                nonlinear_force_rows(q[:k], qv[:k], qa[:k], ag[:k], gg[:k], p.law, p.k_s, p.literal, p.has_plate,
                                     p.has_spring, fk[:k], work)
                if cycles is not None:
                    tc = _tick(cycles, stage[2], tc)
                kk = 0
                for j in range(k):
                    lane = act[j]
                    c = p.unit_cases[u, lane]
                    s.work[c, 0] += 1
                    if not newton:
                        scale = p.f_ref
                        change = 0.0
                        for i in range(nd):
                            v = fk[j, i]
                            scale = max(scale, abs(v))
                            change = max(change, abs(v - f[lane, i]))
                            f[lane, i] = v
                        if change > p.newton_tol * scale:
                            act[kk] = lane  # still iterating
                            kk += 1
                        continue
                    big = p.f_ref
                    rn = 0.0
                    for i in range(nd):
                        fo[i] = f[lane, i]
                        res[i] = fo[i] - fk[j, i]
                        big = max(big, abs(fk[j, i]))
                        rn = max(rn, abs(res[i]))
                        f[lane, i] = fk[j, i]  # if it ends here: the force of the last state
                    if rn <= p.newton_residual * big or it == p.newton_iterations:
                        continue
                    # the chord method: a lane keeps its factorised Newton matrix from step to step and renews it
                    # when an iteration does not cut the residual tenfold (measured at 20 h tip amplitude, 0.68,
                    # 30 m/s: force evaluations per step 11.3 -> 9.1 for the von Kármán plate, 12.8 -> 9.5 for the
                    # large-deflection one, against renewal only when the residual does not halve)
                    if not fresh[lane] or (it > 0 and rn > 0.1 * rprev[lane]):
                        # the Newton matrix I − ∂f_NL/∂f by forward differences of the one force law (nd rows in
                        # one call, step √ε × the force scale): the step's state is linear in f, so this carries
                        # the stiffness, damping and inertia parts alike
                        hf = 1.5e-8 * big
                        g = p.lane_group[u, lane]
                        for i in range(nd):  # S2[lane] still holds Γ_s f at the evaluated force fo
                            _trial(i, lane, S2[lane], p.GsT[g], hf, i, bd, bv, ba, 1.0 / p.dts[g], nd, qJ, qvJ, qaJ,
                                   inertia)
                            for r in range(S):
                                for l in range(nd):
                                    agJ[i, r, l] = p.A[c, r, l]
                                ggJ[i, r] = p.gaps[c, r]
                        if cycles is not None:
                            tc = _tick(cycles, stage[1], tc)
                        nonlinear_force_rows(qJ, qvJ, qaJ, agJ, ggJ, p.law, p.k_s, p.literal, p.has_plate,
                                             p.has_spring, fJ, jwork)
                        if cycles is not None:
                            tc = _tick(cycles, stage[2], tc)
                        s.work[c, 1] += 1
                        Ml = LU[lane]
                        for i in range(nd):
                            for l in range(nd):
                                Ml[l, i] = (1.0 if i == l else 0.0) - (fJ[i, l] - fk[j, l]) / hf
                        _lu_factor(Ml, PIV[lane])
                        fresh[lane] = True
                    rprev[lane] = rn
                    _lu_solve(LU[lane], PIV[lane], res, delta)
                    for i in range(nd):
                        f[lane, i] = fo[i] - delta[i]
                    act[kk] = lane  # still iterating
                    kk += 1
                k = kk
                it += 1
                if cycles is not None:
                    tc = _tick(cycles, stage[1], tc)
                if not newton and it > p.corrections:
                    newton = True  # the Newton iterations count from 0
                    it = 0
            for b in range(p.n_blocks[u]):
                lo, hi = p.block_start[u, b], p.block_start[u, b + 1]
                np.dot(f[lo:hi], p.GamT[p.block_group[u, b]], gf[lo:hi])
            if cycles is not None:
                tc = _tick(cycles, stage[0], tc)
            for lane in range(L):
                if not alive[lane]:
                    continue
                c = p.unit_cases[u, lane]
                g = p.lane_group[u, lane]
                finite = True
                for i in range(n):
                    v = xlin[lane, i] + gf[lane, i]
                    xn[lane, i] = v
                    if not math.isfinite(v):
                        finite = False
                tip = 0.0
                tipd = 0.0
                acc = 0.0
                for i in range(N):
                    tip += p.psi_tip[i] * xn[lane, d0 + i]
                    tipd += p.psi_tip[i] * xn[lane, off + i]
                    acc += p.psi_acc[i] * (xn[lane, off + i] - x[lane, off + i])
                tip /= p.h
                beta = xn[lane, d0 + N] if p.has_store else 0.0
                bmax = 0.0
                for r in range(p.n_stores):  # every store's pitch within the bound
                    bmax = max(bmax, abs(xn[lane, d0 + N + r]))
                bad = (not finite) or abs(tip) > p.max_tip or bmax > p.max_beta
                if bad:
                    s.status[c] = 1
                    alive[lane] = False
                    for i in range(n):
                        s.X_end[c, i] = x[lane, i]
                        x[lane, i] = 0.0
                    for i in range(nd):
                        F1[lane, i] = 0.0
                        F2[lane, i] = 0.0
                    continue
                if st % p.record_every == 0:
                    k = st // p.record_every
                    s.rec[0, c, k] = tip
                    s.rec[1, c, k] = tipd / p.h
                    if p.has_store:
                        s.rec[2, c, k] = math.degrees(beta)
                        s.rec[3, c, k] = math.degrees(xn[lane, off + N])
                    s.rec[4, c, k] = acc / p.dts[g]
                    ch = 5
                    for r in range(1, p.n_stores):  # the other stores' pitch and pitch rate
                        s.rec[ch + r - 1, c, k] = math.degrees(xn[lane, d0 + N + r])
                        s.rec[ch + p.n_stores - 1 + r - 1, c, k] = math.degrees(xn[lane, off + N + r])
                    ch += 2 * max(p.n_stores - 1, 0)
                    M_s = p.psi_sensors.shape[0]
                    for m in range(M_s):  # the named sensors' displacement [m] and acceleration [m/s²]
                        ws = 0.0
                        acs = 0.0
                        for i in range(N):
                            ws += p.psi_sensors[m, i] * xn[lane, d0 + i]
                            acs += p.psi_sensors[m, i] * (xn[lane, off + i] - x[lane, off + i])
                        s.rec[ch + m, c, k] = ws
                        s.rec[ch + M_s + m, c, k] = acs / p.dts[g]
                    s.last[c] = k
                for i in range(nd):
                    F2[lane, i] = F1[lane, i]
                    F1[lane, i] = f[lane, i]
                for i in range(n):
                    x[lane, i] = xn[lane, i]
                if st >= p.steps[c]:
                    alive[lane] = False
                    for i in range(n):
                        s.X_end[c, i] = x[lane, i]
            if cycles is not None:
                tc = _tick(cycles, stage[3], tc)
        s.step[u] = st


def new_state(p: Problem, X0: np.ndarray, F0: np.ndarray, rec0: np.ndarray) -> State:
    """The state at step 0: ``X0`` (C, n) initial states, ``F0`` (C, nd) their forces, ``rec0`` (channels, C) first
    samples."""
    U, L = p.unit_cases.shape
    n, nd = X0.shape[1], F0.shape[1]
    C = X0.shape[0]
    n_rec = int(p.steps.max()) // p.record_every + 1
    X = np.zeros((U, L, n))
    F = np.zeros((U, L, nd))
    live = p.unit_cases >= 0
    cases = np.where(live, p.unit_cases, 0)
    X[live] = X0[cases[live]]
    F[live] = F0[cases[live]]
    alive = live & (p.steps[cases] > 0)
    rec = np.zeros((len(channels(p.n_stores, p.psi_sensors.shape[0])), C, n_rec), dtype=np.float32)
    rec[:, :, 0] = rec0
    return State(X=X, F1=F, F2=F.copy(), alive=alive, step=np.zeros(U, dtype=np.int64), rec=rec,
                 status=np.zeros(C, dtype=np.int64), last=np.zeros(C, dtype=np.int64),
                 work=np.zeros((C, 2), dtype=np.int64), X_end=X0.copy(),
                 LU=np.zeros((U, L, nd, nd)), PIV=np.zeros((U, L, nd), dtype=np.int64),
                 has_lu=np.zeros((U, L), dtype=np.bool_), rprev=np.zeros((U, L)),
                 cycles=np.zeros(len(STAGES), dtype=np.int64))


def _threads() -> int:
    from numba import get_num_threads

    return max(1, get_num_threads())


def _split(units: np.ndarray, cost: np.ndarray, parts: int) -> list[np.ndarray]:
    """``units`` dealt into ``parts`` lists of similar total ``cost`` (largest first, to the lightest list)."""
    order = units[np.argsort(-cost[units], kind="stable")]
    bins = [[] for _ in range(parts)]
    load = np.zeros(parts)
    for u in order:
        b = int(np.argmin(load))
        bins[b].append(u)
        load[b] += cost[u]
    return [np.array(b, dtype=np.int64) for b in bins if b]


def march(p: Problem, s: State, *, progress=None, stop=None, target_seconds: float = 0.25,
          max_steps: int | None = None) -> State:
    """Run the kernel over ``s`` in time slices until every case has ended (or ``max_steps`` more steps).

    ``progress(fraction)`` is called after every slice; ``stop`` (a ``threading.Event``) ends the march
    early after the current slice, leaving ``s`` resumable.  BLAS is held to one thread meanwhile
    (``wingstore.threads``).
    """
    U, L = p.unit_cases.shape
    live = p.unit_cases >= 0
    unit_steps = np.where(live, p.steps[np.where(live, p.unit_cases, 0)], 0).max(axis=1)
    unit_cost = unit_steps * live.sum(axis=1)
    total = max(1, int(unit_cost.sum()))
    limit = None if max_steps is None else s.step + max_steps
    threads = _threads()
    works = [work_arrays(p) for _ in range(threads)]
    # the stage timers compiled only when profiling; otherwise the argument is left out, as every other caller
    # leaves it (an explicit None would be another specialisation than the omitted one)
    extra = (s.cycles,) if p.profile else ()
    chunk = 16
    pool = ThreadPoolExecutor(max_workers=threads) if threads > 1 else None
    try:
        with one_blas_thread():
            while True:
                todo = s.alive.any(axis=1)
                if limit is not None:
                    todo &= s.step < limit
                units = np.flatnonzero(todo)
                if units.size == 0:
                    break
                n = chunk if limit is None else int(min(chunk, (limit - s.step[units]).min()))
                t0 = time.perf_counter()
                parts = _split(units, (unit_steps - s.step).clip(0) * live.sum(axis=1), threads)
                if pool is None or len(parts) == 1:
                    for part in parts:
                        advance(p, s, part, n, *works[0], *extra)
                else:
                    futures = [pool.submit(advance, p, s, part, n, *works[t], *extra) for t, part in enumerate(parts)]
                    try:
                        for fut in futures:
                            fut.result()
                    except BaseException:
                        for fut in futures:  # let the slices in flight finish before unwinding
                            fut.cancel()
                            if not fut.cancelled():
                                fut.exception()
                        raise
                dt = time.perf_counter() - t0
                chunk = int(np.clip(chunk * target_seconds / max(dt, 1e-4), 8, 200_000))
                if progress is not None:
                    done = (np.minimum(s.step, unit_steps) * live.sum(axis=1)).sum()
                    progress(min(1.0, done / total))
                if stop is not None and stop.is_set():
                    break
    finally:
        if pool is not None:
            pool.shutdown(wait=True)
    return s


def counted_flops(p: Problem, s: State, cases_steps: int) -> float:
    """Floating-point operations the kernel did, from its own counters.

    Per case-step: Φx (2n²) and the update with Γf (2 n nd).  Per force evaluation: the step's state (4 nd²),
    the spring (4 nd) and the plate law — its pair products (npair; with the inertia 8 npair more), the GEMM of
    the pair coefficients (2 m npair, m = npair or 2 npair) and the scatter (4 npair); the sextic likewise over
    its triples (2 ntri, 2 ntri², 6 ntri).  Per Newton matrix: nd force evaluations (its difference quotients),
    2 nd² to form it and its LU factorisation (2/3 nd³); every Newton iteration's solve (2 nd²) is counted
    with it.
    """
    n = p.PhiT.shape[1]
    nd = p.GamT.shape[1]
    law = p.law
    per_eval = 4 * nd * nd + 4 * nd * max(p.n_stores, 1)
    if p.has_plate and law.Kq is not None:
        m, npair = law.Kq.shape
        per_eval += npair + 2 * m * npair + 4 * npair + (8 * npair if law.inertia is not None else 0)
    if p.has_plate and law.K6 is not None:
        ntri = law.K6.shape[0]
        per_eval += 2 * ntri + 2 * ntri * ntri + 6 * ntri
    evals, jacs = s.work.sum(axis=0)
    per_jac = nd * per_eval + 2 * nd * nd + 2 * nd**3 / 3 + 2 * nd * nd
    return float(cases_steps * (2 * n * n + 2 * n * nd) + evals * per_eval + jacs * per_jac)
