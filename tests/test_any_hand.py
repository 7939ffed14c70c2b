"""Point it at any hand: hands inside robots, joint types, fingertips, discovery, examples.

The three acceptance hands (Allegro right hand, the right hand of the G1 humanoid and the
right Psyonic hand of Alex, whose fingers have coupled joints) go from a name to a
stability table with all three methods through the Python API.
"""

from __future__ import annotations

import io
from contextlib import redirect_stdout
from pathlib import Path

import coal
import numpy as np
import pinocchio as pin
import pytest

from pingrasp import Disc, Grasp, Hand, Pose, Sphere, analyse
from pingrasp.exceptions import FingerDetectionError, UnknownNameError
from pingrasp.io.grasp_reader import load_grasp
from pingrasp.model.authoring import author_grasp
from pingrasp.model.catalogue import discover_hands, robot_urdfs

G1 = "g1_with_hands:right"
PSYONIC = "alex_psyonic_hands:right"
ALLEGRO = "allegro_right_hand"

#: name -> (fingers, sphere radius [m], centre in the hand frame [m], fingertip compliance
#: [m/N]). Centres found by a grid search for grasps that hold the weight and end by slip.
#: The G1 and Psyonic fingers have fewer joints than contact components (2 and 1 dofs),
#: so their contacts are rigid in some directions with rigid tips: soft pads (2e-4 m/N)
#: let them hold the weight (see examples/g1_right_hand_sphere.toml).
CASES = {
    ALLEGRO: (["link_15.0_tip", "link_3.0_tip", "link_7.0_tip"], 0.035, (0.08, 0.04, 0.05), 0.0),
    G1: (
        ["right_hand_thumb_2_link", "right_hand_index_1_link", "right_hand_middle_1_link"],
        0.025,
        (0.08, 0.08, 0.0),  # with the pad-fitted tips (10 mm); was (0.08, 0.09, 0) at 4.5 mm
        2e-4,
    ),
    PSYONIC: (
        ["Right_thumb_anchor", "Right_index_anchor", "Right_middle_anchor"],
        0.025,
        (0.01, 0.02, -0.10),
        2e-4,
    ),
}
LIMIT_MODES = {"slip", "separation", "instability", "joint_limit"}

#: The incremental solver's IK asks the finger contact points to follow the object points
#: exactly; a finger with fewer than 3 joints cannot (to second order), so Algorithm 1
#: stops at its first step. The fix belongs to pingrasp/stability/incremental.py (accept
#: the least-squares configuration when the Gauss-Newton step stalls); see the report.
INCREMENTAL_NEEDS_FIX: set[str] = set()


@pytest.fixture(scope="module", params=list(CASES))
def authored(request: pytest.FixtureRequest) -> Grasp:
    fingers, radius, centre, compliance = CASES[request.param]
    hand = Hand.load(request.param)
    return author_grasp(
        hand,
        Sphere(radius),
        Pose(np.array(centre), np.eye(3)),
        fingers,
        squeeze=3.0,
        gains=3.0,
        mass=0.05,
        gravity=[0.0, 0.0, -9.81],
        compliance=compliance,
    )


# ------------------------------------------------------------------ acceptance: 3 hands
@pytest.mark.parametrize("method", ["equilibrium", "linear"])
def test_complete_table(authored: Grasp, method: str) -> None:
    results = analyse(authored, method=method)
    assert len(results) == 6
    for r in results:
        assert r.mode in LIMIT_MODES, (r.direction, r.mode)
        assert r.alpha_max > 0.5  # each grasp resists ~1-10 N in every direction


@pytest.mark.slow
def test_complete_table_incremental(authored: Grasp, request: pytest.FixtureRequest) -> None:
    if authored.hand.name in INCREMENTAL_NEEDS_FIX:
        request.applymarker(
            pytest.mark.xfail(strict=True, reason="incremental IK needs 3 dofs per finger")
        )
    d = [np.array([1.0, 0, 0, 0, 0, 0]), np.array([0, 0, -1.0, 0, 0, 0])]
    results = analyse(authored, d, method="incremental", step=0.05)
    for r in results:
        assert r.mode in LIMIT_MODES, (r.direction, r.mode)
        assert r.alpha_max > 0.5


def test_authored_grasp_is_a_grasp(authored: Grasp) -> None:
    hand = authored.hand
    for c in authored.contacts:
        finger = hand.finger(c.finger)
        centre = authored.pose.inverse_point(hand.tip_center(authored.q, finger))
        # 1e-9 m: the closing IK tolerance
        assert authored.shape.signed_distance(centre) == pytest.approx(finger.tip_radius, abs=1e-9)
    phi = authored.preload_vector().reshape(authored.n_contacts, 3)
    assert np.mean(phi[:, 2]) == pytest.approx(3.0, rel=1e-9)  # the squeeze
    assert np.all(authored.cone_margins(phi.ravel()) > 0.0)
    v = hand.to_tangent(authored.q)
    assert np.all(v >= hand.lower_limits - 1e-12) and np.all(v <= hand.upper_limits + 1e-12)


# ------------------------------------------------------------------ hands inside robots
@pytest.fixture(scope="module")
def g1() -> Hand:
    return Hand.load(G1)


def test_g1_hand_is_cut_and_rerooted(g1: Hand) -> None:
    assert g1.root_link == "right_hand_palm_link"
    assert g1.nv == 7 and all(n.startswith("right_hand_") for n in g1.joint_names)
    q0 = g1.neutral()
    # the root link is the world frame
    placement = g1.frame_placement(q0, g1.frame_id("right_hand_palm_link"))
    np.testing.assert_allclose(placement.homogeneous, np.eye(4), atol=1e-12)
    # kinematics equal the full robot's, seen from the palm, whatever the arm does
    full = pin.buildModelFromUrdf(str(robot_urdfs()["g1_with_hands"]))
    data = full.createData()
    rng = np.random.default_rng(3)
    for _ in range(3):
        qf = rng.uniform(full.lowerPositionLimit, full.upperPositionLimit)  # all revolute
        v = g1.to_tangent(q0)
        for i, name in enumerate(g1.joint_names):
            v[i] = qf[full.joints[full.getJointId(name)].idx_q]
        q = g1.from_tangent(v)
        pin.framesForwardKinematics(full, data, qf)
        palm = data.oMf[full.getFrameId("right_hand_palm_link")]
        for f in g1.fingers:
            tip_full = palm.actInv(data.oMf[full.getFrameId(f.tip_frame)])
            tip = g1.frame_placement(q, f.tip_frame_id)
            # 1e-12: the same chain of placements, composed in another order
            np.testing.assert_allclose(tip.homogeneous, tip_full.homogeneous, atol=1e-12)


def test_same_hand_by_root_link(g1: Hand) -> None:
    again = Hand.load("g1_with_hands", root_link="right_hand_palm_link")
    assert again.name == G1
    assert again.joint_names == g1.joint_names
    assert [f.tip_frame for f in again.fingers] == [f.tip_frame for f in g1.fingers]


def test_locked_joints_inside_a_hand() -> None:
    full = Hand.load(ALLEGRO)
    locked = Hand.load(ALLEGRO, locked={"joint_0.0": 0.3, "joint_13.0": 0.5})
    assert locked.nv == 14 and "joint_0.0" not in locked.joint_names
    assert locked.locked == {"joint_0.0": 0.3, "joint_13.0": 0.5}
    index = locked.finger("link_3.0_tip")
    assert index.joint_names == ("joint_1.0", "joint_2.0", "joint_3.0")
    v = np.full(14, 0.2)
    q = locked.from_tangent(v)
    vf = np.full(16, 0.2)
    vf[full.joint_names.index("joint_0.0")] = 0.3
    vf[full.joint_names.index("joint_13.0")] = 0.5
    qf = full.from_tangent(vf)
    for f in locked.fingers:
        # 1e-12 m: the same placements, the locked ones folded into fixed frames
        np.testing.assert_allclose(
            locked.tip_center(q, f), full.tip_center(qf, full.finger(f.name)), atol=1e-12
        )
    with pytest.raises(UnknownNameError, match="locked"):
        Hand.load(ALLEGRO, locked={"joint_99": 0.0})


def test_unknown_root_link_lists_links() -> None:
    with pytest.raises(UnknownNameError) as info:
        Hand.load("g1_with_hands", root_link="right_palm")
    msg = str(info.value)
    assert "root_link" in msg and "right_hand_palm_link" in msg and "\n" not in msg


def test_whole_robot_asks_for_a_root_link() -> None:
    with pytest.raises(FingerDetectionError) as info:
        Hand.load("g1_with_hands")
    msg = str(info.value)
    assert "root_link" in msg and "--hand-root" in msg
    assert "right_hand_palm_link" in msg and "left_hand_palm_link" in msg
    assert "\n" not in msg


def test_unknown_hand_of_a_robot_lists_its_hands() -> None:
    with pytest.raises(UnknownNameError) as info:
        Hand.load("g1_with_hands:middle")
    assert "g1_with_hands:right" in str(info.value)


def test_psyonic_hand_couplings() -> None:
    hand = Hand.load(PSYONIC)
    assert hand.nv == 6 and len(hand.mimics) == 4
    index = next(m for m in hand.mimics if m.joint == "Right_index_q2")
    assert index.mimicked == "Right_index_q1"  # the URDF says "index_q1": repaired
    assert index.multiplier == pytest.approx(1.05851325) and index.offset == pytest.approx(
        0.72349796
    )
    # q2 = 1.0585 q1 + 0.7235 <= 2.6586 caps q1 below its own 2.0944
    i = hand.joint_names.index("Right_index_q1")
    assert hand.upper_limits[i] == pytest.approx((2.6586 - 0.72349796) / 1.05851325, rel=1e-12)


# --------------------------------------------------------------------------- discovery
@pytest.mark.slow
def test_discovery_lists_the_hands() -> None:
    hands = {h.name: h for h in discover_hands()}
    for name in (
        "allegro_right_hand",
        "allegro_left_hand",
        "g1_with_hands:right",
        "g1_with_hands:left",
        "alex_psyonic_hands:right",
        "alex_psyonic_hands:left",
    ):
        assert name in hands, name
    assert hands["allegro_right_hand"].root_link is None
    assert len(hands["allegro_right_hand"].fingers) == 4
    assert hands["g1_with_hands:right"].root_link == "right_hand_palm_link"
    assert len(hands["g1_with_hands:right"].fingers) == 3
    assert hands["alex_psyonic_hands:left"].n_mimic + hands["alex_psyonic_hands:right"].n_mimic == 8
    assert len(hands["alex_psyonic_hands:right"].fingers) == 5
    # legs are not fingers: no quadruped is listed
    assert not any(h.robot in ("solo12", "go1", "anymal_c_simple/anymal") for h in hands.values())


# ------------------------------------------------------------------ joint types, tips
def small_hand_urdf() -> str:
    """Finger a: continuous + revolute, sphere tip on a fixed child link; finger b:
    prismatic + revolute, a box as the last link (no sphere)."""
    return (
        '<?xml version="1.0"?><robot name="small"><link name="palm"/>'
        '<link name="a1"/><link name="a2"/><link name="a_tip">'
        '<collision><origin xyz="0 0 0"/><geometry><sphere radius="0.008"/></geometry>'
        "</collision></link>"
        '<link name="b1"/><link name="b2"><collision><origin xyz="0 0.04 0"/>'
        '<geometry><box size="0.016 0.08 0.012"/></geometry></collision></link>'
        '<joint name="a_roll" type="continuous"><parent link="palm"/><child link="a1"/>'
        '<origin xyz="0.04 0 0"/><axis xyz="0 0 1"/></joint>'
        '<joint name="a_bend" type="revolute"><parent link="a1"/><child link="a2"/>'
        '<origin xyz="0 0.09 0"/><axis xyz="0 0 1"/>'
        '<limit lower="-1.5" upper="1.5" effort="1" velocity="1"/></joint>'
        '<joint name="a_fix" type="fixed"><parent link="a2"/><child link="a_tip"/>'
        '<origin xyz="0 0.09 0"/></joint>'
        '<joint name="b_slide" type="prismatic"><parent link="palm"/><child link="b1"/>'
        '<origin xyz="-0.04 0 0"/><axis xyz="0 1 0"/>'
        '<limit lower="0" upper="0.05" effort="1" velocity="1"/></joint>'
        '<joint name="b_bend" type="revolute"><parent link="b1"/><child link="b2"/>'
        '<origin xyz="0 0.08 0"/><axis xyz="0 0 1"/>'
        '<limit lower="-1.5" upper="1.5" effort="1" velocity="1"/></joint>'
        "</robot>"
    )


@pytest.fixture(scope="module")
def small(tmp_path_factory: pytest.TempPathFactory) -> Hand:
    path = tmp_path_factory.mktemp("small") / "small.urdf"
    path.write_text(small_hand_urdf())
    return Hand.load(path)


def test_joint_types(small: Hand) -> None:
    assert small.nq == 5 and small.nv == 4  # the continuous joint has (cos, sin)
    assert small.joint_names == ["a_roll", "a_bend", "b_slide", "b_bend"]
    assert np.isinf(small.lower_limits[0]) and np.isinf(small.upper_limits[0])
    np.testing.assert_allclose(small.lower_limits[1:], [-1.5, 0.0, -1.5])
    np.testing.assert_allclose(small.upper_limits[1:], [1.5, 0.05, 1.5])
    v = np.array([3.0, 0.2, 0.03, -0.4])
    # 1e-12: integrate/difference round trip
    np.testing.assert_allclose(small.to_tangent(small.from_tangent(v)), v, atol=1e-12)
    assert small.full_configuration(small.from_tangent(v))["a_roll"] == pytest.approx(3.0)


def test_fingertips_from_sphere_and_box(small: Hand) -> None:
    assert small.finger_names == ["a_tip", "b2"]
    a, b = small.finger("a_tip"), small.finger("b2")
    assert a.tip_radius == pytest.approx(0.008) and a.tip_center == (0.0, 0.0, 0.0)
    assert a.joint_names == ("a_roll", "a_bend")
    # box 16 x 80 x 12 mm along +y from the joint: the tip sphere has the half thickness
    # (6 mm) and touches the box's far face, inside the cross-section
    assert b.tip_radius == pytest.approx(0.006, abs=1e-12)
    np.testing.assert_allclose(b.tip_center, [0.0, 0.08 - 0.006, 0.0], atol=1e-12)
    assert b.joint_names == ("b_slide", "b_bend")


def test_capsule_tip_is_the_far_cap() -> None:
    model = pin.Model()
    jid = model.addJoint(0, pin.JointModelRZ(), pin.SE3.Identity(), "j")
    model.addJointFrame(jid)
    fid = model.addBodyFrame("link", jid, pin.SE3.Identity(), -1)
    geoms = pin.GeometryModel()
    # a capsule along the link (+x): axis z of the shape turned onto x, centre 0.05 out
    place = pin.SE3(pin.utils.rotate("y", np.pi / 2), np.array([0.05, 0.0, 0.0]))
    geoms.addGeometryObject(pin.GeometryObject("cap", jid, fid, place, coal.Capsule(0.007, 0.06)))
    hand = Hand.from_model(model, collision_model=geoms)
    f = hand.finger("link")
    assert f.tip_radius == pytest.approx(0.007)
    # caps at x = 0.05 ± 0.03: the far one
    np.testing.assert_allclose(f.tip_center, [0.08, 0.0, 0.0], atol=1e-12)


def test_continuous_and_prismatic_end_to_end(small: Hand) -> None:
    """A planar squeeze of a disc by the two fingers, through IK and both solvers."""
    disc = Disc(0.03)
    pose = Pose(np.array([0.0, 0.17, 0.0]), np.eye(3))
    grasp = Grasp.from_contact_points(
        small,
        disc,
        pose,
        {"a_tip": [0.0], "b2": [np.pi]},
        q_start=small.from_tangent([0.2, 0.2, 0.02, -0.2]),
        # a prismatic servo's gain is in N/m: 2 N/m would let the slider run away (the
        # grasp is then unstable at rest), 500 N/m holds it
        gains={"default": 2.0, "b_slide": 500.0},
        squeeze=1.0,
        mu=0.8,
    )
    assert grasp.gains[small.joint_names.index("b_slide")] == 500.0
    for method in ("equilibrium", "linear"):
        res = analyse(grasp, [np.array([0.0, -1.0, 0.0])], method=method)[0]
        assert res.mode in LIMIT_MODES and res.alpha_max > 0.05
    v = small.to_tangent(grasp.q)
    assert small.lower_limits[2] <= v[2] <= small.upper_limits[2]


def test_no_finger_chain_names_what_to_change(tmp_path: Path) -> None:
    path = tmp_path / "palm_only.urdf"
    path.write_text(
        '<?xml version="1.0"?><robot name="palm_only"><link name="palm"/><link name="cam"/>'
        '<joint name="f" type="fixed"><parent link="palm"/><child link="cam"/></joint></robot>'
    )
    with pytest.raises(FingerDetectionError) as info:
        Hand.load(path)
    msg = str(info.value)
    assert "fingers" in msg and "root_link" in msg and "\n" not in msg


# ---------------------------------------------------------------------------- examples
@pytest.mark.slow
def test_allegro_example_runs_quick() -> None:
    from pingrasp.examples import allegro_sphere

    out = io.StringIO()
    with redirect_stdout(out):
        assert allegro_sphere.main(["--quick"]) == 0
    text = out.getvalue()
    assert "equilibrium" in text and "incremental" in text and "linear" in text
    assert text.count(" N ") >= 6  # 2 directions x 3 methods


@pytest.mark.parametrize(
    ("example", "case"), [("allegro_sphere", ALLEGRO), ("g1_right_hand_sphere", G1)]
)
def test_example_grasp_files_match_authoring(example: str, case: str) -> None:
    grasp = load_grasp(example)
    fingers, radius, centre, compliance = CASES[case]
    assert grasp.hand.name == case
    again = author_grasp(
        grasp.hand,
        Sphere(radius),
        Pose(np.array(centre), np.eye(3)),
        fingers,
        squeeze=3.0,
        gains=3.0,
        mass=0.05,
        gravity=[0.0, 0.0, -9.81],
        compliance=compliance,
    )
    # 1e-7 rad: the file stores the floats authored on the machine that wrote it; the IK
    # stops at a tip-position tolerance of 1e-9 m, so q is only determined to about
    # tol / sigma_min(J) (J the fingers' point Jacobian, sigma_min ~ 1e-2 m/rad here), and
    # another BLAS reaches a different point of that set (8.9e-9 rad measured); the preload
    # (3 N per contact) turns with the contact frames: 3 N x 1e-8 rad ~ 3e-8 N, so 1e-7 N
    np.testing.assert_allclose(grasp.q, again.q, atol=1e-7)
    np.testing.assert_allclose(grasp.preload_vector(), again.preload_vector(), atol=1e-7)
    np.testing.assert_allclose(grasp.base_load, [0, 0, -0.05 * 9.81, 0, 0, 0], atol=1e-12)
    res = analyse(grasp, [np.array([0.0, 0.0, -1.0, 0, 0, 0])])[0]
    assert res.mode in LIMIT_MODES and res.alpha_max > 0.5
