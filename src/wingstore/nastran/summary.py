"""What ``wingstore import-nastran`` does (import, write the modal file, run the deck's flutter card) and what
``wingstore freeplay-study`` does (a study of :mod:`wingstore.nastran.studies` on a named spring)."""

from __future__ import annotations

import math

import numpy as np

from ..config import ConfigError


def import_summary(deck, modes_file, out_file, *, subcase=None, flutter_sid=None, summary=None, vg_plot=None,
                   velocity_range=None, reference=None, vg: bool = False) -> dict:
    """``wingstore import-nastran``: read the deck and its modes, write the modal file ``out_file``, and (with
    ``flutter_sid``) run the deck's FLUTTER card on the lattice of its panels.

    Parameters
    ----------
    deck, modes_file, out_file
        The BDF, the F06 with the eigenvectors, and the neutral modal NetCDF file to write.
    subcase
        Subcase of the eigenvectors (default: the first).
    flutter_sid
        A FLUTTER card of the deck to run (PK).
    summary, vg_plot, velocity_range, reference
        With ``flutter_sid``: the FLUTTER SUMMARY file to write, the V-g / V-f figure, the velocities kept
        [m/s] and an F06 with Nastran's own summary of the card.
    vg
        Include every velocity's damping and frequency in the result.

    Returns
    -------
    dict
        What the command prints: sizes, frequencies, splines, the box-motion agreement, the crossings.
    """
    import time

    from ..config import ConfigError
    from ..io.files import check_writable
    from .modal import import_nastran, printed_box_agreement, write_modal

    if flutter_sid is None and (summary or vg_plot or reference or velocity_range):
        raise ConfigError("flutter: --summary, --vg-plot, --velocity-range and --reference need --flutter SID")
    for path, what in ((summary, "summary"), (vg_plot, "vg_plot")):
        if path is not None:
            check_writable(path, what=what)
    t0 = time.perf_counter()
    ac = import_nastran(deck, modes_file, subcase=subcase)
    t_read = time.perf_counter() - t0
    write_modal(ac, out_file)
    out = {"points": len(ac.point_id), "modes": ac.n_modes, "frequencies_hz": [float(f) for f in ac.frequency_hz],
           "panels": len(ac.panel_id), "boxes": len(ac.box_id), "splines": list(ac.spline_kind),
           "boxes_without_spline": int((ac.box_spline == 0).sum()), "symxz": ac.symxz,
           "spline_vs_printed_box_motion": printed_box_agreement(ac), "read_s": round(t_read, 3), "saved": out_file}
    if flutter_sid is not None:
        from .pk import deck_flutter
        from .vg import write_vg_outputs

        fl = deck_flutter(ac, flutter_sid, velocity_range=velocity_range)
        out["flutter_note"] = fl["note"]
        out["flutter"] = [{"density_kg_m3": rho,
                           "crossings": [{"speed_m_s": v, "frequency_hz": f, "mode": int(ac.mode[r])} for v, f, r in cr]}
                          for rho, cr in zip(fl["densities"], fl["crossings"])]
        if vg:
            out["vg"] = [{"velocity_m_s": res.velocity, "damping_g": res.damping, "frequency_hz": res.frequency}
                         for res in fl["results"]]
        out.update(write_vg_outputs(ac, fl, summary=summary, plot=vg_plot, reference=reference))
    return out


#: the studies ``wingstore freeplay-study`` runs on an aircraft
STUDIES = ("harmonic-balance", "sweep", "basins", "clearance")


def study_summary(ac, study: str, *, spring=None, grids=None, stiffness=None, gap: float, speed: float | None = None,
                  density: float | None = None, n_modes=None, modes=None, fictitious_mass: float = 0.0,
                  speed_range=None, n_speeds: int = 9, harmonics: int = 9, duration: float = 20.0,
                  x0: float = 5.0, amplitude_max: float = 5.0, n_grid: int = 5, limit: float | None = None,
                  gap_range=None, samples: int = 32, seed: int = 0, p_star: float = 0.05, out=None) -> dict:
    """What ``wingstore freeplay-study aircraft.nc STUDY ...`` runs and prints (docs/nastran.md): ``study`` one of
    :data:`STUDIES` on the aircraft's spring system (``spring_system``), its Dataset written atomically to
    ``out`` (NetCDF) if given. Every input is checked before any work.

    ``harmonic-balance``: :func:`branches_hb` over ``speed_range`` with ``harmonics``; ``sweep``: :func:`sweep`
    at ``n_speeds`` speeds over ``speed_range``, the gap ``gap``, from ``x0`` gaps; ``basins``: :func:`basins` at
    ``speed`` on an ``n_grid`` × ``n_grid`` grid of amplitudes 0…``amplitude_max``; ``clearance``:
    :func:`clearance` at ``speed`` with the gap uniform over ``gap_range`` (default ``gap``), ``samples`` Latin
    hypercube samples, the LCO amplitude ``limit`` [m or rad] and ``p_star``.
    """
    import time

    from .freeplay import spring_system
    from ..analysis.branches.dataset import MAX_HARMONICS
    from ..config import check_speed_range
    from .studies import basins, branches_hb, clearance, sweep
    from .aircraft_map import _check_positive, time_step

    t0 = time.perf_counter()
    if study not in STUDIES:
        raise ConfigError(f"study: unknown study {study!r} (known: {', '.join(STUDIES)})")
    gap = _check_positive("gap", gap)
    if study in ("basins", "clearance"):
        if speed is None:
            raise ConfigError(f"speed: {study} needs the airspeed [m/s]")
        speed = _check_positive("speed", speed)
    if density is not None:
        _check_positive("density", density)
    duration = _check_positive("duration", duration)
    if study in ("harmonic-balance", "sweep"):
        if speed_range is None:
            raise ConfigError(f"speed_range: {study} needs LO HI [m/s]")
        lo, hi = check_speed_range(speed_range)
    if study == "harmonic-balance" and not (isinstance(harmonics, (int, np.integer))
                                            and 1 <= harmonics <= MAX_HARMONICS):
        raise ConfigError(f"harmonics: an integer in [1, {MAX_HARMONICS}] (got {harmonics!r})")
    if study == "sweep" and not (isinstance(n_speeds, (int, np.integer)) and n_speeds >= 1):
        raise ConfigError(f"n_speeds: a positive integer (got {n_speeds!r})")
    if study == "basins":
        _check_positive("amplitude_max", amplitude_max)
        if not (isinstance(n_grid, (int, np.integer)) and 2 <= n_grid <= 200):
            raise ConfigError(f"n_grid: an integer in [2, 200] (got {n_grid!r})")
    gap_d = None
    if study == "clearance":
        if limit is None:
            raise ConfigError("limit: clearance needs the LCO amplitude limit [m or rad]")
        _check_positive("limit", limit)
        from ..clearance.spec import Distribution

        g_lo, g_hi = (gap, gap) if gap_range is None else (float(v) for v in gap_range)
        if not (math.isfinite(g_lo) and math.isfinite(g_hi) and 0 < g_lo <= g_hi):
            raise ConfigError(f"gap_range: need 0 < lo <= hi (got {g_lo:g}, {g_hi:g})")
        gap_d = Distribution(name="uniform", params=(("low", g_lo), ("high", g_hi)))
    if out is not None:
        from ..io.files import check_writable

        check_writable(out, what="out")
    sysm = spring_system(ac, spring, grids=grids, stiffness=stiffness, n_modes=n_modes, modes=modes,
                         fictitious_mass=fictitious_mass)
    summary = {"study": study, "modes": int(sysm.M.shape[0]), "spring_stiffness": sysm.stiffness, "gap": gap,
               "density_kg_m3": density or sysm.rhoref, "dt_s": time_step(sysm),
               "note": "implicit-midpoint map of Roger's approximation of the lattice forces on the file's panels "
                       "(no Mach number), the spring's freeplay law through its modal participation"}
    if study == "harmonic-balance":
        ds = branches_hb(sysm, gap, (lo, hi), int(harmonics), density=density)
        brs = []
        for i in range(ds.sizes.get("branch", 0)):
            n = int(ds["n_points"][i])
            brs.append({"start": str(ds["branch_start"].values[i]), "stop_reason": str(ds["stop_reason"].values[i]),
                        "speed_m_s": ds["speed_m_s"].values[i, :n].tolist(),
                        "spring_peak_over_gap": ds["spring_peak_over_gap"].values[i, :n].tolist(),
                        "frequency_hz": ds["frequency_hz"].values[i, :n].tolist(),
                        "stable": [bool(s) if u >= 0 else None for s, u in
                                   zip(ds["stable"].values[i, :n], ds["n_unstable"].values[i, :n])]})
        summary.update(harmonics=int(harmonics), branches=brs,
                       onset_inside_speed_m_s=float(ds["onset_inside_speed_m_s"]),
                       onset_engaged_speed_m_s=float(ds["onset_speed_m_s"]),
                       flutter_speed_m_s=float(ds["flutter_speed_m_s"]))
    elif study == "sweep":
        ds = sweep(sysm, np.linspace(lo, hi, int(n_speeds)), [gap], (float(x0),), duration, density=density)
        summary.update(speed_m_s=ds["speed"].values.tolist(), status=ds["status"].values[:, 0, 0].tolist(),
                       amplitude_over_gap=ds["amplitude_over_gap"].values[:, 0, 0].tolist(),
                       frequency_hz=ds["frequency_hz"].values[:, 0, 0].tolist())
    elif study == "basins":
        ds = basins(sysm, speed, gap, np.linspace(0.0, float(amplitude_max), int(n_grid)), duration=duration,
                    density=density)
        summary.update(speed_m_s=speed, modes_set=list(ds.attrs["modes"]), attractor=ds["attractor"].values.tolist(),
                       attractor_amplitude_over_gap=ds["attractor_amplitude_over_gap"].values.tolist(),
                       attractor_frequency_hz=ds["attractor_frequency_hz"].values.tolist())
    else:
        ds = clearance(sysm, gap_d, float(limit), speeds=[speed], samples=int(samples), seed=int(seed),
                       p_star=float(p_star), x0_over_gap=float(x0), duration=duration, density=density)
        summary.update(speed_m_s=speed, limit=float(limit), p_star=float(p_star), samples=int(samples),
                       probability=float(ds["probability"][0]),
                       probability_ci=[float(ds["probability_ci_low"][0]), float(ds["probability_ci_high"][0])],
                       allowable_gap_m=float(ds["allowable_gap_value_m"][0]),
                       allowable_gap_ci_m=[float(ds["allowable_gap_ci_low_m"][0]),
                                           float(ds["allowable_gap_ci_high_m"][0])])
    from .. import __version__

    ds.attrs.update(wingstore_version=__version__, study=study, source_deck=str(ac.attrs.get("source_deck", "")),
                    source_modes=str(ac.attrs.get("source_modes", "")),
                    spring=f"CELAS {spring}" if spring is not None else f"grids {list(grids)}",
                    modes_kept=str(list(modes) if modes is not None else (n_modes or "all")),
                    reference="docs/nastran.md, freeplay studies on an imported aircraft")
    if out is not None:
        from ..io.results import write_dataset

        summary["out"] = str(write_dataset(ds, out))
    summary["seconds"] = time.perf_counter() - t0
    return summary
