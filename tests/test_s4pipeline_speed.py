"""Issue 12, session 4: the fast Algorithm 1 step, gain-only grasp copies, figure jobs.

Every shortcut must give the plain path's numbers bit for bit: each inlined piece is
compared with the library function it stands for, and Algorithm 1's results are pinned to
the values the implementation before the change gave (ec0de31).
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest
from canonical import allegro
from scipy.spatial.transform import Rotation

from pingrasp.design.executors import SerialExecutor
from pingrasp.design.parameters import Parameterisation
from pingrasp.exceptions import DegenerateGraspError, InputError
from pingrasp.model import contact as ct
from pingrasp.model.contact import Space
from pingrasp.model.stiffness import saddle_solve
from pingrasp.paper import casestudy as cs
from pingrasp.paper import experiments as ex
from pingrasp.paper.figures import FIGURE_NEEDS, FigureJobs
from pingrasp.stability import incremental as inc
from pingrasp.stability.incremental import IncrementalOptions, IncrementalSolver


def _bits(a: np.ndarray, b: np.ndarray) -> bool:
    a, b = np.asarray(a), np.asarray(b)
    return a.shape == b.shape and a.dtype == b.dtype and a.tobytes() == b.tobytes()


# ------------------------------------------------------------ the inlined pieces
@pytest.mark.parametrize(
    "space",
    [Space((0, 1, 5), (0, 2)), Space((0, 1, 2, 3, 4, 5), (0, 1, 2)), Space((0, 2, 4), (1, 2))],
)
def test_grasp_map_rows_are_the_blocks_selection_bit_for_bit(space: Space) -> None:
    # grasp_map computes only the kept rows; the full blocks (np.cross) selected give the
    # same bits
    rng = np.random.default_rng(1)
    for n in (1, 2, 4):
        points = rng.normal(size=(n, 3))
        frames = Rotation.from_rotvec(rng.normal(size=(n, 3))).as_matrix()
        origin = rng.normal(size=3)
        blocks = ct.grasp_map_blocks(points, frames, origin)
        sel = blocks[:, list(space.object_dofs), :][:, :, list(space.contact_components)]
        want = np.concatenate(list(sel), axis=1)
        got = ct.grasp_map(points, frames, origin, space)
        assert _bits(got, want)


def test_saddle_solve_on_kept_arrays_is_the_library_one_bit_for_bit() -> None:
    rng = np.random.default_rng(2)
    kkt = inc._Saddle(3, 4)
    for _ in range(20):
        g = rng.normal(size=(3, 4))
        a = rng.normal(size=(4, 4))
        c = a @ a.T + 1e-3 * np.eye(4)
        w = rng.normal(size=3)
        dx, dphi = kkt.solve(g, c, w)
        dxs, dphis = saddle_solve(g, c, w[None, :])
        assert _bits(dx, dxs[0]) and _bits(dphi, dphis[0])
    # a singular saddle system: saddle_solve's own answer (least squares) or its error
    g = np.array([[1.0, 0.0, 0.0, 0.0], [0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 0.0, 0.0]])
    c = np.eye(4)
    with pytest.raises(DegenerateGraspError):
        saddle_solve(g, c, np.array([[0.0, 0.0, 1.0]]))
    with pytest.raises(DegenerateGraspError):
        kkt.solve(g, c, np.array([0.0, 0.0, 1.0]))


def test_solve_and_lstsq_are_numpys_bit_for_bit() -> None:
    rng = np.random.default_rng(3)
    for m, n in ((6, 6), (6, 4), (9, 12)):
        a = rng.normal(size=(m, n))
        a[2] = 0.0  # rank deficient, as the planar hand's z rows
        b = rng.normal(size=m)
        assert _bits(inc._lstsq(a, b, 1e-12), np.linalg.lstsq(a, b, rcond=1e-12)[0])
    a = rng.normal(size=(7, 7))
    b = rng.normal(size=(7, 1))
    assert _bits(inc._solve(a, b), np.linalg.solve(a, b))
    with pytest.raises(np.linalg.LinAlgError):
        inc._solve(np.zeros((3, 3)), np.ones((3, 1)))


@pytest.mark.parametrize("which", ["paper", "allegro"])
def test_stacked_point_jacobians_are_the_per_point_ones(which: str) -> None:
    grasp = cs.paper_grasp() if which == "paper" else allegro(4)
    hand = grasp.hand
    fingers = [hand.finger(c.finger) for c in grasp.contacts]
    local = np.array([c.local_point for c in grasp.contacts])
    q = hand.integrate(grasp.q, 0.01 * np.arange(hand.nv))
    got = hand.points_jacobians(q, fingers, local)
    for k, (f, lp) in enumerate(zip(fingers, local, strict=True)):
        want = hand.point_jacobians(q, f, lp)
        assert _bits(got.position[k], want.position)
        assert _bits(got.linear[k], want.linear)
        assert _bits(got.angular[k], want.angular)


# ------------------------------------------------------------ Algorithm 1
#: Algorithm 1 before the fast step (ec0de31), step 0.05 N: (params, direction, α_max,
#: energy, energy_paper, mode, steps).
PINNED = [
    ({}, (-0.7071067811865476, -0.7071067811865476, 0.0),
     1.0000000000000002, 0.0030606661041569457, -0.18752759628188903, "slip", 218),
    ({"weight": False}, (-1.0, 0.0, 0.0),
     8.649999999999988, 0.39945583318861827, 0.4269757783582358, "slip", 174),
    ({"kp": 0.3, "contact_angle": -0.39269908169872414}, (0.3, -0.2, 0.05),
     0.0, 0.0, 0.0, "base_load_not_held", 135),
    ({"kp": 0.5, "contact_angle": -0.2, "compliance": 8.2e-3}, (0.3, -0.2, 0.05),
     0.15000000000000002, 0.0005751062922746683, -0.024430349142508717, "slip", 201),
    ({}, (0.3, -0.2, 0.05),
     0.49999999999999994, 0.0015419028263566855, -0.07239942742648864, "slip", 208),
]  # fmt: skip


def _direction(d: tuple[float, float, float]) -> np.ndarray:
    d6 = np.zeros(6)
    d6[[0, 1, 5]] = d
    return d6 / np.linalg.norm(d6)


@pytest.mark.parametrize("case", PINNED, ids=[str(i) for i in range(len(PINNED))])
def test_algorithm_1_gives_the_numbers_of_before_bit_for_bit(case: tuple) -> None:
    params, d, alpha, energy, energy_paper, mode, steps = case
    solver = IncrementalSolver(
        ex.build_paper_grasp(params), IncrementalOptions.parse({"step": 0.05})
    )
    res = solver.solve(_direction(d))
    assert res.alpha_max == alpha and res.energy == energy
    assert res.energy_paper == energy_paper and res.mode == mode
    assert res.diagnostics["steps"] == steps


@pytest.mark.parametrize("d", [(1.0, 0.0, 0.0), (0.6, -0.8, 0.0), (0.3, -0.2, 0.05)])
def test_line_16_energy_is_the_rotation_vector_sum_of_the_path(d: tuple) -> None:
    """energy_paper = Σ Xoᵀ δW over the path, Xo with SciPy's rotation vector: the same
    sum, bit for bit, whether or not the step needs the rotation vector."""
    grasp = ex.build_paper_grasp({"weight": False})
    res = IncrementalSolver(grasp, IncrementalOptions.parse({"step": 0.1})).solve(_direction(d))
    basis = grasp.space.object_basis
    sd = 0.1 * res.direction
    total = 0.0
    for pose in res.path_pose[1:]:
        xo = np.concatenate([pose[:3, 3], Rotation.from_matrix(pose[:3, :3]).as_rotvec()])
        total += float((basis.T @ xo) @ sd)
    assert total == res.energy_paper


def test_the_stiffness_check_runs_once_and_raises_the_same_error_every_time() -> None:
    grasp = cs.paper_grasp()
    calls = []
    original = type(grasp).check_contact_stiffness

    def counting(self, what):  # type: ignore[no-untyped-def]
        calls.append(what)
        raise DegenerateGraspError("stiffness: made up for the test")

    solver = IncrementalSolver(grasp, IncrementalOptions.parse({}))
    try:
        type(grasp).check_contact_stiffness = counting  # type: ignore[method-assign]
        messages = []
        for _ in range(3):
            with pytest.raises(DegenerateGraspError) as info:
                solver.solve(_direction((1.0, 0.0, 0.0)))
            messages.append(str(info.value))
    finally:
        type(grasp).check_contact_stiffness = original  # type: ignore[method-assign]
    assert calls == ["incremental"] and len(set(messages)) == 1


# ------------------------------------------------------------ gain-only copies
def _fields_equal(a, b) -> bool:  # type: ignore[no-untyped-def]
    for f in dataclasses.fields(a):
        x, y = getattr(a, f.name), getattr(b, f.name)
        if isinstance(x, np.ndarray):
            if not _bits(x, y):
                return False
        elif x != y:
            return False
    return True


@pytest.mark.parametrize("kp", [0.02, 0.7, 5.0, 2000.0])
def test_replacing_the_gains_is_dataclasses_replace_field_for_field(kp: float) -> None:
    base = cs.paper_grasp(weight=True)
    fast = base.replace(gains=np.full(base.hand.nv, kp))
    slow = dataclasses.replace(base, gains=np.full(base.hand.nv, kp))
    assert _fields_equal(fast, slow) and fast is not base and fast != base
    assert not fast.gains.flags.writeable
    for name in ("grasp_map", "hand_jacobian", "contact_compliance", "contact_stiffness"):
        assert _bits(getattr(fast, name)(), getattr(slow, name)()), name
    # the kept geometry is not shared with callers: changing a returned array is harmless
    g = fast.grasp_map()
    g[:] = 0.0
    assert _bits(fast.grasp_map(), slow.grasp_map())


def test_replacing_the_gains_checks_them_as_before() -> None:
    base = cs.paper_grasp()
    for bad in (np.zeros(base.hand.nv), np.full(base.hand.nv, np.nan), np.ones(2)):
        with pytest.raises(InputError) as fast:
            base.replace(gains=bad)
        with pytest.raises(InputError) as slow:
            dataclasses.replace(base, gains=bad)
        assert str(fast.value) == str(slow.value)


def test_a_parameterised_gain_sweep_keeps_the_contacts_and_builds_the_same_grasps() -> None:
    base = cs.paper_grasp(kp=5.0, weight=True)
    build = Parameterisation(base, ("gain", "contact.finger1_tip.angle"))
    plain = Parameterisation(base, ("gain", "contact.finger1_tip.angle"))
    for kp, angle in ((0.3, 0.0), (1.1, -0.2), (0.02, 0.1)):
        g = build.apply([kp, angle])
        ref = dataclasses.replace(plain.apply([5.0, angle]), gains=np.full(base.hand.nv, kp))
        assert _fields_equal(g, ref)


# ------------------------------------------------------------ figure jobs
def test_figure_jobs_need_every_part_and_keep_the_file_order(tmp_path: Path) -> None:
    jobs = FigureJobs(tmp_path, SerialExecutor())
    with pytest.raises(InputError, match="no data for the figures"):
        jobs.names()
    assert list(FIGURE_NEEDS) == ["fig4", "rings", "trajectory", "sensitivity"]


# ------------------------------------------------------------ one draw per PNG
def _png(fig, tight: bool) -> np.ndarray:  # type: ignore[no-untyped-def]
    import io

    from PIL import Image

    from pingrasp.viz import plots

    buffer = io.BytesIO()
    if tight:
        fig.savefig(buffer, format="png", dpi=120, bbox_inches="tight")
    else:
        assert plots._save_cropped(fig, buffer, 120)
    return np.asarray(Image.open(io.BytesIO(buffer.getvalue())).convert("RGB")).astype(int)


def test_the_png_drawn_once_is_savefigs_tight_png(tmp_path: Path) -> None:
    """Same size and content as ``savefig(bbox_inches="tight")``; edges may move by the
    sub-pixel offset of the box."""
    from pingrasp.viz import plots

    fig = plots.new_figure(6, 4)
    ax = fig.subplots()
    ax.plot([0, 1, 2], [0, 1, 4], label="a line")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [N]")
    ax.set_title("a title")
    ax.legend()
    fig.subplots_adjust(bottom=0.2, left=0.15)  # the padded box inside the figure
    once, twice = _png(fig, False), _png(fig, True)
    assert once.shape == twice.shape
    assert np.mean(np.abs(once - twice)) < 2.0  # of 255: anti-aliased edges only
    written = plots.save(fig, tmp_path / "a.png")
    assert written.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_a_box_outside_the_figure_falls_back_to_savefig(tmp_path: Path) -> None:
    import io

    from pingrasp.viz import plots

    fig = plots.new_figure(4, 3)
    ax = fig.subplots()
    ax.plot([0, 1], [0, 1])
    fig.text(1.2, 0.5, "outside the figure")  # the tight box reaches beyond the canvas
    assert not plots._save_cropped(fig, io.BytesIO(), 120)
    saved = plots.save(fig, tmp_path / "b.png").read_bytes()
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=120, bbox_inches="tight")
    assert saved == buffer.getvalue()
