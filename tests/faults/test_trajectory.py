"""Task specific fault tolerance (paper Sec. 5): preimage, acceptable postures, fault tolerant
trajectories, re-verified independently with our own small forward kinematics.

Example paths (examples/paths/): ``planar-circle-ok.csv`` (circle of radius 0.3 about
(1.5, 0)), where the unit planar 3R has a fault tolerant trajectory, and
``planar-circle-impossible.csv`` (radius 0.5 about (2, 0)), where it has none.
"""

from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from modarm.errors import RequestError
from modarm.faults import trajectory as T
from modarm.faults.robots import load_robot, planar_chain

ROOT = Path(__file__).resolve().parents[2]
PATHS = ROOT / "examples" / "paths"
DATA = ROOT / "tests" / "data" / "trajectory"


# ---- our own kinematics (independent of modarm.kinematics) -------------------------------
def planar_points(q, lengths=(1.0, 1.0, 1.0)):
    """Joint origins and tool of a planar chain: (..., n) -> (..., n + 1, 2)."""
    q = np.asarray(q, dtype=float)
    cum = np.cumsum(q, axis=-1)
    steps = np.stack([np.asarray(lengths) * np.cos(cum), np.asarray(lengths) * np.sin(cum)], -1)
    return np.concatenate([np.zeros(q.shape[:-1] + (1, 2)), np.cumsum(steps, axis=-2)], axis=-2)


def dh_fk(rows, q):
    """Tool position of a standard D-H chain, rows (d, a, alpha): (..., n) -> (..., 3)."""
    q = np.asarray(q, dtype=float)
    T_ = np.broadcast_to(np.eye(4), q.shape[:-1] + (4, 4))
    for k, (d, a, al) in enumerate(rows):
        ct, st = np.cos(q[..., k]), np.sin(q[..., k])
        ca, sa = np.cos(al), np.sin(al)
        A = np.zeros(q.shape[:-1] + (4, 4))
        A[..., 0, :] = np.stack([ct, -st * ca, st * sa, a * ct], -1)
        A[..., 1, :] = np.stack([st, ct * ca, -ct * sa, a * st], -1)
        A[..., 2, 1], A[..., 2, 2], A[..., 2, 3], A[..., 3, 3] = sa, ca, d, 1.0
        T_ = T_ @ A
    return T_[..., :3, 3]


def wrapped(x):
    return (np.asarray(x) + np.pi) % (2 * np.pi) - np.pi


def planar_rod_ok(q, path, lengths=(1.0, 1.0, 1.0), tol=1e-6):
    """For each joint j frozen at posture q: the ROD is a 2R arm (centre, links a, b); it reaches
    every path point with a non-singular Jacobian iff every distance c satisfies
    |a - b| + tol < c < a + b - tol. q (..., 3) -> (..., 3) bools."""
    P = planar_points(q, lengths)
    o0, o1, o2, p = P[..., 0, :], P[..., 1, :], P[..., 2, :], P[..., 3, :]
    n = np.linalg.norm
    one = np.ones(np.shape(q)[:-1])
    rods = [(o1, lengths[1] * one, lengths[2] * one),  # joint 1 frozen: 2R about the elbow
            (o0, n(o2, axis=-1), n(p - o2, axis=-1)),   # joint 2 frozen: links 1+2 rigid
            (o0, n(o1, axis=-1), n(p - o1, axis=-1))]   # joint 3 frozen: links 2+3 rigid
    out = []
    for centre, a, b in rods:
        c = n(path - centre[..., None, :], axis=-1)  # (..., P)
        out.append(np.all(c > (np.abs(a - b) + tol)[..., None], axis=-1)
                   & np.all(c < (a + b - tol)[..., None], axis=-1))
    return np.stack(out, axis=-1)


def read(name, na):
    pts, lines = T.read_path_csv(PATHS / name)
    T.check_closed_path(pts, lines)
    return T.resample_closed(pts, na)


# ---- paths ---------------------------------------------------------------------------------
@pytest.mark.parametrize("name", ["planar-circle-ok", "planar-circle-impossible"])
def test_example_csvs_are_the_documented_circles(name):
    """examples/paths/*.csv are the circles modarm reproduce uses (faults.traj_claims)."""
    from modarm.faults.traj_claims import example_path
    pts, _ = T.read_path_csv(PATHS / f"{name}.csv", dim=2)
    np.testing.assert_allclose(pts, example_path(name), atol=1e-8)


def test_read_path_header_comments_and_line_numbers(tmp_path):
    f = tmp_path / "p.csv"
    f.write_text("# a comment\nx,y\n\n1,0\n0,1\n-1,0\n")
    pts, lines = T.read_path_csv(f)
    np.testing.assert_array_equal(pts, [[1, 0], [0, 1], [-1, 0]])
    np.testing.assert_array_equal(lines, [4, 5, 6])


@pytest.mark.parametrize("name, match", [
    ("not-a-number.csv", r"not-a-number.csv:6: expected a number, got 'abc'"),
    ("three-columns.csv", r"three-columns.csv:4: expected 2 numbers x,y"),
])
def test_read_path_errors_name_the_line(name, match):
    with pytest.raises(T.PathFileError, match=match):
        T.read_path_csv(DATA / name, dim=2)


@pytest.mark.parametrize("name, match", [
    ("two-points.csv", "at least 3 points"),
    ("repeated-first.csv", "repeated at the end"),
    ("open-arc.csv", "an open path"),
])
def test_closed_path_checks(name, match):
    pts, lines = T.read_path_csv(DATA / name)
    with pytest.raises(T.PathFileError, match=match):
        T.check_closed_path(pts, lines, name)


def test_interior_jump_is_reported():
    th = np.linspace(0, 2 * np.pi, 40, endpoint=False)
    pts = np.c_[np.cos(th), np.sin(th)]
    pts = np.delete(pts, np.arange(10, 20), axis=0)  # a gap of 11 steps
    with pytest.raises(T.PathFileError, match="a jump from line 10"):
        T.check_closed_path(pts)


def test_resample_is_on_the_polygon_equally_spaced():
    sq = np.array([[0, 0], [2, 0], [2, 1], [0, 1.0]])
    s = T.resample_closed(sq, 12)  # perimeter 6: a sample every 0.5
    np.testing.assert_allclose(s[0], sq[0])
    steps = np.linalg.norm(np.diff(np.vstack([s, s[:1]]), axis=0), axis=1)
    np.testing.assert_allclose(steps, 0.5, atol=1e-12)
    on_edge = (np.isclose(s[:, 0], 0) | np.isclose(s[:, 0], 2) | np.isclose(s[:, 1], 0)
               | np.isclose(s[:, 1], 1))
    assert on_edge.all()


# ---- planar 3R closed form -------------------------------------------------------------------
@pytest.mark.parametrize("lengths, r, sheets", [
    ((1, 1, 1), 1.5, 1),      # 1 < r < 3: one self-motion loop
    ((1, 1, 1), 0.5, 2),      # r < 1: elbow up and elbow down, each a full turn of phi
    ((1, 0.6, 0.3), 0.8, 2),  # both 2R reach limits active: two arcs of phi
    ((0.5, 0.7, 1.5), 1.0, 1),  # only the inner limit active: one arc about angle(p) + pi
])
def test_preimage_closed_form_is_exact_and_continuous(lengths, r, sheets):
    chain = planar_chain(lengths)
    m = T.planar3r_of(chain)
    na, nb = 40, 180
    th = np.linspace(0, 2 * np.pi, na, endpoint=False)
    path = np.c_[r * np.cos(th) + 0.05 * np.cos(3 * th), r * np.sin(th)]
    pre = T.planar3r_preimage(m, path, nb)
    assert pre.shape == (na, sheets, nb)
    tool = planar_points(pre.q, lengths)[..., -1, :]
    np.testing.assert_allclose(tool, np.broadcast_to(path[:, None, None], tool.shape), atol=1e-9)
    # continuity along beta (T^1, wrapping) and along alpha at the same beta
    db = T.joint_distance(pre.q, np.roll(pre.q, -1, axis=2))
    da = T.joint_distance(pre.q, np.roll(pre.q, -1, axis=0))
    assert db.max() < 0.25 and da.max() < 0.5
    # distinct betas are distinct postures (the loop is not traversed twice)
    d_half = T.joint_distance(pre.q, np.roll(pre.q, nb // 2, axis=2))
    assert d_half.min() > 1e-3


def test_sigma_2r_unimodal_and_zero_outside_reach():
    """The kernel takes each ROD's minimum over the path at the nearest or farthest point:
    sigma_min of a 2R is unimodal in the distance on its reach interval, 0 outside."""
    rng = np.random.default_rng(0)
    for _ in range(300):
        a, b = rng.uniform(0.05, 3, 2)
        c = np.linspace(abs(a - b), a + b, 801)
        s = T._sigma_2r_ref(a, b, c)
        k = int(np.argmax(s))
        assert np.all(np.diff(s[:k + 1]) >= -1e-12) and np.all(np.diff(s[k:]) <= 1e-12)
        assert T._sigma_2r_ref(a, b, a + b + 0.01) == 0 and T._sigma_2r_ref(a, b, abs(a - b) * 0.9) == 0


def test_sigma_2r_matches_the_jacobian_svd():
    rng = np.random.default_rng(1)
    for _ in range(50):
        a, b = rng.uniform(0.1, 2, 2)
        g, t1 = rng.uniform(-np.pi, np.pi, 2)
        J = np.array([[-a * np.sin(t1) - b * np.sin(t1 + g), -b * np.sin(t1 + g)],
                      [a * np.cos(t1) + b * np.cos(t1 + g), b * np.cos(t1 + g)]])
        c = np.hypot(a + b * np.cos(g), b * np.sin(g))
        assert T._sigma_2r_ref(a, b, c) == pytest.approx(np.linalg.svd(J)[1][-1], abs=1e-9)


def test_rod_sigma_kernel_equals_reference():
    m = T.planar3r_of(planar_chain([1.0, 0.8, 0.6]))
    rng = np.random.default_rng(2)
    q = rng.uniform(-np.pi, np.pi, (400, 3))
    th = np.linspace(0, 2 * np.pi, 50, endpoint=False)
    pb = np.c_[1.2 + 0.4 * np.cos(th), 0.3 * np.sin(2 * th)]
    np.testing.assert_allclose(T.planar3r_rod_sigma(m, q, pb), T.planar3r_rod_sigma_ref(m, q, pb),
                               atol=1e-12)


def test_closed_form_acceptability_agrees_with_numerical_tracking():
    """The planar closed forms against the general method (Newton continuation of each ROD)."""
    chain = planar_chain([1, 1, 1])
    path = read("planar-circle-ok.csv", 24)
    m = T.planar3r_of(chain)
    pre = T.planar3r_preimage(m, path, 24)
    a_cf = T.acceptability(chain, path, pre, "planar-position", model=m)
    a_num = T.acceptability(chain, path, pre, "planar-position", model=None)
    np.testing.assert_array_equal(a_cf.accept, a_num.accept)
    both = (a_cf.rod_sigma > 0.05) & (a_num.rod_sigma > 0.05)
    np.testing.assert_allclose(a_cf.rod_sigma[both], a_num.rod_sigma[both], atol=1e-8)


def test_continuation_preimage_matches_the_closed_form_surface():
    chain = planar_chain([1, 1, 1])
    path = read("planar-circle-ok.csv", 12)
    num = T.continuation_preimage(chain, path, "planar-position", 48, rng=0)
    cf = T.planar3r_preimage(T.planar3r_of(chain), path, 4000)
    assert num.shape[1] == 1
    # every numerical node lies on the closed-form loop of its sample (to its sampling)
    d = T.joint_distance(num.q[:, 0, :, None, :], cf.q[:, 0, None, :, :]).min(axis=-1)
    spacing = T.joint_distance(cf.q, np.roll(cf.q, -1, axis=2)).max()
    assert d.max() <= spacing
    again = T.continuation_preimage(chain, path, "planar-position", 48, rng=0)
    np.testing.assert_array_equal(num.q, again.q)  # same seed, same result


# ---- trajectories ------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def planar_ok():
    path = read("planar-circle-ok.csv", 180)
    return path, T.fault_tolerant_trajectory(planar_chain([1, 1, 1]), path, nb=180)


def test_planar_fault_tolerant_trajectory_sec5(planar_ok):
    """Sec. 5: one redundant DOF suffices: the unit 3R has a fault tolerant trajectory."""
    path, res = planar_ok
    assert res.fault_tolerant and res.reason is None
    q = res.q
    assert q.shape == (180, 3)
    # follows the path (own FK)
    np.testing.assert_allclose(planar_points(q)[:, -1], path, atol=1e-6)
    # continuous and periodic: consecutive samples (and last -> first) close
    steps = np.max(np.abs(wrapped(np.roll(q, -1, 0) - q)), axis=1)
    assert steps.max() < np.radians(3)
    # global condition: every joint frozen at every sample leaves a 2R arm that reaches every
    # path point with a non-singular Jacobian
    assert planar_rod_ok(q, path).all()
    assert res.margin > 0.1


def test_planar_alternate_trajectory(planar_ok):
    path, res = planar_ok
    for j, i in [(0, 0), (1, 60), (2, 179)]:
        alt, sig = T.alternate_trajectory(planar_chain([1, 1, 1]), path, res.q, j, i)
        assert alt.shape == (181, 3) and sig > 0
        np.testing.assert_allclose(alt[:, j], res.q[i, j], atol=1e-12)  # frozen
        idx = (i + np.arange(181)) % 180
        np.testing.assert_allclose(planar_points(alt)[:, -1], path[idx], atol=1e-6)
        steps = np.max(np.abs(wrapped(np.diff(alt, axis=0))), axis=1)
        assert steps.max() < 0.2
        np.testing.assert_allclose(wrapped(alt[-1] - alt[0]), 0, atol=1e-6)  # back, repeatable


def test_planar_impossible_path_proved_on_the_grid():
    """Circle of radius 0.5 about (2, 0): no posture is acceptable at some sample."""
    path = read("planar-circle-impossible.csv", 120)
    res = T.fault_tolerant_trajectory(planar_chain([1, 1, 1]), path, nb=360)
    assert not res.fault_tolerant and res.q is None
    assert res.empty_column is not None and "no acceptable posture" in res.reason
    # independent check at that sample: sweep the whole self-motion finely with our own
    # parameterisation (last-link angle phi, both elbows); every posture fails some joint
    p = path[res.empty_column]
    phi = np.linspace(-np.pi, np.pi, 7200, endpoint=False)
    w = p - np.c_[np.cos(phi), np.sin(phi)]
    rw = np.linalg.norm(w, axis=1)
    keep = rw < 2
    qs = []
    for elbow in (1, -1):
        g = elbow * np.arccos(np.clip(rw[keep] ** 2 / 2 - 1, -1, 1))
        t1 = np.arctan2(w[keep, 1], w[keep, 0]) - g / 2
        qs.append(np.c_[t1, g, phi[keep] - t1 - g])
    q = np.vstack(qs)
    assert len(q) > 1000
    np.testing.assert_allclose(planar_points(q)[:, -1], np.broadcast_to(p, (len(q), 2)), atol=1e-9)
    assert not planar_rod_ok(q, path, tol=0).all(axis=-1).any()


def test_joint_1_cuts_every_path_around_the_base():
    """Circle of radius 2 about the base: with joint 1 frozen the arm is a unit 2R about the
    elbow, 1 from the base, and the far side of the circle is 3 > 2 away."""
    th = np.linspace(0, 2 * np.pi, 60, endpoint=False)
    res = T.fault_tolerant_trajectory(planar_chain([1, 1, 1]), np.c_[2 * np.cos(th), 2 * np.sin(th)],
                                      nb=90)
    assert not res.fault_tolerant
    assert res.blocking_joints == [0] and "joint 1" in res.reason


def test_requests_outside_the_method():
    path = read("planar-circle-ok.csv", 12)
    with pytest.raises(RequestError, match="order 1"):
        T.fault_tolerant_trajectory(planar_chain([1, 1, 1]), path, order=2)
    with pytest.raises(RequestError, match="one redundant DOF"):
        T.fault_tolerant_trajectory(planar_chain([1, 1, 1, 1]), path)


def test_path_across_a_critical_radius():
    """Circle of radius 0.3 about (1, 0) crosses the unit 3R's critical radius r = 1 twice: the
    self-motion is one loop outside and two loops inside; the search follows the change."""
    th = np.linspace(0, 2 * np.pi, 120, endpoint=False)
    path = np.c_[1 + 0.3 * np.cos(th), 0.3 * np.sin(th)]
    res = T.fault_tolerant_trajectory(planar_chain([1, 1, 1]), path, nb=120)
    assert set(np.unique(res.pre.case)) == {1, 3}  # one loop (r > 1) and two loops (r < 1)
    assert not res.pre.aligned.all()
    assert res.fault_tolerant, res.reason
    np.testing.assert_allclose(planar_points(res.q)[:, -1], path, atol=1e-6)
    steps = np.max(np.abs(wrapped(np.roll(res.q, -1, 0) - res.q)), axis=1)
    assert steps.max() < np.radians(4)
    assert planar_rod_ok(res.q, path).all()


# ---- a spatial chain with one redundancy ------------------------------------------------------
def test_spatial_4r_fault_tolerant_trajectory():
    """examples/paths/spatial4.robot.json (positional 4R, m = 3, n = 4) on a circle of radius 0.2:
    re-verified with our own D-H FK, finite-difference Jacobians and Newton tracking, for
    every joint frozen at every sample."""
    chain = load_robot(str(PATHS / "spatial4.robot.json"))
    rows = list(zip(chain.d, chain.a, chain.alpha))
    path = read("spatial4-circle-ok.csv", 24)
    res = T.fault_tolerant_trajectory(chain, path, nb=24)
    assert res.fault_tolerant, res.reason
    q = res.q
    np.testing.assert_allclose(dh_fk(rows, q), path, atol=1e-6)
    steps = np.max(np.abs(wrapped(np.roll(q, -1, 0) - q)), axis=1)
    assert steps.max() < 0.3

    # every joint j frozen at every sample i: our own Newton continuation of the 3-joint ROD
    # with central-difference Jacobians follows the whole path, non-singular, and comes back
    ii, jj = np.meshgrid(np.arange(24), np.arange(4), indexing="ij")
    ii, jj = ii.ravel(), jj.ravel()
    keep = np.array([[k for k in range(4) if k != j] for j in jj])  # (96, 3)
    qq = q[ii].copy()
    rows_ = np.arange(len(ii))[:, None]

    def jac(x):
        J = np.empty((len(x), 3, 3))
        for c in range(3):
            e = np.zeros_like(x)
            e[rows_[:, 0], keep[:, c]] = 1e-6
            J[:, :, c] = (dh_fk(rows, x + e) - dh_fk(rows, x - e)) / 2e-6
        return J

    min_det = np.inf
    for t in range(1, 25):
        a, b = path[(ii + t - 1) % 24], path[(ii + t) % 24]
        for u in (0.5, 1.0):
            tgt = a + u * (b - a)
            for _ in range(30):
                r = tgt - dh_fk(rows, qq)
                if np.abs(r).max() < 1e-11:
                    break
                qq[rows_, keep] += np.linalg.solve(jac(qq), r[..., None])[..., 0]
            assert np.abs(tgt - dh_fk(rows, qq)).max() < 1e-9
        min_det = min(min_det, np.abs(np.linalg.det(jac(qq))).min())
    assert min_det > 1e-4
    np.testing.assert_allclose(wrapped(qq - q[ii]), 0, atol=1e-6)  # back at the start
    np.testing.assert_allclose(qq[rows_[:, 0], jj], q[ii, jj])  # the frozen joint stayed


def test_rod_tracking_kernel_equals_numpy_reference():
    chain = load_robot(str(PATHS / "spatial4.robot.json"))
    path = read("spatial4-circle-ok.csv", 12)
    pre = T.continuation_preimage(chain, path, "position", 12, rng=1)
    flat = pre.q.reshape(-1, 4)
    N = len(flat)
    args = (chain, np.tile(flat, (4, 1)),
            np.tile(np.repeat(np.arange(12), pre.shape[1] * 12), 4), np.repeat(np.arange(4), N),
            path, "position")
    ref = T.track_rods(*args)
    fast = T.track_rods_fast(*args)
    assert (ref > 0).any() and (ref == 0).any()  # both outcomes occur
    np.testing.assert_allclose(fast, ref, atol=1e-9)


@settings(max_examples=40, deadline=None)
@given(st.lists(st.tuples(st.floats(-1e3, 1e3), st.floats(-1e3, 1e3)), min_size=1, max_size=30),
       st.booleans())
def test_read_path_round_trip(tmp_path_factory, points, header):
    f = tmp_path_factory.mktemp("p") / "p.csv"
    f.write_text(("x,y\n" if header else "") + "".join(f"{x!r},{y!r}\n" for x, y in points))
    pts, lines = T.read_path_csv(f, dim=2)
    np.testing.assert_array_equal(pts, np.array(points, dtype=float))
    np.testing.assert_array_equal(lines, np.arange(len(points)) + 1 + header)


# ---- a chain with a prismatic joint (numerical methods; values never wrapped) --------------
def _telescope():
    """R about z, then R, R about horizontal axes and a telescoping prismatic last link along
    the arm (stroke [0.2, 5] length units): positions in 3-D, n = m + 1. At q = 0 the arm lies
    along +x at height 0.5 and the tool sits on joint 3's axis (the link length is q4)."""
    from modarm.kinematics.dh_extract import dh_from_axes

    x, y, z = np.eye(3)
    h = 0.5 * z
    tool = np.eye(4)
    tool[:3, 3] = h + x
    chain, _ = dh_from_axes(np.eye(4), [(np.zeros(3), z), (h, y), (h + x, y), (h + x, x)], tool,
                            prismatic=[False, False, False, True],
                            q_min=[-np.inf] * 3 + [0.2], q_max=[np.inf] * 3 + [5.0])
    return chain


def _telescope_fk(q):
    """Independent FK of the telescope: azimuth q1; in the vertical plane, elbow at distance 1
    from the shoulder at angle -q2 (a positive turn about y lowers the arm), link q4 at -(q2 + q3)."""
    q = np.asarray(q, float)
    a2 = -q[..., 1]
    a3 = -(q[..., 1] + q[..., 2])
    r = np.cos(a2) + q[..., 3] * np.cos(a3)
    zz = 0.5 + np.sin(a2) + q[..., 3] * np.sin(a3)
    return np.stack([r * np.cos(q[..., 0]), r * np.sin(q[..., 0]), zz], -1)


def test_preimage_and_rod_tracking_with_a_prismatic_joint():
    """The self-motion of the telescope is a closed loop (the elbow turns round, the link
    length |p - elbow| stays in [|p| - 1, |p| + 1], here beyond pi): every preimage node is on
    the path by an independent FK, prismatic values are lengths (never wrapped), and the numba
    ROD tracking equals the NumPy one."""
    chain = _telescope()
    rng = np.random.default_rng(3)
    q = np.c_[rng.uniform(-3, 3, (20, 3)), rng.uniform(0.2, 5.0, 20)]
    from modarm.kinematics import fk

    np.testing.assert_allclose(fk(chain, q)[:, :3, 3], _telescope_fk(q), atol=1e-12)
    assert T.task_space(chain) == "position"
    np.testing.assert_array_equal(T.periodic_joints(chain), [True, True, True, False])
    th = np.linspace(0, 2 * np.pi, 10, endpoint=False)
    path = np.c_[3.3 + 0.2 * np.cos(th), 0.2 * np.sin(th), np.full(10, 0.6)]
    pre = T.continuation_preimage(chain, path, "position", 16, rng=1)
    assert pre.periodic.tolist() == [True, True, True, False]
    np.testing.assert_allclose(_telescope_fk(pre.q.reshape(-1, 4)),
                               np.repeat(path, pre.shape[1] * 16, axis=0), atol=1e-8)
    L = pre.q[..., 3]
    assert L.max() > np.pi + 0.5  # a wrapped length would have left the path
    np.testing.assert_array_equal(np.abs(pre.q[..., :3]) <= np.pi, True)
    flat = pre.q.reshape(-1, 4)[::7]
    N = len(flat)
    i_start = np.repeat(np.arange(10), pre.shape[1] * 16)[::7]
    args = (chain, np.tile(flat, (4, 1)), np.tile(i_start, 4), np.repeat(np.arange(4), N), path,
            "position")
    ref = T.track_rods(*args)
    fast = T.track_rods_fast(*args)
    np.testing.assert_allclose(fast, ref, atol=1e-9)
    assert (ref > 0).any()


def test_trajectory_of_a_prismatic_chain_proves_joint_1_cuts_a_horizontal_circle():
    """With the base joint frozen the telescope moves in one vertical plane, so no ROD follows
    a horizontal circle around an offset point: the whole analysis (preimage, acceptability,
    grid search) runs on a prismatic chain and proves that joint 1 blocks every path."""
    chain = _telescope()
    th = np.linspace(0, 2 * np.pi, 12, endpoint=False)
    path = np.c_[3.3 + 0.2 * np.cos(th), 0.2 * np.sin(th), np.full(12, 0.6)]
    res = T.fault_tolerant_trajectory(chain, path, nb=24)
    assert not res.fault_tolerant and res.q is None
    assert 0 in res.blocking_joints and "joint 1" in res.reason
    assert not res.acc.accept_joint[0].any()
    # a planar 3R closed form is revolute-only: a planar-looking chain with a prismatic joint
    # goes to the numerical methods
    pr = planar_chain([1, 1, 1]).replace(prismatic=[False, False, True], q_min=[-np.inf] * 2 + [0.0],
                                         q_max=[np.inf] * 2 + [1.0])
    assert T.planar3r_of(pr) is None and T.task_space(pr) == "position"
    with pytest.raises(RequestError, match="prismatic joint 2 has no finite limits"):
        T.continuation_preimage(chain.replace(q_min=[-np.inf] * 4, q_max=[np.inf] * 4)
                                .replace(prismatic=[False, True, False, False]), path,
                                "position", 8)


# every public name of the module before it became a package, and of the split workspace
_OLD_TRAJECTORY = [
    "TWO_PI", "PathFileError", "read_path_csv", "check_closed_path", "resample_closed",
    "task_space", "task_fk_jac", "wrap", "joint_distance", "Planar3R", "planar3r_of",
    "planar3r_cases", "planar3r_ik", "Preimage", "planar3r_preimage", "planar3r_rod_sigma_ref",
    "planar3r_rod_sigma", "newton_project", "min_norm_step", "sigma_min", "null_vectors",
    "trace_loops", "resample_loop", "continuation_preimage", "track_rods", "track_rods_fast",
    "Acceptability", "acceptability", "Edges", "build_edges", "step_threshold", "CycleSearch",
    "find_cycle", "TrajectoryResult", "fault_tolerant_trajectory", "alternate_trajectory",
]
_OLD_WORKSPACE = [
    "SPACES", "PLANES", "FaultCheck", "targets_4x4", "default_n_angles", "check_points",
    "FTWSGrid", "is_axisymmetric", "reach_bound", "planar_lengths", "trace_boundary",
    "ftws_grid", "random_rotations", "planar_rod_reaches", "planar_failing", "critical_values",
    "ray_boundary",
]


def test_old_import_paths_still_work():
    import importlib

    for module, names in (("modarm.faults.trajectory", _OLD_TRAJECTORY),
                          ("modarm.faults.workspace", _OLD_WORKSPACE)):
        mod = importlib.import_module(module)
        missing = [n for n in names if not hasattr(mod, n)]
        assert not missing, f"{module} lost {missing}"
    # read_path_csv is the same function wherever it is imported from
    from modarm.faults.trajectory import read_path_csv
    from modarm.faults.trajectory.paths import read_path_csv as direct

    assert read_path_csv is direct
