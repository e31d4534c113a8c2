"""Rotations from the task file's Xrot/Yrot/Zrot (DESIGN.md: R = Rz(Zrot) Ry(Yrot) Rx(Xrot))."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from modarm.geometry.rotations import inv_transform, pose_matrix, rot_xyz, rotation_error

FIG4 = Path(__file__).resolve().parents[1] / "data" / "paper-fig4.task"


def rodrigues(axis, angle):
    """Rotation by ``angle`` about the unit ``axis``: an independent construction."""
    k = np.asarray(axis, float) / np.linalg.norm(axis)
    K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + np.sin(angle) * K + (1 - np.cos(angle)) * K @ K


EX, EY, EZ = np.eye(3)


def test_rot_xyz_is_rz_ry_rx_fixed_axes():
    rng = np.random.default_rng(0)
    for x, y, z in rng.uniform(-np.pi, np.pi, (20, 3)):
        expected = rodrigues(EZ, z) @ rodrigues(EY, y) @ rodrigues(EX, x)
        np.testing.assert_allclose(rot_xyz([x, y, z]), expected, atol=1e-14)
        # Fixed axes: rotate a vector about world x, then world y, then world z.
        v = rng.normal(size=3)
        stepwise = rodrigues(EZ, z) @ (rodrigues(EY, y) @ (rodrigues(EX, x) @ v))
        np.testing.assert_allclose(rot_xyz([x, y, z]) @ v, stepwise, atol=1e-13)
    # The order matters: Rx Ry Rz is a different rotation for generic angles.
    a = (0.3, 0.5, 0.7)
    assert not np.allclose(rot_xyz(a), rodrigues(EX, a[0]) @ rodrigues(EY, a[1])
                           @ rodrigues(EZ, a[2]))


def test_rot_xyz_is_a_batched_proper_rotation():
    rng = np.random.default_rng(1)
    angles = rng.uniform(-4, 4, (4, 5, 3))
    R = rot_xyz(angles)
    assert R.shape == (4, 5, 3, 3)
    np.testing.assert_allclose(R @ np.swapaxes(R, -1, -2), np.broadcast_to(np.eye(3), R.shape),
                               atol=1e-14)
    np.testing.assert_allclose(np.linalg.det(R), 1.0, atol=1e-14)
    for idx in np.ndindex(4, 5):
        np.testing.assert_array_equal(R[idx], rot_xyz(angles[idx]))


def test_fig4_task_point_orientations():
    """Paper Fig. 4: the approach (tool z) of each task point, from its Xrot/Yrot/Zrot."""
    from modarm.task import load_task

    task = load_task(FIG4)
    approach = {(0.0, 0.0, 90.0): EZ, (0.0, 90.0, 0.0): EX, (0.0, -90.0, 0.0): -EX,
                (0.0, 0.0, -90.0): EZ}
    tool_x = {(0.0, 0.0, 90.0): EY, (0.0, 90.0, 0.0): -EZ, (0.0, -90.0, 0.0): EZ,
              (0.0, 0.0, -90.0): -EY}
    assert len(task.points) == 8
    for p in task.points:
        T = p.world_T_point
        np.testing.assert_allclose(T[:3, 2], approach[p.rotation_deg], atol=1e-15)
        np.testing.assert_allclose(T[:3, 0], tool_x[p.rotation_deg], atol=1e-15)
        np.testing.assert_array_equal(T[:3, 3], p.position)
    # Yrot = 90 maps the tool z axis to world +x (point 2 of Fig. 4).
    np.testing.assert_allclose(rot_xyz(np.radians([0, 90, 0])) @ EZ, EX, atol=1e-16)


def test_pose_matrix_broadcasts_position_and_angles():
    rng = np.random.default_rng(2)
    pos = rng.normal(size=(6, 3))
    ang = rng.normal(size=3)
    T = pose_matrix(pos, ang)
    assert T.shape == (6, 4, 4)
    np.testing.assert_array_equal(T[:, :3, 3], pos)
    np.testing.assert_array_equal(T[:, :3, :3], np.broadcast_to(rot_xyz(ang), (6, 3, 3)))
    np.testing.assert_array_equal(T[:, 3], np.broadcast_to([0, 0, 0, 1], (6, 4)))


@pytest.mark.parametrize("angle", [1e-12, 1e-9, 1e-6, 1e-3, 0.5, 2.0, np.pi - 1e-6])
def test_rotation_error_is_the_rotation_angle(angle):
    rng = np.random.default_rng(3)
    for _ in range(5):
        axis = rng.normal(size=3)
        R0 = rot_xyz(rng.uniform(-3, 3, 3))
        err = rotation_error(rodrigues(axis, angle) @ R0, R0)
        # atan2 keeps relative precision at small angles (arccos of the trace would give
        # 0 or ~1e-8 for angles below ~1e-8).
        assert err == pytest.approx(angle, rel=1e-6, abs=1e-15)
        assert rotation_error(R0, rodrigues(axis, angle) @ R0) == pytest.approx(err, rel=1e-9)


def test_rotation_error_batched_and_zero_for_equal():
    rng = np.random.default_rng(4)
    R = rot_xyz(rng.uniform(-3, 3, (7, 3)))
    np.testing.assert_allclose(rotation_error(R, R), 0.0, atol=1e-15)
    S = rot_xyz(rng.uniform(-3, 3, (7, 3)))
    e = rotation_error(R, S)
    assert e.shape == (7,)
    for i in range(7):
        assert e[i] == pytest.approx(rotation_error(R[i], S[i]), abs=1e-15)
    assert np.all((e >= 0) & (e <= np.pi))


def test_inv_transform():
    rng = np.random.default_rng(5)
    T = pose_matrix(rng.normal(size=(3, 4, 3)), rng.uniform(-3, 3, (3, 4, 3)))
    Ti = inv_transform(T)
    assert Ti.shape == T.shape
    np.testing.assert_allclose(T @ Ti, np.broadcast_to(np.eye(4), T.shape), atol=1e-14)
    np.testing.assert_allclose(Ti @ T, np.broadcast_to(np.eye(4), T.shape), atol=1e-14)
    np.testing.assert_allclose(Ti, np.linalg.inv(T), atol=1e-13)
