"""Table 2 arithmetic: pooled aggregate, improvement, JSON shape."""

import json

import pytest

from evaluation.table2 import PAPER_TIP, TipCell, aggregate, improvement, table2_json, table2_markdown


def cells():
    return {
        "line": {"nominal": TipCell(6.0, 10.0, 7.0, 10.0), "calibrated": TipCell(5.0, 10.0, 5.5, 10.0),
                 "as_built": TipCell(4.9, 10.0, 5.4, 10.0)},
        "circle": {"nominal": TipCell(2.0, 30.0, 2.0, 30.0), "calibrated": TipCell(1.0, 30.0, 1.0, 30.0),
                   "as_built": TipCell(1.0, 30.0, 1.0, 30.0)},
    }


def test_paper_improvement_is_19_5_percent():
    assert improvement(**PAPER_TIP) == pytest.approx(19.53, abs=0.01)


def test_aggregate_pools_sums_not_ratios():
    pooled = aggregate(cells())
    # (6 + 2) / (10 + 30) = 0.2, whereas the mean of the ratios would be (0.6 + 0.0667) / 2.
    assert pooled["nominal"].tip == pytest.approx(0.2)
    assert pooled["calibrated"].tip_true == pytest.approx(6.5 / 40)


def test_json_has_the_documented_keys():
    data = json.loads(json.dumps(table2_json(cells(), units="e in mm, v in mm per sample")))
    assert set(data["aggregate"]) >= {"nominal", "calibrated", "as_built"}
    assert data["trajectories"]["line"]["nominal"] == pytest.approx(0.6)
    assert data["trajectories"]["circle"]["improvement_pct"] == pytest.approx(50.0)
    assert data["units"].startswith("e in mm")


def test_markdown_lists_rows_aggregate_and_paper():
    text = table2_markdown(cells())
    assert "| line | 0.60000 | 0.50000 | 0.49000 | +16.7 %" in text
    assert "**aggregate**" in text and "0.54344" in text and "0.43732" in text
