"""Per-point tolerance boxes in the design penalty (issue 13, step 3): kernel = NumPy reference."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from modarm.design import _kernels as K
from modarm.design.penalty import (
    PenaltyModel,
    kernel_problem,
    make_problem,
    posture_terms_ref,
    reach_penalty,
)
from modarm.task import load_task
from modarm.task.model import NamedFrame, TaskPoint, as_matrix4
from modarm.task.tolerance import PoseTolerance, ToleranceBound, tolerance_excess

TABLE1 = "10/4/1 14/4/3 3/3/0 12/6/3 14/0/W"


def _fig4_with(tolerances, frames=()):
    """Fig. 4's task with its first points given these tolerances (one per point)."""
    t = load_task("examples/paper-fig4.task")
    pts = list(t.points)
    for k, tol in enumerate(tolerances):
        pts[k] = dataclasses.replace(pts[k], tolerance=tol)
    return dataclasses.replace(t, points=tuple(pts), frames=tuple(frames))


BOXES = [
    PoseTolerance((ToleranceBound("x", -0.2, 0.3), ToleranceBound("y", -0.1, 0.25, "world"),
                   ToleranceBound("z", 0.0, 0.4), ToleranceBound("N_z", -0.5, 0.6, "world"))),
    PoseTolerance((ToleranceBound("r_cyl", 0.0, 0.5), ToleranceBound("phi_cyl", -1.0, 2.0),
                   ToleranceBound("Theta_R", 0.0, 0.7, "table"))),
    PoseTolerance((ToleranceBound("r_sph", 0.0, 0.6, "world"), ToleranceBound("theta", 0.2, 2.0),
                   ToleranceBound("phi_sph", -2.0, 1.5), ToleranceBound("N_x", -0.3, 0.4),
                   ToleranceBound("N_y", -0.8, 0.1, "table"))),
]
TABLE = NamedFrame("table", as_matrix4([[0, -1, 0, 1], [1, 0, 0, 0], [0, 0, 1, 0.5],
                                        [0, 0, 0, 1]]))


def test_box_reach_term_kernel_equals_the_numpy_excess():
    from modarm.assembly.assembly import parse_assembly

    task = _fig4_with(BOXES, [TABLE])
    model = PenaltyModel(task)
    chain, (idx, local) = model.compiled(parse_assembly(TABLE1))
    pr = model.problem
    assert list(pr.tolerances.mode[:4]) == [1, 1, 1, 0]
    km = chain.kernel_model()
    kp = kernel_problem((idx, local), pr)
    ws = K.posture_work(chain.n, len(idx), kp.body)
    rng = np.random.default_rng(8)
    q = rng.uniform(chain.q_min, chain.q_max, (60, chain.n))
    frames = task.frame_poses()
    seen_zero = seen_pos = 0
    for point in range(3):
        ref = posture_terms_ref(chain, (idx, local), pr, point, q)
        from modarm.kinematics.reference import fk_ref

        want = tolerance_excess(fk_ref(chain, q), task.points[point].world_T_point,
                                BOXES[point], task.options.characteristic_length, frames)
        np.testing.assert_allclose(ref[:, 0], want, atol=1e-12)
        for b in range(len(q)):
            terms, raw = np.empty(K.N_TERMS), np.empty(K.N_TERMS)
            K.posture_terms(km, kp, point, q[b], ws, terms, raw)
            assert terms[0] == pytest.approx(ref[b, 0], rel=1e-9, abs=1e-12)
            seen_pos += terms[0] > 0.0
        # random postures rarely land in a box: poses near the nominal one do, half of them
        D = task.points[point].world_T_point
        deltas = np.tile(np.eye(4), (200, 1, 1))
        deltas[:, :3, :3] = Rotation.from_rotvec(rng.uniform(-0.4, 0.4, (200, 3))).as_matrix()
        deltas[:, :3, 3] = rng.uniform(-0.3, 0.3, (200, 3))
        T = D @ deltas
        want = tolerance_excess(T, D, BOXES[point], task.options.characteristic_length, frames)
        Rerr = np.empty((3, 3))
        got = np.array([K.box_excess(kp, point, np.ascontiguousarray(t), Rerr) for t in T])
        np.testing.assert_allclose(got, want, rtol=1e-9, atol=1e-12)
        seen_zero += np.sum(got == 0.0)
        seen_pos += np.sum(got > 0.0)
    assert seen_zero > 30 and seen_pos > 30


def test_a_spherical_box_is_the_paper_reach_term_with_its_own_tolerance():
    tol = PoseTolerance.spherical(0.05, 0.2)
    task = _fig4_with([tol])
    pr = make_problem(task)
    assert pr.tolerances.mode[0] == 0 and tuple(pr.tolerances.sph[0]) == (0.05, 0.2)
    assert tuple(pr.tolerances.sph[1]) == (1e-3, math.radians(0.5))     # the task default
    T = pr.nominal[0] @ np.array([[1, 0, 0, 0.03], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1.0]])
    assert reach_penalty(T, pr.nominal[0], 0.05, 0.2) == 0.0


def test_ik_rows_follow_what_the_box_constrains():
    pos_only = PoseTolerance((ToleranceBound("r_sph", 0.0, 0.01),))
    rot_only = PoseTolerance((ToleranceBound("Theta_R", 0.0, 0.01),))
    vacuous = PoseTolerance((ToleranceBound("r_sph", 0.0, 0.01),
                             ToleranceBound("theta", 0.0, math.pi)))    # theta: no constraint
    pr = make_problem(_fig4_with([pos_only, rot_only, vacuous]))
    tl = pr.tolerances
    assert list(tl.rows[0, :tl.nrows[0]]) == [0, 1, 2]
    assert list(tl.rows[1, :tl.nrows[1]]) == [3, 4, 5]
    assert list(tl.rows[2, :tl.nrows[2]]) == [0, 1, 2]
    assert list(tl.nrows[3:]) == [6] * 5


def test_the_ik_aims_inside_a_box_that_excludes_the_nominal_pose():
    box = PoseTolerance((ToleranceBound("x", 0.02, 0.04), ToleranceBound("Theta_R", 0.0, 0.35),
                         ToleranceBound("N_z", 0.2, 0.3, "world")))
    task = _fig4_with([box])
    pr = make_problem(task)
    aim = pr.targets[0]
    assert not np.array_equal(aim, pr.nominal[0])
    # the aim lies within the box, away from its bounds
    assert tolerance_excess(aim, pr.nominal[0], box) == 0.0
    delta = np.linalg.inv(pr.nominal[0]) @ aim
    assert 0.025 < delta[0, 3] < 0.035
    rv = Rotation.from_matrix(aim[:3, :3] @ pr.nominal[0][:3, :3].T).as_rotvec()
    assert 0.22 < rv[2] < 0.28
    # the other points aim at their nominal poses
    np.testing.assert_array_equal(pr.targets[1:], pr.nominal[1:])


def test_a_position_only_task_is_designed_where_the_full_pose_is_not_reachable():
    """IMPROV's 6-DOF arm cannot point its tool anywhere everywhere; a position-only box
    (x, y, z in the world within 5 mm) lets the design ignore the orientation."""
    from modarm.design.search import design
    from modarm.modules import sample_db_path
    from modarm.task.cobra_format import sample_task_path

    task = load_task(sample_task_path("PTP_1"), modules=sample_db_path("IMPROV"))
    box = PoseTolerance(tuple(ToleranceBound(a, -0.005, 0.005, "world") for a in "xyz"))
    down = np.array([[1, 0, 0], [0, -1, 0], [0, 0, -1.0]])        # a tool pointing down
    pts = tuple(dataclasses.replace(p, tolerance=box, matrix=as_matrix4(
        np.r_[np.c_[down, p.world_T_point[:3, 3]], [[0, 0, 0, 1]]])) for p in task.points)
    task = dataclasses.replace(task, points=pts)
    r = design(task, seed=3, budget=2000)
    assert r.success
    from modarm.kinematics.reference import fk_ref
    from modarm.modules import compile_chain

    m = compile_chain(r.assembly, task.catalog.db, task.world_T_base)
    for k, p in enumerate(task.points):
        assert tolerance_excess(fk_ref(m.dh, r.breakdown.q[k]), p.world_T_point, box) == 0.0


def test_every_point_is_a_task_point():
    """Points without a tolerance keep DESIGN.md's reach term (the paper task unchanged)."""
    task = load_task("examples/paper-fig4.task")
    pr = make_problem(task)
    assert not pr.tolerances.mode.any()
    np.testing.assert_array_equal(pr.targets, pr.nominal)
    np.testing.assert_array_equal(pr.tolerances.sph,
                                  np.tile([1e-3, math.radians(0.5)], (len(task.points), 1)))
    assert isinstance(task.points[0], TaskPoint)
