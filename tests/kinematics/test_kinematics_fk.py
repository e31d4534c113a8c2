"""numba FK / Jacobian kernels against the NumPy reference, finite differences and loops."""

import numpy as np
import pytest
from kin_helpers import random_chain
from scipy.spatial.transform import Rotation

from modarm.errors import RequestError
from modarm.kinematics import (
    fk,
    fk_frames,
    fk_frames_ref,
    fk_jacobian,
    fk_ref,
    jacobian,
    jacobian_ref,
    random_q,
    task_jacobian,
)

CHAINS = [(seed, n, lock_p) for seed, (n, lock_p) in
          enumerate([(1, 0.0), (2, 0.5), (5, 0.3), (7, 0.0), (7, 0.4), (8, 0.3), (12, 0.5)])]


@pytest.mark.parametrize("seed,n,lock_p", CHAINS)
def test_kernels_match_reference(seed, n, lock_p):
    rng = np.random.default_rng(seed)
    chain = random_chain(rng, n, lock_p=lock_p)
    q = rng.uniform(-4, 4, (6, 5, chain.dof))
    np.testing.assert_allclose(fk(chain, q), fk_ref(chain, q), rtol=0, atol=1e-12)
    np.testing.assert_allclose(fk_frames(chain, q), fk_frames_ref(chain, q), rtol=0, atol=1e-12)
    np.testing.assert_allclose(jacobian(chain, q), jacobian_ref(chain, q), rtol=0, atol=1e-12)
    T, J = fk_jacobian(chain, q)
    np.testing.assert_array_equal(T, fk(chain, q))
    np.testing.assert_array_equal(J, jacobian(chain, q))
    Tp, Jp = fk_jacobian(chain, q, parallel=True)
    np.testing.assert_array_equal(Tp, T)
    np.testing.assert_array_equal(Jp, J)


def test_batch_equals_loop_and_shapes():
    rng = np.random.default_rng(11)
    chain = random_chain(rng, 6, lock_p=0.3)
    q = random_q(chain, (3, 4), rng)
    T, F, J = fk(chain, q), fk_frames(chain, q), jacobian(chain, q)
    assert T.shape == (3, 4, 4, 4) and F.shape == (3, 4, chain.n + 1, 4, 4)
    assert J.shape == (3, 4, 6, chain.dof)
    for i in range(3):
        for j in range(4):
            np.testing.assert_array_equal(fk(chain, q[i, j]), T[i, j])
            np.testing.assert_array_equal(fk_frames(chain, q[i, j]), F[i, j])
            np.testing.assert_array_equal(jacobian(chain, q[i, j]), J[i, j])
    assert fk(chain, q[0, 0]).shape == (4, 4)


def test_locked_chain_equals_full_chain_at_full_q():
    rng = np.random.default_rng(3)
    full = random_chain(rng, 7)
    locked = full.lock([1, 4], [0.7, -2.0])
    q = random_q(locked, 10, rng)
    qf = locked.full_q(q)
    np.testing.assert_allclose(fk(locked, q), fk(full, qf), atol=1e-14)
    # a locked joint's column disappears from the Jacobian (paper Sec. 3, k-ROD)
    np.testing.assert_allclose(jacobian(locked, q), jacobian(full, qf)[..., locked.free],
                               atol=1e-14)


def test_frames_structure():
    """Frame 0 is world_T_base and the tool is frame n times n_T_tool (DESIGN.md D-H)."""
    rng = np.random.default_rng(5)
    chain = random_chain(rng, 5, lock_p=0.3)
    q = random_q(chain, 4, rng)
    F = fk_frames(chain, q)
    np.testing.assert_array_equal(F[:, 0], np.broadcast_to(chain.world_T_base, (4, 4, 4)))
    np.testing.assert_allclose(F[:, -1] @ chain.n_T_tool, fk(chain, q), atol=1e-14)
    np.testing.assert_array_equal(F[..., 3, :], np.broadcast_to([0, 0, 0, 1.0], F[..., 3, :].shape))


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_jacobian_matches_central_differences(seed):
    rng = np.random.default_rng(100 + seed)
    chain = random_chain(rng, 7, lock_p=0.25)
    q = random_q(chain, 3, rng)
    J = jacobian(chain, q)
    h = 1e-6
    for j in range(chain.dof):
        dq = np.zeros(chain.dof)
        dq[j] = h
        Tp, Tm = fk(chain, q + dq), fk(chain, q - dq)
        v = (Tp[:, :3, 3] - Tm[:, :3, 3]) / (2 * h)
        # angular velocity in world axes: log(R(q+h) R(q-h)^T) / 2h
        Rrel = Tp[:, :3, :3] @ np.swapaxes(Tm[:, :3, :3], -1, -2)
        w = Rotation.from_matrix(Rrel).as_rotvec() / (2 * h)
        np.testing.assert_allclose(J[:, :3, j], v, atol=1e-8)
        np.testing.assert_allclose(J[:, 3:, j], w, atol=1e-8)


def test_task_jacobian_rows_and_char_length():
    rng = np.random.default_rng(8)
    chain = random_chain(rng, 7)
    q = random_q(chain, 5, rng)
    J = jacobian(chain, q)
    L = 2.5
    np.testing.assert_allclose(task_jacobian(chain, q, "pose", L),
                               np.concatenate([J[:, :3] / L, J[:, 3:]], 1))
    np.testing.assert_allclose(task_jacobian(chain, q, "position"), J[:, :3])
    np.testing.assert_allclose(task_jacobian(chain, q, "planar-position", L), J[:, :2] / L)
    np.testing.assert_allclose(task_jacobian(chain, q, "planar-pose", L),
                               np.concatenate([J[:, :2] / L, J[:, 5:]], 1))
    with pytest.raises(RequestError, match="unknown task space"):
        task_jacobian(chain, q, "orientation")
    with pytest.raises(RequestError, match="char_length"):
        task_jacobian(chain, q, "pose", 0.0)


def test_wrong_q_shape_is_a_request_error():
    chain = random_chain(np.random.default_rng(0), 4, lock_p=0.0)
    with pytest.raises(RequestError, match=r"\(\.\.\., 4\)"):
        fk(chain, np.zeros((2, 3)))
    with pytest.raises(RequestError):
        jacobian(chain, 0.0)


def test_fully_locked_chain_has_no_columns():
    rng = np.random.default_rng(9)
    chain = random_chain(rng, 3).lock([0, 1, 2], [0.1, 0.2, 0.3])
    q = np.zeros((2, 0))
    assert jacobian(chain, q).shape == (2, 6, 0)
    np.testing.assert_allclose(fk(chain, q), fk_ref(chain, q), atol=1e-14)
