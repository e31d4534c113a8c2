"""The kernel model: one value holding a chain's arrays for every numba kernel.

Like pinocchio's ``Model``, a :class:`KernelModel` is built once per chain (:func:`build`, or
:meth:`modarm.kinematics.dh.DHChain.kernel_model`, which caches it on the chain) and passed
as one argument to every numba kernel of modarm: forward kinematics, frames, Jacobians and IK
(:mod:`modarm.kinematics._kernels`), the manipulability measures
(:mod:`modarm.kinematics.manipulability`), and, in the layers above, the design penalty and
fault tolerance kernels, the FTWS solver and the trajectory's ROD tracking. Scratch space (the
``Data`` half) is allocated by each kernel once per call and reused inside it (e.g.
:class:`modarm.kinematics._kernels.IKWork` for every IK start of a call).

Fields (n joints, ``dof`` free ones; every array C-contiguous, writable, float64 unless said)

=============  ============  ==========================================================
``params``     (n, 4)        ``[d, a, alpha, theta_offset]`` per joint (``DHChain.params()``)
``ca``, ``sa`` (n,)          cos and sin of the twists ``alpha``
``prismatic``  (n,) bool     prismatic joints (q adds to d); the others revolute (q adds to theta)
``locked``     (n,) bool     joints frozen at ``locked_q`` (not degrees of freedom)
``locked_q``   (n,)          frozen values (ignored where not locked)
``base``       (4, 4)        ``world_T_base``
``tool``       (4, 4)        ``n_T_tool``
``free``       (dof,) int64  indices of the free joints, in chain order
``lo``, ``hi`` (dof,)        limits of the free joints (``-inf``/``inf``: none)
=============  ============  ==========================================================

Convention (:mod:`modarm.kinematics.dh`): ``A_i = Rz(theta_i) Tz(d_i) Tx(a_i) Rx(alpha_i)``
with ``theta_i = q_i + theta_offset_i`` for a revolute joint, ``theta_i = theta_offset_i`` and
``d_i + q_i`` for a prismatic one; joint ``i`` (0-based) turns about, or slides along, the z
axis of frame ``i``. Postures ``q`` given to the kernels are over the free joints, shape
``(dof,)`` for one or ``(N, dof)`` for a flat batch.

Why these rules: numba compiles one machine-code version per distinct argument *type*. A
read-only array, a non-contiguous one or an int where a float is expected is another type
and costs another compilation (issue 16); :func:`build` therefore copies every array into a
fresh writable C-contiguous float64/bool/int64 array, so that every model, whether built here
or inside a kernel (:func:`modarm.kinematics._kernels.with_locks`, the k-RODs of the fault
tolerance kernels), has the same numba type. Kernels treat a model as read-only.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from modarm._jit import njit


class KernelModel(NamedTuple):
    """A D-H chain as the kernels see it (see the module docstring for the fields)."""

    params: np.ndarray
    ca: np.ndarray
    sa: np.ndarray
    prismatic: np.ndarray
    locked: np.ndarray
    locked_q: np.ndarray
    base: np.ndarray
    tool: np.ndarray
    free: np.ndarray
    lo: np.ndarray
    hi: np.ndarray

    @property
    def n(self) -> int:
        """Number of joints, locked ones included."""
        return self.params.shape[0]

    @property
    def dof(self) -> int:
        """Number of free joints."""
        return self.free.shape[0]


@njit(cache=True)
def twist_trig(params):
    """cos and sin of the twists (column 2 of ``params``): (n, 4) -> (n,), (n,).

    Computed in numba (``math.cos``/``math.sin``), the very functions the kernels used before
    the model existed, so results stay bit-identical.
    """
    n = params.shape[0]
    ca = np.empty(n)
    sa = np.empty(n)
    for i in range(n):
        ca[i] = math.cos(params[i, 2])
        sa[i] = math.sin(params[i, 2])
    return ca, sa


def build(chain, limits: bool = True) -> KernelModel:
    """The kernel model of a :class:`~modarm.kinematics.dh.DHChain`.

    Parameters
    ----------
    chain : DHChain
    limits : bool
        Keep the chain's limits in ``lo``/``hi`` (False: ``-inf``/``inf`` for every joint,
        i.e. IK without limits).

    Returns
    -------
    KernelModel
        Fresh arrays (the chain is not shared).
    """
    n = chain.n
    params = np.empty((n, 4))
    params[:, 0] = chain.d
    params[:, 1] = chain.a
    params[:, 2] = chain.alpha
    params[:, 3] = chain.theta_offset
    ca, sa = twist_trig(params)
    locked = np.array(chain.locked, dtype=np.bool_)
    free = np.flatnonzero(~locked)
    if limits:
        lo = np.array(chain.q_min[free], dtype=np.float64)
        hi = np.array(chain.q_max[free], dtype=np.float64)
    else:
        lo = np.full(free.size, -np.inf)
        hi = np.full(free.size, np.inf)
    return KernelModel(params, ca, sa, np.array(chain.prismatic, dtype=np.bool_), locked,
                      np.array(chain.locked_q, dtype=np.float64),
                      np.array(chain.world_T_base, dtype=np.float64),
                      np.array(chain.n_T_tool, dtype=np.float64),
                      free.astype(np.int64, copy=False), lo, hi)


def free_prismatic(model: KernelModel) -> np.ndarray:
    """Which free joints are prismatic, shape (dof,) bool."""
    return model.prismatic[model.free]
