"""TOML case files, mapped one-to-one onto the frozen dataclasses of ``wingstore.config``.

Layout: one table per dataclass — ``[planform]``, ``[plate]``, ``[store]``,
``[freeplay]``, ``[lattice]``, ``[rom]``, ``[air]``, ``[damping]`` (the model),
``[integrator]`` and ``[sweep]``; each key is a field of that dataclass with the same
name and SI units.  Two top-level keys: ``model = "paper" | "converged"`` names the
preset the model starts from (default ``"paper"``; keys the file sets explicitly
override the preset), and ``store = false`` removes the store (wing alone).  A
missing table or key keeps the default, so an empty file is the paper's
configuration and method.

Every key is used by some command, and none is silently dropped: ``[freeplay]
gap_ratio`` is the gap of ``wingstore simulate``, and also of a sweep whose file
does not set ``[sweep] gap_ratios``; ``[sweep] duration`` and ``transient`` are
``simulate``'s defaults too.

``[uncertain]`` and ``[clearance]`` are read by ``wingstore clearance`` (``wingstore.clearance.spec``); the
other commands accept and ignore them.

Errors name the file, the line and the key: ``case.toml:7: plate.thickness: must be
positive``.  Unknown tables or keys, values of the wrong type, non-finite numbers
and files that are not UTF-8 are errors too (``tomllib`` itself reports syntax
errors with line and column).
"""

from __future__ import annotations

import dataclasses
import re
import tomllib
from pathlib import Path

import tomli_w

from .config import (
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

__all__ = ["CaseFileError", "load_study", "read_study", "loads_study", "dumps_study", "with_overrides"]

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
_TOP_KEYS = ("model", "store")
#: tables another module reads from the same file (``wingstore clearance``: ``wingstore.clearance.spec``)
_EXTENSION_TABLES = ("uncertain", "clearance")


class CaseFileError(ConfigError):
    """A bad case file; the message names file, line and key."""


def _locate(text: str, table: str | None, key: str | None) -> int | None:
    """1-based line of ``key`` in ``[table]`` (or of the table header, or a top-level key)."""
    current = None
    header_line = None
    for n, line in enumerate(text.splitlines(), start=1):
        stripped = line.split("#", 1)[0].strip()
        m = re.fullmatch(r"\[\[?\s*([A-Za-z0-9_.\-]+)\s*\]\]?", stripped)
        if m:
            current = m.group(1)
            if current == table:
                header_line = n
            continue
        if key is not None and current == table and re.match(rf"{re.escape(key)}\s*=", stripped):
            return n
        if key is None and table is not None and current is None and re.match(rf"{re.escape(table)}\s*=", stripped):
            return n
    return header_line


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
_FIELD_TYPES = {"in_plane_modes": 0, "speeds": (0.0,), "beta0_deg": (0.0,), "semi_span": 0.0, "tip_thickness": 0.0}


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


def _assemble(data: dict, where) -> Study:
    """A Study from parsed (type-checked) tables: preset, then the explicit keys."""
    name = data.get("model", "paper")
    if not isinstance(name, str) or name not in MODELS:
        raise CaseFileError(f"{where('model', None)}model: expected one of {', '.join(map(repr, MODELS))}, "
                            f"got {name!r}")
    base = ModelConfig.preset(name)
    parts = {}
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
    try:
        model = ModelConfig(**parts)
    except ConfigError as exc:  # cross-table checks name "table.key"
        qualified = str(exc).split(":", 1)[0].strip()
        table, _, key = qualified.partition(".")
        raise CaseFileError(f"{where(table, key or None)}{exc}") from None
    integrator = _replace(Integrator(), "integrator", data.get("integrator", {}), where)
    sweep_values = dict(data.get("sweep", {}))
    if "gap_ratio" in data.get("freeplay", {}) and "gap_ratios" not in sweep_values:
        sweep_values["gap_ratios"] = [model.freeplay.gap_ratio]
    sweep = _replace(Sweep(), "sweep", sweep_values, where)
    if model.store is not None:
        st = model.store
        for s in sweep.store_spans:
            why = model.planform.store_off_wing(s, st.chord_fraction, st.e2)
            if why is not None:
                raise CaseFileError(f"{where('sweep', 'store_spans')}sweep.store_spans: {s}: {why}")
    return Study(model=model, integrator=integrator, sweep=sweep)


def _parse(data: dict, where) -> dict:
    for table, value in data.items():
        if table in _TOP_KEYS:
            if table == "store" and isinstance(value, list):  # [[store]]: an array of tables
                if len(value) > 1:
                    raise CaseFileError(f"{where(table, None)}store: {len(value)} [[store]] tables; one store at "
                                        "most for now (the engine carries one freeplay spring)")
                value = value[0] if value else False
                data = {**data, "store": value}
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
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise CaseFileError(f"{name}: {exc}") from None
    if model is not None:
        data["model"] = model

    def where(table, key):
        line = _locate(text, table, key)
        return f"{name}:{line}: " if line else f"{name}: "

    return _assemble(_parse(data, where), where)


def with_overrides(study: Study, overrides: dict, source: str = "") -> Study:
    """``study`` with ``{table: {key: value}}`` set, validated exactly like a case file's keys.

    The command line maps its options onto case-file keys through this (``--thickness`` is
    ``plate.thickness``), so an option and a key can never be validated differently.
    """
    def where(table, key):
        return f"{source}: " if source else ""

    model = study.model
    parts = {}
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
    path = Path(path)
    try:
        raw = path.read_bytes()
    except OSError as exc:
        raise CaseFileError(f"{path}: cannot read ({exc.strerror})") from None
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise CaseFileError(f"{path}: not UTF-8 text (byte 0x{raw[exc.start]:02x} at offset {exc.start})") from None
    return loads_study(text, name=str(path), model=model), text


def _plain(obj) -> dict:
    out = {}
    for f in dataclasses.fields(obj):
        v = getattr(obj, f.name)
        if v is None:  # TOML has no null: an omitted key means "not used" (e.g. mxy with the exact condensation)
            continue
        out[f.name] = list(v) if isinstance(v, tuple) else v
    return out


def dumps_study(study: Study | None = None) -> str:
    """The case file of ``study`` (default: the paper's configuration) as TOML text."""
    study = study or Study()
    m = study.model
    doc = {}
    for t in _MODEL_TABLES:
        part = getattr(m, t)
        if part is not None:
            doc[t] = _plain(part)
    doc["integrator"] = _plain(study.integrator)
    doc["sweep"] = _plain(study.sweep)
    head = ("# wingstore case file: SI units; every key is a field of wingstore.config with the same name.\n"
            "# 'model' names the preset the tables start from (paper | converged); the tables below give every\n"
            "# value in full (omitted keys keep the preset's).  'store = false' removes the store.\n\n")
    top = ""
    if m.model_name != "custom":
        top += f'model = "{m.model_name}"\n'
    if m.store is None:  # top-level keys must come before the tables
        top += "store = false\n"
    return head + (top + "\n" if top else "") + tomli_w.dumps(doc)
