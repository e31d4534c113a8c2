"""Numerical FTWS (paper Secs. 3, 4.5): k-RODs, the point check, grids, determinism."""

import numpy as np
import pytest

from modarm.errors import RequestError
from modarm.faults.robots import load_robot, planar_chain
from modarm.faults.rod import fault_sets, frozen_angle_grid, lock_joints, rod_jacobian
from modarm.faults.templates import SQRT3, in_table3_ftws, table3_boundary_distance
from modarm.faults.workspace import check_points, ftws_grid, targets_4x4, trace_boundary
from modarm.kinematics import jacobian


def test_rod_jacobian_is_full_jacobian_without_frozen_columns():
    """Sec. 5: the k-ROD Jacobian is the full one with the frozen columns deleted."""
    chain = load_robot("template:8dof")
    rng = np.random.default_rng(0)
    q = rng.uniform(-3, 3, (5, 8))
    joints = [2, 6]
    rod = lock_joints(chain, joints, q[0, joints])
    keep = [i for i in range(8) if i not in joints]
    J_full = jacobian(chain, q[:1])
    np.testing.assert_allclose(rod_jacobian(J_full, chain, joints), jacobian(rod, q[:1, keep]),
                               atol=1e-12)
    assert rod.dof == 6
    with pytest.raises(RequestError):
        lock_joints(chain, [1, 1], [0, 0])


def test_fault_sets_and_snake_grid():
    chain = planar_chain([1, 1, 1, 1])
    assert len(fault_sets(chain, 2)) == 6
    grid = frozen_angle_grid(chain, (0, 2), 6)
    assert grid.shape == (36, 2)
    step = 2 * np.pi / 6
    d = np.abs(np.diff(grid, axis=0))
    # consecutive samples differ in exactly one joint by one step
    assert np.all(np.isclose(d, step).sum(axis=1) == 1)
    assert np.all(np.isclose(d, 0) | np.isclose(d, step))
    lim = chain.replace(q_min=np.full(4, -1.0), q_max=np.full(4, 1.0))
    g = frozen_angle_grid(lim, (1,), 5, joint_limits=True)
    np.testing.assert_allclose(g[:, 0], np.linspace(-1, 1, 5))


def test_impossible_requests():
    chain = planar_chain([1, 1, 1])
    with pytest.raises(RequestError):
        check_points(chain, [[1.0, 0.0]], 3, space="planar-position")
    with pytest.raises(RequestError):
        ftws_grid(chain, 1, plane="xw")
    with pytest.raises(RequestError):
        targets_4x4(np.zeros((2, 5)), "position")
    with pytest.raises(RequestError):
        check_points(chain, [[1.0, 0.0, 0.0]], 1, space="orbit")


def test_same_seed_same_result_and_workers_do_not_matter():
    chain = load_robot("template:5dof")
    rng = np.random.default_rng(3)
    pts = np.stack([rng.uniform(0, 3, 40), np.zeros(40), rng.uniform(-3, 3, 40)], -1)
    a = check_points(chain, pts, 1, n_angles=24, rng=7)
    b = check_points(chain, pts, 1, n_angles=24, rng=7, workers=2)
    np.testing.assert_array_equal(a.fault_tolerant, b.fault_tolerant)
    np.testing.assert_array_equal(a.failing_joints, b.failing_joints)
    np.testing.assert_array_equal(a.failing_angles, b.failing_angles)
    np.testing.assert_array_equal(a.miss, b.miss)
    assert a.fault_tolerant.any() and (~a.fault_tolerant).any()


def test_order_zero_is_the_workspace():
    chain = planar_chain([1, 0.5])
    pts = np.array([[1.2, 0], [0.4, 0], [1.6, 0]])
    res = check_points(chain, pts, 0, space="planar-position")
    np.testing.assert_array_equal(res.fault_tolerant, [True, False, False])


def test_table3_cross_section_101_grid():
    """Sec. 4.5, Table 3 / Fig. 8: on a 101 x 101 grid over x in [0, 3], z in [-3, 3] the
    numerical FTWS agrees with the region bounded by two arcs of radius 2 about (1, 0) and
    the line x = 2 (|z| <= sqrt 3) at every grid point farther than 0.02 from it."""
    chain = load_robot("template:5dof?a=0.3&b=0.2")
    g = ftws_grid(chain, 1, plane="xz", grid=101, bounds=((0, 3), (-3, 3)), workers=None)
    assert g.axisymmetric and g.method == "numeric"
    X, Z = np.meshgrid(g.u, g.v)
    analytic = in_table3_ftws(np.stack([X, np.zeros_like(X), Z], -1))
    far = table3_boundary_distance(X, Z) > 0.02
    wrong = far & (g.fault_tolerant != analytic)
    assert not wrong.any(), list(zip(X[wrong], Z[wrong]))
    # every outside point names a failing (joint, angle)
    out = ~g.fault_tolerant
    assert np.all(g.failing_joints[out] >= 0)
    # no holes or voids: every row and column of the section meets the FTWS in one interval,
    # and the axis x = 0 is inside for |z| < sqrt 3 (no central void)
    for line in list(g.fault_tolerant) + list(g.fault_tolerant.T):
        idx = np.flatnonzero(line)
        if idx.size:
            assert idx[-1] - idx[0] + 1 == idx.size
    axis_far = far[:, 0]
    np.testing.assert_array_equal(g.fault_tolerant[axis_far, 0], np.abs(Z[axis_far, 0]) < SQRT3)
    # the traced boundary lies on the analytic one (within a grid step)
    d = table3_boundary_distance(g.boundary[:, 0], g.boundary[:, 1])
    assert np.max(d) < 0.035


@pytest.mark.parametrize("a, b", [(0.0, 0.0), (0.8, -0.5)])
def test_table3_cross_section_for_any_offsets(a, b):
    """Sec. 4.5: the cross-section is the same for any a, b (coarse grid)."""
    chain = load_robot(f"template:5dof?a={a}&b={b}")
    g = ftws_grid(chain, 1, plane="xz", grid=25, bounds=((0, 3), (-3, 3)), n_angles=36)
    X, Z = np.meshgrid(g.u, g.v)
    analytic = in_table3_ftws(np.stack([X, np.zeros_like(X), Z], -1))
    far = table3_boundary_distance(X, Z) > 0.02
    np.testing.assert_array_equal(g.fault_tolerant[far], analytic[far])


def test_planar_grid_closed_form_and_margin():
    chain = planar_chain([1, 1, 1, 0.5])
    g = ftws_grid(chain, 1, plane="xy", grid=41)
    assert g.method == "closed-form" and g.annulus == (0.5, 1.5)
    r = np.linalg.norm(g.points[..., :2], axis=-1)
    np.testing.assert_array_equal(g.fault_tolerant, (r >= 0.5) & (r <= 1.5))
    np.testing.assert_allclose(np.abs(g.margin), np.minimum(np.abs(r - 0.5), np.abs(r - 1.5)))
    out = ~g.fault_tolerant
    assert np.all(g.failing_joints[out] >= 0)
    gn = ftws_grid(chain, 1, plane="xy", grid=15, method="numeric")
    far = np.abs(gn.margin) > 0  # numeric margins are grid-resolution
    rn = np.linalg.norm(gn.points[..., :2], axis=-1)
    exact = (rn >= 0.5) & (rn <= 1.5)
    sure = np.minimum(np.abs(rn - 0.5), np.abs(rn - 1.5)) > 0.02
    np.testing.assert_array_equal(gn.fault_tolerant[sure & far], exact[sure & far])


def test_trace_boundary_midpoints():
    u = np.array([0.0, 1.0, 2.0])
    v = np.array([0.0, 1.0])
    inside = np.array([[True, True, False], [True, False, False]])
    b = trace_boundary(u, v, inside)
    assert {tuple(x) for x in b} == {(1.5, 0.0), (0.5, 1.0), (1.0, 0.5)}


def test_table3_boundary_along_rays_is_the_analytic_curve():
    """Radial monotonicity (no holes, Sec. 4.5): bisection along rays from (1, 0, 0) finds the
    FTWS boundary of Table 3 within 3e-3 of the arcs / line (where it is not a corner)."""
    from modarm.faults.workspace import ray_boundary

    chain = load_robot("template:5dof")
    t = np.radians(np.arange(-80, 81, 20))
    dirs = np.stack([np.cos(t), np.zeros_like(t), np.sin(t)], -1)
    r = ray_boundary(chain, 1, [1.0, 0.0, 0.0], dirs, 2.5, steps=12, n_angles=72)
    pts = np.array([1.0, 0, 0]) + r[:, None] * dirs
    d = table3_boundary_distance(pts[:, 0], pts[:, 2])
    assert np.all(d < 3e-3), d


def test_joint_limits_option():
    """Limits are an option (off for the paper's theory): full-circle limits change nothing,
    tight limits shrink the FTWS and frozen angles stay within them."""
    chain = planar_chain([1, 1, 1, 1])
    pts = np.array([[1.0, 0.0], [0.3, 0.4], [2.5, 0.0], [1.5, 1.0]])
    free = check_points(chain, pts, 1, space="planar-position", n_angles=24)
    full = chain.replace(q_min=np.full(4, -np.pi), q_max=np.full(4, np.pi))
    same = check_points(full, pts, 1, space="planar-position", n_angles=24, joint_limits=True)
    np.testing.assert_array_equal(free.fault_tolerant, same.fault_tolerant)
    lim = np.radians(30.0)
    tight = chain.replace(q_min=np.array([-np.pi, -lim, -lim, -lim]),
                          q_max=np.array([np.pi, lim, lim, lim]))
    ignored = check_points(tight, pts, 1, space="planar-position", n_angles=24)
    np.testing.assert_array_equal(ignored.fault_tolerant, free.fault_tolerant)
    res = check_points(tight, pts, 1, space="planar-position", n_angles=24, joint_limits=True)
    assert free.fault_tolerant[0] and not res.fault_tolerant[0]  # r = 1 needs a folded arm
    bad = ~res.fault_tolerant
    j, a = res.failing_joints[bad, 0], res.failing_angles[bad, 0]
    assert np.all((a >= tight.q_min[j] - 1e-12) & (a <= tight.q_max[j] + 1e-12))


def test_symmetry_about_the_first_axis():
    """A frozen first joint only rotates the workspace (Sec. 4.5): rotated copies of a point
    get the same verdict, solved once, and a reported joint-1 failure, shifted by the
    rotation, is a real miss of that ROD."""
    from modarm.kinematics import ik_best

    chain = load_robot("template:5dof")
    base = np.array([[1.0, 0.0, 0.5], [2.4, 0.0, 0.3], [0.3, 0.0, 1.9], [1.5, 0.0, -1.0]])
    psi = np.radians([0.0, 75.0, -140.0])
    pts = np.concatenate([np.stack([b[0] * np.cos(psi), b[0] * np.sin(psi),
                                    np.full(3, b[2])], -1) for b in base])
    res = check_points(chain, pts, 1, n_angles=36)
    assert res.settings["distinct_targets"] == 4
    np.testing.assert_array_equal(res.fault_tolerant, np.repeat(in_table3_ftws(base), 3))
    plain = check_points(chain, pts, 1, n_angles=36, symmetry=False)
    np.testing.assert_array_equal(res.fault_tolerant, plain.fault_tolerant)
    for p, j, a in zip(pts[~res.fault_tolerant], res.failing_joints[~res.fault_tolerant],
                       res.failing_angles[~res.fault_tolerant]):
        rod = chain.lock(j, a)
        q0 = np.random.default_rng(0).uniform(-np.pi, np.pi, (64, rod.dof))
        _, ok = ik_best(rod, p, q0, space="position", limits=False, max_iter=200)
        assert not ok


def test_ft_check_targets_are_the_same_conversion_for_point_lists():
    from modarm.faults.ftcheck import targets_4x4
    from modarm.kinematics import as_targets

    p = np.array([[0.1, 0.2, 0.3], [1.0, -1.0, 2.0]])
    np.testing.assert_array_equal(targets_4x4(p, "position"), as_targets(p, "position"))
    rows = np.array([[0.5, -0.2, 0.3]])
    np.testing.assert_array_equal(targets_4x4(rows, "planar-pose"), as_targets(rows, "planar-pose"))
    with pytest.raises(RequestError, match=r"expected shape \(P, 3\)"):
        targets_4x4(np.zeros(3), "position")  # one point is not a list of points
    with pytest.raises(RequestError, match="unknown space"):
        targets_4x4(p, "orientation")


# ------------------------------------------------------------------------------------------
# a chain with a prismatic joint against an exact oracle


def _gantry(limits=True):
    """A planar gantry: joint 1 slides along world x (stroke [-1, 1]) carrying a 3R arm of
    unit links turning about z (no limits); at q = 0 the arm lies along +x."""
    from modarm.kinematics.dh_extract import dh_from_axes

    z, x = np.array([0.0, 0, 1]), np.array([1.0, 0, 0])
    tool = np.eye(4)
    tool[:3, 3] = [3.0, 0, 0]
    hi = 1.0 if limits else np.inf
    chain, _ = dh_from_axes(np.eye(4), [(np.zeros(3), x), (np.zeros(3), z), (x, z), (2 * x, z)],
                            tool, prismatic=[True, False, False, False],
                            q_min=[-hi, -np.inf, -np.inf, -np.inf], q_max=[hi, np.inf, np.inf, np.inf])
    return chain


def _segment_distances(p):
    """Smallest and largest distance from points p (N, 2) to the slide's segment [-1, 1] x {0}."""
    dx = np.maximum(np.abs(p[:, 0]) - 1.0, 0.0)
    d_min = np.hypot(dx, p[:, 1])
    d_max = np.hypot(np.abs(p[:, 0]) + 1.0, p[:, 1])
    return d_min, d_max


def test_check_points_with_a_prismatic_joint_matches_the_exact_ftws():
    """The gantry's first order FTWS (positions in its plane, revolute joints without limits,
    the slide frozen anywhere along its stroke) by circle arguments: slide frozen at s, the 3R
    reaches the disk of radius 3 about (s, 0); joint 2 frozen at any angle, the point minus
    any unit vector must stay within 2 of the segment the slide covers (d_min <= 1); joint 3
    or 4 frozen, the 2R of links L in [0, 2] and 1 reaches [|L - 1|, L + 1] about (s, 0)
    (d_min <= 1 <= d_max). So FTWS = {d_min(p, segment) <= 1} (the lens of the first condition
    contains it, d_max >= 1 everywhere but at the origin). ft-check's machinery agrees at every
    point farther than 0.05 from that boundary."""
    chain = _gantry()
    X, Y = np.meshgrid(np.linspace(-2.6, 2.6, 27), np.linspace(0.0, 2.2, 12))
    P = np.stack([X.ravel(), Y.ravel()], -1)
    d_min, d_max = _segment_distances(P)
    truth = d_min <= 1.0
    robust = (np.abs(d_min - 1.0) > 0.05) & (np.abs(d_max - 1.0) > 0.05)
    res = check_points(chain, P, 1, space="planar-position", n_angles=36, rng=0)
    assert truth[robust].sum() >= 30 and (~truth[robust]).sum() >= 30
    np.testing.assert_array_equal(res.fault_tolerant[robust], truth[robust])
    # beyond the lens the slide's failure is found first (joint 1 is swept first), frozen at a
    # value of its stroke from which the 3R cannot reach: more than 3 away
    beyond = robust & (np.hypot(np.abs(P[:, 0]) + 1.0, P[:, 1]) > 3.1)
    assert beyond.sum() >= 10
    assert np.all(res.failing_joints[beyond, 0] == 0)
    reach = np.hypot(P[beyond, 0] - res.failing_angles[beyond, 0], P[beyond, 1])
    assert np.all(reach > 3.0) and np.all(np.abs(res.failing_angles[beyond, 0]) <= 1.0)
    assert res.prismatic.tolist() == [True, False, False, False]
    assert not res.success and res.status == 1 and "not 1-fault tolerant" in res.message


def test_frozen_prismatic_joint_refused_without_stroke_and_kept_without_limits():
    from modarm.faults.rod import frozen_angle_grid, joint_angle_range

    chain = _gantry().replace(q_min=[-1.0, -2.0, -2.0, -2.0], q_max=[1.0, 2.0, 2.0, 2.0])
    # without joint limits the revolute joints freeze anywhere on the circle, the prismatic
    # one still along its stroke
    assert joint_angle_range(chain, 0, False) == (-1.0, 1.0, False)
    assert joint_angle_range(chain, 1, False) == (-np.pi, np.pi, True)
    assert joint_angle_range(chain, 1, True) == (-2.0, 2.0, False)
    np.testing.assert_allclose(frozen_angle_grid(chain, [0], 5, False)[:, 0],
                               np.linspace(-1, 1, 5))
    with pytest.raises(RequestError, match="prismatic joint 1 has no finite limits"):
        check_points(_gantry(limits=False), np.array([[1.0, 1.0]]), 1, space="planar-position")


def test_fault_check_summary_fields():
    chain = planar_chain([1.0, 1.0, 1.0, 1.0])
    res = check_points(chain, np.array([[0.5, 0.0], [3.9, 0.0]]), 1, space="planar-position",
                       n_angles=12, rng=0)
    assert res.fault_tolerant.tolist() == [True, False]
    assert not res.success and res.status == 1
    assert res.message.startswith("1 of 2 targets are not 1-fault tolerant (first: target 2, "
                                  "joint ")
    ok = check_points(chain, np.array([[0.5, 0.0]]), 1, space="planar-position", n_angles=12)
    assert ok.success and ok.status == 0 and ok.message == "all 1 targets are 1-fault tolerant"


@pytest.mark.parametrize("n", [11, 64, 101])
def test_grid_margin_is_the_distance_to_the_nearest_boundary_point(n):
    """The grid's signed margin against a k-d tree (scipy's, an independent nearest-neighbour
    search): the same distances to the traced boundary, to the bit, inside and outside."""
    from scipy.spatial import cKDTree

    from modarm.faults.workspace import _grid_margin, trace_boundary

    rng = np.random.default_rng(n)
    u = np.linspace(-1.0, 3.0, n)
    v = np.linspace(-3.0, 3.0, n + 3)
    U, V = np.meshgrid(u, v)
    inside = (np.hypot(U - 0.5, V) < 1.7) | (rng.random(U.shape) < 0.03)
    b = trace_boundary(u, v, inside)
    got = _grid_margin(u, v, inside, b)
    d, _ = cKDTree(b).query(np.stack([U.ravel(), V.ravel()], -1))
    d = d.reshape(U.shape)
    np.testing.assert_array_equal(got, np.where(inside, d, -d))
    assert (got > 0).any() and (got < 0).any()
