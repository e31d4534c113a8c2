"""The fifth penalty term (fault tolerance inside the design search; paper Secs. 3-5)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from modarm.design.ft_penalty import (
    FTSettings,
    failure_postures,
    fault_joint_sets,
    frozen_angles,
    ft_penalty,
    rod_score_ref,
)
from modarm.design.penalty import Problem
from modarm.errors import RequestError
from modarm.faults.robots import template_8dof
from modarm.kinematics.dh import DHChain
from modarm.kinematics.reference import fk_ref

TOL_P, TOL_R = 1e-3, math.radians(0.5)


def _problem(targets, boxes_T=None, boxes_half=None):
    bT = np.zeros((0, 4, 4)) if boxes_T is None else np.asarray(boxes_T, float).reshape(-1, 4, 4)
    bh = np.zeros((0, 3)) if boxes_half is None else np.asarray(boxes_half, float).reshape(-1, 3)
    return Problem(targets=np.ascontiguousarray(targets, dtype=float), boxes_T=bT,
                   boxes_half=bh, radius=0.0, tol_pos=TOL_P, tol_rot=TOL_R, char_length=1.0,
                   mi_min=0.0, measure=0, world_T_base=np.eye(4))


def _origins(chain):
    """Skeleton = the D-H frame origins (enough for the kernel's obstacle term)."""
    return np.arange(chain.n + 1, dtype=np.int64), np.zeros((chain.n + 1, 3))


def _reached_targets(chain, rng, n):
    q = rng.uniform(-1.2, 1.2, (n, chain.dof))
    return fk_ref(chain, q), q


def test_fault_sets_are_the_k_subsets():
    assert fault_joint_sets(8, 1).tolist() == [[j] for j in range(8)]
    s2 = fault_joint_sets(5, 2)
    assert s2.shape == (math.comb(5, 2), 2)
    assert len({tuple(r) for r in s2}) == s2.shape[0]
    with pytest.raises(RequestError):
        fault_joint_sets(3, 3)


def test_general_angles_span_the_range_and_task_angles_the_posture_hull():
    """General mode: any angle in [q_min, q_max] (ends included); task mode (Sec. 5): the
    hull of the angles the chosen postures take (a connected joint-space path through them)."""
    ch = DHChain(d=[0, 0, 0], a=[1, 1, 1], alpha=[0, 0, 0], theta_offset=[0, 0, 0],
                 q_min=np.radians([-150, -90, -30]), q_max=np.radians([150, 90, 30]))
    sets = fault_joint_sets(3, 1)
    g = frozen_angles(ch, sets, 5, "general")
    assert g.shape == (3, 5, 1)
    np.testing.assert_allclose(g[1, :, 0], np.radians([-90, -45, 0, 45, 90]))
    post = np.radians([[10, -20, 5], [40, 30, -5], [25, 0, 0]])
    t = frozen_angles(ch, sets, 4, "task", post)
    for j in range(3):
        assert t[j, 0, 0] == pytest.approx(post[:, j].min())
        assert t[j, -1, 0] == pytest.approx(post[:, j].max())
    # unlimited joint in general mode: the whole circle, each angle once
    free = DHChain(d=[0, 0], a=[1, 1], alpha=[0, 0], theta_offset=[0, 0])
    c = frozen_angles(free, fault_joint_sets(2, 1), 8, "general")[0, :, 0]
    np.testing.assert_allclose(np.diff(c), 2 * np.pi / 8)
    k2 = frozen_angles(ch, fault_joint_sets(3, 2), 3, "general")
    assert k2.shape == (3, 9, 2)


def test_kernel_score_matches_numpy_reference():
    """The worst failure the kernel reports, re-scored by the NumPy reference, gives the
    kernel's score (reach + obstacles of that ROD posture)."""
    chain = template_8dof().replace(q_min=np.full(8, -np.pi), q_max=np.full(8, np.pi))
    rng = np.random.default_rng(3)
    T, q = _reached_targets(chain, rng, 3)
    T[2, :3, 3] += [3.0, 0, 0]  # out of reach by any ROD: a positive score
    boxT = np.eye(4)
    boxT[:3, 3] = [0.5, 0.0, 0.0]
    pr = _problem(T, boxT, [0.2, 0.2, 0.2])
    anchors = _origins(chain)
    res = ft_penalty(chain, anchors, pr, q, np.ones(3, bool), 1, "general",
                     FTSettings(n_angles=5, n_starts=4), detail=True)
    assert res.complete
    for p in range(3):
        joints = res.worst_joints[p]
        ref, _, _ = rod_score_ref(chain, anchors, T[p], joints, res.worst_angles[p],
                                        res.worst_q[p], TOL_P, TOL_R, 1.0, pr.boxes_T,
                                        pr.boxes_half)
        assert min(ref, 1.0) == pytest.approx(res.worst_score[p], abs=1e-9)
    assert res.point[2] > 0.5  # every failure misses the far point by more than the cap/2


def _prismatic_chain():
    """Table 4's 8-DOF robot with joints 2 and 5 replaced by prismatic joints (strokes in
    length units): frozen prismatic joints are failures too."""
    ch = template_8dof()
    pr = np.zeros(8, bool)
    pr[[1, 4]] = True
    return ch.replace(prismatic=pr, q_min=np.where(pr, -0.3, -np.pi),
                      q_max=np.where(pr, 0.4, np.pi))


def test_frozen_prismatic_values_span_the_stroke_and_need_one():
    from modarm.design.ft_failures import joint_axis

    ch = _prismatic_chain()
    g = frozen_angles(ch, fault_joint_sets(8, 1), 5, "general")
    np.testing.assert_allclose(g[1, :, 0], np.linspace(-0.3, 0.4, 5))  # a stroke, not a circle
    np.testing.assert_allclose(g[0, :, 0], -np.pi + 2 * np.pi * np.arange(5) / 5)  # a circle
    with pytest.raises(RequestError, match="prismatic joint 2 has no finite limits"):
        frozen_angles(ch.replace(q_max=np.full(8, np.inf)), fault_joint_sets(8, 1), 5)
    # a revolute joint limited to a whole turn or more is sampled on the circle, a prismatic
    # stroke of 7 length units is not
    np.testing.assert_allclose(joint_axis(-3.5, 3.5, 3, True), [-3.5, 0.0, 3.5])
    np.testing.assert_allclose(joint_axis(-3.5, 3.5, 3, False), -np.pi + 2 * np.pi * np.arange(3) / 3)


def test_kernel_score_matches_numpy_reference_with_prismatic_joints():
    """As above, on a chain with two prismatic joints: the kernel's k-RODs (with_locks, a
    frozen prismatic joint shifting d) score as the NumPy reference's DHChain.lock."""
    chain = _prismatic_chain()
    rng = np.random.default_rng(8)
    q = np.where(chain.prismatic, rng.uniform(-0.3, 0.4, (3, 8)), rng.uniform(-1.2, 1.2, (3, 8)))
    T = fk_ref(chain, q)
    T[2, :3, 3] += [3.0, 0, 0]
    boxT = np.eye(4)
    boxT[:3, 3] = [0.5, 0.0, 0.0]
    pr = _problem(T, boxT, [0.2, 0.2, 0.2])
    anchors = _origins(chain)
    res = ft_penalty(chain, anchors, pr, q, np.ones(3, bool), 1, "general",
                     FTSettings(n_angles=5, n_starts=4), detail=True)
    assert res.complete
    for p in range(3):
        joints = res.worst_joints[p]
        ref, _, _ = rod_score_ref(chain, anchors, T[p], joints, res.worst_angles[p],
                                  res.worst_q[p], TOL_P, TOL_R, 1.0, pr.boxes_T, pr.boxes_half)
        assert min(ref, 1.0) == pytest.approx(res.worst_score[p], abs=1e-9)
        # the ROD posture keeps free prismatic joints within their strokes
        free = [j for j in range(8) if j not in joints]
        qf = res.worst_q[p]
        assert np.all(qf >= chain.q_min[free] - 1e-12) and np.all(qf <= chain.q_max[free] + 1e-12)
    assert res.point[2] > 0.3  # the far point survives no failure
    # one failure of a prismatic joint, joint 2 frozen at the end of its stroke, re-scored
    qf, score = failure_postures(chain, anchors, pr, q, [1], [0.4], n_starts=8)
    np.testing.assert_array_equal(qf[:, 1], 0.4)
    for p in range(3):
        ref, _, _ = rod_score_ref(chain, anchors, T[p], [1], [0.4], np.delete(qf[p], 1), TOL_P,
                                  TOL_R, 1.0, pr.boxes_T, pr.boxes_half)
        assert ref == pytest.approx(score[p], abs=1e-9)
    # reports give a frozen prismatic joint's value in length units, not degrees
    from dataclasses import replace

    from modarm.design.ft_penalty import ft_summary

    term = replace(res, point=np.array([0.5, 0.5, 0.5]), worst_joints=np.array([[1], [0], [1]]),
                   worst_angles=np.array([[0.4], [np.pi / 2], [-0.1]]))
    rec = ft_summary(term, False)["points"]
    assert rec[0]["worst_failure"] == {"joints": [2], "angles_deg": [None], "values": [0.4],
                                       "prismatic": [True]}
    assert rec[1]["worst_failure"] == {"joints": [1], "angles_deg": [pytest.approx(90.0)]}
    assert term.failures()[0].startswith("point 1: fault tolerance (joint 2 frozen at 0.4;")
    assert "joint 1 frozen at 90.0 deg" in term.failures()[1]


def test_zero_exactly_when_ft_check_agrees_table4():
    """Per point, P_ft == 0 on a 72-angle grid without limits exactly when ft-check's
    machinery (check_points, same grid, no refinement) finds every failure survived, for the
    Table 4 robot (paper Sec. 4.5) at poses in and out of its dextrous FTWS (some miss with
    the wrist's middle joint frozen straight)."""
    from modarm.faults.templates import sample_table3_ftws
    from modarm.faults.workspace import check_points, random_rotations

    chain = template_8dof()
    rng = np.random.default_rng(5)
    n = 6
    T = np.tile(np.eye(4), (n, 1, 1))
    T[:, :3, :3] = random_rotations(n, rng)
    T[:, :3, 3] = sample_table3_ftws(n, rng, min_margin=0.15)
    T[-1, :3, 3] = [0.0, 2.6, 0.0]  # outside the positional FTWS (x = 2.6 > 2)
    from modarm.kinematics import ik_best

    q0 = np.random.default_rng(1).uniform(-np.pi, np.pi, (32, 8))
    q_ff, ok = ik_best(chain, T, q0, space="pose", limits=False, max_iter=200)
    assert ok.all()
    res = ft_penalty(chain, _origins(chain), _problem(T), q_ff, ok, 1, "general",
                     FTSettings(n_angles=72, n_starts=16))
    fc = check_points(chain, T, 1, space="pose", n_angles=72, refine=False,
                      tol_pos=0.1 * TOL_P, tol_rot=0.1 * TOL_R)
    assert not fc.fault_tolerant[-1] and res.point[-1] > 0
    np.testing.assert_array_equal(res.point == 0.0, fc.fault_tolerant)


def test_obstacle_term_counts_in_every_failure():
    """A segment fixed in the base frame (it never moves) runs through the middle of a box of
    half size 0.1: every ROD posture penetrates by exactly 0.1, so with the cap out of the way
    each point scores exactly 0.1 more than without the box."""
    chain = template_8dof()
    rng = np.random.default_rng(2)
    T, q = _reached_targets(chain, rng, 2)
    anchors = (np.array([0, 0], dtype=np.int64), np.array([[0.0, 0, -1.0], [0.0, 0, -0.5]]))
    boxT = np.eye(4)
    boxT[:3, 3] = [0.0, 0.0, -0.75]
    st = FTSettings(n_angles=3, n_starts=2, cap=100.0)
    free = ft_penalty(chain, anchors, _problem(T), q, np.ones(2, bool), 1, "general", st)
    res = ft_penalty(chain, anchors, _problem(T, boxT, [0.1, 0.1, 0.1]), q, np.ones(2, bool),
                     1, "general", st)
    np.testing.assert_allclose(res.point, free.point + 0.1, atol=1e-12)


def test_unreached_point_scores_the_cap_and_bound_stops_early():
    chain = template_8dof()
    rng = np.random.default_rng(4)
    T, q = _reached_targets(chain, rng, 3)
    T[:, :3, 3] += [5.0, 0, 0]  # nothing reaches
    pr = _problem(T)
    st = FTSettings(n_angles=4, n_starts=2, cap=1.0)
    reached = np.array([False, True, True])
    full = ft_penalty(chain, _origins(chain), pr, q, reached, 1, "general", st)
    assert full.complete and full.point[0] == 1.0
    np.testing.assert_allclose(full.point, 1.0)  # every failure misses by more than the cap
    part = ft_penalty(chain, _origins(chain), pr, q, reached, 1, "general", st, bound=1.5)
    assert not part.complete
    # point 0 scores the cap; point 1 stops at the first of its 8 x 4 failure samples (each
    # scoring the cap) that brings the sum to the bound: the 16th
    assert part.point[0] == 1.0 and part.point[1] == 16 / 32
    assert part.total == 1.5 < full.total
    assert np.isnan(part.point[2])


def test_old_import_paths_still_work():
    import modarm.design.ft_penalty as ftp

    names = [
        "MODES", "FT_SEED", "FTSettings", "check_mode", "fault_joint_sets", "frozen_angles",
        "rod_score_ref", "ft_kernel", "FTTerm", "ft_penalty", "breakdown_reached",
        "task_ft_penalty", "Confirmation", "confirm", "FTPenaltyModel", "failure_postures",
        "ft_summary",
    ]
    assert not [n for n in names if not hasattr(ftp, n)]
    from modarm.design.ft_model import FTPenaltyModel

    assert ftp.FTPenaltyModel is FTPenaltyModel
    with pytest.raises(AttributeError):
        ftp.no_such_name  # noqa: B018


def test_reach_after_a_failure_is_judged_by_each_points_own_tolerance():
    """A point's own tolerance (a loose sphere, a position-only box) decides whether a ROD
    posture reaches it, as in the fault-free term, not the task-wide one; every reported
    worst failure re-scores by the NumPy reference with that point's tolerance."""
    from modarm.design.penalty import PointTolerances
    from modarm.task.tolerance import PoseTolerance, ToleranceBound

    chain = template_8dof().replace(q_min=np.full(8, -np.pi), q_max=np.full(8, np.pi))
    rng = np.random.default_rng(5)
    T, q = _reached_targets(chain, rng, 3)
    T[1, :3, 3] += T[1, :3, :3] @ [0.0, 0.0, 0.4]  # 0.4 off the fault-free tool pose
    box = PoseTolerance((ToleranceBound("x", -1e-3, 1e-3), ToleranceBound("y", -1e-3, 1e-3),
                         ToleranceBound("z", -1e-3, 1e-3)))
    proj = np.full((3, 3), -1, dtype=np.int64)
    lo = np.zeros((3, 3))
    hi = np.zeros((3, 3))
    from modarm.task.tolerance import PROJECTION_NAMES

    for i, b in enumerate(box.bounds):
        proj[2, i] = PROJECTION_NAMES.index(b.projection)
        lo[2, i], hi[2, i] = b.lo, b.hi
    sph = np.array([[TOL_P, TOL_R], [0.6, math.pi], [TOL_P, TOL_R]])
    rows = np.tile(np.arange(6, dtype=np.int64), (3, 1))
    rows[2, :3] = [0, 1, 2]
    nrows = np.array([6, 6, 3], dtype=np.int64)
    tl = PointTolerances(np.array([0, 0, 1], dtype=np.int64), sph, proj, lo, hi,
                         np.zeros((3, 3), dtype=np.int64), np.zeros((3, 3, 3, 3)), rows, nrows,
                         (None, None, box))
    from dataclasses import replace

    task_wide = _problem(T)
    own = replace(task_wide, tolerances=tl, nominal=np.ascontiguousarray(T))
    anchors = _origins(chain)
    st = FTSettings(n_angles=5, n_starts=4)
    ok = np.ones(3, bool)
    wide = ft_penalty(chain, anchors, task_wide, q, ok, 1, "general", st, detail=True)
    res = ft_penalty(chain, anchors, own, q, ok, 1, "general", st, detail=True)
    assert wide.complete and res.complete
    # judged by the task-wide 1e-3, the moved point is missed after some failure; by its own
    # tolerance (0.6) every failure reaches it. The position-only box is judged by its own
    # bounds (an L1 excess of x, y and z, the orientation free): another score.
    assert wide.point[1] > 0.0 and res.point[1] == 0.0
    assert wide.point[0] == res.point[0]
    assert abs(res.point[2] - wide.point[2]) > 1e-3
    for p in range(3):
        kw = {"tolerance": box} if p == 2 else {}
        ref, reach, _ = rod_score_ref(chain, anchors, T[p], res.worst_joints[p],
                                      res.worst_angles[p], res.worst_q[p], sph[p, 0],
                                      sph[p, 1], 1.0, own.boxes_T, own.boxes_half, **kw)
        assert min(ref, 1.0) == pytest.approx(res.worst_score[p], abs=1e-9)
