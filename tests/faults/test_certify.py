"""Certified first-order fault tolerance (modarm.faults.certify).

Oracles: finite differences (the residual's derivative, the Lipschitz bound), the closed
forms of planar chains (modarm.faults.planar: annuli of RODs, independent of any IK), and
dense brute-force sweeps of the frozen angle.
"""

import math

import numpy as np
import pytest

from modarm.faults import _certify_kernels as K
from modarm.faults import planar
from modarm.faults.certify import (
    CERTIFIED,
    FAILED,
    certify_points,
    jacobian_lipschitz,
)
from modarm.faults.ftcheck import check_points, targets_4x4
from modarm.faults.robots import planar_chain
from modarm.faults.rod import frozen_angle_grid
from modarm.kinematics.dh import DHChain
from modarm.kinematics.jacobian import space_rows


def _random_chain(seed, n=6, limits=False):
    rng = np.random.default_rng(seed)
    tool = np.eye(4)
    tool[:3, 3] = rng.uniform(-0.3, 0.3, 3)
    kw = {}
    if limits:
        kw = {"q_min": np.full(n, -2.5), "q_max": np.full(n, 2.5)}
    return DHChain(d=rng.uniform(-0.5, 0.5, n), a=rng.uniform(-0.5, 0.5, n),
                   alpha=rng.uniform(-3, 3, n), theta_offset=rng.uniform(-3, 3, n),
                   n_T_tool=tool, **kw)


def _residual(chain, space, Tt):
    model = chain.kernel_model(limits=False)
    rows = space_rows(space)
    n, m = chain.dof, rows.size
    Fr, T, J6 = np.empty((chain.n + 1, 4, 4)), np.empty((4, 4)), np.empty((6, n))

    def f(x):
        r, D = np.empty(m), np.empty((m, n))
        K.residual_jacobian(model, np.ascontiguousarray(x, dtype=float), Tt, rows, 1.0,
                            Fr, T, J6, r, D)
        return r, D
    return f


def _pose_target(seed):
    from scipy.spatial.transform import Rotation
    T = np.eye(4)
    T[:3, :3] = Rotation.random(random_state=seed).as_matrix()
    T[:3, 3] = [0.4, -0.2, 0.3]
    return T


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_residual_derivative_is_the_finite_difference(seed):
    chain = _random_chain(seed)
    f = _residual(chain, "pose", _pose_target(seed))
    x = np.random.default_rng(seed).uniform(-3, 3, chain.dof)
    _, D = f(x)
    h = 1e-6
    num = np.stack([(f(x + h * e)[0] - f(x - h * e)[0]) / (2 * h)
                    for e in np.eye(chain.dof)], 1)
    assert np.abs(num - D).max() < 1e-7


@pytest.mark.parametrize("space", ["pose", "position"])
@pytest.mark.parametrize("seed", [3, 4])
def test_lipschitz_constant_bounds_every_observed_slope(space, seed):
    chain = _random_chain(seed, n=7)
    L = jacobian_lipschitz(chain, space)
    f = _residual(chain, space, _pose_target(seed))
    rng = np.random.default_rng(seed)
    worst = 0.0
    for _ in range(1500):
        x = rng.uniform(-4, 4, chain.dof)
        u = rng.normal(size=chain.dof)
        u /= np.linalg.norm(u)
        e = 1e-3
        worst = max(worst, np.linalg.norm(f(x + e * u)[1] - f(x)[1], 2) / e)
    assert 0 < worst <= L


def test_kantorovich_radius_satisfies_the_cell_condition():
    # the closed-form radius must pass the direct test, and a larger cell must not
    for sigma, L, kappa, es, f0 in [(0.05, 17.0, 3.0, 1e-14, 1e-15), (0.5, 5.0, 1.2, 0.0, 0.0),
                                    (0.01, 30.0, 40.0, 1e-12, 1e-13)]:
        rho = K.kantorovich_radius(sigma, L, kappa, es, f0, 0.45, 0.5)
        assert rho > 0
        ok, r = K.kantorovich_cell(sigma, L, kappa, es, f0, rho)
        assert ok and np.isfinite(r)
        assert not K.kantorovich_cell(sigma, L, kappa, es, f0, 10 * rho)[0]


def _on_circle(radii, seed):
    ph = np.random.default_rng(seed).uniform(-np.pi, np.pi, len(radii))
    return np.stack([radii * np.cos(ph), radii * np.sin(ph)], 1)


def test_planar_4r_certified_inside_the_closed_form_ftws_and_failing_outside():
    lengths = [1.5, 1.0, 1.0, 1.0]
    assert planar.ftws_radii(lengths, 1) == [(0.5, 1.5)]
    inside = np.array([0.55, 0.8, 1.0, 1.2, 1.45])
    outside = np.array([0.3, 0.45, 1.55, 2.0, 3.2])
    pts = _on_circle(np.concatenate([inside, outside]), 5)
    res = certify_points(planar_chain(lengths), pts)
    assert res.certified[:5].all(), [res.verdict(i) for i in range(5)]
    assert np.all(res.margin[:5] > 0)
    assert res.failed[5:].all()
    # every reported failure is a failure by the closed form
    for i in range(5, 10):
        c = int(np.flatnonzero(res.status[i] == FAILED)[0])
        j = int(res.joints[c])
        assert not planar.planar_rod_reaches(lengths, [j], [res.stop[i, c]], pts[i:i + 1])[0]


def test_certified_points_survive_a_dense_closed_form_sweep():
    lengths = [1.0, 0.8, 0.6, 0.5]
    radii = planar.ftws_radii(lengths, 1)
    lo, hi = radii[0]
    pts = _on_circle(np.linspace(lo, hi, 7)[1:-1], 6)
    res = certify_points(planar_chain(lengths), pts)
    assert res.certified.all(), [res.verdict(i) for i in range(len(pts))]
    theta = np.linspace(-np.pi, np.pi, 50_001)[:, None]
    for j in range(4):
        assert planar.planar_rod_reaches(lengths, [j], theta, pts).all()


def test_planar_3r_ftws_is_a_circle_so_nothing_off_it_is_certified():
    # (1, 1, 1): the first-order FTWS is the circle |p| = 1 (closed form); off it some frozen
    # angle fails (found, and confirmed by the closed form), and on it the RODs are singular
    # there, which no certificate may claim
    lengths = [1.0, 1.0, 1.0]
    assert planar.ftws_radii(lengths, 1) == [(1.0, 1.0)]
    pts = _on_circle(np.array([0.2, 0.7, 0.95, 1.05, 1.6, 1.0]), 7)
    res = certify_points(planar_chain(lengths), pts)
    assert not res.certified.any()
    for i in range(5):
        assert res.failed[i], res.verdict(i)
        c = int(np.flatnonzero(res.status[i] == FAILED)[0])
        assert not planar.planar_rod_reaches(lengths, [int(res.joints[c])], [res.stop[i, c]],
                                             pts[i:i + 1])[0]


def test_counterexample_sampled_check_passes_but_fails_between_samples():
    """A planar 4R point just outside the closed-form FTWS (radius 1.5 + 1e-4), rotated so
    that the band of failing base angles (about 1.9 degrees wide) lies between two samples
    of the 5 degree grid and off the certifier's first cell centres: the sampled check calls
    it fault tolerant, the certified check finds a frozen base angle without ROD posture."""
    lengths = [1.5, 1.0, 1.0, 1.0]
    R, psi = 1.5 + 1e-4, math.radians(1.2)
    p = np.array([[R * math.cos(psi), R * math.sin(psi)]])
    chain = planar_chain(lengths)
    grid = frozen_angle_grid(chain, [0], 72)
    assert planar.planar_rod_reaches(lengths, [0], grid, p).all()  # no sample fails
    sampled = check_points(chain, p, 1)
    assert sampled.fault_tolerant.all()
    res = certify_points(chain, p)
    assert res.failed[0] and res.status[0, 0] == FAILED
    th = res.stop[0, 0]
    # closed form, by hand: the base frozen at th leaves a 3R (reach 3) about (1.5, th)
    d = np.hypot(p[0, 0] - 1.5 * math.cos(th), p[0, 1] - 1.5 * math.sin(th))
    assert d > 3.0
    assert not planar.planar_rod_reaches(lengths, [0], [th], p)[0]
    assert np.min(np.abs(np.angle(np.exp(1j * (grid[:, 0] - th))))) > math.radians(0.1)


def _dense_ik_sweep(chain, pts, res, joint_limits, n_theta):
    from modarm.faults.rod import joint_angle_range
    from modarm.kinematics.ik import best_start, ik_flat, random_q
    Tt = targets_4x4(pts, "position")
    rows = space_rows("position")
    base = chain if joint_limits else chain.without_limits()
    for c, j in enumerate(res.joints):
        lo, hi, _ = joint_angle_range(base, int(j), joint_limits)
        for th in np.linspace(lo, hi, n_theta):
            rod = base.lock([int(j)], [th])
            q0 = random_q(rod, (1, 64), 1)
            r = best_start(ik_flat(rod.kernel_model(), np.ascontiguousarray(Tt),
                                   np.ascontiguousarray(q0), rows, max_iter=100,
                                   tol_pos=1e-7, tol_rot=1e-6, stop_first=True))
            assert r.success[0], (j, th)


def test_spatial_certificate_agrees_with_a_dense_ik_sweep():
    from modarm.faults.robots import template_5dof
    chain = template_5dof()
    pts = np.array([[0.35, 0.1, 0.15]])
    res = certify_points(chain, pts, space="position")
    assert res.certified[0], res.verdict(0)
    _dense_ik_sweep(chain, pts, res, False, 181)


def test_certificate_with_joint_limits_agrees_with_a_dense_ik_sweep_within_them():
    from modarm.faults.robots import template_5dof
    t = template_5dof()
    qmax = np.array([2.6, np.inf, np.inf, np.inf, np.inf])  # the base joint limited
    chain = DHChain(d=t.d, a=t.a, alpha=t.alpha, theta_offset=t.theta_offset,
                    q_min=-qmax, q_max=qmax, world_T_base=t.world_T_base,
                    n_T_tool=t.n_T_tool)
    pts = np.array([[0.2, 0.1, 0.3]])
    res = certify_points(chain, pts, space="position", joint_limits=True)
    assert res.certified[0], res.verdict(0)
    assert np.all(res.slack[0] >= 0)
    _dense_ik_sweep(chain, pts, res, True, 171)


def test_spatial_counterexample_with_joint_limits():
    """Table 3's 5-DOF template with every joint limited to +-178 degrees: the sampled check
    (72 frozen values per joint, its default) passes the point, the certified check finds a
    frozen value of joint 2 between two samples where no ROD posture exists; 2000 IK starts
    of 300 iterations there confirm it."""
    from modarm.faults.robots import template_5dof
    from modarm.kinematics.ik import best_start, ik_flat, random_q
    t = template_5dof()
    lim = np.radians(178.0)
    chain = DHChain(d=t.d, a=t.a, alpha=t.alpha, theta_offset=t.theta_offset,
                    q_min=np.full(t.n, -lim), q_max=np.full(t.n, lim),
                    world_T_base=t.world_T_base, n_T_tool=t.n_T_tool)
    pts = np.array([[0.35, 0.1, 0.15]])
    assert check_points(chain, pts, 1, space="position", joint_limits=True).fault_tolerant[0]
    res = certify_points(chain, pts, space="position", joint_limits=True)
    assert res.failed[0]
    c = int(np.flatnonzero(res.status[0] == FAILED)[0])
    j, th = int(res.joints[c]), float(res.stop[0, c])
    grid = frozen_angle_grid(chain, [j], 72, joint_limits=True)[:, 0]
    assert np.min(np.abs(grid - th)) > math.radians(0.5)
    rod = chain.lock([j], [th])
    q0 = random_q(rod, (1, 2000), 11)
    r = best_start(ik_flat(rod.kernel_model(), np.ascontiguousarray(targets_4x4(pts, "position")),
                           np.ascontiguousarray(q0), space_rows("position"), max_iter=300,
                           tol_pos=1e-6, tol_rot=1e-5, stop_first=True))
    assert not r.success[0] and r.pos_err[0] > 1e-5


def test_ft_check_prints_certified_and_catches_the_counterexample(tmp_path, capsys):
    from modarm.cli import main
    R, psi = 1.5 + 1e-4, math.radians(1.2)
    pts = tmp_path / "p.csv"
    pts.write_text(f"x,y\n1.0,0.2\n{R * math.cos(psi)!r},{R * math.sin(psi)!r}\n")
    # --method numeric: the closed form would decide exactly and need no certificate
    rc = main(["ft-check", "planar:1.5,1,1,1", str(pts), "--method", "numeric"])
    out = capsys.readouterr().out
    assert rc == 1
    assert "point 1 (1, 0.2): fault tolerant (certified for every frozen value: " \
           "sigma margin >= " in out
    assert "point 2 " in out and "NOT fault tolerant: joint 1 frozen at -179." in out
    assert "found by the certified check" in out
    assert "1 of 2 points fault tolerant (order 1, planar-position)" in out
    assert "certified for every frozen value: 1 of 1 fault tolerant points (0 sampled" in out


def test_check_points_certify_flag_and_fields():
    chain = planar_chain([1.5, 1.0, 1.0, 1.0])
    pts = np.array([[1.0, 0.2], [0.1, 0.0]])
    plain = check_points(chain, pts, 1)
    assert plain.certified is None and plain.verdicts == ()
    res = check_points(chain, pts, 1, certify=True)
    assert res.certified.tolist() == [True, False]
    assert res.margin[0] > 0 and np.isnan(res.margin[1])
    assert res.verdicts[0] == "certified" and res.verdicts[1].startswith("fails")
    assert res.fault_tolerant.tolist() == [True, False]


def test_certification_does_not_depend_on_the_worker_count():
    from modarm.faults.certify import attach_certificate
    chain = planar_chain([1.5, 1.0, 1.0, 1.0])
    pts = _on_circle(np.array([0.6, 0.9, 1.2, 1.4, 0.7]), 9)
    fc = check_points(chain, pts, 1)
    one = attach_certificate(chain, pts, fc, space="planar-position", workers=1)
    # chunks of 2 targets: three jobs on two processes (the default chunk is larger)
    two = attach_certificate(chain, pts, fc, space="planar-position", workers=2, chunk=2)
    assert one.verdicts == two.verdicts
    np.testing.assert_array_equal(one.margin, two.margin)
    assert one.certified.all()
