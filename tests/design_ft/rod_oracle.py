"""An independent reduced-order-derivative (k-ROD) check for the fault tolerance tests:
its own standard D-H forward kinematics from a chain's parameters and scipy's bounded least
squares, from a warm start and random starts. None of modarm's IK, FT penalty or ft-check
machinery is used: a plain module shared by the tests (not a conftest)."""

from __future__ import annotations

import math

import numpy as np
from scipy.optimize import least_squares
from scipy.spatial.transform import Rotation


def dh_fk(chain, Q):
    """Tool poses (B, 4, 4) of a D-H chain (standard convention) at joint values Q (B, n)."""
    Q = np.atleast_2d(Q)
    B = Q.shape[0]
    T = np.broadcast_to(np.asarray(chain.world_T_base, dtype=float), (B, 4, 4))
    for i in range(chain.n):
        pr = bool(chain.prismatic[i])
        th = chain.theta_offset[i] + (np.zeros(B) if pr else Q[:, i])
        d = chain.d[i] + (Q[:, i] if pr else np.zeros(B))
        ct, st = np.cos(th), np.sin(th)
        ca, sa = math.cos(chain.alpha[i]), math.sin(chain.alpha[i])
        A = np.zeros((B, 4, 4))
        A[:, 0, 0], A[:, 0, 1], A[:, 0, 2], A[:, 0, 3] = ct, -st * ca, st * sa, chain.a[i] * ct
        A[:, 1, 0], A[:, 1, 1], A[:, 1, 2], A[:, 1, 3] = st, ct * ca, -ct * sa, chain.a[i] * st
        A[:, 2, 1], A[:, 2, 2], A[:, 2, 3] = sa, ca, d
        A[:, 3, 3] = 1.0
        T = T @ A
    return T @ np.asarray(chain.n_T_tool, dtype=float)


def pose_errors(T, goal):
    """(position error, rotation error in radians)."""
    dR = goal[:3, :3].T @ T[:3, :3]
    return (float(np.linalg.norm(T[:3, 3] - goal[:3, 3])),
            float(np.linalg.norm(Rotation.from_matrix(dR).as_rotvec())))


def rod_reaches(chain, goal, frozen: dict, warm=None, starts: int = 8, seed: int = 0,
                tol_pos: float = 1e-3, tol_rot: float = math.radians(0.5)) -> bool:
    """Whether the chain with the joints of ``frozen`` (index -> value) fixed reaches the
    pose ``goal`` within its joint limits (bounded least squares from ``warm`` and random
    starts)."""
    free = [i for i in range(chain.n) if i not in frozen]
    lo = np.array([chain.q_min[i] for i in free])
    hi = np.array([chain.q_max[i] for i in free])
    lo = np.where(np.isfinite(lo), lo, -math.pi)
    hi = np.where(np.isfinite(hi), hi, math.pi)

    def tool(X):
        """Tool poses (B, 4, 4) at free joint values X (B, len(free))."""
        Q = np.zeros((X.shape[0], chain.n))
        Q[:, free] = X
        for i, v in frozen.items():
            Q[:, i] = v
        return dh_fk(chain, Q)

    def residuals(X):
        """Residuals (B, 6) at free joint values X (B, len(free))."""
        T = tool(X)
        rot = Rotation.from_matrix(goal[:3, :3].T @ T[:, :3, :3]).as_rotvec()
        return np.concatenate([T[:, :3, 3] - goal[:3, 3], rot * 0.5], axis=1)

    def residual(x):
        return residuals(x[None, :])[0]

    def jacobian(x):
        """Forward differences, all columns in one batched FK (inside the bounds)."""
        h = 1e-7 * np.maximum(1.0, np.abs(x))
        h = np.where(x + h > hi, -h, h)
        X = np.vstack([x, x + np.diag(h)])
        R = residuals(X)
        return ((R[1:] - R[0]) / h[:, None]).T

    rng = np.random.default_rng(seed)
    x0s = [] if warm is None else [np.clip(np.asarray(warm)[free], lo, hi)]
    x0s += [rng.uniform(lo, hi) for _ in range(starts)]
    for x0 in x0s:
        sol = least_squares(residual, x0, jac=jacobian, bounds=(lo, hi), xtol=1e-12, ftol=1e-12,
                            gtol=1e-12, max_nfev=200)
        p, r = pose_errors(tool(sol.x[None, :])[0], goal)
        if p <= tol_pos and r <= tol_rot:
            return True
    return False
