"""Geometric Jacobians, batch-first, on numba kernels, and their task-space row selections."""

from __future__ import annotations

import numpy as np

from modarm.errors import RequestError
from modarm.kinematics import _kernels as K
from modarm.kinematics.dh import DHChain
from modarm.kinematics.fk import as_flat_q
from modarm.kinematics.manipulability import scale_jacobian

#: Rows of the 6 x dof Jacobian ``[vx vy vz wx wy wz]`` that each task space keeps.
SPACE_ROWS: dict[str, tuple[int, ...]] = {
    "pose": (0, 1, 2, 3, 4, 5),
    "position": (0, 1, 2),
    "planar-position": (0, 1),
    "planar-pose": (0, 1, 5),
}


def space_rows(space: str) -> np.ndarray:
    """The Jacobian rows of a task space, int64 array (m,); RequestError for unknown names."""
    try:
        return np.array(SPACE_ROWS[space], dtype=np.int64)
    except (KeyError, TypeError):
        raise RequestError(f"unknown task space {space!r}; expected one of "
                           f"{', '.join(SPACE_ROWS)}") from None


def fk_jacobian(chain: DHChain, q, *, parallel: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """Tool pose and geometric Jacobian in one pass.

    Parameters
    ----------
    chain : DHChain
    q : array_like, shape (..., dof)
    parallel : bool
        Spread the postures over numba's threads (same results).

    Returns
    -------
    T : ndarray, shape (..., 4, 4)
        World pose of the tool.
    J : ndarray, shape (..., 6, dof)
        As :func:`jacobian`.
    """
    qf, batch = as_flat_q(chain, q)
    T = np.empty((qf.shape[0], 4, 4))
    J = np.empty((qf.shape[0], 6, chain.dof))
    kern = K.fk_jac_into_parallel if parallel else K.fk_jac_into
    kern(chain.kernel_model(), qf, T, J)
    return T.reshape(batch + (4, 4)), J.reshape(batch + (6, chain.dof))


def jacobian(chain: DHChain, q, *, parallel: bool = False) -> np.ndarray:
    """Geometric Jacobian at the tool point, world axes, rows ``[v; w]``, free joints only.

    Column j (free joint j, about or along ``z`` of its frame, origin ``o``):
    ``[z x (p_tool - o); z]`` for a revolute joint, ``[z; 0]`` for a prismatic one.

    Parameters
    ----------
    chain : DHChain
    q : array_like, shape (..., dof)
    parallel : bool
        Spread the postures over numba's threads (same results).

    Returns
    -------
    J : ndarray, shape (..., 6, dof)
    """
    return fk_jacobian(chain, q, parallel=parallel)[1]


def task_jacobian(chain: DHChain, q, space: str = "pose", char_length: float = 1.0) -> np.ndarray:
    """The rows of the geometric Jacobian a task space uses, scaled by the characteristic length.

    Position rows are divided by ``char_length`` and prismatic columns multiplied by it
    (:func:`modarm.kinematics.manipulability.scale_jacobian`; with ``char_length = 1`` the
    rows are the plain Jacobian's).

    Parameters
    ----------
    chain : DHChain
    q : array_like, shape (..., dof)
    space : {"pose", "position", "planar-position", "planar-pose"}
        Rows ``[vx vy vz wx wy wz]`` (m = 6), ``[vx vy vz]``, ``[vx vy]``, ``[vx vy wz]``.
    char_length : float
        Characteristic length (DESIGN.md, measure of isotropy).

    Returns
    -------
    J : ndarray, shape (..., m, dof)
    """
    rows = space_rows(space)
    if not (np.isfinite(char_length) and char_length > 0):
        raise RequestError(f"char_length must be a positive number, got {char_length!r}")
    J = jacobian(chain, q)[..., rows, :]
    return scale_jacobian(J, char_length, chain.prismatic[chain.free], rows < 3)
