"""Tests for pingrasp.io.grasp_reader: reading, validating and writing TOML grasp files."""

from __future__ import annotations

import copy
import dataclasses
import math
import shutil
import tomllib
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from canonical import (
    ALLEGRO_MU,
    SPHERE_CENTRE,
    SPHERE_DIRS,
    SPHERE_RADIUS,
    allegro,
    paper,
    sphere_params,
    unit,
)

from pingrasp.exceptions import (
    ContactError,
    InputError,
    InternalForceError,
    ModelLoadError,
    PinGraspError,
    UnknownNameError,
)
from pingrasp.io.grasp_reader import (
    MAX_FILE_BYTES,
    grasp_file_from_dict,
    grasp_from_dict,
    load_grasp,
    load_grasp_file,
    shipped_examples,
)
from pingrasp.io.grasp_writer import dump_grasp, grasp_to_dict
from pingrasp.io.toml_writer import dumps_toml
from pingrasp.model.catalogue import shipped_urdf
from pingrasp.model.contact import Space
from pingrasp.model.grasp import Grasp
from pingrasp.model.hand import Hand
from pingrasp.model.objects import Pose, Sphere
from pingrasp.paper.casestudy import PAPER_Q, TASK_DIRECTIONS

ROOT = Path(__file__).resolve().parents[1]
EXAMPLE = ROOT / "examples" / "paper_planar.toml"

# Writing and reading a grasp repeats the same float operations on the same bits (floats
# are written with repr, which round-trips exactly), so the two grasps agree to round-off;
# 1e-12 (m, rad, N, N/m relative to values <= ~3e3) is the brief's bound and far below any
# real error (a wrong contact or sign changes Ko by >= 1e-2 relative).
TOL = 1e-12


def example_dict() -> dict[str, Any]:
    return tomllib.loads(EXAMPLE.read_text(encoding="utf-8"))


def assert_same_grasp(a: Grasp, b: Grasp, tol: float = TOL) -> None:
    np.testing.assert_allclose(a.q, b.q, rtol=0, atol=tol)
    np.testing.assert_allclose(a.pose.matrix(), b.pose.matrix(), rtol=0, atol=tol)
    np.testing.assert_allclose(a.gains, b.gains, rtol=0, atol=tol)
    np.testing.assert_allclose(a.base_load, b.base_load, rtol=0, atol=tol)
    assert a.shape == b.shape
    assert a.space == b.space
    assert (a.mass, a.cone, a.name) == (b.mass, b.cone, b.name)
    assert a.hand.finger_names == b.hand.finger_names
    assert [f.tip_radius for f in a.hand.fingers] == [f.tip_radius for f in b.hand.fingers]
    assert a.fingers == b.fingers
    for ca, cb in zip(a.contacts, b.contacts, strict=True):
        assert ca.mu == cb.mu
        for name in ("point", "frame", "local_point", "compliance", "preload"):
            np.testing.assert_allclose(getattr(ca, name), getattr(cb, name), rtol=0, atol=tol)
    ka, kb = a.object_stiffness(), b.object_stiffness()
    np.testing.assert_allclose(ka, kb, rtol=0, atol=tol * np.max(np.abs(ka)))


# ----------------------------------------------------------------------------- examples


def test_paper_example_equals_paper_grasp() -> None:
    grasp = load_grasp(EXAMPLE)
    ref = paper()
    ko = grasp.object_stiffness()
    np.testing.assert_allclose(ko, ref.object_stiffness(), rtol=0, atol=TOL * np.max(np.abs(ko)))
    np.testing.assert_allclose(grasp.q, ref.q, rtol=0, atol=TOL)
    np.testing.assert_allclose(grasp.preload_vector(), ref.preload_vector(), rtol=0, atol=TOL)
    np.testing.assert_allclose(grasp.base_load, ref.base_load, rtol=0, atol=TOL)
    np.testing.assert_allclose(grasp.base_load, [0.0, -9.81, 0.0, 0.0, 0.0, 0.0], atol=TOL)
    assert_same_grasp(grasp, ref)


def test_paper_example_analysis_section() -> None:
    gf = load_grasp_file(EXAMPLE)
    assert gf.method == "equilibrium"
    assert gf.directions is not None
    np.testing.assert_allclose(gf.directions, TASK_DIRECTIONS, rtol=0, atol=TOL)
    assert gf.options_for("incremental") == {"step": 0.01}
    assert gf.options_for("linear") == {}
    assert gf.path == EXAMPLE


def test_example_by_name_is_the_shipped_file() -> None:
    assert "paper_planar" in shipped_examples()
    by_name = load_grasp_file("paper_planar")
    assert by_name.path is not None and by_name.path.resolve() == EXAMPLE.resolve()
    assert_same_grasp(by_name.grasp, load_grasp("paper_planar.toml"))


def test_unknown_example_name_suggests_the_closest() -> None:
    with pytest.raises(ModelLoadError, match="did you mean 'paper_planar'"):
        load_grasp("paper_planr")


# ---------------------------------------------------------------------------- round trip


def roundtrip(grasp: Grasp, tmp_path: Path, **kwargs: Any) -> Grasp:
    path = dump_grasp(grasp, tmp_path / "g.toml", **kwargs)
    return load_grasp(path)


def test_roundtrip_paper(tmp_path: Path) -> None:
    ref = paper()
    back = roundtrip(ref, tmp_path)
    assert_same_grasp(ref, back)
    text = (tmp_path / "g.toml").read_text()
    assert 'urdf = "planar_two_finger"' in text  # a hand loaded by name is written by name
    assert "gravity = [0.0, -9.81, 0.0]" in text


def test_roundtrip_paper_variant_per_contact_values(tmp_path: Path) -> None:
    # contact 1 moved by IK, anisotropic fingertip compliance, joint-specific gains and a
    # per-contact friction coefficient: everything that must come back per contact/joint
    base = paper(contact_angle=-0.3, compliance=(1e-3, 2e-3), weight=False)
    gains = np.array([5.0, 4.0, 3.0, 2.0, 1.5, 1.0])
    contacts = [base.contacts[0], dataclasses.replace(base.contacts[1], mu=0.7)]
    ref = base.replace(gains=gains, contacts=contacts, base_load=np.array([0.5, 0, 0, 0, 0, 0.01]))
    back = roundtrip(ref, tmp_path)
    assert_same_grasp(ref, back)
    data = tomllib.loads((tmp_path / "g.toml").read_text())
    assert data["contacts"][1]["mu"] == 0.7 and "mu" not in data["contacts"][0]
    assert data["load"] == {"wrench": [0.5, 0.0, 0.01]}


def test_roundtrip_spatial_rotated_allegro(tmp_path: Path) -> None:
    # a rotated sphere (pose written as a rotation matrix), restricted object motions,
    # joint names that need quoted TOML keys ("joint_0.0") and non-zero tip radii
    ref3 = allegro(3)
    hand = ref3.hand
    pose = Pose.from_xyz_rpy(SPHERE_CENTRE[3], [0.3, -0.2, 0.5])
    params = {f: sphere_params(tuple(pose.rotation.T @ unit(u))) for f, u in SPHERE_DIRS[3].items()}
    gains = {"default": 3.0, "joint_0.0": 2.5, "joint_13.0": 4.0}
    ref = Grasp.from_contact_points(
        hand,
        Sphere(SPHERE_RADIUS),
        pose,
        params,
        q_start=ref3.q,
        gains=gains,
        mu=ALLEGRO_MU,
        squeeze=3.0,
        compliance=[1e-4, 1e-4, 5e-4],
        object_dofs=(0, 1, 2, 5),
        mass=0.1,
        gravity=[0.0, 0.0, -9.81],
        name="rotated",
    )
    directions = [[1.0, 0.0, 0.0, 0.0], [0.0, 0.0, 1.0, 0.2]]
    back_file = load_grasp_file(dump_grasp(ref, tmp_path / "g.toml", directions=directions))
    assert_same_grasp(ref, back_file.grasp)
    assert back_file.grasp.space == Space.spatial((0, 1, 2, 5))
    np.testing.assert_array_equal(back_file.directions, directions)
    text = (tmp_path / "g.toml").read_text()
    assert '"joint_0.0" = 2.5' in text and "rotation = [" in text


def test_roundtrip_urdf_path_is_relative(tmp_path: Path) -> None:
    (tmp_path / "robots").mkdir()
    urdf = tmp_path / "robots" / "my_hand.urdf"
    shutil.copy(shipped_urdf("planar_two_finger"), urdf)
    hand = Hand.load(urdf)
    ref = paper().replace(hand=hand)
    out = tmp_path / "grasps"
    out.mkdir()
    back = roundtrip(ref, out)
    assert 'urdf = "../robots/my_hand.urdf"' in (out / "g.toml").read_text()
    assert back.hand.urdf_path is not None
    assert back.hand.urdf_path.resolve() == urdf.resolve()
    assert_same_grasp(ref, back)


def test_dict_roundtrip_without_file() -> None:
    ref = paper()
    data = grasp_to_dict(ref, directions=TASK_DIRECTIONS, method="linear")
    gf = grasp_file_from_dict(tomllib.loads(dumps_toml(data)))
    assert gf.method == "linear"
    assert_same_grasp(ref, gf.grasp)


def test_dumps_toml_quotes_and_escapes() -> None:
    data = {
        "a": 'x "y" \\ z\tq\x7f é',
        "nested": {"key with space": 1, "k.dot": [1.5e-300, -0.0, 1e16], "t": True},
        "arr": [{"x": 1}, {"x": 2}],
    }
    assert tomllib.loads(dumps_toml(data)) == data
    with pytest.raises(InputError, match="non-finite"):
        dumps_toml({"bad": math.nan})


# ------------------------------------------------------------------------ other inputs


def test_ik_placement_from_surface_parameters() -> None:
    data = example_dict()
    del data["grasp"]["q"]
    data["grasp"]["q_start"] = PAPER_Q.tolist()
    data["contacts"][0]["surface"] = [0.0]
    data["contacts"][1]["surface"] = math.pi  # a scalar is accepted for one parameter
    grasp = grasp_from_dict(data, ROOT / "examples")
    # the IK solves to 1e-10 m from the paper's own configuration, which is already exact
    assert_same_grasp(grasp, paper(), tol=1e-9)


def test_gains_table_quaternion_overrides_and_wrench() -> None:
    data = example_dict()
    data["grasp"]["gains"] = {"default": 5.0, "finger1_joint2": 3.0}
    data["grasp"]["compliance"] = [1e-3, 2e-3]
    data["contacts"][1]["compliance"] = 4e-3
    data["contacts"][0]["mu"] = 0.6
    del data["object"]["rpy"]
    data["object"]["quat_xyzw"] = [0.0, 0.0, 0.0, 2.0]  # normalised to the identity
    data["load"]["wrench"] = [1.0, 2.0, 0.05]
    del data["analysis"]
    gf = grasp_file_from_dict(data)
    g = gf.grasp
    np.testing.assert_array_equal(g.gains, [5.0, 3.0, 5.0, 5.0, 5.0, 5.0])
    np.testing.assert_array_equal(g.contacts[0].compliance, [1e-3, 0.0, 2e-3])
    np.testing.assert_array_equal(g.contacts[1].compliance, [4e-3, 0.0, 4e-3])
    assert [c.mu for c in g.contacts] == [0.6, 1.0]
    np.testing.assert_allclose(g.base_load, [1.0, 2.0 - 9.81, 0.0, 0.0, 0.0, 0.05], atol=TOL)
    np.testing.assert_allclose(g.pose.rotation, np.eye(3), atol=TOL)
    assert gf.directions is None and gf.method == "equilibrium"
    assert gf.grasp.name == "paper"


def test_squeeze_instead_of_preload() -> None:
    data = example_dict()
    for c in data["contacts"]:
        del c["preload"]
    data["grasp"]["squeeze"] = 5.0
    grasp = grasp_from_dict(data)
    np.testing.assert_allclose(grasp.preload_vector(), paper().preload_vector(), atol=TOL)


# ------------------------------------------------------------------------- malformed


def _set(path: str, value: Any) -> Callable[[dict[str, Any]], None]:
    """A mutation setting data[...] at a dotted path ('contacts.1.preload')."""

    def mutate(data: dict[str, Any]) -> None:
        keys: list[Any] = [int(k) if k.isdigit() else k for k in path.split(".")]
        target = data
        for k in keys[:-1]:
            target = target[k]
        target[keys[-1]] = value

    return mutate


def _delete(path: str) -> Callable[[dict[str, Any]], None]:
    def mutate(data: dict[str, Any]) -> None:
        keys: list[Any] = [int(k) if k.isdigit() else k for k in path.split(".")]
        target = data
        for k in keys[:-1]:
            target = target[k]
        del target[keys[-1]]

    return mutate


def _both(*mutations: Callable[[dict[str, Any]], None]) -> Callable[[dict[str, Any]], None]:
    def mutate(data: dict[str, Any]) -> None:
        for m in mutations:
            m(data)

    return mutate


def _rename(path: str, new: str) -> Callable[[dict[str, Any]], None]:
    def mutate(data: dict[str, Any]) -> None:
        keys: list[Any] = [int(k) if k.isdigit() else k for k in path.split(".")]
        target = data
        for k in keys[:-1]:
            target = target[k]
        target[new] = target.pop(keys[-1])

    return mutate


# dumps_toml refuses NaN and inf (a grasp never holds them); these strings are replaced by
# the TOML literals nan and inf after writing, so the reader sees real non-finite floats.
RAW_NAN, RAW_INF = "@raw:nan@", "@raw:inf@"


def toml_text(data: dict[str, Any]) -> str:
    text = dumps_toml(data)
    return text.replace(f'"{RAW_NAN}"', "nan").replace(f'"{RAW_INF}"', "inf")


# (case id, mutation of the paper example, exception type, field, text in the message)
# fmt: off
MALFORMED: list[tuple[str, Callable[[dict[str, Any]], None], type[Exception], str, str]] = [
    ("unknown-top-key", _rename("name", "nmae"), UnknownNameError, "nmae", "did you mean 'name'"),
    ("unknown-contact-key", _rename("contacts.1.preload", "prelod"), UnknownNameError,
     "contacts[1].prelod", "did you mean 'preload'"),
    ("unknown-object-key", _rename("object.radius", "radious"), UnknownNameError,
     "object.radious", "did you mean 'radius'"),
    ("preload-length", _set("contacts.1.preload", [0.0, 5.0, 0.0]), InputError,
     "contacts[1].preload", "(t, n)"),
    ("preload-string", _set("contacts.0.preload", "5 N"), InputError, "contacts[0].preload",
     "a string"),
    ("q-length", _set("grasp.q", PAPER_Q[:5].tolist()), InputError, "grasp.q", "6"),
    ("q-nan", _set("grasp.q", [*PAPER_Q[:2], RAW_NAN, *PAPER_Q[3:]]), InputError, "grasp.q[2]",
     "finite"),
    ("radius-inf", _set("object.radius", RAW_INF), InputError, "object.radius", "finite"),
    ("radius-negative", _set("object.radius", -0.1), InputError, "object.radius", "positive"),
    ("mass-negative", _set("object.mass", -1.0), InputError, "object.mass", ">= 0"),
    ("gains-string", _set("grasp.gains", "five"), InputError, "grasp.gains", "a string"),
    ("gains-zero", _set("grasp.gains", 0.0), InputError, "grasp.gains", "> 0"),
    ("gains-unknown-joint", _set("grasp.gains", {"default": 5.0, "finger1_joint9": 1.0}),
     UnknownNameError, "grasp.gains.finger1_joint9", "finger1_joint1"),
    ("mu-missing", _delete("grasp.mu"), InputError, "grasp.mu", "missing"),
    ("mu-bool", _set("grasp.mu", True), InputError, "grasp.mu", "boolean"),
    ("contact-mu-zero", _set("contacts.0.mu", 0.0), InputError, "contacts[0].mu", "> 0"),
    ("finger-unknown", _set("contacts.0.finger", "finger3_tip"), UnknownNameError,
     "contacts[0].finger", "did you mean"),
    ("finger-twice", _set("contacts.1.finger", "finger1_tip"), InputError, "contacts[1].finger",
     "already used by contacts[0]"),
    ("hand-unknown", _set("hand.urdf", "planar_two_fingers"), UnknownNameError, "hand.urdf",
     "did you mean 'planar_two_finger'"),
    ("shape-unknown", _set("object.shape", "disk"), UnknownNameError, "object.shape",
     "did you mean 'disc'"),
    ("gravity-length", _set("load.gravity", [0.0, -9.81]), InputError, "load.gravity", "(3,)"),
    ("gravity-without-mass", _delete("object.mass"), InputError, "object.mass", "load.gravity"),
    ("method-unknown", _set("analysis.method", "equilibrum"), UnknownNameError,
     "analysis.method", "did you mean 'equilibrium'"),
    ("direction-length", _set("analysis.directions", [[1.0, 0.0, 0.0], [1.0, 0.0]]),
     InputError, "analysis.directions[1]", "3 components"),
    ("direction-zero", _set("analysis.directions", [[0.0, 0.0, 0.0]]), InputError,
     "analysis.directions[0]", "non-zero"),
    ("option-negative", _set("analysis.incremental.step", -0.01), InputError,
     "analysis.incremental.step", "> 0"),
    ("option-unknown", _set("analysis.incremental.tol", 1e-6), UnknownNameError,
     "analysis.incremental.tol", "step"),
    ("squeeze-and-preload", _set("grasp.squeeze", 5.0), InputError, "grasp.squeeze",
     "not both"),
    ("preload-missing", _delete("contacts.1.preload"), InputError, "contacts[1].preload",
     "missing"),
    ("preload-not-internal", _both(_set("contacts.0.preload", [3.0, 5.0]),
                                   _set("contacts.1.preload", [3.0, 5.0])),
     InternalForceError, "contacts[*].preload", "null(G)"),
    ("tip-misses-object", _set("object.position", [0.0, 0.3, 0.0]), ContactError, "contacts[0]",
     "misses the object"),
    ("cone-unknown", _set("grasp.cone", "pyramidal"), UnknownNameError, "grasp.cone",
     "did you mean 'pyramid'"),
    ("dofs-planar", _set("grasp.object_dofs", [0, 1, 5]), InputError, "grasp.object_dofs",
     "planar"),
    ("surface-with-q", _set("contacts.0.surface", [0.0]), InputError, "contacts[0].surface",
     "grasp.q"),
    ("surface-missing", _delete("grasp.q"), InputError, "contacts[0].surface", "angle"),
    ("contacts-not-list", _set("contacts", {"finger": "finger1_tip"}), InputError, "contacts",
     "a list"),
    ("contacts-empty", _set("contacts", []), InputError, "contacts", "at least one"),
    ("compliance-negative", _set("grasp.compliance", -1e-3), InputError, "grasp.compliance",
     ">= 0"),
    ("two-rotations", _set("object.quat_xyzw", [0.0, 0.0, 0.0, 1.0]), InputError,
     "object.quat_xyzw", "one rotation"),
    ("rotation-not-orthonormal", _both(_delete("object.rpy"),
                                       _set("object.rotation", [[1, 0, 0], [0, 2, 0], [0, 0, 1]])),
     InputError, "object.rotation", "orthonormal"),
    ("hand-missing", _delete("hand"), InputError, "hand", "missing"),
    ("space-unknown", _set("space", "3d"), UnknownNameError, "space", "planar"),
]
# fmt: on


@pytest.mark.parametrize(
    ("mutate", "exc_type", "field", "text"),
    [case[1:] for case in MALFORMED],
    ids=[case[0] for case in MALFORMED],
)
def test_malformed_input(
    tmp_path: Path,
    mutate: Callable[[dict[str, Any]], None],
    exc_type: type[Exception],
    field: str,
    text: str,
) -> None:
    data = copy.deepcopy(example_dict())
    mutate(data)
    path = tmp_path / "bad.toml"
    path.write_text(toml_text(data), encoding="utf-8")
    with pytest.raises(exc_type) as info:
        load_grasp(path)
    err = info.value
    assert isinstance(err, InputError)
    assert err.field == field
    message = str(err)
    assert message.startswith(f"{field}: "), message
    assert text in message, message
    assert str(path) in message  # the file is named too
    assert "\n" not in message


def test_malformed_cases_are_distinct() -> None:
    assert len({case[0] for case in MALFORMED}) == len(MALFORMED) >= 15


# ---------------------------------------------------------------------- file problems


def test_missing_file(tmp_path: Path) -> None:
    missing = tmp_path / "nope.toml"
    with pytest.raises(ModelLoadError, match=r"nope\.toml' not found"):
        load_grasp(missing)


def test_invalid_toml_names_file_and_line(tmp_path: Path) -> None:
    path = tmp_path / "broken.toml"
    path.write_text('name = "x"\n[hand]\nurdf = \n', encoding="utf-8")
    with pytest.raises(ModelLoadError, match=r"broken\.toml.*not valid TOML.*line 3"):
        load_grasp(path)


def test_not_utf8(tmp_path: Path) -> None:
    path = tmp_path / "latin1.toml"
    path.write_bytes(b'name = "x"\nname2 = "\xe9"\n')
    with pytest.raises(ModelLoadError, match="line 2: not UTF-8"):
        load_grasp(path)


def test_file_too_large(tmp_path: Path) -> None:
    path = tmp_path / "huge.toml"
    path.write_text("# " + "x" * MAX_FILE_BYTES + "\n", encoding="utf-8")
    with pytest.raises(ModelLoadError, match="1 MiB"):
        load_grasp(path)


def test_directory_is_not_a_grasp_file(tmp_path: Path) -> None:
    with pytest.raises(ModelLoadError, match="not a regular file"):
        load_grasp(tmp_path)


def test_missing_relative_urdf(tmp_path: Path) -> None:
    data = example_dict()
    data["hand"]["urdf"] = "robots/none.urdf"
    path = tmp_path / "g.toml"
    path.write_text(dumps_toml(data), encoding="utf-8")
    with pytest.raises(ModelLoadError, match=r"hand\.urdf: URDF file .*robots/none\.urdf"):
        load_grasp(path)


def test_unknown_fingertip_frame() -> None:
    data = example_dict()
    data["hand"]["fingers"] = ["finger1_tip", "finger2_top"]
    with pytest.raises(UnknownNameError) as info:
        grasp_from_dict(data)
    assert info.value.field == "hand.fingers"
    assert "finger2_tip" in str(info.value)


def test_document_must_be_a_table() -> None:
    with pytest.raises(InputError, match="file"):
        grasp_from_dict([1, 2])  # type: ignore[arg-type]


def test_every_error_is_a_pingrasp_error() -> None:
    # the command line relies on this: nothing else escapes for bad input
    for _, _mutate, exc_type, _, _ in MALFORMED:
        assert issubclass(exc_type, PinGraspError)
    assert issubclass(ModelLoadError, PinGraspError)
