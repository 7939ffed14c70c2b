"""Issue 12, session 7: a settling path cut short for smoothness goes on to the far end.

Near a fold the stability margin falls faster than its secant predicts and the tangent
turns, so an aimed settling step is cut to half, and the next one, aimed afresh, is cut
the same way. Now the step after the half goes on to the cut step's far end
(:func:`pingrasp.stability.equilibrium._onward`), predicted at that far end (an
equilibrium already): fewer model evaluations, the same limits within ``tol``; the
direction paths and path-dependent models keep their step control.
"""

from __future__ import annotations

import numpy as np
import pytest

import pingrasp.stability.equilibrium as equilibrium
from pingrasp.paper.experiments import build_paper_grasp
from pingrasp.stability.equilibrium import EquilibriumOptions, EquilibriumSolver

#: (kp [N·m/rad], contact angle [rad]): Fig. 4 grasps with the weight whose settling folds
#: (tests/test_s6speed.py's set and four points of the 30 x 30 grid near kp = 1.2).
FOLDING = (
    (1.0, 0.0), (1.0, 0.2), (1.5, -0.4), (1.5, -0.2), (1.5, 0.0), (1.5, 0.2),
    (2.0, -0.6), (2.0, -0.4), (2.0, -0.2), (2.0, 0.0), (2.0, 0.2),
    (1.1806896551724138, -0.04827586206896539), (1.0441379310344827, 0.22758620689655173),
    (1.2489655172413794, 0.0620689655172413), (0.9758620689655173, -0.04827586206896539),
)  # fmt: skip


def _settle(kp: float, angle: float, **options: float) -> equilibrium._Prepared:
    grasp = build_paper_grasp({"kp": kp, "contact_angle": angle}, weight=True)
    return EquilibriumSolver(grasp, EquilibriumOptions(**options)).prepare()


def test_settling_goes_on_to_the_far_end_fewer_evaluations_same_folds(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """Measured: 447 evaluations over the set against 493 (−9 %; −13 % over the 209
    folding settlings of the 30 x 30 grid, benchmarks/README.md; not fewer on every grasp);
    each fold within ``tol`` of a tight solve (fraction of the weight held, relative 1e-8,
    the default ``tol``) and its object position within 1e-7 m (the fold's state is
    located to the α tolerance: α is flat there, so the position less tightly)."""
    onward = [_settle(kp, angle) for kp, angle in FOLDING]
    monkeypatch.setattr(equilibrium, "_onward", lambda settling, rejected, shorter: None)
    plain = [_settle(kp, angle) for kp, angle in FOLDING]
    monkeypatch.undo()
    for prep in onward + plain:
        assert prep.failure is not None and prep.failure[0] == "base_load_not_held"
    counts = [sum(p.failure[1].evaluations for p in ps) for ps in (onward, plain)]  # type: ignore[index]
    assert counts[0] < counts[1], counts
    for (kp, angle), a, b in zip(FOLDING, onward, plain, strict=True):
        tight = _settle(kp, angle, tol=1e-12, newton_tol=1e-10)
        exact = tight.diagnostics["base_load_fraction_held"]
        where = tight.failure[2].state.position  # type: ignore[index]
        for prep in (a, b):
            held = prep.diagnostics["base_load_fraction_held"]
            assert abs(held - exact) <= 1e-8 * exact, (kp, angle)
            position = prep.failure[2].state.position  # type: ignore[index]
            assert np.max(np.abs(position - where)) <= 1e-7, (kp, angle)


def test_onward_is_the_rest_of_the_cut_step_on_settling_paths_only() -> None:
    assert equilibrium._onward(True, 0.3, 0.1) == pytest.approx(0.2)
    assert equilibrium._onward(False, 0.3, 0.1) is None


def test_direction_paths_keep_their_step_control(monkeypatch: pytest.MonkeyPatch) -> None:
    """Without a base load no path settles: every result is the same bit for bit with
    ``_onward`` switched off (it applies to settling paths only; on the paper hand's fold
    directions it cost evaluations, benchmarks/README.md)."""
    from pingrasp import analyse
    from pingrasp.paper import casestudy as cs

    grasp = cs.paper_grasp(kp=1.2, weight=False)  # (its directions cut 14 steps)
    calls: list[bool] = []

    def spy(settling: bool, rejected: float, shorter: float) -> float | None:
        calls.append(settling)
        return rejected - shorter if settling else None

    monkeypatch.setattr(equilibrium, "_onward", spy)
    with_spy = analyse(grasp, cs.TASK_DIRECTIONS)
    monkeypatch.setattr(equilibrium, "_onward", lambda settling, rejected, shorter: None)
    plain = analyse(grasp, cs.TASK_DIRECTIONS)
    assert calls and not any(calls)  # asked, and never on a settling path
    for a, b in zip(with_spy, plain, strict=True):
        assert (a.mode, a.alpha_max, a.energy) == (b.mode, b.alpha_max, b.energy)
        assert np.array_equal(a.position, b.position)
        assert a.diagnostics["evaluations"] == b.diagnostics["evaluations"]
