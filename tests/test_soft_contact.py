"""Tests of pingrasp.model.soft_contact: soft-finger contact algebra and its linear limit.

The canonical Allegro thumb-index-middle grasp of a 35 mm sphere (tests/canonical.py),
contacts kept at fixed points (no rolling) so that the point-contact comparisons use the
same first-order model.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pinocchio as pin
import pytest
from canonical import allegro, paper

from pingrasp.exceptions import InputError
from pingrasp.model.grasp import Grasp
from pingrasp.model.soft_contact import (
    soft_friction_margin,
    soft_grasp_map,
    soft_internal_force_basis,
    soft_linear_limit,
    soft_object_stiffness,
)
from pingrasp.paper.tip_radius_study import render_soft_markdown, soft_finger_rows
from pingrasp.stability import max_disturbance
from pingrasp.stability.linear import solve_linear


def fixed_allegro() -> Grasp:
    g = allegro(3)
    return g.replace(contacts=[dataclasses.replace(c, rolling=False) for c in g.contacts])


def _by_hand(grasp: Grasp, ctor: float) -> tuple[np.ndarray, np.ndarray]:
    """G (6 × 4n) and Ko built column by column, the hand Jacobians by finite differences
    of the contact points and of the tip rotations (h = 1e-7 rad: error ~1e-12)."""
    hand, q = grasp.hand, grasp.q
    cols = []
    rows = []
    h = 1e-7
    for c, rot in zip(grasp.contacts, grasp.contact_frames(), strict=True):
        finger = hand.finger(c.finger)
        point = hand.point_position(q, finger, c.local_point)
        arm = point - grasp.pose.position
        for i in range(3):  # a unit force along each contact axis, then a moment about n
            cols.append(np.concatenate([rot[:, i], np.cross(arm, rot[:, i])]))
        cols.append(np.concatenate([np.zeros(3), rot[:, 2]]))
        jv = np.zeros((3, hand.nv))
        jn = np.zeros(hand.nv)
        for j in range(hand.nv):
            e = np.zeros(hand.nv)
            e[j] = h
            qp, qm = hand.integrate(q, e), hand.integrate(q, -e)
            jv[:, j] = (
                hand.point_position(qp, finger, c.local_point)
                - hand.point_position(qm, finger, c.local_point)
            ) / (2 * h)
            rp = hand.frame_placement(qp, finger.tip_frame_id).rotation
            rm = hand.frame_placement(qm, finger.tip_frame_id).rotation
            jn[j] = rot[:, 2] @ pin.log3(rp @ rm.T) / (2 * h)
        rows.append(np.vstack([rot.T @ jv, jn]))
    g = np.column_stack(cols)
    jc = np.vstack(rows)
    cs = np.concatenate([np.append(c.compliance, ctor) for c in grasp.contacts])
    cmat = np.diag(cs) + jc @ np.diag(1.0 / grasp.gains) @ jc.T
    return g, g @ np.linalg.solve(cmat, g.T)


def test_soft_grasp_map_and_stiffness_match_a_hand_built_computation() -> None:
    grasp = fixed_allegro()
    g_hand, ko_hand = _by_hand(grasp, ctor=0.5)
    np.testing.assert_allclose(soft_grasp_map(grasp), g_hand, atol=1e-15)
    ko = soft_object_stiffness(grasp, 0.5)
    # the FD Jacobians carry ~1e-9 relative error into Ko
    np.testing.assert_allclose(ko, ko_hand, rtol=1e-6, atol=1e-6 * np.max(np.abs(ko)))
    np.testing.assert_allclose(ko, ko.T, atol=1e-9 * np.max(np.abs(ko)))


def test_internal_forces_gain_one_moment_per_contact() -> None:
    grasp = fixed_allegro()
    assert grasp.internal_force_basis().shape[1] == 3 * 3 - 6
    basis = soft_internal_force_basis(grasp)
    assert basis.shape == (12, 12 - 6)
    np.testing.assert_allclose(soft_grasp_map(grasp) @ basis, 0.0, atol=1e-12)


def test_large_torsional_compliance_is_the_point_contact() -> None:
    """c_τ → ∞: the pads carry no moment, Ko and the linear limit are the point model's."""
    grasp = fixed_allegro()
    ko_point = grasp.object_stiffness()
    ko_soft = soft_object_stiffness(grasp, 1e9)
    np.testing.assert_allclose(ko_soft, ko_point, rtol=1e-6, atol=1e-7 * np.max(np.abs(ko_point)))
    d = np.array([1.0, 0.0, 0.0, 0.0, 0.0, 0.0])
    alpha, _, wrenches = soft_linear_limit(grasp, d, torsion_mu=0.005, torsion_compliance=1e9)
    assert alpha == pytest.approx(solve_linear(grasp, d).alpha_max, rel=1e-6)
    assert np.max(np.abs(wrenches[:, 3])) < 1e-6


def test_soft_contacts_stiffen_torsion_and_their_limit_is_on_the_elliptic_cone() -> None:
    grasp = fixed_allegro()
    d = np.array([0.0, 0.0, 0.0, 0.0, 0.0, 1.0])  # a moment about z
    ko_point, ko_soft = grasp.object_stiffness(), soft_object_stiffness(grasp, 1.0)
    assert np.linalg.eigvalsh(ko_soft - ko_point)[0] > -1e-9  # adding pads only stiffens
    # γ = 1 cm, c_τ = 1 rad/(N·m): measured 0.0907 N·m against 0.0848 with point contacts
    alpha, k, wrenches = soft_linear_limit(grasp, d, torsion_mu=0.01, torsion_compliance=1.0)
    assert alpha == pytest.approx(0.090741, rel=1e-4)
    assert solve_linear(grasp, d).alpha_max == pytest.approx(0.084799, rel=1e-4)
    mu = [c.mu for c in grasp.contacts]
    margins = soft_friction_margin(wrenches, mu, 0.01)
    assert margins[k] == pytest.approx(0.0, abs=1e-9)
    assert np.all(margins >= -1e-9)


def test_stiff_pads_can_slip_in_torsion_under_the_weight() -> None:
    """c_τ = 0.05 rad/(N·m) with γ = 5 mm: the weight alone loads the middle finger's pad
    past its torsional limit (0.0215 N·m > γ-weighted capacity): α_max = 0."""
    grasp = fixed_allegro()
    alpha, k, _ = soft_linear_limit(grasp, np.eye(6)[5], torsion_mu=0.005, torsion_compliance=0.05)
    assert alpha == 0.0 and grasp.contacts[k].finger == "link_7.0_tip"


def test_elliptic_margin() -> None:
    # f_t = 0.6, m = 0.004 with μ = 1, γ = 0.01: ‖(0.6, 0.4)‖ = 0.7211; margin 1 − 0.7211
    m = soft_friction_margin([[0.6, 0.0, 1.0, 0.004]], 1.0, 0.01)
    assert m[0] == pytest.approx(1.0 - np.hypot(0.6, 0.4), abs=1e-12)


def test_planar_grasps_refuse_soft_contacts() -> None:
    with pytest.raises(InputError, match="spatial"):
        soft_grasp_map(paper(weight=False))


def test_soft_finger_study_rows_are_the_exact_solver() -> None:
    """The paper's soft-finger section: each row is the exact solver on the grasp with
    fixed contacts (point) or soft pads, the linear limit beside it (0.0907 N·m about z
    for γ = 1 cm, c_τ = 1, as above)."""
    d = np.eye(6)[5]
    point, pads = soft_finger_rows(allegro(3), [d], gamma=0.01, compliances=(1.0,))
    g = fixed_allegro()
    assert point.alpha_max == max_disturbance(g, d).alpha_max
    soft = g.replace(
        contacts=[
            dataclasses.replace(c, model="soft", torsional_friction=0.01, torsional_compliance=1.0)
            for c in g.contacts
        ]
    )
    assert pads.alpha_max == max_disturbance(soft, d).alpha_max
    assert pads.alpha_linear == pytest.approx(0.090741, rel=1e-4)
    text = render_soft_markdown([point, pads], "allegro", 0.01)
    assert f"| (0, 0, 0, 0, 0, 1) | {point.alpha_max:.4f} slip" in text


def _all_soft(grasp: Grasp, ctau: float, gamma: float = 0.01) -> Grasp:
    return grasp.replace(
        contacts=[
            dataclasses.replace(
                c, model="soft", torsional_friction=gamma, torsional_compliance=ctau
            )
            for c in grasp.contacts
        ]
    )


def test_soft_grasp_map_and_ko_of_the_grasp_match_the_hand_built_computation() -> None:
    """The Grasp with soft contacts (model = "soft"): its own G (6 × 4n) and Ko against the
    6 × 4n maps built by hand (FD Jacobians: Ko to 1e-6 relative, as above)."""
    grasp = fixed_allegro()
    g_hand, ko_hand = _by_hand(grasp, ctor=0.5)
    soft = _all_soft(grasp, 0.5)
    np.testing.assert_allclose(soft.grasp_map(), g_hand, atol=1e-15)
    ko = soft.object_stiffness()
    np.testing.assert_allclose(ko, ko_hand, rtol=1e-6, atol=1e-6 * np.max(np.abs(ko)))
    assert soft.internal_force_basis().shape == (12, 6)


def test_linear_solver_of_free_torsion_pads_is_the_point_model() -> None:
    """c_τ = 1e9 rad/(N·m): moments ~1e-9 N·m, α_max of the linear solver to 1e-6."""
    grasp = fixed_allegro()
    for d in np.eye(6):
        a = solve_linear(_all_soft(grasp, 1e9), d)
        b = solve_linear(grasp, d)
        assert a.alpha_max == pytest.approx(b.alpha_max, rel=1e-6)
        assert a.mode == b.mode


def test_mixed_rolling_point_and_soft_contacts_are_refused() -> None:
    from pingrasp.stability.rolling import make_model

    g = allegro(3)  # rolling 12 mm tips
    mixed = g.replace(
        contacts=[
            dataclasses.replace(c, model="soft", torsional_friction=0.01, tip_radius=0.0)
            if k == 0
            else c
            for k, c in enumerate(g.contacts)
        ]
    )
    with pytest.raises(InputError, match="rolling = false"):
        make_model(mixed)
