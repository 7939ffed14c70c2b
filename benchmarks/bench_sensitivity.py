"""Cost of one full sensitivity vector against one α_max solve (issue 18).

Usage::

    PYTHONPATH=. python benchmarks/bench_sensitivity.py [--repeat 30]

For each grasp and direction: the CPU time (``time.process_time``, median of the repeats)
of one equilibrium solve with a prepared solver (settling shared, as ``analyse`` does), of
the sensitivity given that result (limit refinement, partial derivatives, the implicit
solve), and their ratio; the issue's target is ``sensitivity ≤ 2 × solve`` (total, solve
included, ≤ 3 ×; both are printed). Also the same with a fresh solver per call (settling
included), the cost of a call of ``max_disturbance``.
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import sys
import time
from collections.abc import Callable

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "tests"))

from canonical import INDEX, THUMB, allegro, paper
from test_sensitivity_separation import NAMES as SEPARATION_NAMES
from test_sensitivity_separation import along_the_chord

from pingrasp.design.sensitivity import GraspParameters, sensitivity
from pingrasp.model.grasp import Grasp
from pingrasp.stability.solver import make_solver

S2 = 1.0 / np.sqrt(2.0)


def cpu_ms(fn: Callable[[], object], repeat: int) -> float:
    """Median CPU time of ``fn`` [ms]."""
    times = []
    for _ in range(repeat):
        t = time.process_time()
        fn()
        times.append(time.process_time() - t)
    return 1e3 * float(np.median(times))


def fixed(grasp: Grasp) -> Grasp:
    return grasp.replace(contacts=[dataclasses.replace(c, rolling=False) for c in grasp.contacts])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--repeat", type=int, default=30)
    args = parser.parse_args()
    paper_names = [
        "gain",
        "gain.finger1_tip",
        "mu",
        "squeeze",
        "compliance",
        "mass",
        "contact.finger1_tip.angle",
        "contact.finger2_tip.angle",
    ]
    cases = [
        ("paper, slip (-1,-1)/√2", paper(), np.array([-S2, -S2, 0.0]), paper_names),
        ("paper, fold (1,0)", paper(), np.array([1.0, 0.0, 0.0]), paper_names),
        ("paper, no contact params", paper(), np.array([-S2, -S2, 0.0]), paper_names[:6]),
        (
            "Allegro fixed tips, +x",
            fixed(allegro()),
            np.array([1.0, 0, 0, 0, 0, 0]),
            ["gain", f"gain.{THUMB}", "mu", "squeeze", "mass", f"contact.{INDEX}.azimuth"],
        ),
        # a separation (tests/test_sensitivity_separation.py): the apex-kink check included
        ("chord, separation +x", along_the_chord(), np.array([1.0, 0.0, 0.0]), SEPARATION_NAMES),
    ]
    print(f"load average {os.getloadavg()[0]:.2f} at the start; CPU ms, median of {args.repeat}")
    print(
        f"{'case':28s} {'p':>2s} {'solve':>8s} {'sens':>8s} {'ratio':>6s} {'1 call':>8s} {'+sens':>8s}"
    )
    for label, grasp, d, names in cases:
        gp = GraspParameters(grasp, names)
        solver = make_solver(grasp)
        solver.prepare()
        result = solver.solve(d)
        solve = cpu_ms(lambda: solver.solve(d), args.repeat)  # noqa: B023
        sens = cpu_ms(lambda: sensitivity(grasp, d, gp, result=result), args.repeat)  # noqa: B023
        one = cpu_ms(lambda: make_solver(grasp).solve(d), args.repeat)  # noqa: B023
        print(
            f"{label:28s} {len(names):2d} {solve:8.2f} {sens:8.2f} {sens / solve:6.2f} "
            f"{one:8.2f} {sens / one:8.2f}"
        )
    print(f"load average {os.getloadavg()[0]:.2f} at the end")


if __name__ == "__main__":
    main()
