"""The robots of example-robot-data and the hands inside them.

A *hand* is a robot, or a sub-tree of one, with at least two finger chains: a link (the
hand's root) below which at least two fingertips (:func:`pingrasp.model.fingers.tip_frames`) hang
from distinct branches, each at most :data:`~pingrasp.model.fingers.MAX_FINGER_JOINTS` joints below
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
import importlib.metadata
import os
import re
import sys
import xml.etree.ElementTree as ET
from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path

import pinocchio as pin

from ..exceptions import ModelLoadError, UnknownNameError
from .fingers import frame_below, hand_roots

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
        below = [model.names[j] for j in range(1, model.njoints) if frame_below(model, j, fid)]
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


#: Hands of example-robot-data that :meth:`Hand.load` knows by name: name -> URDF path
#: relative to the ``example-robot-data/robots`` folder. Hands inside a bigger robot are
#: named ``robot:side``; their root link is in :data:`HAND_ROOT_LINKS`.
EXAMPLE_ROBOT_DATA_HANDS: dict[str, str] = {
    "allegro_right_hand": "allegro_hand_description/urdf/allegro_right_hand.urdf",
    "allegro_left_hand": "allegro_hand_description/urdf/allegro_left_hand.urdf",
    "g1_with_hands:right": "g1_description/urdf/g1_29dof_with_hand_rev_1_0.urdf",
    "g1_with_hands:left": "g1_description/urdf/g1_29dof_with_hand_rev_1_0.urdf",
    "alex_psyonic_hands:right": "alex_description/urdf/alex_psyonic_hands.urdf",
    "alex_psyonic_hands:left": "alex_description/urdf/alex_psyonic_hands.urdf",
}


#: Root link (the hand's world frame) of the named hands that sit inside a bigger robot.
HAND_ROOT_LINKS: dict[str, str] = {
    "g1_with_hands:right": "right_hand_palm_link",
    "g1_with_hands:left": "left_hand_palm_link",
    "alex_psyonic_hands:right": "Right_thumb_base",
    "alex_psyonic_hands:left": "Left_thumb_base",
}


def example_robot_data_share() -> Path:
    """Folder that holds ``example-robot-data/robots`` (the ``package://`` root).

    Raises:
        ModelLoadError: example-robot-data is not installed.
    """
    try:
        dist = importlib.metadata.distribution("example-robot-data")
    except importlib.metadata.PackageNotFoundError as exc:
        raise ModelLoadError(
            "example-robot-data is not installed; install it with `pip install example-robot-data`"
        ) from exc
    return Path(str(dist.locate_file("cmeel.prefix/share")))


def shipped_urdf(name: str) -> Path:
    """Path of a URDF shipped with pingrasp (package data), e.g. ``planar_two_finger``."""
    from importlib.resources import files

    stem = name.removesuffix(".urdf")
    path = Path(str(files("pingrasp.urdf").joinpath(f"{stem}.urdf")))
    if not path.is_file():
        raise UnknownNameError("hand", name, available_hands(), what="hand")
    return path


def shipped_urdfs() -> list[str]:
    """Names of the URDF hands shipped with pingrasp."""
    from importlib.resources import files

    folder = files("pingrasp.urdf")
    return sorted(
        p.name.removesuffix(".urdf") for p in folder.iterdir() if p.name.endswith(".urdf")
    )


def hand_name(name: str, root_link: str | None) -> str:
    """The name of hand ``name`` cut at ``root_link``: a known name when there is one."""
    robot = name.partition(":")[0]
    if HAND_ROOT_LINKS.get(name) == root_link or (":" not in name and root_link is None):
        return name
    for known, link in HAND_ROOT_LINKS.items():
        if known.partition(":")[0] == robot and link == root_link:
            return known
    return robot if root_link is None else f"{robot}:{root_link}"


def available_hands() -> list[str]:
    """Names :meth:`Hand.load` accepts: shipped URDFs and example-robot-data hands.

    :meth:`Hand.load` also accepts ``robot:LINK`` for any example-robot-data robot (see
    :func:`pingrasp.model.catalogue.discover_hands` and ``pingrasp hands``).
    """
    return shipped_urdfs() + sorted(EXAMPLE_ROBOT_DATA_HANDS)
