"""The measurement behind the cost model of ``wingstore.sizes``: one build, timed and sized as the fits were.

``python -m wingstore.buildcost lattice KM WAKE_ROWS`` or ``python -m wingstore.buildcost plate DIVISIONS``
prints one measurement as JSON; run each size in a fresh process (the module docstring of
``wingstore.sizes`` says how the fits were made, ``docs/validation.md`` lists the measured points).
"""

from __future__ import annotations

from .config import Lattice, Planform, Plate

__all__ = ["measure_build"]


def measure_build(kind: str, *size: int) -> dict:
    """Measure one build in this process as the fits were: ``("lattice", km, wake_rows)`` or
    ``("plate", mesh_divisions)``.  Returns ``cpu_seconds`` and ``peak_bytes`` (the increase of the peak
    resident set over a warm-up build of a tiny size; run it in a fresh process)."""
    import resource
    import time

    from .threads import one_blas_thread

    def status(key: str) -> int:
        with open("/proc/self/status") as f:
            return next(int(line.split()[1]) * 1024 for line in f if line.startswith(key + ":"))

    def reset_peak() -> int:
        """The resident set now, with the peak reset to it (Linux; elsewhere the peak since the start)."""
        try:
            with open("/proc/self/clear_refs", "w") as f:
                f.write("5")  # resets VmHWM: a process's ru_maxrss starts at its parent's size after exec
            return status("VmHWM")
        except OSError:  # pragma: no cover - not Linux
            return peak()

    def peak() -> int:
        try:
            return status("VmHWM")
        except OSError:  # pragma: no cover - not Linux
            return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024

    if kind == "lattice":
        from .aero.lattice import delta_lattice, vortex_lattice
        from .aero.rom import lattice_eigen

        def build(km, wake_rows):
            lat = vortex_lattice(delta_lattice(Planform(), Lattice(km=km, wake_rows=wake_rows)))
            lattice_eigen(lat)
            lat.static_rate  # noqa: B018 - the ROM's static solves, part of the wing build
        warm = (3, 2)
    elif kind == "plate":
        from .structure.plate import plate_modes

        def build(n):
            plate_modes(Planform(), Plate(mesh_divisions=n))
        warm = (4,)
    else:
        raise ValueError(f"kind: 'lattice' or 'plate' (got {kind!r})")
    with one_blas_thread():
        build(*warm)
        base = reset_peak()
        t = time.process_time()
        build(*size)
        t = time.process_time() - t
    return {"kind": kind, "size": list(size), "cpu_seconds": t, "peak_bytes": peak() - base}


if __name__ == "__main__":  # pragma: no cover - the measurement behind the fits, one size per process
    import json
    import sys

    print(json.dumps(measure_build(sys.argv[1], *map(int, sys.argv[2:]))))
