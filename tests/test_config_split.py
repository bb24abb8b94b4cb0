"""The configuration and case-file packages after their split into modules: the same public names, every
configuration class rebuilt by the model cache, and no class outside the configuration package nameable from a
cache file.  Nothing here builds a model (well under a second)."""

import dataclasses
import importlib
import json
import pkgutil

import numpy as np
import pytest

import wingstore.casefile
import wingstore.config
from wingstore import cache
from wingstore.config import (
    Case, ConfigError, InitialCondition, ModelConfig, Sensor, Store, Study, check_value, configuration_class,
)

#: the public names ``wingstore.config`` and ``wingstore.casefile`` exported before the split (their ``__all__``
#: then), written out so that a name dropped from the packages' ``__all__`` fails here too
CONFIG_NAMES = ("ConfigError", "check_value", "check_range", "Planform", "Plate", "Store", "Sensor", "Freeplay",
                "Lattice", "ROM", "Air", "Damping", "ModelConfig", "MODELS", "INPLANE_BASES", "InitialCondition",
                "Case", "Integrator", "Sweep", "Study", "check_divergence_bound", "CALIBRATED_YOUNGS_MODULUS",
                "MAX_SPEED")
#: module-level names of the old ``config.py`` that other modules import (not in its ``__all__``)
CONFIG_MORE = ("MAX_GAP_RATIO", "PAPER_BODY_INTEGRALS", "lattice_strips", "mesh_rows", "plate_triangles",
               "lattice_vortices", "MAX_PLATE_TRIANGLES", "MAX_VORTICES", "MAX_PLATE_MODES", "MAX_IN_PLANE_MODES",
               "STATION_TOL", "MAX_SWEEP_CASES", "MAX_SWEEP_DEG", "MAX_TAPER", "MIN_CROPPED_TIP",
               "ASPECT_RATIO_RANGE")
CASEFILE_NAMES = ("CaseFileError", "load_study", "read_study", "loads_study", "dumps_study", "with_overrides",
                  "resolve_inputs", "RunInputs", "used_keys", "COMMANDS", "_locate", "_read_text")


def _package_dataclasses(package):
    """Every dataclass defined in a module of ``package`` (by its ``__module__``)."""
    out = set()
    for info in pkgutil.iter_modules(package.__path__, package.__name__ + "."):
        mod = importlib.import_module(info.name)
        out |= {v for v in vars(mod).values()
                if isinstance(v, type) and dataclasses.is_dataclass(v) and v.__module__ == mod.__name__}
    return out


def test_the_packages_export_every_name_they_did():
    assert set(CONFIG_NAMES) <= set(wingstore.config.__all__)
    for name in CONFIG_NAMES + CONFIG_MORE:
        assert hasattr(wingstore.config, name), name
    for name in CASEFILE_NAMES:
        assert hasattr(wingstore.casefile, name), name


def test_every_configuration_dataclass_is_registered_and_nothing_else():
    """The registry behind ``check_value``'s class names and the cache's: exactly the package's dataclasses."""
    classes = _package_dataclasses(wingstore.config)
    assert len(classes) == 15, sorted(c.__name__ for c in classes)
    for cls in classes:
        assert configuration_class(cls.__name__) is cls
        assert getattr(wingstore.config, cls.__name__) is cls  # exported under its name
    for name in ("Estimate", "RunInputs", "ConfigError", "Path", "dict", "__class__", ""):
        assert configuration_class(name) is None, name


def _instances():
    """One instance of every configuration class, the nested ones with non-default parts."""
    cfg = ModelConfig(other_stores=(Store(span_fraction=0.55, name="outer", gap_ratio=0.5),),
                      sensors=(Sensor(name="mid", x=0.2, y=0.1),))
    out = [cls() for cls in sorted(_package_dataclasses(wingstore.config), key=lambda c: c.__name__)
           if cls not in (Sensor, Case)]  # sorted: every xdist worker collects the same list
    return out + [Sensor(name="le", x=0.1, y=0.05), Case(store_span=0.68, speed=25.0, gap_ratio=0.5,
                                                         ic=InitialCondition.paper(2)),
                  cfg, Study(config=cfg)]


@pytest.mark.parametrize("obj", _instances(), ids=lambda o: type(o).__name__)
def test_every_configuration_class_round_trips_through_the_cache(obj):
    data = cache.encode("k", obj)
    back = cache.decode(data, "k", type(obj))
    assert type(back) is type(obj) and back == obj


def _entry(tree: dict) -> bytes:
    """A well-formed cache entry (valid header and digests) holding ``tree``."""
    tree_json = json.dumps(tree, sort_keys=True).encode()
    header = {"format": cache.FORMAT, "format_version": cache.FORMAT_VERSION, "key": "k", "class": tree["class"],
              "digest": cache._digests(tree_json, {}), "tree": tree_json.decode()}
    import io

    buf = io.BytesIO()
    np.savez(buf, header=np.frombuffer(json.dumps(header, sort_keys=True).encode(), dtype=np.uint8))
    return buf.getvalue()


@pytest.mark.parametrize("name, fields", [
    ("Estimate", {"what": "x", "seconds": 1.0, "bytes": 1.0}),  # a frozen dataclass of wingstore.sizes
    ("RunInputs", {"command": "simulate"}),  # a dataclass of wingstore.casefile
    ("ConfigError", {}),  # a class of the configuration package that is no configuration
    ("Path", {}),
])
def test_a_cache_file_cannot_name_a_class_outside_the_configuration(name, fields):
    # the same entry naming a configuration class loads (so the refusal is about the name alone)
    ok = _entry({"class": "Sensor", "fields": {"name": "a", "x": 0.1, "y": 0.05}, "cached": {}})
    assert cache.decode(ok, "k") == Sensor(name="a", x=0.1, y=0.05)
    with pytest.raises(cache.CacheEntryError, match="names a class that cannot be cached"):
        cache.decode(_entry({"class": name, "fields": fields, "cached": {}}), "k")


def test_a_foreign_dataclass_is_not_written():
    from wingstore.sizes import lattice_estimate

    with pytest.raises(TypeError, match="cannot be cached"):
        cache.encode("k", lattice_estimate(100))


def test_check_value_names_configuration_classes_only():
    s = Store()
    assert check_value("store", s, "Store | None") is s
    assert check_value("stores", [s, s], "tuple[Store, ...]") == (s, s)
    with pytest.raises(ConfigError, match=r"^store: expected a wingstore\.config\.Store or None, got Sensor"):
        check_value("store", Sensor(name="a", x=0.1, y=0.05), "Store | None")
    with pytest.raises(ConfigError, match=r"^x: expected a wingstore\.config\.Estimate"):  # not a configuration
        from wingstore.sizes import lattice_estimate

        check_value("x", lattice_estimate(100), "Estimate")


# --- one name per tolerance, one spelling per plate theory ------------------------------------------------------

def test_the_plate_law_tolerance_keeps_its_old_keyword_for_one_release():
    import inspect

    from wingstore.analysis.branches import lco_branches, wing_problem
    from wingstore.config import Integrator
    from wingstore.config.compat import plate_law_tolerance
    from wingstore.nonlinear import forces_of

    assert plate_law_tolerance(None, None, "f") == Integrator().plate_law_tol == 1e-4
    assert plate_law_tolerance(2e-4, None, "f") == 2e-4
    with pytest.warns(DeprecationWarning, match=r"f\(cubic_tol=\.\.\.\) is deprecated: use plate_law_tol"):
        assert plate_law_tolerance(None, 3e-4, "f") == 3e-4
    with pytest.raises(ConfigError, match=r"^cubic_tol: the deprecated name of plate_law_tol \(f\)"):
        plate_law_tolerance(2e-4, 3e-4, "f")
    for func in (forces_of, wing_problem, lco_branches):
        params = inspect.signature(func).parameters
        assert params["plate_law_tol"].default is None and params["cubic_tol"].default is None, func.__name__


def test_the_deprecated_keyword_gives_the_same_forces(model_029):
    from wingstore.nonlinear import forces_of

    new = forces_of(model_029, True, plate_law_tol=3e-4).plate
    with pytest.warns(DeprecationWarning):
        old = forces_of(model_029, True, cubic_tol=3e-4).plate
    assert old is new  # the same memoised law: the same model object and tolerance
    assert forces_of(model_029).plate is forces_of(model_029, True, 1e-4).plate


@pytest.mark.parametrize("bad", ["exact", "von_karman", "kirchhoff_love", "Von-Karman", ""])
def test_one_spelling_per_plate_theory(bad):
    from wingstore.config import PLATE_THEORIES, Plate
    from wingstore.structure.kirchhoff_love import density
    from wingstore.structure.large_deflection import large_deflection_rom

    assert PLATE_THEORIES == ("von-karman", "large-deflection")
    msg = rf"^theory: must be 'von-karman' or 'large-deflection' \(got {bad!r}\)$"
    z = np.zeros((1, 5, 3))
    for theory in PLATE_THEORIES:
        assert density(z, 1.0, 1.0, 0.3, theory, order=0) == pytest.approx(0.0)
    with pytest.raises(ConfigError, match=msg):
        density(z, 1.0, 1.0, 0.3, bad)
    with pytest.raises(ConfigError, match=msg):
        large_deflection_rom(None, None, None, Plate(), 1.0, None, theory=bad)  # refused before any work
    with pytest.raises(ConfigError, match=r"^theory: must be 'von-karman' or 'large-deflection'"):
        Plate(theory=bad, condensation="exact", in_plane_modes=None)
