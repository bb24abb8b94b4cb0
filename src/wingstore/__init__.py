"""wingstore: flutter and limit-cycle oscillations of a delta-wing plate with a store and freeplay.

The model of Tang & Dowell (J. Aircraft 43(2), 2006): von Kármán plate, store
component-mode synthesis with freeplay, a discrete-time vortex lattice reduced to
aerodynamic eigenmodes, and slender-body store aerodynamics.

Threads.  The time-marching kernel runs cases in parallel on numba's threads, each
calling BLAS on small matrices; OpenBLAS's own thread pool then only competes with
them for the cores: after a threaded BLAS/LAPACK call its worker threads spin and
took the core from a numba thread, making the next 1000-case kernel call ~40 %
slower (0.19 s vs 0.13 s here).  The kernel therefore runs with BLAS limited to one
thread (``threadpoolctl``, whatever the import order), and when NumPy is not yet
loaded and ``OPENBLAS_NUM_THREADS`` is unset, importing wingstore also sets it to 1
for the rest of the package (set it yourself to choose otherwise).
"""

import os as _os
import sys as _sys

if "numpy" not in _sys.modules:
    _os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import logging  # noqa: E402

from .config import ModelConfig  # noqa: E402
from .model import build_model, build_wing  # noqa: E402

__version__ = "0.1.0"
__all__ = ["ModelConfig", "build_model", "build_wing", "__version__"]

logging.getLogger(__name__).addHandler(logging.NullHandler())
