"""Time every command the README shows: the single source of the README's times.

Usage::

    python benchmarks/bench_readme.py [--only NAME ...] [--skip NAME ...] [--repeat N]

Each command runs in a fresh temporary folder (``pingrasp`` from this checkout, via
``sys.executable -m pingrasp``); the script prints a Markdown table with the median wall
time, the CPU time of the command's processes (user + system, children included) and the
load average before and after, to paste into the README. The machine is shared: report
the load with the numbers. ``paper`` (the full reproduction) and ``tests`` (the test
command) take minutes; skip them with ``--skip paper tests``.
"""

from __future__ import annotations

import argparse
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
PY = sys.executable

MINIMAL = """
import pingrasp

grasp = pingrasp.load_grasp("paper_planar")
for d in [(-0.7071, -0.7071, 0), (1, 0, 0)]:
    r = pingrasp.max_disturbance(grasp, d)
    print(f"{r.alpha_max:.4f} N  {r.mode:<12} {r.limiting_contact}  {1e3 * r.energy:.2f} mJ")
"""

#: name -> (the command as the README writes it, the argv this script runs)
COMMANDS: dict[str, tuple[str, list[str]]] = {
    "paper": (
        "pingrasp paper --out paper-results",
        [PY, "-m", "pingrasp", "paper", "--out", "out"],
    ),
    "paper-quick": (
        "pingrasp paper --out paper-results --quick",
        [PY, "-m", "pingrasp", "paper", "--out", "out-quick", "--quick"],
    ),
    "tests": (
        "ruff check pingrasp tests && mypy && pytest -q",
        [
            "sh",
            "-c",
            f"cd {ROOT} && ruff check pingrasp tests && mypy && {PY} -m pytest -q "
            "-p no:cacheprovider",
        ],
    ),
    "minimal": ("the minimal example (Python)", [PY, "-c", MINIMAL]),
    "bare": ("pingrasp", [PY, "-m", "pingrasp"]),
    "hands": ("pingrasp hands", [PY, "-m", "pingrasp", "hands"]),
    "inspect": (
        "pingrasp inspect allegro_right_hand",
        [PY, "-m", "pingrasp", "inspect", "allegro_right_hand"],
    ),
    "grasp": (
        "pingrasp grasp allegro_right_hand ... -o allegro.toml",
        [
            PY,
            "-m",
            "pingrasp",
            "grasp",
            "allegro_right_hand",
            "--object",
            "sphere",
            "--radius",
            "0.035",
            "--position",
            "0.08",
            "0.04",
            "0.05",
            "--fingers",
            "link_15.0_tip",
            "link_3.0_tip",
            "link_7.0_tip",
            "--squeeze",
            "3",
            "--gains",
            "3",
            "--mass",
            "0.05",
            "--gravity",
            "0",
            "0",
            "-9.81",
            "--no-collisions",
            "-o",
            "allegro.toml",
        ],
    ),
    "analyse": (
        "pingrasp analyse allegro.toml --method all",
        [PY, "-m", "pingrasp", "analyse", "allegro.toml", "--method", "all"],
    ),
}


def _cpu() -> float:
    ru = resource.getrusage(resource.RUSAGE_CHILDREN)
    return ru.ru_utime + ru.ru_stime


def run(name: str, argv: list[str], cwd: Path) -> tuple[float, float, int]:
    """Wall time [s], CPU time [s] and exit status of one run."""
    env = dict(os.environ, PYTHONPATH=str(ROOT), MPLBACKEND="Agg")
    cpu0, t0 = _cpu(), time.perf_counter()
    proc = subprocess.run(argv, cwd=cwd, env=env, capture_output=True, text=True, check=False)
    wall, cpu = time.perf_counter() - t0, _cpu() - cpu0
    if proc.returncode != 0:
        print(f"{name}: exit {proc.returncode}: {proc.stderr.strip()[-300:]}", file=sys.stderr)
    return wall, cpu, proc.returncode


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument("--only", nargs="+", choices=list(COMMANDS), help="only these commands")
    p.add_argument("--skip", nargs="+", default=[], choices=list(COMMANDS), help="skip these")
    p.add_argument("--repeat", type=int, default=3, help="runs of each short command (median)")
    args = p.parse_args()
    names = [n for n in (args.only or COMMANDS) if n not in args.skip]
    print(f"machine: {os.cpu_count()} cores; Python {sys.version.split()[0]}")
    print("| command | wall time (median) | CPU time | load before → after |")
    print("|---|---|---|---|")
    with tempfile.TemporaryDirectory() as tmp:
        cwd = Path(tmp)
        for name in names:
            shown, argv = COMMANDS[name]
            repeat = 1 if name in ("paper", "paper-quick", "tests") else args.repeat
            before = os.getloadavg()[0]
            runs = [run(name, argv, cwd) for _ in range(repeat)]
            after = os.getloadavg()[0]
            wall = statistics.median(r[0] for r in runs)
            cpu = statistics.median(r[1] for r in runs)
            status = "" if all(r[2] == 0 for r in runs) else " (failed)"
            print(
                f"| `{shown}` | {_fmt(wall)}{status} | {_fmt(cpu)} | {before:.1f} → {after:.1f} |",
                flush=True,
            )
    return 0


def _fmt(seconds: float) -> str:
    return f"{seconds:.1f} s" if seconds < 120 else f"{seconds / 60:.1f} min"


if __name__ == "__main__":
    sys.exit(main())
