"""A study written as a case file: every value in full, the preset named, TOML (``tomli_w``)."""

from __future__ import annotations

import dataclasses

import tomli_w

from ..config import Study
from .tables import _MODEL_TABLES

__all__ = ["dumps_study"]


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
    if m.other_stores:  # several stores: [[store]] tables, the first the store
        doc["store"] = [_plain(s) for s in m.stores]
    if m.sensors:
        doc["sensors"] = {x.name: [x.x, x.y] for x in m.sensors}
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
