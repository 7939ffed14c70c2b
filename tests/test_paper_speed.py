"""The shortcuts of ``pingrasp paper`` (issue 12) give the numbers of the plain path.

Each fast path is compared with the computation it replaces: bit for bit (``==`` on
floats and arrays), since every shortcut only skips recomputing something already known.
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence

import numpy as np
import pytest

from pingrasp.exceptions import IKError
from pingrasp.io.sweep_store import SweepRow
from pingrasp.model.grasp import Grasp
from pingrasp.model.objects import Disc, Pose
from pingrasp.paper import casestudy as cs
from pingrasp.paper import experiments as ex


def _plain_paper_grasp(kp: float, angle: float, weight: bool, compliance: float = 0.0) -> Grasp:
    """casestudy.paper_grasp as it was written before the caches: IK inside the build."""
    hand = ex.shared_hand()
    common = dict(
        gains=kp,
        mu=1.0,
        compliance=compliance,
        mass=cs.PAPER_MASS,
        gravity=[0.0, -cs.GRAVITY, 0.0] if weight else None,
    )
    grasp = Grasp.from_contact_points(
        hand,
        Disc(cs.PAPER_RADIUS),
        Pose(cs.PAPER_CENTRE, np.eye(3)),
        {cs.PAPER_FINGERS[0]: [angle], cs.PAPER_FINGERS[1]: [math.pi]},
        q_start=cs.PAPER_Q,
        **common,
    )
    return grasp.replace(contacts=cs._aim_along_chord(grasp, 5.0), name="paper")


def _rows(rows: Sequence[SweepRow]) -> list[str]:
    """Rows as JSON text: float for float, NaN equal to NaN (it is not with ``==``)."""
    return [json.dumps(r.to_dict(), sort_keys=True) for r in rows]


def _same_grasp(a: Grasp, b: Grasp) -> None:
    assert np.array_equal(a.q, b.q)
    assert np.array_equal(a.gains, b.gains)
    assert np.array_equal(a.base_load, b.base_load)
    assert a.mass == b.mass and a.name == b.name and a.cone == b.cone
    assert a.contacts == b.contacts  # value equality of every field (arrays with ==)
    for ca, cb in zip(a.contacts, b.contacts, strict=True):
        for name in ("point", "frame", "local_point", "compliance", "preload"):
            assert np.array_equal(getattr(ca, name), getattr(cb, name)), name


@pytest.mark.parametrize("weight", [False, True])
def test_cached_builds_equal_the_plain_build_bit_for_bit(weight: bool) -> None:
    # two kp at each angle: the second build comes from the IK and geometry caches
    for angle in (-0.6, -math.pi / 8, 0.0, 0.1, 0.2):
        for kp in (0.3, 1.7, 0.3):
            fast = ex.build_paper_grasp({"kp": kp, "contact_angle": angle, "weight": weight})
            plain = (
                cs.paper_grasp(kp=kp, weight=weight)  # angle 0: the paper's q, no IK
                if angle == 0.0
                else _plain_paper_grasp(kp, angle, weight)
            )
            _same_grasp(fast, plain)
    fast = ex.build_paper_grasp({"compliance": 2e-3, "weight": weight})
    _same_grasp(fast, cs.paper_grasp(compliance=2e-3, weight=weight))


def test_an_unreachable_angle_raises_the_same_error_from_the_cache() -> None:
    with pytest.raises(IKError) as plain:
        _plain_paper_grasp(1.0, 0.9, True)
    for _ in range(2):  # the second time from the cache
        with pytest.raises(IKError) as fast:
            ex.build_paper_grasp({"kp": 1.0, "contact_angle": 0.9})
        assert str(fast.value) == str(plain.value)


def test_grouped_chunks_give_the_same_rows() -> None:
    # points handed out by contact angle (one IK per angle and worker): same rows, same order
    from pingrasp.design.executors import SerialExecutor
    from pingrasp.design.parameters import Parameterisation
    from pingrasp.design.sweep import sweep
    from pingrasp.exceptions import InputError

    build = Parameterisation(cs.paper_grasp(weight=False), ["gain", "contact.finger1_tip.angle"])
    grid = {"gain": [0.5, 2.0, 5.0], "contact.finger1_tip.angle": [-0.3, 0.0, 0.2]}
    dirs = cs.TASK_DIRECTIONS[:2]
    common = dict(executor=SerialExecutor(), chunksize=2, progress=False)
    plain = sweep(build, grid, dirs, "linear", **common, group_by=())
    grouped = sweep(build, grid, dirs, "linear", **common)  # default: by the contact angle
    assert _rows(plain.rows) == _rows(grouped.rows)
    with pytest.raises(InputError, match="group_by"):
        sweep(build, grid, dirs, "linear", **common, group_by=("kp",))


def test_chunks_keep_a_group_whole_unless_it_is_over_twice_the_size() -> None:
    # a group split between two chunks can land in two workers, each paying its IK
    from pingrasp.design.sweep import _chunks

    items = [(i, g) for i, g in enumerate([0] * 100 + [1] * 3 + [2] * 2 + [3] * 200 + [4])]
    chunks = [list(c) for c in _chunks(items, 64, key=lambda ig: ig[1])]
    assert [x for c in chunks for x in c] == items  # every item once, in order
    groups = [sorted({g for _, g in c}) for c in chunks]
    # 100 <= 2 * 64: whole; 3 + 2 packed; 200 > 128: split into ceil(200 / 64) = 4 of its own
    assert groups == [[0], [1, 2], [3], [3], [3], [3], [4]]
    assert [len(c) for c in chunks] == [100, 5, 50, 50, 50, 50, 1]
    plain = [list(c) for c in _chunks(items, 64)]  # no key: pieces of 64 as before
    assert [len(c) for c in plain] == [64, 64, 64, 64, 50]


@pytest.mark.slow
def test_parts_at_once_on_a_pool_equal_the_serial_run() -> None:
    """run_all on a 2-worker pool (sweeps driven by threads, jobs interleaved) gives the
    serial run's results exactly (tiny grids; the timings differ)."""
    from pingrasp.design.executors import SerialExecutor, process_pool

    settings = ex.Settings(
        quick=True,
        table_step=0.1,
        fig4_grid=(3, 3),
        fig4_no_weight_grid=(2, 2),
        fig4_incremental_grid=(2, 2),
        fig4_incremental_step=0.25,
        ring=8,
        ring_incremental_step=0.25,
        compliances_mm=(0.0,),
        sensitivity_step=0.25,
    )
    radii = (0.0, 1e-3)
    serial = ex.run_all(settings, SerialExecutor(), radii)
    pool = process_pool(2)
    try:
        parallel = ex.run_all(settings, pool, radii)
    finally:
        pool.shutdown()
    for r in (serial[0], parallel[0]):
        r.pop("timing")
        r.pop("machine")
        for f4 in r["fig4"].values():
            f4.pop("elapsed_s")
    assert json.dumps(ex.jsonable(serial[0])) == json.dumps(ex.jsonable(parallel[0]))
    assert serial[2] == parallel[2]  # the tip-radius rows
    for group in ("fig4", "rings", "sensitivity"):
        for key, res in serial[1][group].items():
            assert _rows(res.rows) == _rows(parallel[1][group][key].rows)
