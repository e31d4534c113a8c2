"""Batch-first kinematics of D-H chains: FK, Jacobians, isotropy, Levenberg-Marquardt IK.

Every function takes ``q`` over the free joints, shape ``(..., chain.dof)``; locked joints keep
``chain.locked_q``. Joints are revolute or prismatic (:mod:`modarm.kinematics.dh`). The numba
kernels live in :mod:`modarm.kinematics._kernels` and take one
:class:`~modarm.kinematics.model.KernelModel` per chain (:mod:`modarm.kinematics.model`); the
plain NumPy oracle is :mod:`modarm.kinematics.reference`; manipulability measures (isotropy,
sigma ratio, sigma_min, characteristic-length scaling) live in
:mod:`modarm.kinematics.manipulability`, targets of the task spaces in
:mod:`modarm.kinematics.targets`.
"""

from modarm.kinematics.dh import DHChain, dh_matrix
from modarm.kinematics.fk import fk, fk_frames
from modarm.kinematics.ik import IKResult, ik, ik_best, random_q
from modarm.kinematics.jacobian import SPACE_ROWS, fk_jacobian, jacobian, task_jacobian
from modarm.kinematics.manipulability import isotropy, scale_jacobian, sigma_min, sigma_ratio
from modarm.kinematics.model import KernelModel
from modarm.kinematics.reference import fk_frames_ref, fk_ref, jacobian_ref
from modarm.kinematics.targets import as_targets

__all__ = [
    "SPACE_ROWS",
    "KernelModel",
    "DHChain",
    "IKResult",
    "as_targets",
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
    "scale_jacobian",
    "sigma_min",
    "sigma_ratio",
    "task_jacobian",
]
