"""
LCO branches with their stability
=================================

Harmonic balance of the discrete-time model, continued in the flight speed, with Floquet
multipliers (solid: stable, dashed: unstable) — the bifurcation diagram the paper could only
sample by marching. A few harmonics, and the multipliers at every sixth point, keep this example
quick; the report uses more of both.
"""

import wingstore as ws

wing = ws.WingStore.preset("paper", store_span=0.68)
branches = wing.branches(gap_ratio=0.0, speed_range=(24.0, 32.0), harmonics=5, stability_every=6)
print(branches)
print(len(branches.to_dict()["branches"][0]["speed_m_s"]), "points on the first branch")
ax = branches.plot()
ax.legend(fontsize=7)
