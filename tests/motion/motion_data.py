"""Small robots and scenes for the motion tests (built by hand, no task file)."""

from __future__ import annotations

import math

import numpy as np

from modarm.kinematics.dh import DHChain
from modarm.motion import Scene, Skeleton
from modarm.task.model import Box, Capsule, Cylinder, Sphere, as_matrix4


def planar3(base_z=0.0, limits=math.pi) -> Skeleton:
    """A planar 3R arm (links 1, 1, 0.5 along x, joints about z) lifted to z = base_z;
    skeleton points at the joints and the tip."""
    base = np.eye(4)
    base[2, 3] = base_z
    dh = DHChain(d=[0, 0, 0], a=[1.0, 1.0, 0.5], alpha=[0, 0, 0], theta_offset=[0, 0, 0],
                 q_min=[-limits] * 3, q_max=[limits] * 3, world_T_base=base)
    # a point anchored to frame i+1 at its origin is the end of link i
    return Skeleton(dh, np.array([0, 1, 2, 3]), np.zeros((4, 3)))


def spatial_rp() -> Skeleton:
    """A spatial chain with a prismatic joint: R(z) P(z, 0..0.5) R(x-ish) and offsets."""
    dh = DHChain(d=[0.3, 0.2, 0.0], a=[0.4, 0.0, 0.6], alpha=[math.pi / 2, 0.0, -math.pi / 3],
                 theta_offset=[0.1, 0.0, 0.2], q_min=[-2.5, 0.0, -2.0], q_max=[2.5, 0.5, 2.0],
                 prismatic=[False, True, False])
    frame = np.array([0, 1, 1, 2, 3])
    local = np.array([[0, 0, 0], [0, 0, 0], [-0.2, 0.1, 0.0], [0, 0, 0], [0.1, 0.0, 0.05]])
    return Skeleton(dh, frame, local)


def pose(R=None, p=(0, 0, 0)):
    T = np.eye(4)
    if R is not None:
        T[:3, :3] = R
    T[:3, 3] = p
    return as_matrix4(T)


def mixed_scene(radius=0.0) -> Scene:
    from scipy.spatial.transform import Rotation

    R = Rotation.from_rotvec([0.3, -0.2, 0.5]).as_matrix()
    obs = (Box((1.2, 0.8, 0.1), (10.0, 0.0, 30.0), (0.4, 0.3, 0.5)),
           Sphere(pose(p=(-0.5, 1.0, 0.2)), 0.3),
           Cylinder(pose(R, (0.3, -1.1, 0.0)), 0.2, 0.8),
           Capsule(pose(R.T, (-1.0, -0.6, 0.3)), 0.15, 0.6))
    return Scene(obs, radius, 2.0)
