"""The one solver protocol: make_solver, one options class per method, grasp-file options."""

from __future__ import annotations

import dataclasses
import tomllib
from pathlib import Path

import numpy as np
import pytest
from canonical import paper

from pingrasp import make_solver, max_disturbance
from pingrasp.constants import ALPHA_LIMIT, METHODS
from pingrasp.exceptions import InputError, UnknownNameError
from pingrasp.io.grasp_reader import grasp_file_from_dict, resolve_grasp_path
from pingrasp.io.toml_writer import dumps_toml
from pingrasp.stability import OPTIONS, parse_options

D = [-1.0, -1.0, 0.0]


def test_every_method_has_one_options_class_with_documented_fields() -> None:
    assert tuple(OPTIONS) == METHODS
    for method, cls in OPTIONS.items():
        assert cls.method == method
        for f in cls.option_fields():
            assert f.metadata["doc"] and f.metadata["kind"] in (float, int, bool)
        # one documented search bound for every method (was 1e4 in one place, 1e3 in another)
        assert cls().alpha_limit == ALPHA_LIMIT


@pytest.mark.parametrize("method", METHODS)
def test_solve_is_max_disturbance_and_settles_once(method: str) -> None:
    grasp = paper()
    solver = make_solver(grasp, method)
    a = solver.solve(D)
    b = max_disturbance(grasp, D, method)
    # the same computation: bit-identical
    assert a.alpha_max == b.alpha_max and a.mode == b.mode
    np.testing.assert_array_equal(a.contact_forces, b.contact_forces)
    again = solver.solve([1.0, 0.0, 0.0])
    assert again.alpha_max == max_disturbance(grasp, [1.0, 0.0, 0.0], method).alpha_max


def test_the_equilibrium_solver_prepares_once() -> None:
    solver = make_solver(paper(), "equilibrium")
    solver.prepare()
    prepared = solver._engine._prepared  # type: ignore[attr-defined]
    solver.solve(D)
    assert solver._engine._prepared is prepared  # type: ignore[attr-defined]


def _file(options: dict[str, dict[str, object]]) -> dict[str, object]:
    path = resolve_grasp_path("paper_planar")
    data = tomllib.loads(path.read_text(encoding="utf-8"))
    data["hand"]["urdf"] = "planar_two_finger"
    data.setdefault("analysis", {}).update(options)
    return data


@pytest.mark.parametrize("method", METHODS)
def test_every_option_can_be_set_from_a_grasp_file(method: str) -> None:
    cls = OPTIONS[method]
    given = {}
    for f in cls.option_fields():  # a value other than the default for each option
        default = f.default
        given[f.name] = (not default) if f.metadata["kind"] is bool else default * 2
        if f.name in ("tol", "newton_tol"):
            given[f.name] = default / 2
    text = dumps_toml(_file({method: given}))  # through TOML text and back
    gf = grasp_file_from_dict(tomllib.loads(text), Path("."))
    opts = gf.solver_options(method)
    for name, value in given.items():
        assert getattr(opts, name) == value
        assert opts.where(name) == f"analysis.{method}.{name}"
    assert make_solver(gf.grasp, method, opts).options is opts


def test_errors_name_where_the_value_was_given() -> None:
    with pytest.raises(InputError) as info:
        grasp_file_from_dict(_file({"equilibrium": {"path_tol": -1.0}}), Path("."))
    assert info.value.field == "analysis.equilibrium.path_tol"
    with pytest.raises(InputError) as info:
        grasp_file_from_dict(_file({"incremental": {"record_path": "no"}}), Path("."))
    assert info.value.field == "analysis.incremental.record_path"
    with pytest.raises(UnknownNameError) as info:
        make_solver(paper(), "linear", step=0.1)
    assert info.value.field == "options.step" and "alpha_limit" in str(info.value)
    # a check that needs the grasp names the flag the value came from
    flags = parse_options("incremental", {"step": 1e-9}, prefix="--")
    with pytest.raises(InputError) as info:
        make_solver(paper(), "incremental", flags)
    assert info.value.field == "--step"
    with pytest.raises(InputError) as info:
        make_solver(paper(), "linear", OPTIONS["equilibrium"]())
    assert info.value.field == "options"


def test_options_are_frozen_and_compare_by_value() -> None:
    a = parse_options("equilibrium", {"tol": 1e-6})
    b = parse_options("equilibrium", {"tol": 1e-6}, prefix="--")
    assert a == b and hash(a) == hash(b)  # where a value came from is not part of it
    with pytest.raises(dataclasses.FrozenInstanceError):
        a.tol = 1.0  # type: ignore[misc]
