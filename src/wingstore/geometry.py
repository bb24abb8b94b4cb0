"""Planform geometry: the plate mesh, the store stations, sensor points.

All coordinates are in metres in the axes of ``docs/conventions.md`` (x aft from
the apex, y spanwise from the root, z up).  The plate mesh itself is built in
coordinates scaled by the root chord (planform of size ~1), because the Argyris
element's global-monomial Vandermonde is ill-conditioned on small elements.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np

from .config import ConfigError, Planform, Store

__all__ = ["PlateMesh", "plate_mesh", "store_points", "tip_point", "accelerometer_point"]

log = logging.getLogger(__name__)


@dataclass(frozen=True, kw_only=True, eq=False)
class PlateMesh:
    """Structured triangle mesh of the delta planform, scaled by the root chord.

    ``points`` has shape (2, n_vertices) in units of c; ``triangles`` (3, n_tri).
    ``clamp`` is the scaled x-interval of the root clamp, snapped to vertices.
    """

    points: np.ndarray
    triangles: np.ndarray
    divisions: int
    clamp: tuple[float, float]
    scale: float  #: root chord [m]


def plate_mesh(planform: Planform, divisions: int) -> PlateMesh:
    """Mesh 0 <= y <= x <= 1 (scaled) with ``divisions**2`` right triangles.

    Vertices are (i/n, j/n), 0 <= j <= i <= n.  The clamp ends are snapped to the
    nearest root vertices (a warning is logged if that moves them), because
    clamp end points off vertices make convergence non-monotone.
    """
    n = int(divisions)
    if n < 4:
        raise ConfigError("mesh_divisions: must be at least 4")
    i, j = np.tril_indices(n + 1)  # j <= i
    index = -np.ones((n + 1, n + 1), dtype=np.int64)
    index[i, j] = np.arange(i.size)
    pts = np.vstack([i / n, j / n]).astype(float)
    tris = []
    for ii in range(n):
        jj = np.arange(ii + 1)
        tris.append(np.vstack([index[ii, jj], index[ii + 1, jj], index[ii + 1, jj + 1]]))
        jj = np.arange(ii)
        tris.append(np.vstack([index[ii, jj], index[ii + 1, jj + 1], index[ii, jj + 1]]))
    tri = np.hstack(tris)
    c = planform.root_chord
    a, b = planform.clamp_start / c, planform.clamp_end / c
    sa, sb = round(a * n) / n, round(b * n) / n
    if abs(sa - a) > 1e-9 or abs(sb - b) > 1e-9:
        log.warning("clamp [%.4f, %.4f] c snapped to mesh vertices [%.4f, %.4f] c", a, b, sa, sb)
    if sb <= sa:
        raise ConfigError("mesh_divisions: too coarse to resolve the root clamp")
    pts.setflags(write=False)
    tri.setflags(write=False)
    return PlateMesh(points=pts, triangles=tri, divisions=n, clamp=(sa, sb), scale=c)


def inside_planform(planform: Planform, xy: np.ndarray, tol: float = 1e-9) -> np.ndarray:
    """Boolean mask of points (2, n) [m] on the closed planform."""
    c = planform.root_chord
    x, y = xy
    return (y >= -tol) & (y <= x + tol) & (x <= c + tol)


def store_points(planform: Planform, store: Store) -> np.ndarray:
    """Attachment points p1 = (y_s, y_s), p2 = (y_s + e2, y_s); shape (2, 2) [m].

    Raises :class:`ConfigError` when p2 falls behind the trailing edge.
    """
    ys = store.span_fraction * planform.root_chord
    p = np.array([[ys, ys + store.e2], [ys, ys]])
    if not inside_planform(planform, p).all():
        ymax = (planform.root_chord - store.e2) / planform.root_chord
        raise ConfigError(f"span_fraction: the store's aft attachment leaves the wing (y_s/c must be <= {ymax:.3f})")
    return p


def tip_point(planform: Planform) -> np.ndarray:
    """The wing tip (c, c), shape (2,) [m]."""
    return np.array([planform.root_chord, planform.semi_span])


def accelerometer_point(planform: Planform) -> np.ndarray:
    """The paper's accelerometer at the trailing edge's mid-span (c, c/2) [m]."""
    return np.array([planform.root_chord, 0.5 * planform.semi_span])
