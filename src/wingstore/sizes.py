"""Measured cost model of the two builds whose size a configuration chooses.

The vortex lattice's eigen-decomposition (``wingstore.aero.rom.lattice_eigen``: a dense generalised
eigenproblem with left and right eigenvectors, plus the static solves of the ROM's corrections) grows
with the number of vortices n = km(km+1)/2 + km·wake_rows; the plate's transverse modes
(``wingstore.structure.plate.plate_modes``: the Argyris assembly and the shift-invert eigensolve) grow
with the mesh divisions n (n² triangles).  :func:`lattice_estimate` and :func:`plate_estimate` give the
CPU time and the peak memory of each from power laws fitted to measurements, and
``wingstore.config.Lattice`` / ``Plate`` refuse a size whose estimate exceeds :data:`MAX_BUILD_SECONDS`
or :func:`memory_limit`, printing the estimate.

How it was measured (``wingstore.buildcost.measure_build``): each size in a fresh process, one BLAS
thread (as the model is built, ``wingstore.threads``), after a warm-up build of a tiny size; CPU time of
the process (``time.process_time``, insensitive to other processes' share of the cores) and the increase
of its peak resident set over the warm-up's (processes started from a shell; the peak is reset after the
warm-up, since after ``exec`` ``ru_maxrss`` starts at the parent's size).  Machine: 2-core x86-64 VM
shared with other jobs, NumPy 2.4 / SciPy 1.17 with OpenBLAS 0.3.31; each size measured three times, the fit made to
the medians.  The measured points are tabled in ``docs/validation.md`` (reliability: the cost model); the fits:

* lattice: time t = 1.15e-9 n^3.314 s (an O(n³) eigensolver whose rate falls a little as the matrices
  leave the cache), memory m = 90 n² bytes (about eleven dense n x n arrays: A, B, their QZ copies,
  real and complex eigenvector matrices, the static solves); every median within 10 % of the fit;
* plate: t = 1.32e-3 n^2.006 s, m = 5.17e4 n^2.134 bytes (n² elements, the sparse factor's fill growing a
  little faster); every median within 13 % (time) and 3 % (memory).

Other machines differ in speed (the time estimate is the measuring machine's CPU time), much less in memory.

This module builds nothing and imports nothing of the package, so that the configuration's own checks can use it.
"""

from __future__ import annotations

import os
from dataclasses import dataclass

__all__ = ["Estimate", "lattice_estimate", "plate_estimate", "memory_limit", "MAX_BUILD_SECONDS"]

#: most CPU time [s] one build may be estimated to take.  A build is disk-cached after its first use, but
#: one of more than an hour is almost certainly a mistake (the paper's lattice and plate take seconds),
#: and beyond it the fits above are extrapolated by more than a factor ~3 in size
MAX_BUILD_SECONDS = 3600.0

#: (coefficient, exponent) of the fits in the module docstring: seconds and bytes against n
LATTICE_SECONDS = (1.1465e-9, 3.3140)
LATTICE_BYTES = (90.04, 2.0)
PLATE_SECONDS = (1.3228e-3, 2.0055)
PLATE_BYTES = (5.1675e4, 2.1344)


def memory_limit() -> int:
    """Half this machine's physical memory [bytes] (8 GiB where it cannot be read)."""
    try:
        return int(0.5 * os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES"))
    except (ValueError, OSError, AttributeError):  # pragma: no cover - non-POSIX
        return 8 << 30


def _duration(s: float) -> str:
    if s < 90:
        return f"{s:.2g} s"
    if s < 3600:
        return f"{s / 60:.2g} min"
    return f"{s / 3600:.2g} h"


@dataclass(frozen=True, kw_only=True)
class Estimate:
    """A build's estimated CPU time [s] and peak memory [bytes] (module docstring: the fits)."""

    what: str  #: e.g. "8820 vortices"
    seconds: float
    bytes: float

    def __str__(self) -> str:
        return f"{self.what}: about {_duration(self.seconds)} of CPU and {self.bytes / 2**30:.2g} GiB"

    def refusal(self) -> str | None:
        """Why the build is refused (the estimate beyond :data:`MAX_BUILD_SECONDS` or :func:`memory_limit`)."""
        if self.seconds > MAX_BUILD_SECONDS:
            return f"{self} (estimated from measurements, wingstore.sizes); at most {_duration(MAX_BUILD_SECONDS)}"
        if self.bytes > memory_limit():
            return (f"{self} (estimated from measurements, wingstore.sizes); at most "
                    f"{memory_limit() / 2**30:.3g} GiB, half this machine's memory")
        return None


def _power(fit, n) -> float:
    return fit[0] * float(n) ** fit[1]


def lattice_estimate(n_vortices: int) -> Estimate:
    """Cost of the lattice of ``n_vortices`` vortices: its kernel, eigen-decomposition and static solves."""
    return Estimate(what=f"{n_vortices} vortices", seconds=_power(LATTICE_SECONDS, n_vortices),
                    bytes=_power(LATTICE_BYTES, n_vortices))


def plate_estimate(mesh_divisions: int) -> Estimate:
    """Cost of the plate's modes on the ``mesh_divisions``-division mesh (assembly and eigensolve)."""
    return Estimate(what=f"a {mesh_divisions}-division plate mesh ({mesh_divisions ** 2} triangles)",
                    seconds=_power(PLATE_SECONDS, mesh_divisions), bytes=_power(PLATE_BYTES, mesh_divisions))
