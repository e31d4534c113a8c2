"""Rotations and homogeneous transforms (radians; batch-first where it matters)."""

from __future__ import annotations

import numpy as np


def rot_x(a):
    """Rotation matrices about x, ``a`` of shape (...,) -> (..., 3, 3)."""
    a = np.asarray(a, dtype=float)
    c, s = np.cos(a), np.sin(a)
    o, z = np.ones_like(a), np.zeros_like(a)
    return np.stack([o, z, z, z, c, -s, z, s, c], axis=-1).reshape(a.shape + (3, 3))


def rot_y(a):
    """Rotation matrices about y, ``a`` of shape (...,) -> (..., 3, 3)."""
    a = np.asarray(a, dtype=float)
    c, s = np.cos(a), np.sin(a)
    o, z = np.ones_like(a), np.zeros_like(a)
    return np.stack([c, z, s, z, o, z, -s, z, c], axis=-1).reshape(a.shape + (3, 3))


def rot_z(a):
    """Rotation matrices about z, ``a`` of shape (...,) -> (..., 3, 3)."""
    a = np.asarray(a, dtype=float)
    c, s = np.cos(a), np.sin(a)
    o, z = np.ones_like(a), np.zeros_like(a)
    return np.stack([c, -s, z, s, c, z, z, z, o], axis=-1).reshape(a.shape + (3, 3))


def rot_xyz(angles):
    """Fixed-axis X, then Y, then Z rotation: ``R = Rz(z) Ry(y) Rx(x)``.

    Parameters
    ----------
    angles : array_like, shape (..., 3)
        ``(Xrot, Yrot, Zrot)`` in radians (the task file's convention, DESIGN.md).

    Returns
    -------
    R : ndarray, shape (..., 3, 3)
    """
    angles = np.asarray(angles, dtype=float)
    return rot_z(angles[..., 2]) @ rot_y(angles[..., 1]) @ rot_x(angles[..., 0])


def pose_matrix(position, angles):
    """4x4 transform from a position (..., 3) and fixed-axis XYZ angles (..., 3) in radians."""
    position = np.asarray(position, dtype=float)
    R = rot_xyz(angles)
    shape = np.broadcast_shapes(position.shape[:-1], R.shape[:-2])
    T = np.zeros(shape + (4, 4))
    T[..., :3, :3] = R
    T[..., :3, 3] = position
    T[..., 3, 3] = 1.0
    return T


def trans_z(L):
    """Translation by L along z, 4x4."""
    T = np.eye(4)
    T[2, 3] = L
    return T


def hom_rot_z(a):
    """Rotation about z by ``a`` radians, 4x4."""
    T = np.eye(4)
    T[:3, :3] = rot_z(a)
    return T


def rotation_error(R_target, R):
    """Angle in radians of ``R_target R^T`` (..., 3, 3) -> (...,): the orientation error."""
    Rd = np.asarray(R_target) @ np.swapaxes(np.asarray(R), -1, -2)
    c = (np.trace(Rd, axis1=-2, axis2=-1) - 1.0) / 2.0
    v = np.stack([Rd[..., 2, 1] - Rd[..., 1, 2], Rd[..., 0, 2] - Rd[..., 2, 0],
                  Rd[..., 1, 0] - Rd[..., 0, 1]], axis=-1)
    # atan2 keeps full precision near 0 and near pi, where arccos does not.
    return np.arctan2(0.5 * np.linalg.norm(v, axis=-1), c)


def inv_transform(T):
    """Inverse of rigid transforms (..., 4, 4)."""
    T = np.asarray(T, dtype=float)
    R = T[..., :3, :3]
    p = T[..., :3, 3]
    out = np.zeros_like(T)
    Rt = np.swapaxes(R, -1, -2)
    out[..., :3, :3] = Rt
    out[..., :3, 3] = -np.einsum("...ij,...j->...i", Rt, p)
    out[..., 3, 3] = 1.0
    return out
