"""Issue 12, session 4: the per-direction solver does less work for the same answers.

A diverging Newton corrector of a continuation step gives up at once (the step it would
have converged to lies far from its predictor and is rejected anyway), the data every path
of a model shares is built once per model, a cone or joint-limit event is located by
Newton on the equilibrium and the event together (with the event's exact gradient), and
the limits are unchanged or closer to a tight-tolerance run: the paper hand at kp = 4
(whose fold directions used to spend most evaluations in diverging correctors) against
the values of the code before these changes (commit ec0de31).
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from pingrasp.model.torque import torque_margins
from pingrasp.paper.casestudy import TASK_DIRECTIONS, paper_grasp
from pingrasp.stability import analyse
from pingrasp.stability.equilibrium import (
    _MAX_JUMP,
    EquilibriumSolver,
    _Path,
    _path_constants,
)

#: ``analyse`` of the paper hand at kp = 4 with its weight, the six task directions, by the
#: code before session 4 (ec0de31): α_max [N] and mode.
KP4_REFERENCE = [
    (1.527627078019154, "instability"),
    (12.75417081769401, "slip"),
    (1.7741960945887925, "instability"),
    (1.7741960945887947, "instability"),
    (12.75417081769401, "slip"),
    (1.527627078019154, "instability"),
]


def _path_start(kp: float, direction: int) -> tuple[_Path, Any, np.ndarray]:
    """A fresh path of the paper hand with its weight along a task direction: the path,
    its scaled start point and the start tangent."""
    grasp = paper_grasp(kp=kp, weight=True)
    solver = EquilibriumSolver(grasp)
    prep = solver.prepare()
    assert prep.reference is not None
    d6 = grasp.space.object_basis @ np.asarray(TASK_DIRECTIONS[direction])
    path = _Path(prep.model, np.asarray(grasp.base_load, dtype=float), d6, solver.opts)
    start = path.point(prep.reference.state, 0.0)
    path.set_scales(start)
    tau0 = np.zeros(prep.model.size + 1)
    tau0[-1] = 1.0
    return path, start, path.tangent(start, tau0)


def _first_step(give_up: bool) -> tuple[object, _Path, float]:
    """The long first step of the paper hand's fold direction at kp = 4 (it diverges)."""
    path, start, tau = _path_start(4.0, 2)
    guess = tau * path.sigma
    before = path.evaluations
    pt = path.correct(start, tau, 1.0, guess=guess, newton_tol=1e-4, lazy=True, give_up=give_up)
    jump = np.inf
    if pt is not None and pt.y is not None:
        jump = float(np.max(np.abs((pt.y - guess) / path.sigma)))
    return pt, path, jump if pt is not None else float(path.evaluations - before)


def test_a_diverging_corrector_gives_up_at_once() -> None:
    pt, path, evaluations = _first_step(give_up=True)
    assert pt is None
    assert evaluations <= 3
    assert "diverged" in path.last_failure


def test_the_diverging_corrector_would_land_far_from_its_predictor() -> None:
    """Without giving up, the same corrector ends on a point the continuity check rejects
    (farther than _MAX_JUMP arclength steps from its predictor): giving up changes no
    accepted step, it only saves the evaluations."""
    pt, _, jump = _first_step(give_up=False)
    assert pt is None or jump > _MAX_JUMP * 1.0


def test_limits_are_those_of_the_code_before() -> None:
    grasp = paper_grasp(kp=4.0, weight=True)
    results = analyse(grasp, TASK_DIRECTIONS)
    for res, (alpha, mode) in zip(results, KP4_REFERENCE, strict=True):
        assert res.mode == mode
        # folds: the same to round-off; slips are located more precisely now (by Newton on
        # the event, measured 2e-12 relative from before), within a tenth of tol = 1e-8
        assert res.alpha_max == pytest.approx(alpha, rel=1e-12 if mode != "slip" else 1e-9)
    # the fold directions: 104 evaluations at ec0de31 (first steps rejected for turning:
    # the contact forces respond 20x less at the start than later); 27 with the floor of
    # the force scales (_FORCE_FLOOR)
    assert results[2].diagnostics["evaluations"] < 40


def test_path_constants_are_shared_by_the_paths_of_a_model() -> None:
    grasp = paper_grasp(weight=True)
    solver = EquilibriumSolver(grasp)
    model = solver.prepare().model
    zero = np.zeros(6)
    a = _Path(model, zero, zero, solver.opts)
    b = _Path(model, zero, zero, solver.opts)
    assert _path_constants(model) is _path_constants(model)
    assert a.mu is b.mu and a.torque_idx is b.torque_idx
    # the torque events are torque_margins of the servo torques
    state = model.initial_state()
    state = model.retract(state, np.full(model.size, 1e-3))
    events = a.events(state, None)
    tau = -model.kq * model.joint_deflection(state)
    torque = torque_margins(tau, a.torque_limits, a.torque_idx)
    start = model.n + 1 + a.limited.size
    np.testing.assert_array_equal(events[start : start + torque.size], torque)


# ------------------------------------------- the direct location of state-only events
def test_event_gradients_match_finite_differences() -> None:
    """The exact gradients of the cone, joint-limit and torque-limit events (the direct
    location's Newton row) against central differences of the events along every
    increment."""
    grasp = paper_grasp(weight=False)
    solver = EquilibriumSolver(grasp)
    model = solver.prepare().model
    zero = np.zeros(6)
    path = _Path(model, zero, zero, solver.opts)
    rng = np.random.default_rng(1)
    state = model.retract(model.initial_state(), 1e-2 * rng.standard_normal(model.size))
    h = 1e-7
    checked = 0
    n_state = path.limited.size + path.torque_idx.size  # joint limits, then torque limits
    assert path.torque_idx.size  # (the paper hand's servos have effort limits)
    for idx in [*range(model.n), *range(model.n + 1, model.n + 1 + n_state)]:
        grad = path.event_gradient(idx, state)
        assert grad is not None
        fd = np.empty(model.size)
        for j in range(model.size):
            dz = np.zeros(model.size)
            dz[j] = h
            up = path.state_events(model.retract(state, dz))[idx]
            down = path.state_events(model.retract(state, -dz))[idx]
            fd[j] = (up - down) / (2 * h)
        np.testing.assert_allclose(grad, fd, rtol=1e-6, atol=1e-6 * np.abs(fd).max())
        checked += 1
    assert checked == model.n + n_state
    # no exact gradient: the stability event (it needs the tangent matrix)
    assert path.event_gradient(model.n, state) is None


@pytest.mark.parametrize("weight", [True, False], ids=["weight", "no-weight"])
def test_slip_limits_are_those_of_a_tight_run(weight: bool) -> None:
    """The direct location (Newton on the equilibrium and the event together) puts a slip
    at the tight-tolerance limit: measured 8e-15 (weight) and 2e-14 (no weight) relative,
    where the search along the arclength (before session 4) was off by 1e-10 and 3e-10,
    within its tolerance tol = 1e-8."""
    grasp = paper_grasp(weight=weight)
    default = analyse(grasp, TASK_DIRECTIONS)
    tight = analyse(grasp, TASK_DIRECTIONS, tol=1e-12, newton_tol=1e-10)
    for a, b in zip(default, tight, strict=True):
        assert a.mode == b.mode
        if a.mode == "slip":
            assert a.alpha_max == pytest.approx(b.alpha_max, rel=1e-12)


# ------------------------------------------------ the early stop of lazy path points
def test_quadratic_estimate_stops_a_path_corrector_one_evaluation_early() -> None:
    """A lazy path point stops when Newton's quadratic convergence predicts an error below
    the tolerance after the step just taken: one evaluation less for (nearly) the same
    point, well inside path_tol of the fully converged one."""
    out = {}
    for estimate in (False, True):
        path, start, tau = _path_start(5.0, 1)
        before = path.evaluations
        pt = path.correct(start, tau, 0.5, newton_tol=1e-4, lazy=True, estimate=estimate)
        assert pt is not None and pt.y is not None
        out[estimate] = (path.evaluations - before, pt.y / path.sigma)
    (n_full, y_full), (n_early, y_early) = out[False], out[True]
    assert n_early == n_full - 1
    assert float(np.max(np.abs(y_early - y_full))) < 1e-5  # scaled; path_tol is 1e-4
