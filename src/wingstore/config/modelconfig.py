"""The whole model: :class:`ModelConfig` (its parts, checked together) and the named presets :data:`MODELS`.

Three named models are presets of the ``[plate]``/``[rom]`` keys: ``paper`` (the method as published, the
embedded default), ``converged`` (the exact membrane condensation and the rate-corrected ROM) and
``large-deflection`` (the converged aerodynamics with a geometrically exact plate theory);
:attr:`ModelConfig.model_name` names the preset a configuration matches.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

from .checks import ConfigError, _fields_valid, _require, configuration
from .parts import ROM, STATION_TOL, Air, Damping, Freeplay, Lattice, Plate, Sensor, Store
from .planform import MAX_PLATE_TRIANGLES, MAX_VORTICES, Planform, lattice_vortices, plate_triangles

__all__ = ["ModelConfig", "MODELS"]


#: The named models: presets of [plate] and [rom] keys (anything else is shared).
MODELS = {
    "paper": {"plate": {"theory": "von-karman", "condensation": "modal", "in_plane_modes": 200,
                        "inplane_basis": "coupled"},
              "rom": {"correction": "static"}},
    "converged": {"plate": {"theory": "von-karman", "condensation": "exact", "in_plane_modes": None,
                            "inplane_basis": "coupled"},
                  "rom": {"correction": "rate"}},
    "large-deflection": {"plate": {"theory": "large-deflection", "condensation": "exact", "in_plane_modes": None,
                                   "inplane_basis": "coupled"},
                         "rom": {"correction": "rate"}},
}


@configuration
@dataclass(frozen=True, kw_only=True)
class ModelConfig:
    """The whole model; the defaults are the paper's configuration and method (model ``paper``)."""

    planform: Planform = field(default_factory=Planform)
    plate: Plate = field(default_factory=Plate)
    #: the first store (the one a case's ``store_span``, a sweep's ``store_spans`` and the flutter boundary move);
    #: None: no store at all
    store: Store | None = field(default_factory=Store)
    #: further stores, each at its own station (``[[store]]`` tables after the first); none without ``store``
    other_stores: tuple[Store, ...] = ()
    freeplay: Freeplay = field(default_factory=Freeplay)
    lattice: Lattice = field(default_factory=Lattice)
    rom: ROM = field(default_factory=ROM)
    air: Air = field(default_factory=Air)
    damping: Damping = field(default_factory=Damping)
    #: named points whose w and acceleration the march records (``[sensors]``; beside the tip and (c, c/2))
    sensors: tuple[Sensor, ...] = ()

    def __post_init__(self) -> None:
        _fields_valid(self)
        c = self.planform.root_chord
        for k, sn in enumerate(self.sensors):
            _require(bool(self.planform.contains(sn.x, sn.y)), f"sensors.{sn.name}",
                     f"({sn.x:g}, {sn.y:g}) m lies off the planform")
            _require(sn.name not in [o.name for o in self.sensors[:k]], f"sensors.{sn.name}", "named twice")
        _require(self.plate.thickness <= 0.05 * c, "plate.thickness",
                 f"Kirchhoff plate theory needs h <= 0.05 c = {0.05 * c:.4g} m")
        nv = lattice_vortices(self.planform, self.lattice)
        _require(self.rom.n_modes <= nv, "rom.n_modes", f"Ra = {self.rom.n_modes} is larger than the lattice "
                 f"({nv} vortices for km = {self.lattice.km}, wake_rows = {self.lattice.wake_rows})")
        _require(self.store is not None or not self.other_stores, "other_stores",
                 "further stores need a first store (store = None removes every store)")
        for k, s in enumerate(self.stores):
            t = "store" if k == 0 else f"other_stores[{k - 1}]"
            why = self.planform.store_off_wing(s.span_fraction, s.chord_fraction, s.e2)
            longest = max(c, self.planform.tip_chord)
            if why is not None and s.e2 >= longest:  # no location fits: e2 is what is wrong
                _require(False, f"{t}.e2", f"{why}: the attachment spacing e2 = {s.e2:g} m must be shorter than "
                         f"the longest chord, {longest:.4g} m")
            if why is not None and s.e2 >= (1 - s.chord_fraction) * longest:  # e2 fits only further forward
                _require(False, f"{t}.chord_fraction", f"{why}: with e2 = {s.e2:g} m the fore attachment must lie "
                         f"less than {1 - s.e2 / longest:.3g} of the chord behind the leading edge")
            _require(why is None, f"{t}.span_fraction", str(why))
            for j, o in enumerate(self.stores[:k]):
                _require(abs(o.span_fraction - s.span_fraction) > STATION_TOL, f"{t}.span_fraction",
                         f"y_s/b = {s.span_fraction:g}: two stores at one station (store {j + 1} is there too; "
                         f"stations must differ by more than {STATION_TOL:g} semi-spans)")
        names = self.store_names
        for k, n in enumerate(names):
            _require(n not in names[:k], "store.name" if k == 0 else f"other_stores[{k - 1}].name",
                     f"two stores named {n!r}")
        n_tri = plate_triangles(self.planform, self.plate.mesh_divisions)
        _require(n_tri <= MAX_PLATE_TRIANGLES, "plate.mesh_divisions",
                 f"{n_tri} triangles on this planform; at most {MAX_PLATE_TRIANGLES} (the 80-division delta's "
                 "80^2 plus headroom, about 1.5 GB to assemble and factor)")
        _require(nv <= MAX_VORTICES, "lattice.km", f"{nv} vortices on this planform (km = {self.lattice.km}, "
                 f"wake_rows = {self.lattice.wake_rows}); at most {MAX_VORTICES} (a dense eigen-decomposition "
                 "of that size takes minutes)")

    @classmethod
    def preset(cls, name: str, base: "ModelConfig | None" = None) -> "ModelConfig":
        """``base`` (default: the paper's configuration) with the keys of the named model set."""
        if name not in MODELS:
            raise ConfigError(f"model: unknown model {name!r} (known: {', '.join(MODELS)})")
        base = base or cls()
        parts = {t: dataclasses.replace(getattr(base, t), **kv) for t, kv in MODELS[name].items()}
        return dataclasses.replace(base, **parts)

    @property
    def model_name(self) -> str:
        """The named model whose preset keys this configuration has, else ``"custom"``."""
        for name, preset in MODELS.items():
            if all(getattr(getattr(self, t), k) == v for t, kv in preset.items() for k, v in kv.items()):
                return name
        return "custom"

    @property
    def stores(self) -> tuple[Store, ...]:
        """Every store, the first (``store``) first; empty for the wing alone."""
        return () if self.store is None else (self.store,) + tuple(self.other_stores)

    @property
    def store_names(self) -> tuple[str, ...]:
        """The stores' names in the outputs: each ``Store.name``, else ``store1``, ``store2``, … by position."""
        return tuple(s.name or f"store{k + 1}" for k, s in enumerate(self.stores))

    def with_stores(self, stores) -> "ModelConfig":
        """Copy with these stores (a sequence of :class:`Store`, the first the one ``store_span`` moves; empty: the
        wing alone)."""
        stores = tuple(stores)
        return dataclasses.replace(self, store=stores[0] if stores else None, other_stores=stores[1:])

    def with_store_span(self, span_fraction: float | None) -> "ModelConfig":
        """Copy with the (first) store moved (``None``: wing alone, every store removed)."""
        if span_fraction is None:
            return dataclasses.replace(self, store=None, other_stores=())
        store = self.store or Store()
        return dataclasses.replace(self, store=dataclasses.replace(store, span_fraction=span_fraction))
