"""CoBRA pose tolerances: projections, frames, the box excess (issue 13, step 3's reference)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from modarm.task.tolerance import (
    PROJECTION_NAMES,
    PoseTolerance,
    ToleranceBound,
    bound_values,
    frame_delta,
    projections,
    tolerance_excess,
    within,
)


def _pose(R=None, p=(0, 0, 0)):
    T = np.eye(4)
    if R is not None:
        T[:3, :3] = R
    T[:3, 3] = p
    return T


def _rz(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


def _rotvec_oracle(R):
    """Rotation vector from the skew part and the trace (not scipy's from_matrix/as_rotvec):
    ``R - R^T = 2 sin(a) [n]x``, ``trace R = 1 + 2 cos(a)``."""
    v = np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])
    s = np.linalg.norm(v) / 2
    angle = math.atan2(s, (np.trace(R) - 1) / 2)
    return np.zeros(3) if s == 0 else v / np.linalg.norm(v) * angle


def test_projections_of_known_deviations():
    t = np.array([3.0, -4.0, 12.0])
    R = _rz(0.3)
    v = dict(zip(PROJECTION_NAMES, projections(R, t)))
    assert (v["x"], v["y"], v["z"]) == (3.0, -4.0, 12.0)
    assert v["r_cyl"] == pytest.approx(5.0) and v["r_sph"] == pytest.approx(13.0)
    assert v["phi_cyl"] == pytest.approx(-math.acos(3 / 5))       # t_y < 0: negative
    assert v["theta"] == pytest.approx(math.acos(12 / 13))
    assert v["phi_sph"] == pytest.approx(math.atan2(-4, 3))
    assert (v["N_x"], v["N_y"]) == (pytest.approx(0.0), pytest.approx(0.0))
    assert v["N_z"] == pytest.approx(0.3) and v["Theta_R"] == pytest.approx(0.3)
    # at the origin and on the axes, as timor defines them
    v0 = dict(zip(PROJECTION_NAMES, projections(np.eye(3), np.zeros(3))))
    assert v0["phi_cyl"] == v0["theta"] == v0["phi_sph"] == 0.0
    vneg = dict(zip(PROJECTION_NAMES, projections(np.eye(3), np.array([-1.0, -0.0, 0.0]))))
    assert vneg["phi_cyl"] == pytest.approx(math.pi) and vneg["phi_sph"] == pytest.approx(math.pi)


def test_rotation_projections_equal_an_independent_rotation_vector():
    rng = np.random.default_rng(5)
    R = Rotation.random(200, random_state=7).as_matrix()
    R = R[np.abs(np.trace(R, axis1=1, axis2=2) + 1) > 1e-3]     # the skew part needs a != pi
    t = rng.normal(size=(len(R), 3))
    P = projections(R, t)
    for k in range(len(R)):
        rv = _rotvec_oracle(R[k])
        np.testing.assert_allclose(P[k, 8:11], rv, atol=1e-9)
        assert P[k, 11] == pytest.approx(np.linalg.norm(rv), abs=1e-9)
        assert 0 <= P[k, 11] <= math.pi


def test_frames_nominal_world_and_named():
    """delta = D^-1 T; 'world' turns it to world axes; a named frame F to F's."""
    D = _pose(_rz(math.pi / 2), (1, 2, 3))        # nominal turned 90 deg about z
    T = _pose(_rz(math.pi / 2), (1.5, 2, 3))      # real pose 0.5 further along world x
    _, t = frame_delta(T, D)
    np.testing.assert_allclose(t, [0, -0.5, 0], atol=1e-15)   # nominal axes: -y
    _, t = frame_delta(T, D, "world")
    np.testing.assert_allclose(t, [0.5, 0, 0], atol=1e-15)
    F = _rz(-math.pi / 2)                                       # a frame turned -90 deg
    _, t = frame_delta(T, D, F)
    np.testing.assert_allclose(t, [0, 0.5, 0], atol=1e-15)
    # rotations: a real pose turned further by 0.2 about the world x axis
    T2 = _pose(Rotation.from_rotvec([0.2, 0, 0]).as_matrix() @ D[:3, :3], (1, 2, 3))
    tol = PoseTolerance((ToleranceBound("N_x", 0.19, 0.21, "world"),))
    assert within(T2, D, tol)
    tol_nominal = PoseTolerance((ToleranceBound("N_y", -0.21, -0.19),))   # world x = -y nominal
    assert within(T2, D, tol_nominal)
    frames = {"f": _pose(F)}
    assert bound_values(T2, D, PoseTolerance((ToleranceBound("N_y", 0, 1, "f"),)),
                        frames)[0] == pytest.approx(0.2)


def test_excess_is_zero_exactly_inside_and_grows_outside():
    tol = PoseTolerance((ToleranceBound("x", -0.01, 0.02), ToleranceBound("z", 0.0, 0.005),
                         ToleranceBound("Theta_R", 0.0, 0.1)))
    D = _pose(_rz(0.4), (0.3, -0.2, 1.0))
    rng = np.random.default_rng(3)
    for _ in range(300):
        dx, dz = rng.uniform(-0.03, 0.03), rng.uniform(-0.01, 0.01)
        a = rng.uniform(0, 0.2)
        T = D @ _pose(Rotation.from_rotvec(a * np.array([0.6, 0, 0.8])).as_matrix(),
                      (dx, 0.01, dz))
        inside = -0.01 <= dx <= 0.02 and 0 <= dz <= 0.005 and a <= 0.1
        ex = tolerance_excess(T, D, tol, char_length=2.0)
        assert bool(within(T, D, tol)) == inside
        assert (ex == 0.0) == inside
        want = (max(0, -0.01 - dx, dx - 0.02) + max(0, -dz, dz - 0.005)
                + 2.0 * max(0, a - 0.1))
        assert ex == pytest.approx(want, abs=1e-12)


def test_the_default_tolerance_is_designs_reach_penalty():
    """DESIGN.md's P_reach is the excess over r_sph [0, tol_pos], Theta_R [0, tol_rot]."""
    from modarm.design.penalty import reach_penalty

    rng = np.random.default_rng(11)
    D = np.stack([_pose(R, p) for R, p in zip(Rotation.random(100, random_state=1).as_matrix(),
                                               rng.normal(size=(100, 3)))])
    d = np.stack([_pose(R, p) for R, p in zip(
        Rotation.from_rotvec(rng.normal(scale=0.02, size=(100, 3))).as_matrix(),
        rng.normal(scale=0.003, size=(100, 3)))])
    T = D @ d
    tol = PoseTolerance.spherical(1e-3, math.radians(0.5))
    np.testing.assert_allclose(tolerance_excess(T, D, tol, 1.7),
                               reach_penalty(T, D, 1e-3, math.radians(0.5), 1.7), atol=1e-12)


def test_any_pose_and_bound_problems():
    assert tolerance_excess(_pose(p=(9, 9, 9)), np.eye(4), PoseTolerance(())) == 0.0
    assert ToleranceBound("Theta_R", 0.0, 0.1).problem() is None
    assert "lo <= hi" in ToleranceBound("x", 1.0, 0.0).problem()
    assert "within" in ToleranceBound("theta", -0.1, 0.0).problem()
    assert "projection" in ToleranceBound("w", 0.0, 1.0).problem()
