"""Goals whose design postures no path joins: joint values a whole turn apart, and other
postures around a later goal (export/cobra.py's ``_unwrapped``, ``_reposed``)."""

from __future__ import annotations

import math

import numpy as np

from modarm.export.cobra import _nearest_turns, _reposed, _unwrapped
from modarm.kinematics.dh import DHChain
from modarm.kinematics.reference import fk_frames_ref, fk_ref
from modarm.modules import compile_chain, parse_chain, sample_db_path
from modarm.task import load_task
from modarm.task.cobra_format import sample_task_path


def test_whole_turns_give_the_same_pose_nearer_within_the_limits():
    rng = np.random.default_rng(3)
    n = 5
    lo = np.array([-math.pi, -2 * math.pi, -4.0, 0.0, -math.pi])
    hi = np.array([math.pi, 2 * math.pi, 4.0, 0.5, math.pi])
    prismatic = np.array([False, False, False, True, False])
    dh = DHChain(d=rng.normal(size=n), a=rng.normal(size=n), alpha=rng.uniform(-3, 3, n),
                 theta_offset=rng.uniform(-3, 3, n), q_min=lo, q_max=hi, prismatic=prismatic)
    P = rng.uniform(lo, hi, (40, n))
    U, notes = _unwrapped(P, lo, hi, prismatic, [str(k) for k in range(40)])
    np.testing.assert_array_equal(U[0], P[0])
    assert np.all((U >= lo) & (U <= hi))
    np.testing.assert_array_equal(U[:, 3], P[:, 3])                 # prismatic: untouched
    turns = (U - P) / (2 * math.pi)
    np.testing.assert_allclose(turns, np.round(turns), atol=1e-12)  # whole turns
    np.testing.assert_allclose(fk_ref(dh, U), fk_ref(dh, P), atol=1e-9)   # the same poses
    assert np.all(np.abs(U[1:] - U[:-1]) <= np.abs(P[1:] - U[:-1]) + 1e-12)
    assert notes and len(notes) == int(np.count_nonzero(np.any(U != P, axis=1)))
    # +pi and a value that rounds just past -pi: the nearest is +pi, clipped to the limit
    q = _nearest_turns(np.array([-3.14159265358976]), np.array([math.pi]),
                       np.array([-math.pi]), np.array([math.pi]), np.array([True]))
    assert q[0] == math.pi
    # out of reach within the limits: unchanged
    q = _nearest_turns(np.array([-3.0]), np.array([3.0]), np.array([-3.1]), np.array([3.1]),
                       np.array([True]))
    assert q[0] == -3.0


# PTP_3's geometric_primitive_modules design of seed 1 (the search's result on the code of
# 2026-12-18) and its postures for goals 1, 2, 3 (goal 3 is goal 1's pose)
GP_CHAIN = "base J2 J1 J1 l_45 J2 J2 i_30 J2 eef"
GP_Q = [[-1.0471975511965996, 0.01543569579758216, 0.024564304202417977, 1.0471975511965956,
         3.141592653589793, -2.0943951023931953],
        [-0.08487509177392992, 0.0154356957975821, 0.024564304202417918, -0.9307629377727671,
         -3.14159265358976, 0.8458878459988157],
        [-1.0471975511965996, 0.01543569579758216, 0.024564304202417977, 1.0471975511965956,
         3.141592653589793, -2.0943951023931953]]


def test_goals_split_by_a_band_are_reposed_around_the_goal_that_has_one_side():
    """Joint 4's links collide for |q4| < 0.1 whatever the other joints are, and its limits
    (+-pi) leave no way round: goal 1's posture (q4 = +1.05) and goal 2's (q4 = -0.93) lie
    in different parts of the free joint space. Goal 2 is only reached with q4 < 0, so
    re-posing goals after goal 1 cannot help; keeping goal 2 and re-posing goals 1 and 3
    around it gives postures straight free segments join."""
    from modarm.design.bodies import body_problem
    from modarm.geometry.collision import penetration
    from modarm.motion import skeleton_of
    from modarm.motion.bodies import BodyChecker
    from modarm.task.tolerance import tolerance_excess

    task = load_task(sample_task_path("PTP_3"),
                     modules=sample_db_path("geometric_primitive_modules"))
    db = task.catalog.db
    chain = parse_chain(GP_CHAIN, db)
    model = compile_chain(chain, db, task.options.world_T_base)
    body = body_problem(task, model.dh, chain_model=model, db=db)
    lo, hi = model.dh.q_min, model.dh.q_max
    rng = np.random.default_rng(0)
    q = rng.uniform(lo, hi, (400, 6))
    q[:, 3] = rng.uniform(-0.1, 0.1, 400)
    _, self_depth = penetration(body.collision, fk_frames_ref(model.dh, q))
    assert np.all(self_depth > 0)                                       # the band
    Q = np.array(GP_Q)
    P, _ = _unwrapped(Q, lo, hi, model.dh.prismatic, ["1", "2", "3"])
    assert P[1, 4] == math.pi and P[0, 3] > 0.1 > -0.1 > P[1, 3]
    skel = skeleton_of(task, chain)
    ch = BodyChecker(skel, body)
    order = [0, 1, 2]
    ahead = _reposed(task, model, skel, None, body, P, order, lo, hi, None, None, 1, 0)
    assert ahead is None or ahead[0][1, 3] < -0.1          # goal 2 has no posture on q4 > 0
    got, notes = _reposed(task, model, skel, None, body, P, order, lo, hi, None, None, 1, 1)
    np.testing.assert_array_equal(got[1], P[1])                         # kept
    assert np.all(got[:, 3] < -0.1)                                     # all on goal 2's side
    assert [n.split(":")[0] for n in notes] == ["goal 3", "goal 1"]
    frames = task.frame_poses()
    for k, p in enumerate(task.points):
        assert float(tolerance_excess(fk_ref(model.dh, got[k]), p.world_T_point,
                                      p.tolerance_in(task.options),
                                      task.options.characteristic_length, frames)) <= 0.0
    assert np.all(ch.depth(got) == 0.0)
    assert ch.segment_free(got[0], got[1]) and ch.segment_free(got[1], got[2])
