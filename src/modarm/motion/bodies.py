"""Collision checks of joint-space motion for robots with bodies (issue 14).

:class:`BodyChecker` is the :class:`~modarm.motion.trajectory.PathChecker` of a design whose
penalty counts its bodies (:func:`modarm.design.bodies.body_problem`): module bodies or the
paper's capsules against every obstacle (meshes included) and against each other. Its
checks are *sampled*, not certified like the skeleton's: a straight segment ``qa -> qb`` is
free when every posture on it, at steps that move no skeleton point farther than ``step``
(:meth:`~modarm.motion.robot.Skeleton.motion_bound`), has zero penetration depth; and
:func:`check_bodies` re-checks a finished trajectory at each of its time samples - the
postures timor's checker looks at.
"""

from __future__ import annotations

import math

import numpy as np

from modarm.geometry.collision import penetration
from modarm.kinematics import fk_frames

#: default largest skeleton motion between two checked postures of a segment (task units)
STEP = 0.005


class BodyChecker:
    """Sampled collision checks of postures and straight joint-space segments.

    Parameters
    ----------
    skeleton : modarm.motion.robot.Skeleton
        The chain (its D-H frames place the bodies) and the motion bound of its skeleton.
    body : modarm.design._body_kernels.BodyProblem
        The collision model (robot shapes, obstacles, self-collision pairs).
    step : float
        Largest skeleton motion between two checked postures of a segment.
    budget : int
        Postures one segment may take; a longer one is given up (counted as colliding and in
        ``undecided``).
    """

    def __init__(self, skeleton, body, *, step: float = STEP, budget: int = 20000):
        self.skeleton = skeleton
        self.model = body.collision
        self.step = float(step)
        self.budget = int(budget)
        self.evaluations = 0
        self.undecided = 0

    def depth(self, q) -> np.ndarray:
        """Obstacle + self-collision depth of postures (..., n) -> (...)."""
        q = np.asarray(q, dtype=float)
        batch = q.shape[:-1]
        Q = q.reshape(-1, q.shape[-1])
        o, s = penetration(self.model, fk_frames(self.skeleton.dh, Q))
        self.evaluations += Q.shape[0]
        d = np.where(np.isfinite(o + s), o + s, np.inf)
        return d.reshape(batch)

    def clearance(self, q) -> np.ndarray:
        """``inf`` for a free posture, minus its depth for a colliding one (the planner ranks
        detour postures by it)."""
        d = self.depth(q)
        return np.where(d == 0.0, np.inf, -d)

    def posture_free(self, q) -> bool:
        return bool(self.depth(q) == 0.0)

    def segment_free(self, qa, qb, ca=None, cb=None) -> bool:
        """Every sampled posture of ``qa -> qb`` is free (module docstring)."""
        qa = np.asarray(qa, dtype=float)
        qb = np.asarray(qb, dtype=float)
        length = float(self.skeleton.motion_bound(qb - qa))
        m = max(1, math.ceil(length / self.step))
        if m + 1 > self.budget:
            self.undecided += 1
            return False
        u = np.linspace(0.0, 1.0, m + 1)[:, None]
        return bool(np.all(self.depth(qa + u * (qb - qa)) == 0.0))


def check_bodies(traj, skeleton, body) -> list[str]:
    """Problems of a trajectory's samples with the bodies: one sentence for the first
    sample that enters an obstacle and one for the first that collides with itself."""
    o, s = penetration(body.collision, fk_frames(skeleton.dh, traj.q))
    out = []
    hit = np.flatnonzero(~(o == 0.0))
    if hit.size:
        k = int(hit[0])
        out.append(f"t = {traj.t[k]:.3f} s: a body enters an obstacle (depth {o[k]:.3g})")
    hit = np.flatnonzero(~(s == 0.0))
    if hit.size:
        k = int(hit[0])
        out.append(f"t = {traj.t[k]:.3f} s: the robot collides with itself (depth {s[k]:.3g})")
    return out
