"""Coupled (URDF <mimic>) joints: actuated coordinates, J·S, limits, stiffness, solvers."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from pingrasp import Disc, Grasp, Hand, Pose, analyse, max_disturbance
from pingrasp.exceptions import ModelLoadError

L = 0.1  # link length [m]
A1, B1 = 0.6, 0.2  # finger 1: q3 = A1 q2 + B1
A2, B2 = 0.6, -0.2  # finger 2 (mirror image): q3 = A2 q2 + B2
KP = np.array([4.0, 2.5, 4.0, 2.5])  # actuated gains [N·m/rad]
SQUEEZE = 2.0  # [N]

# Central differences, h = 1e-6: truncation ~ h² ~ 1e-12, round-off ~ 1e-16 / h ~ 1e-10
# relative to quantities of order 1 (positions 0.3 m, forces 3 N): 1e-8 has margin.
FD_STEP = 1e-6
FD_TOL = 1e-8


def finger_xml(k: int, base_x: float, mult: float, offset: float) -> str:
    joints = ""
    parent = "palm"
    for j in (1, 2, 3):
        origin = f"{base_x} 0 0" if j == 1 else f"0 {L} 0"
        mimic = f'<mimic joint="f{k}_j2" multiplier="{mult}" offset="{offset}"/>' if j == 3 else ""
        limit = 'lower="-1.0" upper="1.0"' if j == 3 else 'lower="-2.0" upper="2.0"'
        joints += (
            f'<link name="f{k}_l{j}"/>'
            f'<joint name="f{k}_j{j}" type="revolute"><parent link="{parent}"/>'
            f'<child link="f{k}_l{j}"/><origin xyz="{origin}"/><axis xyz="0 0 1"/>'
            f'<limit {limit} effort="5" velocity="3"/>{mimic}</joint>'
        )
        parent = f"f{k}_l{j}"
    joints += (
        f'<link name="f{k}_tip"/><joint name="f{k}_tip_joint" type="fixed">'
        f'<parent link="{parent}"/><child link="f{k}_tip"/><origin xyz="0 {L} 0"/></joint>'
    )
    return joints


def write_hand(tmp_path: Path) -> Path:
    path = tmp_path / "mimic_planar.urdf"
    path.write_text(
        '<?xml version="1.0"?><robot name="mimic_planar"><link name="palm"/>'
        + finger_xml(1, 0.1, A1, B1)
        + finger_xml(2, -0.1, A2, B2)
        + "</robot>"
    )
    return path


@pytest.fixture(scope="module")
def hand(tmp_path_factory: pytest.TempPathFactory) -> Hand:
    return Hand.load(write_hand(tmp_path_factory.mktemp("mimic")))


def u(phi: float) -> np.ndarray:
    return np.array([-np.sin(phi), np.cos(phi)])


def du(phi: float) -> np.ndarray:
    return np.array([-np.cos(phi), -np.sin(phi)])


def tip_and_js(base_x: float, t1: float, t2: float, a: float, b: float) -> tuple:
    """Tip (x, y) and J·S (2, 2) of one finger in closed form (q3 = a q2 + b)."""
    p1, p2, p3 = t1, t1 + t2, t1 + t2 + a * t2 + b
    tip = np.array([base_x, 0.0]) + L * (u(p1) + u(p2) + u(p3))
    col1 = L * (du(p1) + du(p2) + du(p3))
    col2 = L * (du(p2) + (1.0 + a) * du(p3))
    return tip, np.column_stack([col1, col2])


# Actuated configuration: finger 1 (t1, t2), finger 2 its mirror image.
T1, T2 = -0.5, 0.45
Q = np.array([T1, T2, -T1, -T2])


def disc_grasp(hand: Hand, kp: np.ndarray = KP) -> Grasp:
    tip1, _ = tip_and_js(0.1, T1, T2, A1, B1)
    centre = np.array([0.0, tip1[1], 0.0])  # by symmetry the tips are at (±x, y)
    return Grasp.from_configuration(
        hand,
        Q,
        Disc(float(tip1[0])),
        Pose(centre, np.eye(3)),
        ["f1_tip", "f2_tip"],
        gains=kp,
        squeeze=SQUEEZE,
        mu=0.8,
    )


def test_actuated_coordinates_and_coupling(hand: Hand) -> None:
    assert hand.nq == hand.nv == 4
    assert hand.joint_names == ["f1_j1", "f1_j2", "f2_j1", "f2_j2"]
    assert hand.has_coupling
    assert {(m.joint, m.mimicked) for m in hand.mimics} == {
        ("f1_j3", "f1_j2"),
        ("f2_j3", "f2_j2"),
    }
    s = hand.coupling_matrix()
    expected = np.zeros((6, 4))
    rows = {n: i for i, n in enumerate(hand.all_joint_names)}
    for col, name in enumerate(hand.joint_names):
        expected[rows[name], col] = 1.0
    expected[rows["f1_j3"], 1] = A1
    expected[rows["f2_j3"], 3] = A2
    np.testing.assert_array_equal(s, expected)
    full = hand.full_configuration(Q)
    assert full["f1_j3"] == pytest.approx(A1 * T2 + B1, abs=1e-15)
    assert full["f2_j3"] == pytest.approx(A2 * -T2 + B2, abs=1e-15)
    finger = hand.finger("f1_tip")
    assert finger.joint_names == ("f1_j1", "f1_j2") and finger.v_indices == (0, 1)


def test_limits_intersect_the_coupled_joint_limits(hand: Hand) -> None:
    # q3 = 0.6 q2 ± 0.2 in [-1, 1]  =>  q2 in [(-1 ∓ 0.2)/0.6, (1 ∓ 0.2)/0.6]
    lo, hi = hand.lower_limits, hand.upper_limits
    np.testing.assert_allclose(lo, [-2.0, -2.0, -2.0, -0.8 / 0.6], atol=1e-12)
    np.testing.assert_allclose(hi, [2.0, 0.8 / 0.6, 2.0, 2.0], atol=1e-12)


def test_kinematics_match_closed_form(hand: Hand) -> None:
    for k, (base, a, b, t1, t2) in enumerate(
        [(0.1, A1, B1, T1, T2), (-0.1, A2, B2, -T1, -T2)], start=1
    ):
        tip, js = tip_and_js(base, t1, t2, a, b)
        p, jv, _ = hand.point_jacobians(Q, hand.finger(f"f{k}_tip"), np.zeros(3))
        # 1e-12: closed form and Pinocchio agree to round-off
        np.testing.assert_allclose(p[:2], tip, atol=1e-12)
        cols = slice(2 * (k - 1), 2 * k)
        np.testing.assert_allclose(jv[:2, cols], js, atol=1e-12)
        assert np.all(jv[:, [i for i in range(4) if i not in range(4)[cols]]] == 0.0)


def test_object_stiffness_closed_form(hand: Hand) -> None:
    grasp = disc_grasp(hand)
    tip1, js1 = tip_and_js(0.1, T1, T2, A1, B1)
    tip2, js2 = tip_and_js(-0.1, -T1, -T2, A2, B2)
    centre = np.array([0.0, tip1[1]])
    # contact frames (t, n): n into the disc, t = Rz(+90°) n
    n1, n2 = np.array([-1.0, 0.0]), np.array([1.0, 0.0])
    r1, r2 = (np.column_stack([[-n[1], n[0]], n]) for n in (n1, n2))
    jc = np.zeros((4, 4))
    jc[0:2, 0:2] = r1.T @ js1
    jc[2:4, 2:4] = r2.T @ js2
    kc = np.linalg.inv(jc @ np.diag(1.0 / KP) @ jc.T)
    g = np.zeros((3, 4))
    for k, (r, c) in enumerate([(r1, tip1), (r2, tip2)]):
        arm = c - centre
        g[:2, 2 * k : 2 * k + 2] = r
        g[2, 2 * k : 2 * k + 2] = np.array([-arm[1], arm[0]]) @ r
    ko = g @ kc @ g.T
    # 1e-9 relative: two exact computations of a well-conditioned 3x3 product
    np.testing.assert_allclose(grasp.object_stiffness(), ko, rtol=1e-9, atol=1e-9)
    # the coupling matters: J without the (1 + a) factor gives another stiffness
    js1_wrong = js1.copy()
    js1_wrong[:, 1] = tip_and_js(0.1, T1, T2, 0.0, B1 + A1 * T2)[1][:, 1]
    jc_wrong = jc.copy()
    jc_wrong[0:2, 0:2] = r1.T @ js1_wrong
    ko_wrong = g @ np.linalg.inv(jc_wrong @ np.diag(1.0 / KP) @ jc_wrong.T) @ g.T
    assert np.max(np.abs(ko_wrong - ko)) > 0.05 * np.max(np.abs(ko))


def test_linear_limit_closed_form(hand: Hand) -> None:
    grasp = disc_grasp(hand)
    d = np.array([0.0, -1.0, 0.0])  # push the disc down (Fy < 0)
    g, kc = grasp.grasp_map(), grasp.contact_stiffness()
    dphi = -kc @ g.T @ np.linalg.solve(grasp.object_stiffness(), d)  # per unit α
    phi0 = grasp.preload_vector()
    alphas = []
    for k in range(2):
        t0, n0 = phi0[2 * k], phi0[2 * k + 1]
        dt, dn = dphi[2 * k], dphi[2 * k + 1]
        for sign in (1.0, -1.0):  # μ (n0 + α dn) − sign (t0 + α dt) >= 0
            rate = 0.8 * dn - sign * dt
            if rate < 0:
                alphas.append(-(0.8 * n0 - sign * t0) / rate)
    res = max_disturbance(grasp, d, method="linear")
    assert res.mode == "slip"
    # 1e-9 relative: the same closed form
    assert res.alpha_max == pytest.approx(min(alphas), rel=1e-9)


def test_solvers_run_on_the_coupled_hand(hand: Hand) -> None:
    grasp = disc_grasp(hand)
    dirs = [np.array([0.0, -1.0, 0.0]), np.array([1.0, 0.0, 0.0])]
    eq = analyse(grasp, dirs, method="equilibrium")
    lin = analyse(grasp, dirs, method="linear")
    for e, li in zip(eq, lin, strict=True):
        assert e.mode in ("slip", "separation", "instability", "joint_limit")
        assert e.alpha_max > 0.1
        # the exact model departs from the linear one at large loads, not by a factor 2
        assert 0.5 * li.alpha_max < e.alpha_max < 2.0 * li.alpha_max
        assert e.q.shape == (4,)


def test_contact_hessian_term_matches_finite_differences(hand: Hand) -> None:
    rng = np.random.default_rng(5)
    for _ in range(3):
        q = hand.from_tangent(rng.uniform(-1.0, 1.0, 4))
        for finger in hand.fingers:
            local = rng.uniform(-0.02, 0.02, 3)
            lam = rng.normal(0.0, 3.0, 3)
            k = hand.contact_hessian_term(q, finger, local, lam)
            k_fd = np.zeros_like(k)
            for i in range(hand.nv):
                dv = np.zeros(hand.nv)
                dv[i] = FD_STEP
                jp = hand.point_jacobians(hand.integrate(q, dv), finger, local)[1]
                jm = hand.point_jacobians(hand.integrate(q, -dv), finger, local)[1]
                k_fd[:, i] = (jp.T @ lam - jm.T @ lam) / (2 * FD_STEP)
            np.testing.assert_allclose(k, k_fd, rtol=0, atol=FD_TOL)
            np.testing.assert_allclose(k, k.T, rtol=0, atol=1e-14)  # a Hessian


def test_inline_ancestor_formula_is_not_exact_with_coupling(hand: Hand) -> None:
    """Why the model must call contact_hessian_term for coupled hands."""
    finger = hand.finger("f1_tip")
    lam = np.array([1.0, -2.0, 0.0])
    _, jv, jw = hand.point_jacobians(Q, finger, np.zeros(3))
    m1 = jv.T @ np.cross(lam, jw.T).T
    inline = np.where(hand.strict_ancestors().T, m1, m1.T)
    exact = hand.contact_hessian_term(Q, finger, np.zeros(3), lam)
    assert np.max(np.abs(inline - exact)) > 1e-3


def test_mimic_repairs_and_notes(tmp_path: Path) -> None:
    text = write_hand(tmp_path).read_text()
    # a <mimic> naming a joint by the end of its name (as alex_psyonic_hands does)
    path = tmp_path / "suffix.urdf"
    path.write_text(text.replace('mimic joint="f1_j2"', 'mimic joint="j2"'))
    hand = Hand.load(path)
    assert {(m.joint, m.mimicked) for m in hand.mimics} >= {("f1_j3", "f1_j2")}
    assert any("read as 'f1_j2'" in n for n in hand.notes)
    # a <mimic> naming no joint: left independent, said in the notes
    path = tmp_path / "dangling.urdf"
    path.write_text(text.replace('mimic joint="f1_j2"', 'mimic joint="nope"'))
    hand = Hand.load(path)
    assert hand.nv == 5 and "f1_j3" in hand.joint_names
    assert any("'nope'" in n and "independent" in n for n in hand.notes)
    # mimic=False: every joint independent
    assert Hand.from_urdf(write_hand(tmp_path), mimic=False).nv == 6


def test_followed_joint_later_in_the_tree(tmp_path: Path) -> None:
    """A follower before its leader: the group is actuated through its first joint."""
    path = tmp_path / "later.urdf"
    # two one-joint fingers on the palm; "a_j" (first in the tree) mimics "b_j"
    path.write_text(
        '<?xml version="1.0"?><robot name="later"><link name="palm"/>'
        '<link name="a"/><link name="b"/><link name="a_tip"/><link name="b_tip"/>'
        '<joint name="a_j" type="revolute"><parent link="palm"/><child link="a"/>'
        '<origin xyz="0.05 0 0"/><axis xyz="0 0 1"/><limit lower="-1" upper="1" '
        'effort="1" velocity="1"/><mimic joint="b_j" multiplier="-2" offset="0.1"/></joint>'
        '<joint name="b_j" type="revolute"><parent link="palm"/><child link="b"/>'
        '<origin xyz="-0.05 0 0"/><axis xyz="0 0 1"/><limit lower="-1" upper="1" '
        'effort="1" velocity="1"/></joint>'
        '<joint name="at" type="fixed"><parent link="a"/><child link="a_tip"/>'
        '<origin xyz="0 0.1 0"/></joint>'
        '<joint name="bt" type="fixed"><parent link="b"/><child link="b_tip"/>'
        '<origin xyz="0 0.1 0"/></joint></robot>'
    )
    hand = Hand.load(path)
    first = hand.model.names[1]
    assert hand.nv == 1 and hand.joint_names == [first]
    assert any("actuated through" in n for n in hand.notes)
    full = hand.full_configuration(hand.from_tangent([0.3]))
    # whatever the actuated joint, the URDF's coupling holds: a = -2 b + 0.1
    assert full["a_j"] == pytest.approx(-2.0 * full["b_j"] + 0.1, abs=1e-14)
    # and the limits of both joints hold: |a| <= 1 and |b| <= 1
    for v in (hand.lower_limits[0], hand.upper_limits[0]):
        f = hand.full_configuration(hand.from_tangent([v]))
        assert abs(f["a_j"]) <= 1.0 + 1e-12 and abs(f["b_j"]) <= 1.0 + 1e-12


def test_coupling_a_continuous_joint_is_refused(tmp_path: Path) -> None:
    text = write_hand(tmp_path).read_text()
    path = tmp_path / "cont.urdf"
    path.write_text(
        text.replace(
            '<joint name="f1_j2" type="revolute">', '<joint name="f1_j2" type="continuous">'
        )
    )
    with pytest.raises(ModelLoadError, match="mimic=False"):
        Hand.load(path)


DATA = Path(__file__).parent / "data"


def test_mimic_table_when_followers_are_declared_out_of_order() -> None:
    """c follows b and d follows a: Pinocchio's two mimic lists are not in matching order.

    tests/data/mimic_out_of_order.urdf: one planar chain a, b, c, d (z axes, 40 mm links
    along y), c = 0.5 b + 0.1 and d = -0.8 a + 0.2. The table, the full configuration and
    the tip position (closed form) must all use those leaders.
    """
    from pingrasp.cli.hands import describe_hand

    hand = Hand.load(DATA / "mimic_out_of_order.urdf")
    table = {m.joint: (m.mimicked, m.multiplier, m.offset) for m in hand.mimics}
    assert table == {"c": ("b", 0.5, 0.1), "d": ("a", -0.8, 0.2)}
    qa, qb, qe = 0.3, -0.4, 0.5
    full = hand.full_configuration(hand.from_tangent([qa, qb, qe]))
    # exact arithmetic on a few doubles: 1e-12
    assert full["c"] == pytest.approx(0.5 * qb + 0.1, abs=1e-12)
    assert full["d"] == pytest.approx(-0.8 * qa + 0.2, abs=1e-12)
    finger = next(f for f in hand.fingers if f.tip_frame == "tip")
    angles = np.cumsum([qa, qb, full["c"], full["d"]])
    tip = np.array([0.02, 0.0]) + 0.04 * np.stack([-np.sin(angles), np.cos(angles)]).sum(axis=1)
    p = hand.tip_center(hand.from_tangent([qa, qb, qe]), finger)
    assert p[:2] == pytest.approx(tip, abs=1e-12)  # forward kinematics, round-off only
    shown = {j["name"]: j["mimics"] for j in describe_hand(hand)["joints"]}
    assert shown == {"a": None, "b": None, "c": "b", "d": "a", "e": None}
