"""
LCO amplitude against the flight speed
======================================

Every combination of speeds and gaps is marched at once by the batched engine; ``metrics()``
gives one row per case and ``plot()`` the LCO amplitude against U/Uf, one line per gap (paper
Fig. 10, with shorter records than the paper's 10 s).
"""

import numpy as np

import wingstore as ws

wing = ws.WingStore.preset("paper", store_span=0.68)
runs = wing.simulate(speed_ratio=np.linspace(0.8, 1.3, 6), gap_ratio=[0.0, 0.5, 1.0], ic=1, duration=3.0)
table = runs.metrics()
print(table[["speed_ratio", "gap_ratio", "w_tip_rms_over_h", "frequency_hz", "classification"]])
ax = runs.plot()
ax.set_title(f"y_s/c = 0.68, Uf = {runs.flutter_speed:.2f} m/s (3 s records)")
