"""Clearance of a robot skeleton from a task's obstacles (boxes, spheres, cylinders, capsules).

The skeleton is a polyline (the module skeleton of DESIGN.md / a compiled chain), thickened
by the task's ``link_radius``. Its **clearance** from the obstacles is the smallest signed
distance between any of its segments and any obstacle, minus the radius: positive when apart,
zero when touching, negative when a link enters an obstacle (by that depth). Every distance is
exact for the segment (not sampled along it):

* box: :func:`modarm.geometry.boxes.segment_box_distance` (min of the box's signed distance
  over the segment);
* sphere: the distance from the segment to the centre, minus the radius;
* capsule: the distance between the segment and the capsule's axis segment, minus its radius;
* cylinder (solid, capped): the minimum over the segment of the cylinder's signed distance, a
  convex function along the segment, found by golden-section search to ``1e-12`` of the
  segment (the distance is then exact to rounding times the segment length).

Meshes are not handled here: :class:`Scene` refuses them with one line (the bodies' checks,
:mod:`modarm.motion.bodies`, take them).

As in the design penalty, touching is not a collision: :meth:`Scene.collides` allows a depth
up to :data:`modarm.geometry.boxes.TOUCH_RTOL` times the scene's coordinate scale.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from modarm.errors import RequestError
from modarm.geometry.boxes import TOUCH_RTOL, segment_box_distance
from modarm.task.model import Box, Capsule, Cylinder, Mesh, Sphere

_GOLDEN = (math.sqrt(5.0) - 1.0) / 2.0


def _segment_point_distance(a, b, c):
    """Distance between segments ``a b`` (..., 3) and points ``c`` (3,)."""
    d = b - a
    dd = np.einsum("...i,...i->...", d, d)
    with np.errstate(invalid="ignore", divide="ignore"):
        t = np.where(dd > 0, np.einsum("...i,...i->...", c - a, d) / np.where(dd > 0, dd, 1), 0)
    t = np.clip(t, 0.0, 1.0)
    return np.linalg.norm(a + t[..., None] * d - c, axis=-1)


def _segment_segment_distance(p0, p1, q0, q1):
    """Distance between segments ``p0 p1`` (..., 3) and the segment ``q0 q1`` (3,).

    The closest points by the clamped normal equations (Ericson, Real-Time Collision
    Detection, 5.1.9), with the degenerate and parallel cases handled.
    """
    d1 = p1 - p0
    d2 = np.broadcast_to(q1 - q0, d1.shape)
    r = p0 - q0
    a = np.einsum("...i,...i->...", d1, d1)
    e = np.einsum("...i,...i->...", d2, d2)
    f = np.einsum("...i,...i->...", d2, r)
    c = np.einsum("...i,...i->...", d1, r)
    b = np.einsum("...i,...i->...", d1, d2)
    denom = a * e - b * b
    with np.errstate(invalid="ignore", divide="ignore"):
        s = np.where((a > 0) & (denom > 1e-300 * np.maximum(a * e, 1e-300)),
                     np.clip((b * f - c * e) / np.where(denom != 0, denom, 1), 0, 1), 0.0)
        t = np.where(e > 0, (b * s + f) / np.where(e > 0, e, 1), 0.0)
        # clamp t and recompute s where needed
        lo, hi = t < 0, t > 1
        t = np.clip(t, 0.0, 1.0)
        s = np.where(lo & (a > 0), np.clip(-c / np.where(a > 0, a, 1), 0, 1), s)
        s = np.where(hi & (a > 0), np.clip((b - c) / np.where(a > 0, a, 1), 0, 1), s)
    cp = p0 + s[..., None] * d1
    cq = q0 + t[..., None] * d2
    return np.linalg.norm(cp - cq, axis=-1)


def _cylinder_sdf(x, r, h):
    """Signed distance to the solid cylinder ``|x_xy| <= r``, ``|z| <= h`` (local frame)."""
    dr = np.hypot(x[..., 0], x[..., 1]) - r
    dz = np.abs(x[..., 2]) - h
    outside = np.hypot(np.maximum(dr, 0.0), np.maximum(dz, 0.0))
    return outside + np.minimum(np.maximum(dr, dz), 0.0)


def _segment_cylinder_distance(a, b, T, r, length):
    """min over the segments ``a b`` (..., 3) of the cylinder's signed distance."""
    R, c = T[:3, :3], T[:3, 3]
    la = (a - c) @ R
    lb = (b - c) @ R
    h = 0.5 * length
    d = lb - la
    lo = np.zeros(la.shape[:-1])
    hi = np.ones(la.shape[:-1])
    x1 = hi - _GOLDEN * (hi - lo)
    x2 = lo + _GOLDEN * (hi - lo)
    f1 = _cylinder_sdf(la + x1[..., None] * d, r, h)
    f2 = _cylinder_sdf(la + x2[..., None] * d, r, h)
    for _ in range(60):                       # 0.618^60 ~ 3e-13 of the segment
        left = f1 < f2                        # the minimum lies in [lo, x2]
        hi = np.where(left, x2, hi)
        lo = np.where(left, lo, x1)
        xn = np.where(left, hi - _GOLDEN * (hi - lo), lo + _GOLDEN * (hi - lo))
        fn = _cylinder_sdf(la + xn[..., None] * d, r, h)
        x1, x2 = np.where(left, xn, x2), np.where(left, x1, xn)
        f1, f2 = np.where(left, fn, f2), np.where(left, f1, fn)
    best = np.minimum(f1, f2)
    ends = np.minimum(_cylinder_sdf(la, r, h), _cylinder_sdf(lb, r, h))
    return np.minimum(best, ends)


@dataclass(frozen=True)
class Scene:
    """A task's obstacles prepared for clearance queries.

    Attributes
    ----------
    obstacles : tuple
        Box, Sphere, Cylinder and Capsule values (:mod:`modarm.task.model`).
    radius : float
        The skeleton's thickness (the task's ``link_radius``).
    scale : float
        The largest absolute coordinate of the obstacles (with their sizes), for the
        touching tolerance.
    """

    obstacles: tuple
    radius: float = 0.0
    scale: float = 1.0

    @classmethod
    def from_task(cls, task) -> Scene:
        """The task's obstacles for the skeleton's certified checks; a mesh is refused (the
        bodies' checks of :mod:`modarm.motion.bodies` handle meshes)."""
        obs = tuple(task.obstacles)
        scale = 1.0
        for i, o in enumerate(obs):
            if isinstance(o, Mesh):
                raise RequestError(f"{task.source}: obstacle {i + 1} is a mesh "
                                   f"({o.file}): the skeleton's checks take primitive shapes; "
                                   "plan with the design's bodies (plan_trajectory(body=...))")
            if not isinstance(o, (Box, Sphere, Cylinder, Capsule)):
                raise RequestError(f"{task.source}: obstacle {i + 1}: unknown shape {o!r}")
            T = o.world_T
            size = (float(np.max(o.size)) if isinstance(o, Box)
                    else o.radius + getattr(o, "length", 0.0))
            scale = max(scale, float(np.abs(T[:3, 3]).max()) + size)
        return cls(obs, float(task.options.link_radius), scale)

    def clearance(self, points) -> np.ndarray:
        """Skeleton clearance of polylines ``points`` (..., P, 3) -> (...).

        ``+inf`` when there are no obstacles (or no segment).
        """
        pts = np.asarray(points, dtype=float)
        a, b = pts[..., :-1, :], pts[..., 1:, :]
        out = np.full(pts.shape[:-2], np.inf)
        if a.shape[-2] == 0:
            return out
        for o in self.obstacles:
            if isinstance(o, Box):
                d = segment_box_distance(a, b, o.world_T_box, o.half_extents)
            elif isinstance(o, Sphere):
                d = _segment_point_distance(a, b, o.center) - o.radius
            elif isinstance(o, Capsule):
                T = o.world_T
                axis = T[:3, 2] * (0.5 * o.length)
                d = _segment_segment_distance(a, b, T[:3, 3] - axis, T[:3, 3] + axis) - o.radius
            else:
                d = _segment_cylinder_distance(a, b, o.world_T, o.radius, o.length)
            out = np.minimum(out, d.min(axis=-1))
        return out - self.radius

    def arrays(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(kind (S,), T (S, 4, 4), dims (S, 3))`` for :mod:`modarm.motion._kernels`."""
        from modarm.motion import _kernels as K

        kind = np.empty(len(self.obstacles), dtype=np.int64)
        T = np.empty((len(self.obstacles), 4, 4))
        dims = np.zeros((len(self.obstacles), 3))
        for i, o in enumerate(self.obstacles):
            T[i] = o.world_T
            if isinstance(o, Box):
                kind[i], dims[i] = K.BOX, o.half_extents
            elif isinstance(o, Sphere):
                kind[i], dims[i, 0] = K.SPHERE, o.radius
            elif isinstance(o, Capsule):
                kind[i], dims[i, :2] = K.CAPSULE, (o.radius, 0.5 * o.length)
            else:
                kind[i], dims[i, :2] = K.CYLINDER, (o.radius, 0.5 * o.length)
        return kind, np.ascontiguousarray(T), dims

    def touch_tolerance(self, points=None) -> float:
        """The depth up to which a link only touches (as in the design penalty)."""
        s = self.scale
        if points is not None:
            s = max(s, float(np.abs(np.asarray(points)).max(initial=0.0)))
        return TOUCH_RTOL * max(s, self.radius, 1.0)

    def collides(self, points) -> np.ndarray:
        """A link enters an obstacle deeper than touching: (..., P, 3) -> (...) bool."""
        return self.clearance(points) < -self.touch_tolerance(points)


__all__ = ["Scene"]
