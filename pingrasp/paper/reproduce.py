"""``pingrasp paper``: compute the case study, write its tables, figures and report.

:func:`main` runs :func:`pingrasp.paper.experiments.run` on a process pool, then the
tip-radius study (:mod:`pingrasp.paper.tip_radius_study`: the radii ``RADII``, or
``QUICK_RADII`` with ``--quick``), and writes ``DIR/report.md``, ``DIR/results.json``,
the PNG figures and ``DIR/tables/*.csv``.
"""

from __future__ import annotations

import csv
import json
import os
import time
from concurrent.futures import Executor, ProcessPoolExecutor
from pathlib import Path

from ..design.executors import SerialExecutor
from ..design.sweep import SweepResult
from ..exceptions import InputError
from .experiments import Settings, jsonable, run
from .figures import make_figures
from .report import discussion, render_report
from .tip_radius_study import QUICK_RADII, RADII, as_dicts, tip_radius_study


def _write_csv(path: Path, result: SweepResult) -> None:
    rows = result.table()
    if not rows:
        return
    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open("w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=list(rows[0]))
        writer.writeheader()
        for row in rows:
            writer.writerow(
                {k: json.dumps(v) if isinstance(v, list) else v for k, v in row.items()}
            )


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
    out.mkdir(parents=True, exist_ok=True)
    if jobs is not None and not (isinstance(jobs, int) and jobs >= 1):
        raise InputError("jobs", f"expected a positive number of processes, got {jobs!r}")
    settings = Settings.coarse() if quick else Settings.full()
    executor: Executor = (
        SerialExecutor() if jobs == 1 else ProcessPoolExecutor(max_workers=jobs or os.cpu_count())
    )
    try:
        results, sweeps = run(settings, executor)
    finally:
        executor.shutdown(wait=True, cancel_futures=True)
    t0 = time.perf_counter()
    radii = QUICK_RADII if quick else RADII
    results["tip_radius"] = {"radii": list(radii), "rows": as_dicts(tip_radius_study(radii))}
    results["timing"]["tip_radius"] = time.perf_counter() - t0
    tables = out / "tables"
    for group in ("fig4", "rings", "sensitivity"):
        for method, res in sweeps[group].items():
            _write_csv(tables / f"{group}_{method}.csv", res)
    for res in sweeps["table_I"]:
        _write_csv(tables / f"table_I_{res.method}.csv", res)
    t0 = time.perf_counter()
    results["figures"] = make_figures(results, sweeps, out)
    results["timing"]["figures"] = time.perf_counter() - t0
    results["timing"]["total"] = time.perf_counter() - start
    data = jsonable(results)  # what results.json holds: the report is made from it only
    data["discussion"] = discussion(data)
    (out / "results.json").write_text(json.dumps(data, indent=1, allow_nan=False))
    (out / "report.md").write_text(render_report(data))
    print(f"pingrasp paper: wrote {out / 'report.md'} in {results['timing']['total']:.1f} s")
    return 0
