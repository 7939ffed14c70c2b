"""The viewer with hostile or broken hands, and at scale (issue 13 items 1, 3, 6; issue 14.5).

- Mesh files outside the hand's folders (``package://../../elsewhere/x.obj``, an absolute
  path, ``file://``) are refused with one warning and never read nor embedded, unless the
  user allows their folder (``mesh_dirs`` / ``--mesh-dir``).
- A missing or unloadable mesh is one warning with the loader's reason (no C++ source
  location), and the page is still written.
- The viewer's server refuses requests whose Host is not 127.0.0.1/localhost:PORT.
- Each mesh is embedded once per page, whatever the number of directions; meshes can be
  simplified for display; the camera frames the scene.
"""

from __future__ import annotations

import base64
import dataclasses
import math
import os
import re
import shutil
import socket
import subprocess
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest
from canonical import allegro, paper

pytest.importorskip("meshcat", reason="meshcat (pingrasp[viz]) is not installed")

import umsgpack  # a meshcat dependency

import pingrasp
from pingrasp.exceptions import OutputError
from pingrasp.model.hand import Hand
from pingrasp.model.meshes import loader_reason, mesh_roots, resolve_mesh_uri
from pingrasp.viz import meshcat as mv
from pingrasp.viz.meshcat.geometry import cluster, decimate, hand_parts

REPO = Path(__file__).resolve().parents[1]
PLANAR_URDF = REPO / "urdf" / "planar_two_finger.urdf"
PAPER_TOML = REPO / "examples" / "paper_planar.toml"

# A tetrahedron whose coordinates mark it: if these float32 bytes are in a page, the
# file was embedded.
SECRET = np.array(
    [[0.1234, 0.2345, 0.3456], [0.4567, 0.1, 0.2], [0.3, 0.5678, 0.1], [0.2, 0.3, 0.6789]]
)
GOOD = np.array([[0.0, 0.0, 0.0], [0.01, 0.0, 0.0], [0.0, 0.01, 0.0], [0.0, 0.0, 0.01]])


def _obj(vertices):
    lines = [f"v {x} {y} {z}" for x, y, z in vertices]
    lines += ["f 1 2 3", "f 1 2 4", "f 1 3 4", "f 2 3 4"]
    return "\n".join(lines) + "\n"


@pytest.fixture()
def hostile(tmp_path):
    """A planar hand whose palm names meshes inside and outside its folder.

    tmp/a/pkg/hand.urdf, tmp/a/pkg/meshes/{ok.obj, bad.obj}; tmp/elsewhere/x.obj (outside:
    ``package://../../elsewhere/x.obj`` from the package folder tmp/a/pkg).
    """
    pkg, elsewhere = tmp_path / "a" / "pkg", tmp_path / "elsewhere"
    (pkg / "meshes").mkdir(parents=True)
    elsewhere.mkdir()
    (elsewhere / "x.obj").write_text(_obj(SECRET))
    (pkg / "meshes" / "ok.obj").write_text(_obj(GOOD))
    (pkg / "meshes" / "bad.obj").write_text("hello\n")
    os.symlink(elsewhere / "x.obj", pkg / "meshes" / "link.obj")  # a link out of the tree
    extra = "".join(
        f'<visual><geometry><mesh filename="{uri}"/></geometry></visual>'
        for uri in (
            "package://../../elsewhere/x.obj",
            f"{elsewhere / 'x.obj'}",
            f"file://{elsewhere / 'x.obj'}",
            "meshes/link.obj",
            "meshes/missing.stl",
            "meshes/bad.obj",
            "meshes/ok.obj",
        )
    )
    text = PLANAR_URDF.read_text()
    text = text.replace('<link name="palm">', '<link name="palm">' + extra, 1)
    urdf = pkg / "hand.urdf"
    urdf.write_text(text)
    toml = PAPER_TOML.read_text().replace('urdf = "planar_two_finger"', f'urdf = "{urdf}"')
    grasp_file = tmp_path / "grasp.toml"
    grasp_file.write_text(toml)
    return tmp_path, urdf, grasp_file


def _load(urdf, **kw):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        hand = Hand.from_urdf(urdf, fingers=["finger1_tip", "finger2_tip"], **kw)
    return hand, [str(w.message) for w in caught]


def _blobs(html):
    found = re.findall(r'fetch\("data:application/octet-binary;base64,([A-Za-z0-9+/=]+)"\)', html)
    return [base64.b64decode(b) for b in found]


# ----------------------------------------------------------------------- mesh roots


def test_mesh_uris_resolve_to_real_paths(tmp_path):
    urdf_dir = tmp_path / "pkg"
    urdf_dir.mkdir()
    assert resolve_mesh_uri("package://../../x.obj", urdf_dir, [str(urdf_dir)]) == str(
        tmp_path.parent / "x.obj"
    )
    assert resolve_mesh_uri("m/a.stl", urdf_dir, []) == str(urdf_dir / "m" / "a.stl")
    assert resolve_mesh_uri("file:///etc/x.obj", urdf_dir, []) == "/etc/x.obj"
    with pytest.raises(ValueError, match="http"):
        resolve_mesh_uri("http://example.com/x.obj", urdf_dir, [])
    assert mesh_roots(urdf_dir / "h.urdf", [], [tmp_path / "a" / ".."]) == (
        str(urdf_dir),
        str(tmp_path),
    )


def test_meshes_outside_the_hand_folders_are_refused_and_never_embedded(hostile):
    tmp, urdf, _ = hostile
    hand, messages = _load(urdf)
    paths = [g.meshPath for g in hand.visual_model.geometryObjects]
    assert not any("elsewhere" in os.path.realpath(p) for p in paths if os.sep in p)
    outside = [m for m in messages if "outside the hand's folders" in m]
    # package://../../, absolute, file:// and the symbolic link: one warning each
    assert len(outside) == 4, messages
    assert all(m.startswith("hand: mesh '") and "--mesh-dir" in m for m in outside)
    # the accepted mesh is read from its real path
    assert str((tmp / "a" / "pkg" / "meshes" / "ok.obj").resolve()) in paths
    # the page has the good tetrahedron and not the secret one
    g = paper().replace(hand=hand)
    html = mv.static_html(g, [])
    blobs = b"".join(_blobs(html))
    assert SECRET[0].astype(np.float32).tobytes() not in blobs
    assert GOOD[1].astype(np.float32).tobytes() in blobs


def test_mesh_dirs_allow_a_folder(hostile):
    tmp, urdf, _ = hostile
    hand, messages = _load(urdf, mesh_dirs=[tmp / "elsewhere"])
    assert not [m for m in messages if "outside" in m]
    real = str((tmp / "elsewhere" / "x.obj").resolve())
    assert [g.meshPath for g in hand.visual_model.geometryObjects].count(real) == 4
    html = mv.static_html(paper().replace(hand=hand), [])
    assert SECRET[0].astype(np.float32).tobytes() in b"".join(_blobs(html))


def test_the_viewer_checks_mesh_paths_itself(hostile):
    # a hand whose geometry model names a mesh outside its folders (e.g. built in Python):
    # the viewer does not draw it, whatever loaded it
    tmp, urdf, _ = hostile
    hand, _ = _load(urdf, mesh_dirs=[tmp / "elsewhere"])
    hand = dataclasses.replace(hand, mesh_dirs=())  # the viewer is not told about the folder
    with pytest.warns(UserWarning, match="not drawn: outside the hand's folders"):
        view = mv.scene(paper().replace(hand=hand), [])
    html = view.static_html()
    assert SECRET[0].astype(np.float32).tobytes() not in b"".join(_blobs(html))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        allowed = mv.scene(paper().replace(hand=hand), [], mesh_dirs=[str(tmp / "elsewhere")])
    assert SECRET[0].astype(np.float32).tobytes() in b"".join(_blobs(allowed.static_html()))


def test_missing_and_unloadable_meshes_are_one_warning_each_with_the_reason(hostile):
    _, urdf, _ = hostile
    _, messages = _load(urdf)
    missing = [m for m in messages if "missing.stl" in m]
    bad = [m for m in messages if "bad.obj" in m]
    assert len(missing) == 1 and "not found" in missing[0]
    assert len(bad) == 1 and "OBJ-file is too small" in bad[0]
    assert not any("From file" in m or ".cpp" in m for m in messages)


def test_loader_reason_drops_the_cpp_location():
    exc = ValueError(
        "From file: /project/src/mesh_loader/assimp.cpp\nin function: void load()\n"
        "at line: 91\nmessage: Could not load resource /x.obj\nNo meshes found in file\n"
        "Hint: the mesh directory may be wrong.\n"
    )
    assert loader_reason(exc) == "Could not load resource /x.obj; No meshes found in file"


def _view_cli(*args, cwd):
    env = dict(os.environ, PYTHONPATH=str(REPO) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    return subprocess.run(
        [sys.executable, "-m", "pingrasp", "view", *args],
        capture_output=True,
        text=True,
        cwd=cwd,
        env=env,
        timeout=600,  # bounded: import + analysis take ~10 s on an idle 2-core machine
    )


@pytest.mark.slow
def test_cli_view_with_a_hostile_hand_warns_and_writes_the_page(hostile):
    tmp, _, grasp_file = hostile
    out = tmp / "page.html"
    proc = _view_cli(str(grasp_file), "--html", str(out), "--direction", "1", "0", "0", cwd=tmp)
    assert proc.returncode == 0, proc.stderr
    assert "Traceback" not in proc.stderr and "ArgumentError" not in proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert all(ln.startswith("pingrasp: warning: ") for ln in lines), lines
    assert sum("outside the hand's folders" in ln for ln in lines) == 4
    assert sum("missing.stl" in ln for ln in lines) == 1
    assert not any("assimp.cpp" in ln for ln in lines)
    assert "meshcat viewer" not in proc.stdout  # --html alone: no server
    blobs = b"".join(_blobs(out.read_text(encoding="utf-8")))
    assert SECRET[0].astype(np.float32).tobytes() not in blobs
    allowed = _view_cli(
        str(grasp_file), "--html", str(out), "--mesh-dir", str(tmp / "elsewhere"), cwd=tmp
    )
    assert allowed.returncode == 0 and "outside" not in allowed.stderr
    blobs = b"".join(_blobs(out.read_text(encoding="utf-8")))
    assert SECRET[0].astype(np.float32).tobytes() in blobs


def test_a_hand_without_any_geometry_is_drawn_without_it():
    hand = paper().hand
    bare = Hand.from_model(hand.model, fingers=["finger1_tip", "finger2_tip"])
    g = paper().replace(hand=bare)
    results = pingrasp.analyse(g, [np.array([1.0, 0.0, 0.0])])
    with pytest.warns(UserWarning, match="no geometry to draw"):
        view = mv.scene(g, results)
    assert not any(p.startswith("/pingrasp/hand/") for p in view.paths)
    assert "/pingrasp/directions/0/object/shape" in view.paths


# ----------------------------------------------------------------------- Host check


def _raw(port, host, path="/static/", websocket=False):
    extra = ""
    if websocket:
        extra = (
            "Upgrade: websocket\r\nConnection: Upgrade\r\n"
            "Sec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\nSec-WebSocket-Version: 13\r\n"
        )
    with socket.create_connection(("127.0.0.1", port), timeout=10) as s:
        s.sendall(f"GET {path} HTTP/1.1\r\nHost: {host}\r\n{extra}\r\n".encode())
        return s.recv(200).split(b"\r\n", 1)[0]


def test_server_refuses_foreign_host_headers():
    server = mv.LocalServer()
    try:
        port = int(re.match(r"http://127\.0\.0\.1:(\d+)/", server.web_url).group(1))
        assert _raw(port, f"127.0.0.1:{port}").startswith(b"HTTP/1.1 200")
        assert _raw(port, f"localhost:{port}").startswith(b"HTTP/1.1 200")
        assert _raw(port, f"127.0.0.1:{port}", "/", websocket=True).startswith(b"HTTP/1.1 101")
        for host in (f"rebind.example:{port}", "127.0.0.1", f"127.0.0.1:{port + 1}", ""):
            assert _raw(port, host).startswith(b"HTTP/1.1 403"), host
            assert _raw(port, host, "/", websocket=True).startswith(b"HTTP/1.1 403"), host
        # the origin check stays: a page from another origin cannot open the socket
        with socket.create_connection(("127.0.0.1", port), timeout=10) as s:
            s.sendall(
                (
                    f"GET / HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\nOrigin: http://evil.example\r\n"
                    "Upgrade: websocket\r\nConnection: Upgrade\r\n"
                    "Sec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\n"
                    "Sec-WebSocket-Version: 13\r\n\r\n"
                ).encode()
            )
            assert s.recv(200).startswith(b"HTTP/1.1 403")
    finally:
        server.close()


# ----------------------------------------------------------------------- scale


@pytest.fixture(scope="module")
def allegro_results():
    g = allegro()
    return g, pingrasp.analyse(g)  # six directions: +-x, +-y, +-z forces


def test_each_mesh_is_embedded_once_whatever_the_number_of_directions(allegro_results):
    g, results = allegro_results
    one = mv.scene(g, results[:1])
    six = mv.scene(g, results)
    html1, html6 = one.static_html(), six.static_html()
    mesh_paths = [p for p in six.paths if p.startswith("/pingrasp/hand/")]
    assert len(mesh_paths) == g.hand.visual_model.ngeoms
    assert not any("/hand/" in p for p in six.paths if p.startswith("/pingrasp/directions"))
    # the meshes' bytes: what embedding once per direction would add five more times
    mesh_bytes = sum(len(umsgpack.packb(six.recorder.object(p))) for p in mesh_paths)
    assert mesh_bytes > 0.5e6
    # measured: 1.96 MB and 2.71 MB (the hand's animation along five more directions);
    # the old page, embedding the meshes once per direction, was 14 MB. Embedding them
    # per direction would add 1.33 mesh_bytes (base64) per direction; the bound is 0.3.
    assert (len(html6) - len(html1)) / (len(results) - 1) < 0.3 * mesh_bytes
    assert len(html6) < 1.6 * len(html1)


def test_the_tour_shows_each_direction_in_its_segment(allegro_results):
    g, results = allegro_results
    view = mv.scene(g, results)
    anim = view.recorder.animation()
    clips = {a["path"]: a["clip"] for a in anim["animations"]}
    n = len(results)
    for k, (start, end) in enumerate(view.segments):
        assert end - start == pytest.approx(3.0)
        keys = {t["name"]: t for t in clips[f"/pingrasp/directions/{k}"]["tracks"]}[".visible"]
        assert keys["type"] == "boolean"
        fps = clips[f"/pingrasp/directions/{k}"]["fps"]

        def shown(t, keys=keys):  # discrete track: the last key at or before t
            value = keys["keys"][0]["value"]
            for key in keys["keys"]:
                if key["time"] <= t:
                    value = key["value"]
            return value

        mid = 0.5 * (start + end) * fps
        assert shown(mid) is True
        for j, (s2, e2) in enumerate(view.segments):
            if j != k:
                assert shown(0.5 * (s2 + e2) * fps) is False
    assert len(view.segments) == n


def test_max_faces_simplifies_heavy_meshes(allegro_results):
    g, results = allegro_results
    parts = hand_parts(g.hand, max_faces=500)
    heavy = [p for p in parts if p.source_faces > 500]
    assert heavy, "the Allegro palm has 3276 triangles"
    assert all(0 < p.faces <= 500 for p in heavy)
    assert all(p.faces == p.source_faces for p in parts if 0 < p.source_faces <= 500)
    view = mv.scene(g, results[:1], max_faces=500)
    full = mv.scene(g, results[:1])
    assert len(view.static_html()) < 0.8 * len(full.static_html())
    with pytest.raises(pingrasp.exceptions.InputError, match="max_faces"):
        mv.scene(g, results[:1], max_faces=2)


def _sphere_mesh(n=40):
    """A UV sphere of radius 1: vertices (k, 3), triangles (m, 3)."""
    verts = [(0.0, 0.0, -1.0)]
    for i in range(1, n):
        th = math.pi * i / n - math.pi / 2
        for j in range(n):
            ph = 2 * math.pi * j / n
            verts.append((math.cos(th) * math.cos(ph), math.cos(th) * math.sin(ph), math.sin(th)))
    verts.append((0.0, 0.0, 1.0))
    faces = []
    for j in range(n):
        faces.append([0, 1 + (j + 1) % n, 1 + j])
    for i in range(n - 2):
        for j in range(n):
            a, b = 1 + i * n + j, 1 + i * n + (j + 1) % n
            faces += [[a, b, b + n], [a, b + n, a + n]]
    top = len(verts) - 1
    for j in range(n):
        faces.append([1 + (n - 2) * n + j, 1 + (n - 2) * n + (j + 1) % n, top])
    return np.array(verts), np.array(faces)


def test_vertex_clustering_keeps_the_shape_within_one_cell():
    v, f = _sphere_mesh()
    small, faces, cells = decimate(v, f, 300)
    assert 0 < len(faces) <= 300 < len(f) and cells > 1
    # every vertex moved at most one cell diagonal: the simplified vertices stay within
    # sqrt(3) * extent / cells of the unit sphere (extent 2)
    bound = math.sqrt(3) * 2.0 / cells
    assert np.max(np.abs(np.linalg.norm(small, axis=1) - 1.0)) <= bound
    # and the coarse mesh still covers the sphere: every original vertex is near a new one
    d = np.linalg.norm(v[:, None, :] - small[None, :, :], axis=2).min(axis=1)
    assert d.max() <= bound
    # indices are valid, no degenerate triangle
    assert faces.max() < len(small)
    assert np.all((faces[:, 0] != faces[:, 1]) & (faces[:, 1] != faces[:, 2]))
    same, same_f = cluster(v, f, 100000)[0], None
    assert len(same) == len(v) and same_f is None  # a fine grid changes nothing


# ----------------------------------------------------------------------- camera


@pytest.mark.parametrize("which", ["paper", "allegro"])
def test_camera_frames_the_hand_and_the_object(which, allegro_results):
    if which == "paper":
        g = paper()
        from pingrasp.paper.casestudy import TASK_DIRECTIONS

        results = pingrasp.analyse(g, TASK_DIRECTIONS[:2])
    else:
        g, results = allegro_results
    view = mv.scene(g, results)
    local = view.recorder.properties("/Cameras/default/rotated/<object>")["position"]
    cam = np.array([local[0], -local[2], local[1]])  # meshcat's y-up frame back to world
    np.testing.assert_allclose(cam, view.camera, atol=1e-12)
    shift = view.recorder.transform("/pingrasp")[:3, 3]
    # key points: the object at rest and at the limits, the hand's geometry at the limits
    pts = [g.pose.position + shift] + [r.position + shift for r in results]
    for p in view.paths:
        if p.startswith("/pingrasp/hand/"):
            pts.append(view.recorder.world_transform(p)[:3, 3])
    pts = np.array(pts)
    axis = -cam / np.linalg.norm(cam)  # the camera looks at the origin
    z = np.array([0.0, 0.0, 1.0])  # meshcat's camera keeps world z up on the screen
    up = z - (z @ axis) * axis
    up /= np.linalg.norm(up)
    right = np.cross(axis, up)
    rel = pts - cam
    depth = rel @ axis
    assert np.all(depth > 0)  # everything in front of the camera
    slope = np.maximum(np.abs(rel @ right), np.abs(rel @ up)) / depth
    tan_half = math.tan(math.radians(mv.CAMERA_FOV_DEG) / 2)
    # every point inside the 75-degree view (square window), with the 10 % margin
    assert slope.max() <= math.tan(0.9 * math.radians(mv.CAMERA_FOV_DEG) / 2) + 1e-9
    # and not absurdly far: the scene spans at least a third of the view
    assert slope.max() > tan_half / 3


# ----------------------------------------------------------------------- writing


def test_save_html_is_atomic_and_replaces_a_planted_link(tmp_path, allegro_results):
    g, results = allegro_results
    victim = tmp_path / "victim.txt"
    victim.write_text("keep me")
    out = tmp_path / "page.html"
    os.symlink(victim, out)
    mv.save_html(g, results[:1], out)
    assert victim.read_text() == "keep me"
    assert out.is_file() and not out.is_symlink()
    assert out.read_text(encoding="utf-8").lstrip().startswith("<!DOCTYPE html>")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["page.html", "victim.txt"]
    with pytest.raises(OutputError, match="does not exist"):  # one line naming --html
        mv.save_html(g, results[:1], tmp_path / "no" / "such" / "dir.html")
    shutil.rmtree(tmp_path / "no", ignore_errors=True)
