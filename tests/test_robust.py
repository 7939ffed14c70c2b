"""Robustness under uncertain parameters (issue 18 item 3): pingrasp.design.robust.

Checks: zero spread gives a probability of exactly 0 or 1 and the deterministic α_max; the
sampled mean converges at least at the quasi-Monte-Carlo rate on a smooth case (seeded);
the first-order estimate from the sensitivities matches sampling for small spreads; the
Wilson interval against its closed form; the same rows on every executor, resumable.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from canonical import FINGER1, paper

from pingrasp.cli import main
from pingrasp.design.executors import SerialExecutor, process_pool
from pingrasp.design.grasp_parameters import GraspParameters
from pingrasp.design.robust import (
    Distribution,
    robust_sweep,
    robustness,
    sample_points,
    wilson_interval,
)
from pingrasp.exceptions import InputError
from pingrasp.stability.solver import make_solver

S2 = 1.0 / math.sqrt(2.0)
SLIP = np.array([-S2, -S2, 0.0])  # paper grasp without weight: slip at 8.269 N
FOLD = np.array([1.0, 0.0, 0.0])  # paper grasp with weight: fold at 6.271 N


@pytest.mark.parametrize(
    "spec",
    ["mu=normal(1,0)", "mu=uniform(1,1)", "mu=lognormal(1,0)", "gain=normal(5,0)"],
)
def test_zero_spread_is_the_deterministic_answer(spec: str) -> None:
    grasp = paper()
    dirs = [SLIP, FOLD]
    exact = [make_solver(grasp).solve(d).alpha_max for d in dirs]
    for threshold, expected in ((min(exact) * (1 - 1e-9), 1.0), (max(exact) * (1 + 1e-9), 0.0)):
        res = robustness(grasp, [spec], dirs, threshold, 4, executor=SerialExecutor())
        for d, a in zip(res.directions, exact, strict=True):
            # every sample is the base grasp: the same α_max to round-off of the rebuild
            np.testing.assert_allclose(d.alpha, a, rtol=1e-12)
            assert d.std <= 1e-12 * a
            assert d.probability == expected
            assert d.first_order is not None and d.first_order.std == 0.0
            assert d.first_order.probability == expected


@pytest.mark.slow
def test_sampled_mean_converges_at_the_quasi_monte_carlo_rate() -> None:
    # μ ~ uniform(0.9, 1.1) on the paper grasp without weight along (−1, −1)/√2: α_max(μ)
    # is smooth there (slip of finger 1 throughout; the mode changes only above μ ≈ 1.17).
    # Reference: 12-point Gauss–Legendre quadrature (16 points agree to 1e-14). Scrambled
    # Sobol points of a smooth integrand: RMSE O(N^-1) or better (plain Monte Carlo:
    # N^-1/2); measured slope of the RMSE over 8 seeds ≈ −1.5 from N = 8 to 128. Required:
    # a fitted slope ≤ −0.9 (clearly faster than Monte Carlo).
    grasp = paper(weight=False)
    gp = GraspParameters(grasp, ["mu"])
    x, w = np.polynomial.legendre.leggauss(12)
    alpha = {float(m): make_solver(gp.apply([m])).solve(SLIP).alpha_max for m in 1 + 0.1 * x}
    ref = 0.5 * float(np.dot(w, list(alpha.values())))
    dist = Distribution("mu", "uniform", 0.9, 1.1)
    ns = (8, 32, 128)
    rmse = []
    for n in ns:
        errs = []
        for seed in range(8):
            res = robustness(
                grasp, [dist], [SLIP], 1.0, n, seed, executor=SerialExecutor(), first_order=False
            )
            errs.append(res.directions[0].mean - ref)
        rmse.append(math.sqrt(float(np.mean(np.square(errs)))))
    slope = np.polyfit(np.log(ns), np.log(rmse), 1)[0]
    assert slope <= -0.9, (rmse, slope)


def test_first_order_matches_sampling_for_small_spreads() -> None:
    # spreads of 0.04 % to 0.1 %: α is linear in p to O(σ²) (the largest curvature is the
    # squeeze's, α'' ≈ 3.3 N/N²: ½ α'' (3σ)² ≈ 6e-5 N against σ_α ≈ 0.01 N), so at every
    # sample the solved α and the linearised α₀ + g·(p − p₀) agree to 2 % of σ_α; the
    # means to 5 % of σ_α; the first-order σ_α and the sampled one to 10 % (the sampling
    # error of a standard deviation from 64 points); the probabilities at the nominal
    # α_max (≈ 1/2) to two samples
    grasp = paper(weight=False)
    specs = ["mu=normal(1,0.001)", "squeeze=normal(5,0.002)", "gain=uniform(4.995,5.005)"]
    nominal = make_solver(grasp).solve(SLIP).alpha_max
    res = robustness(grasp, specs, [SLIP], nominal, 64, seed=3, executor=SerialExecutor())
    d = res.directions[0]
    fo = d.first_order
    assert fo is not None
    assert fo.alpha_nominal == pytest.approx(nominal, rel=1e-12)
    lin = fo.alpha_nominal + (res.samples - [1.0, 5.0, 5.0]) @ fo.gradient
    assert np.max(np.abs(d.alpha - lin)) <= 0.02 * fo.std
    assert abs(d.mean - fo.mean) <= 0.05 * fo.std
    assert d.std == pytest.approx(fo.std, rel=0.1)
    assert abs(d.probability - fo.probability) <= 2 / 64


def test_wilson_interval_closed_form() -> None:
    # 5 of 10 at 95 %: 0.5 ± 1.95996 √(0.025 + 0.0096) / 1.38415 = (0.23659, 0.76341)
    lo, hi = wilson_interval(5, 10, 0.95)
    assert lo == pytest.approx(0.236593, abs=1e-6)
    assert hi == pytest.approx(0.763407, abs=1e-6)
    assert wilson_interval(0, 20, 0.95)[0] == 0.0
    assert wilson_interval(20, 20, 0.95)[1] == 1.0


def test_samples_are_seeded_sobol_through_the_inverse_cdfs() -> None:
    d = [Distribution("mu", "normal", 1.0, 0.1), Distribution("gain", "lognormal", 5.0, 0.2)]
    a = sample_points(d, 64, seed=7)
    assert np.array_equal(a, sample_points(d, 64, seed=7))
    assert not np.array_equal(a, sample_points(d, 64, seed=8))
    # balanced: the sample mean of the normal is within 0.02 σ of its mean (64 Sobol
    # points; independent draws would give ~0.125 σ)
    assert abs(a[:, 0].mean() - 1.0) < 0.002
    assert np.median(a[:, 1]) == pytest.approx(5.0, rel=0.02)


def test_executors_give_the_same_rows_and_the_sweep_resumes(tmp_path: Path) -> None:
    grasp = paper(weight=False)
    spec = ["mu=uniform(0.9,1.1)", f"contact.{FINGER1}.angle=normal(0,0.01)"]
    serial = robustness(grasp, spec, [SLIP], 8.0, 8, executor=SerialExecutor(), first_order=False)
    pool = process_pool(2)
    try:
        pooled = robustness(
            grasp, spec, [SLIP], 8.0, 8, executor=pool, out=tmp_path / "s", first_order=False
        )
    finally:
        pool.shutdown()
    assert np.array_equal(serial.directions[0].alpha, pooled.directions[0].alpha)
    again = robustness(
        grasp,
        spec,
        [SLIP],
        8.0,
        8,
        executor=SerialExecutor(),
        out=tmp_path / "s",
        resume=True,
        first_order=False,
    )
    assert np.array_equal(again.directions[0].alpha, serial.directions[0].alpha)
    with pytest.raises(InputError, match="different sweep"):  # another seed, same folder
        robustness(
            grasp,
            spec,
            [SLIP],
            8.0,
            8,
            seed=1,
            executor=SerialExecutor(),
            out=tmp_path / "s",
            resume=True,
            first_order=False,
        )


def test_probability_over_a_two_parameter_sweep(tmp_path: Path) -> None:
    # zero spread: the map is the admissible set S* of a plain sweep of the same grid
    grasp = paper(weight=False)
    grid = {"gain": [2.0, 5.0], f"contact.{FINGER1}.angle": [-0.05, 0.05]}
    rmap = robust_sweep(
        grasp, grid, ["mu=normal(1,0)"], [SLIP, FOLD], 6.0, 4, executor=SerialExecutor()
    )
    gp = GraspParameters(grasp, list(grid))
    for i, kp in enumerate(grid["gain"]):
        for j, a in enumerate(grid[f"contact.{FINGER1}.angle"]):
            g = gp.apply([kp, a])
            held = all(make_solver(g).solve(d).alpha_max >= 6.0 for d in (SLIP, FOLD))
            assert rmap.probability_all[i, j] == float(held)
    assert rmap.probability.shape == (2, 2, 2)
    from pingrasp.viz.robust_plots import save_robust_figures

    (path,) = save_robust_figures(None, rmap, tmp_path)
    assert path.name == "probability_map.png" and path.stat().st_size > 1000


def test_bad_distributions_name_the_field() -> None:
    for text, match in (
        ("mu=normal(1)", "two numbers"),
        ("mu=gauss(1,2)", "expected one of"),
        ("mu=normal(1,-1)", "sd >= 0"),
        ("mu=uniform(2,1)", "low <= high"),
        ("mu=lognormal(-1,0.1)", "median > 0"),
        ("mu", "expected NAME="),
    ):
        with pytest.raises(InputError, match=match):
            Distribution.parse(text)
    with pytest.raises(InputError, match="samples"):
        robustness(paper(), ["mu=normal(1,0.1)"], [SLIP], 1.0, 0)


@pytest.mark.slow
def test_cli_robust_writes_json_and_figures(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "r"
    code = main(
        [
            "robust",
            "paper_planar",
            "--uncertain",
            "mu=normal(1,0.01)",
            "--samples",
            "4",
            "--direction",
            "-1",
            "-1",
            "0",
            "--jobs",
            "1",
            "--no-progress",
            "--threshold",
            "1.0",
            "--out",
            str(out),
        ]
    )
    assert code == 0
    text = capsys.readouterr().out
    assert "P(alpha >= T)" in text and "Wilson" in text
    data = json.loads((out / "robust.json").read_text())
    assert data["samples"] == 4
    assert (out / "alpha_distributions.png").stat().st_size > 1000


@pytest.mark.parametrize(
    ("args", "field"),
    [
        (["--uncertain", "mu=normal(1)"], "--uncertain"),
        (["--uncertain", "mu=normal(1,0.1)", "--confidence", "1.5"], "--confidence"),
        (["--uncertain", "mu=normal(1,0.1)", "--resume"], "--resume"),
        (["--uncertain", "mux=normal(1,0.1)"], "params"),
        (["--uncertain", "mu=normal(1,0.1)", "--grid", "gain=1:2", "mu=1:2:3"], "--grid"),
    ],
)
def test_cli_robust_bad_input_is_one_line(
    args: list[str], field: str, capfd: pytest.CaptureFixture[str]
) -> None:
    code = main(["robust", "paper_planar", "--samples", "2", "--jobs", "1", *args])
    err = capfd.readouterr().err
    assert code == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"pingrasp: error: {field}"), err
