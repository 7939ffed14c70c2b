"""Tests of the linear (first-order) solver: closed form vs an independent computation."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from canonical import FINGER1, FINGER2, allegro, paper, paper_in_3d

from pingrasp.model.grasp import Grasp
from pingrasp.paper.casestudy import TASK_DIRECTIONS
from pingrasp.stability import linear_limits, max_disturbance

D_DOWN_LEFT, D_UP_RIGHT, D_LEFT, D_RIGHT, D_UP_LEFT, D_DOWN_RIGHT = TASK_DIRECTIONS


def _independent_limit(grasp: Grasp, d: np.ndarray) -> tuple[float, np.ndarray, np.ndarray]:
    """α_max of docs/model.md's linear model, computed from scratch.

    ``dX = Ko⁻¹ W``, ``φ = φ₀ − Kc Gᵀ dX`` with ``W = W₀ + α d``; the cone margins are
    concave in α (μ φ_n affine minus a norm of an affine map), so the admissible α form an
    interval [0, α*] and bisection finds α* (to 1e-15 relative after 60 halvings).

    Returns:
        (α*, displacement from the settled reference per unit α, forces at α*).
    """
    ko = grasp.object_stiffness()
    kc = grasp.contact_stiffness()
    g = grasp.grasp_map()
    w0 = grasp.space.object_basis.T @ grasp.base_load
    phi0 = grasp.preload_vector()

    def forces(alpha: float) -> np.ndarray:
        dx = np.linalg.solve(ko, w0 + alpha * d)
        return np.asarray(phi0 - kc @ g.T @ dx)

    def ok(alpha: float) -> bool:
        return bool(np.min(grasp.cone_margins(forces(alpha))) >= 0)

    assert ok(0.0)
    lo, hi = 0.0, 1.0
    while ok(hi):
        lo, hi = hi, 2 * hi
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if ok(mid) else (lo, mid)
    return lo, np.linalg.solve(ko, d), forces(lo)


@pytest.mark.parametrize(
    ("d", "ref", "ours", "mode", "contact"),
    [
        (D_DOWN_LEFT, 7.510, 7.509601, "slip", FINGER1),
        (D_UP_RIGHT, 6.681, 6.680926, "slip", FINGER2),
        (D_LEFT, 10.000, 10.0, "separation", FINGER1),
        (D_RIGHT, 10.000, 10.0, "separation", FINGER2),
        (D_UP_LEFT, 6.681, 6.680926, "slip", FINGER1),
        (D_DOWN_RIGHT, 7.510, 7.509601, "slip", FINGER2),
    ],
)
def test_paper_linear_values(
    d: np.ndarray, ref: float, ours: float, mode: str, contact: str
) -> None:
    """docs/model.md: 7.510 / 6.681 / 10.000 N (no weight, kp = 5).

    Horizontally the tangential forces stay 0 and the far contact's normal force falls to
    0 at exactly 10 N: a separation (statics alone fixes it, whatever the gains).
    """
    grasp = paper(weight=False)
    res = max_disturbance(grasp, d, method="linear")
    assert abs(res.alpha_max - ref) <= 5e-4  # docs/model.md's 3 decimals
    assert res.alpha_max == pytest.approx(ours, rel=1e-6)  # regression (7 digits)
    assert res.mode == mode
    assert res.limiting_contact == contact
    # against the independent computation: bisection is exact to 1e-15, the closed form
    # to round-off (a division of quantities ~5 N)
    alpha, dx_per_alpha, phi = _independent_limit(grasp, d)
    assert res.alpha_max == pytest.approx(alpha, rel=1e-10)
    np.testing.assert_allclose(
        res.displacement, res.alpha_max * dx_per_alpha, rtol=1e-9, atol=1e-15
    )
    np.testing.assert_allclose(res.contact_forces.ravel(), phi, atol=1e-8)


@pytest.mark.parametrize("d", list(TASK_DIRECTIONS))
def test_linear_with_the_weight_matches_the_independent_computation(d: np.ndarray) -> None:
    grasp = paper(weight=True)
    res = max_disturbance(grasp, d, method="linear")
    alpha, dx_per_alpha, phi = _independent_limit(grasp, d)
    assert res.alpha_max == pytest.approx(alpha, rel=1e-10)
    assert res.mode == "slip"
    np.testing.assert_allclose(res.contact_forces.ravel(), phi, atol=1e-8)
    # the displacement is measured from the state settled under the weight
    np.testing.assert_allclose(
        res.displacement, res.alpha_max * dx_per_alpha, rtol=1e-9, atol=1e-15
    )


@pytest.mark.parametrize("weight", [False, True])
def test_linear_energy_is_the_quadratic_form(weight: bool) -> None:
    """E = ½ α² dᵀ Ko⁻¹ d: the work ∫ α d·dX with dX = Ko⁻¹ d dα (linear, so the base
    load does not change it)."""
    grasp = paper(weight=weight)
    ko = grasp.object_stiffness()
    for d in TASK_DIRECTIONS:
        res = max_disturbance(grasp, d, method="linear")
        expected = 0.5 * res.alpha_max**2 * float(d @ np.linalg.solve(ko, d))
        assert res.energy == pytest.approx(expected, rel=1e-10)


@pytest.mark.parametrize("n_fingers", [3, 4])
def test_spatial_exact_cone_matches_the_independent_computation(n_fingers: int) -> None:
    """Allegro (exact 3D cone: a quadratic per contact) vs bisection on the margins; the
    contacts kept at fixed points (the independent computation has no rolling stiffness,
    tested in tests/test_rolling.py)."""
    grasp = allegro(n_fingers)
    grasp = grasp.replace(contacts=[dataclasses.replace(c, rolling=False) for c in grasp.contacts])
    for axis in range(3):
        for sign in (1.0, -1.0):
            d = np.zeros(6)
            d[axis] = sign
            res = max_disturbance(grasp, d, method="linear")
            alpha, dx_per_alpha, _ = _independent_limit(grasp, d)
            assert res.alpha_max == pytest.approx(alpha, rel=1e-9)
            np.testing.assert_allclose(
                res.displacement, res.alpha_max * dx_per_alpha, rtol=1e-8, atol=1e-15
            )


def test_vectorised_limits_equal_the_single_direction_solver() -> None:
    grasp = paper(weight=True)
    ang = np.linspace(0, 2 * np.pi, 24, endpoint=False)
    dirs = np.column_stack([np.cos(ang), np.sin(ang), 0.2 * np.ones_like(ang)])
    dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
    lim = linear_limits(grasp, dirs)
    for k, d in enumerate(dirs):
        res = max_disturbance(grasp, d, method="linear")
        assert lim["alpha"][k] == pytest.approx(res.alpha_max, rel=1e-14)
        assert grasp.contacts[int(lim["contact"][k])].finger == res.limiting_contact


def test_apex_of_the_3d_cone_is_a_separation_at_the_exact_load() -> None:
    """The planar hand in 3D, pushed sideways: the far contact's force goes to the cone's
    apex (φ_t = 0 and φ_n = 0 together) at exactly 10 N. The squared cone condition has a
    double root there, accurate only to √ε ~ 1e-8 unless polished (regression)."""
    grasp = paper_in_3d()
    for d, contact in ((D_LEFT, FINGER1), (D_RIGHT, FINGER2)):
        res = max_disturbance(grasp, d, method="linear")
        assert res.alpha_max == pytest.approx(10.0, rel=1e-12)
        assert res.mode == "separation"
        assert res.limiting_contact == contact


def test_linear_search_limit_and_options() -> None:
    grasp = paper(weight=False)
    res = max_disturbance(grasp, D_LEFT, method="linear", alpha_limit=5.0)
    assert res.mode == "search_limit"
    assert res.alpha_max == 5.0
    assert res.limiting_contact is None
    with pytest.raises(Exception, match="step"):
        max_disturbance(grasp, D_LEFT, method="linear", step=0.1)
