"""numba kernels: shapes placed by a posture's frames, pairwise penetration depths, scenes.

The public wrappers live in :mod:`modarm.geometry.collision`; the readable references in
:mod:`modarm.geometry.collide_ref`.

Penetration depth of a pair (what every term sums)
--------------------------------------------------
``pen = max(0, margin_A + margin_B - sd(core_A, core_B))`` with ``sd`` the cores' signed
distance (:mod:`modarm.geometry._gjk`: the distance when apart, minus the minimum
translation distance when they overlap); 0 when it is at most ``rtol * scale`` (touching).
It is continuous in the poses and, for spheres and capsules, exactly the minimum
translation distance of the thickened shapes. Closed forms replace GJK where they are exact:

* sphere/capsule against sphere/capsule: segment-segment distance (two segments' Minkowski
  difference is flat, so overlapping cores have depth 0: ``pen = rA + rB - dist``);
* sphere/capsule against a box: the obstacle term the design penalty has always used,
  ``r - min over the segment of the box's signed distance``
  (:func:`modarm.geometry._kernels._pair_penetration`, bit for bit: with radius 0 the
  robot's skeleton gives today's numbers). Inside the box this counts the depth of the
  segment's deepest point, not the translation that pushes the whole segment out.

Frames
------
A shape moves with D-H frame ``frame[s]`` of the posture (``frames[..., k, :, :]``, k = 0..n)
or is fixed in the world (``-1``). Per posture :func:`place` writes every shape's world frame,
end points, bounding box and size into a state record (arrays preallocated once).
"""

from __future__ import annotations

import math

import numpy as np

from modarm._jit import njit
from modarm.geometry import _kernels as _bk
from modarm.geometry._gjk import core_signed_distance, make_workspace
from modarm.geometry.shapes import BOX, CAPSULE, CONVEX, CYLINDER, SPHERE


@njit(cache=True)
def make_state(S):
    """Per-posture placement of S shapes: (W (S,4,4), A, B, LO, HI (S,3), size (S,))."""
    return (np.zeros((S, 4, 4)), np.zeros((S, 3)), np.zeros((S, 3)), np.zeros((S, 3)),
            np.zeros((S, 3)), np.zeros(S))


@njit(cache=True, inline="always", _nrt=False)
def _apply(F, x, y, z):
    return (F[0, 0] * x + F[0, 1] * y + F[0, 2] * z + F[0, 3],
            F[1, 0] * x + F[1, 1] * y + F[1, 2] * z + F[1, 3],
            F[2, 0] * x + F[2, 1] * y + F[2, 2] * z + F[2, 3])


@njit(cache=True, inline="always", _nrt=False)
def _point_world(frames, f, p0, p1, p2):
    if f < 0:
        return p0, p1, p2
    return _apply(frames[f], p0, p1, p2)


@njit(cache=True, _nrt=False)
def place(sh, frames, state):
    """Place every shape of ``sh`` (ShapeArrays) by the frames (n+1, 4, 4) of one posture.

    Returns False when a coordinate is not finite (the caller reports NaN).
    """
    W, A, B, LO, HI, SZ = state
    total = 0.0
    for s in range(sh.kind.shape[0]):
        k = sh.kind[s]
        prm = sh.params[s]
        m = sh.margin[s]
        if k == CAPSULE:
            if (s > 0 and sh.kind[s - 1] == CAPSULE and sh.frame[s] == sh.frame_b[s - 1]
                    and prm[1] == sh.params[s - 1, 4] and prm[2] == sh.params[s - 1, 5]
                    and prm[3] == sh.params[s - 1, 6]):
                ax, ay, az = B[s - 1, 0], B[s - 1, 1], B[s - 1, 2]  # a chain's shared point
            else:
                ax, ay, az = _point_world(frames, sh.frame[s], prm[1], prm[2], prm[3])
            bx, by, bz = _point_world(frames, sh.frame_b[s], prm[4], prm[5], prm[6])
            A[s, 0], A[s, 1], A[s, 2] = ax, ay, az
            B[s, 0], B[s, 1], B[s, 2] = bx, by, bz
            LO[s, 0] = min(ax, bx) - m
            LO[s, 1] = min(ay, by) - m
            LO[s, 2] = min(az, bz) - m
            HI[s, 0] = max(ax, bx) + m
            HI[s, 1] = max(ay, by) + m
            HI[s, 2] = max(az, bz) + m
            dx, dy, dz = bx - ax, by - ay, bz - az
            SZ[s] = max(m, 0.5 * math.sqrt(dx * dx + dy * dy + dz * dz))
            total += ax + ay + az + bx + by + bz
            continue
        f = sh.frame[s]
        L = sh.local_T[s]
        if f < 0:
            for i in range(4):
                for j in range(4):
                    W[s, i, j] = L[i, j]
        else:
            F = frames[f]
            for i in range(3):
                for j in range(4):
                    W[s, i, j] = F[i, 0] * L[0, j] + F[i, 1] * L[1, j] + F[i, 2] * L[2, j]
                W[s, i, 3] += F[i, 3]
            W[s, 3, 0] = 0.0
            W[s, 3, 1] = 0.0
            W[s, 3, 2] = 0.0
            W[s, 3, 3] = 1.0
        cx, cy, cz = W[s, 0, 3], W[s, 1, 3], W[s, 2, 3]
        A[s, 0], A[s, 1], A[s, 2] = cx, cy, cz
        B[s, 0], B[s, 1], B[s, 2] = cx, cy, cz
        if k == SPHERE:
            ex = ey = ez = m
            SZ[s] = m
        elif k == BOX:
            h0, h1, h2 = prm[0], prm[1], prm[2]
            ex = abs(W[s, 0, 0]) * h0 + abs(W[s, 0, 1]) * h1 + abs(W[s, 0, 2]) * h2
            ey = abs(W[s, 1, 0]) * h0 + abs(W[s, 1, 1]) * h1 + abs(W[s, 1, 2]) * h2
            ez = abs(W[s, 2, 0]) * h0 + abs(W[s, 2, 1]) * h1 + abs(W[s, 2, 2]) * h2
            SZ[s] = max(h0, max(h1, h2))
        elif k == CYLINDER:
            r, h = prm[0], prm[1]
            ux, uy, uz = W[s, 0, 2], W[s, 1, 2], W[s, 2, 2]
            ex = r * math.sqrt(max(0.0, 1.0 - ux * ux)) + h * abs(ux)
            ey = r * math.sqrt(max(0.0, 1.0 - uy * uy)) + h * abs(uy)
            ez = r * math.sqrt(max(0.0, 1.0 - uz * uz)) + h * abs(uz)
            SZ[s] = max(r, h)
        else:  # CONVEX: its local bounding box (centre prm[0:3], half prm[3:6])
            c0, c1, c2 = _apply(W[s], prm[0], prm[1], prm[2])
            cx, cy, cz = c0, c1, c2
            A[s, 0], A[s, 1], A[s, 2] = cx, cy, cz
            B[s, 0], B[s, 1], B[s, 2] = cx, cy, cz
            h0, h1, h2 = prm[3], prm[4], prm[5]
            ex = abs(W[s, 0, 0]) * h0 + abs(W[s, 0, 1]) * h1 + abs(W[s, 0, 2]) * h2
            ey = abs(W[s, 1, 0]) * h0 + abs(W[s, 1, 1]) * h1 + abs(W[s, 1, 2]) * h2
            ez = abs(W[s, 2, 0]) * h0 + abs(W[s, 2, 1]) * h1 + abs(W[s, 2, 2]) * h2
            SZ[s] = max(h0, max(h1, h2))
        LO[s, 0] = cx - ex
        LO[s, 1] = cy - ey
        LO[s, 2] = cz - ez
        HI[s, 0] = cx + ex
        HI[s, 1] = cy + ey
        HI[s, 2] = cz + ez
        total += W[s, 0, 0] + W[s, 1, 1] + W[s, 2, 2] + cx + cy + cz
    return total - total == 0.0


@njit(cache=True, inline="always", _nrt=False)
def _absmax3(x, y, z):
    return max(abs(x), max(abs(y), abs(z)))


@njit(cache=True, _nrt=False)
def segment_segment_distance(a, b, c, d):
    """Distance between segments a-b and c-d (world 3-vectors); Ericson, Sec. 5.1.9."""
    d1x, d1y, d1z = b[0] - a[0], b[1] - a[1], b[2] - a[2]
    d2x, d2y, d2z = d[0] - c[0], d[1] - c[1], d[2] - c[2]
    rx, ry, rz = a[0] - c[0], a[1] - c[1], a[2] - c[2]
    aa = d1x * d1x + d1y * d1y + d1z * d1z
    ee = d2x * d2x + d2y * d2y + d2z * d2z
    ff = d2x * rx + d2y * ry + d2z * rz
    tiny = 1e-300
    if aa <= tiny and ee <= tiny:
        s = 0.0
        t = 0.0
    elif aa <= tiny:
        s = 0.0
        t = min(1.0, max(0.0, ff / ee))
    else:
        cc = d1x * rx + d1y * ry + d1z * rz
        if ee <= tiny:
            t = 0.0
            s = min(1.0, max(0.0, -cc / aa))
        else:
            bb = d1x * d2x + d1y * d2y + d1z * d2z
            den = aa * ee - bb * bb
            if den > 1e-14 * aa * ee:
                s = min(1.0, max(0.0, (bb * ff - cc * ee) / den))
            else:  # parallel: any s; take 0 and let t and s be clamped below
                s = 0.0
            t = (bb * s + ff) / ee
            if t < 0.0:
                t = 0.0
                s = min(1.0, max(0.0, -cc / aa))
            elif t > 1.0:
                t = 1.0
                s = min(1.0, max(0.0, (bb - cc) / aa))
    px = rx + s * d1x - t * d2x
    py = ry + s * d1y - t * d2y
    pz = rz + s * d1z - t * d2z
    return math.sqrt(px * px + py * py + pz * pz)


@njit(cache=True, _nrt=False)
def pair_penetration(shA, i, stA, shB, j, stB, rtol, ws):
    """Penetration depth of shape i of ``shA`` (placed in state ``stA``) and shape j of
    ``shB`` (state ``stB``); 0.0 when apart or touching (module docstring)."""
    WA, AA, BA, _, _, SZA = stA
    WB, AB, BB, _, _, SZB = stB
    kA = shA.kind[i]
    kB = shB.kind[j]
    rA = shA.margin[i]
    rB = shB.margin[j]
    if kA <= CAPSULE and kB <= CAPSULE:
        scale = max(_absmax3(AA[i, 0], AA[i, 1], AA[i, 2]), _absmax3(BA[i, 0], BA[i, 1], BA[i, 2]))
        scale = max(scale, max(_absmax3(AB[j, 0], AB[j, 1], AB[j, 2]),
                               _absmax3(BB[j, 0], BB[j, 1], BB[j, 2])))
        scale = max(scale, max(rA, rB))
        pen = rA + rB - segment_segment_distance(AA[i], BA[i], AB[j], BB[j])
        return pen if pen > rtol * scale else 0.0
    if kA <= CAPSULE and kB == BOX:
        return _capsule_box(AA[i], BA[i], rA, WB[j], shB.params[j], rtol)
    if kB <= CAPSULE and kA == BOX:
        return _capsule_box(AB[j], BB[j], rB, WA[i], shA.params[i], rtol)
    scale = max(_absmax3(WA[i, 0, 3], WA[i, 1, 3], WA[i, 2, 3]),
                _absmax3(WB[j, 0, 3], WB[j, 1, 3], WB[j, 2, 3]))
    if kA == CAPSULE:
        scale = max(scale, max(_absmax3(AA[i, 0], AA[i, 1], AA[i, 2]),
                               _absmax3(BA[i, 0], BA[i, 1], BA[i, 2])))
    if kB == CAPSULE:
        scale = max(scale, max(_absmax3(AB[j, 0], AB[j, 1], AB[j, 2]),
                               _absmax3(BB[j, 0], BB[j, 1], BB[j, 2])))
    scale = max(scale, max(SZA[i], SZB[j]))
    tol = rtol * scale
    dx = 0.5 * (AA[i, 0] + BA[i, 0] - AB[j, 0] - BB[j, 0])
    dy = 0.5 * (AA[i, 1] + BA[i, 1] - AB[j, 1] - BB[j, 1])
    dz = 0.5 * (AA[i, 2] + BA[i, 2] - AB[j, 2] - BB[j, 2])
    sd, _ = core_signed_distance(
        kA, WA[i], shA.params[i], shA.verts, shA.vstart[i], shA.vcount[i], AA[i], BA[i],
        kB, WB[j], shB.params[j], shB.verts, shB.vstart[j], shB.vcount[j], AB[j], BB[j],
        dx, dy, dz, rA + rB + tol, scale, ws)
    pen = rA + rB - sd
    return pen if pen > tol else 0.0


@njit(cache=True, _nrt=False)
def _capsule_box(a, b, r, W, half, rtol):
    """The design penalty's capsule-box depth, with the same operations as
    :func:`modarm.geometry._kernels.skeleton_penetration_posture` (bit-identical)."""
    x0, y0, z0 = _bk._to_local(W, a[0], a[1], a[2])
    x1, y1, z1 = _bk._to_local(W, b[0], b[1], b[2])
    scale = _bk._box_scale(W, half)
    scale = max(scale, r)
    scale = max(scale, _bk._absmax3(a[0], a[1], a[2]))
    scale = max(scale, _bk._absmax3(b[0], b[1], b[2]))
    return _bk._pair_penetration(x0, y0, z0, x1, y1, z1, half[0], half[1], half[2], r,
                                 rtol * scale)


@njit(cache=True, inline="always", _nrt=False)
def aabb_overlap(LOA, HIA, i, LOB, HIB, j):
    """Whether the bounding boxes of shape i (A) and j (B) overlap (closed boxes)."""
    return not (LOA[i, 0] > HIB[j, 0] or LOB[j, 0] > HIA[i, 0] or LOA[i, 1] > HIB[j, 1]
                or LOB[j, 1] > HIA[i, 1] or LOA[i, 2] > HIB[j, 2] or LOB[j, 2] > HIA[i, 2])


# ------------------------------------------------------------------------------ scenes


@njit(cache=True, inline="always", _nrt=False)
def _obstacle_pass(rob, st, obs, sto, rtol, ws, out, store):
    """Sum over obstacles (outer) and robot shapes (inner: the skeleton kernel's order) of
    the pair depths; stored in out (R, O) when ``store``. Pairs whose bounding boxes do not
    overlap are skipped. Capsule-box pairs, the paper's links against its boxes, take a
    short path with scalar arguments and the box's scale computed once."""
    A, B, LO, HI = st[1], st[2], st[3], st[4]
    Wo, LOo, HIo = sto[0], sto[3], sto[4]
    total = 0.0
    # the bounding box of all robot shapes: an obstacle outside it meets none of them
    lo0 = lo1 = lo2 = math.inf
    hi0 = hi1 = hi2 = -math.inf
    for i in range(rob.kind.shape[0]):
        lo0 = min(lo0, LO[i, 0])
        lo1 = min(lo1, LO[i, 1])
        lo2 = min(lo2, LO[i, 2])
        hi0 = max(hi0, HI[i, 0])
        hi1 = max(hi1, HI[i, 1])
        hi2 = max(hi2, HI[i, 2])
    for j in range(obs.kind.shape[0]):
        if (lo0 > HIo[j, 0] or LOo[j, 0] > hi0 or lo1 > HIo[j, 1] or LOo[j, 1] > hi1
                or lo2 > HIo[j, 2] or LOo[j, 2] > hi2):
            if store:
                for i in range(rob.kind.shape[0]):
                    out[i, j] = 0.0
            continue
        is_box = obs.kind[j] == BOX
        W = Wo[j]
        h0, h1, h2 = obs.params[j, 0], obs.params[j, 1], obs.params[j, 2]
        bscale = 0.0
        if is_box:
            bscale = _bk._box_scale(W, obs.params[j])
        # the box frame's entries, for box coordinates R^T (p - c) as _kernels._to_local
        # computes them (same operations, same rounding)
        r00, r01, r02 = W[0, 0], W[0, 1], W[0, 2]
        r10, r11, r12 = W[1, 0], W[1, 1], W[1, 2]
        r20, r21, r22 = W[2, 0], W[2, 1], W[2, 2]
        c0, c1, c2 = W[0, 3], W[1, 3], W[2, 3]
        # the last capsule end in box coordinates: a chain of capsules (a skeleton) shares
        # its points, so each is transformed once per box, as the skeleton kernel does
        px = py = pz = wx = wy = wz = math.nan
        for i in range(rob.kind.shape[0]):
            p = 0.0
            if not aabb_overlap(LO, HI, i, LOo, HIo, j):
                # apart: the depth is 0 (a separated pair's depth is negative, and a
                # rounding-sized one is below the tolerance), so skip it; the next capsule
                # then transforms its first point itself, the same value bit for bit
                pass
            elif is_box and rob.kind[i] <= CAPSULE:
                r = rob.margin[i]
                if A[i, 0] == wx and A[i, 1] == wy and A[i, 2] == wz:
                    x0, y0, z0 = px, py, pz
                else:
                    x = A[i, 0] - c0
                    y = A[i, 1] - c1
                    z = A[i, 2] - c2
                    x0 = r00 * x + r10 * y + r20 * z
                    y0 = r01 * x + r11 * y + r21 * z
                    z0 = r02 * x + r12 * y + r22 * z
                x = B[i, 0] - c0
                y = B[i, 1] - c1
                z = B[i, 2] - c2
                x1 = r00 * x + r10 * y + r20 * z
                y1 = r01 * x + r11 * y + r21 * z
                z1 = r02 * x + r12 * y + r22 * z
                px, py, pz = x1, y1, z1
                wx, wy, wz = B[i, 0], B[i, 1], B[i, 2]
                p = _bk._pair_penetration(x0, y0, z0, x1, y1, z1, h0, h1, h2, r, 0.0)
                if p > 0.0:  # the touching tolerance's scale, only where it matters
                    scale = max(bscale, r)
                    scale = max(scale, _absmax3(A[i, 0], A[i, 1], A[i, 2]))
                    scale = max(scale, _absmax3(B[i, 0], B[i, 1], B[i, 2]))
                    if not p > rtol * scale:
                        p = 0.0
            else:
                p = pair_penetration(rob, i, st, obs, j, sto, rtol, ws)
            if store:
                out[i, j] = p
            total += p
    return total


@njit(cache=True, _nrt=False)
def obstacle_terms(rob, st, obs, sto, rtol, ws, out):
    """Penetration of each robot shape into each primitive obstacle, into out (R, O);
    returns the sum (obstacles outer, shapes inner: the skeleton kernel's order)."""
    return _obstacle_pass(rob, st, obs, sto, rtol, ws, out, True)


@njit(cache=True, inline="always", _nrt=False)
def obstacle_total(rob, st, obs, sto, rtol, ws):
    """Sum of :func:`obstacle_terms` without storing them."""
    return _obstacle_pass(rob, st, obs, sto, rtol, ws, st[3], False)


@njit(cache=True, _nrt=False)
def self_terms(rob, st, pairs, rtol, ws, out):
    """Penetration of each listed pair of robot shapes (K, 2), into out (K,); returns the sum."""
    LO, HI = st[3], st[4]
    total = 0.0
    for k in range(pairs.shape[0]):
        i = pairs[k, 0]
        j = pairs[k, 1]
        p = 0.0
        if aabb_overlap(LO, HI, i, LO, HI, j):
            p = pair_penetration(rob, i, st, rob, j, st, rtol, ws)
        out[k] = p
        total += p
    return total


@njit(cache=True, _nrt=False)
def self_total(rob, st, pairs, rtol, ws):
    """Sum of :func:`self_terms` without storing them."""
    LO, HI = st[3], st[4]
    total = 0.0
    for k in range(pairs.shape[0]):
        i = pairs[k, 0]
        j = pairs[k, 1]
        if aabb_overlap(LO, HI, i, LO, HI, j):
            total += pair_penetration(rob, i, st, rob, j, st, rtol, ws)
    return total


@njit(cache=True)
def world_state(obs):
    """Placement of world-fixed shapes (computed once per scene)."""
    st = make_state(obs.kind.shape[0])
    place(obs, np.zeros((1, 4, 4)), st)
    return st


@njit(cache=True)
def pairs_batch(shA, shB, framesA, framesB, i_idx, j_idx, rtol, out):
    """Penetration of pairs (shA[i_idx[k]], shB[j_idx[k]]) at postures n: out (N, K)."""
    stA = make_state(shA.kind.shape[0])
    stB = make_state(shB.kind.shape[0])
    ws = make_workspace()
    for n in range(framesA.shape[0]):
        okA = place(shA, framesA[n], stA)
        okB = place(shB, framesB[n], stB)
        for k in range(i_idx.shape[0]):
            if not (okA and okB):
                out[n, k] = math.nan
            else:
                out[n, k] = pair_penetration(shA, i_idx[k], stA, shB, j_idx[k], stB, rtol, ws)


@njit(cache=True)
def signed_distance_batch(shA, shB, framesA, framesB, i_idx, j_idx, out):
    """Signed distance (with margins) of pairs (shA[i], shB[j]) at postures n: out (N, K).

    Always through GJK/EPA (no closed forms, no touching tolerance): for tests and pictures.
    """
    stA = make_state(shA.kind.shape[0])
    stB = make_state(shB.kind.shape[0])
    ws = make_workspace()
    for n in range(framesA.shape[0]):
        place(shA, framesA[n], stA)
        place(shB, framesB[n], stB)
        WA, AA, BA, _, _, SZA = stA
        WB, AB, BB, _, _, SZB = stB
        for k in range(i_idx.shape[0]):
            i = i_idx[k]
            j = j_idx[k]
            scale = max(max(_absmax3(AA[i, 0], AA[i, 1], AA[i, 2]),
                            _absmax3(BA[i, 0], BA[i, 1], BA[i, 2])),
                        max(_absmax3(AB[j, 0], AB[j, 1], AB[j, 2]),
                            _absmax3(BB[j, 0], BB[j, 1], BB[j, 2])))
            scale = max(scale, max(SZA[i], SZB[j]))
            scale = max(scale, 1e-300)
            dx = 0.5 * (AA[i, 0] + BA[i, 0] - AB[j, 0] - BB[j, 0])
            dy = 0.5 * (AA[i, 1] + BA[i, 1] - AB[j, 1] - BB[j, 1])
            dz = 0.5 * (AA[i, 2] + BA[i, 2] - AB[j, 2] - BB[j, 2])
            sd, _ = core_signed_distance(
                shA.kind[i], WA[i], shA.params[i], shA.verts, shA.vstart[i], shA.vcount[i],
                AA[i], BA[i], shB.kind[j], WB[j], shB.params[j], shB.verts, shB.vstart[j],
                shB.vcount[j], AB[j], BB[j], dx, dy, dz, math.inf, scale, ws)
            out[n, k] = sd - shA.margin[i] - shB.margin[j]


_ = CONVEX, CYLINDER  # kinds dispatched through GJK
