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
    """The chain's arrays in the kernels' former positional form:
    ``params (n, 4), locked (n,), locked_q (n,), base, tool``.

    Kept for scripts written against it; the kernels now take one
    :class:`~modarm.kinematics.model.KernelModel` (:meth:`DHChain.kernel_model`), which also
    carries ``prismatic`` and the limits. These five arrays alone do not say which joints
    are prismatic: use ``chain.prismatic`` beside them.
    """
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
        Free joint values (radians; length units for prismatic joints).

    Returns
    -------
    T : ndarray, shape (..., 4, 4)
    """
    qf, batch = as_flat_q(chain, q)
    return K.fk_flat(chain.kernel_model(), qf).reshape(batch + (4, 4))


def fk_frames(chain: DHChain, q) -> np.ndarray:
    """World poses of the D-H frames 0..n (frame 0 is ``world_T_base``; no tool transform).

    Parameters
    ----------
    chain : DHChain
    q : array_like, shape (..., dof)

    Returns
    -------
    F : ndarray, shape (..., n + 1, 4, 4)
        Joint i (0-based) turns about, or slides along, the z axis of ``F[..., i, :, :]``.
    """
    qf, batch = as_flat_q(chain, q)
    out = K.fk_frames_flat(chain.kernel_model(), qf)
    return out.reshape(batch + (chain.n + 1, 4, 4))
