"""
One run: history, spectrum and phase plane
==========================================

A single case at 1.22 Uf with the freeplay gap d = 0.5 (paper Figs. 15-16): the wing-tip
history, its spectrum and the phase plane with its Poincaré section; the records go to NetCDF.
"""

import tempfile
from pathlib import Path

import xarray as xr

import wingstore as ws

wing = ws.WingStore.preset("paper", store_span=0.68, gap_ratio=0.5)
run = wing.simulate(speed_ratio=1.22, ic=1, duration=4.0)
print(run)
print(run.to_dict()["frequency_hz"], "Hz,", run.to_dict()["w_tip_rms_over_h"], "h rms")
axes = run.plot()

path = Path(tempfile.mkdtemp()) / "run.nc"
run.to_netcdf(path)
with xr.open_dataset(path) as ds:
    print(ds["w_tip_over_h"].attrs["long_name"], ds.attrs["model"])
