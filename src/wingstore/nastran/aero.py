"""Box layouts of CAERO1 panels.

A CAERO1 panel is the trapezoid with leading-edge points 1 and 4 and chords X12, X43 along the
x axis of the aerodynamic frame (ACSID). Its boxes are the cells of the span divisions
(fractions of the 1-4 edge) and chord divisions (fractions of the local chord); box ids run
chordwise fastest from the panel's EID. A box's centre is the mean of its four corners (the
mid-chord point at mid-span of the box: the point where Nastran prints the box's displacement
with ``PARAM,OPPHIPA,1``).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from .deck import Caero1, Deck, panel_geometry

__all__ = ["BoxLayout", "box_layout", "box_layouts"]


@dataclasses.dataclass(frozen=True, eq=False)
class BoxLayout:
    """The boxes of one panel: ids (nspan, nchord), corners (nspan+1, nchord+1, 3), centres (nspan, nchord, 3) [m]."""

    eid: int
    igid: int
    box_ids: np.ndarray
    corners: np.ndarray
    centres: np.ndarray
    normal: np.ndarray


def box_layout(panel: Caero1, deck: Deck) -> BoxLayout:
    """Corners and centres of a panel's boxes in the basic frame."""
    geo = panel_geometry(panel, deck.aero_frame)
    s = panel.span_div[:, None]
    c = panel.chord_div[None, :]
    le = panel.p1[None, None, :] + s[..., None] * (panel.p4 - panel.p1)[None, None, :]
    chord = panel.chord12 + s * (panel.chord43 - panel.chord12)
    corners = le + (c * chord)[..., None] * geo.ex[None, None, :]
    centres = 0.25 * (corners[:-1, :-1] + corners[1:, :-1] + corners[:-1, 1:] + corners[1:, 1:])
    return BoxLayout(eid=panel.eid, igid=panel.igid, box_ids=panel.box_ids, corners=corners, centres=centres,
                     normal=geo.ez)


def box_layouts(deck: Deck) -> list[BoxLayout]:
    """The layouts of every CAERO1 panel, by EID."""
    return [box_layout(deck.caero[e], deck) for e in sorted(deck.caero)]
