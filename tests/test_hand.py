"""Tests of pingrasp.model.hand: loading, finger detection, kinematics, 2nd derivatives, IK."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from pingrasp.exceptions import (
    FingerDetectionError,
    IKError,
    InputError,
    ModelLoadError,
    UnknownNameError,
)
from pingrasp.model.fingers import Finger, FingerSpec
from pingrasp.model.hand import Hand

PLANAR = "planar_two_finger"
ALLEGRO = "allegro_right_hand"
THUMB, INDEX, MIDDLE, RING = "link_15.0_tip", "link_3.0_tip", "link_7.0_tip", "link_11.0_tip"

Q1 = np.array([-np.pi / 6, np.pi / 6, np.pi / 6])
Q2 = np.array([np.pi / 6, -np.pi / 6, -np.pi / 6])
Q_PAPER = np.concatenate([Q1, Q2])

# Allegro right hand, sphere grasps found by experiment (optimisation near mid-range joints).
# The palm faces +x, fingers point +z, the thumb sits on the +y side. Each fingertip sphere
# (radius 0.012 m) touches an object sphere of radius 0.035 m centred at C: the tip centre
# is at C + (0.035 + 0.012) u, the contact point at C + 0.035 u. The directions u lie nearly
# in one plane containing C with C inside their hull, so normal forces can squeeze the object.
SPHERE_RADIUS = 0.035
ALLEGRO_TIP_RADIUS = 0.012
SPHERE_CENTRE_3 = np.array([0.091, 0.041, 0.024])
SPHERE_DIRS_3 = {
    THUMB: (-0.042, 0.528, -0.848),
    INDEX: (-0.052, 0.183, 0.982),
    MIDDLE: (0.102, -0.903, 0.418),
}
SPHERE_CENTRE_4 = np.array([0.090, 0.005, 0.018])
SPHERE_DIRS_4 = {
    THUMB: (-0.160, 0.812, -0.562),
    INDEX: (0.119, 0.883, 0.453),
    MIDDLE: (0.024, -0.112, 0.993),
    RING: (0.119, -0.975, 0.188),
}

# Central differences with h = 1e-6: truncation ~ h² |f'''| ~ 1e-13 and round-off
# ~ 1e-16 |f| / h ~ 1e-11 for |f| ≲ 1 (positions ≲ 0.3 m, forces ≲ 5 N); 1e-8 has margin.
FD_STEP = 1e-6
FD_TOL = 1e-8


@pytest.fixture(scope="module")
def planar() -> Hand:
    return Hand.load(PLANAR)


@pytest.fixture(scope="module")
def allegro() -> Hand:
    return Hand.load(ALLEGRO)


@pytest.fixture(scope="module", params=[PLANAR, ALLEGRO])
def any_hand(request: pytest.FixtureRequest) -> Hand:
    return Hand.load(request.param)


def random_configurations(hand: Hand, rng: np.random.Generator, n: int) -> list[np.ndarray]:
    lo, hi = hand.lower_limits, hand.upper_limits
    lo = np.where(np.isfinite(lo), lo, -np.pi)
    hi = np.where(np.isfinite(hi), hi, np.pi)
    return [hand.from_tangent(rng.uniform(lo, hi)) for _ in range(n)]


def displaced(hand: Hand, q: np.ndarray, i: int, h: float) -> np.ndarray:
    dv = np.zeros(hand.nv)
    dv[i] = h
    return np.asarray(pin.integrate(hand.model, q, dv))


def mid_range(hand: Hand) -> np.ndarray:
    """Half-closed hand: every joint at the middle of its range."""
    return hand.from_tangent(0.5 * (hand.lower_limits + hand.upper_limits))


def within_limits(hand: Hand, q: np.ndarray) -> bool:
    v = hand.to_tangent(q)
    # 1e-12 rad: clamping is exact, this only absorbs the integrate/difference round trip
    return bool(np.all(v >= hand.lower_limits - 1e-12) and np.all(v <= hand.upper_limits + 1e-12))


def sphere_targets(centre: np.ndarray, dirs: dict[str, tuple[float, float, float]]) -> dict:
    r = SPHERE_RADIUS + ALLEGRO_TIP_RADIUS
    return {n: centre + r * np.asarray(u) / np.linalg.norm(u) for n, u in dirs.items()}


# --------------------------------------------------------------------------- planar hand
def test_planar_hand_structure(planar: Hand) -> None:
    assert planar.nq == planar.nv == 6
    assert planar.finger_names == ["finger1_tip", "finger2_tip"]
    for f in planar.fingers:
        assert isinstance(f, Finger)
        assert f.tip_radius == 0.0
        assert f.tip_center == (0.0, 0.0, 0.0)
        assert len(f.v_indices) == 3
    assert planar.finger("finger1_tip").v_indices == (0, 1, 2)
    assert planar.finger("finger2_tip").v_indices == (3, 4, 5)


def test_planar_tip_positions_match_paper(planar: Hand) -> None:
    y = (1.0 + np.sqrt(3.0)) / 10.0  # 0.1 (cos30 + 1 + cos30) = 0.2732050808
    p1 = planar.tip_center(Q_PAPER, planar.finger("finger1_tip"))
    p2 = planar.tip_center(Q_PAPER, planar.finger("finger2_tip"))
    # 1e-12 m: forward kinematics of three 0.1 m links, a few ulps of 0.3 m
    np.testing.assert_allclose(p1, [0.1, y, 0.0], rtol=0, atol=1e-12)
    np.testing.assert_allclose(p2, [-0.1, y, 0.0], rtol=0, atol=1e-12)
    assert y == pytest.approx(0.2732050808, abs=1e-10)


def test_neutral_and_tangent_round_trip(any_hand: Hand) -> None:
    rng = np.random.default_rng(11)
    for q in random_configurations(any_hand, rng, 3):
        # 1e-12: integrate/difference of revolute joints is exact up to round-off
        np.testing.assert_allclose(any_hand.from_tangent(any_hand.to_tangent(q)), q, atol=1e-12)
    assert any_hand.neutral().shape == (any_hand.nq,)


# ------------------------------------------------------------------------- Jacobians (FD)
def test_point_jacobians_match_finite_differences(any_hand: Hand) -> None:
    rng = np.random.default_rng(2024)
    for q in random_configurations(any_hand, rng, 4):
        for finger in any_hand.fingers:
            local = rng.uniform(-0.02, 0.02, 3)
            p, jv, jw = any_hand.point_jacobians(q, finger, local)
            assert jv.shape == jw.shape == (3, any_hand.nv)
            np.testing.assert_allclose(p, any_hand.point_position(q, finger, local), atol=0)
            jv_fd = np.zeros_like(jv)
            jw_fd = np.zeros_like(jw)
            for i in range(any_hand.nv):
                qp = displaced(any_hand, q, i, FD_STEP)
                qm = displaced(any_hand, q, i, -FD_STEP)
                jv_fd[:, i] = (
                    any_hand.point_position(qp, finger, local)
                    - any_hand.point_position(qm, finger, local)
                ) / (2 * FD_STEP)
                rp = any_hand.frame_placement(qp, finger.tip_frame_id).rotation
                rm = any_hand.frame_placement(qm, finger.tip_frame_id).rotation
                # world-axis angular velocity: R(q+h) ≈ exp(h [ω]) R(q-h) ... / 2h
                jw_fd[:, i] = pin.log3(rp @ rm.T) / (2 * FD_STEP)
            np.testing.assert_allclose(jv, jv_fd, rtol=0, atol=FD_TOL)
            np.testing.assert_allclose(jw, jw_fd, rtol=0, atol=FD_TOL)
            # a finger's point is moved only by its own joints
            others = np.setdiff1d(np.arange(any_hand.nv), finger.v_indices)
            assert np.all(jv[:, others] == 0.0) and np.all(jw[:, others] == 0.0)


def test_planar_jacobian_stays_in_plane(planar: Hand) -> None:
    _, jv, jw = planar.point_jacobians(Q_PAPER, planar.fingers[0], [0.01, 0.0, 0.0])
    assert np.all(jv[2] == 0.0)
    np.testing.assert_allclose(jw[:2], 0.0, atol=1e-15)  # axes are exactly +z
    np.testing.assert_allclose(jw[2, :3], 1.0, atol=1e-15)


# ------------------------------------------------------------------------- second derivative
def ancestor_reference(hand: Hand) -> np.ndarray:
    """anc[i, j]: dof i comes strictly before dof j on some finger chain (root first)."""
    anc = np.zeros((hand.nv, hand.nv), dtype=bool)
    for f in hand.fingers:
        for a, i in enumerate(f.v_indices):
            for j in f.v_indices[a + 1 :]:
                anc[i, j] = True
    return anc


def test_strict_ancestors_allegro(allegro: Hand) -> None:
    anc = allegro.strict_ancestors()
    assert anc.shape == (allegro.nv, allegro.nv) and anc.dtype == bool

    def dof(name: str) -> int:
        return allegro.joint_names.index(name)

    assert anc[dof("joint_0.0"), dof("joint_3.0")]
    assert not anc[dof("joint_3.0"), dof("joint_0.0")]
    assert not anc[dof("joint_0.0"), dof("joint_4.0")]
    assert not anc[dof("joint_0.0"), dof("joint_0.0")]
    np.testing.assert_array_equal(anc, ancestor_reference(allegro))


def test_strict_ancestors_planar(planar: Hand) -> None:
    np.testing.assert_array_equal(planar.strict_ancestors(), ancestor_reference(planar))
    assert planar.strict_ancestors().sum() == 6  # 3 pairs per 3-joint finger


def force_hessian(jv: np.ndarray, jw: np.ndarray, lam: np.ndarray, anc: np.ndarray) -> np.ndarray:
    """K[j, i] = d(Jv(q)ᵀ λ)_j / dq_i for a constant world force λ on the point."""
    nv = jv.shape[1]
    k = np.zeros((nv, nv))
    for j in range(nv):
        for i in range(nv):
            if anc[i, j]:
                k[j, i] = jv[:, j] @ np.cross(lam, jw[:, i])
            else:
                k[j, i] = jv[:, i] @ np.cross(lam, jw[:, j])
    return k


def test_second_derivative_identity(any_hand: Hand) -> None:
    rng = np.random.default_rng(7)
    anc = any_hand.strict_ancestors()
    for q in random_configurations(any_hand, rng, 3):
        for finger in any_hand.fingers:
            local = rng.uniform(-0.02, 0.02, 3)
            lam = rng.normal(0.0, 3.0, 3)
            _, jv, jw = any_hand.point_jacobians(q, finger, local)
            k = force_hessian(jv, jw, lam, anc)
            k_fd = np.zeros_like(k)
            for i in range(any_hand.nv):
                _, jv_p, _ = any_hand.point_jacobians(
                    displaced(any_hand, q, i, FD_STEP), finger, local
                )
                _, jv_m, _ = any_hand.point_jacobians(
                    displaced(any_hand, q, i, -FD_STEP), finger, local
                )
                k_fd[:, i] = (jv_p.T @ lam - jv_m.T @ lam) / (2 * FD_STEP)
            np.testing.assert_allclose(k, k_fd, rtol=0, atol=FD_TOL)
            # it is the Hessian of λ·p(q): symmetric (exactly, by construction of the formula)
            np.testing.assert_allclose(k, k.T, rtol=0, atol=1e-15)


# ------------------------------------------------------------------------------ Allegro
def test_allegro_finger_detection(allegro: Hand) -> None:
    assert allegro.nv == 16
    assert sorted(allegro.finger_names) == sorted([INDEX, MIDDLE, RING, THUMB])
    for f in allegro.fingers:
        assert f.tip_radius == pytest.approx(ALLEGRO_TIP_RADIUS, abs=1e-12)  # read from URDF
        assert len(f.v_indices) == 4
    assert allegro.finger(INDEX).joint_names == ("joint_0.0", "joint_1.0", "joint_2.0", "joint_3.0")
    # the fingers do not share joints
    used = [i for f in allegro.fingers for i in f.v_indices]
    assert sorted(used) == list(range(16))


def test_allegro_left_hand_loads() -> None:
    left = Hand.load("allegro_left_hand")
    assert len(left.fingers) == 4
    assert all(f.tip_radius == pytest.approx(ALLEGRO_TIP_RADIUS, abs=1e-12) for f in left.fingers)


@pytest.mark.parametrize(
    ("centre", "dirs"),
    [(SPHERE_CENTRE_3, SPHERE_DIRS_3), (SPHERE_CENTRE_4, SPHERE_DIRS_4)],
    ids=["thumb-index-middle", "four-fingers"],
)
@pytest.mark.parametrize("start", ["half-closed", "neutral"])
def test_allegro_sphere_ik(allegro: Hand, centre: np.ndarray, dirs: dict, start: str) -> None:
    targets = sphere_targets(centre, dirs)
    q_start = mid_range(allegro) if start == "half-closed" else allegro.neutral()
    res = allegro.inverse_kinematics(targets, q_start)
    assert res.success
    assert res.residual < 1e-6  # brief: 1 µm; the solver reaches ~1e-12 m
    assert within_limits(allegro, res.q)
    for name, target in targets.items():
        finger = allegro.finger(name)
        tip = allegro.tip_center(res.q, finger)
        # 1e-6 m: same bound as the residual
        np.testing.assert_allclose(tip, target, atol=1e-6)
        assert np.linalg.norm(tip - centre) == pytest.approx(
            SPHERE_RADIUS + finger.tip_radius, abs=1e-6
        )
    # fingers without a target keep their start values
    moved = {i for n in targets for i in allegro.finger(n).v_indices}
    still = [i for i in range(allegro.nv) if i not in moved]
    np.testing.assert_array_equal(res.q[still], q_start[still])
    # solve_ik gives the same configuration
    np.testing.assert_allclose(allegro.solve_ik(targets, q_start), res.q, atol=0)


def test_allegro_ik_is_first_order_minimum_change(allegro: Hand) -> None:
    """At the solution, q - q_start is orthogonal to the null space of the point Jacobian."""
    targets = sphere_targets(SPHERE_CENTRE_3, SPHERE_DIRS_3)
    q_start = mid_range(allegro)
    res = allegro.inverse_kinematics(targets, q_start)
    assert res.success
    used = sorted({i for n in targets for i in allegro.finger(n).v_indices})
    jac = np.vstack(
        [allegro.point_jacobians(res.q, allegro.finger(n), (0, 0, 0))[1] for n in targets]
    )
    jac = jac[:, used]
    dv = (allegro.to_tangent(res.q) - allegro.to_tangent(q_start))[used]
    null = np.linalg.svd(jac)[2][jac.shape[0] :]  # 12 dofs, 9 rows of full rank
    assert null.shape == (3, 12)
    assert np.linalg.norm(dv) > 0.1  # a real move, not a trivial one
    # 1e-7 rad: the solver stops when the null-space pull is below 1e-9 rad
    assert np.linalg.norm(null @ dv) < 1e-7


def test_allegro_ik_unreachable_raises_with_residual(allegro: Hand) -> None:
    q_start = mid_range(allegro)
    far = allegro.tip_center(q_start, allegro.finger(INDEX)) + np.array([1.0, 0.0, 0.0])
    res = allegro.inverse_kinematics({INDEX: far}, q_start)
    assert not res.success
    assert 0.7 < res.residual < 1.0  # a ~0.15 m finger cannot cover most of 1 m
    assert within_limits(allegro, res.q)
    with pytest.raises(IKError) as info:
        allegro.solve_ik({INDEX: far}, q_start)
    err = info.value
    assert err.residual == pytest.approx(res.residual, rel=1e-6)
    assert f"{err.residual:.3g}" in str(err)
    assert "residual" in str(err)
    assert err.q is not None and within_limits(allegro, np.asarray(err.q))


# ----------------------------------------------------------------------------- planar IK
def planar_finger1_solutions(target: np.ndarray, n: int = 20001) -> np.ndarray:
    """All joint solutions (within ±2.0944) of finger 1 reaching a point, sampled in φ.

    Finger 1: base (0.1, 0), links 0.1 m; link k points along (-sin Θk, cos Θk), Θk the
    cumulative angle. φ is the direction of the last link.
    """
    base, length = np.array([0.1, 0.0]), 0.1
    sols = []
    for phi in np.linspace(-np.pi, np.pi, n):
        wrist = target[:2] - length * np.array([-np.sin(phi), np.cos(phi)]) - base
        d2 = wrist @ wrist
        c2 = (d2 - 2 * length**2) / (2 * length**2)
        if abs(c2) > 1:
            continue
        psi = np.arctan2(-wrist[0], wrist[1])
        for t2 in (np.arccos(c2), -np.arccos(c2)):
            t1 = psi - t2 / 2
            t3 = phi - t1 - t2
            sol = np.angle(np.exp(1j * np.array([t1, t2, t3])))
            sols.append(sol)
    out = np.array(sols)
    return out[np.all(np.abs(out) <= 2.0944, axis=1)]


def test_planar_ik_minimum_joint_change(planar: Hand) -> None:
    finger = planar.finger("finger1_tip")
    target = planar.tip_center(Q_PAPER, finger) + np.array([0.01, -0.02, 0.0])
    res = planar.inverse_kinematics({finger.name: target}, Q_PAPER)
    assert res.success and res.residual < 1e-9
    dist = np.linalg.norm(res.q[:3] - Q1)
    # another solution, from a start with the elbow bent the other way
    other_start = Q_PAPER.copy()
    other_start[:3] = (0.6, -0.6, -0.9)
    other = planar.inverse_kinematics({finger.name: target}, other_start)
    assert other.success
    assert np.linalg.norm(other.q[:3] - res.q[:3]) > 0.5  # really a different solution
    assert dist < np.linalg.norm(other.q[:3] - Q1)
    # against the whole (sampled) solution set: the IK finds the closest one
    sols = planar_finger1_solutions(target)
    for s in sols[::500]:  # the sampler is right
        # 1e-12 m: forward kinematics round-off
        np.testing.assert_allclose(
            planar.tip_center(np.concatenate([s, Q2]), finger), target, atol=1e-12
        )
    best = np.min(np.linalg.norm(sols - Q1, axis=1))
    # φ grid step 3e-4 rad: the sampled minimum exceeds the true one by ≲ 1e-7 rad
    assert dist <= best + 1e-9
    assert best - dist < 1e-6
    # finger 2 untouched
    np.testing.assert_array_equal(res.q[3:], Q2)


@pytest.mark.parametrize("start", [np.zeros(6), np.full(6, 2.0), -Q_PAPER])
def test_planar_ik_from_far_starts(planar: Hand, start: np.ndarray) -> None:
    finger = planar.finger("finger1_tip")
    target = np.array([0.05, 0.22, 0.0])
    res = planar.inverse_kinematics({finger.name: target}, start)
    assert res.success and res.residual < 1e-9
    assert within_limits(planar, res.q)


def test_planar_ik_out_of_plane_target_reports_residual(planar: Hand) -> None:
    finger = planar.finger("finger1_tip")
    target = planar.tip_center(Q_PAPER, finger) + np.array([0.0, 0.0, 0.01])
    res = planar.inverse_kinematics({finger.name: target}, Q_PAPER)
    assert not res.success
    assert res.residual == pytest.approx(0.01, abs=1e-9)  # only z is out of reach


def test_ik_two_fingers_and_local_points(planar: Hand) -> None:
    local = {"finger1_tip": np.array([0.0, -0.01, 0.0]), "finger2_tip": np.zeros(3)}
    targets = {
        "finger1_tip": np.array([0.09, 0.25, 0.0]),
        "finger2_tip": np.array([-0.1, 0.26, 0.0]),
    }
    res = planar.inverse_kinematics(targets, Q_PAPER, local_points=local)
    assert res.success
    for name, target in targets.items():
        p = planar.point_position(res.q, planar.finger(name), local[name])
        np.testing.assert_allclose(p, target, atol=1e-9)  # the default tolerance


# ---------------------------------------------------------------------------------- errors
def test_unknown_hand_name_lists_valid_names() -> None:
    with pytest.raises(UnknownNameError) as info:
        Hand.load("allegro_hand")
    msg = str(info.value)
    for name in (PLANAR, ALLEGRO, "allegro_left_hand"):
        assert name in msg
    assert "allegro_hand" in msg


def test_missing_urdf_file(tmp_path: Path) -> None:
    with pytest.raises(ModelLoadError, match="not found"):
        Hand.load(tmp_path / "missing.urdf")


def test_invalid_xml(tmp_path: Path) -> None:
    path = tmp_path / "broken.urdf"
    path.write_text('<robot name="x"><link name="a"/><joint name="j" type="revolute"')
    with pytest.raises(ModelLoadError) as info:
        Hand.load(path)
    assert "\n" not in str(info.value)
    assert "broken.urdf" in str(info.value)


def test_unknown_fingertip_frame_lists_frames() -> None:
    with pytest.raises(UnknownNameError) as info:
        Hand.load(PLANAR, fingers=["finger3_tip"])
    assert "finger1_tip" in str(info.value) and "finger2_tip" in str(info.value)
    assert info.value.name == "finger3_tip"


def test_urdf_without_moving_joints(tmp_path: Path) -> None:
    path = tmp_path / "rigid.urdf"
    path.write_text(
        '<?xml version="1.0"?>\n<robot name="rigid"><link name="palm"/><link name="tip"/>'
        '<joint name="j" type="fixed"><parent link="palm"/><child link="tip"/>'
        '<origin xyz="0 0 0.1"/></joint></robot>\n'
    )
    with pytest.raises(FingerDetectionError):
        Hand.load(path)
    with pytest.raises(FingerDetectionError):
        Hand.load(path, fingers=["tip"])


def test_explicit_finger_specs(planar: Hand) -> None:
    hand = Hand.load(PLANAR, fingers=[FingerSpec("finger2_tip", name="left", tip_radius=0.01)])
    assert hand.finger_names == ["left"]
    assert hand.finger("left").tip_radius == 0.01
    with pytest.raises(UnknownNameError, match="left"):
        hand.finger("right")


@pytest.mark.parametrize(
    "q",
    [np.zeros(5), np.zeros(7), np.zeros((1, 6)), np.array([0, 0, np.nan, 0, 0, 0])],
    ids=["short", "long", "2d", "nan"],
)
def test_bad_configuration(planar: Hand, q: np.ndarray) -> None:
    finger = planar.fingers[0]
    planar.point_position(np.zeros(6), finger, np.zeros(3))  # warm the cache
    with pytest.raises(InputError, match="q"):
        planar.check_configuration(q)
    with pytest.raises(InputError):
        planar.point_position(q, finger, np.zeros(3))
    with pytest.raises(InputError):
        planar.point_jacobians(q, finger, np.zeros(3))
    with pytest.raises(InputError, match="q_start"):
        planar.inverse_kinematics({finger.name: np.zeros(3)}, q)


def test_bad_ik_targets(planar: Hand) -> None:
    with pytest.raises(UnknownNameError, match="finger1_tip"):
        planar.inverse_kinematics({"finger9": np.zeros(3)}, Q_PAPER)
    with pytest.raises(InputError, match=re.escape("targets.finger1_tip")):
        planar.inverse_kinematics({"finger1_tip": np.zeros(2)}, Q_PAPER)
    with pytest.raises(InputError):
        planar.inverse_kinematics({"finger1_tip": [np.nan, 0, 0]}, Q_PAPER)
