"""Deprecated spellings of the paper's initial conditions, kept for one release (``docs/conventions.md``).

``wingstore.paper.initial_condition(n)`` and ``wingstore.paper.INITIAL_CONDITIONS`` build
:class:`~wingstore.config.InitialCondition` objects, and ``wingstore.paper`` is plain data that imports nothing
of the package: they are defined here and set on ``wingstore.paper`` when this package is imported (importing
``wingstore.paper`` imports ``wingstore``, and so this package, first).  Each use warns with a
``DeprecationWarning`` naming the supported spelling, :meth:`InitialCondition.paper
<wingstore.config.InitialCondition.paper>`.
"""

from __future__ import annotations

import warnings

from .. import paper
from .study import InitialCondition

__all__ = ["initial_condition"]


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


paper.initial_condition = initial_condition
paper.__getattr__ = _paper_attribute
