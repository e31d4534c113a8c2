"""numba kernels of the motion checks: skeleton clearance and certified joint-space segments.

The readable references are :meth:`modarm.motion.collision.Scene.clearance` (NumPy, exact
distances per shape) and :meth:`modarm.motion.robot.Skeleton.points` (the reference FK); the
tests compare the two. Shapes are encoded as arrays: ``kind`` (S,) with :data:`BOX`,
:data:`SPHERE`, :data:`CAPSULE`, :data:`CYLINDER`; ``T`` (S, 4, 4) their frames; ``dims``
(S, 3): box half extents, sphere ``(r, 0, 0)``, capsule and cylinder ``(r, half length, 0)``.
The chain: ``params`` (n, 4) = ``d, a, alpha, theta_offset``, ``prismatic`` (n,), ``base``
(4, 4); the skeleton ``frame`` (P,), ``local`` (P, 3).
"""

from __future__ import annotations

import math

import numpy as np

from modarm._jit import njit
from modarm.geometry._kernels import _to_local, segment_box_distance_local

BOX, SPHERE, CAPSULE, CYLINDER = 0, 1, 2, 3
_GOLDEN = (math.sqrt(5.0) - 1.0) / 2.0


@njit(cache=True)
def skeleton_points(params, prismatic, base, frame, local, q, F, pts):
    """World skeleton points of posture q (n,) into pts (P, 3); F (n+1, 4, 4) scratch."""
    n = params.shape[0]
    for r in range(4):
        for c in range(4):
            F[0, r, c] = base[r, c]
    for i in range(n):
        d = params[i, 0]
        a = params[i, 1]
        al = params[i, 2]
        th = params[i, 3]
        if prismatic[i]:
            d += q[i]
        else:
            th += q[i]
        ct, st = math.cos(th), math.sin(th)
        ca, sa = math.cos(al), math.sin(al)
        # A = [[ct, -st ca, st sa, a ct], [st, ct ca, -ct sa, a st], [0, sa, ca, d], [0,0,0,1]]
        for r in range(3):
            f0, f1, f2, f3 = F[i, r, 0], F[i, r, 1], F[i, r, 2], F[i, r, 3]
            F[i + 1, r, 0] = f0 * ct + f1 * st
            F[i + 1, r, 1] = -f0 * st * ca + f1 * ct * ca + f2 * sa
            F[i + 1, r, 2] = f0 * st * sa - f1 * ct * sa + f2 * ca
            F[i + 1, r, 3] = f0 * a * ct + f1 * a * st + f2 * d + f3
        F[i + 1, 3, 0] = 0.0
        F[i + 1, 3, 1] = 0.0
        F[i + 1, 3, 2] = 0.0
        F[i + 1, 3, 3] = 1.0
    for k in range(frame.shape[0]):
        f = frame[k]
        x, y, z = local[k, 0], local[k, 1], local[k, 2]
        for r in range(3):
            pts[k, r] = F[f, r, 0] * x + F[f, r, 1] * y + F[f, r, 2] * z + F[f, r, 3]


@njit(cache=True)
def _seg_point(a0, a1, a2, b0, b1, b2, c0, c1, c2):
    d0, d1, d2 = b0 - a0, b1 - a1, b2 - a2
    dd = d0 * d0 + d1 * d1 + d2 * d2
    t = 0.0
    if dd > 0.0:
        t = ((c0 - a0) * d0 + (c1 - a1) * d1 + (c2 - a2) * d2) / dd
        t = min(1.0, max(0.0, t))
    x, y, z = a0 + t * d0 - c0, a1 + t * d1 - c1, a2 + t * d2 - c2
    return math.sqrt(x * x + y * y + z * z)


@njit(cache=True)
def _seg_seg(p0, p1, p2, q0, q1, q2, r0, r1, r2, s0, s1, s2):
    """Distance between segments p-q and r-s (Ericson 5.1.9, clamped)."""
    d10, d11, d12 = q0 - p0, q1 - p1, q2 - p2
    d20, d21, d22 = s0 - r0, s1 - r1, s2 - r2
    w0, w1, w2 = p0 - r0, p1 - r1, p2 - r2
    a = d10 * d10 + d11 * d11 + d12 * d12
    e = d20 * d20 + d21 * d21 + d22 * d22
    f = d20 * w0 + d21 * w1 + d22 * w2
    if a <= 0.0 and e <= 0.0:
        return math.sqrt(w0 * w0 + w1 * w1 + w2 * w2)
    if a <= 0.0:
        s = 0.0
        t = min(1.0, max(0.0, f / e))
    else:
        c = d10 * w0 + d11 * w1 + d12 * w2
        if e <= 0.0:
            t = 0.0
            s = min(1.0, max(0.0, -c / a))
        else:
            b = d10 * d20 + d11 * d21 + d12 * d22
            den = a * e - b * b
            s = min(1.0, max(0.0, (b * f - c * e) / den)) if den > 1e-300 * a * e else 0.0
            t = (b * s + f) / e
            if t < 0.0:
                t = 0.0
                s = min(1.0, max(0.0, -c / a))
            elif t > 1.0:
                t = 1.0
                s = min(1.0, max(0.0, (b - c) / a))
    x = p0 + d10 * s - (r0 + d20 * t)
    y = p1 + d11 * s - (r1 + d21 * t)
    z = p2 + d12 * s - (r2 + d22 * t)
    return math.sqrt(x * x + y * y + z * z)


@njit(cache=True)
def _cyl_sdf(x, y, z, r, h):
    dr = math.sqrt(x * x + y * y) - r
    dz = abs(z) - h
    o0, o1 = max(dr, 0.0), max(dz, 0.0)
    return math.sqrt(o0 * o0 + o1 * o1) + min(max(dr, dz), 0.0)


@njit(cache=True)
def _seg_cyl(a0, a1, a2, b0, b1, b2, r, h):
    d0, d1, d2 = b0 - a0, b1 - a1, b2 - a2
    lo, hi = 0.0, 1.0
    x1 = hi - _GOLDEN * (hi - lo)
    x2 = lo + _GOLDEN * (hi - lo)
    f1 = _cyl_sdf(a0 + x1 * d0, a1 + x1 * d1, a2 + x1 * d2, r, h)
    f2 = _cyl_sdf(a0 + x2 * d0, a1 + x2 * d1, a2 + x2 * d2, r, h)
    for _ in range(60):
        if f1 < f2:
            hi = x2
            x2, f2 = x1, f1
            x1 = hi - _GOLDEN * (hi - lo)
            f1 = _cyl_sdf(a0 + x1 * d0, a1 + x1 * d1, a2 + x1 * d2, r, h)
        else:
            lo = x1
            x1, f1 = x2, f2
            x2 = lo + _GOLDEN * (hi - lo)
            f2 = _cyl_sdf(a0 + x2 * d0, a1 + x2 * d1, a2 + x2 * d2, r, h)
    m = min(f1, f2)
    m = min(m, _cyl_sdf(a0, a1, a2, r, h))
    return min(m, _cyl_sdf(b0, b1, b2, r, h))


@njit(cache=True)
def clearance_points(pts, kind, T, dims, radius):
    """Clearance of one skeleton polyline pts (P, 3) (+inf without obstacles or segments)."""
    best = np.inf
    for s in range(kind.shape[0]):
        Ts = T[s]
        for k in range(pts.shape[0] - 1):
            a0, a1, a2 = _to_local(Ts, pts[k, 0], pts[k, 1], pts[k, 2])
            b0, b1, b2 = _to_local(Ts, pts[k + 1, 0], pts[k + 1, 1], pts[k + 1, 2])
            if kind[s] == BOX:
                d = segment_box_distance_local(a0, a1, a2, b0, b1, b2, dims[s, 0], dims[s, 1],
                                               dims[s, 2])
            elif kind[s] == SPHERE:
                d = _seg_point(a0, a1, a2, b0, b1, b2, 0.0, 0.0, 0.0) - dims[s, 0]
            elif kind[s] == CAPSULE:
                h = dims[s, 1]
                d = _seg_seg(a0, a1, a2, b0, b1, b2, 0.0, 0.0, -h, 0.0, 0.0, h) - dims[s, 0]
            else:
                d = _seg_cyl(a0, a1, a2, b0, b1, b2, dims[s, 0], dims[s, 1])
            best = min(best, d)
    return best - radius


@njit(cache=True)
def clearance_batch(params, prismatic, base, frame, local, kind, T, dims, radius, Q, out):
    """Clearance of postures Q (N, n) into out (N,)."""
    n = params.shape[0]
    F = np.empty((n + 1, 4, 4))
    pts = np.empty((frame.shape[0], 3))
    for i in range(Q.shape[0]):
        skeleton_points(params, prismatic, base, frame, local, Q[i], F, pts)
        out[i] = clearance_points(pts, kind, T, dims, radius)


@njit(cache=True)
def segment_free(params, prismatic, base, frame, local, kind, T, dims, radius, arms, qa, qb,
                 ca, cb, tol, eps, budget):
    """Is every posture of the segment qa -> qb collision free? (see PathChecker).

    Depth-first over sub-segments ``[u0, u1]`` of the segment: certified when
    ``c0 + c1 > B (u1 - u0)`` (B the motion bound of the whole segment), accepted when
    ``B (u1 - u0) <= eps``; any clearance below ``-tol`` is a collision.

    Returns
    -------
    (status, evaluations) : (int, int)
        1 free, 0 collides, -1 undecided within ``budget`` clearance evaluations.
    """
    n = params.shape[0]
    if ca < -tol or cb < -tol:
        return 0, 0
    B = 0.0
    for j in range(n):
        B += arms[j] * abs(qb[j] - qa[j])
    F = np.empty((n + 1, 4, 4))
    pts = np.empty((frame.shape[0], 3))
    q = np.empty(n)
    cap = 256
    su0 = np.empty(cap)
    su1 = np.empty(cap)
    sc0 = np.empty(cap)
    sc1 = np.empty(cap)
    top = 0
    su0[0], su1[0], sc0[0], sc1[0] = 0.0, 1.0, ca, cb
    top = 1
    evals = 0
    while top > 0:
        top -= 1
        u0, u1, c0, c1 = su0[top], su1[top], sc0[top], sc1[top]
        length = B * (u1 - u0)
        if c0 + c1 > length or length <= eps:
            continue
        if evals >= budget or top + 2 > cap:
            return -1, evals
        um = 0.5 * (u0 + u1)
        for j in range(n):
            q[j] = qa[j] + um * (qb[j] - qa[j])
        skeleton_points(params, prismatic, base, frame, local, q, F, pts)
        cm = clearance_points(pts, kind, T, dims, radius)
        evals += 1
        if cm < -tol:
            return 0, evals
        su0[top], su1[top], sc0[top], sc1[top] = um, u1, cm, c1
        top += 1
        su0[top], su1[top], sc0[top], sc1[top] = u0, um, c0, cm
        top += 1
    return 1, evals
