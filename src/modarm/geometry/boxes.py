"""Oriented boxes: signed distance, segment (capsule) distance and penetration depth.

A box is given by ``world_T_box`` (4, 4), a rigid transform whose origin is the box centre and
whose axes run along its sides, and ``half_extents`` (3,) (half side lengths, >= 0). In the
box frame the box is ``|x_i| <= h_i``.

Conventions
-----------
* Signed distance (sdf): the Euclidean distance to the box outside, minus the distance to the
  nearest face inside (so it is negative inside and 0 on the surface).
* Segment distance: ``min over the segment of the sdf`` (exact; the sdf of a convex set is
  convex along a line). Negative values say how deep the deepest point of the segment is.
* Penetration depth of a capsule (segment thickened by ``radius``):
  ``max(0, radius - segment distance)``. **Touching is not a collision** (DESIGN.md; the
  paper's task points lie on obstacle faces): a depth of at most ``TOUCH_RTOL * scale`` is
  reported as exactly 0.0, where ``scale`` is the largest of the inf-norms of the box centre
  and the segment's end points, the half extents and the radius, i.e. the size of the numbers
  whose rounding decides whether a point "on a face" lands a few ulps inside or outside.
  With ``TOUCH_RTOL = 1e-9`` a Fig. 4 face such as ``z = 1.425 - 0.425`` counts as touched,
  while a link entering by 1e-3 (or by anything above ~1e-9 of the scene size) is a
  collision whose exact depth is reported.
* Non-finite coordinates give NaN (distances, depths; a whole skeleton posture, sum and
  breakdown), never a silent 0.

The public functions run the numba kernels of :mod:`modarm.geometry._kernels`; the ``*_ref``
functions below are plain NumPy references (a different algorithm: golden-section search on
the convex sdf) used as test oracles. For other numba code, the njit-callable inner
functions are :func:`modarm.geometry._kernels.skeleton_penetration_posture` (one posture,
all boxes), :func:`~modarm.geometry._kernels.segment_penetration_world` (one capsule, one
box) and :func:`~modarm.geometry._kernels.segment_box_distance_local` (box coordinates);
pass ``rtol=TOUCH_RTOL``.
"""

from __future__ import annotations

import numpy as np

from modarm.geometry import _kernels as _k

#: Depths up to ``TOUCH_RTOL * scale`` are touching, not penetration (see module docstring).
TOUCH_RTOL = 1e-9


# ----------------------------------------------------------------------------- helpers


def _box_args(world_T_box, half_extents) -> tuple[np.ndarray, np.ndarray]:
    T = np.ascontiguousarray(world_T_box, dtype=np.float64)
    h = np.ascontiguousarray(half_extents, dtype=np.float64)
    if T.shape != (4, 4):
        raise ValueError(f"world_T_box must have shape (4, 4), got {T.shape}")
    if h.shape != (3,):
        raise ValueError(f"half_extents must have shape (3,), got {h.shape}")
    if not np.all(h >= 0.0):
        raise ValueError(f"half_extents must be >= 0, got {h}")
    return T, h


def _boxes_args(boxes_T, boxes_half) -> tuple[np.ndarray, np.ndarray]:
    T = np.ascontiguousarray(boxes_T, dtype=np.float64)
    h = np.ascontiguousarray(boxes_half, dtype=np.float64)
    if T.ndim != 3 or T.shape[1:] != (4, 4):
        raise ValueError(f"boxes_T must have shape (B, 4, 4), got {T.shape}")
    if h.shape != (T.shape[0], 3):
        raise ValueError(f"boxes_half must have shape ({T.shape[0]}, 3), got {h.shape}")
    if not np.all(h >= 0.0):
        raise ValueError("boxes_half must be >= 0")
    return T, h


def _points3(x, name) -> np.ndarray:
    x = np.asarray(x, dtype=np.float64)
    if x.ndim < 1 or x.shape[-1] != 3:
        raise ValueError(f"{name} must have shape (..., 3), got {x.shape}")
    return x


def _segments(p0, p1):
    p0, p1 = np.broadcast_arrays(_points3(p0, "p0"), _points3(p1, "p1"))
    shape = p0.shape[:-1]
    n = int(np.prod(shape, dtype=np.int64))
    return (np.ascontiguousarray(p0.reshape(n, 3)), np.ascontiguousarray(p1.reshape(n, 3)),
            shape)


def _polylines(points):
    points = np.asarray(points, dtype=np.float64)
    if points.ndim < 2 or points.shape[-1] != 3:
        raise ValueError(f"points must have shape (..., P, 3), got {points.shape}")
    shape = points.shape[:-2]
    n = int(np.prod(shape, dtype=np.int64))
    return np.ascontiguousarray(points.reshape((n,) + points.shape[-2:])), shape


# ----------------------------------------------------------------------------- public API


def box_signed_distance(points, world_T_box, half_extents) -> np.ndarray:
    """Exact signed distance of points to an oriented box.

    Parameters
    ----------
    points : array_like, shape (..., 3)
        World points.
    world_T_box : array_like, shape (4, 4)
        Box frame (centre and axes) in the world.
    half_extents : array_like, shape (3,)
        Half side lengths.

    Returns
    -------
    sdf : ndarray, shape (...)
        Distance to the box outside, minus the distance to the nearest face inside.
    """
    T, h = _box_args(world_T_box, half_extents)
    pts = _points3(points, "points")
    flat = np.ascontiguousarray(pts.reshape(int(np.prod(pts.shape[:-1], dtype=np.int64)), 3))
    out = np.empty(flat.shape[0])
    _k.box_sdf_batch(flat, T, h, out)
    return out.reshape(pts.shape[:-1])


def segment_box_distance(p0, p1, world_T_box, half_extents) -> np.ndarray:
    """Exact minimum signed distance between segments and an oriented box.

    Parameters
    ----------
    p0, p1 : array_like, shape (..., 3)
        End points of the segments (broadcast together). ``p0 == p1`` is a point.
    world_T_box : array_like, shape (4, 4)
    half_extents : array_like, shape (3,)

    Returns
    -------
    dist : ndarray, shape (...)
        ``min over t in [0, 1] of sdf((1 - t) p0 + t p1)``: the distance between segment and
        box when they are apart, minus the depth of the deepest segment point when the
        segment enters the box.
    """
    T, h = _box_args(world_T_box, half_extents)
    a, b, shape = _segments(p0, p1)
    out = np.empty(a.shape[0])
    _k.segment_distance_batch(a, b, T, h, out)
    return out.reshape(shape)


def segment_box_penetration(p0, p1, world_T_box, half_extents, radius: float = 0.0,
                            rtol: float = TOUCH_RTOL) -> np.ndarray:
    """Penetration depth of capsules (segments thickened by ``radius``) into a box.

    Parameters
    ----------
    p0, p1 : array_like, shape (..., 3)
        End points of the segments (broadcast together).
    world_T_box : array_like, shape (4, 4)
    half_extents : array_like, shape (3,)
    radius : float
        Capsule radius (0: the bare segment).
    rtol : float
        Touching tolerance relative to the coordinate scale (module docstring).

    Returns
    -------
    depth : ndarray, shape (...)
        ``max(0, radius - segment_box_distance)``, and exactly 0.0 when apart or only
        touching (depth <= ``rtol * scale``).
    """
    T, h = _box_args(world_T_box, half_extents)
    a, b, shape = _segments(p0, p1)
    out = np.empty(a.shape[0])
    _k.segment_penetration_batch(a, b, T, h, float(radius), float(rtol), out)
    return out.reshape(shape)


def skeleton_penetration(points, boxes_T, boxes_half, radius: float = 0.0,
                         rtol: float = TOUCH_RTOL) -> np.ndarray:
    """Total penetration depth of polylines (robot skeletons) into a set of boxes.

    The obstacle-avoidance penalty's geometric core (paper Sec. 2.3, DESIGN.md "Links for
    collision"). For numba callers the per-posture kernel is
    :func:`modarm.geometry._kernels.skeleton_penetration_posture` (same arguments, one
    posture of shape (P, 3), returns a float).

    Parameters
    ----------
    points : array_like, shape (..., P, 3)
        Polyline points per posture; the P - 1 segments join consecutive points.
    boxes_T : array_like, shape (B, 4, 4)
        ``world_T_box`` of each box.
    boxes_half : array_like, shape (B, 3)
        Half extents of each box.
    radius : float
        Link (capsule) radius.
    rtol : float
        Touching tolerance relative to the coordinate scale.

    Returns
    -------
    depth : ndarray, shape (...)
        Sum over segments and boxes of :func:`segment_box_penetration`.
    """
    T, h = _boxes_args(boxes_T, boxes_half)
    pts, shape = _polylines(points)
    out = np.empty(pts.shape[0])
    _k.skeleton_penetration_batch(pts, T, h, float(radius), float(rtol), out)
    return out.reshape(shape)


def skeleton_penetration_breakdown(points, boxes_T, boxes_half, radius: float = 0.0,
                                   rtol: float = TOUCH_RTOL) -> np.ndarray:
    """Penetration depth of each polyline segment into each box.

    Parameters
    ----------
    points : array_like, shape (..., P, 3)
    boxes_T : array_like, shape (B, 4, 4)
    boxes_half : array_like, shape (B, 3)
    radius : float
    rtol : float

    Returns
    -------
    depth : ndarray, shape (..., P - 1, B)
        ``depth[..., k, b]`` is the penetration of segment ``points[k]-points[k+1]`` into box
        b; summing over the last two axes gives :func:`skeleton_penetration`.
    """
    T, h = _boxes_args(boxes_T, boxes_half)
    pts, shape = _polylines(points)
    nseg = max(pts.shape[1] - 1, 0)
    out = np.zeros((pts.shape[0], nseg, T.shape[0]))
    _k.skeleton_breakdown_batch(pts, T, h, float(radius), float(rtol), out)
    return out.reshape(shape + (nseg, T.shape[0]))


def boxes_from_task(task) -> tuple[np.ndarray, np.ndarray]:
    """The task's obstacles as arrays for the skeleton functions.

    Parameters
    ----------
    task : modarm.task.Task
        Only ``task.obstacles`` (a sequence of :class:`modarm.task.model.Box`) is used.

    Returns
    -------
    boxes_T : ndarray, shape (B, 4, 4)
        ``world_T_box`` of each obstacle (centre, rotation ``Rz Ry Rx`` of its angles).
    boxes_half : ndarray, shape (B, 3)
        Half side lengths. A 2-D task's obstacle is a rectangle stored with z size 0; it is
        given a z half extent equal to its larger in-plane half extent, so that a planar
        skeleton (at z = 0) meets exactly the rectangle.
    """
    obstacles = tuple(task.obstacles)
    boxes_T = np.zeros((len(obstacles), 4, 4))
    boxes_half = np.zeros((len(obstacles), 3))
    planar = getattr(task, "dims", 3) == 2
    for i, box in enumerate(obstacles):
        boxes_T[i] = box.world_T_box
        boxes_half[i] = box.half_extents
        if planar:
            boxes_half[i, 2] = boxes_half[i, :2].max()
    return boxes_T, boxes_half


# ----------------------------------------------------------------------------- references


def _local_ref(points, world_T_box):
    """Box coordinates ``R^T (p - c)`` of points (..., 3)."""
    T = np.asarray(world_T_box, dtype=float)
    return np.einsum("ji,...j->...i", T[:3, :3], np.asarray(points, float) - T[:3, 3])


def _sdf_local_ref(x, h):
    q = np.abs(x) - h
    outside = np.linalg.norm(np.maximum(q, 0.0), axis=-1)
    inside = np.minimum(q.max(axis=-1), 0.0)
    return outside + inside


def box_signed_distance_ref(points, world_T_box, half_extents) -> np.ndarray:
    """NumPy reference of :func:`box_signed_distance`."""
    return _sdf_local_ref(_local_ref(points, world_T_box), np.asarray(half_extents, float))


def segment_box_distance_ref(p0, p1, world_T_box, half_extents,
                             iterations: int = 100) -> np.ndarray:
    """NumPy reference of :func:`segment_box_distance`: golden-section search on the sdf.

    The sdf is convex along the segment, so golden-section search converges to its minimum;
    100 iterations shrink the bracket by 0.618^100 ~ 1e-21, below rounding.
    """
    h = np.asarray(half_extents, dtype=float)
    a, b = np.broadcast_arrays(_local_ref(p0, world_T_box), _local_ref(p1, world_T_box))

    def f(t):
        t = t[..., None]
        return _sdf_local_ref((1.0 - t) * a + t * b, h)

    shape = a.shape[:-1]
    lo, hi = np.zeros(shape), np.ones(shape)
    g = (np.sqrt(5.0) - 1.0) / 2.0
    c, d = hi - g * (hi - lo), lo + g * (hi - lo)
    fc, fd = f(c), f(d)
    for _ in range(iterations):
        left = fc < fd  # minimum in [lo, d]
        hi = np.where(left, d, hi)
        lo = np.where(left, lo, c)
        c_new = hi - g * (hi - lo)
        d_new = lo + g * (hi - lo)
        c, d = c_new, d_new
        fc, fd = f(c), f(d)
    ends = np.minimum(_sdf_local_ref(a, h), _sdf_local_ref(b, h))
    return np.minimum(np.minimum(fc, fd), ends)


def _scale_ref(p0, p1, world_T_box, half_extents, radius):
    T = np.asarray(world_T_box, dtype=float)
    box = max(np.abs(T[:3, 3]).max(), np.abs(np.asarray(half_extents, float)).max(), radius)
    return np.maximum(np.maximum(np.abs(p0).max(axis=-1), np.abs(p1).max(axis=-1)), box)


def segment_box_penetration_ref(p0, p1, world_T_box, half_extents, radius: float = 0.0,
                                rtol: float = TOUCH_RTOL) -> np.ndarray:
    """NumPy reference of :func:`segment_box_penetration`."""
    p0, p1 = np.broadcast_arrays(np.asarray(p0, float), np.asarray(p1, float))
    pen = radius - segment_box_distance_ref(p0, p1, world_T_box, half_extents)
    tol = rtol * _scale_ref(p0, p1, world_T_box, half_extents, radius)
    return np.where(pen > tol, pen, 0.0)


def skeleton_penetration_breakdown_ref(points, boxes_T, boxes_half, radius: float = 0.0,
                                       rtol: float = TOUCH_RTOL) -> np.ndarray:
    """NumPy reference of :func:`skeleton_penetration_breakdown`."""
    points = np.asarray(points, dtype=float)
    nseg, B = max(points.shape[-2] - 1, 0), len(boxes_T)
    out = np.zeros(points.shape[:-2] + (nseg, B))
    for k in range(nseg):
        for b in range(B):
            out[..., k, b] = segment_box_penetration_ref(
                points[..., k, :], points[..., k + 1, :], boxes_T[b], boxes_half[b], radius,
                rtol)
    return out


def skeleton_penetration_ref(points, boxes_T, boxes_half, radius: float = 0.0,
                             rtol: float = TOUCH_RTOL) -> np.ndarray:
    """NumPy reference of :func:`skeleton_penetration`."""
    return skeleton_penetration_breakdown_ref(points, boxes_T, boxes_half, radius,
                                              rtol).sum(axis=(-2, -1))
