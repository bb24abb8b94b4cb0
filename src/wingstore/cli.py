"""Command line: parse -> library call -> print/save.  Thin on purpose.

What a command runs is made by one function, ``wingstore.casefile.resolve_inputs``:
the case file, then the options (each maps onto a case-file key and is validated by
the same code); a key the command cannot use is refused; every number must be
finite; bad input exits with status 2 and one line naming the parameter; JSON
output is strict (``null`` for a number that does not exist).  Logging is quiet by
default (warnings and errors; ``wingstore -v`` for progress information), and log
lines never break a progress bar.
"""

from __future__ import annotations

import json
import logging
import math
import os
import signal
import sys
import time

import click

from .config import MODELS, ConfigError
from .io.results import jsonable

log = logging.getLogger("wingstore")


class Finite(click.ParamType):
    """A finite float (NaN and inf are refused with the option's name)."""

    name = "number"

    def convert(self, value, param, ctx):
        """``value`` as a finite float, else click's one-line failure naming the option."""
        if isinstance(value, float) and math.isfinite(value):
            return value
        try:
            v = float(value)
        except (TypeError, ValueError):
            self.fail(f"{value!r} is not a number", param, ctx)
        if not math.isfinite(v):
            self.fail(f"must be a finite number (got {value})", param, ctx)
        return v


FINITE = Finite()


class Terminated(SystemExit):
    """SIGTERM: unwind (so workers are stopped and temporaries removed), exit 143."""


def _on_sigterm(signum, frame):
    raise Terminated(143)


def _dump(obj) -> None:
    click.echo(json.dumps(jsonable(obj), indent=2, allow_nan=False))


def _emit(out: dict, as_json: bool) -> None:
    if as_json:
        _dump(out)
    else:
        for k, v in jsonable(out).items():
            click.echo(f"{k}: {v}")


def _inputs(command: str, case_file, model, options: dict | None = None, **flags):
    """What ``command`` runs: ``--case`` (or the paper's configuration), ``--model`` and the options
    (``wingstore.casefile.resolve_inputs``: one definition for every command)."""
    from .casefile import resolve_inputs

    inputs = resolve_inputs(command, case_file, model=model, options=options, **flags)
    _refuse_source(command, case_file, inputs)
    return inputs


def _refuse_source(command: str, case_file, inputs=None) -> None:
    """A case's ``[structure] source`` refused where ``command`` cannot run on it
    (:meth:`~wingstore.system.WingStore.check_source`)."""
    source = _structure_source(case_file)
    if source is not None:
        from .system import WingStore

        study = inputs.study if inputs is not None else None
        WingStore(**({} if study is None else {"study": study}), structure_source=str(source)).check_source(command)


def _structure_source(case_file):
    """The case file's ``[structure] source`` (a modal file; docs/nastran.md), or None."""
    from .nastran.source import case_structure_source

    return case_structure_source(case_file)


def _span_option(text: str | None):
    """--store-span as a list of locations (None: not given)."""
    return None if text is None else _spans(text)


def _system(inputs, source=None):
    """The :class:`~wingstore.system.WingStore` of what a command runs (on the modal file ``source`` where the
    case names one)."""
    from .system import WingStore

    return WingStore(study=inputs.study, case_text=inputs.given_text,
                     structure_source=None if source is None else str(source))


def _save(ds, inputs, out: dict, path) -> None:
    """Write a result's dataset to ``path`` with the case file of what ran, the file given and every JSON field
    (``out`` gains ``saved``)."""
    from .io.results import provenance, result_attrs, write_dataset

    out["saved"] = path
    ds.attrs.update(provenance(study=inputs.study, input_case_file=inputs.given_text) | result_attrs(out))
    write_dataset(ds, path)


def _spans(text: str) -> list[float | None]:
    out = []
    for tok in text.split(","):
        tok = tok.strip().lower()
        if tok in ("none", "no", "off"):
            out.append(None)
            continue
        try:
            v = float(tok)
        except ValueError:
            raise ConfigError(f"store_span: {tok!r} is not a number or 'none'") from None
        if not math.isfinite(v):
            raise ConfigError(f"store_span: must be a finite number (got {tok})")
        out.append(v)
    if not out or tok == "":
        raise ConfigError("store_span: empty")
    return out


def _progress(quiet: bool, desc: str, total: int = 100):
    from tqdm import tqdm

    return tqdm(total=total, desc=desc, disable=quiet or not sys.stderr.isatty(), leave=False)


MODEL_CHOICE = click.Choice(list(MODELS))
model_option = click.option("--model", "model", type=MODEL_CHOICE, default=None,
                            help="Named model: paper (the method as published; the default), converged (exact "
                                 "membrane condensation, rate-corrected ROM) or large-deflection (converged, with a "
                                 "geometrically exact plate theory).")
case_option = click.option("--case", "case_file", type=click.Path(dir_okay=False), default=None,
                           help="Case file (TOML) for the model; default the paper's configuration.")
json_option = click.option("--json", "as_json", is_flag=True, help="Print one JSON object.")
quiet_option = click.option("--quiet", is_flag=True, help="No progress bars.")


@click.group()
@click.version_option(package_name="wingstore")
@click.option("-v", "--verbose", count=True, help="More log output (-v: progress information).")
def cli(verbose) -> None:
    """wingstore: flutter and LCO of a delta-wing plate with an external store and freeplay
    (Tang & Dowell 2006).  Every command runs the paper's configuration and method (model
    'paper') unless told otherwise."""
    from tqdm.contrib.logging import logging_redirect_tqdm

    level = logging.INFO if verbose else logging.WARNING
    logging.basicConfig(level=level, format="%(levelname)s %(name)s: %(message)s")
    logging.getLogger().setLevel(level)
    logging.getLogger("skfem").setLevel(logging.WARNING)
    ctx = click.get_current_context()
    ctx.with_resource(logging_redirect_tqdm())


@cli.command()
@click.option("--store-span", default=None, help="Store location y_s/c (fore attachment on the leading edge).")
@click.option("--thickness", type=FINITE, default=None, help="Plate thickness h [m] (default 1.47e-3).")
@click.option("--mesh", type=int, default=None, help="Mesh divisions along the root (default 30).")
@click.option("--n-modes", type=int, default=None, help="Transverse plate modes nxy (default 10).")
@click.option("--clamp-length", type=FINITE, default=None, help="Root clamp length [m], centred where the case's clamp is (default 0.2286).")
@click.option("--backbone", is_flag=True, help="Also the nonlinear backbones of modes 1-3: omega_NL/omega_L at tip "
                                               "amplitudes 1, 5, 10, 20, 50 h (single-mode reductions).")
@click.option("--export", "export_file", type=click.Path(dir_okay=False), default=None,
              help="Write the plate modes as a neutral modal NetCDF file (the format of import-nastran); a name "
                   "ending in .bdf writes a Nastran deck and an F06 of the modes beside it instead.")
@model_option
@case_option
@json_option
def modes(store_span, thickness, mesh, n_modes, clamp_length, backbone, export_file, model, case_file, as_json):
    """Plate-alone and wing/store natural frequencies (paper Fig. 3); with --backbone, the model's backbones."""
    inputs = _inputs("modes", case_file, model, {
        "plate.thickness": thickness, "plate.mesh_divisions": mesh, "plate.n_modes": n_modes,
        "clamp_length": clamp_length, "store_span": _span_option(store_span)}, backbone=backbone)
    t0 = time.perf_counter()
    source = _structure_source(case_file)
    if source is not None and (backbone or export_file):
        raise ConfigError(f"structure.source: {'--backbone' if backbone else '--export'} needs the plate's own "
                          "modes, not a modal file's")
    if export_file is not None:
        from .io.files import check_writable

        check_writable(export_file, what="export")
    res = _system(inputs, source).modes()
    out = res.to_dict(wing_store=inputs.store_given)  # --store-span, or the case file's store location
    if source is not None:
        out["structure_source"] = str(source)
    if export_file is not None:
        from .nastran.export import export_model

        out["exported"] = export_model(res.model, export_file, case_text=inputs.case_file)
    if backbone:
        out["backbone"] = res.backbone()
    out["seconds"] = time.perf_counter() - t0
    _emit(out, as_json)


@cli.command()
@click.option("--km", type=int, default=None, help="Elements along the root chord (default 15).")
@click.option("--wake-rows", type=int, default=None, help="Wake elements per strip (default 35).")
@click.option("--alpha", type=FINITE, default=None, help="Last-wake-element relaxation, 0 < α ≤ 1 (default 0.99).")
@click.option("--rom-modes", type=int, default=None, help="Retained aerodynamic eigenmodes Ra (default 9).")
@click.option("--rom-correction", type=click.Choice(["rate", "static", "none"]), default=None,
              help="[rom] correction for the truncated modes (static = the paper's eq 34; default the model's).")
@model_option
@case_option
@json_option
def aero(km, wake_rows, alpha, rom_modes, rom_correction, model, case_file, as_json):
    """Vortex-lattice facts: sizes, steady lift slope, eigenvalues, ROM size (eqs 23–26, 32–34)."""
    inputs = _inputs("aero", case_file, model, {"lattice.km": km, "lattice.wake_rows": wake_rows,
                                                "lattice.alpha": alpha, "rom.n_modes": rom_modes,
                                                "rom.correction": rom_correction})
    _emit(_system(inputs).aero().to_dict(), as_json)


@cli.command()
@click.option("--store-span", default=None,
              help="y_s/c, a comma-separated list, or 'none' (wing alone); default the case file's ([store] "
                   "span_fraction or [sweep] store_spans), else 0.29.")
@click.option("--full", is_flag=True, help="Use the full vortex lattice instead of the ROM.")
@click.option("--speed-min", type=FINITE, default=2.0, show_default=True, help="Lowest speed scanned [m/s].")
@click.option("--speed-max", type=FINITE, default=60.0, show_default=True, help="Highest speed scanned [m/s].")
@model_option
@case_option
@click.option("--json", "as_json", is_flag=True, help="Print JSON (a list for several spans).")
def flutter(store_span, full, speed_min, speed_max, model, case_file, as_json):
    """Linear flutter speed and frequency (paper Fig. 4)."""
    inputs = _inputs("flutter", case_file, model, {"store_span": _span_option(store_span)}, full_lattice=full)
    source = _structure_source(case_file)
    boundary = _system(inputs, source).flutter_boundary(inputs.store_spans, (speed_min, speed_max),
                                                        full_lattice=full)
    results = [r.to_dict() | ({} if source is None else {"structure_source": str(source)}) for r in boundary.results]
    if as_json:
        _dump(results[0] if len(results) == 1 else results)
    else:
        for r in results:
            click.echo(f"store_span={r['store_span']} ({r['model']}): {r['message']}")


@cli.command()
@click.option("--store-span", default=None, help="y_s/c or 'none'; default the case file's, else 0.29.")
@click.option("--gap", type=FINITE, default=None, help="Freeplay gap ratio d = δ/h (default the case file's, else 0).")
@click.option("--speed-ratio", type=FINITE, default=None,
              help="U/Uf (Uf: linear flutter speed at this store span); or one value of [sweep] speed_ratios.")
@click.option("--speed", type=FINITE, default=None,
              help="Airspeed U [m/s] (instead of --speed-ratio); or one value of [sweep] speeds.")
@click.option("--ic", type=click.IntRange(1, 3), default=None,
              help="Paper's initial condition 1, 2 or 3 (default the case file's, else 1).")
@click.option("--beta0", type=FINITE, default=None, help="Initial store pitch [deg] (overrides --ic).")
@click.option("--duration", type=FINITE, default=None, help="Simulated time [s] (default the case file's, else 10).")
@click.option("--lyapunov", is_flag=True, help="Also estimate the largest Lyapunov exponent (a twin run).")
@click.option("--save", type=click.Path(dir_okay=False), default=None, help="Write the time histories (NetCDF).")
@model_option
@case_option
@json_option
@quiet_option
def simulate(store_span, gap, speed_ratio, speed, ic, beta0, duration, lyapunov, save, model, case_file, as_json,
             quiet):
    """Nonlinear time march of one case and its LCO metrics (paper Figs. 5–21)."""
    from .io.files import check_writable

    if save is not None:
        check_writable(save, what="save")
    inputs = _inputs("simulate", case_file, model, {
        "store_span": _span_option(store_span), "gap_ratio": gap, "speed": speed, "speed_ratio": speed_ratio,
        "ic": ic, "beta0": beta0, "duration": duration})
    source = _structure_source(case_file)
    with _progress(quiet, "simulate") as bar:
        runs = _system(inputs, source).simulate(speed=inputs.speed, speed_ratio=inputs.speed_ratio,
                                                gap_ratio=inputs.gap_ratio, ic=inputs.ic, lyapunov=lyapunov,
                                                progress=lambda f: bar.update(int(100 * f) - bar.n))
    out = runs.to_dict()
    if save:
        _save(runs.to_dataset(), inputs, out, save)
    _emit(out, as_json)


@cli.command()
@click.option("--store-span", type=FINITE, default=None,
              help="Store location y_s/c (default the case file's, else 0.68).")
@click.option("--gap", type=FINITE, default=None,
              help="Freeplay gap ratio d = δ/h (default the case file's, else 0.5).")
@click.option("--speed", type=FINITE, default=None,
              help="Airspeed U [m/s] (default one value of the case file's [sweep] speeds, else 26).")
@click.option("--grid", type=click.IntRange(2, 256), default=32, show_default=True,
              help="Initial conditions per axis (grid x grid runs).")
@click.option("--beta0-range", type=(FINITE, FINITE), default=(-2.0, 2.0), show_default=True,
              help="Initial store pitch range [deg].")
@click.option("--beta0-store", default=None, help="Several stores: the store (name) whose initial pitch is the axis.")
@click.option("--tip0-range", type=(FINITE, FINITE), default=(-5.0, 5.0), show_default=True,
              help="Initial tip displacement range w(0)/h (first plate mode).")
@click.option("--duration", type=FINITE, default=None,
              help="Simulated time per run [s] (default the case file's, else 10).")
@click.option("--save", type=click.Path(dir_okay=False), default=None, help="Write the map (NetCDF).")
@model_option
@case_option
@json_option
@quiet_option
def basins(store_span, gap, speed, grid, beta0_range, beta0_store, tip0_range, duration, save, model, case_file,
           as_json, quiet):
    """Basins of attraction: which initial condition (beta(0) x w_tip(0)) leads to which attractor."""
    from .io.files import check_writable

    if save is not None:
        check_writable(save, what="save")
    inputs = _inputs("basins", case_file, model, {"store_span": None if store_span is None else [store_span],
                                                  "gap_ratio": gap, "speed": speed, "duration": duration})
    with _progress(quiet, "basins") as bar:
        res = _system(inputs).basins(speed=inputs.speed, gap_ratio=inputs.gap_ratio, grid=grid, beta0_deg=beta0_range,
                                     tip0_over_h=tip0_range, integrator=inputs.integrator, beta0_store=beta0_store,
                                     progress=lambda f: bar.update(int(100 * f) - bar.n))
    out = res.to_dict()
    if save:
        _save(res.to_dataset(), inputs, out, save)
    _emit(out, as_json)


@cli.command()
@click.option("--store-span", type=FINITE, default=None,
              help="Store location y_s/c (default the case file's, else 0.68).")
@click.option("--gap", type=FINITE, default=None, help="Freeplay gap ratio d = δ/h (default the case file's, else 0).")
@click.option("--speed-range", type=(FINITE, FINITE), default=(18.0, 34.0), show_default=True,
              help="Speeds [m/s] the branches are traced over.")
@click.option("--harmonics", type=click.IntRange(1, 60), default=15, show_default=True,
              help="Harmonics H of the harmonic balance (0..H, even ones included).")
@click.option("--stability-every", type=click.IntRange(0, 1000), default=1, show_default=True,
              help="Floquet multipliers at every k-th branch point (0: none; they dominate the cost: docs/validation.md).")
@click.option("--seed/--no-seed", default=False, show_default=True,
              help="Also continue every periodic attractor of a coarse march (every 1 m/s x I.C.1-3, 20 s) that "
                   "lies on no branch, both ways in speed; mark speeds with none quasi-periodic or chaotic.")
@click.option("--refine-levels", type=click.IntRange(0, 10), default=None,
              help="Most levels of the marginal multipliers' re-check, 5 harmonics each [default: 3; 0: none].")
@click.option("--save", type=click.Path(dir_okay=False), default=None, help="Write the branches (NetCDF).")
@model_option
@case_option
@json_option
def branches(store_span, gap, speed_range, harmonics, stability_every, seed, refine_levels, save, model, case_file,
             as_json):
    """LCO branches in the flight speed with their stability, folds and bifurcations (harmonic balance)."""
    from .io.files import check_writable

    if save is not None:
        check_writable(save, what="save")
    inputs = _inputs("branches", case_file, model, {"store_span": None if store_span is None else [store_span],
                                                    "gap_ratio": gap})
    res = _system(inputs).branches(gap_ratio=inputs.gap_ratio, speed_range=speed_range, harmonics=harmonics,
                                   stability_every=stability_every, seed=seed, refine_levels=refine_levels)
    out = res.to_dict()
    if save:
        _save(res.to_dataset(), inputs, out, save)
    _emit(out, as_json)


@cli.command("config")
@click.option("--print", "print_", is_flag=True, help="Write the embedded default case file (the paper's) to stdout.")
@click.option("--check", type=click.Path(dir_okay=False), default=None, help="Validate a case file and print it in full.")
@model_option
def config_cmd(print_, check, model):
    """Case files: print the paper's configuration as TOML (or the named model's), or check one."""
    from .system import WingStore

    if check is not None:
        click.echo(WingStore.from_case(check, model).to_case(), nl=False)
    elif print_:
        click.echo(WingStore.preset(model or "paper").to_case(), nl=False)
    else:
        raise click.UsageError("give --print or --check FILE")


@cli.command()
@click.argument("case_file", type=click.Path(dir_okay=False))
@click.option("--out", "out_dir", type=click.Path(file_okay=False), required=True,
              help="Output directory: batches/*.nc as they finish, then sweep.nc.  Rerun to resume.")
@click.option("--workers", type=click.IntRange(min=0), default=None,
              help="Local worker processes (default: the number of cores; 0 runs in this process).")
@click.option("--scheduler", default=None, help="Address of a running Dask scheduler (e.g. tcp://10.0.0.1:8786).")
@click.option("--replace", is_flag=True, help="Discard the results of a different study already in --out.")
@model_option
@quiet_option
def sweep(case_file, out_dir, workers, scheduler, replace, model, quiet):
    """Run the [sweep] of CASE_FILE in batches (restartable; local processes or a Dask cluster)."""
    inputs = _inputs("sweep", case_file, model)
    t0 = time.perf_counter()
    table = _system(inputs).sweep(out_dir, workers=(os.cpu_count() or 1) if workers is None else workers,
                                  scheduler=scheduler, replace=replace, progress=not quiet)
    counts = ", ".join(f"{k}: {v}" for k, v in table.classification_counts().items())
    click.echo(f"{len(table)} cases ({table.system.name} model) -> {os.path.join(out_dir, 'sweep.nc')} "
               f"in {time.perf_counter() - t0:.1f} s; {counts}")


@cli.command()
@click.option("--out", "out_dir", type=click.Path(file_okay=False), default="wingstore-report", show_default=True,
              help="Output directory for report.html, figures/ and the NetCDF data.")
@click.option("--quick", is_flag=True, help="Fewer cases (the same record lengths; its time: docs/validation.md).")
@click.option("--workers", type=click.IntRange(min=0), default=None,
              help="Local worker processes for the nonlinear sweeps and the bifurcation diagrams (0: all in this "
                   "process; default: the sweeps here, the diagrams one process per core).")
@quiet_option
def reproduce(out_dir, quick, workers, quiet):
    """Run every study of the paper (model 'paper', with 'converged' and 'large-deflection' beside it) and write
    report.html."""
    from .reproduce import reproduce as run

    summary = run(out_dir, quick=quick, progress=not quiet, workers=workers)
    click.echo(f"report: {os.path.join(out_dir, 'report.html')} ({len(summary['figures'])} figures, "
               f"{summary['timings']['total_s']:.0f} s)")


@cli.command()
@click.argument("case_file", type=click.Path(dir_okay=False))
@click.option("--out", "out_dir", type=click.Path(file_okay=False), required=True,
              help="Output directory: index.md, the figures (PNG) and tables (CSV, JSON).")
@click.option("--duration", type=float, default=4.0, show_default=True, help="Record length of every march [s].")
@model_option
def report(case_file, out_dir, duration, model):
    """Figures and tables of CASE_FILE's wing: modes, V-g, flutter boundary, LCO amplitude per gap, a history
    and a bifurcation diagram (``wingstore.report.case``)."""
    from .report.case import case_report

    if out_dir == "":
        raise ConfigError("out: empty path")
    res = case_report(case_file, out_dir, model=model, duration=duration)
    click.echo(f"report: {os.path.join(out_dir, 'index.md')} ({len(res.files)} files, {res.seconds:.0f} s)")
    for line in res.notes:
        click.echo(line)


@cli.command()
@click.argument("case_file", type=click.Path(dir_okay=False))
@click.option("--out", "out_dir", type=click.Path(file_okay=False), required=True,
              help="Output directory: batches/ as they finish (rerun to resume), clearance.nc, summary.json, "
                   "figures/, clearance.html.")
@click.option("--samples", type=click.IntRange(min=1), default=None, help="Sample count (default [clearance] samples).")
@click.option("--workers", type=click.IntRange(min=0), default=None,
              help="Local worker processes (default: the number of cores; 0 runs in this process).")
@click.option("--scheduler", default=None, help="Address of a running Dask scheduler (e.g. tcp://10.0.0.1:8786).")
@click.option("--sobol", is_flag=True, help="Also first-order and total Sobol indices of the amplitude (Saltelli).")
@click.option("--replace", is_flag=True, help="Discard the results of a different study already in --out.")
@model_option
@json_option
@quiet_option
def clearance(case_file, out_dir, samples, workers, scheduler, sobol, replace, model, as_json, quiet):
    """Freeplay clearance of CASE_FILE's [uncertain] inputs over its [clearance] speeds: probabilities of an LCO
    and of exceeding each limit, amplitude quantiles, allowable gap, Sobol indices (restartable)."""
    from .clearance import read_clearance, run_clearance

    _refuse_source("clearance", case_file)
    cs, text = read_clearance(case_file, model, samples)
    if workers is None:
        workers = os.cpu_count() or 1
    res = run_clearance(cs, out_dir, workers=workers, scheduler=scheduler, case_file=text, progress=not quiet,
                        replace=replace, sobol=sobol)
    if as_json:
        _dump(dict(res))
        return
    if res["deterministic"]:
        click.echo("[uncertain] is empty: the deterministic case")
    click.echo(f"{res['n_samples']} samples x {len(res['speeds_m_s'])} speeds ({res['model']} model, "
               f"{res['n_runs']} runs) -> {os.path.join(out_dir, 'clearance.html')} in {res['seconds']:.1f} s; "
               f"{res['n_diverged']} sample(s) failed somewhere")
    for k, u in enumerate(res["speeds_m_s"]):
        parts = [f"P(LCO) {res['p_lco'][k]:.3g}"]
        parts += [f"P({n}) {lim['probability'][k]:.3g} [{lim['ci_low'][k]:.3g}, {lim['ci_high'][k]:.3g}]"
                  for n, lim in res["limits"].items()]
        ag = res.get("allowable_gap_ratio")
        if ag and ag["value"][k] is not None:
            parts.append(f"allowable d {ag['value'][k]:.3g}")
        click.echo(f"U = {u:g} m/s: " + ", ".join(parts))


@cli.command("import-nastran")
@click.argument("deck", type=click.Path(dir_okay=False))
@click.option("--modes", "modes_file", type=click.Path(dir_okay=False), required=True,
              help="The modes: an F06 with REAL EIGENVECTOR tables (OP2 is not read).")
@click.option("--out", "out_file", type=click.Path(dir_okay=False), required=True,
              help="The neutral modal NetCDF file to write.")
@click.option("--subcase", type=click.IntRange(min=0), default=None, help="Subcase of the eigenvectors (default: the first).")
@click.option("--flutter", "flutter_sid", type=int, default=None,
              help="Also run this FLUTTER card of the deck (PK) on the vortex lattice of its panels.")
@click.option("--summary", "summary_file", type=click.Path(dir_okay=False), default=None,
              help="With --flutter: write the V-g / V-f table in the layout of Nastran's FLUTTER SUMMARY.")
@click.option("--vg-plot", "vg_plot", type=click.Path(dir_okay=False), default=None,
              help="With --flutter: draw the V-g / V-f curves (PNG, PDF or SVG), Nastran's beside them with "
                   "--reference.")
@click.option("--velocity-range", "velocity_range", type=(FINITE, FINITE), default=None,
              help="With --flutter: only the card's velocities in [LO, HI] m/s.")
@click.option("--reference", "reference_f06", type=click.Path(dir_okay=False), default=None,
              help="An F06 with Nastran's FLUTTER SUMMARY of the same card: its crossings are reported and drawn.")
@json_option
def import_nastran_cmd(deck, modes_file, out_file, subcase, flutter_sid, summary_file, vg_plot, velocity_range,
                       reference_f06, as_json):
    """Import a Nastran deck (BDF) and its modes (F06) into a neutral modal NetCDF file (docs/nastran.md)."""
    from .nastran.summary import import_summary

    _emit(import_summary(deck, modes_file, out_file, subcase=subcase, flutter_sid=flutter_sid, summary=summary_file,
                         vg_plot=vg_plot, velocity_range=velocity_range, reference=reference_f06, vg=as_json), as_json)


@cli.command("freeplay-lco")
@click.argument("modal_file", type=click.Path(dir_okay=False))
@click.option("--spring", "spring_id", type=int, default=None, help="The CELAS id of the spring with freeplay.")
@click.option("--grids", type=(int, int, int, int), default=None,
              help="The spring as G1 C1 G2 C2 (components 1-6; G2 = 0: ground) instead of a CELAS.")
@click.option("--stiffness", type=FINITE, default=None, help="The spring's nominal stiffness (with --grids).")
@click.option("--gap", type=FINITE, required=True, help="Freeplay gap δ of the spring [m or rad].")
@click.option("--speed", type=FINITE, required=True, help="Airspeed [m/s].")
@click.option("--density", type=FINITE, default=None, help="Air density [kg/m3] (default the file's RHOREF).")
@click.option("--n-modes", type=int, default=None, help="Keep the first N modes (default all).")
@click.option("--fictitious-mass", type=FINITE, default=0.0, show_default=True,
              help="The modes were computed with this mass on the spring's deflection [kg]: removed again.")
@click.option("--duration", type=FINITE, default=0.0, show_default=True,
              help="Also march this long [s] from the spring deflected by --x0 gaps (0: no march).")
@click.option("--x0", type=FINITE, default=5.0, show_default=True, help="Initial spring deflection / gap.")
@click.option("--branches", type=(FINITE, FINITE, int), default=None,
              help="Also the describing-function LCO branches at N speeds from LO to HI [m/s].")
@json_option
def freeplay_lco(modal_file, spring_id, grids, stiffness, gap, speed, density, n_modes, fictitious_mass, duration,
                 x0, branches, as_json):
    """Freeplay LCO in a named spring of an imported aircraft (a modal file of import-nastran; docs/nastran.md):
    flutter speeds with the spring engaged and free, the describing-function LCOs, and a time march."""
    from .nastran.freeplay import freeplay_lco_summary
    from .nastran.modal import read_modal

    out = freeplay_lco_summary(read_modal(modal_file), spring=spring_id, grids=grids, stiffness=stiffness, gap=gap,
                               speed=speed, density=density, n_modes=n_modes, fictitious_mass=fictitious_mass,
                               duration=duration, x0=x0, branches=branches)
    _emit(out, as_json)


from .nastran.cli_studies import register as _register_aircraft_studies  # noqa: E402

_register_aircraft_studies(cli, FINITE, json_option, _emit)  # ``freeplay-study``: the aircraft's studies


def _fail(message: str, code: int = 2) -> None:
    click.echo(f"error: {message}", err=True)
    sys.exit(code)


def main(argv=None) -> None:
    """Entry point: every error is one line on stderr (status 2 for bad input or unwritable output)."""
    from .io.files import OutputError
    from .sweep import SweepInterrupted

    signal.signal(signal.SIGTERM, _on_sigterm)
    try:
        cli.main(args=argv, prog_name="wingstore", standalone_mode=False)
    except click.exceptions.Exit as exc:
        sys.exit(exc.exit_code)
    except click.exceptions.Abort:
        _fail("interrupted", 130)
    except click.ClickException as exc:
        _fail(exc.format_message().replace("\n", " "), exc.exit_code)
    except (ConfigError, ValueError, OutputError) as exc:
        _fail(str(exc).splitlines()[0] if str(exc) else type(exc).__name__)
    except SweepInterrupted as exc:
        _fail(str(exc), 130)
    except KeyboardInterrupt:
        _fail("interrupted", 130)
    except MemoryError:
        _fail("out of memory: reduce the problem (duration, cases, mesh or modes)")
    except RuntimeError as exc:
        from .analysis.branches import ContinuationError

        if not isinstance(exc, ContinuationError):
            raise
        _fail(str(exc).splitlines()[0], 1)  # a numerical failure with its reason, not a bug: one line, status 1


if __name__ == "__main__":  # pragma: no cover
    main()
