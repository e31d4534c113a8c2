"""D-H extraction of general serial chains (revolute and prismatic, any axes).

The oracle is a direct composition of the physical transforms, as a module database gives
them: ``child = parent . poseParent . Rz(q) (or Tz(q)) . poseChild``.
"""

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
