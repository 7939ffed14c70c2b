"""The same sweep on a process pool, serially and on a Dask cluster: identical rows."""

from __future__ import annotations

from collections.abc import Iterator
from concurrent.futures import Executor, ProcessPoolExecutor
from typing import Any

import pytest

from pingrasp.design.designs import Design
from pingrasp.design.executors import SerialExecutor, executor_workers
from pingrasp.design.parameters import Parameterisation
from pingrasp.design.sweep import DEFAULT_FALLBACKS, sweep
from pingrasp.paper import casestudy as cs

#: Starts a Dask LocalCluster and a process pool.
pytestmark = pytest.mark.slow

distributed = pytest.importorskip(
    "distributed",
    reason="the Dask test needs the distributed package (pip install distributed, or the "
    "pingrasp[dask] extra)",
)

# the paper's hand with its weight: a grid over kp and α_Xc1 that has points that hold,
# points that fail at rest and unreachable points (α_Xc1 = 0.5 rad)
BUILD = Parameterisation(cs.paper_grasp(weight=True), ["gain", "contact.finger1_tip.angle"])
DESIGN = Design.grid({"gain": [1.0, 4.0, 8.0], "contact.finger1_tip.angle": [-0.2, 0.1, 0.5]})


def _run(executor: Executor, chunksize: int | None) -> list[dict[str, Any]]:
    res = sweep(
        BUILD,
        DESIGN,
        cs.TASK_DIRECTIONS,
        "equilibrium",
        0.7,
        executor,
        chunksize,
        fallback_options=DEFAULT_FALLBACKS["equilibrium"],
        progress=False,
    )
    return res.table()


@pytest.fixture(scope="module")
def dask_executor() -> Iterator[Executor]:
    cluster = distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
    )
    client = distributed.Client(cluster)
    try:
        yield client.get_executor()
    finally:
        client.close()
        cluster.close()


def test_identical_rows_on_pool_serial_and_dask(dask_executor: Executor) -> None:
    serial = _run(SerialExecutor(), None)
    with ProcessPoolExecutor(2) as pool:
        pooled = _run(pool, 2)
    on_dask = _run(dask_executor, 3)
    on_dask_single = _run(dask_executor, 1)
    # exact equality (dicts, NaN as None): the same deterministic computation wherever
    # and however chunked it runs
    assert pooled == serial
    assert on_dask == serial
    assert on_dask_single == serial
    modes = {r["mode"] for r in serial}
    assert "unreachable" in modes and modes & {"slip", "instability"}
    assert executor_workers(dask_executor) == 2  # chunk sizing sees the cluster's threads


def test_robustness_on_dask_equals_serial(dask_executor: Executor) -> None:
    """Issue 18: the robustness sampling runs on the Dask executor like a sweep."""
    from pingrasp.design.robust import robustness

    grasp = cs.paper_grasp(weight=False)
    spec = ["mu=uniform(0.9,1.1)", "gain=lognormal(5,0.05)"]
    dirs = cs.TASK_DIRECTIONS[:2]
    serial = robustness(grasp, spec, dirs, 6.0, 8, executor=SerialExecutor(), first_order=False)
    dask = robustness(grasp, spec, dirs, 6.0, 8, executor=dask_executor, first_order=False)
    for a, b in zip(serial.directions, dask.directions, strict=True):
        assert (a.alpha == b.alpha).all()
        assert a.probability == b.probability
