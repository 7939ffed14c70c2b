"""Issue 12, session 5: Algorithm 1 for many (grasp, direction) runs at once.

:func:`pingrasp.stability.incremental.solve_grasps` (and ``IncrementalSolver.solve_many``,
the sweeps) take every run's load steps together. A run's numbers must not depend on the
runs beside it: each result is compared, field by field and bit for bit, with the same
grasp and direction solved alone. The single-run path itself is pinned to the numbers of
the implementation before the batching by
``tests/test_s4pipeline_speed.py::test_algorithm_1_gives_the_numbers_of_before_bit_for_bit``.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest
from canonical import allegro
from test_any_hand import small_hand_urdf
from test_sensitivity import _random_planar
from test_soft_fingers import soft

from pingrasp import Disc, Grasp, Hand, Pose, analyse, make_solver
from pingrasp.design.executors import SerialExecutor
from pingrasp.design.sweep import _analyse_point, evaluate_points, sweep
from pingrasp.exceptions import DegenerateGraspError, InputError
from pingrasp.paper import casestudy as cs
from pingrasp.paper import experiments as ex
from pingrasp.stability import StabilityResult
from pingrasp.stability.incremental import (
    IncrementalOptions,
    IncrementalSolver,
    batch_key,
    solve_grasps,
)


def _planar(d: np.ndarray) -> np.ndarray:
    d6 = np.zeros(6)
    d6[[0, 1, 5]] = d
    return d6 / np.linalg.norm(d6)


#: The six task directions of the paper (Eq. 22) as 6D unit wrenches, and a pure moment.
TASK = np.array([_planar(np.asarray(d, dtype=float)) for d in cs.TASK_DIRECTIONS])
MOMENT = _planar(np.array([0.0, 0.0, 1.0]))
SPATIAL = np.vstack([np.eye(6), -np.eye(6)[:3]])


def _bits(a: object, b: object) -> bool:
    x, y = np.asarray(a), np.asarray(b)
    return x.shape == y.shape and x.dtype == y.dtype and x.tobytes() == y.tobytes()


def assert_same(got: StabilityResult, want: StabilityResult) -> None:
    """Every field of two results, arrays bit for bit."""
    for f in dataclasses.fields(want):
        a, b = getattr(got, f.name), getattr(want, f.name)
        if isinstance(b, np.ndarray):
            assert _bits(a, b), f.name
        else:
            assert a == b, f.name


def alone(grasp: Grasp, directions: np.ndarray, options: IncrementalOptions) -> list:
    """Each direction on a fresh solver of its own (nothing shared at all)."""
    return [IncrementalSolver(grasp, options).solve(d) for d in directions]


def check_together(grasps: list[Grasp], directions: np.ndarray, **options: float) -> list:
    opts = IncrementalOptions.parse(options)
    together = solve_grasps(grasps, directions, opts)
    assert len(together) == len(grasps)
    for grasp, results in zip(grasps, together, strict=True):
        want = alone(grasp, directions, opts)
        assert len(results) == len(want)
        for got, exp in zip(results, want, strict=True):
            assert_same(got, exp)
    return together


# ------------------------------------------------------------ planar: the paper's hand
def test_paper_grasps_of_one_geometry_together_are_each_alone() -> None:
    # gains, fingertip compliance, friction and squeeze differ (one batch_key); the grasps
    # and directions end in every way Algorithm 1 ends here: the weight not held, slips,
    # separations and the search limit
    params = [
        {"kp": 0.3},
        {"kp": 1.0, "mu": 0.5},
        {"kp": 5.0},
        {"kp": 5.0, "compliance": 8.2e-3},
        {"kp": 20.0, "internal_force": 3.0},
        {"kp": 200.0},
    ]
    grasps = [ex.build_paper_grasp(p) for p in params]
    assert len({batch_key(g) for g in grasps}) == 1
    together = check_together(grasps, np.vstack([TASK, MOMENT]), step=0.05, alpha_limit=1.5)
    modes = {r.mode for results in together for r in results}
    assert {"base_load_not_held", "slip", "search_limit"} <= modes, modes


def test_grasps_of_several_geometries_are_grouped() -> None:
    # two contact placements and the weight on and off: four batch keys in one call
    grasps = [
        ex.build_paper_grasp({"kp": kp, "contact_angle": a, "weight": w})
        for a in (0.0, -0.3)
        for w in (True, False)
        for kp in (2.0, 8.0)
    ]
    assert len({batch_key(g) for g in grasps}) == 4
    check_together(grasps, TASK, step=0.1, alpha_limit=3.0)


def test_no_weight_and_fine_steps() -> None:
    grasps = [ex.build_paper_grasp({"kp": kp, "weight": False}) for kp in (3.0, 5.0)]
    check_together(grasps, TASK[:3], step=0.01, alpha_limit=20.0)


def test_torque_limits_end_the_runs_they_should() -> None:
    base = cs.paper_grasp(weight=False)
    limited = [base.replace(effort=np.array([e] + [np.nan] * 5)) for e in (1.45, 1.5, 1.6)]
    together = check_together([base, *limited], TASK, step=0.02)
    assert any(r.mode == "torque_limit" for res in together[1:] for r in res)
    assert all(r.mode != "torque_limit" for r in together[0])


def test_joint_limits_end_some_runs_and_not_the_others(tmp_path: Path) -> None:
    # tests/test_sensitivity.py's scene with its first joint limited to ±0.02 rad: runs of
    # one batch end at the joint limit at different steps while the others go on to slip
    grasp = _random_planar(np.random.default_rng(18), tmp_path, limit_width=0.02)
    assert grasp is not None
    grasps = [grasp, grasp.replace(gains=2.0 * grasp.gains), grasp.replace(gains=4.0 * grasp.gains)]
    dirs = np.array(
        [_planar(np.array(d)) for d in ((1.0, 0, 0), (0, 1.0, 0), (-1.0, -1.0, 0), (0, 0, 1.0))]
    )
    together = check_together(grasps, dirs, step=0.05, alpha_limit=20.0)
    modes = [r.mode for results in together for r in results]
    assert modes.count("joint_limit") >= 4 and modes.count("slip") >= 4, modes


def test_continuous_and_prismatic_joints(tmp_path: Path) -> None:
    # a (cos, sin) joint: Pinocchio's integrate and difference row by row (not q + v)
    path = tmp_path / "small.urdf"
    path.write_text(small_hand_urdf())
    small = Hand.load(path)
    grasp = Grasp.from_contact_points(
        small,
        Disc(0.03),
        Pose(np.array([0.0, 0.17, 0.0]), np.eye(3)),
        {"a_tip": [0.0], "b2": [np.pi]},
        q_start=small.from_tangent([0.2, 0.2, 0.02, -0.2]),
        gains={"default": 2.0, "b_slide": 500.0},
        squeeze=1.0,
        mu=0.8,
    )
    grasps = [grasp, grasp.replace(gains=grasp.gains * 1.5)]
    check_together(grasps, TASK[:4], step=0.02, alpha_limit=2.0)


# ------------------------------------------------------------ spatial: the Allegro hand
@pytest.mark.parametrize("fingers", [3, 4])
def test_allegro_grasps_together_are_each_alone(fingers: int) -> None:
    # 3D: the rotation vector of line 16 and the exact cone of three force components
    grasps = [allegro(fingers), allegro(fingers, kp=6.0), allegro(fingers, kp=1.5)]
    assert len({batch_key(g) for g in grasps}) == 1
    check_together(grasps, SPATIAL, step=0.05, alpha_limit=2.0)


def test_allegro_pyramid_cone_and_soft_pads() -> None:
    pyramid = allegro(3).replace(cone="pyramid")
    check_together([pyramid, pyramid.replace(gains=2.0 * pyramid.gains)], SPATIAL[:4], step=0.05)
    pads = soft(allegro(3))
    check_together([pads, soft(allegro(3), ctau=1.0)], SPATIAL[:4], step=0.05)


# ------------------------------------------------------------ the entry points
def test_solve_many_analyse_and_a_reused_solver_give_the_same_results() -> None:
    grasp = cs.paper_grasp()
    opts = {"step": 0.05}
    # (through make_solver each direction is first normalised again: the reference too)
    want = [make_solver(grasp, "incremental", **opts).solve(d) for d in TASK]
    solver = make_solver(grasp, "incremental", **opts)
    assert solver.batched and not make_solver(grasp).batched
    for got, exp in zip(solver.solve_many(TASK), want, strict=True):
        assert_same(got, exp)
    # the settled base load is kept: a second call and single calls change nothing
    for got, exp in zip(solver.solve_many(TASK[::-1]), want[::-1], strict=True):
        assert_same(got, exp)
    for d, exp in zip(TASK, want, strict=True):
        assert_same(solver.solve(d), exp)
    for got, exp in zip(analyse(grasp, TASK, "incremental", **opts), want, strict=True):
        assert_same(got, exp)


def test_a_degenerate_grasp_is_refused_as_alone(monkeypatch: pytest.MonkeyPatch) -> None:
    good, bad = cs.paper_grasp(), cs.paper_grasp(kp=2.0)
    original = Grasp.check_contact_stiffness

    def check(self: Grasp, what: str) -> None:
        if self is bad:
            raise DegenerateGraspError("stiffness: made up for the test")
        original(self, what)

    monkeypatch.setattr(Grasp, "check_contact_stiffness", check)
    with pytest.raises(DegenerateGraspError, match="made up"):
        solve_grasps([good, bad], TASK, IncrementalOptions.parse({}))
    # a sweep chunk labels that grasp alone, as point by point
    build = {0.0: good, 1.0: bad}
    rows = evaluate_points(
        lambda p: build[p["x"]], [(0, {"x": 0.0}), (1, {"x": 1.0})], TASK, "incremental", {}
    )
    assert [r.mode for r in rows[len(TASK) :]] == ["invalid_grasp"] * len(TASK)
    assert all(r.mode != "invalid_grasp" for r in rows[: len(TASK)])


def test_a_sweep_chunk_together_gives_the_point_by_point_rows() -> None:
    # evaluate_points runs the chunk's grasps together; _analyse_point is one grasp at a time
    build = ex.build_paper_grasp
    points = [(i, {"kp": kp, "contact_angle": a}) for i, (kp, a) in enumerate(
        [(0.3, 0.0), (2.0, 0.0), (6.0, 0.0), (2.0, -0.2), (6.0, -0.2), (1.0, 2.9)]
    )]  # fmt: skip
    options = {"step": 0.1, "alpha_limit": 2.0}
    rows = evaluate_points(build, points, TASK, "incremental", options)
    want = []
    for index, params in points:
        key = tuple(params.items())
        try:
            grasp = build(params)
        except Exception:  # unreachable angle: the same row either way
            continue
        want += _analyse_point(grasp, index, key, TASK, "incremental", [dict(options)])
    got = [r for r in rows if r.mode != "unreachable"]
    assert len(got) == len(want) == 5 * len(TASK)
    assert [dataclasses.astuple(r) for r in got] == [dataclasses.astuple(r) for r in want]


def test_fig4_sweep_rows_do_not_depend_on_the_chunking() -> None:
    from pingrasp.design.designs import Design

    design = Design.from_bounds({"kp": (0.5, 8.0, 4), "contact_angle": (-0.3, 0.2, 3)})
    runs = [
        sweep(ex.build_paper_grasp, design, TASK, "incremental", 0.7, SerialExecutor(),
              chunksize=c, options={"step": 0.1}, progress=False)
        for c in (1, 4, 12)
    ]  # fmt: skip
    first = [dataclasses.astuple(r) for r in runs[0].rows]
    assert {r.mode for r in runs[0].rows} >= {"slip", "base_load_not_held"}
    for res in runs[1:]:
        assert [dataclasses.astuple(r) for r in res.rows] == first


# ------------------------------------------------------------ stacked kinematics
@pytest.mark.parametrize("which", ["paper", "allegro", "continuous"])
def test_stacked_point_jacobians_are_one_call_each(which: str, tmp_path: Path) -> None:
    if which == "continuous":
        path = tmp_path / "small.urdf"
        path.write_text(small_hand_urdf())
        hand = Hand.load(path)
        fingers = [hand.finger("a_tip"), hand.finger("b2")]
        local = np.array([[0.0, 0.0, 0.0], [0.0, 0.074, 0.0]])
        q0 = hand.from_tangent([0.2, 0.2, 0.02, -0.2])
    else:
        grasp = cs.paper_grasp() if which == "paper" else allegro(4)
        hand = grasp.hand
        fingers = [hand.finger(c.finger) for c in grasp.contacts]
        local = np.array([c.local_point for c in grasp.contacts])
        q0 = grasp.q
    rng = np.random.default_rng(5)
    qs = np.array([hand.integrate(q0, 0.05 * rng.normal(size=hand.nv)) for _ in range(25)])
    many = hand.points_jacobians_many(qs, fingers, local)
    for i, q in enumerate(qs):
        one = hand.points_jacobians(q, fingers, local)
        for t in range(3):
            assert _bits(many[t][i], one[t]), (i, t)
    # the hand's cached kinematics are at the last configuration
    assert _bits(hand.points_jacobians(qs[-1], fingers, local).linear, many.linear[-1])


def test_a_chunk_whose_batch_fails_is_analysed_point_by_point(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    # a singular step inside the batch (saddle_solve's DegenerateGraspError) must not end
    # the sweep: the chunk's points are then analysed one by one, with the same rows
    from pingrasp.stability import incremental as inc

    points = [(i, {"kp": kp}) for i, kp in enumerate((1.0, 4.0))]
    want = evaluate_points(ex.build_paper_grasp, points, TASK, "incremental", {"step": 0.1})
    advance = inc._Batch.advance

    def failing(self, st, dw):  # type: ignore[no-untyped-def]
        if len(self.grasps) > 1:
            raise DegenerateGraspError("saddle: made up for the test")
        return advance(self, st, dw)

    monkeypatch.setattr(inc._Batch, "advance", failing)
    got = evaluate_points(ex.build_paper_grasp, points, TASK, "incremental", {"step": 0.1})
    assert [dataclasses.astuple(r) for r in got] == [dataclasses.astuple(r) for r in want]


def test_too_many_steps_are_refused_together_as_alone() -> None:
    opts = IncrementalOptions.parse({"step": 1e-9, "alpha_limit": 1.0})
    grasps = [cs.paper_grasp(), cs.paper_grasp(kp=2.0)]
    with pytest.raises(InputError) as alone_err:
        IncrementalSolver(grasps[0], opts)
    with pytest.raises(InputError) as together_err:
        solve_grasps(grasps, TASK, opts)
    assert str(together_err.value) == str(alone_err.value)
    assert str(alone_err.value).startswith("options.step: a load step of 1e-09 N")
