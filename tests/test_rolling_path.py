"""The path integration of 3D rolling (docs/model.md, "Rolling fingertips", session 4).

In 3D the slip of a rolling tip is integrated along the continuation path from an anchor.
When the tip spins about the contact normal relative to the object, the anchored pair of
material points parts tangentially by ``½ h² ω_n (n × v)`` in a step of length h; without
the second-order drift term (``rolling_drift``) the integrated slip then erred by O(h)
over a path (the measured first-order convergence of α_max on the soft-servo Allegro
grasp). These tests check the O(h²) integration against a closed form with spin, and the
default continuation against a fine path.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from canonical import INDEX, allegro, index_tip
from scipy.spatial.transform import Rotation

from pingrasp.io.grasp_reader import load_grasp
from pingrasp.model.grasp import Grasp
from pingrasp.model.objects import Box, Pose
from pingrasp.stability.equilibrium import EquilibriumSolver
from pingrasp.stability.rolling import RollingModel, RollingState, rolling_drift

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def _roll_with_spin(steps: int, spin: float, theta: float = 0.4) -> tuple[np.ndarray, float]:
    """Roll a box face under the fixed Allegro index tip sphere, spinning about the normal.

    Closed form (the tip is fixed): the object turns at a constant world rate
    ``ω = θ̇ (a + spin · n₀)`` (a tangent axis, n₀ the inward normal at the start) about
    the touching point, so ``R(t) = exp(t ω) R₀`` and
    ``o(t) = p + exp(t ω) (o₀ − p − r t ω × n₀)``: the contact point moves on the face
    along ``r t R₀ᵀ (ω × n₀)``, and the tip spins on the face at the rate ``spin · θ̇``.
    Returns the slip of the model's anchored rows at the end (exactly 0 for this pure
    rolling) and the largest distance of the model's contact point from the closed form.
    """
    hand, q, _, r, p, n0, axis = index_tip()
    shape = Box(0.05, 0.06, 0.07)
    rot0 = Rotation.align_vectors([n0], [[-1.0, 0.0, 0.0]])[0].as_matrix()
    c_o0 = np.array([0.5 * shape.size_x, 0.0, 0.0])
    o0 = p + r * n0 - rot0 @ c_o0
    grasp = Grasp.from_configuration(
        hand, q, shape, Pose(o0, rot0), [INDEX], preload=[[0, 0, 0]], gains=3.0
    )
    model = RollingModel(grasp)
    state = model.initial_state()
    omega = theta * (axis + spin * n0)  # the rotation vector of the whole motion
    worst = 0.0
    ev = None
    for i in range(1, steps + 1):
        t = i / steps
        turn = Rotation.from_rotvec(t * omega).as_matrix()
        rot = turn @ rot0
        position = p + turn @ (o0 - p - r * t * np.cross(omega, n0))
        c_o = c_o0 + r * t * rot0.T @ np.cross(omega, n0)
        moved = RollingState(state.q, position, rot, state.phi, state.anchor)
        ev = model.evaluate(moved, np.zeros(6))
        state = model.reanchor(moved)
        worst = max(worst, float(np.max(np.abs(state.anchor.object_points[0] - c_o))))
    assert ev is not None
    return ev.r[model.slices[2]][:2], worst


@pytest.mark.parametrize("spin", [0.0, 1.0, -2.0])
def test_rolling_with_spin_is_integrated_to_second_order(spin: float) -> None:
    """A pure rolling with spin about the normal: the contact point follows the closed
    form to round-off and the integrated slip vanishes as O(h²) (4x the steps: more than
    12x smaller; measured 16x: 2.6e-6 m and 1.6e-7 m at 10 and 40 steps for spin = 1).
    Without the drift term the slip with spin fell as O(h) only (9.6e-5 m and 2.4e-5 m;
    without spin the two schemes agree, 1.3e-6 m and 8e-8 m)."""
    slip10, worst = _roll_with_spin(10, spin)
    slip40, _ = _roll_with_spin(40, spin)
    assert worst < 1e-14
    assert np.linalg.norm(slip10) < 1e-5
    assert np.linalg.norm(slip40) < np.linalg.norm(slip10) / 12


def test_drift_is_the_trapezoidal_rule_of_the_parting_rate() -> None:
    """``G = ½ (Δθ_f × u_f − Δθ_o × u_o)``: zero at the anchor, and for a tip spinning by
    ψ about the normal while the contact runs ``v h`` on both bodies, ``−½ ψ h n × v``."""
    zero = np.zeros((1, 3))
    assert not np.any(rolling_drift(zero, np.zeros(3), zero, zero))
    n, v, psi, h = np.array([0.0, 0.0, 1.0]), np.array([1.0, 0.0, 0.0]), 0.3, 1e-3
    u = -(v * h)[None]  # the anchored points, behind the touching point
    g = rolling_drift((psi * n)[None], np.zeros(3), u, u)
    np.testing.assert_allclose(g[0], -0.5 * psi * h * np.cross(n, v), atol=1e-18)


#: The soft-servo grasp whose α_max converged to first order only before the drift term.
SOFT = np.array([0.0, 0.0, 0.0, 1.0, 0.0, 0.0])


@pytest.mark.slow
def test_default_path_equals_a_fine_path_on_the_soft_allegro_grasp() -> None:
    """3-finger Allegro sphere grasp, kp = 1 N·m/rad, moment +Mx, slip: α_max at the
    default steps against max_step = 0.003 (measured 0.1379528 against 0.1379626 N·m,
    7.1e-5 relative; the fine path converges as O(h²): 0.1379628 at 0.001, 0.13796285 at
    3e-4). Tolerance 3e-4: four times the measured error; before the drift term the
    default was 0.138717 (5.5e-3 off)."""
    grasp = allegro(3, kp=1.0)
    default = EquilibriumSolver(grasp).solve(SOFT)
    fine = EquilibriumSolver(grasp, max_step=0.003, max_steps=20000).solve(SOFT)
    assert default.mode == fine.mode == "slip"
    assert default.alpha_max == pytest.approx(fine.alpha_max, rel=3e-4)


@pytest.mark.slow
def test_default_path_equals_a_fine_path_on_the_shipped_allegro_example() -> None:
    """examples/allegro_sphere.toml along ±x, ±y, ±z: the default steps against
    max_step = 0.01 (measured at most 1.5e-5 relative, along −y; max_step 0.01 is itself
    within 3e-9 of 0.001). Tolerance 1e-4."""
    grasp = load_grasp(EXAMPLES / "allegro_sphere.toml")
    default = EquilibriumSolver(grasp)
    fine = EquilibriumSolver(grasp, max_step=0.01)
    for i in range(3):
        for sign in (1.0, -1.0):
            d = np.zeros(6)
            d[i] = sign
            a, b = default.solve(d), fine.solve(d)
            assert a.mode == b.mode == "slip"
            assert a.alpha_max == pytest.approx(b.alpha_max, rel=1e-4)


def test_frames_and_derivatives_at_once_equal_the_separate_functions() -> None:
    """``contact_frames_and_derivatives`` (the 3D geometry of every evaluation, in closed
    form) equals ``contact_frames`` and ``frame_derivatives`` to round-off, also with a
    normal along ±z (the other reference axis)."""
    from pingrasp.model.contact_kinematics import (
        contact_frames,
        contact_frames_and_derivatives,
        frame_derivatives,
    )

    rng = np.random.default_rng(4)
    n = rng.normal(size=(5, 3))
    n /= np.linalg.norm(n, axis=1)[:, None]
    for normals in (n, np.vstack([n, [[0.0, 0.0, -1.0]]])):
        frames, grad = contact_frames_and_derivatives(normals)
        np.testing.assert_allclose(frames, contact_frames(normals), rtol=0, atol=1e-15)
        np.testing.assert_allclose(grad, frame_derivatives(normals), rtol=0, atol=1e-14)
