"""Tests for the ``pingrasp`` command line (pingrasp.cli), run in-process with capsys."""

from __future__ import annotations

import json
import re
import runpy
import subprocess
import sys
import tomllib
from pathlib import Path

import numpy as np
import pytest
from canonical import paper

import pingrasp.cli as cli
from pingrasp.cli import main
from pingrasp.io.toml_writer import dumps_toml
from pingrasp.paper.casestudy import TASK_DIRECTIONS
from pingrasp.stability import linear_limits, max_disturbance

ROOT = Path(__file__).resolve().parents[1]
EXAMPLE = ROOT / "examples" / "paper_planar.toml"

# docs/model.md's cross-check of Ko for the paper's hand (kp = 5 N·m/rad, Cs = 0), given to 4
# decimals; the CLI prints 4 decimals, so the two differ by at most 5e-5 + 5e-5.
MODEL_KO = np.array([[125.5634, 0.0, -34.3046], [0.0, 2937.2183, 0.0], [-34.3046, 0.0, 29.3722]])
KO_PRINT_TOL = 1e-4
# alpha_max is printed with 6 decimals: rounding error <= 5e-7 N.
ALPHA_PRINT_TOL = 6e-7
# JSON floats are repr-exact and the linear model is deterministic closed form: the values
# in the JSON are the very floats the API returns.
EXACT = 1e-12

NUMBER = r"-?\d+\.\d+"


def ko_from_output(text: str) -> np.ndarray:
    rows = []
    for line in text.splitlines():
        m = re.match(rf"^\s+(x|y|rz)\s+({NUMBER})\s+({NUMBER})\s+({NUMBER})\s*$", line)
        if m:
            rows.append([float(v) for v in m.groups()[1:]])
    return np.array(rows)


def table_rows(text: str) -> list[str]:
    """Rows of a results table: lines that start with a direction tuple."""
    return [line for line in text.splitlines() if re.match(rf"^\({NUMBER}, ", line)]


def test_default_command_prints_paper_stiffness(capsys: pytest.CaptureFixture[str]) -> None:
    assert main([]) == 0
    out = capsys.readouterr().out
    ko = ko_from_output(out)
    assert ko.shape == (3, 3)
    # Ko does not depend on the weight, so the example (with gravity) matches docs/model.md's
    # weightless cross-check
    np.testing.assert_allclose(ko, MODEL_KO, rtol=0, atol=KO_PRINT_TOL)
    assert "(x, y, rz)" in out and "N/m" in out and "N*m/rad" in out
    assert "pingrasp analyse" in out.splitlines()[-1]  # the one-line hint


def test_stiffness_command_json(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["stiffness", str(EXAMPLE), "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["dofs"] == ["x", "y", "rz"]
    np.testing.assert_allclose(data["Ko"], paper().object_stiffness(), rtol=0, atol=EXACT * 3e3)


def test_stiffness_command_table(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["stiffness", "paper_planar"]) == 0
    np.testing.assert_allclose(
        ko_from_output(capsys.readouterr().out), MODEL_KO, rtol=0, atol=KO_PRINT_TOL
    )


def test_analyse_linear_rows(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["analyse", str(EXAMPLE), "--method", "linear"]) == 0
    out = capsys.readouterr().out
    rows = table_rows(out)
    assert len(rows) == 6
    expected = linear_limits(paper(), TASK_DIRECTIONS)["alpha"]
    # with the weight (1 kg): the left/right pairs are mirror images, and the down-left
    # direction slips first (docs/model.md, linear model with weight)
    assert expected[0] == pytest.approx(expected[5]) and expected[2] == pytest.approx(expected[3])
    for row, alpha, d in zip(rows, expected, TASK_DIRECTIONS, strict=True):
        cells = re.split(r"\s{2,}", row.strip())
        direction = [float(v) for v in cells[0].strip("()").split(",")]
        np.testing.assert_allclose(direction, d, atol=5e-4)  # printed with 3 decimals
        assert float(cells[1]) == pytest.approx(alpha, abs=ALPHA_PRINT_TOL)
        assert cells[-1] == "slip"
        assert cells[-2] in ("finger1_tip", "finger2_tip")


def test_analyse_json_stdout(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["analyse", "paper_planar", "--method", "linear", "--json", "-"]) == 0
    data = json.loads(capsys.readouterr().out)  # nothing but JSON on stdout
    assert data["methods"] == ["linear"]
    assert len(data["results"]) == 6
    grasp = paper()
    for res, d in zip(data["results"], TASK_DIRECTIONS, strict=True):
        ref = max_disturbance(grasp, d, method="linear")
        assert res["method"] == "linear"
        assert res["alpha_max"] == pytest.approx(ref.alpha_max, rel=EXACT)
        assert res["mode"] == ref.mode
        np.testing.assert_allclose(res["wrench"], ref.wrench, rtol=0, atol=EXACT)


def test_analyse_json_file_direction_and_no_weight(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "res.json"
    code = main(
        ["analyse", "paper_planar", "--method", "linear", "--no-weight",
         "--direction", "1", "0", "0", "--json", str(out)]
    )  # fmt: skip
    assert code == 0
    assert len(table_rows(capsys.readouterr().out)) == 7  # the file's 6 + 1
    data = json.loads(out.read_text())
    last = data["results"][-1]
    # docs/model.md: the linear model without the weight gives 10.000 N for (1, 0, 0)
    assert last["alpha_max"] == pytest.approx(10.0, abs=1e-3)
    np.testing.assert_allclose(last["base_load"], [0.0, 0.0, 0.0], atol=0)


def test_analyse_default_directions(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    data = tomllib.loads(EXAMPLE.read_text())
    del data["analysis"]
    path = tmp_path / "plain.toml"
    path.write_text(dumps_toml(data))
    assert main(["analyse", str(path), "--method", "linear"]) == 0
    assert len(table_rows(capsys.readouterr().out)) == 8  # 8 in-plane force directions


def test_analyse_all_methods_side_by_side(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    data = tomllib.loads(EXAMPLE.read_text())
    del data["analysis"]["directions"]
    path = tmp_path / "one.toml"
    path.write_text(dumps_toml(data))
    s = 0.7071067811865476
    code = main(
        ["analyse", str(path), "--method", "all", "--step", "0.05", "--direction", str(-s),
         str(-s), "0"]
    )  # fmt: skip
    assert code == 0
    out = capsys.readouterr().out
    rows = table_rows(out)
    assert len(rows) == 1
    cells = re.split(r"\s{2,}", rows[0].strip())
    assert len(cells) == 1 + 4 * 3  # alpha, energy, limiting contact, mode per method
    # docs/model.md, exact model with the weight: 2.0225 N (slip) for (-1, -1, 0)/sqrt2
    assert float(cells[1]) == pytest.approx(2.0225, abs=1e-4) and cells[4] == "slip"
    assert cells[3] == "finger1_tip"
    # Algorithm 1 stops at the first load step past the linear-ish limit (~1.0 N): a
    # multiple of the 0.05 N step
    assert float(cells[5]) / 0.05 == pytest.approx(round(float(cells[5]) / 0.05), abs=1e-6)
    lin = linear_limits(paper(), np.array([[-s, -s, 0.0]]))["alpha"][0]
    assert float(cells[9]) == pytest.approx(lin, abs=ALPHA_PRINT_TOL)
    header = out.splitlines()[1]
    assert header.index("equilibrium") < header.index("incremental") < header.index("linear")


@pytest.mark.parametrize(
    ("argv", "text"),
    [
        (["analyse", "no_such_grasp.toml"], "no_such_grasp.toml' not found"),
        (["analyse", "paper_planar", "--direction", "1", "0"], "--direction: expected 3"),
        (["analyse", "paper_planar", "--method", "linear", "--step", "0.1"], "--step"),
        (["stiffness", "paper_planr"], "did you mean 'paper_planar'"),
    ],
    ids=["missing-file", "direction-size", "step-without-incremental", "unknown-example"],
)
def test_bad_input_one_line_exit_2(
    argv: list[str], text: str, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(argv) == 2
    captured = capsys.readouterr()
    lines = captured.err.splitlines()
    assert len(lines) == 1, captured.err
    assert lines[0].startswith("pingrasp: error: ")
    assert text in lines[0]
    assert "Traceback" not in captured.err and captured.out == ""


def test_malformed_file_names_the_field(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    data = tomllib.loads(EXAMPLE.read_text())
    data["contacts"][1]["preload"] = [0.0, 5.0, 1.0]
    bad = tmp_path / "bad.toml"
    bad.write_text(dumps_toml(data))
    assert main(["analyse", str(bad)]) == 2
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1 and err[0].startswith("pingrasp: error: contacts[1].preload: ")


def test_invalid_toml_exit_2(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    bad = tmp_path / "bad.toml"
    bad.write_text("[hand\nurdf = 1\n")
    assert main(["stiffness", str(bad)]) == 2
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1 and "line 1" in err[0]


def test_usage_errors_exit_2(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["analyse", "paper_planar", "--method", "exact"]) == 2
    assert "invalid choice" in capsys.readouterr().err
    assert main(["frobnicate"]) == 2
    assert main(["paper"]) == 2  # --out is required


def test_help_lists_the_commands(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["--help"]) == 0
    out = capsys.readouterr().out
    for command in ("stiffness", "analyse", "paper"):
        assert command in out
    assert main(["paper", "--help"]) == 0
    out = capsys.readouterr().out
    assert "--out" in out and "--quick" in out and "--jobs" in out


def test_keyboard_interrupt_exit_130(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    def interrupted(path: object) -> None:
        raise KeyboardInterrupt

    monkeypatch.setattr(cli.analyse, "load_grasp_file", interrupted)
    assert main(["analyse", "paper_planar"]) == 130
    err = capsys.readouterr().err.splitlines()
    assert err == ["pingrasp: interrupted"]


@pytest.mark.slow
def test_python_dash_m_exit_codes(tmp_path: Path) -> None:
    ok = subprocess.run(
        [sys.executable, "-m", "pingrasp", "analyse", str(EXAMPLE), "--method", "linear"],
        capture_output=True,
        text=True,
        check=False,
    )
    assert ok.returncode == 0, ok.stderr
    assert len(table_rows(ok.stdout)) == 6
    bad = subprocess.run(
        [sys.executable, "-m", "pingrasp", "analyse", str(tmp_path / "missing.toml")],
        capture_output=True,
        text=True,
        check=False,
    )
    assert bad.returncode == 2
    assert bad.stderr.startswith("pingrasp: error: ") and len(bad.stderr.splitlines()) == 1


def test_python_dash_m_runs_the_cli_in_process(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    # pingrasp/__main__.py, without a subprocess (test_python_dash_m_exit_codes runs one)
    monkeypatch.setattr("sys.argv", ["pingrasp", "--version"])
    with pytest.raises(SystemExit) as info:
        runpy.run_module("pingrasp", run_name="__main__", alter_sys=True)
    assert info.value.code == 0
    assert capsys.readouterr().out.startswith("pingrasp ")
