"""ft-check's numba sweep (modarm.faults._sweep_kernels) against the reference loop, and the
soundness of its reach bound against sampled forward kinematics."""

import numpy as np
import pytest

from modarm.faults import _sweep_kernels as SK
from modarm.faults.robots import load_robot, planar_chain
from modarm.faults.workspace import check_points, ftws_grid
from modarm.kinematics import fk_ref
from modarm.kinematics.dh import DHChain
from modarm.kinematics.jacobian import space_rows


def _same(a, b):
    np.testing.assert_array_equal(a.fault_tolerant, b.fault_tolerant)
    np.testing.assert_array_equal(a.failing_joints, b.failing_joints)
    np.testing.assert_array_equal(a.failing_angles, b.failing_angles)


def test_kernel_grid_equals_the_reference_loop_on_table3():
    """The kernel adds a predictor start in front of the reference's stages and fails only
    targets proved out of reach, so on the Table 3 grid it must classify every cell as the
    per-value Python loop does, with the same failing joint and frozen value."""
    chain = load_robot("template:5dof")
    kw = dict(plane="xz", grid=13, bounds=((0, 3), (-3, 3)), n_angles=24)
    a = ftws_grid(chain, 1, kernel=True, **kw)
    b = ftws_grid(chain, 1, kernel=False, **kw)
    _same(a, b)
    assert a.fault_tolerant.any() and (~a.fault_tolerant).any()
    np.testing.assert_array_equal(a.margin, b.margin)


@pytest.mark.parametrize("case", ["limits", "planar", "pose"])
def test_kernel_points_equal_the_reference_loop(case):
    """Other paths through the kernel: joint limits kept (the bound ignores them: still an
    outer bound), a planar space (no bound: only two position rows), a pose space (the bound
    on the position part)."""
    rng = np.random.default_rng(5)
    if case == "planar":
        chain, space = planar_chain([1.0, 1.0, 1.0, 1.0]), "planar-position"
        pts = rng.uniform(-3.5, 3.5, (30, 2))
        kw = dict(n_angles=24)
    elif case == "limits":
        chain = load_robot("template:5dof")
        chain = chain.replace(q_min=np.full(5, -3.0), q_max=np.full(5, 3.0))
        space = "position"
        pts = np.stack([rng.uniform(0, 2, 30), rng.uniform(-0.5, 0.5, 30),
                        rng.uniform(-1.5, 1.5, 30)], -1)
        kw = dict(n_angles=12, joint_limits=True)
    else:
        chain, space = load_robot("template:5dof"), "pose"
        T = np.tile(np.eye(4), (12, 1, 1))
        T[:, :3, 3] = np.stack([rng.uniform(0, 3, 12), np.zeros(12), rng.uniform(-3, 3, 12)], -1)
        pts = T
        kw = dict(n_angles=8, n_starts=2)
    a = check_points(chain, pts, 1, space=space, kernel=True, **kw)
    b = check_points(chain, pts, 1, space=space, kernel=False, **kw)
    _same(a, b)
    if case != "pose":   # a 5-DOF arm reaches no pose with a joint frozen
        assert a.fault_tolerant.any()
    assert (~a.fault_tolerant).any()


def _random_chain(rng, n):
    alpha = rng.choice([0.0, np.pi, np.pi / 2, -np.pi / 2, 0.7], n)
    base = np.eye(4)
    base[:3, 3] = rng.normal(size=3)
    c, s = np.cos(0.4), np.sin(0.4)
    base[:3, :3] = [[1, 0, 0], [0, c, -s], [0, s, c]]
    tool = np.eye(4)
    tool[:3, 3] = rng.normal(scale=0.3, size=3)
    return DHChain(d=rng.normal(scale=0.4, size=n), a=rng.uniform(0, 1, n), alpha=alpha,
                   theta_offset=rng.normal(size=n), world_T_base=base, n_T_tool=tool)


@pytest.mark.parametrize("seed", range(6))
def test_reach_lower_bound_never_exceeds_the_distance_to_sampled_postures(seed):
    """The bound is a lower bound of the distance from a point to *every* tool position of
    the ROD: checked against forward kinematics (an independent NumPy path) at 4000 random
    postures, for random chains with parallel, anti-parallel and skew axes, a base and a
    tool offset, frozen at the first joint (fixed frame) and at the second (revolved)."""
    rng = np.random.default_rng(seed)
    chain = _random_chain(rng, 5)
    rows = space_rows("position")
    for frozen in ([0], [1], [0, 2], [1, 3]):
        theta = rng.uniform(-np.pi, np.pi, len(frozen))
        rod = chain.lock(frozen, theta)
        model = rod.kernel_model()
        mode, f, c, rho, R = SK.bound_setup(model, rows)
        assert mode == (SK.B_FIXED if frozen[0] == 0 else SK.B_REVOLVED)
        q = rng.uniform(-np.pi, np.pi, (4000, rod.dof))
        tips = fk_ref(rod, q)[:, :3, 3]
        F = np.zeros((chain.n + 1, 4, 4))
        q0 = np.zeros(rod.dof)
        # reachable points (bound <= 0) and points around the workspace
        probes = np.concatenate([tips[:50], tips[:50] + rng.normal(scale=1.5, size=(50, 3))])
        for p in probes:
            lb = SK.reach_lower_bound(model, mode, f, c, rho, R, p, F, q0)
            d = np.min(np.linalg.norm(tips - p, axis=1))
            assert lb <= d + 1e-9, (frozen, p, lb, d)


def test_reach_lower_bound_is_tight_for_table3():
    """Not vacuous: with joint 1 frozen at 90 deg the Table 3 ROD stays within 2 of the
    vertical plane of link 1 (the template's x <= 2), so (2.5, 0, 0) is 0.5 away; with joint 2
    frozen straight down, the top of the axis (0, 0, 2.5) is out of reach too. No bound for a
    planar space (two position rows) or with a prismatic joint."""
    chain = load_robot("template:5dof").without_limits()
    rows = space_rows("position")
    F = np.zeros((6, 4, 4))
    q0 = np.zeros(4)
    m = chain.lock([0], np.pi / 2).kernel_model()
    args = SK.bound_setup(m, rows)
    assert args[0] == SK.B_FIXED
    lb = SK.reach_lower_bound(m, *args, np.array([2.5, 0.0, 0.0]), F, q0)
    assert lb == pytest.approx(0.5, abs=1e-9)
    m = chain.lock([1], -np.pi / 2).kernel_model()
    args = SK.bound_setup(m, rows)
    assert args[0] == SK.B_REVOLVED
    assert SK.reach_lower_bound(m, *args, np.array([0.0, 0.0, 2.5]), F, q0) > 0.1
    assert SK.bound_setup(m, space_rows("planar-position"))[0] == SK.B_NONE
    pr = chain.replace(prismatic=np.array([False, False, True, False, False]),
                       q_min=np.array([-np.inf, -np.inf, 0.0, -np.inf, -np.inf]),
                       q_max=np.array([np.inf, np.inf, 1.0, np.inf, np.inf]))
    assert SK.bound_setup(pr.lock([0], 0.0).kernel_model(), rows)[0] == SK.B_NONE


def test_the_sweep_fails_far_targets_by_the_bound(monkeypatch):
    """The bound is used inside ft-check's sweep, not only sound on its own: targets far out
    of every ROD's reach are failed by it (the kernel's count of proved failures, read from
    its ``n_evals`` argument), and the reference loop, which has no bound, fails them too."""
    counts = []
    sweep = SK.sweep_rod

    def spy(*a):
        sweep(*a)
        counts.append(np.array(a[-3]))       # n_evals (11,): [8] proved by the bound

    monkeypatch.setattr(SK, "sweep_rod", spy)
    chain = load_robot("template:5dof")
    far = np.array([[6.0, 0.0, 0.0], [0.0, 5.0, 1.0], [0.0, 0.0, -7.0]])
    a = check_points(chain, far, 1, space="position", workers=1)
    assert counts and sum(int(c[8]) for c in counts) == 3    # each failed by the bound
    assert not a.fault_tolerant.any()
    _same(a, check_points(chain, far, 1, space="position", workers=1, kernel=False))


@pytest.mark.parametrize("seed", range(4))
def test_newton_corrector_reaches_targets_from_near_starts(seed):
    """The position-only corrector in front of the LM IK: from a start near a posture that
    reaches the target (0.05 rad per joint off, as a predictor is), it succeeds, and the
    posture it returns puts the tool within ``tol_pos`` of the target by the NumPy forward
    kinematics (an independent path), its unlimited angles wrapped into [-pi, pi); a target
    out of the ROD's reach is never a success. Random chains, one joint frozen."""
    rng = np.random.default_rng(seed)
    chain = _random_chain(rng, 5).without_limits()
    rows = space_rows("position")
    F = np.zeros((chain.n + 1, 4, 4))
    T = np.zeros((4, 4))
    wins = 0
    for frozen in ([0], [2], [4]):
        rod = chain.lock(frozen, rng.uniform(-np.pi, np.pi, 1))
        model = rod.kernel_model()
        assert SK.fast_corrector(model, rows)
        J = np.zeros((6, rod.dof))
        qn = np.zeros(rod.dof)
        q_out = np.zeros(rod.dof)
        for _ in range(40):
            q_star = rng.uniform(-np.pi, np.pi, rod.dof)
            Tt = np.eye(4)
            Tt[:3, 3] = fk_ref(rod, q_star[None])[0, :3, 3]
            start = q_star + rng.uniform(-0.05, 0.05, rod.dof)
            ok, pe, it = SK.newton_pos(model, Tt, start, 1e-6, q_out, F, T, J, qn)
            if ok:
                wins += 1
                tip = fk_ref(rod, q_out[None])[0, :3, 3]
                assert np.linalg.norm(tip - Tt[:3, 3]) <= 1e-6 + 1e-12
                assert np.all((q_out >= -np.pi) & (q_out < np.pi))
                assert pe <= 1e-6 and it <= SK.NEWTON_ITER
            far = np.eye(4)
            far[:3, 3] = Tt[:3, 3] + 50.0    # beyond any tool position of these chains
            assert not SK.newton_pos(model, far, start, 1e-6, q_out, F, T, J, qn)[0]
    # 120 tries: near singular postures (parallel axes) it may decline, the LM follows
    assert wins >= 60


def test_newton_corrector_applies_only_to_unlimited_positional_rods():
    chain = load_robot("template:5dof")
    free = chain.without_limits().lock([0], 0.3).kernel_model()
    assert SK.fast_corrector(free, space_rows("position"))
    assert not SK.fast_corrector(free, space_rows("pose"))
    assert not SK.fast_corrector(free, space_rows("planar-position"))
    limited = chain.replace(q_min=np.full(5, -3.0), q_max=np.full(5, 3.0)).lock([0], 0.3)
    assert not SK.fast_corrector(limited.kernel_model(), space_rows("position"))


def test_sweep_with_and_without_the_newton_corrector_decides_alike(monkeypatch):
    """Inside the sweep the corrector only adds a cheaper try in front of the LM solve (the
    LM still runs where it declines), so on a Table 3 grid both give the same failures at
    the same frozen values, and the corrector does most of the predictor's solves."""
    counts = {True: [], False: []}
    fails = {True: [], False: []}
    sweep = SK.sweep_rod

    def spy(*a):
        a = list(a)
        for fast in (False, True):
            ft = a[15].copy()
            fail_g = np.empty_like(a[16])
            miss = np.full_like(a[17], np.nan)
            n_evals = np.zeros_like(a[-3])
            b = a[:14] + [fast, ft, fail_g, miss, a[18].copy(), n_evals] + a[-2:]
            sweep(*b)
            counts[fast].append(n_evals)
            fails[fast].append((ft, fail_g))
        sweep(*a)

    monkeypatch.setattr(SK, "sweep_rod", spy)
    chain = load_robot("template:5dof")
    ftws_grid(chain, 1, plane="xz", grid=11, bounds=((0, 3), (-3, 3)), n_angles=24)
    for (ft1, g1), (ft0, g0) in zip(fails[True], fails[False]):
        np.testing.assert_array_equal(ft1, ft0)
        np.testing.assert_array_equal(g1, g0)
    newton = sum(int(c[9]) for c in counts[True])
    assert sum(int(c[9]) for c in counts[False]) == 0
    assert newton > 0.5 * sum(int(c[0]) for c in counts[True])
