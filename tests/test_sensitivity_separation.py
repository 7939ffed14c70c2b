"""Sensitivities of α_max at a separation (issue 18) against differences of the solver.

The solver's separation is its cone event reached at the apex (``φ_n ≤ 1e-6`` of the force
scale): a contact whose tangential force is not zero where its normal force would vanish
slips first (at ``φ_n = ‖φ_t‖/μ``), so a separation needs a symmetry that keeps the
limiting contact's ``φ_t`` at zero on the path (docs/model.md, "Separation"; even μ = 1e4
makes the paper's grasp slip in every direction). The grasp here has one: the paper's
hand with both fingers stretched along the chord of a disc (tests/test_edge_cases.py),
compliant tips (rigid ones leave the squeeze indeterminate), the weight along the chord,
pushed along the chord: the contact pushed away from lets go at ``α = 2 s ± m g``; and its
variant with 1 cm rolling tips (compliant in the normal direction only).

Parameters that keep the mirror symmetry (gains per joint and finger, compliance, μ,
squeeze, mass) give a smooth α_max: checked against the Richardson-extrapolated central
differences of tests/test_sensitivity.py (relative step 2e-5, compliance 1e-6 m/N, solver
``tol = 1e-12``), relative 1e-5 with the absolute floor 1e-7 for derivatives that vanish
(measured: ≤ 3.4e-9 relative; the differences of the vanishing ones are ≤ 4.2e-8 N, the
solver's α noise over the step). μ enters
neither the residual nor the event ``φ_n``: its derivative is exactly 0. A contact angle
breaks the symmetry: α_max has a kink there, which ``sensitivity`` reports instead of a
number, with one-sided derivatives checked against one-sided differences of the solver.
"""

from __future__ import annotations

import math
import re
from typing import Any

import numpy as np
import pytest
from canonical import FINGER1, FINGER2, paper, planar_hand
from test_sensitivity import ATOL, RTOL, TIGHT, reference_gradient

from pingrasp.design.grasp_parameters import GraspParameters
from pingrasp.design.sensitivity import partial_derivatives, sensitivity
from pingrasp.model.grasp import Grasp
from pingrasp.model.hand import FingerSpec, Hand
from pingrasp.model.objects import Disc, Pose
from pingrasp.stability.rolling import make_model
from pingrasp.stability.sensitivity import LimitPoint, apex_kinks, limit_point
from pingrasp.stability.solver import make_solver

#: Tip compliance [m/N] of both contacts (per-contact names: the load is shared in inverse
#: proportion to the two compliances, so their derivatives are not zero).
COMPLIANCE = 1e-4
MASS = 0.3
GRAVITY = (-9.81, 0.0, 0.0)

NAMES = [
    "gain",
    f"gain.{FINGER1}",
    "gain.finger2_joint3",
    "mu",
    f"mu.{FINGER1}",
    f"mu.{FINGER2}",
    "squeeze",
    f"compliance.{FINGER1}",
    f"compliance.{FINGER2}",
    "mass",
]


#: The rolling variant: 1 cm tip spheres (centres where the point tips were, disc radius
#: 0.19 m), compliant in the normal direction only (shear compliance makes rolling tips
#: fixed contacts), every column a residual difference.
TIP_RADIUS = 0.01
ROLLING_NAMES = ["gain", f"gain.{FINGER1}", "gain.finger2_joint3", "mu", "squeeze", "mass"]


def along_the_chord(mu: float = 1.0, rolling: bool = False) -> Grasp:
    """Both fingers stretched along x onto a disc of radius 0.2, 5 N squeeze, weight along −x.

    ``rolling``: 1 cm rolling tip spheres instead of point tips (see :data:`TIP_RADIUS`).
    """
    q = np.array([math.pi / 2, 0.0, 0.0, -math.pi / 2, 0.0, 0.0])
    hand = planar_hand()
    extra: dict[str, Any] = {"compliance": COMPLIANCE}
    radius = 0.2
    if rolling:
        hand = Hand.load(
            "planar_two_finger",
            fingers=[FingerSpec(f, tip_radius=TIP_RADIUS) for f in (FINGER1, FINGER2)],
        )
        extra = {
            "compliance": [[0.0, COMPLIANCE], [0.0, COMPLIANCE]],
            "tip_geometry": "centre",
            "rolling": True,
        }
        radius -= TIP_RADIUS
    return Grasp.from_configuration(
        hand,
        q,
        Disc(radius),
        Pose(np.zeros(3), np.eye(3)),
        [FINGER1, FINGER2],
        gains=5.0,
        squeeze=5.0,
        mu=mu,
        mass=MASS,
        gravity=GRAVITY,
        **extra,
    )


@pytest.mark.parametrize(
    ("d", "contact", "alpha"),
    [
        ((1.0, 0.0, 0.0), FINGER1, 10.0 + MASS * 9.81),
        ((-1.0, 0.0, 0.0), FINGER2, 10.0 - MASS * 9.81),
    ],
)
def test_separation_matches_differences(
    d: tuple[float, float, float], contact: str, alpha: float
) -> None:
    grasp = along_the_chord()
    dd = np.asarray(d)
    s = sensitivity(grasp, dd, NAMES, **TIGHT)
    assert set(s.partials) == {"analytic"}
    assert s.mode == "separation" and s.result.limiting_contact == contact, s.reason
    assert s.event == "normal"
    assert s.alpha_max == pytest.approx(alpha, rel=1e-9)
    assert s.gradient is not None, s.reason
    for j, name in enumerate(NAMES):  # μ enters neither F nor e = φ_n
        if name.startswith("mu"):
            assert s.gradient[j] == 0.0, name
    ref = reference_gradient(grasp, dd, NAMES)
    np.testing.assert_allclose(s.gradient, ref, rtol=RTOL, atol=ATOL)
    # the load is shared in inverse proportion to the tip compliances: dα/dc ≠ 0
    assert abs(s.gradient[NAMES.index(f"compliance.{FINGER1}")]) > 1e4


def test_rolling_tips_separation_matches_differences() -> None:
    grasp = along_the_chord(rolling=True)
    d = np.array([1.0, 0.0, 0.0])
    s = sensitivity(grasp, d, ROLLING_NAMES, **TIGHT)
    assert type(make_model(grasp)).__name__ == "RollingModel"
    assert s.mode == "separation" and s.event == "normal", s.reason
    assert s.gradient is not None
    assert set(s.partials) == {"finite difference of the residual"}
    assert s.gradient[ROLLING_NAMES.index("mu")] == 0.0
    ref = reference_gradient(grasp, d, ROLLING_NAMES)
    np.testing.assert_allclose(s.gradient, ref, rtol=RTOL, atol=ATOL)


def test_high_friction_does_not_change_a_separation() -> None:
    # μ = 50: the same limit and the same gradient (μ appears nowhere at the apex)
    d = np.array([1.0, 0.0, 0.0])
    low = sensitivity(along_the_chord(), d, NAMES, **TIGHT)
    high = sensitivity(along_the_chord(mu=50.0), d, NAMES, **TIGHT)
    assert high.mode == "separation" and high.gradient is not None and low.gradient is not None
    assert high.alpha_max == pytest.approx(low.alpha_max, rel=1e-12)
    np.testing.assert_allclose(high.gradient, low.gradient, rtol=1e-9, atol=1e-12)


#: One-sided differences of the contact angle [rad]: their truncation is O(h) (measured
#: 1 % at h = 1e-5, 3 % at 3e-5 for μ = 1), removed by the extrapolation
#: ``(3 D(h) − D(3h)) / 2``; the event's location at φ_n ~ 1e-7 N is good to ~1e-9 N
#: (measured), i.e. ~1e-4 N/rad at h = 1e-5. Agreement required: relative 2e-3 (measured
#: ≤ 7e-5).
KINK_STEP = 1e-5
KINK_RTOL = 2e-3


@pytest.mark.parametrize(("mu", "rolling"), [(1.0, False), (2.0, False), (1.0, True)])
def test_symmetry_breaking_parameter_is_a_kink(mu: float, rolling: bool) -> None:
    # moving finger 1's contact along the disc tilts its tangential force off zero: the
    # limit becomes the cone μ φ_n = |φ_t| at φ_n ~ |D δp|/μ on either side, so α_max
    # falls on both sides of the symmetric grasp (a concave kink, size ∝ 1/μ; measured
    # ±0.2705 N/rad at μ = 1, ±0.1353 at μ = 2, ±0.5008 with rolling tips)
    grasp = along_the_chord(mu=mu, rolling=rolling)
    d = np.array([1.0, 0.0, 0.0])
    name = f"contact.{FINGER1}.angle"
    s = sensitivity(grasp, d, [name, "squeeze"], **TIGHT)
    assert s.mode == "separation"
    assert s.gradient is None
    assert s.reason is not None and "apex of its friction cone" in s.reason
    assert name in s.reason and "squeeze" not in s.reason.split("derivatives")[1]
    found = re.search(rf"{re.escape(name)}: right (\S+), left (\S+)\)", s.reason)
    assert found is not None, s.reason
    right, left = float(found.group(1)), float(found.group(2))
    assert right < 0 < left
    gp = GraspParameters(grasp, [name])
    v = gp.base_values()

    def alpha(step: float) -> float:
        return make_solver(gp.apply(v + step), **TIGHT).solve(d).alpha_max

    a0 = alpha(0.0)

    def one_sided(sign: float) -> float:
        def diff(h: float) -> float:
            return sign * (alpha(sign * h) - a0) / h

        return (3 * diff(KINK_STEP) - diff(3 * KINK_STEP)) / 2

    assert one_sided(1.0) == pytest.approx(right, rel=KINK_RTOL)
    assert one_sided(-1.0) == pytest.approx(left, rel=KINK_RTOL)
    # a central difference sees neither side (it returns their average, ~0 here)
    central = (alpha(KINK_STEP) - alpha(-KINK_STEP)) / (2 * KINK_STEP)
    assert abs(central) < 1e-2 * abs(right)


def test_other_events_have_no_apex_kink() -> None:
    grasp = paper()
    point = limit_point(grasp, make_solver(grasp, **TIGHT).solve(np.array([-0.6, -0.8, 0.0])))
    assert isinstance(point, LimitPoint) and point.kind == "cone"
    gp = GraspParameters(grasp, ["gain", f"contact.{FINGER1}.angle"])
    f_p, e_p, _ = partial_derivatives(point, gp)
    assert np.all(apex_kinks(point, f_p, e_p) == 0.0)
