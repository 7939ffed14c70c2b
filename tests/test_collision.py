"""Collisions as a limit (issue 15 item 3): pingrasp.model.collision and the exact solver.

The located collisions are checked against distances computed by hand from the forward
kinematics (a segment against a disc, a box against a sphere), not through coal.
"""

from __future__ import annotations

import subprocess
import sys
import tomllib
from pathlib import Path

import coal
import numpy as np
import pinocchio as pin
import pytest
from canonical import allegro

from pingrasp.exceptions import InputError
from pingrasp.io.grasp_reader import grasp_file_from_dict, load_grasp
from pingrasp.model.collision import (
    COLLISION_TOL,
    OBJECT,
    CollisionChecker,
    object_geometry,
)
from pingrasp.model.objects import Box, Cylinder, Disc, Sphere
from pingrasp.paper.casestudy import PAPER_RADIUS, TASK_DIRECTIONS, paper_grasp
from pingrasp.stability.checks import check_at_rest
from pingrasp.stability.equilibrium import EquilibriumSolver, solve_equilibrium

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
PLUS_X = np.array([1.0, 0.0, 0.0, 0.0, 0.0, 0.0])
LINK_RADIUS = 0.006  # the planar hand's visual link cylinders [m]
#: the paper grasp along +x with the visual geometry: finger1_link2 reaches the disc here
#: (before the fold at 6.2708 N); value of this implementation, checked below by hand
PAPER_COLLISION_ALPHA = 6.1022871


@pytest.fixture(scope="module")
def paper_plus_x():
    grasp = paper_grasp()
    on = solve_equilibrium(grasp, PLUS_X, collisions=True, collision_visual=True)
    return grasp, on


def _link2_gap(grasp, q, pose, finger=1):
    """Signed distance [m] of finger's link-2 cylinder to the disc, from the kinematics.

    In the plane z = 0 (both cylinders are centred on it) the link is the rectangle
    ``[0, L] x [-r, r]`` of its frame (from joint 2 to joint 3); the distance is that of
    the disc centre to its nearest rectangle point (clamped) minus the disc radius.
    """
    hand = grasp.hand
    model, data = hand.model, hand.model.createData()
    pin.forwardKinematics(model, data, q)
    a = data.oMi[model.getJointId(f"finger{finger}_joint2")].translation[:2]
    b = data.oMi[model.getJointId(f"finger{finger}_joint3")].translation[:2]
    length = float(np.linalg.norm(b - a))
    u = (b - a) / length
    v = np.array([-u[1], u[0]])
    rel = pose[:2, 3] - a
    local = np.array([rel @ u, rel @ v])
    nearest = np.clip(local, [0.0, -LINK_RADIUS], [length, LINK_RADIUS])
    return float(np.linalg.norm(local - nearest) - PAPER_RADIUS)


def test_paper_plus_x_collides_before_the_fold(paper_plus_x):
    grasp, on = paper_plus_x
    off = solve_equilibrium(grasp, PLUS_X)
    assert off.mode == "instability"  # the fold, 6.2708 N
    assert on.mode == "collision"
    assert on.diagnostics["collision"]["bodies"] == ["finger1_link2", OBJECT]
    assert on.alpha_max < off.alpha_max
    assert on.alpha_max == pytest.approx(PAPER_COLLISION_ALPHA, rel=1e-7)
    # located: the link's penetration is COLLISION_TOL there, by hand to 1e-9 m (coal's
    # distances are accurate to ~1e-10 m; α is located to 1e-8 relative)
    gap = _link2_gap(grasp, on.q, on.pose)
    assert gap == pytest.approx(-COLLISION_TOL, abs=1e-9)


def test_paper_collision_is_bracketed(paper_plus_x):
    # the same path without collisions, stopped just before and just after the located α:
    # the link is clear before and penetrates (beyond the tolerance) after
    grasp, on = paper_plus_x
    alpha = on.alpha_max
    before = solve_equilibrium(grasp, PLUS_X, alpha_limit=alpha * (1 - 1e-6))
    after = solve_equilibrium(grasp, PLUS_X, alpha_limit=alpha * (1 + 1e-6))
    assert before.mode == after.mode == "search_limit"
    assert _link2_gap(grasp, before.q, before.pose) > -COLLISION_TOL
    assert _link2_gap(grasp, after.q, after.pose) < -COLLISION_TOL


def test_paper_collision_is_symmetric(paper_plus_x):
    grasp, on = paper_plus_x
    minus = solve_equilibrium(grasp, -PLUS_X, collisions=True, collision_visual=True)
    assert minus.mode == "collision"
    assert minus.diagnostics["collision"]["bodies"] == ["finger2_link2", OBJECT]
    # mirror image: the same α to the solver's tolerance (1e-8 relative)
    assert minus.alpha_max == pytest.approx(on.alpha_max, rel=1e-8)


def test_paper_other_directions_unchanged():
    # the diagonal directions slip before any link reaches the disc: same numbers
    grasp = paper_grasp()
    for d in TASK_DIRECTIONS[[0, 1, 4, 5]]:
        d6 = np.r_[d[:2], 0, 0, 0, d[2]]
        a = solve_equilibrium(grasp, d6)
        b = solve_equilibrium(grasp, d6, collisions=True, collision_visual=True)
        assert b.mode == a.mode and b.alpha_max == a.alpha_max


def test_no_collision_geometry_is_bit_identical():
    # the planar hand's URDF declares no collision geometry: collisions on check nothing
    grasp = paper_grasp()
    assert CollisionChecker(grasp).size == 0
    for d in TASK_DIRECTIONS:
        d6 = np.r_[d[:2], 0, 0, 0, d[2]]
        a = solve_equilibrium(grasp, d6)
        b = solve_equilibrium(grasp, d6, collisions=True)
        assert a.alpha_max == b.alpha_max and a.mode == b.mode
        np.testing.assert_array_equal(a.q, b.q)


def test_pair_rule_paper():
    grasp = paper_grasp()
    checker = CollisionChecker(grasp, "visual")
    labels = {(p.first, p.second) for p in checker.pairs}
    # the contact bodies (link 3 and its fixed tip) are not checked against the object
    for finger in (1, 2):
        assert (f"finger{finger}_link3", OBJECT) not in labels
        assert (f"finger{finger}_tip", OBJECT) not in labels
        assert (f"finger{finger}_link2", OBJECT) in labels
    # adjacent links are not checked against each other, the palm not against link 1
    for first, second in labels:
        assert {first, second} != {"finger1_link1", "finger1_link2"}
        assert {first, second} != {"palm", "finger1_link1"}
    assert ("finger1_link1", "finger1_link3") in labels


def _box_sphere_gap(grasp, res, link):
    """Signed distance [m] of ``link``'s collision box to the sphere, by clamping."""
    hand = grasp.hand
    geom = next(g for g in hand.collision_model.geometryObjects if g.name == f"{link}_0")
    model, data = hand.model, hand.model.createData()
    pin.forwardKinematics(model, data, res.q)
    placement = data.oMi[geom.parentJoint] * geom.placement
    centre = placement.actInv(res.pose[:3, 3])
    half = np.asarray(geom.geometry.halfSide)
    outside = np.linalg.norm(centre - np.clip(centre, -half, half))
    assert outside > 0  # the sphere centre is outside the box
    return float(outside - grasp.shape.radius)


@pytest.mark.slow
def test_allegro_collision_located():
    # the 3-finger Allegro sphere grasp with soft servos (kp = 1 N·m/rad), moment +Mx:
    # the middle finger's link_6.0 box reaches the sphere before the thumb slips
    grasp = allegro(3, kp=1.0)
    d = np.array([0.0, 0.0, 0.0, 1.0, 0.0, 0.0])
    off = EquilibriumSolver(grasp).solve(d)
    on = EquilibriumSolver(grasp, collisions=True).solve(d)
    assert off.mode == "slip"
    assert on.mode == "collision"
    assert on.diagnostics["collision"]["bodies"] == ["link_6.0", OBJECT]
    assert on.alpha_max < off.alpha_max
    assert _box_sphere_gap(grasp, on, "link_6.0") == pytest.approx(-COLLISION_TOL, abs=1e-9)
    # 3D rolling tips are path-dependent (their slip is integrated along the path), so α
    # depends on the steps taken. Before session 4 (no rolling drift term, first order):
    # 0.100069 N·m (default steps), 0.100508 (max_step 0.01), 0.100856 (0.003), 0.100963
    # (0.001), within 1 % of a fine path. With the second-order drift term (docs/model.md,
    # "Rolling fingertips"): 0.1010326 (default), 0.1010229 (0.01), 0.1010186 (0.003),
    # 0.1010182 (0.001), 0.1010181 (3e-4): the default is 1.4e-4 from the converged
    # value; tolerance 1e-3 (7x the measured error)
    fine = EquilibriumSolver(grasp, collisions=True, max_step=0.003).solve(d)
    assert fine.mode == "collision"
    assert on.alpha_max == pytest.approx(fine.alpha_max, rel=1e-3)
    # shown in the viewer: the pair named in the label, its nearest points marked
    pytest.importorskip("meshcat")
    from pingrasp.viz.meshcat.scene import direction_label, scene

    assert direction_label(on, 0)[0] == "d0: collision of link_6.0 / object"
    assert "/pingrasp/directions/0/collision/first" in scene(grasp, [on]).paths


def test_allegro_example_penetrates_at_rest():
    # a finding: the shipped Allegro example's middle links penetrate the sphere by
    # 4.6 mm and 3.5 mm at rest, with the URDF's collision boxes
    grasp = load_grasp(EXAMPLES / "allegro_sphere.toml")
    found = CollisionChecker(grasp).penetrating(grasp)
    assert [(p.first, p.second) for p, _ in found][:2] == [
        ("link_2.0", OBJECT),
        ("link_6.0", OBJECT),
    ]
    assert -found[0][1] == pytest.approx(4.6e-3, abs=0.1e-3)
    with pytest.raises(InputError, match=r"link_2\.0 / object penetrate by 4\.6 mm") as err:
        EquilibriumSolver(grasp, collisions=True).prepare()
    assert err.value.field == "collision"
    check = check_at_rest(grasp)
    assert check.collision is not None and "link_2.0 / object" in check.collision
    assert check.problems()[0] == check.collision
    assert check_at_rest(grasp, collisions=False).collision is None


def test_neutral_overlap_ignored():
    # Allegro's palm box overlaps the thumb's link_13.0 at q = 0: not a collision
    checker = CollisionChecker(allegro(3))
    assert [(p.first, p.second) for p in checker.ignored] == [("palm_link", "link_13.0")]
    assert checker.penetrating(allegro(3)) == []


def test_object_geometry():
    assert isinstance(object_geometry(Sphere(0.03)), coal.Sphere)
    assert isinstance(object_geometry(Box(0.1, 0.2, 0.3)), coal.Box)
    cyl = object_geometry(Cylinder(0.02, 0.1))
    assert isinstance(cyl, coal.Cylinder) and cyl.halfLength == pytest.approx(0.05)
    disc = object_geometry(Disc(0.1))
    assert isinstance(disc, coal.Cylinder) and disc.radius == pytest.approx(0.1)

    class Hooked(Sphere):
        def coal_geometry(self, convex=True):
            return coal.Box(1.0, 1.0, 1.0)

    assert isinstance(object_geometry(Hooked(0.03)), coal.Box)


def test_grasp_file_options():
    data = tomllib.loads((EXAMPLES / "paper_planar.toml").read_text())
    data["analysis"]["equilibrium"] = {"collisions": True, "collision_visual": True}
    gf = grasp_file_from_dict(data, EXAMPLES)
    opts = gf.solver_options("equilibrium")
    assert opts.collisions and opts.collision_visual
    data["analysis"]["equilibrium"] = {"collisions": "yes"}
    with pytest.raises(InputError) as err:
        grasp_file_from_dict(data, EXAMPLES)
    assert err.value.field == "analysis.equilibrium.collisions"


def _cli(*args):
    return subprocess.run(
        [sys.executable, "-m", "pingrasp", *args], capture_output=True, text=True, check=False
    )


def test_cli_collisions_flag():
    out = _cli("analyse", str(EXAMPLES / "paper_planar.toml"), "--direction", "1", "0", "0",
               "--collisions", "visual")  # fmt: skip
    assert out.returncode == 0, out.stderr
    assert "collision" in out.stdout and "6.10228" in out.stdout
    bad = _cli("analyse", str(EXAMPLES / "paper_planar.toml"), "--method", "linear",
               "--collisions", "on")  # fmt: skip
    assert bad.returncode == 2
    assert bad.stderr.strip() == (
        "pingrasp: error: --collisions: is an option of the equilibrium method; "
        "add --method equilibrium"
    )


def test_cli_grasp_refuses_a_penetrating_grasp(tmp_path):
    # the README's Allegro grasp: refused naming the pair, written with --no-collisions
    argv = ["grasp", "allegro_right_hand", "--object", "sphere", "--radius", "0.035",
            "--position", "0.08", "0.04", "0.05", "--fingers", "link_15.0_tip",
            "link_3.0_tip", "link_7.0_tip", "--squeeze", "3", "--gains", "3",
            "-o", str(tmp_path / "g.toml")]  # fmt: skip
    out = _cli(*argv)
    assert out.returncode == 2
    assert "it penetrates at rest: link_2.0 / object by 4.6 mm" in out.stderr
    assert not (tmp_path / "g.toml").exists()
    assert _cli(*argv, "--no-collisions").returncode == 0


def test_cli_table_names_the_pair():
    out = _cli("analyse", str(EXAMPLES / "paper_planar.toml"), "--direction", "1", "0", "0",
               "--collisions", "visual")  # fmt: skip
    assert "finger1_link2/object  collision" in out.stdout


def test_viewer_marks_the_pair(paper_plus_x):
    pytest.importorskip("meshcat")
    from pingrasp.viz.meshcat.scene import direction_label, scene

    grasp, on = paper_plus_x
    assert direction_label(on, 0)[0] == "d0: collision of finger1_link2 / object"
    paths = scene(grasp, [on]).paths
    assert "/pingrasp/directions/0/collision/first" in paths
    assert "/pingrasp/directions/0/collision/second" in paths


def test_prepared_solver_pickles(paper_plus_x):
    # process pools ship solvers: the checker is rebuilt (Pinocchio's GeometryData does not
    # pickle), the visual geometry read again from the URDF (a pickled hand has none)
    import pickle

    grasp, on = paper_plus_x
    solver = EquilibriumSolver(grasp, collisions=True, collision_visual=True)
    solver.prepare()
    again = pickle.loads(pickle.dumps(solver)).solve(PLUS_X)
    assert again.mode == "collision"
    assert again.alpha_max == pytest.approx(on.alpha_max, rel=1e-9)  # located to 1e-8
