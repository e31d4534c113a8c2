"""Levenberg-Marquardt IK: FK-IK round trips, limits, locked joints, spaces, unreachable targets."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from kin_helpers import planar_chain, random_chain, table2_chain
from scipy.spatial.transform import Rotation

from modarm.errors import RequestError
from modarm.geometry.rotations import rotation_error
from modarm.kinematics import IKResult, fk, ik, ik_best, random_q
from modarm.kinematics import _kernels as K

TOL_POS, TOL_ROT = 1e-6, 1e-5


def _check_solutions(chain, q, ok, target):
    """Independent check of reported successes with fk and rotation_error."""
    T = fk(chain, q)
    pe = np.linalg.norm(T[..., :3, 3] - target[..., :3, 3], axis=-1)
    re = rotation_error(target[..., :3, :3], T[..., :3, :3])
    assert np.all(pe[ok] <= TOL_POS * 1.0001) and np.all(re[ok] <= TOL_ROT * 1.0001)


def _within_limits(chain, q):
    return np.all(q >= chain.free_q_min) and np.all(q <= chain.free_q_max)


@pytest.mark.parametrize("seed", range(4))
def test_round_trip_random_7dof(seed):
    """Targets fk(q) of random q within the limits of random 7-DOF chains are reached."""
    rng = np.random.default_rng(seed)
    chain = random_chain(rng, 7)
    q_true = random_q(chain, 50, rng)
    target = fk(chain, q_true)
    res = ik_best(chain, target, 20, rng=rng)
    q, ok = res.q, res.success
    assert ok.mean() >= 0.99
    _check_solutions(chain, q, ok, target)
    assert _within_limits(chain, q)
    # the typed result: stop reasons and counts agree with success
    assert np.array_equal(res.status == 0, ok) and np.all(res.starts >= 1)
    assert np.all(res.iterations >= 0) and res.message.startswith(f"{ok.sum()} of 50 targets")


def test_round_trip_table2_chain_and_result_fields():
    """The paper's Table 2 design (Fig. 4 limits): all-starts IKResult is consistent."""
    rng = np.random.default_rng(7)
    chain = table2_chain()
    target = fk(chain, random_q(chain, 30, rng))
    res = ik(chain, target, random_q(chain, (30, 8), rng))
    assert isinstance(res, IKResult)
    assert res.q.shape == (30, 8, 7) and res.success.shape == (30, 8)
    assert res.success.any(axis=1).mean() >= 0.99
    _check_solutions(chain, res.q, res.success, target[:, None])
    assert _within_limits(chain, res.q)
    # reported errors are those of the returned postures
    T = fk(chain, res.q)
    pe = np.linalg.norm(T[..., :3, 3] - target[:, None, :3, 3], axis=-1)
    re = rotation_error(target[:, None, :3, :3], T[..., :3, :3])
    np.testing.assert_allclose(res.pos_err, pe, atol=1e-12)
    np.testing.assert_allclose(res.rot_err, re, atol=1e-9)
    assert np.all(res.iterations[res.success] < 100) and np.all(res.iterations >= 0)


def test_locked_joint_ik():
    """A 1-ROD (paper Sec. 3): joint 3 frozen; the reduced chain reaches its own workspace and
    the full chain at full_q gives the same pose."""
    rng = np.random.default_rng(21)
    full = random_chain(rng, 7)
    rod = full.lock(3, 0.8)
    assert rod.dof == 6
    target = fk(rod, random_q(rod, 30, rng))
    res = ik_best(rod, target, 20, rng=rng)
    q, ok = res.q, res.success
    assert ok.mean() >= 0.95
    _check_solutions(rod, q, ok, target)
    np.testing.assert_allclose(fk(full, rod.full_q(q))[ok], target[ok], atol=1e-5)
    assert np.all(rod.full_q(q)[:, 3] == 0.8)
    assert _within_limits(rod, q)


def test_limits_respected_from_starts_outside():
    rng = np.random.default_rng(4)
    chain = table2_chain()
    target = fk(chain, random_q(chain, 10, rng))
    q0 = rng.uniform(-12, 12, (10, 6, 7))  # far outside the ranges, by several turns
    res = ik(chain, target, q0)
    assert _within_limits(chain, res.q)
    assert res.success.any(axis=1).mean() >= 0.9
    # without limits: unlimited joints come back in [-pi, pi)
    res = ik(chain, target, q0, limits=False)
    assert np.all(res.q >= -np.pi) and np.all(res.q < np.pi)
    _check_solutions(chain, res.q, res.success, target[:, None])


def test_project_angle():
    d = np.radians
    lo, hi = d(-150.0), d(150.0)
    assert K.project_angle(d(10.0), lo, hi) == d(10.0)
    assert K.project_angle(d(200.0), lo, hi) == lo  # = -160 deg: nearer to -150 than to 150
    assert K.project_angle(d(160.0), lo, hi) == hi
    assert K.project_angle(d(10.0) + 4 * np.pi, lo, hi) == pytest.approx(d(10.0), abs=1e-12)
    lo, hi = d(-266.0), d(266.0)  # the Fig. 4 wrist roll: wider than a turn
    assert K.project_angle(d(300.0), lo, hi) == pytest.approx(d(-60.0), abs=1e-12)  # outside: wrap
    assert K.project_angle(d(400.0), lo, hi) == pytest.approx(d(40.0), abs=1e-12)
    assert K.project_angle(7.0, -np.inf, np.inf) == 7.0
    assert K.project_angle(7.0, -np.inf, 1.0) == pytest.approx(7.0 - 2 * np.pi)
    assert K.project_angle(-7.0, -1.0, np.inf) == pytest.approx(-7.0 + 2 * np.pi)
    assert K.project_angle(-9.0, -1.0, np.inf) == pytest.approx(-9.0 + 4 * np.pi)


def test_rotation_log_matches_scipy_including_edge_angles():
    rng = np.random.default_rng(5)
    axes = rng.normal(size=(40, 3))
    axes /= np.linalg.norm(axes, axis=1, keepdims=True)
    angles = np.concatenate([rng.uniform(0, np.pi, 25), [0.0, 1e-12, 1e-7, 1e-3, 2.0, 2.3,
                                                         np.pi - 1e-3, np.pi - 1e-7,
                                                         np.pi - 1e-12, np.pi - 1e-15, 3.0,
                                                         2.5, 1.0, 0.5, 3.1]])
    rv = axes * angles[:, None]
    R = Rotation.from_rotvec(rv).as_matrix()
    got = K.rotation_log_flat(np.ascontiguousarray(R))
    near_pi = angles > np.pi - 1e-6
    np.testing.assert_allclose(got[~near_pi], rv[~near_pi], atol=1e-12)
    # at pi the sign of the axis is arbitrary: compare the rotations and the angle
    np.testing.assert_allclose(np.linalg.norm(got[near_pi], axis=1), angles[near_pi], atol=1e-9)
    np.testing.assert_allclose(Rotation.from_rotvec(got).as_matrix(), R, atol=1e-12)


def test_unreachable_planar_target_reports_closest_approach():
    """A planar 3R of unit links cannot reach a point at distance 5: the best posture stretches
    towards it and the error is 5 - 3 = 2."""
    chain = planar_chain([1.0, 1.0, 1.0])
    target = np.array([3.0, 4.0, 0.0])
    res = ik_best(chain, target, 5, space="planar-position", rng=0)
    assert not res.success and res.starts == 5
    assert res.pos_err == pytest.approx(2.0, abs=1e-6) and res.rot_err == 0.0
    np.testing.assert_allclose(fk(chain, res.q)[:2, 3], 0.6 * np.array([3.0, 4.0]), atol=1e-4)
    # a start at the closest approach stops because it stalls (or cannot step), not by luck
    assert res.status in (2, 3, 4) and "0 of 1 targets converged" in res.message


def test_unreachable_pose_7dof():
    chain = table2_chain()
    target = np.eye(4)
    target[:3, 3] = [20.0, 0.0, 1.0]
    res = ik(chain, target, random_q(chain, (4,), 0))
    assert not res.success.any()
    # no posture of this chain gets closer than 20 - (sum of link extents)
    reach = np.sum(np.hypot(chain.d, chain.a))
    assert np.all(res.pos_err >= 20.0 - reach - 1.0) and np.all(np.isfinite(res.pos_err))


def test_spaces():
    rng = np.random.default_rng(9)
    # planar position and planar pose on a 3R (the paper's Sec. 5 robot: unit links)
    chain = planar_chain([1.0, 1.0, 1.0], limits=np.pi)
    qt = random_q(chain, 20, rng)
    T = fk(chain, qt)
    q, ok = ik_best(chain, T[:, :3, 3], 10, space="planar-position", rng=rng)
    assert ok.all()
    np.testing.assert_allclose(fk(chain, q)[:, :2, 3], T[:, :2, 3], atol=1e-6)
    q, ok = ik_best(chain, T, 10, space="planar-pose", rng=rng)
    assert ok.all()
    np.testing.assert_allclose(fk(chain, q)[:, :2, :], T[:, :2, :], atol=1e-5)
    # planar-pose targets as rows (x, y, heading) are the same targets
    head = np.arctan2(T[:, 1, 0], T[:, 0, 0])
    rows = ik_best(chain, np.c_[T[:, :2, 3], head], 10, space="planar-pose", rng=4)
    poses = ik_best(chain, T, 10, space="planar-pose", rng=4)
    np.testing.assert_allclose(rows.q, poses.q, atol=1e-9)
    # a 2-D position target is accepted for the planar space
    _q2, ok2 = ik_best(chain, T[:, :2, 3], 10, space="planar-position", rng=rng)
    assert ok2.all()
    # spatial position on a random 4-DOF chain
    chain = random_chain(rng, 4)
    T = fk(chain, random_q(chain, 20, rng))
    res = ik_best(chain, T[:, :3, 3], 20, space="position", rng=rng)
    q, ok = res.q, res.success
    assert ok.mean() >= 0.95 and np.all(res.rot_err == 0.0)
    np.testing.assert_allclose(fk(chain, q)[ok, :3, 3], T[ok, :3, 3], atol=1e-6)
    # a pose with fewer joints than task rows (5 < 6) still runs, on the dof x dof system
    chain = random_chain(rng, 5)
    T = fk(chain, random_q(chain, 10, rng))
    q, ok = ik_best(chain, T, 20, rng=rng)
    assert ok.mean() >= 0.9
    _check_solutions(chain, q, ok, T)


def test_broadcasting_parallel_and_reproducibility():
    rng = np.random.default_rng(12)
    chain = random_chain(rng, 7, lock_p=0.2)
    T = fk(chain, random_q(chain, (2, 3), rng))
    q0 = random_q(chain, (5,), rng)  # the same 5 starts for all 6 targets
    a = ik(chain, T, q0)
    assert a.q.shape == (2, 3, 5, chain.dof)
    b = ik(chain, T, q0, parallel=True)
    for f in ("q", "success", "pos_err", "rot_err", "iterations", "status"):
        np.testing.assert_array_equal(getattr(a, f), getattr(b, f))
    # batch equals loop
    one = ik(chain, T[1, 2], q0)
    np.testing.assert_array_equal(one.q, a.q[1, 2])
    # ik_best: first success in start order, same seed same answer, parallel same answer
    ra = ik_best(chain, T, 5, rng=3)
    rb = ik_best(chain, T, 5, rng=3, parallel=True)
    for f in ("q", "success", "pos_err", "rot_err", "iterations", "status", "starts"):
        np.testing.assert_array_equal(getattr(ra, f), getattr(rb, f))
    assert ra.q.shape == (2, 3, chain.dof) and ra.success.shape == (2, 3)
    first = np.argmax(a.success, axis=-1)
    best = ik_best(chain, T, q0)
    for i in range(2):
        for j in range(3):
            if a.success[i, j].any():
                np.testing.assert_array_equal(best.q[i, j], a.q[i, j, first[i, j]])
                # starts after the first success are not run; those before it count
                assert best.starts[i, j] == first[i, j] + 1
                assert best.iterations[i, j] == a.iterations[i, j, :first[i, j] + 1].sum()
    # the former two-value form still unpacks
    qbest, okbest = best
    np.testing.assert_array_equal(qbest, best.q)
    np.testing.assert_array_equal(okbest, best.success)


def test_bad_requests():
    chain = table2_chain()
    with pytest.raises(RequestError, match="unknown task space"):
        ik(chain, np.eye(4), np.zeros((1, 7)), space="xyz")
    with pytest.raises(RequestError, match="q0"):
        ik(chain, np.eye(4), np.zeros(7))
    with pytest.raises(RequestError, match="4, 4"):
        ik(chain, np.zeros(3), np.zeros((1, 7)))
    with pytest.raises(RequestError, match="start"):
        ik_best(chain, np.eye(4), 0)


def test_non_finite_input_is_a_request_error():
    chain = table2_chain()
    T = np.eye(4)
    T[0, 3] = np.nan
    with pytest.raises(RequestError, match="finite"):
        ik(chain, T, np.zeros((1, 7)))


def test_flat_kernel_with_preallocated_outputs_and_from_numba():
    """The documented hot-loop entries: ik_solve_flat into caller arrays, and ik_solve_one
    called from another njit function with the chain's model; both agree with ik()."""
    from numba import njit

    rng = np.random.default_rng(31)
    chain = random_chain(rng, 7, lock_p=0.3)
    T = fk(chain, random_q(chain, 4, rng))
    q0 = random_q(chain, (4, 3), rng)
    ref = ik(chain, T, q0)
    model = chain.kernel_model()
    rows = np.arange(6)
    outs = (np.empty((4, 3, chain.dof)), np.empty((4, 3), np.bool_), np.empty((4, 3)),
            np.empty((4, 3)), np.empty((4, 3), np.int64), np.empty((4, 3), np.int64))
    K.ik_solve_flat(model, T, q0, rows, 100, TOL_POS, TOL_ROT, False, *outs)
    for got, f in zip(outs, ("q", "success", "pos_err", "rot_err", "iterations", "status"),
                      strict=True):
        np.testing.assert_array_equal(got, getattr(ref, f))

    @njit
    def solve_all(model, T, q0):
        q_out = np.empty(q0.shape)
        ok = np.empty(q0.shape[:2], np.bool_)
        ws = K.ik_work(model.params.shape[0], q0.shape[2])  # one scratch for every solve
        for t in range(q0.shape[0]):
            for s in range(q0.shape[1]):
                ok[t, s] = K.ik_solve_one(model, T[t], q0[t, s], rows, 100, TOL_POS, TOL_ROT,
                                          q_out[t, s], ws)[0]
        return q_out, ok

    q_nb, ok_nb = solve_all(model, T, q0)
    np.testing.assert_array_equal(q_nb, ref.q)
    np.testing.assert_array_equal(ok_nb, ref.success)


def test_random_q_ranges_and_seed():
    chain = table2_chain().replace(q_min=np.r_[np.radians([-150] * 4), -np.inf, -np.inf, 0.5],
                                   q_max=np.r_[np.radians([150] * 4), np.inf, 1.0, np.inf])
    q = random_q(chain, (2000,), 5)
    assert q.shape == (2000, 7)
    lo = np.r_[np.radians([-150] * 4), -np.pi, 1.0 - 2 * np.pi, 0.5]
    hi = np.r_[np.radians([150] * 4), np.pi, 1.0, 0.5 + 2 * np.pi]
    assert np.all(q >= lo) and np.all(q <= hi)
    # uniform: every range is covered nearly end to end
    assert np.all(q.min(0) < lo + 0.02 * (hi - lo)) and np.all(q.max(0) > hi - 0.02 * (hi - lo))
    np.testing.assert_array_equal(random_q(chain, 3, 9), random_q(chain, 3, 9))
    assert random_q(chain, (), 0).shape == (7,)


@settings(max_examples=300, deadline=None)
@given(x=st.floats(-50, 50), lo=st.floats(-10, 10), width=st.floats(0, 15))
def test_project_angle_properties(x, lo, width):
    """The projection always lands in [lo, hi]; inside it is the identity; when some 2 pi
    shift of x lies in the range the result is such a shift (same joint pose)."""
    hi = lo + width
    y = K.project_angle(x, lo, hi)
    assert lo <= y <= hi
    if lo <= x <= hi:
        assert y == x
        return
    shifts = x + 2 * np.pi * np.arange(-12, 13)
    inside = (shifts >= lo + 1e-9) & (shifts <= hi - 1e-9)
    if inside.any():
        assert np.min(np.abs(shifts[inside] - y)) < 1e-9
    else:  # no shift fits: the angularly nearest bound
        assert y in (lo, hi)
        d = lambda b: np.abs((x - b + np.pi) % (2 * np.pi) - np.pi)
        assert d(y) <= d(hi if y == lo else lo) + 1e-9
