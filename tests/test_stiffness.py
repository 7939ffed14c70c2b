"""Tests of pingrasp.model.stiffness (and the Grasp stiffness methods): Kc, Ko, Co, invariances."""

from __future__ import annotations

import dataclasses
import math
import re
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from canonical import (
    FINGER1,
    FINGER2,
    SPHERE_RADIUS,
    allegro,
    paper,
    planar_hand,
)

from pingrasp.exceptions import DegenerateGraspError, InputError
from pingrasp.model import stiffness as st
from pingrasp.model.catalogue import example_robot_data_share, shipped_urdf
from pingrasp.model.grasp import Grasp
from pingrasp.model.hand import Hand
from pingrasp.model.objects import Disc, Pose, Sphere
from pingrasp.paper.casestudy import PAPER_CENTRE, PAPER_Q, PAPER_RADIUS

LINK = 0.1  # link length of the paper's planar hand [m]
BASES = {FINGER1: np.array([0.1, 0.0]), FINGER2: np.array([-0.1, 0.0])}
MODEL_KO = np.array([[125.5634, 0.0, -34.3046], [0.0, 2937.2183, 0.0], [-34.3046, 0.0, 29.3722]])
MIRROR = np.diag([-1.0, 1.0, -1.0])  # x -> -x in (x, y, θz)


def rel_close(a: np.ndarray, b: np.ndarray, rtol: float) -> None:
    """Matrices equal to rtol relative to the largest entry of b (zeros entries included)."""
    np.testing.assert_allclose(a, b, rtol=0, atol=rtol * float(np.max(np.abs(b))))


def rz2(theta: float) -> np.ndarray:
    c, s = math.cos(theta), math.sin(theta)
    return np.array([[c, -s], [s, c]])


# ---------------------------------------------------------------- closed-form planar hand
def finger_tip_and_jacobian(base: np.ndarray, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Tip (2,) and tip Jacobian (2, 3) of a 3-link planar finger, in closed form.

    Zero angles point +y, angles add up along the chain (absolute angle Θi = q1 + ... + qi),
    link i points along (-sin Θi, cos Θi); d tip / d qj = L Σ_{i>=j} (-cos Θi, -sin Θi).
    """
    theta = np.cumsum(q)
    tip = base + LINK * np.array([-np.sin(theta).sum(), np.cos(theta).sum()])
    jac = np.zeros((2, 3))
    for j in range(3):
        jac[:, j] = LINK * np.array([-np.cos(theta[j:]).sum(), -np.sin(theta[j:]).sum()])
    return tip, jac


def closed_form_planar(
    q: np.ndarray, centre: np.ndarray, gains: np.ndarray, cs: np.ndarray
) -> dict[str, np.ndarray]:
    """G, J_c, Kc and Ko of a two-finger planar grasp of a disc, from first principles.

    Args:
        q: joints (6,), finger 1 then finger 2.
        centre: disc centre (2,).
        gains: kp per joint (6,).
        cs: (cs_t, cs_n) per contact, shape (2, 2).
    """
    g_blocks, jc_rows = [], []
    jac_full = np.zeros((4, 6))
    for k, name in enumerate((FINGER1, FINGER2)):
        tip, jac = finger_tip_and_jacobian(BASES[name], q[3 * k : 3 * k + 3])
        n = (centre - tip) / np.linalg.norm(centre - tip)  # inward normal
        t = np.array([-n[1], n[0]])  # Rz(+90°) n
        rot = np.column_stack([t, n])
        arm = tip - centre
        perp = np.array([-arm[1], arm[0]])
        g_blocks.append(np.vstack([rot, perp @ rot]))
        jac_full[2 * k : 2 * k + 2, 3 * k : 3 * k + 3] = jac
        jc_rows.append(rot.T @ jac_full[2 * k : 2 * k + 2])
    g = np.hstack(g_blocks)
    jc = np.vstack(jc_rows)
    c = np.diag(cs.ravel()) + jc @ np.diag(1.0 / gains) @ jc.T
    kc = np.linalg.inv(c)
    return {"G": g, "Jc": jc, "C": c, "Kc": kc, "Ko": g @ kc @ g.T}


def test_paper_ko_matches_model_md() -> None:
    ko = paper(weight=False).object_stiffness()
    assert ko.shape == (3, 3)
    # docs/model.md gives 4 decimals: the entries agree to half a unit of the last one
    np.testing.assert_allclose(ko, MODEL_KO, rtol=0, atol=5e-5)
    # the weight is a base load; it does not enter the structural stiffness
    np.testing.assert_array_equal(paper(weight=True).object_stiffness(), ko)


@pytest.mark.parametrize(
    ("contact_angle", "compliance"),
    [(0.0, 0.0), (0.0, (1e-3, 3e-3)), (-0.3, 0.0), (0.15, (2e-3, 5e-4))],
)
def test_planar_stiffness_matches_closed_form(
    contact_angle: float, compliance: float | tuple[float, float]
) -> None:
    grasp = paper(contact_angle=contact_angle, compliance=compliance, weight=False)
    q = np.asarray(grasp.q)
    if contact_angle == 0.0:
        np.testing.assert_array_equal(q, PAPER_Q)
    cs = np.broadcast_to(np.asarray(compliance, dtype=float), (2, 2))
    ref = closed_form_planar(q, PAPER_CENTRE[:2], np.full(6, 5.0), cs)
    # 1e-9 relative: two independent float evaluations of the same formulas; the only
    # difference is round-off amplified by cond(C) ≲ 1e3
    rel_close(grasp.grasp_map(), ref["G"], 1e-9)
    rel_close(grasp.hand_jacobian(), ref["Jc"], 1e-9)
    rel_close(grasp.contact_compliance(), ref["C"], 1e-9)
    rel_close(grasp.contact_stiffness(), ref["Kc"], 1e-9)
    rel_close(grasp.object_stiffness(), ref["Ko"], 1e-9)


def test_paper_ko_is_symmetric_positive_definite() -> None:
    ko = paper().object_stiffness()
    np.testing.assert_array_equal(ko, ko.T)
    assert np.all(np.linalg.eigvalsh(ko) > 1.0)  # smallest ≈ 19 N·m/rad, far from 0


def test_paper_ko_with_isotropic_fingertip_compliance() -> None:
    ko = paper(compliance=1e-3).object_stiffness()
    # reference values (from an independent toolbox) to 10 significant digits
    assert ko[0, 0] == pytest.approx(96.80423079, rel=1e-8)
    assert ko[2, 2] == pytest.approx(11.80639154, rel=1e-8)
    # the normal directions: series springs 1/(1/kn_hand + cs)
    assert ko[1, 1] < paper().object_stiffness()[1, 1]


def test_paper_ko_scales_with_gains() -> None:
    """With rigid fingertips Kc = (J Cq Jᵀ)⁻¹ is linear in kp."""
    rel_close(paper(kp=2.0).object_stiffness(), 0.4 * paper(kp=5.0).object_stiffness(), 1e-12)


# ------------------------------------------------------------------------ Cholesky solve
def test_contact_stiffness_cholesky_equals_inverse() -> None:
    rng = np.random.default_rng(5)
    jc = rng.normal(scale=0.05, size=(9, 16))
    cq = st.joint_compliance(rng.uniform(1.0, 10.0, 16))
    cs = st.contact_compliance_matrix(rng.uniform(1e-4, 1e-3, (3, 3)))
    kc = st.contact_stiffness(jc, cq, cs)
    ref = np.linalg.inv(cs + jc @ cq @ jc.T)
    # 1e-12 relative: both are backward stable; cond(C) ≈ 1e2 here
    rel_close(kc, ref, 1e-12)
    for grasp in (paper(), paper(compliance=1e-3), allegro(3), allegro(4)):
        c = grasp.contact_compliance()
        # cond(C) ≲ 1e3 for these grasps: 1e-12 relative holds with margin
        assert np.linalg.cond(c) < 1e4
        rel_close(grasp.contact_stiffness(), np.linalg.inv(c), 1e-12)


def test_joint_and_contact_compliance_matrices() -> None:
    np.testing.assert_array_equal(st.joint_compliance([2.0, 4.0]), np.diag([0.5, 0.25]))
    np.testing.assert_array_equal(
        st.contact_compliance_matrix([[1e-3, 2e-3], [3e-3, 0.0]]), np.diag([1e-3, 2e-3, 3e-3, 0.0])
    )
    for bad in ([1.0, 0.0], [1.0, -2.0], [np.nan, 1.0], 3.0):
        with pytest.raises(InputError) as info:
            st.joint_compliance(bad)
        assert info.value.field == "gains"
    for bad_cs in ([[1e-3, -1e-3]], [1e-3, 1e-3], [[np.inf, 0.0]]):
        with pytest.raises(InputError) as info:
            st.contact_compliance_matrix(bad_cs)
        assert info.value.field == "compliance"


# ----------------------------------------------------------- rigid directions (Cs = 0)
def stretched_grasp(compliance: float | tuple[float, float] = 0.0) -> Grasp:
    """Finger 1 stretched straight up (all joints 0) under a disc resting on its tip."""
    hand = planar_hand()
    q = np.array([0.0, 0.0, 0.0, *PAPER_Q[3:]])
    tip = hand.tip_center(q, hand.finger(FINGER1))
    np.testing.assert_allclose(tip, [0.1, 0.3, 0.0], atol=1e-15)
    return Grasp.from_configuration(
        hand,
        q,
        Disc(0.05),
        Pose(tip + np.array([0.0, 0.05, 0.0]), np.eye(3)),
        [FINGER1],
        gains=5.0,
        compliance=compliance,
    )


def test_stretched_finger_is_rigid_radially() -> None:
    grasp = stretched_grasp()
    jc = grasp.hand_jacobian()
    # the tip cannot move along the finger: the normal row of J_c vanishes
    np.testing.assert_allclose(jc[1], 0.0, atol=1e-15)
    with pytest.raises(DegenerateGraspError, match="singular") as info:
        grasp.contact_stiffness()
    motions = np.asarray(info.value.motions)
    assert motions.shape == (1, 2)
    np.testing.assert_allclose(np.abs(motions[0]), [0.0, 1.0], atol=1e-12)  # the n component
    with pytest.raises(DegenerateGraspError):
        st.contact_stiffness(jc, grasp.joint_compliance(), np.zeros((2, 2)))


def test_stretched_finger_with_compliant_tip() -> None:
    """With Cs > 0 the rigid direction gets exactly the fingertip's stiffness 1/cs_n."""
    grasp = stretched_grasp(compliance=(1e-3, 2e-3))
    kc = grasp.contact_stiffness()
    assert kc[1, 1] == pytest.approx(500.0, rel=1e-12)
    assert kc[0, 1] == pytest.approx(0.0, abs=1e-9)
    # tangential: series of the fingertip and the servo springs (J_t Cq J_tᵀ = Σ j²/kp)
    jt = grasp.hand_jacobian()[0]
    assert kc[0, 0] == pytest.approx(1.0 / (1e-3 + jt @ jt / 5.0), rel=1e-12)


def rigid_two_finger_grasp(compliance: float) -> Grasp:
    """Finger 1 stretched toward −x touching a disc's right side; finger 2 on its top."""
    hand = planar_hand()
    q = np.array([np.pi / 2, 0.0, 0.0, *PAPER_Q[3:]])
    tip1 = hand.tip_center(q, hand.finger(FINGER1))
    np.testing.assert_allclose(tip1, [-0.2, 0.0, 0.0], atol=1e-15)
    radius = 0.05
    centre = tip1 - [radius, 0.0, 0.0]
    q = hand.solve_ik({FINGER2: centre + np.array([0.0, radius, 0.0])}, q, tol=1e-12)
    return Grasp.from_configuration(
        hand,
        q,
        Disc(radius),
        Pose(centre, np.eye(3)),
        [FINGER1, FINGER2],
        gains=5.0,
        compliance=compliance,
        squeeze=1.0,
    )


def test_object_compliance_handles_rigid_directions() -> None:
    rigid = rigid_two_finger_grasp(0.0)
    rigid.check_resisted()  # every motion is resisted; only C is singular
    with pytest.raises(DegenerateGraspError):
        rigid.object_stiffness()
    co = rigid.object_compliance()
    assert np.all(np.linalg.eigvalsh(co) > 0)
    # the rigid answer is the limit of slightly compliant tips, Co(cs) = Co(0) + O(cs):
    # with Kc existing, Co(cs) = inv(Ko(cs)); the gap shrinks linearly with cs
    gaps = []
    for cs in (1e-7, 1e-9):
        soft = rigid_two_finger_grasp(cs)
        co_soft = np.linalg.inv(soft.object_stiffness())
        gaps.append(float(np.max(np.abs(co_soft - co)) / np.max(np.abs(co))))
        # saddle-point and inverse forms agree: 1e-6 relative covers inv() of a Ko whose
        # condition number is ≈ 1/cs
        rel_close(soft.object_compliance(), co_soft, 1e-6)
    assert gaps[1] < 1e-6
    assert gaps[0] / gaps[1] == pytest.approx(100.0, rel=0.01)


def test_saddle_solve_matches_stiffness_form() -> None:
    grasp = paper(compliance=1e-3)
    g, c, kc = grasp.grasp_map(), grasp.contact_compliance(), grasp.contact_stiffness()
    ko = grasp.object_stiffness()
    w = np.random.default_rng(6).normal(size=(4, 3))
    dx, dphi = st.saddle_solve(g, c, w)
    # 1e-10 relative: two linear solves of a system with cond ≈ 1e3
    rel_close(dx, np.linalg.solve(ko, w.T).T, 1e-10)
    rel_close(dphi, -(kc @ g.T @ dx.T).T, 1e-10)
    # equilibrium and compatibility hold
    np.testing.assert_allclose(g @ dphi.T + w.T, 0.0, atol=1e-10)
    rel_close(grasp.object_compliance(), np.linalg.inv(ko), 1e-10)


def test_unresisted_motion_of_a_single_contact() -> None:
    """One planar contact resists two motions; the third is a rotation about the contact."""
    hand = planar_hand()
    grasp = Grasp.from_configuration(
        hand, PAPER_Q, Disc(PAPER_RADIUS), Pose(PAPER_CENTRE, np.eye(3)), [FINGER1]
    )
    motions = grasp.unresisted_motions()
    assert motions.shape == (1, 6)
    v, w = motions[0, :3], motions[0, 3:]
    point = grasp.contact_points()[0]
    # the contact point does not move: v + ω × (c − o) = 0
    np.testing.assert_allclose(v + np.cross(w, point - grasp.pose.position), 0.0, atol=1e-12)
    assert abs(w[2]) > 0.5
    with pytest.raises(DegenerateGraspError, match=r"rotation about axis .* through point") as info:
        grasp.object_stiffness()
    assert "[0.1, 0.2732, 0.0]" in str(info.value)
    np.testing.assert_allclose(np.asarray(info.value.motions), motions, atol=0)
    assert paper().unresisted_motions().shape == (0, 6)


# ------------------------------------------------------------------------- invariance
def transformed_planar_urdf(tmp_path: Path, theta: float, shift: np.ndarray) -> Path:
    """The paper hand with both finger bases moved by the rigid motion (Rz(θ), shift)."""
    text = shipped_urdf("planar_two_finger").read_text()
    for name, base in BASES.items():
        joint = name.replace("tip", "joint1")
        new = rz2(theta) @ base + shift
        pattern = rf'(<joint name="{joint}".*?<origin )xyz="[^"]*" rpy="[^"]*"'
        text, count = re.subn(
            pattern,
            rf'\1xyz="{float(new[0])!r} {float(new[1])!r} 0" rpy="0 0 {theta!r}"',
            text,
            flags=re.S,
        )
        assert count == 1
    path = tmp_path / "planar_moved.urdf"
    path.write_text(text)
    return path


@pytest.mark.parametrize(("theta", "shift"), [(0.7, (0.3, -0.2)), (-2.5, (-1.0, 0.4))])
def test_planar_ko_transforms_under_rigid_motion(
    tmp_path: Path, theta: float, shift: tuple[float, float]
) -> None:
    base = paper(contact_angle=0.15, compliance=(1e-3, 3e-3), weight=False)
    gains = np.array([1.0, 2.0, 3.0, 4.0, 5.0, 6.0])
    base = base.replace(gains=gains)  # uneven gains: no accidental symmetry
    hand = Hand.from_urdf(transformed_planar_urdf(tmp_path, theta, np.asarray(shift)))
    r3 = np.eye(3)
    r3[:2, :2] = rz2(theta)
    centre = r3 @ base.pose.position + [*shift, 0.0]
    moved = Grasp.from_configuration(
        hand,
        base.q,
        Disc(PAPER_RADIUS),
        Pose(centre, r3),
        base.fingers,
        gains=gains,
        compliance=(1e-3, 3e-3),
        preload=[c.preload[[0, 2]] for c in base.contacts],
    )
    # contacts and frames move with the scene
    np.testing.assert_allclose(
        moved.contact_points(), base.contact_points() @ r3.T + [*shift, 0.0], atol=1e-12
    )
    np.testing.assert_allclose(moved.contact_frames(), r3 @ base.contact_frames(), atol=1e-12)
    # (x, y) rotate, θz does not; moments about the moving object origin are unchanged
    rot = np.eye(3)
    rot[:2, :2] = rz2(theta)
    ko, ko_moved = base.object_stiffness(), moved.object_stiffness()
    # 1e-9 relative: same computation in rotated coordinates, round-off × cond(C) ≲ 1e3
    rel_close(ko_moved, rot @ ko @ rot.T, 1e-9)
    assert not np.allclose(ko_moved, ko, rtol=1e-3)  # the test sees the rotation


def wrapped_allegro_urdf(tmp_path: Path, xyz: np.ndarray, rpy: np.ndarray) -> Path:
    """The Allegro URDF under an extra root link fixed to the palm at (xyz, rpy)."""
    src = (
        example_robot_data_share()
        / "example-robot-data/robots/allegro_hand_description/urdf/allegro_right_hand.urdf"
    )
    text = src.read_text()
    head, sep, rest = text.partition('<link name="palm_link">')
    assert sep
    mount = (
        '<link name="pingrasp_world"/>\n'
        '  <joint name="pingrasp_mount" type="fixed">\n'
        '    <parent link="pingrasp_world"/>\n    <child link="palm_link"/>\n'
        f'    <origin xyz="{float(xyz[0])!r} {float(xyz[1])!r} {float(xyz[2])!r}" '
        f'rpy="{float(rpy[0])!r} {float(rpy[1])!r} {float(rpy[2])!r}"/>\n'
        "  </joint>\n  "
    )
    path = tmp_path / "allegro_wrapped.urdf"
    path.write_text(head + mount + sep + rest)
    return path


@pytest.mark.parametrize("n_fingers", [3, 4])
def test_allegro_ko_transforms_under_rigid_motion(tmp_path: Path, n_fingers: int) -> None:
    rng = np.random.default_rng(40 + n_fingers)
    xyz = rng.uniform(-0.5, 0.5, 3)
    rpy = rng.uniform(-np.pi, np.pi, 3)
    mount = Pose.from_xyz_rpy(xyz, rpy)  # URDF convention, as the <origin> tag
    cs = (2e-4, 5e-4, 1e-3)  # anisotropic: the compliance must turn with the frames
    ref = allegro(n_fingers)
    gains = np.linspace(1.0, 4.0, ref.hand.nv)
    kwargs: dict[str, Any] = dict(gains=gains, mu=0.8, compliance=cs, contact_tol=1e-9)
    base = Grasp.from_configuration(
        ref.hand,
        ref.q,
        Sphere(SPHERE_RADIUS),
        ref.pose,
        ref.fingers,
        preload=[c.preload for c in ref.contacts],
        **kwargs,
    )
    hand = Hand.from_urdf(wrapped_allegro_urdf(tmp_path, xyz, rpy))
    assert hand.joint_names == ref.hand.joint_names
    pose = mount.compose(ref.pose)
    moved = Grasp.from_configuration(
        hand,
        ref.q,
        Sphere(SPHERE_RADIUS),
        pose,
        ref.fingers,
        preload=[c.preload for c in ref.contacts],
        **kwargs,
    )
    np.testing.assert_allclose(
        moved.contact_points(), mount.transform_point(base.contact_points()), atol=1e-12
    )
    big = np.kron(np.eye(2), mount.rotation)  # blockdiag(R, R)
    ko, ko_moved = base.object_stiffness(), moved.object_stiffness()
    # 1e-9 relative: the same Ko in rotated axes; round-off × cond(C) ≲ 1e4
    rel_close(ko_moved, big @ ko @ big.T, 1e-9)
    assert not np.allclose(ko_moved, ko, rtol=1e-3)


# ---------------------------------------------------------------------------- mirror
def test_paper_grasp_is_mirror_symmetric() -> None:
    ko = paper(compliance=(1e-3, 2e-3)).object_stiffness()
    rel_close(MIRROR @ ko @ MIRROR, ko, 1e-12)


def test_mirrored_asymmetric_grasp_mirrors_ko() -> None:
    """Mirror about x = 0: finger 2 is the mirror image of finger 1.

    The mirror maps joint angles q -> -q (rotations change sense), swaps the fingers, maps
    the disc angle a -> π - a, and in contact components (t, n) -> (-t, n) (t = Rz(90°) n
    turns the other way). Gains and compliances follow their fingers.
    """
    hand = planar_hand()
    gains = np.array([1.0, 2.0, 3.0, 4.0, 5.0, 6.0])
    cs = np.array([[1e-3, 2e-3], [3e-3, 4e-3]])  # per contact, finger 1 then finger 2
    base = paper(contact_angle=-0.3, weight=False)
    base = base.replace(
        gains=gains,
        contacts=[
            dataclasses.replace(c, compliance=np.array([cs[k, 0], 0.0, cs[k, 1]]))
            for k, c in enumerate(base.contacts)
        ],
    )
    assert base.fingers == (FINGER1, FINGER2)
    angles = [float(base.shape.surface_params(c.point)[0]) for c in base.contacts]
    np.testing.assert_allclose(angles, [-0.3, np.pi], atol=1e-9)
    q = np.asarray(base.q)
    q_mirror = np.concatenate([-q[3:], -q[:3]])
    phi = [c.preload[[0, 2]] for c in base.contacts]
    mirrored = Grasp.from_configuration(
        hand,
        q_mirror,
        Disc(PAPER_RADIUS),
        base.pose,
        [FINGER1, FINGER2],
        gains=np.concatenate([gains[3:], gains[:3]]),
        compliance=cs[::-1],
        preload=[phi[1] * [-1.0, 1.0], phi[0] * [-1.0, 1.0]],
    )
    m3 = np.diag([-1.0, 1.0, 1.0])
    pts, pts_m = base.contact_points(), mirrored.contact_points()
    np.testing.assert_allclose(pts_m, (pts @ m3)[::-1], atol=1e-9)
    angles_m = [float(mirrored.shape.surface_params(c.point)[0]) for c in mirrored.contacts]
    np.testing.assert_allclose(np.mod(angles_m, 2 * np.pi), [0.0, np.pi + 0.3], atol=1e-9)
    ko, ko_m = base.object_stiffness(), mirrored.object_stiffness()
    # 1e-9 relative: the same numbers up to round-off; contacts agree to IK's 1e-10 m
    rel_close(ko_m, MIRROR @ ko @ MIRROR, 1e-9)
    assert abs(ko[0, 1]) > 1.0  # asymmetric: the coupling terms that flip sign are there
