"""Tests of pingrasp.design.sweep: sweeps on any executor, labelled failures, the sets S_dk."""

from __future__ import annotations

import functools
import json
import math
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import pingrasp.design.sweep as selection
from pingrasp import max_disturbance
from pingrasp.design.designs import Design
from pingrasp.design.executors import SerialExecutor
from pingrasp.design.parameters import Parameterisation
from pingrasp.design.sweep import SweepInterrupted, sweep
from pingrasp.design.task import Task
from pingrasp.exceptions import InputError, SolverError, UnknownNameError
from pingrasp.io.sweep_store import read_rows, write_rows
from pingrasp.paper import build_paper_grasp
from pingrasp.paper import casestudy as cs

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"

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


@pytest.mark.slow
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
    # docs/model.md reference values, kp = 5, no weight: 8.269 N and 8.971 N, both slip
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
    real = selection.make_solver

    class Failing:
        def prepare(self) -> None:
            pass

        def solve(self, d: Any) -> Any:
            raise SolverError("equilibrium: continuation failed (test)")

    def flaky(grasp: Any, method: str, **opts: Any) -> Any:
        if "alpha_limit" not in opts:
            return Failing()
        return real(grasp, method, **opts)

    monkeypatch.setattr(selection, "make_solver", flaky)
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
    direct = max_disturbance(cs.paper_grasp(weight=False), DIRS[0], "linear", alpha_limit=50.0)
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


# ---------------------------------------------------------------------- designs
def test_designs_are_reproducible_and_within_bounds() -> None:
    bounds = {"gain": (0.5, 20.0), "squeeze": (1.0, 10.0)}
    for kind in ("sobol", "halton", "random"):
        a = Design.from_bounds(bounds, kind, 16, seed=3)
        b = Design.from_bounds(bounds, kind, 16, seed=3)
        c = Design.from_bounds(bounds, kind, 16, seed=4)
        np.testing.assert_array_equal(a.values(), b.values())  # same seed: same points
        assert not np.array_equal(a.values(), c.values())
        v = a.values()
        assert v.shape == (16, 2) and a.shape == (16,)
        assert np.all(v >= [0.5, 1.0]) and np.all(v <= [20.0, 10.0])
        assert a.fingerprint() == b.fingerprint() != c.fingerprint()
    g = Design.from_bounds({"gain": (1.0, 3.0, 3), "squeeze": (2.0, 4.0, 2)})
    assert g.shape == (3, 2)
    assert [tuple(p.values()) for p in g.points] == [
        (1.0, 2.0),
        (1.0, 4.0),
        (2.0, 2.0),
        (2.0, 4.0),
        (3.0, 2.0),
        (3.0, 4.0),
    ]
    with pytest.raises(UnknownNameError, match="design"):
        Design.from_bounds(bounds, "latin", 4)
    with pytest.raises(InputError, match="samples"):
        Design.from_bounds(bounds, "sobol")
    with pytest.raises(InputError, match=r"bounds\.gain"):
        Design.from_bounds({"gain": (2.0, 1.0, 3)})


# ---------------------------------------------------------------------- parameterised sweeps
PAR = Parameterisation(cs.paper_grasp(weight=False), ["gain", "contact.finger1_tip.angle"])
PAR_GRID = {"gain": [0.5, 5.0], "contact.finger1_tip.angle": [0.0, 0.5]}


def test_parameterised_sweep_equals_the_paper_builder(serial: selection.SweepResult) -> None:
    res = sweep(PAR, PAR_GRID, DIRS, "equilibrium", 0.7, SerialExecutor(), progress=False)
    np.testing.assert_array_equal(res.modes(), serial.modes())
    # the same grasps (identical q and forces, see test_parameters): identical answers
    np.testing.assert_array_equal(res.alpha(), serial.alpha())
    assert res.names == ("gain", "contact.finger1_tip.angle")


def test_task_gives_directions_and_base_load() -> None:
    task = Task.paper(mass=0.5)
    par = Parameterisation(cs.paper_grasp(weight=False), ["gain"])
    res = sweep(par, {"gain": [5.0]}, task, "equilibrium", 0.7, SerialExecutor(), progress=False)
    assert res.n_directions == 6
    np.testing.assert_array_equal(res.directions, task.unique_directions())
    grasp = cs.paper_grasp(weight=False).replace(base_load=[0, -0.5 * 9.81, 0, 0, 0, 0])
    for row, d in zip(res.rows, task.unique_directions(), strict=True):
        direct = max_disturbance(grasp, d)
        # the same computation with the task's weight as base load (round-off)
        assert row.alpha_max == pytest.approx(direct.alpha_max, abs=1e-12)


# ---------------------------------------------------------------------- files, resume
class _StopAt:
    """A build function that raises KeyboardInterrupt (a Ctrl-C) at one point."""

    def __init__(self, stop: float) -> None:
        self.stop = stop

    def __call__(self, params: dict[str, Any]) -> Any:
        if params["gain"] == self.stop:
            raise KeyboardInterrupt
        return PAR_GAIN(params)


GAINS = {"gain": [2.0, 3.0, 4.0, 5.0, 6.0]}
PAR_GAIN = Parameterisation(cs.paper_grasp(weight=True), ["gain"])


def test_rows_file_round_trip_is_exact(tmp_path: Path, serial: selection.SweepResult) -> None:
    path = write_rows(tmp_path / "rows.csv", serial.names, serial.rows)
    back = read_rows(path)
    assert [r.to_dict() for r in back] == serial.table()  # NaN compared as None


def test_interrupt_keeps_rows_and_resume_completes(tmp_path: Path) -> None:
    out = tmp_path / "sweep"
    with pytest.raises(SweepInterrupted) as info:
        sweep(
            _StopAt(5.0),
            GAINS,
            DIRS,
            "equilibrium",
            0.7,
            SerialExecutor(),
            1,
            progress=False,
            out=out,
        )
    exc = info.value
    assert isinstance(exc, KeyboardInterrupt)
    assert exc.rows_kept == 3 * len(DIRS) and exc.rows_total == 5 * len(DIRS)
    assert len(read_rows(out / "rows.csv")) == exc.rows_kept  # flushed as chunks completed
    assert json.loads((out / "sweep.json").read_text())["status"] == "interrupted"
    # a different sweep in the same folder is refused, naming what differs
    with pytest.raises(InputError, match="method"):
        sweep(
            PAR_GAIN,
            GAINS,
            DIRS,
            "linear",
            0.7,
            SerialExecutor(),
            progress=False,
            out=out,
            resume=True,
        )
    with pytest.raises(InputError, match="already holds"):
        sweep(PAR_GAIN, GAINS, DIRS, "equilibrium", 0.7, SerialExecutor(), progress=False, out=out)
    _CALLS.clear()
    resumed = sweep(
        _Counting(),
        GAINS,
        DIRS,
        "equilibrium",
        0.7,
        SerialExecutor(),
        2,
        progress=False,
        out=out,
        resume=True,
    )
    assert sorted(_CALLS) == [5.0, 6.0]  # only the points not in the file
    fresh = sweep(PAR_GAIN, GAINS, DIRS, "equilibrium", 0.7, SerialExecutor(), progress=False)
    assert resumed.table() == fresh.table()
    assert [r.to_dict() for r in read_rows(out / "rows.csv")] == fresh.table()
    bundle = np.load(out / "results.npz")
    np.testing.assert_array_equal(bundle["alpha"], fresh.alpha())
    assert bundle["mode"].tolist() == fresh.modes().tolist()
    data = json.loads((out / "results.json").read_text())
    assert data["rows"] == fresh.table() and data["complete"]


_CALLS: list[float] = []  # module-level: the sweep runs an unpickled copy of the build


class _Counting:
    def __call__(self, params: dict[str, Any]) -> Any:
        _CALLS.append(params["gain"])
        return PAR_GAIN(params)


def test_figures_for_grid_and_sample(tmp_path: Path, serial: selection.SweepResult) -> None:
    pytest.importorskip("matplotlib")
    from pingrasp.viz.selection_plots import save_figures

    for name, res in (
        ("grid", serial),
        (
            "sobol",
            sweep(
                PAR,
                Design.from_bounds(
                    {"gain": (0.5, 8.0), "contact.finger1_tip.angle": (-0.3, 0.5)}, "sobol", 8
                ),
                DIRS,
                "linear",
                0.7,
                SerialExecutor(),
                progress=False,
            ),
        ),
    ):
        paths = save_figures(res, tmp_path / name)
        assert [p.name for p in paths] == ["admissible.png", "worst_alpha.png"]
        assert all(p.stat().st_size > 10_000 for p in paths)


# ---------------------------------------------------------------------- CLI
def test_cli_sweep_writes_the_table_and_resumes(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from pingrasp.cli import main

    out = tmp_path / "cli"
    argv = [
        "sweep",
        "paper_planar",
        "--param",
        "gain=3:6:2",
        "--param",
        "contact.finger1_tip.angle=-0.2:0:2",
        "--out",
        str(out),
        "--jobs",
        "1",
        "--no-progress",
        "--task",
        str(EXAMPLES / "paper_task.toml"),
    ]
    assert main(argv) == 0
    text = capsys.readouterr().out
    assert "swept 4 points x 6 directions" in text and "S* " in text
    rows = read_rows(out / "rows.csv")
    assert len(rows) == 24 and {r.mode for r in rows} <= {
        "slip",
        "instability",
        "base_load_not_held",
    }
    assert (out / "admissible.png").is_file()
    assert main([*argv, "--resume"]) == 0  # nothing left to do
    assert main(argv) == 2  # the folder holds a sweep
    assert "already holds a sweep" in capsys.readouterr().err
    assert (
        main(
            [
                "sweep",
                "paper_planar",
                "--param",
                "gian=1:2:2",
                "--out",
                str(tmp_path / "x"),
                "--jobs",
                "1",
            ]
        )
        == 2
    )
    assert "did you mean 'gain'" in capsys.readouterr().err
    assert (
        main(
            [
                "sweep",
                "paper_planar",
                "--param",
                "gain=1:2",
                "--out",
                str(tmp_path / "y"),
                "--jobs",
                "1",
            ]
        )
        == 2
    )
    assert "a grid needs LO:HI:N" in capsys.readouterr().err


def test_unpicklable_build_runs_serially_only() -> None:
    def build(params: dict[str, Any]) -> Any:  # a closure: cannot be pickled
        return PAR_GAIN(params)

    res = sweep(build, {"gain": [5.0]}, DIRS, "linear", 0.7, SerialExecutor(), progress=False)
    assert [r.mode for r in res.rows] == [
        r.mode
        for r in sweep(
            PAR_GAIN, {"gain": [5.0]}, DIRS, "linear", 0.7, SerialExecutor(), progress=False
        ).rows
    ]
    with ProcessPoolExecutor(1) as pool, pytest.raises(InputError, match="picklable"):
        sweep(build, {"gain": [5.0]}, DIRS, "linear", 0.7, pool, progress=False)
