"""ik_pose (the design penalty's full-pose IK) against ik_solve_one, bit for bit.

ik_pose claims the very floating-point operations of ik_solve_one for the rows [0..5] and
at least 6 free joints: every returned value and every output posture must be equal as bits,
on random chains with limits (starts inside, on and beyond them, so the active set holds
joints), unlimited and prismatic joints, locked joints, reachable and unreachable targets,
short and long iteration limits and loose and tight tolerances.
"""

import numpy as np
import pytest
from kin_helpers import random_chain, random_transform, table2_chain

from modarm._jit import njit
from modarm.kinematics import _kernels as K
from modarm.kinematics import fk


@njit(cache=False)
def _put(r, res):
    """An IK's returns ``(success, pe, re, iterations, status)`` into the row ``r``."""
    r[0] = res[0]
    r[1] = res[1]
    r[2] = res[2]
    r[3] = res[3]
    r[4] = res[4]


@njit(cache=False)
def _solve_both(model, targets, starts, rows, max_iter, tol_pos, tol_rot, q_a, q_b, r_a, r_b):
    dof = starts.shape[1]
    ws = K.ik_work(model.params.shape[0], dof)
    for i in range(starts.shape[0]):
        _put(r_a[i], K.ik_solve_one(model, targets[i], starts[i], rows, max_iter, tol_pos,
                                    tol_rot, q_a[i], ws))
        _put(r_b[i], K.ik_solve_fast(model, targets[i], starts[i], rows, max_iter, tol_pos,
                                     tol_rot, q_b[i], ws))


def _bits(x):
    return np.ascontiguousarray(x).view(np.int64)


def _compare(chain, rng, N=300, rows=(0, 1, 2, 3, 4, 5), max_iter=60, tol=1e-11):
    model = chain.kernel_model()
    dof = model.free.shape[0]
    lo, hi = model.lo, model.hi
    span_lo = np.where(np.isinf(lo), -np.pi, lo)
    span_hi = np.where(np.isinf(hi), np.pi, hi)
    # starts: inside, on the bounds and beyond them
    u = rng.uniform(-0.3, 1.3, (N, dof))
    starts = span_lo + u * (span_hi - span_lo)
    on = rng.random((N, dof)) < 0.15
    starts = np.where(on & (rng.random((N, dof)) < 0.5), span_lo, np.where(on, span_hi, starts))
    # targets: half reachable (fk of a posture within the limits), half random poses
    q_true = span_lo + rng.random((N, dof)) * (span_hi - span_lo)
    targets = np.array([fk(chain, q) if i % 2 == 0 else random_transform(rng) * 1.0
                        for i, q in enumerate(q_true)])
    targets[1::2, :3, 3] *= rng.uniform(0.5, 4.0, (len(targets[1::2]), 1))
    rows = np.array(rows, dtype=np.int64)
    q_a = np.empty((N, dof))
    q_b = np.empty((N, dof))
    r_a = np.empty((N, 5))
    r_b = np.empty((N, 5))
    _solve_both(model, targets, starts, rows, max_iter, tol, tol, q_a, q_b, r_a, r_b)
    np.testing.assert_array_equal(_bits(q_a), _bits(q_b))
    np.testing.assert_array_equal(_bits(r_a), _bits(r_b))
    return r_a


@pytest.mark.parametrize("seed", range(6))
@pytest.mark.parametrize("n", [6, 7, 8])
def test_ik_pose_same_bits_random_chains(seed, n):
    rng = np.random.default_rng(100 * n + seed)
    chain = random_chain(rng, n)
    r = _compare(chain, rng)
    # the cases exercise what they should: converged starts and every kind of stop
    assert r[:, 0].any() and not r[:, 0].all()


def test_ik_pose_same_bits_table2_and_stop_reasons():
    """The paper's chain (the design's case), tight and loose tolerances, few and many
    iterations: every stop reason of the IK occurs."""
    rng = np.random.default_rng(7)
    chain = table2_chain()
    seen = set()
    for max_iter, tol in ((60, 1e-11), (20, 1e-11), (5, 1e-3), (200, 1e-14)):
        r = _compare(chain, rng, N=400, max_iter=max_iter, tol=tol)
        seen |= set(r[:, 4].astype(int))
    assert {K.IK_CONVERGED, K.IK_MAX_ITER, K.IK_STALLED} <= seen


@pytest.mark.parametrize("seed", range(4))
def test_ik_pose_same_bits_unlimited_prismatic_locked(seed):
    rng = np.random.default_rng(50 + seed)
    for chain in (random_chain(rng, 7, limits=False),
                  random_chain(rng, 8, prismatic_p=0.3),
                  random_chain(rng, 9, lock_p=0.25),
                  random_chain(rng, 7, frames=False)):
        _compare(chain, rng, N=150)


def test_ik_solve_fast_falls_back():
    """Other rows, or fewer than 6 free joints: ik_solve_fast is ik_solve_one itself."""
    rng = np.random.default_rng(3)
    assert K.ik_pose_applies(np.arange(6, dtype=np.int64), 6)
    assert not K.ik_pose_applies(np.arange(6, dtype=np.int64), 5)
    assert not K.ik_pose_applies(np.array([0, 1, 2], dtype=np.int64), 7)
    assert not K.ik_pose_applies(np.array([1, 0, 2, 3, 4, 5], dtype=np.int64), 7)
    _compare(random_chain(rng, 5), rng, N=100)
    _compare(random_chain(rng, 7), rng, N=100, rows=(0, 1, 2))
    _compare(random_chain(rng, 7), rng, N=100, rows=(0, 1, 5))


@njit(cache=False)
def _chol_both(A, b):
    A1 = A.copy()
    b1 = b.copy()
    ok1 = K._chol_solve(A1, b1, 6)
    b2 = b.copy()
    ok2 = K._chol_solve6(A, b2)
    return ok1, b1, ok2, b2


def test_chol_solve6_same_bits():
    rng = np.random.default_rng(11)
    n_fail = 0
    for i in range(3000):
        M = rng.normal(size=(6, rng.integers(3, 9))) * 10.0 ** rng.uniform(-4, 4)
        A = M @ M.T + (10.0 ** rng.uniform(-14, 0)) * np.eye(6) * (i % 3 != 0)
        if i % 7 == 0:
            A[5, 5] = -1.0          # not positive definite
        b = rng.normal(size=6)
        ok1, b1, ok2, b2 = _chol_both(A, b)
        assert ok1 == ok2
        n_fail += not ok1
        if ok1:
            np.testing.assert_array_equal(_bits(b1), _bits(b2))
    assert 0 < n_fail < 3000


@njit(cache=False)
def _chol_shifted(A, b, lam):
    A1 = A.copy()
    for i in range(6):
        A1[i, i] += lam
    b1 = b.copy()
    ok1 = K._chol_solve6(A1, b1)
    b2 = b.copy()
    ok2 = K._chol_solve6(A, b2, lam)
    return ok1, b1, ok2, b2


def test_chol_solve6_shift_is_the_damped_diagonal():
    """ik_pose keeps J J^T across rejected steps and passes the damping as ``shift``: the
    same bits as adding it to the diagonal first (what _lm_step did)."""
    rng = np.random.default_rng(12)
    n_ok = 0
    for i in range(2000):
        M = rng.normal(size=(6, rng.integers(3, 9))) * 10.0 ** rng.uniform(-4, 4)
        A = M @ M.T
        if i % 5 == 0:
            A[4, 4] = -abs(A[4, 4]) - 1.0   # not positive definite for small shifts
        lam = 10.0 ** rng.uniform(-14, 2)
        b = rng.normal(size=6)
        ok1, b1, ok2, b2 = _chol_shifted(A, b, lam)
        assert ok1 == ok2
        n_ok += ok1
        if ok1:
            np.testing.assert_array_equal(_bits(b1), _bits(b2))
    assert 0 < n_ok < 2000
