"""Results as xarray Datasets in NetCDF, with units, descriptions and provenance.

Writes are atomic: the file is written beside its target and renamed into place,
so an interrupted run never leaves a half-written file.
"""

from __future__ import annotations

import dataclasses
import json
import os
import tempfile
from pathlib import Path

import numpy as np

__all__ = ["histories_dataset", "write_histories", "write_dataset"]


def _provenance(config) -> dict:
    from .. import __version__

    cfg = json.dumps(dataclasses.asdict(config), default=str) if config is not None else ""
    return {"wingstore_version": __version__, "model_config_json": cfg,
            "reference": "Tang & Dowell, J. Aircraft 43(2), 2006"}


def histories_dataset(hist, config=None):
    """One Dataset: variables (case, sample), padded with NaN past each case's end."""
    import xarray as xr

    n = len(hist)
    L = max(len(t) for t in hist.time)

    def pad(rows):
        a = np.full((n, L), np.nan)
        for i, r in enumerate(rows):
            a[i, : len(r)] = r
        return a

    spec = {
        "time": (hist.time, "s", "time since release"),
        "w_tip_over_h": (hist.tip_over_h, "1", "wing-tip displacement over plate thickness"),
        "w_tip_rate_over_h": (hist.tip_rate_over_h, "1/s", "wing-tip velocity over plate thickness"),
        "beta": (hist.beta_deg, "degree", "store pitch angle, nose up"),
        "beta_rate": (hist.beta_rate_deg, "degree/s", "store pitch rate"),
        "accel": (hist.accel, "m/s2", "acceleration at the trailing-edge mid-span (c, c/2)"),
    }
    data = {k: (("case", "sample"), pad(v), {"units": u, "long_name": d}) for k, (v, u, d) in spec.items()}
    cases = hist.cases
    coords = {
        "case": ("case", np.arange(n), {"units": "1", "long_name": "case index"}),
        "speed": ("case", np.array([c.speed for c in cases]), {"units": "m/s", "long_name": "airspeed U"}),
        "gap_ratio": ("case", np.array([c.gap_ratio for c in cases]), {"units": "1", "long_name": "freeplay gap d = delta/h"}),
        "store_span": ("case", np.array([np.nan if c.store_span is None else c.store_span for c in cases]),
                       {"units": "1", "long_name": "store location y_s/c (NaN: no store)"}),
        "ic": ("case", np.array([c.ic.name for c in cases]), {"units": "1", "long_name": "initial condition"}),
        "status": ("case", np.array(hist.status), {"units": "1", "long_name": "ok or diverged"}),
        "dt": ("case", np.asarray(hist.dt) * hist.record_every, {"units": "s", "long_name": "sampling interval"}),
    }
    return xr.Dataset(data, coords=coords, attrs=_provenance(config))


def write_dataset(ds, path) -> Path:
    """Atomic NetCDF write (temporary file + rename)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(suffix=".nc.part", dir=path.parent)
    os.close(fd)
    try:
        ds.to_netcdf(tmp, engine="h5netcdf")
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.remove(tmp)
    return path


def write_histories(hist, path, config=None) -> Path:
    return write_dataset(histories_dataset(hist, config), path)
