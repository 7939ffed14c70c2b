"""The ``pingrasp hands``, ``inspect`` and ``grasp`` commands: from a URDF to a grasp file.

Usage::

    pingrasp hands [--robot NAME ...] [--json]
    pingrasp inspect HAND [--hand-root LINK] [--json]
    pingrasp grasp HAND --object sphere --radius R --position X Y Z --fingers A B C
                   [--squeeze N] [--gains KP] [--mu MU] [--compliance CS] [--mass M]
                   [--gravity X Y Z] [--points X Y Z ...] [--hand-root LINK] [-o FILE]

``HAND`` is a URDF path or a hand name (``allegro_right_hand``, ``g1_with_hands:right``,
``alex_psyonic_hands:left``, any name ``pingrasp hands`` lists, or ``robot:LINK``).
``--hand-root LINK`` cuts the hand out of a bigger robot at LINK (its frame becomes the
world frame). Finger names may be abbreviated to any part that names one finger
(``thumb``, ``index``). ``pingrasp grasp`` closes the fingertips on the object
(:func:`pingrasp.authoring.author_grasp`) and writes a TOML grasp file that ``pingrasp
analyse`` reads as is (to stdout without ``-o``).

:func:`register` adds the three commands to a parser's subparsers; each handler is stored
as the ``func`` default, ``args.func(args) -> int``, and raises
:class:`~pingrasp.PinGraspError` (one-line message) on bad input.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any, TextIO

import numpy as np
import pinocchio as pin

from ..exceptions import InputError, UnknownNameError
from ..io.atomic import atomic_write_text  # rel: safe, atomic writes
from ..model.hand import Hand
from ..model.objects import Box, Cylinder, Pose, Shape, Sphere

#: Object shapes ``pingrasp grasp --object`` accepts.
OBJECTS = ("sphere", "cylinder", "box")


def register(subparsers: Any) -> list[argparse.ArgumentParser]:
    """Add ``hands``, ``inspect`` and ``grasp`` to a parser's subparsers.

    Args:
        subparsers: the result of ``parser.add_subparsers()``.

    Returns:
        The three parsers.
    """
    hands: argparse.ArgumentParser = subparsers.add_parser(
        "hands",
        help="list the hands of example-robot-data",
        description=(
            "List the hands found in example-robot-data: whole robots that are hands and "
            "hands inside bigger robots (a link with at least two short finger chains), "
            "with the names to load them by and their fingertips."
        ),
    )
    hands.add_argument("--robot", action="append", metavar="NAME", help="only this robot")
    hands.add_argument("--json", action="store_true", help="print JSON")
    hands.set_defaults(func=cmd_hands)

    inspect: argparse.ArgumentParser = subparsers.add_parser(
        "inspect",
        help="show a hand's fingers, joints, limits and fingertips",
        description="Load a hand and show its fingers, joints, limits, couplings and tips.",
    )
    _hand_arguments(inspect)
    inspect.add_argument("--json", action="store_true", help="print JSON")
    inspect.set_defaults(func=cmd_inspect)

    grasp: argparse.ArgumentParser = subparsers.add_parser(
        "grasp",
        help="close fingertips on an object and write a grasp file",
        description=(
            "Close the chosen fingertips on an object by IK (tip spheres tangent to the "
            "surface, smallest joint motion from the open pose), squeeze it with an "
            "internal force inside the friction cones, and write a TOML grasp file that "
            "`pingrasp analyse` reads."
        ),
    )
    _hand_arguments(grasp)
    grasp.add_argument("--object", choices=OBJECTS, default="sphere", help="object shape")
    grasp.add_argument("--radius", type=float, help="sphere or cylinder radius [m]")
    grasp.add_argument("--length", type=float, help="cylinder length [m]")
    grasp.add_argument("--size", type=float, nargs=3, metavar=("SX", "SY", "SZ"), help="box [m]")
    grasp.add_argument(
        "--position", type=float, nargs=3, required=True, metavar=("X", "Y", "Z"),
        help="object centre in the hand's frame [m]",
    )  # fmt: skip
    grasp.add_argument(
        "--rpy", type=float, nargs=3, default=(0.0, 0.0, 0.0), metavar=("R", "P", "Y"),
        help="object orientation, roll pitch yaw [rad]",
    )  # fmt: skip
    grasp.add_argument(
        "--fingers", nargs="+", required=True, metavar="FINGER", help="fingers to close"
    )
    grasp.add_argument(
        "--points", type=float, nargs="+", metavar="C",
        help="contact points, 3 coordinates [m] per finger in --fingers order "
        "(default: where the fingers meet the object)",
    )  # fmt: skip
    grasp.add_argument("--squeeze", type=float, default=3.0, help="internal force [N]")
    grasp.add_argument("--gains", type=float, default=3.0, help="joint gain kp [N·m/rad]")
    grasp.add_argument("--mu", type=float, default=1.0, help="friction coefficient")
    grasp.add_argument("--compliance", type=float, default=0.0, help="fingertip compliance [m/N]")
    grasp.add_argument("--mass", type=float, default=0.0, help="object mass [kg]")
    grasp.add_argument(
        "--gravity", type=float, nargs=3, default=(0.0, 0.0, -9.81), metavar=("X", "Y", "Z"),
        help="gravity in the hand's frame [m/s²] (default: 0 0 -9.81)",
    )  # fmt: skip
    grasp.add_argument("--name", help="grasp name (default: the output file stem)")
    grasp.add_argument("-o", "--output", type=Path, metavar="FILE", help="grasp file to write")
    grasp.set_defaults(func=cmd_grasp)
    return [hands, inspect, grasp]


def _hand_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("hand", metavar="HAND", help="a URDF path or a hand name (`pingrasp hands`)")
    p.add_argument("--hand-root", metavar="LINK", help="cut the hand out of a robot at LINK")


# ------------------------------------------------------------------------------ handlers
def cmd_hands(args: argparse.Namespace, out: TextIO | None = None) -> int:
    """``pingrasp hands``: the hands of example-robot-data."""
    from ..model.catalogue import discover_hands

    stream = out or sys.stdout
    entries = discover_hands(args.robot)
    if args.json:
        json.dump([e.to_dict() for e in entries], stream, indent=2)
        stream.write("\n")
        return 0
    rows = [
        [
            e.name,
            e.root_link or "(whole robot)",
            f"{e.n_joints}" + (f" ({e.n_mimic} coupled)" if e.n_mimic else ""),
            ", ".join(e.fingers),
        ]
        for e in entries
    ]
    _table(["hand", "root link", "joints", "fingertips"], rows, stream)
    plural = "s" if len(entries) != 1 else ""
    stream.write(
        f"{len(entries)} hand{plural}; see one with `pingrasp inspect NAME`; cut a robot "
        "at any link with `pingrasp inspect ROBOT --hand-root LINK`\n"
    )
    return 0


def cmd_inspect(args: argparse.Namespace, out: TextIO | None = None) -> int:
    """``pingrasp inspect``: a hand's fingers, joints, limits and tips."""
    stream = out or sys.stdout
    hand = load_hand(args.hand, args.hand_root)
    info = describe_hand(hand)
    if args.json:
        json.dump(info, stream, indent=2)
        stream.write("\n")
        return 0
    stream.write(
        f"hand {info['name']}: {hand.nv} actuated joints"
        + (f", {len(hand.mimics)} coupled" if hand.mimics else "")
        + f"; world frame: {info['root_link'] or 'the URDF root'}\n"
        + f"urdf: {info['urdf']}\n\n"
    )
    rows = [
        [
            f["name"],
            f["tip_frame"] if f["tip_frame"] != f["name"] else "",
            f"{1000 * f['tip_radius']:.1f}",
            _vec(1000 * np.asarray(f["tip_center"]), 1),
            ", ".join(f["joints"]),
        ]
        for f in info["fingers"]
    ]
    _table(["finger", "tip frame", "radius [mm]", "centre [mm]", "joints"], rows, stream)
    stream.write("\n")
    rows = []
    for j in info["joints"]:
        coupling = f"= {j['multiplier']:g} {j['mimics']} {j['offset']:+g}" if j["mimics"] else ""
        rows.append([j["name"], j["type"], _limit(j["lower"]), _limit(j["upper"]), coupling])
    _table(["joint", "type", "lower", "upper", "coupling"], rows, stream)
    for note in info["notes"]:
        stream.write(f"note: {note}\n")
    return 0


def cmd_grasp(args: argparse.Namespace, out: TextIO | None = None) -> int:
    """``pingrasp grasp``: close fingertips on an object, write the grasp file."""
    from ..io.grasp_writer import grasp_to_dict
    from ..io.toml_writer import dumps_toml
    from ..model.authoring import author_grasp

    stream = out or sys.stdout
    hand = load_hand(args.hand, args.hand_root)
    shape = _shape(args)
    pose = Pose.from_xyz_rpy(args.position, args.rpy)
    fingers = [resolve_finger(hand, f) for f in args.fingers]
    points = None
    if args.points is not None:
        if len(args.points) != 3 * len(fingers):
            raise InputError(
                "points",
                f"expected 3 coordinates per finger ({3 * len(fingers)} numbers), "
                f"got {len(args.points)}",
            )
        pts = np.asarray(args.points, dtype=float).reshape(-1, 3)
        points = {f: p for f, p in zip(fingers, pts, strict=True)}
    name = args.name or (args.output.stem if args.output else "grasp")
    grasp = author_grasp(
        hand,
        shape,
        pose,
        fingers,
        squeeze=args.squeeze,
        gains=args.gains,
        mu=args.mu,
        compliance=args.compliance,
        mass=args.mass,
        gravity=args.gravity if args.mass > 0 else None,
        points=points,
        name=name,
    )
    base = args.output.parent if args.output else None
    data = grasp_to_dict(grasp, base_dir=base)
    data["hand"] = hand_table(hand, data["hand"])
    header = (
        f"# pingrasp grasp file written by `pingrasp grasp` for {hand.name}"
        + (f" (world frame: link {hand.root_link})" if hand.root_link else "")
        + ".\n# Units: m, rad, N, N*m, kg. Analyse it with `pingrasp analyse FILE`.\n"
    )
    text = header + dumps_toml(data)
    if args.output:
        atomic_write_text(args.output, text, "--output")  # rel: safe, atomic write
        _summary(grasp, stream)
        stream.write(f"wrote {args.output}\n")
    else:
        stream.write(text)
    return 0


# ------------------------------------------------------------------------------- helpers
def load_hand(spec: str, root_link: str | None = None) -> Hand:
    """A hand from a URDF path or a name, optionally cut at ``root_link``."""
    return Hand.load(spec, root_link=root_link)


def resolve_finger(hand: Hand, name: str) -> str:
    """A finger name, or an abbreviation (case-insensitive part of one finger's name).

    Raises:
        UnknownNameError: no finger, or several, match (the message lists the fingers).
    """
    if name in hand.finger_names:
        return name
    matches = [f for f in hand.finger_names if name.lower() in f.lower()]
    if len(matches) == 1:
        return matches[0]
    what = "finger" if not matches else f"finger (ambiguous: {', '.join(matches)})"
    raise UnknownNameError("fingers", name, hand.finger_names, what=what)


def hand_table(hand: Hand, table: dict[str, Any]) -> dict[str, Any]:
    """The ``[hand]`` table of a grasp file, with ``root_link`` when the name lacks it.

    A hand loaded by a name that implies its root link (``g1_with_hands:right``) is
    written by that name alone; a hand cut from a URDF path also needs ``root_link``, and
    joints the user locked are written as ``locked = {joint = value}``.
    """
    from ..model.catalogue import HAND_ROOT_LINKS

    out = dict(table)
    urdf = str(out.get("urdf", ""))
    implied = HAND_ROOT_LINKS.get(urdf)
    if hand.root_link is not None and implied != hand.root_link:
        out["root_link"] = hand.root_link
    if hand.locked:
        out["locked"] = dict(hand.locked)
    return out


def joint_type(joint: pin.JointModel) -> str:
    """``revolute``, ``prismatic``, ``continuous`` or ``coupled`` for a Pinocchio joint."""
    kind = joint.shortname()
    if kind == "JointModelMimic":
        return "coupled"
    if kind.startswith("JointModelRUB"):
        return "continuous"
    if kind.startswith("JointModelP"):
        return "prismatic"
    return "revolute"


def describe_hand(hand: Hand) -> dict[str, Any]:
    """A JSON-friendly description: fingers, joints (limits, couplings), notes."""
    model = hand.model
    lo, hi = hand.lower_limits, hand.upper_limits
    mimics = {m.joint: m for m in hand.mimics}
    joints = []
    for jid in range(1, model.njoints):
        joint = model.joints[jid]
        name = model.names[jid]
        m = mimics.get(name)
        actuated = m is None
        v = int(joint.idx_v)
        joints.append(
            {
                "name": name,
                "type": joint_type(joint),
                "actuated": actuated,
                "lower": float(lo[v]) if actuated and np.isfinite(lo[v]) else None,
                "upper": float(hi[v]) if actuated and np.isfinite(hi[v]) else None,
                "mimics": m.mimicked if m else None,
                "multiplier": m.multiplier if m else None,
                "offset": m.offset if m else None,
            }
        )
    return {
        "name": hand.name,
        "urdf": str(hand.urdf_path) if hand.urdf_path else None,
        "root_link": hand.root_link,
        "nq": hand.nq,
        "nv": hand.nv,
        "fingers": [
            {
                "name": f.name,
                "tip_frame": f.tip_frame,
                "joints": list(f.joint_names),
                "tip_radius": f.tip_radius,
                "tip_center": list(f.tip_center),
            }
            for f in hand.fingers
        ],
        "joints": joints,
        "notes": list(hand.notes),
    }


def _shape(args: argparse.Namespace) -> Shape:
    def need(value: Any, flag: str) -> Any:
        if value is None:
            raise InputError(flag, f"--object {args.object} needs {flag}")
        return value

    if args.object == "sphere":
        return Sphere(need(args.radius, "--radius"))
    if args.object == "cylinder":
        return Cylinder(need(args.radius, "--radius"), need(args.length, "--length"))
    size = need(args.size, "--size")
    return Box(size[0], size[1], size[2])


def _summary(grasp: Any, out: TextIO) -> None:
    phi = grasp.preload_vector().reshape(grasp.n_contacts, -1)
    margins = grasp.cone_margins(grasp.preload_vector())
    rows = [
        [c.finger, _vec(1000 * p, 1), f"{f[-1]:.3f}", f"{np.linalg.norm(f[:-1]):.3f}", f"{mg:.3f}"]
        for c, p, f, mg in zip(grasp.contacts, grasp.contact_points(), phi, margins, strict=True)
    ]
    _table(["finger", "contact [mm]", "normal [N]", "tangential [N]", "cone margin [N]"], rows, out)


def _vec(values: Sequence[float] | np.ndarray, digits: int = 3) -> str:
    return "(" + ", ".join(f"{float(v):.{digits}f}" for v in values) + ")"


def _limit(value: float | None) -> str:
    return "-" if value is None else f"{value:.4g}"


def _table(header: list[str], rows: list[list[str]], out: TextIO) -> None:
    widths = [max(len(str(r[i])) for r in [header, *rows]) for i in range(len(header))]
    for r in [header, *rows]:
        out.write("  ".join(str(c).ljust(w) for c, w in zip(r, widths, strict=True)).rstrip())
        out.write("\n")


def main(argv: Sequence[str] | None = None) -> int:
    """Run one of these commands alone (``python -m pingrasp.cli_hands hands``)."""
    from ..exceptions import PinGraspError

    parser = argparse.ArgumentParser(prog="pingrasp")
    register(parser.add_subparsers(title="commands", metavar="COMMAND", required=True))
    args = parser.parse_args(argv)
    try:
        return int(args.func(args))
    except PinGraspError as exc:
        print(f"pingrasp: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
