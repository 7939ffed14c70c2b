"""The ``pingrasp hands``, ``inspect`` and ``grasp`` commands: from a URDF to a grasp file.

Usage::

    pingrasp hands [--robot NAME ...] [--json]
    pingrasp inspect HAND [--hand-root LINK] [--tip LINK X Y Z R] [--lock JOINT=VALUE]
                     [--fingers A B ...] [--json]
    pingrasp grasp HAND --object sphere --radius R --position X Y Z --fingers A B C
                   [--squeeze N] [--gains KP] [--mu MU] [--compliance CS]
                   [--mass M --gravity X Y Z] [--points X Y Z ...] [--hand-root LINK]
                   [--tip LINK X Y Z R] [--lock JOINT=VALUE] [--force] [--no-collisions]
                   [-o FILE]

``HAND`` is a URDF path or a hand name (``allegro_right_hand``, ``g1_with_hands:right``,
``alex_psyonic_hands:left``, any name ``pingrasp hands`` lists, or ``robot:LINK``).
``--hand-root LINK`` cuts the hand out of a bigger robot at LINK (its frame becomes the
world frame). Finger names may be abbreviated to any part that names one finger
(``thumb``, ``index``). ``pingrasp grasp`` closes the fingertips on the object
(:func:`pingrasp.model.authoring.author_grasp`), checks it at rest with the exact model
(:func:`pingrasp.stability.checks.check_at_rest`: refused when unstable at rest, when
it drops its base load or when its collision geometry penetrates at rest (issue 15;
``--no-collisions`` skips that check), unless ``--force``) and writes a TOML grasp file
that ``pingrasp analyse`` reads as is (to stdout without ``-o``). Defaults:
:mod:`pingrasp.constants`.

:func:`register` adds the three commands to a parser's subparsers; each handler is stored
as the ``func`` default, ``args.func(args) -> int``, and raises
:class:`~pingrasp.PinGraspError` (one-line message) on bad input.
"""

from __future__ import annotations

import argparse
import json
import sys
import warnings
from collections.abc import Sequence
from pathlib import Path
from typing import Any, TextIO

import numpy as np
import pinocchio as pin

from ..constants import DEFAULT_GAINS, DEFAULT_GRAVITY, DEFAULT_MU, DEFAULT_SQUEEZE
from ..exceptions import GraspCheckError, InputError, PinGraspError, UnknownNameError
from ..io.atomic import atomic_write_text
from ..model.authoring import close_fingers, open_configuration
from ..model.fingers import FingerSpec
from ..model.hand import Hand
from ..model.mesh_object import Mesh
from ..model.objects import Box, Cylinder, Pose, Shape, Sphere
from ..stability.checks import check_at_rest
from .common import format_vector, print_table

#: Object shapes ``pingrasp grasp --object`` accepts.
OBJECTS = ("sphere", "cylinder", "box", "mesh")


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
        description=(
            "Load a hand and show its fingers, joints, limits, couplings and tips (how "
            "each tip sphere was found and how well it fits), the tip positions at the open "
            "pose, and a sphere the chosen fingers can close on together."
        ),
        formatter_class=argparse.ArgumentDefaultsHelpFormatter,
    )
    _hand_arguments(inspect)
    inspect.add_argument(
        "--fingers", nargs="+", metavar="FINGER",
        help="fingers for the suggested object (default: all)",
    )  # fmt: skip
    inspect.add_argument("--json", action="store_true", help="print JSON")
    inspect.set_defaults(func=cmd_inspect)

    grasp: argparse.ArgumentParser = subparsers.add_parser(
        "grasp",
        help="close fingertips on an object and write a grasp file",
        description=(
            "Close the chosen fingertips on an object by IK (tip spheres tangent to the "
            "surface, smallest joint motion from the open pose), squeeze it with an "
            "internal force inside the friction cones, and write a TOML grasp file that "
            "`pingrasp analyse` reads. It then checks what it writes with the exact model "
            "(stable at rest, base load held, distance to the joint limits) and refuses a "
            "grasp that fails at rest (unless --force)."
        ),
        formatter_class=argparse.ArgumentDefaultsHelpFormatter,
    )
    _hand_arguments(grasp)
    grasp.add_argument("--object", choices=OBJECTS, default="sphere", help="object shape")
    grasp.add_argument("--radius", type=float, help="sphere or cylinder radius [m]")
    grasp.add_argument("--length", type=float, help="cylinder length [m]")
    grasp.add_argument("--size", type=float, nargs=3, metavar=("SX", "SY", "SZ"), help="box [m]")
    grasp.add_argument("--file", type=Path, help="mesh file (STL, OBJ, PLY) for --object mesh")
    grasp.add_argument(
        "--scale", type=float, default=1.0, help="mesh file units to metres (0.001 for mm)"
    )
    grasp.add_argument(
        "--position", type=float, nargs=3, required=True, metavar=("X", "Y", "Z"),
        help="object centre in the hand's frame [m]",
    )  # fmt: skip
    grasp.add_argument(
        "--rpy", type=float, nargs=3, default=(0.0, 0.0, 0.0), metavar=("R", "P", "Y"),
        help="object orientation, roll pitch yaw [rad]",
    )  # fmt: skip
    grasp.add_argument("--fingers", nargs="+", metavar="FINGER", help="fingers to close")
    grasp.add_argument(
        "--links", nargs="+", metavar="LINK", default=[],
        help="links that touch the object too (a power grasp): each finger closes, from the "
        "palm outwards, until each of its links touches; a link no joint moves (the palm) "
        "must touch already; contacts at the closest point of each link's collision geometry",
    )  # fmt: skip
    grasp.add_argument(
        "--points", type=float, nargs="+", metavar="C",
        help="contact points, 3 coordinates [m] per finger in --fingers order "
        "(default: where the fingers meet the object)",
    )  # fmt: skip
    grasp.add_argument(
        "--squeeze", type=float, default=DEFAULT_SQUEEZE, help="mean internal force [N]"
    )
    grasp.add_argument("--gains", type=float, default=DEFAULT_GAINS, help="joint gain kp [N·m/rad]")
    grasp.add_argument("--mu", type=float, default=DEFAULT_MU, help="friction coefficient")
    grasp.add_argument("--compliance", type=float, default=0.0, help="fingertip compliance [m/N]")
    grasp.add_argument(
        "--soft", type=float, nargs=2, metavar=("GAMMA", "CTAU"),
        help="soft-finger pads on every contact: torsional friction γ [m] and torsional "
        "compliance c_τ [rad/(N·m)] (3D; the contacts stay at fixed points of the pads, "
        "rolling off; docs/model.md, 'Soft-finger contacts')",
    )  # fmt: skip
    grasp.add_argument("--mass", type=float, default=0.0, help="object mass [kg] (needs --gravity)")
    grasp.add_argument(
        "--gravity", type=float, nargs=3, default=DEFAULT_GRAVITY, metavar=("X", "Y", "Z"),
        help="gravity in the hand's frame [m/s²], e.g. 0 0 -9.81 (none: no weight)",
    )  # fmt: skip
    grasp.add_argument(
        "--force", action="store_true",
        help="write the grasp even when it fails at rest (unstable, base load not held)",
    )  # fmt: skip
    grasp.add_argument(
        "--no-collisions", action="store_true",
        help="do not refuse a grasp whose collision geometry penetrates at rest",
    )  # fmt: skip
    grasp.add_argument("--name", help="grasp name (default: the output file stem)")
    grasp.add_argument("-o", "--output", type=Path, metavar="FILE", help="grasp file to write")
    grasp.set_defaults(func=cmd_grasp)
    return [hands, inspect, grasp]


def _hand_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("hand", metavar="HAND", help="a URDF path or a hand name (`pingrasp hands`)")
    p.add_argument("--hand-root", metavar="LINK", help="cut the hand out of a robot at LINK")
    p.add_argument(
        "--tip", nargs=5, action="append", metavar=("LINK", "X", "Y", "Z", "R"),
        help="fingertip sphere on LINK: centre X Y Z in LINK's frame [m] and radius R [m]; "
        "replaces the detected tip on LINK's joint (or adds a finger); repeatable",
    )  # fmt: skip
    p.add_argument(
        "--lock", action="append", metavar="JOINT=VALUE",
        help="lock a joint at VALUE [rad or m]; repeatable",
    )  # fmt: skip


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
    print_table(["hand", "root link", "joints", "fingertips"], rows, stream, rule=False)
    plural = "s" if len(entries) != 1 else ""
    stream.write(
        f"{len(entries)} hand{plural}; see one with `pingrasp inspect NAME`; cut a robot "
        "at any link with `pingrasp inspect ROBOT --hand-root LINK`\n"
    )
    return 0


def cmd_inspect(args: argparse.Namespace, out: TextIO | None = None) -> int:
    """``pingrasp inspect``: a hand's fingers, joints, limits and tips."""
    stream = out or sys.stdout
    hand = load_hand(args.hand, args.hand_root, tips=_tips(args), locked=_locks(args))
    chosen = [resolve_finger(hand, f) for f in args.fingers] if args.fingers else None
    info = describe_hand(hand)
    q_open = open_configuration(hand)
    for f, row in zip(hand.fingers, info["fingers"], strict=True):
        row["tip_position_open"] = hand.tip_center(q_open, f).tolist()
    suggestion = suggest_object(hand, chosen or hand.finger_names)
    info["suggested_object"] = suggestion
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
            format_vector(1000 * np.asarray(f["tip_center"]), 1),
            f["tip_source"],
            "-" if f["tip_fit"] is None else f"{1000 * f['tip_fit']:.2f}",
            format_vector(1000 * np.asarray(f["tip_position_open"]), 1),
            ", ".join(f["joints"]),
        ]
        for f in info["fingers"]
    ]
    header = [
        "finger", "tip frame", "radius [mm]", "centre [mm]", "tip from", "fit [mm]",
        "open tip in hand frame [mm]", "joints",
    ]  # fmt: skip
    print_table(header, rows, stream, rule=False)
    stream.write(
        "centre: in the tip frame; fit: RMS distance from the tip sphere's outer half to the "
        "link's collision geometry; open: the tip centre at the open pose (zero joints "
        "clipped to the limits)\n"
    )
    if suggestion is not None:
        names = " ".join(suggestion["fingers"])
        stream.write(
            f"suggested object for {names}: a sphere of radius {suggestion['radius']:.3f} m "
            f"at {format_vector(suggestion['position'])} m (the fingers close on it together), "
            "e.g. "
            f"`pingrasp grasp {args.hand} --object sphere --radius {suggestion['radius']:.3f} "
            f"--position {' '.join(f'{v:.3f}' for v in suggestion['position'])} "
            f"--fingers {names}`\n"
        )
    elif len(chosen or hand.finger_names) > 1:
        stream.write("suggested object: none found that the chosen fingers close on together\n")
    stream.write("\n")
    rows = []
    for j in info["joints"]:
        coupling = f"= {j['multiplier']:g} {j['mimics']} {j['offset']:+g}" if j["mimics"] else ""
        rows.append([j["name"], j["type"], _limit(j["lower"]), _limit(j["upper"]), coupling])
    print_table(["joint", "type", "lower", "upper", "coupling"], rows, stream, rule=False)
    for note in info["notes"]:
        stream.write(f"note: {note}\n")
    return 0


def cmd_grasp(args: argparse.Namespace, out: TextIO | None = None) -> int:
    """``pingrasp grasp``: close fingertips on an object, write the grasp file."""
    from ..io.grasp_writer import grasp_to_dict
    from ..io.toml_writer import dumps_toml
    from ..model.authoring import author_grasp

    stream = out or sys.stdout
    if args.mass > 0 and args.gravity is None:
        raise InputError(
            "--mass",
            "the weight needs the gravity direction in the hand's frame: add --gravity X Y Z "
            "(e.g. 0 0 -9.81), or drop --mass",
        )
    hand = load_hand(args.hand, args.hand_root, tips=_tips(args), locked=_locks(args))
    shape = _shape(args)
    pose = Pose.from_xyz_rpy(args.position, args.rpy)
    if not args.fingers and not args.links:
        raise InputError("--fingers", "choose the fingers to close (--fingers) or links (--links)")
    fingers = [resolve_finger(hand, f) for f in args.fingers or []]
    links = [resolve_link(hand, link) for link in args.links]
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
        if isinstance(shape, Mesh):  # issue 15: say how far each point moves onto the mesh
            for f, p in points.items():
                _, moved = shape.snap(pose.inverse_point(p), field=f"--points ({f})")
                if moved > 0.0:
                    warnings.warn(
                        f"grasp: --points ({f}) snapped to the mesh surface, moved {moved:.3g} m",
                        stacklevel=2,
                    )
    name = args.name or (args.output.stem if args.output else "grasp")
    soft: dict[str, Any] = {}
    if args.soft is not None:  # soft pads: fixed contact points (no rolling), docs/model.md
        soft = dict(
            contact_model="soft",
            torsional_friction=args.soft[0],
            torsional_compliance=args.soft[1],
            rolling=False,
        )
    grasp = author_grasp(
        hand,
        shape,
        pose,
        fingers + links,
        squeeze=args.squeeze,
        gains=args.gains,
        mu=args.mu,
        compliance=args.compliance,
        mass=args.mass,
        gravity=args.gravity,
        points=points,
        name=name,
        **soft,
    )
    check = check_at_rest(grasp, collisions=not args.no_collisions)
    problems, risks = check.problems(), check.risks()
    if problems and not args.force:
        raise GraspCheckError(
            "grasp",
            f"not written: {'; '.join(problems)} (--force writes it anyway)",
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
    report = sys.stderr if not args.output else stream
    for line in [*problems, *risks]:
        warnings.warn(f"grasp: {line}", stacklevel=2)
    if args.output:
        atomic_write_text(args.output, text, "--output")
        _summary(grasp, stream)
    else:
        stream.write(text)
    _check_lines(check, report)
    if args.output:
        stream.write(f"wrote {args.output}\n")
    return 0


# ------------------------------------------------------------------------------- helpers
def load_hand(
    spec: str,
    root_link: str | None = None,
    *,
    tips: Sequence[FingerSpec] | None = None,
    locked: dict[str, float] | None = None,
) -> Hand:
    """A hand from a URDF path or a name, optionally cut at ``root_link``."""
    return Hand.load(spec, root_link=root_link, tips=tips, locked=locked)


def _tips(args: argparse.Namespace) -> list[FingerSpec]:
    """``--tip LINK X Y Z R`` options as finger specs."""
    out = []
    for k, (link, *numbers) in enumerate(args.tip or []):
        field = "--tip" if len(args.tip) == 1 else f"--tip[{k}]"
        try:
            x, y, z, r = (float(v) for v in numbers)
        except ValueError:
            raise InputError(
                field, f"expected LINK X Y Z R (numbers in m), got {numbers}"
            ) from None
        if not all(np.isfinite([x, y, z, r])) or r < 0:
            raise InputError(field, f"expected a finite centre and a radius >= 0 m, got {numbers}")
        out.append(FingerSpec(link, tip_radius=r, tip_center=(x, y, z)))
    return out


def _locks(args: argparse.Namespace) -> dict[str, float] | None:
    """``--lock JOINT=VALUE`` options as a mapping."""
    if not args.lock:
        return None
    out = {}
    for item in args.lock:
        name, sep, value = item.partition("=")
        try:
            out[name.strip()] = float(value)
        except ValueError:
            sep = ""
        if not sep or not name.strip():
            raise InputError("--lock", f"expected JOINT=VALUE [rad or m], got {item!r}")
    return out


def suggest_object(hand: Hand, fingers: Sequence[str]) -> dict[str, Any] | None:
    """A sphere the fingers close on together from the open pose, or None.

    For ``t`` = 0.6, 0.4, 0.8, 0.2 each finger's joints move a fraction ``t`` from the open
    pose toward the middle of their range; the candidate sphere is centred at the mean of
    the tip centres there, with the radius that makes the nearest tip sphere touch it.
    The first candidate on which :func:`close_fingers` closes every finger is returned.

    Returns:
        ``{"fingers", "position" [m] (3,), "radius" [m]}`` in the hand frame, or None.
    """
    if len(fingers) < 2:
        return None
    objs = [hand.finger(n) for n in fingers]
    v_open = hand.to_tangent(open_configuration(hand))
    lo, hi = hand.lower_limits, hand.upper_limits
    mid = np.where(np.isfinite(lo) & np.isfinite(hi), 0.5 * (lo + hi), v_open)
    for t in (0.6, 0.4, 0.8, 0.2):
        q = hand.from_tangent(v_open + t * (mid - v_open))
        tips = np.array([hand.tip_center(q, f) for f in objs])
        centre = tips.mean(axis=0)
        radius = float(
            min(np.linalg.norm(p - centre) - f.tip_radius for p, f in zip(tips, objs, strict=True))
        )
        if radius < 2e-3:
            continue
        pose = Pose(centre, np.eye(3))
        try:
            close_fingers(hand, Sphere(radius), pose, list(fingers))
        except PinGraspError:
            continue
        return {"fingers": list(fingers), "position": centre.tolist(), "radius": radius}
    return None


def _check_lines(check: Any, out: TextIO) -> None:
    """The rest-state check of a written grasp, one line each."""
    rest = "stable" if check.stable_at_rest else "UNSTABLE"
    if check.degenerate:
        rest = f"not checked ({check.degenerate})"
    out.write(f"check (exact model): at rest {rest}")
    if check.stable_at_rest and not check.degenerate:
        out.write(f" (margin {check.stability_margin:.3g})")
    if check.base_load > 0:
        held = (
            "held"
            if check.base_load_held
            else f"NOT held ({check.base_load_failure} at {100 * check.base_load_fraction:.0f}%)"
        )
        out.write(f"; base load {check.base_load:.3g} N {held}")
    else:
        out.write("; no base load")
    if check.limit_joint:
        out.write(
            f"; nearest joint limit: {check.limit_joint} {check.limit_distance:.3g} from its "
            f"{check.limit_side} limit"
        )
    out.write("\n")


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


def resolve_link(hand: Hand, name: str) -> str:
    """The contact site of ``--links NAME`` (issue 15).

    The link itself, or ``link#2`` for a fingertip link whose name is a finger's.

    Raises:
        UnknownNameError: no link of that name (the message lists the links).
    """
    from ..model.links import body_frame_id, link_names, site_name

    if body_frame_id(hand.model, name) is None:
        raise UnknownNameError("--links", name, link_names(hand.model), what="link")
    index = 1 if name in hand.finger_names else 0
    return site_name(name, index)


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
                "tip_source": f.tip_source,
                "tip_fit": f.tip_fit,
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
    if args.object == "mesh":
        return Mesh.from_file(
            need(args.file, "--file"), scale=args.scale, field="--file", scale_field="--scale"
        )
    size = need(args.size, "--size")
    return Box(size[0], size[1], size[2])


def _summary(grasp: Any, out: TextIO) -> None:
    if grasp.has_soft_contacts:
        _soft_summary(grasp, out)
        return
    phi = grasp.preload_vector().reshape(grasp.n_contacts, -1)
    margins = grasp.cone_margins(grasp.preload_vector())
    rows = [
        [
            c.finger,
            format_vector(1000 * p, 1),
            f"{f[-1]:.3f}",
            f"{np.linalg.norm(f[:-1]):.3f}",
            f"{mg:.3f}",
        ]
        for c, p, f, mg in zip(grasp.contacts, grasp.contact_points(), phi, margins, strict=True)
    ]
    print_table(
        ["finger", "contact [mm]", "normal [N]", "tangential [N]", "cone margin [N]"],
        rows,
        out,
        rule=False,
    )


def _soft_summary(grasp: Any, out: TextIO) -> None:
    """:func:`_summary` with the pads' moments (soft-finger contacts)."""
    from ..model.soft_contact import is_soft, split_components

    forces, moments = split_components(grasp.preload_vector(), is_soft(grasp.contacts))
    margins = grasp.cone_margins(grasp.preload_vector())
    rows = [
        [
            c.finger,
            c.model,
            format_vector(1000 * p, 1),
            f"{f[-1]:.3f}",
            f"{np.linalg.norm(f[:-1]):.3f}",
            f"{1000 * m:.3f}",
            f"{mg:.3f}",
        ]
        for c, p, f, m, mg in zip(
            grasp.contacts, grasp.contact_points(), forces, moments, margins, strict=True
        )
    ]
    print_table(
        ["finger", "model", "contact [mm]", "normal [N]", "tangential [N]", "moment [N·mm]",
         "cone margin [N]"],
        rows,
        out,
        rule=False,
    )  # fmt: skip


def _limit(value: float | None) -> str:
    return "-" if value is None else f"{value:.4g}"
