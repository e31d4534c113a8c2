"""Design templates (paper Sec. 4.5, Tables 3 and 4)."""

import numpy as np
import pytest

from modarm.errors import RequestError
from modarm.faults.robots import template_5dof
from modarm.faults.templates import (
    SQRT3,
    dextrous_monte_carlo,
    in_table3_ftws,
    sample_table3_ftws,
    table3_boundary_distance,
    table3_scale,
    template_scale,
)
from modarm.faults.workspace import check_points
from modarm.kinematics import fk


def test_table3_tool_point_ignores_offsets():
    """The offsets a, b cancel in position: why the FTWS is the same for any a, b."""
    rng = np.random.default_rng(0)
    q = rng.uniform(-np.pi, np.pi, (50, 5))
    p0 = fk(template_5dof(0.0, 0.0), q)[:, :3, 3]
    p1 = fk(template_5dof(0.7, -0.4), q)[:, :3, 3]
    np.testing.assert_allclose(p0, p1, atol=1e-12)


def test_region_corners_and_boundary_distance():
    """Two arcs of radius 2 about (x=1, z=0) and the line x=2 from z=-sqrt3 to sqrt3."""
    corners = np.array([[2.0, 0, SQRT3], [2.0, 0, -SQRT3], [0.0, 0, SQRT3]])
    assert in_table3_ftws(corners).all()
    assert not in_table3_ftws(np.array([[2.01, 0, 0], [0, 0, 1.75], [1.0, 0, 2.01]])).any()
    np.testing.assert_allclose(table3_boundary_distance([2.0, 1.0, 1.0, 0.0], [0.0, 2.0, 0.0, 0.0]),
                               [0.0, 0.0, 1.0, SQRT3], atol=1e-12)


def test_dextrous_ftws_monte_carlo():
    """Sec. 4.5, Table 4: 1-fault tolerant in any orientation at points of Table 3's FTWS
    (Monte Carlo over points, orientations, failed joint and frozen angle) -- for failures of
    joints 1-6 and 8; joint 7 is the exception below."""
    res = dextrous_monte_carlo(n_points=8, n_orientations=2, n_faults=3, rng=0,
                               joints=[0, 1, 2, 3, 4, 5, 7])
    assert res.trials == 48
    assert res.successes == res.trials, res.failures


def test_table4_wrist_pitch_frozen_straight_is_not_dextrous():
    """A deviation from the paper's Table 4 claim, measured two independent ways: with joint
    7 (the wrist's middle joint) frozen at 0, joints 6 and 8 are collinear and some poses of
    the FTWS are out of reach. The IK's verdict agrees with an exhaustive search of the
    reduced conditions (:func:`wrist_pitch_straight_residual`) both ways."""
    from modarm.faults.robots import template_8dof
    from modarm.faults.templates import wrist_pitch_straight_residual
    from modarm.faults.workspace import random_rotations
    from modarm.kinematics import ik_best

    rng = np.random.default_rng(1)
    pts = sample_table3_ftws(40, rng)
    T = np.tile(np.eye(4), (40, 1, 1))
    T[:, :3, :3] = random_rotations(40, rng)
    T[:, :3, 3] = pts
    rod = template_8dof().lock([6], [0.0])
    q0 = np.random.default_rng(2).uniform(-np.pi, np.pi, (64, rod.dof))
    _, ok = ik_best(rod, T, q0, space="pose", limits=False, max_iter=300)
    misses = np.flatnonzero(~ok)
    assert 0 < misses.size < 10
    for i in misses[:2]:
        assert wrist_pitch_straight_residual(T[i], grid=41) > 1e-2
    for i in np.flatnonzero(ok)[:2]:
        assert wrist_pitch_straight_residual(T[i], grid=41) < 1e-6


def test_dextrous_monte_carlo_can_fail_outside():
    """The same check rejects a pose outside the positional FTWS (x = 2.6: the frozen first
    joint leaves it out of reach), so the Monte Carlo test has teeth."""
    from modarm.faults.robots import template_8dof
    from modarm.kinematics import ik_best

    chain = template_8dof()
    T = np.eye(4)
    T[:3, 3] = [0.0, 2.6, 0.0]  # x-distance from axis 2.6 > 2
    rod = chain.lock([0], [0.0])  # link 1 along +x: the point is 2.6 out of its plane
    q0 = np.random.default_rng(0).uniform(-np.pi, np.pi, (32, rod.dof))
    _, ok = ik_best(rod, T, q0, space="pose", limits=False, max_iter=200)
    assert not ok


def test_template_scale_analytic():
    pts = np.array([[2.0, 0, 0], [0, 0, 1.5], [0.5, 0.5, 0.5]])
    assert table3_scale(pts) == pytest.approx(1.0)
    rng = np.random.default_rng(1)
    cloud = rng.uniform(-4, 4, (200, 3))
    lam = table3_scale(cloud)
    assert in_table3_ftws(cloud, scale=lam).all()
    assert not in_table3_ftws(cloud, scale=lam * 0.99).all()
    assert template_scale("5dof", cloud) == lam
    with pytest.raises(RequestError):
        template_scale("7dof", cloud)


def test_template_scale_numeric_bisection_agrees():
    """No holes (Sec. 4.5): bisection on lambda with the numerical FTWS gives the same scale."""
    pts = np.array([[3.0, 0.0, 1.0], [1.0, 1.0, -2.0]])
    lam = table3_scale(pts)
    lam_num = template_scale("5dof", pts, numeric=True, tol=5e-3, n_angles=36)
    assert lam_num == pytest.approx(lam, rel=1.5e-2)
    scaled = template_5dof(scale=lam * 1.02)
    assert check_points(scaled, pts, 1, n_angles=36).fault_tolerant.all()


def test_samples_are_inside():
    p = sample_table3_ftws(50, 0, min_margin=0.1)
    assert p.shape == (50, 3) and in_table3_ftws(p).all()
