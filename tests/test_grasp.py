"""Tests of pingrasp.model.grasp: building, validating and deriving grasps; the hand Jacobian."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest
from canonical import (
    ALLEGRO_MASS,
    ALLEGRO_TIP_RADIUS,
    FINGER1,
    FINGER2,
    INDEX,
    MIDDLE,
    SPHERE_CENTRE,
    SPHERE_DIRS,
    SPHERE_RADIUS,
    THUMB,
    allegro,
    paper,
    planar_hand,
    unit,
)

from pingrasp.exceptions import (
    ContactError,
    IKError,
    InputError,
    InternalForceError,
    PinGraspError,
    UnknownNameError,
)
from pingrasp.model import contact as ct
from pingrasp.model.grasp import Contact, Grasp
from pingrasp.model.hand import Hand
from pingrasp.model.objects import Disc, Pose, Sphere
from pingrasp.paper.casestudy import PAPER_CENTRE, PAPER_FINGERS, PAPER_Q, PAPER_RADIUS

DISC = Disc(PAPER_RADIUS)
POSE = Pose(PAPER_CENTRE, np.eye(3))


def build(**kwargs: object) -> Grasp:
    """The paper's grasp through from_configuration, with keyword overrides."""
    args: dict[str, object] = dict(
        hand=planar_hand(),
        q=PAPER_Q,
        shape=DISC,
        pose=POSE,
        fingers=PAPER_FINGERS,
        preload=[[0.0, 5.0], [0.0, 5.0]],
    )
    args.update(kwargs)
    return Grasp.from_configuration(**args)  # type: ignore[arg-type]


# --------------------------------------------------------------------- the paper grasp
def test_paper_grasp_fields() -> None:
    g = paper()
    assert g.fingers == PAPER_FINGERS and g.n_contacts == 2
    assert g.space.is_planar
    np.testing.assert_array_equal(g.gains, np.full(6, 5.0))
    np.testing.assert_allclose(g.base_load, [0.0, -9.81, 0.0, 0.0, 0.0, 0.0], atol=0)
    assert g.mass == 1.0 and g.cone == "exact"
    y = 0.1 + 0.1 * np.sqrt(3.0)
    # 1e-12 m: forward kinematics of 0.1 m links
    np.testing.assert_allclose(g.contact_points(), [[0.1, y, 0.0], [-0.1, y, 0.0]], atol=1e-12)
    np.testing.assert_allclose(g.contact_frames()[:, :, 2], [[-1, 0, 0], [1, 0, 0]], atol=1e-12)
    for c in g.contacts:
        assert c.mu == 1.0
        np.testing.assert_array_equal(c.preload, [0.0, 0.0, 5.0])
        np.testing.assert_array_equal(c.compliance, [0.0, 0.0, 0.0])
        np.testing.assert_allclose(c.local_point, 0.0, atol=1e-12)  # point tips
    assert g.lever_arm() == pytest.approx(0.1, abs=1e-12)
    np.testing.assert_array_equal(g.cone_margins(g.preload_vector()), [5.0, 5.0])


def test_squeeze_equals_the_paper_preload() -> None:
    g = build(preload=None, squeeze=5.0)
    # 1e-12 N: projection on null(G) of unit normal pushes, exact for this symmetric grasp
    np.testing.assert_allclose(g.preload_vector(), [0.0, 5.0, 0.0, 5.0], atol=1e-12)


def test_gain_forms_agree() -> None:
    hand = planar_hand()
    gains = np.arange(1.0, 7.0)
    by_name = dict(zip(hand.joint_names, gains, strict=True))
    a = build(gains=gains)
    b = build(gains=by_name)
    c = build(gains={"default": 9.0, hand.joint_names[2]: 3.0})
    np.testing.assert_array_equal(a.gains, b.gains)
    np.testing.assert_array_equal(c.gains, [9.0, 9.0, 3.0, 9.0, 9.0, 9.0])
    np.testing.assert_array_equal(a.joint_compliance(), np.diag(1.0 / gains))


def test_compliance_forms() -> None:
    g = build(compliance=(1e-3, 2e-3))
    for c in g.contacts:
        np.testing.assert_array_equal(c.compliance, [1e-3, 0.0, 2e-3])  # (t1, t2, n), t2 unused
    np.testing.assert_array_equal(g.fingertip_compliance(), np.diag([1e-3, 2e-3, 1e-3, 2e-3]))
    g2 = build(compliance=[[1e-3, 2e-3], [3e-3, 4e-3]])
    np.testing.assert_array_equal(g2.fingertip_compliance(), np.diag([1e-3, 2e-3, 3e-3, 4e-3]))


# ------------------------------------------------------------------------ Allegro grasps
@pytest.mark.parametrize("n_fingers", [3, 4])
def test_allegro_sphere_grasp(n_fingers: int) -> None:
    g = allegro(n_fingers)
    centre = np.asarray(SPHERE_CENTRE[n_fingers])
    dirs = SPHERE_DIRS[n_fingers]
    assert g.fingers == tuple(dirs) and not g.space.is_planar
    assert g.space.object_dofs == (0, 1, 2, 3, 4, 5)
    hand = g.hand
    for c, (name, u) in zip(g.contacts, dirs.items(), strict=True):
        finger = hand.finger(name)
        assert finger.tip_radius == ALLEGRO_TIP_RADIUS
        tip = hand.tip_center(g.q, finger)
        # 1e-6 m: the brief's bound; IK reaches ~1e-10 m (ik_tol)
        assert np.linalg.norm(tip - centre) == pytest.approx(
            SPHERE_RADIUS + ALLEGRO_TIP_RADIUS, abs=1e-6
        )
        np.testing.assert_allclose(tip, centre + 0.047 * unit(u), atol=1e-6)
        point_w = g.pose.transform_point(c.point)
        np.testing.assert_allclose(point_w, centre + SPHERE_RADIUS * unit(u), atol=1e-6)
        np.testing.assert_allclose(c.normal, -unit(u), atol=1e-6)  # inward
        # the finger's contact point is fixed on the tip link, one tip radius from its centre
        on_finger = hand.point_position(g.q, finger, c.local_point)
        np.testing.assert_allclose(on_finger, point_w, atol=1e-12)
        assert np.linalg.norm(c.local_point - np.asarray(finger.tip_center)) == pytest.approx(
            ALLEGRO_TIP_RADIUS, abs=1e-12
        )
    ko = g.object_stiffness()
    assert ko.shape == (6, 6)
    np.testing.assert_array_equal(ko, ko.T)
    assert np.all(np.linalg.eigvalsh(ko) > 0.1)  # smallest ≈ 0.9 N·m/rad
    assert g.unresisted_motions().shape == (0, 6)
    # the squeeze: internal, 3 N mean normal force, inside every cone
    phi = g.preload_vector().reshape(n_fingers, 3)
    assert ct.internal_force_residual(g.grasp_map(), phi, g.lever_arm()) < 1e-12
    assert phi[:, 2].mean() == pytest.approx(3.0, rel=1e-12)
    assert np.all(g.cone_margins(phi.ravel()) > 0.5)
    np.testing.assert_allclose(g.base_load, [0, 0, -9.81 * ALLEGRO_MASS, 0, 0, 0], atol=1e-15)


# ------------------------------------------------------------- palm joint shared by fingers
PALM_URDF = """<?xml version="1.0"?>
<robot name="palm_two_finger">
  <link name="base"/>
  <joint name="palm_joint" type="revolute">
    <parent link="base"/><child link="palm"/>
    <origin xyz="0 -0.05 0" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-1.0" upper="1.0" effort="5" velocity="3"/>
  </joint>
  <link name="palm"/>
  {fingers}
</robot>
"""
FINGER_URDF = """
  <joint name="{f}_j1" type="revolute">
    <parent link="palm"/><child link="{f}_l1"/>
    <origin xyz="{x} 0.05 0" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-2.0" upper="2.0" effort="5" velocity="3"/>
  </joint>
  <link name="{f}_l1"/>
  <joint name="{f}_j2" type="revolute">
    <parent link="{f}_l1"/><child link="{f}_l2"/>
    <origin xyz="0 0.1 0" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-2.0" upper="2.0" effort="5" velocity="3"/>
  </joint>
  <link name="{f}_l2"/>
  <joint name="{f}_tip_joint" type="fixed">
    <parent link="{f}_l2"/><child link="{f}_tip"/>
    <origin xyz="0 0.1 0" rpy="0 0 0"/>
  </joint>
  <link name="{f}_tip"/>
"""


@pytest.fixture(scope="module")
def palm_grasp(tmp_path_factory: pytest.TempPathFactory) -> Grasp:
    """Two 2-link fingers on a revolute palm joint, squeezing a disc between their tips."""
    fingers = FINGER_URDF.format(f="fa", x=0.05) + FINGER_URDF.format(f="fb", x=-0.05)
    path = Path(tmp_path_factory.mktemp("palm")) / "palm.urdf"
    path.write_text(PALM_URDF.format(fingers=fingers))
    hand = Hand.from_urdf(path)
    assert hand.finger_names == ["fa_tip", "fb_tip"]
    assert hand.joint_names == ["palm_joint", "fa_j1", "fa_j2", "fb_j1", "fb_j2"]
    q = np.array([0.3, 0.4, 0.9, -0.5, -1.0])  # asymmetric on purpose
    tips = [hand.tip_center(q, f) for f in hand.fingers]
    mid = 0.5 * (tips[0] + tips[1])
    chord = tips[1] - tips[0]
    away = np.array([-chord[1], chord[0], 0.0]) / np.linalg.norm(chord)
    away *= np.sign(away @ (mid - hand.frame_placement(q, "palm").translation))
    centre = mid + 0.02 * away
    return Grasp.from_configuration(
        hand,
        q,
        Disc(float(np.linalg.norm(tips[0] - centre))),
        Pose(centre, np.eye(3)),
        ["fa_tip", "fb_tip"],
        gains=[2.0, 3.0, 4.0, 5.0, 6.0],
        compliance=(1e-3, 5e-4),
        squeeze=2.0,
    )


def test_palm_joint_jacobian_is_coupled(palm_grasp: Grasp) -> None:
    g = palm_grasp
    hand = g.hand
    assert hand.finger("fa_tip").joint_names == ("palm_joint", "fa_j1", "fa_j2")
    assert hand.finger("fb_tip").joint_names == ("palm_joint", "fb_j1", "fb_j2")
    jac = g.point_jacobians().linear  # (2, 3, 5)
    # central differences of the contact points (fixed on the tip links), h = 1e-6 rad:
    # truncation ~ h² · 0.2 m ≈ 1e-13, round-off ~ 1e-16 · 0.2 / h ≈ 1e-11
    h = 1e-6
    for k, c in enumerate(g.contacts):
        finger = hand.finger(c.finger)
        for i in range(hand.nv):
            dq = np.zeros(hand.nv)
            dq[i] = h
            fd = (
                hand.point_position(g.q + dq, finger, c.local_point)
                - hand.point_position(g.q - dq, finger, c.local_point)
            ) / (2 * h)
            np.testing.assert_allclose(jac[k, :, i], fd, atol=1e-9)
    jc = g.hand_jacobian()
    assert jc.shape == (4, 5)
    # the palm column moves both contacts: J is not block-diagonal
    assert np.linalg.norm(jc[:2, 0]) > 0.05 and np.linalg.norm(jc[2:, 0]) > 0.05
    np.testing.assert_array_equal(jc[:2, 3:], 0.0)
    np.testing.assert_array_equal(jc[2:, 1:3], 0.0)


def test_palm_joint_stiffness_is_the_naive_formula(palm_grasp: Grasp) -> None:
    g = palm_grasp
    frames = g.contact_frames()
    jac = g.point_jacobians().linear
    jc = np.vstack([frames[k][:, [0, 2]].T @ jac[k] for k in range(2)])
    gm = g.grasp_map()
    cs = np.diag([1e-3, 5e-4, 1e-3, 5e-4])
    cq = np.diag(1.0 / np.array([2.0, 3.0, 4.0, 5.0, 6.0]))
    ko_naive = gm @ np.linalg.inv(cs + jc @ cq @ jc.T) @ gm.T
    ko = g.object_stiffness()
    # 1e-10 relative: the same formula evaluated two ways; cond(C) ≈ 10
    scale = float(np.max(np.abs(ko_naive)))
    np.testing.assert_allclose(ko, ko_naive, rtol=0, atol=1e-10 * scale)
    assert np.all(np.linalg.eigvalsh(ko) > 0)
    # ignoring the coupling (palm joint credited to finger a only) gives another answer
    jc_block = jc.copy()
    jc_block[2:, 0] = 0.0
    ko_block = gm @ np.linalg.inv(cs + jc_block @ cq @ jc_block.T) @ gm.T
    assert np.max(np.abs(ko_block - ko)) > 0.01 * scale


# ------------------------------------------------------------------------------ errors
def test_fingertip_off_the_surface() -> None:
    with pytest.raises(ContactError) as info:
        build(shape=Disc(0.099))
    assert info.value.field == "contacts[finger1_tip]"
    assert "misses the object by 0.001 m" in str(info.value)
    with pytest.raises(ContactError, match=r"penetrates the object by 0\.0005 m"):
        build(shape=Disc(0.1005))
    with pytest.raises(ContactError, match=r"contacts\[finger1_tip\]"):
        build(pose=Pose(PAPER_CENTRE + np.array([2e-6, 0.0, 0.0]), np.eye(3)))
    # within the tolerance it is accepted, and the tolerance is an option
    build(shape=Disc(0.1 + 5e-7))
    build(shape=Disc(0.099), contact_tol=2e-3, preload=None)


def test_preload_not_internal() -> None:
    with pytest.raises(InternalForceError) as info:
        build(preload=[[0.0, 5.0], [0.0, 4.0]])
    assert info.value.field == "preload"
    assert "null(G)" in str(info.value)
    # the check is tight: a 1 µN imbalance (relative residual ≈ 1e-7) is refused, while
    # round-off sized errors (1e-13 N) pass
    with pytest.raises(InternalForceError):
        build(preload=[[0.0, 5.0], [0.0, 5.0 + 1e-6]])
    build(preload=[[0.0, 5.0], [1e-13, 5.0 - 1e-13]])


def test_preload_outside_a_cone() -> None:
    # pulling is internal but leaves both cones
    with pytest.raises(
        InternalForceError, match=r"friction cone at \['finger1_tip', 'finger2_tip'\]"
    ):
        build(preload=[[0.0, -5.0], [0.0, -5.0]])
    # Allegro squeeze with little friction: tangential/normal ratios are about 0.04
    # (thumb), 0.12 (index) and 0.16 (middle), so μ = 0.1 loses index and middle only
    g = allegro(3)
    with pytest.raises(InternalForceError) as info:
        Grasp.from_configuration(
            g.hand,
            g.q,
            g.shape,
            g.pose,
            g.fingers,
            gains=3.0,
            mu=0.1,
            preload=[c.preload for c in g.contacts],
        )
    assert info.value.field == "preload"
    assert f"['{INDEX}', '{MIDDLE}']" in str(info.value)
    assert THUMB not in str(info.value)


@pytest.mark.parametrize("gains", [0.0, -5.0, [5.0, 5.0, 0.0, 5.0, 5.0, 5.0]])
def test_non_positive_gains(gains: object) -> None:
    with pytest.raises(InputError) as info:
        build(gains=gains)
    assert info.value.field == "gains"
    assert "positive" in str(info.value)
    if isinstance(gains, list):
        assert "finger1_joint3" in str(info.value)


def test_bad_gains() -> None:
    with pytest.raises(InputError, match="gains") as info:
        build(gains=[5.0] * 5)
    assert info.value.field == "gains"
    with pytest.raises(InputError, match="gains"):
        build(gains=[5.0, 5.0, np.nan, 5.0, 5.0, 5.0])
    with pytest.raises(InputError, match="no gain for joints"):
        build(gains={"finger1_joint1": 5.0})


def test_unknown_joint_in_gains() -> None:
    with pytest.raises(UnknownNameError) as info:
        build(gains={"default": 5.0, "finger1_joint9": 2.0})
    err = info.value
    assert err.field == "gains" and err.name == "finger1_joint9"
    assert "finger1_joint1" in str(err) and "joint 'finger1_joint9' not found" in str(err)
    assert "did you mean" in str(err)


@pytest.mark.parametrize("mu", [0.0, -1.0, np.nan])
def test_friction_coefficient_must_be_positive(mu: float) -> None:
    with pytest.raises(InputError) as info:
        build(mu=mu)
    assert info.value.field in ("contacts[finger1_tip].mu", "mu")
    assert "μ" in str(info.value) or "finite" in str(info.value)


def test_friction_coefficient_per_contact() -> None:
    with pytest.raises(InputError) as info:
        build(mu=[1.0, 0.0])
    assert info.value.field == "contacts[finger2_tip].mu"
    with pytest.raises(InputError) as info:
        build(mu=[1.0, 0.5, 0.5])  # three values for two contacts
    assert info.value.field == "mu"
    assert [c.mu for c in build(mu=[1.0, 0.5]).contacts] == [1.0, 0.5]


def test_bad_configuration() -> None:
    q = PAPER_Q.copy()
    q[2] = np.nan
    with pytest.raises(InputError, match="finite") as info:
        build(q=q)
    assert info.value.field == "q"
    with pytest.raises(InputError, match="expected 6 joint values") as info:
        build(q=PAPER_Q[:5])
    assert info.value.field == "q"


@pytest.mark.parametrize("preload", [[[0.0, 5.0]] * 3, [[0.0, 0.0, 5.0]] * 2, [5.0, 5.0]])
def test_wrong_preload_shape(preload: object) -> None:
    with pytest.raises(InputError) as info:
        build(preload=preload)
    assert info.value.field == "preload"
    assert "(2, 2)" in str(info.value)


def test_preload_and_squeeze_exclusive() -> None:
    with pytest.raises(InputError, match="either preload or squeeze") as info:
        build(squeeze=5.0)
    assert info.value.field == "preload"


@pytest.mark.parametrize("squeeze", [0.0, -1.0, np.nan])
def test_squeeze_must_be_positive(squeeze: float) -> None:
    with pytest.raises(InputError) as info:
        build(preload=None, squeeze=squeeze)
    assert info.value.field == "squeeze"


def test_unknown_finger() -> None:
    with pytest.raises(UnknownNameError) as info:
        build(fingers=[FINGER1, "finger3_tip"], preload=None)
    err = info.value
    assert err.field == "finger" and err.name == "finger3_tip"
    assert set(err.valid) == {FINGER1, FINGER2}
    assert "finger1_tip, finger2_tip" in str(err)
    # a Contact naming an unknown finger is refused by the Grasp too
    g = paper()
    bad = dataclasses.replace(g.contacts[0], finger="thumb")
    with pytest.raises(UnknownNameError, match="finger 'thumb' not found"):
        g.replace(contacts=[bad, g.contacts[1]])


def test_duplicate_and_missing_contacts() -> None:
    with pytest.raises(ContactError, match="one contact per finger"):
        build(fingers=[FINGER1, FINGER1], preload=None)
    with pytest.raises(ContactError, match="at least one contact"):
        build(fingers=[], preload=None)


def test_ik_failure_through_from_contact_points() -> None:
    far = Pose(PAPER_CENTRE + np.array([0.0, 0.5, 0.0]), np.eye(3))
    with pytest.raises(IKError) as info:
        Grasp.from_contact_points(
            planar_hand(), DISC, far, {FINGER1: [0.0], FINGER2: [np.pi]}, q_start=PAPER_Q
        )
    err = info.value
    assert isinstance(err, PinGraspError)
    # the tips (reach 0.3 m from bases at y = 0) stay ≥ 0.47 m below the targets
    assert err.residual > 0.4
    assert "residual" in str(err) and f"{err.residual:.3g}" in str(err)


def test_from_contact_points_reproduces_the_paper_grasp() -> None:
    g = Grasp.from_contact_points(
        planar_hand(),
        DISC,
        POSE,
        {FINGER1: [0.0], FINGER2: [np.pi]},
        q_start=PAPER_Q,
        preload=[[0.0, 5.0], [0.0, 5.0]],
    )
    # the paper configuration already reaches the points: IK keeps it (1e-9 rad)
    np.testing.assert_allclose(g.q, PAPER_Q, atol=1e-9)
    np.testing.assert_allclose(g.object_stiffness(), paper().object_stiffness(), rtol=1e-8)


@pytest.mark.parametrize(
    "load",
    [
        dict(base_load=[0.0, 0.0, 1.0, 0.0, 0.0, 0.0]),
        dict(base_load=[0.0, 0.0, 0.0, 0.1, 0.0, 0.0]),
        dict(mass=1.0, gravity=[0.0, 0.0, -9.81]),
    ],
)
def test_planar_grasp_rejects_out_of_plane_loads(load: dict[str, object]) -> None:
    with pytest.raises(InputError) as info:
        build(**load)
    assert info.value.field == "base_load"
    assert "(Fx, Fy, Mz)" in str(info.value)


def test_in_plane_base_load_adds_to_the_weight() -> None:
    g = build(mass=2.0, gravity=[0.0, -9.81, 0.0], base_load=[1.0, 0.0, 0, 0, 0, 0.5])
    np.testing.assert_allclose(g.base_load, [1.0, -19.62, 0, 0, 0, 0.5], atol=1e-15)


@pytest.mark.parametrize("compliance", [-1e-3, (1e-3, -1e-3), [[1e-3, 1e-3], [1e-3, -1.0]]])
def test_negative_compliance(compliance: object) -> None:
    with pytest.raises(InputError) as info:
        build(compliance=compliance)
    assert info.value.field == "compliance"
    assert ">= 0" in str(info.value)


def test_bad_compliance_shape_and_other_fields() -> None:
    with pytest.raises(InputError, match="compliance"):
        build(compliance=(1e-3, 1e-3, 1e-3))  # three components in a planar grasp
    with pytest.raises(InputError) as info:
        build(mass=-1.0, gravity=[0.0, -9.81, 0.0])
    assert info.value.field == "object.mass"
    with pytest.raises(InputError) as info:
        build(cone="cylinder")
    assert info.value.field == "cone"
    with pytest.raises(InputError) as info:
        build(object_dofs=[0, 1])
    assert info.value.field == "object_dofs"
    with pytest.raises(InputError) as info:
        build(gravity=[0.0, -9.81])
    assert info.value.field == "gravity"


def test_contact_validates_itself() -> None:
    c = paper().contacts[0]
    with pytest.raises(InputError) as info:
        dataclasses.replace(c, compliance=np.array([0.0, 0.0, -1e-3]))
    assert info.value.field == "contacts[finger1_tip].compliance"
    with pytest.raises(InputError, match="μ > 0"):
        dataclasses.replace(c, mu=0.0)


# ------------------------------------------------------------------- replace / read-only
def test_replace_revalidates() -> None:
    g = paper()
    assert g.replace(name="other").name == "other"
    np.testing.assert_array_equal(g.replace(gains=np.full(6, 2.0)).gains, np.full(6, 2.0))
    with pytest.raises(InputError, match="gains"):
        g.replace(gains=np.zeros(6))
    with pytest.raises(InputError, match="gains"):
        g.replace(gains=np.ones(5))
    with pytest.raises(InputError) as info:
        g.replace(q=np.full(6, np.nan))
    assert info.value.field == "q"
    with pytest.raises(InputError, match="base_load"):
        g.replace(base_load=[0.0, 0.0, 1.0, 0.0, 0.0, 0.0])
    with pytest.raises(InputError, match=r"object\.mass"):
        g.replace(mass=-1.0)
    unbalanced = [
        dataclasses.replace(g.contacts[0], preload=np.array([0.0, 0.0, 4.0])),
        g.contacts[1],
    ]
    with pytest.raises(InternalForceError, match="null"):
        g.replace(contacts=unbalanced)
    with pytest.raises(ContactError, match="at least one"):
        g.replace(contacts=[])


def test_replace_rejects_contacts_that_no_longer_touch() -> None:
    """Moving the object (or the joints) without the contacts leaves the fingers behind."""
    g = paper()
    moved = Pose(PAPER_CENTRE + np.array([0.0, 0.01, 0.0]), np.eye(3))
    with pytest.raises(ContactError) as info:
        g.replace(pose=moved)
    assert info.value.field == "contacts[finger1_tip]"
    assert "0.01 m" in str(info.value)
    with pytest.raises(ContactError, match="finger1_tip"):
        g.replace(q=PAPER_Q + np.array([0.01, 0, 0, 0, 0, 0]))
    # a rotation of the disc about its centre moves its material contact points too
    turned = Pose(PAPER_CENTRE, np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]]))
    with pytest.raises(ContactError):
        g.replace(pose=turned)


def test_grasp_arrays_are_read_only() -> None:
    g = paper()
    arrays = [g.q, g.gains, g.base_load]
    for c in g.contacts:
        arrays += [c.point, c.frame, c.local_point, c.compliance, c.preload]
    for a in arrays:
        assert not a.flags.writeable
        with pytest.raises(ValueError, match="read-only"):
            a[0] = 1.0
    with pytest.raises(dataclasses.FrozenInstanceError):
        g.mass = 2.0  # type: ignore[misc]
    with pytest.raises(dataclasses.FrozenInstanceError):
        g.contacts[0].mu = 2.0  # type: ignore[misc]
    assert isinstance(g.contacts, tuple)


def test_grasp_copies_its_inputs() -> None:
    q = PAPER_Q.copy()
    gains = np.full(6, 5.0)
    g = build(q=q, gains=gains)
    q[0] = 1.0
    gains[0] = 1.0
    np.testing.assert_array_equal(g.q, PAPER_Q)
    np.testing.assert_array_equal(g.gains, np.full(6, 5.0))
    frame = np.eye(3)
    c = Contact(FINGER1, np.zeros(3), frame, np.zeros(3), 1.0, np.zeros(3), np.zeros(3))
    frame[0, 0] = 5.0
    assert c.frame[0, 0] == 1.0


def test_spatial_grasp_with_held_dofs() -> None:
    """The Allegro grasp analysed with some object motions held fixed."""
    g = allegro(3)
    held = Grasp.from_configuration(
        g.hand,
        g.q,
        Sphere(SPHERE_RADIUS),
        g.pose,
        g.fingers,
        gains=3.0,
        mu=0.8,
        preload=[c.preload for c in g.contacts],
        object_dofs=[0, 1, 2],
    )
    assert held.space.dof_names == ("x", "y", "z")
    ko = held.object_stiffness()
    # holding rotations keeps the translational block of G Kc Gᵀ (not of Ko⁻¹)
    np.testing.assert_allclose(ko, g.object_stiffness()[:3, :3], rtol=1e-12)
