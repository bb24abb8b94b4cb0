"""Figures and tables of any wing from its case file: ``wingstore report case.toml --out DIR``.

What makes sense for any wing, each drawn by the result object's own ``.plot`` (``wingstore.results``):

* ``modes.png``, ``frequencies.csv`` — the first plate mode shapes; the plate's and the wing/store frequencies;
* ``vg.png``, ``flutter.json`` — the V-g diagram and the linear flutter speed;
* ``boundary.png``, ``boundary.csv`` — the flutter speed over the (first) store's span station;
* ``amplitude.png``, ``lco.csv`` — the LCO amplitude against U/U_f, one line per gap (short records, I.C.1);
* ``history.png`` — one record (its history, spectrum and phase plane);
* ``bifurcation.png`` — the LCO branches with their stability (every store's freeplay spring);
* ``index.md`` — what was made, the settings, and why anything was left out.

Small and fast by default (a few speeds and gaps, 4 s records, 5 stations, 8 harmonics); a study that cannot
run for this wing (no store, no flutter in the speed range) is left
out with its one-line reason in ``index.md``.
"""

from __future__ import annotations

import json
import math
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..config import ConfigError

__all__ = ["CaseReport", "case_report"]


@dataclass(frozen=True, kw_only=True)
class CaseReport:
    """What :func:`case_report` wrote: the files (relative to ``out_dir``), the studies left out and why."""

    out_dir: Path
    files: tuple[str, ...]
    notes: tuple[str, ...]
    seconds: float


def _save(axes, path: Path) -> None:
    import matplotlib.pyplot as plt

    ax = axes[0] if isinstance(axes, (list, tuple, np.ndarray)) else axes
    fig = ax.figure
    fig.savefig(path, dpi=90)
    plt.close(fig)


def _stations(system, n: int) -> list[float]:
    """``n`` span stations of the first store between 5 % and 95 % of the semi-span where it fits on the wing and
    meets no other store."""
    cfg = system.config
    s = cfg.store
    out = []
    for y in np.linspace(0.05, 0.95, 4 * n):
        if cfg.planform.store_off_wing(float(y), s.chord_fraction, s.e2) is None:
            try:
                cfg.with_store_span(float(y))
            except ConfigError:
                continue
            out.append(round(float(y), 4))
    if len(out) <= n:
        return out
    return [out[int(round(k))] for k in np.linspace(0, len(out) - 1, n)]


def case_report(case_file, out_dir, *, model: str | None = None, speed_ratios=(0.8, 0.95, 1.05, 1.15, 1.3),
                gap_ratios=None, duration: float = 4.0, stations: int = 5, harmonics: int = 8,
                speed_range: tuple[float, float] = (2.0, 60.0)) -> CaseReport:
    """Write the figures and tables of the wing of ``case_file`` into ``out_dir``.

    Parameters
    ----------
    case_file
        A case file (TOML); ``model`` replaces its ``model`` key.
    speed_ratios
        U/U_f of the LCO amplitude curves.
    gap_ratios
        Gaps d = δ/h, one curve each (default: 0 and the file's gap, or 0 and 0.5).
    duration
        Record length [s] of every march.
    stations
        Store stations of the flutter boundary.
    harmonics
        Harmonics of the bifurcation diagram's harmonic balance.
    speed_range
        Speeds [m/s] of the flutter search.

    Returns
    -------
    CaseReport
    """
    import matplotlib

    matplotlib.use("Agg", force=False)
    from ..system import WingStore

    t0 = time.perf_counter()
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    ws = WingStore.from_case(case_file, model=model)
    files, notes = [], []

    def note(what: str, exc: Exception) -> None:
        notes.append(f"{what}: left out ({str(exc).splitlines()[0]})")

    modes = ws.modes()
    import matplotlib.pyplot as plt

    fig, axs = plt.subplots(1, 4, figsize=(17, 3.6))
    fig.subplots_adjust(left=0.04, right=0.97, bottom=0.16, wspace=0.5)
    for k, ax in enumerate(axs, start=1):
        modes.plot(ax=ax, mode=min(k, len(modes.plate_frequencies_hz)))
    _save(axs[0], out / "modes.png")
    rows = ["mode,plate_hz,wing_store_hz"]
    ws_f = modes.wing_store_frequencies_hz
    n = max(len(modes.plate_frequencies_hz), 0 if ws_f is None else len(ws_f))
    for k in range(n):
        p = modes.plate_frequencies_hz[k] if k < len(modes.plate_frequencies_hz) else math.nan
        w = ws_f[k] if ws_f is not None and k < len(ws_f) else math.nan
        rows.append(f"{k + 1},{p:.6g},{w:.6g}")
    (out / "frequencies.csv").write_text("\n".join(rows) + "\n")
    files += ["modes.png", "frequencies.csv"]

    fl = ws.flutter(speed_range)
    (out / "flutter.json").write_text(json.dumps(fl.to_dict(), indent=2, default=float) + "\n")
    files.append("flutter.json")
    try:
        _save(fl.plot(), out / "vg.png")
        files.append("vg.png")
    except (ConfigError, ValueError) as exc:
        note("V-g diagram", exc)

    if ws.store_span is not None:
        spans = _stations(ws, stations)
        fb = ws.flutter_boundary(spans, speed_range)
        _save(fb.plot(), out / "boundary.png")
        (out / "boundary.csv").write_text("store_span,flutter_speed_m_s\n" + "".join(
            f"{s:g},{'' if u is None else f'{u:.6g}'}\n" for s, u in zip(fb.store_spans, fb.speeds_m_s)))
        files += ["boundary.png", "boundary.csv"]
    else:
        notes.append("flutter boundary over the store's station: left out (no store)")

    if fl.speed_m_s is None:
        notes.append(f"LCO amplitude, history, bifurcation diagram: left out ({fl.message})")
    else:
        gaps = tuple(gap_ratios) if gap_ratios is not None else tuple(sorted({0.0, ws.gap_ratio or 0.5}))
        runs = ws.simulate(speed_ratio=list(speed_ratios), gap_ratio=list(gaps), ic=1, duration=duration)
        _save(runs.plot(), out / "amplitude.png")
        runs.metrics().to_csv(out / "lco.csv", index=False)
        one = ws.simulate(speed_ratio=max(speed_ratios), gap_ratio=gaps[-1], ic=1, duration=duration)
        _save(one.plot(), out / "history.png")
        files += ["amplitude.png", "lco.csv", "history.png"]
        uf = fl.speed_m_s
        try:
            br = ws.branches(gap_ratio=gaps[-1], speed_range=(0.8 * uf, min(max(speed_ratios), 1.5) * uf),
                             harmonics=harmonics, stability_every=2)
            _save(br.plot(), out / "bifurcation.png")
            files.append("bifurcation.png")
        except ConfigError as exc:
            note("bifurcation diagram", exc)
    seconds = time.perf_counter() - t0
    lines = [f"# wingstore report of {Path(str(case_file)).name}", "",
             f"Model {ws.name}; {ws!r}; {seconds:.1f} s.", "", "## Files", ""]
    lines += [f"- [{f}]({f})" for f in files]
    if notes:
        lines += ["", "## Left out", ""] + [f"- {n}" for n in notes]
    (out / "index.md").write_text("\n".join(lines) + "\n")
    files.append("index.md")
    return CaseReport(out_dir=out, files=tuple(files), notes=tuple(notes), seconds=seconds)
