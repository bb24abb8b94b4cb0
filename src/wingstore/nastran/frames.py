"""Nastran coordinate systems: rectangular, cylindrical and spherical frames in the basic frame.

A frame is its origin and its three unit axes in the basic frame (:attr:`Frame.axes`, the
columns are the local x, y, z). Local coordinates are (x, y, z) for a rectangular frame,
(R, θ [deg], z) for a cylindrical one and (R, θ [deg], φ [deg]) for a spherical one, as on
GRID cards. Displacements and rotations printed in a curvilinear frame are along its local unit
vectors at the point (e_R, e_θ, e_z) or (e_R, e_θ, e_φ): :meth:`Frame.basis_at`.
"""

from __future__ import annotations

import dataclasses

import numpy as np

__all__ = ["Frame", "BASIC", "frame_from_points"]


@dataclasses.dataclass(frozen=True, eq=False)
class Frame:
    """A coordinate system: ``kind`` 'R', 'C' or 'S', ``origin`` (3,) [m], ``axes`` (3, 3) columns x, y, z."""

    cid: int
    kind: str
    origin: np.ndarray
    axes: np.ndarray

    def _rect(self, local: np.ndarray) -> np.ndarray:
        local = np.asarray(local, dtype=float)
        if self.kind == "R":
            return local
        if self.kind == "C":
            r, th, z = local[..., 0], np.radians(local[..., 1]), local[..., 2]
            return np.stack([r * np.cos(th), r * np.sin(th), z], axis=-1)
        r, th, ph = local[..., 0], np.radians(local[..., 1]), np.radians(local[..., 2])
        return np.stack([r * np.sin(th) * np.cos(ph), r * np.sin(th) * np.sin(ph), r * np.cos(th)], axis=-1)

    def to_basic(self, local) -> np.ndarray:
        """Basic coordinates [m] of points given in this frame's coordinates (..., 3)."""
        return self.origin + self._rect(local) @ self.axes.T

    def from_basic(self, xb) -> np.ndarray:
        """This frame's rectangular coordinates (x, y, z along its axes) of basic points (..., 3)."""
        return (np.asarray(xb, dtype=float) - self.origin) @ self.axes

    def basis_at(self, xb) -> np.ndarray:
        """(3, 3) matrix, columns the local unit vectors at basic point ``xb`` (displacement directions)."""
        if self.kind == "R":
            return self.axes
        x, y, z = self.from_basic(xb)
        if self.kind == "C":
            th = np.arctan2(y, x)
            loc = np.array([[np.cos(th), -np.sin(th), 0.0], [np.sin(th), np.cos(th), 0.0], [0.0, 0.0, 1.0]])
        else:
            r = np.sqrt(x * x + y * y + z * z)
            th = np.arccos(z / r) if r > 0 else 0.0
            ph = np.arctan2(y, x)
            st, ct, sp, cp = np.sin(th), np.cos(th), np.sin(ph), np.cos(ph)
            loc = np.array([[st * cp, ct * cp, -sp], [st * sp, ct * sp, cp], [ct, -st, 0.0]])
        return self.axes @ loc


BASIC = Frame(cid=0, kind="R", origin=np.zeros(3), axes=np.eye(3))


def frame_from_points(cid: int, kind: str, a, b, c) -> Frame | None:
    """The frame with origin ``a``, z axis toward ``b``, ``c`` in its x-z plane (basic points); None if degenerate."""
    a, b, c = (np.asarray(v, dtype=float) for v in (a, b, c))
    ez = b - a
    nz = np.linalg.norm(ez)
    if nz == 0.0:
        return None
    ez = ez / nz
    ex = (c - a) - np.dot(c - a, ez) * ez
    nx = np.linalg.norm(ex)
    if nx <= 1e-12 * max(nz, np.linalg.norm(c - a)):
        return None
    ex = ex / nx
    ey = np.cross(ez, ex)
    return Frame(cid=cid, kind=kind, origin=a, axes=np.column_stack([ex, ey, ez]))
