"""Constants shared across pingrasp: one home for each number and name used in two places.

Physics: :data:`STANDARD_GRAVITY`. Names: the stability methods (:data:`METHODS`), the
failure modes a solver reports (:data:`MODES`), those that fail before any disturbance
(:data:`FAILED_AT_REST`) and the row modes of a sweep point that was not analysed
(:data:`ERROR_MODES`). This module imports nothing from pingrasp (the base layer).
"""

from __future__ import annotations

#: Standard gravity [m/s²] (the magnitude of the default gravity vector).
STANDARD_GRAVITY = 9.81

#: Default search bound of every solver [N]: the largest disturbance ``alpha`` searched;
#: beyond it a result's mode is ``search_limit`` (``alpha_limit`` option of each method).
ALPHA_LIMIT = 1e3

#: The stability methods, by name (``make_solver(grasp, method)``).
METHODS: tuple[str, ...] = ("equilibrium", "incremental", "linear")

#: Solver modes where the grasp fails before any disturbance (``alpha_max`` is 0).
FAILED_AT_REST: tuple[str, ...] = ("unstable_at_rest", "base_load_not_held")

#: Row modes of a sweep point that was not analysed (not solver modes).
ERROR_MODES: tuple[str, ...] = ("unreachable", "invalid_grasp", "solver_error")

# --------------------------------------------------------------- defaults of every entry
# One set of defaults for the CLI (`pingrasp grasp`), grasp files and Python
# (`author_grasp`, `Grasp.from_configuration`); docs/grasp_file.md lists them.

#: Joint servo gain kp [N·m/rad] (N/m for a prismatic joint) when none is given.
DEFAULT_GAINS = 5.0

#: Mean normal internal force [N] ``pingrasp grasp`` / ``author_grasp`` squeeze with.
DEFAULT_SQUEEZE = 3.0

#: Friction coefficient of authored grasps.
DEFAULT_MU = 1.0

#: Gravity: none by default. The weight ``mass * gravity`` acts only when a gravity vector
#: is given (the direction of gravity in the hand's frame depends on how the hand is held,
#: which pingrasp cannot guess); ``pingrasp grasp --mass M`` without ``--gravity`` is refused.
DEFAULT_GRAVITY = None
