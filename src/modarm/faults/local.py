"""Local fault tolerance of a posture (paper Sec. 5).

A posture ``theta`` of an n-DOF manipulator is *locally k-fault tolerant* for an m-dimensional
task when the Jacobian of every k-reduced order derivative (k-ROD) still has rank m. The
Jacobian of a k-ROD is the fault-free Jacobian with the columns of the k frozen joints
deleted, shape ``(m, n - k)``; so ``n >= m + k`` is needed. When a k-ROD Jacobian loses
rank the posture is an *internal singularity*.

As a margin we report the smallest singular value over all k-RODs
(:func:`modarm.kinematics.manipulability.sigma_min`): positive exactly when the posture is
locally fault tolerant, and the distance (in the spectral norm) to the nearest internal
singularity of the Jacobian. A prismatic joint's column is a velocity per length unit, so with
prismatic joints the margin mixes units unless the Jacobian is scaled first
(:func:`modarm.kinematics.task_jacobian` with a characteristic length).

Everything here works on Jacobians ``J`` of shape ``(..., m, n)``, batched over postures.
"""

from __future__ import annotations

from dataclasses import dataclass
from itertools import combinations

import numpy as np

from modarm.errors import RequestError
from modarm.kinematics.manipulability import sigma_min


@dataclass(frozen=True)
class LocalFaultTolerance:
    """Result of :func:`local_fault_tolerance`.

    Attributes
    ----------
    ok : ndarray of bool, shape (...)
        Locally k-fault tolerant (every k-ROD Jacobian has sigma_min > tol).
    margin : ndarray, shape (...)
        Smallest singular value over all k-ROD Jacobians.
    worst : ndarray of int, shape (..., k)
        The frozen joints (column indices) of the k-ROD attaining ``margin``.
    sigma : ndarray, shape (..., C)
        sigma_min of every k-ROD, in the order of ``frozen``.
    frozen : ndarray of int, shape (C, k)
        The frozen joint sets, ``C = binomial(n, k)``, in lexicographic order.
    """

    ok: np.ndarray
    margin: np.ndarray
    worst: np.ndarray
    sigma: np.ndarray
    frozen: np.ndarray


def frozen_sets(n: int, k: int) -> np.ndarray:
    """All sets of k frozen joints out of n, lexicographic: shape (binomial(n, k), k)."""
    if not 0 <= k < n:
        raise RequestError(f"fault tolerance order k={k} needs 0 <= k < n={n}")
    return np.array(list(combinations(range(n), k)), dtype=int).reshape(-1, k)


def rod_jacobians(J, k: int = 1) -> tuple[np.ndarray, np.ndarray]:
    """The Jacobians of all k-RODs: columns of the frozen joints deleted.

    Parameters
    ----------
    J : array_like, shape (..., m, n)
        Fault-free task Jacobians.
    k : int
        Number of frozen joints.

    Returns
    -------
    J_rod : ndarray, shape (..., C, m, n - k)
        One Jacobian per frozen set, ``C = binomial(n, k)``.
    frozen : ndarray of int, shape (C, k)
        The frozen joints of each.
    """
    J = np.asarray(J, dtype=float)
    n = J.shape[-1]
    frozen = frozen_sets(n, k)
    keep = np.array([[c for c in range(n) if c not in f] for f in frozen], dtype=int)
    J_rod = np.moveaxis(J[..., keep], -2, -3)  # (..., m, C, n-k) -> (..., C, m, n-k)
    return J_rod, frozen


def local_fault_tolerance(J, k: int = 1, tol: float = 1e-9) -> LocalFaultTolerance:
    """Local k-fault tolerance of postures from their Jacobians (paper Sec. 5).

    Parameters
    ----------
    J : array_like, shape (..., m, n)
        Fault-free task Jacobians (rows: task coordinates; columns: joints).
    k : int
        Order of fault tolerance (number of frozen joints).
    tol : float
        A k-ROD counts as singular when its smallest singular value is ``<= tol``.

    Returns
    -------
    LocalFaultTolerance
        ``ok`` and ``margin`` of shape (...), the worst frozen set, all sigma_min.

    Raises
    ------
    RequestError
        If ``n < m + k`` (no k-ROD can have rank m) or k is out of range.
    """
    J = np.asarray(J, dtype=float)
    m, n = J.shape[-2:]
    if n - k < m:
        raise RequestError(
            f"local {k}-fault tolerance needs n >= m + k; the Jacobian is {m} x {n}")
    J_rod, frozen = rod_jacobians(J, k)
    sigma = sigma_min(J_rod)  # (..., C)
    idx = np.argmin(sigma, axis=-1)
    margin = np.take_along_axis(sigma, idx[..., None], -1)[..., 0]
    return LocalFaultTolerance(ok=margin > tol, margin=margin, worst=frozen[idx],
                               sigma=sigma, frozen=frozen)


def posture_fault_tolerance(chain, q, k: int = 1, space: str | None = None,
                            tol: float = 1e-9) -> LocalFaultTolerance:
    """Local k-fault tolerance of postures of a chain (its task Jacobian, batched).

    Parameters
    ----------
    chain : DHChain
    q : array_like, shape (..., dof)
    k : int
    space : str, optional
        Task space (default: ``"planar-position"`` for a planar chain, ``"position"`` for a
        spatial chain with fewer than 6 DOF, ``"pose"`` otherwise).
    tol : float

    Returns
    -------
    LocalFaultTolerance
    """
    from modarm.faults.robots import robot_space_default
    from modarm.kinematics import task_jacobian

    space = robot_space_default(chain) if space is None else space
    return local_fault_tolerance(task_jacobian(chain, q, space), k=k, tol=tol)
