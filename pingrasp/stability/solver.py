"""The solvers behind one entry point: a method name and a grasp → the largest disturbances.

:func:`max_disturbance` (one direction) and :func:`analyse` (several, the base load settled
once) dispatch on the method name (:data:`METHODS`); :func:`direction_6d` reads a user
direction and :func:`default_directions` gives the default ones.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..exceptions import InputError
from ..model.grasp import Grasp
from ..model.spatial import safe_unit
from .equilibrium import EquilibriumSolver, solve_equilibrium
from .incremental import solve_incremental
from .linear import solve_linear
from .result import StabilityResult

Array = NDArray[np.float64]

METHODS: dict[str, Callable[..., StabilityResult]] = {
    "equilibrium": solve_equilibrium,
    "incremental": solve_incremental,
    "linear": solve_linear,
}

__all__ = ["METHODS", "analyse", "default_directions", "direction_6d", "max_disturbance"]


def direction_6d(grasp: Grasp, direction: ArrayLike, field: str = "direction") -> Array:
    """A user direction as a unit 6D world wrench direction ``(f, m)``.

    Args:
        grasp: the grasp (its space gives the meaning of reduced components).
        direction: planar ``(Fx, Fy, Mz)``, spatial ``(Fx, Fy, Fz, Mx, My, Mz)``, or the
            components of the free object motions; normalised to Euclidean norm 1.
        field: field name used in error messages.

    Raises:
        InputError: wrong size, NaN/inf, zero norm, or a component the grasp holds fixed.
    """
    try:
        arr = np.asarray(direction, dtype=float)
    except (TypeError, ValueError):
        raise InputError(field, f"expected numbers, got {direction!r}") from None
    space = grasp.space
    if arr.ndim != 1 or arr.shape[0] not in (space.n_object, 6):
        raise InputError(
            field,
            f"expected {space.n_object} components {space.dof_names} (or 6), got shape {arr.shape}",
        )
    if not np.all(np.isfinite(arr)):
        raise InputError(field, "components must be finite (no NaN or inf)")
    d6 = space.embed_wrench(arr, field)
    fixed = [i for i in range(6) if i not in space.object_dofs]
    if np.any(np.abs(d6[fixed]) > 0):
        raise InputError(field, f"components outside the analysed motions {space.dof_names}")
    unit = safe_unit(d6)  # scaled first: (1e155, 0, 0) is (1, 0, 0), not a zero vector
    if unit is None:
        raise InputError(field, "a direction must have a non-zero norm")
    return unit


def max_disturbance(
    grasp: Grasp, direction: ArrayLike, method: str = "equilibrium", **options: Any
) -> StabilityResult:
    """Largest disturbance wrench magnitude the grasp holds along ``direction``.

    The base load (weight) acts first and the grasp settles under it; then the external
    wrench ``W₀ + α d`` grows from α = 0. The result gives ``alpha_max`` [N], the wrench,
    the displacement and energy from the settled state, the state at the limit and why it
    is the limit (MODEL.md, "Loading and the limit").

    Args:
        grasp: the grasp.
        direction: wrench direction (see :func:`direction_6d`), normalised.
        method: ``"equilibrium"`` (default), ``"incremental"`` or ``"linear"``.
        **options: solver options (equilibrium: :class:`EquilibriumOptions`; incremental:
            ``step`` [N], ``alpha_limit``; linear: ``alpha_limit``).

    Raises:
        InputError: bad direction, method or option.
        DegenerateGraspError: some object motion is unresisted.
        SolverError: the continuation could not converge (the message says where).
    """
    if method not in METHODS:
        from ..exceptions import UnknownNameError

        raise UnknownNameError("method", method, list(METHODS), what="method")
    return METHODS[method](grasp, direction_6d(grasp, direction), **options)


def analyse(
    grasp: Grasp,
    directions: Iterable[ArrayLike] | None = None,
    method: str = "equilibrium",
    **options: Any,
) -> list[StabilityResult]:
    """:func:`max_disturbance` for each direction (default: :func:`default_directions`)."""
    dirs: Sequence[ArrayLike] = (
        list(directions) if directions is not None else default_directions(grasp)
    )
    if method == "equilibrium":
        solver = EquilibriumSolver(grasp, **options)  # settles the base load once
        return [solver.solve(direction_6d(grasp, d)) for d in dirs]
    if method == "incremental":
        settled: dict[float, Any] = {}  # Algorithm 1 also settles the base load once
        return [
            solve_incremental(grasp, direction_6d(grasp, d), settled=settled, **options)
            for d in dirs
        ]
    return [max_disturbance(grasp, d, method, **options) for d in dirs]


def default_directions(grasp: Grasp) -> list[Array]:
    """Planar: 8 in-plane force directions; spatial: ±x, ±y, ±z forces."""
    if grasp.space.is_planar:
        ang = np.arange(8) * np.pi / 4
        return [np.array([np.cos(a), np.sin(a), 0.0]) for a in ang]
    out = []
    for axis in range(3):
        for sign in (1.0, -1.0):
            d = np.zeros(6)
            d[axis] = sign
            out.append(d)
    return out
