"""Algorithm 1 (the incremental solver): one run, one grasp's directions, a Fig. 4 panel.

Issue 12, session 5: Algorithm 1 takes the load steps of many (grasp, direction) runs
together (``pingrasp.stability.incremental.solve_grasps``). Run from the repository root:

    python benchmarks/bench_incremental.py             # all three, CPU time
    python benchmarks/bench_incremental.py --panel 60  # the paper's 60 x 60 panel only

Timings are this process's CPU time (``time.process_time``: single-threaded, so on a shared
machine close to the idle wall time); the load average is printed before and after. To
compare with another tree, run the same command with ``PYTHONPATH`` set to it (the script
uses only APIs that existed before the batching).

1. one run: the paper hand without its weight along +x, step 0.01 N (867 steps), minimum of
   15 calls on fresh solvers;
2. the paper's grasp (kp = 5, with its weight) along the six task directions (Eq. 22),
   step 0.01 N (Table I's: 982 base-load steps, then 103-792 per direction), minimum of 5
   calls through ``analyse``;
3. the Fig. 4 Algorithm 1 panel (``pingrasp paper``'s ``incremental`` panel, default 60 x 60
   grasps x 6 directions) on a serial executor, one call.
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import time
from collections.abc import Callable

import numpy as np

from pingrasp import analyse
from pingrasp.design.executors import SerialExecutor
from pingrasp.paper import casestudy as cs
from pingrasp.paper import experiments as ex
from pingrasp.stability.incremental import IncrementalOptions, IncrementalSolver


def _planar(d: tuple[float, ...]) -> np.ndarray:
    d6 = np.zeros(6)
    d6[[0, 1, 5]] = d
    return d6 / np.linalg.norm(d6)


def min_cpu_ms(fn: Callable[[], object], repeat: int) -> float:
    """Smallest CPU time of ``fn()`` [ms] over ``repeat`` calls (after one warm-up)."""
    fn()
    best = np.inf
    for _ in range(repeat):
        t0 = time.process_time()
        fn()
        best = min(best, time.process_time() - t0)
    return 1e3 * best


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--panel", type=int, default=0, help="only the n x n panel")
    args = parser.parse_args()
    print(f"load average before: {os.getloadavg()[0]:.2f}")
    if not args.panel:
        grasp = ex.build_paper_grasp({"weight": False})
        opts = IncrementalOptions.parse({"step": 0.01})
        plus_x = _planar((1.0, 0.0, 0.0))
        ms = min_cpu_ms(lambda: IncrementalSolver(grasp, opts).solve(plus_x), 15)
        print(f"one run (no weight, +x, step 0.01 N, 867 steps): {ms:.1f} ms CPU")
        grasp = ex.build_paper_grasp({})
        dirs = [_planar(tuple(d)) for d in cs.TASK_DIRECTIONS]
        ms = min_cpu_ms(lambda: analyse(grasp, dirs, "incremental", step=0.01), 5)
        print(f"the paper's grasp, 6 task directions (step 0.01 N): {ms:.1f} ms CPU")
    n = args.panel or 60
    settings = dataclasses.replace(ex.Settings.full(), fig4_incremental_grid=(n, n))
    t0 = time.process_time()
    res = ex.fig4_sweep(settings, SerialExecutor(), "incremental", progress=False)
    cpu = time.process_time() - t0
    print(f"Fig. 4 Algorithm 1 panel {n} x {n} x 6, serial: {cpu:.1f} s CPU")
    print(f"  modes: {dict(sorted(res.mode_counts().items()))}")
    print(f"load average after: {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
