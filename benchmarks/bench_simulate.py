"""pingrasp's exact limits checked in MuJoCo: accuracy, wall time and simulated time.

Runs (one simulation process, the cases of tests/test_simulate.py):

1. the paper's grasp at kp = 5 without its weight, the six task directions (Eq. 22):
   the engine's limit extrapolated to a point tip, zero ramp rate and stiff contact;
2. with the 1 kg weight along (-1, -1)/sqrt2 and (1, 1)/sqrt2, extrapolated;
3. with the weight along (1, 0), where pingrasp predicts a fold: holds at 0.98 and 1.02
   times its fold load;
4. the Allegro fingertip grasp (examples/allegro_sphere.toml), +-x, +-y, +-z, one run each
   (0.1 mm contact spheres, ramp at 1 % of alpha_max per second);
5. the MJCF test hand (examples/mjcf_planar.toml), extrapolated.

    python benchmarks/bench_simulate.py            # everything (~10 min on a shared 2-core)
    python benchmarks/bench_simulate.py --quick    # one run per direction, no extrapolation
    python benchmarks/bench_simulate.py --only MJCF    # the cases whose label has "MJCF"
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import time
from pathlib import Path

import numpy as np

from pingrasp import analyse, load_grasp
from pingrasp.paper.casestudy import TASK_DIRECTIONS
from pingrasp.sim import (
    FOLD_TIP_RADIUS,
    RampProtocol,
    SimSettings,
    build_model,
    extrapolate,
    fold_bracket,
    simulate,
)

ROOT = Path(__file__).resolve().parent.parent


def _row(label: str, d, exact, engine: float, mode: str, wall: float, sim: float) -> str:
    err = 100 * (engine / exact.alpha_max - 1)
    return (
        f"| {label} | ({', '.join(f'{c:+.3f}' for c in d)}) | {exact.alpha_max:.4f} "
        f"{exact.mode} | {engine:.4f} {mode} | {err:+.2f} % | {sim:.0f} s | {wall:.1f} s |"
    )


def _case(label, grasp, dirs, single, rows, record):
    exacts = analyse(grasp, dirs)
    for d, ex in zip(dirs, exacts, strict=True):
        if single:
            protocol = RampProtocol(rate=0.01 * max(ex.alpha_max, 0.1))
            res = simulate(build_model(grasp, SimSettings()), d, protocol, ex)
            rows.append(_row(label, d, ex, res.alpha, res.mode, res.wall_time, res.simulated_time))
            record.append({"case": label, "single": res.to_dict()})
        else:
            fit = extrapolate(grasp, d, reference=ex)
            rows.append(_row(label, d, ex, fit.alpha, fit.mode, fit.wall_time, fit.simulated_time))
            record.append({"case": label, "extrapolation": fit.to_dict()})
        print(rows[-1], flush=True)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--quick", action="store_true")
    parser.add_argument("--json", type=Path, help="write every result to this file")
    parser.add_argument(
        "--only", help="run only the cases whose label contains one of these (separated by ;)"
    )
    args = parser.parse_args()
    print(f"# {platform.platform()}, load {os.getloadavg()}")
    print(
        "| case | direction | pingrasp α_max [N], mode | engine α [N], mode | error | "
        "simulated | wall |"
    )
    print("|---|---|---|---|---|---|---|")
    rows: list[str] = []
    record: list[dict] = []
    t0 = time.perf_counter()
    paper = load_grasp(ROOT / "examples" / "paper_planar.toml")
    allegro = load_grasp(ROOT / "examples" / "allegro_sphere.toml")
    mjcf = load_grasp(ROOT / "examples" / "mjcf_planar.toml")
    six = [np.eye(6)[i] * s for i in range(3) for s in (1, -1)]
    cases = [  # (label, grasp, directions, single run instead of the extrapolation)
        ("paper, no weight", paper.replace(base_load=np.zeros(6)), list(TASK_DIRECTIONS), False),
        ("paper, weight", paper, [TASK_DIRECTIONS[0], TASK_DIRECTIONS[1]], False),
        ("Allegro sphere, one run", allegro, six, True),
        ("MJCF hand", mjcf, [[-1.0, 0.0, 0.0], [0.0, 1.0, 0.0]], False),
    ]
    for label, grasp, dirs, single in cases:
        if args.only and not any(part in label for part in args.only.split(";")):
            continue
        _case(label, grasp, dirs, single or args.quick, rows, record)
    if not args.only or "fold" in args.only.split(";"):
        d = np.array([1.0, 0.0, 0.0])
        ex = analyse(paper, [d])[0]
        sim = build_model(paper, SimSettings(tip_radius=FOLD_TIP_RADIUS))
        br = fold_bracket(sim, d, ex)
        for part in (br.below, br.above):
            line = (
                f"| paper, weight, fold hold | (+1.000, +0.000, +0.000) | {ex.alpha_max:.4f} "
                f"{ex.mode} | hold {part.diagnostics['hold_alpha']:.4f}: {part.mode} | - | "
                f"{part.simulated_time:.0f} s | {part.wall_time:.1f} s |"
            )
            rows.append(line)
            print(line, flush=True)
        record.append({"case": "fold bracket", "bracket": br.to_dict()})
    print(f"total wall time {time.perf_counter() - t0:.0f} s; load {os.getloadavg()}")
    if args.json:
        args.json.write_text(json.dumps(record) + "\n", encoding="utf-8")


if __name__ == "__main__":
    main()
