"""Shared builders for the kinematics tests: random D-H chains and rigid transforms."""

import numpy as np

from modarm.kinematics import DHChain


def random_transform(rng) -> np.ndarray:
    """A random rigid transform (4, 4): rotation from a QR of a Gaussian matrix."""
    Q, R = np.linalg.qr(rng.normal(size=(3, 3)))
    Q = Q * np.sign(np.diag(R))
    if np.linalg.det(Q) < 0:
        Q[:, 0] = -Q[:, 0]
    T = np.eye(4)
    T[:3, :3] = Q
    T[:3, 3] = rng.uniform(-1, 1, 3)
    return T


def random_chain(rng, n, *, lock_p=0.0, limits=True, frames=True, prismatic_p=0.0) -> DHChain:
    """A random chain: d in [-1, 1], a in [0, 1], random twists and offsets, optionally random
    limits, locks (probability ``lock_p`` each), base/tool poses and prismatic joints
    (probability ``prismatic_p`` each; strokes within [-1, 1], always finite)."""
    locked = rng.random(n) < lock_p
    q_min = rng.uniform(-3.0, -1.5, n) if limits else np.full(n, -np.inf)
    q_max = rng.uniform(1.5, 3.0, n) if limits else np.full(n, np.inf)
    d, a = rng.uniform(-1, 1, n), rng.uniform(0, 1, n)
    alpha, offset = rng.uniform(-np.pi, np.pi, n), rng.uniform(-np.pi, np.pi, n)
    base = random_transform(rng) if frames else None
    tool = random_transform(rng) if frames else None
    locked_q = rng.uniform(-np.pi, np.pi, n)
    prismatic = np.zeros(n, bool)
    if prismatic_p > 0:  # drawn last: revolute chains stay those of earlier seeds
        prismatic = rng.random(n) < prismatic_p
        q_min = np.where(prismatic, rng.uniform(-1.0, -0.2, n), q_min)
        q_max = np.where(prismatic, rng.uniform(0.2, 1.0, n), q_max)
        locked_q = np.where(prismatic, rng.uniform(-0.5, 0.5, n), locked_q)
    return DHChain(d=d, a=a, alpha=alpha, theta_offset=offset, q_min=q_min, q_max=q_max,
                   world_T_base=base, n_T_tool=tool,
                   locked=locked, locked_q=locked_q, prismatic=prismatic)


def table2_chain() -> DHChain:
    """The paper's Table 2 7-DOF design with the Fig. 4 joint and wrist limits."""
    return DHChain(d=[1.1, 0.1, 1.8, 0.1, 1.6, 0.0, 0.05], a=[1.6, 0, 0, 0, 0, 0, 0],
                   alpha=np.radians([180, 90, -90, 90, 90, -90, 0]), theta_offset=np.zeros(7),
                   q_min=np.radians([-150, -150, -150, -150, -100, -150, -266]),
                   q_max=np.radians([150, 150, 150, 150, 100, 150, 266]))


def planar_chain(lengths, limits=None) -> DHChain:
    """A planar revolute chain in the x-y plane with link lengths ``lengths``."""
    n = len(lengths)
    lo = None if limits is None else np.full(n, -limits)
    hi = None if limits is None else np.full(n, limits)
    return DHChain(d=np.zeros(n), a=lengths, alpha=np.zeros(n), theta_offset=np.zeros(n),
                   q_min=lo, q_max=hi)
