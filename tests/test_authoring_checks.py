"""Authoring that checks itself, and methods that say when the exact model disagrees.

A small planar hand of our own (two fingers of three revolute z joints, 50 mm links,
collision spheres of 5 mm at the tips) closes on a disc-like sphere between its fingers.
"""

from __future__ import annotations

import argparse
import io
import re
from pathlib import Path

import numpy as np
import pytest

from pingrasp import Hand, Pose, Sphere
from pingrasp.cli import main
from pingrasp.cli.hands import cmd_grasp, cmd_inspect, register
from pingrasp.exceptions import GraspCheckError, IKError, InputError
from pingrasp.model.authoring import LIMIT_MARGIN, author_grasp, close_fingers, nearest_limit
from pingrasp.model.grasp import Grasp
from pingrasp.stability.checks import NEAR_LIMIT, check_at_rest

L = 0.05  # link length [m]
R_TIP = 0.005  # tip sphere radius [m]


def finger(
    k: int, x: float, limits: list[tuple[float, float]], z: float = 0.0, axis: str = "0 0 1"
) -> str:
    out, parent = "", "palm"
    # effort 10 N·m: enough for the preloads here (issue 15 refuses a preload above a
    # joint's URDF effort; it was a placeholder 1)
    for j, (lo, hi) in enumerate(limits, start=1):
        origin = f"{x} 0 {z}" if j == 1 else f"0 {L} 0"
        out += (
            f'<link name="f{k}_l{j}"/><joint name="f{k}_j{j}" type="revolute">'
            f'<parent link="{parent}"/><child link="f{k}_l{j}"/><origin xyz="{origin}"/>'
            f'<axis xyz="{axis}"/><limit lower="{lo}" upper="{hi}" effort="10" velocity="1"/>'
            "</joint>"
        )
        parent = f"f{k}_l{j}"
    out += (
        f'<link name="f{k}_tip"><collision><geometry><sphere radius="{R_TIP}"/></geometry>'
        f'</collision></link><joint name="f{k}_fix" type="fixed"><parent link="{parent}"/>'
        f'<child link="f{k}_tip"/><origin xyz="0 {L} 0"/></joint>'
    )
    return out


def write_hand(
    path: Path, limits1: list[tuple[float, float]], limits2: list[tuple[float, float]]
) -> Path:
    path.write_text(
        '<?xml version="1.0"?><robot name="planar3"><link name="palm"/>'
        + finger(1, 0.04, limits1)
        + finger(2, -0.04, limits2)
        + finger(3, 0.0, WIDE, z=0.04, axis="1 0 0")  # a thumb closing along -z
        + "</robot>"
    )
    return path


WIDE = [(-2.0, 2.0)] * 3


@pytest.fixture(scope="module")
def hand(tmp_path_factory: pytest.TempPathFactory) -> Hand:
    return Hand.load(write_hand(tmp_path_factory.mktemp("h") / "h.urdf", WIDE, WIDE))


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="pingrasp")
    register(p.add_subparsers(required=True))
    return p


SPHERE = Sphere(0.02)
POSE = Pose(np.array([0.0, 0.14, 0.0]), np.eye(3))
FINGERS = ["f1_tip", "f2_tip"]


def test_closing_moves_away_from_a_limit_when_it_can(tmp_path: Path, hand: Hand) -> None:
    free = hand.to_tangent(close_fingers(hand, SPHERE, POSE, FINGERS))[:3]  # f1's joints
    k = int(np.argmax(np.abs(free)))
    # the smallest-motion closing bends f1's joint k most: put that limit 10 mrad inside
    limits = list(WIDE)
    cap = round(abs(float(free[k])) - 0.01, 4)
    assert cap > 0.03
    limits[k] = (-2.0, cap) if free[k] > 0 else (-cap, 2.0)
    urdf = write_hand(tmp_path / "capped.urdf", limits, WIDE)
    capped = Hand.load(urdf)
    q = close_fingers(capped, SPHERE, POSE, FINGERS)
    near = nearest_limit(capped, q)
    # re-solved with the bounds pulled in by LIMIT_MARGIN: every joint at least that far
    # (1e-9: SLSQP keeps its bounds to round-off)
    assert near.distance >= LIMIT_MARGIN - 1e-9
    for name in FINGERS:  # and it still touches
        d = SPHERE.signed_distance(POSE.inverse_point(capped.tip_center(q, capped.finger(name))))
        assert d == pytest.approx(R_TIP, abs=1e-9)


def grasp_at(hand: Hand, v: np.ndarray, **kwargs: object) -> Grasp:
    """A grasp of a sphere touching both tips at configuration v (symmetric fingers)."""
    q = hand.from_tangent(v)
    tips = [hand.tip_center(q, hand.finger(n)) for n in FINGERS]
    centre = 0.5 * (tips[0] + tips[1])
    radius = 0.5 * float(np.linalg.norm(tips[0] - tips[1])) - R_TIP
    return Grasp.from_configuration(
        hand,
        q,
        Sphere(radius),
        Pose(centre, np.eye(3)),
        FINGERS,
        **kwargs,  # type: ignore[arg-type]
    )


def test_grasp_next_to_a_joint_limit_is_reported(tmp_path: Path) -> None:
    # f1_j3 at 0.6 rad, 10 mrad below its upper limit 0.61 (f2 mirrored)
    urdf = write_hand(
        tmp_path / "lim.urdf", [(-2, 2), (-2, 2), (-2, 0.61)], [(-2, 2), (-2, 2), (-0.61, 2)]
    )
    h = Hand.load(urdf)
    v = np.array([0.3, 0.4, 0.6, -0.3, -0.4, -0.6, 0.0, 0.0, 0.0])
    g = grasp_at(h, v, gains=5.0, preload=np.array([[0.0, 0.0, 2.0], [0.0, 0.0, 2.0]]))
    check = check_at_rest(g)
    assert check.limit_joint in ("f1_j3", "f2_j3") and check.limit_side in ("upper", "lower")
    assert check.limit_distance == pytest.approx(0.01, abs=1e-9)  # set above, exactly
    assert check.limit_distance < NEAR_LIMIT
    assert any("from its" in r and "joint_limit" in r for r in check.risks())


UNSTABLE = [
    "--object", "sphere", "--radius", "0.02", "--position", "0", "0.14", "0",
    "--fingers", "f1_tip", "f2_tip", "f3_tip", "--squeeze", "20", "--gains", "0.02",
    "--compliance", "1e-3",
]  # fmt: skip


def test_grasp_unstable_at_rest_is_refused_then_marked_by_analyse(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    urdf = write_hand(tmp_path / "h.urdf", WIDE, WIDE)
    out = tmp_path / "weak.toml"
    args = parser().parse_args(["grasp", str(urdf), *UNSTABLE, "-o", str(out)])
    with pytest.raises(GraspCheckError, match="unstable at rest"):
        cmd_grasp(args, io.StringIO())
    assert not out.exists()
    with pytest.warns(UserWarning, match="unstable at rest"):
        args = parser().parse_args(["grasp", str(urdf), *UNSTABLE, "--force", "-o", str(out)])
        stream = io.StringIO()
        assert cmd_grasp(args, stream) == 0
    assert "at rest UNSTABLE" in stream.getvalue()
    capsys.readouterr()
    assert main(["analyse", str(out), "--method", "all"]) == 0
    text = capsys.readouterr().out
    assert "unstable_at_rest" in text
    assert "* the exact (equilibrium) model finds this grasp unstable at rest" in text
    assert "preload" in text
    rows = [r for r in text.splitlines() if r.startswith("(")]
    assert rows and all("*" in r for r in rows)  # every approximate number is marked
    capsys.readouterr()
    assert main(["analyse", str(out), "--method", "linear"]) == 0
    text = capsys.readouterr().out
    assert "* the exact (equilibrium) model finds this grasp unstable at rest" in text


def test_method_all_prints_the_others_when_one_fails(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    from pingrasp.exceptions import SolverError
    from pingrasp.stability.solver import Solver

    real = Solver.solve_many  # (what pingrasp analyse calls: all directions of a method)

    def failing(self: Solver, directions: object, field: str = "direction"):  # type: ignore[no-untyped-def]
        if self.method == "incremental":
            raise SolverError("incremental: the IK did not converge at step 3")
        return real(self, directions, field)  # type: ignore[arg-type]

    monkeypatch.setattr(Solver, "solve_many", failing)
    assert main(["analyse", "paper_planar", "--method", "all", "--direction", "1", "0", "0"]) == 0
    text = capsys.readouterr().out
    assert "incremental: failed: incremental: the IK did not converge at step 3" in text
    header = next(r for r in text.splitlines() if r.startswith("direction"))
    assert "equilibrium alpha" in header and "linear alpha" in header
    assert "incremental alpha" not in header and "limiting" in header


def test_unreachable_message_names_finger_distance_and_independence(hand: Hand) -> None:
    far = Pose(np.array([0.30, 0.14, 0.0]), np.eye(3))  # out of f2's reach (3 x 50 mm)
    with pytest.raises(IKError) as err:
        close_fingers(hand, SPHERE, far, FINGERS)
    text = str(err.value)
    assert re.search(r"finger f\d_tip stays \d+\.\d mm away from the surface", text)
    assert "shares no joint with the other fingers" in text


def test_inspect_shows_tips_positions_and_a_reachable_object(hand: Hand, tmp_path: Path) -> None:
    urdf = write_hand(tmp_path / "h.urdf", WIDE, WIDE)
    stream = io.StringIO()
    assert cmd_inspect(parser().parse_args(["inspect", str(urdf)]), stream) == 0
    text = stream.getvalue()
    assert "tip from" in text and "sphere" in text and "open tip in hand frame" in text
    assert "(40.0, 150.0, 0.0)" in text  # f1's tip at the open pose (zero joints) [mm]
    line = next(r for r in text.splitlines() if r.startswith("suggested object"))
    radius = float(line.split("radius ")[1].split(" m")[0])
    position = [float(v) for v in line.split(" at (")[1].split(")")[0].split(", ")]
    # the suggestion is one the fingers close on together (what inspect claims)
    close_fingers(hand, Sphere(radius), Pose(np.array(position), np.eye(3)), FINGERS)


def test_cli_tip_and_lock(tmp_path: Path) -> None:
    urdf = write_hand(tmp_path / "h.urdf", WIDE, WIDE)
    argv = ["inspect", str(urdf), "--tip", "f1_tip", "0", "0.002", "0", "0.004"]
    argv += ["--lock", "f2_j1=0.1", "--json"]
    stream = io.StringIO()
    assert cmd_inspect(parser().parse_args(argv), stream) == 0
    import json

    info = json.loads(stream.getvalue())
    f1 = next(f for f in info["fingers"] if f["tip_frame"] == "f1_tip")
    assert (f1["tip_source"], f1["tip_radius"], f1["tip_center"]) == ("given", 0.004, [0, 0.002, 0])
    assert "f2_j1" not in [j["name"] for j in info["joints"]]
    with pytest.raises(InputError, match="--lock: expected JOINT=VALUE"):
        cmd_inspect(parser().parse_args(["inspect", str(urdf), "--lock", "f2_j1"]), io.StringIO())


def test_cli_mass_needs_gravity(tmp_path: Path) -> None:
    urdf = write_hand(tmp_path / "h.urdf", WIDE, WIDE)
    argv = ["grasp", str(urdf), "--radius", "0.02", "--position", "0", "0.14", "0"]
    argv += ["--fingers", "f1_tip", "f2_tip", "--mass", "0.1"]
    with pytest.raises(InputError, match=r"--mass: .*--gravity"):
        cmd_grasp(parser().parse_args(argv), io.StringIO())


def test_author_grasp_defaults_are_the_cli_defaults() -> None:
    import inspect as pyinspect

    from pingrasp import constants

    sig = pyinspect.signature(author_grasp)
    assert sig.parameters["gains"].default == constants.DEFAULT_GAINS
    assert sig.parameters["squeeze"].default == constants.DEFAULT_SQUEEZE
    assert sig.parameters["gravity"].default is constants.DEFAULT_GRAVITY
    args = parser().parse_args(["grasp", "x", "--position", "0", "0", "0", "--fingers", "a"])
    assert (args.gains, args.squeeze, args.mu, args.gravity) == (
        constants.DEFAULT_GAINS, constants.DEFAULT_SQUEEZE, constants.DEFAULT_MU, None,
    )  # fmt: skip
    helptext = parser()._subparsers._group_actions[0].choices["grasp"].format_help()  # type: ignore[union-attr]
    assert f"(default: {constants.DEFAULT_GAINS})" in helptext


def test_grasp_that_drops_its_weight_is_refused(tmp_path: Path) -> None:
    urdf = write_hand(tmp_path / "h.urdf", WIDE, WIDE)
    argv = ["grasp", str(urdf), "--radius", "0.02", "--position", "0", "0.14", "0"]
    argv += ["--fingers", "f1_tip", "f2_tip", "f3_tip", "--compliance", "1e-3"]
    argv += ["--mass", "2", "--gravity", "0", "-9.81", "0", "-o", str(tmp_path / "heavy.toml")]
    with pytest.raises(
        GraspCheckError, match=r"does not hold its base load \(19.6 N\): \w+ at \d+% of it"
    ):
        cmd_grasp(parser().parse_args(argv), io.StringIO())
    assert not (tmp_path / "heavy.toml").exists()


def test_rows_past_an_exact_instability_are_marked() -> None:
    """Along a direction where the exact model folds (instability) at 2 N, a linear 5 N is
    marked; a linear number below it, or past a slip of the exact model, is not."""
    from types import SimpleNamespace as R

    from pingrasp.cli.analyse import _disagreements

    eq = [R(alpha_max=2.0, mode="instability"), R(alpha_max=2.0, mode="slip")]
    lin = [R(alpha_max=5.0, mode="slip"), R(alpha_max=5.0, mode="slip")]
    inc = [R(alpha_max=2.01, mode="slip"), R(alpha_max=1.0, mode="slip")]
    marks = _disagreements(None, {"equilibrium": eq, "linear": lin, "incremental": inc})  # type: ignore[arg-type]
    assert marks.rows == {"linear": {0}, "incremental": set()}  # 2.01 is within 1%
    assert len(marks.notes) == 1 and "instability" in marks.notes[0]
