"""Tests of pingrasp.selection: sweeps on any executor, labelled failures, the sets S_dk."""

from __future__ import annotations

import functools
import math
from concurrent.futures import ProcessPoolExecutor
from typing import Any

import numpy as np
import pytest

import pingrasp.selection as selection
from pingrasp import casestudy as cs
from pingrasp import max_disturbance
from pingrasp.exceptions import InputError, SolverError, UnknownNameError
from pingrasp.paper import build_paper_grasp
from pingrasp.selection import SerialExecutor, sweep

# kp = 0.5 is unstable at rest (critical kp ≈ 0.89), kp = 5 holds; α_Xc1 = 0.5 rad is out
# of finger 1's reach; no weight keeps the solves fast
GRID = {"kp": [0.5, 5.0], "contact_angle": [0.0, 0.5]}
DIRS = cs.TASK_DIRECTIONS[[0, 2]]
BUILD = functools.partial(build_paper_grasp, weight=False)


def _run(executor: Any, chunksize: int | None) -> selection.SweepResult:
    return sweep(
        BUILD, GRID, DIRS, "equilibrium", 0.7, executor, chunksize=chunksize, progress=False
    )


@pytest.fixture(scope="module")
def serial() -> selection.SweepResult:
    return _run(SerialExecutor(), 1)


def test_identical_rows_on_any_executor_and_chunking(serial: selection.SweepResult) -> None:
    with ProcessPoolExecutor(2) as pool:
        pooled = _run(pool, 1)
        pooled_chunks = _run(pool, 3)
    serial_chunks = _run(SerialExecutor(), 4)
    # exact equality: the same deterministic computation, whatever process runs it
    # (compared as dicts, where NaN is None)
    for other in (pooled, pooled_chunks, serial_chunks):
        assert other.table() == serial.table()
    assert serial.shape == (2, 2)
    assert len(serial.rows) == 2 * 2 * len(DIRS)
    assert [(r.point, r.direction_index) for r in serial.rows] == [
        (p, j) for p in range(4) for j in range(len(DIRS))
    ]


def test_unreachable_and_unstable_points_are_labelled(serial: selection.SweepResult) -> None:
    modes = serial.modes()  # (kp, angle, direction)
    alpha = serial.alpha()
    # α_Xc1 = 0.5 rad: IK fails → unreachable, not analysed
    assert np.all(modes[:, 1, :] == "unreachable")
    assert np.all(np.isnan(alpha[:, 1, :]))
    row = next(r for r in serial.rows if r.mode == "unreachable")
    assert "reach" in row.message and not row.analysed
    # kp = 0.5 at α_Xc1 = 0: unstable at rest, α_max = 0, not admissible
    assert np.all(modes[0, 0, :] == "unstable_at_rest")
    np.testing.assert_array_equal(alpha[0, 0, :], 0.0)
    np.testing.assert_array_equal(serial.reachable(), [[True, False], [True, False]])
    np.testing.assert_array_equal(serial.failed_at_rest(), [[True, False], [False, False]])
    np.testing.assert_array_equal(serial.admissible_all(), [[False, False], [True, False]])


def test_rows_equal_the_solver_called_directly(serial: selection.SweepResult) -> None:
    grasp = cs.paper_grasp(kp=5.0, weight=False)
    for j, d in enumerate(DIRS):
        direct = max_disturbance(grasp, d)
        row = next(
            r
            for r in serial.rows
            if r.param_dict == {"kp": 5.0, "contact_angle": 0.0} and r.direction_index == j
        )
        # same computation (the sweep shares the settled state across directions):
        # identical up to round-off
        assert row.alpha_max == pytest.approx(direct.alpha_max, abs=1e-12)
        assert row.energy == pytest.approx(direct.energy, abs=1e-12)
        assert row.mode == direct.mode and row.limiting_contact == direct.limiting_contact
        np.testing.assert_allclose(row.position, direct.position, atol=1e-12)
        np.testing.assert_allclose(row.displacement, direct.displacement, atol=1e-12)
    # MODEL.md reference values, kp = 5, no weight: 8.269 N and 8.971 N, both slip
    np.testing.assert_allclose(serial.alpha()[1, 0], [8.268793, 8.970762], atol=1e-5)


def test_thresholds_and_table(serial: selection.SweepResult) -> None:
    adm = serial.admissible(9.0)  # 8.27 < 9 and 8.97 < 9: nothing admissible
    assert not adm.any()
    adm = serial.admissible(8.5)  # only the horizontal direction at kp = 5
    np.testing.assert_array_equal(adm[1, 0], [False, True])
    table = serial.table()
    assert table[0]["kp"] == 0.5 and table[0]["contact_angle"] == 0.0
    assert {"alpha_max", "mode", "energy", "direction", "limiting_contact"} <= set(table[0])
    unreachable = [t for t in table if t["mode"] == "unreachable"]
    assert unreachable and all(t["alpha_max"] is None for t in unreachable)


def test_fallback_options_retry_a_solver_error(monkeypatch: pytest.MonkeyPatch) -> None:
    real = selection.max_disturbance

    def flaky(grasp: Any, d: Any, method: str, **opts: Any) -> Any:
        if "alpha_limit" not in opts:
            raise SolverError("equilibrium: continuation failed (test)")
        return real(grasp, d, method, **opts)

    monkeypatch.setattr(selection, "max_disturbance", flaky)
    grid = {"kp": [5.0]}
    res = sweep(
        BUILD,
        grid,
        DIRS,
        "linear",
        0.7,
        SerialExecutor(),
        progress=False,
        fallback_options=[{"alpha_limit": 50.0}],
    )
    assert [r.attempt for r in res.rows] == [1, 1]
    direct = real(cs.paper_grasp(weight=False), DIRS[0], "linear", alpha_limit=50.0)
    assert res.rows[0].alpha_max == pytest.approx(direct.alpha_max, abs=1e-12)
    failed = sweep(BUILD, grid, DIRS, "linear", 0.7, SerialExecutor(), progress=False)
    assert [r.mode for r in failed.rows] == ["solver_error"] * 2
    assert "test" in failed.rows[0].message and math.isnan(failed.rows[0].alpha_max)


def test_serial_executor_behaves_like_an_executor() -> None:
    ex = SerialExecutor()
    assert ex.submit(pow, 2, 10).result() == 1024
    fut = ex.submit(int, "not a number")
    with pytest.raises(ValueError):
        fut.result()
    ex.shutdown()
    with pytest.raises(RuntimeError):
        ex.submit(pow, 2, 3)


def test_input_validation() -> None:
    ex = SerialExecutor()
    with pytest.raises(InputError, match="grid"):
        sweep(BUILD, {}, DIRS, executor=ex, progress=False)
    with pytest.raises(InputError, match=r"grid\.kp"):
        sweep(BUILD, {"kp": []}, DIRS, executor=ex, progress=False)
    with pytest.raises(InputError, match="threshold"):
        sweep(BUILD, GRID, DIRS, threshold=-1.0, executor=ex, progress=False)
    with pytest.raises(InputError, match="chunksize"):
        sweep(BUILD, GRID, DIRS, executor=ex, chunksize=0, progress=False)
    with pytest.raises(UnknownNameError, match="method"):
        sweep(BUILD, GRID, DIRS, method="exact", executor=ex, progress=False)
    with pytest.raises(UnknownNameError, match="kq"):  # a typo is an error, not a label
        sweep(BUILD, {"kq": [1.0]}, DIRS, executor=ex, progress=False)
