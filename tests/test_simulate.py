"""Tests for pingrasp.sim (MuJoCo), `pingrasp simulate` and MJCF hands (pingrasp.model.mjcf).

Fast tests check the compiled MuJoCo model against the grasp (masses, gains, q_ref,
couplings, settings, fingertip placement by independent forward kinematics) and the CLI's
errors. The comparisons of the engine's limits with pingrasp's exact ones run
simulations and are marked slow; the tolerances are the issue's (1 % for the paper's grasp,
5 % for the Allegro grasp) and what was measured is in benchmarks/README.md.
"""

from __future__ import annotations

import json
import math
import os
import sys
from pathlib import Path

import numpy as np
import pytest

from pingrasp import Hand, analyse, load_grasp
from pingrasp.cli import main
from pingrasp.exceptions import InputError, ModelLoadError
from pingrasp.paper.casestudy import TASK_DIRECTIONS

ROOT = Path(__file__).resolve().parents[1]
PAPER = ROOT / "examples" / "paper_planar.toml"
ALLEGRO = ROOT / "examples" / "allegro_sphere.toml"
MJCF_GRASP = ROOT / "examples" / "mjcf_planar.toml"
MJCF_HAND = ROOT / "examples" / "planar_two_finger_coupled.xml"


def _paper(weight: bool = True):
    g = load_grasp(PAPER)
    return g if weight else g.replace(base_load=np.zeros(6))


# ------------------------------------------------------------------------- MJCF hands
def test_mjcf_hand_kinematics_match_the_urdf_hand():
    # independent: the same hand from the URDF; with q3 = q2 on finger 2 (the MJCF
    # coupling) every fingertip must be at the same place (to rounding, 1e-12 m)
    mj = Hand.load(MJCF_HAND)
    urdf = Hand.load("planar_two_finger")
    assert mj.joint_names == [
        "finger1_joint1",
        "finger1_joint2",
        "finger1_joint3",
        "finger2_joint1",
        "finger2_joint2",
    ]
    assert [(m.joint, m.mimicked, m.multiplier, m.offset) for m in mj.mimics] == [
        ("finger2_joint3", "finger2_joint2", 1.0, 0.0)
    ]
    assert [f.tip_radius for f in mj.fingers] == [0.01, 0.01]  # from the sphere geoms
    np.testing.assert_allclose(mj.lower_limits, -2.0944)
    np.testing.assert_allclose(mj.upper_limits, 2.0944)
    rng = np.random.default_rng(3)
    for _ in range(5):
        q = rng.uniform(-1, 1, 5)
        q_full = np.concatenate([q, [q[4]]])
        for f_mj, name in zip(mj.fingers, ("finger1_tip", "finger2_tip"), strict=True):
            p_mj = mj.tip_center(q, f_mj)
            p_urdf = urdf.tip_center(q_full, urdf.finger(name))
            np.testing.assert_allclose(p_mj, p_urdf, atol=1e-12)


def test_mjcf_grasp_file_is_analysed_by_every_command(capsys, tmp_path):
    assert main(["stiffness", str(MJCF_GRASP)]) == 0
    assert main(["analyse", str(MJCF_GRASP), "--json", str(tmp_path / "a.json")]) == 0
    data = json.loads((tmp_path / "a.json").read_text())
    modes = {r["mode"] for r in data["results"]}
    assert modes <= {"slip", "instability", "separation"}
    grasp = load_grasp(MJCF_GRASP)
    assert grasp.hand.nv == 5  # the coupled joint is not actuated
    assert main(["view", str(MJCF_GRASP), "--no-server", "--html", str(tmp_path / "v.html")]) in (
        0,
        2,  # 2 only when meshcat is missing (the view command says so)
    )


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("<robot name='x'/>", "expected an MJCF <mujoco> root"),
        ("<!DOCTYPE m [<!ENTITY a 'b'>]><mujoco/>", "DOCTYPE"),
        ("<mujoco><include file='other.xml'/></mujoco>", "<include>"),
        ("<mujoco", "not well-formed"),
    ],
)
def test_bad_mjcf_files_are_refused_with_one_line(tmp_path, text, message):
    path = tmp_path / "hand.xml"
    path.write_text(text)
    with pytest.raises(ModelLoadError, match=message):
        Hand.load(path)


def test_nonlinear_mjcf_coupling_is_refused(tmp_path):
    text = MJCF_HAND.read_text().replace('polycoef="0 1 0 0 0"', 'polycoef="0 1 0.5 0 0"')
    path = tmp_path / "hand.xml"
    path.write_text(text)
    with pytest.raises(ModelLoadError, match="non-linear polycoef"):
        Hand.from_mjcf(path)


# ------------------------------------------------------------------------- model building
mujoco = pytest.importorskip("mujoco")

from pingrasp.sim import (  # noqa: E402  (after the importorskip)
    FOLD_TIP_RADIUS,
    RampProtocol,
    SimSettings,
    SimulationResult,
    build_model,
    extrapolate,
    fold_bracket,
    simulate,
)
from pingrasp.sim.extrapolate import design, fit  # noqa: E402
from pingrasp.sim.protocol import _Run  # noqa: E402
from pingrasp.stability.model import EquilibriumModel  # noqa: E402


def test_compiled_model_holds_the_grasp_data():
    g = _paper()
    settings = SimSettings(tip_radius=2e-4)
    sim = build_model(g, settings)
    m = sim.model
    # settings
    assert m.opt.cone == mujoco.mjtCone.mjCONE_ELLIPTIC
    assert m.opt.noslip_iterations == settings.noslip_iterations >= 3
    assert m.opt.timestep == settings.timestep <= 2.5e-4
    np.testing.assert_allclose(m.opt.gravity, [0, -9.81, 0], rtol=1e-15)
    # the object: mass and solid-sphere inertia (the disc is a sphere in the plane)
    assert m.body_mass[sim.object_body] == pytest.approx(1.0, rel=1e-15)
    assert m.body_inertia[sim.object_body][2] == pytest.approx(0.5 * 1.0 * 0.1**2, rel=1e-12)
    assert int(m.body_jntnum[sim.object_body]) == 3  # slide x, slide y, hinge z
    # servos: kp, kv = kp * damping time, references = q_ref of the exact model
    q_ref = EquilibriumModel(g).q_ref
    np.testing.assert_allclose(m.actuator_gainprm[:, 0], 5.0, rtol=1e-15)
    np.testing.assert_allclose(m.actuator_biasprm[:, 1], -5.0, rtol=1e-15)
    np.testing.assert_allclose(m.actuator_biasprm[:, 2], -5.0 * settings.servo_damping_time)
    np.testing.assert_allclose(m.key_ctrl[0], q_ref, atol=1e-15)
    # fingertip contacts: radius, μ, stiff solref/solimp; gravity compensation on the hand
    for k, gid in enumerate(sim.tip_geoms):
        assert m.geom_size[gid][0] == pytest.approx(2e-4)
        assert m.geom_friction[gid][0] == g.contacts[k].mu
        np.testing.assert_allclose(m.geom_solref[gid], [1e-3, 1.0])
        np.testing.assert_allclose(m.geom_solimp[gid], settings.solimp)
    hand_bodies = [b for b in range(1, m.nbody) if b != sim.object_body]
    np.testing.assert_array_equal(m.body_gravcomp[hand_bodies], 1.0)


def test_tip_spheres_touch_the_object_at_the_contact_points():
    # independent of the MJCF writer: MuJoCo's own forward kinematics at the keyframe puts
    # each tip sphere centre r outside the contact point along the outward normal (1e-12 m)
    g = _paper()
    r = 3e-4
    sim = build_model(g, SimSettings(tip_radius=r))
    d = mujoco.MjData(sim.model)
    mujoco.mj_resetDataKeyframe(sim.model, d, 0)
    mujoco.mj_kinematics(sim.model, d)
    points, frames = g.contact_points(), g.contact_frames()
    for k, gid in enumerate(sim.tip_geoms):
        expected = points[k] - r * frames[k][:, 2]
        np.testing.assert_allclose(d.geom_xpos[gid], expected, atol=1e-12)


def test_mjcf_coupling_becomes_an_equality():
    g = load_grasp(MJCF_GRASP)
    sim = build_model(g)
    m = sim.model
    assert m.neq == 1
    assert m.eq_type[0] == mujoco.mjtEq.mjEQ_JOINT
    j3 = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, "finger2_joint3")
    j2 = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, "finger2_joint2")
    assert (m.eq_obj1id[0], m.eq_obj2id[0]) == (j3, j2)
    np.testing.assert_allclose(m.eq_data[0][:5], [0, 1, 0, 0, 0])
    assert m.nu == 5  # one servo per actuated joint
    # MJCF inertias are carried over (0.02 kg links)
    b = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "hand_finger1_joint1")
    assert m.body_mass[b] == pytest.approx(0.02)


def test_settled_grasp_holds_its_internal_forces():
    # the servos at q_ref must produce the preload φ₀ = (0, 5) N at each contact with no
    # load (the engine's settled normal forces within 0.2 %: soft-contact penetration and
    # the 0.2 mm tip shift the contact points by ~1e-4 of the lever)
    g = _paper(weight=False)
    run = _Run(build_model(g, SimSettings(tip_radius=2e-4)), RampProtocol())
    run.settle()
    for f in run.contact_forces():
        assert f is not None
        assert f[0] == pytest.approx(5.0, rel=2e-3)
        assert abs(f[1]) < 1e-2
    assert np.all(run.slip_speeds() < 1e-6)


def test_settings_and_protocol_are_validated():
    with pytest.raises(InputError, match=r"settings\.contact_timeconst"):
        SimSettings(timestep=1e-3, contact_timeconst=1e-3)
    with pytest.raises(InputError, match=r"settings\.tip_radius"):
        SimSettings(tip_radius=-1.0)
    with pytest.raises(InputError, match=r"protocol\.rate"):
        RampProtocol(rate=0.0)
    with pytest.raises(InputError, match="radii"):
        design(radii=(1e-4,))


def test_fit_recovers_a_known_plane():
    # independent: synthetic limits from known coefficients are fitted back exactly
    pts = np.array(design(radii=(1e-4, 2e-4, 3e-4, 4e-4)))
    coef = {"alpha0": 2.0, "r": -200.0, "r2": 1e5, "rate": -0.4, "timeconst": 3.0}
    alphas = (
        coef["alpha0"]
        + coef["r"] * pts[:, 0]
        + coef["r2"] * pts[:, 0] ** 2
        + coef["rate"] * pts[:, 1]
        + coef["timeconst"] * pts[:, 2]
    )
    got, residual = fit(pts, alphas)
    for key, value in coef.items():
        assert got[key] == pytest.approx(value, rel=1e-6, abs=1e-9)
    assert residual < 1e-12


def test_simulation_result_json_round_trip():
    res = SimulationResult(
        engine="mujoco",
        direction=np.array([1.0, 0.0, 0.0]),
        alpha=1.5,
        mode="slip",
        limiting_contact="finger1_tip",
        alpha_exact=1.6,
        mode_exact="slip",
        rate=0.2,
        tip_radius=1e-4,
        times=np.array([0.0, 0.1]),
        alphas=np.array([0.0, 0.02]),
        displacements=np.array([[0.0, 0.0, 0.0], [1e-4, 0.0, 2e-4]]),
        qs_displacements=np.array([[0.0, 0.0, 0.0], [np.nan, np.nan, np.nan]]),
        slip_speeds=np.array([0.0, math.inf]),
        simulated_time=3.0,
        wall_time=0.5,
        settings=SimSettings().to_dict(),
        protocol=RampProtocol().to_dict(),
        diagnostics={"alpha_start": 0.9},
    )
    back = SimulationResult.from_dict(json.loads(res.to_json()))
    assert back.to_dict() == res.to_dict()
    np.testing.assert_array_equal(back.displacements, res.displacements)
    assert np.isnan(back.qs_displacements[1]).all() and np.isinf(back.slip_speeds[1])
    assert back.relative_error == pytest.approx(1.5 / 1.6 - 1)


def _result_with_positions() -> SimulationResult:
    return SimulationResult(
        engine="mujoco",
        direction=np.array([1.0, 0.0, 0.0]),
        alpha=1.0,
        mode="held",
        limiting_contact=None,
        alpha_exact=2.0,
        mode_exact="slip",
        rate=0.2,
        tip_radius=1e-4,
        times=np.array([0.0, 1.0, 2.0]),
        alphas=np.array([0.0, 0.5, 1.0]),
        displacements=np.array([[0.0, 0.0, 0.0], [1e-3, -2e-4, 0.01], [2e-3, -4e-4, 0.02]]),
        qs_displacements=np.array([[0.0, 0.0, 0.0], [1.1e-3, -2e-4, 0.01], [np.nan] * 3]),
        slip_speeds=np.zeros(3),
        simulated_time=2.0,
        wall_time=0.1,
        diagnostics={"settled_position": [0.0, 0.27, 0.0], "qs_reference_position": [0, 0.271, 0]},
    )


def test_sim_trace_points_follow_the_displacements():
    from pingrasp.viz.sim_trace import trace_points

    engine, path = trace_points(_result_with_positions())
    np.testing.assert_allclose(engine[:, :2], [[0, 0.27], [1e-3, 0.2698], [2e-3, 0.2696]])
    np.testing.assert_allclose(path, [[0, 0.271, 0], [1.1e-3, 0.2708, 0]])  # NaN row dropped


def test_sim_trace_is_drawn_beside_the_scene():
    pytest.importorskip("meshcat")
    from pingrasp.viz.meshcat.scene import scene
    from pingrasp.viz.sim_trace import add_sim_trace

    g = _paper()
    view = scene(g, analyse(g, [[1.0, 0.0, 0.0]]))
    drawn = add_sim_trace(view, _result_with_positions())
    assert drawn == ["/pingrasp/sim_trace/engine", "/pingrasp/sim_trace/quasi_static"]
    assert any("sim_trace" in p for p in view.paths)


def test_cli_without_mujoco_names_the_extra(monkeypatch, capsys):
    monkeypatch.setitem(sys.modules, "mujoco", None)  # import mujoco -> ImportError
    assert main(["simulate", str(PAPER)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0
    assert err.startswith("pingrasp: error:") and 'pip install "pingrasp[sim]"' in err


@pytest.mark.parametrize(
    ("argv", "field"),
    [
        (["--rate", "0"], "--rate"),
        (["--tip-radius", "-1"], "--tip-radius"),
        (["--extrapolate", "--rate", "0.1"], "--extrapolate"),
        (["--fold-margin", "1.5"], "--fold-margin"),
        (["--direction", "1", "0"], "--direction"),
    ],
)
def test_cli_bad_options_fail_with_one_line(capsys, argv, field):
    assert main(["simulate", str(PAPER), *argv]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and field in err


# ------------------------------------------------------------------------- comparisons
# The tolerances: 1 % of the exact α_max for the paper's grasp, 5 % for Allegro.
PAPER_TOL = 0.01
ALLEGRO_TOL = 0.05
#: All the engine comparisons take ~20 min of one core (7 simulations per direction); they
#: run with PINGRASP_SIM_FULL=1 (`PINGRASP_SIM_FULL=1 pytest -m slow tests/test_simulate.py`,
#: or `python benchmarks/bench_simulate.py`, which prints the same comparisons). A
#: representative subset (the hardest paper case, the fold bracket's cheaper half is not
#: in it, the MJCF hand, the single-run bias) runs with every `pytest`.
FULL = pytest.mark.skipif(
    not os.environ.get("PINGRASP_SIM_FULL"),
    reason="engine comparison of ~1-3 min: set PINGRASP_SIM_FULL=1",
)


@pytest.mark.slow
@FULL
@pytest.mark.parametrize("k", range(6))
def test_paper_no_weight_task_directions_within_1_percent(k):
    g = _paper(weight=False)
    d = TASK_DIRECTIONS[k]
    ex = analyse(g, [d])[0]
    fitted = extrapolate(g, d, reference=ex)
    assert fitted.mode == ex.mode
    assert abs(fitted.relative_error) < PAPER_TOL, fitted.coefficients


@pytest.mark.slow
@pytest.mark.parametrize(
    "k", [0, pytest.param(1, marks=FULL)]
)  # (-1, -1)/√2 (the hardest: 98 % of the friction capacity is used by the weight), (1, 1)/√2
def test_paper_with_weight_within_1_percent(k):
    g = _paper()
    d = TASK_DIRECTIONS[k]
    ex = analyse(g, [d])[0]
    fitted = extrapolate(g, d, reference=ex)
    assert fitted.mode == ex.mode == "slip"
    assert abs(fitted.relative_error) < PAPER_TOL, fitted.coefficients


@pytest.mark.slow
def test_paper_with_weight_fold_is_held_below_and_lost_above():
    # along (1, 0) with the weight pingrasp folds at 6.2708 N; the engine holds 0.98 of it
    # and loses the grasp by a fold at 1.02 of it (hold protocol, 20 µm tip, 0.05 N/s)
    g = _paper()
    d = np.array([1.0, 0.0, 0.0])
    ex = analyse(g, [d])[0]
    assert ex.mode == "instability"
    br = fold_bracket(build_model(g, SimSettings(tip_radius=FOLD_TIP_RADIUS)), d, ex, 0.02)
    assert br.below.mode == "held", br.below.diagnostics
    assert br.above.mode == "instability", br.above.diagnostics
    assert br.confirmed


@pytest.mark.slow
def test_single_run_is_biased_low_and_rate_matters():
    # the reason for the extrapolation: one run with a 0.4 mm tip is low, and slower is
    # closer (paper grasp with the weight along (-1, -1)/√2)
    g = _paper()
    d = TASK_DIRECTIONS[0]
    ex = analyse(g, [d])[0]
    sim = build_model(g, SimSettings(tip_radius=4e-4))
    fast = simulate(sim, d, RampProtocol(rate=0.4), ex)
    slow = simulate(sim, d, RampProtocol(rate=0.1), ex)
    assert fast.alpha < slow.alpha < ex.alpha_max
    assert slow.relative_error < -0.02


@pytest.mark.slow
@FULL
@pytest.mark.parametrize("axis", range(6))
def test_allegro_fingertip_grasp_within_5_percent(axis):
    # one run per direction (the Allegro model steps ~10x slower than the planar one):
    # 0.1 mm contact spheres tangent at the contact points, ramp at 1 % of α_max per second
    g = load_grasp(ALLEGRO)
    d = np.zeros(6)
    d[axis // 2] = 1.0 if axis % 2 == 0 else -1.0
    ex = analyse(g, [d])[0]
    res = simulate(build_model(g), d, RampProtocol(rate=0.01 * ex.alpha_max), ex)
    assert res.mode == ex.mode == "slip"
    assert abs(res.relative_error) < ALLEGRO_TOL


# one run (0.1 mm tip, 0.2 N/s): measured +0.06 % (benchmarks/README.md); 1 % as for the paper
MJCF_TOL = 0.01


def test_mjcf_hand_is_simulated(tmp_path, capsys):
    # the example without its [analysis] directions: one simulation, along (0, 1)
    (tmp_path / MJCF_HAND.name).write_bytes(MJCF_HAND.read_bytes())
    text = MJCF_GRASP.read_text()
    start = text.index("directions = [")
    grasp_file = tmp_path / "mjcf_planar.toml"
    grasp_file.write_text(text[:start] + text[text.index("\n", start) + 1 :])
    out = tmp_path / "sim.json"
    assert (
        main(["simulate", str(grasp_file), "--direction", "0", "1", "0", "--json", str(out)]) == 0
    )
    data = json.loads(out.read_text())
    assert len(data["results"]) == 1
    entry = data["results"][0]
    assert entry["simulation"]["mode"] == entry["exact"]["mode"] == "slip"
    err = entry["simulation"]["alpha"] / entry["exact"]["alpha_max"] - 1
    assert abs(err) < MJCF_TOL


def test_cli_view_draws_the_engine_trajectories_of_a_simulate_json(tmp_path, capsys):
    pytest.importorskip("meshcat")
    sim = tmp_path / "sim.json"
    sim.write_text(json.dumps({"results": [{"simulation": _result_with_positions().to_dict()}]}))
    page = tmp_path / "page.html"
    argv = ["view", str(PAPER), "--direction", "1", "0", "0", "--html", str(page)]
    assert main([*argv, "--sim", str(sim)]) == 0
    assert "engine trajectories drawn: 1" in capsys.readouterr().out and page.is_file()
    sim.write_text('{"results": [{"exact": {}}]}')  # no simulation run in it
    assert main([*argv, "--sim", str(sim)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and err.startswith("pingrasp: error: --sim:")
