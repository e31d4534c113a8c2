"""The robot a trajectory moves: D-H chain, skeleton anchors and how far the skeleton can move.

:class:`Skeleton` is what the planner needs of a design, for the paper's catalog and for a
module database alike: the D-H chain (joint limits included), the skeleton points anchored to
D-H frames (``fk_frames(dh, q)[frame[k]] @ [local[k], 1]``) and a **motion bound**: for a
straight joint-space move ``q -> q + dq``, no skeleton point travels farther than
``sum over joints j of arm[j] * |dq_j|`` (``arm[j] = 1`` for a prismatic joint).

Why that bound holds. The skeleton passes through a point of every joint's axis (the joint's
origin), and every segment between consecutive skeleton points keeps its length under
revolute motion (it is rigid, or turns about an axis through its first point); a prismatic
joint changes the length of the segments it lies in by at most its range. A point moved by
revolute joint j alone travels on a circle about the joint's axis, of radius at most its
distance from the axis. Let s be the last skeleton point that joint j does not move: when s
moves with frame j (the joint's own frame, in which the axis is fixed), or with an earlier
frame but every joint in between turns about an axis through s (a wrist centre), its
distance ``c_j`` from the axis is a constant, and every point after it is at most ``c_j`` plus the polyline's
length from s (prismatic joints at their farthest) from the axis: that is ``arm[j]``. Where s
moves with an earlier frame, ``arm[j]`` is the whole skeleton's length (``reach``), the same
argument from the base. Along a joint-space segment the joints move together; summing the
per-joint path lengths bounds every point's path length.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from modarm.kinematics.dh import DHChain
from modarm.kinematics.reference import fk_frames_ref


@dataclass(frozen=True, eq=False)
class Skeleton:
    """A chain with its skeleton anchors (see the module docstring).

    Attributes
    ----------
    dh : DHChain
    frame : ndarray of int, shape (P,)
        The D-H frame (0..n) each skeleton point moves with.
    local : ndarray, shape (P, 3)
        Each point in its frame.
    """

    dh: DHChain
    frame: np.ndarray
    local: np.ndarray

    @property
    def n(self) -> int:
        """Number of joints."""
        return self.dh.n

    def points(self, q) -> np.ndarray:
        """World skeleton points for postures ``q`` (..., n) -> (..., P, 3)."""
        F = np.take(fk_frames_ref(self.dh, np.asarray(q, dtype=float)), self.frame, axis=-3)
        return np.einsum("...kij,kj->...ki", F[..., :3, :3], self.local) + F[..., :3, 3]

    def tool(self, q) -> np.ndarray:
        """World tool pose for postures ``q`` (..., n) -> (..., 4, 4)."""
        F = fk_frames_ref(self.dh, np.asarray(q, dtype=float))
        return F[..., -1, :, :] @ self.dh.n_T_tool

    @property
    def reach(self) -> float:
        """The skeleton's length with every prismatic joint at its farthest (length units)."""
        pris = np.asarray(self.dh.prismatic, dtype=bool)
        q = np.zeros(self.n)
        span = 0.0
        for j in np.flatnonzero(pris):
            lo, hi = self.dh.q_min[j], self.dh.q_max[j]
            if not (np.isfinite(lo) and np.isfinite(hi)):
                raise ValueError("a prismatic joint without finite limits has no motion bound")
            q[j] = lo
            span += hi - lo
        p = self.points(q)
        return float(np.linalg.norm(np.diff(p, axis=0), axis=1).sum() + span)

    def _arms(self) -> np.ndarray:
        """``arm[j]`` of the motion bound (module docstring), shape (n,)."""
        dh = self.dh
        pris = np.asarray(dh.prismatic, dtype=bool)
        q = np.where(pris, np.where(np.isfinite(dh.q_min), dh.q_min, 0.0), 0.0)
        F = fk_frames_ref(dh, q)
        p = self.points(q)
        seg = np.linalg.norm(np.diff(p, axis=0), axis=1)
        span = np.where(pris, dh.q_max - dh.q_min, 0.0)
        arms = np.ones(self.n)
        scale = max(1.0, float(np.abs(p).max()))
        for j in range(self.n):
            if pris[j]:
                continue
            fixed = np.flatnonzero(self.frame <= j)
            s = int(fixed[-1]) if fixed.size else -1
            length = float(seg[max(s, 0):].sum()) + float(span[j + 1:].sum())
            # s is fixed in frame j when it moves with frame j, or when every joint between
            # its frame and j is revolute about an axis through s
            if s >= 0 and all(not pris[k] and _axis_distance(F[k], p[s]) <= 1e-12 * scale
                              for k in range(int(self.frame[s]), j)):
                arms[j] = min(_axis_distance(F[j], p[s]) + length, self._reach)
            else:
                arms[j] = self._reach
        return arms

    def motion_bound(self, dq) -> np.ndarray:
        """Largest distance a skeleton point can travel for straight joint moves ``dq``
        (..., n) -> (...)."""
        return np.abs(np.asarray(dq, dtype=float)) @ self._arm

    @property
    def arms(self) -> np.ndarray:
        """``arm[j]``: how far a skeleton point travels per unit move of joint j, (n,)."""
        return self._arm.copy()

    def __post_init__(self):
        if self.dh.dof != self.dh.n:
            raise ValueError("a skeleton for motion needs a chain without locked joints")
        object.__setattr__(self, "frame", np.ascontiguousarray(self.frame, dtype=np.int64))
        object.__setattr__(self, "local", np.ascontiguousarray(self.local, dtype=float))
        object.__setattr__(self, "_reach", self.reach)
        object.__setattr__(self, "_arm", self._arms())


def _axis_distance(F, x) -> float:
    """Distance of point x from the z axis of frame F (4x4)."""
    z, o = F[:3, 2], F[:3, 3]
    v = x - o
    return float(np.linalg.norm(v - np.dot(v, z) * z))


def skeleton_of(task, assembly) -> Skeleton:
    """The design's skeleton in its task: a paper assembly (Table 1 rows) or a chain of a
    module database, at the task's base pose, as the design penalty sees it."""
    from modarm.design.search import SearchOptions, penalty_model

    dh, (idx, local) = penalty_model(task, SearchOptions()).compiled(assembly)
    return Skeleton(dh, idx, local)


__all__ = ["Skeleton", "skeleton_of"]
