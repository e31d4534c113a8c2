"""Batch-first kinematics of D-H chains: FK, Jacobians, isotropy, Levenberg-Marquardt IK.

Every function takes ``q`` over the free joints, shape ``(..., chain.dof)``; locked joints keep
``chain.locked_q``. The numba kernels live in :mod:`modarm.kinematics._kernels`; the plain
NumPy oracle in :mod:`modarm.kinematics.reference`.
"""

from modarm.kinematics.dh import DHChain, dh_matrix
from modarm.kinematics.fk import fk, fk_frames
from modarm.kinematics.ik import IKResult, ik, ik_best, random_q
from modarm.kinematics.isotropy import isotropy, sigma_ratio
from modarm.kinematics.jacobian import SPACE_ROWS, fk_jacobian, jacobian, task_jacobian
from modarm.kinematics.reference import fk_frames_ref, fk_ref, jacobian_ref

__all__ = [
    "SPACE_ROWS",
    "DHChain",
    "IKResult",
    "dh_matrix",
    "fk",
    "fk_frames",
    "fk_frames_ref",
    "fk_jacobian",
    "fk_ref",
    "ik",
    "ik_best",
    "isotropy",
    "jacobian",
    "jacobian_ref",
    "random_q",
    "sigma_ratio",
    "task_jacobian",
]
