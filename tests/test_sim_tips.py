"""Tests of MuJoCo models with the grasp's own fingertip spheres (issue 19's engine check).

Fast: the compiled model against the pingrasp grasp in both tip geometries (sphere radius,
sphere centre by MuJoCo's own forward kinematics against the hand's tip point and the
contact point, object radius), the rate fit, the hold bisection (on a stand-in for the
engine), the report tables. Slow: one case in the engine (every ``pytest``) and the whole
check gated behind ``PINGRASP_SIM_FULL=1`` like tests/test_simulate.py's comparisons
(``PINGRASP_SIM_FULL=1 pytest -m slow tests/test_sim_tips.py``); the numbers measured are
in docs/simulate.md ("Tip radii").
"""

from __future__ import annotations

import json
import os
from types import SimpleNamespace

import numpy as np
import pytest

from pingrasp.exceptions import InputError
from pingrasp.paper.casestudy import PAPER_CENTRE, PAPER_RADIUS

mujoco = pytest.importorskip("mujoco")

from pingrasp.paper import sim_tip_radius as study  # noqa: E402  (after the importorskip)
from pingrasp.paper.tip_radius_study import paper_grasp_with_tips  # noqa: E402
from pingrasp.sim import (  # noqa: E402
    POINT_TIP,
    SimSettings,
    build_model,
    converge,
)
from pingrasp.sim.converge import fit_rate, hold_limit  # noqa: E402


def _tip_centres(sim):
    d = mujoco.MjData(sim.model)
    mujoco.mj_resetDataKeyframe(sim.model, d, 0)
    mujoco.mj_kinematics(sim.model, d)
    return [np.array(d.geom_xpos[g]) for g in sim.tip_geoms]


def _object_radius(sim):
    gid = mujoco.mj_name2id(sim.model, mujoco.mjtObj.mjOBJ_GEOM, "object")
    return float(sim.model.geom_size[gid][0])


# ------------------------------------------------------------------------- model building
@pytest.mark.parametrize("r", [1e-3, 5e-3, 1e-2])
def test_centre_geometry_tips_are_the_hands_tip_points(r):
    # "centre": the sphere's centre is the finger's tip point of the paper's hand at the
    # paper's joints (independent: the hand's forward kinematics), the disc is 0.1 − r, and
    # the sphere touches it (centre R + r from the disc centre); 1e-12 m is rounding
    g = paper_grasp_with_tips(r, "centre")
    sim = build_model(g, SimSettings(grasp_tips=True))
    for gid in sim.tip_geoms:
        assert sim.model.geom_size[gid][0] == pytest.approx(r, rel=1e-15)
    assert _object_radius(sim) == pytest.approx(PAPER_RADIUS - r, rel=1e-15)
    for c, centre in zip(g.contacts, _tip_centres(sim), strict=True):
        tip = g.hand.tip_center(g.q, g.hand.finger(c.finger))
        np.testing.assert_allclose(centre, tip, atol=1e-12)
        dist = np.linalg.norm(centre[:2] - np.asarray(PAPER_CENTRE)[:2])
        assert dist == pytest.approx(PAPER_RADIUS, abs=1e-9)  # (0.1 − r) + r
        assert centre[2] == pytest.approx(PAPER_CENTRE[2], abs=1e-12)  # in the disc's plane


@pytest.mark.parametrize("r", [1e-3, 5e-3, 1e-2])
def test_surface_geometry_tips_touch_at_the_point_tips_contact(r):
    # "surface": same joints and disc as the point-tip grasp; the finger's tip point is on
    # the disc (the old contact point) and the sphere's centre is r outward from it along
    # the disc's radius (independent: the outward normal from the disc centre)
    g = paper_grasp_with_tips(r, "surface")
    sim = build_model(g, SimSettings(grasp_tips=True))
    for gid in sim.tip_geoms:
        assert sim.model.geom_size[gid][0] == pytest.approx(r, rel=1e-15)
    assert _object_radius(sim) == pytest.approx(PAPER_RADIUS, rel=1e-15)
    centre_disc = np.asarray(PAPER_CENTRE, dtype=float)
    for c, centre in zip(g.contacts, _tip_centres(sim), strict=True):
        tip = g.hand.tip_center(g.q, g.hand.finger(c.finger))
        outward = (tip - centre_disc) / np.linalg.norm(tip - centre_disc)
        assert np.linalg.norm(tip - centre_disc) == pytest.approx(PAPER_RADIUS, abs=1e-9)
        np.testing.assert_allclose(centre, tip + r * outward, atol=1e-12)


def test_grasp_tips_off_keeps_the_contact_spheres_of_before():
    # the default (grasp_tips = False) is unchanged: every sphere is the setting's radius,
    # tangent at the contact point, whatever the grasp's tips
    g = paper_grasp_with_tips(5e-3, "centre")
    sim = build_model(g)
    points, frames = g.contact_points(), g.contact_frames()
    for k, (gid, centre) in enumerate(zip(sim.tip_geoms, _tip_centres(sim), strict=True)):
        assert sim.model.geom_size[gid][0] == pytest.approx(POINT_TIP)
        np.testing.assert_allclose(centre, points[k] - POINT_TIP * frames[k][:, 2], atol=1e-12)
    # a point-tip grasp with grasp_tips takes the setting's radius
    p = build_model(
        paper_grasp_with_tips(0.0, "centre"), SimSettings(tip_radius=2e-4, grasp_tips=True)
    )
    assert [p.model.geom_size[gid][0] for gid in p.tip_geoms] == pytest.approx([2e-4, 2e-4])


# ------------------------------------------------------------------------- the fits
def test_rate_fit_recovers_known_coefficients():
    # independent: limits made from known coefficients are fitted back exactly
    pts = np.array([(v, rho) for v in (0.01, 0.02, 0.04, 0.08) for rho in (5e-5, 1e-4)])
    coef = {"alpha0": 2.0, "rate": -0.3, "rate2": -1.5, "radius": -150.0}
    alphas = coef["alpha0"] + coef["rate"] * pts[:, 0] + coef["rate2"] * pts[:, 0] ** 2
    alphas = alphas + coef["radius"] * pts[:, 1]
    got, residual = fit_rate(pts, alphas)
    for key, value in coef.items():
        assert got[key] == pytest.approx(value, rel=1e-8)
    assert residual < 1e-12
    # two rates and one radius: linear in the rate only
    got, _ = fit_rate(np.array([(0.01, 0.0), (0.02, 0.0)]), np.array([1.9, 1.8]))
    assert got == pytest.approx({"alpha0": 2.0, "rate": -10.0, "rate2": 0.0, "radius": 0.0})
    with pytest.raises(InputError, match="alphas"):
        fit_rate(np.array([(0.01, 0.0)]), np.array([np.nan]))


@pytest.mark.parametrize("fold", [0.93, 0.995, 1.004, 1.025])
def test_hold_bisection_brackets_the_engines_fold(monkeypatch, fold):
    # a stand-in for the engine that holds every load below `fold` × pingrasp's: the
    # bracket must contain it and be (its first width) / 2**refine wide: 2·margin when the
    # fold is within the first two holds, else margin (one widening step)
    exact = 4.0
    monkeypatch.setattr(converge, "build_model", lambda grasp, settings: settings)

    def fake_hold(sim, direction, load, protocol, reference):
        mode = "held" if load < fold * exact else "instability"
        return SimpleNamespace(mode=mode, diagnostics={"hold_alpha": load}, simulated_time=1.0)

    monkeypatch.setattr(converge, "hold", fake_hold)
    ref = SimpleNamespace(alpha_max=exact, mode="instability")
    g = paper_grasp_with_tips(0.0, "centre")
    res = hold_limit(g, [1.0, 0.0, 0.0], reference=ref, margin=0.01, refine=2, widen=8)
    lo, hi = res.bracket
    assert lo is not None and hi is not None
    assert lo < fold * exact <= hi
    first = 0.02 if 0.99 < fold <= 1.01 else 0.01
    assert hi - lo == pytest.approx(first * exact / 4, rel=1e-9)
    assert res.alpha == pytest.approx(0.5 * (lo + hi))
    assert res.mode == "instability" and res.method == "hold"


# ------------------------------------------------------------------------- the report
def _row(key, method, err, mode="slip"):
    return {
        "case": {"radius": 1e-3, "geometry": "surface", "weight": True, "direction": "(1,0)"},
        "key": key,
        "alpha": 2.0 * (1 + err),
        "alpha_exact": 2.0,
        "mode": mode,
        "mode_exact": mode,
        "method": method,
        "residual": 1e-4,
        "bracket": [1.99, 2.01] if method == "hold" else [None, None],
        "relative_error": err,
        "cpu_time": 12.0,
        "runs": [
            {"rate": 0.005 * 2.0, "tip_radius": 1e-3, "alpha": 1.99, "mode": mode},
            {"rate": 0.01 * 2.0, "tip_radius": 1e-3, "alpha": 1.98, "mode": mode},
        ],
    }


def test_report_marks_cases_outside_one_percent(tmp_path, capsys):
    data = {
        "cases": [
            _row("a", "ramp", 0.002),
            _row("b", "hold", 0.0, "instability"),
            _row("c", "ramp", -0.03),
        ],
        "convergence": [
            {
                "key": "a",
                "alpha_exact": 2.0,
                "runs": [
                    {"timestep": 2.5e-4, "contact_timeconst": 1e-3, "alpha": 1.99, "mode": "slip"},
                    {
                        "timestep": 1.25e-4,
                        "contact_timeconst": 1e-3,
                        "alpha": 2.01,
                        "mode": "instability",
                        "bracket": [2.0, 2.02],
                    },
                ],
            }
        ],
    }
    text = study.render_markdown(data)
    lines = text.splitlines()
    assert "| 2 rates, exact fit | +0.20 % | yes | 12 |" in lines[2]
    assert "| holds: held 1.9900, lost 2.0100 | [-0.50, +0.50] % | yes |" in lines[3]
    assert "-3.00 % | **no** |" in lines[4]
    # the rate table: each rate, the fit, and the straight line through the two slowest
    assert "| a | -0.50 % | -1.00 % | +0.20 % | +0.00 % |" in text
    assert "| a | 0.25 | 1 | 1.9900 (slip) | -0.50 % |" in text  # the settings table
    assert "| a | 0.125 | 1 | held 2.0000, lost 2.0200 | [+0.00, +1.00] % |" in text
    path = tmp_path / "r.json"
    path.write_text(json.dumps(data))
    assert study.main(["--json", str(path), "--markdown"]) == 0
    assert capsys.readouterr().out == text


def test_cases_cover_both_geometries_and_the_point_tip_once():
    cs = study.cases((0.0, 1e-3))
    assert len(cs) == 2 * 2 * (1 + 2)  # weight x direction x (point, centre, surface)
    assert len({c.key for c in cs}) == len(cs)
    assert {c.geometry for c in cs if c.radius == 0} == {"point"}


def test_bad_results_file_is_one_clear_error(tmp_path):
    path = tmp_path / "bad.json"
    path.write_text("[1, 2]")
    with pytest.raises(InputError, match="--json"):
        study.main(["--json", str(path), "--markdown"])


# ------------------------------------------------------------------------- in the engine
@pytest.mark.slow
def test_surface_tip_of_1mm_with_the_weight_within_1_percent():
    # the first number (1.8630 N converged in MuJoCo; pingrasp's rolling model
    # 1.8628 N): three ramps at 0.5, 1 and 2 % of α_max per second, fitted to zero rate
    case = study.Case(1e-3, "surface", True, "(-1,-1)/√2")
    g = case.grasp()
    res = converge.ramp_limit(
        g, study.DIRECTIONS[case.direction], rate_fractions=(0.005, 0.01, 0.02)
    )
    assert res.mode == res.mode_exact == "slip"
    assert abs(res.relative_error) < study.TOLERANCE, res.coefficients
    # every single run is biased low, the faster one more (the reason for the fit)
    assert res.runs[-1].alpha < res.runs[0].alpha < res.alpha_exact


FULL = pytest.mark.skipif(
    not os.environ.get("PINGRASP_SIM_FULL"),
    reason="engine check of ~30 s per case: set PINGRASP_SIM_FULL=1",
)

#: Cases where the engine is known not to agree within 1 % (docs/simulate.md, "Tip radii",
#: says why); they run and must still fail, so a change that fixes them is seen.
DISAGREE: dict[str, str] = {}


@pytest.mark.slow
@FULL
@pytest.mark.parametrize(
    "case",
    [
        pytest.param(c, marks=pytest.mark.xfail(strict=True, reason=DISAGREE[c.key]))
        if c.key in DISAGREE
        else c
        for c in study.cases(study.RADII)
    ],
    ids=lambda c: "-".join(
        [
            f"r{c.radius * 1e3:g}mm",
            c.geometry,
            "weight" if c.weight else "noweight",
            {"(-1,-1)/√2": "diag", "(1,0)": "x"}[c.direction],
        ]
    ),
)
def test_engine_limit_agrees_with_the_rolling_model_within_1_percent(case):
    # ramps at 0.5, 1, 2 % of α_max per second fitted to zero rate (slips), or holds at
    # 1 ∓ 1 % of the fold bisected once (folds); the tolerance, 1 %
    row = study.run_case(case)
    if row["method"] == "ramp":
        assert row["mode"] == row["mode_exact"], row
    else:  # a fold: held at (1 − 1 %) of pingrasp's, lost at (1 + 1 %)
        lo, hi = row["bracket"]
        assert lo is not None and hi is not None, row
        assert 0.99 * row["alpha_exact"] <= lo + 1e-12 and hi <= 1.01 * row["alpha_exact"] + 1e-12
    assert abs(row["relative_error"]) < study.TOLERANCE, row
