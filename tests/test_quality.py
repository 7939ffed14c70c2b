"""Tests of pingrasp.quality: closed-form grasps, invariances, an independent ε, the CLI."""

from __future__ import annotations

import itertools
import json
import math

import numpy as np
import pytest
from canonical import allegro, paper, planar_hand
from scipy.optimize import minimize_scalar

from pingrasp import quality as Q
from pingrasp.cli import main
from pingrasp.exceptions import InputError, UnknownNameError
from pingrasp.model.contact import Space, contact_frame, grasp_map
from pingrasp.model.grasp import Grasp
from pingrasp.model.objects import Disc, Pose

PLANAR, SPATIAL = Space.planar(), Space.spatial()


# ------------------------------------------------------------------ helpers (independent)
def _frames(normals: np.ndarray) -> np.ndarray:
    return np.array([contact_frame(n) for n in normals])


def _sphere_contacts(dirs: np.ndarray, radius: float) -> tuple[np.ndarray, np.ndarray]:
    """Contact points on a sphere at the origin along unit ``dirs``, inward normals."""
    u = dirs / np.linalg.norm(dirs, axis=1, keepdims=True)
    return radius * u, -u


def _my_primitives(points, normals, mu, edges, scale, planar):
    """Primitive wrenches written out from scratch: f = n + μ(cos t1 + sin t2), m = r × f."""
    out = []
    for p, n in zip(points, normals, strict=True):
        n = n / np.linalg.norm(n)
        if planar:
            t = np.array([-n[1], n[0], 0.0])
            forces = [n + mu * t, n - mu * t]
        else:
            a = np.array([1.0, 0.0, 0.0]) if abs(n[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
            t1 = np.cross(n, a)
            t1 /= np.linalg.norm(t1)
            t2 = np.cross(n, t1)
            # any tangent basis: the cone's edge set is the same up to a rotation about n,
            # so start the edges at a random phase too (ε depends on it only through the
            # polygon's orientation, which the code fixes by its own t1: match that below)
            forces = []
            for j in range(edges):
                th = 2 * math.pi * j / edges
                forces.append(n + mu * (math.cos(th) * t1 + math.sin(th) * t2))
        rows = []
        for f in forces:
            m = np.cross(p, f)
            rows.append([f[0], f[1], m[2] / scale] if planar else [*f, *(m / scale)])
        out.append(np.array(rows))
    return out


def _brute_epsilon(points: np.ndarray) -> float:
    """Inradius about 0 of conv(points) by enumerating every supporting hyperplane."""
    d = points.shape[1]
    best = math.inf
    big = np.max(np.abs(points))
    for idx in itertools.combinations(range(len(points)), d):
        sub = points[list(idx)]
        diffs = sub[1:] - sub[0]
        _, sv, vt = np.linalg.svd(diffs)
        if sv.size < d - 1 or sv[d - 2] < 1e-9 * big:
            continue  # not affinely independent
        a = vt[-1]
        b = float(a @ sub[0])
        side = points @ a - b
        if np.all(side <= 1e-11 * big):
            pass
        elif np.all(side >= -1e-11 * big):
            a, b = -a, -b
        else:
            continue
        best = min(best, -b if b < 0 else b) if b >= -1e-14 else min(best, b)
    return best


def _support(prims: list[np.ndarray], u: np.ndarray, norm: str) -> float:
    if norm == "l1":
        return max(0.0, max(float(np.max(p @ u)) for p in prims))
    return sum(max(0.0, float(np.max(p @ u))) for p in prims)


def _random_spatial(rng: np.random.Generator, n: int = 3):
    dirs = rng.normal(size=(n, 3))
    pts, nrm = _sphere_contacts(dirs, rng.uniform(0.02, 0.1))
    # move the points off the sphere a little so that the normals are not concurrent
    pts = pts + 0.3 * np.linalg.norm(pts[0]) * rng.normal(size=pts.shape) * 0.1
    return pts, nrm


# ------------------------------------------------------------------ closed-form cases
@pytest.mark.parametrize("mu", [0.3, 1.0, 2.0])
@pytest.mark.parametrize("ratio", [1.0, 0.5, 2.0])
def test_antipodal_disc_epsilon_and_closure(mu, ratio):
    """Paper grasp (antipodal on a disc of radius r): ε_L1 = 1/√(1 + μ⁻² + (μ r/L)⁻²)."""
    g = paper(mu=mu)
    r = 0.1
    scale = r / ratio  # r / L = ratio
    rep = Q.evaluate(g, ["force_closure", "force_closure_margin", "epsilon_l1"], torque_scale=scale)
    expected = 1.0 / math.sqrt(1.0 + mu**-2 + (mu * ratio) ** -2)
    # the hull is exact (planar cones have 2 edges); Qhull's plane offsets are good to
    # ~1e-15 relative
    assert rep.epsilon_l1 == pytest.approx(expected, rel=1e-12)
    assert rep.force_closure is True
    # the internal force along the normals is at μ/√(1+μ²) from both cone sides
    assert rep.force_closure_margin == pytest.approx(mu / math.sqrt(1 + mu * mu), abs=1e-9)
    assert rep.edges == 2


def test_antipodal_default_torque_scale_is_bounding_radius():
    rep = Q.evaluate(paper(), ["epsilon_l1"])
    assert rep.torque_scale == pytest.approx(0.1)
    assert rep.epsilon_l1 == pytest.approx(1 / math.sqrt(3), rel=1e-12)


@pytest.mark.parametrize("mu", [0.2, 0.8])
def test_three_contacts_at_120_deg_on_a_sphere(mu):
    """Symmetric squeeze along the normals is optimal (C3 averaging of a concave margin)."""
    ang = 2 * np.pi * np.arange(3) / 3
    pts, nrm = _sphere_contacts(np.column_stack([np.cos(ang), np.sin(ang), 0 * ang]), 0.05)
    g = grasp_map(pts, _frames(nrm), np.zeros(3), SPATIAL)
    fc = Q.force_closure_map(g, mu, 3)
    assert fc.closure and fc.rank_ok
    assert fc.margin == pytest.approx(mu / math.sqrt(1 + mu * mu), abs=1e-9)
    phi = fc.internal_force
    assert np.linalg.norm(g @ phi) < 1e-9
    # ε against the brute-force hull (independent primitives, 4 edges: 13 points in 6D)
    prims = _my_primitives(pts, nrm, mu, 4, 0.05, planar=False)
    mine = Q.wrench_space(Q.primitive_wrenches(g, mu, 3, 4, Q.wrench_scaling(range(6), 0.05)), "l1")
    assert mine.epsilon > 0
    assert mine.epsilon == pytest.approx(
        _brute_epsilon(np.vstack([np.zeros((1, 6)), *prims])), abs=1e-9
    )


def test_frictionless_antipodal_is_not_force_closure():
    pts = np.array([[0.1, 0.0, 0.0], [-0.1, 0.0, 0.0]])
    nrm = np.array([[-1.0, 0.0, 0.0], [1.0, 0.0, 0.0]])
    g = grasp_map(pts, _frames(nrm), np.zeros(3), PLANAR)
    fc = Q.force_closure_map(g, 0.0, 2)
    assert not fc.closure and not fc.rank_ok
    ws = Q.wrench_space(Q.primitive_wrenches(g, 0.0, 2), "l1")
    assert ws.epsilon == 0.0 and ws.volume == 0.0
    # with friction the same contacts are force closure
    assert Q.force_closure_map(g, 0.5, 2).closure


def test_frictionless_six_contacts_on_a_square_are_force_closure():
    """Two pushes per side pair offset ±0.5 and one per other pair: unit normal forces balance."""
    pts = np.array(
        [[1, 0.5, 0], [-1, -0.5, 0], [1, -0.5, 0], [-1, 0.5, 0], [0, 1, 0], [0, -1, 0]], float
    )
    nrm = np.array([[-1, 0, 0], [1, 0, 0], [-1, 0, 0], [1, 0, 0], [0, -1, 0], [0, 1, 0]], float)
    g = grasp_map(pts, _frames(nrm), np.zeros(3), PLANAR)
    fc = Q.force_closure_map(g, 0.0, 2)
    assert fc.closure
    assert fc.margin == pytest.approx(1.0, abs=1e-9)  # all φ_n = 1 is optimal (mean 1)


def test_hand_singularity_distance_zero_for_stretched_fingers():
    hand = planar_hand()
    q = np.zeros(hand.nq)  # both fingers straight up: tips at (±0.1, 0.3)
    g = Grasp.from_configuration(
        hand,
        q,
        Disc(0.1),
        Pose(np.array([0.0, 0.3, 0.0]), np.eye(3)),
        ["finger1_tip", "finger2_tip"],
        squeeze=2.0,
    )
    rep = Q.evaluate(g, ["hand_singularity_distance", "manipulability", "pcr", "force_closure"])
    assert rep.hand_singularity_distance == pytest.approx(0.0, abs=1e-12)
    assert rep.manipulability is None and "manipulability" in rep.notes  # Kc does not exist
    assert rep.pcr is None and "pcr" in rep.notes
    assert rep.force_closure is True  # the contacts do not know the fingers are stretched
    assert Q.hand_singularity_distance(paper()) > 1e-2


# ------------------------------------------------------------------ invariances
def _rotation(rng):
    q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    return q * np.sign(np.linalg.det(q))


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_epsilon_invariant_to_the_world_frame(seed):
    rng = np.random.default_rng(seed)
    pts, nrm = _random_spatial(rng)
    origin = rng.normal(size=3) * 0.01
    rot, shift = _rotation(rng), rng.normal(size=3)
    base = grasp_map(pts, _frames(nrm), origin, SPATIAL)
    moved_frames = np.array([rot @ f for f in _frames(nrm)])
    moved = grasp_map(pts @ rot.T + shift, moved_frames, rot @ origin + shift, SPATIAL)
    s = Q.wrench_scaling(range(6), 0.05)
    for norm in ("l1", "linf"):
        a = Q.wrench_space(Q.primitive_wrenches(base, 0.7, 3, 5, s), norm)
        b = Q.wrench_space(Q.primitive_wrenches(moved, 0.7, 3, 5, s), norm)
        assert b.epsilon == pytest.approx(a.epsilon, abs=1e-12)
        assert b.volume == pytest.approx(a.volume, rel=1e-9)
    fa, fb = Q.force_closure_map(base, 0.7, 3), Q.force_closure_map(moved, 0.7, 3)
    assert fb.margin == pytest.approx(fa.margin, abs=1e-9)


@pytest.mark.parametrize("s", [0.1, 3.0])
def test_epsilon_scales_with_the_torque_scale(s):
    """Lengths × s with L × s leave ε unchanged; the planar formula gives ε(L) for any L."""
    rng = np.random.default_rng(5)
    pts, nrm = _random_spatial(rng)
    g1 = grasp_map(pts, _frames(nrm), np.zeros(3), SPATIAL)
    g2 = grasp_map(s * pts, _frames(nrm), np.zeros(3), SPATIAL)
    e1 = Q.wrench_space(Q.primitive_wrenches(g1, 0.6, 3, 6, Q.wrench_scaling(range(6), 0.04)), "l1")
    e2 = Q.wrench_space(
        Q.primitive_wrenches(g2, 0.6, 3, 6, Q.wrench_scaling(range(6), 0.04 * s)), "l1"
    )
    assert e2.epsilon == pytest.approx(e1.epsilon, rel=1e-10)
    # a longer torque scale L shrinks the scaled moments (a contraction diag(1, L1/L2)),
    # so (L1/L2) ε(L1) <= ε(L2) <= ε(L1) for L2 >= L1 (docs/quality.md)
    lengths = (0.05, 0.1, 0.3, 1.0)
    eps = [Q.evaluate(paper(), ["epsilon_l1"], torque_scale=L).epsilon_l1 for L in lengths]
    for (l1, e1), (l2, e2) in itertools.pairwise(zip(lengths, eps, strict=True)):
        assert (l1 / l2) * e1 - 1e-12 <= e2 <= e1 + 1e-12


@pytest.mark.parametrize("seed", range(6))
def test_l1_never_exceeds_linf(seed):
    rng = np.random.default_rng(seed)
    pts, nrm = _random_spatial(rng)
    g = grasp_map(pts, _frames(nrm), np.zeros(3), SPATIAL)
    prims = Q.primitive_wrenches(g, 0.5, 3, 4, Q.wrench_scaling(range(6), 0.05))
    l1, linf = Q.wrench_space(prims, "l1"), Q.wrench_space(prims, "linf")
    assert l1.epsilon <= linf.epsilon + 1e-12
    assert l1.volume <= linf.volume * (1 + 1e-12)


def test_volume_and_epsilon_converge_as_cone_edges_grow():
    """Nested edge sets (4, 8, 16, 32) give nested hulls; the volume error falls ~ N⁻²."""
    g = allegro(3)
    eps, vol = [], []
    for n in (4, 8, 16, 32):
        ws = Q.ferrari_canny(g, "l1", edges=n)
        eps.append(ws.epsilon)
        vol.append(ws.volume)
    assert all(b >= a - 1e-12 for a, b in itertools.pairwise(eps))
    assert all(b >= a * (1 - 1e-12) for a, b in itertools.pairwise(vol))
    # successive differences shrink by 4 per doubling for an O(N⁻²) error once the edges
    # are dense (seen on this grasp: 2.37 for 4-8-16, 3.67 for 8-16-32); the finest ratio
    # must be within [3, 5]
    d = np.diff(vol)
    ratios = d[:-1] / d[1:]
    assert ratios[0] > 2.0 and 3.0 < ratios[-1] < 5.0, ratios


# ------------------------------------------------------------------ independent ε
@pytest.mark.parametrize("seed", range(8))
def test_epsilon_matches_brute_force_planar(seed):
    rng = np.random.default_rng(100 + seed)
    n = 3
    ang = rng.uniform(0, 2 * np.pi, n)
    r = rng.uniform(0.03, 0.1)
    pts = np.column_stack([r * np.cos(ang), r * np.sin(ang), np.zeros(n)])
    nrm = -pts / r
    nrm[:, :2] += 0.2 * rng.normal(size=(n, 2))  # not all through the centre
    nrm /= np.linalg.norm(nrm, axis=1, keepdims=True)
    mu, scale = rng.uniform(0.2, 1.5), rng.uniform(0.02, 0.2)
    g = grasp_map(pts, _frames(nrm), np.zeros(3), PLANAR)
    prims = Q.primitive_wrenches(g, mu, 2, 8, Q.wrench_scaling((0, 1, 5), scale))
    mine = _my_primitives(pts, nrm, mu, 2, scale, planar=True)
    for p, m in zip(prims, mine, strict=True):  # same primitives, built independently
        assert np.allclose(np.sort(p, axis=0), np.sort(m, axis=0), atol=1e-14)
    for norm in ("l1", "linf"):
        ws = Q.wrench_space(prims, norm)
        if norm == "l1":
            cloud = np.vstack([np.zeros((1, 3)), *mine])
        else:
            local = [np.vstack([np.zeros((1, 3)), m]) for m in mine]
            cloud = np.array([sum(c) for c in itertools.product(*local)])
        brute = _brute_epsilon(cloud)
        expected = max(brute, 0.0)
        # both are exact: Qhull's facet offsets vs an SVD plane through 3 points
        assert ws.epsilon == pytest.approx(expected, abs=1e-9)


@pytest.mark.parametrize("seed", range(4))
@pytest.mark.parametrize("norm", ["l1", "linf"])
def test_epsilon_is_the_minimum_of_the_support_function_spatial(seed, norm):
    """h(u) = max over the GWS of u·w, written out independently: h(normal) = ε, h >= ε."""
    rng = np.random.default_rng(200 + seed)
    pts, nrm = _random_spatial(rng)
    g = grasp_map(pts, _frames(nrm), np.zeros(3), SPATIAL)
    scale = 0.05
    prims = Q.primitive_wrenches(g, 0.8, 3, 5, Q.wrench_scaling(range(6), scale))
    ws = Q.wrench_space(prims, norm, Q.wrench_scaling(range(6), scale))
    if ws.epsilon == 0:
        pytest.skip("not force closure with these cones")
    assert _support(prims, ws.scaled_normal, norm) == pytest.approx(ws.epsilon, abs=1e-9)
    u = rng.normal(size=(4000, 6))
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    h = np.array([_support(prims, v, norm) for v in u])
    assert np.min(h) >= ws.epsilon - 1e-12
    if norm == "l1":  # small enough for the brute-force hull: C(16, 6) subsets
        assert ws.epsilon == pytest.approx(
            _brute_epsilon(np.vstack([np.zeros((1, 6)), *prims])), abs=1e-9
        )


def test_epsilon_direction_is_a_weakest_disturbance():
    """Along the reported direction the contacts can oppose exactly ε (scaled)."""
    g = paper()
    ws = Q.ferrari_canny(g, "l1")
    s = Q.wrench_scaling(g.space.object_dofs, 0.1)
    d = ws.direction
    # the contacts must supply -d: scaled, -s·d is along the facet normal
    v = -s * d
    assert np.allclose(v / np.linalg.norm(v), ws.scaled_normal, atol=1e-12)


# ------------------------------------------------------------------ PCR, SynGrasp metrics
def test_pcr_matches_a_one_dimensional_search_on_the_paper_grasp():
    """Two planar contacts: one controllable internal force, so PCR is a 1-D max-min."""
    g = paper()
    e = Q.controllable_internal_forces(g)
    assert e.shape[1] == 1
    kc, gm, ko = g.contact_stiffness(), g.grasp_map(), g.object_stiffness()
    w = g.base_load[[0, 1, 5]]
    base = g.preload_vector() - kc @ gm.T @ np.linalg.solve(ko, w)
    jc, lim = g.hand_jacobian(), np.asarray(g.hand.model.effortLimit)

    def margin(y: float) -> float:
        phi = base + e[:, 0] * y
        f = phi.reshape(2, 2)
        out = [(1.0 * fk[1] - abs(fk[0])) / math.sqrt(2.0) for fk in f] + [fk[1] for fk in f]
        tau = jc.T @ phi
        out += [(lim[j] - abs(tau[j])) / np.linalg.norm(jc[:, j]) for j in range(jc.shape[1])]
        return min(out)

    ys = np.linspace(-200, 200, 4001)  # the max-min is concave in y: one peak
    y0 = ys[np.argmax([margin(y) for y in ys])]
    res = minimize_scalar(
        lambda y: -margin(y),
        bounds=(y0 - 0.2, y0 + 0.2),
        method="bounded",
        options={"xatol": 1e-12},
    )
    assert Q.pcr(g) == pytest.approx(-res.fun, abs=1e-7)  # the bounded search's accuracy


def test_pcr_unbounded_without_limits_and_lower_under_load():
    g = paper()
    assert Q.pcr(g, torque_limits=np.full(g.hand.nv, np.inf)) == math.inf
    rest = Q.pcr(g, wrench=[0.0, 0.0, 0.0])
    assert Q.pcr(g) < rest  # the weight uses up some of the friction
    assert Q.pcr(g, max_normal_force=6.0) <= Q.pcr(g)
    with pytest.raises(InputError, match="torque_limits"):
        Q.pcr(g, torque_limits=[1.0, 2.0])


def test_sigma_isotropy_and_manipulability_definitions():
    g = paper()
    rep = Q.evaluate(g, ["sigma_min_G", "isotropy_G", "manipulability"])
    sv = np.linalg.svd(np.diag([1, 1, 1 / 0.1]) @ g.grasp_map(), compute_uv=False)
    assert rep.sigma_min_G == pytest.approx(sv[-1], rel=1e-12)
    assert rep.isotropy_G == pytest.approx(sv[-1] / sv[0], rel=1e-12)
    # V from the compliant quasi-static model by finite differences of the linear solver:
    # a reference-joint change δq_r moves the object by Ko⁻¹ G Kc J δq_r
    v = np.linalg.solve(
        g.object_stiffness(), g.grasp_map() @ g.contact_stiffness() @ g.hand_jacobian()
    )
    v[2] *= 0.1
    assert rep.manipulability == pytest.approx(
        np.prod(np.linalg.svd(v, compute_uv=False)), rel=1e-10
    )


# ------------------------------------------------------------------ evaluate / report
def test_report_is_json_and_name_addressable():
    rep = Q.evaluate(paper(), Q.CLASSICAL)
    data = json.loads(rep.to_json())
    assert set(Q.CLASSICAL) <= set(data) and data["units"]["pcr"] == "N"
    assert rep["epsilon_l1"] == rep.epsilon_l1
    assert list(rep.row()) == list(Q.CLASSICAL)
    with pytest.raises(UnknownNameError, match="epsilon_l1"):
        rep["epsilonl1"]
    with pytest.raises(UnknownNameError):
        Q.evaluate(paper(), ["nope"])
    with pytest.raises(InputError, match="edges"):
        Q.evaluate(paper(), edges=2)
    with pytest.raises(InputError, match="torque_scale"):
        Q.evaluate(paper(), torque_scale=-1.0)
    assert set(Q.METRICS) == set(Q.UNITS)


def test_worst_alpha_is_the_smallest_over_the_task_directions():
    from pingrasp.paper.casestudy import TASK_DIRECTIONS

    rep = Q.evaluate(paper(), ["worst_alpha"], task=TASK_DIRECTIONS)
    # MODEL.md reference with the weight: 2.0225 N for (−1, −1)/√2 (slip), the smallest
    assert rep.worst_alpha == pytest.approx(2.0225, abs=1e-3)
    assert rep.worst_alpha_mode == "slip"
    assert len(rep.alphas) == 6 and rep.worst_alpha == min(rep.alphas)


def test_allegro_four_fingers_classical_metrics():
    g = allegro(4)
    rep = Q.evaluate(g, ["force_closure", "epsilon_l1", "hand_singularity_distance", "pcr"])
    assert rep.force_closure and rep.epsilon_l1 > 0 and rep.edges == 8
    assert rep.hand_singularity_distance > 0 and rep.pcr > 0


# ------------------------------------------------------------------ CLI
def test_cli_quality_json(capsys):
    code = main(
        [
            "quality",
            "paper_planar",
            "--json",
            "-",
            "--metric",
            "epsilon_l1",
            "--metric",
            "force_closure",
        ]
    )
    assert code == 0
    data = json.loads(capsys.readouterr().out)
    assert data["metrics"] == ["force_closure", "epsilon_l1"]
    assert data["epsilon_l1"] == pytest.approx(1 / math.sqrt(3), rel=1e-12)
    assert data["force_closure"] is True and data["units"]["epsilon_l1"].startswith("N")


def test_cli_quality_table_and_file(tmp_path, capsys):
    out = tmp_path / "q.json"
    assert main(["quality", "paper_planar", "--json", str(out), "--metric", "pcr"]) == 0
    text = capsys.readouterr().out
    assert "pcr" in text and "[N]" in text
    assert json.loads(out.read_text())["pcr"] > 0


@pytest.mark.parametrize(
    "argv, field",
    [
        (["quality", "paper_planar", "--metric", "epsilonl1"], "epsilon_l1"),
        (["quality", "paper_planar", "--edges", "2"], "--edges"),
        (["quality", "paper_planar", "--torque-scale", "-1"], "--torque-scale"),
        (["quality", "no_such_grasp.toml"], "no_such_grasp"),
    ],
)
def test_cli_quality_bad_input(argv, field, capsys):
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("pingrasp: error:") and field in err


# ------------------------------------------------------------------ compare-metrics
def test_analyse_family_on_synthetic_rows():
    from pingrasp.paper.compare_metrics import analyse_family

    rows = [
        {
            "status": "ok",
            "kp": k,
            "contact_angle": 0.0,
            "epsilon_l1": 0.5,
            "sigma_min_G": 1.0,
            "min_energy": e,
            "worst_alpha": a,
            "worst_mode": m,
            "force_closure": True,
        }
        for k, e, a, m in [
            (0.1, 0.0, 0.0, "base_load_not_held"),
            (1.0, 0.01, 0.2, "instability"),
            (2.0, 0.02, 1.0, "slip"),
        ]
    ] + [{"status": "unreachable", "kp": 3.0, "contact_angle": 1.0}]
    s = analyse_family(rows, 0.7, 2)
    assert s["analysed"] == 3 and s["stable_at_rest"] == 2
    assert s["spearman_all"]["epsilon_l1~worst_alpha"]["rho"] is None  # ε constant
    assert s["spearman_all"]["min_energy~worst_alpha"]["rho"] == pytest.approx(1.0)
    assert s["best"]["epsilon_l1"]["tied_at_best"] == 3
    assert s["best"]["epsilon_l1"]["tied_holding"] == 1
    assert s["best"]["worst_alpha"]["top"][0]["verdict"] == "holds"
    assert s["spread_over_gains"]["epsilon_l1"] == 0.0  # one geometry, three gains
    assert s["spread_over_gains"]["worst_alpha"] == pytest.approx(1.0)
    e = s["epsilon_top_quartile"]
    assert (e["not_holding"], e["drops_weight"], e["folds"]) == (2, 1, 1)


@pytest.mark.slow
def test_compare_metrics_quick(tmp_path, capsys):
    assert main(["compare-metrics", "--out", str(tmp_path), "--quick"]) == 0
    data = json.loads((tmp_path / "compare_metrics.json").read_text())
    assert {"fig4", "fig4_no_weight", "allegro"} <= set(data)
    assert "What each metric would choose" in (tmp_path / "compare_metrics.md").read_text()


@pytest.mark.slow  # metrics=None also runs the equilibrium solver (ΔEmin): ~10 s
def test_linf_skipped_by_default_when_the_hull_is_large():
    g = allegro(4)  # (8 + 1)^4 = 6561 Minkowski sums in 6-D
    rep = Q.evaluate(g, None, edges=8)
    assert rep.epsilon_linf is None and "skipped" in rep.notes["epsilon_linf"]
    assert rep.epsilon_l1 is not None
    small = Q.evaluate(g, ["epsilon_linf"], edges=3)  # named: computed (4^4 = 256 sums)
    assert small.epsilon_linf >= Q.evaluate(g, ["epsilon_l1"], edges=3).epsilon_l1


def test_viewer_draws_the_epsilon_direction():
    pytest.importorskip("meshcat")
    import meshcat

    from pingrasp.viz.meshcat.recorder import SceneRecorder
    from pingrasp.viz.quality_view import PATH, add_epsilon_direction

    rec = SceneRecorder()
    vis = meshcat.Visualizer(window=rec)
    g = paper()
    ws = add_epsilon_direction(vis, g)
    paths = rec.paths()
    assert f"{PATH}/force/shaft" in paths and f"{PATH}/force/head" in paths
    # the shaft is along the force part of the weakest direction, from the object origin
    t = rec.world_transform(f"{PATH}/force/shaft")
    axis = t[:3, 1] / np.linalg.norm(t[:3, 1])
    f = np.array([ws.direction[0], ws.direction[1], 0.0])
    assert np.allclose(axis, f / np.linalg.norm(f), atol=1e-9)


def test_metric_maps_figure(tmp_path):
    pytest.importorskip("matplotlib")
    from pingrasp.viz.quality_plots import metric_maps

    rows = [
        {
            "status": "ok",
            "kp": k,
            "contact_angle": a,
            "epsilon_l1": 0.5 - a,
            "worst_alpha": k * (1 - a),
            "worst_mode": "unstable_at_rest" if k < 0.5 else "slip",
        }
        for k in (0.1, 1.0, 2.0)
        for a in (-0.5, 0.0)
    ] + [{"status": "unreachable", "kp": 0.1, "contact_angle": 0.5}]
    out = metric_maps(rows, tmp_path / "m.png", threshold=0.7, title="t")
    assert out.stat().st_size > 10_000 and out.read_bytes()[:4] == b"\x89PNG"


def test_qhull_failure_is_reported_not_hidden(monkeypatch):
    from scipy.spatial import QhullError

    def broken(points, *args, **kwargs):
        raise QhullError("QH6271 qhull topology error (simulated)")

    monkeypatch.setattr(Q, "ConvexHull", broken)
    rep = Q.evaluate(paper(), ["epsilon_l1", "force_closure"])
    assert rep.epsilon_l1 is None and "Qhull could not build" in rep.notes["epsilon_l1"]
    assert rep.force_closure is True
    from pingrasp.exceptions import SolverError

    with pytest.raises(SolverError, match="fewer cone edges"):
        Q.ferrari_canny(paper(), "l1")
