"""
Basins of attraction
====================

Which initial store pitch and tip displacement lead to which attractor at one speed: a grid
of initial conditions marched at once (a coarse grid and short records here).
"""

import wingstore as ws

wing = ws.WingStore.preset("paper", store_span=0.68, gap_ratio=0.5)
basins = wing.basins(speed=26.0, grid=6, duration=2.0)
for a in basins.to_dict()["attractors"]:
    print(f"{a['count']:3d} runs -> {a['label']}")
basins.plot()
