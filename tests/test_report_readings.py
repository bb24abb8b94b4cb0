"""The readings table of the paper's in-plane expansion in the full report (``wingstore.report.readings``).

The default run checks that the full plan (not the quick one) asks for the table and that the report renders
every reading's column and every quantity's row from the rows :func:`readings_table` returns; the table itself,
computed on a tiny resolution (2 s records, mxy = 50: the models of three readings are built, ~2 min on this
shared machine), is ``slow``.
"""

import json
import math

import pytest

from wingstore import paper
from wingstore.config import INPLANE_BASES
from wingstore.io.results import jsonable
from wingstore.report.html import write_report
from wingstore.report.plan import plan
from wingstore.report.readings import readings_table

#: Uf of the paper model at y_s/c = 0.68 and 0.29 (docs/validation.md, the readings section: the same for every
#: reading): the speeds the table's records are marched at, not a checked result
UF = {0.68: 25.66, 0.29: 18.33}


def _quantities(mxy):
    q = [f"LCO frequency, y_s/c = 0.68, U/Uf = 1.22, d = {d}" for d in paper.LCO_FREQUENCY_068_AT_122]
    q += [f"rest angle, y_s/c = 0.29, U/Uf = 0.5, d = {d:g}" for d in paper.REST_ANGLE_DEG]
    return q + [f"membrane energy along mode 1, mxy = {mxy}, over the exact condensation's"]


def test_full_plan_has_the_readings_table_and_the_quick_one_not():
    """The table is the full run's (its time is not in the quick run's budget)."""
    assert plan().inplane_readings and not plan(quick=True).inplane_readings


def test_report_shows_every_reading_side_by_side(tmp_path):
    """``write_report`` with rows of the table's form (one per reading and quantity; the numbers here are only
    placeholders for the layout, every one distinct so that each cell can be found): one column pair (ours,
    difference) per reading, one row per quantity with the paper's value, and the summary stays strict JSON."""
    rows, k = [], 0
    for m in INPLANE_BASES:
        for q in _quantities(200):
            k += 1
            rows.append({"reading": m, "quantity": q, "unit": "1", "ours": 1000.0 + k, "paper": 7.0,
                         "difference": None if k == 1 else 0.001 * k})
    summary = {"inplane_readings": rows, "timings": {}, "data": []}
    json.dumps(jsonable(summary), allow_nan=False)
    text = write_report(tmp_path / "report.html", [], [], summary).read_text()
    assert 'id="inplane-readings"' in text
    for m in INPLANE_BASES:
        assert f"<th>ours: {m}</th>" in text
    for q in _quantities(200):
        assert text.count(f"<td>{q}</td>".replace("'", "&#x27;")) == 1, q
    for j in range(1, k + 1):
        assert f"<td>{1000 + j:.4g}</td>" in text


@pytest.mark.slow
def test_readings_table_has_every_reading_and_the_papers_values():
    """``readings_table`` on a tiny resolution: every reading has every quantity, with the paper's value
    (``wingstore.paper``) and the difference from it; the membrane energy of every reading is above the exact
    condensation's (a truncation of the in-plane field is stiffer: measured 1138 / 597 / 518 at mxy = 50)."""
    rows = readings_table(UF, 2.0, mxy=50)
    ref = {**{f"LCO frequency, y_s/c = 0.68, U/Uf = 1.22, d = {d}": v
              for d, v in paper.LCO_FREQUENCY_068_AT_122.items()},
           **{f"rest angle, y_s/c = 0.29, U/Uf = 0.5, d = {d:g}": v for d, v in paper.REST_ANGLE_DEG.items()}}
    for m in INPLANE_BASES:
        mine = {r["quantity"]: r for r in rows if r["reading"] == m}
        assert list(mine) == _quantities(50)
        for q, r in mine.items():
            assert math.isfinite(r["ours"]) and r["paper"] == ref.get(q, 1.0)
            assert r["difference"] == pytest.approx(r["ours"] / r["paper"] - 1)
        assert mine[_quantities(50)[-1]]["ours"] > 1
