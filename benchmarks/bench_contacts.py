"""Cost per direction of rolling fingertips against fixed contact points.

The paper's planar grasp with 1 mm tip spheres (geometry "centre", weight) and the
Allegro 3-finger sphere grasp (12 mm tip spheres, weight), each solved with the tips
rolling (the default) and with the contacts kept at fixed points of the tips
(``rolling=False``, the model before rolling). Median wall time of one direction through
``analyse()`` (stability at rest and settling shared), six task / axis directions, and the
relative change of α_max. Soft-finger contacts (issue 19, part 1) are not implemented
yet, so they have no row. Run from the repository root:

    python benchmarks/bench_contacts.py            # 5 repetitions
    python benchmarks/bench_contacts.py --quick    # 1 repetition
    python benchmarks/bench_contacts.py --cpu      # process CPU time (a shared machine)
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import platform
import statistics
import sys
import time

import numpy as np

from pingrasp import Grasp, analyse
from pingrasp.paper.casestudy import TASK_DIRECTIONS
from pingrasp.paper.tip_radius_study import paper_grasp_with_tips

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "tests"))
from canonical import allegro


def fixed(grasp: Grasp) -> Grasp:
    """The grasp with its contacts kept at fixed material points of the tips."""
    return grasp.replace(contacts=[dataclasses.replace(c, rolling=False) for c in grasp.contacts])


#: The clock: wall time, or this process's CPU time with ``--cpu``.
CLOCK = time.perf_counter


def per_direction_ms(grasp: Grasp, directions: np.ndarray, repeat: int) -> tuple[float, list]:
    """Median time of ``analyse`` over all directions, per direction [ms], and the results."""
    times = []
    results: list = []
    for _ in range(repeat):
        t0 = CLOCK()
        results = analyse(grasp, list(directions))
        times.append((CLOCK() - t0) / len(directions))
    return 1e3 * statistics.median(times), results


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true")
    parser.add_argument("--cpu", action="store_true", help="process CPU time, not wall time")
    args = parser.parse_args()
    global CLOCK
    if args.cpu:
        CLOCK = time.process_time
    repeat = 1 if args.quick else 5
    print(f"# bench_contacts: {platform.machine()}, python {platform.python_version()}")
    print(f"load average: {os.getloadavg()}, clock: {'CPU' if args.cpu else 'wall'}")
    axes = np.vstack([np.eye(6)[i] * s for i in range(3) for s in (1.0, -1.0)])
    cases = [
        ("paper, 1 mm tips (centre), weight", paper_grasp_with_tips(1e-3), TASK_DIRECTIONS),
        ("Allegro 3 fingers, 12 mm tips, weight", allegro(3), axes),
    ]
    print("| grasp | fixed points ms/dir | rolling ms/dir | ratio | max rel. change of α_max |")
    print("|---|---|---|---|---|")
    for name, grasp, dirs in cases:
        t_fix, r_fix = per_direction_ms(fixed(grasp), np.asarray(dirs), repeat)
        t_roll, r_roll = per_direction_ms(grasp, np.asarray(dirs), repeat)
        change = max(
            abs(a.alpha_max - b.alpha_max) / b.alpha_max for a, b in zip(r_roll, r_fix, strict=True)
        )
        print(f"| {name} | {t_fix:.1f} | {t_roll:.1f} | {t_roll / t_fix:.1f} | {change:.3g} |")
    print(f"load average after: {os.getloadavg()}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
