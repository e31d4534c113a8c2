"""The one home of the manipulability measures (numba against NumPy against SVD) and of the
task-space targets."""

import numpy as np
import pytest
from kin_helpers import random_chain

from modarm.errors import RequestError
from modarm.kinematics import as_targets, jacobian, random_q
from modarm.kinematics import manipulability as M
from modarm.kinematics.targets import planar_poses, stack_poses


def _matrices(rng, m, n, count=150):
    for _ in range(count):
        J = rng.normal(size=(m, n))
        if rng.random() < 0.3:  # near-singular: last row almost a multiple of the first
            J[-1] = J[0] * rng.normal() + 1e-7 * rng.normal(size=n)
        yield J


@pytest.mark.parametrize("m,n", [(1, 1), (1, 3), (2, 2), (2, 3), (3, 3), (3, 4), (4, 4),
                                 (6, 6), (6, 8)])
def test_sigma_min_one_equals_the_svd(m, n):
    rng = np.random.default_rng(10 * m + n)
    for J in _matrices(rng, m, n):
        sv = np.linalg.svd(J, compute_uv=False)
        # via J J^T: absolute accuracy about sqrt(eps) sigma_max (ample against a tolerance)
        assert M.sigma_min_one(J) == pytest.approx(sv[-1], rel=1e-8, abs=1e-6 * sv[0])
        assert M.sigma_min(J) == pytest.approx(sv[-1], rel=1e-12, abs=1e-15)


def test_sigma_min_is_zero_when_the_jacobian_is_wide_in_the_task():
    J = np.random.default_rng(0).normal(size=(6, 5))
    assert M.sigma_min_one(J) == 0.0 and M.sigma_min(J) == 0.0
    assert M.sigma_min(np.zeros((2, 6, 5))).tolist() == [0.0, 0.0]


def test_sigma_ratio_and_isotropy_kernels_equal_numpy():
    rng = np.random.default_rng(3)
    for J in _matrices(rng, 6, 7, 60):
        assert M.sigma_ratio_one(J) == pytest.approx(M.sigma_ratio(J), rel=1e-7, abs=1e-7)
        # near a singularity the kernel's det(J J^T) carries the round-off of the tiny
        # eigenvalue (relative error up to eps cond^2): close in absolute terms only there
        sv = np.linalg.svd(J, compute_uv=False)
        if sv[-1] > 1e-3 * sv[0]:
            assert M.isotropy_one(J) == pytest.approx(M.isotropy(J), rel=1e-9)
        else:
            assert abs(M.isotropy_one(J) - M.isotropy(J)) < 2e-3
    assert M.measure(np.eye(6, 7), "isotropy") == pytest.approx(1.0)
    with pytest.raises(RequestError, match="unknown manipulability measure"):
        M.measure(np.eye(6), "condition")


def test_scale_into_equals_scale_jacobian_with_prismatic_columns():
    rng = np.random.default_rng(4)
    chain = random_chain(rng, 7, prismatic_p=0.5)
    assert chain.prismatic.any() and not chain.prismatic.all()
    model = chain.kernel_model()
    J = jacobian(chain, random_q(chain, (), rng))
    Jc = np.empty_like(J)
    M.scale_into(model, J, Jc, 1.7)
    np.testing.assert_array_equal(Jc, M.scale_jacobian(J, 1.7, chain.prismatic))
    # revolute only: the position rows divided, as before prismatic joints existed
    np.testing.assert_array_equal(M.scale_jacobian(J, 1.7), np.r_[J[:3] / 1.7, J[3:]])


def test_targets_of_every_space():
    p = np.array([[0.1, 0.2, 0.3], [1.0, -1.0, 2.0]])
    T = as_targets(p, "position")
    assert T.shape == (2, 4, 4)
    np.testing.assert_array_equal(T[:, :3, 3], p)
    np.testing.assert_array_equal(T[:, :3, :3], np.broadcast_to(np.eye(3), (2, 3, 3)))
    np.testing.assert_array_equal(as_targets(p[:, :2], "planar-position")[:, :2, 3], p[:, :2])
    np.testing.assert_array_equal(as_targets(p, "planar-position"), T)
    # planar-pose rows (x, y, heading): Rz(heading) at (x, y, 0)
    P = as_targets(np.array([0.5, -0.2, np.pi / 2]), "planar-pose")
    np.testing.assert_allclose(P, [[0, -1, 0, 0.5], [1, 0, 0, -0.2], [0, 0, 1, 0], [0, 0, 0, 1]],
                               atol=1e-16)
    np.testing.assert_array_equal(as_targets(P, "planar-pose"), P)
    np.testing.assert_array_equal(planar_poses([[0.5, -0.2]], [np.pi / 2])[0], P)
    # every result is a new array
    assert not np.shares_memory(as_targets(P, "pose"), P)
    np.testing.assert_array_equal(stack_poses([P, np.eye(4)])[1], np.eye(4))


@pytest.mark.parametrize("target,space,match", [
    (np.eye(4), "orientation", "unknown task space"),
    (np.zeros(3), "pose", r"\(\.\.\., 4, 4\)"),
    (np.zeros((2, 2)), "position", r"\(\.\.\., 3\)"),
    (np.zeros((2, 4)), "planar-position", r"\(\.\.\., 2\) or \(\.\.\., 3\)"),
    (np.zeros((2, 2)), "planar-pose", "heading"),
])
def test_bad_targets_say_what_was_expected(target, space, match):
    with pytest.raises(RequestError, match=match):
        as_targets(target, space)

