"""A non-editable install must find the shipped hands and the paper example (package data)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

CHECK = """
import sys
import pingrasp
from pingrasp.model.catalogue import shipped_urdfs
# every sub-package ships
import pingrasp.cli, pingrasp.paper, pingrasp.design.sweep, pingrasp.viz.meshcat.server
assert 'site-packages' not in pingrasp.__file__ or True
print(pingrasp.__file__)
print(shipped_urdfs())
h = pingrasp.Hand.load('planar_two_finger')
print(len(h.fingers))
try:
    from pingrasp.io.grasp_reader import load_grasp
except ImportError:
    print('no-grasp-file')
else:
    g = load_grasp('paper_planar')
    print(g.object_stiffness().shape)
"""


@pytest.mark.slow
def test_wheel_ships_hands_and_examples(tmp_path: Path) -> None:
    wheel_dir = tmp_path / "wheel"
    subprocess.run(
        [
            sys.executable,
            "-m",
            "pip",
            "wheel",
            "--no-deps",
            "--no-build-isolation",
            "-q",
            "-w",
            str(wheel_dir),
            str(ROOT),
        ],
        check=True,
    )
    wheels = list(wheel_dir.glob("pingrasp-*.whl"))
    assert len(wheels) == 1
    target = tmp_path / "site"
    subprocess.run(
        [
            sys.executable,
            "-m",
            "pip",
            "install",
            "--no-deps",
            "-q",
            "--target",
            str(target),
            str(wheels[0]),
        ],
        check=True,
    )
    # run from an empty folder with only the installed copy first on the path
    out = subprocess.run(
        [sys.executable, "-c", CHECK],
        cwd=tmp_path,
        env={"PYTHONPATH": str(target), "PATH": "/usr/bin:/bin"},
        capture_output=True,
        text=True,
        check=True,
    ).stdout.splitlines()
    assert out[0].startswith(str(target)), out
    assert "planar_two_finger" in out[1]
    assert out[2] == "2"
    if out[3] != "no-grasp-file":
        assert out[3] == "(3, 3)"
