"""Stability analysis: the largest disturbance a grasp tolerates along a direction.

Three solvers share one answer format (:class:`StabilityResult`):

- ``"equilibrium"`` (default): exact large-displacement equilibria by continuation, the
  limit located to a relative tolerance (slip, separation, fold, joint limit);
- ``"incremental"``: the paper's Algorithm 1 (fixed steps, IK, Kc updated each step);
- ``"linear"``: the first-order model in closed form.

:mod:`~pingrasp.stability.solver` is the one entry point (a method name → a solver);
:mod:`~pingrasp.stability.energy` adds Tsuji's minimum destabilising energy.
"""

from __future__ import annotations

from .energy import MinEnergyResult, min_destabilising_energy, work_along_path
from .equilibrium import EquilibriumOptions, EquilibriumSolver
from .incremental import IncrementalOptions, solve_grasps
from .linear import LinearOptions, linear_limits
from .options import SolverOptions
from .result import MODE_DESCRIPTIONS, Method, Mode, StabilityResult
from .solver import (
    METHODS,
    OPTIONS,
    Solver,
    analyse,
    default_directions,
    direction_6d,
    make_solver,
    max_disturbance,
    parse_options,
)

__all__ = [
    "METHODS",
    "MODE_DESCRIPTIONS",
    "OPTIONS",
    "EquilibriumOptions",
    "EquilibriumSolver",
    "IncrementalOptions",
    "LinearOptions",
    "Method",
    "MinEnergyResult",
    "Mode",
    "Solver",
    "SolverOptions",
    "StabilityResult",
    "analyse",
    "default_directions",
    "direction_6d",
    "linear_limits",
    "make_solver",
    "max_disturbance",
    "min_destabilising_energy",
    "parse_options",
    "solve_grasps",
    "work_along_path",
]
