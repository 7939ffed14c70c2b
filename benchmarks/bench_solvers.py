"""Solver speed and accuracy: the paper's hand and an Allegro sphere grasp.

Prints, per grasp and method, the median wall time of one ``alpha_max`` (one direction),
the equilibrium method's accuracy against a tight-tolerance run, and the throughput of
the vectorised linear model. Run from the repository root:

    python benchmarks/bench_solvers.py            # full (about a minute)
    python benchmarks/bench_solvers.py --quick    # a few repetitions
    python benchmarks/bench_solvers.py --split    # where a direction's time goes

Targets on a 2-core machine (issue 12, "Equilibrium solver ... 8x faster"): paper hand one
direction via ``analyse`` <= 1 ms, one ``max_disturbance`` call <= 2 ms; Allegro 4-fingertip
grasp <= 2 ms per direction (``analyse``). Earlier targets (issue "Stability solvers"):
linear >= 100 000 directions/s vectorised.

To compare with another checkout (same API), run this script with ``PYTHONPATH`` pointing
at it: ``PYTHONPATH=/path/to/other python benchmarks/bench_solvers.py --quick``.
"""

from __future__ import annotations

import argparse
import dataclasses
import platform
import statistics
import time
from collections.abc import Callable
from functools import partial

import numpy as np

from pingrasp import Grasp, Hand, Pose, Sphere, analyse, max_disturbance
from pingrasp.paper.casestudy import TASK_DIRECTIONS, paper_grasp
from pingrasp.stability import linear_limits

ALLEGRO_4 = {
    "link_15.0_tip": (-0.160, 0.812, -0.562),
    "link_3.0_tip": (0.119, 0.883, 0.453),
    "link_7.0_tip": (0.024, -0.112, 0.993),
    "link_11.0_tip": (0.119, -0.975, 0.188),
}
ALLEGRO_4_CENTRE = (0.090, 0.005, 0.018)


def allegro_grasp() -> Grasp:
    """Allegro right hand, 4 fingertips on a 35 mm sphere, kp = 3, 3 N squeeze, weight."""
    hand = Hand.load("allegro_right_hand")
    mid = hand.from_tangent(0.5 * (hand.lower_limits + hand.upper_limits))
    params = {}
    for finger, u in ALLEGRO_4.items():
        v = np.asarray(u) / np.linalg.norm(u)
        params[finger] = [float(np.arctan2(v[1], v[0])), float(np.arcsin(v[2]))]
    return Grasp.from_contact_points(
        hand,
        Sphere(0.035),
        Pose(np.array(ALLEGRO_4_CENTRE), np.eye(3)),
        params,
        q_start=mid,
        gains=3.0,
        mu=0.8,
        squeeze=3.0,
        mass=0.1,
        gravity=[0.0, 0.0, -9.81],
    )


#: The clock: wall time (default) or this process's CPU time (``--cpu``: on a shared,
#: loaded machine the CPU time of a single-threaded call is close to its idle wall time,
#: while the wall time also counts the waits for a core).
CLOCK: Callable[[], float] = time.perf_counter


def median_ms(fn: Callable[[], object], repeat: int) -> float:
    """Median time of ``fn`` [ms] over ``repeat`` calls (after one warm-up call)."""
    fn()
    times = []
    for _ in range(repeat):
        t0 = CLOCK()
        fn()
        times.append(CLOCK() - t0)
    return 1e3 * statistics.median(times)


def bench_grasp(name: str, grasp: Grasp, directions: np.ndarray, repeat: int) -> None:
    """Per-method median time per direction and the equilibrium accuracy."""
    print(f"\n## {name}: {grasp.n_contacts} contacts, {len(directions)} directions")
    print(f"{'method':<12} {'median ms/direction':>20}  (one max_disturbance call each)")
    for method, opts in (("equilibrium", {}), ("incremental", {"step": 0.01}), ("linear", {})):
        per_dir = []
        reps = repeat if method != "incremental" else max(1, repeat // 5)
        for d in directions:
            call = partial(max_disturbance, grasp, d, method, **opts)
            per_dir.append(median_ms(call, reps))
        print(f"{method:<12} {statistics.median(per_dir):>20.2f}")
    # analyse() shares the rest check and the settling under the weight between directions
    ms = median_ms(lambda: analyse(grasp, directions), max(1, repeat // 3))
    label = "equilibrium via analyse() (settling shared)"
    print(f"{label:<44} {ms / len(directions):>8.2f} ms/direction")
    evals = [r.diagnostics.get("evaluations", 0) for r in analyse(grasp, directions)]
    print(f"model evaluations per direction (analyse): {statistics.mean(evals):.1f}")
    errs = []
    for d in directions:
        a = max_disturbance(grasp, d).alpha_max
        b = max_disturbance(grasp, d, tol=1e-12, newton_tol=1e-10).alpha_max
        errs.append(abs(a - b) / max(abs(b), 1e-300))
    print(f"equilibrium accuracy vs tol=1e-12 run: max relative error {max(errs):.2e}")


def bench_equilibrium(repeat: int) -> None:
    """Issue 12's three solver timings only (median ms), with evaluations per direction."""
    print(f"python {platform.python_version()}, numpy {np.__version__}, {platform.machine()}")
    paper = paper_grasp(weight=True)
    per_dir = [median_ms(partial(max_disturbance, paper, d), repeat) for d in TASK_DIRECTIONS]
    print(f"paper hand, one max_disturbance call: {statistics.median(per_dir):.2f} ms")
    ms = median_ms(lambda: analyse(paper, TASK_DIRECTIONS), repeat)
    print(f"paper hand, analyse (settling shared): {ms / 6:.2f} ms/direction")
    allegro = allegro_grasp()
    dirs = np.vstack([np.eye(6)[:3], -np.eye(6)[:3]])
    ms = median_ms(lambda: analyse(allegro, dirs), repeat)
    print(f"Allegro 4 fingertips, analyse: {ms / 6:.2f} ms/direction")
    # the same grasp with fixed contact points (the contact model of issue 12's "9.1 ms")
    fixed = allegro.replace(
        contacts=tuple(dataclasses.replace(c, rolling=False) for c in allegro.contacts)
    )
    ms = median_ms(lambda: analyse(fixed, dirs), repeat)
    print(f"Allegro 4 fingertips, fixed contact points (rolling = false): {ms / 6:.2f} ms/dir")
    ms = median_ms(lambda: analyse(fixed, dirs, max_step=2.0), repeat)
    print(f"the same with max_step = 2: {ms / 6:.2f} ms/dir")
    cases = (("paper", paper, TASK_DIRECTIONS), ("allegro", allegro, dirs), ("fixed", fixed, dirs))
    defaults = {name: analyse(g, ds) for name, g, ds in cases}
    for name, _, _ in cases:
        evals = [r.diagnostics.get("evaluations", 0) for r in defaults[name]]
        print(f"{name}: model evaluations per direction {statistics.mean(evals):.1f}")
    # the step bound (option max_step, default 1): the fixed-contact Allegro paths are
    # nearly straight and their steps sit at the bound (benchmarks/README.md, session 7)
    for step in (2.0, 4.0):
        for name, g, ds in cases:
            res = analyse(g, ds, max_step=step)
            evals = statistics.mean(r.diagnostics.get("evaluations", 0) for r in res)
            pairs = zip(res, defaults[name], strict=True)
            diff = max(abs(a.alpha_max - b.alpha_max) / b.alpha_max for a, b in pairs)
            print(
                f"{name}, max_step = {step:g}: model evaluations per direction {evals:.1f}, "
                f"alpha_max within {diff:.1e} (relative) of the default's"
            )


class _Split:
    """Exclusive wall time and calls of a few solver functions (wrapped while it is on).

    A function called inside another wrapped one (the stability spectrum inside the
    events, the kinematics inside an evaluation) is subtracted from its caller: each row is
    that function's own share.
    """

    def __init__(self) -> None:
        self.time: dict[str, float] = {}
        self.calls: dict[str, int] = {}
        self._inner: list[float] = []  # time of wrapped callees, per open call
        self._saved: list[tuple[type, str, object]] = []

    def wrap(self, cls: type, name: str, label: str) -> None:
        raw = cls.__dict__[name]
        fn = getattr(cls, name)
        clock = time.perf_counter

        def timed(*args: object, **kwargs: object) -> object:
            self._inner.append(0.0)
            t0 = clock()
            try:
                return fn(*args, **kwargs)
            finally:
                spent = clock() - t0
                inner = self._inner.pop()
                self.time[label] = self.time.get(label, 0.0) + spent - inner
                self.calls[label] = self.calls.get(label, 0) + 1
                if self._inner:
                    self._inner[-1] += spent

        self._saved.append((cls, name, raw))
        setattr(cls, name, staticmethod(timed) if isinstance(raw, staticmethod) else timed)

    def restore(self) -> None:
        for cls, name, raw in reversed(self._saved):
            setattr(cls, name, raw)
        self._saved.clear()


def _each_direction(grasp: Grasp, directions: np.ndarray) -> None:
    """One ``max_disturbance`` call per direction (rest check and settling every time)."""
    for d in directions:
        max_disturbance(grasp, d)


def bench_split(repeat: int) -> None:
    """Where one direction spends its time (issue 12's per-direction targets).

    Per case: the median wall time per direction, then (one more run of ``repeat`` calls
    with the functions wrapped) each function's own time per direction, its calls per
    direction and its time per call; "the rest" is the path-following code between them,
    "all" the wrapped run's mean time per direction (the wrappers add about 1 µs per call;
    the median and the wrapped run also differ by the machine's drift between them, see
    benchmarks/README.md).
    """
    from pingrasp.stability import equilibrium, model, rolling

    allegro = allegro_grasp()
    dirs = np.vstack([np.eye(6)[:3], -np.eye(6)[:3]])
    fixed = allegro.replace(
        contacts=tuple(dataclasses.replace(c, rolling=False) for c in allegro.contacts)
    )
    paper = paper_grasp(weight=True)
    cases: tuple[tuple[str, Callable[[Grasp, np.ndarray], object], Grasp, np.ndarray], ...] = (
        ("paper hand, analyse (target 1 ms)", analyse, paper, TASK_DIRECTIONS),
        ("paper hand, max_disturbance (target 2 ms)", _each_direction, paper, TASK_DIRECTIONS),
        ("Allegro, fixed contact points, analyse (target 2 ms)", analyse, fixed, dirs),
        ("Allegro, rolling tips, analyse (target 2 ms)", analyse, allegro, dirs),
    )
    for name, call, grasp, ds in cases:
        run = partial(call, grasp, ds)
        plain = median_ms(run, repeat) / len(ds)
        split = _Split()
        for cls in (model.EquilibriumModel, rolling.RollingModel):
            for fn, label in (
                ("evaluate", "model evaluation"),
                ("kinematics", "kinematics (Pinocchio, tip points)"),
                ("_tip_kinematics", "kinematics (Pinocchio, tip points)"),
                ("retract", "retraction (state update)"),
                ("stability_spectrum", "stability margin (reduced Hessian)"),
            ):
                if fn in cls.__dict__:
                    split.wrap(cls, fn, label)
        split.wrap(equilibrium._Path, "events", "events (cones, limits)")
        split.wrap(equilibrium._Path, "_solve", "linear solves (LU)")
        run()
        split.time.clear()
        split.calls.clear()
        t0 = time.perf_counter()
        for _ in range(repeat):
            run()
        total = (time.perf_counter() - t0) * 1e3
        split.restore()
        per = repeat * len(ds)
        print(f"\n## {name}: {plain:.2f} ms per direction (median)")
        print(f"{'part':<40} {'ms/direction':>12} {'calls/direction':>16} {'µs/call':>8}")
        for label, spent in split.time.items():
            calls = split.calls[label]
            print(
                f"{label:<40} {spent * 1e3 / per:>12.3f} {calls / per:>16.1f} "
                f"{spent * 1e6 / calls:>8.1f}"
            )
        rest = total / per - sum(split.time.values()) * 1e3 / per
        print(f"{'the rest (path following, Python)':<40} {rest:>12.3f}")
        print(f"{'all (the wrapped run)':<40} {total / per:>12.3f}")


def bench_linear(grasp: Grasp, n: int) -> None:
    """Vectorised linear model throughput [directions/s]."""
    rng = np.random.default_rng(0)
    d = rng.standard_normal((n, grasp.space.n_object))
    d[:, grasp.space.n_object // 2 :] = 0.0  # force directions
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    ms = median_ms(lambda: linear_limits(grasp, d), 5)
    print(f"linear, vectorised over {n} directions: {n / (ms * 1e-3):,.0f} directions/s")


def main() -> None:
    """Run the benchmark and print a Markdown-friendly report."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer repetitions")
    parser.add_argument(
        "--equilibrium-only", action="store_true", help="skip incremental, linear, accuracy"
    )
    parser.add_argument("--cpu", action="store_true", help="process CPU time, not wall time")
    parser.add_argument(
        "--split", action="store_true", help="where a direction's time goes (wall time)"
    )
    args = parser.parse_args()
    global CLOCK
    if args.cpu:
        CLOCK = time.process_time
    repeat = 3 if args.quick else 15
    if args.split:
        bench_split(repeat)
        return
    if args.equilibrium_only:
        bench_equilibrium(repeat)
        return
    print(f"python {platform.python_version()}, numpy {np.__version__}, {platform.machine()}")
    paper = paper_grasp(weight=True)
    bench_grasp("paper hand (planar, with weight)", paper, TASK_DIRECTIONS, repeat)
    allegro = allegro_grasp()
    dirs = np.vstack([np.eye(6)[:3], -np.eye(6)[:3]])
    bench_grasp("Allegro right hand (spatial, 4 fingertips, weight)", allegro, dirs, repeat)
    print()
    bench_linear(paper, 100_000)
    bench_linear(allegro, 100_000)


if __name__ == "__main__":
    main()
