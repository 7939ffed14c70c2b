"""α_max per direction of the Allegro power grasp of a cylinder (issue 15).

The shipped example ``examples/allegro_power_cylinder.toml`` (palm, proximal and middle
links and fingertips of three fingers: 10 contacts) is checked at rest and analysed along
±x, ±y, ±z forces by the equilibrium solver (the exact model) and the linear model, and
optionally the incremental one (about a minute). Prints a Markdown table with α_max, the
mode, the limiting contact and the CPU time per direction (``time.process_time``, the
machine is shared), and the load average. Run from the repository root:

    python benchmarks/bench_power_grasp.py                 # equilibrium + linear
    python benchmarks/bench_power_grasp.py --incremental   # also Algorithm 1
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

from pingrasp import load_grasp
from pingrasp.stability import make_solver
from pingrasp.stability.checks import check_at_rest
from pingrasp.stability.solver import default_directions

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "allegro_power_cylinder.toml"
NAMES = ["+x", "-x", "+y", "-y", "+z", "-z"]


def main(argv: list[str] | None = None) -> int:
    """Print the table; returns 0."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--incremental", action="store_true", help="also run Algorithm 1")
    args = parser.parse_args(argv)
    grasp = load_grasp(EXAMPLE)
    check = check_at_rest(grasp)
    print(
        f"{grasp.name}: {grasp.n_contacts} contacts ({', '.join(grasp.fingers)}); at rest "
        f"{'stable' if check.stable_at_rest else 'UNSTABLE'} (margin "
        f"{check.stability_margin:.3g}), base load {check.base_load:.3g} N "
        f"{'held' if check.base_load_held else 'NOT held'}"
    )
    methods = ["equilibrium", "linear"] + (["incremental"] if args.incremental else [])
    rows = {}
    for method in methods:
        solver = make_solver(grasp, method)
        out = []
        for d in default_directions(grasp):
            t0 = time.process_time()
            r = solver.solve(d)
            out.append((r.alpha_max, r.mode, r.limiting_contact, time.process_time() - t0))
        rows[method] = out
    head = " | ".join(f"{m} α_max [N] (mode, contact) | CPU s" for m in methods)
    print(f"\n| direction | {head} |")
    print("|---|" + "---|---|" * len(methods))
    for i, name in enumerate(NAMES):
        cells = []
        for method in methods:
            a, mode, contact, cpu = rows[method][i]
            cells.append(f"{a:.4f} ({mode}, {contact}) | {cpu:.2f}")
        print(f"| {name} | " + " | ".join(cells) + " |")
    print(f"\nload average: {' '.join(f'{x:.1f}' for x in os.getloadavg())}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
