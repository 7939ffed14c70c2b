"""Robustness of the equilibrium solver (issue 12): no branch jumps, always an answer.

The three defects the issue reports, reproduced with its exact setup, then the mechanism
tested on a family of symmetric grasps under symmetric and slightly perturbed loads, and
property tests on random planar hands (the reported limit is where its margin is zero,
and every path point before it holds).

Setup of the defects: the shipped paper hand without its weight, kp = 5 on all joints,
μ = 3, preload (0, 5) N at both contacts. Pushing straight down, the symmetric path loses
stability at a pitchfork bifurcation (17.77394091 N, from an independent solver; the
object could run away sideways there). A load tilted by ε deflects the path to one side
and the grasp folds *before* the symmetric limit, by ~ε^(2/3) (an imperfect subcritical
pitchfork); the other side's branch is not connected to the path and must never be
reported.
"""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest
from canonical import FINGER1, FINGER2, PAPER_CENTRE, planar_hand
from hypothesis import event, given, settings
from test_properties import SETTINGS, build, directions, prepared, scene_draws

import pingrasp.stability.equilibrium as equilibrium
from pingrasp.constants import ALPHA_LIMIT
from pingrasp.exceptions import SolverError
from pingrasp.model.grasp import Grasp
from pingrasp.model.objects import Disc, Pose
from pingrasp.paper.casestudy import PAPER_Q, paper_grasp
from pingrasp.stability import StabilityResult, analyse, max_disturbance
from pingrasp.stability.model import EquilibriumModel, State

#: The independent solver's symmetric limit [N] (10 significant digits, issue 12).
ALPHA_SYM = 17.77394091
#: Relative agreement with it: the solver's tol is 1e-8 relative; measured 4e-10.
SYM_REL = 1e-8
#: Perturbations of the load direction (0, -1, 0) -> (ε, -1, 0).
EPSILONS = (1e-8, 1e-7, 1e-6, 1e-5, 1e-4, 1e-3, 1e-2)


def issue_grasp(planar: bool = True, gains: float = 5.0) -> Grasp:
    """The issue's grasp (no weight, μ = 3, φ₀ = (0, 5) N), planar or analysed in 3D."""
    if planar:
        return Grasp.from_configuration(
            planar_hand(),
            PAPER_Q,
            Disc(0.1),
            Pose(PAPER_CENTRE, np.eye(3)),
            [FINGER1, FINGER2],
            gains=gains,
            mu=3.0,
            preload=[[0, 5], [0, 5]],
        )
    return Grasp.from_configuration(
        planar_hand(),
        PAPER_Q,
        Disc(0.1),
        Pose(PAPER_CENTRE, np.eye(3)),
        [FINGER1, FINGER2],
        gains=gains,
        mu=3.0,
        preload=[[0, 0, 5], [0, 0, 5]],
        planar=False,
        object_dofs=(0, 1, 5),
    )


def down(eps: float, planar: bool = True) -> list[float]:
    """The load direction (ε, −1, 0) (normalised by the solver)."""
    return [eps, -1.0, 0.0] if planar else [eps, -1.0, 0.0, 0.0, 0.0, 0.0]


# --------------------------------------------------------------------- the three defects
def test_defect1_symmetric_load_is_an_instability_at_the_bifurcation() -> None:
    """Was: SolverError 'corrector failed while locating a limit near alpha = 16.728 N'."""
    res = max_disturbance(issue_grasp(), down(0.0))
    assert res.mode == "instability"
    assert res.alpha_max == pytest.approx(ALPHA_SYM, rel=SYM_REL)
    assert res.diagnostics["instability_kind"] == "bifurcation"
    assert "bifurcation" in res.diagnostics["instability"]
    # the object stays on the symmetric branch (x, θ at round-off of the singular solve:
    # measured 2e-8 m against 7.2e-3 m of vertical motion)
    assert abs(res.displacement[0]) < 1e-6 and abs(res.displacement[2]) < 1e-6
    # the critical mode is the sideways run-away (x and θ), not the vertical motion
    mode = np.asarray(res.diagnostics["critical_object_motion"])
    assert abs(mode[1]) < 1e-6 and np.linalg.norm(mode[[0, 2]]) == pytest.approx(1.0)


def test_defect1_settling_through_a_bifurcation_is_base_load_not_held() -> None:
    """The same with the weight at kp = 1.2: the settling itself meets the instability."""
    grasp = Grasp.from_configuration(
        planar_hand(),
        PAPER_Q,
        Disc(0.1),
        Pose(PAPER_CENTRE, np.eye(3)),
        [FINGER1, FINGER2],
        gains=1.2,
        mu=3.0,
        preload=[[0, 5], [0, 5]],
        mass=1.0,
        gravity=[0.0, -9.81, 0.0],
    )
    res = max_disturbance(grasp, [1.0, 0.0, 0.0])
    assert res.mode == "base_load_not_held" and res.alpha_max == 0.0
    assert res.diagnostics["base_load_failure"] == "instability"
    # the issue gives 1.3286 N (5 digits)
    held = res.diagnostics["base_load_fraction_held"] * 9.81
    assert held == pytest.approx(1.3286, abs=1e-4)


@pytest.mark.parametrize(
    ("eps", "alpha", "x"),
    [(1e-5, 17.770207749519, 1.5411e-2), (1e-6, 17.773154392649, 7.4765e-3)],
    ids=["1e-5", "1e-6"],
)
def test_defect2_nearly_symmetric_load_stays_on_its_branch(
    eps: float, alpha: float, x: float
) -> None:
    """Was: 17.79945 N at x = −1.55e-3 m (ε = 1e-5, the other side's branch) and
    17.75093 N with the margin still +0.0044 (ε = 1e-6). The references are the solver
    with max_step = 0.1 (every step short, the issue's workaround; measured agreement with
    the default run 2e-15 relative), checked against the issue's 17.77021 N at x = +1.54e-2.
    """
    res = max_disturbance(issue_grasp(), down(eps))
    assert res.mode == "instability" and res.diagnostics["instability_kind"] == "fold"
    assert res.alpha_max == pytest.approx(alpha, rel=1e-9)
    assert res.displacement[0] == pytest.approx(x, rel=1e-4)  # on the +x side, like the path
    # the reported margin is zero at the limit, to the location tolerance
    assert abs(res.diagnostics["stability_margin_at_limit"]) < 1e-8
    short = max_disturbance(issue_grasp(), down(eps), max_step=0.1)
    assert short.alpha_max == pytest.approx(res.alpha_max, rel=1e-9)


def test_defect2_reference_matches_the_issue() -> None:
    res = max_disturbance(issue_grasp(), down(1e-5), max_step=0.1)
    assert res.alpha_max == pytest.approx(17.77021, abs=1e-5)  # issue: 7 digits
    assert res.displacement[0] == pytest.approx(1.54e-2, abs=1e-4)


def never_failing() -> Grasp:
    """Contact 1 moved under the disc (−0.6 rad), μ = 3, stiff servos, no weight: pushing
    along (−0.2, −1) loads both contacts inside their cones, and the linear model never
    fails; with kp = 1e6 N·m/rad the exact model holds beyond 1e4 N too."""
    grasp = paper_grasp(kp=1e6, weight=False, contact_angle=-0.6, mu=3.0)
    # (issue 15: the shipped hand's servos stop at 5 N·m, its URDF effort; these loads of
    # kN test the solver, so the torque limits are lifted)
    return grasp.replace(effort=np.full(6, np.inf))


def test_defect3_a_grasp_that_never_fails_reaches_the_search_limit() -> None:
    """Was: 'no limit found within 2000 continuation steps (alpha = 3597 N)' after 5 s."""
    res = max_disturbance(never_failing(), [-0.2, -1.0, 0.0])  # default options
    assert res.mode == "search_limit"
    assert res.alpha_max == pytest.approx(ALPHA_LIMIT, rel=1e-12)
    # the issue's bound, 1e4 N, with the default step budget: relative step growth
    far = max_disturbance(never_failing(), [-0.2, -1.0, 0.0], alpha_limit=1e4)
    assert far.mode == "search_limit" and far.alpha_max == pytest.approx(1e4, rel=1e-12)
    assert far.diagnostics["steps"] < 200  # (measured 54)


def test_defect3_a_far_limit_is_found_with_default_options() -> None:
    """kp = 1e5: the grasp slips at 4231.403 N; the old default raised at 3588 N. The
    reference is the old solver with max_steps = 100 000 (2360 steps of at most 5 N):
    4231.403025997 N; agreement 1e-10 relative measured, 1e-8 is the tolerance asked."""
    grasp = paper_grasp(kp=1e5, weight=False, contact_angle=-0.6, mu=3.0)
    grasp = grasp.replace(effort=np.full(6, np.inf))  # kN loads: no 5 N·m servo limits
    # the default bound is ALPHA_LIMIT = 1e3 N; the default step budget must reach 1e4 N
    res = max_disturbance(grasp, [-0.2, -1.0, 0.0], alpha_limit=1e4)
    assert res.mode == "slip"
    assert res.alpha_max == pytest.approx(4231.403025997, rel=1e-8)


def test_solver_failure_names_alpha_the_step_and_what_failed(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """A model that breaks down (NaN residual) beyond 3 N: the error says where and why,
    after the step was shortened down to nothing (the internal retries)."""
    original = equilibrium.EquilibriumModel.evaluate

    def broken(self: EquilibriumModel, state: State, wrench: np.ndarray):  # type: ignore[no-untyped-def]
        ev = original(self, state, wrench)
        if np.linalg.norm(wrench) > 3.0:
            ev.r[:] = np.nan
        return ev

    monkeypatch.setattr(equilibrium.EquilibriumModel, "evaluate", broken)
    with pytest.raises(SolverError) as info:
        max_disturbance(issue_grasp(), [1.0, 0.0, 0.0])
    message = str(info.value)
    alpha = float(message.split("alpha = ")[1].split(" N")[0])
    assert 2.0 < alpha <= 3.0
    assert "step " in message and "arclength step" in message and "NaN" in message


def test_tiny_newton_budget_is_recovered_by_shorter_steps() -> None:
    """max_newton = 1 used to raise; shorter steps converge in one iteration each, and the
    answer is the reference one (MODEL.md: 8.269 N; the solver's 7-digit value)."""
    grasp = paper_grasp(weight=False)
    d = np.array([-1.0, -1.0, 0.0]) / np.sqrt(2.0)
    res = max_disturbance(grasp, d, max_newton=1)
    assert res.mode == "slip" and res.alpha_max == pytest.approx(8.268793, abs=1e-6)


# ------------------------------------------------------- the family of symmetric grasps
@pytest.fixture(scope="module", params=[True, False], ids=["planar", "3d"])
def family(request: pytest.FixtureRequest) -> Iterator[tuple[bool, dict[float, StabilityResult]]]:
    planar = bool(request.param)
    grasp = issue_grasp(planar)
    out = {eps: max_disturbance(grasp, down(eps, planar)) for eps in (0.0, *EPSILONS)}
    out[-1e-4] = max_disturbance(grasp, down(-1e-4, planar))
    yield planar, out


def test_symmetric_limit_is_the_same_in_2d_and_3d(
    family: tuple[bool, dict[float, StabilityResult]],
) -> None:
    _, res = family
    assert res[0.0].mode == "instability"
    assert res[0.0].diagnostics["instability_kind"] == "bifurcation"
    assert res[0.0].alpha_max == pytest.approx(ALPHA_SYM, rel=SYM_REL)


def test_perturbed_limits_are_continuous_and_below_the_symmetric_one(
    family: tuple[bool, dict[float, StabilityResult]],
) -> None:
    """An imperfect subcritical pitchfork folds at α_c − c ε^(2/3) with the object off by
    ~ε^(1/3) on the side the load pushes it to. Checked: every perturbed limit is a fold,
    below the symmetric one (never above it: a jump to the other side's branch gave
    +6e-6 relative at ε = 1e-8), the gap scales like ε^(2/3) and the sideways motion like
    ε^(1/3) to 5 % per decade (the normal form holds while ε^(1/3) is small: up to 1e-5),
    and the gap tends to 0 (continuity at ε = 0)."""
    _, res = family
    a0 = res[0.0].alpha_max
    gaps, xs = [], []
    for eps in EPSILONS:
        r = res[eps]
        assert r.mode == "instability" and r.diagnostics["instability_kind"] == "fold"
        assert r.alpha_max < a0 * (1 + 1e-9)
        assert r.displacement[0] > 0  # the side the load pushes the object to
        gaps.append(a0 - r.alpha_max)
        xs.append(r.displacement[0])
    gaps_a, xs_a = np.array(gaps), np.array(xs)
    assert np.all(np.diff(gaps_a) > 0)  # monotone in ε
    small = slice(0, 4)  # ε = 1e-8 ... 1e-5
    np.testing.assert_allclose(gaps_a[1:4] / gaps_a[small][:-1], 10 ** (2 / 3), rtol=0.05)
    np.testing.assert_allclose(xs_a[1:4] / xs_a[small][:-1], 10 ** (1 / 3), rtol=0.05)
    assert gaps_a[0] < 1e-4  # ε = 1e-8: within 4e-5 N of the symmetric limit
    # mirror: ε < 0 folds at the same load on the other side
    assert res[-1e-4].alpha_max == pytest.approx(res[1e-4].alpha_max, rel=1e-10)
    assert res[-1e-4].displacement[0] == pytest.approx(-res[1e-4].displacement[0], rel=1e-8)


def test_analyse_shares_the_settling_and_gives_the_same_limits() -> None:
    grasp = issue_grasp()
    dirs = [down(0.0), down(1e-6), down(-1e-3)]
    many = analyse(grasp, dirs)
    for d, r in zip(dirs, many, strict=True):
        one = max_disturbance(grasp, d)
        assert r.alpha_max == pytest.approx(one.alpha_max, rel=1e-12)
        assert r.mode == one.mode


# ---------------------------------------------------------------- property tests
@pytest.fixture(scope="module")
def folder(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Path]:
    yield tmp_path_factory.mktemp("robust_hands")


#: Margins at the located limit. Cone margins are linear in α along the path, located to
#: tol = 1e-8 relative: 1e-7 of the force scale leaves a factor 10. The stability margin
#: (smallest reduced-Hessian eigenvalue) goes to zero like the square root of the distance
#: to a fold in α but linearly in arclength, where the root is located: 1e-6 of its value at
#: rest (measured ≤ 2e-9).
CONE_AT_LIMIT = 1e-7
STABILITY_AT_LIMIT = 1e-6


def _states(grasp: Grasp, res: StabilityResult) -> list[tuple[State, np.ndarray]]:
    d6 = grasp.space.object_basis @ res.direction
    out = []
    for alpha, q, pose, phi in zip(
        res.path_alpha, res.path_q, res.path_pose, res.path_forces, strict=True
    ):
        state = State(q, pose[:3, 3], pose[:3, :3], phi)
        out.append((state, np.asarray(grasp.base_load + alpha * d6)))
    return out


@pytest.mark.parametrize("soft", [1.0, 0.3], ids=["drawn", "soft-high-friction"])
@settings(max_examples=30, **SETTINGS)
@given(draw=scene_draws(), d=directions)
def test_the_limit_is_where_its_margin_is_zero_and_the_path_before_it_holds(
    soft: float, draw: object, d: np.ndarray, folder: Path
) -> None:
    """The drawn scenes mostly slip; softer gains (0.3 x) and 4 x the friction make folds
    and separations common."""
    scene, grasp = prepared(draw, folder)  # type: ignore[arg-type]
    if soft != 1.0:
        grasp = build(scene, folder, gains=soft * scene.kp, mu=4.0 * scene.mu)
    res = max_disturbance(grasp, d, alpha_limit=100.0)
    event(res.mode)
    model = EquilibriumModel(grasp)
    mu = np.array([c.mu for c in grasp.contacts])
    scale = max(float(np.max(np.abs(model.phi0))), float(np.linalg.norm(grasp.base_load)), 1.0)
    rest = model.stability_margin(model.evaluate(model.initial_state(), np.zeros(6)).T)
    if res.mode in ("unstable_at_rest", "base_load_not_held"):
        return
    states = _states(grasp, res)
    assert len(states) >= 2
    for state, wrench in states[:-1]:
        ev = model.evaluate(state, wrench)
        assert np.max(np.abs(ev.r[model.slices[0]])) < 1e-5 * scale  # an equilibrium
        assert model.stability_margin(ev.T) > -STABILITY_AT_LIMIT * rest
        phi = state.phi
        cone = mu * phi[:, 1] - np.abs(phi[:, 0])
        assert np.all(cone > -CONE_AT_LIMIT * scale)
    final, wrench = states[-1]
    ev = model.evaluate(final, wrench)
    assert np.max(np.abs(ev.r)) < 1e-8 * scale  # corrected to newton_tol
    margin = model.stability_margin(ev.T)
    if res.mode == "instability":
        assert abs(margin) < STABILITY_AT_LIMIT * rest
    elif res.mode in ("slip", "separation"):
        k = [c.finger for c in grasp.contacts].index(res.limiting_contact)
        phi = final.phi[k]
        value = phi[1] if res.mode == "separation" else mu[k] * phi[1] - abs(phi[0])
        assert abs(value) < CONE_AT_LIMIT * scale
        assert margin > -STABILITY_AT_LIMIT * rest
    else:
        assert res.mode in ("search_limit", "joint_limit")
