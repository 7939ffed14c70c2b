"""Speed of the classical grasp metrics (pingrasp.quality) on the paper's and Allegro grasps.

Prints the median wall time of each metric group: Ferrari–Canny ε (L1, with its hull
volume), ε (L∞), force closure (exact cones, cutting-plane LP), PCR, the SynGrasp-style
singular values, and a whole ``evaluate(grasp, CLASSICAL)``. The Allegro grasp is the
4-fingertip one authored by ``pingrasp.model.authoring.author_grasp`` (a 35 mm sphere, kp = 3,
3 N squeeze, 50 g). Run from the repository root:

    python benchmarks/bench_quality.py            # full (about a minute)
    python benchmarks/bench_quality.py --quick    # a few repetitions

Target (issue 16): ε for the Allegro 4-contact grasp with 8-edge cones <= 20 ms.
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import time
from collections.abc import Callable

import numpy as np

from pingrasp import Grasp, Hand, Pose, Sphere
from pingrasp import quality as Q
from pingrasp.model.authoring import author_grasp
from pingrasp.paper.casestudy import paper_grasp

FOUR = ("link_15.0_tip", "link_3.0_tip", "link_7.0_tip", "link_11.0_tip")


def allegro4() -> Grasp:
    """Allegro right hand, thumb + 3 fingertips closed on a 35 mm sphere."""
    hand = Hand.load("allegro_right_hand")
    return author_grasp(
        hand,
        Sphere(0.035),
        Pose(np.array([0.08, 0.02, 0.06]), np.eye(3)),
        list(FOUR),
        squeeze=3.0,
        gains=3.0,
        mu=1.0,
        mass=0.05,
        gravity=[0.0, 0.0, -9.81],
        name="allegro-4",
    )


def median_ms(fn: Callable[[], object], repeat: int) -> float:
    fn()  # warm up (imports, caches)
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return 1e3 * statistics.median(times)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true")
    args = parser.parse_args()
    rep = 5 if args.quick else 30
    print(f"python {platform.python_version()}, load {os.getloadavg()}")
    grasps = {"paper (planar)": paper_grasp(), "allegro-4 (spatial)": allegro4()}
    for name, g in grasps.items():
        print(f"\n{name}: {g.n_contacts} contacts, space {g.space.dof_names}")
        cases: dict[str, Callable[[], object]] = {
            "epsilon_l1 (8 edges) + volume": lambda g=g: Q.ferrari_canny(g, "l1", edges=8),
            "epsilon_l1 (4 edges)": lambda g=g: Q.ferrari_canny(g, "l1", edges=4),
            "epsilon_l1 (16 edges)": lambda g=g: Q.ferrari_canny(g, "l1", edges=16),
            "force closure (exact cones)": lambda g=g: Q.force_closure(g),
            "pcr": lambda g=g: Q.pcr(g),
            "sigma/isotropy/manip/singularity": lambda g=g: Q.evaluate(
                g, ["sigma_min_G", "isotropy_G", "manipulability", "hand_singularity_distance"]
            ),
        }
        for label, fn in cases.items():
            print(f"  {label:<36} {median_ms(fn, rep):9.2f} ms")
        linf_rep = rep if g.space.is_planar else 1
        for edges in (4, 8) if not g.space.is_planar else (8,):
            ms = median_ms(lambda g=g, e=edges: Q.ferrari_canny(g, "linf", edges=e), linf_rep)
            print(f"  {'epsilon_linf (' + str(edges) + ' edges)':<36} {ms:9.2f} ms")
        ws = Q.ferrari_canny(g, "l1", edges=8)
        fc = Q.force_closure(g)
        print(
            f"  values: epsilon_l1 = {ws.epsilon:.6g}, volume_l1 = {ws.volume:.6g}, "
            f"force-closure margin = {fc.margin:.6g} ({fc.iterations} LPs)"
        )
    print(f"\nload at the end {os.getloadavg()}")


if __name__ == "__main__":
    main()
