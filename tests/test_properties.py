"""Property tests (hypothesis) on random planar hands grasping a disc.

A scene is 2-4 fingers of 2-4 revolute joints about +z (random link lengths), written as
URDF text and read by :meth:`pingrasp.model.hand.Hand.from_urdf`. Rather than solving IK, each
finger's joint angles are drawn first (bent: every |q| >= 0.2 rad, so no finger is
stretched) and its base is placed so that its tip lands exactly on a chosen contact
point of the disc, the last link pointing within ±0.6 rad of the inward normal. The
preload is the squeeze (equal normal pushes projected into null(G)) plus a random
internal force from null(G); draws whose preload leaves a friction cone are filtered out
with ``assume``. Gains, μ, the squeeze and (sometimes) a weight are random too.

Properties: Ko is symmetric positive definite and inverts the saddle-point compliance;
α_max, the mode and the energy are invariant under a rigid motion of the whole scene and
under the mirror x -> -x; scaling lengths by s and forces by f scales α_max by f (per
unit of the scaled direction), energies by f·s and Ko by the units; the exact model tends
to the linear one as the gains grow; the energy equals the work along the path; the
spatial analysis of the planar hand held in the plane equals the planar one.

Every test is derandomised (``derandomize=True``): CI runs the same examples each time.
"""

from __future__ import annotations

import hashlib
import math
from collections.abc import Iterator
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, event, given, settings
from hypothesis import strategies as st
from hypothesis.control import currently_in_test_context

from pingrasp.exceptions import InternalForceError
from pingrasp.model.grasp import Grasp
from pingrasp.model.hand import Hand
from pingrasp.model.objects import Disc, Pose
from pingrasp.stability import StabilityResult, max_disturbance, work_along_path

# Tolerances. The equilibrium solver locates α_max to 1e-8 relative (its tol); scenes that
# are the same up to a rigid motion, a mirror or units differ only by round-off in the
# path, so they agree far closer (measured: α ≤ 3e-10, energy ≤ 4e-9 relative); 1e-6
# leaves room for another path of continuation steps.
REL = 1e-6
ABS_ALPHA = 1e-9  # [N] for limits that are 0 (unstable at rest, base load not held)
# Ko from the same formula in other units: round-off only (measured 6e-14).
KO_REL = 1e-9
# Stiff gains: the exact model departs from the linear one by O(1/kp). At 1e5 x the drawn
# gains by at most 1e-2 relative (a limit of 80 N on a 1 N preload departs by 9e-3), and
# at least 10 times less than at 1e3 x (1/kp predicts 100; measured 40-110 where the gap
# is well above the solver's noise).
STIFF_FACTORS = (1e3, 1e5)
STIFF_REL = 1e-2
STIFF_RATIO = 0.1
# Gaps below this are the continuation's location error, not the model's: with gains of
# 1e5-1e7 N·m/rad the located α wanders by up to ~3e-6 relative (ill-conditioned tangent).
STIFF_FLOOR = 1e-5
# Work along a path of >= 40 points (every 0.05 scaled units at most): the spline rule's
# error falls like the 4th power of the spacing (measured ≤ 1.4e-6 relative; a path of 4
# points up to a fold at 0.07 N was off by 2e-3).
WORK_REL = 1e-4
WORK_POINTS = 40
# Largest disturbance searched [N]: some directions push the disc into the contacts and
# the linear model never fails there; every method then stops here (search_limit).
ALPHA_LIMIT = 100.0
# The planar hand in 3D with (x, y, θz) free is the same problem (measured ≤ 1e-12).
SPATIAL_REL = 1e-6

SETTINGS = {
    "derandomize": True,
    "deadline": None,
    "database": None,
    "suppress_health_check": [HealthCheck.too_slow, HealthCheck.filter_too_much],
}


# --------------------------------------------------------------------------- scenes


@dataclass(frozen=True)
class FingerDraw:
    """One finger: base position [m] and yaw [rad] of its first joint, links [m], q [rad]."""

    base: tuple[float, float]
    yaw: float
    lengths: tuple[float, ...]
    q: tuple[float, ...]


@dataclass(frozen=True)
class Scene:
    """A random planar grasp of a disc (see the module docstring).

    ``preload`` is per contact ``(t, n)`` [N]; ``gravity`` (with a 1 kg disc) or None.
    """

    fingers: tuple[FingerDraw, ...]
    centre: tuple[float, float]
    radius: float
    kp: float
    mu: float
    preload: tuple[tuple[float, float], ...]
    gravity: tuple[float, float] | None


def _link_directions(yaw: float, q: tuple[float, ...]) -> np.ndarray:
    """Unit vectors of the links: zero angles point +y, each joint relative, (nj, 2)."""
    phi = yaw + np.cumsum(q)
    return np.column_stack([-np.sin(phi), np.cos(phi)])


def _finger_reaching(
    point: np.ndarray,
    inward: np.ndarray,
    lengths: tuple[float, ...],
    q: tuple[float, ...],
    d: float,
) -> FingerDraw:
    """The finger with joint angles q whose tip is at ``point``, last link at ``d`` rad
    from the inward normal."""
    # the last link's direction angle is φ + π/2; aim it at the normal, turned by d
    yaw = math.atan2(inward[1], inward[0]) + d - math.pi / 2 - sum(q)
    tip = (np.asarray(lengths)[:, None] * _link_directions(yaw, q)).sum(axis=0)
    base = point - tip
    return FingerDraw((float(base[0]), float(base[1])), float(yaw), lengths, q)


@st.composite
def scene_draws(draw: st.DrawFn, weight: bool | None = None) -> tuple[Scene, tuple[float, ...]]:
    """A scene with a squeeze-only preload, and the internal-force coefficients to add."""
    n = draw(st.integers(2, 4))  # no label: hypothesis 6.177 refuses one in a composite
    offset = draw(st.floats(0.0, 2 * math.pi))
    radius = draw(st.floats(0.03, 0.08))
    centre = np.array([draw(st.floats(-0.05, 0.05)), 0.15 + draw(st.floats(-0.05, 0.05))])
    fingers = []
    for k in range(n):
        theta = offset + 2 * math.pi * k / n + draw(st.floats(-0.4, 0.4))
        out = np.array([math.cos(theta), math.sin(theta)])
        joints = draw(st.integers(2, 4))
        lengths = tuple(draw(st.floats(0.03, 0.08)) for _ in range(joints))
        q = tuple(
            draw(st.floats(0.2, 1.0)) * draw(st.sampled_from((-1.0, 1.0))) for _ in range(joints)
        )
        fingers.append(
            _finger_reaching(centre + radius * out, -out, lengths, q, draw(st.floats(-0.6, 0.6)))
        )
    with_weight = draw(st.booleans()) if weight is None else weight
    gravity = None
    if with_weight:
        a, g = draw(st.floats(0.0, 2 * math.pi)), draw(st.floats(0.5, 4.0))
        gravity = (g * math.cos(a), g * math.sin(a))
    squeeze = draw(st.floats(0.5, 5.0))
    extra = tuple(draw(st.floats(-1.0, 1.0)) for _ in range(2 * n - 3))  # dim null(G)
    scene = Scene(
        fingers=tuple(fingers),
        centre=(float(centre[0]), float(centre[1])),
        radius=radius,
        kp=draw(st.floats(1.0, 20.0)),
        mu=draw(st.floats(0.4, 1.5)),
        preload=tuple((0.0, squeeze) for _ in range(n)),
        gravity=gravity,
    )
    return scene, extra


def urdf_text(scene: Scene) -> str:
    """The hand of ``scene`` as URDF: joints ``f{i}_j{j}``, tip links ``f{i}_tip``."""
    lines = ['<?xml version="1.0"?>', '<robot name="random_planar">', '  <link name="palm"/>']
    for i, f in enumerate(scene.fingers):
        parent = "palm"
        for j, _ in enumerate(f.lengths):
            child = f"f{i}_l{j}"
            if j == 0:
                origin = f'xyz="{f.base[0]!r} {f.base[1]!r} 0" rpy="0 0 {f.yaw!r}"'
            else:
                origin = f'xyz="0 {f.lengths[j - 1]!r} 0" rpy="0 0 0"'
            lines += [
                f'  <joint name="f{i}_j{j}" type="revolute">',
                f'    <parent link="{parent}"/><child link="{child}"/>',
                f'    <origin {origin}/><axis xyz="0 0 1"/>',
                # effort 0: no torque limit (URDF convention, docs/model.md "Torque
                # limits"): these properties are about the cones and the stability
                '    <limit lower="-6.2" upper="6.2" effort="0" velocity="1"/>',
                "  </joint>",
                f'  <link name="{child}"/>',
            ]
            parent = child
        lines += [
            f'  <joint name="f{i}_tip_joint" type="fixed">',
            f'    <parent link="{parent}"/><child link="f{i}_tip"/>',
            f'    <origin xyz="0 {f.lengths[-1]!r} 0" rpy="0 0 0"/>',
            "  </joint>",
            f'  <link name="f{i}_tip"/>',
        ]
    lines.append("</robot>")
    return "\n".join(lines) + "\n"


def tip_names(scene: Scene) -> list[str]:
    return [f"f{i}_tip" for i in range(len(scene.fingers))]


def build(scene: Scene, folder: Path, **overrides: object) -> Grasp:
    """The grasp of ``scene`` (its URDF written into ``folder``)."""
    text = urdf_text(scene)
    path = folder / f"{hashlib.sha1(text.encode()).hexdigest()[:16]}.urdf"
    if not path.exists():
        path.write_text(text, encoding="utf-8")
    hand = Hand.from_urdf(path, fingers=tip_names(scene))
    kwargs: dict[str, object] = {"gains": scene.kp, "mu": scene.mu, "preload": scene.preload}
    if scene.gravity is not None:
        kwargs.update(mass=1.0, gravity=[scene.gravity[0], scene.gravity[1], 0.0])
    kwargs.update(overrides)
    return Grasp.from_configuration(
        hand,
        np.concatenate([f.q for f in scene.fingers]),
        Disc(scene.radius),
        Pose(np.array([*scene.centre, 0.0]), np.eye(3)),
        tip_names(scene),
        **kwargs,  # type: ignore[arg-type]
    )


def prepared(draw: tuple[Scene, tuple[float, ...]], folder: Path) -> tuple[Scene, Grasp]:
    """The scene with its final preload (squeeze + a random internal force), and its grasp.

    Draws whose preload leaves a cone (or whose contacts admit no squeeze) are rejected.
    """
    scene, extra = draw
    squeeze = scene.preload[0][1]
    try:
        draft = build(scene, folder, preload=None, squeeze=squeeze)
    except InternalForceError:
        assume(False)
    basis = draft.internal_force_basis()
    assert basis.shape[1] == len(extra)  # 2n - 3 internal forces for n contacts in 2D
    phi = draft.preload_vector() + 0.3 * squeeze * (basis @ np.asarray(extra))
    final = replace(scene, preload=tuple((float(t), float(n)) for t, n in phi.reshape(-1, 2)))
    try:
        grasp = build(final, folder)
    except InternalForceError:
        assume(False)
    if currently_in_test_context():  # (also used by tests/test_edge_cases.py)
        joints = sorted({len(f.q) for f in scene.fingers})
        event(f"{len(scene.fingers)} fingers, {joints} joints, weight {scene.gravity is not None}")
    return final, grasp


def rotation(beta: float) -> np.ndarray:
    return np.array([[math.cos(beta), -math.sin(beta)], [math.sin(beta), math.cos(beta)]])


def moved(scene: Scene, beta: float, shift: tuple[float, float]) -> Scene:
    """The whole scene rotated by ``beta`` about the world z axis, then shifted [m]."""
    r, t = rotation(beta), np.asarray(shift)
    fingers = tuple(
        replace(f, base=tuple(map(float, r @ f.base + t)), yaw=f.yaw + beta) for f in scene.fingers
    )
    gravity = None if scene.gravity is None else tuple(map(float, r @ scene.gravity))
    return replace(
        scene,
        fingers=fingers,
        centre=tuple(map(float, r @ scene.centre + t)),
        gravity=gravity,  # type: ignore[arg-type]
    )


def mirrored(scene: Scene) -> Scene:
    """The scene mirrored about x = 0: bases and yaws reflected, joint angles negated.

    Tangential preloads change sign: the contact tangent is t = Rz(+90°) n, and a mirror
    reverses that turn.
    """
    fingers = tuple(
        replace(f, base=(-f.base[0], f.base[1]), yaw=-f.yaw, q=tuple(-a for a in f.q))
        for f in scene.fingers
    )
    gravity = None if scene.gravity is None else (-scene.gravity[0], scene.gravity[1])
    return replace(
        scene,
        fingers=fingers,
        centre=(-scene.centre[0], scene.centre[1]),
        preload=tuple((-t, n) for t, n in scene.preload),
        gravity=gravity,
    )


def scaled(scene: Scene, s: float, f: float) -> Scene:
    """Lengths x s, forces x f: gains (torque per radian = force x length) x f·s."""
    fingers = tuple(
        replace(fi, base=(s * fi.base[0], s * fi.base[1]), lengths=tuple(s * x for x in fi.lengths))
        for fi in scene.fingers
    )
    gravity = None if scene.gravity is None else (f * scene.gravity[0], f * scene.gravity[1])
    return replace(
        scene,
        fingers=fingers,
        centre=(s * scene.centre[0], s * scene.centre[1]),
        radius=s * scene.radius,
        kp=scene.kp * f * s,
        preload=tuple((f * t, f * n) for t, n in scene.preload),
        gravity=gravity,
    )


directions = st.builds(
    lambda a, m: np.array([math.cos(a), math.sin(a), m]) / math.hypot(1.0, m),
    st.floats(0.0, 2 * math.pi),
    st.floats(-0.05, 0.05),  # a moment [N·m per N], about the size of force x radius
)


@pytest.fixture(scope="module")
def folder(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Path]:
    yield tmp_path_factory.mktemp("random_hands")


def solve(grasp: Grasp, d: object, method: str, **options: float) -> StabilityResult:
    """``max_disturbance`` searching up to ``ALPHA_LIMIT`` unless told otherwise."""
    options.setdefault("alpha_limit", ALPHA_LIMIT)
    return max_disturbance(grasp, d, method, **options)  # type: ignore[arg-type]


def same_result(a: StabilityResult, b: StabilityResult, rel: float = REL) -> None:
    event(f"{a.method}: {a.mode}")
    assert b.mode == a.mode
    assert b.alpha_max == pytest.approx(a.alpha_max, rel=rel, abs=ABS_ALPHA)
    assert b.energy == pytest.approx(a.energy, rel=rel, abs=1e-12)


# --------------------------------------------------------------------------- properties


@pytest.mark.slow
@settings(max_examples=100, **SETTINGS)
@given(draw=scene_draws())
def test_object_stiffness_is_symmetric_positive_definite(
    folder: Path, draw: tuple[Scene, tuple[float, ...]]
) -> None:
    _, grasp = prepared(draw, folder)
    g, kc = grasp.grasp_map(), grasp.contact_stiffness()
    raw = g @ kc @ g.T  # before object_stiffness() symmetrises it
    scale = float(np.max(np.abs(raw)))
    np.testing.assert_allclose(raw, raw.T, rtol=0, atol=1e-12 * scale)
    np.testing.assert_allclose(kc, kc.T, rtol=0, atol=1e-12 * float(np.max(np.abs(kc))))
    ko = grasp.object_stiffness()
    assert float(np.min(np.linalg.eigvalsh(ko))) > 0  # every motion resisted, Kc > 0
    # Ko⁻¹ is the compliance of the saddle-point system (no inverse of C): cond(Ko) is at
    # most ~1e6 here, so the two agree to 1e-8 relative
    co = grasp.object_compliance()
    np.testing.assert_allclose(np.linalg.inv(ko), co, rtol=0, atol=1e-8 * np.max(np.abs(co)))


@pytest.mark.slow
@settings(max_examples=60, **SETTINGS)
@given(
    draw=scene_draws(),
    d=directions,
    beta=st.floats(-math.pi, math.pi),
    shift=st.tuples(st.floats(-0.5, 0.5), st.floats(-0.5, 0.5)),
)
def test_rigid_motion_of_the_scene(
    folder: Path,
    draw: tuple[Scene, tuple[float, ...]],
    d: np.ndarray,
    beta: float,
    shift: tuple[float, float],
) -> None:
    scene, grasp = prepared(draw, folder)
    other = build(moved(scene, beta, shift), folder)
    d2 = np.array([*(rotation(beta) @ d[:2]), d[2]])  # the moment is about the disc centre
    for method in ("equilibrium", "linear"):
        a, b = solve(grasp, d, method), solve(other, d2, method)
        same_result(a, b)
        assert b.limiting_contact == a.limiting_contact


@pytest.mark.slow
@settings(max_examples=60, **SETTINGS)
@given(draw=scene_draws(), d=directions)
def test_mirror_about_x_0(
    folder: Path, draw: tuple[Scene, tuple[float, ...]], d: np.ndarray
) -> None:
    scene, grasp = prepared(draw, folder)
    other = build(mirrored(scene), folder)
    d2 = np.array([-d[0], d[1], -d[2]])  # (Fx, Fy, Mz) -> (−Fx, Fy, −Mz)
    for method in ("equilibrium", "linear"):
        a, b = solve(grasp, d, method), solve(other, d2, method)
        same_result(a, b)
        assert b.limiting_contact == a.limiting_contact
        # the displacement mirrors too: (x, y, θz) -> (−x, y, −θz)
        np.testing.assert_allclose(
            b.displacement,
            a.displacement * [-1, 1, -1],
            rtol=0,
            atol=1e-6 * (1e-3 + np.max(np.abs(a.displacement))),
        )


@pytest.mark.slow
@settings(max_examples=60, **SETTINGS)
@given(
    draw=scene_draws(),
    d=directions,
    s=st.floats(0.1, 10.0),
    f=st.floats(0.1, 10.0),
)
def test_scaling_lengths_and_forces(
    folder: Path, draw: tuple[Scene, tuple[float, ...]], d: np.ndarray, s: float, f: float
) -> None:
    """Lengths x s, forces x f, gains x f·s. A wrench (Fx, Fy, Mz) becomes
    (f Fx, f Fy, f s Mz): the same disturbance is α' d' with d' = U d / |U d|,
    U = diag(f, f, f s), and α' = α |U d|. Energies scale by f·s, displacements by
    (s, s, 1), and Ko by U K diag(1/s, 1/s, 1)."""
    scene, grasp = prepared(draw, folder)
    other = build(scaled(scene, s, f), folder)
    u = np.array([f, f, f * s])
    d2 = u * d / np.linalg.norm(u * d)
    gain = float(np.linalg.norm(u * d))
    for method in ("equilibrium", "linear"):
        a = solve(grasp, d, method)
        b = solve(other, d2, method, alpha_limit=ALPHA_LIMIT * gain)
        assert b.mode == a.mode
        assert b.alpha_max == pytest.approx(a.alpha_max * gain, rel=REL, abs=ABS_ALPHA)
        assert b.energy == pytest.approx(a.energy * f * s, rel=REL, abs=1e-12)
        np.testing.assert_allclose(
            b.displacement,
            a.displacement * [s, s, 1.0],
            rtol=0,
            atol=REL * s * (1e-3 + np.max(np.abs(a.displacement))),
        )
    ko, ko2 = grasp.object_stiffness(), other.object_stiffness()
    expected = np.diag(u) @ ko @ np.diag([1 / s, 1 / s, 1.0])
    np.testing.assert_allclose(ko2, expected, rtol=0, atol=KO_REL * np.max(np.abs(expected)))


@pytest.mark.slow
@settings(max_examples=30, **SETTINGS)
@given(draw=scene_draws(weight=False), d=directions)
def test_equilibrium_tends_to_linear_for_stiff_gains(
    folder: Path, draw: tuple[Scene, tuple[float, ...]], d: np.ndarray
) -> None:
    """The gap between the exact and the linear α_max falls like 1/kp: from 1e3 to 1e5
    times the drawn gains it shrinks about 100-fold. With rigid tips the linear α_max does
    not depend on a common factor on the gains (Kc scales, the force distribution not)."""
    scene, grasp = prepared(draw, folder)
    linear = solve(grasp, d, "linear")
    assume(linear.alpha_max < 0.5 * ALPHA_LIMIT)  # a limit inside the search
    gaps = []
    for factor in STIFF_FACTORS:
        stiff = build(scene, folder, gains=scene.kp * factor)
        exact, lin = solve(stiff, d, "equilibrium"), solve(stiff, d, "linear")
        assert lin.alpha_max == pytest.approx(linear.alpha_max, rel=1e-9)
        assert {exact.mode, lin.mode} <= {"slip", "separation"}  # they tie when φ_t stays 0
        gaps.append(abs(exact.alpha_max - lin.alpha_max) / lin.alpha_max)
    assert gaps[1] <= STIFF_REL
    assert gaps[1] <= max(STIFF_RATIO * gaps[0], STIFF_FLOOR)


@pytest.mark.slow
@settings(max_examples=30, **SETTINGS)
@given(draw=scene_draws(), d=directions)
def test_energy_equals_the_work_along_the_path(
    folder: Path, draw: tuple[Scene, tuple[float, ...]], d: np.ndarray
) -> None:
    _, grasp = prepared(draw, folder)
    first = solve(grasp, d, "equilibrium")
    assume(first.alpha_max > 0)
    _check_work_along_a_fine_path(grasp, d, first.alpha_max)


def _check_work_along_a_fine_path(grasp: Grasp, d: np.ndarray, alpha_max: float) -> None:
    """The energy of a path of >= WORK_POINTS points equals the work along it."""
    # a path of >= 40 points: the arclength step is about Δα / force scale (the largest
    # preload or base load component, at least 1 N)
    scale = max(
        float(np.max(np.abs(grasp.preload_vector()))), float(np.linalg.norm(grasp.base_load)), 1.0
    )
    step = min(0.05, alpha_max / (WORK_POINTS * scale))
    # the same step bound holds while the grasp settles under its base load: a small
    # α_max under a large weight needs ~|W0| / (step · scale) steps there (a drawn grasp
    # with α_max = 5.3e-3 N under 3.27 N needed ~25 000), so the budget covers both phases
    phases = (float(np.linalg.norm(grasp.base_load)) + alpha_max) / (step * scale)
    budget = 20000 + 2 * math.ceil(phases)
    res = solve(grasp, d, "equilibrium", step=step, max_step=step, max_steps=budget)
    assert res.path_alpha.size >= WORK_POINTS // 2
    assert work_along_path(res, grasp) == pytest.approx(res.energy, rel=WORK_REL, abs=1e-12)


@pytest.mark.slow
def test_energy_equals_the_work_for_a_small_limit_under_a_large_weight(tmp_path: Path) -> None:
    """A drawn scene (hypothesis 6.155, derandomised) whose α_max (5.3e-3 N) is small
    beside its base load (3.27 N): the fine path's settling needs ~25 000 steps."""
    fingers = (
        FingerDraw(
            (-0.12385655260894522, 0.011333973187474922),
            -0.6158573639000362,
            (0.0546875, 0.03942301337838476, 0.0546875),
            (-0.956902524473654, 0.5898812622314857, 0.681307006120121),
        ),
        FingerDraw(
            (0.15617592213409418, 0.30609844574431755),
            -3.7491382383795986,
            (0.07045310713395242, 0.050371362514733536, 0.035632532817305995),
            (-0.21395271603188526, -0.24727524915011936, 0.44437166738469347),
        ),
    )
    scene = Scene(
        fingers,
        (0.0, 0.15),
        0.0677460616729516,
        8.0,
        1.09375,
        ((0.0, 3.28125), (0.0, 3.28125)),
        (-2.5736095044756016, -2.010184259986594),
    )
    _, grasp = prepared((scene, (0.0,)), tmp_path)
    d = np.array([-0.9899925, 0.14112001, 0.0])
    first = solve(grasp, d, "equilibrium")
    assert first.mode == "slip" and first.alpha_max == pytest.approx(5.2852e-3, rel=1e-4)
    _check_work_along_a_fine_path(grasp, d, first.alpha_max)


@pytest.mark.slow
@settings(max_examples=40, **SETTINGS)
@given(draw=scene_draws(), d=directions)
def test_spatial_run_of_the_planar_hand_equals_the_planar_run(
    folder: Path, draw: tuple[Scene, tuple[float, ...]], d: np.ndarray
) -> None:
    scene, planar = prepared(draw, folder)
    preload3 = [(t, 0.0, n) for t, n in scene.preload]  # (t1, t2, n), t2 = out of the plane
    spatial = build(scene, folder, planar=False, object_dofs=(0, 1, 5), preload=preload3)
    assert spatial.space.n_object == 3 and spatial.space.n_components == 3
    d6 = [d[0], d[1], 0.0, 0.0, 0.0, d[2]]
    for method in ("equilibrium", "linear"):
        a, b = solve(planar, d, method), solve(spatial, d6, method)
        same_result(a, b, rel=SPATIAL_REL)
        assert b.limiting_contact == a.limiting_contact
        np.testing.assert_allclose(b.displacement, a.displacement, rtol=0, atol=1e-9)
