"""Contacts on any link and the palm, several per finger (issue 15 items 2, 5 and 6).

Independent computations: finite differences of Pinocchio's forward kinematics for the
Jacobians of a point on a middle link; the analytic distance of two spheres for the
closest point of a link's collision geometry; today's fingertip contacts (the same point
named by link + point must give the same grasp and the same α_max in all three solvers).
"""

from __future__ import annotations

import dataclasses
import tomllib
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import pingrasp
from pingrasp.cli import main
from pingrasp.exceptions import IKError, InputError, UnknownNameError
from pingrasp.io.grasp_reader import grasp_file_from_dict, load_grasp_file
from pingrasp.io.grasp_writer import grasp_to_dict
from pingrasp.io.toml_writer import dumps_toml
from pingrasp.model.authoring import author_grasp
from pingrasp.model.grasp import Grasp
from pingrasp.model.link_geometry import link_distance
from pingrasp.model.links import LinkPoint, is_link_site
from pingrasp.model.objects import Cylinder, Pose, Sphere
from pingrasp.stability import analyse
from pingrasp.stability.checks import check_at_rest

ROOT = Path(__file__).resolve().parents[1]
ALLEGRO = ROOT / "examples" / "allegro_sphere.toml"
PAPER = ROOT / "examples" / "paper_planar.toml"
POWER = ROOT / "examples" / "allegro_power_cylinder.toml"
TIPS = ["link_3.0_tip", "link_7.0_tip", "link_11.0_tip"]
LINKS = ["palm_link", "link_1.0", "link_2.0", "link_5.0", "link_6.0", "link_9.0", "link_10.0"]


def _by_link(grasp: Grasp) -> Grasp:
    """The same grasp with every fingertip contact named by its link + point + radius."""
    names, points = [], {}
    for c in grasp.contacts:
        link = grasp.hand.finger(c.finger).tip_frame
        name = f"{link}#2"  # "link" alone is the finger of that tip link
        names.append(name)
        points[name] = LinkPoint(tuple(c.local_point), c.tip_radius)  # type: ignore[arg-type]
    comp = list(grasp.space.contact_components)
    return Grasp.from_configuration(
        grasp.hand,
        grasp.q,
        grasp.shape,
        grasp.pose,
        names,
        gains=np.asarray(grasp.gains),
        mu=[c.mu for c in grasp.contacts],
        compliance=np.array([c.compliance[comp] for c in grasp.contacts]),
        preload=np.array([c.preload[comp] for c in grasp.contacts]),
        planar=grasp.space.is_planar,
        mass=grasp.mass,
        base_load=np.asarray(grasp.base_load),
        link_points=points,
    )


# ----------------------------------------------------------------- fingertip by link


@pytest.mark.parametrize(
    ("example", "directions"),
    [
        (PAPER, [np.array([1.0, 0.0, 0.0]), np.array([0.0, 1.0, 0.5])]),
        (ALLEGRO, [np.array([1.0, 0, 0, 0, 0, 0]), np.array([0, 0, -1.0, 0, 0, 0])]),
    ],
)
@pytest.mark.parametrize(
    "method", ["linear", pytest.param("incremental", marks=pytest.mark.slow), "equilibrium"]
)
def test_fingertip_contact_by_link_and_point_reproduces_fingertip_result(
    example: Path, directions: list[Any], method: str
) -> None:
    grasp = pingrasp.load_grasp(example)
    linked = _by_link(grasp)
    assert all(is_link_site(linked.hand.finger(c.finger)) for c in linked.contacts)
    # the same points, frames and preloads: only round-off of p = oMf * local (1e-15 m)
    np.testing.assert_allclose(linked.grasp_map(), grasp.grasp_map(), rtol=0, atol=1e-12)
    np.testing.assert_allclose(linked.hand_jacobian(), grasp.hand_jacobian(), rtol=0, atol=1e-12)
    ref, got = analyse(grasp, directions, method), analyse(linked, directions, method)
    for a, b in zip(ref, got, strict=True):
        assert b.mode == a.mode
        # 1e-9 relative (the acceptance line): the two grasps differ by ~1e-16 in their
        # inputs, the solvers' tolerances are 1e-10 and both take the same steps
        assert b.alpha_max == pytest.approx(a.alpha_max, rel=1e-9, abs=1e-12)


# ------------------------------------------------------------------ middle link Jacobian


def test_contact_on_a_middle_link_matches_finite_difference_jacobians() -> None:
    hand = pingrasp.Hand.load("allegro_right_hand")
    rng = np.random.default_rng(7)
    v = rng.uniform(0.1, 0.6, hand.nv)
    q = hand.from_tangent(v)
    site = hand.finger("link_6.0")  # the middle finger's middle link
    assert is_link_site(site) and len(site.v_indices) == 3  # joints 4.0, 5.0, 6.0
    local = np.array([0.0098, 0.004, 0.015])  # on its inner face [m]
    p, jv, jw = hand.point_jacobians(q, site, local)
    h = 1e-6  # central differences: error ~ h² |p'''| ~ 1e-13 m/rad, round-off 1e-10
    fd_v = np.zeros((3, hand.nv))
    fd_w = np.zeros((3, hand.nv))
    rot0 = hand.frame_placement(q, site.tip_frame_id).rotation
    for i in range(hand.nv):
        dv = np.zeros(hand.nv)
        dv[i] = h
        qp, qm = hand.from_tangent(v + dv), hand.from_tangent(v - dv)
        fd_v[:, i] = (
            hand.point_position(qp, site, local) - hand.point_position(qm, site, local)
        ) / (2 * h)
        rp = hand.frame_placement(qp, site.tip_frame_id).rotation
        rm = hand.frame_placement(qm, site.tip_frame_id).rotation
        skew = (rp - rm) @ rot0.T / (2 * h)  # d R/dv Rᵀ = [ω]×
        fd_w[:, i] = [skew[2, 1], skew[0, 2], skew[1, 0]]
    np.testing.assert_allclose(jv, fd_v, rtol=0, atol=1e-8)
    np.testing.assert_allclose(jw, fd_w, rtol=0, atol=1e-8)
    # only the joints of the middle finger up to that link move it
    moving = set(np.flatnonzero(np.any(np.abs(jv) > 0, axis=0)))
    assert moving <= set(site.v_indices)
    np.testing.assert_allclose(p, hand.point_position(q, site, local), atol=1e-15)


def test_palm_contact_has_zero_jacobian() -> None:
    hand = pingrasp.Hand.load("allegro_right_hand")
    palm = hand.finger("palm_link")
    assert palm.v_indices == ()
    _, jv, jw = hand.point_jacobians(hand.neutral(), palm, np.array([0.0111, 0.0, -0.02]))
    assert not np.any(jv) and not np.any(jw)


def test_several_contacts_on_one_link_and_per_finger() -> None:
    grasp = pingrasp.load_grasp(POWER)
    index = [c.finger for c in grasp.contacts if c.finger in ("link_1.0", "link_2.0")]
    assert index == ["link_1.0", "link_2.0"]  # two links of the index finger + its tip
    # a second contact on link_1.0: the same point read twice gives the same contact
    data = tomllib.loads(POWER.read_text(encoding="utf-8"))
    extra = next(dict(c) for c in data["contacts"] if c.get("link") == "link_1.0")
    extra["preload"] = [0.0, 0.0, 0.0]  # no force on it: the preload stays internal
    data["contacts"].append(extra)
    again = grasp_file_from_dict(data, ROOT / "examples").grasp
    assert again.fingers[-1] == "link_1.0#2"
    np.testing.assert_array_equal(again.contacts[-1].local_point, again.contacts[4].local_point)


# ------------------------------------------------------------ closest point of a link


def test_closest_point_of_a_tip_sphere_is_the_analytic_one() -> None:
    hand = pingrasp.Hand.load("allegro_right_hand")
    q = hand.neutral()
    site = hand.finger("link_3.0_tip#2")  # the index tip link: one collision sphere
    geom = next(g for g in hand.collision_model.geometryObjects if g.name == "link_3.0_tip_0")
    centre = (hand.frame_placement(q, site.tip_frame_id) * geom.placement).translation
    r_tip = float(geom.geometry.radius)
    obj = Sphere(0.02)
    pose = Pose(centre + np.array([0.05, 0.01, -0.02]), np.eye(3))
    near = link_distance(hand, q, site, obj, pose)
    gap = np.linalg.norm(pose.position - centre) - r_tip - obj.radius
    u = (pose.position - centre) / np.linalg.norm(pose.position - centre)
    # GJK on two spheres: exact to its tolerance (1e-12 m)
    assert near.distance == pytest.approx(gap, abs=1e-10)
    np.testing.assert_allclose(near.link_point, centre + r_tip * u, atol=1e-9)
    np.testing.assert_allclose(near.object_point, pose.position - obj.radius * u, atol=1e-9)
    assert near.radius == r_tip


# ------------------------------------------------------------------------ power grasp


def test_power_grasp_example_is_stable_at_rest_and_holds_in_every_direction() -> None:
    gf = load_grasp_file(POWER)
    grasp = gf.grasp
    sites = {c.finger: grasp.hand.finger(c.finger) for c in grasp.contacts}
    links = [n for n, s in sites.items() if is_link_site(s)]
    assert "palm_link" in links and {"link_1.0", "link_2.0", "link_5.0", "link_6.0"} <= set(links)
    check = check_at_rest(grasp)
    assert check.stable_at_rest and check.base_load_held, check.problems()
    results = analyse(grasp)  # ±x, ±y, ±z
    for r in results:
        assert r.mode == "slip" and r.alpha_max > 1.0
    # the cylinder is symmetric about the hand's x-z plane: ±y alike (to the solver's 1e-6)
    assert results[2].alpha_max == pytest.approx(results[3].alpha_max, rel=1e-6)


def test_power_grasp_authoring_reproduces_the_shipped_file() -> None:
    shipped = pingrasp.load_grasp(POWER)
    again = author_grasp(
        shipped.hand,
        Cylinder(0.03, 0.14),
        Pose.from_xyz_rpy([0.0411, 0.0, -0.02], [1.5707963267948966, 0.0, 0.0]),
        [*TIPS, *LINKS],
        squeeze=3.0,
        gains=3.0,
        compliance=1e-4,
        mass=0.1,
        gravity=[0.0, 0.0, -9.81],
    )
    assert again.fingers == shipped.fingers
    # closing is 1-D root finding per joint (Brent, 1e-15): q is determined to round-off;
    # 1e-9 rad leaves room for another BLAS in the kinematics
    np.testing.assert_allclose(again.q, shipped.q, atol=1e-9)
    np.testing.assert_allclose(again.preload_vector(), shipped.preload_vector(), atol=1e-7)


def test_closing_stops_at_the_touch_of_each_link() -> None:
    grasp = pingrasp.load_grasp(POWER)
    for c in grasp.contacts:
        site = grasp.hand.finger(c.finger)
        if is_link_site(site):
            near = link_distance(grasp.hand, grasp.q, site, grasp.shape, grasp.pose)
            assert abs(near.distance) < 1e-9  # the closing accuracy (CLOSE_TOL)


def test_the_power_grasp_example_is_analysed_and_viewed(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    # issue 15 item 6: `pingrasp analyse` and `pingrasp view` on the shipped power grasp
    # (+x: the palm slips at 5.610145 N, benchmarks/README.md "Issue 15 — power grasp")
    plus_x = ["--direction", "1", "0", "0", "0", "0", "0"]
    assert main(["analyse", str(POWER), *plus_x]) == 0
    row = [line for line in capsys.readouterr().out.splitlines() if "palm_link" in line]
    assert len(row) == 1 and "5.610145" in row[0] and row[0].split()[-1] == "slip"
    page = tmp_path / "power.html"
    assert main(["view", str(POWER), "--html", str(page), *plus_x]) == 0
    assert page.stat().st_size > 10_000


def test_palm_that_does_not_touch_is_refused() -> None:
    hand = pingrasp.Hand.load("allegro_right_hand")
    pose = Pose.from_xyz_rpy([0.0451, 0.0, -0.02], [np.pi / 2, 0.0, 0.0])  # 4 mm off the palm
    with pytest.raises(IKError, match="palm_link does not move"):
        author_grasp(hand, Cylinder(0.03, 0.14), pose, ["palm_link", "link_1.0"], squeeze=1.0)


# ----------------------------------------------------------------------- grasp files


def test_link_contacts_round_trip_through_the_grasp_file() -> None:
    grasp = pingrasp.load_grasp(POWER)
    again = grasp_file_from_dict(grasp_to_dict(grasp), ROOT / "examples").grasp
    assert again.fingers == grasp.fingers
    np.testing.assert_array_equal(again.q, grasp.q)
    for a, b in zip(grasp.contacts, again.contacts, strict=True):
        np.testing.assert_allclose(b.local_point, a.local_point, atol=1e-15)
        np.testing.assert_array_equal(b.preload, a.preload)
        assert b.tip_radius == a.tip_radius


def test_configuration_by_joint_name_equals_the_list() -> None:
    data = tomllib.loads(ALLEGRO.read_text(encoding="utf-8"))
    ref = grasp_file_from_dict(data, ROOT / "examples").grasp
    names = ref.hand.joint_names
    data["grasp"]["q"] = {n: float(x) for n, x in zip(names, ref.q, strict=True) if x != 0.0}
    data["grasp"]["q"]["default"] = 0.0
    again = grasp_file_from_dict(data, ROOT / "examples").grasp
    np.testing.assert_array_equal(again.q, ref.q)


def test_hand_base_pose_in_the_world_gives_the_same_grasp() -> None:
    data = tomllib.loads(ALLEGRO.read_text(encoding="utf-8"))
    ref = grasp_file_from_dict(data, ROOT / "examples")
    base = Pose.from_xyz_rpy([0.3, -0.2, 0.9], [0.4, -0.3, 1.2])
    world = base.compose(ref.grasp.pose)
    data["hand"]["position"] = base.position.tolist()
    data["hand"]["rpy"] = [0.4, -0.3, 1.2]
    data["object"]["position"] = world.position.tolist()
    data["object"].pop("rpy")
    data["object"]["rotation"] = world.rotation.tolist()
    g_world = base.rotation @ np.array([0.0, 0.0, -9.81])
    data["load"]["gravity"] = g_world.tolist()
    d_world = np.concatenate([base.rotation @ [0.0, 0.0, -1.0], np.zeros(3)])
    data["analysis"] = {"directions": [d_world.tolist()]}
    moved = grasp_file_from_dict(data, ROOT / "examples")
    # the same grasp in the base frame, to the round-off of two rotations (1e-15)
    np.testing.assert_allclose(moved.grasp.pose.position, ref.grasp.pose.position, atol=1e-14)
    np.testing.assert_allclose(moved.grasp.base_load, ref.grasp.base_load, atol=1e-14)
    assert moved.directions is not None
    np.testing.assert_allclose(moved.directions[0], [0, 0, -1.0, 0, 0, 0], atol=1e-14)
    a = analyse(ref.grasp, [np.array([0, 0, -1.0, 0, 0, 0])], "linear")[0]
    b = analyse(moved.grasp, moved.directions, "linear")[0]
    assert b.alpha_max == pytest.approx(a.alpha_max, rel=1e-9)


def test_preload_in_world_axes_equals_contact_axes() -> None:
    data = tomllib.loads(ALLEGRO.read_text(encoding="utf-8"))
    ref = grasp_file_from_dict(data, ROOT / "examples").grasp
    frames = ref.contact_frames()
    for k, c in enumerate(data["contacts"]):
        c["preload_world"] = (frames[k] @ np.asarray(c.pop("preload"))).tolist()
    again = grasp_file_from_dict(data, ROOT / "examples").grasp
    # one rotation there and back: 1e-15 N on forces of 5 N
    np.testing.assert_allclose(again.preload_vector(), ref.preload_vector(), atol=1e-13)


# ---------------------------------------------------------------------------- sweeps


def test_sweeps_accept_link_contacts() -> None:
    from pingrasp.design.parameters import Parameterisation, parse_parameter

    grasp = pingrasp.load_grasp(POWER)
    par = Parameterisation(grasp, ["gain.link_2.0", "compliance"])
    moved = par.apply([2.0, 2e-4])
    idx = list(grasp.hand.finger("link_2.0").v_indices)
    np.testing.assert_array_equal(moved.gains[idx], 2.0)
    assert moved.fingers == grasp.fingers
    with pytest.raises(InputError, match="keeps its point on the link"):
        parse_parameter(grasp, "contact.link_2.0.angle")


# ------------------------------------------------------------------------- bad input


def _write(tmp_path: Path, data: dict[str, Any]) -> Path:
    path = tmp_path / "grasp.toml"
    path.write_text(dumps_toml(data), encoding="utf-8")
    return path


def _power() -> dict[str, Any]:
    data = tomllib.loads(POWER.read_text(encoding="utf-8"))
    return data


@pytest.mark.parametrize(
    ("mutate", "field"),
    [
        (lambda c: c.update(link="link_99.0"), "contacts[4].link"),
        (lambda c: c.update(point=[0.0, 0.01]), "contacts[4].point"),
        (lambda c: c.update(point="near"), "contacts[4].point"),
        (lambda c: c.update(radius=-1.0), "contacts[4].radius"),
        (lambda c: c.update(finger="link_3.0_tip"), "contacts[4].link"),
    ],
)
def test_bad_link_contacts_exit_2_naming_the_field(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], mutate: Any, field: str
) -> None:
    data = _power()
    mutate(data["contacts"][4])  # the contact on link_1.0
    data["hand"]["urdf"] = "allegro_right_hand"
    assert main(["analyse", str(_write(tmp_path, data)), "--method", "linear"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith(f"pingrasp: error: {field}"), err


def test_closest_point_on_a_link_without_collision_geometry_exits_2(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    data = tomllib.loads(PAPER.read_text(encoding="utf-8"))
    data["contacts"].append({"link": "finger1_link3", "preload": [0.0, 0.0]})
    assert main(["analyse", str(_write(tmp_path, data)), "--method", "linear"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("pingrasp: error: contacts[2].link"), err
    assert "no collision geometry" in err[0]


def test_unknown_link_in_python_names_the_links() -> None:
    hand = pingrasp.Hand.load("allegro_right_hand")
    with pytest.raises(UnknownNameError, match="finger"):
        hand.finger("no_such_link")
    with pytest.raises(InputError, match=r"link_1\.0#2"):
        hand.finger("link_1.0#x")


def test_cli_grasp_with_links_writes_the_power_grasp(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "power.toml"
    args = [
        "grasp", "allegro_right_hand", "--object", "cylinder", "--radius", "0.03",
        "--length", "0.14", "--position", "0.0411", "0", "-0.02",
        "--rpy", "1.5707963267948966", "0", "0",
        "--fingers", "link_3.0_tip", "link_7.0_tip", "link_11.0_tip",
        "--links", "palm_link", "link_1.0", "link_2.0", "link_5.0", "link_6.0",
        "link_9.0", "link_10.0", "--squeeze", "3", "--gains", "3", "--compliance", "1e-4",
        "--mass", "0.1", "--gravity", "0", "0", "-9.81", "-o", str(out),
    ]  # fmt: skip
    assert main(args) == 0
    written = pingrasp.load_grasp(out)
    shipped = pingrasp.load_grasp(POWER)
    np.testing.assert_allclose(written.q, shipped.q, atol=1e-9)  # as the authoring test
    assert "palm_link" in capsys.readouterr().out
    assert main(["grasp", "allegro_right_hand", "--radius", "0.03", "--position", "0.05",
                 "0", "0", "--links", "no_link"]) == 2  # fmt: skip
    assert capsys.readouterr().err.startswith("pingrasp: error: --links")


def test_exact_model_moves_link_contacts_with_their_links() -> None:
    """At the limit state the servo torques balance the contact forces applied at the
    links' material points *at the limit configuration* (fixed material points)."""
    base = pingrasp.load_grasp(POWER)
    grasp = base.replace(contacts=[dataclasses.replace(c, rolling=False) for c in base.contacts])
    hand = grasp.hand

    def torque(q: np.ndarray, forces: list[np.ndarray]) -> np.ndarray:
        out = np.zeros(hand.nv)
        for c, f in zip(grasp.contacts, forces, strict=True):
            out += hand.point_jacobians(q, hand.finger(c.finger), c.local_point).linear.T @ f
        return out

    kq = np.asarray(grasp.gains)
    v0 = hand.to_tangent(grasp.q)
    rest = [grasp.pose.rotation @ c.frame @ c.preload for c in grasp.contacts]
    v_ref = v0 + torque(grasp.q, rest) / kq  # the servo set points that hold the preload
    res = analyse(grasp, [np.array([0.0, 0.0, -1.0, 0.0, 0.0, 0.0])])[0]
    rot = res.pose[:3, :3]
    forces = [
        rot @ c.frame @ phi for c, phi in zip(grasp.contacts, res.contact_forces, strict=True)
    ]
    servo = kq * (v_ref - hand.to_tangent(res.q))
    # the solver's residual tolerance: 1e-10 N·m (measured 5e-16); Jacobians at q0 miss by 1e-2
    np.testing.assert_allclose(torque(res.q, forces), servo, rtol=0, atol=1e-10)
    assert np.max(np.abs(torque(grasp.q, forces) - servo)) > 1e-4


@pytest.mark.parametrize(
    ("mutate", "field"),
    [
        (lambda d: d["grasp"].update(q={"joint_99": 0.1, "default": 0.0}), "grasp.q.joint_99"),
        (lambda d: d["grasp"].update(q={"joint_0.0": 0.1}), "grasp.q"),
        (lambda d: d["contacts"][0].update(preload_world=[0.0, 0.0, 1.0]), "contacts[0]"),
        (lambda d: d["hand"].update(rpy=[0.0, 0.0]), "hand.rpy"),
        (lambda d: d["hand"].update(rpy=[0.0, 0.0, 0.0], quat_xyzw=[0, 0, 0, 1.0]), "hand."),
    ],
)
def test_bad_grasp_file_fields_exit_2(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], mutate: Any, field: str
) -> None:
    data = tomllib.loads(ALLEGRO.read_text(encoding="utf-8"))
    mutate(data)
    assert main(["analyse", str(_write(tmp_path, data)), "--method", "linear"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith(f"pingrasp: error: {field}"), err


def test_planar_hand_base_turned_out_of_the_plane_is_refused(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    data = tomllib.loads(PAPER.read_text(encoding="utf-8"))
    data["hand"]["rpy"] = [0.3, 0.0, 0.0]
    assert main(["analyse", str(_write(tmp_path, data)), "--method", "linear"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "x-y plane and turn about z only" in err[0], err


def test_planar_hand_base_turned_about_z_gives_the_same_alpha(tmp_path: Path) -> None:
    data = tomllib.loads(PAPER.read_text(encoding="utf-8"))
    ref = grasp_file_from_dict(data, ROOT / "examples")
    base = Pose.from_xyz_rpy([0.5, -0.2, 0.0], [0.0, 0.0, 0.7])
    world = base.compose(ref.grasp.pose)
    data["hand"].update(position=[0.5, -0.2, 0.0], rpy=[0.0, 0.0, 0.7])
    data["object"]["position"] = world.position.tolist()
    data["object"]["rpy"] = [0.0, 0.0, 0.7]
    data["load"]["gravity"] = (base.rotation @ [0.0, -9.81, 0.0]).tolist()
    assert ref.directions is not None
    dirs = [[*(base.rotation[:2, :2] @ d[:2]), d[2]] for d in ref.directions]
    data["analysis"]["directions"] = [[float(x) for x in d] for d in dirs]
    moved = grasp_file_from_dict(data, ROOT / "examples")
    assert moved.directions is not None
    a = analyse(ref.grasp, ref.directions, "linear")
    b = analyse(moved.grasp, moved.directions, "linear")
    for x, y in zip(a, b, strict=True):
        # two rotations by 0.7 rad and back: round-off 1e-15 in every input
        assert y.alpha_max == pytest.approx(x.alpha_max, rel=1e-9)


def test_simulate_refuses_link_contacts(capsys: pytest.CaptureFixture[str]) -> None:
    pytest.importorskip("mujoco")
    assert main(["simulate", str(POWER), "--direction", "1", "0", "0", "0", "0", "0"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("pingrasp: error: contacts:"), err
    assert "palm_link" in err[0]
