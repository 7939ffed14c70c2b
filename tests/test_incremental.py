"""Tests of the incremental solver (the paper's Algorithm 1)."""

from __future__ import annotations

import numpy as np
import pytest
from canonical import paper
from scipy.spatial.transform import Rotation

from pingrasp.paper.casestudy import TASK_DIRECTIONS
from pingrasp.stability import StabilityResult, analyse, max_disturbance
from pingrasp.stability.energy import work_along_path

D_DOWN_LEFT, D_UP_RIGHT, D_LEFT, D_RIGHT, D_UP_LEFT, D_DOWN_RIGHT = TASK_DIRECTIONS
STEPS = (0.04, 0.02, 0.01)  # [N]


def _displacements(res: StabilityResult) -> np.ndarray:
    """Planar displacement (x, y, θz) of every path point from the first, shape (p, 3)."""
    poses = res.path_pose
    dp = poses[:, :2, 3] - poses[0, :2, 3]
    dth = Rotation.from_matrix(poses[:, :3, :3] @ poses[0, :3, :3].T).as_rotvec()[:, 2]
    return np.column_stack([dp, dth])


@pytest.mark.slow
@pytest.mark.parametrize("weight", [False, True])
def test_state_at_a_fixed_load_converges_at_first_order(weight: bool) -> None:
    """Algorithm 1 is an explicit first-order integrator of dX/dα = Ko(X)⁻¹ d: at a fixed
    load (4 N, a multiple of every step) the successive differences halve with the step
    and the error against the Richardson extrapolation decreases monotonically."""
    grasp = paper(weight=weight)
    load = 4.0
    states = {}
    for h in STEPS:
        res = max_disturbance(
            grasp, D_UP_RIGHT, method="incremental", step=h, alpha_limit=load + 0.5 * h
        )
        assert res.mode == "search_limit"  # the grasp holds more than 4 N
        k = int(np.argmin(np.abs(res.path_alpha - load)))
        assert res.path_alpha[k] == pytest.approx(load, rel=1e-12)
        states[h] = np.concatenate([_displacements(res)[k], res.path_forces[k].ravel()])
    d1 = np.linalg.norm(states[0.04] - states[0.02])
    d2 = np.linalg.norm(states[0.02] - states[0.01])
    # first order: ratio 2 (measured 2.00); [1.8, 2.2] leaves room for O(h²) terms
    assert 1.8 < d1 / d2 < 2.2
    ref = 2 * states[0.01] - states[0.02]
    errors = [np.linalg.norm(states[h] - ref) for h in STEPS]
    assert errors[0] > errors[1] > errors[2]


@pytest.mark.slow
@pytest.mark.parametrize(("weight", "d"), [(False, D_DOWN_LEFT), (True, D_LEFT)])
def test_limit_brackets_shrink_with_the_step(weight: bool, d: np.ndarray) -> None:
    """α_max is the last admissible multiple of the step and the first failing step ends
    the bracket [α_max, α_max + δα]: width = step; brackets from halved steps overlap
    (they enclose the same limit up to the method's O(δα) drift)."""
    grasp = paper(weight=weight)
    brackets = []
    for h in STEPS:
        res = max_disturbance(grasp, d, method="incremental", step=h)
        assert res.mode == "slip"
        lo, hi = res.diagnostics["bracket"]
        assert lo == res.alpha_max
        assert hi - lo == pytest.approx(h, rel=1e-9)
        assert res.alpha_max / h == pytest.approx(round(res.alpha_max / h), abs=1e-6)
        brackets.append((lo, hi))
    assert max(b[0] for b in brackets) <= min(b[1] for b in brackets) + 1e-9


def test_first_steps_agree_with_the_linear_model() -> None:
    """Step 1 is exactly the linear model (Ko at rest); later steps update Kc and drift
    from it by O(α) relative: ≲ 1e-3 after 3 steps of 0.01 N."""
    grasp = paper(weight=False)
    ko = grasp.object_stiffness()
    for d in TASK_DIRECTIONS[:3]:
        res = max_disturbance(grasp, d, method="incremental", step=0.01, alpha_limit=0.035)
        assert res.path_alpha.size == 4
        disp = _displacements(res)
        linear = np.linalg.solve(ko, d)
        np.testing.assert_allclose(disp[1], 0.01 * linear, rtol=1e-10, atol=1e-15)
        for k in (2, 3):
            err = np.linalg.norm(disp[k] - res.path_alpha[k] * linear)
            assert err < 1e-3 * np.linalg.norm(disp[k])
        # and the forces: φ = φ₀ − Kc Gᵀ dX
        kc, g = grasp.contact_stiffness(), grasp.grasp_map()
        phi1 = grasp.preload_vector() - kc @ g.T @ (0.01 * linear)
        np.testing.assert_allclose(res.path_forces[1].ravel(), phi1, atol=1e-12)


@pytest.mark.parametrize("weight", [False, True])
def test_energies(weight: bool) -> None:
    """``energy`` is the midpoint-rule work Σ ᾱ d·δX (equal to the high-order work along
    the same path to O(δα²) ~ 1e-5 relative); ``energy_paper`` is line 16 of Algorithm 1,
    Σ Xoᵀ δW with Xo the pose (position, rotation vector) after each step."""
    grasp = paper(weight=weight)
    res = max_disturbance(grasp, D_DOWN_LEFT, method="incremental", step=0.02)
    disp = _displacements(res)
    mid = np.sum(
        0.5 * (res.path_alpha[1:] + res.path_alpha[:-1]) * (np.diff(disp, axis=0) @ res.direction)
    )
    assert res.energy == pytest.approx(mid, rel=1e-12)
    assert res.energy == pytest.approx(work_along_path(res, grasp), rel=1e-4)
    poses = res.path_pose[1:]
    xo = np.column_stack(
        [poses[:, 0, 3], poses[:, 1, 3], Rotation.from_matrix(poses[:, :3, :3]).as_rotvec()[:, 2]]
    )
    assert res.energy_paper == pytest.approx(float(np.sum(xo @ (0.02 * res.direction))), rel=1e-12)


def test_path_starts_at_the_state_settled_under_the_weight() -> None:
    """With a base load the recorded path and the displacement start from the settled
    state (regression: the path used to start at the unloaded pose)."""
    grasp = paper(weight=True)
    res = max_disturbance(grasp, D_LEFT, method="incremental", step=0.05)
    start = res.path_pose[0]
    assert np.linalg.norm(start[:3, 3] - grasp.pose.position) > 1e-3  # it sagged
    # settling under the weight alone is roughly the linear response Ko⁻¹ W₀ (Kc updated
    # along the way makes it ~6 % larger)
    w0 = grasp.space.object_basis.T @ grasp.base_load
    sag = np.linalg.solve(grasp.object_stiffness(), w0)
    np.testing.assert_allclose(
        start[:2, 3] - grasp.pose.position[:2], sag[:2], rtol=0.1, atol=1e-12
    )
    end = res.pose
    np.testing.assert_allclose(res.displacement[:2], end[:2, 3] - start[:2, 3], atol=1e-15)
    assert res.path_forces.shape == (res.path_alpha.size, 2, 2)
    # the first recorded forces carry the weight: G φ + W₀ ≈ 0 (G at rest: the sag of
    # ~3 mm changes it by ~1 %, hence 0.2 N on 9.81 N)
    g0 = grasp.grasp_map()
    np.testing.assert_allclose(g0 @ res.path_forces[0].ravel(), -w0, atol=0.2)
    assert not np.allclose(res.path_forces[0].ravel(), grasp.preload_vector(), atol=1.0)


def test_incremental_options_are_validated() -> None:
    grasp = paper(weight=False)
    with pytest.raises(Exception, match="step"):
        max_disturbance(grasp, D_LEFT, method="incremental", step=0.0)
    with pytest.raises(Exception, match="tol"):
        max_disturbance(grasp, D_LEFT, method="incremental", tol=1e-3)


@pytest.mark.slow
def test_analyse_settles_the_weight_once_and_changes_no_result():
    # analyse() keeps Algorithm 1's state settled under the weight between directions;
    # every result (path included) must equal a fresh max_disturbance call, bit for bit.
    grasp = paper(weight=True)
    shared = analyse(grasp, TASK_DIRECTIONS, "incremental", step=0.05)
    fresh = [max_disturbance(grasp, d, "incremental", step=0.05) for d in TASK_DIRECTIONS]
    assert [r.to_json(path=True) for r in shared] == [r.to_json(path=True) for r in fresh]
