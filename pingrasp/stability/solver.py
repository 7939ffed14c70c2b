"""The one solver protocol: a grasp and a method name → a solver of ``solve(direction)``.

:func:`make_solver` validates the options once (one options class per method, see
:mod:`pingrasp.stability.options`) and returns a :class:`Solver` for one grasp. Its
:meth:`Solver.solve` takes any user direction and returns the largest disturbance along
it; the work that does not depend on the direction (the rest-state check and the settling
under the base load) is done on the first call and shared by the next ones.
:func:`max_disturbance` (one direction) and :func:`analyse` (several) are the same in one
call. :func:`direction_6d` reads a user direction, :func:`default_directions` gives the
default ones. Every caller (sweeps, the optimiser, the energies, the viewer, the CLI) goes
through :func:`make_solver`.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..constants import METHODS
from ..exceptions import InputError, UnknownNameError
from ..model.grasp import Grasp
from ..model.spatial import safe_unit
from .equilibrium import EquilibriumOptions, EquilibriumSolver
from .incremental import IncrementalOptions, IncrementalSolver
from .linear import LinearOptions, LinearSolver
from .options import SolverOptions
from .result import StabilityResult

Array = NDArray[np.float64]

__all__ = [
    "METHODS",
    "OPTIONS",
    "Solver",
    "analyse",
    "default_directions",
    "direction_6d",
    "make_solver",
    "max_disturbance",
    "parse_options",
]


class _Engine(Protocol):
    """What each method implements: one grasp, unit 6D directions."""

    def solve(self, direction: Array) -> StabilityResult: ...


@dataclass(frozen=True)
class _Method:
    options: type[SolverOptions]
    engine: Callable[[Grasp, Any], _Engine]


_METHODS: dict[str, _Method] = {
    "equilibrium": _Method(EquilibriumOptions, EquilibriumSolver),
    "incremental": _Method(IncrementalOptions, IncrementalSolver),
    "linear": _Method(LinearOptions, LinearSolver),
}
assert tuple(_METHODS) == METHODS

#: The options class of each method: method name -> :class:`SolverOptions` subclass.
OPTIONS: Mapping[str, type[SolverOptions]] = {m: spec.options for m, spec in _METHODS.items()}


def _method(method: str) -> _Method:
    if method not in _METHODS:
        raise UnknownNameError("method", method, list(_METHODS), what="method")
    return _METHODS[method]


def parse_options(
    method: str,
    values: Mapping[str, Any],
    prefix: str = "options.",
    base: SolverOptions | None = None,
) -> SolverOptions:
    """The validated options of ``method`` (see :meth:`SolverOptions.parse`).

    Raises:
        UnknownNameError: an unknown method or option.
        InputError: a bad value (the field is ``prefix + name``).
    """
    return _method(method).options.parse(values, prefix=prefix, base=base)


class Solver:
    """A stability solver for one grasp and one method (build it with :func:`make_solver`).

    Attributes:
        grasp: the grasp.
        method: ``"equilibrium"``, ``"incremental"`` or ``"linear"``.
        options: the validated options.
    """

    def __init__(self, grasp: Grasp, method: str, options: SolverOptions) -> None:
        self.grasp = grasp
        self.method = method
        self.options = options
        self._engine = _method(method).engine(grasp, options)

    def prepare(self) -> None:
        """Do now what does not depend on the direction (the first :meth:`solve` does it).

        Raises:
            SolverError: the equilibrium method cannot settle the base load.
        """
        prepare = getattr(self._engine, "prepare", None)
        if prepare is not None:
            prepare()

    def solve(self, direction: ArrayLike, field: str = "direction") -> StabilityResult:
        """Largest disturbance along ``direction`` (see :func:`direction_6d`).

        Raises:
            InputError: a bad direction (named ``field``).
            DegenerateGraspError: some object motion is unresisted.
            SolverError: the continuation could not converge (the message says where).
        """
        return self._engine.solve(direction_6d(self.grasp, direction, field))

    @property
    def batched(self) -> bool:
        """Whether :meth:`solve_many` computes its directions together (Algorithm 1)."""
        return hasattr(self._engine, "solve_many")

    def solve_many(
        self, directions: Iterable[ArrayLike], field: str = "direction"
    ) -> list[StabilityResult]:
        """:meth:`solve` for each of ``directions``: the same results.

        Algorithm 1 runs them together (:attr:`batched`); the other methods one by one.

        Raises:
            InputError: a bad direction (named ``field[i]``).
            DegenerateGraspError, SolverError: as :meth:`solve`.
        """
        dirs = [direction_6d(self.grasp, d, f"{field}[{i}]") for i, d in enumerate(directions)]
        many = getattr(self._engine, "solve_many", None)
        if many is not None and dirs:
            return list(many(np.array(dirs)))
        return [self._engine.solve(d) for d in dirs]


def make_solver(
    grasp: Grasp,
    method: str = "equilibrium",
    options: SolverOptions | None = None,
    **kwargs: Any,
) -> Solver:
    """The solver of ``method`` for ``grasp``, its options validated once.

    Args:
        grasp: the grasp.
        method: ``"equilibrium"`` (default), ``"incremental"`` or ``"linear"``.
        options: validated options of that method (e.g. a grasp file's
            :meth:`~pingrasp.io.grasp_reader.GraspFile.solver_options`); None: the defaults.
        **kwargs: option values on top of ``options`` (names and ranges: the fields of
            :class:`~pingrasp.stability.equilibrium.EquilibriumOptions`,
            :class:`~pingrasp.stability.incremental.IncrementalOptions`,
            :class:`~pingrasp.stability.linear.LinearOptions`).

    Raises:
        UnknownNameError: an unknown method or option.
        InputError: a bad option value (the field says where it was given).
    """
    spec = _method(method)
    if options is not None and not isinstance(options, spec.options):
        raise InputError(
            "options",
            f"expected {spec.options.__name__} for method '{method}', got {type(options).__name__}",
        )
    opts = (
        options if options is not None and not kwargs else spec.options.parse(kwargs, base=options)
    )
    return Solver(grasp, method, opts)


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
    key = (space, arr.shape, arr.tobytes())
    known = _UNIT_DIRECTIONS.get(key)
    if known is not None:  # (a sweep asks for the same few directions at every point)
        return known.copy()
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
    if len(_UNIT_DIRECTIONS) >= _UNIT_DIRECTIONS_KEPT:
        _UNIT_DIRECTIONS.clear()
    _UNIT_DIRECTIONS[key] = unit.copy()
    return unit


#: :func:`direction_6d` of the directions seen (valid ones only), by space and raw bytes.
_UNIT_DIRECTIONS: dict[tuple[object, tuple[int, ...], bytes], Array] = {}
_UNIT_DIRECTIONS_KEPT = 1024


def max_disturbance(
    grasp: Grasp, direction: ArrayLike, method: str = "equilibrium", **options: Any
) -> StabilityResult:
    """Largest disturbance wrench magnitude the grasp holds along ``direction``.

    The base load (weight) acts first and the grasp settles under it; then the external
    wrench ``W₀ + α d`` grows from α = 0. The result gives ``alpha_max`` [N], the wrench,
    the displacement and energy from the settled state, the state at the limit and why it
    is the limit (docs/model.md, "Loading and the limit"). ``make_solver(grasp, method,
    **options).solve(direction)``.

    Args:
        grasp: the grasp.
        direction: wrench direction (see :func:`direction_6d`), normalised.
        method: ``"equilibrium"`` (default), ``"incremental"`` or ``"linear"``.
        **options: solver options (see :func:`make_solver`).

    Raises:
        InputError: bad direction, method or option.
        DegenerateGraspError: some object motion is unresisted.
        SolverError: the continuation could not converge (the message says where).
    """
    return make_solver(grasp, method, **options).solve(direction)


def analyse(
    grasp: Grasp,
    directions: Iterable[ArrayLike] | None = None,
    method: str = "equilibrium",
    **options: Any,
) -> list[StabilityResult]:
    """:func:`max_disturbance` for each direction (default: :func:`default_directions`).

    One solver serves every direction: the base load is settled once (Algorithm 1 runs
    the directions together, :meth:`Solver.solve_many`). A bad direction is named
    ``direction[i]``.
    """
    dirs: Sequence[ArrayLike] = (
        list(directions) if directions is not None else default_directions(grasp)
    )
    return make_solver(grasp, method, **options).solve_many(dirs)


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
