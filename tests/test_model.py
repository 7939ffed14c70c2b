"""Tests of pingrasp.stability.model: residual, exact tangent, stability at rest, energy."""

from __future__ import annotations

import numpy as np
import pytest
from canonical import allegro, paper, paper_in_3d
from scipy.optimize import brentq

from pingrasp.model.grasp import Grasp
from pingrasp.stability.model import EquilibriumModel, State

# Central differences with h = 1e-6 on residuals of size ≲ 10 (forces ≲ 5 N, gains ≲ 5):
# truncation ~ h² |r'''| ≲ 1e-11 and round-off ~ 1e-16 |r| / h ~ 1e-9; measured errors are
# ~3e-10 of max|T| ≈ 3-5, so 1e-7 relative has a 100x margin and still catches any wrong
# term (the smallest geometric terms are ~1e-2 of max|T|).
FD_STEP = 1e-6
FD_REL = 1e-7


def _grasps() -> dict[str, Grasp]:
    return {
        "planar": paper(weight=False),
        "planar-Cs": paper(weight=False, compliance=0.002),
        "allegro3": allegro(3),
        "allegro4-Cs": allegro(4, compliance=0.001),
    }


def _random_state(model: EquilibriumModel, rng: np.random.Generator) -> State:
    """A state near rest: object moved ~2 mm / mrad, joints ~0.02 rad, forces ~0.3 N."""
    dz = np.concatenate(
        [
            rng.normal(size=model.mo) * 2e-3,
            rng.normal(size=model.nv) * 2e-2,
            rng.normal(size=model.n * model.m) * 0.3,
        ]
    )
    return model.retract(model.initial_state(), dz)


def _fd_tangent(model: EquilibriumModel, state: State, wrench: np.ndarray) -> np.ndarray:
    fd = np.zeros((model.size, model.size))
    for j in range(model.size):
        e = np.zeros(model.size)
        e[j] = FD_STEP
        r_plus = model.evaluate(model.retract(state, e), wrench).r
        r_minus = model.evaluate(model.retract(state, -e), wrench).r
        fd[:, j] = (r_plus - r_minus) / (2 * FD_STEP)
    return fd


@pytest.mark.parametrize("name", ["planar", "planar-Cs", "allegro3", "allegro4-Cs"])
def test_tangent_matches_central_differences(name: str) -> None:
    grasp = _grasps()[name]
    model = EquilibriumModel(grasp)
    rng = np.random.default_rng(sorted(_grasps()).index(name))
    basis = grasp.space.object_basis
    for _ in range(2):
        state = _random_state(model, rng)
        wrench = basis @ (basis.T @ rng.normal(size=6))  # non-zero, in the analysed motions
        ev = model.evaluate(state, wrench)
        fd = _fd_tangent(model, state, wrench)
        scale = float(np.max(np.abs(ev.T)))
        assert np.max(np.abs(fd - ev.T)) <= FD_REL * scale
        # the check is not vacuous: the force-dependent (geometric) joint terms are present
        sq = model.slices[1]
        assert np.max(np.abs(ev.T[sq, sq] - np.diag(model.kq))) > 1e-3


def test_tangent_of_embedded_planar_grasp_on_its_active_components() -> None:
    """Planar hand in 3D with the object held in the plane: the out-of-plane tangential
    forces are statically indeterminate and kept at their preload (identity rows); the
    rest of the tangent is the exact derivative."""
    grasp = paper_in_3d()
    model = EquilibriumModel(grasp)
    assert int(np.sum(model.inactive)) == 2  # the t2 (= z) component at each contact
    rng = np.random.default_rng(3)
    state = _random_state(model, rng)
    wrench = np.array([0.3, -0.7, 0.0, 0.0, 0.0, 0.05])
    ev = model.evaluate(state, wrench)
    active = np.setdiff1d(np.arange(model.size), model.inactive_idx)
    fd = _fd_tangent(model, state, wrench)
    sub = np.ix_(active, active)
    assert np.max(np.abs(fd[sub] - ev.T[sub])) <= FD_REL * float(np.max(np.abs(ev.T)))
    idx = model.inactive_idx
    np.testing.assert_array_equal(ev.T[np.ix_(idx, idx)], np.eye(idx.size))
    np.testing.assert_array_equal(ev.r[idx], 0.0)


@pytest.mark.parametrize("name", ["planar", "planar-Cs", "allegro3", "allegro4-Cs"])
def test_rest_state_is_an_equilibrium_with_a_symmetric_tangent(name: str) -> None:
    """q_ref is chosen so that the grasp holds φ₀ at rest; the tangent is the Hessian of
    the Lagrangian there, hence symmetric (round-off: entries ≲ 5, so 1e-12)."""
    model = EquilibriumModel(_grasps()[name])
    ev = model.evaluate(model.initial_state(), np.zeros(6))
    assert np.max(np.abs(ev.r)) < 1e-12
    assert np.max(np.abs(ev.T - ev.T.T)) < 1e-12


def test_critical_gain_of_the_paper_grasp() -> None:
    """docs/model.md: below kp ≈ 0.89 N·m/rad the paper's grasp is unstable with no load."""

    def margin(kp: float) -> float:
        model = EquilibriumModel(paper(kp=kp, weight=False))
        return model.stability_margin(model.evaluate(model.initial_state(), np.zeros(6)).T)

    assert margin(5.0) > 0
    assert margin(0.5) < 0
    kp_crit = brentq(margin, 0.5, 5.0, xtol=1e-6)
    # docs/model.md quotes 2 significant digits (0.89); ours is 0.8904
    assert abs(kp_crit - 0.89) < 0.005


def test_elastic_energy_gradient_is_the_joint_residual() -> None:
    """d/dq of the servo energy is Kq Δq, i.e. r_q without the contact forces (φ = 0)."""
    grasp = allegro(3)
    model = EquilibriumModel(grasp)
    rng = np.random.default_rng(11)
    state = _random_state(model, rng)
    state = State(state.q, state.position, state.rotation, model.phi0.copy())
    grad = np.zeros(model.nv)
    for j in range(model.nv):
        e = np.zeros(model.size)
        e[model.mo + j] = FD_STEP
        grad[j] = (
            model.elastic_energy(model.retract(state, e))
            - model.elastic_energy(model.retract(state, -e))
        ) / (2 * FD_STEP)
    np.testing.assert_allclose(grad, model.kq * model.joint_deflection(state), atol=1e-8)


def test_spring_energy_of_a_compliant_fingertip() -> None:
    """Spring energy measured from the preload: φ₀·Cs Δφ + ½ Δφ·Cs Δφ (exact, closed form)."""
    grasp = paper(weight=False, compliance=0.002)
    model = EquilibriumModel(grasp)
    s0 = model.initial_state()
    dphi = np.array([[0.3, -0.2], [0.1, 0.4]])
    state = State(s0.q, s0.position, s0.rotation, s0.phi + dphi)
    expected = float(np.sum(0.002 * (model.phi0 * dphi + 0.5 * dphi**2)))
    assert model.elastic_energy(state) - model.elastic_energy(s0) == pytest.approx(
        expected, rel=1e-12
    )
