"""Spatial grasps: the Allegro sphere grasps through the three solvers, invariance under a
rigid motion of the whole scene, and the planar analysis as a restricted spatial one."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from canonical import allegro, allegro_hand, paper, paper_in_3d
from scipy.spatial.transform import Rotation

from pingrasp.exceptions import DegenerateGraspError
from pingrasp.model.catalogue import example_robot_data_share
from pingrasp.model.grasp import Grasp
from pingrasp.model.hand import Hand
from pingrasp.model.objects import Pose
from pingrasp.paper.casestudy import TASK_DIRECTIONS
from pingrasp.stability import MODE_DESCRIPTIONS, StabilityResult, max_disturbance
from pingrasp.stability.model import State
from pingrasp.stability.rolling import RollingModel, make_model

METHODS = ("equilibrium", "linear", "incremental")
OPTIONS = {"equilibrium": {}, "linear": {}, "incremental": {"step": 0.05}}
FORCE_DIRECTIONS = [np.eye(6)[axis] * sign for axis in range(3) for sign in (1.0, -1.0)]
DIR_IDS = ["+x", "-x", "+y", "-y", "+z", "-z"]


@pytest.fixture(scope="module")
def allegro_results() -> dict[tuple[int, str, int], StabilityResult]:
    """(n_fingers, method, direction index) -> result, weight along −z (0.1 kg)."""
    out = {}
    for n in (3, 4):
        grasp = allegro(n)
        for method in METHODS:
            for k, d in enumerate(FORCE_DIRECTIONS):
                out[n, method, k] = max_disturbance(grasp, d, method, **OPTIONS[method])
    return out


@pytest.mark.slow
@pytest.mark.parametrize("n_fingers", [3, 4])
@pytest.mark.parametrize("method", METHODS)
def test_allegro_runs_through_every_method(
    allegro_results: dict[tuple[int, str, int], StabilityResult], n_fingers: int, method: str
) -> None:
    grasp = allegro(n_fingers)
    hand = grasp.hand
    for k in range(len(FORCE_DIRECTIONS)):
        res = allegro_results[n_fingers, method, k]
        assert res.method == method
        assert res.mode in MODE_DESCRIPTIONS
        # these grasps hold a few N in every direction (measured 2.7 to 7 N) and slip
        assert 1.0 < res.alpha_max < 20.0
        assert res.mode == "slip"
        assert res.limiting_contact in grasp.fingers
        assert np.isfinite(res.energy) and res.energy > 0
        for arr in (res.displacement, res.pose, res.q, res.contact_forces):
            assert np.all(np.isfinite(arr))
        assert res.displacement.shape == (6,)
        assert res.contact_forces.shape == (n_fingers, 3)
        v = hand.to_tangent(res.q)
        assert np.all(v >= hand.lower_limits - 1e-9) and np.all(v <= hand.upper_limits + 1e-9)
        if method == "incremental":
            lo, hi = res.diagnostics["bracket"]
            assert hi - lo == pytest.approx(0.05, rel=1e-9)
        if method == "equilibrium":
            # an equilibrium at the limit (residual forces ≪ the 1e-7 N cone tolerance;
            # Newton stops at a 1e-6 scaled step, leaving ~1e-10 N), contact on its cone;
            # the tips roll: the model anchored at the limit's own touching points
            model = make_model(grasp)
            state = State(res.q, res.pose[:3, 3], res.pose[:3, :3], res.contact_forces)
            if isinstance(model, RollingModel):
                state = model.anchored_at(state)
            wrench = grasp.base_load + grasp.space.object_basis @ res.wrench
            assert np.max(np.abs(model.evaluate(state, wrench).r)) < 1e-8
            margins = grasp.cone_margins(res.contact_forces.ravel())
            assert abs(margins[grasp.fingers.index(res.limiting_contact)]) < 1e-7


# ------------------------------------------------------------------ rigid motion
RNG_SEED = 20190625


def _mounted_hand(folder: Path, rotation: np.ndarray, translation: np.ndarray) -> Hand:
    """The Allegro hand on a new root link, through a fixed joint (rotation, translation)."""
    source = Path(str(allegro_hand().urdf_path)).read_text()
    rpy = Rotation.from_matrix(rotation).as_euler("xyz")  # URDF rpy: extrinsic x-y-z
    xyz = " ".join(f"{v:.17g}" for v in translation)
    rpy_text = " ".join(f"{v:.17g}" for v in rpy)
    mount = (
        '<link name="mount"/>\n'
        '  <joint name="mount_joint" type="fixed">\n'
        '    <parent link="mount"/>\n'
        '    <child link="palm_link"/>\n'
        f'    <origin xyz="{xyz}" rpy="{rpy_text}"/>\n'
        "  </joint>\n  "
    )
    at = source.index('<link name="palm_link">')
    path = folder / "allegro_mounted.urdf"
    path.write_text(source[:at] + mount + source[at:])
    return Hand.from_urdf(path, package_dirs=[example_robot_data_share()])


@pytest.fixture(scope="module")
def moved_scene(tmp_path_factory: pytest.TempPathFactory) -> tuple[np.ndarray, Hand]:
    rng = np.random.default_rng(RNG_SEED)
    rot = Rotation.random(random_state=rng).as_matrix()
    trans = rng.uniform(-0.3, 0.3, 3)
    hand = _mounted_hand(tmp_path_factory.mktemp("urdf"), rot, trans)
    # the mount as the URDF parser read it (rpy text round trip)
    frame = hand.model.frames[hand.model.getFrameId("palm_link")]
    placement = hand.model.jointPlacements[frame.parentJoint] * frame.placement
    np.testing.assert_allclose(placement.rotation, rot, atol=1e-14)
    np.testing.assert_allclose(placement.translation, trans, atol=1e-15)
    return np.vstack([np.column_stack([rot, trans]), [0, 0, 0, 1]]), hand


def _rot6(rot: np.ndarray, v: np.ndarray) -> np.ndarray:
    return np.concatenate([rot @ v[:3], rot @ v[3:]])


@pytest.mark.slow
@pytest.mark.parametrize("n_fingers", [3, 4])
def test_results_are_invariant_under_a_rigid_motion_of_the_scene(
    allegro_results: dict[tuple[int, str, int], StabilityResult],
    moved_scene: tuple[np.ndarray, Hand],
    n_fingers: int,
) -> None:
    """Hand mounted through a random rotation + translation; object pose, gravity and
    directions moved alike. Equilibrium: α to 1e-4 relative: the tips roll (12 mm spheres)
    and in 3D rolling is path-dependent, so the answer carries the continuation's
    discretisation error, and the two runs take different steps (the step scale is set in
    world axes): measured 9e-6 (3 fingers) and 3.6e-5 (4) (with fixed contact points
    ≤ 2e-10); linear and incremental to round-off."""
    transform, hand = moved_scene
    rot, trans = transform[:3, :3], transform[:3, 3]
    base = allegro(n_fingers)
    pose = Pose(rot @ base.pose.position + trans, rot @ base.pose.rotation)
    moved = Grasp.from_configuration(
        hand,
        base.q,
        base.shape,
        pose,
        list(base.fingers),
        gains=base.gains,
        mu=0.8,
        squeeze=3.0,
        mass=base.mass,
        gravity=rot @ np.array([0.0, 0.0, -9.81]),
    )
    np.testing.assert_allclose(moved.preload_vector(), base.preload_vector(), atol=1e-12)
    for method, rel in (("equilibrium", 1e-4), ("linear", 1e-12), ("incremental", 1e-12)):
        indices = range(6) if method != "incremental" else (1, 4)  # Algorithm 1 is slow
        for k in indices:
            a = allegro_results[n_fingers, method, k]
            b = max_disturbance(moved, _rot6(rot, FORCE_DIRECTIONS[k]), method, **OPTIONS[method])
            assert b.mode == a.mode
            assert b.limiting_contact == a.limiting_contact
            assert b.alpha_max == pytest.approx(a.alpha_max, rel=rel)
            # energy and displacement of the rolling path: measured 8e-5 and 6e-4 (of the
            # largest component) apart
            rel_e, rel_x = (3e-4, 2e-3) if method == "equilibrium" else (rel, rel)
            assert b.energy == pytest.approx(a.energy, rel=max(rel_e, 1e-11))
            scale = float(np.max(np.abs(a.displacement)))
            np.testing.assert_allclose(
                b.displacement, _rot6(rot, a.displacement), atol=max(rel_x, 1e-11) * scale
            )
            # contact forces are in contact frames, which move with the object (rolling
            # tips: to the path discretisation, measured 1.0e-4 N and 3e-5 m or rad)
            tol_f, tol_p = (5e-4, 1e-4) if method == "equilibrium" else (1e-6, 1e-6)
            np.testing.assert_allclose(b.contact_forces, a.contact_forces, atol=tol_f)
            np.testing.assert_allclose(b.pose, transform @ a.pose, atol=tol_p)


# ------------------------------------------------------------------ planar embedded
@pytest.mark.parametrize("weight", [False, True])
@pytest.mark.parametrize("method", ["equilibrium", "linear"])
def test_planar_is_the_spatial_analysis_restricted_to_the_plane(weight: bool, method: str) -> None:
    """The planar hand in 3D with the object held in the plane (x, y, θz free) gives the
    planar results: α, mode, energy, displacement to 1e-6 (measured ≤ 1e-13), forces."""
    planar = paper(weight=weight)
    spatial = paper_in_3d(weight)
    assert spatial.space.contact_components == (0, 1, 2)
    for d in TASK_DIRECTIONS:
        a = max_disturbance(planar, d, method)
        b = max_disturbance(spatial, d, method)
        assert b.alpha_max == pytest.approx(a.alpha_max, rel=1e-6)
        assert b.mode == a.mode
        assert b.limiting_contact == a.limiting_contact
        assert b.energy == pytest.approx(a.energy, rel=1e-6)
        np.testing.assert_allclose(b.displacement, a.displacement, rtol=1e-6, atol=1e-9)
        # spatial forces (t1, t2, n) with t1 = the planar t and t2 = +z out of the plane
        np.testing.assert_allclose(b.contact_forces[:, [0, 2]], a.contact_forces, atol=1e-6)
        np.testing.assert_allclose(b.contact_forces[:, 1], 0.0, atol=1e-9)


@pytest.mark.parametrize("method", ["equilibrium", "linear", "incremental"])
def test_unrestricted_embedding_is_degenerate(method: str) -> None:
    """Two point contacts cannot resist a rotation about the line through them: the
    analysis refuses with that motion in words instead of inverting a singular matrix."""
    grasp = paper_in_3d(False, object_dofs=None)
    with pytest.raises(DegenerateGraspError) as info:
        max_disturbance(grasp, np.eye(6)[0], method)
    message = str(info.value)
    assert "rotation about axis [" in message
    assert "through point [" in message and "0.2732" in message
    assert "object_dofs" in message  # says how to fix it
    motions = np.asarray(info.value.motions)
    assert motions.shape == (1, 6)
    # a rotation about ±x through the contact line (0, 0.2732, 0): no translation at the
    # object origin, which lies on that line
    np.testing.assert_allclose(np.abs(motions[0]), [0, 0, 0, 1, 0, 0], atol=1e-12)
