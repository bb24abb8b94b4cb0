"""Frozen, keyword-only model description; SI units, radians inside.

Every physical parameter of the paper's model (Tang & Dowell 2006; ``docs/model.md``
says where the paper is silent and what was chosen) lives in one of these
dataclasses, with the paper's value as the default.  Each class validates itself
on construction and raises :class:`ConfigError` naming the offending parameter,
so that bad input fails early with a one-line message: every field must be of
its annotated type (a bool is not a number, 30.5 is not an integer: :func:`check_value`,
the one validation of the package, also used by the analysis entry points), every
number finite, and a lattice or mesh whose measured cost model (``wingstore.sizes``)
exceeds an hour of CPU or half the machine's memory is refused with the estimate.

Three named models are presets of the ``[plate]``/``[rom]`` keys (:data:`MODELS`):
``paper`` — the method as published (in-plane truncation to mxy = 200 modes, the
ROM with the static correction of eq 34), the embedded default —, ``converged`` —
the exact membrane condensation and the rate-corrected ROM — and ``large-deflection``
— the converged aerodynamics with a geometrically exact plate theory in place of
von Kármán's.
:attr:`ModelConfig.model_name` names the preset a configuration matches.

Layout: :mod:`.checks` (:class:`ConfigError`, :func:`check_value`), :mod:`.planform` (the planform and the
sizes of its mesh and lattice), :mod:`.parts` (plate, store, sensors, freeplay, lattice, ROM, air, damping),
:mod:`.modelconfig` (:class:`ModelConfig` and the presets :data:`MODELS`) and :mod:`.study` (initial
conditions, cases, integrator, sweeps, studies); every public name is importable from ``wingstore.config``.
"""

from __future__ import annotations

from . import compat  # noqa: F401 - sets the deprecated paper.initial_condition, paper.INITIAL_CONDITIONS
from .checks import ConfigError, check_range, check_speed_range, check_value, configuration, configuration_class
from .modelconfig import MODELS, ModelConfig
from .parts import (
    CALIBRATED_YOUNGS_MODULUS, INPLANE_BASES, MAX_GAP_RATIO, MAX_IN_PLANE_MODES, MAX_PLATE_MODES,
    PAPER_BODY_INTEGRALS, PLATE_THEORIES, ROM, STATION_TOL, Air, Damping, Freeplay, Lattice, Plate, Sensor, Store,
    check_theory,
)
from .planform import (
    ASPECT_RATIO_RANGE, MAX_PLATE_TRIANGLES, MAX_SWEEP_DEG, MAX_TAPER, MAX_VORTICES, MIN_CROPPED_TIP, Planform,
    lattice_strips, lattice_vortices, mesh_rows, plate_triangles,
)
from .study import MAX_SPEED, MAX_SWEEP_CASES, Case, InitialCondition, Integrator, Study, Sweep, check_divergence_bound

__all__ = [
    "ConfigError",
    "check_value",
    "check_range",
    "check_speed_range",
    "Planform",
    "Plate",
    "Store",
    "Sensor",
    "Freeplay",
    "Lattice",
    "ROM",
    "Air",
    "Damping",
    "ModelConfig",
    "MODELS",
    "INPLANE_BASES",
    "InitialCondition",
    "Case",
    "Integrator",
    "Sweep",
    "Study",
    "check_divergence_bound",
    "CALIBRATED_YOUNGS_MODULUS",
    "MAX_SPEED",
]
