"""What one point of a Fig. 4 sweep costs, and a fingerprint to compare two checkouts.

Run from the repository root (another checkout: ``PYTHONPATH=/path/to/it python ...``):

    python benchmarks/bench_sweep_point.py                 # per-point costs (timeit minima)
    python benchmarks/bench_sweep_point.py --grid 100      # + the grid's settling evaluations
    python benchmarks/bench_sweep_point.py --accuracy 40   # + fold states against tight solves
    python benchmarks/bench_sweep_point.py --fingerprint   # + a hash of 212 solver results

- costs: building the exact model of a grasp that differs from the last only in its gains
  (a point of a Fig. 4 column), ``direction_6d``, one model evaluation and its kinematics;
- ``--grid N``: the N x N Fig. 4 grid with the weight (bench_fig4.py's), serially: how many
  settling paths fold and their model evaluations in all, and the CPU time;
- ``--accuracy K``: K seeded random folding grasps of that grid (N = 100 unless given): the
  error of the settled fold's object position and base-load fraction against a
  ``tol = 1e-12, newton_tol = 1e-10`` solve (median and max);
- ``--fingerprint``: ``analyse`` (equilibrium and Algorithm 1) of the paper's hand (kp 1.2,
  2, 4, 5, 8, with and without weight), bench_solvers.py's Allegro grasp and every shipped
  example grasp; prints the
  number of results and the SHA-1 of their repr (alpha_max, mode, energy, position,
  displacement, evaluations, base-load fraction): equal hashes = the same numbers bit for
  bit (benchmarks/README.md, "Issue 12 — session 6").
"""

from __future__ import annotations

import argparse
import hashlib
import itertools
import sys
import time
import timeit
from collections.abc import Iterator
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

import bench_fig4
from bench_solvers import allegro_grasp

from pingrasp import IKError, analyse, load_grasp
from pingrasp.design.parameters import Parameterisation
from pingrasp.paper import casestudy as cs
from pingrasp.stability.equilibrium import EquilibriumOptions, EquilibriumSolver
from pingrasp.stability.model import EquilibriumModel
from pingrasp.stability.rolling import make_model
from pingrasp.stability.solver import default_directions, direction_6d

EXAMPLES = (
    "allegro_sphere",
    "allegro_mesh",
    "mjcf_planar",
    "paper_planar",
    "g1_right_hand_sphere",
    "allegro_power_cylinder",
)


def _build() -> Parameterisation:
    return Parameterisation(cs.paper_grasp(kp=5.0, weight=True), bench_fig4.NAMES)


def costs() -> None:
    """Per-point costs [µs], minima of repeated timings."""
    build = _build()
    gains = np.linspace(0.02, 2.0, 100)

    def grasps() -> list:
        return [build({"gain": kp, "contact.finger1_tip.angle": 0.2}) for kp in gains]

    grasps()  # (the IK of the angle, once)
    per_model = []
    for _ in range(7):
        gs = grasps()  # new grasps each time: nothing cached on them yet
        per_model.append(timeit.timeit(lambda gs=gs: [make_model(g) for g in gs], number=1) / 100)
    grasp = grasps()[50]
    d = cs.TASK_DIRECTIONS[1]
    unit = min(timeit.repeat(lambda: direction_6d(grasp, d), number=5000, repeat=5)) / 5000
    model = EquilibriumModel(grasp)
    state, w = model.initial_state(), np.zeros(6)
    ev = min(timeit.repeat(lambda: model.evaluate(state, w), number=3000, repeat=5)) / 3000
    kin = min(timeit.repeat(lambda: model.kinematics(state.q), number=3000, repeat=5)) / 3000
    print(f"exact model of a grasp of other gains: {1e6 * min(per_model):.0f} us")
    print(f"direction_6d: {1e6 * unit:.1f} us")
    print(
        f"model evaluation: {1e6 * ev:.1f} us (kinematics {1e6 * kin:.1f} us, "
        f"assembly {1e6 * (ev - kin):.1f} us)"
    )


def _folding_settlings(n: int) -> Iterator[tuple[float, float, int]]:
    """(kp, angle, model evaluations) of the n x n grid's reachable points whose settling folds."""
    build = _build()
    for kp in np.linspace(0.02, 2.0, n):
        for angle in np.linspace(-0.6, 1.0, n):
            try:
                grasp = build({"gain": kp, "contact.finger1_tip.angle": angle})
            except IKError:
                continue
            prep = EquilibriumSolver(grasp, EquilibriumOptions()).prepare()
            if prep.failure is not None and prep.failure[0] == "base_load_not_held":
                yield float(kp), float(angle), prep.failure[1].evaluations


def _folding(n: int) -> list[tuple[float, float]]:
    """(kp, angle) of the n x n grid's points whose settling folds (reachable ones)."""
    return [(kp, angle) for kp, angle, _ in _folding_settlings(n)]


def grid(n: int) -> None:
    """The settling evaluations of the n x n grid (serial)."""
    cpu = time.process_time()
    counts = [evals for _, _, evals in _folding_settlings(n)]
    paths, evaluations = len(counts), sum(counts)
    cpu = time.process_time() - cpu
    print(
        f"Fig. 4 {n} x {n} with the weight: {paths} settling paths fold, {evaluations} model "
        f"evaluations ({evaluations / max(paths, 1):.1f} each); {cpu:.1f} s CPU (serial)"
    )


def accuracy(k: int, n: int) -> None:
    """Fold states of k random folding grasps against tight solves."""
    build = _build()
    folding = _folding(n)
    pick = np.random.default_rng(0).choice(len(folding), min(k, len(folding)), replace=False)
    errors = []
    for i in pick:
        kp, angle = folding[int(i)]
        grasp = build({"gain": kp, "contact.finger1_tip.angle": angle})
        ends = []
        for opts in (EquilibriumOptions(), EquilibriumOptions(tol=1e-12, newton_tol=1e-10)):
            prep = EquilibriumSolver(grasp, opts).prepare()
            assert prep.failure is not None
            ends.append(prep.failure[2])
        dx = float(np.max(np.abs(ends[0].state.position - ends[1].state.position)))
        da = abs(ends[0].alpha - ends[1].alpha) / ends[1].alpha
        errors.append((dx, da))
    e = np.array(errors)
    print(
        f"{len(e)} folding grasps of the {n} x {n} grid: fold position error median "
        f"{np.median(e[:, 0]):.2e} m, max {e[:, 0].max():.2e} m; base-load fraction max "
        f"relative error {e[:, 1].max():.2e}"
    )


def fingerprint() -> None:
    """A hash of many solver results (equal between two checkouts: the same bits)."""
    cases = [
        ("paperW", cs.paper_grasp(weight=True), cs.TASK_DIRECTIONS),
        ("paper", cs.paper_grasp(weight=False), cs.TASK_DIRECTIONS),
    ]
    for kp in (1.2, 2.0, 4.0, 8.0):
        cases.append((f"paper_kp{kp}", cs.paper_grasp(kp=kp, weight=True), cs.TASK_DIRECTIONS))
        cases.append((f"paper_kp{kp}_noW", cs.paper_grasp(kp=kp, weight=False), cs.TASK_DIRECTIONS))
    cases.append(("allegro", allegro_grasp(), np.vstack([np.eye(6)[:3], -np.eye(6)[:3]])))
    cases += [(name, load_grasp(name), None) for name in EXAMPLES]
    lines = []
    for (name, grasp, dirs), method in itertools.product(cases, ("equilibrium", "incremental")):
        if dirs is None:
            dirs = default_directions(grasp)
        for r in analyse(grasp, dirs, method):
            lines.append(
                f"{name}:{method} {r.mode} {r.alpha_max!r} {r.energy!r} "
                f"{[repr(float(x)) for x in r.position]} "
                f"{[repr(float(x)) for x in r.displacement]} "
                f"{r.diagnostics.get('evaluations')} "
                f"{r.diagnostics.get('base_load_fraction_held')!r}"
            )
    digest = hashlib.sha1("\n".join(lines).encode()).hexdigest()
    print(f"fingerprint of {len(lines)} results: {digest}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--grid", type=int, metavar="N", help="settling evaluations, N x N")
    parser.add_argument("--accuracy", type=int, metavar="K", help="K fold states vs tight")
    parser.add_argument("--n", type=int, default=100, help="grid of --accuracy (default 100)")
    parser.add_argument("--fingerprint", action="store_true", help="hash of 212 results")
    args = parser.parse_args()
    costs()
    if args.grid:
        grid(args.grid)
    if args.accuracy:
        accuracy(args.accuracy, args.n)
    if args.fingerprint:
        fingerprint()


if __name__ == "__main__":
    main()
