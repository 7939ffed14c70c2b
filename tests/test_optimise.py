"""Tests of pingrasp.design.optimise: a better grasp than the paper's, checked by the solver."""

from __future__ import annotations

import json
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np
import pytest

from pingrasp import load_grasp, max_disturbance
from pingrasp.design.executors import SerialExecutor
from pingrasp.design.optimise import OptimisationResult, optimise
from pingrasp.design.parameters import Parameterisation
from pingrasp.exceptions import InputError, UnknownNameError
from pingrasp.paper import casestudy as cs
from pingrasp.stability import min_destabilising_energy

#: The paper's grasp (kp = 5, α_Xc1 = 0, 5 N squeeze, weight): worst-direction α_max with
#: the equilibrium method (docs/model.md), direction (−1, −1)/√2, slip.
PAPER_WORST = 2.022456
NAMES = ["gain", "contact.finger1_tip.angle", "rms_force"]
BOUNDS = {"gain": (0.5, 20.0), "contact.finger1_tip.angle": (-0.6, 0.3), "rms_force": (1.0, 10.0)}
BUILD = Parameterisation(cs.paper_grasp(kp=5.0, weight=True), NAMES)
SETTINGS = dict(samples=8, starts=1, maxfev=40, seed=0, progress=False)


@pytest.fixture(scope="module")
def best() -> OptimisationResult:
    return optimise(BUILD, BOUNDS, cs.TASK_DIRECTIONS, executor=SerialExecutor(), **SETTINGS)


@pytest.mark.slow
def test_beats_the_papers_grasp_checked_by_the_solver(best: OptimisationResult) -> None:
    # the paper's grasp is in the design (the base point): its worst direction is docs/model.md's
    assert best.base_value == pytest.approx(PAPER_WORST, abs=1e-6)
    grasp = best.grasp
    # the solver called directly on the returned grasp
    direct = [max_disturbance(grasp, d) for d in cs.TASK_DIRECTIONS]
    worst = min(r.alpha_max for r in direct)
    assert all(r.mode not in ("unstable_at_rest", "base_load_not_held") for r in direct)
    assert worst > 2 * PAPER_WORST  # a clear improvement, not round-off
    # the reported optimum is that direct solve (same computation: round-off)
    assert best.worst_alpha == pytest.approx(worst, abs=1e-9)
    assert best.value == pytest.approx(worst, abs=1e-9)
    for r, d in zip(best.results, direct, strict=True):
        assert r.alpha_max == pytest.approx(d.alpha_max, abs=1e-9) and r.mode == d.mode
    # within the bounds, and the returned grasp is the parameterisation's at those values
    for name, v in best.params.items():
        assert BOUNDS[name][0] <= v <= BOUNDS[name][1]
    np.testing.assert_array_equal(BUILD.apply(best.values).q, grasp.q)
    # the weight is still the base load (9.81 N along −y)
    np.testing.assert_allclose(grasp.base_load, [0, -9.81, 0, 0, 0, 0], atol=1e-12)


@pytest.mark.slow
def test_counts(best: OptimisationResult) -> None:
    search = best.searches[0]
    assert best.evaluations == 9 + search.evaluations  # 8 Sobol points + the base grasp
    assert 0 < search.evaluations <= SETTINGS["maxfev"]
    # 6 directions per analysed grasp; unreachable points cost no solve; + the final check
    assert best.solves <= 6 * best.evaluations + 6 and best.solves >= 6 * 9
    assert search.value >= search.start_value  # a local search never loses its start
    data = json.loads(json.dumps(best.to_dict()))
    assert data["worst_alpha"] == best.worst_alpha and len(data["results"]) == 6


@pytest.mark.slow
def test_same_optimum_on_a_process_pool(best: OptimisationResult) -> None:
    with ProcessPoolExecutor(2) as pool:
        pooled = optimise(BUILD, BOUNDS, cs.TASK_DIRECTIONS, executor=pool, **SETTINGS)
    # deterministic design and searches: the same optimum wherever they run
    np.testing.assert_array_equal(pooled.values, best.values)
    assert pooled.value == best.value and pooled.solves == best.solves


@pytest.mark.slow
def test_margin_with_per_direction_thresholds() -> None:
    thr = np.array([0.5, 3.0, 0.5, 0.5, 0.5, 0.5])
    build = Parameterisation(cs.paper_grasp(kp=5.0, weight=True), ["gain"])
    res = optimise(
        build,
        {"gain": (3.0, 12.0)},
        cs.TASK_DIRECTIONS,
        "margin",
        threshold=thr,
        executor=SerialExecutor(),
        samples=4,
        starts=1,
        maxfev=12,
        progress=False,
    )
    alpha = np.array([r.alpha_max for r in res.results])
    assert res.value == pytest.approx(float(np.min(alpha - thr)), abs=1e-12)
    assert res.base_value == pytest.approx(PAPER_WORST - 0.5, abs=1e-6)
    assert res.value >= res.base_value


@pytest.mark.slow
def test_energy_objective_is_tsujis_minimum() -> None:
    build = Parameterisation(cs.paper_grasp(kp=5.0, weight=False), ["rms_force"])
    res = optimise(
        build,
        {"rms_force": (2.0, 8.0)},
        cs.TASK_DIRECTIONS,
        "energy",
        executor=SerialExecutor(),
        samples=4,
        starts=1,
        maxfev=8,
        energy_options={"samples": 8, "refine": False},
        progress=False,
    )
    direct = min_destabilising_energy(res.grasp, samples=8, refine=False)
    # the same sampled minimum on the returned grasp (same computation: round-off)
    assert res.value == pytest.approx(direct.energy, rel=1e-12)
    assert res.base_value is not None and res.value >= res.base_value > 0


def test_errors() -> None:
    ex = SerialExecutor()
    with pytest.raises(UnknownNameError, match="objective"):
        optimise(BUILD, BOUNDS, cs.TASK_DIRECTIONS, "best", executor=ex, progress=False)
    with pytest.raises(InputError, match="bounds"):
        optimise(BUILD, {"gain": (0.5, 20.0)}, cs.TASK_DIRECTIONS, executor=ex, progress=False)
    with pytest.raises(InputError, match=r"bounds\.gain"):
        optimise(BUILD, {**BOUNDS, "gain": (5.0, 1.0)}, cs.TASK_DIRECTIONS, executor=ex)
    with pytest.raises(InputError, match="threshold"):
        optimise(BUILD, BOUNDS, cs.TASK_DIRECTIONS, "margin", threshold=[1.0, 2.0], executor=ex)
    far = Parameterisation(cs.paper_grasp(), ["contact.finger1_tip.angle"])
    with pytest.raises(InputError, match="no design point could be analysed"):
        optimise(
            far,
            {"contact.finger1_tip.angle": (0.8, 1.0)},
            cs.TASK_DIRECTIONS,
            executor=ex,
            samples=2,
            progress=False,
        )


@pytest.mark.slow
def test_cli_optimise(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from pingrasp.cli import main

    out, grasp_file = tmp_path / "opt.json", tmp_path / "best.toml"
    argv = [
        "optimise",
        "paper_planar",
        "--param",
        "gain=2:12",
        "--samples",
        "4",
        "--starts",
        "1",
        "--maxfev",
        "10",
        "--jobs",
        "1",
        "--no-progress",
        "--out",
        str(out),
        "--save-grasp",
        str(grasp_file),
    ]
    assert main(argv) == 0
    text = capsys.readouterr().out
    assert "optimum (worst, equilibrium)" in text and "base grasp: 2.02246 N" in text
    data = json.loads(out.read_text())
    saved = load_grasp(grasp_file)
    # the written grasp file holds the optimum: its gains and its worst direction
    np.testing.assert_allclose(saved.gains, data["params"]["gain"], rtol=1e-12)
    worst = min(max_disturbance(saved, d).alpha_max for d in cs.TASK_DIRECTIONS)
    assert worst == pytest.approx(data["worst_alpha"], abs=1e-8)
    assert main(["optimise", "paper_planar", "--param", "gain=2:12:3", "--jobs", "1"]) == 2
    assert "LO:HI" in capsys.readouterr().err


@pytest.mark.slow
def test_gradient_search_beats_the_derivative_free_one_with_fewer_solves(
    best: OptimisationResult,
) -> None:
    """Issue 18 item 2: the documented paper optimisation (docs/selection.md, "The
    optimiser"), the same design (8 Sobol points + the base grasp), one local search.

    Measured: Nelder-Mead 15.1430 N with 48 grasps / 288 solves; the trust-region gradient
    search 15.1609 N with 22 grasps / 138 solves. The optimum sits next to a jump of
    α_max along (−1, −1)/√2 (a fold appears on the path: α_max falls from 21.5 to 12 N),
    approached by the trust region from the side that holds.
    """
    grad = optimise(
        BUILD,
        BOUNDS,
        cs.TASK_DIRECTIONS,
        executor=SerialExecutor(),
        **{**SETTINGS, "local": "gradient"},
    )
    assert grad.worst_alpha >= best.worst_alpha - 1e-9
    assert grad.solves < best.solves
    # the optimum is checked by the solver called directly on the returned grasp
    direct = min(max_disturbance(grad.grasp, d).alpha_max for d in cs.TASK_DIRECTIONS)
    assert grad.worst_alpha == pytest.approx(direct, abs=1e-9)
    for name, v in grad.params.items():
        assert BOUNDS[name][0] <= v <= BOUNDS[name][1]


def test_gradient_search_needs_an_alpha_objective() -> None:
    with pytest.raises(InputError, match="local: gradient needs the equilibrium method"):
        optimise(BUILD, BOUNDS, cs.TASK_DIRECTIONS, "energy", local="gradient", progress=False)
    with pytest.raises(InputError, match="local: slsqp needs"):
        optimise(BUILD, BOUNDS, cs.TASK_DIRECTIONS, method="linear", local="slsqp", progress=False)
