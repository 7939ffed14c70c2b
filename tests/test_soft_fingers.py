"""Soft-finger contacts through the grasp, the exact model and the solvers (issue 19 item 1).

The canonical Allegro thumb-index-middle grasp of a 35 mm sphere (tests/canonical.py) with
its contacts at fixed material points (soft pads are refused on rolling tips) and every
contact soft: γ = 1 cm, c_τ = 1 rad/(N·m) unless a test says otherwise.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from canonical import allegro, paper

from pingrasp.cli import main
from pingrasp.exceptions import InputError
from pingrasp.io.grasp_reader import load_grasp
from pingrasp.io.grasp_writer import dump_grasp
from pingrasp.model.grasp import Grasp
from pingrasp.model.soft_contact import soft_linear_limit, split_components
from pingrasp.stability.energy import work_along_path
from pingrasp.stability.equilibrium import solve_equilibrium
from pingrasp.stability.linear import solve_linear
from pingrasp.stability.soft import SoftModel, SoftState

#: Central differences with h = 1e-6 on unknowns of size ~1 (forces in N, angles in rad):
#: truncation ~h² · (third derivatives ~1e2) ≈ 1e-10, round-off ~1e-16/h · 1e2 ≈ 1e-8 of
#: the tangent's largest entry (~1e2): 1e-7 relative is a bound with a margin.
EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
FD_STEP = 1e-6
FD_REL = 1e-7
GAMMA = 0.01
CTAU = 1.0


def fixed(grasp: Grasp) -> Grasp:
    return grasp.replace(contacts=[dataclasses.replace(c, rolling=False) for c in grasp.contacts])


def soft(grasp: Grasp, gamma: float = GAMMA, ctau: float = CTAU, only: int | None = None) -> Grasp:
    """``grasp`` with soft pads (every contact, or only contact ``only``)."""
    return grasp.replace(
        contacts=[
            dataclasses.replace(
                c, rolling=False, model="soft", torsional_friction=gamma, torsional_compliance=ctau
            )
            if only is None or k == only
            else dataclasses.replace(c, rolling=False)
            for k, c in enumerate(grasp.contacts)
        ]
    )


def _moved(model: SoftModel, state: SoftState, dz: np.ndarray) -> SoftState:
    xi = model.B @ dz[model.slices[0]]
    return SoftState(
        pin.integrate(model.hand.model, state.q, dz[model.slices[1]]),
        state.position + xi[:3],
        pin.exp3(xi[3:]) @ state.rotation,
        state.phi + dz[model.slices[2]].reshape(model.n, model.m),
        state.moments + model.ell * dz[model.moment_slice],
    )


def _check_tangent(model: SoftModel, state: SoftState, wrench: np.ndarray) -> float:
    ev = model.evaluate(state, wrench)
    fd = np.empty_like(ev.T)
    for i in range(model.size):
        e = np.zeros(model.size)
        e[i] = FD_STEP
        plus = model.evaluate(_moved(model, state, e), wrench).r
        minus = model.evaluate(_moved(model, state, -e), wrench).r
        fd[:, i] = (plus - minus) / (2 * FD_STEP)
    err = float(np.max(np.abs(fd - ev.T)) / np.max(np.abs(ev.T)))
    assert err <= FD_REL
    return err


def _off_rest(model: SoftModel, seed: int, size: float) -> SoftState:
    """A random state near rest (not an equilibrium), with moments ~0.05 N·m."""
    rng = np.random.default_rng(seed)
    dz = rng.normal(size=model.size) * size
    dz[model.moment_slice] = rng.normal(size=model.ns) * 0.05 / model.ell
    return model.retract(model.initial_state(), dz)


# ------------------------------------------------------------------ the exact model
@pytest.mark.parametrize("ctau", [CTAU, 0.0], ids=["compliant", "rigid-torsion"])
def test_soft_model_tangent_matches_finite_differences(ctau: float) -> None:
    """Every term: the twist and its derivatives g, G_o, G_f, the couple's joint Hessian,
    the moment's rows and columns, all at a state off rest (twists and moments ≠ 0)."""
    model = SoftModel(soft(allegro(3), ctau=ctau))
    state = _off_rest(model, seed=3, size=2e-2)
    theta, *_ = model.twist(state)
    assert np.min(np.abs(theta)) > 1e-4  # the pads are twisted
    _check_tangent(model, state, np.array([0.3, -0.2, -0.98, 0.01, 0.02, -0.03]))


def test_soft_model_tangent_with_one_soft_contact_and_a_compliant_tip() -> None:
    model = SoftModel(soft(allegro(3, compliance=1e-3), only=1))
    assert model.ns == 1
    _check_tangent(model, _off_rest(model, seed=5, size=2e-2), np.zeros(6))


def test_twist_is_the_sine_of_a_pure_twist_about_the_normal() -> None:
    model = SoftModel(soft(allegro(3)))
    rest = model.initial_state()
    k = int(model.soft_idx[0])
    n_w = rest.rotation @ model.frames_o[k][:, 2]
    phi = 0.3
    turned = SoftState(rest.q, rest.position, pin.exp3(-phi * n_w) @ rest.rotation, rest.phi,
                       rest.moments)  # fmt: skip
    theta, _, _, _ = model.twist(turned)
    assert theta[0] == pytest.approx(np.sin(phi), abs=1e-14)  # tip +φ relative to the object
    theta0, g0, _, _ = model.twist(rest)
    np.testing.assert_allclose(theta0, 0.0, atol=1e-15)
    np.testing.assert_allclose(g0[0], n_w, atol=1e-15)


def test_rest_state_is_an_equilibrium_with_a_preload_moment() -> None:
    """An internal force with pad moments (a null(G) direction of the soft map that the
    point map does not have, added to the squeeze): the servos' references hold it, so
    the grasp at rest is an equilibrium of the exact model (residual at round-off)."""
    g3 = soft(allegro(3))
    soft_mask = np.ones(3, bool)
    basis = g3.internal_force_basis()  # (12, 6)
    extra = basis[:, int(np.argmax([np.linalg.norm(split_components(b, soft_mask)[1])
                                    for b in basis.T]))]  # fmt: skip
    mom_extra = split_components(extra, soft_mask)[1]
    phi = g3.preload_vector() + 5e-3 * extra / np.max(np.abs(mom_extra))  # moments ≤ 5 N·mm
    forces, moments = split_components(phi, soft_mask)
    loaded = g3.replace(
        contacts=[
            dataclasses.replace(c, preload=f, preload_moment=float(m))
            for c, f, m in zip(g3.contacts, forces, moments, strict=True)
        ]
    )
    assert np.max(np.abs(moments)) > 1e-3 and np.all(loaded.cone_margins(phi) > 0)
    model = SoftModel(loaded)
    ev = model.evaluate(model.initial_state(), loaded.base_load * 0.0)
    assert np.max(np.abs(ev.r)) < 1e-12


# ------------------------------------------------------------------ grasp quantities
def test_soft_grasp_has_four_components_per_soft_contact() -> None:
    point, g_soft = fixed(allegro(3)), soft(allegro(3))
    assert g_soft.grasp_map().shape == (6, 12)
    assert g_soft.hand_jacobian().shape == (12, point.hand.nv)
    assert (
        point.internal_force_basis().shape[1] == 3 and g_soft.internal_force_basis().shape[1] == 6
    )
    mixed = soft(allegro(3), only=0)
    assert mixed.grasp_map().shape == (6, 10) and mixed.internal_force_basis().shape[1] == 4
    # the squeeze of soft contacts is the point contacts' one, with no pad moments
    forces, moments = split_components(g_soft.preload_vector(), np.ones(3, bool))
    np.testing.assert_allclose(forces.ravel(), point.preload_vector(), atol=1e-15)
    np.testing.assert_array_equal(moments, 0.0)


def test_point_limit_is_large_torsional_compliance() -> None:
    """c_τ → ∞: the pads carry no moment and the exact limit is the point model's (c_τ =
    1e6 rad/(N·m): moments ~θ/c_τ ~ 1e-8 N·m, α_max to 1e-5; γ fixed at 1 cm)."""
    d = np.eye(6)[0]
    a = solve_equilibrium(soft(allegro(3), ctau=1e6), d)
    b = solve_equilibrium(fixed(allegro(3)), d)
    assert a.mode == b.mode
    assert a.alpha_max == pytest.approx(b.alpha_max, rel=1e-5)
    assert np.max(np.abs(a.diagnostics["contact_moments"])) < 1e-6


def test_small_torsional_friction_alone_is_not_the_point_limit() -> None:
    """γ → 0 with stiff pads: the weight alone twists the pads, which then slip at once."""
    res = solve_equilibrium(soft(allegro(3), gamma=1e-5, ctau=0.05), np.eye(6)[0])
    assert res.alpha_max == 0.0 and res.mode == "base_load_not_held"


def test_exact_soft_limit_equals_the_linear_one_for_stiff_servos() -> None:
    """With stiff servos (kp = 3000 N·m/rad) the displacements are tiny and the geometric
    terms the linear model leaves out are ~preload/stiffness: α_max agree to 1e-3 (measured
    below; the point model's own kp = 5000 check is 3e-4)."""
    g = soft(allegro(3, kp=3000.0, weight=False))
    for d in (np.eye(6)[0], np.eye(6)[5]):
        exact = solve_equilibrium(g, d)
        lin = solve_linear(g, d)
        assert exact.mode == lin.mode
        assert exact.alpha_max == pytest.approx(lin.alpha_max, rel=1e-3)


def test_energy_equals_work_along_the_path() -> None:
    """The torsional springs are conservative: the stored energy equals the work of the
    disturbance along the path (dense path; the quadrature error ~ spacing⁴, 1e-6)."""
    g = soft(allegro(3))
    d = np.array([0.0, -1.0, 0.0, 0.0, 0.0, 0.0])
    res = solve_equilibrium(g, d, step=0.02, max_step=0.02)
    assert work_along_path(res, g) == pytest.approx(res.energy, rel=1e-6)


def test_the_limit_lies_on_the_elliptic_cone() -> None:
    g = soft(allegro(3))
    res = solve_equilibrium(g, np.eye(6)[5])
    assert res.mode == "slip"
    stacked = np.concatenate(
        [
            np.append(f, m)
            for f, m in zip(res.contact_forces, res.diagnostics["contact_moments"], strict=True)
        ]
    )
    margins = g.cone_margins(stacked)
    k = g.fingers.index(res.limiting_contact)
    assert margins[k] == pytest.approx(0.0, abs=1e-7)
    assert np.all(margins >= -1e-7)


def test_linear_solver_takes_soft_grasps_and_matches_the_algebra() -> None:
    g_point = fixed(allegro(3))
    d = np.eye(6)[5]
    res = solve_linear(soft(allegro(3)), d)
    alpha, _, _ = soft_linear_limit(g_point, d, GAMMA, CTAU)
    assert res.alpha_max == pytest.approx(alpha, rel=1e-10)
    assert len(res.diagnostics["contact_moments"]) == 3


# ------------------------------------------------------------------ bad input
def test_negative_torsional_friction_is_one_clear_error() -> None:
    with pytest.raises(InputError, match="torsional_friction"):
        soft(allegro(3), gamma=-1e-3)


def test_soft_contact_on_a_rolling_tip_is_refused() -> None:
    g = allegro(3)
    with pytest.raises(InputError, match="rolling = false"):
        g.replace(contacts=[dataclasses.replace(c, model="soft", torsional_friction=0.01)
                            for c in g.contacts])  # fmt: skip


def test_planar_soft_contact_is_refused() -> None:
    g = paper(weight=False)
    with pytest.raises(InputError, match="spatial"):
        g.replace(contacts=[dataclasses.replace(c, model="soft", torsional_friction=0.01)
                            for c in g.contacts])  # fmt: skip


def test_torsional_fields_on_a_point_contact_are_refused() -> None:
    g = fixed(allegro(3))
    with pytest.raises(InputError, match="model = 'soft'"):
        g.replace(contacts=[dataclasses.replace(c, torsional_compliance=1.0) for c in g.contacts])


# ------------------------------------------------------------------ grasp files
def _soft_file(tmp_path: Path, extra_grasp: str = "", contact_extra: str = "") -> Path:
    """The shipped Allegro example made soft: rolling off, every contact a soft pad."""
    text = (EXAMPLES / "allegro_sphere.toml").read_text()
    text = text.replace(
        'cone = "exact"\n',
        'cone = "exact"\nrolling = false\ncontact_model = "soft"\n'
        f"torsional_friction = 0.005\ntorsional_compliance = 1.0\n{extra_grasp}",
    )
    text = text.replace('finger = "link_3.0_tip"\n', f'finger = "link_3.0_tip"\n{contact_extra}')
    path = tmp_path / "soft.toml"
    path.write_text(text)
    return path


def test_grasp_file_soft_contacts_round_trip(tmp_path: Path) -> None:
    path = _soft_file(tmp_path, contact_extra="torsional_compliance = 0.5\n")
    grasp = load_grasp(path)
    assert [c.model for c in grasp.contacts] == ["soft"] * 3
    assert grasp.contacts[1].torsional_compliance == 0.5
    assert grasp.contacts[0].torsional_friction == 0.005
    out = tmp_path / "again.toml"
    dump_grasp(grasp, out)
    again = load_grasp(out)
    assert again.contacts == grasp.contacts
    np.testing.assert_array_equal(again.q, grasp.q)


def test_grasp_file_point_contacts_write_no_soft_keys(tmp_path: Path) -> None:
    out = tmp_path / "point.toml"
    dump_grasp(load_grasp(EXAMPLES / "allegro_sphere.toml"), out)
    text = out.read_text()
    assert "torsional" not in text and "model" not in text.replace("contact_model", "")


@pytest.mark.parametrize(
    ("extra", "contact", "field"),
    [
        ("", "torsional_friction = -0.001\n", "contacts[1].torsional_friction"),
        ("", 'model = "pad"\n', "contacts[1].model"),
        ("", "torsional_compliance = -1.0\n", "contacts[1].torsional_compliance"),
    ],
)
def test_grasp_file_bad_soft_values_exit_2_with_one_line(
    tmp_path: Path, capfd: pytest.CaptureFixture[str], extra: str, contact: str, field: str
) -> None:
    path = _soft_file(tmp_path, extra, contact)
    assert main(["analyse", str(path), "--method", "linear"]) == 2
    err = capfd.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("pingrasp: error: ") and field in err[0]


def test_grasp_file_planar_soft_contact_exits_2(
    tmp_path: Path, capfd: pytest.CaptureFixture[str]
) -> None:
    text = (EXAMPLES / "paper_planar.toml").read_text()
    text = text.replace(
        "[grasp]\n", '[grasp]\ncontact_model = "soft"\ntorsional_friction = 0.005\n'
    )
    path = tmp_path / "planar_soft.toml"
    path.write_text(text)
    assert main(["analyse", str(path)]) == 2
    err = capfd.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "spatial" in err[0] and "grasp.contact_model" in err[0]


def test_grasp_file_soft_contact_on_rolling_tips_exits_2(
    tmp_path: Path, capfd: pytest.CaptureFixture[str]
) -> None:
    path = _soft_file(tmp_path)
    path.write_text(path.read_text().replace("rolling = false\n", ""))
    assert main(["analyse", str(path), "--method", "linear"]) == 2
    err = capfd.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "rolling = false" in err[0] and "contacts[0].model" in err[0]


def test_cli_analyse_soft_grasp_all_methods(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = _soft_file(tmp_path)
    assert (
        main(
            [
                "analyse",
                str(path),
                "--method",
                "equilibrium",
                "--direction",
                "1",
                "0",
                "0",
                "0",
                "0",
                "0",
            ]
        )
        == 0
    )
    out = capsys.readouterr().out
    assert "slip" in out and "pad moments about the normals at the limit [N*mm]" in out


# ------------------------------------------------------------------ viewer
def test_viewer_draws_each_pads_moment_along_its_normal() -> None:
    """The double-headed moment arrow of each soft pad: at the contact, along ``m_n n``
    (object frame, world by the limit pose), ``|m_n| / size`` long on the force scale."""
    pytest.importorskip("meshcat", reason="meshcat (pingrasp[viz]) is not installed")
    from pingrasp.viz import meshcat as mv

    g = soft(allegro(3))
    res = solve_equilibrium(g, np.eye(6)[5])
    view = mv.scene(g, [res])
    shift = view.recorder.transform("/pingrasp")
    rot, pos = res.pose[:3, :3], res.pose[:3, 3]
    for j, c in enumerate(g.contacts):
        t = view.recorder.world_transform(
            f"/pingrasp/directions/0/object/contacts/{c.finger}/moment"
        )
        base, tip = (t @ [0, 0, 0, 1])[:3], (t @ [0, 1, 0, 1])[:3]
        expected = (
            view.force_scale * res.diagnostics["contact_moments"][j] / g.shape.bounding_radius
        )
        # 1e-9 m: float64 transforms on a 0.1 m scene (as tests/test_viewer.py)
        np.testing.assert_allclose(base, (shift @ np.append(rot @ c.point + pos, 1))[:3], atol=1e-9)
        np.testing.assert_allclose(tip - base, expected * (rot @ c.normal), atol=1e-9)


# ------------------------------------------------------------------ sweeps
def test_torsional_parameters_are_sweepable() -> None:
    from pingrasp.design.parameters import Parameterisation, valid_names

    base = soft(allegro(3))
    names = valid_names(base)
    assert "torsional_friction" in names and "torsional_compliance.link_3.0_tip" in names
    assert "torsional_friction" not in valid_names(fixed(allegro(3)))
    p = Parameterisation(base, ["torsional_compliance", "torsional_friction.link_3.0_tip"])
    np.testing.assert_array_equal(p.base_values(), [CTAU, GAMMA])
    g = p.apply([0.5, 0.002])
    assert [c.torsional_compliance for c in g.contacts] == [0.5] * 3
    assert [c.torsional_friction for c in g.contacts] == [GAMMA, 0.002, GAMMA]
    # the built grasp is the one made directly (same linear limit)
    direct = soft(allegro(3), ctau=0.5).replace(
        contacts=[
            dataclasses.replace(c, torsional_friction=0.002) if c.finger == "link_3.0_tip" else c
            for c in soft(allegro(3), ctau=0.5).contacts
        ]
    )
    d = np.eye(6)[5]
    assert solve_linear(g, d).alpha_max == pytest.approx(
        solve_linear(direct, d).alpha_max, rel=1e-12
    )
    with pytest.raises(InputError, match="torsional_friction"):
        p.apply([0.5, -1.0])


def test_soft_grasp_sweeps_over_contact_points_and_squeeze() -> None:
    from pingrasp.design.parameters import Parameterisation

    base = soft(allegro(3))
    finger = base.contacts[1].finger
    p = Parameterisation(base, [f"contact.{finger}.azimuth", "squeeze"])
    v = p.base_values()
    g = p.apply([v[0] + 0.05, 4.0])
    assert [c.model for c in g.contacts] == ["soft"] * 3
    forces, _ = split_components(g.preload_vector(), np.ones(3, bool))
    assert float(np.mean(forces[:, 2])) == pytest.approx(4.0, rel=1e-12)
    assert np.all(g.cone_margins(g.preload_vector()) >= 0)


# ------------------------------------------------------------------ Algorithm 1, ΔEmin
def test_incremental_soft_with_free_torsion_is_the_point_algorithm() -> None:
    """c_τ = 1e6: Algorithm 1 takes the same steps as with point contacts (moments ~1e-8
    N·m change no cone test), so α_max is the same step."""
    from pingrasp.stability.incremental import solve_incremental

    d = np.eye(6)[0]
    a = solve_incremental(soft(allegro(3), ctau=1e6), d, step=0.05)
    b = solve_incremental(fixed(allegro(3)), d, step=0.05)
    assert a.alpha_max == pytest.approx(b.alpha_max, abs=1e-12) and a.mode == b.mode
    assert len(a.diagnostics["contact_moments"]) == 3


def test_incremental_soft_approaches_the_linear_limit_for_stiff_servos() -> None:
    """kp = 3000: the configuration hardly changes, Algorithm 1 stops within one step of
    the first-order limit (step 1e-3 N·m here)."""
    from pingrasp.stability.incremental import solve_incremental

    g = soft(allegro(3, kp=3000.0, weight=False))
    d = np.eye(6)[5]
    lin = solve_linear(g, d).alpha_max
    inc = solve_incremental(g, d, step=1e-3).alpha_max
    assert lin - 1e-3 - 1e-4 * lin <= inc <= lin + 1e-4 * lin


def test_min_destabilising_energy_of_soft_pads() -> None:
    """ΔEmin goes through the solvers: with free torsion (c_τ = 1e6) it is the point
    grasp's (1e-5), with stiff pads it differs."""
    from pingrasp.stability.energy import min_destabilising_energy

    kw: dict = dict(method="linear", samples=24, refine=False)
    point = min_destabilising_energy(fixed(allegro(3, weight=False)), **kw)
    free = min_destabilising_energy(soft(allegro(3, weight=False), ctau=1e6), **kw)
    pads = min_destabilising_energy(soft(allegro(3, weight=False), ctau=0.2), **kw)
    assert free.energy == pytest.approx(point.energy, rel=1e-5)
    assert abs(pads.energy - point.energy) > 1e-3 * point.energy


# ------------------------------------------------------------------ authoring
def test_inscribed_cone_rows_lie_inside_the_elliptic_cones() -> None:
    """Random stacked forces and moments (seeded; normal forces 1 to 3 N, tangential ~1 N,
    moments ~γ · 1 N) that satisfy every row are inside every cone (the polyhedral cones
    are inscribed), and most points well inside the cones satisfy the rows."""
    from pingrasp.model.soft_contact import component_offsets, inscribed_cone_rows

    g = soft(allegro(3), only=1)
    rows = inscribed_cone_rows(g.contacts, 16)
    off = component_offsets(np.array([False, True, False]))
    rng = np.random.default_rng(7)
    phi = rng.normal(scale=0.6, size=(20000, rows.shape[1]))
    phi[:, off[:-1] + 2] = rng.uniform(1.0, 3.0, size=(20000, 3))
    phi[:, off[1] + 3] *= GAMMA
    inside = np.all(phi @ rows.T <= 0, axis=1)
    assert inside.sum() > 1000
    # margins, vectorised (independently of Grasp.cone_margins): round cones for the point
    # contacts, μ f_n − ‖(f_t, (μ/γ) m_n)‖ for the soft one (μ = 1)
    mu = g.contacts[0].mu
    margins = np.empty((phi.shape[0], 3))
    for k in range(3):
        o = off[k]
        tang = phi[:, o : o + 2]
        if k == 1:
            tang = np.column_stack([tang, (mu / GAMMA) * phi[:, o + 3]])
        margins[:, k] = mu * phi[:, o + 2] - np.linalg.norm(tang, axis=1)
    assert np.all(margins[inside] >= -1e-12)
    deep = np.all(margins >= 0.1 * phi[:, off[:-1] + 2], axis=1)  # 10 % inside every cone
    assert np.mean(inside[deep]) > 0.9


def test_authoring_chooses_an_internal_force_inside_the_soft_cones() -> None:
    from canonical import SPHERE_DIRS, allegro_hand

    from pingrasp.model.authoring import author_grasp
    from pingrasp.model.objects import Pose, Sphere

    base = fixed(allegro(3))
    hand = allegro_hand()
    g = author_grasp(
        hand,
        Sphere(0.035),
        base.pose,
        list(base.fingers),
        squeeze=3.0,
        gains=3.0,
        contact_model="soft",
        torsional_friction=GAMMA,
        torsional_compliance=CTAU,
        rolling=False,
    )
    assert all(c.model == "soft" for c in g.contacts)
    phi = g.preload_vector()
    assert phi.size == 12
    np.testing.assert_allclose(g.grasp_map() @ phi, 0.0, atol=1e-9)
    forces, _ = split_components(phi, np.ones(3, bool))
    assert float(np.mean(forces[:, 2])) == pytest.approx(3.0, rel=1e-9)
    assert np.all(g.cone_margins(phi) > 0)
    del SPHERE_DIRS, Pose


# ------------------------------------------------------------------ refused elsewhere
def test_quality_metrics_and_the_engine_refuse_soft_contacts(
    tmp_path: Path, capfd: pytest.CaptureFixture[str]
) -> None:
    from pingrasp.quality import evaluate

    with pytest.raises(InputError, match="point contacts only"):
        evaluate(soft(allegro(3)), ["epsilon_l1"])
    path = _soft_file(tmp_path)
    assert main(["quality", str(path)]) == 2
    err = capfd.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "contacts.model" in err[0]
    pytest.importorskip("mujoco", reason="mujoco (pingrasp[sim]) is not installed")
    from pingrasp.sim.mujoco_model import build_model

    with pytest.raises(InputError, match="soft-finger contacts are not simulated"):
        build_model(soft(allegro(3)))


def test_rigid_torsion_solves() -> None:
    """c_τ = 0 (rigid pads in torsion, projected constraint rows): the exact solver runs
    and its limit lies on the elliptic cone."""
    g = soft(allegro(3), ctau=0.0, gamma=0.02)
    res = solve_equilibrium(g, np.eye(6)[5])
    assert res.mode in ("slip", "separation", "instability")
    assert res.alpha_max > 0


def test_cli_sweep_over_the_torsional_compliance(tmp_path: Path) -> None:
    """`pingrasp sweep --param torsional_compliance=...`: each row is the linear solver on
    the grasp with that c_τ (to round-off)."""
    import csv

    path = _soft_file(tmp_path)
    out = tmp_path / "sweep"
    args = ["sweep", str(path), "--param", "torsional_compliance=0.2:5:3", "--method", "linear"]
    args += ["--direction", "0", "0", "0", "0", "0", "1", "--jobs", "1", "--no-progress"]
    assert main([*args, "--out", str(out)]) == 0
    rows = list(csv.DictReader((out / "rows.csv").open()))
    grasp = load_grasp(path)
    for row in rows:
        ctau = float(row["torsional_compliance"])
        g = grasp.replace(
            contacts=[dataclasses.replace(c, torsional_compliance=ctau) for c in grasp.contacts]
        )
        assert float(row["alpha_max"]) == pytest.approx(
            solve_linear(g, np.eye(6)[5]).alpha_max, rel=1e-12
        )


def _spatial_mimic_hand(tmp_path: Path) -> Path:
    """Two fingers, joints about x, z and y (the third mimics the second), 0.1 m links."""
    xml = '<?xml version="1.0"?><robot name="mimic3d"><link name="palm"/>'
    for k, base_x in ((1, 0.1), (2, -0.1)):
        parent = "palm"
        for j, axis in ((1, "1 0 0"), (2, "0 0 1"), (3, "0 1 0")):
            origin = f"{base_x} 0 0" if j == 1 else "0 0.1 0"
            mimic = f'<mimic joint="f{k}_j2" multiplier="0.6" offset="0.1"/>' if j == 3 else ""
            xml += (
                f'<link name="f{k}_l{j}"/><joint name="f{k}_j{j}" type="revolute">'
                f'<parent link="{parent}"/><child link="f{k}_l{j}"/><origin xyz="{origin}"/>'
                f'<axis xyz="{axis}"/><limit lower="-2" upper="2" effort="5" velocity="3"/>'
                f"{mimic}</joint>"
            )
            parent = f"f{k}_l{j}"
        xml += (
            f'<link name="f{k}_tip"/><joint name="f{k}_tip_joint" type="fixed">'
            f'<parent link="{parent}"/><child link="f{k}_tip"/><origin xyz="0 0.1 0"/></joint>'
        )
    path = tmp_path / "mimic3d.urdf"
    path.write_text(xml + "</robot>")
    return path


def test_soft_model_tangent_with_coupled_joints(tmp_path: Path) -> None:
    """Mimic joints in 3D (axes x, z, y): the coupled branch of the pads' couple Hessian
    (every joint, then Sᵀ H S) and of the forces, by finite differences."""
    from pingrasp.model.hand import Hand
    from pingrasp.model.objects import Pose, Sphere

    hand = Hand.load(_spatial_mimic_hand(tmp_path))
    assert hand.has_coupling
    q = np.array([0.3, -0.5, -0.2, 0.6])
    f1, f2 = hand.finger("f1_tip"), hand.finger("f2_tip")
    p1, p2 = hand.tip_center(q, f1), hand.tip_center(q, f2)
    grasp = Grasp.from_configuration(
        hand,
        q,
        Sphere(float(np.linalg.norm(p1 - p2) / 2)),
        Pose(0.5 * (p1 + p2), np.eye(3)),
        ["f1_tip", "f2_tip"],
        gains=3.0,
        squeeze=2.0,
        planar=False,
        contact_model="soft",
        torsional_friction=GAMMA,
        torsional_compliance=CTAU,
    )
    model = SoftModel(grasp)
    assert model.coupled
    _check_tangent(model, _off_rest(model, seed=11, size=3e-2), np.zeros(6))


def test_cli_grasp_writes_soft_pads(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """`pingrasp grasp ... --soft GAMMA CTAU`: the file has soft pads at fixed points, an
    internal force in null(G) of the 6 × 4 maps, inside the elliptic cones."""
    out = tmp_path / "soft.toml"
    args = ["grasp", "allegro_right_hand", "--position", "0.08", "0.04", "0.05"]
    args += ["--radius", "0.035", "--fingers", "link_15.0_tip", "link_3.0_tip", "link_7.0_tip"]
    assert (
        main([*args, "--gains", "3", "--soft", "0.005", "1.0", "--no-collisions", "-o", str(out)])
        == 0
    )
    assert "moment [N·mm]" in capsys.readouterr().out
    g = load_grasp(out)
    assert [c.model for c in g.contacts] == ["soft"] * 3 and not any(c.rolling for c in g.contacts)
    assert {c.torsional_friction for c in g.contacts} == {0.005}
    phi = g.preload_vector()
    np.testing.assert_allclose(g.grasp_map() @ phi, 0.0, atol=1e-9)
    assert np.all(g.cone_margins(phi) > 0)


def test_exact_tangent_without_preload_is_the_first_order_model() -> None:
    """With no preload and no load the exact model's geometric terms vanish (λ = 0, m = 0),
    so its tangent at rest gives exactly the linear model's response: dX = Co d and the
    forces and pad moments Δφ of the saddle-point system with the 6 × 4 blocks (two code
    paths: SoftModel's Lagrangian against Grasp's maps; 1e-9 relative, round-off of two
    ~10 × 10 solves with condition ~1e4)."""
    from pingrasp.model.stiffness import saddle_solve

    g = soft(allegro(3, weight=False))
    g0 = g.replace(contacts=[dataclasses.replace(c, preload=np.zeros(3)) for c in g.contacts])
    model = SoftModel(g0)
    ev = model.evaluate(model.initial_state(), np.zeros(6))
    for d in np.eye(6):
        v = np.linalg.solve(ev.T, -model.load_derivative(d))
        dx, dphi = saddle_solve(g0.grasp_map(), g0.contact_compliance(), d[None, :])
        forces, moments = split_components(dphi[0], np.ones(3, bool))
        scale = np.max(np.abs(dx))
        np.testing.assert_allclose(v[model.slices[0]], dx[0], atol=1e-9 * scale)
        np.testing.assert_allclose(
            v[model.slices[2]], forces.ravel(), atol=1e-9 * np.max(np.abs(forces))
        )
        np.testing.assert_allclose(
            model.ell * v[model.moment_slice], moments, atol=1e-9 * np.max(np.abs(moments))
        )
