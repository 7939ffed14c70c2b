"""Tests of the equilibrium (exact-model continuation) solver on the paper's grasp."""

from __future__ import annotations

import numpy as np
import pytest
from canonical import FINGER1, FINGER2, paper

from pingrasp.exceptions import InputError, UnknownNameError
from pingrasp.model.grasp import Grasp
from pingrasp.paper.casestudy import TASK_DIRECTIONS
from pingrasp.stability import StabilityResult, max_disturbance
from pingrasp.stability.model import EquilibriumModel, State

S = np.sqrt(0.5)
D_DOWN_LEFT, D_UP_RIGHT, D_LEFT, D_RIGHT, D_UP_LEFT, D_DOWN_RIGHT = TASK_DIRECTIONS

# (kp, weight, direction, docs/model.md value, our 7-digit value, mode, limiting contact).
# docs/model.md gives 4 significant digits; our values are the solver's at tol = 1e-8 (they
# agree with tol = 1e-11 to ~1e-11, see test_alpha_is_located_to_the_tolerance).
CASES = [
    (5.0, False, D_DOWN_LEFT, 8.269, 8.268793, "slip", FINGER1),
    (5.0, False, D_UP_RIGHT, 6.683, 6.683398, "slip", FINGER2),
    (5.0, False, D_LEFT, 8.971, 8.970762, "slip", FINGER1),
    (5.0, False, D_RIGHT, 8.971, 8.970762, "slip", FINGER2),
    (5.0, True, D_DOWN_LEFT, 2.0225, 2.022456, "slip", FINGER1),
    (5.0, True, D_UP_RIGHT, 11.2356, 11.235610, "slip", FINGER2),
    (5.0, True, D_LEFT, 6.2708, 6.270817, "instability", None),
    (5.0, True, D_RIGHT, 6.2708, 6.270817, "instability", None),
    (2.0, False, D_DOWN_LEFT, 1.878, 1.877552, "instability", None),
    (2.0, False, D_LEFT, 2.184, 2.184243, "instability", None),
    (2.0, False, D_RIGHT, 2.184, 2.184243, "instability", None),
]
IDS = [f"kp{c[0]}-{'w' if c[1] else 'nw'}-{np.round(c[2], 2).tolist()}" for c in CASES]


def _state(result: StabilityResult) -> State:
    return State(result.q, result.pose[:3, 3], result.pose[:3, :3], result.contact_forces)


def _load(grasp: Grasp, result: StabilityResult, alpha: float) -> np.ndarray:
    return np.asarray(grasp.base_load + grasp.space.object_basis @ (alpha * result.direction))


def _newton(model: EquilibriumModel, state: State, wrench: np.ndarray) -> State:
    """Equilibrium at a fixed load by plain Newton from ``state`` (independent of the solver)."""
    for _ in range(30):
        ev = model.evaluate(state, wrench)
        if np.max(np.abs(ev.r)) < 1e-13:
            return state
        state = model.retract(state, np.linalg.solve(ev.T, -ev.r))
    raise AssertionError("Newton did not converge")


@pytest.mark.parametrize(("kp", "weight", "d", "ref", "ours", "mode", "contact"), CASES, ids=IDS)
def test_paper_values(
    kp: float,
    weight: bool,
    d: np.ndarray,
    ref: float,
    ours: float,
    mode: str,
    contact: str | None,
) -> None:
    res = max_disturbance(paper(kp=kp, weight=weight), d)
    decimals = len(str(ref).split(".")[1])
    assert abs(res.alpha_max - ref) <= 0.5 * 10.0**-decimals  # docs/model.md's rounding
    assert res.alpha_max == pytest.approx(ours, rel=1e-6)  # regression (7 digits)
    assert res.mode == mode
    assert res.limiting_contact == contact
    assert res.method == "equilibrium"
    np.testing.assert_allclose(res.wrench, res.alpha_max * res.direction, rtol=1e-15)


def test_unstable_at_rest() -> None:
    """kp = 0.5 < 0.89: no load at all can be held, whatever the direction."""
    grasp = paper(kp=0.5, weight=False)
    for d in TASK_DIRECTIONS:
        res = max_disturbance(grasp, d)
        assert res.mode == "unstable_at_rest"
        assert res.alpha_max == 0.0
        assert res.energy == 0.0
        assert res.limiting_contact is None
        assert res.diagnostics["stability_margin_at_rest"] < 0


@pytest.mark.parametrize("weight", [False, True])
def test_mirror_directions_give_mirrored_results(weight: bool) -> None:
    """The grasp is symmetric about the y axis: x → −x swaps the fingers.

    Both runs perform mirrored operations step by step, so α agrees far below the
    location tolerance (1e-9 relative allows round-off); states agree to round-off of the
    path (1e-9 m/rad, 1e-8 N for forces ~5 N).
    """
    grasp = paper(weight=weight)
    mirror = np.array([-1.0, 1.0, -1.0])  # (x, y, θz) and (Fx, Fy, Mz) under x → −x
    swap = {FINGER1: FINGER2, FINGER2: FINGER1, None: None}
    for d, d_mirror in [(D_DOWN_LEFT, D_DOWN_RIGHT), (D_UP_RIGHT, D_UP_LEFT), (D_LEFT, D_RIGHT)]:
        np.testing.assert_allclose(mirror * d, d_mirror, atol=1e-15)
        a = max_disturbance(grasp, d)
        b = max_disturbance(grasp, d_mirror)
        assert b.alpha_max == pytest.approx(a.alpha_max, rel=1e-9)
        assert b.mode == a.mode
        assert b.limiting_contact == swap[a.limiting_contact]
        assert b.energy == pytest.approx(a.energy, rel=1e-9)
        np.testing.assert_allclose(b.displacement, mirror * a.displacement, atol=1e-9)
        # contact forces (t, n): the mirrored finger has the opposite tangential force
        np.testing.assert_allclose(
            b.contact_forces[::-1], a.contact_forces * [-1.0, 1.0], atol=1e-8
        )


@pytest.mark.parametrize(("kp", "weight", "d", "ref", "ours", "mode", "contact"), CASES, ids=IDS)
def test_the_located_limit_is_the_limit(
    kp: float,
    weight: bool,
    d: np.ndarray,
    ref: float,
    ours: float,
    mode: str,
    contact: str | None,
) -> None:
    """At the returned state the grasp is in equilibrium and exactly at its limit."""
    grasp = paper(kp=kp, weight=weight)
    model = EquilibriumModel(grasp)
    res = max_disturbance(grasp, d)
    alpha = res.alpha_max
    state = _state(res)
    ev = model.evaluate(state, _load(grasp, res, alpha))
    # an equilibrium: Newton stops at a 1e-6 scaled step, leaving residuals ~1e-10 N
    assert np.max(np.abs(ev.r)) < 1e-8
    margins = grasp.cone_margins(res.contact_forces.ravel())
    if mode == "slip":
        k = grasp.fingers.index(contact)
        assert abs(margins[k]) < 1e-7  # [N], on the cone
        assert np.all(np.delete(margins, k) > 0)
        # an independent Newton solve just beside the limit: inside the cone below it,
        # outside above it (the margin moves ~1e-5 N for δα = 1e-6 α, far above 1e-7)
        for factor, sign in ((1 - 1e-6, 1.0), (1 + 1e-6, -1.0)):
            near = _newton(model, state, _load(grasp, res, factor * alpha))
            assert sign * grasp.cone_margins(near.phi.ravel())[k] > 0
        assert model.stability_margin(ev.T) > 0
    else:
        # a fold: the reduced Hessian is singular there and the full tangent too
        hr = model.reduced_hessian(ev.T)
        lam = np.linalg.eigvalsh(hr)
        assert abs(lam[0]) < 1e-8 * np.max(np.abs(hr))
        assert lam[1] > 0.1 * np.max(np.abs(hr))  # a single zero eigenvalue
        sv = np.linalg.svd(ev.T, compute_uv=False)
        assert sv[-1] < 1e-7 * sv[0]
        ref_state = State(
            res.path_q[0], res.path_pose[0, :3, 3], res.path_pose[0, :3, :3], res.path_forces[0]
        )
        sv0 = np.linalg.svd(model.evaluate(ref_state, grasp.base_load).T, compute_uv=False)
        assert sv0[-1] > 1e-4 * sv0[0]  # well conditioned at the settled reference
        assert np.all(margins > 0)


@pytest.mark.parametrize(("kp", "weight", "d"), [(c[0], c[1], c[2]) for c in CASES[::2]])
def test_alpha_is_located_to_the_tolerance(kp: float, weight: bool, d: np.ndarray) -> None:
    """Default tol = 1e-8 relative: compare with a run at tol = 1e-11."""
    grasp = paper(kp=kp, weight=weight)
    coarse = max_disturbance(grasp, d)
    fine = max_disturbance(grasp, d, tol=1e-11)
    assert abs(coarse.alpha_max - fine.alpha_max) <= 1e-8 * fine.alpha_max
    assert coarse.mode == fine.mode


def test_stiff_servos_approach_the_linear_model() -> None:
    """kp = 5000: displacements are ~1000x smaller, the first-order model becomes exact.

    Measured differences are ≤ 0.03 % (α); 0.5 % is the issue's acceptance bound.
    """
    grasp = paper(kp=5000.0, weight=False)
    for d in TASK_DIRECTIONS:
        exact = max_disturbance(grasp, d)
        linear = max_disturbance(grasp, d, method="linear")
        assert exact.alpha_max == pytest.approx(linear.alpha_max, rel=5e-3)
        assert exact.energy == pytest.approx(linear.energy, rel=5e-3)
        assert exact.limiting_contact == linear.limiting_contact


def test_two_contacts_slipping_at_once() -> None:
    """Straight up, by symmetry both contacts reach their cones at the same α.

    (The event location must locate each event once and stop, not alternate between the
    two tied events.)
    """
    grasp = paper(weight=False)
    res = max_disturbance(grasp, [0.0, 1.0, 0.0])
    assert res.mode == "slip"
    margins = grasp.cone_margins(res.contact_forces.ravel())
    np.testing.assert_allclose(margins, 0.0, atol=1e-7)
    assert res.alpha_max == pytest.approx(8.919220715, rel=1e-8)  # regression


def test_fold_located_after_a_large_step() -> None:
    """A fold crossed by a large continuation step is still located (regression: the
    corrector used to fail there), and the answer does not depend on the step size."""
    grasp = paper(weight=True)
    d = [-0.9524878457845491, -0.30386960163498516, 0.02074051192483579]
    big = max_disturbance(grasp, d, max_step=1.0)
    small = max_disturbance(grasp, d, max_step=0.1)
    assert big.mode == small.mode == "instability"
    assert big.alpha_max == pytest.approx(small.alpha_max, rel=1e-8)


def test_path_starts_at_the_settled_reference_and_ends_at_the_limit() -> None:
    grasp = paper(weight=True)
    res = max_disturbance(grasp, D_UP_RIGHT)
    assert res.path_alpha[0] == 0.0
    assert res.path_alpha[-1] == pytest.approx(res.alpha_max, rel=1e-15)
    assert np.all(np.diff(res.path_alpha) > 0)  # slip: α grows along the whole path
    # the reference is the settled state under the weight, not the pose at rest
    assert np.linalg.norm(res.path_pose[0, :3, 3] - grasp.pose.position) > 1e-4
    np.testing.assert_allclose(res.pose, res.path_pose[-1], atol=1e-15)
    no_path = max_disturbance(grasp, D_UP_RIGHT, record_path=False)
    assert no_path.path_alpha.size == 0
    assert no_path.alpha_max == res.alpha_max


def test_options_are_validated() -> None:
    grasp = paper(weight=False)
    with pytest.raises(UnknownNameError, match="tol"):
        max_disturbance(grasp, D_LEFT, tolerance=1e-6)
    with pytest.raises(InputError, match=r"options\.tol"):
        max_disturbance(grasp, D_LEFT, tol=-1.0)
    with pytest.raises(InputError, match="direction"):
        max_disturbance(grasp, [0.0, 0.0, 0.0])


@pytest.mark.parametrize("method", ["equilibrium", "linear", "incremental"])
def test_base_load_not_held(method: str) -> None:
    """μ = 0.8: the contacts slip before the whole 9.81 N weight is carried (the normal
    forces grow a little under the load, so the capacity is above 2 μ 5 N = 8 N, but
    still short). No disturbance is held: α = 0 and no energy (regression: the
    equilibrium method used to report the base load's fraction as α)."""
    grasp = paper(mu=0.8, weight=True)
    res = max_disturbance(
        grasp, D_RIGHT, method, **({"step": 0.05} if method == "incremental" else {})
    )
    assert res.mode == "base_load_not_held"
    assert res.alpha_max == 0.0
    assert res.energy == 0.0
    if method == "equilibrium":
        assert res.diagnostics["base_load_failure"] == "slip"
        assert 0.8 < res.diagnostics["base_load_fraction_held"] < 1.0
