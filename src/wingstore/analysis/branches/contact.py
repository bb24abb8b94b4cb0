"""Exact Fourier integrals of the freeplay spring along an orbit (the contact sets against ±δ).

The spring f = -k a (x_s - clip(x_s, -δ, δ)), x_s = aᵀξ, is piecewise linear in the
midpoint displacement: the crossings of x_s(ψ) = ±δ are located (grid bracketing and a
safeguarded Newton on the trigonometric polynomial) and the Fourier integrals of the
indicator of each contact region are evaluated in closed form
(``wingstore.analysis.branches.harmonic``, force harmonics).
"""

from __future__ import annotations

import cmath
import math

import numpy as np
from numba import njit

__all__ = []


def _contact(s: np.ndarray, gap: float, n_grid: int, extremes: bool = False):
    """Exact contact sets of x(ψ) = Σ_{|k|≤H} s_k e^{ikψ} (s: k = 0…H) against ±gap.

    Returns (χ⁺, χ⁻, x_min, x_max): χ^±_p = (1/2π) ∫_{x ≷ ±gap} e^{-ipψ} dψ for p = -2H…2H,
    and the extreme values of x over the period.
    """
    H = s.size - 1
    k = np.arange(H + 1)
    psi = 2 * np.pi * np.arange(n_grid) / n_grid
    X = np.zeros(n_grid // 2 + 1, complex)
    X[: H + 1] = s * n_grid
    x = np.fft.irfft(X, n=n_grid)
    w = 2.0 * s.copy()
    w[0] = s[0].real

    def ev(p, deriv=0):
        e = np.exp(1j * np.outer(p, k))
        if deriv:
            return (e * (1j * k) ** deriv) @ w
        return e @ w

    # extremes (for grazing): grid extremum refined by Newton on x'(ψ) = 0
    ext = []
    for j in (int(np.argmax(x)), int(np.argmin(x))) if extremes else ():
        p = np.array([psi[j]])
        for _ in range(8):
            d1, d2 = ev(p, 1).real, ev(p, 2).real
            if d2[0] == 0:
                break
            step = -d1 / d2
            if abs(step[0]) > 2 * np.pi / n_grid:
                break
            p = p + step
        ext.append(float(ev(p).real[0]))
    x_max, x_min = (max(ext[0], x.max()), min(ext[1], x.min())) if extremes else (x.max(), x.min())
    chp = np.zeros(4 * H + 1, complex)
    chm = np.zeros(4 * H + 1, complex)
    _indicator(x, w, gap, 1.0, chp)
    _indicator(x, w, -gap, -1.0, chm)
    return chp, chm, x_min, x_max


@njit(cache=True, nogil=True, error_model="numpy")
def _indicator(x, w, level, sign, chi):
    """χ_p = (1/2π) ∫_{g > 0} e^{-ipψ} dψ, p = -2H…2H, into ``chi``, where g(ψ) = sign (x(ψ) - level),
    x(ψ) = Re Σ_k w_k e^{ikψ} (w_0 real, w_k = 2 s_k), sampled on the grid ψ_j = 2πj/n as ``x``.

    Each sign change of g between neighbouring samples brackets one crossing, located by a safeguarded Newton
    step on the trigonometric polynomial (bisection where Newton leaves the bracket) to 1e-12 rad or
    |g| ≤ 1e-15 Σ|w|; the contact intervals (entry, exit) between successive crossings are integrated in closed
    form.  Compiled: the arrays are a few dozen entries, so the NumPy form of the same steps spent almost all of
    its time in per-call overhead.
    """
    n = x.size
    H = w.size - 1
    dpsi = 2.0 * np.pi / n
    tiny = 0.0
    for k in range(H + 1):
        tiny += abs(w[k])
    tiny *= 1e-15
    for i in range(chi.size):
        chi[i] = 0.0
    roots = np.empty(n)
    up = np.empty(n, dtype=np.bool_)
    nr = 0
    for j in range(n):
        g = sign * (x[j] - level)
        gn = sign * (x[(j + 1) % n] - level)
        if (g > 0) == (gn > 0):
            continue
        a = 2.0 * np.pi * j / n
        b = a + dpsi
        ga = g
        r = a + (b - a) * ga / (ga - gn)
        for _ in range(40):
            v = 0.0
            dv = 0.0
            for k in range(H + 1):
                c, s = math.cos(k * r), math.sin(k * r)
                v += w[k].real * c - w[k].imag * s
                dv -= k * (w[k].real * s + w[k].imag * c)
            gr, dg = sign * (v - level), sign * dv
            if (gr > 0) == (ga > 0):
                a, ga = r, gr
            else:
                b = r
            rn = r - gr / dg
            if not math.isfinite(rn) or rn <= a or rn >= b:
                rn = 0.5 * (a + b)
            done = abs(rn - r) < 1e-12 or abs(gr) <= tiny
            if abs(gr) > tiny:
                r = rn
            if done:
                break
        roots[nr] = r
        up[nr] = gn > 0  # entering the region at r
        nr += 1
    if nr == 0:
        if sign * (x[0] - level) > 0:
            chi[2 * H] = 1.0
        return
    first = 0
    while not up[first]:
        first += 1
    # the crossings alternate: from the first entry, each entry is followed by its exit
    for i in range(0, nr, 2):
        start = roots[(first + i) % nr]
        end = roots[(first + i + 1) % nr]
        if end < start:
            end += 2.0 * np.pi
        chi[2 * H] += end - start
        for q in range(1, 2 * H + 1):
            e = (cmath.exp(-1j * q * end) - cmath.exp(-1j * q * start)) / (-1j * q)
            chi[2 * H + q] += e
            chi[2 * H - q] += e.conjugate()
    for i in range(chi.size):
        chi[i] /= 2.0 * np.pi
