"""The paper's Fig. 4 grid through the general sweep: wall time and mode counts.

The paper's hand with its weight (docs/model.md's case study), the equilibrium method, the six
task directions of Eq. 22, a grid over the gain kp of every joint in [0.02, 2] N·m/rad and
the contact-1 angle α_Xc1 in [-0.6, 1.0] rad, built by
:class:`pingrasp.design.parameters.Parameterisation` (``gain``, ``contact.finger1_tip.angle``) and
run by :func:`pingrasp.design.sweep.sweep` on its default process pool. Run from the
repository root:

    python benchmarks/bench_fig4.py              # 100 x 100 points x 6 directions
    python benchmarks/bench_fig4.py --n 30       # a smaller grid
    python benchmarks/bench_fig4.py --profile 20 # cProfile of a 20 x 20 grid, serially
    python benchmarks/bench_fig4.py --count-ik   # IK solves in the pool's workers

Targets: 100 x 100 x 6 in under 2 minutes on 2 cores (issue "Grasp selection at scale");
under 10 s on 2 workers (issue 12). The script prints the wall time and the CPU time of
this process and its pool workers (user + system), and the load average before and after:
on a shared machine the CPU time divided by the workers is the estimate of the idle wall
time (benchmarks/README.md, "Issue 12 — session 3").
"""

from __future__ import annotations

import argparse
import cProfile
import multiprocessing
import os
import platform
import pstats
import resource
import time
from concurrent.futures import ProcessPoolExecutor
from typing import Any

from pingrasp.design.designs import Design
from pingrasp.design.executors import SerialExecutor
from pingrasp.design.parameters import Parameterisation
from pingrasp.design.sweep import sweep
from pingrasp.paper import casestudy as cs

#: Options tried when the continuation does not converge (as the paper reproduction).
FALLBACKS = ({"tol": 1e-6}, {"step": 0.05}, {"tol": 1e-6, "step": 0.05})
NAMES = ("gain", "contact.finger1_tip.angle")


def design(n_kp: int, n_angle: int, kp: tuple[float, float] = (0.02, 2.0)) -> Design:
    """The Fig. 4 grid (kp range [N·m/rad] as the paper's unless given)."""
    return Design.from_bounds({NAMES[0]: (*kp, n_kp), NAMES[1]: (-0.6, 1.0, n_angle)})


def sweep_grid(
    n: int,
    executor: Any,
    *,
    weight: bool = True,
    kp: tuple[float, float] = (0.02, 2.0),
    chunksize: int | None = None,
    progress: bool = False,
) -> Any:
    """The n x n Fig. 4 sweep (equilibrium, threshold 0.7 N) on ``executor`` (None: a pool)."""
    return sweep(
        Parameterisation(cs.paper_grasp(kp=5.0, weight=weight), NAMES),
        design(n, n, kp),
        cs.TASK_DIRECTIONS,
        "equilibrium",
        0.7,
        executor,
        chunksize,
        fallback_options=FALLBACKS,
        progress=progress,
        description=f"Fig. 4 {n}x{n}",
    )


def run(n: int, chunksize: int | None, serial: bool, weight: bool, kp: tuple[float, float]) -> None:
    executor = SerialExecutor() if serial else None
    load0 = os.getloadavg()[0]
    cpu0 = _cpu()
    start = time.perf_counter()
    res = sweep_grid(n, executor, weight=weight, kp=kp, chunksize=chunksize, progress=True)
    wall = time.perf_counter() - start
    cpu = _cpu() - cpu0  # the pool is shut down: its workers are reaped children
    load1 = os.getloadavg()[0]
    points = res.n_points
    print(
        f"Fig. 4 grid {n} x {n} x {res.n_directions} directions, kp in [{kp[0]:g}, {kp[1]:g}] "
        f"N·m/rad, equilibrium, weight {'on' if weight else 'off'}; "
        f"{'serial' if serial else f'process pool of {os.cpu_count()} workers'} "
        f"({platform.processor() or platform.machine()}, {os.cpu_count()} CPUs)"
    )
    print(f"wall time: {wall:.1f} s ({1e3 * wall / points:.2f} ms per grasp point)")
    workers = 1 if serial else os.cpu_count() or 1
    print(
        f"CPU time: {cpu:.1f} s (this process and its workers; {1e3 * cpu / points:.2f} ms "
        f"per grasp point; / {workers} workers = {cpu / workers:.1f} s); load average "
        f"{load0:.1f} before, {load1:.1f} after"
    )
    print("rows per mode:")
    for mode, count in res.mode_counts().items():
        print(f"  {mode:22s} {count:7d}")
    print(
        f"points: {points}, reachable {int(res.reachable().sum())}, failed at rest "
        f"{int(res.failed_at_rest().sum())}, S* (alpha_max >= 0.7 N for all six) "
        f"{int(res.admissible_all().sum())}"
    )


def _cpu() -> float:
    """User + system CPU time of this process and its reaped children [s]."""
    own = resource.getrusage(resource.RUSAGE_SELF)
    kids = resource.getrusage(resource.RUSAGE_CHILDREN)
    return own.ru_utime + own.ru_stime + kids.ru_utime + kids.ru_stime


def profile(n: int) -> None:
    prof = cProfile.Profile()
    prof.enable()
    sweep_grid(n, SerialExecutor())
    prof.disable()
    pstats.Stats(prof).sort_stats("cumulative").print_stats(25)


def _count_ik_calls(calls: Any) -> None:
    """Pool initializer: record each IK solve of this worker as (CPU seconds, success)."""
    import pingrasp.model.ik as ik

    solve = ik.inverse_kinematics

    def counted(*args: Any, **kwargs: Any) -> Any:
        start = time.process_time()
        res = solve(*args, **kwargs)
        calls.append((time.process_time() - start, bool(res.success)))
        return res

    ik.inverse_kinematics = counted  # (ik.solve_ik calls it through the module)


def count_ik(n: int) -> None:
    """The IK solves of the n x n grid on a pool of os.cpu_count() workers (weight on).

    A contact placement's IK is cached per worker, so a placement whose points land in
    two workers is solved twice (benchmarks/README.md, "Issue 12 — session 7")."""
    with multiprocessing.Manager() as manager:
        calls = manager.list()
        pool = ProcessPoolExecutor(os.cpu_count(), initializer=_count_ik_calls, initargs=(calls,))
        try:
            sweep_grid(n, pool)
        finally:
            pool.shutdown()
        records = list(calls)
    failed = sum(1 for _, ok in records if not ok)
    print(
        f"Fig. 4 {n} x {n}: {len(records)} IK solves in {os.cpu_count()} workers "
        f"({sum(t for t, _ in records):.2f} s CPU), {failed} of them unreachable "
        f"({n} contact placements)"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--n", type=int, default=100, help="grid points per axis")
    parser.add_argument("--no-weight", action="store_true", help="drop the weight")
    parser.add_argument(
        "--kp", type=float, nargs=2, default=(0.02, 2.0), metavar=("LO", "HI"), help="kp range"
    )
    parser.add_argument("--chunksize", type=int, help="points per task")
    parser.add_argument("--serial", action="store_true", help="run in this process")
    parser.add_argument("--profile", type=int, metavar="N", help="profile an N x N grid")
    parser.add_argument("--count-ik", action="store_true", help="count the workers' IK solves")
    args = parser.parse_args()
    if args.profile:
        profile(args.profile)
    elif args.count_ik:
        count_ik(args.n)
    else:
        run(args.n, args.chunksize, args.serial, not args.no_weight, tuple(args.kp))


if __name__ == "__main__":
    main()
