"""Sensitivities of α_max (issue 18 item 1) against central differences of the solver.

Every gradient of :func:`pingrasp.design.sensitivity.sensitivity` (implicit
differentiation at the limit, no differences of α_max) is compared with a Richardson-
extrapolated central difference of the equilibrium solver's α_max,
``D = (4 D(h/2) − D(h)) / 3`` with ``D(h) = (α(p + h) − α(p − h)) / 2h``, relative step
``h = 2e-5`` of ``max(|p|, 1)`` (compliance: an absolute 1e-6 m/N, one-sided at 0). The
solver runs with ``tol = 1e-12`` and ``newton_tol = 1e-10``, so α is exact to ~1e-12 and
the difference's round-off is ~1e-12/2e-5 = 5e-8 relative; its truncation error is
O(h⁴) after the extrapolation (measured: plain central differences converge like h² to
the implicit value, 5e-6 at h = 1e-4, 5e-8 at 1e-5, on the paper's slip with weight).
Agreement required: relative 1e-5 (the issue's), with an absolute floor of 1e-7 N per
unit for derivatives that vanish (μ at a fold).
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest
from canonical import FINGER1, FINGER2, INDEX, THUMB, allegro, paper

from pingrasp.design.grasp_parameters import GraspParameters
from pingrasp.design.sensitivity import (
    partial_derivatives,
    sensitivities,
    sensitivity,
)
from pingrasp.exceptions import InputError, UnknownNameError
from pingrasp.model.grasp import Grasp
from pingrasp.model.hand import Hand
from pingrasp.stability.sensitivity import limit_point
from pingrasp.stability.solver import direction_6d, make_solver

#: Tight solver tolerances for the reference differences (see the module docstring).
TIGHT = {"tol": 1e-12, "newton_tol": 1e-10}
#: Relative step of the reference differences.
REL_STEP = 2e-5
#: Absolute step of compliance differences [m/N] (compliances are ~1e-4 m/N and below).
COMPLIANCE_STEP = 1e-6
#: The issue's relative agreement, and the absolute floor for vanishing derivatives.
RTOL = 1e-5
ATOL = 1e-7

S2 = 1.0 / math.sqrt(2.0)


def _alpha(gp: GraspParameters, values: np.ndarray, d: np.ndarray) -> float:
    return make_solver(gp.apply(values), **TIGHT).solve(d).alpha_max


def reference_gradient(grasp: Grasp, d: np.ndarray, names: list[str]) -> np.ndarray:
    """Richardson-extrapolated central differences of the solver's α_max (module doc)."""
    gp = GraspParameters(grasp, names)
    v = gp.base_values()
    out = np.empty(len(names))
    for j, name in enumerate(names):
        h = COMPLIANCE_STEP if name.startswith("compliance") else REL_STEP * max(abs(v[j]), 1.0)

        def diff(step: float, j: int = j) -> float:
            def at(k: float) -> float:
                w = v.copy()
                w[j] += k * step
                return _alpha(gp, w, d)

            if v[j] - step < 0 and not names[j].startswith("contact"):  # one-sided at 0
                return (-3 * at(0) + 4 * at(1) - at(2)) / (2 * step)
            return (at(1) - at(-1)) / (2 * step)

        out[j] = (4 * diff(h / 2) - diff(h)) / 3
    return out


def check(grasp: Grasp, d: tuple[float, ...], names: list[str], mode: str, event: str) -> None:
    dd = np.asarray(d, dtype=float)
    s = sensitivity(grasp, dd, names, **TIGHT)
    assert s.mode == mode, s.reason
    assert s.event == event
    assert s.gradient is not None, s.reason
    ref = reference_gradient(grasp, dd, names)
    np.testing.assert_allclose(s.gradient, ref, rtol=RTOL, atol=ATOL, err_msg=str(names))


PAPER_NAMES = [
    "gain",
    "gain.finger1_tip",
    "gain.finger2_joint3",
    "mu",
    "mu.finger2_tip",
    "squeeze",
    "compliance",
    f"contact.{FINGER1}.angle",
    f"contact.{FINGER2}.angle",
]


@pytest.mark.parametrize(
    ("kp", "weight", "d", "mode", "event"),
    [
        (5.0, True, (-S2, -S2, 0.0), "slip", "cone"),  # 2.0225 N
        (5.0, True, (S2, S2, 0.0), "slip", "cone"),  # 11.2356 N
        (5.0, True, (1.0, 0.0, 0.0), "instability", "fold"),  # 6.2708 N
        (5.0, False, (-S2, -S2, 0.0), "slip", "cone"),  # 8.269 N
        (5.0, False, (S2, S2, 0.0), "slip", "cone"),  # 6.683 N
        (5.0, False, (1.0, 0.0, 0.0), "slip", "cone"),  # 8.971 N
        (2.0, False, (-S2, -S2, 0.0), "instability", "fold"),  # 1.878 N
        (2.0, False, (1.0, 0.0, 0.0), "instability", "fold"),  # 2.184 N
    ],
)
def test_paper_grasp_every_mode_matches_differences(
    kp: float, weight: bool, d: tuple[float, ...], mode: str, event: str
) -> None:
    names = PAPER_NAMES + (["mass"] if weight else [])
    check(paper(kp=kp, weight=weight), d, names, mode, event)


@pytest.mark.parametrize(
    ("weight", "d", "mode", "event"),
    [(False, (-S2, -S2, 0.0), "slip", "cone"), (True, (1.0, 0.0, 0.0), "instability", "fold")],
)
def test_planar_rolling_tips_match_differences(
    weight: bool, d: tuple[float, ...], mode: str, event: str
) -> None:
    # 5 mm rolling tips in the plane (holonomic rolling: exactly differentiable); every
    # column is a residual difference, the contact angle moves the rest contact points
    from pingrasp.paper.tip_radius_study import paper_grasp_with_tips

    grasp = paper_grasp_with_tips(0.005, weight=weight)
    names = ["gain", "mu", "squeeze", f"contact.{FINGER1}.angle"] + (["mass"] if weight else [])
    check(grasp, d, names, mode, event)


def test_paper_compliant_tips_match_differences() -> None:
    # compliant tips: the compliance derivative is two-sided here (cs = 2e-4 m/N)
    check(
        paper(compliance=2e-4), (-S2, -S2, 0.0), ["compliance", "gain", "squeeze"], "slip", "cone"
    )


def test_analytic_columns_equal_residual_differences() -> None:
    # The analytic ∂F/∂p equal central differences of the residual at the fixed state
    # (the same numbers the fallback uses), to 1e-7 of each column's size; and the
    # differences with h and h/2 agree to 1e-7 too (the step is in the flat region).
    grasp = paper()
    names = ["gain", "gain.finger1_tip", "mu", "squeeze", "mass", "compliance"]
    gp = GraspParameters(grasp, names)
    for d in ([-S2, -S2, 0.0], [1.0, 0.0, 0.0]):
        r = make_solver(grasp, **TIGHT).solve(np.array(d))
        point = limit_point(grasp, r)
        assert not hasattr(point, "reason")
        fa, ea, how = partial_derivatives(point, gp)  # type: ignore[arg-type]
        assert set(how) == {"analytic"}
        fd, ed, how_fd = partial_derivatives(point, gp, analytic=False)  # type: ignore[arg-type]
        assert set(how_fd) == {"finite difference of the residual"}
        fd2, ed2, _ = partial_derivatives(point, gp, fd_step=5e-6, analytic=False)  # type: ignore[arg-type]
        for j in range(len(names)):
            scale = max(float(np.max(np.abs(fa[:, j]))), abs(ea[j]), 1e-300)
            assert np.max(np.abs(fa[:, j] - fd[:, j])) <= 1e-7 * scale, names[j]
            assert abs(ea[j] - ed[j]) <= 1e-7 * scale, names[j]
            assert np.max(np.abs(fd2[:, j] - fd[:, j])) <= 1e-7 * scale, names[j]
            assert abs(ed2[j] - ed[j]) <= 1e-7 * scale, names[j]


def _differences_agree(grasp: Grasp, d: list[float], names: list[str], rtol: float = 1e-7) -> None:
    """The residual differences of the default step and of 3× it agree to ``rtol``."""
    gp = GraspParameters(grasp, names)
    point = limit_point(grasp, make_solver(grasp, **TIGHT).solve(np.array(d)))
    assert not hasattr(point, "reason")
    f1, e1, how = partial_derivatives(point, gp)  # type: ignore[arg-type]
    assert set(how) == {"finite difference of the residual"}
    f3, e3, _ = partial_derivatives(point, gp, fd_step=3e-5)  # type: ignore[arg-type]
    for j in range(len(names)):
        scale = max(float(np.max(np.abs(f1[:, j]))), abs(e1[j]), 1e-300)
        assert np.max(np.abs(f1[:, j] - f3[:, j])) <= rtol * scale, names[j]
        assert abs(e1[j] - e3[j]) <= rtol * scale, names[j]


def test_contact_and_pose_differences_are_step_independent() -> None:
    # measured: ≤ 5e-9 between the steps 1e-5 and 3e-5 (and 1e-4) on the paper grasp and
    # the Allegro grasp; below ~5e-6 the IK's stopping tolerance (1e-10 m) shows (1e-3)
    _differences_agree(paper(), [-S2, -S2, 0.0], [f"contact.{FINGER1}.angle", "pose.x", "pose.rz"])


def _random_planar(
    rng: np.random.Generator, folder: Path, limit_width: float | None = None
) -> Grasp | None:
    """A random planar hand grasping a disc (tests/test_properties.py's scenes).

    ``limit_width``: the first joint's limits at ±width [rad] around its angle (a joint
    limit the load reaches), else ±6.2 rad.
    """
    from test_properties import Scene, _finger_reaching, build, tip_names, urdf_text

    n = int(rng.integers(2, 4))
    radius = float(rng.uniform(0.03, 0.08))
    centre = np.array([rng.uniform(-0.05, 0.05), 0.15 + rng.uniform(-0.05, 0.05)])
    offset = rng.uniform(0, 2 * math.pi)
    fingers = []
    for k in range(n):
        theta = offset + 2 * math.pi * k / n + rng.uniform(-0.4, 0.4)
        out = np.array([math.cos(theta), math.sin(theta)])
        joints = int(rng.integers(2, 5))
        lengths = tuple(float(x) for x in rng.uniform(0.03, 0.08, joints))
        q = tuple(float(x) for x in rng.uniform(0.2, 1.0, joints) * rng.choice([-1.0, 1.0], joints))
        fingers.append(
            _finger_reaching(centre + radius * out, -out, lengths, q, float(rng.uniform(-0.6, 0.6)))
        )
    gravity = None
    if rng.random() < 0.5:
        a = rng.uniform(0, 2 * math.pi)
        gravity = (2.0 * math.cos(a), 2.0 * math.sin(a))
    scene = Scene(
        fingers=tuple(fingers),
        centre=(float(centre[0]), float(centre[1])),
        radius=radius,
        kp=float(rng.uniform(2.0, 20.0)),
        mu=float(rng.uniform(0.5, 1.5)),
        preload=tuple((0.0, 1.0) for _ in range(n)),
        gravity=gravity,
    )
    try:
        grasp = build(scene, folder, preload=None, squeeze=float(rng.uniform(1.0, 5.0)))
    except Exception:  # an unreachable or degenerate draw: the next one
        return None
    if limit_width is None:
        return grasp
    q0 = scene.fingers[0].q[0]
    text = urdf_text(scene).replace(
        '<limit lower="-6.2" upper="6.2"',
        f'<limit lower="{q0 - limit_width!r}" upper="{q0 + limit_width!r}"',
        1,
    )
    path = folder / f"limited_{abs(hash(text))}.urdf"
    path.write_text(text, encoding="utf-8")
    hand = Hand.from_urdf(path, fingers=tip_names(scene))
    return Grasp.from_configuration(
        hand,
        grasp.q,
        grasp.shape,
        grasp.pose,
        tip_names(scene),
        gains=scene.kp,
        mu=scene.mu,
        preload=grasp.preload_vector().reshape(-1, 2),
        mass=grasp.mass,
        base_load=grasp.base_load,
    )


def test_random_planar_grasps_match_differences(tmp_path: Path) -> None:
    rng = np.random.default_rng(18)
    checked = 0
    attempts = 0
    while checked < 4 and attempts < 40:
        attempts += 1
        grasp = _random_planar(rng, tmp_path)
        if grasp is None:
            continue
        a = rng.uniform(0, 2 * math.pi)
        d = (math.cos(a), math.sin(a), 0.0)
        names = ["gain", "mu", "squeeze", f"contact.{grasp.fingers[0]}.angle"]
        if grasp.mass > 0:
            names.append("mass")
        try:
            s = sensitivity(grasp, np.array(d), names, alpha_limit=100.0, **TIGHT)
        except Exception:
            continue
        if s.gradient is None:
            continue
        ref = reference_gradient(grasp, np.array(d), names)
        np.testing.assert_allclose(s.gradient, ref, rtol=RTOL, atol=ATOL, err_msg=f"{s.mode} {d}")
        checked += 1
    assert checked == 4


def test_joint_limits_match_differences(tmp_path: Path) -> None:
    # the first random scene of seed 18 with its first joint limited to ±0.02 rad: pushed
    # along +x it reaches the lower limit (2.2103 N), along (−1, −1)/√2 the upper (3.7337 N)
    grasp = _random_planar(np.random.default_rng(18), tmp_path, limit_width=0.02)
    assert grasp is not None
    names = ["gain", "mu", "squeeze"]
    for d, event in (((1.0, 0.0, 0.0), "joint_lower"), ((-S2, -S2, 0.0), "joint_upper")):
        s = sensitivity(grasp, np.array(d), names, alpha_limit=100.0, **TIGHT)
        assert s.mode == "joint_limit" and s.event == event, (s.mode, s.reason)
        assert s.gradient is not None
        ref = reference_gradient(grasp, np.array(d), names)
        np.testing.assert_allclose(s.gradient, ref, rtol=RTOL, atol=ATOL, err_msg=event)


def _fixed_tips(grasp: Grasp) -> Grasp:
    return grasp.replace(contacts=[dataclasses.replace(c, rolling=False) for c in grasp.contacts])


@pytest.mark.slow
def test_allegro_matches_differences() -> None:
    # the Allegro sphere grasp with fixed contact points (3D rolling tips are
    # path-dependent: see test_rolling_in_3d_is_not_differentiable)
    grasp = _fixed_tips(allegro())
    names = [
        "gain",
        f"gain.{THUMB}",
        "mu",
        "squeeze",
        "mass",
        f"contact.{INDEX}.azimuth",
        "pose.x",
        "pose.z",
    ]
    _differences_agree(grasp, [1.0, 0, 0, 0, 0, 0], [f"contact.{INDEX}.azimuth"])
    # a moved object re-solves every finger by IK; the Allegro fingers are redundant (4
    # joints for a 3D point) and the iterated minimum-change solution depends on the
    # iteration count at O(h²): its joint rows differ by 4.5e-7 between the steps
    # (measured), below the 1e-5 of the α_max checks (measured ≤ 2.6e-6 there)
    _differences_agree(grasp, [1.0, 0, 0, 0, 0, 0], ["pose.z"], rtol=1e-6)
    found = 0
    for d in ([1.0, 0, 0, 0, 0, 0], [0, 0, 1.0, 0, 0, 0], [0, -1.0, 0, 0, 0, 0]):
        s = sensitivity(grasp, np.array(d), names, **TIGHT)
        if s.gradient is None:
            continue
        ref = reference_gradient(grasp, np.array(d), names)
        np.testing.assert_allclose(s.gradient, ref, rtol=RTOL, atol=ATOL, err_msg=f"{s.mode} {d}")
        found += 1
    assert found >= 2


# ------------------------------------------------------------------ not differentiable
def test_unstable_at_rest_is_not_differentiable() -> None:
    s = sensitivity(paper(kp=0.5, weight=False), np.array([1.0, 0, 0]), ["gain"])
    assert s.mode == "unstable_at_rest"
    assert s.gradient is None
    assert s.reason is not None and s.reason.startswith("not differentiable: the grasp is unstable")


def test_search_limit_is_not_differentiable() -> None:
    s = sensitivity(paper(), np.array([-S2, -S2, 0]), ["gain"], alpha_limit=1.0)
    assert s.mode == "search_limit"
    assert s.reason is not None and "alpha_limit" in s.reason


def test_bifurcation_is_not_differentiable() -> None:
    # the symmetric grasp (μ = 3) pulled straight down: an exact pitchfork at 17.77 N
    # (tests/test_solver_robustness.py, defect 1)
    s = sensitivity(paper(weight=False, mu=3.0), np.array([0.0, -1.0, 0.0]), ["gain"])
    assert s.mode == "instability"
    assert s.gradient is None
    assert s.reason is not None and "bifurcation" in s.reason


def test_two_contacts_slipping_at_once_is_a_tie() -> None:
    # without weight (μ = 1), a pull straight down on the symmetric grasp loads both
    # contacts alike: both cones reach their limit at one α (11.64 N)
    s = sensitivity(paper(weight=False), np.array([0.0, -1.0, 0.0]), ["gain"])
    assert s.mode == "slip"
    assert s.gradient is None
    assert s.reason is not None and "two events at once" in s.reason


def test_rolling_in_3d_is_not_differentiable() -> None:
    s = sensitivity(allegro(), np.array([1.0, 0, 0, 0, 0, 0]), ["gain"])
    assert s.gradient is None
    assert s.reason is not None and "path" in s.reason


def test_sensitivities_share_one_solver_and_serialise() -> None:
    out = sensitivities(paper(), [[-S2, -S2, 0.0], [1.0, 0.0, 0.0]], ["gain", "mass"])
    assert [s.event for s in out] == ["cone", "fold"]
    d = out[0].to_dict()
    assert d["parameters"]["gain"]["partial"] == "analytic"
    assert d["parameters"]["mass"]["d_alpha_max"] == pytest.approx(-11.6094718, rel=1e-6)


def test_pose_offsets_match_differences() -> None:
    # the object moved in the hand (fingers re-solved by IK): residual differences
    check(paper(), (-S2, -S2, 0.0), ["pose.x", "pose.y", "pose.rz"], "slip", "cone")


def test_pose_offset_moves_object_and_contacts_together() -> None:
    grasp = paper()
    moved = GraspParameters(grasp, ["pose.x", "pose.rz"]).apply([0.002, 0.01])
    np.testing.assert_allclose(moved.pose.position - grasp.pose.position, [0.002, 0, 0])
    for c0, c1 in zip(grasp.contacts, moved.contacts, strict=True):
        tip = moved.hand.point_position(moved.q, moved.hand.finger(c1.finger), c1.local_point)
        # the finger's contact point is on the moved material point (IK tolerance 1e-10 m)
        assert np.linalg.norm(tip - moved.pose.transform_point(c0.point)) < 1e-9


def test_bad_parameters_name_the_field() -> None:
    with pytest.raises(UnknownNameError, match="params"):
        sensitivity(paper(), [1.0, 0, 0], ["gains"])
    with pytest.raises(InputError, match="mass: the grasp has no weight"):
        sensitivity(paper(weight=False), [1.0, 0, 0], ["mass"])
    with pytest.raises(InputError, match="direction"):
        sensitivity(paper(), [0.0, 0.0, 0.0], ["gain"])
    with pytest.raises(InputError, match=r"pose\.z: a planar grasp"):
        sensitivity(paper(), [1.0, 0, 0], ["pose.z"])
    with pytest.raises(UnknownNameError, match=r"pose\.q"):
        sensitivity(paper(), [1.0, 0, 0], ["pose.q"])


def test_direction_is_normalised_like_the_solver() -> None:
    grasp = paper()
    a = sensitivity(grasp, [-3.0, -3.0, 0.0], ["gain"])
    b = sensitivity(grasp, direction_6d(grasp, [-1.0, -1.0, 0.0])[[0, 1, 5]], ["gain"])
    assert a.gradient is not None and b.gradient is not None
    assert a.gradient[0] == pytest.approx(b.gradient[0], rel=1e-12)


def test_torque_limit_matches_differences() -> None:
    # issue 15's torque-limit event: the paper grasp without its weight with finger1_joint1
    # limited to 1.5 N·m (it holds 1.366 N·m at rest) reaches that limit along +x before
    # any slip; its margin 1 − |τ|/τ̄ depends on the state and, through τ = kp (q_ref ⊖ q),
    # on the gains and the squeeze (partials by residual differences)
    from pingrasp.paper.casestudy import paper_grasp

    grasp = paper_grasp(weight=False)
    grasp = grasp.replace(effort=np.array([1.5] + [np.nan] * 5))
    names = ["gain", f"gain.{FINGER1}", "mu", "squeeze", "compliance"]
    d = np.array([1.0, 0.0, 0.0])
    s = sensitivity(grasp, d, names, **TIGHT)
    assert s.mode == "torque_limit" and s.event == "torque", (s.mode, s.reason)
    assert s.gradient is not None
    assert s.gradient[names.index("mu")] == 0.0  # μ enters no equation of this limit
    ref = reference_gradient(grasp, d, names)
    np.testing.assert_allclose(s.gradient, ref, rtol=RTOL, atol=ATOL)
