"""Fuzzing: the only acceptable outcomes are a valid result or a PinGraspError.

Hypothesis drives five targets for a bounded number of examples each (derandomised, so CI
runs the same inputs every time):

- the TOML loader on mutated documents (keys deleted, renamed, values replaced by random
  TOML values of any type, lists grown, numbers scaled to extremes);
- the TOML loader on mutated text (random edits of ``examples/paper_planar.toml``);
- the URDF path (``hand.urdf`` in a grasp file: :mod:`pingrasp.safety` then
  :meth:`pingrasp.Hand.load`) on mutations of ``urdf/planar_two_finger.urdf``;
- the solvers on random options and directions;
- loading and analysing numerically mutated grasps (every result must be finite).

Anything else (a TypeError, a numpy warning turned error, a non-finite α) is a crash;
each one found became a fixed regression case in ``tests/test_bad_input.py``.
"""

from __future__ import annotations

import copy
import re
import tomllib
import warnings
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from canonical import paper
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st

from pingrasp.exceptions import PinGraspError
from pingrasp.io.grasp_reader import GraspFile, grasp_file_from_dict, load_grasp_file
from pingrasp.stability import analyse

ROOT = Path(__file__).resolve().parents[1]
EXAMPLE_TEXT = (ROOT / "examples" / "paper_planar.toml").read_text(encoding="utf-8")
BASE: dict[str, Any] = tomllib.loads(EXAMPLE_TEXT)
URDF = (ROOT / "urdf" / "planar_two_finger.urdf").read_text(encoding="utf-8")

SETTINGS: dict[str, Any] = {
    "derandomize": True,
    "deadline": None,
    "database": None,
    "suppress_health_check": [HealthCheck.too_slow, HealthCheck.function_scoped_fixture],
}

# Values a TOML document can hold (datetimes included), biased towards the ones that
# mean something to the loader.
SCALARS = st.one_of(
    st.integers(-(10**20), 10**20),
    st.floats(allow_nan=True, allow_infinity=True),
    st.text(max_size=12),
    st.booleans(),
    st.sampled_from(
        [
            0,
            1,
            -1,
            0.0,
            1e-300,
            1e300,
            5.0,
            "finger1_tip",
            "finger2_tip",
            "disc",
            "box",
            "planar",
            "spatial",
            "equilibrium",
            "pyramid",
            "planar_two_finger",
            "default",
        ]
    ),
    st.dates(),
    st.datetimes(),
    st.times(),
)
VALUES = st.recursive(
    SCALARS,
    lambda inner: st.one_of(
        st.lists(inner, max_size=7), st.dictionaries(st.text(max_size=8), inner, max_size=4)
    ),
    max_leaves=12,
)


def _paths(node: Any, prefix: tuple[Any, ...] = ()) -> list[tuple[Any, ...]]:
    out: list[tuple[Any, ...]] = []
    items = (
        node.items()
        if isinstance(node, dict)
        else enumerate(node)
        if isinstance(node, list)
        else []
    )
    for key, value in items:
        out.append((*prefix, key))
        out += _paths(value, (*prefix, key))
    return out


def _at(node: Any, path: tuple[Any, ...]) -> Any:
    for key in path:
        node = node[key]
    return node


KEYS = sorted({p[-1] for p in _paths(BASE) if isinstance(p[-1], str)})


@st.composite
def mutated_documents(draw: st.DrawFn) -> dict[str, Any]:
    data = copy.deepcopy(BASE)
    for _ in range(draw(st.integers(1, 4))):
        paths = _paths(data)
        if not paths:
            break
        path = draw(st.sampled_from(paths))
        parent, key = _at(data, path[:-1]), path[-1]
        op = draw(st.sampled_from(["delete", "set", "set", "set", "rename", "grow", "scale"]))
        if op == "delete":
            del parent[key]
        elif op == "set":
            parent[key] = draw(VALUES)
        elif op == "rename" and isinstance(parent, dict):
            parent[draw(st.sampled_from([*KEYS, "x"]))] = parent.pop(key)
        elif op == "grow" and isinstance(parent, list):
            parent.append(copy.deepcopy(parent[key]))
        elif op == "scale":
            value = parent[key]
            if isinstance(value, int | float) and not isinstance(value, bool):
                parent[key] = value * draw(st.sampled_from([-1, 0, 1e-9, 1e9, 1e200, 2]))
    grasp, contacts = data.get("grasp"), data.get("contacts")
    if draw(st.booleans()) and isinstance(grasp, dict) and isinstance(contacts, list):
        grasp.pop("q", None)  # the IK path: surface parameters instead of q
        for c in contacts:
            if isinstance(c, dict):
                c["surface"] = [draw(st.floats(-7.0, 7.0))]
    return data


@pytest.fixture(scope="module")
def folder(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return tmp_path_factory.mktemp("fuzz")


@pytest.mark.slow
@settings(max_examples=400, **SETTINGS)
@given(data=mutated_documents())
def test_fuzz_toml_documents(folder: Path, data: dict[str, Any]) -> None:
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("error", RuntimeWarning)  # overflow, invalid value: a crash
            gf = grasp_file_from_dict(data, folder)
    except PinGraspError as exc:
        assert "\n" not in str(exc)  # one line, for the command line
        event(f"refused: {type(exc).__name__}")
        return
    event("accepted")
    assert isinstance(gf, GraspFile)
    assert np.all(np.isfinite(gf.grasp.object_stiffness()))


@pytest.mark.slow
@settings(max_examples=200, **SETTINGS)
@given(
    edits=st.lists(
        st.tuples(st.integers(0, len(EXAMPLE_TEXT)), st.integers(0, 6), st.text(max_size=5)),
        min_size=1,
        max_size=4,
    )
)
def test_fuzz_toml_text(folder: Path, edits: list[tuple[int, int, str]]) -> None:
    text = EXAMPLE_TEXT
    for start, length, insert in edits:
        start = min(start, len(text))
        text = text[:start] + insert + text[start + length :]
    path = folder / "edited.toml"
    path.write_bytes(text.encode("utf-8", "surrogatepass"))
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("error", RuntimeWarning)
            load_grasp_file(path)
    except PinGraspError as exc:
        assert "\n" not in str(exc)
        event(f"refused: {type(exc).__name__}")
        return
    event("accepted")


_ATTRIBUTE = re.compile(r'(\w+)="([^"]*)"')
_ELEMENT = re.compile(r"<(link|joint|origin|axis|limit|parent|child|visual|geometry)\b[^>]*?/?>")
_BLOCK = re.compile(r"<(joint|link)\b.*?</\1>", re.S)
ATTRIBUTE_VALUES = st.one_of(
    st.sampled_from(
        [
            "",
            "nan",
            "inf",
            "-1",
            "0",
            "0 0 0",
            "1e400",
            "1 2",
            "1 2 3 4",
            "abc",
            "palm",
            "finger1_tip",
            "finger2_link3",
            "continuous",
            "prismatic",
            "fixed",
            "floating",
            "planar",
            "package://x/y.stl",
            "file:///etc/passwd",
            "0.05",
            "0 0.1 0",
            "0 0 1",
            "0 0 -1",
            "1 0 0",
            "-1.5",
            "3.0",
        ]
    ),
    st.text(alphabet="0123456789.-e abc", max_size=10),
)
INSERTS = st.sampled_from(
    ["<", ">", "&", "&amp;", "<!--", "]]>", "\x00", "é", "<robot>", "<!DOCTYPE r>",
     '<!ENTITY x "y">', '<mesh filename="nowhere.stl"/>', '<mimic joint="finger1_joint1"/>']
)  # fmt: skip


@st.composite
def mutated_urdfs(draw: st.DrawFn) -> str:
    text = URDF
    for _ in range(draw(st.integers(1, 3))):
        op = draw(st.sampled_from(["attribute", "attribute", "delete", "repeat", "cut", "insert"]))
        if op == "attribute" and (found := list(_ATTRIBUTE.finditer(text))):
            m = draw(st.sampled_from(found))
            text = text[: m.start(2)] + draw(ATTRIBUTE_VALUES) + text[m.end(2) :]
        elif op == "delete" and (found := list(_ELEMENT.finditer(text))):
            m = draw(st.sampled_from(found))
            text = text[: m.start()] + text[m.end() :]
        elif op == "repeat" and (found := list(_BLOCK.finditer(text))):
            m = draw(st.sampled_from(found))
            text = text[: m.end()] + m.group(0) + text[m.end() :]
        elif op == "cut":
            text = text[: draw(st.integers(0, len(text)))]
        elif op == "insert":
            at = draw(st.integers(0, len(text)))
            text = text[:at] + draw(INSERTS) + text[at:]
    return text


@pytest.mark.slow
@settings(max_examples=200, **SETTINGS)
@given(text=mutated_urdfs())
def test_fuzz_urdf_through_a_grasp_file(folder: Path, text: str) -> None:
    (folder / "hand.urdf").write_text(text, encoding="utf-8")
    grasp_file = folder / "urdf_case.toml"
    grasp_file.write_text(
        EXAMPLE_TEXT.replace('urdf = "planar_two_finger"', 'urdf = "hand.urdf"'),
        encoding="utf-8",
    )
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)  # a mesh that cannot be found
        warnings.simplefilter("error", RuntimeWarning)
        try:
            gf = load_grasp_file(grasp_file)
        except PinGraspError as exc:
            assert "\n" not in str(exc)
            event(f"refused: {type(exc).__name__}")
            return
        event("accepted")
    assert np.all(np.isfinite(gf.grasp.object_stiffness()))


OPTION_VALUES = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.integers(-5, 10**6),
    st.sampled_from([1e-12, 1e-6, 0.5, 1.0, 2.0, 1e3, 1e9]),
    st.booleans(),
    st.text(max_size=3),
    st.none(),
)
OPTIONS = {
    "equilibrium": ["tol", "newton_tol", "max_newton", "step", "max_step", "max_steps",
                    "alpha_limit", "record_path"],
    "incremental": ["step", "alpha_limit", "record_path"],
    "linear": ["alpha_limit"],
}  # fmt: skip


@pytest.mark.slow
@settings(max_examples=250, **SETTINGS)
@given(method=st.sampled_from(list(OPTIONS)), weight=st.booleans(), data=st.data())
def test_fuzz_solver_options(method: str, weight: bool, data: st.DataObject) -> None:
    keys = data.draw(
        st.lists(st.sampled_from([*OPTIONS[method], "bogus"]), max_size=3, unique=True)
    )
    options = {k: data.draw(OPTION_VALUES) for k in keys}
    if method == "equilibrium":
        options.setdefault("max_steps", 300)  # bound the time of a run
    direction = data.draw(st.lists(st.floats(-2.0, 2.0), min_size=3, max_size=3))
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)  # overflow, invalid value: a crash
        try:
            results = analyse(paper(weight=weight), [direction], method=method, **options)
        except PinGraspError as exc:
            assert "\n" not in str(exc)
            event(f"refused: {type(exc).__name__}")
            return
        event("accepted")
    for res in results:
        assert np.isfinite(res.alpha_max) and res.alpha_max >= 0
        assert np.all(np.isfinite(res.contact_forces))


NUMBERS = st.one_of(
    st.floats(-1e3, 1e3), st.sampled_from([0.0, -0.0, 1e-12, 1e-10, 1e7, 1e12, 1e13])
)


@st.composite
def numeric_variants(draw: st.DrawFn) -> dict[str, Any]:
    data = copy.deepcopy(BASE)
    numeric = [
        p for p in _paths(data)
        if isinstance(_at(data, p), int | float) and not isinstance(_at(data, p), bool)
    ]  # fmt: skip
    for _ in range(draw(st.integers(1, 3))):
        path = draw(st.sampled_from(numeric))
        _at(data, path[:-1])[path[-1]] = draw(NUMBERS)
    if draw(st.booleans()):
        for c in data["contacts"]:
            del c["preload"]
        data["grasp"]["squeeze"] = draw(NUMBERS)
    if draw(st.booleans()):
        data["grasp"]["compliance"] = draw(
            st.one_of(NUMBERS, st.lists(NUMBERS, min_size=2, max_size=2))
        )
    return data


@pytest.mark.slow
@settings(max_examples=150, **SETTINGS)
@given(data=numeric_variants(), method=st.sampled_from(["equilibrium", "linear", "incremental"]))
def test_fuzz_load_and_analyse(folder: Path, data: dict[str, Any], method: str) -> None:
    options = {"step": 0.1} if method == "incremental" else {}
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)
        try:
            gf = grasp_file_from_dict(data, folder)
            assert gf.directions is not None
            results = analyse(gf.grasp, gf.directions[:2], method=method, **options)
        except PinGraspError as exc:
            assert "\n" not in str(exc)
            event(f"refused: {type(exc).__name__}")
            return
        event("accepted")
    for res in results:
        assert np.isfinite(res.alpha_max) and np.isfinite(res.energy)
        assert np.all(np.isfinite(res.contact_forces)) and np.all(np.isfinite(res.q))
