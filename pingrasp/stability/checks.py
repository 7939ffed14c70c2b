"""Checks of a grasp at rest, before any disturbance: what an author should know first.

:func:`check_at_rest` answers, with the exact (equilibrium) model: is the grasp stable at
rest (the reduced Hessian of the potential positive definite), does it hold its base load
(the weight) before any disturbance, and how close is a joint to its limit. ``pingrasp
grasp`` runs it on every grasp it writes (see ``docs/hands.md``).
"""

from __future__ import annotations

from dataclasses import dataclass

from ..exceptions import DegenerateGraspError
from ..model.authoring import nearest_limit
from ..model.collision import CollisionChecker
from ..model.grasp import Grasp
from .equilibrium import EquilibriumSolver

#: A joint nearer its limit than this [rad or m] is reported as a risk.
NEAR_LIMIT = 0.02


@dataclass(frozen=True)
class RestCheck:
    """What the equilibrium model says about a grasp before any disturbance.

    Attributes:
        stable_at_rest: the rest state is a strict minimum of the potential.
        stability_margin: the stability margin at rest (smallest eigenvalue of the reduced
            Hessian, the solver's ``stability_margin_at_rest``; > 0 when stable).
        base_load: magnitude of the base load [N] (0: none).
        base_load_held: the grasp settles under its base load (True when there is none).
        base_load_fraction: the fraction of the base load held (1 when held).
        base_load_failure: why it is not held (``slip``, ``separation``, ...), else None.
        limit_joint: the actuated joint nearest a limit (``""``: no limits).
        limit_distance: its distance to that limit [rad or m].
        limit_side: ``"lower"`` or ``"upper"``.
        degenerate: a reason when some object motion is unresisted (the rest is not
            checked), else None.
        collision: the deepest pair of bodies that penetrate at rest (geometry that is
            not a declared contact, :mod:`pingrasp.model.collision`), else None.
    """

    stable_at_rest: bool
    stability_margin: float
    base_load: float
    base_load_held: bool
    base_load_fraction: float
    base_load_failure: str | None
    limit_joint: str
    limit_distance: float
    limit_side: str
    degenerate: str | None = None
    collision: str | None = None

    def problems(self) -> list[str]:
        """Reasons the grasp fails before any disturbance (empty: it holds at rest)."""
        out = []
        if self.collision is not None:
            out.append(self.collision)
        if self.degenerate is not None:
            out.append(self.degenerate)
        elif not self.stable_at_rest:
            out.append(
                "it is unstable at rest (the squeeze softens it more than the servos and "
                "pads stiffen it: raise --gains or --compliance, or lower --squeeze)"
            )
        elif not self.base_load_held:
            out.append(
                f"it does not hold its base load ({self.base_load:.3g} N): "
                f"{self.base_load_failure} at {100 * self.base_load_fraction:.0f}% of it "
                "(raise --squeeze or --mu, move the object, or choose other fingers)"
            )
        return out

    def risks(self) -> list[str]:
        """Weaknesses that do not fail at rest (a joint close to its limit)."""
        if self.limit_distance < NEAR_LIMIT:
            return [
                f"joint {self.limit_joint} is {self.limit_distance:.3g} from its "
                f"{self.limit_side} limit: directions that move it further fail by "
                "joint_limit almost at once (move the object, --position)"
            ]
        return []


def check_at_rest(grasp: Grasp, collisions: bool = True) -> RestCheck:
    """Stability at rest, base load held, nearest joint limit (exact model), collisions.

    Args:
        grasp: the grasp.
        collisions: check that no geometry that is not a declared contact penetrates at
            rest (the hand's collision geometry; nothing to check without it).

    Returns:
        The check (the equilibrium solver's rest-state analysis, done once).
    """
    limit = nearest_limit(grasp.hand, grasp.q, list(grasp.fingers))
    collision = _collision_problem(grasp) if collisions else None
    w0 = float(sum(v * v for v in grasp.base_load) ** 0.5)
    try:
        prep = EquilibriumSolver(grasp).prepare()
    except DegenerateGraspError as exc:
        return RestCheck(
            False, float("nan"), w0, False, 0.0, None,
            limit.joint, limit.distance, limit.side, degenerate=str(exc), collision=collision,
        )  # fmt: skip
    diag = prep.diagnostics
    margin = float(diag.get("stability_margin_at_rest", float("nan")))
    stable = not (prep.failure is not None and prep.failure[0] == "unstable_at_rest")
    held = prep.failure is None
    return RestCheck(
        stable_at_rest=stable,
        stability_margin=margin,
        base_load=w0,
        base_load_held=held,
        base_load_fraction=1.0 if held else float(diag.get("base_load_fraction_held", 0.0)),
        base_load_failure=None if held else diag.get("base_load_failure"),
        limit_joint=limit.joint,
        limit_distance=limit.distance,
        limit_side=limit.side,
        collision=collision,
    )


def _collision_problem(grasp: Grasp) -> str | None:
    """The deepest penetrating pair at rest, as a sentence (issue 15), or None."""
    found = CollisionChecker(grasp).penetrating(grasp)
    if not found:
        return None
    pair, depth = found[0]
    more = f" and {len(found) - 1} more pair(s)" if len(found) > 1 else ""
    return (
        f"it penetrates at rest: {pair.label()} by {-depth * 1e3:.3g} mm{more} (collision "
        "geometry that is not a declared contact; move the object or choose other fingers, "
        "--no-collisions skips the check)"
    )
