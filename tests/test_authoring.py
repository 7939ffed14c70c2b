"""Grasp authoring (close fingertips by IK, squeeze in null(G)) and the hand CLI commands."""

from __future__ import annotations

import argparse
import io
import json
from pathlib import Path

import numpy as np
import pytest

from pingrasp import Grasp, Hand, Pose, Sphere
from pingrasp.cli.hands import cmd_grasp, cmd_hands, cmd_inspect, register, resolve_finger
from pingrasp.exceptions import IKError, InputError, InternalForceError, UnknownNameError
from pingrasp.io.grasp_reader import load_grasp
from pingrasp.model.authoring import (
    author_grasp,
    close_fingers,
    internal_forces,
    open_configuration,
)

THUMB, INDEX, MIDDLE = "link_15.0_tip", "link_3.0_tip", "link_7.0_tip"
FINGERS = [THUMB, INDEX, MIDDLE]
SPHERE = Sphere(0.035)
POSE = Pose(np.array([0.08, 0.04, 0.05]), np.eye(3))
#: IK tolerance of the closing [m] (authoring.CLOSE_TOL).
TOL = 1e-9


@pytest.fixture(scope="module")
def allegro() -> Hand:
    return Hand.load("allegro_right_hand")


@pytest.fixture(scope="module")
def closed(allegro: Hand) -> np.ndarray:
    return close_fingers(allegro, SPHERE, POSE, FINGERS)


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="pingrasp")
    register(p.add_subparsers(required=True))
    return p


# ------------------------------------------------------------------------------ closing
def test_open_configuration_is_neutral_clipped(allegro: Hand) -> None:
    v = allegro.to_tangent(open_configuration(allegro))
    expected = np.clip(np.zeros(allegro.nv), allegro.lower_limits, allegro.upper_limits)
    np.testing.assert_array_equal(v, expected)
    assert np.any(expected != 0.0)  # the Allegro thumb's zero is outside its limits


def test_closing_puts_tip_spheres_on_the_surface(allegro: Hand, closed: np.ndarray) -> None:
    q_open = open_configuration(allegro)
    for name in FINGERS:
        f = allegro.finger(name)
        dist = SPHERE.signed_distance(POSE.inverse_point(allegro.tip_center(closed, f)))
        assert dist == pytest.approx(f.tip_radius, abs=TOL)  # tangent, from outside
    v, v_open = allegro.to_tangent(closed), allegro.to_tangent(q_open)
    lo, hi = allegro.lower_limits, allegro.upper_limits
    assert np.all(v >= lo - 1e-12) and np.all(v <= hi + 1e-12)
    ring = allegro.finger("link_11.0_tip").v_indices
    np.testing.assert_array_equal(v[list(ring)], v_open[list(ring)])  # not closed


def test_closing_is_the_smallest_motion(allegro: Hand, closed: np.ndarray) -> None:
    """KKT: v − v_open is a combination of the constraint gradients (free joints)."""
    v, v_open = allegro.to_tangent(closed), allegro.to_tangent(open_configuration(allegro))
    lo, hi = allegro.lower_limits, allegro.upper_limits
    used = sorted({i for n in FINGERS for i in allegro.finger(n).v_indices})
    free = [i for i in used if lo[i] + 1e-9 < v[i] < hi[i] - 1e-9]
    rows = []
    for name in FINGERS:
        f = allegro.finger(name)
        p, jv, _ = allegro.point_jacobians(closed, f, f.tip_center)
        n_out = (p - POSE.position) / np.linalg.norm(p - POSE.position)
        rows.append(n_out @ jv)
    grad = np.array(rows)[:, free]  # (3, k)
    dv = (v - v_open)[free]
    coef = np.linalg.lstsq(grad.T, dv, rcond=None)[0]
    # 1e-6 rad: SLSQP's optimality tolerance on a ~1 rad motion
    assert np.linalg.norm(grad.T @ coef - dv) < 1e-6
    assert np.linalg.norm(dv) > 0.3  # a real closing motion


def test_closing_at_chosen_points(allegro: Hand, closed: np.ndarray) -> None:
    # ask for the index contact 5 mm from where it closes freely, on the surface
    f = allegro.finger(INDEX)
    free_point = POSE.position + SPHERE.radius * (
        (allegro.tip_center(closed, f) - POSE.position)
        / np.linalg.norm(allegro.tip_center(closed, f) - POSE.position)
    )
    wanted = free_point + np.array([0.0, -0.005, 0.0])
    q = close_fingers(allegro, SPHERE, POSE, FINGERS, points={INDEX: wanted})
    grasp = Grasp.from_configuration(allegro, q, SPHERE, POSE, FINGERS)
    k = FINGERS.index(INDEX)
    surface = SPHERE.closest_point(POSE.inverse_point(wanted))[0]
    # 1e-8 m: IK tolerance on the tip centre
    np.testing.assert_allclose(grasp.contact_points()[k], POSE.transform_point(surface), atol=1e-8)


@pytest.mark.slow
def test_unreachable_object_says_what_to_change(allegro: Hand) -> None:
    far = Pose(np.array([0.3, 0.0, 0.1]), np.eye(3))
    with pytest.raises(IKError) as info:
        close_fingers(allegro, SPHERE, far, FINGERS)
    msg = str(info.value)
    assert "--position" in msg and "--fingers" in msg and "\n" not in msg
    assert "away from the surface" in msg and THUMB in msg
    assert info.value.residual > 0.05


def test_links_inside_the_object_are_refused(allegro: Hand) -> None:
    # the sphere sits on the palm: closing would push knuckles into it
    inside = Pose(np.array([0.06, 0.0, 0.06]), np.eye(3))
    with pytest.raises(IKError, match="inside the object"):
        close_fingers(allegro, SPHERE, inside, FINGERS)


def test_bad_finger_lists(allegro: Hand) -> None:
    with pytest.raises(UnknownNameError, match=r"link_3\.0_tip"):
        close_fingers(allegro, SPHERE, POSE, ["thumb"])
    with pytest.raises(InputError, match="each finger once"):
        close_fingers(allegro, SPHERE, POSE, [INDEX, INDEX])
    with pytest.raises(InputError, match="points"):
        close_fingers(allegro, SPHERE, POSE, [INDEX], points={THUMB: [0, 0, 0]})


# ------------------------------------------------------------------------ internal force
def draft(allegro: Hand, q: np.ndarray, mu: float) -> Grasp:
    return Grasp.from_configuration(allegro, q, SPHERE, POSE, FINGERS, mu=mu)


def test_squeeze_is_the_projected_push_when_it_fits(allegro: Hand, closed: np.ndarray) -> None:
    force = internal_forces(draft(allegro, closed, 1.0), 3.0)
    assert not force.corrected
    reference = Grasp.from_configuration(allegro, closed, SPHERE, POSE, FINGERS, squeeze=3.0)
    # 1e-12 N: the same projection
    np.testing.assert_allclose(force.phi.ravel(), reference.preload_vector(), atol=1e-12)


def test_squeeze_corrected_into_the_cones(allegro: Hand, closed: np.ndarray) -> None:
    g = draft(allegro, closed, 0.2)
    projected = Grasp.from_configuration(
        allegro, closed, SPHERE, POSE, FINGERS, squeeze=3.0, mu=10.0
    ).preload_vector()
    assert np.min(g.cone_margins(projected)) < 0  # the plain projection slips
    force = internal_forces(g, 3.0)
    phi = force.phi.ravel()
    assert force.corrected
    # internal: ‖Gφ‖ at round-off of 3 N forces
    assert np.linalg.norm(g.grasp_map() @ phi) < 1e-12
    assert np.mean(force.phi[:, 2]) == pytest.approx(3.0, rel=1e-12)
    target = 0.5 * force.best_margin
    assert force.best_margin > 0.1
    # no further from the projection than needed: on the segment from the projection,
    # the chosen force sits where the smallest margin reaches the target (bisection)
    assert np.min(g.cone_margins(phi)) == pytest.approx(target, abs=1e-9)
    shorter = projected + 0.99 * (phi - projected)
    assert np.min(g.cone_margins(shorter)) < target


def test_no_internal_force_fits(allegro: Hand) -> None:
    pose = Pose(np.array([0.07, 0.02, 0.04]), np.eye(3))
    q = close_fingers(allegro, SPHERE, pose, FINGERS)
    g = Grasp.from_configuration(allegro, q, SPHERE, pose, FINGERS, mu=0.3)
    with pytest.raises(InternalForceError) as info:
        internal_forces(g, 3.0)
    msg = str(info.value)
    assert "opposite sides" in msg and "mu = 0.3" in msg and "\n" not in msg
    with pytest.raises(InputError, match="squeeze"):
        internal_forces(g, -1.0)


def test_author_grasp(allegro: Hand) -> None:
    grasp = author_grasp(
        allegro, SPHERE, POSE, FINGERS, squeeze=2.0, gains=3.0, mass=0.1, gravity=[0, 0, -9.81]
    )
    assert grasp.fingers == tuple(FINGERS)
    np.testing.assert_allclose(grasp.base_load, [0, 0, -0.981, 0, 0, 0], atol=1e-12)
    phi = grasp.preload_vector().reshape(3, 3)
    assert np.mean(phi[:, 2]) == pytest.approx(2.0, rel=1e-12)
    np.testing.assert_array_equal(grasp.gains, np.full(16, 3.0))


# ---------------------------------------------------------------------------------- CLI
def test_cli_hands_json() -> None:
    args = parser().parse_args(
        ["hands", "--robot", "allegro_right_hand", "--robot", "alex_psyonic_hands", "--json"]
    )
    out = io.StringIO()
    assert cmd_hands(args, out) == 0
    rows = {r["name"]: r for r in json.loads(out.getvalue())}
    assert set(rows) == {
        "allegro_right_hand",
        "alex_psyonic_hands:left",
        "alex_psyonic_hands:right",
    }
    assert rows["alex_psyonic_hands:right"]["n_mimic"] == 4
    assert rows["alex_psyonic_hands:right"]["root_link"] == "Right_thumb_base"


def test_cli_hands_table() -> None:
    out = io.StringIO()
    assert cmd_hands(parser().parse_args(["hands", "--robot", "g1_with_hands"]), out) == 0
    text = out.getvalue()
    assert "g1_with_hands:right" in text and "right_hand_palm_link" in text
    assert "right_hand_thumb_2_link" in text


def test_cli_inspect_json_mimic_hand() -> None:
    out = io.StringIO()
    args = parser().parse_args(["inspect", "alex_psyonic_hands:right", "--json"])
    assert cmd_inspect(args, out) == 0
    info = json.loads(out.getvalue())
    assert info["nv"] == 6 and info["root_link"] == "Right_thumb_base"
    coupled = [j for j in info["joints"] if j["type"] == "coupled"]
    assert len(coupled) == 4
    assert all(j["multiplier"] == pytest.approx(1.05851325) for j in coupled)
    assert {f["name"] for f in info["fingers"]} >= {"Right_thumb_anchor", "Right_index_anchor"}
    assert all(f["tip_radius"] > 0 for f in info["fingers"])  # from the meshes
    assert any("read as" in n for n in info["notes"])


def test_cli_inspect_table_with_hand_root() -> None:
    out = io.StringIO()
    args = parser().parse_args(["inspect", "g1_with_hands", "--hand-root", "right_hand_palm_link"])
    assert cmd_inspect(args, out) == 0
    text = out.getvalue()
    assert "g1_with_hands:right" in text and "right_hand_thumb_2_joint" in text


def test_cli_grasp_writes_an_analysable_file(allegro: Hand, tmp_path: Path) -> None:
    path = tmp_path / "g.toml"
    argv = ["grasp", "allegro_right_hand", "--object", "sphere", "--radius", "0.035"]
    argv += ["--position", "0.08", "0.04", "0.05", "--fingers", *FINGERS]
    argv += ["--squeeze", "3", "--gains", "3", "--mass", "0.05", "--gravity", "0", "0", "-9.81"]
    # (issue 15: this grasp's middle links are inside the sphere by the URDF's collision
    # boxes, refused without --no-collisions; tests/test_collision.py checks the refusal)
    argv += ["--no-collisions", "-o", str(path)]
    out = io.StringIO()
    assert cmd_grasp(parser().parse_args(argv), out) == 0
    assert f"wrote {path}" in out.getvalue() and "cone margin" in out.getvalue()
    grasp = load_grasp(path)
    again = author_grasp(
        allegro, SPHERE, POSE, FINGERS, squeeze=3.0, gains=3.0, mass=0.05, gravity=[0, 0, -9.81]
    )
    # 1e-12: the file keeps every float (repr round trip)
    np.testing.assert_allclose(grasp.q, again.q, atol=1e-12)
    np.testing.assert_allclose(grasp.preload_vector(), again.preload_vector(), atol=1e-12)
    np.testing.assert_allclose(grasp.base_load, again.base_load, atol=1e-12)


def test_cli_grasp_to_stdout_and_hand_root(tmp_path: Path) -> None:
    from pingrasp.model.catalogue import robot_urdfs

    urdf = robot_urdfs()["g1_with_hands"]
    argv = ["grasp", str(urdf), "--hand-root", "right_hand_palm_link", "--radius", "0.025"]
    argv += ["--position", "0.08", "0.09", "0", "--fingers", "thumb", "index", "middle"]
    argv += ["--compliance", "2e-4"]
    out = io.StringIO()
    assert cmd_grasp(parser().parse_args(argv), out) == 0
    text = out.getvalue()
    # a URDF path cut at a link: the file must say where (hand.root_link)
    assert 'root_link = "right_hand_palm_link"' in text
    assert "right_hand_thumb_2_link" in text and "[[contacts]]" in text


@pytest.mark.slow
def test_cli_errors_are_one_line(tmp_path: Path) -> None:
    argv = ["grasp", "allegro_right_hand", "--radius", "0.035", "--position", "0.3", "0", "0.1"]
    argv += ["--fingers", *FINGERS]
    with pytest.raises(IKError) as info:
        cmd_grasp(parser().parse_args(argv), io.StringIO())
    assert "\n" not in str(info.value) and "--position" in str(info.value)
    with pytest.raises(InputError, match="--radius"):
        cmd_grasp(
            parser().parse_args(["grasp", "allegro_right_hand", "--position", "0", "0", "0",
                                 "--fingers", INDEX]),
            io.StringIO(),
        )  # fmt: skip
    with pytest.raises(InputError, match="3 coordinates per finger"):
        cmd_grasp(parser().parse_args([*argv[:-3], INDEX, "--points", "0", "0"]), io.StringIO())
    with pytest.raises(UnknownNameError, match="root_link"):
        cmd_inspect(
            parser().parse_args(["inspect", "g1_with_hands", "--hand-root", "palm"]),
            io.StringIO(),
        )


def test_finger_abbreviations() -> None:
    hand = Hand.load("alex_psyonic_hands:right")
    assert resolve_finger(hand, "thumb") == "Right_thumb_anchor"
    assert resolve_finger(hand, "Right_index_anchor") == "Right_index_anchor"
    with pytest.raises(UnknownNameError, match="ambiguous"):
        resolve_finger(hand, "anchor")
    with pytest.raises(UnknownNameError, match="Right_ring_anchor"):
        resolve_finger(hand, "toe")
