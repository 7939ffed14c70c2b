"""Tests of pingrasp.design.parameters: named grasp parameters, the re-aimed internal force."""

from __future__ import annotations

import math
import pickle
import time
from pathlib import Path

import numpy as np
import pytest
from canonical import FINGER1, FINGER2, INDEX, THUMB, allegro, paper

from pingrasp.design.parameters import (
    Parameterisation,
    WithBaseLoad,
    parse_parameter,
    task_base_load,
    valid_names,
)
from pingrasp.design.task import Task
from pingrasp.design.task_file import load_task
from pingrasp.exceptions import IKError, InputError, InternalForceError, UnknownNameError
from pingrasp.io.grasp_reader import load_grasp
from pingrasp.paper import build_paper_grasp
from pingrasp.paper import casestudy as cs

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
ANGLE1 = f"contact.{FINGER1}.angle"


@pytest.fixture(scope="module")
def fig4() -> Parameterisation:
    return Parameterisation(paper(weight=True), ["gain", ANGLE1, "rms_force"])


@pytest.mark.parametrize(
    "kp, angle, force", [(5.0, 0.0, 5.0), (2.0, 0.2, 5.0), (1.0, -0.4, 3.0), (8.0, 0.1, 9.0)]
)
def test_reproduces_the_paper_builder(
    fig4: Parameterisation, kp: float, angle: float, force: float
) -> None:
    # casestudy.paper_grasp moves contact 1 by IK from q1 and aims φ₀ along the chord with
    # the same magnitude: the general scheme must give the same grasp
    ours = fig4.apply([kp, angle, force])
    ref = cs.paper_grasp(kp=kp, contact_angle=angle, internal_force=force, hand=fig4.base.hand)
    # the same IK from the same start to the same targets (up to the round-off of the
    # other contact's target): equal to far below the IK tolerance (1e-10 m)
    np.testing.assert_allclose(ours.q, ref.q, atol=1e-12)
    for a, b in zip(ours.contacts, ref.contacts, strict=True):
        # φ₀ built two ways (projection vs chord): equal to round-off of 5 N forces
        np.testing.assert_allclose(a.preload, b.preload, atol=1e-12)
        np.testing.assert_allclose(a.point, b.point, atol=1e-12)
    np.testing.assert_array_equal(ours.gains, ref.gains)
    np.testing.assert_array_equal(ours.base_load, ref.base_load)


def test_base_values_and_the_unchanged_point_is_the_base(fig4: Parameterisation) -> None:
    np.testing.assert_allclose(fig4.base_values(), [5.0, 0.0, 5.0], atol=1e-15)
    same = fig4.apply(fig4.base_values())
    # an unmoved contact runs no IK: exactly the base configuration and forces
    np.testing.assert_array_equal(same.q, fig4.base.q)
    np.testing.assert_array_equal(same.preload_vector(), fig4.base.preload_vector())


def test_reaimed_force_is_internal_same_size_inside_the_cones() -> None:
    base = allegro(3)
    par = Parameterisation(base, [f"contact.{THUMB}.azimuth", f"contact.{INDEX}.elevation"])
    v0 = par.base_values()
    g = par.apply(v0 + np.array([0.08, -0.05]))
    phi = np.array([c.preload for c in g.contacts])
    phi_base = np.array([c.preload for c in base.contacts])
    # same size ‖φ₀‖/√n (scaled exactly)
    assert np.linalg.norm(phi) == pytest.approx(np.linalg.norm(phi_base), rel=1e-12)
    # in null(G): the net wrench is round-off of a few N
    assert np.max(np.abs(g.grasp_map() @ g.preload_vector())) < 1e-9
    assert np.all(g.cone_margins(g.preload_vector()) >= 0.0)
    # the moved contacts are where asked, the third keeps its point (IK tolerance 1e-10 m)
    p_thumb = g.shape.surface_params(g.contacts[0].point)
    assert p_thumb[0] == pytest.approx(v0[0] + 0.08, abs=1e-8)
    moved = {THUMB, INDEX}
    for c, cb in zip(g.contacts, base.contacts, strict=True):
        if c.finger not in moved:
            np.testing.assert_allclose(
                g.pose.transform_point(c.point), base.contact_points()[2], atol=1e-9
            )
            assert cb.finger == c.finger


def test_gains_most_specific_last_and_other_fields() -> None:
    base = paper(weight=False)
    names = ["gain.finger1_joint2", "gain", f"gain.{FINGER1}", "compliance", f"mu.{FINGER2}"]
    g = Parameterisation(base, names).apply([7.0, 2.0, 3.0, 0.004, 0.8])
    joints = base.hand.joint_names
    expected = {j: (3.0 if j.startswith("finger1") else 2.0) for j in joints}
    expected["finger1_joint2"] = 7.0
    np.testing.assert_array_equal(g.gains, [expected[j] for j in joints])
    for c in g.contacts:
        np.testing.assert_array_equal(c.compliance[[0, 2]], [0.004, 0.004])
    assert [c.mu for c in g.contacts] == [1.0, 0.8]
    np.testing.assert_array_equal(g.q, base.q)  # no contact parameter: no IK


def test_squeeze_scales_the_internal_force() -> None:
    base = paper(weight=False)
    par = Parameterisation(base, ["squeeze"])
    g = par.apply([8.0])
    np.testing.assert_allclose(
        [c.preload for c in g.contacts], [[0, 0, 8.0], [0, 0, 8.0]], atol=1e-15
    )
    g0 = par.apply([0.0])
    assert not np.any(g0.preload_vector())
    with pytest.raises(InputError, match="squeeze"):
        par.apply([-1.0])


def test_squeeze_is_the_mean_normal_force_as_in_grasp_files() -> None:
    """`squeeze` means the mean normal force everywhere; the RMS force is `rms_force`.

    allegro_sphere.toml is authored with squeeze = 3 N (three contacts whose internal force
    has tangential parts): its mean normal force is 3 N, its RMS contact force another."""
    base = load_grasp("allegro_sphere")
    par = Parameterisation(base, ["squeeze"])
    normals = np.array([c.preload[2] for c in base.contacts])
    # 1e-12 N: the file stores the authored floats (3 N = mean of three normal forces)
    assert par.base_values()[0] == pytest.approx(3.0, abs=1e-12)
    assert float(np.mean(normals)) == pytest.approx(3.0, abs=1e-12)
    rms = Parameterisation(base, ["rms_force"]).base_values()[0]
    assert abs(rms - 3.0) > 0.1  # ‖φ₀‖/√n of the same force (3.17 N): another number
    g = par.apply([6.0])
    # the same force, doubled: mean normal 6 N (round-off of a rescale of 3 N forces)
    assert np.mean([c.preload[2] for c in g.contacts]) == pytest.approx(6.0, abs=1e-12)
    np.testing.assert_allclose(g.preload_vector(), 2.0 * base.preload_vector(), atol=1e-12)
    with pytest.raises(InputError, match="squeeze"):  # one quantity, two measures
        Parameterisation(base, ["squeeze", "rms_force"])


def test_internal_force_outside_every_cone_is_an_error() -> None:
    # two contacts: null(G) is the chord; at α_Xc1 = 0.2 rad it makes ~0.1 rad with the
    # normal at contact 1, beyond a cone of μ = 0.05: no internal force fits
    par = Parameterisation(paper(weight=False), [ANGLE1, "mu"])
    with pytest.raises(InternalForceError):
        par.apply([0.2, 0.05])
    assert par.apply([0.0, 0.05]).contacts[0].mu == 0.05


def test_unreachable_is_an_ik_error_cached_per_process(fig4: Parameterisation) -> None:
    par = Parameterisation(fig4.base, [ANGLE1])
    with pytest.raises(IKError, match="reach"):
        par.apply([0.6])
    start = time.perf_counter()
    for _ in range(20):
        with pytest.raises(IKError):
            par.apply([0.6])
    # the failing IK (several restarts) is not run again: a generous bound, 20 cached
    # look-ups take microseconds each while one IK run takes milliseconds
    assert len(par._cache) == 1
    assert time.perf_counter() - start < 1.0


def test_picklable_without_its_cache(fig4: Parameterisation) -> None:
    fig4.apply([5.0, 0.1, 5.0])
    copy = pickle.loads(pickle.dumps(fig4))
    assert len(copy._cache) == 0 and copy.names == fig4.names
    a, b = copy.apply([5.0, 0.1, 5.0]), fig4.apply([5.0, 0.1, 5.0])
    np.testing.assert_array_equal(a.q, b.q)  # deterministic IK from the same start
    assert copy({"gain": 5.0, ANGLE1: 0.1, "rms_force": 5.0}).q.tolist() == a.q.tolist()


def test_pickle_leaves_the_meshes_home() -> None:
    par = Parameterisation(allegro(3), ["gain"])
    blob = pickle.dumps(par)
    # the Allegro visual meshes pickle to ~30 MB; the model and the grasp to ~70 kB
    assert len(blob) < 1_000_000
    copy = pickle.loads(blob)
    assert copy.base.hand.visual_model is None
    a, b = par.apply([2.0]), copy.apply([2.0])
    np.testing.assert_array_equal(a.contact_points(), b.contact_points())
    np.testing.assert_array_equal(a.hand_jacobian(), b.hand_jacobian())  # same model


def test_names_are_checked() -> None:
    base = paper(weight=False)
    with pytest.raises(UnknownNameError, match="did you mean 'gain'") as info:
        Parameterisation(base, ["gian"])
    assert ANGLE1 in info.value.valid
    with pytest.raises(UnknownNameError, match="contact parameter"):
        Parameterisation(base, [f"contact.{FINGER1}.height"])
    with pytest.raises(InputError, match="same quantity"):
        Parameterisation(base, [f"contact.{FINGER1}.0", ANGLE1])
    with pytest.raises(InputError, match="at least one"):
        Parameterisation(base, [])
    par = Parameterisation(base, ["gain"])
    with pytest.raises(InputError, match="values"):
        par.apply([1.0, 2.0])
    with pytest.raises(InputError, match="finite"):
        par.apply([math.nan])
    with pytest.raises(UnknownNameError):
        par({"gain": 1.0, "kp": 2.0})
    # dotted finger and joint names (Allegro) are matched whole
    a = allegro(3)
    p = parse_parameter(a, f"contact.{THUMB}.azimuth")
    assert (p.target, p.index) == (THUMB, 0)
    assert parse_parameter(a, "gain.joint_0.0").scope == "joint"
    assert parse_parameter(a, f"gain.{THUMB}").scope == "finger"
    assert f"contact.{INDEX}.elevation" in valid_names(a)


def test_task_file_is_the_papers_task() -> None:
    task = load_task(EXAMPLES / "paper_task.toml")
    ref = Task.paper()
    # waypoints written with 16 digits
    np.testing.assert_allclose(task.waypoints, ref.waypoints, atol=1e-15)
    assert task.names == ref.names and task.mass == ref.mass
    # directions normalised from rounded waypoints: equal to a few ulps
    np.testing.assert_allclose(task.unique_directions(), ref.unique_directions(), atol=1e-15)
    np.testing.assert_array_equal(task_base_load(task), [0.0, -9.81, 0.0, 0.0, 0.0, 0.0])
    np.testing.assert_array_equal(load_task("paper_task").waypoints, task.waypoints)  # shipped


def test_task_file_errors(tmp_path: Path) -> None:
    f = tmp_path / "t.toml"
    f.write_text("mass = 1.0\nwaypints = 1\n")
    with pytest.raises(UnknownNameError, match="waypoints"):
        load_task(f)
    f.write_text(
        "mass = -1.0\n[[waypoints]]\nposition = [0.0, 0.0]\n[[waypoints]]\nposition = [1.0, 0.0]\n"
    )
    with pytest.raises(InputError, match="mass"):
        load_task(f)
    f.write_text(
        "mass = 1.0\ngravity = [0.0, 0.0, -9.81]\n[[waypoints]]\nposition = [0.0, 0.0]\n"
        "[[waypoints]]\nposition = [1.0, 0.0]\n"
    )
    with pytest.raises(InputError, match="gravity"):
        load_task(f)


def test_with_base_load_replaces_the_weight() -> None:
    wrap = WithBaseLoad(build_paper_grasp, (0.0, -4.0, 0.0, 0.0, 0.0, 0.0), 0.5)
    g = pickle.loads(pickle.dumps(wrap))({"weight": False})
    np.testing.assert_array_equal(g.base_load, [0.0, -4.0, 0.0, 0.0, 0.0, 0.0])
    assert g.mass == 0.5
