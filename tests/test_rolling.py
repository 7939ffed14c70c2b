"""Tests of rolling fingertips: pingrasp.model.contact_kinematics and pingrasp.stability.rolling.

Equations: docs/model.md, "Rolling fingertips". Canonical cases: the paper's planar grasp
with tip spheres of radius r (both tip geometries) and the Allegro sphere grasp (12 mm tip
spheres). Finite differences are central with h = 1e-6 (unit-scaled increments): their
error is ~h² times third derivatives plus round-off ~1e-16/h times the entries, so a
relative agreement of 1e-7 is strict for entries up to ~600.
"""

from __future__ import annotations

import dataclasses
import functools

import numpy as np
import pinocchio as pin
import pytest
from canonical import INDEX, PAPER_CENTRE, PAPER_FINGERS, PAPER_Q, allegro, index_tip
from scipy.spatial.transform import Rotation

from pingrasp.exceptions import InputError
from pingrasp.io.grasp_reader import grasp_from_dict
from pingrasp.io.grasp_writer import grasp_to_dict
from pingrasp.model.contact import contact_frame
from pingrasp.model.contact_kinematics import frame_derivative, sphere_contact
from pingrasp.model.fingers import FingerSpec
from pingrasp.model.grasp import Grasp
from pingrasp.model.hand import Hand
from pingrasp.model.objects import Box, Cylinder, Disc, Pose, Sphere
from pingrasp.model.stiffness import saddle_solve
from pingrasp.stability import max_disturbance
from pingrasp.stability.energy import work_along_path
from pingrasp.stability.linear import solve_linear
from pingrasp.stability.model import EquilibriumModel
from pingrasp.stability.rolling import (
    RollingModel,
    RollingState,
    make_model,
    rolling_linear_solve,
    rolling_stiffness,
    uses_rolling,
)

D_DOWN_LEFT = np.array([-1.0, -1.0, 0.0, 0.0, 0.0, 0.0]) / np.sqrt(2.0)
FD_STEP = 1e-6
FD_REL = 1e-7
#: limit location tolerance for comparisons at 1e-8 (the default locates α to 1e-8 itself)
TIGHT = 1e-11


@functools.cache
def tipped_hand(radius: float) -> Hand:
    """The paper's planar hand with tip spheres of the given radius [m]."""
    return Hand.load(
        "planar_two_finger",
        fingers=[FingerSpec(f, tip_radius=radius) for f in PAPER_FINGERS],
    )


@functools.cache
def paper_tipped(
    radius: float,
    geometry: str = "centre",
    rolling: bool = True,
    weight: bool = True,
    compliance: tuple[float, float] = (0.0, 0.0),
    shape: str = "disc",
    planar: bool = True,
) -> Grasp:
    """The paper's grasp with tip spheres of radius r (kp = 5, φ₀ = 5 N, μ = 1).

    ``"centre"``: same tip centres, the object shrunk by r (disc 0.1 − r); ``"surface"``:
    same joints and disc, the spheres' centres r outward. ``shape="box"``: a box whose x
    faces the tips touch instead of the disc (a flat contact).
    """
    size = 0.1 - radius if geometry == "centre" else 0.1
    obj = Disc(size) if shape == "disc" else Box(2 * size, 0.1, 0.1)
    comp = compliance if planar else (compliance[0], compliance[0], compliance[1])
    return Grasp.from_configuration(
        tipped_hand(radius),
        PAPER_Q,
        obj,
        Pose(PAPER_CENTRE, np.eye(3)),
        PAPER_FINGERS,
        gains=5.0,
        mu=1.0,
        preload=[[0.0, 5.0], [0.0, 5.0]] if planar else [[0.0, 0.0, 5.0], [0.0, 0.0, 5.0]],
        compliance=list(comp),
        mass=1.0,
        gravity=[0.0, -9.81, 0.0] if weight else None,
        tip_geometry=geometry,  # type: ignore[arg-type]
        rolling=rolling,
        planar=planar,
        object_dofs=None if planar else (0, 1, 5),
    )


def _moved(model: RollingModel, state: RollingState, dz: np.ndarray) -> RollingState:
    """``state`` moved by increments ``dz`` with its anchor kept (what Newton differentiates)."""
    xi = model.B @ dz[model.slices[0]]
    return RollingState(
        pin.integrate(model.hand.model, state.q, dz[model.slices[1]]),
        state.position + xi[:3],
        pin.exp3(xi[3:]) @ state.rotation,
        state.phi + dz[model.slices[2]].reshape(model.n, model.m),
        state.anchor,
    )


def _check_tangent(model: RollingModel, state: RollingState, wrench: np.ndarray) -> None:
    ev = model.evaluate(state, wrench)
    fd = np.empty_like(ev.T)
    for i in range(model.size):
        e = np.zeros(model.size)
        e[i] = FD_STEP
        plus = model.evaluate(_moved(model, state, e), wrench).r
        minus = model.evaluate(_moved(model, state, -e), wrench).r
        fd[:, i] = (plus - minus) / (2 * FD_STEP)
    scale = float(np.max(np.abs(ev.T)))
    assert np.max(np.abs(fd - ev.T)) <= FD_REL * scale


def _off_anchor(model: RollingModel, seed: int, size: float) -> RollingState:
    """A state a random step away from the rest state, anchored there (not an equilibrium)."""
    rng = np.random.default_rng(seed)
    start = model.retract(model.initial_state(), rng.normal(size=model.size) * size)
    return _moved(model, start, rng.normal(size=model.size) * size)


# ------------------------------------------------------------------ contact kinematics
CENTRES = {
    "disc": (Disc(0.1), [0.07, 0.09, 0.01]),
    "sphere": (Sphere(0.05), [0.03, -0.04, 0.05]),
    "cylinder side": (Cylinder(0.05, 0.2), [0.04, 0.05, 0.02]),
    "cylinder rim": (Cylinder(0.05, 0.2), [0.05, 0.04, 0.13]),
    "cylinder cap": (Cylinder(0.05, 0.2), [0.01, 0.02, 0.13]),
    "box face": (Box(0.1, 0.2, 0.3), [0.08, 0.02, -0.05]),
    "box edge": (Box(0.1, 0.2, 0.3), [0.08, 0.13, -0.05]),
    "box corner": (Box(0.1, 0.2, 0.3), [0.08, 0.13, -0.17]),
}


@pytest.mark.parametrize("case", list(CENTRES))
def test_sphere_contact_normal_derivative_matches_finite_differences(case: str) -> None:
    shape, y = CENTRES[case]
    y = np.asarray(y)
    sc = sphere_contact(shape, y)
    assert sc.distance > 0
    assert np.linalg.norm(sc.normal) == pytest.approx(1.0, abs=1e-14)
    # the centre lies on the outward normal line of the contact point (a disc: in-plane)
    expected = y * np.array([1.0, 1.0, 0.0]) if isinstance(shape, Disc) else y
    np.testing.assert_allclose(sc.point - sc.distance * sc.normal, expected, atol=1e-15)
    fd = np.empty((3, 3))
    grad = np.empty(3)
    for j in range(3):
        e = np.zeros(3)
        e[j] = FD_STEP
        fd[:, j] = (sphere_contact(shape, y + e).normal - sphere_contact(shape, y - e).normal) / (
            2 * FD_STEP
        )
        grad[j] = (
            sphere_contact(shape, y + e).distance - sphere_contact(shape, y - e).distance
        ) / (2 * FD_STEP)
    np.testing.assert_allclose(sc.normal_derivative, fd, atol=1e-7)  # entries ~1/0.05 m⁻¹
    np.testing.assert_allclose(grad, -sc.normal, atol=1e-9)  # ∇d = −n
    np.testing.assert_allclose(sc.normal_derivative, sc.normal_derivative.T, atol=1e-12)


def test_curvature_of_a_sphere_is_one_over_radius_plus_distance() -> None:
    sc = sphere_contact(Sphere(0.035), np.array([0.0, 0.047, 0.0]))
    w = np.sort(np.linalg.eigvalsh(sc.normal_derivative))
    np.testing.assert_allclose(w, [-1 / 0.047, -1 / 0.047, 0.0], atol=1e-12)


def test_frame_derivative_matches_finite_differences() -> None:
    rng = np.random.default_rng(3)
    for _ in range(5):
        n = rng.normal(size=3)
        n /= np.linalg.norm(n)
        v = np.cross(n, rng.normal(size=3))  # a tangent variation (the normal stays unit)
        fd = (contact_frame(n + FD_STEP * v) - contact_frame(n - FD_STEP * v)) / (2 * FD_STEP)
        np.testing.assert_allclose(np.einsum("acj,j->ac", frame_derivative(n), v), fd, atol=1e-8)


# ------------------------------------------------------------------ tangent (FD)
@pytest.mark.parametrize("radius", [1e-3, 1e-2])
def test_planar_tangent_matches_finite_differences(radius: float) -> None:
    model = RollingModel(paper_tipped(radius))
    assert model.planar_exact
    _check_tangent(model, _off_anchor(model, 0, 1e-2), np.array([0.3, -9.81, 0, 0, 0, 0.1]))


def test_planar_box_tangent_matches_finite_differences() -> None:
    """A flat contact in the plane uses the anchored (3D) rolling terms."""
    model = RollingModel(paper_tipped(1e-2, shape="box"))
    assert not model.planar_exact
    _check_tangent(model, _off_anchor(model, 1, 1e-2), np.array([0.3, -9.81, 0, 0, 0, 0.1]))


@pytest.mark.slow
@pytest.mark.parametrize(
    "shape",
    [None, Box(0.06, 0.07, 0.08), Box(0.04, 0.05, 0.02), Cylinder(0.03, 0.2), Cylinder(0.03, 0.05)],
    ids=["sphere", "box faces", "box edges", "cylinder side", "cylinder rim/cap"],
)
def test_spatial_tangent_matches_finite_differences(shape: Box | Cylinder | None) -> None:
    """Allegro, three rolling 12 mm tips; the tangent is an identity at any state, so the
    object shape is swapped in the model to reach faces, edges, rims and caps."""
    model = RollingModel(allegro(3))
    if shape is not None:
        model.shape = shape
    _check_tangent(model, _off_anchor(model, 2, 3e-3), np.array([0.3, -0.5, -1, 0.01, 0.02, 0.03]))


# ------------------------------------------------------------------ r -> 0
def _assert_same_limit(a: object, b: object, rel: float) -> None:
    assert a.mode == b.mode  # type: ignore[attr-defined]
    assert a.alpha_max == pytest.approx(b.alpha_max, rel=rel)  # type: ignore[attr-defined]
    for name in ("q", "pose", "contact_forces", "displacement"):
        np.testing.assert_allclose(getattr(a, name), getattr(b, name), atol=rel * 10)


@pytest.mark.parametrize("planar", [True, False], ids=["planar", "3d"])
def test_small_radius_equals_the_point_model(planar: bool) -> None:
    """r = 1e-10 m (disc 0.1 − r): α_max and the state at the limit equal the point
    model's to 1e-8 (the geometry moves by r ~ 1e-10 relative)."""
    point = paper_tipped(0.0, planar=planar)
    small = paper_tipped(1e-10, planar=planar)
    assert uses_rolling(small) and not uses_rolling(point)
    for d in (D_DOWN_LEFT, np.array([1.0, 0, 0, 0, 0, 0])):
        _assert_same_limit(
            max_disturbance(small, d, tol=TIGHT), max_disturbance(point, d, tol=TIGHT), 1e-8
        )


def test_zero_radius_rolling_model_is_the_point_model() -> None:
    """Every contact treated as rolling at r = 0: the residual equals the point model's at
    any state along the constraints (rigid tips), and the limit is the same."""
    grasp = paper_tipped(0.0)
    rolling, point = RollingModel(grasp, roll_all=True), EquilibriumModel(grasp)
    rest = np.zeros(6)
    np.testing.assert_allclose(
        rolling.evaluate(rolling.initial_state(), rest).r,
        point.evaluate(point.initial_state(), rest).r,
        atol=1e-12,
    )


# ------------------------------------------------------------------ the paper's numbers
@pytest.mark.parametrize(
    ("radius", "geometry", "rolling", "alpha", "mode", "rel"),
    [
        # issue 19: "about 2.035, 2.060 and 2.1575 N" (rolling, same tip centre = "centre")
        (1e-4, "centre", True, 2.035, "slip", 5e-4),
        (3e-4, "centre", True, 2.060, "slip", 5e-4),
        (1e-3, "centre", True, 2.1575, "slip", 1e-4),
        # today's fixed-point tip: 2.0564 / 2.1347 / 4.1216 N (to their 4 decimals)
        (1e-4, "centre", False, 2.0564, "slip", 5e-5),
        (3e-4, "centre", False, 2.1347, "slip", 5e-5),
        (1e-3, "centre", False, 4.1216, "instability", 5e-5),
        # the sphere moved outward ("surface"): 1.8630 N (MuJoCo); measured 1.86275
        (1e-3, "surface", True, 1.8630, "slip", 5e-4),
    ],
)
def test_paper_grasp_with_tip_spheres_matches_the_issue(
    radius: float, geometry: str, rolling: bool, alpha: float, mode: str, rel: float
) -> None:
    res = max_disturbance(paper_tipped(radius, geometry, rolling), D_DOWN_LEFT)
    assert res.mode == mode
    assert res.alpha_max == pytest.approx(alpha, rel=rel)


def test_surface_geometry_slips_early_along_x() -> None:
    """Issue 19: along (1, 0) the grasp that folds at 6.27 N with point tips slips at
    3.49 N with a 1 mm tip (the sphere moved outward, MuJoCo); measured 3.49324 N."""
    d = np.array([1.0, 0.0, 0.0, 0.0, 0.0, 0.0])
    point = max_disturbance(paper_tipped(0.0), d)
    assert point.mode == "instability" and point.alpha_max == pytest.approx(6.2708, abs=1e-4)
    rolled = max_disturbance(paper_tipped(1e-3, "surface"), d)
    assert rolled.mode == "slip" and rolled.alpha_max == pytest.approx(3.49, abs=5e-3)


def test_planar_rolling_does_not_depend_on_the_step() -> None:
    """In the plane rolling is holonomic and the model exact: the limit is the same for
    any continuation step (1e-9 relative; with the 3D scheme it would be ~1e-6)."""
    grasp = paper_tipped(1e-3)
    coarse = max_disturbance(grasp, D_DOWN_LEFT, max_step=1.0, tol=1e-10, newton_tol=1e-10)
    fine = max_disturbance(grasp, D_DOWN_LEFT, max_step=0.05, tol=1e-10, newton_tol=1e-10)
    assert coarse.alpha_max == pytest.approx(fine.alpha_max, rel=1e-9)


def test_surface_geometry_moves_the_centre_outward() -> None:
    """ "surface": same joints and disc; the sphere's centre is r outward of the old point;
    the fixed-point tip is then exactly the point model."""
    r = 1e-3
    grasp = paper_tipped(r, "surface")
    model = RollingModel(grasp)
    for k, c in enumerate(grasp.contacts):
        finger = grasp.hand.finger(c.finger)
        tip_point = grasp.hand.tip_center(grasp.q, finger)  # the finger's tip point
        centre = grasp.hand.point_position(grasp.q, finger, model.centres[k])
        normal = grasp.contact_frames()[k][:, 2]
        np.testing.assert_allclose(centre, tip_point - r * normal, atol=1e-15)
        np.testing.assert_allclose(grasp.contact_points()[k], tip_point, atol=1e-15)
    fixed = max_disturbance(paper_tipped(r, "surface", rolling=False), D_DOWN_LEFT)
    point = max_disturbance(paper_tipped(0.0), D_DOWN_LEFT)
    assert fixed.alpha_max == pytest.approx(point.alpha_max, rel=1e-12)


def test_compliant_shear_keeps_the_fixed_point() -> None:
    """A tip compliant in shear is not modelled rolling (its patch sticks): fixed point."""
    grasp = paper_tipped(1e-3, compliance=(1e-3, 1e-3))
    assert not uses_rolling(grasp)
    assert isinstance(make_model(grasp), EquilibriumModel)
    normal_only = paper_tipped(1e-3, compliance=(0.0, 1e-3))
    assert uses_rolling(normal_only)
    notes = max_disturbance(grasp, D_DOWN_LEFT).diagnostics
    assert notes["kept_fixed_compliant_in_shear"] == list(PAPER_FINGERS)
    assert notes["rolling_contacts"] == []
    assert "rolling_contacts" not in max_disturbance(paper_tipped(0.0), D_DOWN_LEFT).diagnostics


def test_normal_compliance_small_radius_equals_the_point_model() -> None:
    """Compliant along the normal only: α moves as O(r) (measured dα/dr = 239 N/m), so
    r = 1e-11 m keeps it within 1e-8."""
    point = paper_tipped(0.0, compliance=(0.0, 2e-3))
    small = paper_tipped(1e-11, compliance=(0.0, 2e-3))
    _assert_same_limit(
        max_disturbance(small, D_DOWN_LEFT, tol=TIGHT),
        max_disturbance(point, D_DOWN_LEFT, tol=TIGHT),
        1e-8,
    )


# ------------------------------------------------------------------ closed-form kinematics
def _roll(shape: Box | Sphere, steps: int, theta: float = 0.4, slide: bool = False) -> tuple:
    """Roll an object under the fixed Allegro index tip sphere by θ about a tangent axis.

    Closed form (the tip is fixed): the inward normal turns by θ about the axis a; a flat
    face turns by θ and its contact point moves r θ along a × n on the face; a sphere of
    radius R turns by θ (R + r)/R (the coin paradox) and its contact point runs the arc
    r θ on it. Returns the slip of the model's anchored rows at the end, the largest
    distance of the model's contact point from the closed form, and the normal gap.
    """
    hand, q, _, r, p, n0, axis = index_tip()
    if isinstance(shape, Sphere):
        rot0 = np.eye(3)
        c_o0 = -shape.radius * n0
    else:  # the +x face, whose inward normal is −x, turned to n0
        rot0 = Rotation.align_vectors([n0], [[-1.0, 0.0, 0.0]])[0].as_matrix()
        c_o0 = np.array([0.5 * shape.size_x, 0.0, 0.0])
    pose = Pose(p + r * n0 - rot0 @ c_o0, rot0)
    grasp = Grasp.from_configuration(hand, q, shape, pose, [INDEX], preload=[[0, 0, 0]], gains=3.0)
    model = RollingModel(grasp)
    state = model.initial_state()
    a_o, n_o0 = rot0.T @ axis, rot0.T @ n0
    worst = 0.0
    for i in range(1, steps + 1):
        th = theta * i / steps
        turn = Rotation.from_rotvec(axis * th).as_matrix()
        if isinstance(shape, Sphere):
            rot = Rotation.from_rotvec(axis * th * (shape.radius + r) / shape.radius).as_matrix()
            arc = Rotation.from_rotvec(a_o * (-th * r / shape.radius)).as_matrix()
            c_o = -shape.radius * (arc @ n_o0)
        else:
            rot = turn @ rot0
            c_o = c_o0 + (0.0 if slide else r * th) * np.cross(a_o, n_o0)
        position = p + r * turn @ n0 - rot @ c_o
        moved = RollingState(state.q, position, rot, state.phi, state.anchor)
        ev = model.evaluate(moved, np.zeros(6))
        worst = max(
            worst, float(np.max(np.abs(model.reanchor(moved).anchor.object_points[0] - c_o)))
        )
        state = model.reanchor(moved)
    rows = ev.r[model.slices[2]]
    return rows[:2], worst, abs(rows[2]), r * theta


@pytest.mark.parametrize("shape", [Box(0.05, 0.06, 0.07), Sphere(0.03)], ids=["plane", "sphere"])
def test_rolling_on_a_plane_and_a_sphere_matches_the_closed_form(shape: Box | Sphere) -> None:
    """The contact point follows the closed form to round-off; the integrated slip of a
    pure rolling vanishes as O(h²) (h = θ / steps: 4x the steps, 16x smaller, measured
    ≤ 3e-6 m at 10 steps); a slide of the same motion shows its length r θ."""
    slip10, worst, gap, _ = _roll(shape, 10)
    slip40, _, _, _ = _roll(shape, 40)
    assert worst < 1e-14 and gap < 1e-14
    assert np.linalg.norm(slip10) < 5e-6
    assert np.linalg.norm(slip40) < np.linalg.norm(slip10) / 12
    if isinstance(shape, Box):
        slid, _, _, length = _roll(shape, 20, slide=True)
        assert np.linalg.norm(slid) == pytest.approx(length, rel=1e-3)


# ------------------------------------------------------------------ energy
def test_energy_equals_work_in_the_plane() -> None:
    """Ideal rolling constraints do no work: the energy stored equals the work along the
    path (1e-6; planar rolling is exact, measured ~1e-9 with this dense path)."""
    grasp = paper_tipped(5e-3)
    res = max_disturbance(grasp, D_DOWN_LEFT, step=0.02, max_step=0.02)
    assert work_along_path(res, grasp) == pytest.approx(res.energy, rel=1e-6)


@pytest.mark.slow
def test_energy_equals_work_in_3d_to_the_path_discretisation() -> None:
    """Allegro, rolling 12 mm tips, force along −y: the reaction acts at the touching point
    while the slip is integrated step by step, so work = energy to the discretisation
    (measured 1.4e-9 at this step with the second-order drift term, 4e-6 before it; the
    bound is issue 19's 1e-6)."""
    grasp = allegro(3)
    d = np.array([0.0, -1.0, 0.0, 0.0, 0.0, 0.0])
    res = max_disturbance(grasp, d, step=0.02, max_step=0.02)
    assert work_along_path(res, grasp) == pytest.approx(res.energy, rel=1e-6)


# ------------------------------------------------------------------ linear model
def test_linear_rolling_stiffness_is_zero_without_rolling() -> None:
    grasp = paper_tipped(1e-3, rolling=False)
    assert not np.any(rolling_stiffness(grasp))
    dx, _, dphi = rolling_linear_solve(grasp, np.eye(3))
    dx2, dphi2 = saddle_solve(grasp.grasp_map(), grasp.contact_compliance(), np.eye(3))
    np.testing.assert_allclose(dx, dx2, atol=1e-14)
    np.testing.assert_allclose(dphi, dphi2, atol=1e-12)


@pytest.mark.parametrize("compliance", [(0.0, 0.0), (0.0, 2e-3)], ids=["rigid", "normal"])
def test_linear_small_radius_equals_the_point_model(compliance: tuple[float, float]) -> None:
    a = solve_linear(paper_tipped(1e-10, compliance=compliance), D_DOWN_LEFT)
    b = solve_linear(paper_tipped(0.0, compliance=compliance), D_DOWN_LEFT)
    assert a.alpha_max == pytest.approx(b.alpha_max, rel=1e-8)


def test_linear_rolling_stiffness_is_symmetric_and_changes_the_limit() -> None:
    """ΔH is a difference of two Hessians at an equilibrium (symmetric); with 1 cm tips on
    the paper's grasp with its weight (disc 0.09 m) it moves the linear limit from 1.3815
    (contact points fixed on the tips) to 1.3339 N (measured)."""
    grasp = paper_tipped(1e-2)
    dh = rolling_stiffness(grasp)
    np.testing.assert_allclose(dh, dh.T, atol=1e-10)
    rolled = solve_linear(grasp, D_DOWN_LEFT).alpha_max
    fixed = solve_linear(paper_tipped(1e-2, rolling=False), D_DOWN_LEFT).alpha_max
    assert rolled == pytest.approx(1.333888, rel=1e-5)
    assert fixed == pytest.approx(1.381517, rel=1e-5)


# ------------------------------------------------------------------ grasp file
def test_grasp_file_tip_geometry_and_rolling_round_trip() -> None:
    grasp = paper_tipped(1e-3, "surface", rolling=False)
    data = grasp_to_dict(grasp)
    assert data["grasp"]["tip_geometry"] == "surface"
    assert data["grasp"]["rolling"] is False
    again = grasp_from_dict(data)
    np.testing.assert_allclose(again.contact_points(), grasp.contact_points(), atol=1e-12)
    assert all(c.tip_radius == 1e-3 and not c.rolling for c in again.contacts)
    centre = grasp_to_dict(paper_tipped(1e-3))
    assert "tip_geometry" not in centre["grasp"] and "rolling" not in centre["grasp"]


@pytest.mark.parametrize(
    ("key", "value", "match"),
    [("tip_geometry", "middle", "grasp.tip_geometry"), ("rolling", "yes", "grasp.rolling")],
)
def test_grasp_file_bad_values_name_the_field(key: str, value: str, match: str) -> None:
    data = grasp_to_dict(paper_tipped(1e-3))
    data["grasp"][key] = value
    with pytest.raises(InputError, match=match):
        grasp_from_dict(data)


def test_contact_refuses_a_negative_tip_radius() -> None:
    c = paper_tipped(1e-3).contacts[0]
    with pytest.raises(InputError, match="tip_radius"):
        dataclasses.replace(c, tip_radius=-1.0)


def test_coupled_hand_tangent_matches_finite_differences(tmp_path: object) -> None:
    """Mimic joints (tests/test_mimic.py's hand) with 5 mm tips: the anchored scheme (the
    exact planar one needs uncoupled joints) and the coupled joint Hessians."""
    from pathlib import Path

    from test_mimic import A1, B1, SQUEEZE, Q, tip_and_js, write_hand

    r = 5e-3
    hand = Hand.load(
        write_hand(Path(str(tmp_path))),
        fingers=[FingerSpec("f1_tip", tip_radius=r), FingerSpec("f2_tip", tip_radius=r)],
    )
    tip1, _ = tip_and_js(0.1, Q[0], Q[1], A1, B1)
    grasp = Grasp.from_configuration(
        hand,
        Q,
        Disc(float(tip1[0]) - r),
        Pose(np.array([0.0, tip1[1], 0.0]), np.eye(3)),
        ["f1_tip", "f2_tip"],
        gains=2.0,
        squeeze=SQUEEZE,
        mu=0.8,
    )
    model = RollingModel(grasp)
    assert model.coupled and not model.planar_exact
    _check_tangent(model, _off_anchor(model, 4, 1e-2), np.array([0.3, -2.0, 0, 0, 0, 0.05]))
