"""Tests of pingrasp.model.contact: contact frames, grasp maps, friction cones, internal forces."""

from __future__ import annotations

import numpy as np
import pytest
from canonical import paper
from scipy.spatial.transform import Rotation

from pingrasp.exceptions import InputError
from pingrasp.model import contact as ct
from pingrasp.model.contact import Space
from pingrasp.model.spatial import skew

RZ90 = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
# Round-off bound for sums of a few products of O(1) numbers (forces ≲ 10 N, arms ≲ 1 m).
EXACT = 1e-12


def random_contacts(
    rng: np.random.Generator, n: int, planar: bool = False
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Random contact points (n, 3), frames from random normals (n, 3, 3), origin (3,)."""
    points = rng.uniform(-0.3, 0.3, (n, 3))
    normals = rng.normal(size=(n, 3))
    origin = rng.uniform(-0.2, 0.2, 3)
    if planar:
        points[:, 2] = 0.0
        normals[:, 2] = 0.0
        origin[2] = 0.0
    frames = np.array([ct.contact_frame(v) for v in normals])
    return points, frames, origin


def wrench_by_definition(
    points: np.ndarray, frames: np.ndarray, origin: np.ndarray, phi: np.ndarray
) -> np.ndarray:
    """Net (force, moment about origin) of forces R_k φ_k applied at the points, shape (6,)."""
    f = np.zeros(3)
    m = np.zeros(3)
    for p, r, ph in zip(points, frames, phi, strict=True):
        force = r @ ph
        f += force
        m += np.cross(p - origin, force)
    return np.concatenate([f, m])


# -------------------------------------------------------------------------------- skew
def test_skew_is_the_cross_product() -> None:
    rng = np.random.default_rng(0)
    for _ in range(5):
        a, b = rng.normal(size=(2, 3))
        np.testing.assert_allclose(skew(a) @ b, np.cross(a, b), atol=EXACT)
        np.testing.assert_array_equal(skew(a), -skew(a).T)


# ----------------------------------------------------------------------- contact frames
def test_contact_frame_is_right_handed_with_normal_last() -> None:
    rng = np.random.default_rng(1)
    for v in rng.normal(size=(200, 3)) * rng.uniform(0.01, 100.0, (200, 1)):
        r = ct.contact_frame(v)
        assert r.shape == (3, 3)
        # 1e-12: normalisations and cross products of unit vectors, a few ulps
        np.testing.assert_allclose(r.T @ r, np.eye(3), atol=EXACT)
        assert np.linalg.det(r) == pytest.approx(1.0, abs=EXACT)
        np.testing.assert_allclose(r[:, 2], v / np.linalg.norm(v), atol=EXACT)
        # t1 is horizontal (normalize(ez × n)) for a non-vertical normal
        assert abs(r[2, 0]) < EXACT
        # the scale of the normal does not matter
        np.testing.assert_allclose(ct.contact_frame(3.7 * v), r, atol=EXACT)


def test_contact_frame_planar_normal() -> None:
    """In-plane normal: t1 = Rz(+90°) n and t2 = +z (docs/model.md's planar (t, n))."""
    for a in np.linspace(-np.pi, np.pi, 37):
        n = np.array([np.cos(a), np.sin(a), 0.0])
        r = ct.contact_frame(n)
        np.testing.assert_allclose(r[:, 0], RZ90 @ n, atol=EXACT)
        np.testing.assert_allclose(r[:, 1], [0.0, 0.0, 1.0], atol=EXACT)
        np.testing.assert_allclose(r[:, 2], n, atol=EXACT)


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_contact_frame_vertical_normal(sign: float) -> None:
    """Along ±z: ez × n vanishes, t1 = normalize(ey × n), still right-handed."""
    n = np.array([0.0, 0.0, sign])
    r = ct.contact_frame(n)
    np.testing.assert_allclose(r.T @ r, np.eye(3), atol=EXACT)
    assert np.linalg.det(r) == pytest.approx(1.0, abs=EXACT)
    np.testing.assert_allclose(r[:, 2], n, atol=0)
    np.testing.assert_allclose(r[:, 0], [sign, 0.0, 0.0], atol=EXACT)  # ey × (±ez) = ±ex
    np.testing.assert_allclose(r[:, 1], [0.0, 1.0, 0.0], atol=EXACT)
    # a normal a hair away from vertical still gives a valid frame
    r2 = ct.contact_frame([1e-12, 0.0, sign])
    np.testing.assert_allclose(r2.T @ r2, np.eye(3), atol=EXACT)


@pytest.mark.parametrize("bad", [[0.0, 0.0, 0.0], [np.nan, 0.0, 1.0], [np.inf, 0.0, 0.0]])
def test_contact_frame_rejects_bad_normals(bad: list[float]) -> None:
    with pytest.raises(InputError, match="normal") as info:
        ct.contact_frame(bad)
    assert info.value.field == "normal"


# --------------------------------------------------------------------------- grasp map
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_spatial_grasp_map_is_the_net_wrench(seed: int) -> None:
    rng = np.random.default_rng(seed)
    n = 4
    points, frames, origin = random_contacts(rng, n)
    # also arbitrary rotations as frames: G must not assume contact_frame's choice of t1
    if seed == 2:
        frames = Rotation.random(n, random_state=seed).as_matrix()
    g = ct.grasp_map(points, frames, origin, Space.spatial())
    assert g.shape == (6, 3 * n)
    for _ in range(5):
        phi = rng.normal(scale=5.0, size=(n, 3))
        np.testing.assert_allclose(
            g @ phi.ravel(), wrench_by_definition(points, frames, origin, phi), atol=EXACT
        )
    # blocks: G_k = [R_k ; [r_k]x R_k]
    blocks = ct.grasp_map_blocks(points, frames, origin)
    for k in range(n):
        np.testing.assert_allclose(blocks[k][:3], frames[k], atol=0)
        np.testing.assert_allclose(blocks[k][3:], skew(points[k] - origin) @ frames[k], atol=EXACT)


def test_held_object_dofs_select_rows() -> None:
    rng = np.random.default_rng(3)
    points, frames, origin = random_contacts(rng, 3)
    full = ct.grasp_map(points, frames, origin, Space.spatial())
    sub = ct.grasp_map(points, frames, origin, Space.spatial((5, 0, 2)))
    np.testing.assert_array_equal(sub, full[[0, 2, 5]])


def test_planar_grasp_map_is_restriction_of_spatial() -> None:
    rng = np.random.default_rng(4)
    n = 3
    points, frames, origin = random_contacts(rng, n, planar=True)
    gp = ct.grasp_map(points, frames, origin, Space.planar())
    gs = ct.grasp_map(points, frames, origin, Space.spatial())
    assert gp.shape == (3, 2 * n)
    cols = [3 * k + c for k in range(n) for c in (0, 2)]  # (t, n) of each contact
    np.testing.assert_array_equal(gp, gs[[0, 1, 5]][:, cols])
    # in-plane forces at in-plane points make no out-of-plane wrench: the restriction is exact
    np.testing.assert_allclose(gs[[2, 3, 4]][:, cols], 0.0, atol=EXACT)
    # docs/model.md's planar formula: G_k = [R_k ; r⊥ᵀ R_k], R_k = [t n] (2x2), r⊥ = (-r_y, r_x)
    for k in range(n):
        r2 = frames[k][:2][:, [0, 2]]
        arm = points[k, :2] - origin[:2]
        perp = np.array([-arm[1], arm[0]])
        ref = np.vstack([r2, perp @ r2])
        np.testing.assert_allclose(gp[:, 2 * k : 2 * k + 2], ref, atol=EXACT)
        # and t = Rz(+90°) n
        np.testing.assert_allclose(r2[:, 0], [-r2[1, 1], r2[0, 1]], atol=EXACT)


def test_paper_grasp_map_and_internal_force() -> None:
    """Contacts at (±0.1, 0) from the centre, inward normals ∓x, t = Rz(90°) n."""
    g = paper(weight=False)
    gm = g.grasp_map()
    ref = np.array(
        [
            [0.0, -1.0, 0.0, 1.0],
            [-1.0, 0.0, 1.0, 0.0],
            [-0.1, 0.0, -0.1, 0.0],
        ]
    )
    # 1e-12: contact points from forward kinematics, exact to a few ulps
    np.testing.assert_allclose(gm, ref, atol=EXACT)
    phi0 = np.array([0.0, 5.0, 0.0, 5.0])
    np.testing.assert_allclose(g.preload_vector(), phi0, atol=0)
    np.testing.assert_allclose(gm @ phi0, 0.0, atol=EXACT)
    # a non-internal force is seen as such
    assert np.linalg.norm(gm @ np.array([0.0, 5.0, 0.0, 4.0])) == pytest.approx(1.0, abs=EXACT)


# ----------------------------------------------------------------------- internal forces
@pytest.mark.parametrize(
    ("n", "planar", "k"), [(2, True, 1), (3, True, 3), (3, False, 3), (4, False, 6)]
)
def test_internal_force_basis(n: int, planar: bool, k: int) -> None:
    rng = np.random.default_rng(10 + n)
    points, frames, origin = random_contacts(rng, n, planar=planar)
    space = Space.planar() if planar else Space.spatial()
    g = ct.grasp_map(points, frames, origin, space)
    basis = ct.internal_force_basis(g)
    # generic contacts: G has full row rank, so null(G) has n m - rows columns
    assert basis.shape == (g.shape[1], k)
    # 1e-12: SVD-based basis of O(1) matrices
    np.testing.assert_allclose(basis.T @ basis, np.eye(k), atol=EXACT)
    np.testing.assert_allclose(g @ basis, 0.0, atol=EXACT)
    # every internal force is a combination of the basis: project a random one
    phi = basis @ rng.normal(size=k)
    np.testing.assert_allclose(basis @ (basis.T @ phi), phi, atol=EXACT)


def test_paper_internal_force_basis_is_the_chord_squeeze() -> None:
    basis = paper().internal_force_basis()
    assert basis.shape == (4, 1)
    b = basis[:, 0] * np.sign(basis[1, 0])
    np.testing.assert_allclose(b, np.array([0.0, 1.0, 0.0, 1.0]) / np.sqrt(2.0), atol=EXACT)


def test_internal_force_residual() -> None:
    rng = np.random.default_rng(20)
    points, frames, origin = random_contacts(rng, 3)
    g = ct.grasp_map(points, frames, origin, Space.spatial())
    basis = ct.internal_force_basis(g)
    length = float(np.max(np.linalg.norm(points - origin, axis=1)))
    internal = basis @ rng.normal(size=basis.shape[1]) * 4.0
    # 1e-14: ‖G φ‖ / ‖φ‖ of an internal force is round-off
    assert ct.internal_force_residual(g, internal, length) < 1e-14
    phi = rng.normal(size=9)
    expected = np.linalg.norm(g @ phi) / (np.linalg.norm(phi) * (1.0 + length))
    assert ct.internal_force_residual(g, phi, length) == pytest.approx(expected, rel=1e-14)
    assert expected > 0.05  # a random force is far from internal
    # homogeneous of degree 0 in φ; accepts (n, 3) as well as stacked
    assert ct.internal_force_residual(g, 7.0 * phi.reshape(3, 3), length) == pytest.approx(
        expected, rel=1e-12
    )
    # the length only rescales it
    assert ct.internal_force_residual(g, phi, 0.0) == pytest.approx(
        expected * (1.0 + length), rel=1e-14
    )
    # zero force: zero residual, not NaN
    assert ct.internal_force_residual(g, np.zeros(9), length) == 0.0


# ----------------------------------------------------------------------- friction cones
def test_friction_margin_exact_values() -> None:
    phi = np.array([[3.0, 4.0, 10.0], [0.0, 0.0, 2.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])
    m = ct.friction_margin(phi, 0.5)
    np.testing.assert_allclose(m, [0.0, 1.0, -1.0, -0.5], atol=EXACT)
    # per-contact μ
    m2 = ct.friction_margin(phi, [1.0, 2.0, 3.0, 4.0])
    np.testing.assert_allclose(m2, [5.0, 4.0, -1.0, -4.0], atol=EXACT)
    assert ct.friction_margin(phi[0], 0.5).shape == (1,)


def test_pyramid_is_inscribed_in_the_cone() -> None:
    rng = np.random.default_rng(30)
    phi = rng.normal(size=(500, 3)) * [3.0, 3.0, 1.0] + [0.0, 0.0, 2.0]
    mu = rng.uniform(0.2, 1.5, 500)
    exact = ct.friction_margin(phi, mu)
    inside = exact >= 0
    assert 50 < np.count_nonzero(inside) < 450  # both cases are well represented
    for facets in (3, 4, 8):
        pyr = ct.friction_margin(phi, mu, "pyramid", facets=facets)
        assert pyr.shape == (500,)
        # inside the pyramid => inside the cone (the sets are nested, everywhere)
        assert np.all(exact[pyr >= 0] >= 0)
        # inside the cone, the pyramid margin (distance of φt to the nearest face) is the
        # smaller one. Outside the cone neither number is a distance and they are not
        # ordered (at a vertex direction the face margin is cos(π/m) times the exact one).
        assert np.all(pyr[inside] <= exact[inside] + EXACT)
        assert np.any(pyr[inside] < exact[inside] - 0.1)  # strictly smaller somewhere
        assert np.any((pyr < 0) & inside)  # the pyramid rejects some forces the cone holds
    # vertices of the inscribed pyramid lie on the cone: margin 0 for both
    mu0, fn = 0.7, 3.0
    for facets in (3, 4, 6):
        for j in range(facets):
            a = 2.0 * np.pi * j / facets
            v = [mu0 * fn * np.cos(a), mu0 * fn * np.sin(a), fn]
            assert ct.friction_margin(v, mu0, "pyramid", facets)[0] == pytest.approx(0.0, abs=EXACT)
            assert ct.friction_margin(v, mu0)[0] == pytest.approx(0.0, abs=EXACT)
    # mid-face of the square pyramid: on the pyramid, strictly inside the cone
    c = np.cos(np.pi / 4)
    v = [mu0 * fn * c * c, mu0 * fn * c * c, fn]
    assert ct.friction_margin(v, mu0, "pyramid", 4)[0] == pytest.approx(0.0, abs=EXACT)
    assert ct.friction_margin(v, mu0)[0] == pytest.approx(mu0 * fn * (1.0 - c), abs=EXACT)
    # many facets approach the exact cone: gap <= μ φn (1 - cos(π/m)) + ‖φt‖ (1 - cos(π/m))
    many = ct.friction_margin(phi, mu, "pyramid", facets=2048)
    bound = (1.0 - np.cos(np.pi / 2048)) * (
        mu * np.abs(phi[:, 2]) + np.linalg.norm(phi[:, :2], axis=1)
    )
    assert np.all(np.abs(exact - many) <= bound + EXACT)


def test_friction_margin_planar_equality() -> None:
    rng = np.random.default_rng(31)
    phi = rng.normal(size=(100, 2)) + np.array([0.0, 1.0])
    mu = 0.6
    exact = ct.friction_margin(phi, mu)
    np.testing.assert_allclose(exact, mu * phi[:, 1] - np.abs(phi[:, 0]), atol=EXACT)
    np.testing.assert_array_equal(ct.friction_margin(phi, mu, "pyramid"), exact)


def test_friction_margin_sign() -> None:
    """Outside (slipping or pulling) is negative; a non-negative margin implies φn >= 0."""
    rng = np.random.default_rng(32)
    phi = rng.normal(size=(1000, 3)) * 3.0
    mu = 0.8
    for cone in ("exact", "pyramid"):
        m = ct.friction_margin(phi, mu, cone)
        assert np.all(phi[m >= 0, 2] >= 0)
        outside = np.linalg.norm(phi[:, :2], axis=1) > mu * phi[:, 2]
        assert np.all(m[outside] < 0)
    # pulling with no tangential force: negative, both models, planar and spatial
    assert ct.friction_margin([0.0, -1.0], mu)[0] == pytest.approx(-0.8)
    assert ct.friction_margin([0.0, 0.0, -1.0], mu, "pyramid")[0] < 0


def test_friction_margin_rejects_bad_options() -> None:
    with pytest.raises(InputError) as info:
        ct.friction_margin([[0.0, 0.0, 1.0]], 1.0, "cone")  # type: ignore[arg-type]
    assert info.value.field == "cone"
    # the planar path validates the cone name too
    with pytest.raises(InputError) as info:
        ct.friction_margin([[0.0, 1.0]], 1.0, "cone")  # type: ignore[arg-type]
    assert info.value.field == "cone"
    with pytest.raises(InputError) as info:
        ct.friction_margin([[0.0, 0.0, 1.0]], 1.0, "pyramid", facets=2)
    assert info.value.field == "facets"
    with pytest.raises(InputError) as info:
        ct.friction_margin([[0.0, 0.0, 0.0, 1.0]], 1.0)
    assert info.value.field == "phi"


# ------------------------------------------------------------------------------- spaces
def test_space_planar_and_spatial() -> None:
    p = Space.planar()
    assert p.is_planar and p.n_object == 3 and p.n_components == 2
    assert p.dof_names == ("x", "y", "rz")
    np.testing.assert_array_equal(p.object_basis, np.eye(6)[:, [0, 1, 5]])
    np.testing.assert_array_equal(p.component_basis, np.eye(3)[:, [0, 2]])
    np.testing.assert_array_equal(p.embed_wrench([1.0, 2.0, 3.0]), [1.0, 2.0, 0, 0, 0, 3.0])
    np.testing.assert_array_equal(p.embed_wrench(np.arange(6.0)), np.arange(6.0))
    with pytest.raises(InputError, match="wrench"):
        p.embed_wrench([1.0, 2.0])
    s = Space.spatial((4, 0, 0))
    assert s.object_dofs == (0, 4) and not s.is_planar and s.n_components == 3
    for bad in [(), (6,), (-1, 2)]:
        with pytest.raises(InputError) as info:
            Space.spatial(bad)
        assert info.value.field == "object_dofs"


def test_describe_twist() -> None:
    origin = np.array([0.0, 0.2732, 0.0])
    # rotation about z through the point (0.1, 0.2732): v_origin = ω × (origin - point)
    point = np.array([0.1, 0.2732, 0.0])
    w = np.array([0.0, 0.0, 2.0])
    text = ct.describe_twist(np.concatenate([np.cross(w, origin - point), w]), origin)
    assert text.startswith("rotation about axis [0.0, 0.0, 1.0] through point [0.1, 0.2732, 0.0]")
    assert "pitch" not in text
    assert (
        ct.describe_twist([0.0, 3.0, 0.0, 0, 0, 0], origin) == "translation along [0.0, 1.0, 0.0]"
    )
    screw = ct.describe_twist([0.0, 0.0, 0.5, 0.0, 0.0, 1.0], np.zeros(3))
    assert "pitch 0.5 m/rad" in screw
