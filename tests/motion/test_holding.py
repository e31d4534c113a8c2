"""Paths the joints can hold: the planner keeps every posture's static torques within limits.

A planar 2R arm in a vertical plane (joints about the world's y axis, gravity -z), point
masses at the elbow and the tip. From hanging straight down to pointing straight up, the
straight joint-space segment swings the stretched arm through horizontal, which joint 1
cannot hold; folding the elbow first keeps every posture within the limits. The oracle is
pinocchio's ``computeGeneralizedGravity`` on a model of the arm built here.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from modarm.kinematics.dh import DHChain
from modarm.motion import Scene, Skeleton, plan_trajectory
from modarm.motion.dynamics import Dynamics
from modarm.motion.trajectory import HoldingChecker, PathChecker, holding_checker

G = 9.81
DOWN = np.array([math.pi / 2, 0.0])       # q1 about +y turns x towards -z
UP = np.array([-math.pi / 2, 0.0])
LIMIT = np.array([20.0, 15.0])            # stretched horizontal: 3 g = 29.4 at joint 1


def _arm():
    base = np.eye(4)
    base[:3, :3] = [[1, 0, 0], [0, 0, 1], [0, -1, 0]]      # Rx(-90 deg): DH z = world y
    dh = DHChain(d=[0, 0], a=[1.0, 1.0], alpha=[0, 0], theta_offset=[0, 0],
                 q_min=[-math.pi] * 2, q_max=[math.pi] * 2, world_T_base=base)
    dyn = Dynamics(dh=dh, mass=np.array([0.0, 1.0, 1.0]), com=np.zeros((3, 3)),
                   inertia=np.zeros((3, 3, 3)), rotor=np.zeros(2), damping=np.zeros(2),
                   coulomb=np.zeros(2), gravity=np.array([0.0, 0.0, -G]))
    return Skeleton(dh, np.array([0, 1, 2]), np.zeros((3, 3))), dyn


def _pin_gravity(q):
    """g(q) of the same arm in pinocchio: revolute joints about y, 1 kg at the elbow (on
    joint 1's body) and 1 kg at the tip (on joint 2's body)."""
    pin = pytest.importorskip("pinocchio")
    model = pin.Model()
    model.gravity.linear = np.array([0.0, 0.0, -G])
    j1 = model.addJoint(0, pin.JointModelRY(), pin.SE3.Identity(), "j1")
    model.appendBodyToJoint(j1, pin.Inertia(1.0, np.array([1.0, 0, 0]), np.zeros((3, 3))),
                            pin.SE3.Identity())
    j2 = model.addJoint(j1, pin.JointModelRY(), pin.SE3(np.eye(3), np.array([1.0, 0, 0])), "j2")
    model.appendBodyToJoint(j2, pin.Inertia(1.0, np.array([1.0, 0, 0]), np.zeros((3, 3))),
                            pin.SE3.Identity())
    data = model.createData()
    return np.array([pin.computeGeneralizedGravity(model, data, np.asarray(x, float))
                     for x in np.atleast_2d(q)])


def test_the_case_means_something():
    # the oracle agrees with the model the planner is given, and the straight segment's
    # middle (stretched horizontal) cannot be held by joint 1
    sk, dyn = _arm()
    q = np.random.default_rng(1).uniform(-3, 3, (10, 2))
    np.testing.assert_allclose(dyn.torques(q, 0 * q, 0 * q), _pin_gravity(q), atol=1e-9)
    mid = _pin_gravity((DOWN + UP) / 2)[0]
    assert abs(mid[0]) == pytest.approx(3 * G) and abs(mid[0]) > LIMIT[0]


def test_path_avoids_postures_the_joints_cannot_hold():
    sk, dyn = _arm()
    tr = plan_trajectory(sk, Scene(()), [DOWN, UP, DOWN], ["a", "b", "c"], dt=0.01, seed=3,
                         torque=dyn.torques, torque_limit=LIMIT)
    assert tr.detours == 2
    g = np.abs(_pin_gravity(tr.q))
    assert np.all(g <= LIMIT + 1e-9), g.max(axis=0)
    assert tr.static_overload == ()
    assert tr.torque_ratio <= 1.0 + 1e-9
    np.testing.assert_allclose(tr.q[tr.goal_index["b"]], UP)


def test_hold_leaves_room_and_goals_set_the_floor():
    sk, dyn = _arm()
    hold = np.array([12.0, 15.0])
    tr = plan_trajectory(sk, Scene(()), [DOWN, UP], ["a", "b"], dt=0.01, seed=5,
                         torque=dyn.torques, torque_limit=LIMIT, hold=hold)
    assert np.all(np.abs(_pin_gravity(tr.q)) <= hold + 1e-9)
    # a goal that needs more than ``hold`` raises that joint's hold to its need, not more
    goal = np.array([0.0, 1.2])             # stretched-ish, near horizontal
    need = np.abs(_pin_gravity(goal)[0])
    ch = holding_checker(PathChecker(sk, Scene(())), dyn.gravity_torques, hold, [DOWN, goal])
    np.testing.assert_allclose(ch.hold, np.maximum(hold, need))
    assert ch.posture_free(goal)


def test_no_held_path_falls_back_and_reports():
    # joint 1 cannot even hold the elbow's mass horizontal (g = 9.81 > 5): no held path from
    # down to up exists, so the leg is planned without the test and the overload reported
    sk, dyn = _arm()
    limit = np.array([5.0, 15.0])
    tr = plan_trajectory(sk, Scene(()), [DOWN, UP], ["a", "b"], dt=0.01, seed=0,
                         torque=dyn.torques, torque_limit=limit, max_nodes=300)
    assert tr.static_overload and tr.static_overload[0][1] == 0
    assert np.abs(_pin_gravity(tr.q)[:, 0]).max() > limit[0]


def test_holding_checker_segments_and_clearance():
    sk, dyn = _arm()
    ch = HoldingChecker(PathChecker(sk, Scene(())), lambda q: dyn.torques(q, 0 * q, 0 * q),
                        LIMIT)
    assert not ch.segment_free(DOWN, UP)                   # through stretched horizontal
    folded = np.array([math.pi / 2, 2.9])
    assert ch.segment_free(DOWN, folded)
    c = ch.clearance(np.array([DOWN, (DOWN + UP) / 2]))
    assert c[0] == np.inf and c[1] == pytest.approx(-(3 * G / LIMIT[0] - 1.0))


def test_hold_must_be_one_torque_per_joint_and_not_negative():
    from modarm.errors import RequestError

    sk, dyn = _arm()
    pc = PathChecker(sk, Scene(()))
    for bad in ([1.0], [-1.0, 2.0], [np.nan, 2.0], "x"):
        with pytest.raises(RequestError, match="hold: expected 2 torques"):
            holding_checker(pc, dyn.gravity_torques, bad)
        with pytest.raises(RequestError, match="hold: expected 2 torques"):
            HoldingChecker(pc, dyn.gravity_torques, bad)
    assert holding_checker(pc, dyn.gravity_torques, [np.inf, 3.0]).hold.tolist() == [np.inf, 3.0]
