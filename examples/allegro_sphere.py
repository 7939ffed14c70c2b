"""Allegro right hand: close thumb, index and middle on a 35 mm sphere, then analyse it.

The same grasp as ``examples/allegro_sphere.toml`` (``pingrasp analyse allegro_sphere``),
built here through the API: load the hand, close three fingertips on the object by IK
(smallest joint motion from the open hand), squeeze it with 3 N inside the friction cones,
and print the largest disturbance force along ±x, ±y, ±z (hand base frame, weight along
−z) for the three stability methods.

Run::

    python examples/allegro_sphere.py            # all six directions
    python examples/allegro_sphere.py --quick    # two directions, coarse incremental steps
                                                 # (also PINGRASP_QUICK=1)
"""

from __future__ import annotations

import os
import sys
from collections.abc import Sequence

import numpy as np

from pingrasp import Grasp, Hand, Pose, Sphere, analyse
from pingrasp.model.authoring import author_grasp
from pingrasp.stability import default_directions

THUMB, INDEX, MIDDLE = "link_15.0_tip", "link_3.0_tip", "link_7.0_tip"
#: Sphere centre in the hand base frame [m]: in front of the palm (+x), between the
#: thumb (+y side) and the index and middle fingers (which point +z when open).
CENTRE = (0.08, 0.04, 0.05)
RADIUS = 0.035  # [m]
SQUEEZE = 3.0  # [N], mean normal internal force
MASS = 0.05  # [kg]: 0.49 N along -z
# Gains: docs/model.md notes that an Allegro thumb-index-middle grasp of a 35 mm sphere squeezed
# with 3 N is unstable at rest below kp ≈ 1.5 N·m/rad: the squeeze itself softens the grasp
# (the preload's geometric stiffness is negative) and weak servos cannot hold it. This grasp
# is unstable at rest for kp <= 1.5 and stable from kp = 2 (where one direction still folds
# before slipping); kp = 3 N·m/rad holds the weight with margin and every direction ends by
# slip, so the table compares the methods on the friction limit.
KP = 3.0  # [N·m/rad], every joint


def build() -> Grasp:
    """The grasp: fingertips closed on the sphere, squeezed, weight along -z."""
    hand = Hand.load("allegro_right_hand")
    return author_grasp(
        hand,
        Sphere(RADIUS),
        Pose(np.array(CENTRE), np.eye(3)),
        [THUMB, INDEX, MIDDLE],
        squeeze=SQUEEZE,
        gains=KP,
        mu=1.0,
        mass=MASS,
        gravity=[0.0, 0.0, -9.81],
        name="allegro_sphere",
    )


def main(argv: Sequence[str] | None = None) -> int:
    """Print the stability table; ``--quick`` for a fast run."""
    args = list(sys.argv[1:] if argv is None else argv)
    quick = "--quick" in args or os.environ.get("PINGRASP_QUICK", "") not in ("", "0")
    grasp = build()
    directions = default_directions(grasp)[:2] if quick else default_directions(grasp)
    options = {"incremental": {"step": 0.05 if quick else 0.01}}
    table = {
        method: analyse(grasp, directions, method=method, **options.get(method, {}))
        for method in ("equilibrium", "incremental", "linear")
    }
    print(f"{grasp.name}: {', '.join(grasp.fingers)} on a {1000 * RADIUS:.0f} mm sphere")
    print(f"{'force':>6}" + "".join(f"{m:>24}" for m in table))
    for i, d in enumerate(directions):
        axis = int(np.argmax(np.abs(d)))
        label = ("+" if d[axis] > 0 else "-") + "xyz"[axis]
        cells = [f"{r[i].alpha_max:8.3f} N {r[i].mode:>12}" for r in table.values()]
        print(f"{label:>6}" + "".join(f"{c:>24}" for c in cells))
    return 0


if __name__ == "__main__":
    sys.exit(main())
