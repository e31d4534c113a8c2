"""Trajectories through goal postures: timing, limits, rest at goals, collision-free detours."""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).parent))
from motion_data import planar3

from modarm.motion import (
    PathChecker,
    Scene,
    TrajectoryError,
    check_trajectory,
    plan_trajectory,
    quintic,
)
from modarm.task.model import Box

A = np.array([0.3, 0.4, 0.2])
B = np.array([-2.2, -0.6, 0.9])


def _wall():
    """A box across the straight joint-space path from A to B (it meets the outer links
    half way), clear of both postures: the arm must fold to pass it."""
    return Scene((Box((1.6, -1.3, 0.0), (0.0, 0.0, 0.0), (0.3, 0.3, 0.6)),), scale=3.0)


def test_quintic_profile():
    u = np.linspace(0, 1, 2001)
    s, s1, s2 = quintic(u)
    assert (s[0], s[-1], s1[0], s1[-1], s2[0], s2[-1]) == (0.0, 1.0, 0.0, 0.0, 0.0, 0.0)
    np.testing.assert_allclose(np.gradient(s, u), s1, atol=1e-5)
    np.testing.assert_allclose(np.gradient(s1, u)[1:-1], s2[1:-1], atol=1e-3)
    assert s1.max() == pytest.approx(15 / 8)
    assert np.abs(s2).max() == pytest.approx(10 / math.sqrt(3), rel=1e-5)
    assert np.all(np.diff(s) >= 0)       # monotone: a piece stays between its end points


def test_straight_path_timing_limits_and_rest():
    sk = planar3()
    v = np.array([0.5, 1.0, 2.0])
    a = np.array([1.0, 1.0, 1.0])
    tr = plan_trajectory(sk, Scene(()), [A, B], ["a", "b"], dt=0.01, velocity=v,
                         acceleration=a, margin=1.0)
    assert tr.detours == 0 and len(tr.waypoints) == 2
    # the duration is the shortest multiple of dt meeting both limits on every joint
    d = np.abs(B - A)
    T = max(np.max(15 / 8 * d / v), np.max(np.sqrt(10 / math.sqrt(3) * d / a)))
    assert tr.duration == pytest.approx(math.ceil(T / 0.01 - 1e-9) * 0.01)
    assert np.all(np.abs(tr.dq) <= v + 1e-12) and np.all(np.abs(tr.ddq) <= a + 1e-12)
    np.testing.assert_array_equal(tr.t, np.arange(len(tr.t)) * 0.01)
    assert tr.goal_times == {"a": 0.0, "b": tr.duration}
    for g, k in tr.goal_index.items():
        np.testing.assert_array_equal(tr.q[k], {"a": A, "b": B}[g])
        assert not tr.dq[k].any() and not tr.ddq[k].any()
    # the velocities are the derivative of the positions (central differences)
    np.testing.assert_allclose(np.gradient(tr.q, 0.01, axis=0)[1:-1], tr.dq[1:-1], atol=2e-3)
    # the path is the straight joint-space line
    u = (tr.q - A) / (B - A)
    np.testing.assert_allclose(u, u[:, :1] * np.ones((1, 3)), atol=1e-12)


def _dense_min_clearance(tr, sk, sc, sub=40):
    q = tr.q[:-1, None, :] + np.linspace(0, 1, sub + 1)[None, :, None] * \
        (tr.q[1:] - tr.q[:-1])[:, None, :]
    return float(sc.clearance(sk.points(q.reshape(-1, sk.n))).min())


def test_detour_around_an_obstacle_is_collision_free():
    sk, sc = planar3(), _wall()
    ch = PathChecker(sk, sc)
    assert ch.posture_free(A) and ch.posture_free(B)
    assert not ch.segment_free(A, B)             # the straight path collides
    tr = plan_trajectory(sk, sc, [A, B, A], ["1", "2", "3"], dt=0.01, seed=3)
    assert tr.detours == 2
    assert check_trajectory(tr, sk, sc) == []
    # an independent check between the samples (NumPy reference, 40 sub-steps per step)
    assert _dense_min_clearance(tr, sk, sc) > 0.0
    # at rest at every corner (goals and detour corners)
    for k in tr.goal_index.values():
        assert not tr.dq[k].any()
    assert list(tr.goal_index) == ["1", "2", "3"]
    assert tr.goal_times["1"] < tr.goal_times["2"] < tr.goal_times["3"]


def test_same_seed_same_trajectory():
    sk, sc = planar3(), _wall()
    t1 = plan_trajectory(sk, sc, [A, B], ["1", "2"], dt=0.01, seed=5)
    t2 = plan_trajectory(sk, sc, [A, B], ["1", "2"], dt=0.01, seed=5)
    np.testing.assert_array_equal(t1.q, t2.q)
    np.testing.assert_array_equal(t1.waypoints, t2.waypoints)


def test_refusals():
    sk, sc = planar3(limits=2.0), _wall()
    with pytest.raises(TrajectoryError, match=r"goal b: joint 1 at -2.2 is outside its limits"):
        plan_trajectory(sk, Scene(()), [A, B], ["a", "b"], dt=0.01)
    inside = np.array([math.atan2(-1.3, 1.6), 0.0, 0.0])      # straight at the box
    with pytest.raises(TrajectoryError, match="goal x: the posture collides"):
        plan_trajectory(planar3(), sc, [A, inside], ["a", "x"], dt=0.01)
    # a radial wall at -0.8 rad that link 1 cannot pass, and joint 1 cannot go the other way
    # round (limits -pi..pi): no path exists
    a = -0.8
    wall = Scene((Box((0.5 * math.cos(a), 0.5 * math.sin(a), 0.0), (0.0, 0.0, math.degrees(a)),
                      (0.6, 0.05, 0.6)),), scale=3.0)
    assert PathChecker(planar3(), wall).posture_free(A)
    with pytest.raises(TrajectoryError, match="from goal a to goal b: no collision-free"):
        plan_trajectory(planar3(), wall, [A, B], ["a", "b"], dt=0.01, max_nodes=60)


def _pendulum_torque(hold, coulomb=0.08, inertia=12.0, viscous=0.02):
    """A torque model like timor's for planar3's joints (limit 1 each): a gravity-like load
    ``hold * cos(q)`` on joint 1 that holding still at q = 0 needs, rotor inertia, viscous
    and smooth Coulomb friction on every joint."""
    def torque(q, dq, ddq):
        g = np.zeros_like(q)
        g[..., 0] = hold * np.cos(q[..., 0])
        return g + inertia * ddq + viscous * dq + coulomb * np.sin(np.arctan(100.0 * dq))
    return torque


@pytest.mark.parametrize("hold, level, over", [(0.5, 0.9, False), (0.95, 1.0, False),
                                               (1.05, None, True)])
def test_moves_are_slowed_to_the_torque_limit_where_the_margin_is_out_of_reach(hold, level,
                                                                              over):
    """Every move is timed within 0.9 of the torque limits when slowing down can reach that,
    within the limits themselves when a posture is held above 0.9 of them (no timing gets
    under the margin), and the overload is reported only where no
    timing can help (holding still needs more than the limit). Before, a posture held above
    0.9 kept the move at full speed and its torques went over the limit (timor rejected
    CoBRA's PTP_1 IMPROV seed 6 at 1.015 times a joint's limit)."""
    sk = planar3()
    a, b = np.array([0.0, 0.0, 0.0]), np.array([0.0, 1.2, -0.8])   # joint 1 holds still
    torque = _pendulum_torque(hold)
    tr = plan_trajectory(sk, Scene(()), [a, b], ["a", "b"], dt=0.01, torque=torque,
                         torque_limit=np.ones(3))
    ratio = np.abs(torque(tr.q, tr.dq, tr.ddq)).max()
    assert tr.torque_ratio == pytest.approx(ratio, rel=1e-12)
    fast = plan_trajectory(sk, Scene(()), [a, b], ["a", "b"], dt=0.01)
    if over:
        assert tr.static_overload and tr.static_overload[0][1] == 0
        assert tr.static_overload[0][2] == pytest.approx(hold)
        assert tr.duration == fast.duration            # nothing to gain: kept as it was
    else:
        assert not tr.static_overload
        assert ratio <= level + 1e-12
        assert np.abs(torque(fast.q, fast.dq, fast.ddq)).max() > level  # it had to slow
        assert tr.duration > fast.duration


def test_samples_stay_between_the_end_points_to_the_last_bit():
    """A joint held at a limit stays exactly there, and no sample rounds past an end point:
    (1 - s) 0.06 + s 0.06 is 0.060000000000000005 for some s, past a prismatic joint's
    upper limit 0.06 (timor rejected CoBRA PTP_1 geometric_primitive_modules seed 0 so)."""
    from modarm.motion.trajectory import _piece

    qa = np.array([0.06, 0.0, 0.1, -0.3])
    qb = np.array([0.06, 0.06, 0.1 + 1e-15, 0.7])
    s = quintic(np.arange(1, 501) / 500)[0]
    naive = (1.0 - s)[:, None] * qa + s[:, None] * qb
    assert (naive[:, 0] > 0.06).any()                  # the rounding this guards against
    q, dq, _ = _piece(qa, qb, 500, 0.01)
    assert np.all(q[:, 0] == 0.06) and np.all(dq[:, 0] == 0.0)
    assert np.all((q >= np.minimum(qa, qb)) & (q <= np.maximum(qa, qb)))
    np.testing.assert_array_equal(q[-1], qb)
