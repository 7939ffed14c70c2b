"""Tests of pingrasp.design.task: the paper's task as data, Table II, the time scaling."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pingrasp.design.task import PROFILES, Task
from pingrasp.exceptions import InputError, UnknownNameError
from pingrasp.paper import PAPER_TABLE_II
from pingrasp.paper import casestudy as cs

S = math.sqrt(0.5)


def test_accelerations_are_eq22_in_order() -> None:
    # the paper lists, per segment, the acceleration at the beginning then at the end, and
    # Eq. 22 repeats that list: exact equality (the directions are built from sqrt(0.5))
    task = Task.paper()
    np.testing.assert_allclose(task.accelerations(), cs.TASK_DIRECTIONS[:, :2], atol=1e-15)
    assert task.phases()[0] == ("OA", "beginning")
    assert [p for _, p in task.phases()] == ["beginning", "end"] * 3


def test_disturbances_are_minus_m_a_and_the_set_of_eq22() -> None:
    task = Task.paper()
    d = task.disturbance_directions()
    assert d.shape == (6, 3)
    np.testing.assert_allclose(d[:, :2], -task.accelerations(), atol=0)
    np.testing.assert_array_equal(d[:, 2], 0.0)
    # d'Alembert: the beginning of [OA] (accelerating along (−1, −1)/√2) pushes the object
    # along (1, 1)/√2 in the hand
    np.testing.assert_allclose(d[0], [S, S, 0.0], atol=1e-15)
    # as a set, the disturbances are exactly Eq. 22 (each segment's pair is ± a)
    for row in cs.TASK_DIRECTIONS:
        assert np.min(np.linalg.norm(d - row, axis=1)) < 1e-15
    np.testing.assert_allclose(task.unique_directions(), d, atol=0)  # all six are distinct
    # the waypoints follow the accelerations: O→A along (−1, −1)/√2 etc.
    segs = task.segments
    assert [s.name for s in segs] == ["OA", "AB", "BC"]
    np.testing.assert_allclose(segs[0].direction, [-S, -S], atol=1e-15)
    np.testing.assert_allclose(segs[1].direction, [-1.0, 0.0], atol=1e-15)
    np.testing.assert_allclose(segs[2].direction, [-S, S], atol=1e-15)


def test_table_ii_is_paper_table_i_over_m_with_this_reading() -> None:
    task = Task.paper()
    dirs = task.disturbance_directions()
    idx = [int(np.argmin(np.linalg.norm(cs.TASK_DIRECTIONS - d, axis=1))) for d in dirs]
    paper_w = np.hypot(cs.PAPER_TABLE_I[:, 1], cs.PAPER_TABLE_I[:, 2])
    limits = task.acceleration_limits(paper_w[idx])
    # the paper prints 3 decimals of Table I's components and of Table II: rounding of
    # 0.0005 per component, times √2 for the diagonal directions, gives < 1.5e-3
    np.testing.assert_allclose(limits, PAPER_TABLE_II, atol=1.5e-3)
    # the opposite reading (beginning and end swapped) is off by more than 0.1 m/s²
    swapped = limits.reshape(3, 2)[:, ::-1].ravel()
    assert np.max(np.abs(swapped - PAPER_TABLE_II)) > 0.1


def test_acceleration_limits_divide_by_the_mass() -> None:
    task = Task.paper(mass=2.0)
    alpha = np.array([1.0, 2.0, 3.0, 4.0, 5.0, 6.0])
    np.testing.assert_allclose(task.acceleration_limits(alpha), alpha / 2.0, rtol=1e-15)
    with pytest.raises(InputError, match="alpha_max"):
        task.acceleration_limits([1.0, 2.0])
    with pytest.raises(InputError, match="alpha_max"):
        task.acceleration_limits([-1.0, 2.0, 3.0, 4.0, 5.0, 6.0])


@pytest.mark.parametrize("profile", PROFILES)
@pytest.mark.parametrize("safety", [1.0, 0.8])
def test_time_scaling_respects_the_limits_and_is_rest_to_rest(profile: str, safety: float) -> None:
    task = Task.paper(lengths=(0.2, 0.3, 0.25))
    limits = np.array([0.48, 0.35, 0.28, 0.30, 0.35, 0.48])
    traj = task.time_scale(limits, profile, safety)
    sample = traj.sample(20001)
    t = sample["t"]
    acc = np.linalg.norm(sample["acceleration"], axis=1)
    # the phase's own limit: the beginning's while speeding up, the end's while braking
    seg = sample["segment"]
    expected = safety * np.where(sample["braking"], limits[2 * seg + 1], limits[2 * seg])
    np.testing.assert_allclose(sample["limit"], expected, rtol=1e-15)
    assert np.all(acc <= expected * (1 + 1e-12))  # relative round-off only
    # the fastest profile of its kind uses the full limit (at the peak of each phase)
    for i in range(3):
        for braking in (False, True):
            sel = (seg == i) & (sample["braking"] == braking)
            limit = safety * limits[2 * i + int(braking)]
            # a 20001-sample grid resolves the half-sine peak to ~1e-6 relative
            np.testing.assert_allclose(acc[sel].max(), limit, rtol=1e-5)
    # rest at every waypoint, exactly on it
    tw = traj.waypoint_times
    at = np.searchsorted(t, tw)
    np.testing.assert_allclose(t[at], tw, atol=0)
    np.testing.assert_allclose(sample["speed"][at], 0.0, atol=1e-12)
    np.testing.assert_allclose(sample["position"][at], task.waypoints, atol=1e-12)
    # consistency: the speed is the integral of the acceleration along each segment
    # (trapezoid rule, dt ≈ 1e-4 s: the half-sine error is O(dt² jerk), the bang-bang
    # switches cost ≤ dt·Δa/2 ≈ 5e-5 m/s each)
    acc_along = sample["acceleration_along"]
    for i in range(3):
        sel = np.flatnonzero(seg == i)
        ts, a = t[sel], acc_along[sel]
        v_int = np.concatenate([[0.0], np.cumsum(0.5 * np.diff(ts) * (a[1:] + a[:-1]))])
        np.testing.assert_allclose(v_int, sample["speed"][sel], atol=2e-4)


def test_durations_closed_form() -> None:
    task = Task(np.array([[0.0, 0.0], [1.0, 0.0]]), mass=1.0)
    a1, a2 = 2.0, 0.5
    bang = task.time_scale([a1, a2], "bang-bang")
    # bang-bang: L = v²/2 (1/a1 + 1/a2) → v = sqrt(2 L / (1/a1 + 1/a2)), T = v (1/a1 + 1/a2)
    v = math.sqrt(2.0 / (1 / a1 + 1 / a2))
    assert bang.duration == pytest.approx(v * (1 / a1 + 1 / a2), rel=1e-14)
    sine = task.time_scale([a1, a2], "sine")
    assert sine.duration / bang.duration == pytest.approx(math.sqrt(math.pi / 2), rel=1e-14)
    safe = task.time_scale([a1, a2], "bang-bang", safety=0.25)
    assert safe.duration == pytest.approx(2.0 * bang.duration, rel=1e-14)  # T ∝ 1/√a


def test_time_scale_validation() -> None:
    task = Task.paper()
    good = [1.0] * 6
    with pytest.raises(InputError, match="segment AB \\(end\\)"):
        task.time_scale([1.0, 1.0, 1.0, 0.0, 1.0, 1.0])
    with pytest.raises(InputError, match="safety"):
        task.time_scale(good, safety=0.0)
    with pytest.raises(InputError, match="safety"):
        task.time_scale(good, safety=1.5)
    with pytest.raises(UnknownNameError, match="profile"):
        task.time_scale(good, profile="trapezoid")
    with pytest.raises(InputError, match="limits"):
        task.time_scale(good[:4])


def test_task_validation_and_spatial_tasks() -> None:
    with pytest.raises(InputError, match="coincide"):
        Task(np.array([[0.0, 0.0], [0.0, 0.0]]), mass=1.0)
    with pytest.raises(InputError, match="mass"):
        Task(np.array([[0.0, 0.0], [1.0, 0.0]]), mass=0.0)
    with pytest.raises(InputError, match="waypoints"):
        Task(np.array([0.0, 1.0]), mass=1.0)
    task = Task(np.array([[0, 0, 0], [0, 0, 1.0]]), mass=1.0, gravity=np.array([0, 0, -9.81]))
    d = task.disturbance_directions()
    np.testing.assert_allclose(d, [[0, 0, -1, 0, 0, 0], [0, 0, 1, 0, 0, 0]], atol=0)
    np.testing.assert_allclose(task.weight(), [0, 0, -9.81], atol=0)
