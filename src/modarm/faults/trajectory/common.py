"""What the trajectory modules share: the task space, task FK/Jacobian, joint distances.

Joint values of a trajectory are angles for revolute joints (compared modulo 2 pi, wrapped to
``[-pi, pi)``) and lengths for prismatic ones (compared as they are); ``periodic`` masks say
which is which (:func:`periodic_joints`).
"""

from __future__ import annotations

import numpy as np

from modarm.kinematics import _kernels as K
from modarm.kinematics.dh import DHChain

TWO_PI = 2.0 * np.pi


def task_space(chain: DHChain) -> str:
    """``"planar-position"`` for a planar revolute chain, ``"position"`` otherwise."""
    from modarm.faults.robots import is_planar
    return "planar-position" if is_planar(chain) and not chain.has_prismatic else "position"


def task_rows(space: str) -> np.ndarray:
    """Rows of the tool position a task space keeps: x, y (planar) or x, y, z."""
    return np.arange(2) if space == "planar-position" else np.arange(3)


_rows = task_rows  # the former name


def periodic_joints(chain: DHChain) -> np.ndarray:
    """Which free joints are periodic (revolute), shape (dof,) bool."""
    return ~np.asarray(chain.prismatic)[chain.free]


def task_fk_jac(chain: DHChain, q, space: str):
    """Task point and task Jacobian: (..., dof) -> ((..., m), (..., m, dof)).

    Calls the kinematics' numba kernel directly with the chain's cached model (this runs in
    inner loops of small batches, where :func:`modarm.kinematics.fk_jacobian`'s per-call
    checks would dominate).
    """
    q = np.asarray(q, dtype=float)
    T, J = K.fk_jac_flat(chain.kernel_model(),
                         np.ascontiguousarray(q.reshape(-1, q.shape[-1])))
    rows = task_rows(space)
    p = T[:, rows, 3].reshape(q.shape[:-1] + (len(rows),))
    J = J[:, rows, :].reshape(q.shape[:-1] + (len(rows), q.shape[-1]))
    return p, J


def wrap(x, periodic=None):
    """Angles to [-pi, pi); with a ``periodic`` mask over the last axis, only those entries
    (the others, prismatic joint values, are returned as they are)."""
    x = np.asarray(x)
    w = (x + np.pi) % TWO_PI - np.pi
    if periodic is None:
        return w
    return np.where(periodic, w, x)


def joint_distance(q1, q2, periodic=None):
    """Largest joint difference, angles wrapped: (..., n), (..., n) -> (...)."""
    return np.max(np.abs(wrap(np.asarray(q1) - np.asarray(q2), periodic)), axis=-1)
