"""Fingers: the kinematic chains of a hand, fingertip detection and tip geometry.

A finger is a chain from the hand root to a fingertip frame (:class:`Finger`); users may
name the tips (:class:`FingerSpec`), else :func:`tip_frames` finds one per terminal joint.
:func:`hand_roots` finds the hands inside a bigger robot (at least two finger chains below a
link). The tip of a finger is a sphere (radius and centre read from its collision
geometry when there is one).
"""

from __future__ import annotations

import re
from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from ..exceptions import FingerDetectionError, InputError, UnknownNameError
from .tips import TipEstimate, round_tip, tip_estimate
from .urdf import actuated_names, frame_ancestors

Array = NDArray[np.float64]


#: A chain of more joints than this is not a finger: a model without ``root_link`` whose
#: chains are longer is a whole robot, and loading it asks for a root link.
MAX_FINGER_JOINTS = 6


@dataclass(frozen=True)
class Finger:
    """One finger: a kinematic chain from the hand root to a fingertip frame.

    Attributes:
        name: finger name (the tip frame name unless the user named it).
        tip_frame: name of the Pinocchio frame of the fingertip link.
        tip_frame_id: its id in the model.
        joint_names: the actuated joints that move the tip, root first.
        v_indices: their indices in the tangent space, shape (m,).
        tip_radius: radius of the fingertip sphere [m]; 0 for a point tip.
        tip_center: centre of the tip sphere in the tip frame [m], shape (3,).
        tip_source: how the tip sphere was found: ``"given"`` (by the user), ``"sphere"``,
            ``"capsule"``, ``"mesh fit"``, ``"mesh end"``, ``"box end"`` or ``"point"``
            (no collision geometry in the model: the tip frame's origin); see
            :mod:`pingrasp.model.tips`.
        tip_fit: RMS distance [m] from the end of the link's collision geometry to the
            tip sphere's surface (None when given by the user or a point).
    """

    name: str
    tip_frame: str
    tip_frame_id: int
    joint_names: tuple[str, ...]
    v_indices: tuple[int, ...]
    tip_radius: float = 0.0
    tip_center: tuple[float, float, float] = (0.0, 0.0, 0.0)
    tip_source: str = "given"
    tip_fit: float | None = None


@dataclass(frozen=True)
class FingerSpec:
    """A user's description of a finger (overrides automatic detection).

    Attributes:
        frame: name of the fingertip frame in the model.
        name: finger name (defaults to ``frame``).
        tip_radius: radius of the tip sphere [m] (None: from the collision geometry).
        tip_center: centre of the tip sphere in the tip frame [m] (None: from geometry).
    """

    frame: str
    name: str | None = None
    tip_radius: float | None = None
    tip_center: tuple[float, float, float] | None = None


# ------------------------------------------------------------------------ finger detection
def tip_frames(model: pin.Model, collision: pin.GeometryModel | None = None) -> list[int]:
    """Fingertip frame ids: one per terminal joint (a joint without child joints).

    On each terminal joint the tip is a leaf link (a body frame with no body below it):
    one with a sphere or capsule collision if any, else the one farthest from the joint.

    Args:
        model: the Pinocchio model.
        collision: its collision geometry (None: kinematics only).

    Returns:
        Frame ids, in joint order.
    """
    n = len(model.frames)
    has_body_below = [False] * n
    for i, f in enumerate(model.frames):
        if f.type == pin.FrameType.BODY:
            for a in frame_ancestors(model, i)[1:]:
                has_body_below[a] = True
    parents = {int(model.parents[j]) for j in range(1, model.njoints)}
    out = []
    for jid in range(1, model.njoints):
        if jid in parents:
            continue
        bodies = [
            i
            for i, f in enumerate(model.frames)
            if f.type == pin.FrameType.BODY and f.parentJoint == jid
        ]
        leaves = [i for i in bodies if not has_body_below[i]] or bodies
        if not leaves:
            continue
        rounded = [i for i in leaves if round_tip(model, collision, i) is not None]
        pool = rounded or leaves
        out.append(
            max(pool, key=lambda i: float(np.linalg.norm(model.frames[i].placement.translation)))
            if len(pool) > 1
            else pool[0]
        )
    return out


def chain_joints(model: pin.Model, frame_id: int) -> list[int]:
    """Joint ids (universe excluded) that move a frame, root first."""
    return [int(j) for j in model.supports[model.frames[frame_id].parentJoint] if j > 0]


def detect_fingertips(
    model: pin.Model, collision: pin.GeometryModel | None, name: str, whole_urdf: bool
) -> list[FingerSpec]:
    """One :class:`FingerSpec` per detected fingertip; a whole robot needs a root link."""
    tips = tip_frames(model, collision)
    if whole_urdf and tips:
        longest = max(tips, key=lambda i: len(chain_joints(model, i)))
        n_long = len(chain_joints(model, longest))
        if n_long > MAX_FINGER_JOINTS:
            from .fingers import hand_roots  # lazy: robots imports this module

            roots = [r.link for r in hand_roots(model)]
            hint = f", e.g. {', '.join(roots[:6])}" if roots else ""
            raise FingerDetectionError(
                f"hand: '{name}' is a whole robot (a chain of {n_long} joints ends at "
                f"'{model.frames[longest].name}'); cut the hand out with root_link "
                f"(--hand-root){hint}, or give the fingertip frames"
            )
    return [FingerSpec(frame=model.frames[i].name) for i in tips]


def _frame_id(model: pin.Model, name: str) -> int:
    """Id of frame ``name``, preferring the link (BODY) frame when a joint has the same name."""
    if model.existFrame(name, pin.FrameType.BODY):
        return int(model.getFrameId(name, pin.FrameType.BODY))
    return int(model.getFrameId(name))


def make_finger(model: pin.Model, collision: pin.GeometryModel | None, spec: FingerSpec) -> Finger:
    """The :class:`Finger` of ``spec``: its chain, tangent indices and tip sphere."""
    if not model.existFrame(spec.frame):
        raise UnknownNameError(
            "fingers", spec.frame, [f.name for f in model.frames], what="fingertip frame"
        )
    fid = int(_frame_id(model, spec.frame))
    joints = chain_joints(model, fid)
    if not joints:
        raise FingerDetectionError(
            f"fingers: frame '{spec.frame}' is not moved by any joint; it cannot be a fingertip"
        )
    names = actuated_names(model)
    v_indices: list[int] = []
    for j in joints:
        v = int(model.joints[j].idx_v)  # a mimic joint has the index of the joint it follows
        if v not in v_indices:
            v_indices.append(v)
    tip = tip_estimate(model, collision, fid)
    if spec.tip_radius is None and tip is not None and tip.source == "none":
        raise FingerDetectionError(
            f"fingers: finger '{spec.name or spec.frame}' has no collision geometry on its "
            f"last link to read a fingertip from; give its tip (--tip {spec.frame} X Y Z R, "
            "grasp file hand.fingers = [{frame, tip_center, tip_radius}], or "
            "FingerSpec(frame, tip_radius=..., tip_center=...))"
        )
    if tip is None:
        tip = TipEstimate(0.0, (0.0, 0.0, 0.0), "point", None)
    radius = spec.tip_radius if spec.tip_radius is not None else tip.radius
    center = spec.tip_center if spec.tip_center is not None else tip.center
    given = spec.tip_radius is not None or spec.tip_center is not None
    if not (np.isfinite(radius) and radius >= 0):
        raise InputError(f"fingers.{spec.frame}.tip_radius", f"expected >= 0 m, got {radius}")
    return Finger(
        name=spec.name or spec.frame,
        tip_frame=spec.frame,
        tip_frame_id=fid,
        joint_names=tuple(names[v] for v in v_indices),
        v_indices=tuple(v_indices),
        tip_radius=float(radius),
        tip_center=tuple(float(c) for c in center),  # type: ignore[arg-type]
        tip_source="given" if given else tip.source,
        tip_fit=None if given else tip.fit,
    )


#: A hand's fingers are short: the joint-to-joint lengths of each chain below the hand's
#: first joint (plus the tip offset) add up to at most this [m]; legs and arms are longer.
MAX_FINGER_LENGTH = 0.25


@dataclass(frozen=True)
class HandRoot:
    """A hand found in a kinematic model.

    Attributes:
        link: the root link (the hand's world frame once cut out).
        tips: the fingertip frames below it.
        n_joints: number of joints below it (coupled ones included).
        whole: True when every joint of the model is below it (the model is a hand).
    """

    link: str
    tips: tuple[str, ...]
    n_joints: int
    whole: bool


def hand_roots(model: pin.Model) -> list[HandRoot]:
    """The hands in a kinematic model (see the module docstring for the rule).

    Args:
        model: a Pinocchio model (kinematics only is enough).

    Returns:
        The hands, in frame order.
    """
    tips = tip_frames(model)
    ancestors = {t: frame_ancestors(model, t) for t in tips}
    tip_joints = {t: set(chain_joints(model, t)) for t in tips}
    candidates: list[int] = []
    for b, frame in enumerate(model.frames):
        if frame.type != pin.FrameType.BODY:
            continue
        below = [t for t in tips if b in ancestors[t]]
        if len(below) < 2:
            continue
        above = set(chain_joints(model, b)) if b > 0 else set()
        counts = [len(tip_joints[t] - above) for t in below]
        if min(counts) < 1 or max(counts) > MAX_FINGER_JOINTS:
            continue
        branches = {ancestors[t][ancestors[t].index(b) - 1] for t in below}
        if len(branches) >= 2 and all(_finger_like(model, t, above) for t in below):
            candidates.append(b)
    out = []
    for b in candidates:
        if any(c != b and c in frame_ancestors(model, b) for c in candidates):
            continue  # nested in a higher hand
        below = [t for t in tips if b in ancestors[t]]
        joints = [j for j in range(1, model.njoints) if frame_below(model, j, b)]
        out.append(
            HandRoot(
                link=model.frames[b].name,
                tips=tuple(model.frames[t].name for t in below),
                n_joints=len(joints),
                whole=len(joints) == model.njoints - 1,
            )
        )
    return out


# ------------------------------------------------------------------------------- helpers
def _finger_like(model: pin.Model, tip: int, above: set[int]) -> bool:
    """A chain below the hand root that is short and has a joint with limits (not a rotor)."""
    joints = [j for j in chain_joints(model, tip) if j not in above]
    length = sum(float(np.linalg.norm(model.jointPlacements[j].translation)) for j in joints[1:])
    length += float(np.linalg.norm(model.frames[tip].placement.translation))
    limited = False
    for j in joints:
        if model.joints[j].nq == 1:
            lo = float(model.lowerPositionLimit[model.joints[j].idx_q])
            hi = float(model.upperPositionLimit[model.joints[j].idx_q])
            limited |= -1e10 < lo < hi < 1e10
    return length <= MAX_FINGER_LENGTH and limited and not _SENSOR.search(model.frames[tip].name)


def frame_below(model: pin.Model, jid: int, root_fid: int) -> bool:
    """True when joint ``jid`` hangs below the frame ``root_fid``."""
    for i, f in enumerate(model.frames):
        if f.type == pin.FrameType.JOINT and f.parentJoint == jid:
            return root_fid in frame_ancestors(model, i)
    return False


#: Leaf links that are sensors or propulsion, not fingertips.
_SENSOR = re.compile(r"camera|velodyne|lidar|laser|imu|rotor|propeller|wheel|kinect|sensor", re.I)
