"""k-reduced order derivatives (paper Sec. 3): freeze k joints, keep the rest.

A k-ROD of an n-joint chain is the same chain with k joints locked at given angles
(:meth:`DHChain.lock`); its Jacobian is the full one with those columns deleted (Sec. 5:
"obtained by deleting the columns of the fault-free Jacobian corresponding to the frozen
DOFs"). General-purpose fault tolerance quantifies over every k-subset of joints and every
frozen angle; :func:`frozen_angle_grid` samples the angles (dense, in an order where
consecutive samples are neighbours so that IK can continue from the previous solution).
"""

from __future__ import annotations

from itertools import combinations, product

import numpy as np

from modarm.errors import RequestError
from modarm.kinematics.dh import DHChain


def check_order(chain: DHChain, order: int) -> int:
    """Validate a fault tolerance order k for ``chain``: ``0 <= k < dof``; returns int k."""
    try:
        k = int(order)
    except (TypeError, ValueError):
        raise RequestError(f"fault tolerance order: expected an integer, got {order!r}") from None
    if k != order or not 0 <= k < chain.dof:
        raise RequestError(f"fault tolerance order k={order} is impossible for a chain with "
                           f"{chain.dof} free joints (need 0 <= k < {chain.dof})")
    return k


def lock_joints(chain: DHChain, joints, angles) -> DHChain:
    """The k-ROD with ``joints`` (0-based, among all n) frozen at ``angles`` (radians).

    Parameters
    ----------
    chain : DHChain
    joints : array_like of int, shape (k,)
    angles : array_like, shape (k,)

    Returns
    -------
    DHChain
        ``dof = chain.dof - k``.
    """
    joints = np.atleast_1d(np.asarray(joints, dtype=int))
    if joints.size and (joints.min() < 0 or joints.max() >= chain.n):
        raise RequestError(f"joints {joints.tolist()} out of range for {chain.n} joints")
    if np.unique(joints).size != joints.size:
        raise RequestError(f"joints {joints.tolist()} repeat a joint")
    return chain.lock(joints, angles)


def rod_jacobian(J: np.ndarray, chain: DHChain, joints) -> np.ndarray:
    """Delete the columns of frozen ``joints`` from a Jacobian of ``chain``'s free joints.

    Parameters
    ----------
    J : ndarray, shape (..., m, chain.dof)
    chain : DHChain
        The chain J belongs to (its free joints index J's columns).
    joints : array_like of int
        Joints (0-based, among all n; each must be free in ``chain``) to freeze.

    Returns
    -------
    ndarray, shape (..., m, chain.dof - k)
    """
    free = list(chain.free)
    drop = [free.index(int(j)) for j in np.atleast_1d(joints)]
    keep = [c for c in range(len(free)) if c not in drop]
    return np.asarray(J)[..., keep]


def fault_sets(chain: DHChain, order: int) -> list[tuple[int, ...]]:
    """Every k-subset of the chain's free joints (0-based joint indices)."""
    return list(combinations(chain.free.tolist(), order))


def default_n_angles(order: int) -> int:
    """Frozen angle samples per joint: 72 (5 deg) for k = 1, 24 for k = 2, 12 beyond."""
    return {0: 1, 1: 72, 2: 24}.get(order, 12)


def joint_angle_range(chain: DHChain, joint: int, joint_limits: bool) -> tuple[float, float, bool]:
    """``(lo, hi, periodic)`` of the values a joint may freeze at: for a revolute joint the
    whole circle without limits (or when its range spans 2 pi), else ``[q_min, q_max]``; for a
    prismatic joint always its stroke ``[q_min, q_max]`` (which must be finite: a frozen
    prismatic joint is a failure too, sampled over its range)."""
    lo, hi = float(chain.q_min[joint]), float(chain.q_max[joint])
    if chain.prismatic[joint]:
        if not (np.isfinite(lo) and np.isfinite(hi)):
            raise RequestError(f"prismatic joint {joint + 1} has no finite limits: its frozen "
                               "values are sampled over its stroke (give q_min and q_max)")
        return lo, hi, False
    if not joint_limits or not (np.isfinite(lo) and np.isfinite(hi)) or hi - lo >= 2 * np.pi:
        return -np.pi, np.pi, True
    return lo, hi, False


def frozen_angle_grid(chain: DHChain, joints, n_angles: int, joint_limits: bool = False
                      ) -> np.ndarray:
    """Sample frozen angles for a joint set, in a snake order (neighbours consecutive).

    Parameters
    ----------
    chain : DHChain
    joints : sequence of int, length k
    n_angles : int
        Samples per joint: ``n_angles`` equally spaced on the circle ``[-pi, pi)`` without
        limits, or ``n_angles`` from ``q_min`` to ``q_max`` inclusive with limits (always for
        a prismatic joint).
    joint_limits : bool

    Returns
    -------
    ndarray, shape (n_angles ** k, k)
        Radians; consecutive rows differ in one joint by one step (boustrophedon order).
    """
    axes = []
    for j in joints:
        lo, hi, periodic = joint_angle_range(chain, j, joint_limits)
        if periodic:
            axes.append(-np.pi + 2 * np.pi * np.arange(n_angles) / n_angles)
        else:
            axes.append(np.linspace(lo, hi, n_angles))
    if not axes:
        return np.zeros((1, 0))
    rows = []
    for idx in product(range(n_angles), repeat=len(axes)):
        # boustrophedon: reverse each inner index when the sum of the outer ones is odd
        out = list(idx)
        flip = 0
        for d in range(len(out)):
            if flip % 2:
                out[d] = n_angles - 1 - out[d]
            flip += idx[d]
        rows.append([axes[d][out[d]] for d in range(len(out))])
    return np.asarray(rows, dtype=float)
