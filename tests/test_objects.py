"""Tests for pingrasp.model.objects: shapes (surface maps, projections) and poses."""

from __future__ import annotations

import doctest
import json
import math

import numpy as np
import pytest
from numpy.typing import NDArray
from scipy.spatial.transform import Rotation

from pingrasp.exceptions import InputError, UnknownNameError
from pingrasp.model import objects
from pingrasp.model.objects import SHAPES, Box, Cylinder, Disc, Pose, Shape, Sphere, shape_from_dict

# All sizes are ~0.1 m and every computation is a handful of trig/arithmetic operations, so
# the round-off is ~1e-17 m; 1e-12 (m, or dimensionless for unit vectors and rotations)
# leaves four orders of margin while still catching any real error (a wrong sign or axis
# is off by ~1e-2 or more).
TOL = 1e-12
N_SAMPLES = 200

SHAPE_CASES: list[Shape] = [
    Disc(0.1),
    Sphere(0.035),
    Cylinder(0.03, 0.12),
    Box(0.04, 0.06, 0.1),
]


def shape_id(shape: Shape) -> str:
    return shape.name


def random_params(shape: Shape, rng: np.random.Generator) -> NDArray[np.float64]:
    """Canonical surface parameters: the range surface_params returns."""
    if isinstance(shape, Disc):
        return rng.uniform(-math.pi, math.pi, 1)
    if isinstance(shape, Sphere):
        # Elevation away from the poles, where the azimuth is not defined.
        return np.array([rng.uniform(-math.pi, math.pi), rng.uniform(-1.5, 1.5)])
    if isinstance(shape, Cylinder):
        h = shape.length / 2
        return np.array([rng.uniform(-math.pi, math.pi), rng.uniform(-h, h)])
    assert isinstance(shape, Box)
    face = int(rng.integers(6))
    axis = face // 2
    half = shape.half_sizes
    u_axis, v_axis = [i for i in range(3) if i != axis]
    return np.array(
        [face, rng.uniform(-half[u_axis], half[u_axis]), rng.uniform(-half[v_axis], half[v_axis])]
    )


def reference_sdf(shape: Shape, p: NDArray[np.float64]) -> float:
    """Signed distance written independently of the module (the usual SDF formulas)."""
    if isinstance(shape, Disc):
        return math.hypot(p[0], p[1]) - shape.radius
    if isinstance(shape, Sphere):
        return float(np.linalg.norm(p)) - shape.radius
    if isinstance(shape, Cylinder):
        q = np.array([math.hypot(p[0], p[1]) - shape.radius, abs(p[2]) - shape.length / 2])
    else:
        assert isinstance(shape, Box)
        q = np.abs(p) - shape.half_sizes
    return float(np.linalg.norm(np.maximum(q, 0.0)) + min(float(np.max(q)), 0.0))


def random_points(shape: Shape, rng: np.random.Generator, n: int) -> NDArray[np.float64]:
    """Points inside and outside the shape, up to twice its bounding radius."""
    return rng.uniform(-2.0, 2.0, (n, 3)) * shape.bounding_radius


# --------------------------------------------------------------------------------------
# Shapes
# --------------------------------------------------------------------------------------


@pytest.mark.parametrize("shape", SHAPE_CASES, ids=shape_id)
def test_surface_round_trip(shape: Shape) -> None:
    rng = np.random.default_rng(0)
    for _ in range(N_SAMPLES):
        params = random_params(shape, rng)
        point, _ = shape.surface_point(params)
        back = shape.surface_params(point)
        assert back.shape == (shape.n_params,)
        np.testing.assert_allclose(back, params, rtol=0, atol=TOL)
        np.testing.assert_allclose(shape.surface_point(back)[0], point, rtol=0, atol=TOL)
        assert abs(shape.signed_distance(point)) < TOL


@pytest.mark.parametrize("shape", SHAPE_CASES, ids=shape_id)
def test_normals_are_unit_and_inward(shape: Shape) -> None:
    rng = np.random.default_rng(0)
    eps = 1e-4  # [m], small against every size of the test shapes (>= 0.02 m)
    for _ in range(N_SAMPLES):
        point, normal = shape.surface_point(random_params(shape, rng))
        assert abs(np.linalg.norm(normal) - 1.0) < TOL
        # Moving along the inward normal goes inside (by at most eps).
        distance = shape.signed_distance(point + eps * normal)
        assert -eps - TOL <= distance < 0.0
        # The normal is the one closest_point reports at the point itself.
        np.testing.assert_allclose(shape.closest_point(point)[1], normal, rtol=0, atol=TOL)


@pytest.mark.parametrize("shape", SHAPE_CASES, ids=shape_id)
def test_closest_point_of_outward_offset(shape: Shape) -> None:
    rng = np.random.default_rng(0)
    for _ in range(N_SAMPLES):
        point, normal = shape.surface_point(random_params(shape, rng))
        d = rng.uniform(1e-3, 0.05)
        found, found_normal, distance = shape.closest_point(point - d * normal)
        np.testing.assert_allclose(found, point, rtol=0, atol=TOL)
        np.testing.assert_allclose(found_normal, normal, rtol=0, atol=TOL)
        assert distance == pytest.approx(d, rel=0, abs=TOL)


@pytest.mark.parametrize("shape", SHAPE_CASES, ids=shape_id)
def test_closest_point_matches_reference_sdf(shape: Shape) -> None:
    """Anywhere, inside or out: the distance is the SDF, the point lies on the surface at
    that distance (so it is a nearest point), and the normal is a unit vector."""
    rng = np.random.default_rng(0)
    n_inside = 0
    for p in random_points(shape, rng, 2 * N_SAMPLES):
        point, normal, distance = shape.closest_point(p)
        assert distance == pytest.approx(reference_sdf(shape, p), rel=0, abs=TOL)
        assert abs(reference_sdf(shape, point)) < TOL
        gap = point - p
        if shape.planar:
            gap[2] = 0.0  # the disc projects in its plane
        assert np.linalg.norm(gap) == pytest.approx(abs(distance), rel=0, abs=TOL)
        assert abs(np.linalg.norm(normal) - 1.0) < TOL
        if distance > 0.0:
            # Outside, the inward normal points from p to the nearest point (edges too).
            np.testing.assert_allclose(normal, gap / distance, rtol=0, atol=TOL)
        else:
            n_inside += 1
        np.testing.assert_allclose(
            shape.surface_point(shape.surface_params(p))[0],
            shape.surface_point(shape.surface_params(point))[0],
            rtol=0,
            atol=TOL,
        )
    assert n_inside > 0  # the sample did exercise the inside branch


def test_disc_ignores_z() -> None:
    disc = Disc(0.1)
    point, normal, distance = disc.closest_point([0.3, 0.4, 7.0])
    np.testing.assert_allclose(point, [0.06, 0.08, 0.0], rtol=0, atol=TOL)
    np.testing.assert_allclose(normal, [-0.6, -0.8, 0.0], rtol=0, atol=TOL)
    assert distance == pytest.approx(0.4, rel=0, abs=TOL)
    point, normal = disc.surface_point(math.pi / 2)  # a scalar is accepted for one parameter
    np.testing.assert_allclose(point, [0.0, 0.1, 0.0], rtol=0, atol=TOL)
    np.testing.assert_allclose(normal, [0.0, -1.0, 0.0], rtol=0, atol=TOL)
    assert disc.planar and not any(s.planar for s in SHAPE_CASES[1:])


def test_cylinder_caps() -> None:
    cyl = Cylinder(0.03, 0.12)
    point, normal, distance = cyl.closest_point([0.01, -0.02, 0.08])
    np.testing.assert_allclose(point, [0.01, -0.02, 0.06], rtol=0, atol=TOL)
    np.testing.assert_allclose(normal, [0.0, 0.0, -1.0], rtol=0, atol=TOL)
    assert distance == pytest.approx(0.02, rel=0, abs=TOL)
    point, normal, distance = cyl.closest_point([0.0, 0.01, -0.055])  # inside, near bottom
    np.testing.assert_allclose(point, [0.0, 0.01, -0.06], rtol=0, atol=TOL)
    np.testing.assert_allclose(normal, [0.0, 0.0, 1.0], rtol=0, atol=TOL)
    assert distance == pytest.approx(-0.005, rel=0, abs=TOL)
    # A cap point maps to the side's rim at its angle.
    np.testing.assert_allclose(cyl.surface_params([0.0, 0.01, 0.06]), [math.pi / 2, 0.06])


def test_box_faces_and_corner() -> None:
    box = Box(0.04, 0.06, 0.1)
    expected = [(0, [1, 0, 0]), (1, [-1, 0, 0]), (2, [0, 1, 0]), (3, [0, -1, 0])]
    expected += [(4, [0, 0, 1]), (5, [0, 0, -1])]
    for face, outward in expected:
        point, normal = box.surface_point([face, 0.0, 0.0])
        np.testing.assert_allclose(normal, -np.array(outward, float), rtol=0, atol=TOL)
        np.testing.assert_allclose(point, box.half_sizes * outward, rtol=0, atol=TOL)
    # u, v follow the remaining axes in increasing order: (x, z) on a y face.
    point, _ = box.surface_point([3, 0.01, -0.02])
    np.testing.assert_allclose(point, [0.01, -0.03, -0.02], rtol=0, atol=TOL)
    # Outside a corner: the corner, and the normal along the diagonal back to it.
    point, normal, distance = box.closest_point([0.03, 0.04, 0.06])
    np.testing.assert_allclose(point, [0.02, 0.03, 0.05], rtol=0, atol=TOL)
    np.testing.assert_allclose(normal, -np.ones(3) / math.sqrt(3), rtol=0, atol=TOL)
    assert distance == pytest.approx(0.01 * math.sqrt(3), rel=0, abs=TOL)


@pytest.mark.parametrize("shape", SHAPE_CASES, ids=shape_id)
def test_bounding_radius(shape: Shape) -> None:
    rng = np.random.default_rng(0)
    radii = [
        np.linalg.norm(shape.surface_point(random_params(shape, rng))[0]) for _ in range(N_SAMPLES)
    ]
    assert max(radii) <= shape.bounding_radius + TOL
    # The bound is tight: reached on the rim / at a corner.
    extreme = {
        "disc": [0.0],
        "sphere": [0.0, 0.0],
        "cylinder": [0.0, 0.06],
        "box": [0, 0.03, 0.05],
    }[shape.name]
    reached = np.linalg.norm(shape.surface_point(extreme)[0])
    assert reached == pytest.approx(shape.bounding_radius, rel=0, abs=TOL)


@pytest.mark.parametrize("shape", SHAPE_CASES, ids=shape_id)
def test_shape_dict_round_trip(shape: Shape) -> None:
    data = json.loads(json.dumps(shape.to_dict()))
    assert data["type"] == shape.name
    assert shape_from_dict(data) == shape
    assert SHAPES[shape.name] is type(shape)
    assert len(shape.param_names) == shape.n_params


def test_shape_sizes_are_floats() -> None:
    box = Box(1, 2, np.float32(3.0))  # type: ignore[arg-type]
    assert all(type(v) is float for v in (box.size_x, box.size_y, box.size_z))
    assert Box(1, 2, 3).to_dict() == {"type": "box", "size_x": 1.0, "size_y": 2.0, "size_z": 3.0}


# --------------------------------------------------------------------------------------
# Poses
# --------------------------------------------------------------------------------------


def random_pose(rng: np.random.Generator) -> Pose:
    rotation = Rotation.from_rotvec(rng.normal(size=3)).as_matrix()
    return Pose(rng.normal(size=3), rotation)


def test_pose_transform_round_trip() -> None:
    rng = np.random.default_rng(0)
    for _ in range(50):
        pose = random_pose(rng)
        p_o = rng.normal(size=(7, 3))
        p_w = pose.transform_point(p_o)
        assert p_w.shape == (7, 3)
        np.testing.assert_allclose(pose.inverse_point(p_w), p_o, rtol=0, atol=TOL)
        np.testing.assert_allclose(p_w[2], pose.rotation @ p_o[2] + pose.position, atol=TOL)
        v_o = rng.normal(size=3)
        v_w = pose.transform_vector(v_o)
        np.testing.assert_allclose(v_w, pose.rotation @ v_o, rtol=0, atol=TOL)
        np.testing.assert_allclose(pose.inverse_vector(v_w), v_o, rtol=0, atol=TOL)
        np.testing.assert_allclose(pose.inverse().transform_point(p_w), p_o, rtol=0, atol=TOL)
        np.testing.assert_allclose(pose.matrix()[:3, :] @ [*p_o[0], 1.0], p_w[0], atol=TOL)


def test_pose_compose() -> None:
    rng = np.random.default_rng(0)
    for _ in range(50):
        a, b = random_pose(rng), random_pose(rng)
        p = rng.normal(size=3)
        ab = a.compose(b)
        np.testing.assert_allclose(
            ab.transform_point(p), a.transform_point(b.transform_point(p)), rtol=0, atol=TOL
        )
        np.testing.assert_allclose(ab.matrix(), a.matrix() @ b.matrix(), rtol=0, atol=TOL)
        ident = a.compose(a.inverse())
        np.testing.assert_allclose(ident.rotation, np.eye(3), rtol=0, atol=TOL)
        np.testing.assert_allclose(ident.position, np.zeros(3), rtol=0, atol=TOL)


def test_pose_from_xyz_rpy_matches_scipy() -> None:
    rng = np.random.default_rng(0)
    for _ in range(50):
        xyz, rpy = rng.normal(size=3), rng.uniform(-math.pi, math.pi, 3)
        pose = Pose.from_xyz_rpy(xyz, rpy)
        # Lower-case "xyz" is scipy's extrinsic (fixed-axis) sequence: Rz(y) Ry(p) Rx(r).
        expected = Rotation.from_euler("xyz", rpy).as_matrix()
        np.testing.assert_allclose(pose.rotation, expected, rtol=0, atol=TOL)
        np.testing.assert_allclose(pose.position, xyz, rtol=0, atol=0)
    # Yaw alone turns +x into +y.
    pose = Pose.from_xyz_rpy([0, 0, 0], [0, 0, math.pi / 2])
    np.testing.assert_allclose(pose.transform_vector([1, 0, 0]), [0, 1, 0], rtol=0, atol=TOL)


def test_pose_from_xyz_quat() -> None:
    rng = np.random.default_rng(0)
    for _ in range(50):
        quat = rng.normal(size=4)
        pose = Pose.from_xyz_quat(np.zeros(3), 3.0 * quat)  # any scale is normalised
        expected = Rotation.from_quat(quat / np.linalg.norm(quat)).as_matrix()
        np.testing.assert_allclose(pose.rotation, expected, rtol=0, atol=TOL)
    np.testing.assert_allclose(Pose.from_xyz_quat([0, 0, 0], [0, 0, 0, 1]).rotation, np.eye(3))


def test_pose_moved() -> None:
    rng = np.random.default_rng(0)
    pose = random_pose(rng)
    # Pure translation: the rotation is untouched.
    dp = rng.normal(size=3)
    moved = pose.moved([*dp, 0.0, 0.0, 0.0])
    np.testing.assert_allclose(moved.position, pose.position + dp, rtol=0, atol=TOL)
    np.testing.assert_allclose(moved.rotation, pose.rotation, rtol=0, atol=TOL)
    # Pure rotation about world z: the origin stays, the world-axis rotation is applied on
    # the left.
    moved = pose.moved([0.0, 0.0, 0.0, 0.0, 0.0, 0.3])
    np.testing.assert_allclose(moved.position, pose.position, rtol=0, atol=0)
    rz = Rotation.from_euler("z", 0.3).as_matrix()
    np.testing.assert_allclose(moved.rotation, rz @ pose.rotation, rtol=0, atol=TOL)
    # Small twist: a material point moves by dp + dθ × (p_w - origin), to second order.
    twist = 1e-6 * rng.normal(size=6)
    p_o = rng.normal(size=3)
    p_w = pose.transform_point(p_o)
    step = pose.moved(twist).transform_point(p_o) - p_w
    first_order = twist[:3] + np.cross(twist[3:], p_w - pose.position)
    # The neglected terms are O(|dθ|² |r|) ~ 1e-12 m here; 1e-11 covers them.
    np.testing.assert_allclose(step, first_order, rtol=0, atol=1e-11)


def test_pose_is_read_only_copy() -> None:
    position = np.array([1.0, 2.0, 3.0])
    pose = Pose(position, np.eye(3))
    position[0] = 9.0
    assert pose.position[0] == 1.0
    with pytest.raises(ValueError):
        pose.position[0] = 5.0
    with pytest.raises(ValueError):
        pose.rotation[0, 0] = 5.0
    assert pose.position.dtype == np.float64
    int_pose = Pose(np.array([1, 2, 3]), np.eye(3, dtype=int))
    assert int_pose.rotation.dtype == np.float64
    np.testing.assert_array_equal(Pose.identity().matrix(), np.eye(4))


def test_pose_dict_round_trip() -> None:
    rng = np.random.default_rng(0)
    pose = random_pose(rng)
    back = Pose.from_dict(json.loads(json.dumps(pose.to_dict())))
    np.testing.assert_array_equal(back.position, pose.position)
    np.testing.assert_array_equal(back.rotation, pose.rotation)
    rpy = Pose.from_dict({"position": [0, 0, 1], "rpy": [0.1, 0.2, 0.3]})
    np.testing.assert_allclose(rpy.rotation, Pose.from_xyz_rpy([0, 0, 1], [0.1, 0.2, 0.3]).rotation)
    quat = Pose.from_dict({"quat_xyzw": [0, 0, 0, 1]})
    np.testing.assert_array_equal(quat.position, np.zeros(3))
    np.testing.assert_allclose(Pose.from_dict({}).rotation, np.eye(3))


# --------------------------------------------------------------------------------------
# Errors
# --------------------------------------------------------------------------------------


def check_error(exc: pytest.ExceptionInfo[InputError], field: str) -> None:
    assert isinstance(exc.value, InputError)
    assert exc.value.field == field
    message = str(exc.value)
    assert message.startswith(f"{field}: ")
    assert "\n" not in message


BAD_SIZES = [-0.1, 0.0, math.nan, math.inf, "0.1", True, None]


@pytest.mark.parametrize("size", BAD_SIZES, ids=repr)
def test_bad_sizes(size: object) -> None:
    with pytest.raises(InputError) as exc:
        Disc(size)  # type: ignore[arg-type]
    check_error(exc, "radius")
    with pytest.raises(InputError) as exc:
        Sphere(size)  # type: ignore[arg-type]
    check_error(exc, "radius")
    with pytest.raises(InputError) as exc:
        Cylinder(0.1, size)  # type: ignore[arg-type]
    check_error(exc, "length")
    with pytest.raises(InputError) as exc:
        Box(0.1, size, 0.1)  # type: ignore[arg-type]
    check_error(exc, "size_y")


@pytest.mark.parametrize(
    ("shape", "params"),
    [
        (Disc(0.1), [0.0, 1.0]),  # wrong count
        (Disc(0.1), [math.nan]),
        (Disc(0.1), "angle"),
        (Sphere(0.1), [0.0]),
        (Sphere(0.1), [0.0, math.inf]),
        (Cylinder(0.1, 0.2), [0.0, 0.11]),  # height beyond the side
        (Cylinder(0.1, 0.2), [[0.0, 0.0]]),  # wrong shape
        (Box(0.1, 0.2, 0.3), [6, 0.0, 0.0]),  # no such face
        (Box(0.1, 0.2, 0.3), [-1, 0.0, 0.0]),
        (Box(0.1, 0.2, 0.3), [1.5, 0.0, 0.0]),  # face not an integer
        (Box(0.1, 0.2, 0.3), [0, 0.11, 0.0]),  # u beyond the +x face (|y| <= 0.1)
        (Box(0.1, 0.2, 0.3), [4, 0.0, 0.11]),  # v beyond the +z face (|y| <= 0.1)
    ],
)
def test_bad_surface_params(shape: Shape, params: object) -> None:
    with pytest.raises(InputError) as exc:
        shape.surface_point(params)  # type: ignore[arg-type]
    check_error(exc, "params")


@pytest.mark.parametrize("point", [[0.0, 0.0], [0.0, math.nan, 0.0], "here", [[0.0] * 3] * 2])
@pytest.mark.parametrize("shape", SHAPE_CASES, ids=shape_id)
def test_bad_points(shape: Shape, point: object) -> None:
    with pytest.raises(InputError) as exc:
        shape.closest_point(point)  # type: ignore[arg-type]
    check_error(exc, "p_o")
    with pytest.raises(InputError) as exc:
        shape.surface_params(point)  # type: ignore[arg-type]
    check_error(exc, "p_o")


def test_edge_tolerance_accepts_round_off() -> None:
    box = Box(0.1, 0.2, 0.3)
    point, _ = box.surface_point([0, 0.1 + 1e-12, 0.0])  # within EDGE_TOL: clipped
    assert point[1] == 0.1


@pytest.mark.parametrize(
    ("position", "rotation"),
    [
        ([0.0, 0.0], np.eye(3)),
        ([0.0, math.nan, 0.0], np.eye(3)),
        (np.zeros(3), np.eye(2)),
        (np.zeros(3), np.diag([1.0, 1.0, -1.0])),  # det -1
        (np.zeros(3), np.eye(3) * (1 + 1e-6)),  # not orthonormal
        (np.zeros(3), np.full((3, 3), math.inf)),
        ("origin", np.eye(3)),
    ],
)
def test_bad_pose(position: object, rotation: object) -> None:
    with pytest.raises(InputError) as exc:
        Pose(position, rotation)  # type: ignore[arg-type]
    check_error(exc, "pose")


def test_bad_pose_arguments() -> None:
    pose = Pose.identity()
    cases = [
        ("xyz", lambda: Pose.from_xyz_rpy([0, 0], [0, 0, 0])),
        ("rpy", lambda: Pose.from_xyz_rpy([0, 0, 0], [0, 0, math.nan])),
        ("quat_xyzw", lambda: Pose.from_xyz_quat([0, 0, 0], [0, 0, 0, 0])),
        ("quat_xyzw", lambda: Pose.from_xyz_quat([0, 0, 0], [0, 0, 1])),
        ("twist", lambda: pose.moved([0.0] * 3)),
        ("twist", lambda: pose.moved([0.0] * 5 + [math.nan])),
        ("other", lambda: pose.compose(np.eye(4))),  # type: ignore[arg-type]
        ("p_o", lambda: pose.transform_point([[[0.0] * 3]])),
        ("v_o", lambda: pose.transform_vector([0.0] * 4)),
        ("p_w", lambda: pose.inverse_point([math.inf] * 3)),
        ("pose", lambda: Pose.from_dict({"rpy": [0, 0, 0], "rotation": np.eye(3).tolist()})),
        ("pose", lambda: Pose.from_dict({"position": [0, 0, 0], "rotation": [[1, 0], [0, 1]]})),
    ]
    for field, call in cases:
        with pytest.raises(InputError) as exc:
            call()
        check_error(exc, field)


def test_pose_from_dict_unknown_key() -> None:
    with pytest.raises(UnknownNameError) as exc:
        Pose.from_dict({"positon": [0, 0, 0]})
    check_error(exc, "pose")
    message = str(exc.value)
    assert "'positon'" in message and "'position'" in message  # the suggestion
    assert "rotation" in message and "rpy" in message and "quat_xyzw" in message


def test_shape_from_dict_errors() -> None:
    with pytest.raises(UnknownNameError) as exc:
        shape_from_dict({"type": "disc", "radius": 0.1, "radus": 0.1})
    check_error(exc, "shape")
    message = str(exc.value)
    assert "'radus'" in message and "valid: type, radius" in message

    with pytest.raises(UnknownNameError) as exc:
        shape_from_dict({"type": "cube", "size_x": 0.1})
    check_error(exc, "shape.type")
    assert all(name in str(exc.value) for name in SHAPES)

    cases = [
        ("shape", {"radius": 0.1}),  # no type
        ("shape", {"type": "cylinder", "radius": 0.1}),  # missing length
        ("shape", [("type", "disc")]),  # not a mapping
        ("shape.type", {"type": ["disc"]}),  # not a name
        ("radius", {"type": "sphere", "radius": -1.0}),
        ("size_z", {"type": "box", "size_x": 1.0, "size_y": 1.0, "size_z": "big"}),
    ]
    for field, data in cases:
        with pytest.raises(InputError) as exc_info:
            shape_from_dict(data)  # type: ignore[arg-type]
        check_error(exc_info, field)
    with pytest.raises(InputError) as exc_info:
        shape_from_dict({"type": "cylinder", "radius": 0.1})
    assert "length" in str(exc_info.value)


def test_module_doctest() -> None:
    result = doctest.testmod(objects)
    assert result.attempted > 0
    assert result.failed == 0
