"""The readings of the paper's in-plane expansion (eqs 1–2, 21–22) side by side, against the paper's numbers.

    python benchmarks/inplane_readings.py [--json] [--readings coupled,components,families] [--mxy 200]
                                          [--energy-mxy 100,200] [--duration 10] [--grids] [--beta0-points 13]
                                          [--experiment] [--no-energy] [--out FILE]

A reading ``name:m`` sets mxy = m for that reading (``components:100``: the nomenclature's mxy read as the total
of both families).  Each reading is the ``paper`` model with ``[plate] inplane_basis`` set (``docs/model.md``,
von Kármán coupling):
``coupled`` (the paper model: mxy coupled in-plane eigenmodes), ``components`` (their u- and v-components as
2 × mxy separate functions) and ``families`` (mxy modes of the u-only and of the v-only in-plane problems).
Nothing is fitted: every number is the model's, every reference is the paper's (``wingstore.paper``).  The
readings, the energy ratio and the LCO study are ``wingstore.report.readings``'s (the full report's table uses them).

Measured, per reading:

- ``membrane_energy_ratio``: the membrane energy along plate modes 1–3 over the exact condensation's, at each
  ``--energy-mxy`` (1 is exact; V_N is quartic, so the ratio does not depend on the amplitude);
- ``lco_068_122``: the LCO at y_s/c = 0.68, U/Uf = 1.22, I.C.1, d = 0 / 0.5 / 2.0 (Fig. 16b): the dominant
  frequency of w_tip, against the paper's 9.22 / 10.37 / 10.37 Hz, and w_tip rms / h (Fig. 10: "a few h");
- ``rest_angle_deg``: the freeplay rest angle at y_s/c = 0.29, U/Uf = 0.5, I.C.1, d = 0.5 … 2.0 (Fig. 6a);
- with ``--grids``: Up/Uf at y_s/c = 0.42 / 0.55 / 0.68 for every gap and the jump U/Uf at 0.68, d = 0.5 / 1.0
  (I.C.1 on the full sweep's U/Uf grid from 0.95 to 1.5, the paper's rule: ``wingstore.analysis.lco``), and the
  β(0) interval of the jump at 26 m/s, y_s/c = 0.68, d = 0.5 / 1.0 (Fig. 21) on ``--beta0-points`` values over
  [0, 2]°;
- with ``--experiment``: the dominant acceleration frequency at the experiment's point (y_s/c = 0.68, 26.3 m/s,
  d = 0.5, I.C.2; the paper's theory 10 Hz, the experiment 8.8 Hz), the peak and centroid of the mean Welch
  spectrum of the report's ensemble (``wingstore.reproduce.experiment_spectrum_study``: the response is chaotic).

Uf is the linear flutter speed of the model (the same for every reading: the membrane is nonlinear only). The
records are ``--duration`` s long with the first half discarded (the report's rule).
"""

from __future__ import annotations

import argparse
import json
import os
import time

import wingstore  # noqa: F401, I001  (before NumPy: it chooses single-threaded BLAS)
import numpy as np

from wingstore import paper
from wingstore.analysis.lco import jump, lco_metrics, transition_speed
from wingstore.analysis.simulate import simulate
from wingstore.config import INPLANE_BASES, Case, InitialCondition, ModelConfig, Sweep
from wingstore.report.readings import LCO_SPAN, energy_ratios, flutter_speeds, lco_study, reading_config
from wingstore.reproduce import beta0_study, experiment_spectrum_study, rest_angle_study


def grid_study(cfg: ModelConfig, uf: dict, duration: float) -> dict:
    """Up/Uf (every span of the paper's table, every gap) and the jumps at 0.68 on the full sweep's U/Uf grid."""
    ratios = np.array([r for r in Sweep().speed_ratios if r >= 0.95])
    spans = tuple(paper.UP_OVER_UF)
    cases = [Case(store_span=s, speed=float(r) * uf[s], gap_ratio=d, ic=InitialCondition.paper(1))
             for s in spans for d in paper.GAPS for r in ratios]
    amp = lco_metrics(simulate(cases, config=cfg, duration=duration)).w_tip_rms_over_h
    amp = amp.reshape(len(spans), len(paper.GAPS), ratios.size)
    up, jumps = {}, {}
    for i, s in enumerate(spans):
        for j, d in enumerate(paper.GAPS):
            u = transition_speed(ratios, amp[i, j])
            up[f"{s}/{d}"] = None if u is None else float(u)
            if s == LCO_SPAN and d in paper.JUMP_SPEED_RATIO_068:
                jj = jump(ratios, amp[i, j])
                jumps[d] = None if jj is None else [float(jj[0]), float(jj[1])]
    return {"ratios": ratios.tolist(), "up_over_uf": up, "jump": jumps,
            "w_tip_rms_over_h": {f"{s}/{d}": amp[i, j].tolist() for i, s in enumerate(spans)
                                 for j, d in enumerate(paper.GAPS)}}


def beta0_jumps(cfg: ModelConfig, points: int, duration: float) -> dict:
    """The β(0) interval of the jump at 26 m/s, y_s/c = 0.68 (Fig. 21), by gap."""
    ds = beta0_study(cfg, points, duration)
    out = {}
    for k, d in enumerate(ds["gap_ratio"].values):
        jj = jump(ds["beta0"].values, ds["w_tip_rms_over_h"].values[k])
        out[float(d)] = None if jj is None else [float(jj[0]), float(jj[1])]
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--json", action="store_true", help="print the results as JSON")
    ap.add_argument("--readings", default=",".join(INPLANE_BASES))
    ap.add_argument("--mxy", type=int, default=200, help="mxy of the simulated models (the paper's 200)")
    ap.add_argument("--energy-mxy", default="100,200")
    ap.add_argument("--duration", type=float, default=10.0)
    ap.add_argument("--grids", action="store_true", help="also Up/Uf, the jump speeds and the beta(0) intervals")
    ap.add_argument("--beta0-points", type=int, default=13)
    ap.add_argument("--experiment", action="store_true",
                    help="also the acceleration spectrum at the experiment's point (an ensemble, 8 x 40 s)")
    ap.add_argument("--no-energy", action="store_true")
    ap.add_argument("--out", help="also write the JSON to this file")
    args = ap.parse_args()
    readings = [r.strip() for r in args.readings.split(",") if r.strip()]
    energy_mxy = tuple(int(m) for m in args.energy_mxy.split(","))
    t0 = time.perf_counter()
    out = {"load_average": os.getloadavg(), "mxy": args.mxy, "duration_s": args.duration, "paper": {
        "lco_frequency_068_122_hz": paper.LCO_FREQUENCY_068_AT_122, "rest_angle_deg": paper.REST_ANGLE_DEG,
        "up_over_uf": {s: dict(zip(paper.GAPS, v)) for s, v in paper.UP_OVER_UF.items()},
        "jump_speed_ratio_068": paper.JUMP_SPEED_RATIO_068, "beta0_jump_deg": paper.BETA0_JUMP_DEG},
        "readings": {}}
    spans = {LCO_SPAN, paper.REST_ANGLE_STUDY["store_span"], *(paper.UP_OVER_UF if args.grids else ())}
    uf = flutter_speeds(reading_config("coupled", args.mxy), sorted(spans))
    out["flutter_speed_m_s"] = uf
    for reading in readings:
        name, _, m = reading.partition(":")  # "components:100": mxy = 100 per family (200 functions in total)
        cfg = reading_config(name, int(m) if m else args.mxy)
        res, t = {}, time.perf_counter()
        if not args.no_energy:
            res["membrane_energy_ratio"] = energy_ratios(cfg, energy_mxy)
        res["lco_068_122"] = lco_study(cfg, uf, args.duration)
        ra = rest_angle_study(cfg, uf, args.duration)
        res["rest_angle_deg"] = {float(d): float(a) for d, a in zip(ra["gap_ratio"].values,
                                                                    ra["rest_angle_deg"].values)}
        if args.grids:
            res["grids"] = grid_study(cfg, uf, args.duration)
            res["beta0_jump_deg"] = beta0_jumps(cfg, args.beta0_points, args.duration)
        if args.experiment:
            ds = experiment_spectrum_study(cfg)
            res["experiment"] = {"peak_hz": float(ds.attrs["peak_hz"]), "centroid_hz": float(ds.attrs["centroid_hz"]),
                                 "member_peak_hz": ds["member_peak_hz"].values.tolist(),
                                 "lyapunov_per_s": ds["lyapunov_per_s"].values.tolist()}
        res["seconds"] = time.perf_counter() - t
        out["readings"][reading] = res
        if not args.json:
            print(reading, json.dumps(res, default=float), flush=True)
    out["seconds"] = time.perf_counter() - t0
    text = json.dumps(out, indent=1, default=float)
    if args.out:
        with open(args.out, "w") as f:
            f.write(text + "\n")
    if args.json:
        print(text)


if __name__ == "__main__":
    main()
