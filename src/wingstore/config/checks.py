"""The one validation of the configuration: :class:`ConfigError` and the value checks.

:func:`check_value` checks a value against its annotation (a bool is not a number, 30.5 is not an
integer), finiteness and a range; every configuration dataclass runs it on each of its fields
(``_fields_valid``) and the analysis entry points on their arguments.  The configuration classes register
themselves with :func:`configuration`: those are the classes an annotation may name, and the only ones
besides the built model's that the model cache (``wingstore.cache``) rebuilds from its files.
"""

from __future__ import annotations

import dataclasses
import math
import numbers

__all__ = ["ConfigError", "check_value", "check_range", "check_speed_range", "configuration", "configuration_class"]

#: the configuration dataclasses by class name (:func:`configuration`)
_CONFIGURATIONS: dict[str, type] = {}


def configuration(cls: type) -> type:
    """Register the frozen dataclass ``cls`` as a configuration class (a class decorator; returns ``cls``).

    Its name may then appear in an annotation :func:`check_value` checks (``"Store"``,
    ``"tuple[Sensor, ...]"``), and the model cache may rebuild it from a file (:func:`configuration_class`).
    """
    if cls.__name__ in _CONFIGURATIONS and _CONFIGURATIONS[cls.__name__] is not cls:
        raise TypeError(f"two configuration classes named {cls.__name__}")
    _CONFIGURATIONS[cls.__name__] = cls
    return cls


def configuration_class(name: str) -> type | None:
    """The configuration dataclass named ``name`` (``"Plate"``, ``"ModelConfig"``, ...), else ``None``.

    Parameters
    ----------
    name : str
        A class name as a cache entry or an annotation writes it.

    Returns
    -------
    type or None
        A class registered by :func:`configuration`; no other class is ever returned.
    """
    return _CONFIGURATIONS.get(name)


class ConfigError(ValueError):
    """Invalid model parameter; the message names the parameter."""


def _require(cond: bool, name: str, message: str) -> None:
    if not cond:
        raise ConfigError(f"{name}: {message}")


def _is_bool(v) -> bool:
    return isinstance(v, bool) or type(v).__name__ in ("bool_", "bool") and type(v).__module__ == "numpy"


def _short(v) -> str:
    r = repr(v)
    return r if len(r) <= 60 else r[:57] + "..."


#: what each annotation word accepts, as (test, description, normalisation); bool is no number and a number no bool
_KINDS = {
    "bool": (_is_bool, "true or false", bool),
    "int": (lambda v: isinstance(v, numbers.Integral) and not _is_bool(v), "an integer", int),
    "float": (lambda v: isinstance(v, numbers.Real) and not _is_bool(v), "a number", float),
    "str": (lambda v: isinstance(v, str), "a string", str),
    "None": (lambda v: v is None, "None", lambda v: v),
}


def _alternatives(annotation: str) -> list[str]:
    return [a.strip() for a in annotation.split("|")]


def _describe(alt: str) -> str:
    if alt.startswith("tuple["):
        items = [i.strip() for i in alt[6:-1].split(",")]
        if items[0] not in _KINDS:
            return f"a sequence of wingstore.config.{items[0]}"
        if items[-1] == "...":
            return f"a sequence of {_KINDS[items[0]][1].split(' ', 1)[-1]}s"
        return f"{len(items)} {_KINDS[items[0]][1].split(' ', 1)[-1]}s"
    return _KINDS[alt][1] if alt in _KINDS else f"a wingstore.config.{alt}"


def _accept(alt: str, value, namespace: dict):
    """``(True, normalised value)`` when ``value`` is of the annotation word ``alt``, else ``(False, None)``."""
    if alt in _KINDS:
        ok, _, norm = _KINDS[alt]
        return (True, norm(value)) if ok(value) else (False, None)
    if alt.startswith("tuple["):
        if isinstance(value, (str, bytes, dict)) or not hasattr(value, "__iter__") or getattr(value, "ndim", 1) != 1:
            return False, None
        items = [i.strip() for i in alt[6:-1].split(",")]
        value = tuple(value)
        if items[0] not in _KINDS:  # a sequence of config objects (tuple[Store, ...])
            cls = namespace.get(items[0])
            ok = items[-1] == "..." and cls is not None and all(isinstance(v, cls) for v in value)
            return (True, value) if ok else (False, None)
        kinds = [items[0]] * len(value) if items[-1] == "..." else items
        if len(kinds) != len(value) or not all(_KINDS[k][0](v) for k, v in zip(kinds, value)):
            return False, None
        return True, tuple(_KINDS[k][2](v) for k, v in zip(kinds, value))
    cls = namespace.get(alt)
    return (True, value) if cls is not None and isinstance(value, cls) else (False, None)


def check_value(name: str, value, annotation: str, lo=None, hi=None, *, lo_open: bool = False,
                hi_open: bool = False, why: str = ""):
    """The one validation of a parameter: ``value`` of the type ``annotation``, finite, within [lo, hi].

    Parameters
    ----------
    name
        The parameter's name, first in the message of the :class:`ConfigError` raised.
    value
        What was given.
    annotation
        Its type as written in an annotation: ``"float"`` (any real number but a bool), ``"int"`` (an
        integer, not a bool and not 30.0 or 30.5), ``"bool"``, ``"str"``, ``"None"``,
        ``"tuple[float, ...]"`` (a sequence of numbers), ``"tuple[float, float]"`` (exactly two), the
        name of a configuration class (:func:`configuration`), or alternatives joined by ``|``.
    lo, hi
        Bounds of a number or of every element of a sequence (``None``: unbounded); ``lo_open``,
        ``hi_open`` exclude them; ``why`` is appended to the range message.

    Returns
    -------
    The value normalised (Python ``int``/``float``/``bool``, sequences as tuples).
    """
    for alt in _alternatives(annotation):
        ok, out = _accept(alt, value, _CONFIGURATIONS)
        if ok:
            break
    else:
        want = " or ".join(_describe(a) for a in _alternatives(annotation))
        raise ConfigError(f"{name}: expected {want}, got {type(value).__name__} {_short(value)}")
    for x in out if isinstance(out, tuple) else (out,):
        if isinstance(x, (int, float)) and not isinstance(x, bool):
            if not math.isfinite(x):
                raise ConfigError(f"{name}: must be a finite number (got {x!r})")
            below = lo is not None and (x <= lo if lo_open else x < lo)
            above = hi is not None and (x >= hi if hi_open else x > hi)
            if below or above:
                left = "(" if lo_open else "["
                right = ")" if hi_open else "]"
                span = f"{left}{'-inf' if lo is None else f'{lo:g}'}, {'inf' if hi is None else f'{hi:g}'}{right}"
                raise ConfigError(f"{name}: must lie in {span}{why} (got {x!r})")
    return out


def check_range(name: str, value, lo=None, hi=None, why: str = "") -> tuple[float, float]:
    """Two finite numbers ``lo <= a < b <= hi`` (a speed or amplitude range); else a :class:`ConfigError`."""
    a, b = check_value(name, value, "tuple[float, float]", lo, hi, why=why)
    _require(a < b, name, f"needs lo < hi (got {a!r}, {b!r})")
    return a, b


def check_speed_range(value) -> tuple[float, float]:
    """A speed range (U_min, U_max) [m/s]: two finite numbers 0 < U_min < U_max; else a :class:`ConfigError` naming
    ``speed_range``."""
    lo, hi = check_range("speed_range", value, 0, None, why=" m/s")
    _require(lo > 0, "speed_range", f"needs 0 < U_min (got {lo!r})")
    return lo, hi


def _fields_valid(obj) -> None:
    """Every field of a config dataclass of its annotated type (normalised in place) and finite."""
    for f in dataclasses.fields(obj):
        v = check_value(f.name, getattr(obj, f.name), f.type)
        if v is not getattr(obj, f.name):
            object.__setattr__(obj, f.name, v)


def _require_size(estimate, name: str, prefix: str = "") -> None:
    """Refuse a build whose measured cost model (``wingstore.sizes``) exceeds the budget, printing the estimate."""
    why = estimate.refusal()
    _require(why is None, name, f"{prefix}{why}")


def _in(value, lo, hi, name: str, what: str = "") -> None:
    _require(lo <= value <= hi, name, f"must lie in [{lo:g}, {hi:g}]{what} (got {value!r})")
