"""Issue 12, session 4: the per-direction solver does less work for the same answers.

A diverging Newton corrector of a continuation step gives up at once (the step it would
have converged to lies far from its predictor and is rejected anyway), the data every path
of a model shares is built once per model, and the limits are unchanged: the paper hand
at kp = 4 (whose fold directions used to spend most evaluations in diverging correctors)
against the values of the code before these changes (commit ec0de31).
"""

from __future__ import annotations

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


def _first_step(give_up: bool) -> tuple[object, _Path, float]:
    """The long first step of the paper hand's fold direction at kp = 4 (it diverges)."""
    grasp = paper_grasp(kp=4.0, weight=True)
    solver = EquilibriumSolver(grasp)
    prep = solver.prepare()
    assert prep.reference is not None
    d6 = grasp.space.object_basis @ np.asarray(TASK_DIRECTIONS[2])
    path = _Path(prep.model, np.asarray(grasp.base_load, dtype=float), d6, solver.opts)
    start = path.point(prep.reference.state, 0.0)
    path.set_scales(start)
    tau0 = np.zeros(prep.model.size + 1)
    tau0[-1] = 1.0
    tau = path.tangent(start, tau0)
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
        assert res.alpha_max == pytest.approx(alpha, rel=1e-12)
    # the fold directions: fewer evaluations than before (105 and 104 at ec0de31)
    assert results[2].diagnostics["evaluations"] < 105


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
