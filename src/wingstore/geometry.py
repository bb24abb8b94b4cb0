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

from .config import ConfigError, Planform, Store, mesh_rows

__all__ = ["PlateMesh", "plate_mesh", "inside_planform", "store_points", "tip_point", "accelerometer_point"]

log = logging.getLogger(__name__)


@dataclass(frozen=True, kw_only=True, eq=False)
class PlateMesh:
    """Triangle mesh of the planform, scaled by the root chord.

    ``points`` has shape (2, n_vertices) in units of c; ``triangles`` (3, n_tri),
    counter-clockwise.  ``clamp`` is the scaled x-interval of the root clamp,
    snapped to vertices.
    """

    points: np.ndarray
    triangles: np.ndarray
    divisions: int
    clamp: tuple[float, float]
    scale: float  #: root chord [m]


def _delta_mesh(n: int) -> tuple[np.ndarray, np.ndarray]:
    """The 45° delta's structured mesh: vertices (i/n, j/n), 0 <= j <= i <= n, n² right triangles."""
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
    return pts, np.hstack(tris)


def _row_mesh(planform: Planform, n: int) -> tuple[np.ndarray, np.ndarray]:
    """Rows of equally spaced vertices across the chord (``config.mesh_rows``), zipped into triangles.

    Between two rows the triangles advance along whichever row is behind in chord fraction, so
    every triangle spans one interval of one row and a vertex of the other (a rectangle gets the
    structured mesh with one diagonal direction; a tapered row pair the fewest slivers).
    """
    c = planform.root_chord
    rows = mesh_rows(planform, n)
    xs, ys, first = [], [], []
    for y, m in rows:
        first.append(sum(len(r) for r in xs))
        u = np.linspace(0.0, 1.0, m + 1) if m else np.zeros(1)
        xs.append((planform.leading_edge(y) + u * planform.chord(y)) / c)
        ys.append(np.full(u.size, y / c))
    tris = []
    for j in range(len(rows) - 1):
        p, q = rows[j][1], rows[j + 1][1]
        a0, b0 = first[j], first[j + 1]
        i = k = 0
        while i < p or k < q:
            # advance the lower row when its next vertex is not ahead of the upper row's (in chord fraction)
            if k == q or (i < p and (i + 1) * max(q, 1) <= (k + 1) * p):
                tris.append((a0 + i, a0 + i + 1, b0 + k))
                i += 1
            else:
                tris.append((a0 + i, b0 + k + 1, b0 + k))
                k += 1
    return np.vstack([np.concatenate(xs), np.concatenate(ys)]), np.array(tris, dtype=np.int64).T


def plate_mesh(planform: Planform, divisions: int, *, paper_delta: bool = True) -> PlateMesh:
    """The plate mesh of ``planform``: about ``divisions**2`` triangles (coordinates scaled by c).

    The paper's 45° delta keeps its structured mesh of ``divisions**2`` right triangles,
    vertices (i/n, j/n), 0 <= j <= i <= n; any other planform gets the row mesh
    (:func:`_row_mesh`: rows about h = L/n apart, each chord cut into intervals of about h,
    L = ``Planform.element_scale``).  Both put equally spaced vertices on the root (and the
    same vertices on the delta; ``paper_delta=False`` gives the delta the row mesh, for the
    test that compares them).  The clamp ends are snapped to the nearest root vertices (a
    warning is logged if that moves them), because clamp end points off vertices make
    convergence non-monotone.
    """
    n = int(divisions)
    if n < 4:
        raise ConfigError("mesh_divisions: must be at least 4")
    if paper_delta and planform.is_paper_delta:
        (pts, tri), m = _delta_mesh(n), n
    else:
        (pts, tri), m = _row_mesh(planform, n), mesh_rows(planform, n)[0][1]
    c = planform.root_chord
    a, b = planform.clamp_start / c, planform.clamp_end / c
    sa, sb = round(a * m) / m, round(b * m) / m
    if abs(sa - a) > 1e-9 or abs(sb - b) > 1e-9:
        log.warning("clamp [%.4f, %.4f] c snapped to mesh vertices [%.4f, %.4f] c", a, b, sa, sb)
    if sb <= sa:
        raise ConfigError("mesh_divisions: too coarse to resolve the root clamp")
    pts.setflags(write=False)
    tri.setflags(write=False)
    return PlateMesh(points=pts, triangles=tri, divisions=n, clamp=(sa, sb), scale=c)


def inside_planform(planform: Planform, xy: np.ndarray, tol: float = 1e-9) -> np.ndarray:
    """Boolean mask of points (2, n) [m] on the closed planform."""
    x, y = xy
    return planform.contains(x, y, tol)


def store_points(planform: Planform, store: Store) -> np.ndarray:
    """Attachment points p1 (fore) and p2 = p1 + (e2, 0) as columns; shape (2, 2) [m].

    p1 is at y_s = ``span_fraction`` · b, ``chord_fraction`` of the local chord behind the
    leading edge (the paper: p1 = (y_s, y_s) on the 45° delta's leading edge).
    Raises :class:`ConfigError` when either point falls off the planform.
    """
    why = planform.store_off_wing(store.span_fraction, store.chord_fraction, store.e2)
    if why is not None:
        raise ConfigError(f"span_fraction: {why}")
    p1, p2 = planform.store_attachments(store.span_fraction, store.chord_fraction, store.e2)
    return np.array([[p1[0], p2[0]], [p1[1], p2[1]]])


def tip_point(planform: Planform) -> np.ndarray:
    """The tip's trailing-edge corner (x_t + c_t, b), shape (2,) [m]: (c, c) on the 45° delta."""
    b = planform.half_span
    return np.array([planform.trailing_edge(b), b])


def accelerometer_point(planform: Planform) -> np.ndarray:
    """The trailing edge at mid-span (x_te(b/2), b/2), shape (2,) [m]: the paper's (c, c/2) on the delta."""
    b = planform.half_span
    return np.array([planform.trailing_edge(0.5 * b), 0.5 * b])
