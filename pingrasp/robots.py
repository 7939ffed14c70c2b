"""The robots of example-robot-data and the hands inside them.

A *hand* is a robot, or a sub-tree of one, with at least two finger chains: a link (the
hand's root) below which at least two fingertips (:func:`pingrasp.hand.tip_frames`) hang
from distinct branches, each at most :data:`~pingrasp.hand.MAX_FINGER_JOINTS` joints below
it, every tip below it being that close, each chain short (:data:`MAX_FINGER_LENGTH`: legs
and arms are longer) and moved by at least one joint with limits (rotors and wheels are
continuous, sensor links are not tips). Of nested candidates the highest is kept. A hand
that holds every moving joint of its robot is named after the robot (``allegro_right_hand``);
a hand inside a bigger robot is named ``robot:right`` / ``robot:left`` when its root link
says which side it is on and the side is unique, else ``robot:ROOT_LINK``. Robots are named
by :data:`ROBOT_ALIASES` or by their URDF file stem.

Discovery reads the kinematics only (no meshes): :func:`discover_hands` takes about a
second for all of example-robot-data and caches its answer.
"""

from __future__ import annotations

import contextlib
import functools
import os
import re
import sys
import xml.etree.ElementTree as ET
from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin

from .exceptions import ModelLoadError, UnknownNameError
from .hand import (
    MAX_FINGER_JOINTS,
    chain_joints,
    example_robot_data_share,
    tip_frames,
)

#: A hand's fingers are short: the joint-to-joint lengths of each chain below the hand's
#: first joint (plus the tip offset) add up to at most this [m]; legs and arms are longer.
MAX_FINGER_LENGTH = 0.25

#: Robot names for URDFs whose file stem is not the usual robot name: name -> URDF path
#: relative to ``example-robot-data/robots``.
ROBOT_ALIASES: dict[str, str] = {
    "g1": "g1_description/urdf/g1_29dof_rev_1_0.urdf",
    "g1_with_hands": "g1_description/urdf/g1_29dof_with_hand_rev_1_0.urdf",
    "alex_nub_hands": "alex_description/urdf/alex_nub_hands.urdf",
    "alex_psyonic_hands": "alex_description/urdf/alex_psyonic_hands.urdf",
    "alex_sake_hands": "alex_description/urdf/alex_sake_hands.urdf",
    "talos_full": "talos_data/robots/talos_full_v2.urdf",
    "talos": "talos_data/robots/talos_reduced.urdf",
}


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


@dataclass(frozen=True)
class HandEntry:
    """A hand of example-robot-data, as :meth:`Hand.load <pingrasp.Hand.load>` reads it.

    Attributes:
        name: the name to load it by (``allegro_right_hand``, ``g1_with_hands:right``).
        robot: the robot's name.
        urdf: the URDF file.
        root_link: the link the hand is cut at, or None for the whole URDF.
        fingers: fingertip frames found from the kinematics (the geometry can refine the
            choice when a joint has several leaf links).
        n_joints: joints of the hand (coupled ones included).
        n_mimic: coupled (``<mimic>``) joints among them.
    """

    name: str
    robot: str
    urdf: Path
    root_link: str | None
    fingers: tuple[str, ...] = ()
    n_joints: int = 0
    n_mimic: int = 0

    def to_dict(self) -> dict[str, object]:
        """JSON-friendly form."""
        return {
            "name": self.name,
            "robot": self.robot,
            "urdf": str(self.urdf),
            "root_link": self.root_link,
            "fingers": list(self.fingers),
            "n_joints": self.n_joints,
            "n_mimic": self.n_mimic,
        }


def robots_folder() -> Path:
    """The ``example-robot-data/robots`` folder.

    Raises:
        ModelLoadError: example-robot-data is not installed.
    """
    return example_robot_data_share() / "example-robot-data" / "robots"


@functools.cache
def robot_urdfs() -> dict[str, Path]:
    """Every URDF of example-robot-data by robot name (aliases, else the file stem).

    A stem found in two packages is named ``package/stem`` (package without
    ``_description``).
    """
    folder = robots_folder()
    files = sorted(folder.rglob("*.urdf"))
    aliased = {(folder / rel).resolve(): name for name, rel in ROBOT_ALIASES.items()}
    stems: dict[str, int] = {}
    for f in files:
        stems[f.stem] = stems.get(f.stem, 0) + 1
    out: dict[str, Path] = {}
    for f in files:
        if f.resolve() in aliased:
            out[aliased[f.resolve()]] = f
            continue
        name = f.stem
        if stems[f.stem] > 1:
            package = f.relative_to(folder).parts[0].removesuffix("_description")
            name = f"{package}/{f.stem}"
        out[name] = f
    return dict(sorted(out.items()))


def hand_roots(model: pin.Model) -> list[HandRoot]:
    """The hands in a kinematic model (see the module docstring for the rule).

    Args:
        model: a Pinocchio model (kinematics only is enough).

    Returns:
        The hands, in frame order.
    """
    tips = tip_frames(model)
    ancestors = {t: _frame_chain(model, t) for t in tips}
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
        if any(c != b and c in _frame_chain(model, b) for c in candidates):
            continue  # nested in a higher hand
        below = [t for t in tips if b in ancestors[t]]
        joints = [j for j in range(1, model.njoints) if _frame_below(model, j, b)]
        out.append(
            HandRoot(
                link=model.frames[b].name,
                tips=tuple(model.frames[t].name for t in below),
                n_joints=len(joints),
                whole=len(joints) == model.njoints - 1,
            )
        )
    return out


def discover_hands(robots: Iterable[str] | None = None) -> list[HandEntry]:
    """The hands of example-robot-data robots.

    Args:
        robots: robot names (see :func:`robot_urdfs`); None: all of them.

    Returns:
        The hands, by robot then root link.

    Raises:
        UnknownNameError: a robot name is not known.
        ModelLoadError: example-robot-data is not installed.
    """
    known = robot_urdfs()
    names = list(known) if robots is None else list(robots)
    out: list[HandEntry] = []
    for name in names:
        if name not in known:
            raise UnknownNameError("robot", name, list(known), what="robot")
        out.extend(_robot_hands(name))
    return out


def resolve_hand(spec: str) -> HandEntry | None:
    """The hand a name designates: ``robot``, ``robot:right``, ``robot:ROOT_LINK``.

    Args:
        spec: the name.

    Returns:
        The entry (``root_link`` None for ``robot`` alone: the whole URDF), or None when
        ``spec`` names no example-robot-data robot.

    Raises:
        UnknownNameError: the robot exists but has no such hand or link (the message
            lists its hands).
    """
    try:
        known = robot_urdfs()
    except ModelLoadError:
        return None
    robot, _, suffix = spec.partition(":")
    if robot not in known:
        return None
    hands = _robot_hands(robot)
    for h in hands:
        if h.name == spec:
            return h
    if not suffix:
        return HandEntry(name=robot, robot=robot, urdf=known[robot], root_link=None)
    model = _kinematics(str(known[robot]))
    if model is not None and any(
        f.name == suffix and f.type == pin.FrameType.BODY for f in model.frames
    ):
        return HandEntry(name=spec, robot=robot, urdf=known[robot], root_link=suffix)
    valid = [h.name for h in hands] or [robot]
    raise UnknownNameError("hand", spec, valid, what=f"hand or link of '{robot}'")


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


def _frame_chain(model: pin.Model, fid: int) -> list[int]:
    out = [fid]
    while fid != 0 and len(out) <= len(model.frames):
        fid = int(model.frames[fid].parentFrame)
        out.append(fid)
    return out


def _frame_below(model: pin.Model, jid: int, root_fid: int) -> bool:
    for i, f in enumerate(model.frames):
        if f.type == pin.FrameType.JOINT and f.parentJoint == jid:
            return root_fid in _frame_chain(model, i)
    return False


@contextlib.contextmanager
def _quiet_stderr() -> Iterator[None]:
    """Silence the C++ parser's messages on file descriptor 2 (restored after)."""
    try:
        sys.stderr.flush()
        saved = os.dup(2)
    except (OSError, ValueError):  # no real descriptor (embedded interpreter)
        yield
        return
    devnull = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(devnull, 2)
        yield
    finally:
        os.dup2(saved, 2)
        os.close(saved)
        os.close(devnull)


@functools.cache
def _kinematics(path: str) -> pin.Model | None:
    try:
        with _quiet_stderr():
            return pin.buildModelFromUrdf(path)
    except Exception:  # a URDF Pinocchio cannot read has no hand for us
        return None


@functools.cache
def _mimic_joints(path: str) -> frozenset[str]:
    try:
        root = ET.parse(path).getroot()
    except (ET.ParseError, OSError):
        return frozenset()
    return frozenset(
        el.get("name", "") for el in root.iter("joint") if el.find("mimic") is not None
    )


#: Leaf links that are sensors or propulsion, not fingertips.
_SENSOR = re.compile(r"camera|velodyne|lidar|laser|imu|rotor|propeller|wheel|kinect|sensor", re.I)

_SIDE_TOKENS = {"right": "right", "r": "right", "left": "left", "l": "left"}


def _side(link: str) -> str | None:
    spaced = re.sub(r"([a-z0-9])([A-Z])", r"\1_\2", link)
    tokens = [t.lower() for t in re.split(r"[^A-Za-z0-9]+", spaced) if t]
    sides = {_SIDE_TOKENS[t] for t in tokens if t in _SIDE_TOKENS}
    return sides.pop() if len(sides) == 1 else None


@functools.cache
def _robot_hands_cached(robot: str, path: str) -> tuple[HandEntry, ...]:
    model = _kinematics(path)
    if model is None:
        return ()
    roots = hand_roots(model)
    mimics = _mimic_joints(path)
    sides = [_side(r.link) for r in roots]
    out = []
    for r, side in zip(roots, sides, strict=True):
        if r.whole and len(roots) == 1:
            name, root_link = robot, None
        elif side is not None and sides.count(side) == 1:
            name, root_link = f"{robot}:{side}", r.link
        else:
            name, root_link = f"{robot}:{r.link}", r.link
        fid = model.getFrameId(r.link)
        below = [model.names[j] for j in range(1, model.njoints) if _frame_below(model, j, fid)]
        out.append(
            HandEntry(
                name=name,
                robot=robot,
                urdf=Path(path),
                root_link=root_link,
                fingers=r.tips,
                n_joints=r.n_joints,
                n_mimic=sum(1 for j in below if j in mimics),
            )
        )
    return tuple(out)


def _robot_hands(robot: str) -> list[HandEntry]:
    return list(_robot_hands_cached(robot, str(robot_urdfs()[robot])))
