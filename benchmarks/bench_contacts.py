"""Cost per direction of rolling fingertips against fixed contact points.

The paper's planar grasp with 1 mm tip spheres (geometry "centre", weight) and the
Allegro 3-finger sphere grasp (12 mm tip spheres, weight), each solved with the tips
rolling (the default) and with the contacts kept at fixed points of the tips
(``rolling=False``, the model before rolling). Median wall time of one direction through
``analyse()`` (stability at rest and settling shared), six task / axis directions, and the
relative change of α_max. Then soft-finger contacts (issue 19, part 1): the Allegro grasp
with fixed contact points, point contacts against soft pads on every contact and on one
(γ = 5 mm, c_τ = 1 rad/(N·m)), CPU time (``time.process_time``) per direction, equilibrium
and linear methods. Run from the repository root:

    python benchmarks/bench_contacts.py            # 5 repetitions
    python benchmarks/bench_contacts.py --quick    # 1 repetition
    python benchmarks/bench_contacts.py --cpu      # process CPU time (a shared machine)
    python benchmarks/bench_contacts.py --soft-only
    python benchmarks/bench_contacts.py --rolling-path   # 3D rolling: α_max against max_step

``--rolling-path`` (session 4): the path convergence of 3D rolling tips, α_max at the
default steps and at max_step = 0.01, 0.003, 0.001, 3e-4 with the observed order and the
relative error of each against the Richardson extrapolation of the two finest (for the
observed order), model evaluations and CPU time: the soft-servo Allegro grasp (kp = 1
N·m/rad, moment +Mx, with and without collisions) and the shipped Allegro sphere example
along ±x, ±y, ±z (the table of docs/model.md, "Rolling fingertips").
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


def soft(grasp: Grasp, only: int | None = None) -> Grasp:
    """Fixed contacts made soft pads (γ = 5 mm, c_τ = 1 rad/(N·m)): all, or contact ``only``."""
    return grasp.replace(
        contacts=[
            dataclasses.replace(
                c, rolling=False, model="soft", torsional_friction=5e-3, torsional_compliance=1.0
            )
            if only is None or k == only
            else dataclasses.replace(c, rolling=False)
            for k, c in enumerate(grasp.contacts)
        ]
    )


def cpu_per_direction_ms(grasp: Grasp, directions: np.ndarray, repeat: int, method: str) -> float:
    """Median CPU time of ``analyse`` over all directions, per direction [ms]."""
    times = []
    for _ in range(repeat):
        t0 = time.process_time()
        analyse(grasp, list(directions), method=method)
        times.append((time.process_time() - t0) / len(directions))
    return 1e3 * statistics.median(times)


def evaluate_us(grasp: Grasp, calls: int = 200) -> float:
    """Median CPU time of one exact-model evaluation (residual + tangent) at rest [µs]."""
    from pingrasp.stability.rolling import make_model

    model = make_model(grasp)
    state = model.initial_state()
    w = np.asarray(grasp.base_load)
    times = []
    for _ in range(5):
        t0 = time.process_time()
        for _ in range(calls):
            model.evaluate(state, w)
        times.append((time.process_time() - t0) / calls)
    return 1e6 * statistics.median(times)


def soft_table(repeat: int) -> None:
    """Issue 19 — soft-finger cost: point against soft pads, CPU ms per direction."""
    axes = np.vstack([np.eye(6)[i] * s for i in range(6) for s in (1.0, -1.0)])
    base = fixed(allegro(3))
    cases = [
        ("point (fixed)", base),
        ("soft, one pad", soft(base, 1)),
        ("soft, 3 pads", soft(base)),
    ]
    print("| Allegro 3 fingers, weight, 12 directions | equilibrium CPU ms/dir | ratio | "
          "one evaluation CPU µs | linear CPU ms/dir | ratio |")  # fmt: skip
    print("|---|---|---|---|---|---|")
    ref_e = ref_l = 0.0
    for name, grasp in cases:
        t_e = cpu_per_direction_ms(grasp, axes, repeat, "equilibrium")
        t_l = cpu_per_direction_ms(grasp, axes, repeat, "linear")
        t_ev = evaluate_us(grasp)
        ref_e, ref_l = (t_e, t_l) if not ref_e else (ref_e, ref_l)
        print(
            f"| {name} | {t_e:.2f} | {t_e / ref_e:.2f} | {t_ev:.0f} | {t_l:.3f} | "
            f"{t_l / ref_l:.2f} |"
        )


#: The max_step values of the path-convergence table (None: the default options).
PATH_STEPS: tuple[float | None, ...] = (None, 0.01, 0.003, 0.001, 3e-4)


def rolling_path_table() -> None:
    """α_max of 3D rolling against the continuation's max_step (docs/model.md table)."""
    from pingrasp.io.grasp_reader import load_grasp
    from pingrasp.stability.equilibrium import EquilibriumSolver

    here = os.path.dirname(__file__)
    example = load_grasp(os.path.join(here, "..", "examples", "allegro_sphere.toml"))
    cases = [
        ("kp = 1, +Mx, collisions off", allegro(3, kp=1.0), np.eye(6)[3], False),
        ("kp = 1, +Mx, collisions on", allegro(3, kp=1.0), np.eye(6)[3], True),
    ]
    for i, axis in enumerate("xyz"):
        for sign, name in ((1.0, "+"), (-1.0, "-")):
            cases.append((f"example, {name}{axis}", example, sign * np.eye(6)[i], False))
    head = " | ".join("default" if s is None else f"{s:g}" for s in PATH_STEPS)
    print(f"| case (mode) | α_max at max_step = {head} | order | rel. error at default | "
          "evaluations default / 3e-4 | CPU s default / 3e-4 |")  # fmt: skip
    print("|---|" + "---|" * (len(PATH_STEPS) + 4))
    for name, grasp, d, coll in cases:
        alphas, evals, cpu, mode = [], [], [], ""
        for step in PATH_STEPS:
            kw = {} if step is None else {"max_step": step, "max_steps": 100000}
            t0 = time.process_time()
            res = EquilibriumSolver(grasp, collisions=coll, **kw).solve(d)
            cpu.append(time.process_time() - t0)
            alphas.append(res.alpha_max)
            evals.append(res.diagnostics.get("evaluations"))
            mode = res.mode
        # observed order from the three finest (step ratios 10/3), Richardson limit
        a1, a2, a3 = alphas[-3:]
        ratio = 0.001 / 3e-4
        with np.errstate(divide="ignore", invalid="ignore"):
            order = float(np.log(abs(a1 - a2) / abs(a2 - a3)) / np.log(ratio))
        p = order if np.isfinite(order) and order > 0.5 else 2.0
        limit = a3 + (a3 - a2) / (ratio**p - 1.0)
        err = abs(alphas[0] - limit) / abs(limit)
        vals = " | ".join(f"{a:.8g}" for a in alphas)
        print(f"| {name} ({mode}) | {vals} | {order:.2f} | {err:.2g} | "
              f"{evals[0]} / {evals[-1]} | {cpu[0]:.2f} / {cpu[-1]:.1f} |")  # fmt: skip


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true")
    parser.add_argument("--cpu", action="store_true", help="process CPU time, not wall time")
    parser.add_argument("--soft-only", action="store_true", help="only the soft-finger table")
    parser.add_argument(
        "--rolling-path", action="store_true", help="only the 3D rolling path-convergence table"
    )
    args = parser.parse_args()
    global CLOCK
    if args.cpu:
        CLOCK = time.process_time
    repeat = 1 if args.quick else 5
    print(f"# bench_contacts: {platform.machine()}, python {platform.python_version()}")
    print(f"load average: {os.getloadavg()}, clock: {'CPU' if args.cpu else 'wall'}")
    if args.rolling_path:
        rolling_path_table()
        print(f"load average after: {os.getloadavg()}")
        return 0
    if args.soft_only:
        soft_table(repeat)
        print(f"load average after: {os.getloadavg()}")
        return 0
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
    print()
    soft_table(repeat)
    print(f"load average after: {os.getloadavg()}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
