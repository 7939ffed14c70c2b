"""Reproduction of the paper's case study (Section IV): ``pingrasp paper``.

:mod:`~pingrasp.paper.casestudy` (the paper's hand, object and grasp),
:mod:`~pingrasp.paper.experiments` (the computation: tables, sweeps, rings, sensitivity),
:mod:`~pingrasp.paper.figures` (the PNG figures), :mod:`~pingrasp.paper.report` (the
Markdown report and its generated discussion) and :mod:`~pingrasp.paper.reproduce`
(:func:`main`: compute and write everything). See ``docs/paper.md``.
"""

from __future__ import annotations

from .experiments import PAPER_TABLE_II, Settings, build_paper_grasp, run
from .reproduce import main

__all__ = ["PAPER_TABLE_II", "Settings", "build_paper_grasp", "main", "run"]
