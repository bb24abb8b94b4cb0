"""Compile the time-marching kernel's specialisations into numba's on-disk cache (run by ``conftest.py``).

``python tests/_warm_kernels.py THEORY...`` marches, for each ``THEORY`` in turn (``von-karman``,
``large-deflection`` or ``linear``: the plate force left out), one short case of a model of that plate theory, which
compiles that specialisation of the engine and writes it to numba's cache; the test workers started after it load
it instead of each compiling it again.
"""

import sys

from wingstore.analysis.simulate import simulate
from wingstore.config import Case, Integrator, ModelConfig

#: theory -> (model preset, store span of a model the tests build anyway, plate force on)
RUNS = {"von-karman": ("paper", 0.29, True), "large-deflection": ("large-deflection", 0.68, True),
        "linear": ("paper", 0.29, False)}


def warm(theory: str) -> None:
    """March one case of ``theory``'s model for a few steps (the kernel is compiled on its first call)."""
    preset, span, plate = RUNS[theory]
    simulate([Case(store_span=span, speed=15.0, gap_ratio=0.5)], config=ModelConfig.preset(preset),
             integrator=Integrator(plate_nonlinearity=plate), duration=0.01)


if __name__ == "__main__":
    for theory in sys.argv[1:]:
        warm(theory)
