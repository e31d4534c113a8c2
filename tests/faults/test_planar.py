"""Planar fault tolerance closed forms (paper Secs. 4.2-4.4), checked two independent ways:
by brute force over frozen angles with the exact reach of each ROD, and by multi-start IK."""

import numpy as np
import pytest

from modarm.errors import RequestError
from modarm.faults import planar as P
from modarm.faults.robots import planar_chain
from modarm.faults.rod import fault_sets, frozen_angle_grid
from modarm.faults.workspace import check_points, planar_rod_reaches
from modarm.kinematics import fk, task_jacobian


@pytest.mark.parametrize("lengths, k, expected", [
    ((1, 1, 1), 1, [(1.0, 1.0)]),          # Sec. 4.3: unit 3R, only the circle r = 1
    ((1, 1, 1, 1), 1, [(0.0, 2.0)]),       # unit 4R
    ((1, 1, 1, 0.5), 1, [(0.5, 1.5)]),
    ((1, 1, 1, 1, 1), 1, [(0.0, 3.0)]),    # unit 5R
    ((1, 1, 1, 1, 1, 1), 2, [(0.0, 2.0)]),  # unit 6R, second order
])
def test_reference_annuli(lengths, k, expected):
    np.testing.assert_allclose(P.ftws_radii(lengths, k), expected, atol=1e-12)


@pytest.mark.parametrize("k", [1, 2])
def test_eq10_2k_plus_1_dof_is_at_best_a_circle(k):
    """Eq. 10: with 2k + 1 DOF, R_max = R_min at best (a one-dimensional FTWS)."""
    rng = np.random.default_rng(k)
    for _ in range(30):
        lengths = rng.uniform(0.2, 2.0, 2 * k + 1)
        radii = P.ftws_radii(lengths, k)
        assert sum(hi - lo for lo, hi in radii) <= 1e-9
    # ... whereas 2k + 2 equal links give a full disk (Sec. 4.3: 2k redundant DOFs suffice)
    assert P.ftws_radii(np.ones(2 * k + 2), k)[0][1] > 0.5


def brute_force_radii(lengths, k, radii, n_angles=90, n_circle=45):
    """FT of radii by checking every frozen angle sample with the exact ROD reach."""
    lengths = np.asarray(lengths, float)
    pts = np.stack([radii * np.cos(0.3), radii * np.sin(0.3)], -1)
    ok = np.ones(len(radii), bool)
    fake = planar_chain(lengths)
    for joints in fault_sets(fake, k):
        grid = frozen_angle_grid(fake, joints, n_angles)
        if 0 in joints:
            # a frozen base joint: test the whole circle of each radius (every base angle)
            for t in np.linspace(0, 2 * np.pi, n_circle, endpoint=False):
                rot = np.stack([radii * np.cos(t), radii * np.sin(t)], -1)
                ok &= planar_rod_reaches(lengths, joints, grid, rot).all(axis=0)
        else:
            ok &= planar_rod_reaches(lengths, joints, grid, pts).all(axis=0)
    return ok


@pytest.mark.parametrize("lengths, k", [
    ((1, 1, 1, 0.5), 1), ((1, 2, 3, 1, 2), 1), ((0.3, 1, 0.7, 1.2), 1), ((2, 0.5, 1, 1, 1), 1),
    ((1, 1, 1, 1, 1, 1), 2), ((1, 0.5, 1, 0.8, 1.5, 1), 2),
])
def test_closed_form_matches_brute_force(lengths, k):
    radii = P.ftws_radii(lengths, k)
    r = np.linspace(0.0, sum(lengths) * 1.05, 200 if k == 1 else 100)
    margin = P.radial_margin(radii, r)
    bf = brute_force_radii(lengths, k, r, n_angles=90 if k == 1 else 24,
                           n_circle=45 if k == 1 else 24)
    far = np.abs(margin) > 0.03 * sum(lengths) / 4
    np.testing.assert_array_equal(bf[far], P.contains(radii, r)[far])


@pytest.mark.parametrize("spec, k", [((1, 1, 1, 0.5), 1), ((1, 1, 1, 1), 1), ((1, 2, 1.5, 1), 1)])
def test_closed_form_matches_numerical_ik(spec, k):
    """The FTWS of check_points (IK on every ROD) agrees with the annulus off its boundary."""
    chain = planar_chain(spec)
    radii = P.ftws_radii(spec, k)
    r = np.linspace(0.02, sum(spec) * 1.02, 30)
    margin = P.radial_margin(radii, r)
    r = r[np.abs(margin) > 0.03]
    pts = np.stack([r * np.cos(1.1), r * np.sin(1.1)], -1)
    res = check_points(chain, pts, k, space="planar-position", rng=0)
    np.testing.assert_array_equal(res.fault_tolerant, P.contains(radii, r))
    out = ~res.fault_tolerant
    assert np.all(res.failing_joints[out] >= 0) and np.all(np.isfinite(res.failing_angles[out]))
    # the reported failing ROD really misses: its exact reach says so
    for p, j, a in zip(pts[out], res.failing_joints[out], res.failing_angles[out]):
        assert not planar_rod_reaches(spec, j, a, p[None])[0]


def test_unit_6r_second_order_numerically():
    chain = planar_chain(np.ones(6))
    r = np.array([0.5, 1.5, 1.9, 2.15, 2.5])
    pts = np.stack([r, np.zeros_like(r)], -1)
    res = check_points(chain, pts, 2, space="planar-position", n_angles=16, rng=0)
    np.testing.assert_array_equal(res.fault_tolerant, r < 2.0)


@pytest.mark.parametrize("lengths, k", [((1, 1, 1, 0.5), 1), ((1, 2, 3, 1, 2), 1),
                                        ((1, 1.3, 0.6, 1, 1), 1), ((1, 0.5, 1, 0.8, 1.5, 1), 2)])
def test_boundary_is_critical_value(lengths, k):
    """Sec. 4.2: every boundary radius of the FTWS is reached in a posture where the full
    Jacobian is singular (all links collinear, joint angles 0 or pi)."""
    chain = planar_chain(lengths)
    n = len(lengths)
    bits = (np.arange(2 ** (n - 1))[:, None] >> np.arange(n - 1)) & 1
    q = np.concatenate([np.zeros((len(bits), 1)), np.pi * bits], 1)
    r_q = np.linalg.norm(fk(chain, q)[:, :2, 3], axis=1)
    s_min = np.linalg.svd(task_jacobian(chain, q, "planar-position"), compute_uv=False)[:, -1]
    assert np.all(s_min < 1e-9)
    ends = [e for lo, hi in P.ftws_radii(lengths, k) for e in (lo, hi) if e > 0]
    assert ends
    for e in ends:
        assert np.min(np.abs(r_q - e)) < 1e-9, (e, np.unique(r_q.round(6)))
    # and a generic posture is not singular: the test can fail
    qg = np.random.default_rng(0).uniform(-3, 3, (50, n))
    sg = np.linalg.svd(task_jacobian(chain, qg, "planar-position"), compute_uv=False)[:, -1]
    assert np.median(sg) > 1e-3


def test_numerical_boundary_lies_on_critical_values():
    """Sec. 4.2 numerically: bisect the IK-based FTWS along a ray; the radii found are
    critical values (|sum +-l_i|) of the full chain."""
    lengths = (1, 1, 1, 0.5)
    chain = planar_chain(lengths)
    crit = P.critical_radii(lengths)

    def inside(r):
        p = np.array([[r * np.cos(0.4), r * np.sin(0.4)]])
        return bool(check_points(chain, p, 1, space="planar-position", rng=0).fault_tolerant[0])

    found = []
    for lo, hi in ((0.1, 1.0), (1.0, 2.5)):  # outside->inside and inside->outside
        f_lo = inside(lo)
        assert f_lo != inside(hi)
        for _ in range(12):
            mid = 0.5 * (lo + hi)
            if inside(mid) == f_lo:
                lo = mid
            else:
                hi = mid
        found.append(0.5 * (lo + hi))
    for r in found:
        assert np.min(np.abs(crit - r)) < 2e-3, (r, crit)


@pytest.mark.parametrize("l", [1.0, 0.7])
def test_eq11_pose_ftws_is_disk_of_radius_2l(l):
    """Sec. 4.4, Eq. 11: (l, l, l, l, 0) with orientation, k = 1: |p| <= 2l, every heading."""
    lengths = (l, l, l, l, 0.0)
    np.testing.assert_allclose(P.pose_wrist_radii(lengths), [(0.0, 2 * l)], atol=1e-12)
    rng = np.random.default_rng(0)
    r = rng.uniform(0, 3 * l, 400)
    t = rng.uniform(-np.pi, np.pi, 400)
    h = rng.uniform(-np.pi, np.pi, 400)
    poses = np.stack([r * np.cos(t), r * np.sin(t), h], -1)
    far = np.abs(r - 2 * l) > 1e-6
    np.testing.assert_array_equal(P.in_pose_ftws(lengths, poses)[far], (r <= 2 * l)[far])


def test_eq11_numerically():
    chain = planar_chain((1, 1, 1, 1, 0))
    headings = np.radians([0, 100, -135])
    poses = np.array([[r * np.cos(0.5), r * np.sin(0.5), h]
                      for r in (0.3, 1.2, 1.9, 2.15) for h in headings])
    res = check_points(chain, poses, 1, space="planar-pose", n_angles=36, rng=0)
    np.testing.assert_array_equal(res.fault_tolerant, np.hypot(poses[:, 0], poses[:, 1]) < 2)


def test_pose_ftws_with_a_real_last_link():
    """Sec. 4.4 with l_n > 0: membership depends on the wrist point w = p - l_n e^{i phi}."""
    lengths = (1, 1, 1, 1, 0.5)
    radii = P.pose_wrist_radii(lengths)
    assert radii == [(0.0, 2.0)]
    p = np.array([[2.2, 0.0, 0.0], [2.2, 0.0, np.pi]])  # wrist at 1.7 (in) and 2.7 (out)
    np.testing.assert_array_equal(P.in_pose_ftws(lengths, p), [True, False])
    res = check_points(planar_chain(lengths), p, 1, space="planar-pose", n_angles=36, rng=0)
    np.testing.assert_array_equal(res.fault_tolerant, [True, False])


def test_annulus_and_errors():
    assert P.annulus((1, 3, 1)) == (1.0, 5.0)
    assert P.ftws_annulus((1, 1, 1, 1), 1) == (0.0, 2.0)
    with pytest.raises(RequestError):
        P.ftws_radii((1, 1), 2)


def test_eq11_second_order_numerically():
    """Eq. 11 for k = 2: (2k+3) = 7 DOF, six links l and a zero last link: |p| <= 2l in
    every heading (IK over every 2-ROD on a 16 x 16 frozen-angle grid)."""
    chain = planar_chain((1,) * 6 + (0,))
    poses = np.array([[r * np.cos(0.5), r * np.sin(0.5), h]
                      for r in (0.4, 1.85, 2.2) for h in np.radians([0, 130])])
    res = check_points(chain, poses, 2, space="planar-pose", n_angles=16, rng=0)
    np.testing.assert_array_equal(res.fault_tolerant, np.hypot(poses[:, 0], poses[:, 1]) < 2)
