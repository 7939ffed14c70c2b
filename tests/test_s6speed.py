"""Issue 12, session 6: less work per grasp and per settling path.

- What no gain enters of the exact model (bases, contact geometry, index maps, ``J(q₀)ᵀ
  λ₀``) is built once per geometry and shared read-only by the models of grasps that
  differ only in their gains; every evaluation equals a model built from scratch.
- :func:`direction_6d` remembers the directions it has checked (a sweep asks for the same
  few at every point): the same unit vector, a copy, and bad input still fails.
- A settling path starts with the stability margin's slope (a forward difference along
  the tangent), so its first step is aimed at the fold the slope predicts: fewer model
  evaluations, the same limits within ``tol``.
"""

from __future__ import annotations

import functools

import numpy as np
import pytest

import pingrasp.stability.equilibrium as equilibrium
import pingrasp.stability.solver as solver
from pingrasp.exceptions import InputError
from pingrasp.model.grasp import Grasp
from pingrasp.paper import casestudy as cs
from pingrasp.paper.experiments import build_paper_grasp
from pingrasp.stability.equilibrium import EquilibriumOptions, EquilibriumSolver
from pingrasp.stability.model import EquilibriumModel
from pingrasp.stability.solver import direction_6d


def _fresh(grasp: Grasp) -> Grasp:
    """The same grasp without its geometry memo (nothing shared with ``grasp``)."""
    return Grasp.from_configuration(
        grasp.hand,
        grasp.q,
        grasp.shape,
        grasp.pose,
        list(grasp.fingers),
        gains=np.asarray(grasp.gains),
        mu=[c.mu for c in grasp.contacts],
        preload=np.array([c.preload[[0, 2]] for c in grasp.contacts]),
        compliance=np.array([c.compliance[[0, 2]] for c in grasp.contacts]),
        planar=True,
        mass=grasp.mass,
        base_load=np.asarray(grasp.base_load),
    )


def test_models_of_other_gains_share_their_constants_and_evaluate_as_fresh_ones() -> None:
    base = build_paper_grasp({"contact_angle": 0.2}, weight=True)
    a, b = base.replace(gains=np.full(6, 0.7)), base.replace(gains=np.full(6, 1.9))
    ma, mb = EquilibriumModel(a), EquilibriumModel(b)
    # shared: the same (read-only) arrays
    for name in ("B", "S", "points_o", "frames_o", "cs", "phi0", "_frames_comp", "_local"):
        assert getattr(ma, name) is getattr(mb, name), name
        assert not getattr(ma, name).flags.writeable, name
    assert ma.q_ref is not mb.q_ref and not np.array_equal(ma.q_ref, mb.q_ref)
    fresh = EquilibriumModel(_fresh(b))
    assert fresh.points_o is not mb.points_o
    rng = np.random.default_rng(6)
    w = np.array([0.3, -2.0, 0.0, 0.0, 0.0, 0.01])
    for _ in range(5):
        dz = 1e-3 * rng.standard_normal(mb.size)
        got = mb.evaluate(mb.retract(mb.initial_state(), dz), w)
        want = fresh.evaluate(fresh.retract(fresh.initial_state(), dz), w)
        assert np.array_equal(got.r, want.r)  # bit for bit: the same arithmetic
        assert np.array_equal(got.T, want.T)
    assert np.array_equal(mb.q_ref, fresh.q_ref)
    assert np.array_equal(mb.inactive, fresh.inactive)


def test_the_shared_constants_cannot_be_changed_through_a_model() -> None:
    model = EquilibriumModel(build_paper_grasp({"contact_angle": 0.1}, weight=False))
    with pytest.raises(ValueError, match="read-only"):
        model.phi0[0, 0] = 1.0
    with pytest.raises(ValueError, match="read-only"):
        model.points_o[0, 0] = 1.0


def test_direction_6d_remembers_directions_as_copies_and_still_refuses_bad_ones() -> None:
    grasp = cs.paper_grasp(weight=False)
    d = np.array([3.0, -4.0, 0.0])
    first = direction_6d(grasp, d)
    np.testing.assert_array_equal(first, [0.6, -0.8, 0, 0, 0, 0])
    first[0] = 99.0  # the caller's copy: the remembered one is unchanged
    again = direction_6d(grasp, d)
    np.testing.assert_array_equal(again, [0.6, -0.8, 0, 0, 0, 0])
    assert again is not direction_6d(grasp, d)
    with pytest.raises(InputError, match="non-zero norm"):
        direction_6d(grasp, [0.0, 0.0, 0.0])
    with pytest.raises(InputError, match="finite"):
        direction_6d(grasp, [np.nan, 1.0, 0.0])
    with pytest.raises(InputError, match="outside the analysed motions"):
        direction_6d(grasp, [1.0, 0.0, 1.0, 0.0, 0.0, 0.0])  # Fz on a planar grasp
    rng = np.random.default_rng(0)
    for _ in range(solver._UNIT_DIRECTIONS_KEPT + 5):  # (the memo is bounded)
        direction_6d(grasp, rng.standard_normal(3))
    assert len(solver._UNIT_DIRECTIONS) <= solver._UNIT_DIRECTIONS_KEPT


def _settle(grasp: Grasp) -> equilibrium._Prepared:
    return EquilibriumSolver(grasp, EquilibriumOptions()).prepare()


def test_the_margin_slope_is_the_derivative_along_the_tangent() -> None:
    grasp = build_paper_grasp({"kp": 1.0, "contact_angle": 0.2}, weight=True)
    model = EquilibriumModel(grasp)
    w0 = np.asarray(grasp.base_load)
    path = equilibrium._Path(model, np.zeros(6), w0 / np.linalg.norm(w0), EquilibriumOptions())
    rest = path.point(model.initial_state(), 0.0)
    path.set_scales(rest)
    tau = np.zeros(model.size + 1)
    tau[-1] = 1.0
    tau = path.tangent(rest, tau)
    slope = path.margin_slope(rest, tau)
    # central difference with a 100x larger step, on the curve (corrected points): the
    # forward difference off the curve agrees to its O(h) error and the path's curvature
    h = 1e-4
    pts = [path.correct(rest, tau, s) for s in (h, -h)]
    assert all(p is not None for p in pts)
    central = (pts[0].events[model.n] - pts[1].events[model.n]) / (2 * h)  # type: ignore[union-attr]
    assert slope < 0  # the margin falls toward the fold under the weight
    assert abs(slope - central) <= 1e-3 * abs(central)


#: (kp [N·m/rad], contact angle [rad]): the Fig. 4 grasps (with the weight) of a coarse
#: grid whose settling folds (kp in {0.3, 0.6, 1, 1.5, 2}, nine angles in [-0.6, 1]).
FOLDING = (
    (1.0, 0.0), (1.0, 0.2), (1.5, -0.4), (1.5, -0.2), (1.5, 0.0), (1.5, 0.2),
    (2.0, -0.6), (2.0, -0.4), (2.0, -0.2), (2.0, 0.0), (2.0, 0.2),
)  # fmt: skip


def test_settling_aimed_at_the_predicted_fold_saves_evaluations_same_limits(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """Fewer evaluations over the set (not on every grasp: measured 366 against 406; five
    grasps need 1 or 2 more, one 14 more); each limit within ``tol`` of a tight solve."""
    aimed, plain = [], []
    for kp, angle in FOLDING:
        aimed.append(_settle(build_paper_grasp({"kp": kp, "contact_angle": angle}, weight=True)))
    # without the slope (the start's stability slope unknown, as before session 6)
    monkeypatch.setattr(equilibrium._Path, "margin_slope", lambda self, pt, tan: np.nan)
    for kp, angle in FOLDING:
        plain.append(_settle(build_paper_grasp({"kp": kp, "contact_angle": angle}, weight=True)))
    monkeypatch.undo()
    for prep in aimed + plain:
        assert prep.failure is not None and prep.failure[0] == "base_load_not_held"
    evaluations = [sum(p.failure[1].evaluations for p in ps) for ps in (aimed, plain)]  # type: ignore[index]
    assert evaluations[0] < 0.95 * evaluations[1]
    tight = EquilibriumOptions(tol=1e-12, newton_tol=1e-10)
    for (kp, angle), a, b in zip(FOLDING, aimed, plain, strict=True):
        grasp = build_paper_grasp({"kp": kp, "contact_angle": angle}, weight=True)
        exact = EquilibriumSolver(grasp, tight).prepare().diagnostics["base_load_fraction_held"]
        for prep in (a, b):  # the default tol = 1e-8 (relative)
            held = prep.diagnostics["base_load_fraction_held"]
            assert abs(held - exact) <= 1e-8 * exact, (kp, angle)


def test_a_sweep_does_not_record_paths_and_gives_the_same_rows(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    from pingrasp.design import sweep as sweep_module
    from pingrasp.design.executors import SerialExecutor

    seen: list[bool] = []
    original = sweep_module._solver

    def spy(grasp: Grasp, method: str, opts: dict[str, object]) -> object:
        seen.append(bool(opts.get("record_path", True)))
        return original(grasp, method, opts)

    def rows() -> list[str]:
        grid = {"kp": [0.5, 2.0, 6.0], "contact_angle": [-0.2, 0.3]}
        res = sweep_module.sweep(
            functools.partial(build_paper_grasp, weight=False),
            grid,
            cs.TASK_DIRECTIONS[:3],
            "equilibrium",
            executor=SerialExecutor(),
            progress=False,
        )
        return [repr(r) for r in res.rows]

    monkeypatch.setattr(sweep_module, "_solver", spy)
    unrecorded = rows()
    assert seen and not any(seen)
    monkeypatch.setattr(sweep_module, "_RECORDING", ())  # the solver's default: recorded
    seen.clear()
    recorded = rows()
    assert seen and all(seen)
    assert unrecorded == recorded
