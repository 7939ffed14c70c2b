"""Six Fig. 4 grasps without the weight that ended in ``solver_error`` (issue 12, session 4).

The full ``pingrasp paper`` run (Fig. 4, panel "no weight": ``build_paper_grasp`` with
``weight=False`` on the 50 x 50 grid of kp and the contact-1 angle α_Xc1) reported six
rows as ``solver_error``, even after the paper's fallback options. The six grasps are
barely stable at rest (small kp): along the path the reduced Hessian stays nearly
singular and the grasp folds (the load passes through a maximum) at a few tenths of a
newton. The default options' lazy path points (corrected to ``path_tol = 1e-4``, often
with one Newton iteration) lie off the path by enough, there, that their stability
margin is not the path's: the continuation either backed up to the same anchor forever
(2000 steps) or could not correct back to the path from such an anchor.

The true answer of all six is ``instability`` at a fold, from an independent solver (here
below): natural-parameter continuation in α with ``scipy.optimize.root`` (MINPACK's
hybrid method) up to where it stops converging, then the Moore-Spence extended system
``r(z, α) = 0, T(z, α) v = 0, c·v = 1`` for the fold point itself, by the same root
finder with its own finite-difference Jacobian (no pingrasp continuation, no pingrasp
Newton). pingrasp now retries a failed continuation with tight path points
(``equilibrium._follow_retrying``) and locates the six folds to 1e-12 of it.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest
from scipy.optimize import root

import pingrasp.stability.equilibrium as equilibrium
from pingrasp.exceptions import SolverError
from pingrasp.model.grasp import Grasp
from pingrasp.paper.experiments import build_paper_grasp, fig4_grid
from pingrasp.stability import max_disturbance
from pingrasp.stability.model import EquilibriumModel, Evaluation, State
from pingrasp.stability.rolling import make_model
from pingrasp.stability.solver import direction_6d

_S = float(np.sqrt(0.5))
#: (kp [N·m/rad], α_Xc1 [rad], direction (Fx, Fy, Mz), fold α [N] of the independent
#: solver, 12 significant digits). The grid values are those of ``fig4_grid(50, 50)``
#: (checked below), the directions three of the six task directions.
CASES = (
    (1.2726530612244897, -0.3061224489795918, (1.0, 0.0, 0.0), 0.229817527594),
    (1.353469387755102, -0.3714285714285714, (1.0, 0.0, 0.0), 0.349601162824),
    (1.353469387755102, -0.3714285714285714, (_S, _S, 0.0), 0.914913083350),
    (1.4746938775510203, -0.436734693877551, (1.0, 0.0, 0.0), 0.622230834478),
    (1.5151020408163265, -0.4693877551020408, (1.0, 0.0, 0.0), 0.720584935574),
    (1.5151020408163265, -0.4693877551020408, (_S, -_S, 0.0), 0.681163601345),
)
#: pingrasp against the independent fold: the solver's location tolerance (``tol`` =
#: 1e-8 relative on alpha_max); measured 1e-12 (the reference carries 12 digits).
REL = 1e-8
#: The stability margin at the located fold, relative to its value at rest: it vanishes
#: like the square root of the distance to the fold in α (1e-12 relative here), and these
#: grasps are barely stable at rest (margins 2e-3 … 1.3e-2; case 2 rises from 2.1e-3 to
#: 0.20 on the way): measured ≤ 1.8e-6, so 1e-5 (test_solver_robustness uses 1e-6 on
#: grasps whose margin at rest is not so small).
MARGIN = 1e-5
#: The independent solver against its stored value: the 12 digits stored (measured 2e-13).
REF_REL = 1e-11


def grasp_of(kp: float, angle: float) -> Grasp:
    """The Fig. 4 no-weight panel's grasp at one grid point (as the paper run builds it)."""
    return build_paper_grasp({"kp": kp, "contact_angle": angle}, weight=False)


def test_the_cases_are_points_of_the_fig4_no_weight_grid() -> None:
    grid = fig4_grid(50, 50)
    for kp, angle, _, _ in CASES:
        assert kp in grid["kp"].tolist()
        assert angle in grid["contact_angle"].tolist()


@pytest.mark.parametrize("case", range(len(CASES)))
def test_default_options_locate_the_fold(case: int, monkeypatch: pytest.MonkeyPatch) -> None:
    # the first try as it was in session 4: without the stagnating-corrector rule of
    # session 5, with which case 5's first try succeeds (tests/test_s5fig4_shared.py
    # checks all six with every default)
    monkeypatch.setattr(equilibrium, "_STAGNANT_AFTER", 10**9)
    kp, angle, direction, fold = CASES[case]
    res = max_disturbance(grasp_of(kp, angle), list(direction), "equilibrium")
    assert res.mode == "instability"
    assert res.diagnostics["instability_kind"] == "fold"
    assert res.alpha_max == pytest.approx(fold, rel=REL)
    # the first try failed and says where and why; the retry with tight path points held
    first = res.diagnostics["retried"]
    assert "alpha = " in first and "step " in first
    # the limit is where the margin is zero (see MARGIN)
    rest_margin = res.diagnostics["stability_margin_at_rest"]
    assert abs(res.diagnostics["stability_margin_at_limit"]) < MARGIN * rest_margin


def test_a_failed_retry_names_alpha_the_step_and_both_tries(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    # path points to newton_tol itself (1e-6) are not tight enough for case 1 (measured):
    # the retry fails too, and the error names both failures (with the session-4
    # corrector: with the stagnating one giving up, session 5, that retry succeeds)
    monkeypatch.setattr(equilibrium, "_RETRY_PATH_TOL", 1.0)
    monkeypatch.setattr(equilibrium, "_STAGNANT_AFTER", 10**9)
    kp, angle, direction, _ = CASES[1]
    with pytest.raises(SolverError) as err:
        max_disturbance(grasp_of(kp, angle), list(direction), "equilibrium")
    msg = str(err.value)
    assert "alpha = 0.349" in msg and "(step " in msg
    assert "again after backing up" in msg  # what failed (no longer 2000 steps of it)
    assert "after a retry with path_tol = 1e-06" in msg and "first try:" in msg


def test_no_retry_when_the_path_points_already_are_that_tight(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    # a retry no tighter than the first try would repeat it: the first failure is raised
    monkeypatch.setattr(equilibrium, "_RETRY_PATH_TOL", 1e4)
    kp, angle, direction, _ = CASES[0]
    with pytest.raises(SolverError) as err:
        max_disturbance(grasp_of(kp, angle), list(direction), "equilibrium")
    msg = str(err.value)
    assert "alpha = 0.2298" in msg and "(step " in msg and "again after backing up" in msg
    assert "after a retry" not in msg


# ------------------------------------------------------- the independent solver
def _solve_at(
    model: EquilibriumModel, state: State, alpha: float, d6: np.ndarray
) -> tuple[State, Evaluation] | None:
    """The equilibrium at load α d6 near ``state`` by MINPACK (None if it fails)."""

    def fun(z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        ev = model.evaluate(model.retract(state, z), alpha * d6)
        return ev.r, ev.T

    sol = root(fun, np.zeros(model.size), jac=True, method="hybr", options={"xtol": 1e-13})
    if not sol.success:
        return None
    new = model.retract(state, sol.x)
    ev = model.evaluate(new, alpha * d6)
    if np.max(np.abs(ev.r)) > 1e-9 or np.max(np.abs(sol.x)) > 0.05:
        return None  # not converged, or a jump to another branch
    return new, ev


def independent_fold(
    kp: float, angle: float, direction: tuple[float, ...]
) -> tuple[float, float, float]:
    """(fold α, smallest singular value of T there, the largest reduced-Hessian margin
    seen along the way divided by the margin at rest)."""
    grasp = grasp_of(kp, angle)
    model = make_model(grasp)
    d6 = direction_6d(grasp, np.array(direction))
    state, alpha, h = model.initial_state(), 0.0, 1e-3
    phi_scale = max(float(np.max(np.abs(model.phi0))), 1.0)
    mu = np.array([c.mu for c in grasp.contacts])
    while h > 1e-11:  # natural-parameter continuation, stable and inside the cones
        out = _solve_at(model, state, alpha + h, d6)
        if out is not None:
            new, ev = out
            phi = model.contact_forces(new)
            cones = (mu * phi[:, -1] - np.abs(phi[:, 0])) / phi_scale
            if model.stability_margin(ev.T) > 0 and cones.min() > 0:
                state, alpha, h = new, alpha + h, 1.5 * h
                continue
        h *= 0.5
    ev = model.evaluate(state, alpha * d6)
    v0 = np.linalg.svd(ev.T)[2][-1]
    n = model.size

    def extended(x: np.ndarray) -> np.ndarray:
        z, al, v = x[:n], x[n], x[n + 1 :]
        e = model.evaluate(model.retract(state, z), al * d6)
        return np.concatenate([e.r, e.T @ v, [v0 @ v - 1.0]])

    x0 = np.concatenate([np.zeros(n), [alpha], v0])
    sol = root(extended, x0, method="hybr", options={"xtol": 1e-14})
    assert np.max(np.abs(extended(sol.x))) < 1e-12
    fold = float(sol.x[n])
    at = model.evaluate(model.retract(state, sol.x[:n]), fold * d6)
    sv = np.linalg.svd(at.T, compute_uv=False)
    # the fold lies just past the last stable point of the natural continuation
    assert alpha < fold < alpha * (1 + 1e-3)
    return fold, float(sv[-1] / sv[0]), alpha


@pytest.mark.parametrize("case", range(len(CASES)))
def test_the_independent_solver_finds_the_stored_folds(case: int) -> None:
    kp, angle, direction, stored = CASES[case]
    fold, singular, _ = independent_fold(kp, angle, direction)
    assert fold == pytest.approx(stored, rel=REF_REL)
    assert singular < 1e-12  # T is singular there: a fold (or a branch point)


def test_the_settling_is_retried_too(monkeypatch: pytest.MonkeyPatch) -> None:
    # the settling under the weight goes through the same retry: a first try that fails
    # (forced here) is retried with tight path points, named in the diagnostics, and the
    # answer is the default one (the settled reference to newton_tol either way)
    grasp = build_paper_grasp({}, weight=True)
    default = max_disturbance(grasp, [1.0, 0.0, 0.0], "equilibrium")
    real = equilibrium._follow
    calls: list[float] = []

    def failing_once(path: Any, start: Any, alpha_end: float | None) -> Any:
        calls.append(path.opts.path_tol)
        if len(calls) == 1:
            raise SolverError("equilibrium: forced failure at alpha = 0 N (step 1)")
        return real(path, start, alpha_end)

    monkeypatch.setattr(equilibrium, "_follow", failing_once)
    res = max_disturbance(grasp, [1.0, 0.0, 0.0], "equilibrium")
    assert calls[:2] == [1e-4, 1e-8]  # the settling, then its retry; then the direction
    assert res.diagnostics["settle_retried"].startswith("equilibrium: forced failure")
    assert "retried" not in res.diagnostics
    assert res.mode == default.mode
    # (the solver's tol; measured 0: the settled end is corrected to newton_tol either way)
    assert res.alpha_max == pytest.approx(default.alpha_max, rel=REL)
