"""Shared fixtures: one model cache and one build of each model per test run.

The model cache.  Unless ``WINGSTORE_CACHE_DIR`` is set, the run uses a temporary cache of its own (removed at the
end), shared by every test and every process a test starts (the command-line tests inherit the variable), so a run
neither reads nor writes the user's cache and a clean clone builds each model once.  Set ``WINGSTORE_CACHE_DIR`` to
keep the builds between runs.

The models.  ``build_model`` and ``build_wing`` are memoised in the process (and kept in the run's cache for the
processes and workers it starts), so each model is built once per run whichever test asks first (two workers that
ask at the same moment both build it); the session fixtures below name the wing and the paper's model at the two
store stations of the nonlinear study.

The order and the kernels.  The test files go to the pytest-xdist workers dearest first (:data:`FILE_COST_S`), and
before the workers start the controller compiles the time-marching kernel's specialisations into numba's cache
(``_warm_kernels.py``, :data:`WARM_GROUPS`), so the workers load them rather than each compiling them.

The command line.  :func:`run_cli` runs ``wingstore ARGS`` in this process (no interpreter start, no imports, the
models already built): the same entry point, exit status and streams as a subprocess, for the tests of what the
command line prints and refuses.  Tests of process behaviour (signals, workers, umask, environment read at start)
start a real process.
"""

import contextlib
import io
import logging
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import traceback

import pytest

from wingstore.config import ModelConfig
from wingstore.model import build_model, build_wing

logging.getLogger("skfem").setLevel(logging.WARNING)

# One BLAS thread in the test processes and every process they start, as ``import wingstore`` sets when it comes
# before NumPy (here NumPy may come first): the workers already fill the cores, and OpenBLAS's second thread only
# spins on a busy core (the mesh-condensation test, dense eigensolves: 42 CPU-s with two threads, 9.4 with one,
# on a loaded 2-core machine).  A test may still ask for more (``threadpool_limits``).
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

_TEMP_CACHE = None


#: CPU seconds of the test files that cost most, measured in one process (``-n 0``, an empty model cache, the
#: kernels already in numba's cache as the warm-up below leaves them; a file pays for the models it builds first):
#: the files are handed to the workers in this order, dearest first, so no long file starts last and leaves the
#: other cores idle at the end (the rest follow in collection order)
FILE_COST_S = {
    "test_reproduce.py": 108, "test_branches.py": 99, "test_robustness.py": 56, "test_flutter.py": 28,
    "test_large_deflection.py": 22, "test_sweep.py": 21, "test_nonlinear.py": 18, "test_report_case.py": 16,
    "test_structure.py": 16, "test_planform.py": 14, "test_branches_seeded.py": 14, "test_clearance_dask.py": 13,
    "test_isola.py": 12, "test_trust_files.py": 12, "test_aero.py": 11, "test_branches_stores.py": 10,
    "test_clearance.py": 9, "test_nastran_lco.py": 8, "test_library.py": 8,
}

#: the plate theories whose kernel specialisations ``_warm_kernels.py`` compiles before the workers start, in two
#: processes (the cores of a small machine): each worker then loads them from numba's cache instead of compiling
#: the ones it uses itself
WARM_GROUPS = (("von-karman", "linear"), ("large-deflection",))


def _warm_kernels() -> None:
    script = os.path.join(os.path.dirname(__file__), "_warm_kernels.py")
    procs = [subprocess.Popen([sys.executable, script, *group], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
             for group in WARM_GROUPS]
    for proc in procs:
        proc.wait()


def pytest_configure(config):
    global _TEMP_CACHE
    if "numpy" in sys.modules and os.environ["OPENBLAS_NUM_THREADS"] == "1":  # loaded before the line above
        from threadpoolctl import threadpool_limits

        threadpool_limits(limits=1, user_api="blas")
    if not os.environ.get("WINGSTORE_CACHE_DIR") and not hasattr(config, "workerinput"):
        _TEMP_CACHE = tempfile.mkdtemp(prefix="wingstore-test-cache-")
        os.environ["WINGSTORE_CACHE_DIR"] = _TEMP_CACHE
    # the controller of a run over several workers: compile the kernels once for all of them (a failure here is
    # left to the tests to report)
    if not hasattr(config, "workerinput") and (getattr(config.option, "numprocesses", None) or 0) != 0 \
            and getattr(config.option, "dist", "no") != "no" and not config.option.collectonly:
        _warm_kernels()


def pytest_collection_modifyitems(config, items):
    """The dearest files first (:data:`FILE_COST_S`; ``--no-loadscope-reorder`` keeps this order in ``loadfile``)."""
    order = {}
    for item in items:
        order.setdefault(item.path.name, len(order))
    items.sort(key=lambda item: (-FILE_COST_S.get(item.path.name, 0), order[item.path.name]))


def pytest_unconfigure(config):
    global _TEMP_CACHE
    if _TEMP_CACHE is not None:
        shutil.rmtree(_TEMP_CACHE, ignore_errors=True)
        if os.environ.get("WINGSTORE_CACHE_DIR") == _TEMP_CACHE:
            del os.environ["WINGSTORE_CACHE_DIR"]
        _TEMP_CACHE = None


def run_cli(*args, env=None) -> subprocess.CompletedProcess:
    """``wingstore ARGS`` through :func:`wingstore.cli.main` in this process, as ``subprocess.run`` would report it.

    stdout and stderr are captured (logging's handler included: the command configures logging as at a process
    start and the test's configuration is restored after), ``SystemExit`` gives the status, and an exception that
    escapes ``main`` is printed with its traceback and gives status 1, as the interpreter would. ``env`` adds
    environment variables for the call.
    """
    from wingstore.cli import main

    out, err = io.StringIO(), io.StringIO()
    root = logging.getLogger()
    handlers, level = root.handlers[:], root.level
    sigterm = signal.getsignal(signal.SIGTERM)
    code = 0
    root.handlers = []
    try:
        with pytest.MonkeyPatch.context() as mp:
            for k, v in (env or {}).items():
                mp.setenv(k, v)
            with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
                try:
                    main([str(a) for a in args])
                except SystemExit as exc:
                    if exc.code is None or isinstance(exc.code, int):
                        code = exc.code or 0
                    else:
                        print(exc.code, file=err)
                        code = 1
                except Exception:  # noqa: BLE001 (what the interpreter does with it)
                    traceback.print_exc(file=err)
                    code = 1
    finally:
        root.handlers = handlers
        root.setLevel(level)
        signal.signal(signal.SIGTERM, sigterm)
    return subprocess.CompletedProcess(["wingstore", *map(str, args)], code, out.getvalue(), err.getvalue())


@pytest.fixture(scope="session")
def wing():
    return build_wing()


@pytest.fixture(scope="session")
def model_029():
    return build_model(ModelConfig().with_store_span(0.29))


@pytest.fixture(scope="session")
def model_068():
    return build_model(ModelConfig().with_store_span(0.68))

