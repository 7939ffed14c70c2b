"""The design layer: tasks, sweepable parameters, designs of experiments, sweeps, optimiser.

:mod:`~pingrasp.design.task` (a manipulation task), :mod:`~pingrasp.design.task_file`
(task files), :mod:`~pingrasp.design.parameters` (a parameter vector → a grasp),
:mod:`~pingrasp.design.designs` (grids and quasi-random samples),
:mod:`~pingrasp.design.executors`, :mod:`~pingrasp.design.sweep` and
:mod:`~pingrasp.design.optimise`. See ``docs/selection.md``.
"""
