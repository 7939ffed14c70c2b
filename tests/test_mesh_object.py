"""Mesh objects (issue 15 item 1): geometry against analytic shapes, files, grasps, solvers."""

from __future__ import annotations

import itertools
import pickle
import subprocess
import sys
import warnings
import zipfile
from pathlib import Path

import numpy as np
import pytest

trimesh = pytest.importorskip("trimesh")

from pingrasp import Box, Hand, Pose, Sphere, analyse  # noqa: E402
from pingrasp.cli import main  # noqa: E402
from pingrasp.exceptions import InputError  # noqa: E402
from pingrasp.io.grasp_reader import load_grasp, load_grasp_file  # noqa: E402
from pingrasp.io.grasp_writer import dump_grasp  # noqa: E402
from pingrasp.model.authoring import author_grasp  # noqa: E402
from pingrasp.model.contact_kinematics import sphere_contact  # noqa: E402
from pingrasp.model.mesh_object import EDGE, FACE, VERTEX, Mesh  # noqa: E402
from pingrasp.stability import default_directions  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "examples"
BOX_SIZES = (0.06, 0.08, 0.05)  # [m]


def box_mesh() -> Mesh:
    """A 12-triangle box: the same solid as Box(*BOX_SIZES)."""
    return Mesh.from_trimesh(trimesh.creation.box(extents=BOX_SIZES))


def icosphere(level: int, radius: float = 0.035) -> Mesh:
    return Mesh.from_trimesh(trimesh.creation.icosphere(subdivisions=level, radius=radius))


# ----------------------------------------------------------------------------- geometry
def test_closest_point_normal_and_distance_equal_the_analytic_box() -> None:
    """A box mesh is exactly a box: closest points, normals, signed distances agree."""
    mesh, box = box_mesh(), Box(*BOX_SIZES)
    rng = np.random.default_rng(15)
    kinds = set()
    for p in rng.uniform(-0.08, 0.08, size=(400, 3)):
        point, normal, dist = mesh.closest_point(p)
        ref_point, ref_normal, ref_dist = box.closest_point(p)
        kinds.add(mesh.nearest(p).kind)
        # 1e-12 m / 1e-9: round-off of the triangle projection on a 0.1 m box
        assert np.allclose(point, ref_point, atol=1e-12), p
        assert dist == pytest.approx(ref_dist, abs=1e-12), p
        if abs(ref_dist) > 1e-9:  # inside, the box picks a face by its own tie rule
            if ref_dist > 0:
                assert np.allclose(normal, ref_normal, atol=1e-9), p
            else:
                assert normal @ ref_normal > 0.0 or abs(normal @ point - ref_normal @ point) < 1e-9
    assert kinds == {FACE, EDGE, VERTEX}  # the sample reached every kind of feature


def test_rolling_contact_kinematics_equal_the_analytic_box() -> None:
    """sphere_contact on the mesh box equals the Box branch (faces, edges and corners)."""
    mesh, box = box_mesh(), Box(*BOX_SIZES)
    rng = np.random.default_rng(1)
    kinds = set()
    for _ in range(300):
        y = rng.uniform(-0.07, 0.07, size=3)
        if box.closest_point(y)[2] < 0.002:
            continue
        a, b = sphere_contact(mesh, y), sphere_contact(box, y)
        kinds.add(mesh.nearest(y).kind)
        assert np.allclose(a.point, b.point, atol=1e-12)
        assert np.allclose(a.normal, b.normal, atol=1e-10)
        assert a.distance == pytest.approx(b.distance, abs=1e-12)
        # normal derivative [1/m] ~ 1/d <= 500: 1e-8 relative
        assert np.allclose(a.normal_derivative, b.normal_derivative, atol=1e-8)
    assert kinds == {FACE, EDGE, VERTEX}


def test_icosphere_closest_point_is_within_the_facet_error_of_the_sphere() -> None:
    """Distances and normals of an icosphere differ from the sphere by its facet size."""
    radius, rng = 0.035, np.random.default_rng(3)
    for level, previous in ((2, None), (4, None)):
        mesh = icosphere(level, radius)
        edge = float(np.max(trimesh.creation.icosphere(subdivisions=level).edges_unique_length))
        worst_d = worst_angle = 0.0
        for _ in range(200):
            u = rng.normal(size=3)
            u /= np.linalg.norm(u)
            p = u * rng.uniform(0.5, 2.0) * radius
            _, normal, dist = mesh.closest_point(p)
            worst_d = max(worst_d, abs(dist - (np.linalg.norm(p) - radius)))
            if np.linalg.norm(p) > radius:
                worst_angle = max(worst_angle, float(np.arccos(np.clip(-normal @ u, -1, 1))))
        # sagitta of a facet of edge h (unit sphere) on radius R: R h² / 2 bounds the gap;
        # the face normal turns by at most ~h from the radial direction
        assert worst_d <= radius * edge**2 / 2, (level, worst_d)
        assert worst_angle <= edge, (level, worst_angle)
        assert previous is None or worst_d < previous


def test_normal_derivative_matches_finite_differences_on_the_rounded_box() -> None:
    mesh = Mesh.from_file(EXAMPLES / "rounded_box.stl")
    rng = np.random.default_rng(7)
    checked = set()
    for _ in range(300):
        u = rng.normal(size=3)
        u /= np.linalg.norm(u)
        y = mesh.nearest(0.03 * u).point + rng.uniform(0.005, 0.02) * u
        sc, kind = sphere_contact(mesh, y), mesh.nearest(y).kind
        h, jac, grad = 1e-7, np.zeros((3, 3)), np.zeros(3)
        same = True
        for j in range(3):
            e = np.zeros(3)
            e[j] = h
            same &= mesh.nearest(y + e).kind == kind and mesh.nearest(y - e).kind == kind
            a, b = sphere_contact(mesh, y + e), sphere_contact(mesh, y - e)
            jac[:, j] = (a.normal - b.normal) / (2 * h)
            grad[j] = (a.distance - b.distance) / (2 * h)
        if not same:
            continue
        checked.add(kind)
        # central differences, h = 1e-7 m on |∂n/∂y| ~ 1/d ~ 100 /m: ~1e-6 relative
        assert np.allclose(jac, sc.normal_derivative, atol=1e-6 / sc.distance), kind
        assert np.allclose(grad, -sc.normal, atol=1e-8), kind  # n is minus ∇d
    assert checked == {FACE, EDGE, VERTEX}


def test_the_normal_turns_continuously_as_a_tip_rolls_over_an_edge() -> None:
    """The offset surface at distance r is C¹: along a line over an edge the normal and the
    distance change by O(step) across the face/edge region boundaries (no jump)."""
    mesh, r = icosphere(2), 0.012
    a, b = (mesh.vertices[i] for i in mesh.faces[0][:2])
    mid = 0.5 * (a + b)
    out = mid / np.linalg.norm(mid)
    tangent = np.cross(out, b - a)
    tangent /= np.linalg.norm(tangent)
    steps = np.linspace(-0.01, 0.01, 1001)  # 20 µm apart, crossing the edge strip
    ys = mid + (0.004 + r) * out + steps[:, None] * tangent
    contacts = [sphere_contact(mesh, y) for y in ys]
    kinds = [mesh.nearest(y).kind for y in ys]
    assert {FACE, EDGE} <= set(kinds)
    normals = np.array([c.normal for c in contacts])
    turn = np.linalg.norm(np.diff(normals, axis=0), axis=1)
    # |dn/ds| <= 1/d (d > 12 mm) on a 20 µm step: <= 1.7e-3 everywhere, boundaries included
    assert np.max(turn) <= 20e-6 / 0.012
    dist = np.array([c.distance for c in contacts])
    assert np.max(np.abs(np.diff(dist))) <= 20e-6  # |∇d| = 1


def test_coplanar_triangles_meet_at_a_flat_edge() -> None:
    """On the shared edge of two coplanar triangles the surface is a face (no curvature)."""
    mesh = box_mesh()
    flat = np.argwhere(mesh._flat_edge)  # the diagonals of the six rectangles
    assert len(flat) == 12  # 6 diagonals, seen from both triangles
    face, index = flat[0]
    a, b = (mesh.vertices[mesh.faces[face][k]] for k in (index, (index + 1) % 3))
    outward = mesh.face_normals[face]
    y = 0.5 * (a + b) + 0.01 * outward
    assert mesh.nearest(y).kind == FACE
    assert np.array_equal(sphere_contact(mesh, y).normal_derivative, np.zeros((3, 3)))


def test_surface_parameters_round_trip_and_snap_reports_the_move() -> None:
    mesh = icosphere(3)
    rng = np.random.default_rng(5)
    for _ in range(50):
        face = int(rng.integers(len(mesh.faces)))
        u, v = rng.uniform(0, 0.5, size=2)
        point, normal = mesh.surface_point([face, u, v])
        assert np.allclose(mesh.surface_point(mesh.surface_params(point))[0], point, atol=1e-12)
        assert normal @ mesh.face_normals[face] == pytest.approx(-1.0)
        moved_point, moved = mesh.snap(point - 3e-4 * normal)  # 0.3 mm outside
        assert moved == pytest.approx(3e-4, rel=1e-9)
        assert np.allclose(moved_point, point, atol=1e-12)
    with pytest.raises(InputError, match=r"contacts\[0\]\.surface_point.*0\.002 m outside"):
        mesh.snap(point - 2e-3 * normal, field="contacts[0].surface_point")


def test_mass_properties_from_trimesh_match_the_analytic_box() -> None:
    mesh = box_mesh()
    sx, sy, sz = BOX_SIZES
    assert mesh.volume == pytest.approx(sx * sy * sz, rel=1e-12)
    mass = 0.2
    expected = mass / 12 * np.diag([sy**2 + sz**2, sx**2 + sz**2, sx**2 + sy**2])
    assert np.allclose(mesh.inertia(mass), expected, rtol=1e-12, atol=1e-18)
    assert np.allclose(mesh.file_origin, 0.0, atol=1e-15)


def test_the_object_frame_is_at_the_centre_of_mass() -> None:
    tm = trimesh.creation.box(extents=BOX_SIZES)
    tm.apply_translation([0.1, -0.2, 0.3])
    mesh = Mesh.from_trimesh(tm)
    assert np.allclose(mesh.file_origin, [0.1, -0.2, 0.3], atol=1e-12)
    assert np.allclose(mesh.vertices.mean(axis=0), 0.0, atol=1e-12)


def test_pickle_rebuilds_the_queries() -> None:
    mesh = icosphere(2)
    copy = pickle.loads(pickle.dumps(mesh))
    p = np.array([0.05, 0.01, -0.02])
    assert copy.closest_point(p)[2] == mesh.closest_point(p)[2]


def test_coal_geometry_for_collision_checks() -> None:
    import coal

    mesh = box_mesh()
    bvh, hull = mesh.coal_geometry(), mesh.coal_geometry(convex=True)
    assert isinstance(bvh, coal.BVHModelOBBRSS) and bvh.num_tris == 12
    sphere, req, res = coal.Sphere(0.01), coal.DistanceRequest(), coal.DistanceResult()
    at = coal.Transform3s(np.eye(3), np.array([0.1, 0.0, 0.0]))
    for geometry in (bvh, hull):
        res.clear()
        d = coal.distance(sphere, at, geometry, coal.Transform3s(), req, res)
        assert d == pytest.approx(0.1 - 0.03 - 0.01, abs=1e-9)  # GJK tolerance


# ----------------------------------------------------------------------------- files
def test_a_non_watertight_mesh_is_refused_with_a_clear_message(tmp_path: Path) -> None:
    tm = trimesh.creation.box(extents=BOX_SIZES)
    open_box = trimesh.Trimesh(tm.vertices, tm.faces[:-2])  # one side missing
    path = tmp_path / "open.stl"
    open_box.export(path)
    with pytest.raises(InputError, match=r"not watertight \(4 edges.*close the holes") as err:
        Mesh.from_file(path)
    assert err.value.field == "object.file"


def test_stl_obj_and_ply_give_the_same_solid(tmp_path: Path) -> None:
    tm = trimesh.creation.icosphere(subdivisions=2, radius=0.04)
    volumes = []
    for suffix in ("stl", "obj", "ply"):
        path = tmp_path / f"ball.{suffix}"
        tm.export(path)
        volumes.append(Mesh.from_file(path).volume)
    # OBJ is text with ~10 significant digits
    assert np.allclose(volumes, tm.volume, rtol=1e-8)


def test_scale_converts_millimetres(tmp_path: Path) -> None:
    tm = trimesh.creation.box(extents=[1000 * s for s in BOX_SIZES])
    path = tmp_path / "box_mm.stl"
    tm.export(path)
    mesh = Mesh.from_file(path, scale=1e-3)
    assert mesh.volume == pytest.approx(np.prod(BOX_SIZES), rel=1e-9)
    assert mesh.scale == 1e-3


GRASP_TOML = (EXAMPLES / "allegro_mesh.toml").read_text(encoding="utf-8")


def _grasp_dir(tmp: Path, text: str = GRASP_TOML) -> Path:
    (tmp / "rounded_box.stl").write_bytes((EXAMPLES / "rounded_box.stl").read_bytes())
    path = tmp / "g.toml"
    path.write_text(text, encoding="utf-8")
    return path


def _edit(old: str, new: str) -> str:
    assert old in GRASP_TOML
    return GRASP_TOML.replace(old, new, 1)


STL = 'file = "rounded_box.stl"'
BAD_FILES = {
    "missing": (_edit(STL, 'file = "nowhere.stl"'), "object.file", "not found"),
    "format": (_edit(STL, 'file = "box.dae"'), "object.file", "unknown mesh format"),
    "scale": (_edit("scale = 1.0", "scale = -2.0"), "object.scale", "expected a number > 0"),
    "outside": (_edit(STL, 'file = "../rounded_box.stl"'), "object.file", "outside the grasp"),
    "density-and-mass": (
        _edit("mass = 0.05", "mass = 0.05\ndensity = 500.0"),
        "object.density",
        "not both",
    ),
    "no-file": (_edit(STL + "\n", ""), "object.file", "missing"),
    "unknown-key": (_edit("scale = 1.0", "scal = 1.0"), "object.scal", "scale"),
}


@pytest.mark.parametrize("case", list(BAD_FILES))
def test_bad_mesh_input_exits_2_with_one_line(
    case: str, tmp_path: Path, capfd: pytest.CaptureFixture[str]
) -> None:
    text, field, what = BAD_FILES[case]
    sub = tmp_path / "sub"
    sub.mkdir()
    (tmp_path / "rounded_box.stl").write_bytes((EXAMPLES / "rounded_box.stl").read_bytes())
    path = _grasp_dir(sub, text)
    capfd.readouterr()
    assert main(["analyse", str(path), "--method", "linear"]) == 2
    err = capfd.readouterr().err.splitlines()
    assert len(err) == 1, err
    assert err[0].startswith(f"pingrasp: error: {field}"), err[0]
    assert what in err[0] and "Traceback" not in err[0]


def test_a_non_watertight_mesh_in_a_grasp_file_exits_2(
    tmp_path: Path, capfd: pytest.CaptureFixture[str]
) -> None:
    path = _grasp_dir(tmp_path)
    tm = trimesh.load(tmp_path / "rounded_box.stl")
    trimesh.Trimesh(tm.vertices, tm.faces[1:]).export(tmp_path / "rounded_box.stl")
    capfd.readouterr()
    assert main(["analyse", str(path), "--method", "linear"]) == 2
    err = capfd.readouterr().err.splitlines()
    assert len(err) == 1 and err[0].startswith("pingrasp: error: object.file: ")
    assert "is not watertight (3 edges" in err[0]


def test_density_gives_the_mass(tmp_path: Path) -> None:
    grasp = load_grasp(_grasp_dir(tmp_path, _edit("mass = 0.05", "density = 500.0")))
    assert grasp.mass == pytest.approx(500.0 * grasp.shape.volume, rel=1e-15)


def test_the_example_round_trips_through_dump_grasp(tmp_path: Path) -> None:
    grasp = load_grasp(_grasp_dir(tmp_path))
    out = tmp_path / "again.toml"
    dump_grasp(grasp, out)
    assert 'file = "rounded_box.stl"' in out.read_text(encoding="utf-8")
    again = load_grasp(out)
    assert np.array_equal(again.q, grasp.q)
    assert np.allclose(again.preload_vector(), grasp.preload_vector(), atol=1e-12)


def _points_toml(grasp: object, points: list[np.ndarray]) -> str:
    """The example's grasp file with contacts by surface_point and no grasp.q (IK)."""
    head = GRASP_TOML[: GRASP_TOML.index("[grasp]")]
    contacts = "".join(
        f'[[contacts]]\nfinger = "{c.finger}"\nsurface_point = {p.tolist()}\n\n'
        for c, p in zip(grasp.contacts, points, strict=True)
    )
    return (
        f"{head}[grasp]\ngains = 3.0\nmu = 1.0\nsqueeze = 3.0\nq_start = {grasp.q.tolist()}\n\n"
        f"{contacts}[load]\ngravity = [0.0, 0.0, -9.81]\n"
    )


def test_contacts_by_surface_point_are_snapped_and_say_how_far(tmp_path: Path) -> None:
    """Without grasp.q, surface_point = [x, y, z] (object frame) is snapped, then IK."""
    grasp = load_grasp(_grasp_dir(tmp_path))
    outward = [-c.frame[:, 2] for c in grasp.contacts]  # the frame's n points inward
    offsets = (2e-4, 0.0, 5e-4)  # [m]
    points = [c.point + d * n for c, d, n in zip(grasp.contacts, offsets, outward, strict=True)]
    path = tmp_path / "points.toml"
    path.write_text(_points_toml(grasp, points), encoding="utf-8")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        again = load_grasp(path)
    said = [str(w.message) for w in caught if "snapped" in str(w.message)]
    assert said == [
        "contacts[0].surface_point: snapped to the object's surface, moved 0.0002 m",
        "contacts[2].surface_point: snapped to the object's surface, moved 0.0005 m",
    ]
    for a, b in zip(again.contacts, grasp.contacts, strict=True):
        assert np.allclose(a.point, b.point, atol=1e-8)  # IK tolerance 1e-10 m, conditioning
    points[0] = grasp.contacts[0].point + 0.01 * outward[0]  # beyond the 1 mm tolerance
    path.write_text(_points_toml(grasp, points), encoding="utf-8")
    with pytest.raises(InputError, match=r"contacts\[0\]\.surface_point: the point is 0\.01 m"):
        load_grasp(path)


# ----------------------------------------------------------------------------- solvers
@pytest.mark.slow
def test_the_mesh_box_gives_the_analytic_box_result(monkeypatch: pytest.MonkeyPatch) -> None:
    """The whole chain (authoring, rolling exact model, solver) on a mesh box = on a Box.

    Along direction 3 (-y) a rolling contact leaves its feature on the way (the path
    crosses from one face or edge region of the mesh to another): the exact model follows
    it across, and the analytic Box (a separate implementation of faces and edges) agrees.
    """
    hand = Hand.load("allegro_right_hand")
    pose = Pose.from_xyz_rpy([0.08, 0.04, 0.05], [-0.6, 0.0, 0.0])
    fingers = ["link_15.0_tip", "link_3.0_tip", "link_7.0_tip"]
    sizes = (0.064, 0.072, 0.06)  # the rounded box of the example, with sharp edges

    def build(shape: object) -> object:
        return author_grasp(
            hand, shape, pose, fingers, squeeze=3.0, gains=3.0, mu=1.0, mass=0.05,
            gravity=[0.0, 0.0, -9.81],
        )  # fmt: skip

    ref = build(Box(*sizes))
    grasp = build(Mesh.from_trimesh(trimesh.creation.box(extents=sizes)))
    assert np.allclose(grasp.q, ref.q, atol=1e-9)
    visited: set[tuple[str, int]] = set()
    nearest = Mesh._nearest

    def record(self: Mesh, p: np.ndarray) -> object:
        feature = nearest(self, p)
        visited.add((feature.kind, feature.face))
        return feature

    monkeypatch.setattr(Mesh, "_nearest", record)
    for k in (0, 3):
        d = default_directions(ref)[k : k + 1]
        visited.clear()
        (a,) = analyse(ref, d, method="equilibrium")
        (b,) = analyse(grasp, d, method="equilibrium")
        assert a.mode == b.mode == "slip"
        # the same equations from two implementations: the solver's tolerance
        assert b.alpha_max == pytest.approx(a.alpha_max, rel=1e-6)
        if k == 3:  # more features than contacts: one contact changed feature
            assert len(visited) > len(fingers), visited


#: Icosphere levels of the convergence test and their faces: 1280 ... 327 680.
LEVELS = (3, 4, 5, 6, 7)


@pytest.mark.slow
def test_icosphere_converges_to_the_analytic_sphere_on_the_allegro_example() -> None:
    """Acceptance (issue 15): a fine icosphere gives α_max within 1 % of the sphere.

    Allegro thumb-index-middle grasp of examples/allegro_sphere.py (35 mm sphere, 12 mm
    rolling tips, 3 N squeeze, 0.05 kg), each grasp authored on its own object, six
    directions, exact model. Measured (max over the directions of |Δα|/α):
    level 3 (1280 faces, mean edge 5.3 mm) 10.7 %, 4 (5120, 2.6 mm) 4.4 %, 5 (20 480,
    1.3 mm) 3.2 %, 6 (81 920, 0.66 mm) 1.7 %, 7 (327 680, 0.33 mm) 0.36 %: face normals make
    the error O(facet size).
    """
    sys.path.insert(0, str(EXAMPLES))
    import allegro_sphere as ex

    hand = Hand.load("allegro_right_hand")
    pose = Pose(np.array(ex.CENTRE), np.eye(3))

    def build(shape: object) -> object:
        return author_grasp(
            hand, shape, pose, [ex.THUMB, ex.INDEX, ex.MIDDLE], squeeze=ex.SQUEEZE,
            gains=ex.KP, mu=1.0, mass=ex.MASS, gravity=[0.0, 0.0, -9.81],
        )  # fmt: skip

    ref_grasp = build(Sphere(ex.RADIUS))
    dirs = default_directions(ref_grasp)
    ref = np.array([r.alpha_max for r in analyse(ref_grasp, dirs, method="equilibrium")])
    errors = []
    for level in LEVELS:
        results = analyse(build(icosphere(level, ex.RADIUS)), dirs, method="equilibrium")
        assert all(r.mode == "slip" for r in results)
        alpha = np.array([r.alpha_max for r in results])
        errors.append(float(np.max(np.abs(alpha - ref) / ref)))
    print("max relative difference per level:", dict(zip(LEVELS, errors, strict=True)))
    assert all(b < a for a, b in itertools.pairwise(errors)), errors
    assert errors[-1] < 0.01, errors


# ----------------------------------------------------------------------------- example
@pytest.mark.slow
def test_the_mesh_example_is_analysed_and_viewed(tmp_path: Path) -> None:
    gf = load_grasp_file(EXAMPLES / "allegro_mesh.toml")
    assert isinstance(gf.grasp.shape, Mesh) and len(gf.grasp.shape.faces) == 1484
    results = analyse(gf.grasp, default_directions(gf.grasp)[:2], method="equilibrium")
    assert all(r.mode == "slip" and r.alpha_max > 1.0 for r in results)
    page = tmp_path / "mesh.html"
    args = ["view", str(EXAMPLES / "allegro_mesh.toml"), "--html", str(page)]
    assert main([*args, "--direction", "1", "0", "0", "0", "0", "0", "--max-faces", "2000"]) == 0
    assert page.stat().st_size > 10_000


def test_the_shipped_mesh_is_small_and_is_what_the_generator_writes() -> None:
    shipped = EXAMPLES / "rounded_box.stl"
    assert shipped.stat().st_size <= 200_000
    sys.path.insert(0, str(EXAMPLES))
    import make_rounded_box

    written = trimesh.exchange.stl.export_stl(make_rounded_box.rounded_box())
    assert written == shipped.read_bytes()


@pytest.mark.slow
def test_the_wheel_ships_the_mesh_example(tmp_path: Path) -> None:
    subprocess.run(
        [sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "-q",
         "-w", str(tmp_path), str(ROOT)],
        check=True,
    )  # fmt: skip
    (wheel,) = tmp_path.glob("pingrasp-*.whl")
    names = zipfile.ZipFile(wheel).namelist()
    package = "/".join(("pingrasp", "examples"))  # the installed package's folder
    assert f"{package}/rounded_box.stl" in names
    assert f"{package}/allegro_mesh.toml" in names


def test_the_simulator_refuses_a_mesh_in_one_short_line() -> None:
    from pingrasp.sim.mujoco_model import object_inertia

    with pytest.raises(InputError, match=r"got Mesh\('.*rounded_box.stl', 1484 faces") as err:
        object_inertia(Mesh.from_file(EXAMPLES / "rounded_box.stl"), 0.05)
    assert "\n" not in str(err.value)


@pytest.mark.slow
def test_pingrasp_grasp_closes_fingers_on_a_mesh_and_snaps_points(
    tmp_path: Path, capfd: pytest.CaptureFixture[str]
) -> None:
    """`pingrasp grasp --object mesh`: written file reads back; --points say how far."""
    gf = load_grasp(EXAMPLES / "allegro_mesh.toml")
    (tmp_path / "rounded_box.stl").write_bytes((EXAMPLES / "rounded_box.stl").read_bytes())
    outward = [-gf.pose.transform_vector(c.frame[:, 2]) for c in gf.contacts]
    points = [gf.pose.transform_point(c.point) for c in gf.contacts]
    points[1] = points[1] + 3e-4 * outward[1]  # 0.3 mm off the surface
    out = tmp_path / "g.toml"
    args = [
        "grasp", "allegro_right_hand", "--object", "mesh", "--file",
        str(tmp_path / "rounded_box.stl"), "--position", "0.08", "0.04", "0.05",
        "--rpy", "-0.6", "0", "0", "--fingers", *gf.fingers, "--squeeze", "3",
        "--gains", "3", "--mass", "0.05", "--gravity", "0", "0", "-9.81",
        "--points", *[repr(float(x)) for p in points for x in p], "-o", str(out),
        "--no-collisions",  # the example's index and middle tip links overlap (its header)
    ]  # fmt: skip
    capfd.readouterr()
    assert main(args) == 0
    err = capfd.readouterr().err
    assert f"--points ({gf.fingers[1]}) snapped to the mesh surface, moved 0.0003 m" in err
    assert "link_15.0_tip) snapped" not in err  # on the surface: nothing to say
    again = load_grasp(out)
    assert 'file = "rounded_box.stl"' in out.read_text(encoding="utf-8")
    for a, b in zip(again.contacts, gf.contacts, strict=True):
        assert np.allclose(a.point, b.point, atol=1e-6)  # IK to 1e-9 m, then the squeeze
    bad = [*args[:5], str(tmp_path / "nowhere.ply"), *args[6:]]
    assert main(bad) == 2
    line = capfd.readouterr().err.strip()
    assert line.startswith("pingrasp: error: --file: ") and "not found" in line


@pytest.mark.slow
def test_energy_equals_work_on_the_mesh_example_across_features(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """Face normals keep the rolling potential conservative: on the rounded box along −z a
    contact rolls from one feature into another, and the energy stored equals the work
    along the path to the 3D discretisation (2e-5 as for the sphere in test_rolling.py;
    measured 4.6e-6 at this step)."""
    from pingrasp import max_disturbance
    from pingrasp.stability.energy import work_along_path

    grasp = load_grasp(EXAMPLES / "allegro_mesh.toml")
    visited: set[tuple[str, int]] = set()
    nearest = Mesh._nearest

    def record(self: Mesh, p: np.ndarray) -> object:
        feature = nearest(self, p)
        visited.add((feature.kind, feature.face))
        return feature

    monkeypatch.setattr(Mesh, "_nearest", record)
    d = np.array([0.0, 0.0, -1.0, 0.0, 0.0, 0.0])
    res = max_disturbance(grasp, d, step=0.02, max_step=0.02)
    assert res.mode == "slip"
    assert len(visited) > grasp.n_contacts, visited  # a contact changed feature
    assert work_along_path(res, grasp) == pytest.approx(res.energy, rel=2e-5)


def test_queries_from_several_threads_agree() -> None:
    """Each thread has its own coal query objects (Dask runs sweep points in threads)."""
    from concurrent.futures import ThreadPoolExecutor

    mesh = icosphere(3)
    rng = np.random.default_rng(11)
    points = rng.normal(size=(400, 3)) * 0.05
    serial = [mesh.closest_point(p)[2] for p in points]
    with ThreadPoolExecutor(4) as pool:
        threaded = list(pool.map(lambda p: mesh.closest_point(p)[2], points))
    assert threaded == serial
