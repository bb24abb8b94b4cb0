"""The command line of the freeplay studies on an imported aircraft: ``wingstore freeplay-study`` (docs/nastran.md).

Thin, as ``wingstore.cli``: options -> :func:`wingstore.nastran.summary.study_summary` -> print (and its NetCDF
file). :func:`register` adds the command to the ``wingstore`` group with the group's own number type, ``--json``
option and printer (kept here so that ``wingstore.cli`` stays one page of commands).
"""

from __future__ import annotations

import click

from .summary import STUDIES

__all__ = ["register"]


def register(cli, finite, json_option, emit):
    """Add ``freeplay-study`` to the click group ``cli`` (``finite``: the group's finite-float type, ``json_option``
    its ``--json`` decorator, ``emit(dict, as_json)`` its printer); returns the command."""

    @cli.command("freeplay-study")
    @click.argument("modal_file", type=click.Path(dir_okay=False))
    @click.argument("study", type=click.Choice(STUDIES))
    @click.option("--spring", "spring_id", type=int, default=None, help="The CELAS id of the spring with freeplay.")
    @click.option("--grids", type=(int, int, int, int), default=None,
                  help="The spring as G1 C1 G2 C2 (components 1-6; G2 = 0: ground) instead of a CELAS.")
    @click.option("--stiffness", type=finite, default=None, help="The spring's nominal stiffness (with --grids).")
    @click.option("--gap", type=finite, required=True, help="Freeplay gap δ of the spring [m or rad].")
    @click.option("--speed", type=finite, default=None,
                  help="basins, clearance: airspeed [m/s].")
    @click.option("--speed-range", type=(finite, finite), default=None, help="harmonic-balance, sweep: LO HI [m/s].")
    @click.option("--density", type=finite, default=None, help="Air density [kg/m3] (default the file's RHOREF).")
    @click.option("--n-modes", type=int, default=None, help="Keep the first N modes (default all).")
    @click.option("--modes", "mode_list", default=None,
                  help="Keep these modes (0-based, comma-separated, e.g. 2,3,5) instead of --n-modes.")
    @click.option("--fictitious-mass", type=finite, default=0.0, show_default=True,
                  help="The modes were computed with this mass on the spring's deflection [kg]: removed again.")
    @click.option("--harmonics", type=int, default=9, show_default=True, help="harmonic-balance: harmonics H.")
    @click.option("--n-speeds", type=int, default=9, show_default=True, help="sweep: speeds over --speed-range.")
    @click.option("--duration", type=finite, default=20.0, show_default=True, help="Each march's length [s].")
    @click.option("--x0", type=finite, default=5.0, show_default=True,
                  help="sweep, clearance: initial spring deflection / gap.")
    @click.option("--amplitude-max", type=finite, default=5.0, show_default=True,
                  help="basins: initial amplitudes 0..A of the two modes (gaps of spring deflection).")
    @click.option("--n-grid", type=int, default=5, show_default=True, help="basins: points a side.")
    @click.option("--limit", type=finite, default=None, help="clearance: the LCO amplitude limit [m or rad].")
    @click.option("--gap-range", type=(finite, finite), default=None, help="clearance: the gap uniform in LO HI.")
    @click.option("--samples", type=int, default=32, show_default=True, help="clearance: Latin hypercube samples.")
    @click.option("--p-star", type=finite, default=0.05, show_default=True,
                  help="clearance: the allowable gap keeps P(LCO above the limit) below this.")
    @click.option("--out", "out_file", type=click.Path(dir_okay=False), default=None,
                  help="Write the study's Dataset (NetCDF) here.")
    @json_option
    def freeplay_study(modal_file, study, spring_id, grids, stiffness, gap, speed, speed_range, density, n_modes,
                       mode_list, fictitious_mass, harmonics, n_speeds, duration, x0, amplitude_max, n_grid, limit,
                       gap_range, samples, p_star, out_file, as_json):
        """Freeplay studies in a named spring of an imported aircraft (a modal file of import-nastran) on its
        implicit-midpoint map: harmonic-balance branches with Floquet stability, a sweep, basins or a clearance
        (docs/nastran.md)."""
        from ..config import ConfigError
        from .modal import read_modal
        from .summary import study_summary

        modes = None
        if mode_list is not None:
            try:
                modes = [int(v) for v in mode_list.split(",")]
            except ValueError:
                raise ConfigError(f"modes: comma-separated integers (got {mode_list!r})") from None
        emit(study_summary(read_modal(modal_file), study, spring=spring_id, grids=grids, stiffness=stiffness,
                           gap=gap, speed=speed, density=density, n_modes=n_modes, modes=modes,
                           fictitious_mass=fictitious_mass, speed_range=speed_range, n_speeds=n_speeds,
                           harmonics=harmonics, duration=duration, x0=x0, amplitude_max=amplitude_max, n_grid=n_grid,
                           limit=limit, gap_range=gap_range, samples=samples, p_star=p_star, out=out_file), as_json)

    return freeplay_study
