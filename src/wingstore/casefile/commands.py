"""What a command runs: the keys each command uses, and the case file plus the command line resolved into it.

:func:`used_keys` lists, by table, the keys ``wingstore <command>`` uses; :func:`resolve_inputs` makes what it
runs (:class:`RunInputs`): the preset, the command's own defaults, the file's keys and the command line, in that
order, refusing with ``file:line: key`` a key the command cannot use set to a value other than the preset's.
"""

from __future__ import annotations

import dataclasses

from ..config import ConfigError, InitialCondition, Integrator, ModelConfig, Store, Study, Sweep
from .tables import (
    _MODEL_TABLES, _MORE, _TABLES, _assemble, _field_defaults, _preset_name, _store_where, _tables, with_overrides,
)
from .text import CaseFileError, _key_lines, _read_text
from .write import dumps_study

__all__ = ["resolve_inputs", "RunInputs", "used_keys", "COMMANDS"]


#: the commands that take a case file
COMMANDS = ("modes", "aero", "flutter", "simulate", "branches", "basins", "sweep")
#: [store] keys of the slender-body aerodynamics only
_STORE_AERO = frozenset({"e1", "body_integrals", "tube_diameter", "tube_length", "nose_length"})
#: [store] keys of the store's freeplay only (the nonlinear march's)
_STORE_FREEPLAY = frozenset({"gap_ratio", "freeplay_law"})
#: [plate] keys of the plate's nonlinear force only
_PLATE_NONLINEAR = frozenset({"condensation", "in_plane_modes", "inplane_basis", "theory"})
#: the single-run commands (one store location, one gap, one speed)
_SINGLE = ("modes", "simulate", "branches", "basins")
#: defaults of a command where the file sets nothing (else the preset's)
_COMMAND_DEFAULTS = {
    "branches": {"store_span": 0.68, "gap_ratio": 0.0},
    "basins": {"store_span": 0.68, "gap_ratio": 0.5, "speed": 26.0, "integrator": {"record_every": 2}},
}


def used_keys(command: str, *, backbone: bool = False, full_lattice: bool = False) -> dict[str, frozenset]:
    """The case-file keys, by table, that ``wingstore <command>`` uses.

    Parameters
    ----------
    command
        One of :data:`COMMANDS`.
    backbone, full_lattice
        ``modes --backbone`` also uses the plate's nonlinear keys; ``flutter --full`` does not use ``[rom]``.

    Returns
    -------
    dict
        ``{table: frozenset of keys}``; a table or key not listed is not used, and :func:`resolve_inputs` refuses
        it when a case file gives it a value other than the preset's.
    """
    every = {t: frozenset(_field_defaults(cls)) for t, cls in _TABLES.items()}
    model = {t: every[t] for t in _MODEL_TABLES}
    if command == "modes":  # the linear structure (plate modes, store mass and spring) and, with --backbone, the
        # plate's nonlinear force
        return {"planform": every["planform"], "plate": every["plate"] if backbone else every["plate"] -
                _PLATE_NONLINEAR, "store": every["store"] - _STORE_AERO - _STORE_FREEPLAY,
                "sweep": frozenset({"store_spans"})}
    if command == "aero":  # the vortex lattice on the planform, and its reduction
        return {"planform": every["planform"], "lattice": every["lattice"], "rom": every["rom"]}
    if command == "flutter":  # the linear system: the aft spring engaged, no plate force
        out = {t: every[t] for t in ("planform", "store", "lattice", "air", "damping")}
        out["store"] = every["store"] - _STORE_FREEPLAY
        out["plate"] = every["plate"] - _PLATE_NONLINEAR
        if not full_lattice:
            out["rom"] = every["rom"]
        out["sweep"] = frozenset({"store_spans"})
        return out
    if command == "simulate":
        return {**model, "integrator": every["integrator"], "sweep": every["sweep"] - {"batch_size"}}
    if command == "branches":  # the harmonic balance has its own Newton solver; the plate law and its bound apply
        return {**model, "integrator": frozenset({"plate_nonlinearity", "plate_law_tol", "max_tip_over_h"}),
                "sweep": frozenset({"store_spans", "gap_ratios"})}
    if command == "basins":  # the initial conditions are the command line's grid
        return {**model, "integrator": every["integrator"],
                "sweep": frozenset({"store_spans", "gap_ratios", "speeds", "duration", "transient"})}
    if command == "sweep":
        return dict(every)
    raise ConfigError(f"command: unknown command {command!r} (known: {', '.join(COMMANDS)})")


def _why_unused(command: str, table: str, key: str, backbone: bool, full_lattice: bool) -> str:
    if command == "modes" and table == "plate":
        return "the plate's nonlinear force is used only with --backbone"
    if command == "modes":
        return "it computes the linear structure: plate modes, store mass and spring"
    if command == "aero":
        return "it describes the vortex lattice on the planform and its reduction"
    if command == "flutter" and table == "rom":
        return "--full uses the whole vortex lattice, not the ROM"
    if command == "flutter":
        return "the linear flutter analysis has the aft spring engaged and no plate force"
    if command == "branches" and table == "integrator":
        return "the harmonic balance has its own Newton solver; plate_nonlinearity, plate_law_tol and max_tip_over_h apply"
    if command == "branches":
        return "branches are traced over --speed-range"
    if command == "basins" and key == "speed_ratios":
        return "give its speed in m/s: [sweep] speeds or --speed"
    if command == "basins":
        return "its initial conditions are the --beta0-range x --tip0-range grid"
    return "it runs one case"


def _plain_value(v):
    if isinstance(v, list):
        return tuple(float(x) if isinstance(x, (int, float)) and not isinstance(x, bool) else x for x in v)
    return v


def _default_value(preset: str, table: str, key: str):
    if table == "integrator":
        obj = Integrator()
    elif table == "sweep":
        obj = Sweep()
    else:
        obj = getattr(ModelConfig.preset(preset), table) or Store()
    v = getattr(obj, key)
    return _plain_value(list(v)) if isinstance(v, tuple) else v


@dataclasses.dataclass(frozen=True, kw_only=True)
class RunInputs:
    """What one command runs: the effective study (case file, then command line) and the single run's settings.

    ``study`` is the configuration that runs: for a single-run command its ``[store]`` and ``[freeplay]`` are the
    run's store location and gap and its ``[sweep]`` axes hold exactly the one case run, so that
    :attr:`case_file` (its TOML text, the provenance written into the results) runs the same case again with
    ``--case`` and as a one-case ``wingstore sweep``.
    """

    command: str
    study: Study
    #: store locations y_s/c (None: wing alone); one for the single-run commands
    store_spans: tuple
    #: the location was given (command line or case file), not a default
    store_given: bool = False
    gap_ratio: float | None = None
    speed: float | None = None  #: [m/s]
    speed_ratio: float | None = None  #: U/Uf (``simulate --speed-ratio``)
    ic: InitialCondition | None = None
    given_text: str | None = None  #: the case file as the user wrote it (None: none given)

    @property
    def model(self) -> ModelConfig:
        """The model (for a single-run command with the store at its location and the run's gap)."""
        return self.study.model

    @property
    def integrator(self) -> Integrator:
        """The settings of the time march."""
        return self.study.integrator

    @property
    def duration(self) -> float:
        """Simulated time per run [s]."""
        return self.study.sweep.duration

    @property
    def transient(self) -> float:
        """Fraction of each record discarded before the LCO metrics."""
        return self.study.sweep.transient

    @property
    def case_file(self) -> str:
        """The case file (TOML) of what runs: every value in full."""
        return dumps_study(self.study)


def resolve_inputs(command: str, case_file=None, *, text: str | None = None, name: str | None = None,
                   model: str | None = None, options: dict | None = None, backbone: bool = False,
                   full_lattice: bool = False) -> RunInputs:
    """Turn a case file and the command line's options into what ``wingstore <command>`` runs.

    Precedence: the preset (``model``, else the file's ``model`` key, else ``paper``), then the command's own
    defaults (``branches``/``basins``: y_s/c = 0.68; ``basins``: d = 0.5 at 26 m/s, every second step kept),
    then the file's keys, then the command line.  A single-run command takes its store location, gap, speed and
    initial condition from ``[store] span_fraction`` / ``[freeplay] gap_ratio`` or from a ``[sweep]`` axis of
    one value (``store_spans``, ``gap_ratios``, ``speeds`` or ``speed_ratios``, ``initial_conditions`` /
    ``beta0_deg``), and its duration from ``[sweep] duration``; ``flutter`` runs every ``store_spans``.

    Refused, in one line naming the file, the line and the key: a key the command does not use
    (:func:`used_keys`) set to a value other than the preset's (a key at the preset's value changes nothing: the
    printed default file runs everywhere); a ``[sweep]`` axis of several values for a single-run command (unless
    the command line gives that value); an axis that contradicts its single-run key (``store_spans`` and
    ``span_fraction``, ``gap_ratios`` and ``gap_ratio``), and ``speed_ratios`` beside ``speeds``.

    Parameters
    ----------
    command
        One of :data:`COMMANDS`.
    case_file
        Path of a case file, or None; ``text`` (with ``name`` for the messages) gives its text instead.
    model
        The command line's ``--model``: replaces the file's ``model`` key.
    options
        The command line, None for an option not given: ``"table.key"`` for a model key (``"plate.thickness"``),
        and ``store_span`` (a list of locations, None for the wing alone), ``gap_ratio``, ``speed``,
        ``speed_ratio``, ``ic`` (1, 2 or 3), ``beta0`` [deg], ``duration`` [s], ``clamp_length`` [m] (a root
        clamp of that length centred where the case's clamp is: ``Planform.with_clamp_length``).
    backbone, full_lattice
        ``modes --backbone`` and ``flutter --full`` (they change which keys are used).

    Returns
    -------
    RunInputs
    """
    used = used_keys(command, backbone=backbone, full_lattice=full_lattice)
    opts = {k: v for k, v in (options or {}).items() if v is not None}
    if case_file is not None:
        text, name = _read_text(case_file), str(case_file)
    given_text = text
    name = name or "<case>"
    data, where = _tables(text or "", name, model)
    preset = _preset_name(data, where)
    file_keys = {(t, k): v for t in _TABLES if isinstance(data.get(t), dict) for k, v in data[t].items()}
    lines = _key_lines((text or "").removeprefix("\ufeff"))

    def given(t, k):  # set in the file, to a value other than the preset's
        return (t, k) in file_keys and _plain_value(file_keys[(t, k)]) != _default_value(preset, t, k)

    def present(t, k):
        return (t, k) in file_keys

    def refuse(t, k, message):
        raise CaseFileError(f"{where(t, k)}{t}.{k}: {message}")

    for t, k in sorted(file_keys, key=lambda tk: lines.get(tk, 0)):  # in the file's order
        if k not in used.get(t, ()) and given(t, k):
            refuse(t, k, f"not used by `wingstore {command}` ({_why_unused(command, t, k, backbone, full_lattice)}); "
                         "remove it, or run a command that uses it")
    for j, table in enumerate(data.get(_MORE, ()), start=1):  # the further [[store]] tables: the same keys apply
        for k, v in table.items():
            if k not in used.get("store", ()) and _plain_value(v) != _default_value(preset, "store", k):
                raise CaseFileError(f"{_store_where(where, j)('store', k)}store.{k}: not used by `wingstore "
                                    f"{command}` ({_why_unused(command, 'store', k, backbone, full_lattice)}); "
                                    "remove it, or run a command that uses it")
    for single, axis in ((("store", "span_fraction"), ("sweep", "store_spans")),
                         (("freeplay", "gap_ratio"), ("sweep", "gap_ratios"))):
        if given(*single) and given(*axis) and _plain_value(file_keys[axis]) != (float(file_keys[single]),):
            refuse(*axis, f"conflicts with {single[0]}.{single[1]} = {file_keys[single]!r} (line "
                          f"{lines.get(single, '?')}): set one, or make the list [{file_keys[single]!r}]")
    if given("sweep", "speeds") and given("sweep", "speed_ratios"):
        refuse("sweep", "speed_ratios", "sweep.speeds replaces it: set one or the other")
    base = _assemble(data, where)
    if command == "sweep":
        _check_sweep_spans(base, where, present)
        return RunInputs(command=command, study=base, store_spans=base.sweep.store_spans, store_given=True,
                         given_text=given_text)

    defaults = _COMMAND_DEFAULTS.get(command, {})
    cli_model = {}
    for key, v in opts.items():
        if "." in key:
            t, _, k = key.partition(".")
            cli_model.setdefault(t, {})[k] = v
    study = with_overrides(base, cli_model) if cli_model else base
    if "clamp_length" in opts:  # a clamp of that length centred where the case's clamp is
        pf = study.config.planform.with_clamp_length(opts["clamp_length"])
        study = with_overrides(study, {"planform": {"clamp_start": pf.clamp_start, "clamp_end": pf.clamp_end}})

    def one(single, axis, option, what, flag, fallback):
        """The single run's value of an axis: command line, file (its key or a one-value axis), default."""
        if option in opts:
            return opts[option], True
        if given(*axis):
            vals = _plain_value(file_keys[axis])
            if len(vals) != 1:
                refuse(*axis, f"`wingstore {command}` runs one {what} (the file gives {len(vals)}): give one value, "
                              f"or {flag}, or run `wingstore sweep`")
            return vals[0], True
        if single is not None and present(*single):
            return file_keys[single], True
        if defaults.get(option) is not None:
            return defaults[option], False
        return fallback, False

    # the store location(s)
    if command == "flutter":
        if "store_span" in opts:
            spans, store_given = tuple(opts["store_span"]), True
        elif data.get("store") is False:
            spans, store_given = (None,), True
        elif given("sweep", "store_spans"):
            spans, store_given = base.sweep.store_spans, True
        else:
            spans = (study.model.store.span_fraction if study.model.store is not None else None,)
            store_given = present("store", "span_fraction")
    else:
        cli_spans = opts.get("store_span")
        if cli_spans is not None and len(cli_spans) != 1:
            raise ConfigError(f"store_span: this command takes one store location (got {len(cli_spans)})")
        if cli_spans is None and data.get("store") is False:
            span, store_given = None, True
        else:
            fallback = study.model.store.span_fraction if study.model.store is not None else None
            span, store_given = one(("store", "span_fraction"), ("sweep", "store_spans"), "store_span",
                                    "store location", "--store-span", fallback)
            if isinstance(span, list):
                span = span[0]
        spans = (span,)
    sweep_kw: dict = {}
    if spans[0] is not None and None not in spans:
        sweep_kw["store_spans"] = spans
    if command != "flutter":
        if spans[0] is None:
            study = dataclasses.replace(study, model=study.model.with_store_span(None))
        else:
            study = with_overrides(study, {"store": {"span_fraction": float(spans[0])}})
    gap = speed = ratio = ic = None
    if command in ("simulate", "branches", "basins"):
        gap = float(one(("freeplay", "gap_ratio"), ("sweep", "gap_ratios"), "gap_ratio", "gap", "--gap",
                        study.model.freeplay.gap_ratio)[0])
        study = with_overrides(study, {"freeplay": {"gap_ratio": gap}})
        sweep_kw["gap_ratios"] = (gap,)
    if command in ("simulate", "basins"):
        if "speed" in opts and "speed_ratio" in opts:
            raise ConfigError("speed: give exactly one of --speed and --speed-ratio")
        if "speed" in opts or "speed_ratio" in opts:
            speed, ratio = opts.get("speed"), opts.get("speed_ratio")
        elif given("sweep", "speeds"):
            speed = float(one(None, ("sweep", "speeds"), "-", "speed", "--speed", None)[0])
        elif given("sweep", "speed_ratios"):
            ratio = float(one(None, ("sweep", "speed_ratios"), "-", "speed", "--speed-ratio", None)[0])
        else:
            speed = defaults.get("speed")
        if speed is None and ratio is None:
            raise ConfigError("speed: give --speed or --speed-ratio (or one value of [sweep] speeds or "
                              "speed_ratios in the case file)")
        if speed is not None:
            sweep_kw["speeds"] = (float(speed),)
        else:
            sweep_kw["speed_ratios"], sweep_kw["speeds"] = (float(ratio),), ()
    if command == "simulate":
        if "beta0" in opts or "ic" in opts:
            ics = () if "beta0" in opts else (int(opts["ic"]),)
            b0 = (float(opts["beta0"]),) if "beta0" in opts else ()
        elif given("sweep", "initial_conditions") or given("sweep", "beta0_deg"):
            ics, b0 = base.sweep.initial_conditions, base.sweep.beta0_deg
            if len(ics) + len(b0) != 1:
                at = ("sweep", "beta0_deg") if given("sweep", "beta0_deg") else ("sweep", "initial_conditions")
                refuse(*at, f"`wingstore simulate` runs one initial condition (the file gives {len(ics) + len(b0)}: "
                            f"initial_conditions {list(ics)} and beta0_deg {list(b0)}): give one, or --ic/--beta0, "
                            "or run `wingstore sweep`")
        else:
            ics, b0 = (1,), ()
        ic = InitialCondition.paper(ics[0]) if ics else InitialCondition(beta_deg=b0[0], name=f"beta0={b0[0]:g}")
        sweep_kw["initial_conditions"], sweep_kw["beta0_deg"] = ics, b0
    if command in ("simulate", "basins"):
        sweep_kw["duration"] = float(opts.get("duration", base.sweep.duration))
        sweep_kw["transient"] = base.sweep.transient
        integrator_defaults = {k: v for k, v in defaults.get("integrator", {}).items()
                               if not present("integrator", k)}
        if integrator_defaults:
            study = with_overrides(study, {"integrator": integrator_defaults})
    study = dataclasses.replace(study, sweep=Sweep(**sweep_kw))  # the command line's values, validated as a sweep's
    return RunInputs(command=command, study=study, store_spans=spans, store_given=store_given, gap_ratio=gap,
                     speed=None if speed is None else float(speed), speed_ratio=ratio, ic=ic, given_text=given_text)


def _check_sweep_spans(study: Study, where, present) -> None:
    """Every store location of a sweep keeps the store's aft attachment on the wing (the default ones too)."""
    m = study.model
    if m.store is None:
        return
    ymax = (m.planform.root_chord - m.store.e2) / m.planform.root_chord
    for s in study.sweep.store_spans:
        if s > ymax + 1e-12:
            t, k = next(((t, k) for t, k in (("sweep", "store_spans"), ("store", "e2"), ("planform", "root_chord"))
                         if present(t, k)), ("sweep", "store_spans"))
            raise CaseFileError(f"{where(t, k)}{t}.{k}: the sweep's store location {s:g} puts the store's aft "
                                f"attachment off the wing (y_s/c must be <= {ymax:.3f}); set [sweep] store_spans")
