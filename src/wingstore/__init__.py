"""wingstore: flutter and limit-cycle oscillations of a delta-wing plate with a store and freeplay.

The model of Tang & Dowell (J. Aircraft 43(2), 2006): von Kármán plate, store
component-mode synthesis with freeplay, a discrete-time vortex lattice reduced to
aerodynamic eigenmodes, and slender-body store aerodynamics.
"""

import logging

from .config import ModelConfig
from .model import build_model, build_wing

__version__ = "0.1.0"
__all__ = ["ModelConfig", "build_model", "build_wing", "__version__"]

logging.getLogger(__name__).addHandler(logging.NullHandler())
