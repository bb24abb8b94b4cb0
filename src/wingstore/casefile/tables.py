"""The case file's tables, translated to the configuration: type checks, the preset, the explicit keys.

:func:`loads_study` parses the text (``tomllib``), checks every table and key (unknown ones, wrong types),
starts from the named preset and sets the keys the file gives, each through its dataclass's own validation;
:func:`with_overrides` sets ``{table: {key: value}}`` on a study the same way (the command line's options).
"""

from __future__ import annotations

import dataclasses
import re
import tomllib

from ..config import (
    MODELS,
    ROM,
    Air,
    ConfigError,
    Damping,
    Freeplay,
    Integrator,
    Lattice,
    ModelConfig,
    Planform,
    Plate,
    Store,
    Study,
    Sweep,
)
from .text import CaseFileError, _element_lines, _locate, _read_text

__all__ = ["load_study", "read_study", "loads_study", "with_overrides"]

_MODEL_TABLES = {
    "planform": Planform,
    "plate": Plate,
    "store": Store,
    "freeplay": Freeplay,
    "lattice": Lattice,
    "rom": ROM,
    "air": Air,
    "damping": Damping,
}
_TABLES = {**_MODEL_TABLES, "integrator": Integrator, "sweep": Sweep}
_TOP_KEYS = ("model", "store", "sensors")
#: where the parsed tables keep the ``[[store]]`` tables after the first (a key no TOML file can write)
_MORE = "store[2:]"
#: tables another module reads from the same file (``wingstore clearance``: ``wingstore.clearance.spec``)
_EXTENSION_TABLES = ("uncertain", "clearance", "structure")  # [structure]: wingstore.nastran.source


def _type_ok(value, default) -> bool:
    if isinstance(default, bool):
        return isinstance(value, bool)
    if isinstance(default, int):
        return isinstance(value, int) and not isinstance(value, bool)
    if isinstance(default, float):
        return isinstance(value, (int, float)) and not isinstance(value, bool)
    if isinstance(default, str):
        return isinstance(value, str)
    if isinstance(default, tuple):
        return isinstance(value, list)
    return True


def _expected(default) -> str:
    if isinstance(default, tuple):
        return "an array"
    return {bool: "true or false", int: "an integer", float: "a number", str: "a string"}.get(type(default), "a value")


def _field_defaults(cls) -> dict:
    out = {}
    for f in dataclasses.fields(cls):
        if f.default is not dataclasses.MISSING:
            out[f.name] = f.default
        elif f.default_factory is not dataclasses.MISSING:
            out[f.name] = f.default_factory()
    return out


#: fields whose default (None, or a string union) does not tell their value type
_FIELD_TYPES = {"in_plane_modes": 0, "speeds": (0.0,), "beta0_deg": (0.0,), "semi_span": 0.0, "tip_thickness": 0.0,
                "name": "", "gap_ratio": 0.0, "freeplay_law": ""}


def _check_types(cls, table: str, values: dict, where) -> None:
    defaults = _field_defaults(cls)
    for key, value in values.items():
        if key not in defaults:
            raise CaseFileError(f"{where(table, key)}{table}.{key}: unknown key (known: {', '.join(defaults)})")
        default = _FIELD_TYPES.get(key, defaults[key])
        if key == "body_integrals":  # "paper", "geometric" or three numbers
            ok = isinstance(value, str) or (isinstance(value, list) and all(
                isinstance(v, (int, float)) and not isinstance(v, bool) for v in value))
            if not ok:
                raise CaseFileError(f"{where(table, key)}{table}.{key}: expected 'paper', 'geometric' or three numbers")
            continue
        if not _type_ok(value, default):
            raise CaseFileError(f"{where(table, key)}{table}.{key}: expected {_expected(default)}, "
                                f"got {type(value).__name__} {value!r}")
        if isinstance(default, tuple):
            item = default[0] if default else None
            if item is not None and not all(_type_ok(v, item) for v in value):
                raise CaseFileError(f"{where(table, key)}{table}.{key}: every element must be {_expected(item)}")


def _replace(obj, table: str, values: dict, where):
    """``obj`` (a config dataclass) with ``values`` set; errors name the table and key (and the line)."""
    kwargs = {k: (tuple(v) if isinstance(v, list) else v) for k, v in values.items()}
    try:
        return dataclasses.replace(obj, **kwargs)
    except ConfigError as exc:
        key = str(exc).split(":", 1)[0].strip()
        raise CaseFileError(f"{where(table, key if key in values else None)}{table}.{exc}") from None


def _plate_values(values: dict) -> dict:
    """Switching the condensation drops or restores mxy unless the file sets it."""
    values = dict(values)
    if "condensation" in values and "in_plane_modes" not in values:
        values["in_plane_modes"] = MODELS["paper"]["plate"]["in_plane_modes"] if values["condensation"] == "modal" \
            else None
    return values


def _preset_name(data: dict, where) -> str:
    name = data.get("model", "paper")
    if not isinstance(name, str) or name not in MODELS:
        raise CaseFileError(f"{where('model', None)}model: expected one of {', '.join(map(repr, MODELS))}, "
                            f"got {name!r}")
    return name


def _store_where(where, k: int):
    """``where`` for the k-th (0-based) ``[[store]]`` table: its key's line, else its header's."""
    lines = getattr(where, "store_lines", None)

    def at(table, key):
        if not lines or k >= len(lines):
            return where(table, key)
        el = lines[k]
        return f"{where.name}:{el.get(key, el[None])}: "
    return at


def _assemble(data: dict, where) -> Study:
    """A Study from parsed (type-checked) tables: preset, then the explicit keys."""
    base = ModelConfig.preset(_preset_name(data, where))
    parts = {}
    more = [_replace(Store(), "store", v, _store_where(where, k + 1)) for k, v in enumerate(data.get(_MORE, ()))]
    sensors = _sensors(data.get("sensors", {}), where)
    for t in _MODEL_TABLES:
        obj = getattr(base, t)
        if t == "store":
            store = data.get("store")
            if store is False:
                parts[t] = None
                continue
            obj = obj if obj is not None else Store()
            values = store if isinstance(store, dict) else {}
        else:
            values = data.get(t, {})
            if t == "plate":
                values = _plate_values(values)
        parts[t] = _replace(obj, t, values, where)
    if more and parts["store"] is not None:
        parts["other_stores"] = tuple(more)
    parts["sensors"] = sensors
    try:
        model = ModelConfig(**parts)
    except ConfigError as exc:  # cross-table checks name "table.key"
        qualified = str(exc).partition(":")[0]
        m = re.fullmatch(r"other_stores\[(\d+)\]\.(\w+)", qualified.strip())
        if m:  # a further [[store]] table: its line, named as the file names it
            k = int(m.group(1)) + 1
            msg = str(exc).partition(":")[2]
            raise CaseFileError(f"{_store_where(where, k)('store', m.group(2))}store.{m.group(2)} ([[store]] "
                                f"table {k + 1}):{msg}") from None
        if qualified.strip().startswith("sensors."):
            name = qualified.strip()[8:]
            raise CaseFileError(f"{where('sensors', name)}{exc}") from None
        table, _, key = qualified.strip().partition(".")
        store = data.get("store") if isinstance(data.get("store"), dict) else {}
        if qualified.strip() == "store.span_fraction" and "span_fraction" not in store:
            # the file moved the aft attachment (or shrank the chord), not the store: blame the key it set
            for t, k in (("store", "e2"), ("planform", "root_chord")):
                if k in (store if t == "store" else data.get(t, {})):
                    s, c = parts["store"], parts["planform"].root_chord
                    ymax = (c - s.e2) / c
                    fits = ("no store location fits: e2 must be shorter than the root chord" if ymax < 0 else
                            f"y_s/c must be <= {ymax:.3f} with it")
                    raise CaseFileError(f"{where(t, k)}{t}.{k}: puts the store's aft attachment off the wing at "
                                        f"y_s/c = {s.span_fraction:g} (e2 = {s.e2:g} m, c = {c:g} m: {fits})") from None
        raise CaseFileError(f"{where(table, key or None)}{exc}") from None
    integrator = _replace(Integrator(), "integrator", data.get("integrator", {}), where)
    sweep_values = dict(data.get("sweep", {}))
    # the single run's gap and store location are the sweep's when it sets none of its own
    if "gap_ratio" in data.get("freeplay", {}) and "gap_ratios" not in sweep_values:
        sweep_values["gap_ratios"] = [model.freeplay.gap_ratio]
    if model.store is not None and "span_fraction" in (data.get("store") or {}) and "store_spans" not in sweep_values:
        sweep_values["store_spans"] = [model.store.span_fraction]
    sweep = _replace(Sweep(), "sweep", sweep_values, where)
    if model.store is not None and "store_spans" in sweep_values:
        st = model.store
        for s in sweep.store_spans:
            why = model.planform.store_off_wing(s, st.chord_fraction, st.e2)
            if why is not None:
                raise CaseFileError(f"{where('sweep', 'store_spans')}sweep.store_spans: {s}: {why}")
            try:  # the first store moved there must not meet another store
                model.with_store_span(s)
            except ConfigError as exc:
                raise CaseFileError(f"{where('sweep', 'store_spans')}sweep.store_spans: {s}: "
                                    f"{str(exc).partition(':')[2].strip()}") from None
    try:
        return Study(model=model, integrator=integrator, sweep=sweep)
    except ConfigError as exc:  # cross-table checks name "table.key" (the divergence bound against the chord)
        qualified = str(exc).split(":", 1)[0].strip()
        table, _, key = qualified.partition(".")
        raise CaseFileError(f"{where(table, key or None)}{exc}") from None


def _sensors(value: dict, where) -> tuple:
    """The ``[sensors]`` table, ``name = [x, y]`` [m], as :class:`~wingstore.config.Sensor` objects."""
    from ..config import Sensor

    out = []
    for name, xy in value.items():
        if not (isinstance(xy, list) and len(xy) == 2 and all(isinstance(v, (int, float)) and not isinstance(v, bool)
                                                              for v in xy)):
            raise CaseFileError(f"{where('sensors', name)}sensors.{name}: expected [x, y], two numbers [m], "
                                f"got {xy!r}")
        try:
            out.append(Sensor(name=name, x=float(xy[0]), y=float(xy[1])))
        except ConfigError as exc:
            raise CaseFileError(f"{where('sensors', name)}sensors.{name}: {str(exc).partition(':')[2].strip()}") \
                from None
    return tuple(out)


#: deprecated case-file keys (kept for one release): (table, old key) -> new key
_RENAMED_KEYS = {("integrator", "cubic_tol"): "plate_law_tol"}


def _parse(data: dict, where) -> dict:
    for (table, old), new in _RENAMED_KEYS.items():
        values = data.get(table)
        if isinstance(values, dict) and old in values:
            if new in values:
                raise CaseFileError(f"{where(table, old)}{table}.{old}: the deprecated name of {table}.{new}; "
                                    "set one of them")
            data = {**data, table: {(new if k == old else k): v for k, v in values.items()}}
    for table, value in data.items():
        if table in _TOP_KEYS:
            if table == "sensors" and not isinstance(value, dict):
                raise CaseFileError(f"{where(table, None)}sensors: expected a table [sensors] of name = [x, y]")
            if table == "store" and isinstance(value, list):  # [[store]]: an array of tables, the first the store
                if not all(isinstance(v, dict) for v in value):
                    raise CaseFileError(f"{where(table, None)}store: expected [[store]] tables")
                for k, v in enumerate(value[1:], start=1):
                    _check_types(Store, "store", v, _store_where(where, k))
                data = {**data, "store": value[0] if value else False, _MORE: value[1:]}
                value = data["store"]
            if table == "store" and not isinstance(value, (bool, dict)):
                raise CaseFileError(f"{where(table, None)}store: expected a table [store] or store = false")
            if table == "store" and value is True:
                data = {**data, "store": {}}
            continue
        if table not in _TABLES and table not in _EXTENSION_TABLES:
            raise CaseFileError(f"{where(table, None)}{table}: unknown table (known: {', '.join(_TABLES)}, "
                                f"{', '.join(_EXTENSION_TABLES)}; "
                                f"top-level keys: {', '.join(_TOP_KEYS)})")
        if not isinstance(value, dict):
            raise CaseFileError(f"{where(table, None)}{table}: expected a table [{table}]")
    for table, cls in _TABLES.items():
        value = data.get(table)
        if isinstance(value, dict):
            _check_types(cls, table, value, where)
    return data


def loads_study(text: str, name: str = "<case>", model: str | None = None) -> Study:
    """Parse case-file text into a :class:`~wingstore.config.Study`.

    ``model`` (the command line's ``--model``) replaces the file's own ``model`` key; the keys the
    file sets explicitly still override the preset.
    """
    data, where = _tables(text, name, model)
    return _assemble(data, where)


def _tables(text: str, name: str, model: str | None):
    """The parsed, type-checked tables of case-file text and its ``where(table, key)`` ("name:line: ")."""
    text = text.removeprefix("\ufeff")  # a UTF-8 byte-order mark (some editors write one)
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise CaseFileError(f"{name}: {exc}") from None
    if model is not None:
        data["model"] = model

    def where(table, key):
        line = _locate(text, table, key)
        return f"{name}:{line}: " if line else f"{name}: "

    where.name = name
    where.store_lines = _element_lines(text, "store")
    return _parse(data, where), where


def with_overrides(study: Study, overrides: dict, source: str = "") -> Study:
    """``study`` with ``{table: {key: value}}`` set, validated exactly like a case file's keys.

    The command line maps its options onto case-file keys through this (``--thickness`` is
    ``plate.thickness``), so an option and a key can never be validated differently.
    """
    def where(table, key):
        return f"{source}: " if source else ""

    model = study.model
    parts = {"other_stores": model.other_stores, "sensors": model.sensors}  # overrides of [store]: the first store
    for table, values in overrides.items():
        if table not in _TABLES:
            raise ConfigError(f"{table}: unknown table")
        _check_types(_TABLES[table], table, values, where)
    for t in _MODEL_TABLES:
        values = overrides.get(t)
        obj = getattr(model, t)
        if not values:
            parts[t] = obj
            continue
        if t == "store" and obj is None:
            obj = Store()
        parts[t] = _replace(obj, t, _plate_values(values) if t == "plate" else values, where)
    try:
        model = ModelConfig(**parts)
    except ConfigError as exc:
        raise CaseFileError(f"{where(None, None)}{exc}") from None
    integrator = _replace(study.integrator, "integrator", overrides.get("integrator", {}), where)
    sweep = _replace(study.sweep, "sweep", overrides.get("sweep", {}), where)
    return Study(model=model, integrator=integrator, sweep=sweep)


def load_study(path, model: str | None = None) -> Study:
    """Read a case file; errors name the file, the line and the key."""
    return read_study(path, model)[0]


def read_study(path, model: str | None = None) -> tuple[Study, str]:
    """:func:`load_study` and the file's text (kept as provenance in the results)."""
    if str(path) == "":
        raise CaseFileError("case: empty file name")
    text = _read_text(path)
    return loads_study(text, name=str(path), model=model), text
