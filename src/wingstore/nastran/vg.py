"""V-g / V-f tables as Nastran prints them (FLUTTER SUMMARY), and the curves beside Nastran's.

:func:`flutter_summary` writes a :class:`~wingstore.nastran.pk.PKResult` in the layout of the FLUTTER SUMMARY
of a Nastran F06 (the MSC Aeroelastic Analysis User's Guide, PK method): one page per root (``POINT``), headed
by the Mach number, the density ratio ρ/RHOREF and the method, with the columns KFREQ (k = ω REFC/(2V)),
1./KFREQ, VELOCITY, DAMPING (g = 2 Re p / Im p), FREQUENCY [Hz] and the complex eigenvalue p (real, imaginary
[1/s]). The text is read back by the F06 reader (:func:`wingstore.nastran.f06.read_f06`), the same reader that
reads Nastran's own summary. :func:`plot_vg` draws V-g and V-f curves with the points of Nastran's summary
beside them; :func:`vg_crossings` finds where a root's damping rises through zero, for either.
"""

from __future__ import annotations

import numpy as np

__all__ = ["flutter_summary", "plot_vg", "vg_crossings", "reference_points", "nastran_crossings", "write_vg_outputs"]

#: Nastran prints 1./KFREQ of a zero reduced frequency as this number (the F06 of the BAH deck)
_INF_INVK = 9.9999996e24


def flutter_summary(res, *, mach: float = 0.0, density_ratio: float | None = None, rhoref: float | None = None,
                    modes=None, subcase: int = 1, title: str = "wingstore") -> str:
    """The FLUTTER SUMMARY pages of a PK sweep (text, Nastran's F06 layout).

    Parameters
    ----------
    res : PKResult
        The sweep (its ``eigenvalue``, ``kfreq``, ``damping``, ``frequency`` of shape (n_V, n_roots)).
    mach : float
        The Mach number printed in the header (the lattice is incompressible: it is only a label).
    density_ratio : float, optional
        ρ/RHOREF printed in the header; default ``res.density / rhoref`` (or ``res.density`` without ``rhoref``).
    rhoref : float, optional
        The reference density [kg/m³] of the deck.
    modes : sequence of int, optional
        The point numbers (default 1, 2, ...: root r is followed from mode r, as Nastran numbers its points).
    subcase : int
        The subcase printed above each page.
    title : str
        The first line of each page.
    """
    if res.eigenvalue is None:
        raise ValueError("res: the sweep holds no eigenvalues (made by an older pk_sweep)")
    ratio = density_ratio if density_ratio is not None else res.density / (rhoref or 1.0)
    n_roots = res.damping.shape[1]
    points = list(modes) if modes is not None else list(range(1, n_roots + 1))
    pages = []
    for r, point in zip(range(n_roots), points):
        lines = [f"1    {title:<60s}",
                 "      FLUTTER ANALYSIS",
                 f"0     PK METHOD{'SUBCASE ' + str(subcase):>103s}",
                 "0                                                       FLUTTER  SUMMARY",
                 "                         CONFIGURATION = WINGSTORE     XY-SYMMETRY = ASYMMETRIC     "
                 "XZ-SYMMETRY = SYMMETRIC",
                 f"       POINT = {point:4d}     MACH NUMBER = {mach:7.4f}     DENSITY RATIO = {ratio:11.4E}"
                 "     METHOD = PK",
                 "", "",
                 "       KFREQ            1./KFREQ         VELOCITY            DAMPING         FREQUENCY"
                 "            COMPLEX   EIGENVALUE"]
        for i, v in enumerate(res.velocity):
            k = float(res.kfreq[i, r])
            inv = 1.0 / k if k > 0 else _INF_INVK
            p = complex(res.eigenvalue[i, r])
            lines.append(f"     {k:9.4f}       {inv:14.7E}    {float(v):14.7E}    {float(res.damping[i, r]):14.7E}"
                         f"    {float(res.frequency[i, r]):14.7E}    {p.real:14.7E}    {p.imag:14.7E}")
        pages.append("\n".join(lines))
    return "\n".join(pages) + "\n"


def vg_crossings(velocity, damping, frequency, *, g_clear: float = 1e-3, f_min: float = 0.0) -> list:
    """(velocity, frequency) where damping rises through zero from below ``-g_clear``, interpolated linearly.

    ``velocity`` (n_V,), ``damping`` and ``frequency`` (n_V,) of one root; a root whose frequency is not above
    ``f_min`` [Hz] on both sides of the crossing (a rigid or divergence root, or one that turns real, where g is
    not defined) is left out. The clearance keeps round-off about g = 0 (Nastran
    prints ±1e-5 for roots that aerodynamics do not touch) from counting.
    """
    v, g, f = (np.asarray(a, dtype=float) for a in (velocity, damping, frequency))
    out = []
    for i in np.flatnonzero((g[:-1] < -g_clear) & (g[1:] >= 0) & (f[:-1] > f_min) & (f[1:] > f_min)):
        s = -g[i] / (g[i + 1] - g[i])
        out.append((float(v[i] + s * (v[i + 1] - v[i])), float(f[i] + s * (f[i + 1] - f[i]))))
    return out


def reference_points(points, density_ratio: float | None = None, mach: float | None = None) -> list:
    """The FLUTTER SUMMARY points of one density ratio and Mach number (all, where not given), by point."""
    sel = [p for p in points if (density_ratio is None or np.isclose(p.density_ratio, density_ratio))
           and (mach is None or np.isclose(p.mach, mach))]
    return sorted(sel, key=lambda p: p.point)


def plot_vg(res, ax=None, *, reference=None, roots=None):
    """V-g (top) and V-f (bottom) curves of a PK sweep, with a reference FLUTTER SUMMARY's points beside them.

    Parameters
    ----------
    res : PKResult
        The sweep; root r is drawn in the colour of Nastran's point r + 1.
    ax : pair of matplotlib axes, optional
        Where to draw (default a new figure with two axes sharing the velocity axis).
    reference : list of FlutterPoint, optional
        Nastran's summary points (:meth:`wingstore.nastran.f06.F06.flutter_points`), drawn as markers.
    roots : sequence of int, optional
        The roots to draw (default all).

    Returns
    -------
    matplotlib.figure.Figure
    """
    import matplotlib

    if ax is None:
        import matplotlib.pyplot as plt

        fig, ax = plt.subplots(2, 1, sharex=True, figsize=(7.0, 6.5))
    else:
        fig = ax[0].figure
    roots = list(range(res.damping.shape[1])) if roots is None else list(roots)
    colours = matplotlib.colormaps["tab10"]
    for j, r in enumerate(roots):
        c = colours(j % 10)
        ax[0].plot(res.velocity, res.damping[:, r], "-", color=c, label=f"mode {r + 1}")
        ax[1].plot(res.velocity, res.frequency[:, r], "-", color=c)
        if reference is not None and r < len(reference):
            p = reference[r]
            ax[0].plot(p.velocity, p.damping, "o", color=c, mfc="none", ms=4)
            ax[1].plot(p.velocity, p.frequency, "o", color=c, mfc="none", ms=4)
    ax[0].axhline(0.0, color="k", lw=0.6)
    ax[0].set_ylabel("damping g")
    ax[1].set_ylabel("frequency [Hz]")
    ax[1].set_xlabel("velocity [m/s]")
    title = f"PK, ρ = {res.density:.4g} kg/m³: lines wingstore"
    ax[0].set_title(title + (", circles Nastran" if reference is not None else ""))
    ax[0].legend(fontsize=7, ncol=2)
    return fig


def nastran_crossings(points, *, g_clear: float = 1e-3, f_min: float = 0.5) -> list:
    """(velocity, frequency, point) of every zero-damping rise in a FLUTTER SUMMARY's points, by velocity.

    ``f_min`` [Hz] leaves out the rigid roots and the zero-frequency divergence roots Nastran prints.
    """
    out = [(v, f, p.point) for p in points
           for v, f in vg_crossings(p.velocity, p.damping, p.frequency, g_clear=g_clear, f_min=f_min)]
    return sorted(out)


def write_vg_outputs(ac, fl: dict, *, summary=None, plot=None, reference=None) -> dict:
    """The files of ``import-nastran --flutter``: the FLUTTER SUMMARY text, the V-g figure, the reference's
    crossings (``fl`` is :func:`wingstore.nastran.pk.deck_flutter`'s result). Returns what to report."""
    from pathlib import Path

    mach = float(fl["mach"][0]) if fl["mach"] else 0.0
    out = {}
    ref_points = None
    if reference is not None:
        from .f06 import read_f06

        pts = read_f06(reference).flutter_points()
        out["reference"] = []
        ref_points = []
        for ratio in fl["density_ratios"]:
            sel = reference_points(pts, density_ratio=ratio, mach=mach)
            ref_points.append(sel)
            out["reference"].append({"density_ratio": ratio, "mach": mach, "points": len(sel),
                                     "crossings": [{"speed_m_s": v, "frequency_hz": f, "point": int(k)}
                                                   for v, f, k in nastran_crossings(sel)]})
    if summary is not None:
        text = "".join(res.summary(mach=mach, density_ratio=ratio, modes=[int(m) for m in ac.mode], subcase=j + 1)
                       for j, (res, ratio) in enumerate(zip(fl["results"], fl["density_ratios"])))
        Path(summary).write_text(text)
        out["summary"] = str(summary)
    if plot is not None:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        stem = Path(plot)
        files = []
        for j, res in enumerate(fl["results"]):
            path = stem if len(fl["results"]) == 1 else stem.with_name(f"{stem.stem}_{j + 1}{stem.suffix}")
            fig = plot_vg(res, reference=ref_points[j] if ref_points else None)
            fig.savefig(path, dpi=120)
            plt.close(fig)
            files.append(str(path))
        out["vg_plot"] = files
    return out
