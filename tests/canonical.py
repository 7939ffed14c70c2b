"""Canonical grasps shared by the tests: the paper's planar grasp and Allegro sphere grasps.

Import from a test file as ``from canonical import paper, allegro`` (pytest's default
``prepend`` import mode puts ``tests/`` on ``sys.path`` because it has no ``__init__.py``).

Every builder is cached (``functools.cache``): loading a hand costs ~50 ms and an
Allegro IK solve more. The returned objects are frozen ``Grasp`` / shared ``Hand`` objects:
derive variants with ``grasp.replace(...)``, never mutate them. Arguments must be hashable
(use tuples, not lists).

Allegro right hand (example-robot-data): the palm faces +x, the fingers point +z, the thumb
sits on the +y side. The sphere grasps below were found by optimisation near mid-range
joints: each fingertip sphere (radius 0.012 m) touches a sphere of radius 0.035 m centred
at C along the unit direction u, i.e. the contact point is C + 0.035 u and the tip centre
C + 0.047 u. With kp = 3 N·m/rad and a 3 N squeeze they are stable at rest (docs/model.md: the
thumb-index-middle grasp is unstable at rest below kp ≈ 1.5 N·m/rad).
"""

from __future__ import annotations

import functools
import math
from typing import NamedTuple

import numpy as np

from pingrasp.model.fingers import Finger
from pingrasp.model.grasp import Grasp
from pingrasp.model.hand import Hand
from pingrasp.model.objects import Disc, Pose, Sphere
from pingrasp.paper.casestudy import PAPER_CENTRE, PAPER_FINGERS, PAPER_Q, paper_grasp

PLANAR = "planar_two_finger"
ALLEGRO = "allegro_right_hand"
FINGER1, FINGER2 = "finger1_tip", "finger2_tip"
THUMB, INDEX, MIDDLE, RING = "link_15.0_tip", "link_3.0_tip", "link_7.0_tip", "link_11.0_tip"

SPHERE_RADIUS = 0.035
ALLEGRO_TIP_RADIUS = 0.012
ALLEGRO_GRAVITY = (0.0, 0.0, -9.81)
ALLEGRO_MASS = 0.1
ALLEGRO_MU = 0.8

SPHERE_CENTRE = {
    3: (0.091, 0.041, 0.024),
    4: (0.090, 0.005, 0.018),
}
SPHERE_DIRS: dict[int, dict[str, tuple[float, float, float]]] = {
    3: {
        THUMB: (-0.042, 0.528, -0.848),
        INDEX: (-0.052, 0.183, 0.982),
        MIDDLE: (0.102, -0.903, 0.418),
    },
    4: {
        THUMB: (-0.160, 0.812, -0.562),
        INDEX: (0.119, 0.883, 0.453),
        MIDDLE: (0.024, -0.112, 0.993),
        RING: (0.119, -0.975, 0.188),
    },
}


@functools.cache
def planar_hand() -> Hand:
    """The paper's planar two-finger hand (shared, do not mutate)."""
    return Hand.load(PLANAR)


@functools.cache
def allegro_hand() -> Hand:
    """The Allegro right hand (shared, do not mutate)."""
    return Hand.load(ALLEGRO)


def mid_range(hand: Hand) -> np.ndarray:
    """Half-closed hand: every joint at the middle of its range, shape (nq,)."""
    return hand.from_tangent(0.5 * (hand.lower_limits + hand.upper_limits))


class IndexTip(NamedTuple):
    """The Allegro index tip sphere held still at mid-range, for closed-form rolling tests."""

    hand: Hand
    q: np.ndarray  # mid-range configuration, (nq,)
    finger: Finger
    r: float  # tip radius [m]
    p: np.ndarray  # tip centre, world [m], (3,)
    n0: np.ndarray  # the inward normal of the object at the start, (3,)
    axis: np.ndarray  # a unit tangent axis at the start (the rolling axis), (3,)


def index_tip() -> IndexTip:
    """The fixed index tip and a contact normal and tangent axis of the rolling tests."""
    hand = allegro_hand()
    q = mid_range(hand)
    finger = hand.finger(INDEX)
    n0 = np.array([0.2, 0.9, -0.3]) / np.linalg.norm([0.2, 0.9, -0.3])
    axis = np.cross(n0, [0.3, -0.2, 0.5])
    axis /= np.linalg.norm(axis)
    return IndexTip(hand, q, finger, finger.tip_radius, hand.tip_center(q, finger), n0, axis)


def sphere_params(u: tuple[float, float, float]) -> tuple[float, float]:
    """Sphere surface parameters (azimuth, elevation) [rad] of the direction u."""
    ux, uy, uz = u
    return (math.atan2(uy, ux), math.asin(uz / math.sqrt(ux * ux + uy * uy + uz * uz)))


def unit(u: tuple[float, float, float]) -> np.ndarray:
    """u / |u|, shape (3,)."""
    v = np.asarray(u, dtype=float)
    return v / np.linalg.norm(v)


@functools.cache
def paper(
    kp: float = 5.0,
    compliance: float | tuple[float, float] = 0.0,
    weight: bool = True,
    contact_angle: float = 0.0,
    internal_force: float = 5.0,
    mu: float = 1.0,
) -> Grasp:
    """The paper's case-study grasp or a variant (see ``pingrasp.paper.casestudy.paper_grasp``)."""
    return paper_grasp(
        kp=kp,
        compliance=compliance,
        weight=weight,
        contact_angle=contact_angle,
        internal_force=internal_force,
        mu=mu,
        hand=planar_hand(),
    )


@functools.cache
def allegro(
    n_fingers: int = 3,
    kp: float = 3.0,
    squeeze: float = 3.0,
    weight: bool = True,
    compliance: float = 0.0,
) -> Grasp:
    """Allegro fingertip grasp of a 35 mm sphere, placed by IK from the half-closed hand.

    Args:
        n_fingers: 3 (thumb, index, middle) or 4 (and ring).
        kp: gain of every joint [N·m/rad].
        squeeze: internal force (mean normal component) [N].
        weight: include the weight of the 0.1 kg sphere (gravity along −z).
        compliance: isotropic fingertip compliance [m/N].
    """
    if n_fingers not in SPHERE_DIRS:
        raise ValueError(f"n_fingers: expected 3 or 4, got {n_fingers}")
    hand = allegro_hand()
    return Grasp.from_contact_points(
        hand,
        Sphere(SPHERE_RADIUS),
        Pose(np.asarray(SPHERE_CENTRE[n_fingers]), np.eye(3)),
        {f: sphere_params(u) for f, u in SPHERE_DIRS[n_fingers].items()},
        q_start=mid_range(hand),
        gains=kp,
        mu=ALLEGRO_MU,
        squeeze=squeeze,
        compliance=compliance,
        mass=ALLEGRO_MASS,
        gravity=list(ALLEGRO_GRAVITY) if weight else None,
        name=f"allegro-{n_fingers}",
    )


@functools.cache
def paper_in_3d(weight: bool = False, object_dofs: tuple[int, ...] | None = (0, 1, 5)) -> Grasp:
    """The paper's planar grasp analysed as a spatial one (3D contacts, kp = 5, φ₀ = 5 N).

    ``object_dofs=(0, 1, 5)`` holds the object in the plane; ``None`` frees all six motions
    (then two point contacts leave the rotation about their line unresisted).
    """
    return Grasp.from_configuration(
        planar_hand(),
        PAPER_Q,
        Disc(0.1),
        Pose(PAPER_CENTRE, np.eye(3)),
        PAPER_FINGERS,
        planar=False,
        object_dofs=object_dofs,
        preload=[[0, 0, 5], [0, 0, 5]],
        gains=5.0,
        mass=1.0,
        gravity=[0.0, -9.81, 0.0] if weight else None,
    )
