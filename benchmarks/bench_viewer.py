"""Viewer pages at scale: page size and time to render in headless Chromium.

Usage::

    python benchmarks/bench_viewer.py GRASP.toml [--max-faces N ...] [--repeat 3]

For the grasp file's hand and its default directions (six), writes the static page with
one direction and with all of them (each ``--max-faces`` value, ``none`` = no
simplification), and opens each in Debian's Chromium (headless, software GL: the flags of
``tests/test_browser.py``), timing from ``page.goto`` until every hand mesh is a
``THREE.Mesh`` in the page and the first screenshot is taken (the picture is complete;
the animation then plays the directions one after the other). Prints one line per page:
size [MB], build time [s], render time [s] (median of ``--repeat``), machine load.

A heavy public hand for this (not in the repository): the LEAP hand's URDF from a public
collection of hand descriptions, with a grasp written by ``pingrasp grasp`` (see
``benchmarks/README.md`` for the exact commands).
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import tempfile
import time
import warnings
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

_JS_HAND_LOADED = """() => {
    const root = viewer.scene_tree.children["pingrasp"];
    const hand = root && root.children["hand"];
    if (!hand) return -1;
    let n = 0;
    const walk = (node) => {
        for (const name in node.children) {
            const child = node.children[name];
            if (child.object && child.object.type === "Mesh") n += 1;
            walk(child);
        }
    };
    walk(hand);
    return n;
}"""


def render_seconds(html: Path, n_meshes: int) -> float:
    """Seconds from opening ``html`` until ``n_meshes`` hand meshes and a screenshot."""
    import test_browser as tb
    from playwright.sync_api import sync_playwright

    with tempfile.TemporaryDirectory() as tmp, sync_playwright() as p:
        ctx = tb.launch(p, Path(tmp) / "profile")
        try:
            page = ctx.new_page()
            t0 = time.monotonic()
            page.goto(html.resolve().as_uri(), timeout=600_000)
            page.wait_for_function("typeof viewer !== 'undefined'", timeout=600_000)
            page.wait_for_function(
                f"({_JS_HAND_LOADED})() >= {n_meshes}", timeout=600_000, polling=100
            )
            page.screenshot()
            return time.monotonic() - t0
        finally:
            ctx.close()


def main() -> None:
    import pingrasp
    from pingrasp.io.grasp_reader import load_grasp_file
    from pingrasp.stability import default_directions
    from pingrasp.viz import meshcat as mv

    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("grasp")
    ap.add_argument("--max-faces", nargs="*", default=["none"])
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        g = load_grasp_file(args.grasp).grasp
    results = pingrasp.analyse(g, default_directions(g))
    with tempfile.TemporaryDirectory() as tmp:
        for mf in args.max_faces:
            max_faces = None if mf == "none" else int(mf)
            for n in (1, len(results)):
                t0 = time.monotonic()
                view = mv.scene(g, results[:n], max_faces=max_faces)
                out = Path(tmp) / f"page_{n}_{mf}.html"
                view.save_html(out)
                build = time.monotonic() - t0
                meshes = len(view.hand_faces)
                faces = sum(f for _, f, _ in view.hand_faces)
                times = [render_seconds(out, meshes) for _ in range(args.repeat)]
                print(
                    f"{g.hand.name}: {n} direction(s), max_faces {mf}: "
                    f"{out.stat().st_size / 1e6:.1f} MB, {faces} triangles, build {build:.1f} s, "
                    f"render median {statistics.median(times):.1f} s "
                    f"({', '.join(f'{t:.1f}' for t in times)}), load {os.getloadavg()[0]:.1f}",
                    flush=True,
                )


if __name__ == "__main__":
    main()
