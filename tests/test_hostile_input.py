"""Issue 13, "Reliability II": hostile files, silent wrong numbers, tracebacks, data safety.

One group of tests per class of the issue (the number in each test's name). Where the
C++ side (urdfdom, coal) prints on file descriptor 2, or signals and resource limits are
involved, the command line runs as a subprocess (``python -m pingrasp`` of this tree) and
the test asserts the exit status, exactly one stderr line, no traceback and no number on
stdout. The in-process suite is ``tests/test_bad_input.py``.
"""

from __future__ import annotations

import json
import math
import os
import resource
import signal
import stat
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from pingrasp.design.designs import Design
from pingrasp.design.task import Task
from pingrasp.exceptions import InputError, ModelLoadError, OutputError
from pingrasp.io.atomic import atomic_write_bytes, atomic_write_text, open_append
from pingrasp.model.spatial import safe_norm, safe_unit
from pingrasp.safety import (
    MAX_TOML_DEPTH,
    captured_fd2,
    cpp_reason,
    read_toml_file,
    toml_nesting,
)

ROOT = Path(__file__).resolve().parents[1]
EXAMPLE = ROOT / "examples" / "paper_planar.toml"
URDF = (ROOT / "urdf" / "planar_two_finger.urdf").read_text(encoding="utf-8")
ENV = {**os.environ, "PYTHONPATH": str(ROOT)}
POSIX = pytest.mark.skipif(os.name != "posix", reason="POSIX only")
SLOW = pytest.mark.slow


def run_cli(
    *args: str, cwd: Path | None = None, timeout: float = 120, preexec=None
) -> subprocess.CompletedProcess[str]:
    """``python -m pingrasp ARGS`` of this tree, as a separate process."""
    return subprocess.run(
        [sys.executable, "-m", "pingrasp", *args],
        capture_output=True,
        text=True,
        env=ENV,
        cwd=cwd,
        timeout=timeout,
        preexec_fn=preexec,
    )


def assert_one_error(proc: subprocess.CompletedProcess[str], *expect: str) -> str:
    """Exit 2, one stderr line ``pingrasp: error: ...`` holding ``expect``, nothing on stdout."""
    lines = proc.stderr.splitlines()
    assert proc.returncode == 2, (proc.returncode, proc.stderr[-2000:])
    assert len(lines) == 1, proc.stderr[-3000:]
    assert lines[0].startswith("pingrasp: error: "), lines[0]
    assert "Traceback" not in proc.stderr
    assert proc.stdout == "", proc.stdout[-500:]
    for text in expect:
        assert text in lines[0], f"{text!r} not in {lines[0]!r}"
    return lines[0]


def grasp_with(tmp: Path, old: str, new: str, name: str = "grasp.toml") -> Path:
    text = EXAMPLE.read_text(encoding="utf-8")
    assert old in text, old
    path = tmp / name
    path.write_text(text.replace(old, new, 1), encoding="utf-8")
    return path


def grasp_with_urdf(tmp: Path, urdf_text: str) -> Path:
    (tmp / "hand.urdf").write_text(urdf_text, encoding="utf-8")
    return grasp_with(tmp, 'urdf = "planar_two_finger"', 'urdf = "hand.urdf"')


# =========================================================== 2. safe temporaries


def test_2_atomic_write_replaces_a_symlink_never_its_target(tmp_path: Path) -> None:
    victim = tmp_path / "victim.txt"
    victim.write_text("precious", encoding="utf-8")
    link = tmp_path / "out.json"
    link.symlink_to(victim)
    atomic_write_text(link, "new", "--json")
    assert victim.read_text(encoding="utf-8") == "precious"
    assert not link.is_symlink() and link.read_text(encoding="utf-8") == "new"


def test_2_atomic_write_leaves_no_temporary_and_keeps_the_mode(tmp_path: Path) -> None:
    path = tmp_path / "f.bin"
    path.write_bytes(b"old")
    path.chmod(0o640)
    atomic_write_bytes(path, b"x" * 100_000)
    assert path.read_bytes() == b"x" * 100_000
    assert stat.S_IMODE(path.stat().st_mode) == 0o640
    assert sorted(p.name for p in tmp_path.iterdir()) == ["f.bin"]


def test_2_atomic_write_failure_keeps_the_old_file(tmp_path: Path, monkeypatch) -> None:
    path = tmp_path / "rows.csv"
    path.write_text("old", encoding="utf-8")

    def full(fd: int, data: bytes) -> int:
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(os, "write", full)
    with pytest.raises(OutputError, match=r"^out: cannot write '.*rows.csv': No space left"):
        atomic_write_text(path, "new", "out")
    monkeypatch.undo()
    assert path.read_text(encoding="utf-8") == "old"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["rows.csv"]


@POSIX
def test_2_append_refuses_a_symlink(tmp_path: Path) -> None:
    victim = tmp_path / "victim"
    victim.write_text("precious", encoding="utf-8")
    (tmp_path / "rows.csv").symlink_to(victim)
    with pytest.raises(OutputError, match="symbolic link"):
        open_append(tmp_path / "rows.csv", "out")
    assert victim.read_text(encoding="utf-8") == "precious"


@POSIX
@pytest.mark.slow
def test_2_planted_temporary_symlinks_do_not_redirect_a_sweep(tmp_path: Path) -> None:
    """The names the old code wrote through (DIR/sweep.json.tmp, DIR/rows.csv.tmp)."""
    out = tmp_path / "sweep"
    out.mkdir()
    victims = []
    for name in ("sweep.json.tmp", "rows.csv.tmp", "results.json.tmp"):
        victim = tmp_path / f"victim-{name}"
        victim.write_text("precious", encoding="utf-8")
        (out / name).symlink_to(victim)
        victims.append(victim)
    proc = run_cli(
        "sweep", str(EXAMPLE), "--param", "gain=4:6:2", "--method", "linear",
        "--jobs", "1", "--no-progress", "--out", str(out),
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    for victim in victims:
        assert victim.read_text(encoding="utf-8") == "precious"
    assert json.loads((out / "sweep.json").read_text(encoding="utf-8"))["status"] == "complete"


def test_2_non_regular_targets_are_refused(tmp_path: Path) -> None:
    with pytest.raises(OutputError, match="not a regular file"):
        atomic_write_text(tmp_path, "x", "--out")
    with pytest.raises(OutputError, match=r"folder .* does not exist"):
        atomic_write_text(tmp_path / "none" / "x.json", "x", "--json")


# =========================================================== 4. huge finite vectors


def test_4_safe_norm_and_unit() -> None:
    assert safe_norm([1e155, 0.0, 0.0]) == 1e155
    assert safe_norm([3e300, 4e300]) == pytest.approx(5e300, rel=1e-15)
    assert safe_norm([3e-320, 4e-320]) == pytest.approx(5e-320, rel=1e-3)  # subnormal
    assert math.isinf(safe_norm([1.7e308, 1.7e308]))  # the norm itself overflows
    np.testing.assert_array_equal(safe_unit([1e200, 0, 0]), [1.0, 0.0, 0.0])
    np.testing.assert_allclose(safe_unit([1e-320, 1e-320]), [math.sqrt(0.5)] * 2, rtol=1e-3)
    assert safe_unit([0.0, 0.0]) is None and safe_unit([np.inf, 0]) is None


def _alpha_lines(out: str) -> list[str]:
    return [line for line in out.splitlines() if line.startswith("(")]


@pytest.mark.parametrize(
    "big",
    ["1e155", pytest.param("1e300", marks=pytest.mark.slow),
     pytest.param("1.5e-320", marks=pytest.mark.slow)],
)  # fmt: skip
def test_4_huge_cli_direction_is_the_unit_direction(big: str) -> None:
    """Before: 1e155 overflowed the norm, a zero direction, alpha 1e4 N "search_limit"."""
    base = run_cli("analyse", str(EXAMPLE), "--method", "linear", "--direction", "1", "0", "0")
    huge = run_cli("analyse", str(EXAMPLE), "--method", "linear", "--direction", big, "0", "0")
    assert base.returncode == huge.returncode == 0, huge.stderr
    assert _alpha_lines(huge.stdout)[-1] == _alpha_lines(base.stdout)[-1]
    assert "search_limit" not in huge.stdout


def test_4_huge_direction_in_a_file_and_a_sweep(tmp_path: Path) -> None:
    from canonical import paper

    from pingrasp.design.executors import SerialExecutor
    from pingrasp.design.sweep import sweep
    from pingrasp.stability import max_disturbance

    grasp = paper()
    ref = max_disturbance(grasp, [1.0, 0.0, 0.0], "linear")
    for d in ([1e200, 0.0, 0.0], [1e-300, 0.0, 0.0]):
        res = max_disturbance(grasp, d, "linear")
        assert res.alpha_max == ref.alpha_max and res.mode == ref.mode
    rows = sweep(
        lambda p: grasp, {"k": [0.0]}, [[1e200, 0.0, 0.0], [1.0, 0.0, 0.0]], "linear",
        executor=SerialExecutor(), progress=False,
    ).rows  # fmt: skip
    assert rows[0].alpha_max == rows[1].alpha_max == ref.alpha_max
    path = grasp_with(
        tmp_path, "[-1.0, 0.0, 0.0],", "[-1e200, 0.0, 0.0],"
    )  # the file's third direction
    from pingrasp.io.grasp_reader import load_grasp_file

    gf = load_grasp_file(path)
    assert gf.directions is not None
    a = max_disturbance(gf.grasp, gf.directions[2], "linear")
    b = max_disturbance(gf.grasp, [-1.0, 0.0, 0.0], "linear")
    assert a.alpha_max == b.alpha_max


def test_4_huge_task_waypoints_and_quaternions() -> None:
    with pytest.raises(InputError, match="waypoints: expected coordinates of magnitude"):
        Task(np.array([[0.0, 0.0], [1e200, 0.0]]), 1.0)
    from pingrasp.model.objects import Pose

    big = Pose.from_xyz_quat([0, 0, 0], [0.0, 0.0, 1e200, 1e200])
    unit = Pose.from_xyz_quat([0, 0, 0], [0.0, 0.0, 1.0, 1.0])
    np.testing.assert_allclose(big.rotation, unit.rotation, atol=1e-15)


# =========================================================== 5. continuous joints


def _continuous_grasp(tmp: Path, scale: float) -> Path:
    import re

    text = re.sub(r"\s*<limit[^>]*/>", "", URDF.replace('type="revolute"', 'type="continuous"'))
    (tmp / "cont.urdf").write_text(text, encoding="utf-8")
    angles = [-math.pi / 6, math.pi / 6, math.pi / 6, math.pi / 6, -math.pi / 6, -math.pi / 6]
    q = [v for a in angles for v in (math.cos(a), math.sin(a))]
    q[0] *= scale
    q[1] *= scale
    src = EXAMPLE.read_text(encoding="utf-8")
    start = src.index("q = [")
    end = src.index("]", start) + 1
    body = src[:start] + f"q = {q!r}" + src[end:]
    body = body.replace('urdf = "planar_two_finger"', 'urdf = "cont.urdf"')
    path = tmp / f"cont_{scale:g}.toml"
    path.write_text(body, encoding="utf-8")
    return path


@pytest.mark.parametrize("command", ["stiffness", pytest.param("analyse", marks=pytest.mark.slow)])
def test_5_a_cos_sin_pair_of_length_2_is_refused(tmp_path: Path, command: str) -> None:
    """Before: the link was scaled by 2 and stiffness/linear printed numbers."""
    args = [command, str(_continuous_grasp(tmp_path, 2.0))]
    if command == "analyse":
        args += ["--method", "linear"]
    line = assert_one_error(run_cli(*args), "grasp.q:", "finger1_joint1", "length 2")
    assert "unit length" in line


def test_5_unit_pairs_analyse_like_the_revolute_hand(tmp_path: Path) -> None:
    """The continuous hand with unit pairs gives the revolute hand's stiffness."""
    from pingrasp.io.grasp_reader import load_grasp

    cont = load_grasp(_continuous_grasp(tmp_path, 1.0))
    rev = load_grasp(EXAMPLE)
    # same kinematics: only the parameterisation of the angles differs (round-off)
    np.testing.assert_allclose(cont.object_stiffness(), rev.object_stiffness(), atol=1e-9)


def test_5_every_entry_point_checks_the_pairs(tmp_path: Path) -> None:
    from pingrasp.io.grasp_reader import load_grasp

    grasp = load_grasp(_continuous_grasp(tmp_path, 1.0))
    hand = grasp.hand
    bad = np.array(grasp.q)
    bad[:2] *= 2.0
    with pytest.raises(InputError, match="continuous joint 'finger1_joint1'"):
        hand.check_configuration(bad)
    with pytest.raises(InputError, match="continuous joint"):  # kinematics, no Grasp
        hand.tip_center(bad, hand.fingers[0])
    with pytest.raises(InputError, match="continuous joint"):
        grasp.replace(q=bad)
    # within the tolerance (six printed digits): normalised, exactly unit afterwards
    near = np.array(grasp.q)
    near[:2] *= 1 + 3e-6
    fixed = hand.check_configuration(near)
    assert math.hypot(fixed[0], fixed[1]) == pytest.approx(1.0, abs=1e-15)


# =========================================================== 7. deep TOML


@pytest.mark.parametrize(
    ("kind", "body"),
    [
        ("arrays", "x = " + "[" * 500 + "]" * 500 + "\n"),
        pytest.param(
            "inline-tables",
            "x = " + "{a = " * 2000 + "1" + "}" * 2000 + "\n",
            marks=pytest.mark.slow,
        ),
    ],
)
@pytest.mark.parametrize("where", ["grasp", pytest.param("task", marks=pytest.mark.slow)])
def test_7_deeply_nested_toml_is_one_line(tmp_path: Path, kind: str, body: str, where: str) -> None:
    path = tmp_path / "deep.toml"
    path.write_text(body, encoding="utf-8")
    if where == "grasp":
        args = ["stiffness", str(path)]
    else:
        args = ["sweep", str(EXAMPLE), "--param", "gain=1:2:2", "--task", str(path),
                "--out", str(tmp_path / "o")]  # fmt: skip
    assert_one_error(run_cli(*args), "nested more than 32 deep")


def test_7_nesting_scanner_ignores_strings_and_comments(tmp_path: Path) -> None:
    text = (
        'a = "[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[["\n'
        "b = '{{{{{{{{{{{{{{{{{{{{{{{{{{{{{{{{{{{{{{{{{{{{'\n"
        "# [[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[\n"
        'c = """\n[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[\n"""\n'
        'd = "\\"[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[["\n'
        "e = [[1, 2], [3, [4]]]\n[[t]]\nx = 1\n"
    )
    assert toml_nesting(text) == (3, 8)  # e = ... is line 8 (c spans 4-6)
    path = tmp_path / "ok.toml"
    path.write_text(text, encoding="utf-8")
    assert read_toml_file(path, 1 << 20, "f")["e"] == [[1, 2], [3, [4]]]
    deep = "x = " + "[" * (MAX_TOML_DEPTH + 1) + "]" * (MAX_TOML_DEPTH + 1)
    path.write_text(deep, encoding="utf-8")
    with pytest.raises(ModelLoadError, match="line 1: arrays or inline tables nested"):
        read_toml_file(path, 1 << 20, "f")
    ok = "x = " + "[" * MAX_TOML_DEPTH + "]" * MAX_TOML_DEPTH
    path.write_text(ok, encoding="utf-8")
    read_toml_file(path, 1 << 20, "f")  # the limit itself is accepted


# =========================================================== 8. 400-digit integers


@pytest.mark.parametrize(
    ("old", "new", "field"),
    [
        ("radius = 0.1 ", "radius = " + "1" * 400 + " ", "object.radius:"),
        pytest.param("gains = 5.0 ", "gains = " + "9" * 400 + " ", "grasp.gains:",
                     marks=pytest.mark.slow),
        pytest.param("mass = 1.0 ", "mass = -" + "7" * 400 + " ", "object.mass:",
                     marks=pytest.mark.slow),
        pytest.param("step = 0.01 ", "step = " + "3" * 400 + " ", "analysis.incremental.step:",
                     marks=pytest.mark.slow),
        pytest.param("gravity = [0.0, -9.81, 0.0]", "gravity = [0, -" + "9" * 400 + ", 0]",
                     "load.gravity[1]:", marks=pytest.mark.slow),
    ],
    ids=["radius", "gains", "mass", "step", "gravity"],
)  # fmt: skip
def test_8_huge_integers_are_one_line(tmp_path: Path, old: str, new: str, field: str) -> None:
    path = grasp_with(tmp_path, old, new)
    assert_one_error(run_cli("analyse", str(path), "--method", "linear"), field, "400 digits")


@pytest.mark.slow
def test_8_integers_beyond_pythons_digit_limit(tmp_path: Path) -> None:
    path = grasp_with(tmp_path, "radius = 0.1 ", "radius = " + "1" * 5000 + " ")
    assert_one_error(run_cli("stiffness", str(path)), "not valid TOML", "4300 digits")


# =========================================================== 9. non-regular task files


@POSIX
def test_9_task_dev_zero_is_refused_without_reading(tmp_path: Path) -> None:
    start = time.perf_counter()
    proc = run_cli(
        "sweep", str(EXAMPLE), "--param", "gain=1:2:2", "--task", "/dev/zero",
        "--out", str(tmp_path / "o"), timeout=60,
    )  # fmt: skip
    assert_one_error(proc, "task file", "/dev/zero", "not a regular file")
    assert time.perf_counter() - start < 60


@POSIX
@pytest.mark.slow
def test_9_a_fifo_task_or_grasp_file_does_not_block(tmp_path: Path) -> None:
    fifo = tmp_path / "task.toml"
    os.mkfifo(fifo)
    proc = run_cli(
        "sweep", str(EXAMPLE), "--param", "gain=1:2:2", "--task", str(fifo),
        "--out", str(tmp_path / "o"), timeout=60,
    )  # fmt: skip
    assert_one_error(proc, "not a regular file")
    assert_one_error(run_cli("stiffness", str(fifo), timeout=60), "not a regular file")


def test_9_task_file_is_read_at_most_to_the_cap(tmp_path: Path) -> None:
    from pingrasp.design.task_file import MAX_TASK_BYTES, load_task_file

    path = tmp_path / "big.toml"
    with path.open("wb") as fh:  # sparse, 1 TiB: must not be read
        fh.truncate(1 << 40)
    with pytest.raises(ModelLoadError, match=f"limit is {MAX_TASK_BYTES} bytes"):
        load_task_file(path)


# =========================================================== 10. design size


@pytest.mark.parametrize(
    ("extra", "expect"),
    [
        (["--param", "gain=1:2:100000000"], ("--param:", "100000000 points", "1000000")),
        pytest.param(["--param", "gain=1:2", "--design", "sobol", "--samples", "100000000"],
                     ("--samples:", "100000000 points"), marks=pytest.mark.slow),
        pytest.param(["--param", "gain=1:2:2000", "--param", "mu=0.5:1:2000"],
                     ("4000000 points",), marks=pytest.mark.slow),
        pytest.param(["--param", "gain=1:2:30", "--max-points", "10"],
                     ("30 points", "limit is 10"), marks=pytest.mark.slow),
    ],
    ids=["grid", "sobol", "product", "configured"],
)  # fmt: skip
def test_10_design_size_is_limited(
    tmp_path: Path, extra: list[str], expect: tuple[str, ...]
) -> None:
    start = time.perf_counter()
    proc = run_cli("sweep", str(EXAMPLE), *extra, "--out", str(tmp_path / "o"), timeout=60)
    assert_one_error(proc, *expect)
    assert time.perf_counter() - start < 60  # refused before allocating anything
    assert not (tmp_path / "o").exists()


def test_10_library_designs_are_limited() -> None:
    with pytest.raises(InputError, match=r"design: the design has 100000000 points"):
        Design.from_bounds({"a": (0.0, 1.0, 10**4), "b": (0.0, 1.0, 10**4)})
    with pytest.raises(InputError, match=r"samples: the design has 2000000 points"):
        Design.from_bounds({"a": (0.0, 1.0)}, "sobol", samples=2_000_000)
    with pytest.raises(InputError, match=r"limit is 5"):
        Design.grid({"a": np.arange(6.0)}, max_points=5)
    assert len(Design.grid({"a": np.arange(6.0)}, max_points=None).points) == 6


# =========================================================== 11. urdfdom on fd 2


def _edit_urdf(old: str, new: str) -> str:
    assert old in URDF, old
    return URDF.replace(old, new, 1)


URDFDOM_CASES = {
    "unknown-joint-type": (
        _edit_urdf('type="revolute"', 'type="wobble"'), "unknown type 'wobble'"),
    "missing-joint-type": (_edit_urdf(' type="revolute"', ""), "has no type"),
    "revolute-without-limit": (
        _edit_urdf('<limit lower="-2.0944" upper="2.0944" effort="5.0" velocity="3.0"/>', ""),
        "is revolute but has no <limit>"),
    "limit-without-effort": (
        _edit_urdf(' effort="5.0"', ""), "missing effort="),
}  # fmt: skip


@pytest.mark.parametrize(
    ("case", "through"),
    [
        pytest.param(c, w, marks=() if (c, w) == ("unknown-joint-type", "inspect") else SLOW)
        for c in sorted(URDFDOM_CASES)
        for w in ("inspect", "grasp-file")
    ],
)
def test_11_urdfdom_errors_are_one_line(tmp_path: Path, case: str, through: str) -> None:
    text, expect = URDFDOM_CASES[case]
    if through == "inspect":
        (tmp_path / "hand.urdf").write_text(text, encoding="utf-8")
        proc = run_cli("inspect", str(tmp_path / "hand.urdf"))
    else:
        proc = run_cli("stiffness", str(grasp_with_urdf(tmp_path, text)))
    line = assert_one_error(proc, expect, "finger1_joint1")
    assert "/project/" not in line and "at line" not in line


@pytest.mark.slow
def test_11_other_urdfdom_output_is_captured_into_one_warning(tmp_path: Path) -> None:
    """A sphere without radius: urdfdom prints 4 errors on fd 2 and still parses."""
    text = _edit_urdf('<sphere radius="0.008"/>', "<sphere/>")
    proc = run_cli("stiffness", str(grasp_with_urdf(tmp_path, text)))
    assert proc.returncode == 0, proc.stderr
    lines = proc.stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith("pingrasp: warning: hand: URDF parser")
    assert "Sphere shape must have a radius attribute" in lines[0]
    assert "/project/" not in proc.stderr


@POSIX
def test_11_captured_fd2_catches_c_level_writes(capfd: pytest.CaptureFixture[str]) -> None:
    with captured_fd2() as lines:
        os.write(2, b"Error:   joint xml is not initialized correctly\n")
        os.write(2, b"         at line 243 in /project/urdfdom/urdf_parser/src/model.cpp\n")
    assert capfd.readouterr().err == ""
    assert cpp_reason(lines) == "joint xml is not initialized correctly"
    os.write(2, b"after\n")  # fd 2 restored
    assert capfd.readouterr().err == "after\n"


# =========================================================== 12. kill -9 of a --jobs sweep


def _children(pid: int) -> list[int]:
    out = subprocess.run(["ps", "-o", "pid=", "--ppid", str(pid)], capture_output=True, text=True)
    return [int(x) for x in out.stdout.split()]


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    # a zombie is dead (its parent, init, reaps it soon)
    try:
        state = Path(f"/proc/{pid}/stat").read_text().split()[2]
    except OSError:
        return False
    return state != "Z"


@pytest.mark.slow
@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="uses ps --ppid and /proc")
def test_12_pool_workers_exit_when_the_sweep_is_killed(tmp_path: Path) -> None:
    proc = subprocess.Popen(
        [sys.executable, "-m", "pingrasp", "sweep", str(EXAMPLE), "--param", "gain=1:20:2000",
         "--jobs", "2", "--no-progress", "--out", str(tmp_path / "o")],
        env=ENV, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
    )  # fmt: skip
    try:
        deadline = time.monotonic() + 90
        workers: list[int] = []
        while time.monotonic() < deadline and len(workers) < 2:
            time.sleep(0.5)
            workers = _children(proc.pid)
        assert len(workers) >= 2, "the pool did not start"
        time.sleep(1.0)
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=30)
        deadline = time.monotonic() + 15  # the workers poll their parent every 0.5 s
        while time.monotonic() < deadline and any(_alive(w) for w in workers):
            time.sleep(0.2)
        left = [w for w in workers if _alive(w)]
        for w in left:  # do not leak them if the test fails
            os.kill(w, signal.SIGKILL)
        assert left == [], f"workers {left} outlived their parent"
    finally:
        if proc.poll() is None:
            proc.kill()


def test_12_exit_with_parent_starts_the_watcher() -> None:
    import threading

    from pingrasp.design.executors import exit_with_parent, process_pool

    exit_with_parent(os.getppid())  # this process's parent is alive: returns
    assert any(t.name == "pingrasp-parent-watch" for t in threading.enumerate())
    with process_pool(1) as pool:
        assert pool.submit(os.getppid).result(timeout=60) == os.getpid()


# =========================================================== 13. mesh warnings


@pytest.mark.parametrize(
    ("content", "reason"),
    [
        (b"not an STL file\n" * 20, "Failed to determine STL storage representation"),
        pytest.param(b"", "File is empty", marks=pytest.mark.slow),
    ],
    ids=["garbage-stl", "empty-stl"],
)
def test_13_mesh_warning_keeps_the_reason(tmp_path: Path, content: bytes, reason: str) -> None:
    (tmp_path / "meshes").mkdir()
    (tmp_path / "meshes" / "tip.stl").write_bytes(content)
    text = _edit_urdf('<sphere radius="0.008"/>', '<mesh filename="meshes/tip.stl"/>')
    proc = run_cli("stiffness", str(grasp_with_urdf(tmp_path, text)))
    assert proc.returncode == 0, proc.stderr
    lines = proc.stderr.splitlines()
    # one warning (the mesh check of pingrasp.model.meshes loads each mesh first) naming it
    assert len(lines) == 1 and lines[0].startswith("pingrasp: warning: hand: mesh")
    assert reason in lines[0] and "tip.stl" in lines[0]
    for location in ("From file", ".cpp", "in function", "at line"):
        assert location not in lines[0]


def test_13_cpp_reason_drops_locations() -> None:
    text = (
        "From file: /project/src/mesh_loader/assimp.cpp\nin function: void coal::internal::"
        "Loader::load(const std::string&)\nat line: 91\nmessage: Could not load resource x.stl"
        "\nFailed to determine STL storage representation for x.stl.\n"
    )
    assert cpp_reason(text) == (
        "Could not load resource x.stl; Failed to determine STL storage representation for x.stl."
    )


# =========================================================== 14. hand.urdf = "/dev/zero"


@POSIX
def test_14_hand_urdf_device_is_not_a_regular_file(tmp_path: Path) -> None:
    path = grasp_with(tmp_path, 'urdf = "planar_two_finger"', 'urdf = "/dev/zero"')
    assert_one_error(run_cli("stiffness", str(path)), "hand.urdf:", "not a regular file")


@POSIX
@pytest.mark.slow
def test_14_inspect_dev_zero_is_not_a_regular_file() -> None:
    assert_one_error(run_cli("inspect", "/dev/zero"), "not a regular file")


@POSIX
def test_14_hand_from_urdf_names_the_file_kind(tmp_path: Path) -> None:
    from pingrasp import Hand

    with pytest.raises(ModelLoadError, match="is not a regular file"):
        Hand.from_urdf("/dev/zero")
    with pytest.raises(ModelLoadError, match="is not a regular file"):
        Hand.from_urdf(tmp_path)


# =========================================================== 15. write errors


def _small_files(limit: int):
    def pre() -> None:  # a "full disk": writes past `limit` bytes fail with EFBIG
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))

    return pre


@POSIX
@pytest.mark.slow
def test_15_dev_full_names_the_option_and_the_file(tmp_path: Path) -> None:
    proc = run_cli("analyse", str(EXAMPLE), "--method", "linear", "--json", "/dev/full")
    assert_one_error(proc, "--json:", "'/dev/full'")
    proc = run_cli("paper", "--out", "/dev/full", "--quick")
    assert_one_error(proc, "--out:", "/dev/full")


@POSIX
@pytest.mark.parametrize(
    ("args", "expect"),
    [
        (["analyse", "{example}", "--method", "linear", "--json", "{tmp}/r.json"],
         ("--json:", "r.json", "File too large")),
        (["sweep", "{example}", "--param", "gain=1:20:40", "--method", "linear", "--jobs", "1",
          "--no-progress", "--out", "{tmp}/sweep"], ("--out:", "sweep/", "File too large")),
        (["optimise", "{example}", "--param", "gain=1:20", "--samples", "2", "--starts", "1",
          "--maxfev", "2", "--jobs", "1", "--no-progress", "--method", "linear",
          "--save-grasp", "{tmp}/best.toml"], ("--save-grasp:", "best.toml", "File too large")),
        # a grasp the authoring checks accept (two tips on a sphere leave a rotation free
        # and are refused before any write): the Allegro grasp of tests/test_authoring.py
        (["grasp", "allegro_right_hand", "--object", "sphere", "--radius", "0.035",
          "--position", "0.08", "0.04", "0.05", "--fingers", "link_15.0_tip", "link_3.0_tip",
          "link_7.0_tip", "--squeeze", "3", "--gains", "3", "--mass", "0.05", "--gravity", "0",
          "0", "-9.81", "--no-collisions", "-o", "{tmp}/g.toml"],
         ("--output:", "g.toml", "File too large")),
    ],
    ids=["json", "sweep-out", "save-grasp", "grasp-output"],
)  # fmt: skip
@pytest.mark.slow
def test_15_full_disk_names_the_option_and_the_file(
    tmp_path: Path, args: list[str], expect: tuple[str, ...]
) -> None:
    argv = [a.replace("{example}", str(EXAMPLE)).replace("{tmp}", str(tmp_path)) for a in args]
    proc = run_cli(*argv, preexec=_small_files(400))
    # the command may print its table before it writes the file: only stderr is checked
    lines = proc.stderr.splitlines()
    assert proc.returncode == 2, proc.stderr[-2000:]
    assert len(lines) == 1 and lines[0].startswith("pingrasp: error: "), proc.stderr[-2000:]
    for text in expect:
        assert text in lines[0], lines[0]
    assert "Traceback" not in proc.stderr
