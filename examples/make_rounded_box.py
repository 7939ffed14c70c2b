"""Write ``rounded_box.stl``, the mesh object of ``examples/allegro_mesh.toml``.

A rounded box of outer half sizes (32, 36, 30) mm with edges and corners rounded to a
radius of 10 mm: the Minkowski sum of a box of half sizes (22, 26, 20) mm and a level-3
icosphere of radius 10 mm (the convex hull of the icosphere's 642 vertices copied to the
box's 8 corners). Its six sides are exactly flat (coplanar triangles), its edges are
faceted cylinders and its corners faceted spheres: 1484 triangles, watertight, convex,
74 KB of binary STL.
Needs trimesh (``pip install 'pingrasp[mesh]'``).

Run::

    python examples/make_rounded_box.py [OUT.stl]     # default: next to this script
"""

from __future__ import annotations

import itertools
import sys
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import trimesh

INNER_HALF_SIZES = np.array([0.022, 0.026, 0.020])  # [m]
FILLET = 0.010  # [m], the rounding radius
SUBDIVISIONS = 3


def rounded_box() -> trimesh.Trimesh:
    """The rounded box as a closed convex triangle mesh [m], centred on the origin."""
    ball = trimesh.creation.icosphere(subdivisions=SUBDIVISIONS, radius=FILLET).vertices
    corners = [np.array(s) for s in itertools.product((-1.0, 1.0), repeat=3)]
    points = np.vstack([ball + INNER_HALF_SIZES * c for c in corners])
    return trimesh.convex.convex_hull(points)


def main(argv: Sequence[str] | None = None) -> int:
    """Write the STL file and print its size and triangle count."""
    args = list(sys.argv[1:] if argv is None else argv)
    out = Path(args[0]) if args else Path(__file__).with_name("rounded_box.stl")
    mesh = rounded_box()
    mesh.export(out, file_type="stl")
    print(f"wrote {out}: {len(mesh.faces)} triangles, watertight={mesh.is_watertight}, "
          f"{out.stat().st_size} bytes")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
