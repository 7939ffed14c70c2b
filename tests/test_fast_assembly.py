"""The stacked (fast) model assembly equals the contact-by-contact one (issue 12, speed).

:meth:`EquilibriumModel.evaluate` builds the residual and tangent with a few stacked
matrix products; :meth:`EquilibriumModel.evaluate_reference` is the previous,
contact-by-contact implementation. They must agree to round-off on planar and spatial
grasps, rigid and compliant fingertips, at perturbed states and loads. The tolerance 1e-12
(relative to the largest entry) is round-off for sums of ~10 products (measured ≤ 3e-16).
"""

from __future__ import annotations

import numpy as np
import pytest
from canonical import allegro, paper, paper_in_3d
from scipy.linalg import null_space

from pingrasp.model.grasp import Grasp
from pingrasp.stability.model import EquilibriumModel

REL = 1e-12

GRASPS = {
    "paper": lambda: paper(),
    "paper-compliant": lambda: paper(compliance=(1e-3, 2e-3)),
    "paper-3d": lambda: paper_in_3d(),
    "allegro-3": lambda: allegro(3),
    "allegro-4-compliant": lambda: allegro(4, compliance=1e-3),
}


@pytest.mark.parametrize("name", list(GRASPS))
def test_fast_assembly_equals_the_reference(name: str) -> None:
    grasp: Grasp = GRASPS[name]()
    model = EquilibriumModel(grasp)
    rng = np.random.default_rng(7)
    rest = model.initial_state()
    for _ in range(4):
        state = model.retract(rest, 1e-2 * rng.standard_normal(model.size))
        wrench = rng.standard_normal(6)
        fast = model.evaluate(state, wrench)
        ref = model.evaluate_reference(state, wrench)
        scale = float(np.max(np.abs(ref.T)))
        np.testing.assert_allclose(fast.r, ref.r, rtol=0, atol=REL * max(scale, 1.0))
        np.testing.assert_allclose(fast.T, ref.T, rtol=0, atol=REL * scale)
        np.testing.assert_allclose(fast.points, ref.points, rtol=0, atol=1e-15)
        # the stability spectrum (LAPACK QR + eigenvalues) against SciPy's SVD null space
        margin, negatives = model.stability_spectrum(fast.T)
        npr = model.mo + model.nv
        h = 0.5 * (fast.T[:npr, :npr] + fast.T[:npr, :npr].T)
        a = fast.T[npr:, :npr]
        comp = ~model.rigid
        if np.any(comp):
            h = h + a[comp].T @ (a[comp] / model.cs.ravel()[comp][:, None])
        rigid = model.rigid & ~model.inactive
        if np.any(rigid):
            z = null_space(a[rigid])
            h = z.T @ h @ z
        eig = np.linalg.eigvalsh(0.5 * (h + h.T))
        assert margin == pytest.approx(float(eig[0]), abs=REL * float(np.max(np.abs(eig))))
        assert negatives == int(np.sum(eig < 0))


def test_vector_space_joints_use_plain_arithmetic() -> None:
    """Revolute joints with limits: q ⊕ v = q + v exactly as Pinocchio's integrate."""
    import pinocchio as pin

    model = EquilibriumModel(paper())
    assert model._vector_q
    rng = np.random.default_rng(3)
    q = model.q0 + 0.1 * rng.standard_normal(model.nv)
    dq = 0.1 * rng.standard_normal(model.nv)
    np.testing.assert_array_equal(q + dq, pin.integrate(model.hand.model, q, dq))
