"""TOML case files, mapped one-to-one onto the frozen dataclasses of ``wingstore.config``.

Layout: one table per dataclass — ``[planform]``, ``[plate]``, ``[store]``,
``[freeplay]``, ``[lattice]``, ``[rom]``, ``[air]``, ``[damping]`` (the model),
``[integrator]`` and ``[sweep]``; each key is a field of that dataclass with the same
name and SI units.  Two top-level keys: ``model = "paper" | "converged"`` names the
preset the model starts from (default ``"paper"``; keys the file sets explicitly
override the preset), and ``store = false`` removes the store (wing alone).  A
missing table or key keeps the default, so an empty file is the paper's
configuration and method.

Several stores: ``[[store]]`` tables (a TOML array of tables), each with the keys of
``[store]``; the first is the store that a single run's store location and a sweep's
``store_spans`` move, the others stay where their tables put them
(``ModelConfig.other_stores``).  ``[store]`` (or one ``[[store]]``) is one store.
``[sensors]`` names points of the plate, ``name = [x, y]`` [m], whose displacement and
acceleration the time-marching commands record (the others accept and ignore them).

Every key is used by some command, and none is silently dropped: :func:`resolve_inputs`
makes what each command runs (the preset, the command's own defaults, the file's keys,
the command line, in that order) and refuses, naming the file, the line and the key, a
key the command cannot use (:func:`used_keys`) set to a value other than the preset's.
``[freeplay] gap_ratio`` and ``[store] span_fraction`` are the gap and store location
of the single-run commands, and of a sweep whose file does not set ``[sweep]
gap_ratios`` / ``store_spans``; a ``[sweep]`` axis of one value is a single-run
command's value too (``speeds``, ``initial_conditions``, ...), and ``[sweep] duration``
and ``transient`` are ``simulate``'s and ``basins``' settings.

``[uncertain]`` and ``[clearance]`` are read by ``wingstore clearance`` (``wingstore.clearance.spec``); the
other commands accept and ignore them.

Errors name the file, the line and the key: ``case.toml:7: plate.thickness: must be
positive`` (dotted keys and the keys of inline tables included).  Unknown tables or
keys, values of the wrong type, non-finite numbers and files that are not UTF-8 are
errors too (``tomllib`` itself reports syntax errors with line and column); a UTF-8
byte-order mark is accepted.

Layout: :mod:`.text` (the file read, and the line of each key), :mod:`.tables` (the tables translated to the
configuration: :func:`loads_study`, :func:`with_overrides`), :mod:`.write` (:func:`dumps_study`) and
:mod:`.commands` (what each command runs: :func:`used_keys`, :func:`resolve_inputs`); every public name is
importable from ``wingstore.casefile``.
"""

from __future__ import annotations

from .commands import COMMANDS, RunInputs, resolve_inputs, used_keys
from .tables import load_study, loads_study, read_study, with_overrides
from .text import CaseFileError, _locate, _read_text  # noqa: F401 - _locate, _read_text: wingstore.clearance, .nastran
from .write import dumps_study

__all__ = ["CaseFileError", "load_study", "read_study", "loads_study", "dumps_study", "with_overrides",
           "resolve_inputs", "RunInputs", "used_keys", "COMMANDS"]
