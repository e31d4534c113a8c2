"""The penalty terms of paper Sec. 2.3 (Eqs. 3-5): each zero exactly when its requirement holds."""

import math

import numpy as np
import pytest

from modarm.assembly import parse_assembly
from modarm.design import _kernels as K
from modarm.design.penalty import (
    PenaltyModel,
    Settings,
    isotropy_measure,
    isotropy_penalty,
    kernel_problem,
    limit_penalty,
    make_problem,
    obstacle_penalty,
    posture_terms_ref,
    reach_penalty,
)
from modarm.geometry.rotations import pose_matrix

TABLE1 = "10/4/1 14/4/3 3/3/0 12/6/3 14/0/W"


def test_reach_zero_within_tolerance_and_grows_beyond():
    target = pose_matrix([0.5, 0.5, 1.0], np.radians([0, 0, 90]))
    tol_p, tol_r = 1e-3, math.radians(0.5)
    inside = target.copy()
    inside[:3, 3] += [0.9e-3, 0, 0]
    assert reach_penalty(inside, target, tol_p, tol_r) == 0.0
    out = target.copy()
    out[:3, 3] += [0, 0.3, 0.4]  # 0.5 away
    assert reach_penalty(out, target, tol_p, tol_r) == pytest.approx(0.5 - 1e-3)
    turned = target @ pose_matrix([0, 0, 0], [math.radians(0.4), 0, 0])
    assert reach_penalty(turned, target, tol_p, tol_r) == 0.0
    turned = target @ pose_matrix([0, 0, 0], [math.radians(10.0), 0, 0])
    assert reach_penalty(turned, target, tol_p, tol_r, char_length=2.0) == pytest.approx(
        2.0 * math.radians(9.5))


def test_limit_excess():
    lo, hi = np.radians([-150.0, -100.0]), np.radians([150.0, 100.0])
    assert limit_penalty(np.radians([150.0, -100.0]), lo, hi) == 0.0
    assert limit_penalty(np.radians([151.0, -103.0]), lo, hi) == pytest.approx(math.radians(4.0))


def test_obstacle_touching_is_free_entering_is_not(fig4_task):
    pr = make_problem(fig4_task)
    # upper box at y = +2 spans z 1.0..1.85 (paper Fig. 4): the task point (0.5, 0.5, 1.0) is
    # on its bottom face
    touching = np.array([[0.5, 0.5, 0.9], [0.5, 0.5, 1.0]])
    assert obstacle_penalty(touching, pr.boxes_T, pr.boxes_half) == 0.0
    entering = np.array([[0.5, 0.5, 0.9], [0.5, 0.5, 1.001]])
    assert obstacle_penalty(entering, pr.boxes_T, pr.boxes_half) == pytest.approx(1e-3, rel=1e-6)
    # in the slot between lower (z <= 0.85) and upper (z >= 1.0) boxes: free
    slot = np.array([[0.5, 0.5, 0.9], [3.0, 0.5, 0.9]])
    assert obstacle_penalty(slot, pr.boxes_T, pr.boxes_half) == 0.0


@pytest.mark.parametrize("q2", [0.3, 1.2, 2.0, -2.5])
def test_isotropy_of_planar_2r_matches_closed_form(q2):
    l1, l2, q1 = 1.3, 0.7, 0.4
    s1, s12, c1, c12 = math.sin(q1), math.sin(q1 + q2), math.cos(q1), math.cos(q1 + q2)
    J = np.array([[-l1 * s1 - l2 * s12, -l2 * s12], [l1 * c1 + l2 * c12, l2 * c12]])
    closed = 2 * l1 * l2 * abs(math.sin(q2)) / (l1**2 + 2 * l2**2 + 2 * l1 * l2 * math.cos(q2))
    assert isotropy_measure(J) == pytest.approx(closed, rel=1e-12)
    assert isotropy_penalty(J, closed - 1e-9) == 0.0
    assert isotropy_penalty(J, closed + 0.1) == pytest.approx(0.1)


def test_kernel_terms_equal_numpy_reference(fig4_task):
    model = PenaltyModel(fig4_task)
    a = parse_assembly(TABLE1)
    chain, (idx, local) = model.compiled(a)
    pr = model.problem
    rng = np.random.default_rng(0)
    q = rng.uniform(chain.q_min, chain.q_max, (40, chain.n))
    q[:5] *= 1.2  # some beyond the limits
    km = chain.kernel_model()
    kp = kernel_problem((idx, local), pr)
    ws = K.posture_work(chain.n, len(idx), kp.body)
    for point in (0, 5):
        ref = posture_terms_ref(chain, (idx, local), pr, point, q)
        for b in range(len(q)):
            terms = np.empty(K.N_TERMS)
            raw = np.empty(K.N_TERMS)
            total = K.posture_terms(km, kp, point, q[b], ws, terms, raw)
            np.testing.assert_allclose(terms, ref[b], rtol=1e-9, atol=1e-12)
            assert total == pytest.approx(ref[b].sum(), rel=1e-9, abs=1e-12)
    assert np.any(ref[:, 1] > 0) and np.any(ref[:, 2] > 0) and np.any(ref[:, 3] > 0)


def test_sigma_ratio_measure_in_kernel():
    from modarm.kinematics import DHChain, jacobian_ref
    from modarm.kinematics.model import build

    rng = np.random.default_rng(1)
    chain = DHChain(d=rng.uniform(-1, 1, 7), a=rng.uniform(0, 1, 7),
                    alpha=rng.uniform(-np.pi, np.pi, 7), theta_offset=rng.uniform(-1, 1, 7))
    Jr = jacobian_ref(chain, rng.uniform(-3, 3, 7))
    s = np.linalg.svd(Jr / np.array([2.0] * 3 + [1.0] * 3)[:, None], compute_uv=False)
    km = build(chain)
    assert K._measure(km, Jr, np.empty((6, 7)), 2.0, 1) == pytest.approx(s[-1] / s[0], rel=1e-9)
    assert isotropy_measure(Jr, 2.0, "sigma_ratio") == pytest.approx(s[-1] / s[0], rel=1e-9)
    assert K._measure(km, Jr, np.empty((6, 7)), 2.0, 0) == pytest.approx(
        isotropy_measure(Jr, 2.0), rel=1e-9)


def test_table1_fails_the_fig4_task_on_obstacles(fig4_task):
    """Paper Table 1 under our module model: the first horizontal link, at height 1.1, runs
    inside the upper boxes (z 1.0..1.85), so every task point pays an obstacle penalty."""
    bd = PenaltyModel(fig4_task).breakdown(parse_assembly(TABLE1))
    assert bd.total > 0 and not bd.is_solution
    assert np.all(bd.terms[:, 2] > 0)
    assert bd.terms[:, 2].sum() > 0.5 * bd.total


def test_penalty_is_a_function_of_the_assembly(fig4_task):
    a = parse_assembly(TABLE1)
    m1, m2 = PenaltyModel(fig4_task), PenaltyModel(fig4_task)
    b1, b2 = m1.breakdown(a), m2.breakdown(a)
    assert b1.total == b2.total and np.array_equal(b1.q, b2.q)
    assert m1.evaluations == 1
    m1(a)
    m1.breakdown(a)
    assert m1.evaluations == 1  # cached
    assert b1.total == pytest.approx(b1.terms.sum())


def test_bounded_call_is_a_lower_bound(fig4_task):
    a = parse_assembly(TABLE1)
    full = PenaltyModel(fig4_task).breakdown(a).total
    m = PenaltyModel(fig4_task)
    lb = m(a, bound=0.01)
    assert 0.01 <= lb <= full
    assert m(a) == full  # a later exact request computes it fully


def test_unreachable_point_reports_reachability(unreachable_path):
    from modarm.task import load_task

    task = load_task(unreachable_path)
    bd = PenaltyModel(task, Settings(starts=4, extra_starts=0)).breakdown(parse_assembly(TABLE1))
    assert bd.terms[2, 0] > 10.0  # point 3 is ~19 length units out of reach
    assert any(f.startswith("point 3: reachability") for f in bd.failures())


def test_kernel_terms_equal_numpy_reference_with_prismatic_joints(fig4_task):
    """posture_terms on chains with prismatic joints (limits in lengths, isotropy of the
    characteristic-length scaled Jacobian with prismatic columns times L) equals
    posture_terms_ref, for the Fig. 4 boxes and points and L = 1.3."""
    from dataclasses import replace

    from modarm.kinematics import DHChain

    pr = replace(make_problem(fig4_task), char_length=1.3)
    rng = np.random.default_rng(12)
    seen = np.zeros(4, bool)
    regular = 0
    for trial in range(3):
        n = 7
        prism = rng.random(n) < 0.4
        prism[trial] = True
        chain = DHChain(d=rng.uniform(0, 1.5, n), a=rng.uniform(0, 1.2, n),
                        alpha=rng.uniform(-np.pi, np.pi, n), theta_offset=rng.uniform(-1, 1, n),
                        q_min=np.where(prism, -0.4, -2.5), q_max=np.where(prism, 0.8, 2.5),
                        prismatic=prism)
        idx = np.r_[np.arange(n + 1), np.arange(1, n + 1)].astype(np.int64)
        local = np.r_[np.zeros((n + 1, 3)), rng.uniform(-0.3, 0.3, (n, 3))]
        q = rng.uniform(chain.q_min, chain.q_max, (30, n)) * 1.15  # some beyond the limits
        km = chain.kernel_model()
        kp = kernel_problem((idx, local), pr)
        ws = K.posture_work(n, len(idx), kp.body)
        for point in (0, 3):
            ref = posture_terms_ref(chain, (idx, local), pr, point, q)
            seen |= np.any(ref[:, :4] > 0, axis=0)
            for b in range(len(q)):
                terms, raw = np.empty(K.N_TERMS), np.empty(K.N_TERMS)
                total = K.posture_terms(km, kp, point, q[b], ws, terms, raw)
                np.testing.assert_allclose(terms[:3], ref[b, :3], rtol=1e-9, atol=1e-12)
                # isotropy: at (near) singular postures both measures are round-off, up to
                # (1e-16)^(1/6) ~ 2e-3 for the kernel's Cholesky of J J^T
                np.testing.assert_allclose(terms[3], ref[b, 3], rtol=1e-9, atol=2e-3)
                assert total == pytest.approx(ref[b].sum(), rel=1e-9, abs=2e-3)
                if raw[2] > 0.05:  # away from singularities the two agree closely
                    assert terms[3] == pytest.approx(ref[b, 3], rel=1e-9, abs=1e-12)
                    regular += 1
    assert seen.all() and regular > 20  # every term exercised, mostly regular postures


def test_penalty_refuses_a_prismatic_joint_without_stroke(fig4_task):
    """The penalty's IK starts are drawn over each joint's range: a prismatic joint needs one."""
    from modarm.design.penalty import conf_penalty
    from modarm.errors import RequestError
    from modarm.kinematics import DHChain

    chain = DHChain(d=[0.5, 0.0], a=[0.0, 1.0], alpha=[0.0, 0.0], theta_offset=[0.0, 0.0],
                    prismatic=[True, False])
    anchors = (np.arange(3, dtype=np.int64), np.zeros((3, 3)))
    with pytest.raises(RequestError, match="prismatic joint 1 has no finite limits"):
        conf_penalty(chain, anchors, make_problem(fig4_task), Settings(), np.zeros((4, 2)))
