"""Torque limits (issue 15 item 4): URDF effort, [grasp.effort], mode torque_limit.

The servo torque is ``τ = kp (q_ref ⊖ q)``; a limit ``τ̄`` is reached at exactly
``τ̄ / kp`` of servo deflection. The checks below read the deflection from each result's
configuration ``q`` (not from the solver's diagnostics) and, for the linear model, the
torque from the result's contact forces ``J_cᵀ φ`` (statics), an independent computation.
"""

from __future__ import annotations

import tomllib
from pathlib import Path

import numpy as np
import pytest
from canonical import allegro

from pingrasp.exceptions import InputError, UnknownNameError
from pingrasp.io.grasp_reader import grasp_from_dict
from pingrasp.io.grasp_writer import grasp_to_dict
from pingrasp.model.hand import Hand
from pingrasp.model.torque import (
    UNLIMITED,
    preload_torques,
    reference_configuration,
    torque_limits,
    urdf_effort_limits,
)
from pingrasp.paper.casestudy import paper_grasp
from pingrasp.stability.equilibrium import solve_equilibrium
from pingrasp.stability.incremental import solve_incremental
from pingrasp.stability.linear import solve_linear

PLUS_X = np.array([1.0, 0.0, 0.0, 0.0, 0.0, 0.0])
KP = 5.0  # the paper's gain [N·m/rad]
#: finger1_joint1 holds 1.366 N·m at rest and needs 1.70 N·m where the linear model slips
#: along +x (no weight): a limit of 1.5 N·m is reached first in every solver
EFFORT = 1.5
EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def _limited(effort: float = EFFORT):
    grasp = paper_grasp(weight=False)
    return grasp, grasp.replace(effort=np.array([effort] + [np.nan] * 5))


def test_urdf_effort_is_read():
    # the shipped planar hand declares effort="5.0" on every joint
    hand = Hand.load("planar_two_finger")
    np.testing.assert_array_equal(urdf_effort_limits(hand), np.full(6, 5.0))


def test_effort_zero_means_unlimited(tmp_path):
    # URDF convention (urdfdom writes effort 0 when none is given): 0 = no limit; and a
    # hand without limits gives the same results as before (bit-identical)
    text = (EXAMPLES.parent / "urdf" / "planar_two_finger.urdf").read_text()
    path = tmp_path / "planar_two_finger.urdf"
    path.write_text(text.replace('effort="5.0"', 'effort="0"'))
    hand = Hand.load(path)
    assert np.all(np.isinf(urdf_effort_limits(hand)))
    free = paper_grasp(hand=hand)
    assert np.all(np.isinf(torque_limits(free)))
    shipped = paper_grasp()
    for solve in (solve_equilibrium, solve_linear):
        a, b = solve(free, PLUS_X), solve(shipped, PLUS_X)
        assert a.alpha_max == b.alpha_max and a.mode == b.mode


def test_huge_effort_is_unlimited(tmp_path):
    text = (EXAMPLES.parent / "urdf" / "planar_two_finger.urdf").read_text()
    path = tmp_path / "planar_two_finger.urdf"
    path.write_text(text.replace('effort="5.0"', f'effort="{10 * UNLIMITED:g}"'))
    assert np.all(np.isinf(urdf_effort_limits(Hand.load(path))))


@pytest.mark.parametrize("solve", [solve_equilibrium, solve_linear])
def test_torque_limit_at_effort_over_kp(solve):
    grasp, limited = _limited()
    before = solve(grasp, PLUS_X)
    after = solve(limited, PLUS_X)
    assert before.mode in ("slip", "separation")
    assert after.mode == "torque_limit"
    assert after.limiting_joint == "finger1_joint1"
    assert 0 < after.alpha_max < before.alpha_max
    # servo deflection at the limit, from the result's q: exactly effort / kp (the exact
    # solver locates the event to its tolerance 1e-8 relative in α; the linear one is
    # closed form, round-off)
    q_ref = reference_configuration(limited)
    deflection = limited.hand.difference(after.q, q_ref)[0]
    assert deflection == pytest.approx(EFFORT / KP, rel=1e-7)
    assert after.diagnostics["torque_limit"]["limit"] == EFFORT


def test_linear_torque_limit_from_statics():
    # independent of the joint deflection: τ = J_cᵀ φ from the result's forces
    _, limited = _limited()
    res = solve_linear(limited, PLUS_X)
    tau = limited.hand_jacobian().T @ res.contact_forces.ravel()
    assert tau[0] == pytest.approx(EFFORT, rel=1e-12)
    assert np.all(np.abs(tau[1:]) <= 5.0)


def test_incremental_torque_limit_in_its_bracket():
    # Algorithm 1 stops at the first step past the limit: the deflection at the last
    # accepted step is below effort/kp, one step more is above (bracket of one step)
    grasp, limited = _limited()
    res = solve_incremental(limited, PLUS_X, step=0.01)
    assert res.mode == "torque_limit" and res.limiting_joint == "finger1_joint1"
    q_ref = reference_configuration(limited)
    held = KP * limited.hand.difference(res.q, q_ref)[0]
    assert held <= EFFORT < res.diagnostics["torque_limit"]["torque"]
    assert res.alpha_max < solve_incremental(grasp, PLUS_X, step=0.01).alpha_max
    # the exact limit lies within one load step (plus the O(step) error of the method)
    exact = solve_equilibrium(limited, PLUS_X).alpha_max
    assert abs(res.alpha_max - exact) < 0.1


def test_preload_above_a_limit_is_refused():
    grasp = paper_grasp(weight=False)
    tau0 = preload_torques(grasp)[0]  # 1.366 N·m
    with pytest.raises(InputError, match=r"finger1_joint1.*1\.366 N·m.*limit of 1 N·m") as err:
        grasp.replace(effort=np.array([1.0] + [np.nan] * 5))
    assert err.value.field == "effort.finger1_joint1"
    assert tau0 > 1.0


def test_lifted_limit():
    grasp = paper_grasp(weight=False)
    lifted = grasp.replace(effort=np.full(6, np.inf))
    assert np.all(np.isinf(torque_limits(lifted)))


def _paper_file() -> dict:
    return tomllib.loads((EXAMPLES / "paper_planar.toml").read_text())


def test_grasp_file_effort_table(tmp_path):
    data = _paper_file()
    data["grasp"]["effort"] = {"finger1_joint1": EFFORT, "finger2_joint3": float("inf")}
    grasp = grasp_from_dict(data, EXAMPLES)
    limits = torque_limits(grasp)
    assert limits[0] == EFFORT and np.isinf(limits[5]) and limits[1] == 5.0
    # written and read back: the same limits (a lifted one written as 1e30)
    again = grasp_from_dict(grasp_to_dict(grasp, base_dir=EXAMPLES), EXAMPLES)
    np.testing.assert_array_equal(torque_limits(again), limits)


@pytest.mark.parametrize(
    ("table", "error", "field"),
    [
        ({"nope": 1.0}, UnknownNameError, "grasp.effort.nope"),
        ({"finger1_joint1": -1.0}, InputError, "grasp.effort.finger1_joint1"),
        ({"finger1_joint1": "a"}, InputError, "grasp.effort.finger1_joint1"),
        ({"finger1_joint1": 0.5}, InputError, "grasp.effort.finger1_joint1"),  # preload
        (3.0, InputError, "grasp.effort"),
    ],
)
def test_grasp_file_bad_effort(table, error, field):
    data = _paper_file()
    data["grasp"]["effort"] = table
    with pytest.raises(error) as err:
        grasp_from_dict(data, EXAMPLES)
    assert err.value.field == field


def test_allegro_rolling_tips_torque_limit():
    # a 3D hand with rolling 12 mm tip spheres: the thumb's joint_14.0 (the largest preload
    # torque, 0.270 N·m) limited to 1.3 times its preload torque; pushing along +x it is
    # reached before any contact slips, in the exact and the linear model, at effort / kp
    grasp = allegro(3)
    tau0 = preload_torques(grasp)
    i = grasp.hand.joint_names.index("joint_14.0")
    assert int(np.argmax(np.abs(tau0))) == i
    effort = np.full(grasp.hand.nv, np.nan)
    effort[i] = 1.3 * abs(tau0[i])
    limited = grasp.replace(effort=effort)
    q_ref = reference_configuration(limited)
    d = np.array([1.0, 0.0, 0.0, 0.0, 0.0, 0.0])
    for solve, rel in ((solve_equilibrium, 1e-7), (solve_linear, 1e-9)):
        before, after = solve(grasp, d), solve(limited, d)
        assert before.mode == "slip"
        assert after.mode == "torque_limit" and after.limiting_joint == "joint_14.0"
        assert after.alpha_max < before.alpha_max
        deflection = abs(limited.hand.difference(after.q, q_ref)[i])
        assert deflection == pytest.approx(effort[i] / limited.gains[i], rel=rel)
