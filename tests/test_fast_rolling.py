"""The stacked rolling model equals its contact-by-contact original (issue 12, speed).

:meth:`RollingModel.evaluate`, :meth:`RollingModel.contact_forces` and
:meth:`RollingModel.reanchor` are stacked over the contacts; the ``*_reference`` methods are
the previous contact-by-contact implementations (each checked against finite differences
in tests/test_rolling.py). They must agree to round-off at perturbed states (anchored at
the rest state and at a moved state) and random loads, on every branch of the model: fixed
contacts (a rolling model with point tips kept fixed), exact planar rolling on a disc,
planar rolling on a box (the anchored scheme in the plane), 3D rolling on a sphere, on box
faces/edges and on cylinder sides/rims/caps, compliant tips, and coupled (mimic) joints.
The tolerance 1e-12 relative to the largest tangent entry is round-off for sums of ~20
products of O(1) factors (measured ≤ 4e-16); positions and frames are compared to 1e-14.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest
from canonical import allegro
from test_rolling import paper_tipped

from pingrasp.model.contact import contact_frame
from pingrasp.model.contact_kinematics import (
    contact_frames,
    frame_derivative,
    frame_derivatives,
    sphere_contact,
    sphere_contacts,
)
from pingrasp.model.objects import Box, Cylinder, Disc, Sphere
from pingrasp.stability.rolling import RollingModel

REL = 1e-12
POS = 1e-14


def _with_shape(make: Callable[[], RollingModel], shape: object) -> Callable[[], RollingModel]:
    def build() -> RollingModel:
        model = make()
        model.shape = shape  # type: ignore[assignment]  (the tangent is an identity anywhere)
        return model

    return build


MODELS: dict[str, Callable[[], RollingModel]] = {
    "allegro-3-sphere": lambda: RollingModel(allegro(3)),
    "allegro-4-compliant": lambda: RollingModel(allegro(4, compliance=1e-3)),
    "allegro-3-box-faces": _with_shape(lambda: RollingModel(allegro(3)), Box(0.06, 0.07, 0.08)),
    "allegro-3-box-edges": _with_shape(lambda: RollingModel(allegro(3)), Box(0.04, 0.05, 0.02)),
    "allegro-3-cylinder-side": _with_shape(lambda: RollingModel(allegro(3)), Cylinder(0.03, 0.2)),
    "allegro-3-cylinder-rim-cap": _with_shape(
        lambda: RollingModel(allegro(3)), Cylinder(0.03, 0.05)
    ),
    "paper-disc-exact": lambda: RollingModel(paper_tipped(1e-3)),
    "paper-disc-surface": lambda: RollingModel(paper_tipped(1e-2, "surface")),
    "paper-disc-compliant": lambda: RollingModel(paper_tipped(1e-3, compliance=(0.0, 1e-4))),
    "paper-box-planar": lambda: RollingModel(paper_tipped(1e-2, shape="box")),
    "paper-disc-3d": lambda: RollingModel(paper_tipped(1e-2, planar=False)),
    "paper-fixed-tips": lambda: RollingModel(paper_tipped(1e-2, rolling=False)),
    "paper-roll-all-points": lambda: RollingModel(paper_tipped(0.0), roll_all=True),
}


def _compare(model: RollingModel, seed: int) -> None:
    rng = np.random.default_rng(seed)
    rest = model.initial_state()
    for _ in range(3):
        moved = model.retract(rest, 1e-2 * rng.standard_normal(model.size))
        again = model.retract(moved, 1e-2 * rng.standard_normal(model.size))
        for state in (rest, moved, again):
            wrench = rng.standard_normal(6)
            fast = model.evaluate(state, wrench)
            ref = model.evaluate_reference(state, wrench)
            scale = float(np.max(np.abs(ref.T)))
            np.testing.assert_allclose(fast.r, ref.r, rtol=0, atol=REL * max(scale, 1.0))
            np.testing.assert_allclose(fast.T, ref.T, rtol=0, atol=REL * scale)
            np.testing.assert_allclose(fast.points, ref.points, rtol=0, atol=POS)
            np.testing.assert_allclose(
                model.contact_forces(state),
                model.contact_forces_reference(state),
                rtol=0,
                atol=REL * max(float(np.max(np.abs(state.phi))), 1.0),
            )
            a, b = model.reanchor(state).anchor, model.reanchor_reference(state).anchor
            assert a is not None and b is not None
            for name in ("tip_points", "object_points", "frames", "slip", "rotation"):
                np.testing.assert_allclose(getattr(a, name), getattr(b, name), rtol=0, atol=POS)
            np.testing.assert_allclose(a.tip_rotations, b.tip_rotations, rtol=0, atol=POS)


@pytest.mark.parametrize("name", list(MODELS))
def test_stacked_rolling_model_equals_the_reference(name: str) -> None:
    _compare(MODELS[name](), seed=11)


def test_stacked_rolling_model_with_coupled_joints(tmp_path: Path) -> None:
    """Mimic joints: the coupled joint and torque Hessians (contact by contact) in the
    stacked assembly."""
    from test_mimic import A1, B1, SQUEEZE, Q, tip_and_js, write_hand

    from pingrasp.model.fingers import FingerSpec
    from pingrasp.model.grasp import Grasp
    from pingrasp.model.hand import Hand
    from pingrasp.model.objects import Pose

    r = 5e-3
    hand = Hand.load(
        write_hand(tmp_path),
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
    assert model.coupled
    _compare(model, seed=5)


@pytest.mark.parametrize(
    "shape",
    [Disc(0.1), Sphere(0.05), Cylinder(0.05, 0.2), Box(0.1, 0.2, 0.3)],
    ids=["disc", "sphere", "cylinder", "box"],
)
def test_stacked_contact_kinematics_equal_the_scalar_ones(shape: object) -> None:
    """sphere_contacts / contact_frames / frame_derivatives against the scalar functions,
    at random centres around the shape (every feature of a box or cylinder is reached)."""
    rng = np.random.default_rng(3)
    ys = rng.uniform(-0.2, 0.2, size=(40, 3))
    if not isinstance(shape, Disc):  # normals along and near ±z (the frame's other axis)
        ys[:3] = [[0.0, 0.0, 0.3], [0.0, 0.0, -0.3], [1e-3, 0.0, 0.25]]
    many = sphere_contacts(shape, ys)  # type: ignore[arg-type]
    normals = many.normal
    frames = contact_frames(normals)
    grads = frame_derivatives(normals)
    for i, y in enumerate(ys):
        one = sphere_contact(shape, y)  # type: ignore[arg-type]
        np.testing.assert_allclose(many.point[i], one.point, rtol=0, atol=POS)
        np.testing.assert_allclose(many.normal[i], one.normal, rtol=0, atol=POS)
        assert many.distance[i] == pytest.approx(one.distance, abs=POS)
        np.testing.assert_allclose(
            many.normal_derivative[i], one.normal_derivative, rtol=0, atol=1e-12
        )
        np.testing.assert_allclose(frames[i], contact_frame(normals[i]), rtol=0, atol=POS)
        np.testing.assert_allclose(grads[i], frame_derivative(normals[i]), rtol=0, atol=1e-12)
