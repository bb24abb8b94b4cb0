"""Import of a user's finite-element model from Nastran: the deck (BDF) and the modes (F06).

Small readers for exactly the cards and tables a flutter model needs (docs/nastran.md):

- :mod:`.bdf` — the bulk data: fixed, free and large field, continuations, ``INCLUDE``;
  every card the import needs is interpreted, every other card is kept unread;
- :mod:`.frames` — coordinate systems (CORD1R/C/S, CORD2R/C/S) resolved to the basic frame;
- :mod:`.f06` — REAL EIGENVALUES, REAL EIGENVECTOR and FLUTTER SUMMARY tables of an F06;
- :mod:`.aero` — the CAERO1 box layouts;
- :mod:`.splines` — SPLINE1/SPLINE4 (infinite-plate surface spline) and SPLINE2 (beam spline);
- :mod:`.modal` — the imported aircraft and its neutral modal NetCDF file;
- :mod:`.vlm`, :mod:`.pk`, :mod:`.vg` — the ring lattice on the panels, PK flutter, V-g tables as Nastran's;
- :mod:`.export`, :mod:`.writer`, :mod:`.source` — the built-in plate as a modal file (NetCDF, or BDF + F06), and
  a modal file as a case's structure (``[structure] source``);
- :mod:`.freeplay`, :mod:`.timedomain` — freeplay in a named spring, the rational approximation of Q(k), the
  describing-function LCO and the time march;
- :mod:`.studies` (with :mod:`.aircraft_map`, :mod:`.aircraft_march`, :mod:`.aircraft_clearance`,
  :mod:`.cli_studies`) — the aircraft's implicit-midpoint map, harmonic-balance branches with Floquet stability,
  batched marches, sweeps, basins and clearance (``wingstore freeplay-study``).

A malformed card, an unsupported card where the import needs it, or a missing INCLUDE is a
:class:`NastranError` whose message is one line, ``file:line: CARD: reason``.
"""

from .bdf import NastranError
from .deck import read_bdf

__all__ = ["NastranError", "read_bdf"]
