"""Plain NumPy reference kinematics: readable, batched, and the oracle for the fast kernels.

Everything here follows :mod:`modarm.kinematics.dh`'s convention. ``q`` is over the free
joints, shape ``(..., chain.dof)``.
"""

from __future__ import annotations

import numpy as np

from modarm.kinematics.dh import DHChain, dh_matrix


def fk_frames_ref(chain: DHChain, q) -> np.ndarray:
    """World poses of frames 0..n: (..., dof) -> (..., n + 1, 4, 4).

    Frame 0 is ``world_T_base``; frame i is ``world_T_base A_1 ... A_i``.
    """
    qf = chain.full_q(q)
    pr = chain.prismatic
    theta = np.where(pr, 0.0, qf) + chain.theta_offset
    d = np.where(pr, qf, 0.0) + chain.d
    A = dh_matrix(theta, d, chain.a, chain.alpha)  # (..., n, 4, 4)
    batch = qf.shape[:-1]
    out = np.empty(batch + (chain.n + 1, 4, 4))
    T = np.broadcast_to(chain.world_T_base, batch + (4, 4))
    out[..., 0, :, :] = T
    for i in range(chain.n):
        T = T @ A[..., i, :, :]
        out[..., i + 1, :, :] = T
    return out


def fk_ref(chain: DHChain, q) -> np.ndarray:
    """World pose of the tool: (..., dof) -> (..., 4, 4)."""
    return fk_frames_ref(chain, q)[..., -1, :, :] @ chain.n_T_tool


def jacobian_ref(chain: DHChain, q) -> np.ndarray:
    """Geometric Jacobian at the tool point in world axes, rows ``[v; w]``: (..., 6, dof).

    Column j (free joint j, about or along the z axis of its frame, origin o):
    ``[z x (p_tool - o), z]`` for a revolute joint, ``[z, 0]`` for a prismatic one.
    """
    F = fk_frames_ref(chain, q)
    p_tool = (F[..., -1, :, :] @ chain.n_T_tool)[..., :3, 3]
    idx = chain.free  # joint i rotates about z of frame i (0-based: frame index i)
    Fj = np.take(F, idx, axis=-3)  # (..., dof, 4, 4)
    z = Fj[..., :3, 2]
    o = Fj[..., :3, 3]
    v = np.cross(z, p_tool[..., None, :] - o)
    pr = chain.prismatic[idx][:, None]
    J = np.concatenate([np.where(pr, z, v), np.where(pr, 0.0, z)], axis=-1)  # (..., dof, 6)
    return np.swapaxes(J, -1, -2)
