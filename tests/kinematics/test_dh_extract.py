"""D-H extraction of general serial chains (revolute and prismatic, any axes).

The oracle is a direct composition of the physical transforms, as a module database gives
them: ``child = parent . poseParent . Rz(q) (or Tz(q)) . poseChild``.
"""

import math

import numpy as np
import pytest

from modarm.geometry.rotations import rot_xyz
from modarm.kinematics.dh_extract import dh_from_axes, rigid_anchors
from modarm.kinematics.reference import fk_frames_ref, fk_ref, jacobian_ref


def _rigid(rng, scale=0.5):
    T = np.eye(4)
    T[:3, :3] = rot_xyz(rng.uniform(-np.pi, np.pi, 3))
    T[:3, 3] = rng.uniform(-scale, scale, 3)
    return T


def _axis_aligned(rng):
    """A pose with axes along +-x/y/z (parallel and intersecting axes occur often)."""
    T = np.eye(4)
    k = rng.integers(4, size=3)
    T[:3, :3] = rot_xyz(k * np.pi / 2)
    T[:3, :3] = np.round(T[:3, :3])
    T[:3, 3] = rng.choice([0.0, 0.1, -0.2, 0.3], size=3)
    return T


def _joint(q, prismatic):
    T = np.eye(4)
    if prismatic:
        T[2, 3] = q
    else:
        c, s = np.cos(q), np.sin(q)
        T[:2, :2] = [[c, -s], [s, c]]
    return T


def _random_chain(rng, n, aligned):
    make = _axis_aligned if aligned else _rigid
    return dict(base=_rigid(rng, 1.0), parents=[make(rng) for _ in range(n)],
                children=[make(rng) for _ in range(n)], tool=make(rng),
                prismatic=rng.random(n) < 0.3)


def _compose(c, q):
    """World poses of the joint frames (before each joint) and the tool, by composition."""
    T = c["base"]
    joints = []
    for i in range(len(c["parents"])):
        W = T @ c["parents"][i]
        joints.append(W)
        T = W @ _joint(q[i], c["prismatic"][i]) @ c["children"][i]
    return joints, T @ c["tool"]


def _extract(c):
    n = len(c["parents"])
    joints, tool = _compose(c, np.zeros(n))
    axes = [(W[:3, 3], W[:3, 2]) for W in joints]
    return dh_from_axes(c["base"], axes, tool, prismatic=c["prismatic"])


@pytest.mark.parametrize("aligned", [False, True])
def test_fk_equals_composition(aligned):
    rng = np.random.default_rng(7 + aligned)
    for _ in range(60):
        n = int(rng.integers(1, 9))
        c = _random_chain(rng, n, aligned)
        chain, _ = _extract(c)
        assert chain.prismatic.tolist() == c["prismatic"].tolist()
        q = rng.uniform(-np.pi, np.pi, (5, n))
        got = fk_ref(chain, q)
        for k in range(5):
            np.testing.assert_allclose(got[k], _compose(c, q[k])[1], atol=1e-12)


def test_jacobian_matches_finite_differences_with_prismatic_joints():
    rng = np.random.default_rng(3)
    c = _random_chain(rng, 6, False)
    c["prismatic"][[1, 4]] = True
    chain, _ = _extract(c)
    q = rng.uniform(-1, 1, 6)
    J = jacobian_ref(chain, q)
    h = 1e-6
    for j in range(6):
        dq = np.zeros(6)
        dq[j] = h
        Tp, Tm = fk_ref(chain, q + dq), fk_ref(chain, q - dq)
        v = (Tp[:3, 3] - Tm[:3, 3]) / (2 * h)
        dR = (Tp[:3, :3] - Tm[:3, :3]) / (2 * h) @ fk_ref(chain, q)[:3, :3].T
        w = np.array([dR[2, 1], dR[0, 2], dR[1, 0]])
        np.testing.assert_allclose(J[:, j], np.r_[v, w], atol=1e-7)
    assert np.allclose(J[3:, 1], 0) and np.allclose(J[3:, 4], 0)


def test_rigid_anchors_follow_their_frame():
    rng = np.random.default_rng(11)
    c = _random_chain(rng, 5, False)
    chain, frames0 = _extract(c)
    np.testing.assert_array_equal(frames0[0], chain.world_T_base)
    # the body after joint i is the child frame of joint i
    def bodies(q):
        T = c["base"]
        out = [T]
        for i in range(5):
            T = T @ c["parents"][i] @ _joint(q[i], c["prismatic"][i]) @ c["children"][i]
            out.append(T)
        return np.stack(out)
    local = rigid_anchors(frames0, np.arange(6), bodies(np.zeros(5)))
    q = rng.uniform(-1, 1, 5)
    F = fk_frames_ref(chain, q)
    np.testing.assert_allclose(F @ local, bodies(q), atol=1e-12)


def test_rejects_non_unit_axis():
    with pytest.raises(ValueError, match="unit direction"):
        dh_from_axes(np.eye(4), [(np.zeros(3), np.array([0, 0, 2.0]))], np.eye(4))


def test_exact_rounding_keeps_arbitrary_values_and_snaps_decimal_dust():
    from modarm.kinematics.dh_extract import clean, clean_paper

    assert clean(0.1 + 0.2) == 0.3          # catalog decimals: dust dropped
    assert clean(np.pi) == np.pi            # an arbitrary value: kept exactly
    assert clean(1e-17) == 0.0 and clean(3e-13) == 3e-13
    assert clean_paper(np.pi) == 3.14159265359  # the paper catalog's historical rounding


def test_random_chains_are_exact_to_1e_13():
    rng = np.random.default_rng(21)
    worst = 0.0
    for _ in range(40):
        c = _random_chain(rng, 7, False)
        chain, _ = _extract(c)
        q = rng.uniform(-np.pi, np.pi, 7)
        worst = max(worst, np.abs(fk_ref(chain, q) - _compose(c, q)[1]).max())
    assert worst < 1e-13


# ---------------------------------------------------------------------------------------
# the float-tuple D-H placement (issue 16) against the NumPy form it replaced

def _dh_numpy(world_T_base, axes, world_T_tool, rounding):
    """The D-H placement written with NumPy 3-vectors (modarm's form before issue 16): the
    readable oracle of :class:`modarm.kinematics.dh_extract.DHPrefix`, returning
    ``(d, a, alpha, theta_offset) rows, frames 0..n, n_T_tool``."""
    base = np.asarray(world_T_base, dtype=float)
    T_end = np.asarray(world_T_tool, dtype=float)
    pts = [np.asarray(p, dtype=float) for p, _ in axes]
    dirs = [np.asarray(z, dtype=float) for _, z in axes]
    n = len(axes)

    def frame(x, z, o):
        T = np.eye(4)
        T[:3, 0], T[:3, 1], T[:3, 2], T[:3, 3] = x, np.cross(z, x), z, o
        return T

    p1, z = pts[0], dirs[0]
    O = p1 + np.dot(base[:3, 3] - p1, z) * z
    x = base[:3, 0] - np.dot(base[:3, 0], z) * z
    if np.linalg.norm(x) < 1e-6:
        x = base[:3, 1] - np.dot(base[:3, 1], z) * z
    x = x / np.linalg.norm(x)
    F, rows = [frame(x, z, O)], []
    for i in range(n):
        if i + 1 < n:
            p, zn = pts[i + 1], dirs[i + 1]
            cr = np.cross(z, zn)
            if np.linalg.norm(cr) < 1e-9:
                c_next, c = p, O + np.dot(p - O, z) * z
            else:
                w0 = O - p
                bb = np.dot(z, zn)
                dd, ee = np.dot(z, w0), np.dot(zn, w0)
                den = 1.0 - bb * bb
                c = O + ((bb * ee - dd) / den) * z
                c_next = p + ((ee - bb * dd) / den) * zn
        else:
            zn, cr = z, np.zeros(3)
            c_next = T_end[:3, 3]
            c = O + np.dot(c_next - O, z) * z
        v = c_next - c
        ai = np.linalg.norm(v)
        if ai > 1e-9:
            xn = v / ai
        elif np.linalg.norm(cr) > 1e-9:
            xn = cr / np.linalg.norm(cr)
        else:
            xn, ai = x, 0.0
        al = math.atan2(np.dot(np.cross(z, zn), xn), np.dot(z, zn))
        if abs(abs(al) - math.pi) < 1e-12:
            al = math.pi
        th = math.atan2(np.dot(np.cross(x, xn), z), np.dot(x, xn))
        rows.append([rounding(np.dot(c - O, z)), rounding(ai), rounding(al), rounding(th)])
        O = c + ai * xn
        x, z = xn, zn
        F.append(frame(x, z, O))
    tool = np.linalg.inv(F[-1]) @ T_end
    tool[np.abs(tool) < 1e-12] = 0.0
    return np.array(rows), np.stack(F), tool


def _random_axes(rng, n):
    """Axes with parallel, antiparallel, intersecting and coincident neighbours, some as
    strided views of 4x4 frames (as a module walk gives them)."""
    axes = []
    for _ in range(n):
        mode = rng.integers(4)
        if mode == 1 and axes:
            z = axes[-1][1].copy()
        elif mode == 2 and axes:
            z = -axes[-1][1]
        elif mode == 3:
            z = np.eye(3)[rng.integers(3)] * rng.choice([-1.0, 1.0])
        else:
            z = rng.normal(size=3)
            z /= np.linalg.norm(z)
        p = axes[-1][0].copy() if axes and rng.random() < 0.2 else np.round(rng.normal(size=3), 1)
        M = np.zeros((4, 4))
        M[:3, 2], M[:3, 3] = z, p
        axes.append((M[:3, 3], M[:3, 2]) if rng.random() < 0.5 else (p, z))
    return axes


def test_dot_of_3_vectors_is_the_sequential_sum():
    """The premise of the float-tuple form: NumPy's dot of two 3-vectors (OpenBLAS ddot,
    contiguous or strided) is ``0.0 + x0 y0 + x1 y1 + x2 y2`` in this order."""
    from modarm.kinematics.dh_extract import _dot

    rng = np.random.default_rng(0)
    M = rng.normal(size=(3000, 4, 4)) * rng.choice([1e-8, 1.0, 1e3], size=(3000, 1, 1))
    for k in range(M.shape[0]):
        a, b = M[k, :3, 0], M[k, 3, :3]  # strided and contiguous
        for u, v in ((a, b), (b.copy(), a.copy())):
            got, want = _dot(u.tolist(), v.tolist()), float(np.dot(u, v))
            assert got == want and math.copysign(1, got) == math.copysign(1, want)


@pytest.mark.parametrize("rounding", ["clean", "clean_paper"])
def test_dh_from_axes_equals_the_numpy_form_bit_for_bit(rounding):
    from modarm.kinematics import dh_extract

    rnd = getattr(dh_extract, rounding)
    rng = np.random.default_rng(11)
    for k in range(400):
        n = int(rng.integers(1, 8))
        base = np.eye(4) if k % 4 == 0 else _rigid(rng)
        axes, tool = _random_axes(rng, n), _rigid(rng)
        chain, frames = dh_from_axes(base, axes, tool, rounding=rnd)
        rows, F, n_T_tool = _dh_numpy(base, axes, tool, rnd)
        assert chain.params().tobytes() == rows.tobytes()
        assert frames.tobytes() == F.tobytes()
        assert chain.n_T_tool.tobytes() == n_T_tool.tobytes()
        assert chain.world_T_base.tobytes() == F[0].tobytes()


def test_dh_prefix_in_pieces_equals_all_at_once():
    """Extending a prefix axis group by axis group (what the search's memo does) is the
    one-shot conversion, and an extension leaves the prefix it extends unchanged."""
    from modarm.kinematics.dh_extract import DHPrefix, clean_paper

    rng = np.random.default_rng(5)
    for _ in range(100):
        n = int(rng.integers(1, 9))
        base, axes, tool = _rigid(rng), _random_axes(rng, n), _rigid(rng)
        whole, F = dh_from_axes(base, axes, tool, rounding=clean_paper)
        cut = sorted(rng.choice(np.arange(n + 1), size=2))
        p0 = DHPrefix.start(base, clean_paper)
        p1 = p0.extend(axes[:cut[0]])
        p2 = p1.extend(axes[cut[0]:cut[1]])
        before = (p1.n, p1.params, [f.tobytes() for f in p1.frames])
        chain, frames = p2.extend(axes[cut[1]:]).close(tool)
        assert chain == whole and frames.tobytes() == F.tobytes()
        # extending a prefix leaves it as it was (its frame arrays too, by their bytes)
        assert (p1.n, p1.params, [f.tobytes() for f in p1.frames]) == before and p0.n == 0
    with pytest.raises(ValueError, match="at least one joint"):
        DHPrefix.start(np.eye(4)).close(np.eye(4))
    with pytest.raises(ValueError, match="axis 2: expected a unit direction"):
        DHPrefix.start(np.eye(4)).extend([(np.zeros(3), np.array([0, 0, 1.0])),
                                          (np.zeros(3), np.array([0, 0, 2.0]))])
