"""The meshcat scene (pingrasp.viz.meshcat) and `pingrasp view`, without a browser.

The scene is built into a SceneRecorder (meshcat's server logic in memory) and read back:
paths, object counts, transforms composed from the root, materials, the animation.
Geometric checks recompute the expected world quantities from the StabilityResult and the
grasp (contact points, frames, forces) independently of the drawing code.
"""

from __future__ import annotations

import base64
import dataclasses
import math
import re
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from canonical import allegro, paper

pytest.importorskip("meshcat", reason="meshcat (pingrasp[viz]) is not installed")

import umsgpack  # a meshcat dependency

import pingrasp
from pingrasp.cli import main as cli_main
from pingrasp.cli import view as cli_view
from pingrasp.exceptions import InputError, PinGraspError
from pingrasp.paper.casestudy import TASK_DIRECTIONS
from pingrasp.viz import meshcat as mv

# Geometry is composed from float64 transforms: 1e-9 m is round-off on 0.1-1 m scenes.
TOL = 1e-9
REPO = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def paper_case():
    g = paper()
    results = pingrasp.analyse(g, TASK_DIRECTIONS)
    return g, results, mv.scene(g, results)


@pytest.fixture(scope="module")
def allegro_case():
    g = allegro()
    results = pingrasp.analyse(g)  # default: +-x, +-y, +-z forces
    return g, results, mv.scene(g, results)


@pytest.fixture(params=["paper", "allegro"])
def case(request, paper_case, allegro_case):
    return paper_case if request.param == "paper" else allegro_case


def world_contact(g, r, j):
    """Contact j at result r: point [m], frame (3, 3) and force [N], world axes."""
    c = g.contacts[j]
    rot, pos = r.pose[:3, :3], r.pose[:3, 3]
    full = np.zeros(3)
    full[list(g.space.contact_components)] = r.contact_forces[j]
    frame = rot @ c.frame
    return rot @ c.point + pos, frame, frame @ full


def viewer_point(view, p):
    """A world point in the viewer's coordinates (the /pingrasp root is shifted)."""
    return (view.recorder.transform("/pingrasp") @ np.append(p, 1.0))[:3]


# ------------------------------------------------------------------------- structure


def test_scene_has_one_group_per_direction_with_hand_object_contacts(case):
    g, results, view = case
    paths = set(view.paths)
    nodes = set(view.recorder.nodes())
    ngeoms = g.hand.visual_model.ngeoms
    assert view.directions == tuple(f"/pingrasp/directions/{k}" for k in range(len(results)))
    # the hand once, whatever the number of directions (it follows the tour)
    assert len([p for p in paths if p.startswith("/pingrasp/hand/visuals/")]) == ngeoms
    for k, r in enumerate(results):
        base = f"/pingrasp/directions/{k}"
        assert not [p for p in paths if p.startswith(f"{base}/hand")]
        assert f"{base}/object/shape" in paths and f"{base}/object/frame" in paths
        for c in g.contacts:
            for part in ("point", "cone", "force/shaft", "force/head"):
                assert f"{base}/object/contacts/{c.finger}/{part}" in paths
        assert f"{base}/limit/{r.mode}" in paths
        assert f"{base}/load/disturbance/head" in paths
        assert f"{base}/load/base/head" in paths  # both grasps carry their weight
    # nothing drawn for directions that do not exist
    assert f"/pingrasp/directions/{len(results)}" not in nodes
    assert len([p for p in paths if p.startswith("/pingrasp/region/points/")]) == len(results)
    assert len([p for p in nodes if re.fullmatch(r"/pingrasp/region/wrenches/\d+", p)]) == len(
        results
    )


def test_only_the_chosen_direction_is_visible(paper_case):
    g, results, _ = paper_case
    view = mv.scene(g, results, visible=2)
    for k in range(len(results)):
        props = view.recorder.properties(f"/pingrasp/directions/{k}")
        assert props.get("visible", True) is (k == 2)
    everything = mv.scene(g, results[:2], visible=None)
    assert all(
        everything.recorder.properties(f"/pingrasp/directions/{k}").get("visible", True)
        for k in range(2)
    )


def test_planar_hand_uses_its_urdf_primitives_and_allegro_its_meshes(paper_case, allegro_case):
    _, _, pview = paper_case
    obj = pview.recorder.object("/pingrasp/hand/visuals/finger1_link1_0")
    assert obj["object"]["geometries"][0]["type"] == "CylinderGeometry"
    _, _, aview = allegro_case
    obj = aview.recorder.object("/pingrasp/hand/visuals/palm_link_0")
    geom = obj["object"]["geometries"][0]
    # the mesh Pinocchio loaded (not the file's bytes): float32 positions, uint32 triangles
    assert geom["type"] == "BufferGeometry"
    bvh = allegro().hand.visual_model.geometryObjects[0].geometry
    pos = np.frombuffer(geom["data"]["attributes"]["position"]["array"].data, np.float32)
    np.testing.assert_array_equal(pos.reshape(-1, 3), np.asarray(bvh.vertices(), np.float32))
    index = np.frombuffer(geom["data"]["index"]["array"].data, np.uint32).reshape(-1, 3)
    assert len(index) == bvh.num_tris
    normals = np.frombuffer(geom["data"]["attributes"]["normal"]["array"].data, np.float32)
    np.testing.assert_allclose(np.linalg.norm(normals.reshape(-1, 3), axis=1), 1.0, atol=1e-5)


def _hand_key(clip, name, time):
    """The value of a hand node's track at a key frame time (exact key)."""
    keys = {t["name"]: t["keys"] for t in clip["tracks"]}[name]
    return next(np.array(k["value"]) for k in keys if abs(k["time"] - time) < 1e-9)


def test_hand_nodes_are_placed_at_the_limit_configuration(case):
    g, results, view = case
    import pinocchio as pin

    from pingrasp.viz.meshcat.geometry import hand_parts

    intrinsic = {p.sub: p.intrinsic for p in hand_parts(g.hand)}
    model, data = g.hand.model, g.hand.model.createData()
    gm = g.hand.visual_model
    gd = pin.GeometryData(gm)
    clips = {a["path"]: a["clip"] for a in view.recorder.animation()["animations"]}
    for k, r in enumerate(results):
        pin.forwardKinematics(model, data, r.q)
        pin.updateGeometryPlacements(model, data, gm, gd)
        for i, go in enumerate(gm.geometryObjects):
            path = f"/pingrasp/hand/visuals/{go.name}"
            expect = gd.oMg[i].homogeneous @ intrinsic[f"visuals/{go.name}"]
            if k == 0:  # the static placement: direction 0 (shown first)
                t = view.recorder.world_transform(path)
                shifted = view.recorder.transform("/pingrasp") @ expect
                np.testing.assert_allclose(t, shifted, atol=TOL)
            if path not in clips:
                continue  # a link that never moves (the palm)
            end = view.segments[k][1] * clips[path]["fps"]  # direction k at its limit
            tracks = {t["name"] for t in clips[path]["tracks"]}
            if ".position" in tracks:
                pos = _hand_key(clips[path], ".position", end)
                np.testing.assert_allclose(pos, expect[:3, 3], atol=TOL)
            if ".quaternion" in tracks:
                x, y, z, w = _hand_key(clips[path], ".quaternion", end)
                rot = pin.Quaternion(w, x, y, z).toRotationMatrix()
                np.testing.assert_allclose(rot, expect[:3, :3], atol=1e-7)


# ----------------------------------------------------------------------- geometry


def test_force_arrows_start_at_the_contact_and_scale_with_the_force(case):
    g, results, view = case
    ratios = []
    for k, r in enumerate(results):
        for j, c in enumerate(g.contacts):
            p, _, f = world_contact(g, r, j)
            t = view.recorder.world_transform(
                f"/pingrasp/directions/{k}/object/contacts/{c.finger}/force"
            )
            base, tip = (t @ [0, 0, 0, 1])[:3], (t @ [0, 1, 0, 1])[:3]
            np.testing.assert_allclose(base, viewer_point(view, p), atol=TOL)
            np.testing.assert_allclose(tip - base, view.force_scale * f, atol=TOL)
            ratios.append(np.linalg.norm(tip - base) / np.linalg.norm(f))
    # one scale for every arrow of the scene (lengths proportional to magnitudes)
    np.testing.assert_allclose(ratios, view.force_scale, rtol=1e-9)
    # the default scale maps the largest force (limits and paths) to 0.8 of the object size
    peak = max(float(np.max(np.linalg.norm(r.path_forces, axis=-1))) for r in results)
    peak = max(peak, *(float(np.max(np.linalg.norm(r.contact_forces, axis=-1))) for r in results))
    assert view.force_scale * peak == pytest.approx(0.8 * g.shape.bounding_radius, rel=1e-9)


def test_arrow_length_follows_force_scale_option(paper_case):
    g, results, _ = paper_case
    a = mv.scene(g, results[:1], force_scale=0.01)
    b = mv.scene(g, results[:1], force_scale=0.03)
    path = f"/pingrasp/directions/0/object/contacts/{g.contacts[0].finger}/force"
    la = np.linalg.norm(a.recorder.world_transform(path)[:3, 1])
    lb = np.linalg.norm(b.recorder.world_transform(path)[:3, 1])
    f = np.linalg.norm(results[0].contact_forces[0])
    assert la == pytest.approx(0.01 * f, rel=1e-12) and lb == pytest.approx(0.03 * f, rel=1e-12)


def test_friction_cones_open_at_atan_mu_from_the_contact_into_the_object(case):
    g, results, view = case
    for k, r in enumerate(results):
        for j, c in enumerate(g.contacts):
            path = f"/pingrasp/directions/{k}/object/contacts/{c.finger}/cone"
            geom = view.recorder.object(path)["object"]["geometries"][0]
            assert geom["type"] == "CylinderGeometry" and geom["radiusTop"] == 0.0
            half_angle = math.atan2(geom["radiusBottom"], geom["height"])
            assert half_angle == pytest.approx(math.atan(c.mu), rel=1e-12)
            t = view.recorder.world_transform(path)
            apex = (t @ [0, geom["height"] / 2, 0, 1])[:3]
            axis = t[:3, :3] @ [0, -1.0, 0]  # from the apex towards the base
            p, frame, _ = world_contact(g, r, j)
            np.testing.assert_allclose(apex, viewer_point(view, p), atol=TOL)
            np.testing.assert_allclose(axis, frame[:, 2], atol=TOL)  # the inward normal
            mat = view.recorder.object(path)["object"]["materials"][0]
            assert mat["transparent"] and mat["opacity"] == pytest.approx(mv.CONE_OPACITY)


def test_limiting_contact_is_highlighted_and_labelled(case):
    g, results, view = case
    labelled = 0
    for k, r in enumerate(results):
        for c in g.contacts:
            base = f"/pingrasp/directions/{k}/object/contacts/{c.finger}"
            point = view.recorder.object(f"{base}/point")["object"]["materials"][0]["color"]
            cone = view.recorder.object(f"{base}/cone")["object"]["materials"][0]["color"]
            hot = c.finger == r.limiting_contact
            assert point == (mv.LIMIT_POINT_COLOR if hot else mv.POINT_COLOR)
            assert cone == (mv.LIMIT_CONE_COLOR if hot else mv.CONE_COLOR)
        label = view.recorder.object(f"/pingrasp/directions/{k}/limit/{r.mode}")
        texts = [t["text"] for t in label["object"]["textures"]]
        assert texts[0].startswith(f"d{k}: {r.mode.replace('_', ' ')}")
        if r.limiting_contact is not None:
            assert texts[0].endswith(r.limiting_contact)
            labelled += 1
        alpha = view.recorder.object(f"/pingrasp/directions/{k}/limit/{r.mode}/alpha")
        assert alpha["object"]["textures"][0]["text"] == f"α_max = {r.alpha_max:.4g} N"
    assert labelled > 0  # both canonical grasps have slipping directions


def test_loads_are_arrows_at_the_object_centre(case):
    g, results, view = case
    for k, r in enumerate(results):
        t = view.recorder.world_transform(f"/pingrasp/directions/{k}/load/base")
        np.testing.assert_allclose(t[:3, 3], viewer_point(view, r.position), atol=TOL)
        np.testing.assert_allclose(t[:3, 1], view.wrench_scale * g.base_load[:3], atol=TOL)
        t = view.recorder.world_transform(f"/pingrasp/directions/{k}/load/disturbance")
        d6 = g.space.embed_wrench(r.direction)
        np.testing.assert_allclose(t[:3, 1], view.wrench_scale * r.alpha_max * d6[:3], atol=TOL)


def test_region_marks_the_object_centre_at_each_limit(case):
    g, results, view = case
    for k, r in enumerate(results):
        t = view.recorder.world_transform(f"/pingrasp/region/points/{k}")
        np.testing.assert_allclose(t[:3, 3], viewer_point(view, r.position), atol=TOL)
        w = view.recorder.world_transform(f"/pingrasp/region/wrenches/{k}")
        wrench = r.alpha_max * g.space.embed_wrench(r.direction)[:3]
        np.testing.assert_allclose(w[:3, 1], view.wrench_scale * wrench, atol=TOL)
        start = viewer_point(view, r.path_pose[0][:3, 3])  # the settled object centre
        np.testing.assert_allclose(w[:3, 3], start, atol=TOL)
    fill = view.recorder.object("/pingrasp/region/fill")["object"]["geometries"][0]
    assert fill["type"] == "BufferGeometry"
    verts = np.frombuffer(fill["data"]["attributes"]["position"]["array"].data, np.float32)
    verts = verts.reshape(-1, 3).astype(float)
    positions = np.array([r.position for r in results])
    # every limit position is a vertex of the region mesh (float32: 1e-7 relative)
    for p in positions:
        assert np.min(np.linalg.norm(verts - p, axis=1)) < 1e-6


def test_planar_region_is_a_loop_around_the_settled_centre(paper_case):
    _, results, view = paper_case
    n = len(results)
    segs = [p for p in view.paths if p.startswith("/pingrasp/region/boundary/")]
    assert len(segs) == n
    ends = []
    for s in segs:
        t = view.recorder.world_transform(s)
        h = view.recorder.object(s)["object"]["geometries"][0]["height"]
        ends.append(((t @ [0, -h / 2, 0, 1])[:3], (t @ [0, h / 2, 0, 1])[:3]))
    for i in range(n):  # closed: each segment ends where the next begins
        np.testing.assert_allclose(ends[i][1], ends[(i + 1) % n][0], atol=TOL)


# ----------------------------------------------------------------------- animation


def test_animation_runs_from_the_settled_state_to_the_limit(case):
    g, results, view = case
    anim = view.recorder.animation()
    assert anim is not None and anim["options"]["play"] is True
    clips = {a["path"]: a["clip"] for a in anim["animations"]}
    shift = view.recorder.transform("/pingrasp")
    for k, r in enumerate(results):
        clip = clips[f"/pingrasp/directions/{k}/object"]
        tracks = {t["name"]: t["keys"] for t in clip["tracks"]}
        pos = tracks[".position"]
        start, end = view.segments[k]  # direction k's part of the tour
        assert end - start == pytest.approx(3.0)  # default duration 3 s
        assert pos[0]["time"] == pytest.approx(clip["fps"] * start)
        assert pos[-1]["time"] == pytest.approx(clip["fps"] * end)
        np.testing.assert_allclose(pos[0]["value"], r.path_pose[0][:3, 3], atol=TOL)
        np.testing.assert_allclose(pos[-1]["value"], r.pose[:3, 3], atol=TOL)
        # the disturbance arrow grows with alpha: zero (1e-9 floor) at 0, alpha_max at the end
        dist = clips[f"/pingrasp/directions/{k}/load/disturbance"]
        scale = {t["name"]: t["keys"] for t in dist["tracks"]}[".scale"]
        d6 = g.space.embed_wrench(r.direction)
        assert scale[0]["value"][1] < 1e-8
        assert scale[-1]["value"][1] == pytest.approx(
            view.wrench_scale * r.alpha_max * np.linalg.norm(d6[:3]), rel=1e-9
        )
        # hand links follow the joints: key frame times are monotonic, last = limit
        joint = g.hand.model.getJointId(g.hand.finger(g.contacts[0].finger).joint_names[-1])
        name = next(o.name for o in g.hand.visual_model.geometryObjects if o.parentJoint == joint)
        hand = clips[f"/pingrasp/hand/visuals/{name}"]
        hpos = {t["name"]: t["keys"] for t in hand["tracks"]}[".position"]
        times = [key["time"] for key in hpos]
        assert times == sorted(times)
        inside = [key for key in hpos if start * clip["fps"] - 1e-9 <= key["time"]]
        inside = [key for key in inside if key["time"] <= end * clip["fps"] + 1e-9]
        assert len(inside) == len(pos)  # the hand's key frames are the object's
    assert shift[:3, :3].tolist() == np.eye(3).tolist()  # the root only translates


def test_results_without_a_path_are_shown_at_the_limit_only(paper_case):
    g, _, _ = paper_case
    linear = pingrasp.analyse(g, TASK_DIRECTIONS[:2], method="linear")
    assert mv.scene(g, linear[:1]).recorder.animation() is None
    view = mv.scene(g, linear)
    # two directions: the tour moves the hand between the two limits, nothing else moves
    clips = {a["path"] for a in view.recorder.animation()["animations"]}
    assert all(
        p.startswith("/pingrasp/hand/") or re.fullmatch(r".*/directions/\d", p) for p in clips
    )
    r = linear[0]
    t = view.recorder.world_transform("/pingrasp/directions/0/object")
    np.testing.assert_allclose(t[:3, 3], viewer_point(view, r.position), atol=TOL)


def test_no_results_draws_the_grasp_at_rest(paper_case):
    g, _, _ = paper_case
    view = mv.scene(g, [])
    paths = view.paths
    assert any(p.startswith("/pingrasp/hand/visuals/") for p in paths)
    assert not any(p.startswith("/pingrasp/directions") for p in paths)
    # the rest contacts show the preload: 5 N along the normal
    c = g.contacts[0]
    t = view.recorder.world_transform(f"/pingrasp/rest/object/contacts/{c.finger}/force")
    normal = g.pose.rotation @ c.frame[:, 2]
    np.testing.assert_allclose(t[:3, 1], view.force_scale * 5.0 * normal, atol=TOL)


# ----------------------------------------------------------------------- read only


@pytest.mark.slow
def test_the_viewer_does_not_change_the_results(paper_case):
    g, _, _ = paper_case
    fresh = pingrasp.analyse(g, TASK_DIRECTIONS)
    before = [r.to_dict(path=True) for r in fresh]
    grasp_before = (g.q.copy(), g.pose.matrix().copy(), g.preload_vector().copy())
    mv.static_html(g, fresh, force_scale=0.02, frames=5)
    view = mv.show(g, fresh)
    try:
        assert [r.to_dict(path=True) for r in fresh] == before
    finally:
        view.close()
    assert all(not r.path_q.flags.writeable and not r.q.flags.writeable for r in fresh)
    np.testing.assert_array_equal(g.q, grasp_before[0])
    np.testing.assert_array_equal(g.pose.matrix(), grasp_before[1])
    np.testing.assert_array_equal(g.preload_vector(), grasp_before[2])


# ----------------------------------------------------------------------- static HTML


def _html_commands(html):
    blobs = re.findall(r'fetch\("data:application/octet-binary;base64,([A-Za-z0-9+/=]+)"\)', html)
    return [umsgpack.unpackb(base64.b64decode(b)) for b in blobs]


def test_static_html_holds_the_scene_and_needs_no_network(paper_case):
    g, results, view = paper_case
    html = mv.static_html(g, results)
    commands = _html_commands(html)
    set_object_paths = {c["path"] for c in commands if c["type"] == "set_object"}
    assert set_object_paths == set(view.paths)
    assert "/pingrasp/directions/0/limit/slip" in set_object_paths
    assert sum(c["type"] == "set_animation" for c in commands) == 1
    assert "var viewer = new MeshCat.Viewer(" in html  # the page exposes `viewer`
    assert not re.search(r"<(script|link|img)[^>]+(src|href)=", html)  # nothing fetched


def test_save_html_writes_the_page(tmp_path, paper_case):
    g, results, _ = paper_case
    out = mv.save_html(g, results[:1], tmp_path / "scene.html")
    text = out.read_text(encoding="utf-8")
    assert text.lstrip().startswith("<!DOCTYPE html>") and "MeshCat.Viewer" in text


# ----------------------------------------------------------------------- server


def _listeners(port):
    """Local addresses (hex, /proc/net format) listening on ``port``, IPv4 and IPv6."""
    found = []
    for table in ("/proc/net/tcp", "/proc/net/tcp6"):
        try:
            lines = Path(table).read_text().splitlines()[1:]
        except OSError:
            continue
        for line in lines:
            fields = line.split()
            addr, hexport = fields[1].rsplit(":", 1)
            if fields[3] == "0A" and int(hexport, 16) == port:  # 0A: LISTEN
                found.append(addr)
    return found


@pytest.mark.slow
@pytest.mark.skipif(not Path("/proc/net/tcp").exists(), reason="needs Linux /proc/net/tcp")
def test_server_listens_on_127_0_0_1_only_and_serves_meshcats_page(paper_case):
    g, results, _ = paper_case
    view = mv.show(g, results[:2])
    server = view.server
    try:
        assert view.url is not None and view.url.startswith("http://127.0.0.1:")
        web_port = int(re.match(r"http://127\.0\.0\.1:(\d+)/", view.url).group(1))
        zmq_port = int(view.server.zmq_url.rsplit(":", 1)[1])
        assert view.server.zmq_url.startswith("tcp://127.0.0.1:")
        for port in (web_port, zmq_port):
            assert _listeners(port) == ["0100007F"]  # 127.0.0.1, no 0.0.0.0, no IPv6
        with socket.create_connection(("127.0.0.1", web_port), timeout=10) as s:
            s.sendall(f"GET /static/ HTTP/1.0\r\nHost: 127.0.0.1:{web_port}\r\n\r\n".encode())
            reply = s.recv(200)
        assert reply.startswith(b"HTTP/1.1 200")
        # the server's own static page is byte-identical to ours (same scene tree)
        assert view.vis.static_html() == view.static_html()
    finally:
        view.close()
    assert view.server is None and not server.running
    assert _listeners(web_port) == []


# ----------------------------------------------------------------------- no meshcat


def test_without_meshcat_the_viewer_says_how_to_install_it(
    monkeypatch, paper_case, tmp_path, capsys
):
    g, results, _ = paper_case
    for name in [m for m in sys.modules if m == "meshcat" or m.startswith("meshcat.")]:
        monkeypatch.delitem(sys.modules, name)
    monkeypatch.setitem(sys.modules, "meshcat", None)  # import meshcat -> ImportError
    with pytest.raises(mv.ViewerUnavailableError, match=re.escape('pip install "pingrasp[viz]"')):
        mv.show(g, results)
    with pytest.raises(ImportError):
        mv.static_html(g, results)
    assert issubclass(mv.ViewerUnavailableError, PinGraspError)
    rc = cli_main(["view", "paper_planar", "--no-server", "--html", str(tmp_path / "x.html")])
    err = capsys.readouterr().err
    assert rc == 2 and 'pip install "pingrasp[viz]"' in err
    assert not (tmp_path / "x.html").exists()


# ----------------------------------------------------------------------- options


def test_bad_options_and_foreign_results_are_input_errors(paper_case, allegro_case):
    g, results, _ = paper_case
    with pytest.raises(InputError, match="frames"):
        mv.scene(g, results, frames=1)
    with pytest.raises(InputError, match="force_scale"):
        mv.scene(g, results, force_scale=-1.0)
    with pytest.raises(TypeError):
        mv.scene(g, results, colour="red")
    _, other, _ = allegro_case
    with pytest.raises(InputError, match=r"results\[0\]"):
        mv.scene(g, other)
    bad = dataclasses.replace(results[0], pose=np.eye(3))
    with pytest.raises(InputError, match="pose"):
        mv.scene(g, [bad])


# ----------------------------------------------------------------------- CLI


@pytest.mark.slow
def test_cli_writes_static_html_without_a_server(tmp_path, capsys):
    out = tmp_path / "paper.html"
    rc = cli_main(
        ["view", "paper_planar", "--no-server", "--html", str(out), "--direction", "0", "1", "0"]
    )
    text = capsys.readouterr().out
    assert rc == 0 and out.is_file()
    paths = {c["path"] for c in _html_commands(out.read_text(encoding="utf-8"))}
    # the file's six task directions plus the one given
    assert "/pingrasp/directions/6/object/shape" in paths
    assert "/pingrasp/directions/7/object/shape" not in paths
    assert "d6:" in text and "meshcat viewer" not in text


def test_cli_html_alone_writes_the_page_and_exits(tmp_path, capsys, monkeypatch):
    def no_server(*args, **kwargs):
        raise AssertionError("--html alone must not start a server")

    monkeypatch.setattr(mv, "show", no_server)
    out = tmp_path / "paper.html"
    rc = cli_main(["view", "paper_planar", "--html", str(out), "--max-faces", "100"])
    text = capsys.readouterr().out
    assert rc == 0 and out.is_file() and f"wrote {out}" in text
    assert "meshcat viewer" not in text and "Ctrl-C" not in text


def test_cli_serve_and_mesh_dir_options_are_checked(tmp_path, capsys):
    assert cli_main(["view", "paper_planar", "--serve"]) == 2
    assert "--serve" in capsys.readouterr().err
    html = str(tmp_path / "x.html")
    assert cli_main(["view", "paper_planar", "--html", html, "--serve", "--no-server"]) == 2
    assert "--serve" in capsys.readouterr().err
    assert cli_main(["view", "paper_planar", "--html", html, "--max-faces", "2"]) == 2
    assert "--max-faces" in capsys.readouterr().err
    missing = str(tmp_path / "nowhere")
    assert cli_main(["view", "paper_planar", "--html", html, "--mesh-dir", missing]) == 2
    assert "--mesh-dir" in capsys.readouterr().err
    assert not Path(html).exists()


def test_cli_no_server_needs_html(capsys):
    assert cli_main(["view", "paper_planar", "--no-server"]) == 2
    assert "--html" in capsys.readouterr().err


def test_cli_registers_view_with_a_handler():
    import argparse

    parser = argparse.ArgumentParser()
    cli_view.register(parser.add_subparsers())
    args = parser.parse_args(
        ["view", "g.toml", "--method", "linear", "--direction", "-1", "0", "0"]
    )
    assert args.func is cli_view.run and args.method == "linear"
    assert args.direction == [[-1.0, 0.0, 0.0]] and not args.no_server


@pytest.mark.slow
def _sigint_as_in_a_terminal() -> None:
    """(In the child before exec.) SIGINT's default action, as a terminal gives it.

    A test run started as a background job of a shell without job control (``cmd &`` in
    a script, as some CI runners do) ignores SIGINT, and an ignored signal stays ignored
    across exec: the viewer would never see the Ctrl-C this test sends (measured: the
    test then timed out after 60 s).
    """
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def test_cli_view_serves_until_ctrl_c_and_exits_cleanly():
    proc = subprocess.Popen(
        [sys.executable, "-m", "pingrasp", "view", "paper_planar"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        cwd=REPO,
        preexec_fn=_sigint_as_in_a_terminal,
    )
    import queue
    import threading

    lines: queue.Queue[str] = queue.Queue()
    seen: list[str] = []

    def reader() -> None:
        for line in iter(proc.stdout.readline, ""):
            lines.put(line)
        lines.put("")

    threading.Thread(target=reader, daemon=True).start()
    url = None
    try:
        # Bounded, but honestly: idle, the imports + analysis + server start take ~5 s;
        # with 6 agents on 2 cores they took over 60 s once (the old bound). 300 s.
        deadline = time.monotonic() + 300
        while time.monotonic() < deadline:
            try:
                line = lines.get(timeout=max(0.1, deadline - time.monotonic()))
            except queue.Empty:
                break
            if not line:
                break
            seen.append(line)
            if line.startswith("meshcat viewer: "):
                url = line.split(": ", 1)[1].strip()
            if "Ctrl-C" in line:
                break
        if url is None:
            proc.kill()
            _, err = proc.communicate(timeout=30)
            pytest.fail(f"no viewer URL (exit {proc.returncode}); stdout {seen}; stderr {err}")
        assert url.startswith("http://127.0.0.1:")
        proc.send_signal(signal.SIGINT)
        proc.wait(timeout=60)
        # stdout belongs to the reader thread (communicate() would race it for the last
        # lines): take what it read up to end of file
        while (line := lines.get(timeout=30)) != "":
            seen.append(line)
        out = "".join(seen)
        err = proc.stderr.read()
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait(10)
    assert proc.returncode == 0, err
    assert "stopping the viewer" in out and "Traceback" not in err
    port = int(re.match(r"http://127\.0\.0\.1:(\d+)/", url).group(1))
    with pytest.raises(OSError):  # the server went away with the command
        socket.create_connection(("127.0.0.1", port), timeout=5).close()
