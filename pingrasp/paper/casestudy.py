"""The paper's case study (Section IV; docs/model.md "The paper's case study") as Python.

Planar hand ``planar_two_finger``, disc of radius 0.1 m centred at (0, 0.2732) m, μ = 1,
φ₀ = (0, 5) N per contact, kp = 5 N·m/rad on every joint, mass 1 kg with gravity along −y.
:func:`paper_grasp` builds it, and the variants the paper sweeps (contact 1 moved on the
disc, other gains, fingertip compliance, weight on or off).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..constants import STANDARD_GRAVITY
from ..model.grasp import Contact, Grasp
from ..model.hand import Hand
from ..model.objects import Disc, Pose

Array = NDArray[np.float64]

#: Joint configuration of the paper's grasp, fingers 1 then 2 [rad].
PAPER_Q = np.array(
    [-math.pi / 6, math.pi / 6, math.pi / 6, math.pi / 6, -math.pi / 6, -math.pi / 6]
)
#: Disc centre [m] (tips at (±0.1, 0.1 + 0.1·√3)).
PAPER_CENTRE = np.array([0.0, 0.1 + 0.1 * math.sqrt(3.0), 0.0])
PAPER_RADIUS = 0.1
PAPER_MASS = 1.0
GRAVITY = STANDARD_GRAVITY
#: Fingers in contact: contact 1 = right finger, contact 2 = left finger.
PAPER_FINGERS = ("finger1_tip", "finger2_tip")
_S = math.sqrt(0.5)
#: The six task directions of Eq. 22, in docs/model.md's order, ``(Fx, Fy, Mz)``.
TASK_DIRECTIONS = np.array(
    [
        [-_S, -_S, 0.0],
        [_S, _S, 0.0],
        [-1.0, 0.0, 0.0],
        [1.0, 0.0, 0.0],
        [-_S, _S, 0.0],
        [_S, -_S, 0.0],
    ]
)
#: The paper's Table I: (ΔEmin [mJ], Wx [N], Wy [N]) per task direction.
PAPER_TABLE_I = np.array(
    [
        [0.706, -0.248, -0.248],
        [0.429, 0.339, 0.339],
        [0.761, -0.280, 0.0],
        [0.761, 0.280, 0.0],
        [0.429, -0.339, 0.339],
        [0.706, 0.248, -0.248],
    ]
)


def paper_hand() -> Hand:
    """The planar two-finger hand of the paper (shipped URDF)."""
    return Hand.load("planar_two_finger")


def paper_grasp(
    kp: float = 5.0,
    compliance: float | tuple[float, float] = 0.0,
    weight: bool = True,
    contact_angle: float = 0.0,
    internal_force: float = 5.0,
    mu: float = 1.0,
    hand: Hand | None = None,
    q: Array | None = None,
) -> Grasp:
    """The paper's grasp, or a variant of it.

    Args:
        kp: gain of every joint [N·m/rad].
        compliance: fingertip compliance [m/N], isotropic or ``(cs_t, cs_n)``.
        weight: include the 1 kg weight (gravity along −y).
        contact_angle: α_Xc1, the angle of contact 1 on the disc from the horizontal
            through the centre, counter-clockwise positive [rad]; 0 is the paper's grasp.
            Finger 1 is re-solved by IK from q₁ (minimum joint change) and the internal
            force is re-aimed along the line between the contacts with the same magnitude.
        internal_force: magnitude of each contact's internal force [N] (the paper's
            φ₀ = (0, 5) N per contact: 5 N).
        mu: friction coefficient.
        hand: reuse an already loaded hand.
        q: the IK solution :func:`contact_one_configuration` returns for
            ``contact_angle`` (a cached one; default: solved here). Only used when
            ``contact_angle`` is not 0.

    Raises:
        IKError: contact 1 cannot be reached at that angle.
    """
    hand = hand or paper_hand()
    disc = Disc(PAPER_RADIUS)
    pose = Pose(PAPER_CENTRE, np.eye(3))
    common: dict[str, Any] = dict(
        gains=kp,
        mu=mu,
        compliance=compliance,
        mass=PAPER_MASS,
        gravity=[0.0, -GRAVITY, 0.0] if weight else None,
    )
    if contact_angle == 0.0:
        return Grasp.from_configuration(
            hand,
            PAPER_Q,
            disc,
            pose,
            PAPER_FINGERS,
            preload=[[0.0, internal_force], [0.0, internal_force]],
            name="paper",
            **common,
        )
    if q is None:
        q = contact_one_configuration(hand, contact_angle)
    grasp = Grasp.from_configuration(hand, q, disc, pose, PAPER_FINGERS, **common)
    return grasp.replace(contacts=_aim_along_chord(grasp, internal_force), name="paper")


def contact_one_configuration(hand: Hand, contact_angle: float) -> Array:
    """The joints with contact 1 at α_Xc1 = ``contact_angle`` [rad], contact 2 kept.

    The IK of :meth:`Grasp.from_contact_points` (tip centres one tip radius outside the
    disc at the two points, minimum joint change from :data:`PAPER_Q`, tolerance 1e-10 m),
    done apart so that callers can cache it: it depends on the angle only, not on the
    gains, compliance, μ, weight or internal force.

    Returns:
        The configuration, shape (nq,).

    Raises:
        IKError: contact 1 cannot be reached at that angle.
    """
    disc = Disc(PAPER_RADIUS)
    pose = Pose(PAPER_CENTRE, np.eye(3))
    targets = {}
    for name, angle in ((PAPER_FINGERS[0], contact_angle), (PAPER_FINGERS[1], math.pi)):
        p_o, n_o = disc.surface_point([angle])
        targets[name] = pose.transform_point(p_o - hand.finger(name).tip_radius * np.asarray(n_o))
    q0 = hand.check_configuration(PAPER_Q, "q_start")
    return hand.solve_ik(targets, q0, tol=1e-10)


def _aim_along_chord(grasp: Grasp, force: float) -> list[Contact]:
    """Contacts with internal forces of magnitude ``force`` [N] along the line between them."""
    import dataclasses

    points = grasp.contact_points()
    frames = grasp.contact_frames()
    u = points[1] - points[0]
    u /= np.linalg.norm(u)
    pushes = (u, -u)
    return [
        dataclasses.replace(c, preload=force * (frames[k].T @ pushes[k]))
        for k, c in enumerate(grasp.contacts)
    ]
