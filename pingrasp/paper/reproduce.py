"""``pingrasp paper``: compute the case study, write its tables, figures and report.

:func:`main` runs :func:`pingrasp.paper.experiments.run_all` on a process pool: every
sweep, the critical gains, the reach limit and the tip-radius study
(:mod:`pingrasp.paper.tip_radius_study`: the radii ``RADII``, or ``QUICK_RADII`` with
``--quick``) and the soft-finger section at the same time; each PNG figure is drawn on the
same pool as soon as the parts it shows are done; then it writes ``DIR/report.md``,
``DIR/results.json`` and ``DIR/tables/*.csv``.
"""

from __future__ import annotations

import csv
import io
import json
import os
import time
from concurrent.futures import Executor
from pathlib import Path
from typing import Any

from ..design.executors import SerialExecutor, process_pool
from ..design.sweep import SweepResult
from ..exceptions import InputError
from ..io.atomic import atomic_write_text, make_folder
from .experiments import Settings, jsonable, run_all
from .figures import FigureJobs
from .report import discussion, render_report
from .tip_radius_study import QUICK_RADII, RADII, as_dicts, soft_finger_section


def _write_csv(path: Path, result: SweepResult) -> None:
    rows = result.table()
    if not rows:
        return
    make_folder(path.parent, "--out")
    buffer = io.StringIO(newline="")
    writer = csv.DictWriter(buffer, fieldnames=list(rows[0]))
    writer.writeheader()
    for row in rows:
        writer.writerow({k: json.dumps(v) if isinstance(v, list) else v for k, v in row.items()})
    atomic_write_text(path, buffer.getvalue(), "--out")


def _soft_finger_job(quick: bool) -> tuple[dict[str, Any], float]:
    """:func:`soft_finger_section` and its time [s] (a pool job)."""
    t0 = time.perf_counter()
    return soft_finger_section(quick), time.perf_counter() - t0


def main(out: Path, quick: bool = False, jobs: int | None = None) -> int:
    """Regenerate Section IV into ``out`` (report.md, results.json, PNG figures).

    Args:
        out: output folder (created).
        quick: coarse grids (under a minute on 2 cores) instead of the full run.
        jobs: worker processes (default: ``os.cpu_count()``; 1 runs serially).

    Returns:
        0 on success.
    """
    start = time.perf_counter()
    out = Path(out)
    make_folder(out, "--out")
    if jobs is not None and not (isinstance(jobs, int) and jobs >= 1):
        raise InputError("jobs", f"expected a positive number of processes, got {jobs!r}")
    settings = Settings.coarse() if quick else Settings.full()
    executor: Executor = SerialExecutor() if jobs == 1 else process_pool(jobs or os.cpu_count())
    radii = QUICK_RADII if quick else RADII
    pool = None if isinstance(executor, SerialExecutor) else executor
    figures = FigureJobs(out, pool)
    try:
        # the soft-finger counterpart on a 3D grasp (issue 19), on the pool beside the rest
        soft = executor.submit(_soft_finger_job, quick)
        # the tip-radius rows run on the pool beside the sweeps, and each figure starts as
        # soon as the parts it draws are done (issue 12)
        results, sweeps, tip_rows = run_all(settings, executor, radii, figures.ready)
        results["tip_radius"] = {"radii": list(radii), "rows": as_dicts(tip_rows)}
        results["figures"] = figures.names()
        results["timing"]["figures"] = time.perf_counter() - (figures.start or start)
        results["soft_finger"], results["timing"]["soft_finger"] = soft.result()
    finally:
        executor.shutdown(wait=True, cancel_futures=True)
    tables = out / "tables"
    for group in ("fig4", "rings", "sensitivity"):
        for method, res in sweeps[group].items():
            _write_csv(tables / f"{group}_{method}.csv", res)
    for res in sweeps["table_I"]:
        _write_csv(tables / f"table_I_{res.method}.csv", res)
    results["timing"]["total"] = time.perf_counter() - start
    data = jsonable(results)  # what results.json holds: the report is made from it only
    data["discussion"] = discussion(data)
    atomic_write_text(out / "results.json", json.dumps(data, indent=1, allow_nan=False), "--out")
    atomic_write_text(out / "report.md", render_report(data), "--out")
    print(f"pingrasp paper: wrote {out / 'report.md'} in {results['timing']['total']:.1f} s")
    return 0
