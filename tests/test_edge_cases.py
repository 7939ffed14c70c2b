"""Numerical edge cases are detected and reported, not silently propagated.

Singular finger configurations (stretched fingers), rigid fingertips with a singular
``J Cq Jᵀ``, too few contacts, continuation that cannot converge, extreme gains, and the
solver option ranges where the equilibrium continuation used to skip an event.
"""

from __future__ import annotations

import itertools
import math
import re
import warnings
from typing import Any

import numpy as np
import pytest
from canonical import FINGER1, FINGER2, paper, planar_hand

from pingrasp.exceptions import DegenerateGraspError, SolverError
from pingrasp.model.grasp import Grasp
from pingrasp.model.objects import Disc, Pose
from pingrasp.paper.casestudy import PAPER_CENTRE, PAPER_Q, TASK_DIRECTIONS
from pingrasp.stability import EquilibriumSolver, max_disturbance

METHODS = ("equilibrium", "linear", "incremental")
OPTIONS = {"equilibrium": {}, "linear": {}, "incremental": {"step": 0.05}}
D_DOWN_LEFT = TASK_DIRECTIONS[0]


def straight_up(compliance: float = 0.0, weight: bool = False) -> Grasp:
    """Both fingers of the paper hand straight up (q = 0), a disc between the tips.

    The tips, at (±0.1, 0.3), cannot move along the fingers (vertical), which is the
    tangential direction of both contacts: with Cs = 0, J Cq Jᵀ is singular there.
    """
    return Grasp.from_configuration(
        planar_hand(),
        np.zeros(6),
        Disc(0.1),
        Pose(np.array([0.0, 0.3, 0.0]), np.eye(3)),
        [FINGER1, FINGER2],
        gains=5.0,
        squeeze=5.0,
        compliance=compliance,
        mass=1.0,
        gravity=[0.0, -9.81, 0.0] if weight else None,
    )


def pushing_along_the_chord(compliance: float = 0.0) -> Grasp:
    """Both fingers stretched horizontally, pushing the disc along their own axes.

    Finger 1 (base (0.1, 0)) points to −x, finger 2 to +x; the tips touch a disc of
    radius 0.2 at the origin from inside-out, so the squeeze is along both fingers: with
    rigid tips no joint and no object motion sees it, and its size is indeterminate.
    """
    q = np.array([math.pi / 2, 0.0, 0.0, -math.pi / 2, 0.0, 0.0])
    return Grasp.from_configuration(
        planar_hand(),
        q,
        Disc(0.2),
        Pose(np.zeros(3), np.eye(3)),
        [FINGER1, FINGER2],
        gains=5.0,
        squeeze=5.0,
        compliance=compliance,
    )


# --------------------------------------------------------------------------- stretched


@pytest.mark.parametrize("method", ["linear", "incremental"])
@pytest.mark.parametrize("weight", [False, True])
def test_stretched_fingers_first_order_methods_refuse(method: str, weight: bool) -> None:
    grasp = straight_up(weight=weight)
    with pytest.raises(DegenerateGraspError) as info:
        max_disturbance(grasp, [1.0, 0.0, 0.0], method, **OPTIONS[method])
    message = str(info.value)
    assert message.startswith(f"{method}: the contact compliance Cs + J Cq Jᵀ is singular")
    assert "finger1_tip t" in message and "finger2_tip t" in message
    assert "stretched finger" in message and "method='equilibrium'" in message
    # the rigid directions: the tangential component of each contact
    rigid = np.asarray(info.value.motions)
    assert rigid.shape == (2, 4)
    np.testing.assert_allclose(np.abs(rigid[:, [1, 3]]), 0.0, atol=1e-12)  # no n part
    np.testing.assert_allclose(np.abs(rigid.T @ rigid), np.diag([1, 0, 1, 0]), atol=1e-12)


def test_stretched_fingers_equilibrium_is_the_limit_of_compliant_tips() -> None:
    """The exact model handles the singularity: α(Cs = 0) is the limit of α(Cs) as the
    tips stiffen, with a gap that shrinks linearly in Cs (measured 1.3e-3 N at 1e-5 m/N,
    1.3e-5 N at 1e-7); the first-order model is off by 14 % there (10 vs 11.43 N)."""
    d = [1.0, 0.0, 0.0]
    rigid = max_disturbance(straight_up(), d)
    assert rigid.mode == "slip" and np.isfinite(rigid.energy)
    assert rigid.alpha_max == pytest.approx(11.4295484, rel=1e-6)  # measured
    gaps = []
    for cs in (1e-7, 1e-9):
        soft = max_disturbance(straight_up(compliance=cs), d)
        assert soft.mode == rigid.mode
        gaps.append(abs(soft.alpha_max - rigid.alpha_max))
    assert gaps[0] < 1e-4
    assert gaps[0] / gaps[1] == pytest.approx(100.0, rel=0.05)  # linear in Cs
    linear = max_disturbance(straight_up(compliance=1e-9), d, "linear")
    assert abs(linear.alpha_max - rigid.alpha_max) > 1.0


def test_stretched_fingers_stiffness_and_compliance() -> None:
    grasp = straight_up()
    with pytest.raises(DegenerateGraspError, match="singular"):
        grasp.object_stiffness()  # Ko = G Kc Gᵀ needs Kc
    co = grasp.object_compliance()  # the saddle-point form needs no inverse of C
    assert np.all(np.isfinite(co))
    assert np.all(np.linalg.eigvalsh(co) >= -1e-15)
    # rigid in y and θz (the tangential contact directions carry them), compliant in x
    assert co[0, 0] > 1e-3
    np.testing.assert_allclose(co[1:, 1:], 0.0, atol=1e-15)
    assert grasp.rigid_contact_directions().shape == (2, 4)
    assert grasp.indeterminate_forces().shape == (0, 4)
    assert straight_up(compliance=1e-4).rigid_contact_directions().shape == (0, 4)


@pytest.mark.parametrize("method", METHODS)
def test_rigid_squeeze_along_stretched_fingers_is_indeterminate(method: str) -> None:
    """Before the fix: linear gave 8e19 N forces, incremental 8e14 N, equilibrium an
    'instability' at α = 0 with all forces zero. Now every method refuses."""
    with pytest.raises(DegenerateGraspError) as info:
        max_disturbance(pushing_along_the_chord(), [0.0, 1.0, 0.0], method, **OPTIONS[method])
    message = str(info.value)
    assert message.startswith(f"{method}: the contact forces are statically indeterminate")
    assert "finger1_tip n = 0.71" in message and "finger2_tip n = 0.71" in message
    squeeze = np.asarray(info.value.motions)
    np.testing.assert_allclose(
        np.abs(squeeze), [[0.0, math.sqrt(0.5), 0.0, math.sqrt(0.5)]], atol=1e-12
    )


@pytest.mark.parametrize("method", METHODS)
def test_compliant_tips_make_the_squeeze_determinate(method: str) -> None:
    """Pushing along +x: finger 1's contact (its tip is the disc's left point) lets go
    when α reaches twice the 5 N squeeze (the incremental method one 0.05 N step earlier)."""
    res = max_disturbance(pushing_along_the_chord(1e-4), [1.0, 0.0, 0.0], method, **OPTIONS[method])
    assert res.mode == "separation" and res.limiting_contact == FINGER1
    assert res.alpha_max == pytest.approx(10.0, abs=0.05 + 1e-9)
    assert np.all(np.abs(res.contact_forces) <= 10.0 + 1e-6)  # not the 1e14-1e19 N garbage


# --------------------------------------------------------------------------- too few contacts


@pytest.mark.parametrize("method", METHODS)
def test_one_contact_names_the_unresisted_rotation(method: str) -> None:
    """One point contact on a disc: the disc can spin about the contact point."""
    grasp = Grasp.from_configuration(
        planar_hand(), PAPER_Q, Disc(0.1), Pose(PAPER_CENTRE, np.eye(3)), [FINGER1], gains=5.0
    )
    with pytest.raises(DegenerateGraspError) as info:
        max_disturbance(grasp, [1.0, 0.0, 0.0], method, **OPTIONS[method])
    message = str(info.value)
    assert "1 object motion(s) unresisted by the 1 contacts" in message
    assert "rotation about axis [0.0, 0.0, 1.0] through point [0.1, 0.2732, 0.0]" in message
    motion = np.asarray(info.value.motions)[0]
    # the twist at the disc centre of a spin about the contact (0.1 m to its right):
    # v = ω × (o − c) = ẑ × (−0.1, 0, 0) = (0, −0.1, 0) per unit ω
    np.testing.assert_allclose(motion / motion[5], [0, -0.1, 0, 0, 0, 1], atol=1e-12)
    with pytest.raises(DegenerateGraspError):
        grasp.object_stiffness()


# --------------------------------------------------------------------------- continuation


def _alpha_in(message: str) -> float:
    found = re.search(r"alpha = ([0-9.e+-]+) N", message)
    assert found, message
    return float(found.group(1))


def test_continuation_failure_says_where_and_why() -> None:
    # (max_newton = 1 used to fail here; shorter steps now recover it, and a corrector
    # failure's message is tested in tests/test_solver_robustness.py)
    grasp = paper(weight=False)
    with pytest.raises(SolverError) as info:
        max_disturbance(grasp, D_DOWN_LEFT, max_steps=2)
    message = str(info.value)
    assert "no limit found within 2 continuation steps" in message
    assert 0.0 < _alpha_in(message) < 8.268793 and "raise max_steps" in message


def test_settling_failure_names_the_base_load() -> None:
    with pytest.raises(SolverError, match=r"the base load \(9.81 N\) was not settled within 2"):
        max_disturbance(paper(), D_DOWN_LEFT, max_steps=2)


@pytest.mark.parametrize("size", [0.5, 1.5, 1e6], ids=["0.5", "1.5", "1e6"])
def test_large_continuation_steps_do_not_skip_the_slip(size: float) -> None:
    """With the weight, finger 1's cone margin dips below zero at 2.02 N and comes back
    above it by 3.4 N (on the sticking path). Steps of 0.5 to 1 used to jump over the dip
    and report an 'instability' at 4.335 N; huge steps failed or jumped branches."""
    res = max_disturbance(paper(), D_DOWN_LEFT, step=size, max_step=max(size, 1.0))
    assert res.mode == "slip" and res.limiting_contact == FINGER1
    assert res.alpha_max == pytest.approx(2.022456, abs=1e-6)  # docs/model.md's reference


@pytest.mark.parametrize("method", ["equilibrium", "linear"])
def test_alpha_limit_stops_the_disturbance_not_the_settling(method: str) -> None:
    """alpha_limit below the weight (9.81 N) used to end the settling: 'base_load_not_held'.
    Now the weight settles and the search stops at exactly alpha_limit."""
    res = max_disturbance(paper(), D_DOWN_LEFT, method, alpha_limit=1.0)
    assert res.mode == "search_limit"
    assert res.alpha_max == pytest.approx(1.0, rel=1e-12)


def test_subnormal_direction_components_raise_no_warning() -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        res = max_disturbance(paper(), [1e-308, 1e-308, 0.6], "linear")
    assert np.isfinite(res.alpha_max)


# --------------------------------------------------------------------------- extreme gains

GAINS = np.logspace(-3, 6, 10)  # 1e-3 ... 1e6 N·m/rad


@pytest.mark.slow
@pytest.mark.parametrize("weight", [False, True])
def test_gain_sweep_results_are_finite_and_sensible(weight: bool) -> None:
    gaps = []
    for kp in GAINS:
        grasp = paper(kp=float(kp), weight=weight)
        for method in METHODS:
            res = max_disturbance(grasp, D_DOWN_LEFT, method, **OPTIONS[method])
            for value in (res.alpha_max, res.energy):
                assert np.isfinite(value), (kp, method)
            for arr in (res.displacement, res.q, res.contact_forces, res.pose):
                assert np.all(np.isfinite(arr)), (kp, method)
        eq = max_disturbance(grasp, D_DOWN_LEFT)
        if kp <= 0.5:
            # the 5 N squeeze destabilises soft servos (docs/model.md: below kp ≈ 0.89)
            assert eq.mode == "unstable_at_rest" and eq.alpha_max == 0.0 and eq.energy == 0.0
        if kp >= 1e2:
            lin = max_disturbance(grasp, D_DOWN_LEFT, "linear")
            gaps.append(abs(eq.alpha_max - lin.alpha_max) / lin.alpha_max)
    # stiff servos: the exact model tends to the linear one, the gap falling like 1/kp
    # (measured 1.1e-2 at kp = 100 and 6.5e-7 at 1e6 with the weight)
    assert all(b < a for a, b in itertools.pairwise(gaps))
    assert gaps[-1] < 2e-6
    assert gaps[-2] / gaps[-1] > 5.0


# --------------------------------------------------------------------------- settling


def _three_finger_scene() -> Grasp:
    """A random-hand scene (from tests/test_properties.py's generator) that exposed two
    bugs: its settling step under a 0.5 N side load overshot to 0.528 N and was kept as
    the reference, and coarse steps jumped over the fold at 1.16 N (reporting a slip at
    4.42 N along (−0.997, −0.077, 0))."""
    from test_properties import FingerDraw, Scene, build, prepared

    scene = Scene(
        fingers=(
            FingerDraw((0.1485989101181483, 0.1799640961627627), -3.2123889803846897,
                       (0.0625, 0.03125), (-1.0, -0.5)),
            FingerDraw((-0.10902752336020133, 0.4240460548861884), -1.3679938779914949,
                       (0.0625,) * 4, (-1.0, -1.0, 0.5, 0.25)),
            FingerDraw((-0.0364269879428654, -0.12346114008571563), 1.4764012244017006,
                       (0.0625,) * 4, (-1.0, -1.0, 1.0, -1.0)),
        ),
        centre=(0.0, 0.15),
        radius=0.0625,
        kp=2.0,
        mu=1.0,
        preload=((0.0, 4.5),) * 3,
        gravity=(0.5, 0.0),
    )  # fmt: skip
    return _prepared_grasp(prepared, build, scene)


def _prepared_grasp(prepared: Any, build: Any, scene: Any) -> Grasp:
    import tempfile
    from pathlib import Path

    folder = Path(tempfile.mkdtemp(prefix="pingrasp-edge-"))
    _, grasp = prepared((scene, (0.0, 0.0, 1.0)), folder)
    return grasp


@pytest.mark.parametrize(
    "options", [{}, {"step": 1.0}, {"max_step": 0.1}], ids=["default", "step-1", "max-step-0.1"]
)
def test_the_settled_reference_is_at_the_base_load(options: dict[str, float]) -> None:
    for grasp in (paper(), paper(compliance=1e-3), _three_finger_scene()):
        prep = EquilibriumSolver(grasp, **options).prepare()
        assert prep.reference is not None
        w0 = float(np.linalg.norm(grasp.base_load))
        assert prep.reference.alpha == pytest.approx(w0, rel=1e-12)
        assert float(np.max(np.abs(prep.reference.ev.r))) < 1e-9  # an equilibrium of W0


def test_a_fold_is_not_jumped_over() -> None:
    grasp = _three_finger_scene()
    d = [-0.997019054, -0.0771557215, 0.0]
    dense = max_disturbance(grasp, d, step=0.01, max_step=0.01)
    assert dense.mode == "instability"
    assert dense.alpha_max == pytest.approx(1.1602676, rel=1e-6)  # measured
    for options in ({}, {"max_step": 0.1}):
        res = max_disturbance(grasp, d, **options)  # type: ignore[arg-type]
        assert res.mode == "instability"
        assert res.alpha_max == pytest.approx(dense.alpha_max, rel=1e-7)
        # at a fold α is stationary but the state is not: the energy is located to first
        # order only (measured 1.2e-6 relative between the step sizes)
        assert res.energy == pytest.approx(dense.energy, rel=1e-5)
