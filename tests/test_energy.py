"""Tests of pingrasp.stability.energy: the work along a path and Tsuji's ΔEmin."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from canonical import allegro, paper

from pingrasp.exceptions import InputError, SolverError, UnknownNameError
from pingrasp.model.grasp import Grasp
from pingrasp.paper.casestudy import TASK_DIRECTIONS
from pingrasp.stability import max_disturbance
from pingrasp.stability.energy import MinEnergyResult, min_destabilising_energy, work_along_path

D_DOWN_LEFT, D_UP_RIGHT, D_LEFT, D_RIGHT, D_UP_LEFT, D_DOWN_RIGHT = TASK_DIRECTIONS
# A dense path: ~35-300 points; the spline rule's error falls like the 4th power of the
# spacing, measured ≤ 2e-9 relative here, so 1e-6 has a wide margin.
DENSE = {"step": 0.02, "max_step": 0.02}
WORK_REL = 1e-6


@pytest.mark.parametrize("weight", [False, True])
@pytest.mark.parametrize("d", list(TASK_DIRECTIONS[:4]), ids=["dl", "ur", "l", "r"])
def test_work_along_the_path_equals_the_energy(weight: bool, d: np.ndarray) -> None:
    """∫ α d·dX = rise of the total potential (servo + springs − W₀·ΔX) for the exact
    model, with and without the weight (docs/model.md, "Energy")."""
    grasp = paper(weight=weight)
    res = max_disturbance(grasp, d, **DENSE)
    assert res.path_alpha.size > 30
    assert work_along_path(res, grasp) == pytest.approx(res.energy, rel=WORK_REL)


def test_work_equals_energy_through_a_fold_and_with_compliant_tips() -> None:
    """At a fold dX/dα is infinite: the chord-length spline still integrates it."""
    for grasp, d in ((paper(kp=2.0, weight=False), D_DOWN_LEFT), (paper(compliance=0.002), D_LEFT)):
        res = max_disturbance(grasp, d, **DENSE)
        assert work_along_path(res, grasp) == pytest.approx(res.energy, rel=WORK_REL)
    res = max_disturbance(paper(kp=2.0, weight=False), D_DOWN_LEFT)
    assert res.mode == "instability"


def _fixed_tips(grasp: Grasp) -> Grasp:
    """The grasp with its tip spheres kept at fixed contact points (no rolling): these
    tests check the work rule; rolling tips are path-dependent in 3D, and their energy
    balance holds to the discretisation of the path (tests/test_rolling.py)."""
    return grasp.replace(contacts=[dataclasses.replace(c, rolling=False) for c in grasp.contacts])


def test_work_equals_energy_in_3d() -> None:
    """Allegro, a force along −y with the weight along −z (the object turns in 3D)."""
    grasp = _fixed_tips(allegro(3))
    d = np.array([0.0, -1.0, 0.0, 0.0, 0.0, 0.0])
    res = max_disturbance(grasp, d, **DENSE)
    assert np.linalg.norm(res.displacement[3:]) > 1e-3  # a real rotation [rad]
    assert work_along_path(res, grasp) == pytest.approx(res.energy, rel=WORK_REL)


@pytest.mark.parametrize("d", [[0, 0, 0, 1, 0, 0], [0.5, 0, 0, 0, 0.5, 0.5]], ids=["mx", "mixed"])
def test_work_of_a_moment_in_3d_uses_the_angular_velocity(d: list[float]) -> None:
    """A moment does work m·ω with ω = J_l(θ) θ' the world angular velocity, not m·θ'
    (the rotation here is ~0.14 rad about a turning axis: m·θ' is off by 5e-5 to 1e-3).
    With it, work = energy again (the weight has no moment), measured ≤ 5e-9."""
    grasp = _fixed_tips(allegro(3))
    res = max_disturbance(grasp, d, step=0.004, max_step=0.004)
    assert np.linalg.norm(res.displacement[3:]) > 0.1
    assert work_along_path(res, grasp) == pytest.approx(res.energy, rel=WORK_REL)


def test_work_converges_with_the_path_density() -> None:
    """The rule is high order: a 2.5x denser path reduces the error > 30x (4th order
    would be 39x; measured ~100x)."""
    grasp = paper(weight=True)
    errors = []
    for h in (0.05, 0.02):
        res = max_disturbance(grasp, D_UP_RIGHT, step=h, max_step=h)
        errors.append(abs(work_along_path(res, grasp) - res.energy))
    assert errors[1] < errors[0] / 30


def test_work_along_path_needs_a_path() -> None:
    grasp = paper(weight=False)
    with pytest.raises(InputError, match="record_path"):
        work_along_path(max_disturbance(grasp, D_LEFT, method="linear"), grasp)
    with pytest.raises(InputError, match="record_path"):
        work_along_path(max_disturbance(grasp, D_LEFT, record_path=False), grasp)
    res = max_disturbance(grasp, D_LEFT)
    with pytest.raises(InputError, match="direction"):
        work_along_path(res, allegro(3))


# ----------------------------------------------------------------------------- ΔEmin
@pytest.fixture(scope="module")
def planar_min() -> MinEnergyResult:
    return min_destabilising_energy(paper(weight=False))


@pytest.mark.slow
def test_min_energy_over_the_circle_is_below_the_task_directions(
    planar_min: MinEnergyResult,
) -> None:
    grasp = paper(weight=False)
    task = [max_disturbance(grasp, d).energy for d in TASK_DIRECTIONS]
    assert planar_min.energy <= min(task)
    assert planar_min.wrench_space == "force"
    assert planar_min.sample_directions.shape == (36, 3)
    np.testing.assert_allclose(planar_min.sample_directions[:, 2], 0.0)
    # the 10° grid includes the task directions (±1, 0) (not the diagonals)
    for d in TASK_DIRECTIONS[2:4]:
        k = int(np.argmin(np.linalg.norm(planar_min.sample_directions - d, axis=1)))
        assert planar_min.sample_energies[k] == pytest.approx(
            max_disturbance(grasp, d).energy, rel=1e-9
        )


def test_min_energy_is_the_energy_at_its_direction(planar_min: MinEnergyResult) -> None:
    """Re-solving at the returned direction gives the same energy (same solver, same
    direction: round-off only)."""
    grasp = paper(weight=False)
    assert np.linalg.norm(planar_min.direction) == pytest.approx(1.0, rel=1e-15)
    again = max_disturbance(grasp, planar_min.direction)
    assert again.energy == pytest.approx(planar_min.energy, rel=1e-9)
    assert planar_min.result.energy == planar_min.energy
    assert planar_min.mode == planar_min.result.mode == "slip"


@pytest.mark.slow
def test_refinement_improves_on_sampling(planar_min: MinEnergyResult) -> None:
    """The minimum lies between samples (near straight up, where the y stiffness makes
    the energy small); refining lowers it below every sample, and a local check around
    the refined angle finds nothing lower (within the refinement's 1e-4 rad)."""
    assert planar_min.energy < planar_min.sampled_minimum
    assert planar_min.energy <= np.min(planar_min.sample_energies)
    assert planar_min.sampled_minimum == np.min(planar_min.sample_energies)
    assert planar_min.solves > 36
    grasp = paper(weight=False)
    th = np.arctan2(planar_min.direction[1], planar_min.direction[0])
    for dth in (-1e-2, 1e-2):
        d = [np.cos(th + dth), np.sin(th + dth), 0.0]
        assert max_disturbance(grasp, d).energy > planar_min.energy
    unrefined = min_destabilising_energy(grasp, refine=False)
    assert unrefined.energy == planar_min.sampled_minimum
    assert unrefined.solves == 36


def test_min_energy_from_given_samples() -> None:
    """Explicit samples (the six task directions), no refinement: the smallest of them."""
    grasp = paper(weight=True)
    res = min_destabilising_energy(grasp, samples=TASK_DIRECTIONS, refine=False)
    energies = [max_disturbance(grasp, d).energy for d in TASK_DIRECTIONS]
    np.testing.assert_allclose(res.sample_energies, energies, rtol=1e-12)
    assert res.energy == pytest.approx(min(energies), rel=1e-12)
    k = int(np.argmin(energies))
    np.testing.assert_allclose(res.direction, TASK_DIRECTIONS[k], atol=1e-12)


@pytest.mark.slow
def test_min_energy_in_wrench_space_is_below_force_space(planar_min: MinEnergyResult) -> None:
    """Force directions are a subset of wrench directions; measured 0.0062 vs 0.0117 J."""
    grasp = paper(weight=False)
    res = min_destabilising_energy(grasp, wrench_space="wrench", samples=32, starts=1)
    assert res.wrench_space == "wrench"
    assert res.lever_arm == pytest.approx(0.1, rel=1e-9)  # the disc's radius
    assert res.energy < planar_min.energy
    assert abs(res.direction[2]) > 1e-3  # a moment takes part in the worst direction
    assert max_disturbance(grasp, res.direction).energy == pytest.approx(res.energy, rel=1e-9)


def test_min_energy_is_zero_when_the_grasp_fails_at_rest() -> None:
    res = min_destabilising_energy(paper(kp=0.5, weight=False))
    assert res.energy == 0.0
    assert res.mode == "unstable_at_rest"
    assert res.solves == 1  # direction-independent: decided by the first solve
    # μ = 0.8: the grasp carries only ~92 % of the weight before a contact slips
    res = min_destabilising_energy(paper(mu=0.8, weight=True))
    assert res.energy == 0.0
    assert res.mode == "base_load_not_held"


def test_min_energy_linear_method() -> None:
    """The linear energy is ½ α² dᵀ Ko⁻¹ d: the minimum over the sampled circle equals the
    smallest closed form among the samples."""
    grasp = paper(weight=False)
    res = min_destabilising_energy(grasp, method="linear", refine=False)
    ko = grasp.object_stiffness()
    best = np.inf
    for d in res.sample_directions:
        r = max_disturbance(grasp, d, method="linear")
        best = min(best, 0.5 * r.alpha_max**2 * float(d @ np.linalg.solve(ko, d)))
    assert res.energy == pytest.approx(best, rel=1e-10)


@pytest.mark.slow
def test_min_energy_on_the_sphere() -> None:
    """Allegro: Fibonacci force directions on the sphere, Nelder-Mead on two angles."""
    grasp = allegro(3)
    res = min_destabilising_energy(grasp, samples=16, starts=1)
    assert res.sample_directions.shape == (16, 6)
    np.testing.assert_allclose(np.linalg.norm(res.sample_directions, axis=1), 1.0)
    np.testing.assert_allclose(res.sample_directions[:, 3:], 0.0)
    # Fibonacci points: no two closer than ~half the mean spacing √(4π/16) ≈ 0.89 rad
    dots = res.sample_directions[:, :3] @ res.sample_directions[:, :3].T
    np.fill_diagonal(dots, -1.0)
    assert np.arccos(np.max(dots)) > 0.4
    assert res.energy <= res.sampled_minimum
    assert res.energy > 0
    assert max_disturbance(grasp, res.direction).energy == pytest.approx(res.energy, rel=1e-9)


def test_min_energy_inputs_are_validated() -> None:
    grasp = paper(weight=False)
    with pytest.raises(UnknownNameError):
        min_destabilising_energy(grasp, method="exact")
    with pytest.raises(UnknownNameError):
        min_destabilising_energy(grasp, wrench_space="moment")
    with pytest.raises(InputError, match="samples"):
        min_destabilising_energy(grasp, samples=0)
    with pytest.raises(InputError, match="samples"):
        min_destabilising_energy(grasp, samples=[[1.0, 0.0]])
    with pytest.raises(InputError, match="samples"):
        min_destabilising_energy(grasp, samples=[[1.0, 0.0, 0.5]])  # a moment in force space
    with pytest.raises(InputError, match="starts"):
        min_destabilising_energy(grasp, starts=0)
    with pytest.raises(UnknownNameError):
        min_destabilising_energy(grasp, max_stepsize=0.1)


def test_failed_solves_are_recorded_not_fatal() -> None:
    """A direction whose solve fails (here: too few continuation steps allowed) is kept
    with energy NaN and listed; only when every direction fails is the error raised."""
    grasp = paper(weight=False)
    steps = [max_disturbance(grasp, d).diagnostics["steps"] for d in TASK_DIRECTIONS]
    assert min(steps) < max(steps)
    limit = min(steps)  # the directions that need more steps fail
    res = min_destabilising_energy(grasp, samples=TASK_DIRECTIONS, refine=False, max_steps=limit)
    failed = np.isnan(res.sample_energies)
    np.testing.assert_array_equal(failed, np.array(steps) > limit)
    assert len(res.diagnostics["failed"]) == int(np.sum(failed))
    assert "continuation steps" in res.diagnostics["failed"][0][1]
    assert res.energy == pytest.approx(np.nanmin(res.sample_energies), rel=1e-12)
    with pytest.raises(SolverError, match="continuation steps"):
        min_destabilising_energy(grasp, samples=TASK_DIRECTIONS, refine=False, max_steps=2)
