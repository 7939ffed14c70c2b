"""Tests of pingrasp.paper: the quick reproduction writes a consistent report."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from matplotlib.image import imread

from pingrasp import max_disturbance, paper
from pingrasp.paper import casestudy as cs
from pingrasp.paper import experiments
from pingrasp.paper import report as paper_report

#: Runs `pingrasp paper --quick` once (about a minute on 2 cores).
pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def run(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, dict[str, Any]]:
    out = tmp_path_factory.mktemp("paper")
    assert paper.main(out, quick=True, jobs=2) == 0
    text = (out / "results.json").read_text()

    def no_constants(name: str) -> None:  # NaN / Infinity are not JSON
        raise AssertionError(f"results.json contains {name}")

    return out, json.loads(text, parse_constant=no_constants)


def test_files_exist(run: tuple[Path, dict[str, Any]]) -> None:
    out, results = run
    assert (out / "report.md").stat().st_size > 1000
    figures = results["figures"]
    assert len(figures) >= 8  # Fig. 4 (2), Fig. 5/6 and kp = 5 (4), trajectory, sensitivity
    for name in figures:
        assert (out / name).is_file() and name.endswith(".png")
    for group in (
        "fig4_equilibrium",
        "fig4_incremental",
        "rings_equilibrium",
        "sensitivity_incremental",
    ):
        assert (out / "tables" / f"{group}.csv").is_file()
    report = (out / "report.md").read_text()
    for name in figures:
        assert f"({name})" in report  # every figure is shown in the report


def test_table_i_equals_the_solver_called_directly(run: tuple[Path, dict[str, Any]]) -> None:
    _, results = run
    rows = results["table_I"]["rows"]
    assert len(rows) == 2 * 2 * 6  # methods × weight × directions
    grasps = {w: cs.paper_grasp(weight=w) for w in (False, True)}
    for row in rows:
        direct = max_disturbance(
            grasps[row["weight"]], row["direction"], row["method"], **row["options"]
        )
        # the same deterministic computation in a worker process: equal to round-off
        assert row["alpha_max"] == pytest.approx(direct.alpha_max, abs=1e-9)
        assert row["energy_mJ"] == pytest.approx(1e3 * direct.energy, abs=1e-9)
        np.testing.assert_allclose(row["wrench"], direct.wrench, atol=1e-9)
        assert row["mode"] == direct.mode
        assert row["limiting_contact"] == direct.limiting_contact
        if row["method"] == "incremental":
            assert row["options"] == {"step": 0.01}  # the paper's-method step of Table I
            assert row["energy_paper_mJ"] == pytest.approx(1e3 * direct.energy_paper, abs=1e-9)
    # docs/model.md's reference values (kp = 5, Cs = 0), to their printed digits
    eq = {
        (r["weight"], r["direction_index"]): r["alpha_max"]
        for r in rows
        if r["method"] == "equilibrium"
    }
    assert eq[(False, 0)] == pytest.approx(8.268793, abs=1e-6)
    assert eq[(True, 0)] == pytest.approx(2.022456, abs=1e-6)
    assert eq[(True, 2)] == pytest.approx(6.270817, abs=1e-6)


def test_table_ii_follows_table_i(run: tuple[Path, dict[str, Any]]) -> None:
    _, results = run
    t1, t2 = results["table_I"], results["table_II"]
    alpha = {(r["method"], r["weight"], r["direction_index"]): r["alpha_max"] for r in t1["rows"]}
    for i, k in enumerate(t2["table_I_index"]):
        for method in experiments.METHODS:
            limit = t2["ours"][method]["weight"][i]
            assert limit == pytest.approx(alpha[(method, True, k)] / t2["mass"], rel=1e-15)
    # the phase's disturbance is minus its acceleration
    np.testing.assert_allclose(
        np.asarray(t2["disturbances"])[:, :2], -np.asarray(t2["accelerations"]), atol=0
    )


def test_every_png_is_a_real_image(run: tuple[Path, dict[str, Any]]) -> None:
    out, results = run
    for name in results["figures"]:
        img = imread(out / name)
        assert img.ndim == 3 and img.shape[0] > 300 and img.shape[1] > 300, name
        rgb = img[..., :3].reshape(-1, 3)
        assert float(np.var(rgb)) > 1e-3, name  # not blank
        colours = np.unique(np.round(rgb * 255).astype(int), axis=0)
        assert len(colours) > 20, name  # lines, fills and text in several colours


def test_report_is_generated_from_results_json(run: tuple[Path, dict[str, Any]]) -> None:
    out, results = run
    # the report, discussion included, is a function of results.json alone: every number
    # in its sentences is one of the stored values
    assert paper_report.discussion(results) == results["discussion"]
    assert paper_report.render_report(results) == (out / "report.md").read_text()
    report = (out / "report.md").read_text()
    row = next(
        r for r in results["table_I"]["rows"] if r["method"] == "equilibrium" and r["weight"]
    )
    assert f"{row['alpha_max']:.4f}" in report
    assert "0.706" in report and "0.248" in report  # the paper's Table I, side by side


def test_quick_settings_and_stability_findings(run: tuple[Path, dict[str, Any]]) -> None:
    _, results = run
    assert results["settings"]["quick"] is True
    crit = results["critical_kp"]["cases"][0]
    # docs/model.md: below kp ≈ 0.89 N·m/rad the paper's grasp is unstable at rest; the quick
    # mode locates it to 1e-4
    assert crit["kp_unstable_at_rest"] == pytest.approx(0.89, abs=0.01)
    fig5 = next(
        e for e in results["rings"]["equilibrium"] if e["kp"] == 0.3 and e["contact_angle"] == 0.0
    )
    assert fig5["unstable_at_rest"] and fig5["task_directions_held"] == 0
    reach = results["reach"]
    assert 0.2 < reach["max_angle"] <= reach["workspace_angle"] < 0.3


def test_tip_radius_section(run: tuple[Path, dict[str, Any]]) -> None:
    """The quick run's tip-radius study (pingrasp.paper.tip_radius_study, QUICK_RADII) is
    in results.json and the report; r = 0 is the paper's grasp (MODEL.md: 2.0225 N with the
    weight) and 1 mm rolling tips give tests/test_tip_radius_study.py's 2.1575 N (centre)
    and 1.8628 N (surface), to the 1e-4 N those tests use."""
    out, results = run
    rows = results["tip_radius"]["rows"]
    assert results["tip_radius"]["radii"] == [0.0, 1e-3, 5e-3, 1e-2]
    assert len(rows) == 4 * 2 * 2 * 2  # radius x geometry x weight x rolling
    held = {(r["radius"], r["geometry"], r["rolling"]): r for r in rows if r["weight"]}
    for geometry in ("centre", "surface"):
        for rolling in (True, False):
            assert held[0.0, geometry, rolling]["alpha_max"] == pytest.approx(2.0225, abs=1e-4)
    assert held[1e-3, "centre", True]["alpha_max"] == pytest.approx(2.1575, abs=1e-4)
    assert held[1e-3, "surface", True]["alpha_max"] == pytest.approx(1.8628, abs=1e-4)
    report = (out / "report.md").read_text()
    assert "## α_max against the fingertip radius (rolling tips)" in report
    assert "| 1 | 2.1575 (slip) |" in report


def test_soft_finger_section(run: tuple[Path, dict[str, Any]]) -> None:
    """The quick run's soft-finger counterpart (issue 19): the shipped Allegro example with
    fixed contacts, point against soft pads (c_τ = 1 rad/(N·m)), by the exact solver; each
    row equals the solver called on that grasp, and the report shows the table."""
    import dataclasses

    from pingrasp.io.grasp_reader import load_grasp

    out, results = run
    data = results["soft_finger"]
    assert data["grasp"] == "allegro_sphere" and len(data["rows"]) == 3 * 2
    grasp = load_grasp("allegro_sphere")
    fixed = grasp.replace(contacts=[dataclasses.replace(c, rolling=False) for c in grasp.contacts])
    row = data["rows"][1]  # +x, soft pads
    assert row["model"] == "soft" and row["torsional_compliance"] == 1.0
    pads = fixed.replace(
        contacts=[
            dataclasses.replace(
                c, model="soft", torsional_friction=data["gamma"], torsional_compliance=1.0
            )
            for c in fixed.contacts
        ]
    )
    assert row["alpha_max"] == max_disturbance(pads, row["direction"]).alpha_max
    assert "### Soft-finger contacts (3D)" in (out / "report.md").read_text()
