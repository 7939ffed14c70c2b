"""Issue 12, session 5: work a Fig. 4 equilibrium grid no longer repeats, same numbers.

- A grasp that fails before any direction (``unstable_at_rest``, ``base_load_not_held``)
  builds its result once; the other directions get it redirected
  (:meth:`StabilityResult.redirected`): every field equal to a fresh solve's.
- The constant index maps of the model's stacked assembly are built once per (contacts,
  components, object basis) and shared read-only by every model.
- A continuation corrector whose Newton steps stop shrinking gives up at once (it wanders
  past a fold), instead of running its whole ``max_newton`` budget.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np
import pytest

import pingrasp.stability.equilibrium as equilibrium
from pingrasp.model.grasp import Grasp
from pingrasp.paper import casestudy as cs
from pingrasp.paper.experiments import build_paper_grasp
from pingrasp.stability.equilibrium import EquilibriumSolver
from pingrasp.stability.model import _assembly_maps
from pingrasp.stability.rolling import make_model
from pingrasp.stability.solver import direction_6d, make_solver


def _fields(res: Any) -> dict[str, Any]:
    return {name: getattr(res, name) for name in res.__dataclass_fields__}


def _same(a: Any, b: Any) -> None:
    fa, fb = _fields(a), _fields(b)
    assert fa.keys() == fb.keys()
    for name, value in fa.items():
        other = fb[name]
        if isinstance(value, np.ndarray):
            assert value.shape == other.shape, name
            assert np.array_equal(value, other, equal_nan=True), name
            assert np.array_equal(np.signbit(value), np.signbit(other)), name  # (−0.0)
        elif isinstance(value, float) and np.isnan(value):
            assert np.isnan(other), name
        else:
            assert value == other, name


#: (kp [N·m/rad], contact angle [rad], weight, expected mode): grasps of the Fig. 4 grids.
FAILING = (
    (0.2, 0.0, False, "unstable_at_rest"),
    (1.5, 0.2, True, "base_load_not_held"),
)


@pytest.mark.parametrize("case", FAILING)
def test_a_failure_before_any_direction_is_the_same_as_a_fresh_solve(
    case: tuple[float, float, bool, str],
) -> None:
    kp, angle, weight, mode = case
    grasp = build_paper_grasp({"kp": kp, "contact_angle": angle}, weight=weight)
    shared = make_solver(grasp)
    results = [shared.solve(d) for d in cs.TASK_DIRECTIONS]
    for d, res in zip(cs.TASK_DIRECTIONS, results, strict=True):
        assert res.mode == mode
        fresh = make_solver(grasp).solve(d)  # a new solver: no shared work
        _same(res, fresh)
        assert np.allclose(res.direction, d / np.linalg.norm(d))
        assert not res.direction.flags.writeable and not res.wrench.flags.writeable
    # the direction-independent fields are shared (read-only), the direction is not
    first, second = results[0], results[1]
    assert second.q is first.q and second.path_alpha is first.path_alpha
    assert not np.array_equal(first.direction, second.direction)
    with pytest.raises(ValueError):
        second.q[0] = 1.0
    with pytest.raises(TypeError):
        second.diagnostics["mode"] = "x"  # type: ignore[index]


def test_redirected_changes_only_direction_and_wrench() -> None:
    grasp = build_paper_grasp({"kp": 0.2}, weight=False)
    res = EquilibriumSolver(grasp).solve(direction_6d(grasp, [1.0, 0.0, 0.0]))
    out = res.redirected(np.array([0.0, 1.0, 0.0]), np.array([0.0, -0.0, 0.0]))
    assert out is not res
    assert np.array_equal(out.direction, [0.0, 1.0, 0.0])
    assert np.array_equal(np.signbit(out.wrench), [False, True, False])
    assert not out.direction.flags.writeable and not out.wrench.flags.writeable
    for name in _fields(res):
        if name not in ("direction", "wrench"):
            assert getattr(out, name) is getattr(res, name), name
    assert np.array_equal(res.direction, [1.0, 0.0, 0.0])  # the original is unchanged


def _grasps() -> list[Grasp]:
    return [
        build_paper_grasp({"kp": kp, "contact_angle": a}, weight=w)
        for kp, a, w in ((1.0, 0.2, False), (1.5, -0.2, True))
    ]


def test_assembly_maps_are_shared_read_only_and_exact() -> None:
    m1, m2 = (make_model(g) for g in _grasps())
    assert m1._rc_flat is m2._rc_flat and m1._skew_map is m2._skew_map
    for name in ("_rc_flat", "_lx_flat", "_bt", "_b_rot_t", "_bl_s3", "_br_s3", "_skew_map"):
        assert not getattr(m1, name).flags.writeable, name
    # the stacked assembly still agrees with the contact-by-contact one
    for model in (m1, m2):
        state = model.initial_state()
        moved = model.retract(state, np.linspace(-1e-3, 2e-3, model.size))
        w = np.array([0.3, -9.81, 0.0, 0.0, 0.0, 0.01])
        fast, ref = model.evaluate(moved, w), model.evaluate_reference(moved, w)
        assert np.allclose(fast.r, ref.r, rtol=1e-12, atol=1e-12)
        assert np.allclose(fast.T, ref.T, rtol=1e-12, atol=1e-12)


def test_assembly_maps_depend_on_the_object_basis() -> None:
    planar = make_model(_grasps()[0])
    spatial = _assembly_maps(planar.n, planar.m, np.eye(6))  # all six object motions
    assert spatial[4] is not planar._bt
    assert spatial[4].shape == (6, 6) and planar._bt.shape == (3, 6)
    assert _assembly_maps(planar.n, planar.m, np.eye(6)) is spatial  # (cached)


def _stagnating_step() -> tuple[equilibrium._Path, equilibrium._Point, np.ndarray]:
    """The first (long) step of a no-weight Fig. 4 path past its fold at 0.83 N."""
    grasp = build_paper_grasp({"kp": 1.5, "contact_angle": -0.2}, weight=False)
    solver = EquilibriumSolver(grasp)
    prep = solver.prepare()
    d6 = direction_6d(grasp, cs.TASK_DIRECTIONS[3])
    path = equilibrium._Path(prep.model, np.zeros(6), d6, solver.opts)
    start = path.point(prep.model.initial_state(), 0.0)
    path.set_scales(start)
    tau = np.zeros(prep.model.size + 1)
    tau[-1] = 1.0
    return path, start, path.tangent(start, tau)


def test_a_stagnating_corrector_gives_up_early() -> None:
    path, start, tau = _stagnating_step()
    ds = 1.0
    out = path.correct(start, tau, ds, guess=ds * tau * path.sigma, lazy=True, give_up=True)
    assert out is None
    assert "stagnated" in path.last_failure
    used = path.evaluations
    assert used < path.opts.max_newton
    # without give_up (e.g. the event location) the same corrector runs its budget
    path.evaluations = 0
    out = path.correct(start, tau, ds, guess=ds * tau * path.sigma, lazy=True)
    assert path.evaluations > used
    assert out is None or abs(out.alpha) > 0


def test_the_stagnating_path_still_finds_its_fold() -> None:
    grasp = build_paper_grasp({"kp": 1.5, "contact_angle": -0.2}, weight=False)
    res = make_solver(grasp).solve(cs.TASK_DIRECTIONS[3])
    assert res.mode == "instability"
    assert res.alpha_max == pytest.approx(0.8255765536309488, rel=1e-8)
    assert abs(res.diagnostics["stability_margin_at_limit"]) < 1e-8


def test_grasps_of_other_gains_share_their_geometry_and_agree_with_fresh_ones() -> None:
    base = build_paper_grasp({"contact_angle": 0.2}, weight=True)
    nv = base.hand.nv
    a, b = base.replace(gains=np.full(nv, 0.5)), base.replace(gains=np.full(nv, 1.7))
    a.check_determinate()  # fills the shared memo
    memo = a.__dict__["_geometry_memo"]
    assert b.__dict__["_geometry_memo"] is memo and base.__dict__["_geometry_memo"] is memo
    assert {"unresisted_motions", "coupled_components"} <= set(memo)
    for g in (a, b):
        fresh = dataclasses.replace(g)  # validated anew: its own, empty memo
        assert fresh.__dict__.get("_geometry_memo") is not memo
        assert np.array_equal(g.unresisted_motions(), fresh.unresisted_motions())
        assert np.array_equal(g.indeterminate_forces(), fresh.indeterminate_forces())
        assert g._coupled_components() == fresh._coupled_components()
        m_shared, m_fresh = make_model(g), make_model(fresh)
        assert np.array_equal(m_shared.q_ref, m_fresh.q_ref)
        assert np.array_equal(m_shared.rest_evaluation().T, m_fresh.rest_evaluation().T)
    # the memo hands out copies: changing one does not change the geometry
    moved = a.unresisted_motions()
    moved += 1.0
    assert np.array_equal(a.unresisted_motions(), b.unresisted_motions())


def test_other_contacts_do_not_share_the_geometry() -> None:
    base = build_paper_grasp({"contact_angle": 0.2}, weight=False)
    base.check_determinate()
    stiffer = [dataclasses.replace(c, compliance=np.full(3, 1e-3)) for c in base.contacts]
    other = base.replace(contacts=stiffer, gains=np.full(base.hand.nv, 2.0))
    assert other.__dict__.get("_geometry_memo") is not base.__dict__["_geometry_memo"]
    other.check_determinate()
    assert other._coupled_components() == dataclasses.replace(other)._coupled_components()


@pytest.mark.parametrize("case", range(6))
def test_the_six_session4_folds_with_every_default(case: int) -> None:
    # tests/test_s4fail.py: the six no-weight Fig. 4 grasps whose first try failed in
    # session 4 (it checks the retry with the session-4 corrector); with the stagnating
    # corrector giving up, case 5's first try succeeds, at a quarter of the evaluations
    from test_s4fail import CASES, MARGIN, REL, grasp_of

    kp, angle, direction, fold = CASES[case]
    res = make_solver(grasp_of(kp, angle)).solve(list(direction))
    assert res.mode == "instability"
    assert res.diagnostics["instability_kind"] == "fold"
    assert res.alpha_max == pytest.approx(fold, rel=REL)
    rest_margin = res.diagnostics["stability_margin_at_rest"]
    assert abs(res.diagnostics["stability_margin_at_limit"]) < MARGIN * rest_margin
    assert ("retried" in res.diagnostics) == (case != 5)
    if case == 5:
        assert res.diagnostics["evaluations"] < 200  # (measured 99; 419 with the retry)


def test_a_retry_at_newton_tol_now_locates_case_1(monkeypatch: pytest.MonkeyPatch) -> None:
    # tests/test_s4fail.py: with path points to newton_tol (1e-6) the retry of case 1
    # failed in session 4; the stagnating corrector giving up lets it locate the fold
    from test_s4fail import CASES, REL, grasp_of

    monkeypatch.setattr(equilibrium, "_RETRY_PATH_TOL", 1.0)
    kp, angle, direction, fold = CASES[1]
    res = make_solver(grasp_of(kp, angle)).solve(list(direction))
    assert res.mode == "instability"
    assert res.alpha_max == pytest.approx(fold, rel=REL)
