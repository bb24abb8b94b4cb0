"""One aeroelastic system and its studies: ``wingstore.WingStore``.

A :class:`WingStore` is a frozen description of one wing/store system — a named model
(``paper``, ``converged``, ``large-deflection``) with any keys of the case file
overridden, the store location and its freeplay gap, and the settings of the time
march and of a sweep.  Its methods are the studies; each returns a result object of
:mod:`wingstore.results` that prints a short summary, converts itself to an
:class:`xarray.Dataset` (``to_dataset``), a NetCDF file (``to_netcdf``) and the
command line's JSON (``to_dict``), and draws its natural picture (``plot``)::

    import wingstore as ws

    wing = ws.WingStore.preset("paper", store_span=0.68)
    f = wing.flutter()
    runs = wing.simulate(speed_ratio=[0.9, 1.1, 1.22], gap_ratio=[0.0, 0.5], ic=1, duration=2.0)
    runs.metrics()

The built model (plate modes, lattice, ROM) is built once per configuration and kept in
memory and in the model cache (:mod:`wingstore.model`); a system is cheap to copy with
:meth:`WingStore.replace`.  Every input is validated by the configuration classes of
:mod:`wingstore.config`, so a bad value is refused with a one-line
:class:`~wingstore.config.ConfigError` naming it before any work starts.
"""

from __future__ import annotations

import dataclasses
import itertools
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from .config import (MAX_GAP_RATIO, MAX_SPEED, MODELS, Case, ConfigError, InitialCondition, Integrator, ModelConfig,
                     Study, Sweep, check_speed_range, check_value)

__all__ = ["WingStore"]

_UNSET = object()
#: the case-file tables :meth:`WingStore.replace` takes as keyword dictionaries
TABLES = ("planform", "plate", "store", "freeplay", "lattice", "rom", "air", "damping", "integrator", "sweep")


def _as_list(value) -> list:
    """A scalar or a sequence as a list (strings and ``None`` are scalars)."""
    if value is None or isinstance(value, (str, bytes)) or np.ndim(value) == 0:
        return [value]
    return list(value)


def _stores(stores) -> tuple:
    """Stores given as :class:`~wingstore.config.Store` objects or dictionaries of ``[store]`` keys."""
    from .config import Store

    if isinstance(stores, (str, bytes, dict, Store)) or not hasattr(stores, "__iter__"):
        raise ConfigError(f"stores: expected a sequence of wingstore.config.Store or of dictionaries, got "
                          f"{type(stores).__name__}")
    out = []
    for k, s in enumerate(stores):
        if isinstance(s, dict):
            try:
                s = Store(**s)
            except TypeError as exc:
                raise ConfigError(f"stores[{k}]: {exc}") from None
        if not isinstance(s, Store):
            raise ConfigError(f"stores[{k}]: expected a wingstore.config.Store or a dictionary, got {type(s).__name__}")
        out.append(s)
    return tuple(out)


def _sensors(sensors) -> tuple:
    """Named sensors ``{name: (x, y)}`` [m] as :class:`~wingstore.config.Sensor` objects."""
    from .config import Sensor

    if not isinstance(sensors, dict):
        raise ConfigError(f"sensors: expected a dictionary {{name: (x, y)}}, got {type(sensors).__name__}")
    out = []
    for name, xy in sensors.items():
        if np.ndim(xy) != 1 or len(xy) != 2:
            raise ConfigError(f"sensors.{name}: expected (x, y), two numbers [m], got {xy!r}")
        out.append(Sensor(name=name, x=xy[0], y=xy[1]))
    return tuple(out)


@dataclass(frozen=True, kw_only=True)
class WingStore:
    """A frozen wing/store aeroelastic system: the model, the time-march settings and a sweep.

    Build one with :meth:`preset` or :meth:`from_case`, change it with :meth:`replace`.

    Parameters
    ----------
    study
        The :class:`~wingstore.config.Study` it describes (what a case file holds): the
        model configuration, the integrator of the time march and the sweep settings.
    case_text
        The case file's own text when the system came from one (kept as provenance).
    structure_source
        A neutral modal file (``[structure] source``, ``docs/nastran.md``) whose modes replace the plate's:
        :meth:`modes`, :meth:`flutter` and :meth:`simulate` (linear plate) run on it, the other studies refuse it.
    """

    study: Study = field(default_factory=Study)
    case_text: str | None = field(default=None, compare=False, repr=False)
    structure_source: str | None = None

    # ---- construction -------------------------------------------------------------------------

    @classmethod
    def preset(cls, name: str = "paper", *, store_span=_UNSET, gap_ratio=_UNSET, stores=_UNSET, sensors=_UNSET,
               **tables) -> "WingStore":
        """The named model ``name`` with the store at ``store_span`` (y_s/c; ``None``: no store).

        Parameters
        ----------
        name
            ``"paper"`` (the default), ``"converged"`` or ``"large-deflection"``.
        store_span, gap_ratio
            Store location y_s/c and freeplay gap ratio d = δ/h.
        stores, sensors
            Several stores and named sensors (see :meth:`replace`).
        **tables
            Case-file tables as dictionaries, e.g. ``plate={"thickness": 1.2e-3}``
            (see :meth:`replace`).
        """
        if name not in MODELS:
            raise ConfigError(f"model: unknown model {name!r} (known: {', '.join(MODELS)})")
        base = cls(study=Study(config=ModelConfig.preset(name)))
        return base.replace(store_span=store_span, gap_ratio=gap_ratio, stores=stores, sensors=sensors, **tables)

    @classmethod
    def from_case(cls, path, model: str | None = None) -> "WingStore":
        """The system of a case file (TOML); ``model`` replaces the file's ``model`` key.

        Errors name the file, the line and the key (:class:`~wingstore.casefile.CaseFileError`).
        """
        from .casefile import read_study
        from .nastran.source import case_structure_source

        study, text = read_study(path, model)
        source = case_structure_source(path)
        return cls(study=study, case_text=text, structure_source=None if source is None else str(source))

    def replace(self, *, store_span=_UNSET, gap_ratio=_UNSET, stores=_UNSET, sensors=_UNSET,
                **tables) -> "WingStore":
        """A copy with the store moved, the gap changed or any case-file keys set.

        Parameters
        ----------
        store_span
            y_s/c of the store's fore attachment; ``None`` removes the store.
        gap_ratio
            Freeplay gap d = δ/h of the store's aft attachment (of every store without its own ``gap_ratio``).
        stores
            Every store: a sequence of :class:`~wingstore.config.Store` or of dictionaries of ``[store]`` keys
            (empty: no store); the first is the one ``store_span`` (applied after) moves.
        sensors
            Named sensors ``{name: (x, y)}`` [m] whose w and acceleration the time march records.
        **tables
            ``table={key: value}`` for the case-file tables ``planform``, ``plate``, ``store``,
            ``freeplay``, ``lattice``, ``rom``, ``air``, ``damping``, ``integrator`` and ``sweep``;
            validated exactly like a case file's keys.
        """
        from .casefile import with_overrides

        unknown = sorted(set(tables) - set(TABLES))
        if unknown:
            raise ConfigError(f"{unknown[0]}: unknown table (known: {', '.join(TABLES)})")
        overrides = {t: dict(v) for t, v in tables.items() if v}
        for t, v in tables.items():
            if not isinstance(v, dict):
                raise ConfigError(f"{t}: expected a dictionary of keys (e.g. {t}={{...}})")
        if gap_ratio is not _UNSET:
            overrides.setdefault("freeplay", {})["gap_ratio"] = gap_ratio
        study = with_overrides(self.study, overrides) if overrides else self.study
        if stores is not _UNSET:
            study = dataclasses.replace(study, config=study.config.with_stores(_stores(stores)))
        if sensors is not _UNSET:
            study = dataclasses.replace(study, config=dataclasses.replace(study.config, sensors=_sensors(sensors)))
        if store_span is not _UNSET:
            if store_span is not None and (isinstance(store_span, bool) or not isinstance(store_span, (int, float))):
                raise ConfigError(f"store_span: expected a number or None (got {store_span!r})")
            study = dataclasses.replace(study, config=study.config.with_store_span(
                None if store_span is None else float(store_span)))
        return dataclasses.replace(self, study=study)

    # ---- what it is ---------------------------------------------------------------------------

    @property
    def config(self) -> ModelConfig:
        """The model configuration (:class:`~wingstore.config.ModelConfig`)."""
        return self.study.config

    @property
    def integrator(self) -> Integrator:
        """The settings of the nonlinear time march."""
        return self.study.integrator

    @property
    def sweep_settings(self) -> Sweep:
        """The sweep of :meth:`sweep` (the case file's ``[sweep]``)."""
        return self.study.sweep

    @property
    def name(self) -> str:
        """The named model (``paper``, ``converged``, ``large-deflection``) or ``custom``."""
        return self.config.model_name

    @property
    def store_span(self) -> float | None:
        """y_s/c of the store (``None``: no store)."""
        return self.config.store.span_fraction if self.config.store is not None else None

    @property
    def stores(self) -> tuple:
        """Every store (:class:`~wingstore.config.Store`), the first the one ``store_span`` moves."""
        return self.config.stores

    @property
    def gap_ratio(self) -> float:
        """The freeplay gap ratio d = δ/h of a single run."""
        return self.config.freeplay.gap_ratio

    @cached_property
    def model(self):
        """The built :class:`~wingstore.model.AeroelasticModel` (memoised and disk-cached)."""
        if self.structure_source is not None:
            from .nastran.source import model_on_source

            return model_on_source(self.structure_source, self.config)
        from .model import build_model

        return build_model(self.config)

    def check_source(self, study: str) -> None:
        """Refuse ``study`` where it cannot run on this system's modal file (``structure_source``): only
        ``modes``, ``flutter`` and ``simulate`` (with the linear plate) do; nothing to check without one."""
        if self.structure_source is None:
            return
        from .nastran.source import aircraft_refusal

        why = aircraft_refusal(self.structure_source, study, float(self.config.planform.root_chord))
        if why is not None:
            raise ConfigError(why)
        if study == "simulate" and self.integrator.plate_nonlinearity:
            raise ConfigError("structure.source: simulate on a modal file needs [integrator] plate_nonlinearity = "
                              "false (the plate's nonlinear force needs the plate's own modes)")
        if study not in ("modes", "flutter", "simulate"):
            raise ConfigError(f"structure.source: {study} does not run on a modal file (modes, flutter and "
                              "simulate do; the plate's nonlinear force needs the plate's own modes)")

    @cached_property
    def flutter_speed_m_s(self) -> float | None:
        """U_f [m/s] of :meth:`flutter` over its default speed range, the speed behind every ``speed_ratio``
        (``None``: none found; computed once per system)."""
        return self.flutter().speed_m_s

    def __repr__(self) -> str:
        n = len(self.stores)
        span = ("no store" if self.store_span is None else f"store at y_s/c = {self.store_span:g}" if n == 1 else
                f"{n} stores at y_s/b = {', '.join(f'{s.span_fraction:g}' for s in self.stores)}")
        return f"WingStore({self.name!r}, {span}, gap d = {self.gap_ratio:g})"

    def to_case(self) -> str:
        """The case file (TOML text) of this system, every key in full."""
        from .casefile import dumps_study

        return dumps_study(self.study)

    # ---- studies ------------------------------------------------------------------------------

    def modes(self):
        """Natural frequencies of the plate alone and of the wing with its store (paper Fig. 3).

        Returns
        -------
        wingstore.results.Modes
        """
        from .results import Modes

        return Modes(system=self, model=self.model)

    def aero(self):
        """The vortex lattice and its eigenmode reduction: sizes, steady lift slope, eigenvalues (eqs 23–26, 32–34).

        Returns
        -------
        wingstore.results.Aero
        """
        from .model import aero_state_space, build_wing
        from .results import Aero

        wing = build_wing(self.config)
        return Aero(system=self, wing=wing, rom=aero_state_space(wing, self.config.rom))

    def flutter(self, speed_range: tuple[float, float] = (2.0, 60.0), *, full_lattice: bool = False):
        """Linear flutter speed and frequency (the lowest crossing in ``speed_range`` [m/s]).

        Returns
        -------
        wingstore.results.Flutter
            ``speed_m_s`` and ``frequency_hz`` (``None`` where no flutter was found), the
            critical root's make-up; ``plot()`` draws the V-g diagram.
        """
        from .analysis.flutter import flutter_speed
        from .results import Flutter

        lo, hi = check_speed_range(speed_range)
        return Flutter(system=self, result=flutter_speed(self.model, (lo, hi), full_lattice=full_lattice),
                       full_lattice=full_lattice)

    def flutter_boundary(self, store_spans, speed_range: tuple[float, float] = (2.0, 60.0), *,
                         full_lattice: bool = False):
        """Flutter speed and frequency against the store location (paper Fig. 4).

        Parameters
        ----------
        store_spans
            y_s/c values (``None`` for the wing alone).

        Returns
        -------
        wingstore.results.FlutterBoundary
        """
        from .results import FlutterBoundary

        spans = _as_list(store_spans)
        results = tuple(self.replace(store_span=s).flutter(speed_range, full_lattice=full_lattice) for s in spans)
        return FlutterBoundary(system=self, results=results)

    def cases(self, *, speed=None, speed_ratio=None, gap_ratio=None, ic=1, beta0_deg=None) -> list[Case]:
        """The broadcast cases of :meth:`simulate` (every combination of the given values).

        ``speed_ratio`` is U/Uf with Uf the linear flutter speed of this system (:attr:`flutter_speed_m_s`): the
        one place a speed ratio becomes a speed for a single system.

        Returns
        -------
        list of wingstore.config.Case
        """
        if (speed is None) == (speed_ratio is None):
            raise ConfigError("speed: give exactly one of speed and speed_ratio")
        # every input checked before the flutter speed behind a ratio is computed
        gaps = [check_value("gap_ratio", d, "float", 0, MAX_GAP_RATIO)
                for d in _as_list(self.gap_ratio if gap_ratio is None else gap_ratio)]
        if beta0_deg is not None:
            ics = [InitialCondition(beta_deg=b, name=f"beta0={b:g}") if not isinstance(b, InitialCondition) else b
                   for b in _as_list(beta0_deg)]
        else:
            ics = [i if isinstance(i, InitialCondition) else InitialCondition.paper(i) for i in _as_list(ic)]
        if speed is None:
            ratios = [check_value("speed_ratio", r, "float", 0, 10, lo_open=True) for r in _as_list(speed_ratio)]
            uf = self.flutter_speed_m_s
            if uf is None:
                raise ConfigError("speed_ratio: no linear flutter speed found; give speed instead")
            speeds = [r * uf for r in ratios]  # U = (U/Uf) Uf
        else:
            speeds = [check_value("speed", u, "float", 0, MAX_SPEED, lo_open=True, why=" m/s") for u in _as_list(speed)]
        return [Case(store_span=self.store_span, speed=u, gap_ratio=d, ic=i)
                for u, d, i in itertools.product(speeds, gaps, ics)]

    def simulate(self, *, speed=None, speed_ratio=None, gap_ratio=None, ic=1, beta0_deg=None,
                 duration: float | None = None, transient: float | None = None, lyapunov: bool = False,
                 progress=None):
        """March every combination of the given speeds, gaps and initial conditions at once.

        Parameters
        ----------
        speed, speed_ratio
            Airspeeds U [m/s], or U/Uf (Uf: this system's linear flutter speed); exactly one.
        gap_ratio
            Freeplay gaps d = δ/h (default this system's).
        ic
            The paper's initial conditions 1, 2, 3 (or :class:`~wingstore.config.InitialCondition`).
        beta0_deg
            Initial store pitch angles [deg] instead of ``ic``.
        duration, transient
            Record length [s] and the discarded fraction before the metrics (default the
            ``[sweep]`` settings: 10 s and 0.5).
        lyapunov
            Also estimate the largest Lyapunov exponent of every case.
        progress
            Optional callable taking the completed fraction.

        Returns
        -------
        wingstore.results.Runs
        """
        from .analysis.lco import lco_metrics
        from .analysis.simulate import simulate as march
        from .results import Runs

        sw = self.sweep_settings
        duration = sw.duration if duration is None else duration
        transient = sw.transient if transient is None else transient
        study = self.study
        if duration != sw.duration or transient != sw.transient:
            from .casefile import with_overrides

            study = with_overrides(study, {"sweep": {"duration": duration, "transient": transient}})
        self.check_source("simulate")  # before any work (the cases may need the flutter speed)
        cases = self.cases(speed=speed, speed_ratio=speed_ratio, gap_ratio=gap_ratio, ic=ic, beta0_deg=beta0_deg)
        build = None
        if self.structure_source is not None:
            from .nastran.source import model_on_source

            def build(config):
                return model_on_source(self.structure_source, config)
        hist = march(cases, config=self.config, integrator=self.integrator, duration=study.sweep.duration,
                     lyapunov=lyapunov, progress=progress, build=build)
        met = lco_metrics(hist, transient=study.sweep.transient)
        return Runs(system=dataclasses.replace(self, study=study), histories=hist, metrics_=met,
                    flutter_speed=self.flutter_speed_m_s)

    def branches(self, *, gap_ratio=None, speed_range: tuple[float, float] = (18.0, 34.0), harmonics: int = 15,
                 stability: bool = True, stability_every: int = 1, seed: bool = False,
                 refine_levels: int | None = None):
        """LCO branches in the flight speed with their Floquet stability, folds and bifurcations.

        Parameters
        ----------
        gap_ratio : float, optional
            Freeplay gap d = δ/h (default this system's).
        speed_range : tuple of two floats
            Speeds [m/s] the branches are traced over.
        harmonics : int
            Harmonics H of the harmonic balance.
        stability : bool
            Floquet multipliers along the branches.
        stability_every : int
            Multipliers at every k-th branch point (0: none, as ``stability=False``).
        seed : bool
            Also continue from every periodic attractor a coarse march finds (speeds 1 m/s apart x
            I.C.1-3; ``wingstore.analysis.seeding``), so the diagram holds the orbits no onset reaches.
        refine_levels : int, optional
            Most levels of the marginal multipliers' re-check with 5, 10, … more harmonics (default three;
            0: none; ``wingstore.analysis.branches.lco_branches``).

        Returns
        -------
        wingstore.results.Branches
        """
        self.check_source("branches")
        from .analysis.branches import lco_branches
        from .results import Branches

        lo, hi = check_speed_range(speed_range)
        gap = self.gap_ratio if gap_ratio is None else gap_ratio
        system = self.replace(gap_ratio=gap)
        integ = self.integrator
        every = check_value("stability_every", stability_every, "int", 0, 1000)
        ds = lco_branches(system.model, system.gap_ratio, (lo, hi), harmonics,
                          plate_nonlinearity=integ.plate_nonlinearity, plate_law_tol=integ.plate_law_tol,
                          max_amplitude_over_h=integ.max_tip_over_h, stability=bool(stability) and every > 0,
                          stability_every=max(every, 1), seed=seed,
                          **({} if refine_levels is None else {"refine_levels": refine_levels}))
        ds.attrs["model"] = self.name
        return Branches(system=system, dataset=ds, harmonics=harmonics)

    def basins(self, *, speed: float, gap_ratio=None, grid: int = 32, beta0_deg=(-2.0, 2.0),
               tip0_over_h=(-5.0, 5.0), duration: float | None = None, integrator=None, progress=None,
               beta0_store: str | None = None):
        """Basins of attraction over initial store pitch x initial tip displacement at one speed.

        Parameters
        ----------
        speed : float
            Airspeed U [m/s].
        gap_ratio : float, optional
            Freeplay gap d = δ/h (default this system's).
        grid : int
            Initial conditions per axis (``grid`` x ``grid`` runs).
        beta0_deg, tip0_over_h : tuple of two floats
            Ranges of the initial store pitch [deg] and of the initial tip displacement w(0)/h.
        duration : float, optional
            Record length per run [s] (default the ``[sweep]`` setting).
        integrator : wingstore.config.Integrator, optional
            Settings of the march (default the basin map's own: every second step kept).
        progress : callable, optional
            Called with the completed fraction.
        beta0_store : str, optional
            Several stores: the store whose initial pitch is the β(0) axis (its name or ``beta_<name>``;
            default the first).

        Returns
        -------
        wingstore.results.Basins
        """
        self.check_source("basins")
        from .analysis.basins import basin_map
        from .results import Basins

        gap = self.gap_ratio if gap_ratio is None else gap_ratio
        system = self.replace(gap_ratio=gap)
        if self.store_span is None:
            raise ConfigError("store_span: basins need a store")
        ds = basin_map(system.config, store_span=self.store_span, speed=speed, gap_ratio=system.gap_ratio,
                       beta0_deg=beta0_deg, tip0_over_h=tip0_over_h, grid=grid,
                       duration=self.sweep_settings.duration if duration is None else duration,
                       transient=self.sweep_settings.transient, integrator=integrator, progress=progress,
                       beta0_store=beta0_store)
        return Basins(system=system, dataset=ds)

    def sweep(self, out_dir, *, workers: int = 0, scheduler: str | None = None, replace: bool = False,
              progress: bool = False, **sweep_keys):
        """Run the ``[sweep]`` of this system in restartable batches into ``out_dir``.

        ``sweep_keys`` set keys of the sweep first (``store_spans``, ``gap_ratios``, ``speed_ratios``, ...).
        The batches run on ``workers`` local processes (0: in this process) or a Dask ``scheduler``; in a
        script that spawns workers, call it under ``if __name__ == "__main__":``.

        Returns
        -------
        wingstore.results.SweepTable
        """
        self.check_source("sweep")
        from .results import SweepTable
        from .sweep import run_sweep

        system = self.replace(sweep=sweep_keys) if sweep_keys else self
        table = run_sweep(system.study, out_dir, workers=workers, scheduler=scheduler, case_file=system.to_case(),
                          replace=replace, progress=bool(progress))
        return SweepTable(system=system, dataset=table)


    def clearance(self, out_dir, *, clearance: dict, uncertain: dict | None = None, workers: int = 0,
                  scheduler: str | None = None, sobol: bool = False, replace: bool = False, progress: bool = False):
        """Freeplay clearance of this system: probabilities of an LCO and of exceeding each limit over the speeds,
        amplitude quantiles, the allowable gap and (``sobol``) Sobol indices, run as restartable batches in
        ``out_dir``.

        Parameters
        ----------
        clearance
            The case file's ``[clearance]`` table as a dictionary (``speeds``, ``limits``, ``samples``,
            ``sampler``, ``seed``, ``duration``, ...; ``docs/model.md``, freeplay clearance).
        uncertain
            The ``[uncertain]`` table: ``{"table.key": {"dist": ..., parameters in SI units}}``; empty or
            ``None``: the deterministic case.

        Returns
        -------
        wingstore.clearance.ClearanceResult
            The JSON summary (a dict) with ``.dataset``, every sample.
        """
        self.check_source("clearance")
        import tomli_w

        from .clearance import loads_clearance, run_clearance

        for name, table in (("clearance", clearance), ("uncertain", uncertain or {})):
            if not isinstance(table, dict):
                raise ConfigError(f"{name}: expected a dictionary (the case file's [{name}] table)")
        text = self.to_case() + "\n" + tomli_w.dumps({"uncertain": dict(uncertain or {}),
                                                      "clearance": dict(clearance)})
        cs = loads_clearance(text, name="<clearance>")
        return run_clearance(cs, out_dir, workers=workers, scheduler=scheduler, case_file=text, progress=progress,
                             replace=replace, sobol=sobol)


