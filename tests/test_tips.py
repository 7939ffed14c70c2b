"""Fingertip spheres: how they were found, fit quality, warnings, errors and overrides."""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
import pytest

from pingrasp import Hand
from pingrasp.exceptions import FingerDetectionError
from pingrasp.model.fingers import FingerSpec
from pingrasp.model.tips import TipWarning, fit_pad_sphere

R_PAD = 0.008  # radius of the generated pad [m]
NOISE = 1e-4  # standard deviation of the vertex noise [m]


def _link(name: str, collision: str = "") -> str:
    body = f"<collision>{collision}</collision>" if collision else ""
    return f'<link name="{name}">{body}</link>'


def _joint(name: str, parent: str, child: str, xyz: str) -> str:
    return (
        f'<joint name="{name}" type="revolute"><parent link="{parent}"/><child link="{child}"/>'
        f'<origin xyz="{xyz}"/><axis xyz="0 0 1"/>'
        '<limit lower="-1.5" upper="1.5" effort="1" velocity="1"/></joint>'
    )


def grid_obj(path: Path, grid: np.ndarray) -> Path:
    """An OBJ of a (rows, cols, 3) grid of vertices, cells split into two triangles."""
    rows, cols, _ = grid.shape
    text = "".join(f"v {x:.7f} {y:.7f} {z:.7f}\n" for x, y, z in grid.reshape(-1, 3))
    for i in range(rows - 1):
        for j in range(cols - 1):
            a, b = i * cols + j + 1, i * cols + j + 2
            c, d = a + cols, b + cols
            text += f"f {a} {b} {d}\nf {a} {d} {c}\n"
    path.write_text(text)
    return path


def pad_obj(path: Path, seed: int = 0) -> Path:
    """A finger pad: a 40 mm shaft of radius R_PAD along +y ending in a hemisphere of
    radius R_PAD centred at y = 40 mm, vertices moved by Gaussian noise (seeded)."""
    rng = np.random.default_rng(seed)
    az = np.linspace(0.0, 2 * np.pi, 33)  # closed rings (first = last)
    rings = [
        np.stack([R_PAD * np.cos(az), np.full_like(az, y), R_PAD * np.sin(az)], axis=1)
        for y in np.linspace(0.0, 0.04, 9)
    ]
    for el in np.linspace(0.0, np.pi / 2, 13)[1:]:  # cap rings, elevation from the equator
        r = R_PAD * np.cos(el)
        y = 0.04 + R_PAD * np.sin(el)
        rings.append(np.stack([r * np.cos(az), np.full_like(az, y), r * np.sin(az)], axis=1))
    grid = np.array(rings)
    grid[:, :-1] += rng.normal(0.0, NOISE, grid[:, :-1].shape)
    grid[:, -1] = grid[:, 0]  # keep the rings closed
    return grid_obj(path, grid)


def narrow_pad_obj(path: Path) -> Path:
    """A pad curved one way only: a half cylinder of radius 8 mm about x, 8 mm wide in x,
    on a 30 mm shaft along +y; no sphere follows it (the sides stick out)."""
    th = np.linspace(0.0, np.pi, 17)  # around x, from +z through +y to -z
    rows = []
    for x in np.linspace(-0.004, 0.004, 5):
        shaft = [(x, y, z) for y in np.linspace(0.0, 0.03, 7) for z in (0.008,)]
        cap = [(x, 0.03 + 0.008 * np.sin(t), 0.008 * np.cos(t)) for t in th]
        rows.append(np.array(shaft + cap))
    return grid_obj(path, np.array(rows))


def write_hand(tmp_path: Path, b_geometry: str, c_geometry: str = "") -> Path:
    """Palm with three one-joint fingers a, b, c; a ends in a collision sphere."""
    links = [
        _link("palm"),
        _link("a_tip", '<geometry><sphere radius="0.007"/></geometry>'),
        _link("b_tip", b_geometry),
        _link("c_tip", c_geometry),
    ]
    joints = [
        _joint("ja", "palm", "a_tip", "0.03 0 0"),
        _joint("jb", "palm", "b_tip", "-0.03 0 0"),
        _joint("jc", "palm", "c_tip", "0 0 0.03"),
    ]
    path = tmp_path / "tips.urdf"
    path.write_text(
        '<?xml version="1.0"?><robot name="tips">' + "".join(links + joints) + "</robot>"
    )
    return path


def test_pad_mesh_fit_recovers_the_sphere(tmp_path: Path) -> None:
    mesh = pad_obj(tmp_path / "pad.obj")
    urdf = write_hand(
        tmp_path,
        f'<geometry><mesh filename="{mesh}"/></geometry>',
        '<geometry><sphere radius="0.005"/></geometry>',
    )
    hand = Hand.load(urdf)
    b = next(f for f in hand.fingers if f.tip_frame == "b_tip")
    assert b.tip_source == "mesh fit"
    # noise 0.1 mm on ~100 end vertices: radius and centre within 0.3 mm (3 sigma), and the
    # RMS distance of the end vertices to the sphere is about the noise (0.1 mm)
    assert b.tip_radius == pytest.approx(R_PAD, abs=3e-4)
    np.testing.assert_allclose(b.tip_center, [0.0, 0.04, 0.0], atol=3e-4)
    # the sphere's outer half lies on the mesh to about the noise (0.1 mm)
    assert b.tip_fit is not None and b.tip_fit < 3 * NOISE
    a = next(f for f in hand.fingers if f.tip_frame == "a_tip")
    assert (a.tip_source, a.tip_fit, a.tip_radius) == ("sphere", 0.0, 0.007)


def test_fit_pad_sphere_on_a_noisy_cap() -> None:
    """A sphere cap of radius 12 mm plus seeded noise: least squares finds its radius."""
    rng = np.random.default_rng(3)
    r, centre = 0.012, np.array([0.005, 0.05, -0.002])
    d = rng.normal(size=(400, 3))
    d /= np.linalg.norm(d, axis=1)[:, None]
    d = d[d[:, 1] > 0.0]  # the half facing away from the joint (+y)
    shaft = np.column_stack(
        [r * np.cos(a := rng.uniform(0, 2 * np.pi, 200)), rng.uniform(0, 0.05, 200), r * np.sin(a)]
    )
    pts = np.vstack([centre + r * d, shaft + centre - [0, 0.05, 0]])
    pts += rng.normal(0.0, 5e-5, pts.shape)
    got = fit_pad_sphere(pts)
    assert got is not None
    radius, c, rms = got
    # noise 0.05 mm: radius and centre within 0.2 mm (4 sigma)
    assert radius == pytest.approx(r, abs=2e-4)
    np.testing.assert_allclose(c, centre, atol=2e-4)
    assert rms < 1.5e-4


def test_a_poor_mesh_fit_warns(tmp_path: Path) -> None:
    mesh = narrow_pad_obj(tmp_path / "narrow.obj")
    urdf = write_hand(
        tmp_path,
        f'<geometry><mesh filename="{mesh}"/></geometry>',
        '<geometry><sphere radius="0.005"/></geometry>',
    )
    with pytest.warns(TipWarning, match=r"finger b_tip: .* fits the link's mesh poorly") as rec:
        hand = Hand.load(urdf)
    assert len(rec) == 1
    b = next(f for f in hand.fingers if f.tip_frame == "b_tip")
    assert b.tip_source in ("mesh fit", "mesh end")
    # an 8 mm sphere on an 8 mm wide pad: its sides are millimetres off the mesh
    assert b.tip_fit is not None and b.tip_fit > 1e-3


def test_box_only_distal_link_is_a_guess_and_warns(tmp_path: Path) -> None:
    urdf = write_hand(
        tmp_path,
        '<origin xyz="0 0.04 0"/><geometry><box size="0.016 0.08 0.012"/></geometry>',
        '<geometry><sphere radius="0.005"/></geometry>',
    )
    with pytest.warns(TipWarning, match=r"finger b_tip: .* guess from the end of boxes") as rec:
        hand = Hand.load(urdf)
    assert len(rec) == 1 and "--tip" in str(rec[0].message)
    b = next(f for f in hand.fingers if f.tip_frame == "b_tip")
    assert b.tip_source == "box end"
    assert b.tip_radius == pytest.approx(0.006, abs=1e-12)  # half the 12 mm thickness


def test_no_geometry_is_an_error_unless_a_tip_is_given(tmp_path: Path) -> None:
    urdf = write_hand(tmp_path, "", '<geometry><sphere radius="0.005"/></geometry>')
    with pytest.raises(FingerDetectionError, match=r"finger 'b_tip' has no collision .*--tip"):
        Hand.load(urdf)
    tip = FingerSpec("b_tip", tip_radius=0.004, tip_center=(0.0, 0.01, 0.0))
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # a given tip is not warned about
        hand = Hand.load(urdf, tips=[tip])
    b = next(f for f in hand.fingers if f.tip_frame == "b_tip")
    assert (b.tip_source, b.tip_radius, b.tip_center) == ("given", 0.004, (0.0, 0.01, 0.0))
    assert len(hand.fingers) == 3


def test_kinematic_urdf_has_point_tips(tmp_path: Path) -> None:
    urdf = write_hand(tmp_path, "")
    text = urdf.read_text().replace(
        '<collision><geometry><sphere radius="0.007"/></geometry></collision>', ""
    )
    urdf.write_text(text)
    hand = Hand.load(urdf)
    assert {f.tip_source for f in hand.fingers} == {"point"}
    assert all(f.tip_radius == 0.0 for f in hand.fingers)
