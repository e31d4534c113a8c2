"""numba kernels for box distances and penetration depths (see :mod:`modarm.geometry.boxes`).

Everything here works on plain float64 scalars and contiguous arrays, allocates nothing in
the inner loops and is compiled with ``@njit(cache=True)``. The readable NumPy references
live in :mod:`modarm.geometry.boxes` (``*_ref``) and the tests compare the two.

Method (exact, no iteration)
----------------------------
In the box frame a segment is ``x(t) = (1 - t) a + t b``, ``t`` in [0, 1], and the box is
``|x_i| <= h_i``. With ``q_i = |x_i| - h_i`` the signed distance is
``sdf = |max(q, 0)| + min(max_i q_i, 0)``; it is convex along the segment, and we need its
minimum over ``t``.

* **Inside part.** ``g(t) = max_i q_i(t)`` is the upper envelope of the six lines
  ``s x_i(t) - h_i`` (``s = +-1``): convex and piecewise linear, and its minimum over
  [0, 1] is a 1-D linear program. By Helly's theorem on the intervals
  ``{t : l(t) <= v}`` and [0, 1], that minimum is the largest of (i) each line's minimum
  over [0, 1] (its value at t = 0 if it rises, at t = 1 if it falls) and (ii) for each
  rising line and each falling line, the minimum over all t of the larger of the two: their
  crossing value, a weighted mean of their values at t = 0 (``-h_i`` for the two lines of
  one axis, 6 more for pairs of axes). No candidate ``t`` is formed or evaluated. Since
  ``g <= sdf`` with equality inside the box, a minimum ``<= 0`` is the answer (the segment
  meets the box).
* **Outside part.** Otherwise the segment misses the box, and
  ``f(t) = |max(q(t), 0)|^2`` (squared distance to the box) is convex,
  continuously differentiable and piecewise quadratic, with breakpoints where
  ``x_i(t) = +-h_i``. Its derivative ``f'`` is therefore continuous, nondecreasing and
  piecewise linear: the minimiser is ``t = 0`` if ``f'(0) >= 0``, ``t = 1`` if ``f'(1) <= 0``,
  and otherwise the root of ``f'`` between the last breakpoint with ``f' <= 0`` and the first
  with ``f' > 0`` (no sorting needed), found by linear interpolation, which is exact there.
  The distance is the sdf there (or at an end point).

The outside part evaluates its candidate with the exact sdf formula, so a rounding error in
its ``t`` only costs accuracy of the order of the rounding error of the coordinates
themselves; the inside part's weighted means (positive weights) are within a few ulps of the
coordinate scale too.
"""

from __future__ import annotations

import math

from modarm._jit import njit


@njit(cache=True)
def sdf_local(x: float, y: float, z: float, hx: float, hy: float, hz: float) -> float:
    """Signed distance of the point (x, y, z), in box coordinates, to the box |x_i| <= h_i."""
    qx = abs(x) - hx
    qy = abs(y) - hy
    qz = abs(z) - hz
    ox = max(0.0, qx)
    oy = max(0.0, qy)
    oz = max(0.0, qz)
    m = qx
    m = max(m, qy)
    m = max(m, qz)
    if m > 0.0:
        return math.sqrt(ox * ox + oy * oy + oz * oz)
    return m


@njit(cache=True)
def _excess(x, h):
    """Signed excess of x beyond the slab [-h, h] (0 inside): d/dx of 0.5 * dist^2."""
    if x > h:
        return x - h
    if x < -h:
        return x + h
    return 0.0


@njit(cache=True)
def _fprime(t, a0, a1, a2, d0, d1, d2, h0, h1, h2):
    """Half the derivative of the squared outside distance along the segment, at t."""
    return (d0 * _excess(a0 + t * d0, h0) + d1 * _excess(a1 + t * d1, h1)
            + d2 * _excess(a2 + t * d2, h2))


@njit(cache=True)
def _bracket(t, a0, a1, a2, d0, d1, d2, h0, h1, h2, tl, fl, tr, fr):
    """Update the bracket (tl, fl) <= 0 < (tr, fr) of f' with the breakpoint t."""
    if 0.0 < t < 1.0:
        v = _fprime(t, a0, a1, a2, d0, d1, d2, h0, h1, h2)
        if v <= 0.0:
            if t > tl:
                return t, v, tr, fr
        elif t < tr:
            return tl, fl, t, v
    return tl, fl, tr, fr


@njit(cache=True, inline="always")
def _axis_lines(a, b, h):
    """Axis i's two lines ``+-x_i(t) - h_i`` of g, as (rising value at t=0, falling value
    at t=0, |slope|) with ``x = a + t (b - a)``, and their largest minimum over [0, 1]
    together with ``-h`` (where they cross). A flat axis (``a == b``) gives the line
    ``|a| - h`` twice."""
    d = b - a
    if d > 0.0:
        s = 1.0
    elif d < 0.0:
        s = -1.0
    else:
        s = 1.0 if a >= 0.0 else -1.0
    sa = s * a
    return sa - h, -sa - h, abs(d), max(max(sa, -s * b) - h, -h)


@njit(cache=True, inline="always")
def _gmin(a0, a1, a2, b0, b1, b2, h0, h1, h2):
    """Exact minimum over the segment of g = max_i |x_i| - h_i (the inside part).

    A 1-D linear program, ``min over t in [0, 1] of max_k l_k(t)`` over the six lines
    (module docstring); by Helly's theorem in one dimension it is the largest of the lines'
    own minima over [0, 1] and, for each rising line r and falling line f, the minimum over
    all t of max(r, f): their crossing value ``(r(0) |f'| + f(0) r') / (r' + |f'|)``, a
    weighted mean (``-h_i`` for the two lines of one axis). Three divisions (the two
    pairs of two axes share a denominator, and dividing by it is monotone), no branches
    on the data but the flat-axis guards.
    """
    r0, f0, e0, m0 = _axis_lines(a0, b0, h0)
    r1, f1, e1, m1 = _axis_lines(a1, b1, h1)
    r2, f2, e2, m2 = _axis_lines(a2, b2, h2)
    m = max(m0, max(m1, m2))
    den = e0 + e1
    if den > 0.0:
        m = max(m, max(r0 * e1 + f1 * e0, r1 * e0 + f0 * e1) / den)
    den = e0 + e2
    if den > 0.0:
        m = max(m, max(r0 * e2 + f2 * e0, r2 * e0 + f0 * e2) / den)
    den = e1 + e2
    if den > 0.0:
        m = max(m, max(r1 * e2 + f2 * e1, r2 * e1 + f1 * e2) / den)
    return m + 0.0  # -0.0 (a weighted mean of zeros) -> 0.0, as |x| - h gives


@njit(cache=True)
def _outside_distance(a0, a1, a2, b0, b1, b2, h0, h1, h2):
    """Distance between the segment and the box, for a segment that misses the box."""
    d0 = b0 - a0
    d1 = b1 - a1
    d2 = b2 - a2
    sa = sdf_local(a0, a1, a2, h0, h1, h2)
    sb = sdf_local(b0, b1, b2, h0, h1, h2)
    best = min(sb, sa)
    f0 = _fprime(0.0, a0, a1, a2, d0, d1, d2, h0, h1, h2)
    f1 = _fprime(1.0, a0, a1, a2, d0, d1, d2, h0, h1, h2)
    if f0 < 0.0 < f1:
        tl, fl, tr, fr = 0.0, f0, 1.0, f1
        if d0 != 0.0:
            tl, fl, tr, fr = _bracket((h0 - a0) / d0, a0, a1, a2, d0, d1, d2, h0, h1, h2,
                                      tl, fl, tr, fr)
            tl, fl, tr, fr = _bracket((-h0 - a0) / d0, a0, a1, a2, d0, d1, d2, h0, h1, h2,
                                      tl, fl, tr, fr)
        if d1 != 0.0:
            tl, fl, tr, fr = _bracket((h1 - a1) / d1, a0, a1, a2, d0, d1, d2, h0, h1, h2,
                                      tl, fl, tr, fr)
            tl, fl, tr, fr = _bracket((-h1 - a1) / d1, a0, a1, a2, d0, d1, d2, h0, h1, h2,
                                      tl, fl, tr, fr)
        if d2 != 0.0:
            tl, fl, tr, fr = _bracket((h2 - a2) / d2, a0, a1, a2, d0, d1, d2, h0, h1, h2,
                                      tl, fl, tr, fr)
            tl, fl, tr, fr = _bracket((-h2 - a2) / d2, a0, a1, a2, d0, d1, d2, h0, h1, h2,
                                      tl, fl, tr, fr)
        ts = tl - fl * (tr - tl) / (fr - fl)
        ts = max(ts, tl)
        ts = min(ts, tr)
        u = 1.0 - ts
        s = sdf_local(u * a0 + ts * b0, u * a1 + ts * b1, u * a2 + ts * b2, h0, h1, h2)
        best = min(best, s)
    return best


@njit(cache=True)
def segment_box_distance_local(a0: float, a1: float, a2: float, b0: float, b1: float,
                               b2: float, h0: float, h1: float, h2: float) -> float:
    """Exact minimum over the segment a-b (box coordinates) of the box's signed distance.

    njit-callable. ``a``, ``b`` are the segment's end points in the box frame, ``h`` the half
    extents. A zero-length segment gives the point's signed distance.
    """
    m = _gmin(a0, a1, a2, b0, b1, b2, h0, h1, h2)
    if not m > 0.0:  # inside, touching, or NaN from non-finite input
        return m
    best = _outside_distance(a0, a1, a2, b0, b1, b2, h0, h1, h2)
    # Rounding can put the outside minimiser a few ulps inside; the segment misses the box
    # (min g > 0) and its distance is at least min g, since g <= sdf.
    return max(m, best)


@njit(cache=True)
def _to_local(T, p0, p1, p2):
    """Box coordinates ``R^T (p - c)`` of a world point, T = world_T_box (4, 4)."""
    x = p0 - T[0, 3]
    y = p1 - T[1, 3]
    z = p2 - T[2, 3]
    return (T[0, 0] * x + T[1, 0] * y + T[2, 0] * z,
            T[0, 1] * x + T[1, 1] * y + T[2, 1] * z,
            T[0, 2] * x + T[1, 2] * y + T[2, 2] * z)


@njit(cache=True)
def _absmax3(x, y, z):
    m = abs(x)
    m = max(m, abs(y))
    m = max(m, abs(z))
    return m


@njit(cache=True)
def _all_finite(points):
    """Whether every coordinate of points (P, 3) is finite."""
    s = 0.0
    for k in range(points.shape[0]):
        s += points[k, 0] + points[k, 1] + points[k, 2]
    return s - s == 0.0


@njit(cache=True)
def _box_scale(T, half):
    """Largest of |centre|_inf and the half extents: the box's coordinate scale."""
    m = _absmax3(T[0, 3], T[1, 3], T[2, 3])
    hm = _absmax3(half[0], half[1], half[2])
    return max(hm, m)


@njit(cache=True, inline="always")
def _polyline_bounds(points):
    """World bounding box (lo0, lo1, lo2, hi0, hi1, hi2) of the points (P, 3), P >= 1."""
    lo0 = hi0 = points[0, 0]
    lo1 = hi1 = points[0, 1]
    lo2 = hi2 = points[0, 2]
    for k in range(1, points.shape[0]):
        x, y, z = points[k, 0], points[k, 1], points[k, 2]
        lo0 = min(lo0, x)
        hi0 = max(hi0, x)
        lo1 = min(lo1, y)
        hi1 = max(hi1, y)
        lo2 = min(lo2, z)
        hi2 = max(hi2, z)
    return lo0, lo1, lo2, hi0, hi1, hi2


@njit(cache=True, inline="always")
def _box_misses(T, half, grow, lo0, lo1, lo2, hi0, hi1, hi2):
    """Whether the world box [lo, hi] lies beyond a face of the box's world bounding box
    grown by ``grow``: then every segment inside [lo, hi] is farther than ``grow`` from the
    box."""
    h0, h1, h2 = half[0], half[1], half[2]
    e0 = abs(T[0, 0]) * h0 + abs(T[0, 1]) * h1 + abs(T[0, 2]) * h2 + grow
    e1 = abs(T[1, 0]) * h0 + abs(T[1, 1]) * h1 + abs(T[1, 2]) * h2 + grow
    e2 = abs(T[2, 0]) * h0 + abs(T[2, 1]) * h1 + abs(T[2, 2]) * h2 + grow
    return (lo0 > T[0, 3] + e0 or hi0 < T[0, 3] - e0 or lo1 > T[1, 3] + e1
            or hi1 < T[1, 3] - e1 or lo2 > T[2, 3] + e2 or hi2 < T[2, 3] - e2)


@njit(cache=True, inline="always")
def _pair_penetration(x0, y0, z0, x1, y1, z1, h0, h1, h2, radius, tol):
    """Penetration depth of the capsule (x0..x1, radius) into the box (box coordinates).

    The callers return NaN for non-finite points before calling this.
    """
    # Cheap exact rejection: a slab of the inflated box separates the segment.
    if (x0 - h0 > radius and x1 - h0 > radius) or (-x0 - h0 > radius and -x1 - h0 > radius):
        return 0.0
    if (y0 - h1 > radius and y1 - h1 > radius) or (-y0 - h1 > radius and -y1 - h1 > radius):
        return 0.0
    if (z0 - h2 > radius and z1 - h2 > radius) or (-z0 - h2 > radius and -z1 - h2 > radius):
        return 0.0
    m = _gmin(x0, y0, z0, x1, y1, z1, h0, h1, h2)
    if m <= 0.0:
        pen = radius - m
    elif m >= radius:  # distance >= m >= radius: apart (always so for radius 0)
        return 0.0
    else:
        dist = _outside_distance(x0, y0, z0, x1, y1, z1, h0, h1, h2)
        pen = radius - (max(m, dist))
    if pen > tol:
        return pen
    return 0.0


@njit(cache=True)
def segment_penetration_world(p0, p1, world_T_box, half, radius, rtol):
    """Penetration depth of one capsule p0-p1 (world, shape (3,)) into one box. njit-callable.

    Depths up to ``rtol * scale`` count as touching and give 0.0, ``scale`` being the largest
    of the box centre's and the end points' coordinates (inf-norm), the half extents and the
    radius.
    """
    if (p0[0] + p0[1] + p0[2] + p1[0] + p1[1] + p1[2]) * 0.0 != 0.0:
        return math.nan
    x0, y0, z0 = _to_local(world_T_box, p0[0], p0[1], p0[2])
    x1, y1, z1 = _to_local(world_T_box, p1[0], p1[1], p1[2])
    scale = _box_scale(world_T_box, half)
    s = _absmax3(p0[0], p0[1], p0[2])
    scale = max(scale, s)
    s = _absmax3(p1[0], p1[1], p1[2])
    scale = max(scale, s)
    scale = max(scale, radius)
    return _pair_penetration(x0, y0, z0, x1, y1, z1, half[0], half[1], half[2], radius,
                             rtol * scale)


@njit(cache=True, _nrt=False)
def skeleton_penetration_posture(points, boxes_T, boxes_half, radius, rtol):
    """Total penetration depth of one polyline into all boxes. njit-callable inner function.

    Parameters
    ----------
    points : float64 array, shape (P, 3)
        World positions of the polyline (skeleton) points of one posture.
    boxes_T : float64 array, shape (B, 4, 4)
        ``world_T_box`` of each box (rigid transforms: rotation and centre).
    boxes_half : float64 array, shape (B, 3)
        Half extents of each box.
    radius : float
        Capsule radius of the links (0 for the bare skeleton).
    rtol : float
        Touching tolerance relative to the coordinate scale (``boxes.TOUCH_RTOL``).

    Returns
    -------
    float
        ``sum over segments k and boxes b of max(0, radius - dist(segment k, box b))``,
        each term set to 0 when it is at most ``rtol * scale`` (touching); NaN when a point
        is not finite.
    """
    P = points.shape[0]
    if not _all_finite(points):
        return math.nan
    total = 0.0
    if P < 2:
        return total
    lo0, lo1, lo2, hi0, hi1, hi2 = _polyline_bounds(points)
    amax = max(_absmax3(lo0, lo1, lo2), _absmax3(hi0, hi1, hi2))
    for b in range(boxes_T.shape[0]):
        T = boxes_T[b]
        h0 = boxes_half[b, 0]
        h1 = boxes_half[b, 1]
        h2 = boxes_half[b, 2]
        bscale = _box_scale(T, boxes_half[b])
        bscale = max(bscale, radius)
        # A box that the whole polyline's bounding box misses by more than the radius and a
        # margin far above rounding (1e-8 of the scale) is farther than the radius from
        # every segment: each pair adds exactly 0.0, so skipping them keeps the sum's bits.
        if _box_misses(T, boxes_half[b], radius + 1e-8 * (1.0 + bscale + amax),
                       lo0, lo1, lo2, hi0, hi1, hi2):
            continue
        px, py, pz = _to_local(T, points[0, 0], points[0, 1], points[0, 2])
        pn = _absmax3(points[0, 0], points[0, 1], points[0, 2])
        for k in range(1, P):
            x, y, z = _to_local(T, points[k, 0], points[k, 1], points[k, 2])
            n = _absmax3(points[k, 0], points[k, 1], points[k, 2])
            scale = bscale
            scale = max(scale, pn)
            scale = max(scale, n)
            total += _pair_penetration(px, py, pz, x, y, z, h0, h1, h2, radius, rtol * scale)
            px, py, pz, pn = x, y, z, n
    return total


@njit(cache=True)
def skeleton_breakdown_posture(points, boxes_T, boxes_half, radius, rtol, out):
    """Per segment and box penetration depths of one polyline into ``out`` (P-1, B).

    All NaN when a point is not finite.
    """
    P = points.shape[0]
    if not _all_finite(points):
        out[:, :] = math.nan
        return
    if P < 2:
        return
    lo0, lo1, lo2, hi0, hi1, hi2 = _polyline_bounds(points)
    amax = max(_absmax3(lo0, lo1, lo2), _absmax3(hi0, hi1, hi2))
    for b in range(boxes_T.shape[0]):
        T = boxes_T[b]
        h0 = boxes_half[b, 0]
        h1 = boxes_half[b, 1]
        h2 = boxes_half[b, 2]
        bscale = _box_scale(T, boxes_half[b])
        bscale = max(bscale, radius)
        if _box_misses(T, boxes_half[b], radius + 1e-8 * (1.0 + bscale + amax),
                       lo0, lo1, lo2, hi0, hi1, hi2):  # as skeleton_penetration_posture
            out[:, b] = 0.0
            continue
        px, py, pz = _to_local(T, points[0, 0], points[0, 1], points[0, 2])
        pn = _absmax3(points[0, 0], points[0, 1], points[0, 2])
        for k in range(1, P):
            x, y, z = _to_local(T, points[k, 0], points[k, 1], points[k, 2])
            n = _absmax3(points[k, 0], points[k, 1], points[k, 2])
            scale = bscale
            scale = max(scale, pn)
            scale = max(scale, n)
            out[k - 1, b] = _pair_penetration(px, py, pz, x, y, z, h0, h1, h2, radius,
                                              rtol * scale)
            px, py, pz, pn = x, y, z, n


# ----------------------------------------------------------------------------- batches


@njit(cache=True)
def box_sdf_batch(points, world_T_box, half, out):
    """Signed distances of points (N, 3) to one box into out (N,)."""
    for n in range(points.shape[0]):
        x, y, z = _to_local(world_T_box, points[n, 0], points[n, 1], points[n, 2])
        out[n] = sdf_local(x, y, z, half[0], half[1], half[2])


@njit(cache=True)
def segment_distance_batch(p0, p1, world_T_box, half, out):
    """Segment-box signed distances for segments p0[n]-p1[n] (N, 3) into out (N,)."""
    for n in range(p0.shape[0]):
        x0, y0, z0 = _to_local(world_T_box, p0[n, 0], p0[n, 1], p0[n, 2])
        x1, y1, z1 = _to_local(world_T_box, p1[n, 0], p1[n, 1], p1[n, 2])
        out[n] = segment_box_distance_local(x0, y0, z0, x1, y1, z1, half[0], half[1], half[2])


@njit(cache=True)
def segment_penetration_batch(p0, p1, world_T_box, half, radius, rtol, out):
    """Capsule-box penetration depths for segments p0[n]-p1[n] (N, 3) into out (N,)."""
    for n in range(p0.shape[0]):
        out[n] = segment_penetration_world(p0[n], p1[n], world_T_box, half, radius, rtol)


@njit(cache=True)
def skeleton_penetration_batch(points, boxes_T, boxes_half, radius, rtol, out):
    """Total penetration of polylines points (N, P, 3) into the boxes, into out (N,)."""
    for n in range(points.shape[0]):
        out[n] = skeleton_penetration_posture(points[n], boxes_T, boxes_half, radius, rtol)


@njit(cache=True)
def skeleton_breakdown_batch(points, boxes_T, boxes_half, radius, rtol, out):
    """Per segment and box penetrations of polylines (N, P, 3) into out (N, P-1, B)."""
    for n in range(points.shape[0]):
        skeleton_breakdown_posture(points[n], boxes_T, boxes_half, radius, rtol, out[n])

