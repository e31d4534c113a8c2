"""Local fault tolerance of a posture (paper Sec. 5): every k-ROD Jacobian (frozen columns
deleted) has rank m; margin = smallest singular value over all k-RODs."""

from itertools import combinations

import numpy as np
import pytest

from modarm.errors import RequestError
from modarm.faults.local import frozen_sets, local_fault_tolerance, rod_jacobians
from modarm.faults.robots import planar_chain
from modarm.kinematics import task_jacobian


def _planar_jacobian(q, lengths):
    """Own planar Jacobian: column j = z x (p - o_j)."""
    q = np.atleast_2d(q)
    cum = np.cumsum(q, axis=-1)
    pts = np.concatenate([np.zeros(q.shape[:-1] + (1, 2)),
                          np.cumsum(np.stack([lengths * np.cos(cum), lengths * np.sin(cum)], -1),
                                    axis=-2)], axis=-2)
    d = pts[..., -1:, :] - pts[..., :-1, :]  # p - o_j
    return np.stack([-d[..., 1], d[..., 0]], axis=-2)  # (..., 2, n)


def test_rod_jacobians_delete_the_frozen_columns():
    rng = np.random.default_rng(0)
    J = rng.normal(size=(5, 3, 6))
    for k in (1, 2):
        Jr, frozen = rod_jacobians(J, k)
        assert Jr.shape == (5, len(list(combinations(range(6), k))), 3, 6 - k)
        for c, f in enumerate(frozen):
            keep = [i for i in range(6) if i not in f]
            np.testing.assert_array_equal(Jr[:, c], J[:, :, keep])


def test_margin_is_min_sigma_over_rods_batch_equals_loop():
    rng = np.random.default_rng(1)
    J = rng.normal(size=(4, 7, 2, 4))
    res = local_fault_tolerance(J, k=1)
    assert res.margin.shape == (4, 7) and res.worst.shape == (4, 7, 1)
    for idx in np.ndindex(4, 7):
        sig = [np.linalg.svd(np.delete(J[idx], j, axis=1), compute_uv=False)[-1] for j in range(4)]
        assert res.margin[idx] == pytest.approx(min(sig), rel=1e-12)
        assert res.worst[idx][0] == int(np.argmin(sig))


def test_planar_3r_internal_singularities_sec5():
    """Unit planar 3R: freezing joint 1 leaves a 2R (links 2, 3) singular when theta_3 = 0;
    freezing joint 3 leaves columns 1, 2, singular when the elbow lies on the line through
    base and tool; a generic posture is locally fault tolerant."""
    L = np.ones(3)
    chain = planar_chain(L)
    q = np.array([[0.3, 0.8, 0.0],           # theta_3 = 0: ROD {2, 3} is a straight 2R
                  [0.3, 0.8, -1.6],          # theta_3 = -2 theta_2: tool on the line of link 1
                  [0.3, 0.8, 0.9]])          # generic
    J = task_jacobian(chain, q, "planar-position")
    np.testing.assert_allclose(J, _planar_jacobian(q, L), atol=1e-12)
    res = local_fault_tolerance(J, k=1)
    assert res.margin[0] < 1e-12 and res.worst[0][0] == 0
    assert res.margin[1] < 1e-12 and res.worst[1][0] == 2
    assert res.ok[2] and res.margin[2] > 0.1


def test_nearly_all_postures_are_locally_fault_tolerant_sec5():
    """Sec. 5: internal singularities are (n-1)-dimensional surfaces when n = m + k, so
    random postures are locally fault tolerant with probability one."""
    rng = np.random.default_rng(2)
    q = rng.uniform(-np.pi, np.pi, (5000, 3))
    res = local_fault_tolerance(_planar_jacobian(q, np.ones(3)), k=1, tol=1e-9)
    assert res.ok.mean() == 1.0


def test_needs_k_redundant_dofs():
    with pytest.raises(RequestError, match="n >= m \\+ k"):
        local_fault_tolerance(np.ones((3, 2, 3)), k=2)
    with pytest.raises(RequestError):
        frozen_sets(3, 3)


def test_posture_fault_tolerance_uses_the_chain_task_space():
    from modarm.faults.local import posture_fault_tolerance
    chain = planar_chain([1.0, 1.0, 1.0])
    q = np.array([[0.3, 0.8, 0.0], [0.3, 0.8, 0.9]])
    res = posture_fault_tolerance(chain, q)
    ref = local_fault_tolerance(_planar_jacobian(q, np.ones(3)))
    np.testing.assert_allclose(res.margin, ref.margin, atol=1e-12)
