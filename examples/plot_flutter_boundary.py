"""
Flutter boundary over the store location
========================================

The linear flutter speed of the paper's wing as the store moves along the leading edge
(paper Fig. 4a), for the paper's method and the converged model.
"""

import matplotlib.pyplot as plt

import wingstore as ws

spans = [0.2, 0.29, 0.4, 0.55, 0.68]
fig, ax = plt.subplots(figsize=(6, 4))
for name in ("paper", "converged"):
    boundary = ws.WingStore.preset(name).flutter_boundary(spans)
    boundary.plot(ax=ax)
    print(name, [f"{u:.2f}" for u in boundary.speeds_m_s], "m/s")
ax.set_title("linear flutter speed against the store location")
