"""Nothing wrong, nothing lost, nothing hidden: strict input, truthful status, safe files.

Bad input is refused where it enters — the command line, a case file or the Python API — with one line naming
the parameter and exit status 2; a run's status and class tell the truth; sweeps cannot lose or mix data;
every file is written whole, with the user's umask; JSON output is strict.
"""

import json
import os
import signal
import stat
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import xarray as xr

from wingstore.casefile import CaseFileError, loads_study
from wingstore.config import Case, ConfigError, InitialCondition, Integrator, ModelConfig
from wingstore.io.files import TMP_PREFIX, OutputError, atomic_write, clean_debris
from conftest import run_cli

REPO = Path(__file__).resolve().parents[1]


def cli(*args, env=None, timeout=300, **kw):
    e = {**os.environ, **(env or {})}
    return subprocess.run([sys.executable, "-m", "wingstore.cli", *args], capture_output=True, text=True,
                          timeout=timeout, env=e, **kw)


def _strict(text: str):
    def no_constant(name):
        raise ValueError(f"not JSON: {name}")

    return json.loads(text, parse_constant=no_constant)


def _one_line_error(r, *names):
    lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
    assert r.returncode == 2, (r.returncode, r.stderr[-2000:])
    assert len(lines) == 1 and "Traceback" not in r.stderr, r.stderr[-2000:]
    for n in names:
        assert n in lines[0], (n, lines[0])
    return lines[0]


# every row: command-line arguments, and what the one-line message must name
BAD_CLI = [
    (("simulate", "--speed", "15", "--gap", "nan"), "--gap"),
    (("simulate", "--speed", "15", "--gap", "inf"), "--gap"),
    (("simulate", "--speed", "15", "--beta0", "nan"), "--beta0"),
    (("simulate", "--speed", "15", "--beta0", "inf"), "--beta0"),
    (("modes", "--thickness", "inf"), "--thickness"),
    (("simulate", "--speed", "15", "--duration", "inf"), "--duration"),
    (("simulate", "--speed", "15", "--duration", "nan"), "--duration"),
    (("simulate", "--speed", "nan"), "--speed"),
    (("flutter", "--speed-max", "inf"), "--speed-max"),
    (("flutter", "--speed-max", "1e12"), "speed_max"),  # a 7.3 TiB grid before
    (("simulate", "--speed", "1e8", "--duration", "10"), "speed"),  # 733 GiB of records before
    (("simulate", "--speed", "1e6"), "Mach"),
    (("simulate", "--speed", "0.01"), "steps per period"),  # dt = 2.54 s
    (("simulate", "--speed", "0.1"), "steps per period"),  # Nyquist below the first modes
    (("modes", "--mesh", "100000"), "mesh_divisions"),
    (("modes", "--n-modes", "5000"), "n_modes"),
    (("aero", "--rom-modes", "-1"), "rom.n_modes"),
    (("flutter", "--case", ""), "case"),
    (("modes", "--store-span", "0.29,0.68"), "store_span"),  # one location, not silently the first
    (("simulate", "--speed", "15", "--store-span", "0.29,0.68"), "store_span"),
    (("simulate", "--speed", "15", "--save", ""), "save"),
    (("sweep", "CASE", "--out", ""), "out"),
    (("sweep", "CASE", "--out", "OUT", "--scheduler", ""), "scheduler"),
    (("sweep", "CASE", "--out", "OUT", "--scheduler", "notaurl"), "scheduler"),
    (("simulate", "--no-such-option"), "--no-such-option"),  # click's usage error, on one line
    (("simulate", "--speed", "15", "--ic", "4"), "--ic"),
]


@pytest.mark.parametrize("args,name", BAD_CLI, ids=[" ".join(a) for a, _ in BAD_CLI])
def test_bad_command_line_is_one_line(args, name, tmp_path):
    case = tmp_path / "case.toml"
    case.write_text("[sweep]\nstore_spans = [0.29]\n")
    args = [str(case) if a == "CASE" else str(tmp_path / "out") if a == "OUT" else a for a in args]
    _one_line_error(run_cli(*args), name)


BAD_CASE = [
    ("[plate]\nthickness = inf\n", "c.toml:2: plate.thickness"),
    ("[plate]\nyoungs_modulus = inf\n", "c.toml:2: plate.youngs_modulus"),
    ("[store]\nspring = inf\n", "c.toml:2: store.spring"),
    ("[air]\ndensity = inf\n", "c.toml:2: air.density"),
    ("[planform]\nroot_chord = inf\n", "c.toml:2: planform.root_chord"),
    ("[store]\ne1 = nan\n", "c.toml:2: store.e1"),
    ("[store]\nbody_integrals = [nan, 1e-7, 1e-8]\n", "c.toml:2: store.body_integrals"),
    ("[store]\nbody_integrals = [-3e-5, 4e-7, 7e-8]\n", "c.toml:2: store.body_integrals"),
    ("[sweep]\ngap_ratios = [inf]\n", "c.toml:2: sweep.gap_ratios"),
    ("[sweep]\nspeeds = [inf]\n", "c.toml:2: sweep.speeds"),
    ("[sweep]\nduration = inf\n", "c.toml:2: sweep.duration"),
    ("[sweep]\nbeta0_deg = [nan]\n", "c.toml:2: sweep.beta0_deg"),
    ("[integrator]\nmax_tip_over_h = inf\n", "c.toml:2: integrator.max_tip_over_h"),
    ("[plate]\nn_modes = 9999999999999\n", "c.toml:2: plate.n_modes"),
    ("\n[rom]\nn_modes = 100000\n", "c.toml:3: rom.n_modes"),
    ("model = \"papr\"\n", "c.toml:1: model"),
    ("[plate]\ncondensation = \"exact\"\nin_plane_modes = 300\n", "c.toml:3: plate.in_plane_modes"),
]


@pytest.mark.parametrize("text,start", BAD_CASE, ids=[b[1] for b in BAD_CASE])
def test_bad_case_file_names_file_line_and_key(text, start, tmp_path):
    with pytest.raises(CaseFileError) as exc:
        loads_study(text, name="c.toml")
    assert str(exc.value).startswith(start) and "\n" not in str(exc.value), str(exc.value)
    path = tmp_path / "c.toml"
    path.write_text(text)
    _one_line_error(run_cli("config", "--check", str(path)), start.split(": ", 1)[1])


def test_case_file_that_is_not_utf8_names_the_file(tmp_path):
    path = tmp_path / "latin1.toml"
    path.write_bytes("[plate]\n# épaisseur\nthickness = 1.5e-3\n".encode("latin-1"))
    _one_line_error(run_cli("config", "--check", str(path)), str(path), "UTF-8")


@pytest.mark.parametrize("make", [
    lambda: Case(store_span=0.29, speed=float("nan")),
    lambda: Case(store_span=0.29, speed=15.0, gap_ratio=float("inf")),
    lambda: InitialCondition(beta_deg=float("nan")),
    lambda: InitialCondition(q=(0.0, float("inf"))),
    lambda: Integrator(newton_tol=float("nan")),
    lambda: ModelConfig.preset("nonsense"),
])
def test_python_api_refuses_non_finite_and_unknown(make):
    with pytest.raises(ConfigError):
        make()


def test_status_and_class_tell_the_truth():
    """A run beyond the divergence bound is ``diverged`` (every step is checked, the last one too); a record
    shorter than three periods of the first mode is ``too-short`` with no metrics."""
    from wingstore.analysis.lco import lco_metrics
    from wingstore.analysis.simulate import simulate

    conv = ModelConfig.preset("converged")
    hist = simulate([Case(store_span=0.29, speed=3 * 17.48, ic=InitialCondition(tip_over_h=2.0))], config=conv,
                    duration=1.0, integrator=Integrator(max_tip_over_h=20.0, plate_nonlinearity=False))
    assert hist.status == ["diverged"]
    assert np.abs(hist.tip_over_h[0]).max() <= 20.0
    short = simulate([Case(store_span=0.29, speed=15.0)] * 2, duration=0.02)
    met = lco_metrics(short)
    assert met.classification == ["too-short", "too-short"]
    assert np.isnan(met.w_tip_rms_over_h).all() and met.row(0)["frequency_hz"] is None


def test_json_output_is_strict_and_names_the_model(tmp_path):
    r = run_cli("simulate", "--speed", "15", "--duration", "0.02", "--json", "--quiet")
    out = _strict(r.stdout)
    assert r.returncode == 0 and out["model"] == "paper" and out["classification"] == "too-short"
    assert out["w_tip_rms_over_h"] is None
    r = run_cli("flutter", "--speed-max", "10", "--json", "--model", "converged")
    out = _strict(r.stdout)
    assert out["flutter_speed_m_s"] is None and out["model"] == "converged"


def test_quiet_by_default_and_plain_sweep_summary(tmp_path):
    r = run_cli("flutter")
    assert r.returncode == 0 and "INFO" not in r.stderr
    r = run_cli("-v", "flutter")
    assert "INFO" in r.stderr
    case = tmp_path / "c.toml"
    case.write_text(CASE)
    r = run_cli("sweep", str(case), "--out", str(tmp_path / "o"), "--workers", "0", "--quiet")
    assert r.returncode == 0, r.stderr
    assert "np.str_" not in r.stdout and "too-short" not in r.stdout and "paper model" in r.stdout


def _umask_run(tmp_path, mask):
    code = ("import os, sys; os.umask(int(sys.argv[1], 8)); from wingstore.cli import main; "
            "main(['simulate', '--speed', '15', '--duration', '2', '--quiet', '--save', sys.argv[2]])")
    target = tmp_path / f"run-{mask}.nc"
    subprocess.run([sys.executable, "-c", code, mask, str(target)], check=True, capture_output=True)
    return stat.S_IMODE(target.stat().st_mode)


def test_files_follow_the_umask(tmp_path):
    """Result files are created 0666 & ~umask, like any file the user makes (mkstemp's 0600 is not used): a
    process started with umask 077 writes 0600; in this process, the command under umask 022 writes 0644 (the
    kernel applies the umask when the file is created, so one process start shows the umask of the process is
    the one used)."""
    assert _umask_run(tmp_path, "077") == 0o600
    old = os.umask(0o022)
    try:
        assert run_cli("simulate", "--speed", "15", "--duration", "2", "--quiet", "--save",
                       tmp_path / "run-022.nc").returncode == 0
    finally:
        os.umask(old)
    assert stat.S_IMODE((tmp_path / "run-022.nc").stat().st_mode) == 0o644
    old = os.umask(0o022)
    try:
        p = atomic_write(tmp_path / "x.bin", b"abc")
    finally:
        os.umask(old)
    assert stat.S_IMODE(p.stat().st_mode) == 0o644


def test_full_disk_is_one_error_and_nothing_half_written(tmp_path, monkeypatch):
    """ENOSPC in the middle of a write: an OutputError naming the file, the old file untouched, no temporary."""
    target = tmp_path / "result.nc"
    target.write_bytes(b"old")
    real = os.fsync

    def full(fd):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(os, "fsync", full)
    with pytest.raises(OutputError) as exc:
        atomic_write(target, b"new" * 1000)
    monkeypatch.setattr(os, "fsync", real)
    assert "No space left on device" in str(exc.value) and str(target) in str(exc.value)
    assert target.read_bytes() == b"old"
    assert not list(tmp_path.glob(f"{TMP_PREFIX}*"))


def test_unwritable_output_refused_before_the_work(tmp_path):
    blocker = tmp_path / "a-file"
    blocker.write_text("x")
    t = time.perf_counter()
    _one_line_error(run_cli("simulate", "--speed", "15", "--save", str(blocker / "run.nc")), "save")
    _one_line_error(run_cli("reproduce", "--quick", "--out", str(blocker / "report")), "out")
    assert time.perf_counter() - t < 60


def test_debris_of_dead_processes_is_cleaned(tmp_path):
    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()
    mine = tmp_path / f"{TMP_PREFIX}{dead.pid}-abc.part"
    live = tmp_path / f"{TMP_PREFIX}{os.getppid()}-abc.part"  # a running process's: kept
    foreign = tmp_path / "tmp1234.part"  # not ours: kept
    for p in (mine, live, foreign):
        p.write_text("x")
    assert clean_debris(tmp_path) == 1
    assert not mine.exists() and live.exists() and foreign.exists()


# one store location, 2 gaps x 2 speeds x 1 I.C. = 4 cases, batches of 1
CASE = """
[sweep]
store_spans = [0.68]
gap_ratios = [0.0, 0.5]
speeds = [15.0, 28.0]
initial_conditions = [1]
duration = 2.0
batch_size = 1
"""


def _sweep(case, out, *extra, env=None, **kw):
    return subprocess.Popen([sys.executable, "-m", "wingstore.cli", "sweep", str(case), "--out", str(out), "--quiet",
                             *extra], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env={**os.environ, **(env or {})}, **kw)


def test_two_sweeps_into_one_directory(tmp_path):
    """The second sweep into a busy --out is refused with who holds it; the first completes; a different study
    into the finished directory is refused unless --replace.  The first sweep is a process of its own (it holds
    the lock); the later commands run in this process (``run_cli``: the lock is an ``fcntl.flock`` of a file this
    process opens itself, so it conflicts with the other process's as a second process's would)."""
    case = tmp_path / "c.toml"
    case.write_text(CASE.replace("duration = 2.0", "duration = 6.0"))
    out = tmp_path / "out"
    first = _sweep(case, out, "--workers", "1")
    deadline = time.time() + 120
    while time.time() < deadline and not (out / ".wingstore.lock").exists():
        time.sleep(0.05)
    time.sleep(0.5)
    second = run_cli("sweep", str(case), "--out", str(out), "--workers", "1", "--quiet")
    msg = _one_line_error(second, "in use by another wingstore sweep", "pid")
    assert str(first.pid) in msg
    assert first.wait(timeout=300) == 0, first.stderr.read()
    ds = xr.open_dataset(out / "sweep.nc")
    assert sorted(ds["case"].values.tolist()) == [0, 1, 2, 3]
    other = tmp_path / "other.toml"
    other.write_text(CASE.replace("speeds = [15.0, 28.0]", "speeds = [16.0, 28.0]"))
    _one_line_error(run_cli("sweep", str(other), "--out", str(out), "--quiet"), "different study", "--replace")
    r = run_cli("sweep", str(other), "--out", str(out), "--quiet", "--workers", "0", "--replace")
    assert r.returncode == 0, r.stderr
    assert float(xr.open_dataset(out / "sweep.nc")["speed"].min()) == 16.0


def test_resume_with_the_cache_off_recomputes_nothing(tmp_path):
    """Batch names come from the study's inputs only, and the build is bit-reproducible: with the model cache off
    (a fresh model build), a rerun of a finished sweep finds every batch, verified, and rewrites none.  A coarse
    plate and lattice: two builds of the full-size model per run would check the same at ten times the cost."""
    case = tmp_path / "c.toml"
    case.write_text(CASE.replace("speeds = [15.0, 28.0]", "speed_ratios = [0.6, 1.1]")
                    + "[plate]\nmesh_divisions = 12\nn_modes = 6\n[lattice]\nkm = 8\nwake_rows = 16\n")
    out = tmp_path / "out"
    env = {"WINGSTORE_CACHE": "off"}
    # the first run in this process (the first build of this coarse model here), the rerun a fresh process: two
    # independent builds
    assert run_cli("sweep", str(case), "--out", str(out), "--workers", "0", "--quiet", env=env).returncode == 0
    batches = sorted((out / "batches").glob("batch-*.nc"))
    assert len(batches) == 4
    mtimes = {p: p.stat().st_mtime_ns for p in batches}
    r = cli("-v", "sweep", str(case), "--out", str(out), "--workers", "0", "--quiet", env=env)
    assert r.returncode == 0 and "0 batches to run" in r.stderr, r.stderr
    assert sorted((out / "batches").glob("batch-*.nc")) == batches
    assert all(p.stat().st_mtime_ns == m for p, m in mtimes.items())


def test_truncated_or_empty_batch_is_recomputed(tmp_path):
    case = tmp_path / "c.toml"
    case.write_text(CASE)
    out = tmp_path / "out"
    assert run_cli("sweep", str(case), "--out", str(out), "--workers", "0", "--quiet").returncode == 0
    ref = xr.open_dataset(out / "sweep.nc").load()
    batches = sorted((out / "batches").glob("batch-*.nc"))
    data = batches[1].read_bytes()
    batches[1].write_bytes(data[: len(data) // 2])  # truncated
    batches[2].write_bytes(b"")  # empty
    r = run_cli("-v", "sweep", str(case), "--out", str(out), "--workers", "0", "--quiet")
    assert r.returncode == 0, r.stderr
    assert "2 batches to run" in r.stderr and r.stderr.count("recomputing") == 2
    again = xr.open_dataset(out / "sweep.nc").load()
    np.testing.assert_array_equal(again["w_tip_rms_over_h"].values, ref["w_tip_rms_over_h"].values)


def _children(pid: int) -> list[int]:
    try:
        return [int(c) for c in Path(f"/proc/{pid}/task/{pid}/children").read_text().split()]
    except OSError:
        return []


def _alive(pid: int) -> bool:
    try:
        return Path(f"/proc/{pid}/stat").read_text().split()[2] != "Z"
    except OSError:
        return False


@pytest.mark.skipif(not Path("/proc/self/task").exists(), reason="needs Linux /proc")
def test_workers_die_with_their_parent_and_ctrl_c_keeps_batches(tmp_path):
    """SIGKILL of ``sweep --workers 2`` leaves no orphaned worker; Ctrl-C (SIGINT to the process group, as a
    terminal sends it) stops within seconds with one line and status 130, keeping the finished batches; the
    next start removes the debris and finishes the rest."""
    case = tmp_path / "c.toml"
    # 8 cases of 20 s in batches of one: a second of work after the first batch lands (0.4 s per case and worker,
    # the batch's file included, measured), so the SIGINT below always arrives mid-sweep
    case.write_text(CASE.replace("duration = 2.0", "duration = 20.0")
                    .replace("gap_ratios = [0.0, 0.5]", "gap_ratios = [0.0, 0.5, 1.0, 2.0]"))
    out = tmp_path / "out"
    proc = _sweep(case, out, "--workers", "2", start_new_session=True)
    deadline = time.time() + 120
    kids = []
    while time.time() < deadline and len(kids) < 3:  # two workers and the resource tracker
        kids = _children(proc.pid) if _alive(proc.pid) else []
        time.sleep(0.1)
    assert len(kids) >= 3, "the workers did not start"
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    deadline = time.time() + 10
    while time.time() < deadline and any(_alive(k) for k in kids):
        time.sleep(0.1)
    assert not any(_alive(k) for k in kids), "orphaned workers or resource tracker"
    (out / "batches" / f"{TMP_PREFIX}{proc.pid}-deadbeef.part").write_text("debris")
    # Ctrl-C
    done_before = len(list((out / "batches").glob("batch-*.nc")))
    # SIGINT as in a terminal's foreground job: a test run started in the background (a non-interactive shell's
    # `&`) has SIGINT ignored, and Python then leaves it ignored in the child
    proc = _sweep(case, out, "--workers", "2", start_new_session=True,
                  preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    deadline = time.time() + 120
    while time.time() < deadline and len(list((out / "batches").glob("batch-*.nc"))) <= done_before:
        time.sleep(0.05)
    assert not list((out / "batches").glob(f"{TMP_PREFIX}*")), "debris of the killed run"
    t = time.time()
    os.killpg(proc.pid, signal.SIGINT)
    rc = proc.wait(timeout=30)
    stopped = time.time() - t
    err = [ln for ln in proc.stderr.read().splitlines() if ln.strip()]
    assert rc == 130 and len(err) == 1 and "interrupted" in err[0] and "batches are kept" in err[0], err
    assert stopped < 5.0
    kept = list((out / "batches").glob("batch-*.nc"))
    assert done_before < len(kept) < 8
    r = run_cli("sweep", str(case), "--out", str(out), "--workers", "0", "--quiet")  # the next start: here
    assert r.returncode == 0, r.stderr
    assert sorted(xr.open_dataset(out / "sweep.nc")["case"].values.tolist()) == list(range(8))


def test_provenance_records_the_study_that_ran(tmp_path):
    """sweep.nc holds the case file of the study that ran (not the default study), and the model's name."""
    from wingstore.sweep import run_sweep

    study = loads_study('model = "converged"\n' + CASE)
    ds = run_sweep(study, tmp_path / "o")
    assert ds.attrs["model"] == "converged"
    assert loads_study(ds.attrs["case_file"]) == study
    on_disk = xr.open_dataset(tmp_path / "o" / "sweep.nc")
    assert loads_study(on_disk.attrs["case_file"]) == study


def test_simulate_case_file_honours_freeplay_and_integrator(tmp_path):
    """Every key of a case file is used: simulate --case takes [freeplay] gap_ratio, [integrator] and [sweep]
    duration; a sweep without gap_ratios takes the [freeplay] gap."""
    case = tmp_path / "c.toml"
    case.write_text("[freeplay]\ngap_ratio = 1.0\n[integrator]\nplate_nonlinearity = false\nmax_tip_over_h = 0.5\n"
                    "[sweep]\nduration = 3.0\nstore_spans = [0.29]\nspeeds = [24.0]\ninitial_conditions = [1]\n")
    r = run_cli("simulate", "--case", str(case), "--speed", "24", "--json", "--quiet")
    out = _strict(r.stdout)
    assert out["gap_ratio"] == 1.0 and out["duration_s"] == 3.0
    assert out["status"] == "diverged"  # linear plate above flutter, stopped at 0.5 h
    study = loads_study(case.read_text())
    assert study.sweep.gap_ratios == (1.0,) and study.integrator.max_tip_over_h == 0.5
    from wingstore.sweep import run_batch, expand_cases

    rows = expand_cases(study, uf={0.29: 18.33})
    res = run_batch(study, rows)
    assert list(res["gap_ratio"]) == [1.0] and list(res["status"]) == ["diverged"]


def test_no_document_outside_the_repository_is_cited():
    """The package, its docs and README cite docs/model.md or the paper, never a spec, an issue or a session."""
    import re

    pattern = re.compile(r"\bSPEC\b|\b[Ii]ssue\s*#?\d|\b[Ss]ession\s*\d|\b[Tt]he issue\b")
    paths = [*REPO.joinpath("src").rglob("*.py"), *REPO.joinpath("docs").glob("*.md"), REPO / "README.md",
             *REPO.joinpath("tests").glob("*.py"), *REPO.joinpath("examples").glob("*.py")]
    hits = [f"{p.relative_to(REPO)}:{n}" for p in paths for n, line in enumerate(p.read_text().splitlines(), 1)
            if pattern.search(line)]
    assert not hits, hits
