"""Quality metrics everywhere a user looks: sweep columns, optimiser objectives, maps, viewer.

The columns of ``pingrasp sweep --metric`` and ``sweep(..., metrics=...)`` are checked
against :func:`pingrasp.quality.evaluate` called directly on the same grasp (built by the
same :class:`~pingrasp.design.parameters.Parameterisation`): the same computation, so they
agree to 1e-12 (the CSV stores floats by their exact ``repr``; 1e-12 leaves room for a
different BLAS summation order, none is expected).
"""

from __future__ import annotations

import csv
import math
import shutil
from pathlib import Path

import numpy as np
import pytest

from pingrasp import quality
from pingrasp.cli import main
from pingrasp.design.executors import SerialExecutor
from pingrasp.design.optimise import METRIC_OBJECTIVES, optimise
from pingrasp.design.parameters import Parameterisation
from pingrasp.design.sweep import sweep
from pingrasp.exceptions import UnknownNameError
from pingrasp.io.grasp_reader import load_grasp_file
from pingrasp.io.sweep_store import read_rows
from pingrasp.paper import casestudy as cs

#: Agreement of a stored column with a direct quality.evaluate (module docstring).
TOL = 1e-12
NAMES = ["gain", "contact.finger1_tip.angle"]
#: The paper grasp (kp 3..6 holds at kp >= 4.5; angle -0.2..0 reachable): 2 x 2 points.
ARGV = [
    "sweep",
    "paper_planar",
    "--param",
    "gain=3:6:2",
    "--param",
    "contact.finger1_tip.angle=-0.2:0:2",
    "--jobs",
    "1",
    "--no-progress",
    "--metric",
    "epsilon_l1",
    "sigma_min_G",
]


def _csv(path: Path) -> list[dict[str, str]]:
    with path.open(newline="", encoding="utf-8") as fh:
        return list(csv.DictReader(fh))


def test_cli_sweep_metric_columns_are_quality_evaluate(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "s"
    assert main([*ARGV, "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "epsilon_l1:" in text and "quality_maps.png" in text
    assert (out / "quality_maps.png").stat().st_size > 10_000
    table = _csv(out / "rows.csv")
    assert len(table) == 4 * 6
    assert list(table[0])[-2:] == ["epsilon_l1", "sigma_min_G"]
    build = Parameterisation(load_grasp_file("paper_planar").grasp, NAMES)
    npz = np.load(out / "results.npz")
    eps_map = npz["metric_epsilon_l1"].ravel()
    for row in table:
        params = {n: float(row[n]) for n in NAMES}
        report = quality.evaluate(build(params), ["epsilon_l1", "sigma_min_G"])
        for name in ("epsilon_l1", "sigma_min_G"):
            assert abs(float(row[name]) - report[name]) <= TOL
        assert abs(eps_map[int(row["point"])] - report.epsilon_l1) <= TOL
    # ε varies with the contact angle on this grid (a column that cannot be constant)
    assert len({row["epsilon_l1"] for row in table}) == 2


def test_python_sweep_metrics_worst_alpha_and_min_energy_only_when_asked() -> None:
    build = Parameterisation(cs.paper_grasp(kp=5.0, weight=False), ["gain"])
    dirs = cs.TASK_DIRECTIONS[[0, 2]]
    res = sweep(
        build,
        {"gain": [0.5, 5.0]},
        dirs,
        "equilibrium",
        0.7,
        SerialExecutor(),
        progress=False,
        metrics=["worst_alpha", "epsilon_linf", "force_closure"],
    )
    assert res.metrics == ("force_closure", "epsilon_linf", "worst_alpha")  # METRICS order
    np.testing.assert_array_equal(res.metric("worst_alpha"), res.worst())  # the rows' own
    assert "min_energy" not in res.rows[0].to_dict()
    for p, gain in enumerate([0.5, 5.0]):
        report = quality.evaluate(build({"gain": gain}), ["epsilon_linf", "force_closure"])
        cells = dict(res.rows[p * len(dirs)].metrics)
        assert cells["force_closure"] is report.force_closure is True
        assert abs(res.metric("epsilon_linf")[p] - report.epsilon_linf) <= TOL
    # ΔEmin only when named: the sweep's method, the same value as quality.evaluate
    named = sweep(
        build,
        {"gain": [5.0]},
        dirs[:1],
        "linear",
        executor=SerialExecutor(),
        progress=False,
        metrics=["min_energy"],
    )
    direct = quality.evaluate(build({"gain": 5.0}), ["min_energy"], method="linear")
    assert direct.min_energy is not None and direct.min_energy > 0
    assert abs(named.metric("min_energy")[0] - direct.min_energy) <= TOL
    with pytest.raises(UnknownNameError, match="metric 'epsilon' not found"):
        sweep(build, {"gain": [5.0]}, dirs, "linear", progress=False, metrics=["epsilon"])


def test_unreachable_point_has_empty_metric_cells(tmp_path: Path) -> None:
    build = Parameterisation(cs.paper_grasp(kp=5.0, weight=False), ["contact.finger1_tip.angle"])
    res = sweep(
        build,
        {"contact.finger1_tip.angle": [0.0, 0.5]},  # 0.5 rad is out of finger 1's reach
        cs.TASK_DIRECTIONS[[0]],
        "linear",
        executor=SerialExecutor(),
        progress=False,
        out=tmp_path / "u",
        metrics=["epsilon_l1"],
    )
    assert res.rows[1].mode == "unreachable"
    assert math.isfinite(res.metric("epsilon_l1")[0])
    assert math.isnan(res.metric("epsilon_l1")[1])
    back = read_rows(tmp_path / "u" / "rows.csv")
    assert back[1].metrics == (("epsilon_l1", None),)
    assert [r.to_dict() for r in back] == res.table()  # (as dicts: NaN is None)


def test_resume_keeps_the_metric_columns(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    fresh, cut = tmp_path / "fresh", tmp_path / "cut"
    assert main([*ARGV, "--out", str(fresh)]) == 0
    shutil.copytree(fresh, cut)
    # an interrupted sweep: only the first point's 6 rows (and the header) are kept
    lines = (cut / "rows.csv").read_text(encoding="utf-8").splitlines(keepends=True)
    (cut / "rows.csv").write_text("".join(lines[:7]), encoding="utf-8")
    for name in ("results.npz", "results.json"):
        (cut / name).unlink()
    assert main([*ARGV, "--out", str(cut), "--resume"]) == 0
    assert "swept 4 points" in capsys.readouterr().out
    assert (cut / "rows.csv").read_text() == (fresh / "rows.csv").read_text()
    assert [r.metrics for r in read_rows(cut / "rows.csv")] == [
        r.metrics for r in read_rows(fresh / "rows.csv")
    ]
    # other metrics: a different sweep, refused by name
    other = [*ARGV[:-2], "epsilon_l1", "--out", str(cut), "--resume"]
    assert main(other) == 2
    assert "differs in: quality" in capsys.readouterr().err


def test_bad_metric_name_is_one_line(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main([*ARGV, "epsilon", "--out", str(tmp_path / "bad")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--metric" in err[0] and "metric 'epsilon' not found" in err[0]
    assert all(name in err[0] for name in quality.METRICS)
    assert not (tmp_path / "bad").exists()  # checked before any work
    assert main([*ARGV, "--edges", "2", "--out", str(tmp_path / "e")]) == 2
    assert "--edges" in capsys.readouterr().err


def test_optimiser_maximises_a_metric_on_a_tiny_budget() -> None:
    build = Parameterisation(cs.paper_grasp(kp=5.0, weight=True), ["contact.finger1_tip.angle"])
    lo, hi = -0.4, -0.05
    res = optimise(
        build,
        {"contact.finger1_tip.angle": (lo, hi)},
        cs.TASK_DIRECTIONS,
        "epsilon_l1",
        samples=4,
        starts=1,
        maxfev=10,
        include_base=False,
        executor=SerialExecutor(),
        progress=False,
    )
    start = quality.evaluate(build({"contact.finger1_tip.angle": lo}), ["epsilon_l1"])
    direct = quality.evaluate(res.grasp, ["epsilon_l1"]).epsilon_l1
    assert direct is not None and start.epsilon_l1 is not None
    assert abs(res.value - direct) <= TOL  # the reported value is the optimum's ε
    assert res.value >= res.design_best.value  # the local search never loses
    assert res.value > start.epsilon_l1 + 1e-3  # better than the bound's grasp
    assert math.isfinite(res.worst_alpha) and len(res.results) == len(cs.TASK_DIRECTIONS)
    assert "epsilon_l1" in METRIC_OBJECTIVES and "force_closure" not in METRIC_OBJECTIVES


def test_cli_optimise_metric_objective(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    argv = [
        "optimise",
        "paper_planar",
        "--param",
        "contact.finger1_tip.angle=-0.4:-0.05",
        "--samples",
        "3",
        "--starts",
        "1",
        "--maxfev",
        "6",
        "--jobs",
        "1",
        "--no-progress",
    ]
    assert main([*argv, "--objective", "sigma_min_G"]) == 0
    assert "optimum (sigma_min_G, equilibrium)" in capsys.readouterr().out
    assert main([*argv, "--objective", "sigma_min"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--objective" in err[0] and "did you mean 'sigma_min_G'" in err[0]


def test_view_epsilon_draws_the_direction(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    pytest.importorskip("meshcat")
    plain, eps = tmp_path / "plain.html", tmp_path / "eps.html"
    assert main(["view", "paper_planar", "--html", str(plain), "--direction", "1", "0", "0"]) == 0
    argv = ["view", "paper_planar", "--html", str(eps), "--direction", "1", "0", "0", "--epsilon"]
    assert main(argv) == 0
    out = capsys.readouterr().out
    eps_value = quality.evaluate(load_grasp_file("paper_planar").grasp, ["epsilon_l1"])
    assert f"Ferrari–Canny ε (L1): {eps_value.epsilon_l1:.6g}" in out
    assert eps.stat().st_size > plain.stat().st_size  # the arrows are in the page
