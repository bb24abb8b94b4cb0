"""Deprecated spellings, kept for one release (``docs/conventions.md``): the paper's initial conditions and the
keyword ``cubic_tol``.

``wingstore.paper.initial_condition(n)`` and ``wingstore.paper.INITIAL_CONDITIONS`` build
:class:`~wingstore.config.InitialCondition` objects, and ``wingstore.paper`` is plain data that imports nothing
of the package: they are defined here and set on ``wingstore.paper`` when this package is imported (importing
``wingstore.paper`` imports ``wingstore``, and so this package, first).  Each use warns with a
``DeprecationWarning`` naming the supported spelling, :meth:`InitialCondition.paper
<wingstore.config.InitialCondition.paper>`.

The plate law's tolerance is ``plate_law_tol`` (it governs the von Kármán cubic and the large-deflection quintic
alike); :func:`plate_law_tolerance` reads it for the functions that still accept the old keyword ``cubic_tol``.
"""

from __future__ import annotations

import warnings

from .. import paper
from .checks import ConfigError
from .study import InitialCondition, Integrator

__all__ = ["initial_condition", "plate_law_tolerance"]


def initial_condition(number: int) -> InitialCondition:
    """The paper's I.C.1 (w_tip/h = 0.001), I.C.2 (β = 0.5°) or I.C.3 (β = 1.0°); deprecated.

    Deprecated (kept for one release): use :meth:`wingstore.config.InitialCondition.paper`.

    Parameters
    ----------
    number : int
        1, 2 or 3.

    Returns
    -------
    wingstore.config.InitialCondition
    """
    warnings.warn("wingstore.paper.initial_condition(n) is deprecated: use "
                  "wingstore.config.InitialCondition.paper(n)", DeprecationWarning, stacklevel=2)
    return InitialCondition.paper(number)


def _paper_attribute(name: str):
    """``paper.INITIAL_CONDITIONS`` (deprecated): ``{n: InitialCondition.paper(n)}`` for the paper's three."""
    if name == "INITIAL_CONDITIONS":
        warnings.warn("wingstore.paper.INITIAL_CONDITIONS is deprecated: use "
                      "wingstore.config.InitialCondition.paper(n) (the values: paper.INITIAL_CONDITION_VALUES)",
                      DeprecationWarning, stacklevel=2)
        return {n: InitialCondition.paper(n) for n in paper.INITIAL_CONDITION_VALUES}
    raise AttributeError(f"module {paper.__name__!r} has no attribute {name!r}")


def plate_law_tolerance(plate_law_tol: float | None, cubic_tol: float | None, caller: str) -> float:
    """The plate law's tolerance of a call that takes ``plate_law_tol`` and the deprecated keyword ``cubic_tol``.

    Parameters
    ----------
    plate_law_tol, cubic_tol : float or None
        What the call was given (None: not given).  ``cubic_tol`` warns (``DeprecationWarning``); both given is
        refused.
    caller : str
        The function's name, for the messages.

    Returns
    -------
    float
        The tolerance given, else :attr:`Integrator.plate_law_tol`'s default.

    Raises
    ------
    ConfigError
        ``cubic_tol: ...`` when both are given.
    """
    if cubic_tol is None:
        return Integrator().plate_law_tol if plate_law_tol is None else plate_law_tol
    if plate_law_tol is not None:
        raise ConfigError(f"cubic_tol: the deprecated name of plate_law_tol ({caller}); give one of them")
    warnings.warn(f"{caller}(cubic_tol=...) is deprecated: use plate_law_tol", DeprecationWarning, stacklevel=3)
    return cubic_tol


paper.initial_condition = initial_condition
paper.__getattr__ = _paper_attribute
