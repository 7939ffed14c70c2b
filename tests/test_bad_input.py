"""Bad input never gives a traceback or a wrong number (issue "Reliability", part 1 and 4).

A table of malformed grasp files, URDFs and command lines, each run through
``pingrasp.cli.main([...])`` in-process: exit status 2, exactly one line on stderr
(``pingrasp: error: <field>: <what was expected>``), nothing on stdout, no traceback. The
TOML files start from ``examples/paper_planar.toml`` and are mutated in ``tmp_path``.

Then: regression cases the fuzzers and the edge-case exploration found (they crashed with
a TypeError, hung, or overflowed before the fix), the missing-mesh warning, and safe
parsing (size caps, DOCTYPE/ENTITY refusal, no eval/exec/pickle/yaml of user files).
"""

from __future__ import annotations

import copy
import io
import os
import tokenize
import tomllib
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from canonical import paper

import pingrasp
from pingrasp.cli import main
from pingrasp.exceptions import InputError, ModelLoadError
from pingrasp.io.grasp_reader import MAX_FILE_BYTES
from pingrasp.io.toml_writer import dumps_toml
from pingrasp.safety import MAX_URDF_BYTES, check_urdf_file, check_urdf_text, read_capped
from pingrasp.stability import max_disturbance

ROOT = Path(__file__).resolve().parents[1]
EXAMPLE = ROOT / "examples" / "paper_planar.toml"
URDF = (ROOT / "urdf" / "planar_two_finger.urdf").read_text(encoding="utf-8")
BASE: dict[str, Any] = tomllib.loads(EXAMPLE.read_text(encoding="utf-8"))
# dumps_toml refuses NaN and inf (a grasp never holds them): these strings become the TOML
# literals nan, inf and -inf after writing, so the loader sees real non-finite floats.
NAN, INF, NINF = "@nan@", "@inf@", "@-inf@"

Mutation = Callable[[dict[str, Any]], None]
Maker = Callable[[Path], list[str]]


# --------------------------------------------------------------------------- helpers


def _keys(path: str) -> list[Any]:
    return [int(k) if k.isdigit() else k for k in path.split(".")]


def put(path: str, value: Any) -> Mutation:
    """Set data[...] at a dotted path ('contacts.1.preload')."""

    def mutate(data: dict[str, Any]) -> None:
        *head, last = _keys(path)
        target = data
        for k in head:
            target = target[k]
        target[last] = value

    return mutate


def drop(path: str) -> Mutation:
    def mutate(data: dict[str, Any]) -> None:
        *head, last = _keys(path)
        target = data
        for k in head:
            target = target[k]
        del target[last]

    return mutate


def rename(path: str, new: str) -> Mutation:
    def mutate(data: dict[str, Any]) -> None:
        *head, last = _keys(path)
        target = data
        for k in head:
            target = target[k]
        target[new] = target.pop(last)

    return mutate


def both(*mutations: Mutation) -> Mutation:
    def mutate(data: dict[str, Any]) -> None:
        for m in mutations:
            m(data)

    return mutate


def toml_text(data: dict[str, Any]) -> str:
    text = dumps_toml(data)
    for raw, literal in ((NAN, "nan"), (INF, "inf"), (NINF, "-inf")):
        text = text.replace(f'"{raw}"', literal)
    return text


def write_grasp(tmp: Path, mutate: Mutation | None = None, name: str = "grasp.toml") -> Path:
    data = copy.deepcopy(BASE)
    if mutate is not None:
        mutate(data)
    path = tmp / name
    path.write_text(toml_text(data), encoding="utf-8")
    return path


def toml(mutate: Mutation, *extra: str, command: str = "analyse") -> Maker:
    """A case: the example mutated, then ``pingrasp <command> FILE <extra>``."""
    return lambda tmp: [command, str(write_grasp(tmp, mutate)), *extra]


def argv(*args: str) -> Maker:
    """A case: a command line on the unmodified example (``{example}`` is its path)."""
    return lambda tmp: [a.replace("{example}", str(EXAMPLE)) for a in args]


def urdf(text: str | bytes | Callable[[str], str], fingers: bool = True) -> Maker:
    """A case: the example whose hand is the URDF ``text`` (or the shipped one edited)."""

    def make(tmp: Path) -> list[str]:
        body = text(URDF) if callable(text) else text
        path = tmp / "hand.urdf"
        if isinstance(body, bytes):
            path.write_bytes(body)
        else:
            path.write_text(body, encoding="utf-8")
        mutate = (
            put("hand.urdf", "hand.urdf")
            if fingers
            else both(put("hand.urdf", "hand.urdf"), drop("hand.fingers"))
        )
        return ["stiffness", str(write_grasp(tmp, mutate))]

    return make


def raw(content: bytes, name: str = "raw.toml") -> Maker:
    def make(tmp: Path) -> list[str]:
        path = tmp / name
        path.write_bytes(content)
        return ["stiffness", str(path)]

    return make


def sub(old: str, new: str, count: int = 1) -> Callable[[str], str]:
    def edit(text: str) -> str:
        assert old in text, old  # the edit must apply (else the case tests nothing)
        return text.replace(old, new, count)

    return edit


def preload(t1: float, n1: float, t2: float, n2: float) -> Mutation:
    return both(put("contacts.0.preload", [t1, n1]), put("contacts.1.preload", [t2, n2]))


# The paper hand with both fingers straight up (q = 0) and the disc between the tips:
# the tips cannot move along the fingers, which is the tangential direction here.
STRETCHED = both(
    put("grasp.q", [0.0] * 6),
    put("object.position", [0.0, 0.3, 0.0]),
    drop("load"),
    drop("analysis"),
)
# Only finger 1 touches: a point contact cannot stop the disc rotating about it.
ONE_CONTACT = both(
    put("contacts", [{"finger": "finger1_tip", "preload": [0.0, 0.0]}]),
    drop("load"),
    drop("analysis"),
)
LAUGHS = (
    '<?xml version="1.0"?>\n<!DOCTYPE lolz [<!ENTITY lol "lol">'
    + "".join(
        f'<!ENTITY lol{k} "{f"&lol{k - 1};" * 10 if k > 1 else "&lol;" * 10}">'
        for k in range(1, 10)
    )
    + ']>\n<robot name="&lol9;"><link name="palm"/></robot>\n'
)
XXE = URDF.replace(
    '<?xml version="1.0"?>',
    '<?xml version="1.0"?>\n<!DOCTYPE robot [<!ENTITY x SYSTEM "file:///etc/passwd">]>',
).replace('<robot name="planar_two_finger">', '<robot name="&x;">')
FIXED_ONLY = (
    '<?xml version="1.0"?>\n<robot name="r"><link name="a"/><link name="b"/>'
    '<joint name="j" type="fixed"><parent link="a"/><child link="b"/></joint></robot>\n'
)


@dataclass(frozen=True)
class Case:
    """A bad input: how to make the command line, and what the error line must contain."""

    id: str
    make: Maker
    expect: tuple[str, ...]


# fmt: off
CASES: list[Case] = [
    # ---------------------------------------------------------------- unknown / misspelt keys
    Case("unknown-top-key", toml(rename("name", "nmae")), ("nmae:", "did you mean 'name'")),
    Case("misspelt-grasp-key", toml(rename("grasp.gains", "gain")),
         ("grasp.gain:", "did you mean 'gains'")),
    Case("misspelt-contact-key", toml(rename("contacts.1.preload", "prelaod")),
         ("contacts[1].prelaod:", "did you mean 'preload'")),
    Case("misspelt-table", toml(rename("object", "objekt")), ("objekt:", "did you mean 'object'")),
    Case("misspelt-option", toml(put("analysis.equilibrium", {"max_stpes": 10})),
         ("analysis.equilibrium.max_stpes:", "did you mean 'max_steps'")),
    Case("misspelt-shape", toml(put("object.shape", "disk")),
         ("object.shape:", "did you mean 'disc'")),
    # ---------------------------------------------------------------- missing keys
    Case("missing-grasp-table", toml(drop("grasp")), ("grasp:", "missing required table")),
    Case("missing-gains", toml(drop("grasp.gains")), ("grasp.gains:", "missing")),
    Case("missing-radius", toml(drop("object.radius")), ("object.radius:", "missing")),
    Case("missing-finger", toml(drop("contacts.0.finger")), ("contacts[0].finger:", "missing")),
    Case("missing-preload", toml(drop("contacts.1.preload")), ("contacts[1].preload:", "missing")),
    # ---------------------------------------------------------------- wrong types and shapes
    Case("gains-string", toml(put("grasp.gains", "five")), ("grasp.gains:", "a string")),
    Case("q-length", toml(put("grasp.q", [0.1] * 5)), ("grasp.q:", "6")),
    Case("q-element-string", toml(put("grasp.q.2", "x")), ("grasp.q[2]:", "expected a number")),
    Case("position-length", toml(put("object.position", [0.0, 0.27])),
         ("object.position:", "3 numbers")),
    Case("preload-3-components", toml(put("contacts.1.preload", [0.0, 5.0, 0.0])),
         ("contacts[1].preload:", "(t, n)")),
    Case("directions-flat", toml(put("analysis.directions", [1.0, 0.0, 0.0])),
         ("analysis.directions[0]:", "a list of 3 components")),
    Case("hand-not-a-table", toml(put("hand", "planar_two_finger")),
         ("hand:", "expected a table [hand]")),
    Case("mass-boolean", toml(put("object.mass", True)), ("object.mass:", "boolean")),
    Case("contacts-empty", toml(put("contacts", [])), ("contacts:", "at least one")),
    # ---------------------------------------------------------------- NaN / inf
    Case("q-nan", toml(put("grasp.q.0", NAN)), ("grasp.q[0]:", "finite")),
    Case("radius-inf", toml(put("object.radius", INF)), ("object.radius:", "finite")),
    Case("gravity-minus-inf", toml(put("load.gravity.1", NINF)), ("load.gravity[1]:", "finite")),
    Case("mu-nan", toml(put("grasp.mu", NAN)), ("grasp.mu:", "finite")),
    Case("direction-nan", toml(put("analysis.directions.0.1", NAN)),
         ("analysis.directions[0][1]:", "finite")),
    Case("cli-direction-nan", argv("analyse", "{example}", "--direction", "nan", "0", "0"),
         ("--direction:", "finite")),
    # ---------------------------------------------------------------- gains, μ, magnitudes
    Case("gains-negative", toml(put("grasp.gains", -1.0)), ("grasp.gains:", "> 0")),
    Case("gains-zero-entry", toml(put("grasp.gains", [5.0] * 5 + [0.0])),
         ("grasp.gains:", "finger2_joint3")),
    Case("gains-table-zero", toml(put("grasp.gains", {"default": 5.0, "finger1_joint1": 0.0})),
         ("grasp.gains.finger1_joint1:", "> 0")),
    Case("gains-huge", toml(put("grasp.gains", 1e15)), ("grasp.gains:", "1e+12")),
    Case("mu-zero", toml(put("grasp.mu", 0.0)), ("grasp.mu:", "> 0")),
    Case("contact-mu-negative", toml(put("contacts.0.mu", -0.5)), ("contacts[0].mu:", "> 0")),
    Case("compliance-negative", toml(put("grasp.compliance", -1e-3)),
         ("grasp.compliance:", ">= 0")),
    Case("mass-overflows", toml(put("object.mass", 1e200)), ("object.mass:", "1e+12")),
    Case("squeeze-zero", toml(both(drop("contacts.0.preload"), drop("contacts.1.preload"),
                                   put("grasp.squeeze", 0.0))), ("grasp.squeeze:", "> 0")),
    # ---------------------------------------------------------------- zero-norm directions
    Case("direction-zero", toml(put("analysis.directions", [[0.0, 0.0, 0.0]])),
         ("analysis.directions[0]:", "non-zero norm")),
    Case("cli-direction-zero", argv("analyse", "{example}", "--direction", "0", "0", "0"),
         ("--direction:", "non-zero norm")),
    Case("cli-direction-size", argv("analyse", "{example}", "--direction", "1", "0"),
         ("--direction:", "3 components")),
    Case("cli-direction-out-of-plane",
         argv("analyse", "{example}", "--direction", "0", "0", "1", "0", "0", "0"),
         ("--direction:", "outside the analysed motions")),
    Case("cli-direction-not-a-number", argv("analyse", "{example}", "--direction", "1", "x", "0"),
         ("argument --direction", "invalid float value: 'x'")),
    # ---------------------------------------------------------------- frames, contacts
    Case("tip-frame-missing", toml(put("hand.fingers", ["finger1_tip", "finger2_tipp"])),
         ("hand.fingers:", "did you mean 'finger2_tip'")),
    Case("contact-finger-unknown", toml(put("contacts.0.finger", "finger3_tip")),
         ("contacts[0].finger:", "did you mean")),
    Case("object-not-touched", toml(put("object.position", [0.0, 0.5, 0.0])),
         ("contacts[0]:", "misses the object")),
    Case("object-penetrated", toml(put("object.radius", 0.12)),
         ("contacts[0]:", "penetrates the object")),
    Case("surface-missing-without-q", toml(drop("grasp.q")), ("contacts[0].surface:", "angle")),
    # ---------------------------------------------------------------- internal forces
    Case("preload-not-in-null-G", toml(preload(3.0, 5.0, 3.0, 5.0)),
         ("contacts[*].preload:", "null(G)")),
    Case("preload-outside-cones", toml(preload(0.0, -5.0, 0.0, -5.0)),
         ("contacts[*].preload:", "friction cone")),
    Case("squeeze-and-preload", toml(put("grasp.squeeze", 5.0)), ("grasp.squeeze:", "not both")),
    # ---------------------------------------------------------------- URDF problems
    Case("urdf-not-xml", urdf("this is not xml"), ("hand.urdf:", "not well-formed XML")),
    Case("urdf-truncated", urdf(URDF[:3000]), ("hand.urdf:", "not well-formed XML", "line 77")),
    Case("urdf-binary", urdf(b"\x00\xff\xfe" * 64), ("hand.urdf:", "not well-formed XML")),
    Case("urdf-not-robot", urdf('<?xml version="1.0"?><foo/>'),
         ("hand.urdf:", "expected a <robot> root element")),
    Case("urdf-no-finger-chains", urdf(FIXED_ONLY, fingers=False), ("hand:", "no finger chain")),
    Case("urdf-missing-file", toml(put("hand.urdf", "robots/none.urdf")),
         ("hand.urdf:", "not found")),
    Case("urdf-duplicate-link",
         urdf(sub('<link name="finger1_tip">', '<link name="finger1_link3">')),
         ("hand.urdf:", "link 'finger1_link3' is defined twice")),
    Case("urdf-zero-axis", urdf(sub('<axis xyz="0 0 1"/>', '<axis xyz="0 0 0"/>')),
         ("hand.urdf:", "finger1_joint1", "non-zero axis")),
    Case("urdf-nan-origin", urdf(sub('<origin xyz="0.1 0 0" rpy="0 0 0"/>',
                                     '<origin xyz="nan 0 0" rpy="0 0 0"/>')),
         ("hand.urdf:", "finger1_joint1", "finite")),
    Case("urdf-inverted-limits", urdf(sub('lower="-2.0944" upper="2.0944"',
                                          'lower="2.0944" upper="-2.0944"')),
         ("hand.urdf:", "lower <= upper")),
    Case("urdf-cycle", urdf(sub('<parent link="palm"/>\n    <child link="finger1_link1"/>',
                                '<parent link="finger1_tip"/>\n    <child link="finger1_link1"/>')),
         ("hand.urdf:", "not connected to the root", "cycle")),
    Case("urdf-planar-joint", urdf(sub('type="revolute"', 'type="planar"')),
         ("hand:", "1-DoF joints")),
    Case("urdf-doctype", urdf(XXE), ("hand.urdf:", "DOCTYPE", "refuses")),
    Case("urdf-billion-laughs", urdf(LAUGHS), ("hand.urdf:", "DOCTYPE", "refuses")),
    # ---------------------------------------------------------------- methods and options
    Case("method-misspelt", toml(put("analysis.method", "equilibrum")),
         ("analysis.method:", "did you mean 'equilibrium'")),
    Case("cli-method-unknown", argv("analyse", "{example}", "--method", "exact"),
         ("argument --method", "invalid choice: 'exact'")),
    Case("option-max-newton-zero", toml(put("analysis.equilibrium", {"max_newton": 0})),
         ("analysis.equilibrium.max_newton:", ">= 1")),
    Case("option-tol-above-one", toml(put("analysis.equilibrium", {"tol": 2.0})),
         ("analysis.equilibrium.tol:", "below 1")),
    Case("option-step-above-alpha-limit",
         toml(put("analysis.incremental", {"step": 2000.0}), "--method", "incremental"),
         ("analysis.incremental.step:", "alpha_limit")),
    Case("cli-step-negative", argv("analyse", "{example}", "--method", "incremental", "--step",
                                   "-1"), ("--step:", "> 0")),
    Case("cli-step-not-a-number", argv("analyse", "{example}", "--method", "incremental",
                                       "--step", "abc"), ("argument --step", "invalid float")),
    Case("cli-step-without-incremental", argv("analyse", "{example}", "--step", "0.1"),
         ("--step:", "--method incremental")),
    Case("cli-unknown-option", argv("analyse", "{example}", "--frobnicate"),
         ("unrecognized arguments: --frobnicate",)),
    Case("cli-missing-grasp", argv("analyse"), ("analyse:", "required: GRASP")),
    Case("cli-unknown-command", argv("frobnicate"), ("invalid choice: 'frobnicate'",)),
    # ---------------------------------------------------------------- the grasp file itself
    Case("grasp-file-missing", argv("analyse", "no_such_grasp.toml"), ("not found",)),
    Case("grasp-file-directory", lambda tmp: ["stiffness", str(tmp)], ("not a regular file",)),
    Case("grasp-file-device", argv("stiffness", "/dev/zero"), ("not a regular file",)),
    Case("grasp-file-empty-name", argv("stiffness", ""), ("grasp file:", "got ''")),
    Case("grasp-file-invalid-toml", raw(b"[hand\nurdf = 1\n"), ("not valid TOML", "line 1")),
    Case("grasp-file-not-utf8", raw(b'name = "\xe9"\n'), ("line 1: not UTF-8",)),
    Case("grasp-file-over-1-MiB", raw(b"#" * (MAX_FILE_BYTES + 1)), ("1 MiB",)),
    # ---------------------------------------------------------------- degenerate grasps
    Case("stretched-fingers-linear", toml(STRETCHED, "--method", "linear"),
         ("linear:", "singular", "finger1_tip t", "stretched finger")),
    Case("one-contact-unresisted", toml(ONE_CONTACT), ("unresisted", "rotation about axis")),
    # (max_newton = 1 alone now converges on shorter steps and a retry with 4x the budget;
    # with a tolerance below round-off the limit could not be located. Issue 12, session
    # 4: a failed continuation is retried with tight path points, which locates it: that
    # case is now test_max_newton_1_with_a_tolerance_below_round_off_is_retried)
    Case("solver-max-steps-2", toml(put("analysis.equilibrium", {"max_steps": 2})),
         ("equilibrium:", "base load", "2 continuation steps")),
]
# fmt: on


# --------------------------------------------------------------------------- issue 13

# Makers for the cases of issue 13 ("Reliability II"): raw text edits, task files,
# continuous joints, deep nesting, huge integers, non-regular files, sizes, writes.
BIG = "1" * 400  # a 400-digit integer (OverflowError in float() before the fix)


def text_edit(old: str, new: str, *extra: str, command: str = "analyse") -> Maker:
    """A case: the example's TOML text with ``old`` replaced by ``new`` (no round trip)."""

    def make(tmp: Path) -> list[str]:
        text = EXAMPLE.read_text(encoding="utf-8")
        assert old in text, old
        path = tmp / "edited.toml"
        path.write_text(text.replace(old, new, 1), encoding="utf-8")
        return [command, str(path), *extra]

    return make


TASK = (ROOT / "examples" / "paper_task.toml").read_text(encoding="utf-8")


def task(body: str | Callable[[str], str], *extra: str) -> Maker:
    """A case: ``pingrasp sweep EXAMPLE --task FILE`` with a task file ``body``."""

    def make(tmp: Path) -> list[str]:
        path = tmp / "task.toml"
        path.write_text(body(TASK) if callable(body) else body, encoding="utf-8")
        return ["sweep", str(EXAMPLE), "--param", "gain=4:6:2", "--task", str(path),
                "--out", str(tmp / "sweep"), *extra]  # fmt: skip

    return make


def sweep_args(*args: str) -> Maker:
    """A case: ``pingrasp sweep EXAMPLE ARGS --out TMP/sweep`` (``{tmp}`` expanded)."""

    def make(tmp: Path) -> list[str]:
        rest = [a.replace("{tmp}", str(tmp)) for a in args]
        if "--out" not in rest:
            rest += ["--out", str(tmp / "sweep")]
        return ["sweep", str(EXAMPLE), *rest]

    return make


def with_tmp(*args: str, setup: Callable[[Path], None] | None = None) -> Maker:
    """A case: a command line with ``{tmp}`` and ``{example}`` expanded, after ``setup``."""

    def make(tmp: Path) -> list[str]:
        if setup is not None:
            setup(tmp)
        return [a.replace("{tmp}", str(tmp)).replace("{example}", str(EXAMPLE)) for a in args]

    return make


def deep(open_: str, close: str, n: int) -> bytes:
    inner = "1" if open_ == "{a = " else ""
    return f"x = {open_ * n}{inner}{close * n}\n".encode()


def _planted_sweep(tmp: Path) -> None:
    (tmp / "sweep").mkdir()
    (tmp / "sweep" / "rows.csv").symlink_to(tmp / "victim")


def _fifo(tmp: Path) -> None:
    os.mkfifo(tmp / "fifo.toml")


def _continuous(scale: float) -> Maker:
    """The example on a continuous-joint copy of its hand, the first (cos, sin) scaled."""
    import math
    import re

    def make(tmp: Path) -> list[str]:
        text = re.sub(r"\s*<limit[^>]*/>", "", URDF.replace('type="revolute"', 'type="continuous"'))
        (tmp / "cont.urdf").write_text(text, encoding="utf-8")
        angles = [-math.pi / 6, math.pi / 6, math.pi / 6, math.pi / 6, -math.pi / 6, -math.pi / 6]
        q = [v for a in angles for v in (math.cos(a), math.sin(a))]
        q[0], q[1] = scale * q[0], scale * q[1]
        return ["stiffness", str(write_grasp(tmp, both(put("hand.urdf", "cont.urdf"),
                                                       put("grasp.q", q))))]  # fmt: skip

    return make


def _no_limit(text: str) -> str:
    return sub('<limit lower="-2.0944" upper="2.0944" effort="5.0" velocity="3.0"/>', "")(text)


VIEW = ("--no-server", "--html", "{tmp}/scene.html")

# fmt: off
CASES += [
    # ---------------------------------------------------------------- 7. deep TOML
    Case("toml-500-nested-arrays", raw(deep("[", "]", 500)), ("nested more than 32 deep",)),
    Case("toml-2000-nested-inline-tables", raw(deep("{a = ", "}", 2000)),
         ("nested more than 32 deep",)),
    Case("toml-33-nested-arrays", raw(deep("[", "]", 33)), ("line 1", "the limit is 32")),
    Case("toml-nested-directions", toml(put("analysis.directions", [[[1.0], [2.0], [3.0]]])),
         ("analysis.directions[0][0]:", "expected a number")),
    Case("task-500-nested-arrays", task("x = " + "[" * 500 + "]" * 500 + "\n"),
         ("task file", "nested more than 32 deep")),
    Case("task-nested-inline-tables", task("x = " + "{a = " * 100 + "1" + "}" * 100 + "\n"),
         ("task file", "nested more than 32 deep")),
    # ---------------------------------------------------------------- 8. huge integers
    Case("int400-radius", text_edit("radius = 0.1 ", f"radius = {BIG} "),
         ("object.radius:", "400 digits")),
    Case("int400-mass", text_edit("mass = 1.0 ", f"mass = {BIG} "), ("object.mass:", "400 digits")),
    Case("int400-gains", text_edit("gains = 5.0 ", f"gains = {BIG} "),
         ("grasp.gains:", "400 digits")),
    Case("int400-mu", text_edit("mu = 1.0 ", f"mu = -{BIG} "), ("grasp.mu:", "400 digits")),
    Case("int400-compliance", text_edit("compliance = 0.0 ", f"compliance = {BIG} "),
         ("grasp.compliance:", "400 digits")),
    Case("int400-q", text_edit("    -0.5235987755982988, 0.5235987755982988, 0.5235987755982988,\n",
                               f"    {BIG}, 0.5235987755982988, 0.5235987755982988,\n"),
         ("grasp.q[0]:", "400 digits")),
    Case("int400-position", text_edit("position = [0.0, ", f"position = [{BIG}, "),
         ("object.position[0]:", "400 digits")),
    Case("int400-preload", text_edit("preload = [0.0, 5.0] ", f"preload = [0.0, {BIG}] "),
         ("contacts[0].preload[1]:", "400 digits")),
    Case("int400-gravity", text_edit("gravity = [0.0, -9.81, 0.0]", f"gravity = [0, -{BIG}, 0]"),
         ("load.gravity[1]:", "400 digits")),
    Case("int400-direction", text_edit("    [-1.0, 0.0, 0.0],", f"    [-{BIG}, 0, 0],"),
         ("analysis.directions[2][0]:", "400 digits")),
    Case("int400-step", text_edit("step = 0.01 ", f"step = {BIG} "),
         ("analysis.incremental.step:", "400 digits")),
    Case("int400-max-newton", toml(put("analysis.equilibrium", {"max_newton": int(BIG)})),
         ("analysis.equilibrium.max_newton:", "<= 1000000000", "400 digits")),
    Case("int400-contact-tol", toml(put("grasp.contact_tol", int(BIG))),
         ("grasp.contact_tol:", "400 digits")),
    Case("int400-squeeze", toml(both(drop("contacts.0.preload"), drop("contacts.1.preload"),
                                     put("grasp.squeeze", int(BIG)))),
         ("grasp.squeeze:", "400 digits")),
    Case("int400-gains-table", toml(put("grasp.gains", {"default": 5.0, "finger1_joint1": int(BIG)})),  # noqa: E501
         ("grasp.gains.finger1_joint1:", "400 digits")),
    Case("int400-locked", toml(put("hand.locked", {"finger1_joint1": int(BIG)})),
         ("hand.locked.finger1_joint1:", "400 digits")),
    Case("int5000-literal", raw(b"x = " + b"9" * 5000 + b"\n"), ("not valid TOML", "4300 digits")),
    Case("task-int400-mass", task(sub("mass = 1.0 ", f"mass = {BIG} ")), ("mass:", "400 digits")),
    Case("task-int400-threshold", task(sub("threshold = 0.7 ", f"threshold = {BIG} ")),
         ("threshold:", "400 digits")),
    Case("task-int400-waypoint", task(sub("position = [0.0, 0.0]", f"position = [{BIG}, 0.0]")),
         ("waypoints[0].position[0]:", "400 digits")),
    # ---------------------------------------------------------------- 9/14. non-regular files
    Case("task-dev-zero", argv("sweep", "{example}", "--param", "gain=1:2:2", "--task",
                               "/dev/zero", "--out", "/nonexistent/o"),
         ("task file", "/dev/zero", "not a regular file")),
    Case("task-directory", lambda tmp: ["sweep", str(EXAMPLE), "--param", "gain=1:2:2", "--task",
                                        str(tmp), "--out", str(tmp / "o")],
         ("task file", "not a regular file")),
    Case("task-fifo", with_tmp("sweep", "{example}", "--param", "gain=1:2:2", "--task",
                               "{tmp}/fifo.toml", "--out", "{tmp}/o", setup=_fifo),
         ("task file", "not a regular file")),
    Case("task-missing", argv("sweep", "{example}", "--param", "gain=1:2:2", "--task",
                              "no_such_task.toml", "--out", "/nonexistent/o"),
         ("task file", "not found")),
    Case("grasp-file-fifo", with_tmp("stiffness", "{tmp}/fifo.toml", setup=_fifo),
         ("not a regular file",)),
    Case("hand-urdf-dev-zero", toml(put("hand.urdf", "/dev/zero")),
         ("hand.urdf:", "/dev/zero", "not a regular file")),
    Case("hand-urdf-directory", toml(put("hand.urdf", "/tmp")), ("hand.urdf:", "not a regular file")),  # noqa: E501
    Case("hand-urdf-fifo", lambda tmp: (_fifo(tmp), ["stiffness", str(write_grasp(
        tmp, put("hand.urdf", str(tmp / "fifo.toml"))))])[1], ("hand.urdf:", "not a regular file")),
    Case("inspect-dev-zero", argv("inspect", "/dev/zero"), ("not a regular file",)),
    Case("grasp-file-empty", raw(b""), ("hand:", "missing required table")),
    Case("grasp-file-bom", raw(b'\xef\xbb\xbfname = "x"\n'), ("not valid TOML", "line 1")),
    Case("grasp-file-nul", raw(b'name = "a\x00b"\n'), ("not valid TOML",)),
    Case("grasp-file-duplicate-key", raw(b'name = "a"\nname = "b"\n'), ("not valid TOML",)),
    # ---------------------------------------------------------------- 5. continuous joints
    Case("continuous-pair-length-2", _continuous(2.0),
         ("grasp.q:", "finger1_joint1", "length 2", "unit length")),
    Case("continuous-pair-length-0.5", _continuous(0.5), ("grasp.q:", "length 0.5")),
    Case("continuous-pair-zero", _continuous(0.0), ("grasp.q:", "length 0")),
    # ---------------------------------------------------------------- 11. urdfdom's own errors
    Case("urdf-unknown-joint-type", urdf(sub('type="revolute"', 'type="wobble"')),
         ("hand.urdf:", "finger1_joint1", "unknown type 'wobble'")),
    Case("urdf-missing-joint-type", urdf(sub(' type="revolute"', "")),
         ("hand.urdf:", "finger1_joint1", "has no type")),
    Case("urdf-empty-joint-type", urdf(sub('type="revolute"', 'type=""')), ("has no type",)),
    Case("urdf-revolute-without-limit", urdf(_no_limit),
         ("hand.urdf:", "finger1_joint1", "is revolute but has no <limit>")),
    Case("urdf-prismatic-without-limit",
         urdf(lambda s: _no_limit(sub('type="revolute"', 'type="prismatic"')(s))),
         ("is prismatic but has no <limit>",)),
    Case("urdf-limit-without-effort", urdf(sub(' effort="5.0"', "")), ("missing effort=",)),
    Case("urdf-limit-without-velocity", urdf(sub(' velocity="3.0"', "")), ("missing velocity=",)),
    Case("urdf-joint-without-parent", urdf(sub('<parent link="palm"/>', "")),
         ("finger1_joint1", "has no <parent link=...>")),
    Case("urdf-joint-child-undefined", urdf(sub('<child link="finger1_link1"/>',
                                                '<child link="nowhere"/>')),
         ("child link 'nowhere' is not defined",)),
    Case("urdf-link-without-name", urdf(sub('<link name="finger1_tip">', "<link>")),
         ("has no name",)),
    Case("urdf-joint-twice", urdf(sub('<joint name="finger2_joint1"', '<joint name="finger1_joint1"')),  # noqa: E501
         ("joint 'finger1_joint1' is defined twice",)),
    Case("urdf-stray-link", urdf(sub("</robot>", '<link name="stray"/></robot>')),
         ("expected one root link, got 2",)),
    Case("urdf-negative-mass", urdf(lambda s: sub("</robot>", '<link name="m"><inertial><mass '
                                    'value="-1"/></inertial></link><joint name="jm" type="fixed">'
                                    '<parent link="palm"/><child link="m"/></joint></robot>')(s)),
         ("link 'm' <mass>", "mass >= 0")),
    Case("urdf-axis-two-numbers", urdf(sub('<axis xyz="0 0 1"/>', '<axis xyz="0 1"/>')),
         ("<axis>", "3 finite number")),
    Case("urdf-rpy-text", urdf(sub('<origin xyz="0.1 0 0" rpy="0 0 0"/>',
                                   '<origin xyz="0.1 0 0" rpy="a b c"/>')),
         ("<origin>", 'rpy="a b c"')),
    Case("urdf-limit-inf", urdf(sub('upper="2.0944"', 'upper="inf"')), ("<limit>", "finite")),
    Case("urdf-external-dtd", urdf('<?xml version="1.0"?>\n<!DOCTYPE robot SYSTEM '
                                   '"http://example.invalid/r.dtd">\n<robot name="r"/>'),
         ("DOCTYPE", "refuses")),
    Case("urdf-no-links", urdf('<?xml version="1.0"?>\n<robot name="r"></robot>'),
         ("no <link> elements",)),
    Case("urdf-empty-file", urdf(""), ("not well-formed XML",)),
    Case("urdf-over-16-mib", lambda tmp: (
        (tmp / "hand.urdf").open("wb").truncate(MAX_URDF_BYTES + 1),
        ["stiffness", str(write_grasp(tmp, put("hand.urdf", "hand.urdf")))])[1],
         ("hand.urdf:", "16 MiB")),
    Case("inspect-unknown-joint-type",
         lambda tmp: ((tmp / "h.urdf").write_text(sub('type="revolute"', 'type="wobble"')(URDF)),
                      ["inspect", str(tmp / "h.urdf")])[1], ("unknown type 'wobble'",)),
    Case("inspect-revolute-without-limit",
         lambda tmp: ((tmp / "h.urdf").write_text(_no_limit(URDF)),
                      ["inspect", str(tmp / "h.urdf")])[1], ("has no <limit>",)),
    # ---------------------------------------------------------------- more grasp-file values
    Case("quaternion-zero", toml(both(drop("object.rpy"), put("object.quat_xyzw", [0.0] * 4))),
         ("object.quat_xyzw:", "non-zero quaternion")),
    Case("rpy-and-quaternion", toml(put("object.quat_xyzw", [0.0, 0.0, 0.0, 1.0])),
         ("give one rotation",)),
    Case("rotation-not-orthonormal", toml(both(drop("object.rpy"),
                                              put("object.rotation", [[2.0, 0, 0], [0, 1.0, 0],
                                                                      [0, 0, 1.0]]))),
         ("object.rotation",)),
    Case("contact-finger-twice", toml(put("contacts.1.finger", "finger1_tip")),
         ("contacts[1].finger:", "already used")),
    Case("surface-with-q", toml(put("contacts.0.surface", [0.0])),
         ("contacts[0].surface:", "only used when grasp.q is absent")),
    Case("q-start-with-q", toml(put("grasp.q_start", [0.0] * 6)), ("grasp.q_start:", "remove one")),
    Case("cone-unknown", toml(put("grasp.cone", "pyramidal")), ("grasp.cone:", "did you mean")),
    Case("object-dofs-planar", toml(put("grasp.object_dofs", [0, 1])), ("grasp.object_dofs:",)),
    Case("contact-tol-negative", toml(put("grasp.contact_tol", -1e-3)), ("grasp.contact_tol:", "> 0")),  # noqa: E501
    Case("compliance-subnormal", toml(put("grasp.compliance", 1e-14)),
         ("grasp.compliance:", "rigid")),
    Case("compliance-wrong-length", toml(put("grasp.compliance", [1e-3, 1e-3, 1e-3])),
         ("grasp.compliance:",)),
    Case("gains-unknown-joint", toml(put("grasp.gains", {"default": 5.0, "finger9_joint1": 1.0})),
         ("grasp.gains.finger9_joint1:", "did you mean")),
    Case("gains-list-negative", toml(put("grasp.gains", [5.0] * 5 + [-1.0])),
         ("grasp.gains:", "finger2_joint3")),
    Case("wrench-wrong-length", toml(put("load.wrench", [1.0, 2.0])), ("load.wrench:",)),
    Case("gravity-without-mass", toml(drop("object.mass")), ("object.mass:", "missing")),
    Case("directions-empty", toml(put("analysis.directions", [])),
         ("analysis.directions:", "at least one")),
    Case("analysis-unknown-table", toml(put("analysis.exact", {})),
         ("analysis.exact:", "not found")),
    Case("option-step-negative", toml(put("analysis.incremental", {"step": -0.1})),
         ("analysis.incremental.step:", "> 0")),
    Case("option-max-steps-float", toml(put("analysis.equilibrium", {"max_steps": 10.5})),
         ("analysis.equilibrium.max_steps:", "integer")),
    # record_path is an option of the solver protocol (a grasp file may set it): a
    # non-boolean value is the bad input
    Case("option-record-path", toml(put("analysis.equilibrium", {"record_path": "yes"})),
         ("analysis.equilibrium.record_path:", "True or False")),
    Case("name-with-newline", toml(put("name", "a\nb")), ("name:", "control characters")),
    Case("space-unknown", toml(put("space", "3d")), ("space:", "not found")),
    Case("fingers-empty", toml(put("hand.fingers", [])), ("hand.fingers:", "at least one")),
    Case("root-link-unknown", toml(put("hand.root_link", "wrist")), ("hand.root_link:",)),
    Case("locked-unknown-joint", toml(put("hand.locked", {"elbow": 0.0})), ("hand.locked:",)),
    Case("hand-name-unknown", toml(put("hand.urdf", "allegro_rigth_hand")),
         ("hand.urdf:", "did you mean 'allegro_right_hand'")),
    Case("radius-datetime", text_edit("radius = 0.1 ", "radius = 1979-05-27 "),
         ("object.radius:", "expected a number")),
    Case("radius-table", toml(put("object.radius", {"r": 0.1})), ("object.radius:", "a table")),
    Case("radius-negative", toml(put("object.radius", -0.1)), ("object.radius",)),
    Case("q-inf", toml(put("grasp.q.3", INF)), ("grasp.q[3]:", "finite")),
    Case("q-too-long", toml(put("grasp.q", [0.1] * 7)), ("grasp.q:", "6")),
    Case("mu-list", toml(put("grasp.mu", [1.0, 1.0])), ("grasp.mu:", "expected a number")),
    Case("mass-string", toml(put("object.mass", "1 kg")), ("object.mass:", "a string")),
    # ---------------------------------------------------------------- CLI: analyse / stiffness
    Case("cli-direction-inf", argv("analyse", "{example}", "--direction", "inf", "0", "0"),
         ("--direction:", "finite")),
    Case("cli-direction-1e400", argv("analyse", "{example}", "--direction", "1e400", "0", "0"),
         ("--direction:", "finite")),
    Case("cli-direction-4-components",
         argv("analyse", "{example}", "--direction", "1", "0", "0", "0"), ("--direction:",)),
    Case("cli-second-direction-zero", argv("analyse", "{example}", "--direction", "1", "0", "0",
                                           "--direction", "0", "0", "0"),
         ("--direction[1]:", "non-zero norm")),
    Case("cli-step-nan", argv("analyse", "{example}", "--method", "incremental", "--step", "nan"),
         ("--step:", "> 0")),
    Case("cli-step-zero", argv("analyse", "{example}", "--method", "incremental", "--step", "0"),
         ("--step:", "> 0")),
    Case("cli-step-inf", argv("analyse", "{example}", "--method", "incremental", "--step", "inf"),
         ("--step:", "> 0")),
    Case("cli-json-dev-full", argv("analyse", "{example}", "--method", "linear", "--json",
                                   "/dev/full"), ("--json:", "'/dev/full'", "not a regular file")),
    Case("cli-json-missing-folder", argv("analyse", "{example}", "--method", "linear", "--json",
                                         "/nonexistent/r.json"),
         ("--json:", "/nonexistent/r.json", "does not exist")),
    Case("cli-json-directory", with_tmp("analyse", "{example}", "--method", "linear", "--json",
                                        "{tmp}"), ("--json:", "not a regular file")),
    Case("cli-stiffness-extra-argument", argv("stiffness", "{example}", "more"),
         ("unrecognized arguments: more",)),
    Case("cli-stiffness-deep-toml", raw(deep("[", "]", 100)), ("nested more than 32 deep",)),
    # ---------------------------------------------------------------- CLI: sweep / optimise
    Case("sweep-param-no-equals", sweep_args("--param", "gain"), ("--param:", "NAME=LO:HI:N")),
    Case("sweep-param-n-zero", sweep_args("--param", "gain=1:2:0"), ("--param:", "N >= 1")),
    Case("sweep-param-not-numbers", sweep_args("--param", "gain=a:b:3"), ("--param:", "gain")),
    Case("sweep-param-twice", sweep_args("--param", "gain=1:2:2", "--param", "gain=1:3:2"),
         ("--param:", "given twice")),
    Case("sweep-grid-1e8-points", sweep_args("--param", "gain=1:2:100000000"),
         ("--param:", "100000000 points", "limit is 1000000")),
    Case("sweep-grid-product", sweep_args("--param", "gain=1:2:2000", "--param", "mu=0.5:1:2000"),
         ("--param:", "4000000 points")),
    Case("sweep-grid-400-digit-n", sweep_args("--param", f"gain=1:2:{BIG}"),
         ("--param:", "about 10^399 points")),
    Case("sweep-sobol-1e8-samples", sweep_args("--param", "gain=1:2", "--design", "sobol",
                                               "--samples", "100000000"),
         ("--samples:", "100000000 points")),
    Case("sweep-max-points-configured", sweep_args("--param", "gain=1:2:30", "--max-points", "10"),
         ("--param:", "30 points", "limit is 10")),
    Case("sweep-max-points-zero", sweep_args("--param", "gain=1:2:3", "--max-points", "0"),
         ("argument --max-points", "positive integer")),
    Case("sweep-samples-with-grid", sweep_args("--param", "gain=1:2:3", "--samples", "4"),
         ("--samples:", "sampled design")),
    Case("sweep-sobol-without-samples", sweep_args("--param", "gain=1:2", "--design", "sobol"),
         ("--samples:", "needs --samples")),
    Case("sweep-grid-with-bounds-only", sweep_args("--param", "gain=1:2"), ("--param:", "LO:HI:N")),
    Case("sweep-threshold-negative", sweep_args("--param", "gain=1:2:2", "--threshold", "-1"),
         ("--threshold:", ">= 0")),
    Case("sweep-threshold-nan", sweep_args("--param", "gain=1:2:2", "--threshold", "nan"),
         ("--threshold:",)),
    Case("sweep-seed-negative", sweep_args("--param", "gain=1:2", "--seed", "-1"),
         ("argument --seed", ">= 0")),
    Case("sweep-chunksize-zero", sweep_args("--param", "gain=1:2:2", "--chunksize", "0"),
         ("argument --chunksize",)),
    Case("sweep-jobs-zero", sweep_args("--param", "gain=1:2:2", "--jobs", "0"),
         ("argument --jobs",)),
    Case("sweep-dask-and-jobs", sweep_args("--param", "gain=1:2:2", "--dask", "tcp://x:1",
                                           "--jobs", "2"), ("--jobs:", "drop --jobs")),
    Case("sweep-method-unknown", sweep_args("--param", "gain=1:2:2", "--method", "exact"),
         ("argument --method",)),
    Case("sweep-param-unknown", sweep_args("--param", "gian=1:2:2", "--jobs", "1"),
         ("gian",)),
    Case("sweep-out-dev-full", sweep_args("--param", "gain=1:2:2", "--out", "/dev/full"),
         ("--out:", "/dev/full", "not a folder")),
    Case("sweep-out-is-a-file", with_tmp("sweep", "{example}", "--param", "gain=1:2:2", "--out",
                                         "{example}"), ("--out:", "not a folder")),
    Case("sweep-resume-nothing", sweep_args("--param", "gain=1:2:2", "--resume"),
         ("resume:", "no sweep to resume")),
    Case("sweep-planted-rows-symlink", with_tmp("sweep", "{example}", "--param", "gain=1:2:2",
                                                "--out", "{tmp}/sweep", setup=_planted_sweep),
         ("out:", "already holds a sweep")),
    Case("sweep-task-and-direction", task(TASK, "--direction", "1", "0", "0"),
         ("--direction:", "from --task")),
    Case("task-waypoint-1e200", task(sub("position = [0.0, 0.0]", "position = [1e200, 0.0]")),
         ("waypoints[0].position[0]:", "magnitude <= 1e+06")),
    Case("task-gravity-length", task(sub("gravity = [0.0, -9.81]", "gravity = [0.0, -9.81, 0.0]")),
         ("gravity:", "components like the waypoints")),
    Case("task-one-waypoint", task('mass = 1.0\n[[waypoints]]\nposition = [0.0, 0.0]\n'),
         ("waypoints:", "at least two")),
    Case("task-coincident-waypoints", task(sub("position = [-0.1414213562373095, "
                                               "-0.1414213562373095]", "position = [0.0, 0.0]")),
         ("waypoints:", "coincide")),
    Case("task-unknown-key", task(sub("threshold = 0.7 ", "treshold = 0.7 ")),
         ("task:", "did you mean 'threshold'")),
    Case("task-mass-negative", task(sub("mass = 1.0 ", "mass = -1.0 ")), ("mass:", "> 0")),
    Case("task-threshold-negative", task(sub("threshold = 0.7 ", "threshold = -0.7 ")),
         ("threshold:", ">= 0")),
    Case("task-mass-string", task(sub("mass = 1.0 ", 'mass = "heavy" ')), ("mass:", "a string")),
    Case("task-not-utf8", lambda tmp: ((tmp / "t.toml").write_bytes(b'name = "\xe9"\n'),
                                       ["sweep", str(EXAMPLE), "--param", "gain=1:2:2", "--task",
                                        str(tmp / "t.toml"), "--out", str(tmp / "o")])[1],
         ("task file", "not UTF-8")),
    Case("optimise-grid-form", argv("optimise", "{example}", "--param", "gain=1:2:3"),
         ("--param:", "NAME=LO:HI")),
    Case("optimise-objective-unknown", argv("optimise", "{example}", "--param", "gain=1:2",
                                            "--objective", "best"), ("--objective", "not found")),
    Case("optimise-samples-zero", argv("optimise", "{example}", "--param", "gain=1:2",
                                       "--samples", "0"), ("argument --samples",)),
    Case("optimise-param-twice", argv("optimise", "{example}", "--param", "gain=1:2",
                                      "--param", "gain=1:3"), ("--param:", "given twice")),
    # ---------------------------------------------------------------- CLI: hands, paper
    Case("inspect-unknown-hand", argv("inspect", "allegro_rigth_hand"),
         ("hand:", "did you mean 'allegro_right_hand'")),
    Case("grasp-object-unknown", argv("grasp", "planar_two_finger", "--object", "cube"),
         ("argument --object", "invalid choice")),
    Case("paper-jobs-zero", argv("paper", "--out", "/nonexistent/p", "--jobs", "0"),
         ("argument --jobs",)),
    Case("paper-out-dev-full", argv("paper", "--out", "/dev/full", "--quick"),
         ("--out:", "/dev/full", "not a folder")),
    Case("paper-out-missing", argv("paper"), ("required: --out",)),
    # ---------------------------------------------------------------- CLI: the viewer command
    Case("view-no-server-without-html", argv("view", "{example}", "--no-server"),
         ("--no-server:", "add --html FILE")),
    Case("view-missing-grasp", argv("view"), ("view:", "required: GRASP")),
    Case("view-method-unknown", argv("view", "{example}", "--method", "exact"),
         ("argument --method",)),
    Case("view-grasp-not-found", argv("view", "no_such_grasp.toml", "--no-server", "--html",
                                      "/nonexistent/s.html"), ("not found",)),
    Case("view-zero-direction", with_tmp("view", "{example}", "--direction", "0", "0", "0", *VIEW),
         ("non-zero norm",)),
    Case("view-nan-direction", with_tmp("view", "{example}", "--direction", "nan", "0", "0",
                                        *VIEW), ("finite",)),
    Case("view-deep-toml", lambda tmp: ((tmp / "d.toml").write_bytes(deep("[", "]", 200)),
                                        ["view", str(tmp / "d.toml"), "--no-server", "--html",
                                         str(tmp / "s.html")])[1], ("nested more than 32 deep",)),
    Case("view-dev-zero-hand", lambda tmp: ["view", str(write_grasp(
        tmp, put("hand.urdf", "/dev/zero"))), "--no-server", "--html", str(tmp / "s.html")],
         ("hand.urdf:", "not a regular file")),
    Case("view-unknown-joint-type", lambda tmp: [
        "view", urdf(sub('type="revolute"', 'type="wobble"'))(tmp)[1], "--no-server", "--html",
        str(tmp / "s.html")], ("unknown type 'wobble'",)),
    Case("view-continuous-pair", lambda tmp: [
        "view", _continuous(2.0)(tmp)[1], "--no-server", "--html", str(tmp / "s.html")],
         ("grasp.q:", "length 2")),
]
# fmt: on


_NUMERIC = (
    "nan",
    "inf",
    "huge",
    "overflow",
    "zero",
    "negative",
    "int400",
    "int5000",
    "1e200",
    "1e8",
    "1e400",
    "continuous",
    "stretched",
    "one-contact",
    "solver-",
    "preload",
    "compliance",
    "mu-",
    "subnormal",
    "quaternion",
    "rotation",
    "points",
    "digit",
)
_CLI = ("cli-", "sweep-", "optimise-", "paper-", "grasp-object", "task-")


def case_group(case_id: str) -> str:
    """The group a case counts in (docs/reliability.md): the first rule that matches."""
    if case_id.startswith("view-"):
        return "viewer"
    if case_id.startswith(("urdf-", "inspect-", "hand-urdf-")):
        return "urdf"
    if any(word in case_id for word in _NUMERIC):
        return "numerics"
    if case_id.startswith(_CLI):
        return "cli"
    return "toml"


def test_the_table_is_large_and_distinct() -> None:
    assert len({c.id for c in CASES}) == len(CASES) >= 150
    groups: dict[str, int] = {}
    for c in CASES:
        groups[case_group(c.id)] = groups.get(case_group(c.id), 0) + 1
    assert set(groups) == {"toml", "urdf", "cli", "numerics", "viewer"}
    assert min(groups.values()) >= 10, groups


@pytest.mark.parametrize("case", CASES, ids=[c.id for c in CASES])
def test_bad_input_exits_2_with_one_line(
    case: Case, tmp_path: Path, capfd: pytest.CaptureFixture[str]
) -> None:
    # capfd, not capsys: what Pinocchio's C++ side prints on file descriptor 2 counts too
    args = case.make(tmp_path)
    capfd.readouterr()
    status = main(args)
    captured = capfd.readouterr()
    assert status == 2, (status, captured.err)
    lines = captured.err.splitlines()
    assert len(lines) == 1, captured.err
    line = lines[0]
    assert line.startswith("pingrasp: error: "), line
    for text in case.expect:
        assert text in line, f"{text!r} not in {line!r}"
    assert "Traceback" not in captured.err
    assert captured.out == ""


def test_max_newton_1_with_a_tolerance_below_round_off_is_retried(
    tmp_path: Path, capfd: pytest.CaptureFixture[str]
) -> None:
    """The former bad-input case "solver-max-newton-1" (issue 12, session 4).

    With ``max_newton = 1`` and ``newton_tol = 1e-15`` the continuation along (∓1, 0, 0)
    cannot locate its limit (the event function seems to jump inside the bracket); the
    solver now retries it with path points corrected to 1e-2 of ``newton_tol`` and finds
    the default options' answer. The first failure still says where: α, the step number
    and size.
    """
    opts = {"max_newton": 1, "newton_tol": 1e-15}
    args = toml(put("analysis.equilibrium", opts))(tmp_path)
    capfd.readouterr()
    assert main(args) == 0
    assert "Traceback" not in capfd.readouterr().err
    grasp = pingrasp.load_grasp(EXAMPLE)
    default = max_disturbance(grasp, [-1.0, 0.0, 0.0], "equilibrium")
    res = max_disturbance(grasp, [-1.0, 0.0, 0.0], "equilibrium", **opts)
    assert res.mode == default.mode == "instability"
    assert res.alpha_max == pytest.approx(default.alpha_max, rel=1e-8)  # (tol; measured 2e-16)
    first = res.diagnostics["retried"]
    for text in ("equilibrium:", "alpha =", "(step ", "arclength step"):
        assert text in first, first


@pytest.mark.skipif(os.name != "posix" or os.geteuid() == 0, reason="root reads any file")
def test_unreadable_urdf(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    args = urdf(URDF)(tmp_path)
    (tmp_path / "hand.urdf").chmod(0)
    assert main(args) == 2
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1 and "hand.urdf: " in err[0] and "cannot be read" in err[0]


def test_missing_mesh_warns_and_still_analyses(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """A URDF naming a mesh that is nowhere: one warning line, and the analysis runs."""
    text = URDF.replace(
        '<geometry><sphere radius="0.008"/></geometry>',
        '<geometry><mesh filename="package://nowhere/meshes/tip.stl"/></geometry>',
        1,
    )
    assert text != URDF
    (tmp_path / "hand.urdf").write_text(text, encoding="utf-8")
    path = write_grasp(tmp_path, put("hand.urdf", "hand.urdf"))
    assert main(["analyse", str(path), "--method", "linear"]) == 0
    captured = capsys.readouterr()
    err = captured.err.splitlines()
    assert len(err) == 1, captured.err
    # one line for the mesh (the rest of the geometry loads; pingrasp.model.meshes)
    assert err[0].startswith("pingrasp: warning: hand: mesh 'package://nowhere/meshes/tip.stl'")
    assert "not found" in err[0] and ".cpp" not in err[0]
    # the same six linear limits as the shipped hand (the mesh is only drawn)
    assert main(["analyse", str(EXAMPLE), "--method", "linear"]) == 0
    reference = capsys.readouterr().out.splitlines()
    assert captured.out.splitlines()[1:] == reference[1:]  # line 0 names the file


# --------------------------------------------------------------------------- regressions


def _grasp_kwargs_build(**kwargs: Any) -> Callable[[], object]:
    from pingrasp.model.grasp import Grasp
    from pingrasp.model.objects import Disc, Pose
    from pingrasp.paper.casestudy import PAPER_CENTRE, PAPER_FINGERS, PAPER_Q

    hand = paper().hand
    defaults: dict[str, Any] = {"gains": 5.0, "preload": [[0.0, 5.0], [0.0, 5.0]]}
    defaults.update(kwargs)
    return lambda: Grasp.from_configuration(
        hand, PAPER_Q, Disc(0.1), Pose(PAPER_CENTRE, np.eye(3)), PAPER_FINGERS, **defaults
    )


def _solve(method: str, **options: Any) -> Callable[[], object]:
    return lambda: max_disturbance(paper(), [1.0, 0.0, 0.0], method, **options)


# (id, the call, the field of the InputError). Each crashed, hung or gave a misleading
# error before the fix (found by tests/test_fuzz.py's option fuzzer or by exploration).
# fmt: off
REGRESSIONS: list[tuple[str, Callable[[], object], str]] = [
    # TypeError from np.isfinite on a string
    ("linear-alpha-limit-string", _solve("linear", alpha_limit="big"), "options.alpha_limit"),
    # TypeError in range() with a float
    ("equilibrium-max-newton-float", _solve("equilibrium", max_newton=1.5), "options.max_newton"),
    # silently accepted; a wrong (coarse) alpha_max
    ("equilibrium-tol-above-one", _solve("equilibrium", tol=2.0), "options.tol"),
    ("equilibrium-record-path-string", _solve("equilibrium", record_path="no"),
     "options.record_path"),
    # looped ~1e12 times (never returned)
    ("incremental-step-tiny", _solve("incremental", step=1e-9), "options.step"),
    # returned alpha_max = 0 with mode search_limit although nothing was searched
    ("incremental-step-above-limit", _solve("incremental", step=5.0, alpha_limit=1.0),
     "options.step"),
    # the analysis overflowed: "q: joint values must be finite", a ValueError from scipy
    # (zero-norm quaternion) or an OverflowError (int(inf)) instead of naming the mass
    ("mass-1e200", _grasp_kwargs_build(mass=1e200, gravity=[0.0, -9.81, 0.0]), "object.mass"),
    ("base-load-1e13", _grasp_kwargs_build(base_load=[1e13, 0, 0, 0, 0, 0]), "base_load"),
    ("squeeze-1e13", _grasp_kwargs_build(preload=None, squeeze=1e13), "squeeze"),
    ("gains-1e13", _grasp_kwargs_build(gains=1e13), "gains"),
    ("mu-1e7", _grasp_kwargs_build(mu=1e7), "contacts[finger1_tip].mu"),
    ("compliance-1e7", _grasp_kwargs_build(compliance=1e7), "compliance"),
]
# fmt: on


@pytest.mark.parametrize(
    ("call", "field"), [r[1:] for r in REGRESSIONS], ids=[r[0] for r in REGRESSIONS]
)
def test_regressions_raise_input_errors(call: Callable[[], object], field: str) -> None:
    with pytest.raises(InputError) as info:
        call()
    assert info.value.field == field
    assert "\n" not in str(info.value)


def test_numbers_below_the_magnitude_caps_still_analyse() -> None:
    """The caps refuse only what double precision cannot analyse: a 1e9 N weight is a
    valid input, and the grasp says it cannot hold it (exactly: 10 N of friction)."""
    heavy = _grasp_kwargs_build(mass=1e8, gravity=[0.0, -9.81, 0.0])()
    for method in ("equilibrium", "linear", "incremental"):
        options = {"step": 1e3, "alpha_limit": 1e4} if method == "incremental" else {}
        res = max_disturbance(heavy, [1.0, 0.0, 0.0], method, **options)  # type: ignore[arg-type]
        assert res.mode == "base_load_not_held" and res.alpha_max == 0.0


# --------------------------------------------------------------------------- safe parsing


def test_read_capped_refuses_large_and_growing_files(tmp_path: Path) -> None:
    path = tmp_path / "f.bin"
    path.write_bytes(b"x" * 100)
    assert read_capped(path, 100, "f") == b"x" * 100
    with pytest.raises(ModelLoadError, match=r"f: .* is 100 bytes; the limit is 99 bytes"):
        read_capped(path, 99, "f")
    with pytest.raises(ModelLoadError, match="not a regular file"):
        read_capped("/dev/zero", 10, "f")  # endless: never read
    with pytest.raises(ModelLoadError, match="not found"):
        read_capped(tmp_path / "none", 10, "f")


def test_urdf_over_16_mib_is_refused_before_reading(tmp_path: Path) -> None:
    path = tmp_path / "huge.urdf"
    with path.open("wb") as fh:  # sparse: 16 MiB + 1 byte without writing them
        fh.truncate(MAX_URDF_BYTES + 1)
    with pytest.raises(ModelLoadError, match=r"limit is 16777216 bytes \(16 MiB\)"):
        check_urdf_file(path)
    with pytest.raises(ModelLoadError, match="16 MiB"):
        check_urdf_text(b" " * (MAX_URDF_BYTES + 1))


@pytest.mark.parametrize(
    "text",
    [
        LAUGHS,
        XXE,
        '<?xml version="1.0"?>\n<!DOCTYPE robot SYSTEM "http://example.invalid/r.dtd">\n'
        '<robot name="r"><link name="a"/></robot>',
        # UTF-16: a byte scan for "<!DOCTYPE" would miss it; expat's handler does not
        (
            '<?xml version="1.0" encoding="UTF-16"?>\n<!DOCTYPE r [<!ENTITY a "b">]>\n'
            '<robot name="&a;"><link name="a"/></robot>'
        ).encode("utf-16"),
    ],
    ids=["billion-laughs", "external-entity", "external-dtd", "utf16-entity"],
)
def test_urdf_doctype_and_entities_are_refused(text: str | bytes) -> None:
    with pytest.raises(ModelLoadError, match=r"line 2: declares a <!DOCTYPE>; .* refuses"):
        check_urdf_text(text, "x.urdf")


@pytest.mark.slow
def test_shipped_and_example_robot_data_urdfs_pass_the_check() -> None:
    """No false alarms on real URDFs: the shipped hand and every example-robot-data
    URDF with links pass (ur3.urdf there is an empty <robot/> xacro leftover)."""
    from pingrasp.model.catalogue import example_robot_data_share

    root = check_urdf_file(ROOT / "urdf" / "planar_two_finger.urdf")
    assert root.tag == "robot" and len(root.findall("joint")) == 8
    try:
        share = example_robot_data_share()
    except ModelLoadError:  # pragma: no cover - example-robot-data is a dependency
        pytest.skip("example-robot-data is not installed")
    checked = 0
    for path in sorted(share.glob("example-robot-data/robots/**/*.urdf")):
        try:
            check_urdf_file(path)
            checked += 1
        except ModelLoadError as exc:
            assert "no <link> elements" in str(exc), str(exc)
    assert checked >= 30


def test_toml_cap_is_one_mib() -> None:
    assert MAX_FILE_BYTES == 1 << 20
    assert MAX_URDF_BYTES == 16 << 20


# Code that could execute or unpickle data: none may touch a user file. Each allowed use
# is vetted here with the reason.
FORBIDDEN_CALLS = ("eval", "exec", "compile", "__import__")
FORBIDDEN_MODULES = ("pickle", "cPickle", "dill", "cloudpickle", "marshal", "shelve", "yaml")
ALLOWED = {
    # sweep() pickles its own build function to ship it to worker threads/processes and
    # unpickles that payload; no file and no user data is ever unpickled.
    ("design/sweep.py", "pickle"),
    # the same for the design-of-experiments sweep: dumps its own build function (a hash
    # token and the payload selection's workers unpickle)
    ("design/optimise.py", "pickle"),
}


def _code_tokens(path: Path) -> list[tokenize.TokenInfo]:
    """The file's tokens without comments and strings (docstrings mention these words)."""
    tokens = tokenize.generate_tokens(io.StringIO(path.read_text(encoding="utf-8")).readline)
    return [t for t in tokens if t.type not in (tokenize.COMMENT, tokenize.STRING)]


def test_no_eval_exec_pickle_or_yaml_load_in_the_package() -> None:
    package = Path(pingrasp.__file__).parent
    found = []
    files = sorted(package.rglob("*.py"))
    assert len(files) >= 20
    for path in files:
        tokens = _code_tokens(path)
        rel = path.relative_to(package).as_posix()
        for i, tok in enumerate(tokens):
            if tok.type != tokenize.NAME:
                continue
            nxt = tokens[i + 1].string if i + 1 < len(tokens) else ""
            prev = tokens[i - 1].string if i else ""
            if tok.string in FORBIDDEN_CALLS and nxt == "(" and prev != ".":
                found.append((rel, tok.string, tok.start[0]))
            if tok.string in FORBIDDEN_MODULES and (rel, tok.string) not in ALLOWED:
                found.append((rel, tok.string, tok.start[0]))
    assert found == [], f"eval/exec/pickle/yaml in pingrasp: {found}"


def test_the_scanner_finds_what_it_looks_for(tmp_path: Path) -> None:
    """The scan above is not vacuous: it sees real uses and ignores strings/comments."""
    path = tmp_path / "m.py"
    path.write_text(
        '"""eval( pickle yaml.load("""\n# exec(\nimport pickle\nx = eval("1")\n',
        encoding="utf-8",
    )
    names = [t.string for t in _code_tokens(path) if t.type == tokenize.NAME]
    assert names == ["import", "pickle", "x", "eval"]


def test_a_joint_named_like_a_link_is_legal_urdf(tmp_path):
    # found by tests/test_fuzz.py (Pinocchio's "Several frames match" reached the command
    # line); URDF allows a joint and a link of one name: the fingertip is the link's frame
    import pinocchio as pin

    from pingrasp import Hand

    text = (ROOT / "urdf" / "planar_two_finger.urdf").read_text(encoding="utf-8")
    path = tmp_path / "same_names.urdf"
    path.write_text(text.replace('<joint name="finger2_joint1"', '<joint name="finger1_tip"'))
    hand = Hand.from_urdf(path)
    tip = hand.finger("finger1_tip")
    assert hand.model.frames[tip.tip_frame_id].name == "finger1_tip"
    assert hand.model.frames[tip.tip_frame_id].type == pin.FrameType.BODY
