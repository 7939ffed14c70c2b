"""Issue 15, mesh objects: what the mesh code costs when unused, and what a mesh costs.

Prints CPU times (``time.process_time``, medians over ``--repeat`` runs):

1. the Allegro fingertip case of ``bench_solvers.py`` (4 rolling fingertips on a 35 mm
   sphere, exact model) per direction, with the analytic sphere: run it on this tree and
   on a tree without mesh objects (``PYTHONPATH=/path/to/other python
   benchmarks/bench_mesh.py``) to see what the mesh code path costs when unused;
2. the same grasp with the sphere given as icosphere meshes (levels 3 to 6), per
   direction: the cost of a mesh object (and its α_max against the sphere's);
3. one closest-point query and one rolling-contact evaluation (``sphere_contact``) on the
   sphere and on the meshes [µs].

Run from the repository root::

    python benchmarks/bench_mesh.py            # 6 directions x 3 repeats
    python benchmarks/bench_mesh.py --quick    # 2 directions x 1
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import time

import numpy as np
from bench_solvers import ALLEGRO_4_CENTRE, allegro_grasp

from pingrasp import Grasp, Pose, analyse
from pingrasp.model.contact_kinematics import sphere_contact
from pingrasp.stability import default_directions

try:
    import trimesh

    from pingrasp.model.mesh_object import Mesh
except ImportError:  # a tree without mesh objects (the baseline), or no trimesh
    Mesh = None  # type: ignore[assignment,misc]


def on_mesh(grasp: Grasp, mesh: Mesh) -> Grasp:
    """The same grasp on a mesh: each contact at the mesh point nearest to the sphere's."""
    hand = grasp.hand
    mid = hand.from_tangent(0.5 * (hand.lower_limits + hand.upper_limits))
    params = {c.finger: mesh.surface_params(c.point) for c in grasp.contacts}
    pose = Pose(np.array(ALLEGRO_4_CENTRE), np.eye(3))
    return Grasp.from_contact_points(
        hand, mesh, pose, params, q_start=mid, gains=3.0, mu=0.8, squeeze=3.0, mass=0.1,
        gravity=[0.0, 0.0, -9.81],
    )  # fmt: skip


def per_direction(grasp: object, directions: np.ndarray, repeat: int) -> tuple[float, list]:
    """Median CPU seconds per direction of the equilibrium solver, and its results."""
    times, results = [], []
    for _ in range(repeat):
        t0 = time.process_time()
        results = analyse(grasp, directions, method="equilibrium")
        times.append((time.process_time() - t0) / len(directions))
    return statistics.median(times), results


def query_us(fn: object, points: np.ndarray) -> float:
    """Median CPU µs per call of ``fn(point)`` over the points (3 passes)."""
    passes = []
    for _ in range(3):
        t0 = time.process_time()
        for p in points:
            fn(p)
        passes.append((time.process_time() - t0) / len(points) * 1e6)
    return statistics.median(passes)


def main() -> None:
    """Print the three tables."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true")
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--levels", type=int, nargs="*", default=[3, 4, 5, 6])
    args = parser.parse_args()
    repeat = 1 if args.quick else args.repeat
    print(f"python {platform.python_version()}, load {os.getloadavg()[0]:.1f} (1-min average)")
    grasp = allegro_grasp()
    directions = default_directions(grasp)[: 2 if args.quick else 6]
    ref_t, ref = per_direction(grasp, directions, repeat)
    ref_alpha = np.array([r.alpha_max for r in ref])
    print(f"Allegro fingertips, analytic sphere: {1e3 * ref_t:.1f} ms CPU per direction")
    rng = np.random.default_rng(0)
    u = rng.normal(size=(300, 3))
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    centres = u * (0.035 + 0.012)
    print(
        f"  sphere: closest_point {query_us(grasp.shape.closest_point, centres):.1f} µs, "
        f"sphere_contact {query_us(lambda y: sphere_contact(grasp.shape, y), centres):.1f} µs"
    )
    if Mesh is None:
        print("(no mesh objects in this tree)")
        return
    for level in args.levels:
        t0 = time.process_time()
        mesh = Mesh.from_trimesh(trimesh.creation.icosphere(subdivisions=level, radius=0.035))
        build = time.process_time() - t0
        meshed = on_mesh(grasp, mesh)
        t, res = per_direction(meshed, directions, repeat)
        alpha = np.array([r.alpha_max for r in res])
        diff = float(np.max(np.abs(alpha - ref_alpha) / ref_alpha))
        print(
            f"  icosphere level {level} ({len(mesh.faces)} faces, built in {build:.2f} s): "
            f"{1e3 * t:.1f} ms CPU per direction ({t / ref_t:.2f}x the sphere), "
            f"max |Δα|/α {100 * diff:.2f} %, modes {sorted({r.mode for r in res})}; "
            f"closest_point {query_us(mesh.closest_point, centres):.1f} µs, "
            f"sphere_contact {query_us(lambda y, m=mesh: sphere_contact(m, y), centres):.1f} µs"
        )


if __name__ == "__main__":
    main()
