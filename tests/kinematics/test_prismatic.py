"""Prismatic joints in every kinematics kernel, and the kernel model value.

Oracles: the NumPy reference (kinematics/reference.py, theta = offset and d + q for a
prismatic joint), central finite differences of the reference FK, FK-IK round trips, and
hand-computed values.
"""

import numpy as np
import pytest
from kin_helpers import random_chain
from numba import typeof

from modarm.errors import RequestError
from modarm.kinematics import (
    DHChain,
    fk,
    fk_frames,
    fk_frames_ref,
    fk_jacobian,
    fk_ref,
    ik,
    ik_best,
    jacobian,
    jacobian_ref,
    random_q,
    task_jacobian,
)
from modarm.kinematics import _kernels as K
from modarm.kinematics.model import build

CHAINS = [(seed, n, lock_p) for seed, (n, lock_p) in
          enumerate([(1, 0.0), (2, 0.5), (5, 0.3), (7, 0.0), (7, 0.4), (9, 0.3)], start=40)]


@pytest.mark.parametrize("seed,n,lock_p", CHAINS)
def test_kernels_match_reference_with_prismatic_joints(seed, n, lock_p):
    rng = np.random.default_rng(seed)
    chain = random_chain(rng, n, lock_p=lock_p, prismatic_p=0.5)
    q = rng.uniform(-2, 2, (6, 5, chain.dof))
    np.testing.assert_allclose(fk(chain, q), fk_ref(chain, q), rtol=0, atol=1e-12)
    np.testing.assert_allclose(fk_frames(chain, q), fk_frames_ref(chain, q), rtol=0, atol=1e-12)
    np.testing.assert_allclose(jacobian(chain, q), jacobian_ref(chain, q), rtol=0, atol=1e-12)
    T, J = fk_jacobian(chain, q, parallel=True)
    np.testing.assert_array_equal(T, fk(chain, q))
    np.testing.assert_array_equal(J, jacobian(chain, q))


def test_some_chains_above_have_both_kinds():
    kinds = [random_chain(np.random.default_rng(s), n, lock_p=p, prismatic_p=0.5).prismatic
             for s, n, p in CHAINS]
    assert sum(bool(k.any() and not k.all()) for k in kinds) >= 4


def test_prismatic_joint_moves_along_its_axis_by_q():
    """Hand check: one prismatic joint with d = 0.5, theta_offset = 0.3, a = 0.2: the origin of
    frame 1 is Rz(0.3) (a, 0, 0.5 + q); the Jacobian column is [z0; 0] = [0 0 1 0 0 0]."""
    chain = DHChain(d=[0.5], a=[0.2], alpha=[0.7], theta_offset=[0.3], prismatic=[True],
                    q_min=[-1.0], q_max=[1.0])
    for q in (-0.4, 0.0, 0.9):
        T = fk(chain, [q])
        np.testing.assert_allclose(T[:3, 3], [0.2 * np.cos(0.3), 0.2 * np.sin(0.3), 0.5 + q],
                                   atol=1e-15)
        np.testing.assert_array_equal(jacobian(chain, [q])[:, 0], [0, 0, 1.0, 0, 0, 0])


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_jacobian_matches_central_differences_with_prismatic(seed):
    """Geometric Jacobian vs differences of the reference FK: linear rows are dp/dq; angular
    rows from dR R^T; a prismatic column has no angular part."""
    rng = np.random.default_rng(100 + seed)
    chain = random_chain(rng, 7, lock_p=0.2, prismatic_p=0.4)
    q = random_q(chain, 4, rng)
    J = jacobian(chain, q)
    h = 1e-6
    free_pr = chain.prismatic[chain.free]
    for j in range(chain.dof):
        dq = np.zeros(chain.dof)
        dq[j] = h
        Tp, Tm = fk_ref(chain, q + dq), fk_ref(chain, q - dq)
        np.testing.assert_allclose(J[:, :3, j], (Tp[:, :3, 3] - Tm[:, :3, 3]) / (2 * h), atol=1e-8)
        dR = (Tp[:, :3, :3] - Tm[:, :3, :3]) / (2 * h) @ np.swapaxes(fk_ref(chain, q)[:, :3, :3], 1, 2)
        w = np.stack([dR[:, 2, 1], dR[:, 0, 2], dR[:, 1, 0]], -1)
        np.testing.assert_allclose(J[:, 3:, j], w, atol=1e-8)
        if free_pr[j]:
            assert np.all(J[:, 3:, j] == 0.0)


@pytest.mark.parametrize("seed", range(3))
def test_ik_round_trip_with_prismatic_joints(seed):
    """Targets fk(q) of random q within the limits of random 7-DOF chains with prismatic
    joints are reached, inside the limits (prismatic strokes held by clipping)."""
    rng = np.random.default_rng(200 + seed)
    chain = random_chain(rng, 7, prismatic_p=0.35)
    assert chain.prismatic.any()
    target = fk(chain, random_q(chain, 40, rng))
    res = ik_best(chain, target, 24, rng=rng)
    assert res.success.mean() >= 0.9
    ok = res.success
    np.testing.assert_allclose(fk(chain, res.q[ok])[:, :3, 3], target[ok, :3, 3], atol=1e-5)
    assert np.all(res.q >= chain.free_q_min) and np.all(res.q <= chain.free_q_max)
    assert np.all(res.status[ok] == K.IK_CONVERGED)


def test_prismatic_values_are_clipped_not_wrapped():
    # a revolute value 5 in [-1, 1] shifts by -2 pi to -1.28 (outside) -> nearest bound -1;
    # a prismatic value 5 clips to 1
    assert K.project_joint(5.0, -1.0, 1.0, True) == 1.0
    assert K.project_joint(-5.0, -1.0, 1.0, True) == -1.0
    assert K.project_joint(0.25, -1.0, 1.0, True) == 0.25
    assert K.project_joint(5.0, -2.0, 2.0, False) == pytest.approx(5.0 - 2 * np.pi)
    # an unlimited prismatic joint keeps a value beyond pi (an unlimited revolute one is
    # tidied into [-pi, pi)): slide 5 along z, then turn 5 rad about it
    chain = DHChain(d=[0.0, 0.0], a=[0.0, 1.0], alpha=[0.0, 0.0], theta_offset=[0.0, 0.0],
                    prismatic=[True, False])
    target = fk(chain, [5.0, 5.0])
    res = ik(chain, target, np.array([[0.1, 0.1]]), limits=False)
    assert res.success[0]
    assert res.q[0, 0] == pytest.approx(5.0, abs=1e-7)
    assert res.q[0, 1] == pytest.approx(5.0 - 2 * np.pi, abs=1e-6)


def test_ik_with_limits_clips_a_prismatic_start_outside_its_stroke():
    chain = DHChain(d=[0.0, 0.0, 0.0], a=[0.0, 1.0, 0.8], alpha=[0.0, 0.0, 0.0],
                    theta_offset=[0.0, 0.0, 0.0], prismatic=[True, False, False],
                    q_min=[0.0, -np.pi, -np.pi], q_max=[0.5, np.pi, np.pi])
    target = fk(chain, [0.3, 0.4, -0.7])
    res = ik(chain, target, np.array([[3.0, 0.0, 0.0], [-3.0, 0.0, 0.0]]))
    assert res.success.all()
    np.testing.assert_allclose(res.q[:, 0], 0.3, atol=1e-7)
    # the start itself is projected first: a target out of the stroke ends on its bound
    far = fk(chain, [0.5, 0.4, -0.7])[:3, 3]
    far[2] = 2.0  # z beyond the stroke
    miss = ik(chain, far, np.array([[0.1, 0.4, -0.7]]), space="position")
    assert not miss.success[0] and miss.q[0, 0] == 0.5
    assert miss.pos_err[0] == pytest.approx(1.5, abs=1e-6)


def test_random_q_draws_prismatic_values_in_their_strokes_and_refuses_none():
    chain = DHChain(d=[0.0, 0.0], a=[1.0, 1.0], alpha=[0.0, 0.0], theta_offset=[0.0, 0.0],
                    prismatic=[False, True], q_min=[-np.inf, 0.2], q_max=[np.inf, 0.7])
    q = random_q(chain, (2000,), 0)
    assert np.all((q[:, 1] >= 0.2) & (q[:, 1] <= 0.7))
    assert q[:, 1].min() < 0.21 and q[:, 1].max() > 0.69
    assert np.all(np.abs(q[:, 0]) <= np.pi)
    bad = chain.replace(q_max=[np.inf, np.inf])
    with pytest.raises(RequestError, match="prismatic joint 2 has no finite limits"):
        random_q(bad, 3, 0)
    with pytest.raises(RequestError, match="prismatic joint 2"):
        ik_best(bad, np.eye(4), 4, rng=0)
    # a locked prismatic joint needs no stroke
    assert random_q(bad.lock(1, 0.3), 3, 0).shape == (3, 1)


def test_without_limits_keeps_prismatic_strokes():
    chain = DHChain(d=[0.0, 0.0], a=[1.0, 1.0], alpha=[0.0, 0.0], theta_offset=[0.0, 0.0],
                    prismatic=[False, True], q_min=[-1.0, 0.2], q_max=[1.0, 0.7])
    free = chain.without_limits()
    assert free.q_min.tolist() == [-np.inf, 0.2] and free.q_max.tolist() == [np.inf, 0.7]


def test_one_numba_type_per_model_whatever_the_source():
    """Models built from read-only chain arrays, from a locked chain and inside numba
    (with_locks) have one numba type: a kernel compiles once for all of them."""
    rng = np.random.default_rng(7)
    chain = random_chain(rng, 6, lock_p=0.3, prismatic_p=0.3)
    m = chain.kernel_model()
    assert m is chain.kernel_model()  # cached on the immutable chain
    assert chain.kernel_model(limits=False) is not m
    assert np.all(np.isinf(chain.kernel_model(limits=False).lo))
    for a in m:
        assert a.flags.c_contiguous and a.flags.writeable and not np.shares_memory(a, chain.d)
    locked = np.zeros(6, np.bool_)
    locked[[1, 4]] = True
    lq = np.array([0.0, 0.3, 0.0, 0.0, -0.2, 0.0])
    free_model = build(chain.replace(locked=np.zeros(6, bool)))
    m2 = K.with_locks(free_model, locked, lq)
    assert typeof(m) == typeof(m2) == typeof(build(random_chain(rng, 3)))
    # with_locks is DHChain.lock: same FK and free limits
    rod = chain.replace(locked=np.zeros(6, bool)).lock([1, 4], lq[[1, 4]])
    np.testing.assert_array_equal(m2.free, rod.free)
    np.testing.assert_array_equal(m2.lo, rod.free_q_min)
    q = random_q(rod, 5, rng)
    np.testing.assert_allclose(K.fk_flat(m2, q), fk(rod, q), atol=1e-14)


def test_task_jacobian_scales_prismatic_columns_by_the_characteristic_length():
    """J_c = diag(I/L, I) J diag(s), s = L on prismatic columns: a prismatic column [z; 0]
    is unchanged, a revolute one has its position rows divided by L."""
    rng = np.random.default_rng(9)
    pr = np.array([True, False, True, False, False, True])
    chain = random_chain(rng, 6).replace(prismatic=pr, q_min=np.where(pr, -0.5, -3.0),
                                         q_max=np.where(pr, 0.5, 3.0))
    q = random_q(chain, 3, rng)
    J = jacobian(chain, q)
    L = 2.5
    Jc = task_jacobian(chain, q, "pose", L)
    np.testing.assert_array_equal(Jc[:, :, pr], J[:, :, pr])
    np.testing.assert_allclose(Jc[:, :3, ~pr], J[:, :3, ~pr] / L, rtol=1e-15)
    np.testing.assert_array_equal(Jc[:, 3:, ~pr], J[:, 3:, ~pr])


def test_measures_do_not_depend_on_the_length_unit():
    """Scaling every length of a chain with prismatic joints by c (and its prismatic values and
    strokes, and the characteristic length) leaves the scaled Jacobian, hence isotropy, sigma
    ratio and sigma_min, unchanged: the reason prismatic columns are multiplied by L."""
    from modarm.kinematics import isotropy, sigma_min, sigma_ratio

    rng = np.random.default_rng(11)
    chain = random_chain(rng, 7, prismatic_p=0.4)
    pr = chain.prismatic
    assert pr.any() and not pr.all()
    c = 3.7
    base, tool = chain.world_T_base.copy(), chain.n_T_tool.copy()
    base[:3, 3] *= c
    tool[:3, 3] *= c
    big = chain.replace(d=c * chain.d, a=c * chain.a, q_min=np.where(pr, c * chain.q_min, chain.q_min),
                        q_max=np.where(pr, c * chain.q_max, chain.q_max), world_T_base=base,
                        n_T_tool=tool)
    q = random_q(chain, 10, rng)
    qb = np.where(pr, c * q, q)
    J1 = task_jacobian(chain, q, "pose", 0.8)
    J2 = task_jacobian(big, qb, "pose", 0.8 * c)
    np.testing.assert_allclose(J2, J1, atol=1e-12)
    for f in (isotropy, sigma_ratio, sigma_min):
        np.testing.assert_allclose(f(J2), f(J1), rtol=1e-9)

