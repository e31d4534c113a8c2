"""Forward kinematics, batch-first, on numba kernels.

``q`` is over the free joints of the chain, shape ``(..., chain.dof)``; locked joints keep
``chain.locked_q``. Convention: :mod:`modarm.kinematics.dh`. The NumPy oracle is
:mod:`modarm.kinematics.reference`.
"""

from __future__ import annotations

import numpy as np

from modarm.errors import RequestError
from modarm.kinematics import _kernels as K
from modarm.kinematics.dh import DHChain


def chain_arrays(chain: DHChain):
    """The chain as kernel arrays: ``params (n, 4), locked (n,), locked_q (n,), base, tool``."""
    if chain.has_prismatic:
        raise RequestError("prismatic joints: the numba kernels do not support them yet "
                           "(use modarm.kinematics.reference)")
    return (chain.params(), np.ascontiguousarray(chain.locked, dtype=np.bool_),
            np.ascontiguousarray(chain.locked_q, dtype=float),
            np.ascontiguousarray(chain.world_T_base, dtype=float),
            np.ascontiguousarray(chain.n_T_tool, dtype=float))


def as_flat_q(chain: DHChain, q) -> tuple[np.ndarray, tuple[int, ...]]:
    """Validate ``q`` (..., dof) and flatten it: returns ``(q_flat (N, dof), batch shape)``."""
    q = np.asarray(q, dtype=float)
    if q.ndim == 0 or q.shape[-1] != chain.dof:
        raise RequestError(f"q must have shape (..., {chain.dof}) for this chain "
                           f"({chain.dof} free joints), got shape {q.shape}")
    batch = q.shape[:-1]
    N = int(np.prod(batch, dtype=np.int64))
    return np.ascontiguousarray(q.reshape(N, chain.dof)), batch


def fk(chain: DHChain, q) -> np.ndarray:
    """World pose of the tool, ``world_T_base A_1 ... A_n n_T_tool``.

    Parameters
    ----------
    chain : DHChain
    q : array_like, shape (..., dof)
        Free joint angles, radians.

    Returns
    -------
    T : ndarray, shape (..., 4, 4)
    """
    qf, batch = as_flat_q(chain, q)
    params, locked, locked_q, base, tool = chain_arrays(chain)
    return K.fk_flat(params, locked, locked_q, base, tool, qf).reshape(batch + (4, 4))


def fk_frames(chain: DHChain, q) -> np.ndarray:
    """World poses of the D-H frames 0..n (frame 0 is ``world_T_base``; no tool transform).

    Parameters
    ----------
    chain : DHChain
    q : array_like, shape (..., dof)

    Returns
    -------
    F : ndarray, shape (..., n + 1, 4, 4)
        Joint i (0-based) rotates about the z axis of ``F[..., i, :, :]``.
    """
    qf, batch = as_flat_q(chain, q)
    params, locked, locked_q, base, _ = chain_arrays(chain)
    out = K.fk_frames_flat(params, locked, locked_q, base, qf)
    return out.reshape(batch + (chain.n + 1, 4, 4))
