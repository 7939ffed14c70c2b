"""Cost of torque limits and collisions in the exact solver (issue 15).

The Allegro 3-finger fingertip grasp of a 35 mm sphere (tests/canonical.py, weight) and
the paper's planar grasp, six directions each (Allegro: ±x, ±y, ±z forces; paper: the
task directions), through :class:`EquilibriumSolver` (stability at rest and settling
shared across directions). Configurations:

- ``no torque limits``: every effort lifted (``effort = inf``): the solver as before issue 15;
- ``default``: the URDF's torque limits as events, collisions off (the default);
- ``collisions on``: the hand's collision geometry (paper: its visual primitives).

CPU time (``time.process_time``) per direction, median over the repetitions, and the
ratio to ``no torque limits``. Run from the repository root:

    python benchmarks/bench_collision.py            # 3 repetitions
    python benchmarks/bench_collision.py --quick    # 1 repetition
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import sys
import time
from typing import Any

import numpy as np

from pingrasp.model.grasp import Grasp
from pingrasp.paper.casestudy import TASK_DIRECTIONS, paper_grasp
from pingrasp.stability.equilibrium import EquilibriumSolver

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "tests"))
from canonical import allegro


def per_direction_ms(
    grasp: Grasp, directions: np.ndarray, repeat: int, **options: Any
) -> tuple[float, list]:
    """Median CPU time per direction [ms] (a fresh solver each repetition), the results."""
    times = []
    results: list = []
    for _ in range(repeat):
        t0 = time.process_time()
        solver = EquilibriumSolver(grasp, **options)
        results = [solver.solve(d) for d in directions]
        times.append((time.process_time() - t0) / len(directions))
    return 1e3 * statistics.median(times), results


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true")
    args = parser.parse_args()
    repeat = 1 if args.quick else 3
    print(f"# bench_collision: {platform.machine()}, python {platform.python_version()}")
    print(f"load average before: {os.getloadavg()}")
    axes = np.vstack([np.eye(6)[i] * s for i in range(3) for s in (1.0, -1.0)])
    task = np.array([np.r_[d[:2], 0.0, 0.0, 0.0, d[2]] for d in TASK_DIRECTIONS])
    cases = [
        ("allegro 3 fingers", allegro(3), axes, {"collisions": True}),
        ("paper planar", paper_grasp(), task, {"collisions": True, "collision_visual": True}),
    ]
    print(f"{'case':20s} {'configuration':18s} {'ms/direction':>12s} {'ratio':>6s}  modes")
    for name, grasp, dirs, on in cases:
        free = grasp.replace(effort=np.full(grasp.hand.nv, np.inf))
        base, _ = per_direction_ms(free, dirs, repeat)
        rows = [
            ("no torque limits", base, per_direction_ms(free, dirs, 1)[1]),
            ("default", *per_direction_ms(grasp, dirs, repeat)),
            ("collisions on", *per_direction_ms(grasp, dirs, repeat, **on)),
        ]
        for label, ms, results in rows:
            modes = ",".join(r.mode for r in results)
            print(f"{name:20s} {label:18s} {ms:12.1f} {ms / base:6.2f}  {modes}")
    print(f"load average after: {os.getloadavg()}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
