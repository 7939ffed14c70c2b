"""The viewer's static HTML rendered by a real browser (Chromium, headless, software GL).

Opens the self-contained page of the paper's grasp and of an Allegro grasp from file://,
waits until every scene path has its object and the animation has run to the limit, and
checks the WebGL canvas itself: a screenshot with real content, the force arrows' orange,
and the hand (its pixels change when the hand is hidden, and they have the hand's colour).

Installs nothing: it uses Debian's Chromium (``apt-get install chromium``; another binary:
``PINGRASP_CHROMIUM=/path``) through the Playwright Python package (``pip install
playwright``; never ``playwright install``) and skips, saying why, without them.

``python tests/test_browser.py [OUT.png]`` writes the screenshot of the paper's grasp
(default ``docs/img/viewer_paper.png``) with the same code.
"""

from __future__ import annotations

import os
import sys
import time
from pathlib import Path

import numpy as np
import pytest

#: Starts Chromium and renders two scenes (10 s and more).
pytestmark = pytest.mark.slow

CHROMIUM = os.environ.get("PINGRASP_CHROMIUM", "/usr/bin/chromium")
CHROMIUM_ARGS = [
    "--headless",
    "--no-sandbox",
    "--use-angle=swiftshader",
    "--enable-unsafe-swiftshader",
    "--disable-gpu",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
]
VIEWPORT = {"width": 900, "height": 650}
TIMEOUT_S = 60.0  # bound on every wait in the page (software GL renders in ~5 s here)
DOCS_IMAGE = Path(__file__).resolve().parents[1] / "docs" / "img" / "viewer_paper.png"

# JavaScript: the scene node at a path, without creating it (SceneNode.find creates).
_JS_NODE = """
(path) => {
    let node = viewer.scene_tree;
    for (const name of path) {
        node = node.children[name];
        if (node === undefined) return null;
    }
    return node;
}
"""
_JS_MISSING = f"""
(paths) => {{
    const find = {_JS_NODE};
    return paths.filter((p) => {{
        const node = find(p.split("/").filter((s) => s.length > 0).concat(["<object>"]));
        return node === null || node.object.type === "Group";
    }});
}}
"""
_JS_SET_VISIBLE = f"""
([paths, visible]) => {{
    const find = {_JS_NODE};
    for (const p of paths) {{
        find(p.split("/").filter((s) => s.length > 0)).object.visible = visible;
    }}
    viewer.set_dirty();
}}
"""
_JS_VERTEX_COUNTS = f"""
(paths) => {{
    const find = {_JS_NODE};
    return paths.map((p) => {{
        const obj = find(p.split("/").filter((s) => s.length > 0).concat(["<object>"])).object;
        return obj.geometry.attributes.position.count;
    }});
}}
"""


# ======================================================================================
# Rendering (shared by the tests and the docs image)
# ======================================================================================


def paper_scene():
    """The paper's grasp and its six task directions (Eq. 22), equilibrium method."""
    import pingrasp
    from pingrasp.paper.casestudy import TASK_DIRECTIONS, paper_grasp

    g = paper_grasp()
    return g, pingrasp.analyse(g, TASK_DIRECTIONS)


def allegro_scene():
    """A three-finger Allegro grasp of a 35 mm sphere, default directions."""
    from canonical import allegro  # tests/ is on sys.path (pytest, or run as a script)

    import pingrasp

    g = allegro()
    return g, pingrasp.analyse(g)


def launch(playwright, profile_dir):
    """Chromium in a fresh profile, headless, software WebGL."""
    return playwright.chromium.launch_persistent_context(
        str(profile_dir),
        executable_path=CHROMIUM,
        headless=True,
        args=CHROMIUM_ARGS,
        viewport=VIEWPORT,
    )


def screenshot(page):
    """The page as an RGB array, shape (h, w, 3), uint8."""
    import io

    from PIL import Image

    return np.asarray(Image.open(io.BytesIO(page.screenshot())).convert("RGB"))


def open_scene(context, html_path, paths):
    """Open a static page and wait (bounded) until the scene is complete and still.

    Waits for every path in ``paths`` to hold its object, for the animation (the tour of
    the directions) to end, showing the last direction at alpha_max, and for two
    identical screenshots in a row.

    Returns:
        (page, final screenshot, errors logged by the page).
    """
    page = context.new_page()
    errors = []
    page.on("pageerror", lambda e: errors.append(str(e)))
    page.goto(Path(html_path).resolve().as_uri())
    page.wait_for_function("typeof viewer !== 'undefined'", timeout=TIMEOUT_S * 1e3)
    deadline = time.monotonic() + TIMEOUT_S
    missing = paths
    while time.monotonic() < deadline:
        missing = page.evaluate(_JS_MISSING, paths)
        if not missing:
            break
        time.sleep(0.2)
    assert not missing, f"scene paths never loaded in the browser: {missing[:5]}"
    page.wait_for_function(  # the tour: 3 s per direction, in real time
        "viewer.animator.duration === 0 || !viewer.animator.playing",
        timeout=TIMEOUT_S * 1e3,
    )
    deadline = time.monotonic() + TIMEOUT_S
    last = screenshot(page)
    while time.monotonic() < deadline:
        time.sleep(0.3)
        now = screenshot(page)
        if np.array_equal(now, last) and now.std() > 0:
            break
        last = now
    else:
        raise AssertionError(f"the canvas did not settle within {TIMEOUT_S} s")
    return page, last, errors


def render_html(context, grasp, results, html_path, png_path, **options):
    """Write the scene's static HTML, render it, save the screenshot; returns the page.

    ``options`` go to :func:`pingrasp.viz.meshcat.scene` (the docs image: ``play=False``,
    so it shows direction 0, the first shown, at its limit).
    """
    from pingrasp.viz import meshcat as mv

    view = mv.scene(grasp, results, **options)
    view.save_html(html_path)
    page, image, errors = open_scene(context, html_path, view.paths)
    from PIL import Image

    Image.fromarray(image).save(png_path)
    return page, image, errors, view


def write_docs_image(out=DOCS_IMAGE):
    """Render the paper's grasp and save the screenshot (the docs image) to ``out``."""
    import tempfile

    from playwright.sync_api import sync_playwright

    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    g, results = paper_scene()
    with tempfile.TemporaryDirectory() as tmp, sync_playwright() as p:
        context = launch(p, Path(tmp) / "profile")
        try:
            render_html(context, g, results, Path(tmp) / "paper.html", out, play=False)
        finally:
            context.close()
    return out


# ======================================================================================
# Pixel measures
# ======================================================================================


def hsv(image):
    """Hue [deg], saturation and value (0-1) of an RGB uint8 image, each shape (h, w)."""
    rgb = image.astype(float) / 255.0
    mx, mn = rgb.max(axis=-1), rgb.min(axis=-1)
    delta = mx - mn
    r, g, b = rgb[..., 0], rgb[..., 1], rgb[..., 2]
    safe = np.where(delta > 0, delta, 1.0)
    hue = np.where(
        mx == r, (g - b) / safe % 6, np.where(mx == g, (b - r) / safe + 2, (r - g) / safe + 4)
    )
    hue = np.where(delta > 0, 60.0 * hue, 0.0)
    sat = np.where(mx > 0, delta / np.where(mx > 0, mx, 1.0), 0.0)
    return hue, sat, mx


def orange_mask(image):
    """Pixels of the force arrows' orange (0xff8000, hue 30 deg), also seen through the
    translucent object and cones: hue 15-45 deg, saturated, bright."""
    hue, sat, val = hsv(image)
    return (hue >= 15) & (hue <= 45) & (sat > 0.4) & (val > 0.45)


def changed_mask(a, b, threshold=40):
    """Pixels that differ between two screenshots (sum of |ΔRGB| > threshold)."""
    return np.abs(a.astype(int) - b.astype(int)).sum(axis=-1) > threshold


# ======================================================================================
# Tests
# ======================================================================================


@pytest.fixture(scope="module")
def context(tmp_path_factory):
    if not Path(CHROMIUM).is_file():
        pytest.skip(f"no Chromium at {CHROMIUM} (apt-get install chromium, or PINGRASP_CHROMIUM)")
    sync_api = pytest.importorskip(
        "playwright.sync_api", reason="the Playwright Python package is not installed"
    )
    pytest.importorskip("meshcat", reason="meshcat (pingrasp[viz]) is not installed")
    pytest.importorskip("PIL", reason="Pillow is not installed")
    with sync_api.sync_playwright() as p:
        ctx = launch(p, tmp_path_factory.mktemp("chromium-profile"))
        yield ctx
        ctx.close()


@pytest.fixture(scope="module")
def shots(tmp_path_factory):
    """Where the screenshots of the test scenes are saved (a temp dir)."""
    return tmp_path_factory.mktemp("viewer-screenshots")


def _check_scene(context, shots, name, grasp, results, hand_pixels):
    page, image, errors, view = render_html(
        context, grasp, results, shots / f"{name}.html", shots / f"{name}.png"
    )
    try:
        assert errors == [], errors
        # a real picture, not a blank canvas
        assert image.std() > 20
        # the contact forces: the arrows' orange is on the canvas (> 100 px at 900x650)...
        orange = orange_mask(image)
        assert orange.sum() > 100
        # ...and it is the arrows: hiding them removes orange pixels where they were
        forces = [
            f"/pingrasp/directions/{k}/object/contacts/{c.finger}/force"
            for k in range(len(results))
            for c in grasp.contacts
        ]
        page.evaluate(_JS_SET_VISIBLE, [forces, False])
        page.wait_for_timeout(300)
        no_forces = screenshot(page)
        page.evaluate(_JS_SET_VISIBLE, [forces, True])
        gone = changed_mask(image, no_forces)
        assert gone.sum() > 50 and orange[gone].mean() > 0.5
        # the hand: its pixels change when it is hidden, and they have its colours
        hand = ["/pingrasp/hand"]
        page.evaluate(_JS_SET_VISIBLE, [hand, False])
        page.wait_for_timeout(300)
        no_hand = screenshot(page)
        page.evaluate(_JS_SET_VISIBLE, [hand, True])
        page.wait_for_timeout(300)
        assert np.array_equal(screenshot(page), image)  # showing it again restores it
        drawn = changed_mask(image, no_hand)
        assert drawn.sum() > 2000  # the hand covers a good part of the view
        assert hand_pixels(image[drawn]).mean() > 0.6
        # the hand's meshes / primitives were parsed into real geometry in the page
        visuals = [p for p in view.paths if p.startswith("/pingrasp/hand/visuals/")]
        counts = page.evaluate(_JS_VERTEX_COUNTS, visuals)
        assert len(counts) == grasp.hand.visual_model.ngeoms and min(counts) > 0
        # the direction groups are toggles in the controls; after the tour the last one
        # is shown
        shown = page.evaluate(
            f"""(n) => {{ const find = {_JS_NODE};
            return [...Array(n).keys()].map((k) =>
                find(["pingrasp", "directions", String(k)]).object.visible); }}""",
            len(results),
        )
        last = len(results) - 1
        assert shown == [k == last for k in range(len(results))]
        mode = results[last].mode
        label = page.evaluate(
            f"""() => {{ const find = {_JS_NODE};
            return find(["pingrasp", "directions", "{last}", "limit", "{mode}", "<object>"])
                .object.material.map.image.width; }}"""
        )
        assert label == 256  # meshcat drew the text label on its 256 px canvas
    finally:
        page.close()


def test_paper_grasp_renders_in_chromium(context, shots):
    g, results = paper_scene()

    def hand_pixels(px):  # URDF colours: blue and green links, grey joints/palm, red tips
        hue, sat, _ = hsv(px[None])
        hue, sat = hue[0], sat[0]
        blue = (hue > 200) & (hue < 235) & (sat > 0.45)
        green = (hue > 125) & (hue < 165) & (sat > 0.45)
        grey = sat < 0.25
        red = ((hue < 15) | (hue > 345)) & (sat > 0.45)
        return blue | green | grey | red

    _check_scene(context, shots, "paper", g, results, hand_pixels)


def test_allegro_grasp_renders_in_chromium(context, shots):
    g, results = allegro_scene()

    def hand_pixels(px):  # URDF colours: dark grey links, light grey tips
        _, sat, _ = hsv(px[None])
        return sat[0] < 0.2

    _check_scene(context, shots, "allegro", g, results, hand_pixels)


if __name__ == "__main__":
    target = Path(sys.argv[1]) if len(sys.argv) > 1 else DOCS_IMAGE
    print(write_docs_image(target))
