"""The readings of the paper's in-plane expansion (eqs 1–2, 21–22) measured against the paper's numbers.

Each reading is the ``paper`` model with ``[plate] inplane_basis`` set (``docs/model.md``, von Kármán coupling):
``coupled`` (mxy coupled in-plane eigenmodes, the paper model), ``components`` (their u- and v-components as
2 × mxy separate functions) and ``families`` (mxy modes of the u-only and of the v-only in-plane problems).
Nothing is fitted: every number is the model's, every reference the paper's (``wingstore.paper``).  These are
the functions of ``benchmarks/inplane_readings.py`` (its study, with the grids and the experiment) and of the full
report's readings table (:func:`readings_table`: the LCO frequencies of Fig. 16b, the rest angles of Fig. 6a and
the membrane energy ratio), one definition for both.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from .. import paper
from ..config import INPLANE_BASES, Case, InitialCondition, ModelConfig

__all__ = ["LCO_SPAN", "LCO_RATIO", "reading_config", "energy_ratios", "flutter_speeds", "lco_study",
           "readings_table"]

LCO_SPAN, LCO_RATIO = 0.68, 1.22  #: the LCO of Fig. 16b: y_s/c = 0.68, U/Uf = 1.22


def reading_config(reading: str, mxy: int) -> ModelConfig:
    """The ``paper`` model with the in-plane expansion read as ``reading`` (mxy functions per family)."""
    base = ModelConfig.preset("paper")
    return dataclasses.replace(base, plate=dataclasses.replace(base.plate, in_plane_modes=mxy,
                                                               inplane_basis=reading))


def energy_ratios(cfg: ModelConfig, mxy: tuple[int, ...]) -> dict:
    """Membrane energy along plate modes 1–3 over the exact condensation's, by mxy (1 is exact; the energy is
    quartic, so the ratio does not depend on the amplitude)."""
    from ..model import build_wing, plate_force
    from ..structure.vonkarman import truncation_family

    wing = build_wing(cfg)
    exact = plate_force(wing, ModelConfig.preset("converged", cfg).plate)
    unit = np.eye(wing.n_modes)[:3]
    family = truncation_family(wing.modes, cfg.plate, mxy, basis=cfg.plate.inplane_basis)
    return {int(m): [float(f.energy(e) / exact.energy(e)) for e in unit] for m, f in family.items()}


def flutter_speeds(cfg: ModelConfig, spans) -> dict:
    """Uf [m/s] by store span (linear: the same for every reading)."""
    from ..analysis.flutter import flutter_speed
    from ..model import build_model

    return {s: float(flutter_speed(build_model(cfg.with_store_span(s))).speed) for s in spans}


def lco_study(cfg: ModelConfig, uf: dict, duration: float) -> dict:
    """The LCO at y_s/c = 0.68, U/Uf = 1.22, I.C.1 for the gaps of Fig. 16b: dominant frequency of w_tip [Hz] and
    w_tip rms / h (records of ``duration`` s, the first half discarded)."""
    from ..analysis.lco import lco_metrics
    from ..analysis.simulate import simulate

    gaps = tuple(paper.LCO_FREQUENCY_068_AT_122)
    cases = [Case(store_span=LCO_SPAN, speed=LCO_RATIO * uf[LCO_SPAN], gap_ratio=d, ic=InitialCondition.paper(1))
             for d in gaps]
    met = lco_metrics(simulate(cases, config=cfg, duration=duration))
    return {d: {"frequency_hz": float(met.frequency_hz[k]), "w_tip_rms_over_h": float(met.w_tip_rms_over_h[k])}
            for k, d in enumerate(gaps)}


def readings_table(uf: dict, duration: float, mxy: int = 200, readings=INPLANE_BASES) -> list[dict]:
    """Rows of the report's readings table: for every reading, the LCO frequency at y_s/c = 0.68, 1.22 Uf
    (d = 0 / 0.5 / 2.0), the rest angle at y_s/c = 0.29, 0.5 Uf (every gap of Fig. 6a) and the membrane energy
    ratio along mode 1 at ``mxy``, each with the paper's value (the energy's reference: the exact condensation, 1)
    and the relative difference.  ``uf``: Uf [m/s] at y_s/c = 0.68 and 0.29 (the paper model's, the same for
    every reading)."""
    from .studies import rest_angle_study

    rows = []

    def row(reading, quantity, unit, ours, ref):
        diff = (ours / ref - 1) if ref and ours is not None and math.isfinite(ours) else None
        rows.append({"reading": reading, "quantity": quantity, "unit": unit, "ours": ours, "paper": ref,
                     "difference": diff})

    for reading in readings:
        cfg = reading_config(reading, mxy)
        for d, v in lco_study(cfg, uf, duration).items():
            row(reading, f"LCO frequency, y_s/c = {LCO_SPAN}, U/Uf = {LCO_RATIO}, d = {d}", "Hz", v["frequency_hz"],
                paper.LCO_FREQUENCY_068_AT_122[d])
        ra = rest_angle_study(cfg, uf, duration)
        st = paper.REST_ANGLE_STUDY
        for d, a in zip(ra["gap_ratio"].values, ra["rest_angle_deg"].values):
            row(reading, f"rest angle, y_s/c = {st['store_span']}, U/Uf = {st['speed_ratio']}, d = {float(d):g}",
                "deg", float(a), paper.REST_ANGLE_DEG[float(d)])
        e = energy_ratios(cfg, (mxy,))[mxy][0]
        row(reading, f"membrane energy along mode 1, mxy = {mxy}, over the exact condensation's", "1", e, 1.0)
    return rows
