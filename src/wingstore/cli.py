"""Command line: parse -> library call -> print/save.  Thin on purpose."""

from __future__ import annotations

import dataclasses
import json
import logging
import sys
import time

import click
import numpy as np

from .config import ConfigError, Lattice, ModelConfig, Planform, ROM

log = logging.getLogger("wingstore")


def _fail(message: str) -> None:
    click.echo(f"error: {message}", err=True)
    sys.exit(2)


class _Guard(click.Group):
    """Turn configuration errors into one-line messages (no traceback)."""

    def invoke(self, ctx):
        try:
            return super().invoke(ctx)
        except (ConfigError, ValueError) as exc:
            _fail(str(exc).splitlines()[0])


def _setup_logging(quiet: bool) -> None:
    logging.basicConfig(level=logging.WARNING if quiet else logging.INFO, format="%(levelname)s %(name)s: %(message)s")
    logging.getLogger("skfem").setLevel(logging.WARNING)


def _config(thickness=None, mesh=None, n_modes=None, clamp_length=None, km=None, wake_rows=None, alpha=None,
            rom_modes=None) -> ModelConfig:
    cfg = ModelConfig()
    plate = cfg.plate
    if thickness is not None or mesh is not None or n_modes is not None:
        plate = dataclasses.replace(
            plate,
            **{k: v for k, v in dict(thickness=thickness, mesh_divisions=mesh, n_modes=n_modes).items() if v is not None},
        )
    planform = cfg.planform
    if clamp_length is not None:
        if not 0 < clamp_length <= planform.root_chord:
            raise ConfigError(f"clamp_length: must lie in (0, {planform.root_chord}] m (the root chord)")
        mid = 0.5 * (planform.clamp_start + planform.clamp_end)
        planform = Planform(root_chord=planform.root_chord, clamp_start=mid - clamp_length / 2, clamp_end=mid + clamp_length / 2)
    lattice = cfg.lattice
    opts = {k: v for k, v in dict(km=km, wake_rows=wake_rows, alpha=alpha).items() if v is not None}
    if opts:
        lattice = Lattice(**{**dataclasses.asdict(lattice), **opts})
    rom = cfg.rom if rom_modes is None else ROM(n_modes=rom_modes)
    return dataclasses.replace(cfg, plate=plate, planform=planform, lattice=lattice, rom=rom)


def _base_config(case_file) -> ModelConfig:
    if case_file is None:
        return ModelConfig()
    from .casefile import load_study

    return load_study(case_file).model


def _case_spans(store_span, base: ModelConfig) -> list[float | None]:
    """--store-span if given, else the base model's store location (None: no store; the paper's is 0.29)."""
    if store_span is not None:
        return _spans(store_span)
    return [base.store.span_fraction if base.store is not None else None]


def _spans(text: str) -> list[float | None]:
    out = []
    for tok in text.split(","):
        tok = tok.strip().lower()
        if tok in ("none", "no", "off"):
            out.append(None)
        else:
            try:
                out.append(float(tok))
            except ValueError:
                raise ConfigError(f"store_span: {tok!r} is not a number or 'none'") from None
    return out


def _emit(out: dict, as_json: bool) -> None:
    if as_json:
        _dump(out)
    else:
        for k, v in out.items():
            click.echo(f"{k}: {v}")


def _dump(obj) -> None:
    click.echo(json.dumps(obj, indent=2, default=lambda o: o.tolist() if isinstance(o, np.ndarray) else str(o)))


@click.group(cls=_Guard)
@click.version_option(package_name="wingstore")
def main() -> None:
    """wingstore: flutter and LCO of a delta-wing plate with an external store and freeplay
    (Tang & Dowell 2006).  Every command runs the paper's configuration unless told otherwise."""


@main.command()
@click.option("--store-span", default=None, help="Store location y_s/c (fore attachment on the leading edge).")
@click.option("--thickness", type=float, default=None, help="Plate thickness h [m] (default 1.47e-3).")
@click.option("--mesh", type=int, default=None, help="Mesh divisions along the root (default 30).")
@click.option("--n-modes", type=int, default=None, help="Transverse plate modes nxy (default 10).")
@click.option("--clamp-length", type=float, default=None, help="Root clamp length [m], centred (default 0.2286).")
@click.option("--json", "as_json", is_flag=True, help="Print one JSON object.")
@click.option("--quiet", is_flag=True, help="Only warnings and errors on stderr.")
def modes(store_span, thickness, mesh, n_modes, clamp_length, as_json, quiet):
    """Plate-alone and wing/store natural frequencies (SPEC §2–3, paper Fig. 3)."""
    _setup_logging(quiet)
    from .model import build_model
    from .reproduce import PAPER
    from .structure.plate import plate_modes

    cfg = _config(thickness=thickness, mesh=mesh, n_modes=n_modes, clamp_length=clamp_length)
    t0 = time.perf_counter()
    pm = plate_modes(cfg.planform, cfg.plate)
    out = {
        "plate_frequencies_hz": [float(f) for f in pm.frequencies_hz],
        "paper_plate_frequencies_hz": PAPER["plate_frequencies_hz"],
        "store_pitch_frequency_hz": cfg.store.pitch_frequency_hz,
        "paper_store_pitch_frequency_hz": PAPER["store_pitch_frequency_hz"],
        "youngs_modulus_pa": cfg.plate.youngs_modulus,
    }
    if store_span is not None:
        span = _spans(store_span)[0]
        model = build_model(cfg.with_store_span(span))
        out["store_span"] = span
        out["wing_store_frequencies_hz"] = [float(f) for f in model.structure.natural_frequencies()[0]]
    out["seconds"] = time.perf_counter() - t0
    _emit(out, as_json)


@main.command()
@click.option("--km", type=int, default=None, help="Elements along the root chord (default 15).")
@click.option("--wake-rows", type=int, default=None, help="Wake elements per strip (default 35).")
@click.option("--alpha", type=float, default=None, help="Last-wake-element relaxation, 0 < α ≤ 1 (default 0.99).")
@click.option("--rom-modes", type=int, default=None, help="Retained aerodynamic eigenmodes Ra (default 9).")
@click.option("--rom-correction", type=click.Choice(["rate", "static", "none"]), default="rate", show_default=True,
              help="Correction for the truncated modes (static = the paper's eq 34).")
@click.option("--json", "as_json", is_flag=True, help="Print one JSON object.")
@click.option("--quiet", is_flag=True, help="Only warnings and errors on stderr.")
def aero(km, wake_rows, alpha, rom_modes, rom_correction, as_json, quiet):
    """Vortex-lattice facts: sizes, steady lift slope, eigenvalues, ROM size (SPEC §5–6)."""
    _setup_logging(quiet)
    from .aero.lattice import delta_lattice, vortex_lattice
    from .aero.rom import lattice_eigen, reduced_state_space
    from .aero.steady import steady_lift_slope

    cfg = _config(km=km, wake_rows=wake_rows, alpha=alpha, rom_modes=rom_modes)
    geom = delta_lattice(cfg.planform, cfg.lattice)
    if cfg.rom.n_modes > geom.n_vortices:
        raise ConfigError(f"rom_modes: Ra = {cfg.rom.n_modes} is larger than the lattice ({geom.n_vortices} vortices)")
    lat = vortex_lattice(geom)
    z = lattice_eigen(lat)
    rom = reduced_state_space(lat, z, cfg.rom.n_modes, correction=rom_correction)
    out = {
        "n_wing_vortices": geom.n_wing,
        "n_wake_vortices": geom.n_wake,
        "element_size_m": geom.dx,
        "steady_lift_slope_per_rad": steady_lift_slope(lat, cfg.planform.area),
        "rom_modes": rom.n_states,
        "rom_correction": rom_correction,
        "rom_eigenvalues": [[float(v.real), float(v.imag)] for v in rom.eigenvalues],
        "max_abs_eigenvalue": float(np.abs(z.z).max()),
        "alpha": geom.alpha,
    }
    _emit(out, as_json)


@main.command()
@click.option("--store-span", default=None,
              help="y_s/c, a comma-separated list, or 'none' (wing alone); default the case file's, else 0.29.")
@click.option("--full", is_flag=True, help="Use the full vortex lattice instead of the ROM.")
@click.option("--speed-min", type=float, default=2.0, show_default=True, help="Lowest speed scanned [m/s].")
@click.option("--speed-max", type=float, default=60.0, show_default=True, help="Highest speed scanned [m/s].")
@click.option("--json", "as_json", is_flag=True, help="Print JSON (a list for several spans).")
@click.option("--case", "case_file", type=click.Path(dir_okay=False), default=None,
              help="Case file (TOML) for the model; default the paper's configuration.")
@click.option("--quiet", is_flag=True, help="Only warnings and errors on stderr.")
def flutter(store_span, full, speed_min, speed_max, as_json, case_file, quiet):
    """Linear flutter speed and frequency (paper Fig. 4)."""
    _setup_logging(quiet)
    from .analysis.flutter import flutter_speed
    from .model import build_model

    base = _base_config(case_file)
    spans = _case_spans(store_span, base)
    results = []
    for s in spans:
        model = build_model(base.with_store_span(s))
        r = flutter_speed(model, (speed_min, speed_max), aero="full" if full else "rom")
        results.append(r.to_dict())
    if as_json:
        _dump(results[0] if len(results) == 1 else results)
    else:
        for r in results:
            click.echo(f"store_span={r['store_span']}: {r['message']}")


@main.command()
@click.option("--store-span", default=None,
              help="y_s/c or 'none'; default the case file's, else 0.29.")
@click.option("--gap", type=float, default=0.0, show_default=True, help="Freeplay gap ratio d = δ/h.")
@click.option("--speed-ratio", type=float, default=None, help="U/Uf (Uf: linear flutter speed at this store span).")
@click.option("--speed", type=float, default=None, help="Airspeed U [m/s] (instead of --speed-ratio).")
@click.option("--ic", type=click.IntRange(1, 3), default=1, show_default=True, help="Paper's initial condition 1, 2 or 3.")
@click.option("--beta0", type=float, default=None, help="Initial store pitch [deg] (overrides --ic).")
@click.option("--duration", type=float, default=10.0, show_default=True, help="Simulated time [s].")
@click.option("--save", type=click.Path(dir_okay=False), default=None, help="Write the time histories (NetCDF).")
@click.option("--json", "as_json", is_flag=True, help="Print one JSON object.")
@click.option("--case", "case_file", type=click.Path(dir_okay=False), default=None,
              help="Case file (TOML) for the model; default the paper's configuration.")
@click.option("--quiet", is_flag=True, help="Only warnings and errors on stderr.")
def simulate(store_span, gap, speed_ratio, speed, ic, beta0, duration, save, as_json, case_file, quiet):
    """Nonlinear time march of one case and its LCO metrics (paper Figs. 5–21)."""
    _setup_logging(quiet)
    from .analysis.flutter import flutter_speed
    from .analysis.lco import lco_metrics
    from .analysis.simulate import Case, InitialCondition, paper_ic
    from .analysis.simulate import simulate as run
    from .model import build_model

    if (speed is None) == (speed_ratio is None):
        raise ConfigError("speed: give exactly one of --speed and --speed-ratio")
    if gap < 0:
        raise ConfigError("gap: freeplay gap must be non-negative")
    base = _base_config(case_file)
    span = _case_spans(store_span, base)[0]
    cfg = base.with_store_span(span)
    model = build_model(cfg)
    uf = flutter_speed(model).speed
    if speed is None:
        if uf is None:
            raise ConfigError("speed_ratio: no linear flutter speed found; give --speed")
        speed = speed_ratio * uf
    init = paper_ic(ic) if beta0 is None else InitialCondition(beta_deg=beta0, name="custom")
    hist = run([Case(store_span=span, speed=speed, gap_ratio=gap, ic=init)], duration=duration, config=cfg)
    met = lco_metrics(hist).row(0)
    out = {"status": hist.status[0], "store_span": span, "gap_ratio": gap, "ic": init.name,
           "flutter_speed_m_s": uf, "speed_m_s": speed, "speed_ratio": speed / uf if uf else None, **met}
    if save:
        from .io.results import write_histories

        write_histories(hist, save, cfg)
        out["saved"] = save
    _emit(out, as_json)


@main.command("config")
@click.option("--print", "print_", is_flag=True, help="Write the embedded default case file (the paper's) to stdout.")
@click.option("--check", type=click.Path(dir_okay=False), default=None, help="Validate a case file and print it in full.")
def config_cmd(print_, check):
    """Case files: print the paper's configuration as TOML, or check one (errors name key and line)."""
    from .casefile import dumps_study, load_study

    if check:
        click.echo(dumps_study(load_study(check)), nl=False)
    elif print_:
        click.echo(dumps_study(), nl=False)
    else:
        raise click.UsageError("give --print or --check FILE")


@main.command()
@click.argument("case_file", type=click.Path(dir_okay=False))
@click.option("--out", "out_dir", type=click.Path(file_okay=False), required=True,
              help="Output directory: batches/*.nc as they finish, then sweep.nc.  Rerun to resume.")
@click.option("--workers", type=int, default=None,
              help="Local worker processes (default: the number of cores; 0 runs in this process).")
@click.option("--scheduler", default=None, help="Address of a running Dask scheduler (e.g. tcp://10.0.0.1:8786).")
@click.option("--quiet", is_flag=True, help="No progress bar; only warnings and errors.")
def sweep(case_file, out_dir, workers, scheduler, quiet):
    """Run the [sweep] of CASE_FILE in batches (restartable; local processes or a Dask cluster)."""
    import os

    _setup_logging(quiet)
    from .casefile import read_study
    from .sweep import run_sweep

    study, text = read_study(case_file)
    if workers is None:
        workers = os.cpu_count() or 1
    if workers < 0:
        raise ConfigError("workers: must be non-negative")
    t0 = time.perf_counter()
    ds = run_sweep(study, out_dir, workers=workers, scheduler=scheduler, case_file=text, progress=not quiet)
    counts = {k: int(v) for k, v in zip(*np.unique(ds["classification"].values, return_counts=True))}
    click.echo(f"{ds.sizes['case']} cases -> {out_dir}/sweep.nc in {time.perf_counter() - t0:.1f} s; {counts}")


@main.command()
@click.option("--out", "out_dir", type=click.Path(file_okay=False), default="wingstore-report", show_default=True,
              help="Output directory for report.html, figures/ and the NetCDF data.")
@click.option("--quick", is_flag=True, help="Coarser sweeps and shorter records (a few minutes on 2 cores).")
@click.option("--workers", type=int, default=0, show_default=True,
              help="Local worker processes for the nonlinear sweep (0: this process).")
@click.option("--quiet", is_flag=True, help="No progress bars; only warnings and errors.")
def reproduce(out_dir, quick, workers, quiet):
    """Run every study of the paper on the embedded default and write report.html, figures and data."""
    _setup_logging(quiet)
    from .reproduce import reproduce as run

    summary = run(out_dir, quick=quick, progress=not quiet, workers=workers)
    click.echo(f"report: {out_dir}/report.html ({len(summary['figures'])} figures, "
               f"{summary['timings']['total_s']:.0f} s)")


if __name__ == "__main__":  # pragma: no cover
    main()
