"""Tests of pingrasp.paper.tip_radius_study (α_max of the paper grasp against the tip radius)."""

from __future__ import annotations

import pytest

from pingrasp.paper.tip_radius_study import as_dicts, main, render_markdown, tip_radius_study


def test_study_rows_and_report() -> None:
    """r = 0 is the paper grasp in every variant (MODEL.md: 2.0225 N with the weight,
    8.269 N without); at 1 mm rolling and fixed tips differ as issue 19 states."""
    rows = tip_radius_study((0.0, 1e-3))
    assert len(rows) == 2 * 2 * 2 * 2  # weight x geometry x radius x rolling
    for row in rows:
        assert row.alpha_max is not None
        if row.radius == 0.0:
            assert row.alpha_max == pytest.approx(2.0225 if row.weight else 8.2688, abs=1e-4)
    at_1mm = {(r.geometry, r.rolling): r for r in rows if r.weight and r.radius == 1e-3}
    assert at_1mm["centre", True].alpha_max == pytest.approx(2.1575, abs=1e-4)
    assert at_1mm["centre", False].mode == "instability"
    assert at_1mm["surface", True].alpha_max == pytest.approx(1.8628, abs=1e-4)
    text = render_markdown(rows)
    assert "| 1 | 2.1575 (slip) | 4.1216 (instability) | 1.8628 (slip) | 2.0225 (slip) |" in text
    assert as_dicts(rows)[0]["geometry"] == "centre"


def test_main_rejects_unknown_options() -> None:
    with pytest.raises(SystemExit):
        main(["--bogus"])
