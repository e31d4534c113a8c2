"""numba kernels: a convex shape against triangle mesh obstacles (:mod:`modarm.geometry.mesh`).

Penetration of a shape (core K, margin r) into one mesh obstacle
------------------------------------------------------------------
For each component c of the mesh whose bounding box meets the shape's:

* **crossing**: ``max over triangles t of r - sd(K, t)`` (through the component's BVH,
  over the triangles the shape overlaps; closed forms for points, segments, boxes and
  cylinders, GJK/EPA for convex pieces). This is the minimum translation that frees the
  shape from that one triangle: continuous, 0 when the shape only touches the surface.
* **inside** (closed components only): ``max over probe points v of the shape inside c of
  r + dist(v, surface of c)``. The probes are the shape's corners, centre and extreme
  points (box: centre and 8 corners; capsule: ends and middle; cylinder: centre, cap
  centres, 4 rim points per cap; convex piece: centre and its 14 support points along the
  axes and diagonals). This grows with depth where the crossing term, being the freeing
  translation of a single triangle, would not (a box sunk past half its height into a face)
  and it is what catches a shape wholly inside, which crosses no triangle. When the shape
  crosses no triangle it is wholly inside or wholly outside; one ray test decides.

The component's value is the larger of the two; the obstacle's is the largest over its
components; 0 when at most ``rtol * scale`` (touching). Both terms are continuous in the
shape's pose, so the sum is too: the crossing term vanishes exactly when the shape leaves
contact with the surface, where the inside term of the probes that entered takes over.

Inside tests: ray parity through the BVH along a fixed skew direction; a ray that passes
within 1e-9 (barycentric) of an edge or vertex is cast again along another direction, and
after three such rays the exact generalized winding number decides.
"""

from __future__ import annotations

import math

import numpy as np

from modarm._jit import njit
from modarm.geometry._collide import segment_segment_distance as _segseg
from modarm.geometry._gjk import core_signed_distance, gjk, support
from modarm.geometry.shapes import BOX, CAPSULE, CONVEX, CYLINDER, SPHERE, TRIANGLE

STACK = 256
#: triangles whose cores overlap the shape's, kept for EPA after the cheaper terms
MAX_CAND = 256
#: triangles a shape meets, kept to bound its probes' depths
MAX_MET = 16
#: offsets in the scratch of make_stack: met triangles, then the candidates' sort keys
MET0 = STACK + MAX_CAND
KEY0 = MET0 + MAX_MET
#: directions of the inside-test rays (skew to the axes, so that axis-aligned meshes do not
#: put rays through their edges)
RAYS = np.array([[0.5773502691896258 + 0.0123, 0.5773502691896258 - 0.0456,
                  0.5773502691896258 + 0.0789],
                 [-0.2891, 0.8377, -0.4634],
                 [0.7071, -0.1234, -0.6963]])
RAYS = RAYS / np.sqrt((RAYS ** 2).sum(axis=1))[:, None]


@njit(cache=True)
def make_stack():
    """Scratch: a stack of BVH node indices (STACK), a list of triangles (MAX_CAND), the
    triangles a shape meets (MAX_MET), the sort keys of the list (MAX_CAND)."""
    return np.zeros(KEY0 + MAX_CAND, np.int64)


@njit(cache=True, inline="always", _nrt=False)
def _box_overlap(lo, hi, i, LO, HI, j, pad):
    return not (lo[i, 0] > HI[j, 0] + pad or LO[j, 0] > hi[i, 0] + pad
                or lo[i, 1] > HI[j, 1] + pad or LO[j, 1] > hi[i, 1] + pad
                or lo[i, 2] > HI[j, 2] + pad or LO[j, 2] > hi[i, 2] + pad)


@njit(cache=True, _nrt=False)
def point_triangle_dist2(px, py, pz, t):
    """Squared distance from p to triangle t (3, 3) (Ericson, Sec. 5.1.5)."""
    ax, ay, az = t[0, 0], t[0, 1], t[0, 2]
    abx, aby, abz = t[1, 0] - ax, t[1, 1] - ay, t[1, 2] - az
    acx, acy, acz = t[2, 0] - ax, t[2, 1] - ay, t[2, 2] - az
    apx, apy, apz = px - ax, py - ay, pz - az
    d1 = abx * apx + aby * apy + abz * apz
    d2 = acx * apx + acy * apy + acz * apz
    if d1 <= 0.0 and d2 <= 0.0:
        qx, qy, qz = ax, ay, az
    else:
        bpx, bpy, bpz = px - t[1, 0], py - t[1, 1], pz - t[1, 2]
        d3 = abx * bpx + aby * bpy + abz * bpz
        d4 = acx * bpx + acy * bpy + acz * bpz
        cpx, cpy, cpz = px - t[2, 0], py - t[2, 1], pz - t[2, 2]
        d5 = abx * cpx + aby * cpy + abz * cpz
        d6 = acx * cpx + acy * cpy + acz * cpz
        vc = d1 * d4 - d3 * d2
        vb = d5 * d2 - d1 * d6
        va = d3 * d6 - d5 * d4
        if d3 >= 0.0 and d4 <= d3:
            qx, qy, qz = t[1, 0], t[1, 1], t[1, 2]
        elif vc <= 0.0 and d1 >= 0.0 and d3 <= 0.0:
            v = d1 / (d1 - d3)
            qx, qy, qz = ax + v * abx, ay + v * aby, az + v * abz
        elif d6 >= 0.0 and d5 <= d6:
            qx, qy, qz = t[2, 0], t[2, 1], t[2, 2]
        elif vb <= 0.0 and d2 >= 0.0 and d6 <= 0.0:
            w = d2 / (d2 - d6)
            qx, qy, qz = ax + w * acx, ay + w * acy, az + w * acz
        elif va <= 0.0 and (d4 - d3) >= 0.0 and (d5 - d6) >= 0.0:
            w = (d4 - d3) / ((d4 - d3) + (d5 - d6))
            qx = t[1, 0] + w * (t[2, 0] - t[1, 0])
            qy = t[1, 1] + w * (t[2, 1] - t[1, 1])
            qz = t[1, 2] + w * (t[2, 2] - t[1, 2])
        else:
            den = va + vb + vc
            if den > 0.0:
                v = vb / den
                w = vc / den
            else:  # degenerate triangle
                v = 0.0
                w = 0.0
            qx = ax + abx * v + acx * w
            qy = ay + aby * v + acy * w
            qz = az + abz * v + acz * w
    dx, dy, dz = px - qx, py - qy, pz - qz
    return dx * dx + dy * dy + dz * dz


@njit(cache=True, inline="always", _nrt=False)
def _box_dist2(lo, hi, k, px, py, pz):
    dx = max(lo[k, 0] - px, 0.0, px - hi[k, 0])
    dy = max(lo[k, 1] - py, 0.0, py - hi[k, 1])
    dz = max(lo[k, 2] - pz, 0.0, pz - hi[k, 2])
    return dx * dx + dy * dy + dz * dz


@njit(cache=True, _nrt=False)
def nearest_dist2(mesh, c, px, py, pz, stack, bound2=math.inf):
    """Squared distance from p to the surface of component c (BVH branch and bound);
    ``bound2`` (a known upper bound, e.g. the squared distance to one triangle) prunes."""
    best = bound2
    top = 0
    stack[0] = mesh.comp_root[c]
    top = 1
    while top > 0:
        top -= 1
        k = stack[top]
        if _box_dist2(mesh.node_lo, mesh.node_hi, k, px, py, pz) >= best:
            continue
        if mesh.node_count[k] > 0:
            for t in range(mesh.node_start[k], mesh.node_start[k] + mesh.node_count[k]):
                d = point_triangle_dist2(px, py, pz, mesh.tri[t])
                best = min(best, d)
            continue
        le = mesh.node_left[k]
        ri = mesh.node_right[k]
        dl = _box_dist2(mesh.node_lo, mesh.node_hi, le, px, py, pz)
        dr = _box_dist2(mesh.node_lo, mesh.node_hi, ri, px, py, pz)
        if top + 2 > STACK:
            # cannot happen for trees of depth < STACK / 2; fall back to the children in turn
            continue
        if dl < dr:  # nearer child on top
            stack[top] = ri
            stack[top + 1] = le
        else:
            stack[top] = le
            stack[top + 1] = ri
        top += 2
    return best


@njit(cache=True, inline="always", _nrt=False)
def _ray_box(lo, hi, k, px, py, pz, ix, iy, iz):
    """Whether the ray p + s d (s >= 0, inverse direction i) meets node k's box."""
    t1 = (lo[k, 0] - px) * ix
    t2 = (hi[k, 0] - px) * ix
    tmin = min(t1, t2)
    tmax = max(t1, t2)
    t1 = (lo[k, 1] - py) * iy
    t2 = (hi[k, 1] - py) * iy
    tmin = max(tmin, min(t1, t2))
    tmax = min(tmax, max(t1, t2))
    t1 = (lo[k, 2] - pz) * iz
    t2 = (hi[k, 2] - pz) * iz
    tmin = max(tmin, min(t1, t2))
    tmax = min(tmax, max(t1, t2))
    return tmax >= max(tmin, 0.0)


@njit(cache=True, _nrt=False)
def _ray_parity(mesh, c, px, py, pz, dx, dy, dz, stack):
    """Crossings of the ray p + s d with component c: (count, ambiguous)."""
    ix, iy, iz = 1.0 / dx, 1.0 / dy, 1.0 / dz
    hits = 0
    top = 1
    stack[0] = mesh.comp_root[c]
    while top > 0:
        top -= 1
        k = stack[top]
        if not _ray_box(mesh.node_lo, mesh.node_hi, k, px, py, pz, ix, iy, iz):
            continue
        if mesh.node_count[k] > 0:
            for t in range(mesh.node_start[k], mesh.node_start[k] + mesh.node_count[k]):
                T = mesh.tri[t]
                e1x, e1y, e1z = T[1, 0] - T[0, 0], T[1, 1] - T[0, 1], T[1, 2] - T[0, 2]
                e2x, e2y, e2z = T[2, 0] - T[0, 0], T[2, 1] - T[0, 1], T[2, 2] - T[0, 2]
                hx, hy, hz = dy * e2z - dz * e2y, dz * e2x - dx * e2z, dx * e2y - dy * e2x
                det = e1x * hx + e1y * hy + e1z * hz
                scale = (abs(e1x) + abs(e1y) + abs(e1z)) * (abs(e2x) + abs(e2y) + abs(e2z))
                if abs(det) <= 1e-12 * scale:
                    continue  # ray parallel to the triangle's plane: it cannot cross it
                inv = 1.0 / det
                sx, sy, sz = px - T[0, 0], py - T[0, 1], pz - T[0, 2]
                u = (sx * hx + sy * hy + sz * hz) * inv
                if u < -1e-9 or u > 1.0 + 1e-9:
                    continue
                qx, qy, qz = sy * e1z - sz * e1y, sz * e1x - sx * e1z, sx * e1y - sy * e1x
                v = (dx * qx + dy * qy + dz * qz) * inv
                if v < -1e-9 or u + v > 1.0 + 1e-9:
                    continue
                s = (e2x * qx + e2y * qy + e2z * qz) * inv
                tscale = abs(sx) + abs(sy) + abs(sz) + math.sqrt(scale)
                if abs(s) <= 1e-12 * tscale:
                    return hits, True  # p on the surface (to rounding)
                if s < 0.0:
                    continue
                if u < 1e-9 or v < 1e-9 or u + v > 1.0 - 1e-9:
                    return hits, True  # through an edge or vertex: cast another ray
                hits += 1
            continue
        if top + 2 <= STACK:
            stack[top] = mesh.node_left[k]
            stack[top + 1] = mesh.node_right[k]
            top += 2
    return hits, False


@njit(cache=True, _nrt=False)
def winding_number(mesh, c, px, py, pz):
    """Generalized winding number of component c at p (solid angles; Van Oosterom-Strackee)."""
    w = 0.0
    for t in range(mesh.comp_tstart[c], mesh.comp_tstart[c] + mesh.comp_tcount[c]):
        T = mesh.tri[t]
        ax, ay, az = T[0, 0] - px, T[0, 1] - py, T[0, 2] - pz
        bx, by, bz = T[1, 0] - px, T[1, 1] - py, T[1, 2] - pz
        cx, cy, cz = T[2, 0] - px, T[2, 1] - py, T[2, 2] - pz
        la = math.sqrt(ax * ax + ay * ay + az * az)
        lb = math.sqrt(bx * bx + by * by + bz * bz)
        lc = math.sqrt(cx * cx + cy * cy + cz * cz)
        det = (ax * (by * cz - bz * cy) - ay * (bx * cz - bz * cx) + az * (bx * cy - by * cx))
        den = (la * lb * lc + (ax * bx + ay * by + az * bz) * lc
               + (bx * cx + by * cy + bz * cz) * la + (cx * ax + cy * ay + cz * az) * lb)
        w += 2.0 * math.atan2(det, den)
    return w / (4.0 * math.pi)


@njit(cache=True, _nrt=False)
def inside(mesh, c, px, py, pz, stack):
    """Whether p is inside closed component c (ray parity, winding number when in doubt)."""
    for r in range(RAYS.shape[0]):
        hits, ambiguous = _ray_parity(mesh, c, px, py, pz, RAYS[r, 0], RAYS[r, 1],
                                      RAYS[r, 2], stack)
        if not ambiguous:
            return hits % 2 == 1
    return winding_number(mesh, c, px, py, pz) > 0.5


@njit(cache=True, _nrt=False)
def segment_triangle_distance(a, b, T):
    """Distance between segment a-b and triangle T (3, 3) (0 when they meet)."""
    e1x, e1y, e1z = T[1, 0] - T[0, 0], T[1, 1] - T[0, 1], T[1, 2] - T[0, 2]
    e2x, e2y, e2z = T[2, 0] - T[0, 0], T[2, 1] - T[0, 1], T[2, 2] - T[0, 2]
    nx, ny, nz = e1y * e2z - e1z * e2y, e1z * e2x - e1x * e2z, e1x * e2y - e1y * e2x
    da = nx * (a[0] - T[0, 0]) + ny * (a[1] - T[0, 1]) + nz * (a[2] - T[0, 2])
    db = nx * (b[0] - T[0, 0]) + ny * (b[1] - T[0, 1]) + nz * (b[2] - T[0, 2])
    if da * db <= 0.0 and da != db:  # the segment meets the plane: inside the triangle?
        t = da / (da - db)
        px = a[0] + t * (b[0] - a[0]) - T[0, 0]
        py = a[1] + t * (b[1] - a[1]) - T[0, 1]
        pz = a[2] + t * (b[2] - a[2]) - T[0, 2]
        d11 = e1x * e1x + e1y * e1y + e1z * e1z
        d12 = e1x * e2x + e1y * e2y + e1z * e2z
        d22 = e2x * e2x + e2y * e2y + e2z * e2z
        p1 = px * e1x + py * e1y + pz * e1z
        p2 = px * e2x + py * e2y + pz * e2z
        den = d11 * d22 - d12 * d12
        if den > 0.0:
            u = (d22 * p1 - d12 * p2) / den
            v = (d11 * p2 - d12 * p1) / den
            if u >= 0.0 and v >= 0.0 and u + v <= 1.0:
                return 0.0
    best = point_triangle_dist2(a[0], a[1], a[2], T)
    best = min(best, point_triangle_dist2(b[0], b[1], b[2], T))
    best = math.sqrt(best)
    best = min(best, _segseg(a, b, T[0], T[1]))
    best = min(best, _segseg(a, b, T[1], T[2]))
    best = min(best, _segseg(a, b, T[2], T[0]))
    return best


@njit(cache=True, inline="always", _nrt=False)
def _tri_extent(T, ux, uy, uz):
    """(min, max) of u . x over the triangle's vertices."""
    a = ux * T[0, 0] + uy * T[0, 1] + uz * T[0, 2]
    b = ux * T[1, 0] + uy * T[1, 1] + uz * T[1, 2]
    c = ux * T[2, 0] + uy * T[2, 1] + uz * T[2, 2]
    return min(a, min(b, c)), max(a, max(b, c))


@njit(cache=True, inline="always", _nrt=False)
def _overlap(lo1, hi1, lo2, hi2, nn):
    """Overlap of two intervals along an axis of squared length nn (< 0: a gap)."""
    return min(hi1 - lo2, hi2 - lo1) / math.sqrt(nn)


@njit(cache=True, _nrt=False)
def segment_triangle_mtd(a, b, T):
    """Minimum translation separating segment a-b from triangle T, when they meet.

    The Minkowski difference of a segment and a triangle is a prism whose faces are normal
    to the triangle's normal and to ``(b - a) x edge`` for each edge: the depth is the
    smallest overlap along those four axes (0 when the segment lies in the plane).
    """
    e1x, e1y, e1z = T[1, 0] - T[0, 0], T[1, 1] - T[0, 1], T[1, 2] - T[0, 2]
    e2x, e2y, e2z = T[2, 0] - T[0, 0], T[2, 1] - T[0, 1], T[2, 2] - T[0, 2]
    nx, ny, nz = e1y * e2z - e1z * e2y, e1z * e2x - e1x * e2z, e1x * e2y - e1y * e2x
    nn = nx * nx + ny * ny + nz * nz
    if not nn > 0.0:
        return 0.0
    dx, dy, dz = b[0] - a[0], b[1] - a[1], b[2] - a[2]
    sa = nx * a[0] + ny * a[1] + nz * a[2]
    sb = nx * b[0] + ny * b[1] + nz * b[2]
    tlo, thi = _tri_extent(T, nx, ny, nz)
    best = _overlap(min(sa, sb), max(sa, sb), tlo, thi, nn)
    for k in range(3):
        i = k
        j = (k + 1) % 3
        ex, ey, ez = T[j, 0] - T[i, 0], T[j, 1] - T[i, 1], T[j, 2] - T[i, 2]
        ux, uy, uz = dy * ez - dz * ey, dz * ex - dx * ez, dx * ey - dy * ex
        uu = ux * ux + uy * uy + uz * uz
        if not uu > 1e-24 * nn:
            continue
        sa = ux * a[0] + uy * a[1] + uz * a[2]  # the segment is a point on this axis
        tlo, thi = _tri_extent(T, ux, uy, uz)
        best = min(best, _overlap(sa, sa, tlo, thi, uu))
    return max(best, 0.0)


@njit(cache=True, inline="always", _nrt=False)
def _triangle_in_frame(W, T, P):
    """The triangle T (3, 3) in the frame W (world_T_frame, 4x4): ``P[0:3] = R^T (T - o)``."""
    for i in range(3):
        px, py, pz = T[i, 0] - W[0, 3], T[i, 1] - W[1, 3], T[i, 2] - W[2, 3]
        P[i, 0] = W[0, 0] * px + W[1, 0] * py + W[2, 0] * pz
        P[i, 1] = W[0, 1] * px + W[1, 1] * py + W[2, 1] * pz
        P[i, 2] = W[0, 2] * px + W[1, 2] * py + W[2, 2] * pz


@njit(cache=True, inline="always", _nrt=False)
def _seg2_dist2(ax, ay, bx, by):
    """Squared distance from the origin to the 2-D segment a-b."""
    dx, dy = bx - ax, by - ay
    dd = dx * dx + dy * dy
    t = 0.0
    if dd > 0.0:
        t = min(1.0, max(0.0, -(ax * dx + ay * dy) / dd))
    px, py = ax + t * dx, ay + t * dy
    return px * px + py * py


@njit(cache=True, _nrt=False)
def cylinder_triangle_overlap(W, prm, T, P):
    """Whether the solid cylinder (world frame W, axis W[:, 2], radius prm[0], half length
    prm[1]) and triangle T (3, 3) meet (touching counts). ``P``: scratch, (>= 9, 3).

    Exact, no iteration: the part of the triangle between the caps' planes (the triangle
    clipped to the slab ``|z| <= h``, a convex polygon of at most 6 vertices) must come
    within R of the axis, i.e. its projection along the axis must come within R of the
    axis point in the plane (a 2-D point-polygon distance).
    """
    R, h = prm[0], prm[1]
    # the triangle in the cylinder's frame (x, y across the axis, z along it): P[0:3]
    _triangle_in_frame(W, T, P)
    if (min(P[0, 2], min(P[1, 2], P[2, 2])) > h
            or max(P[0, 2], max(P[1, 2], P[2, 2])) < -h):
        return False
    # clip to -h <= z <= h (Sutherland-Hodgman, both planes in one pass per edge): P[3:3+n]
    n = 0
    for i in range(3):
        j = (i + 1) % 3
        za, zb = P[i, 2], P[j, 2]
        if -h <= za <= h:
            P[3 + n, 0] = P[i, 0]
            P[3 + n, 1] = P[i, 1]
            n += 1
        # crossings of the open edge a-b with the planes z = -h and z = h, in order from a
        z1, z2 = -h, h
        if za > zb:
            z1, z2 = h, -h
        for q in range(2):
            zc = z1 if q == 0 else z2
            if (za - zc) * (zb - zc) < 0.0:
                t = (zc - za) / (zb - za)
                P[3 + n, 0] = P[i, 0] + t * (P[j, 0] - P[i, 0])
                P[3 + n, 1] = P[i, 1] + t * (P[j, 1] - P[i, 1])
                n += 1
    if n == 0:
        return False
    best = P[3, 0] * P[3, 0] + P[3, 1] * P[3, 1]
    pos = False
    neg = False
    for i in range(n):
        j = (i + 1) % n
        ax, ay, bx, by = P[3 + i, 0], P[3 + i, 1], P[3 + j, 0], P[3 + j, 1]
        best = min(best, _seg2_dist2(ax, ay, bx, by))
        cr = ax * by - ay * bx  # the side of edge i the axis point is on
        pos = pos or cr > 0.0
        neg = neg or cr < 0.0
    if best <= R * R:
        return True
    # the axis point inside the polygon (of positive area: not all on one line)
    return n >= 3 and (pos != neg)


@njit(cache=True, inline="always", _nrt=False)
def _cyl_h(P, R, h, ux, uy, uz):
    """Support function of M = cylinder - triangle at the unit u (cylinder frame: axis z,
    radius R, half length h; the triangle's vertices P[0:3] in that frame)."""
    t0 = P[0, 0] * ux + P[0, 1] * uy + P[0, 2] * uz
    t1 = P[1, 0] * ux + P[1, 1] * uy + P[1, 2] * uz
    t2 = P[2, 0] * ux + P[2, 1] * uy + P[2, 2] * uz
    return R * math.sqrt(ux * ux + uy * uy) + h * abs(uz) - min(t0, min(t1, t2))


@njit(cache=True, inline="always", _nrt=False)
def _newton_root(b0, b1, o0, o1, u):
    """Root u of F = (b0 / (u + o0))^2 + (b1 / (u + o1))^2 - 1 (u = t + e_i^2 of the ellipse
    equation, shifted so that the nearby pole is at 0 and keeps its precision) by Newton's
    method from u, where F >= 0 on the side away from F's minimum: F is convex between its
    poles, so the iterates move monotonically to the root."""
    for _ in range(60):
        p0 = u + o0
        p1 = u + o1
        if p0 == 0.0 or p1 == 0.0:
            break
        r0 = b0 / p0
        r1 = b1 / p1
        f = r0 * r0 + r1 * r1 - 1.0
        df = -2.0 * (r0 * r0 / p0 + r1 * r1 / p1)
        if not df != 0.0:
            break
        step = f / df
        u -= step
        if not abs(step) > 1e-15 * (abs(u) + abs(o0) + abs(o1)):
            break
    return u


@njit(cache=True, inline="always", _nrt=False)
def _nearest_root(b0, b1, o0):
    """The root u in [b1, sqrt(b0^2 + b1^2)] of (b0 / (u + o0))^2 + (b1 / u)^2 = 1 (o0 >= 0,
    b1 > 0): Newton's method on phi^(-1/2) - 1, nearly linear in u (each term is 1 / u^2),
    kept in the bracket by bisection."""
    lo = b1
    hi = math.sqrt(b0 * b0 + b1 * b1)
    u = lo
    for _ in range(60):
        p0 = u + o0
        r0 = b0 / p0
        r1 = b1 / u
        phi = r0 * r0 + r1 * r1
        if phi > 1.0:
            lo = u
        else:
            hi = u
        g = 1.0 / math.sqrt(phi)
        dphi = -2.0 * (r0 * r0 / p0 + r1 * r1 / u)
        dpsi = -0.5 * g * g * g * dphi
        un = u - (g - 1.0) / dpsi if dpsi > 0.0 else 0.5 * (lo + hi)
        if not (lo <= un <= hi):
            un = 0.5 * (lo + hi)
        if not abs(un - u) > 1e-15 * hi:
            return un
        u = un
    return u


@njit(cache=True, _nrt=False)
def cylinder_triangle_depth(W, prm, T, P):
    """Penetration depth (minimum translation distance) of the solid cylinder (world frame
    W, radius prm[0], half length prm[1]) and triangle T (3, 3) when they meet.

    ``depth = min over unit u of h_M(u)``, M = cylinder - triangle (the origin inside M).
    The nearest point of M's boundary to an inside point is a smooth point (a ball inside M
    cannot touch a ridge), so u is the normal of one of M's smooth faces, all of them sums
    of a 2-D feature of one core and a feature of the other:

    * a cap with anything: u = +-axis;  a rim point with the triangle: u = +-normal;
    * the side with a vertex or an edge: u across the axis, where ``h_M = R + h_Q(u)`` with
      Q the triangle's projection along the axis (negated): its edge normals, or the
      direction of its nearest point when the axis misses it;
    * a rim with an edge e: u across e; seen along e the rim is an ellipse (semi-axes R and
      ``R |axis . e|``) and u is its normal at a foot of the normal from the origin: the
      roots of the ellipse's distance equation (up to 3 minima and saddles; Eberly's
      parametrisation, the middle interval's minimum in closed form).

    Every candidate is ``h_M`` at a unit direction, an upper bound of the depth, and the
    depth is one of them: the result is exact to rounding (no tolerance, unlike EPA).
    ``P``: scratch, (>= 3, 3).
    """
    R, h = prm[0], prm[1]
    _triangle_in_frame(W, T, P)
    best = min(_cyl_h(P, R, h, 0.0, 0.0, 1.0), _cyl_h(P, R, h, 0.0, 0.0, -1.0))
    e1x, e1y, e1z = P[1, 0] - P[0, 0], P[1, 1] - P[0, 1], P[1, 2] - P[0, 2]
    e2x, e2y, e2z = P[2, 0] - P[0, 0], P[2, 1] - P[0, 1], P[2, 2] - P[0, 2]
    nx, ny, nz = e1y * e2z - e1z * e2y, e1z * e2x - e1x * e2z, e1x * e2y - e1y * e2x
    nn = math.sqrt(nx * nx + ny * ny + nz * nz)
    if nn > 0.0:
        nx, ny, nz = nx / nn, ny / nn, nz / nn
        best = min(best, min(_cyl_h(P, R, h, nx, ny, nz), _cyl_h(P, R, h, -nx, -ny, -nz)))
    # the side: across the axis (the projected triangle's edge normals, its nearest point)
    qx = qy = 0.0
    q2 = math.inf
    for i in range(3):
        j = (i + 1) % 3
        ax, ay = P[i, 0], P[i, 1]
        dx, dy = P[j, 0] - ax, P[j, 1] - ay
        dd = math.sqrt(dx * dx + dy * dy)
        if dd > 0.0:
            best = min(best, min(_cyl_h(P, R, h, dy / dd, -dx / dd, 0.0),
                                 _cyl_h(P, R, h, -dy / dd, dx / dd, 0.0)))
            t = min(1.0, max(0.0, -(ax * dx + ay * dy) / (dd * dd)))
            cx, cy = ax + t * dx, ay + t * dy
            if cx * cx + cy * cy < q2:
                q2 = cx * cx + cy * cy
                qx, qy = cx, cy
    if q2 > 0.0 and q2 < math.inf:
        q = math.sqrt(q2)
        best = min(best, _cyl_h(P, R, h, qx / q, qy / q, 0.0))
    # a rim with an edge: the feet of the normals from the origin to the rim's ellipse
    for i in range(3):
        j = (i + 1) % 3
        ex, ey, ez = P[j, 0] - P[i, 0], P[j, 1] - P[i, 1], P[j, 2] - P[i, 2]
        ll = math.sqrt(ex * ex + ey * ey + ez * ez)
        if not ll > 0.0:
            continue
        ex, ey, ez = ex / ll, ey / ll, ez / ll
        w = math.sqrt(ex * ex + ey * ey)
        e0 = R
        e1 = R * abs(ez)
        if not (w > 1e-12 and e1 > 1e-12 * R):
            continue  # an edge along the axis or across it: its faces are flat (above)
        # the ellipse's axes: d1 = z x e / w (semi-axis R), g = (z - ez e) / w (R |ez|)
        d1x, d1y = -ey / w, ex / w
        gx, gy, gz = -ez * ex / w, -ez * ey / w, (1.0 - ez * ez) / w
        for s in range(2):
            zc = h if s == 0 else -h
            rx, ry, rz = -P[i, 0], -P[i, 1], zc - P[i, 2]  # rim centre - P[i]
            y0 = -(d1x * rx + d1y * ry)  # the origin in the ellipse's coordinates
            y1 = -(gx * rx + gy * ry + gz * rz)
            rr = math.sqrt(y0 * y0 + y1 * y1)
            if max(rr - e0, e1 - rr) >= best:
                continue  # every point of the ellipse is at least best away
            a0, a1 = abs(y0), abs(y1)
            for root in range(3):
                x0 = x1 = math.nan
                if root == 1 and a1 >= best:
                    break  # the others lie in the other half: at least a1 away
                if root == 0:  # the nearest point (same quadrant as the origin)
                    if a1 > 0.0:  # u = t + e1^2 > 0
                        u = _nearest_root(e0 * a0, e1 * a1, e0 * e0 - e1 * e1)
                        x0 = e0 * e0 * a0 / (u + e0 * e0 - e1 * e1)
                        x1 = e1 * e1 * a1 / u
                    elif a0 * e0 < e0 * e0 - e1 * e1:
                        x0 = e0 * e0 * a0 / (e0 * e0 - e1 * e1)
                        x1 = e1 * math.sqrt(max(0.0, 1.0 - (x0 / e0) ** 2))
                    else:
                        x0, x1 = e0, 0.0
                elif not e0 - e1 > 1e-9 * e0:
                    break  # a circle: no others (a near-circle's differ by < 1e-9 R)
                elif a1 > 0.0 and a0 > 0.0:  # the two of the opposite y-half, if any
                    k = (e0 * e0 * a0 * a0 / (e1 * e1 * a1 * a1)) ** (1.0 / 3.0)
                    # F's minimum between the poles, t = -(e0^2 + k e1^2) / (1 + k)
                    d01 = e0 * e0 - e1 * e1
                    f0 = e0 * a0 * (1.0 + k) / (k * d01) if k > 0.0 else math.inf
                    f1 = e1 * a1 * (1.0 + k) / d01
                    if f0 * f0 + f1 * f1 >= 1.0:
                        break
                    if root == 1:  # u = t + e0^2, from the pole at -e0^2
                        u = _newton_root(e0 * a0, e1 * a1, 0.0, e1 * e1 - e0 * e0, e0 * a0)
                        p0, p1 = u, u + e1 * e1 - e0 * e0
                    else:  # u = t + e1^2, from the pole at -e1^2
                        u = _newton_root(e0 * a0, e1 * a1, e0 * e0 - e1 * e1, 0.0, -e1 * a1)
                        p0, p1 = u + e0 * e0 - e1 * e1, u
                    if p0 == 0.0 or p1 == 0.0:
                        continue
                    x0 = e0 * e0 * a0 / p0
                    x1 = e1 * e1 * a1 / p1
                elif a1 > 0.0 and root == 1:  # a0 == 0: the pair at t = -e0^2
                    x1 = e1 * e1 * a1 / (e1 * e1 - e0 * e0)
                    if not abs(x1) < e1:
                        continue
                    x0 = e0 * math.sqrt(1.0 - (x1 / e1) ** 2)
                elif a1 > 0.0:  # a0 == 0: the far vertex of the minor axis
                    x0, x1 = 0.0, -e1
                else:
                    break
                for sg in range(2 if (root == 0 and a1 == 0.0) or (a0 == 0.0 and root == 1)
                                else 1):
                    # the ellipse's outward normal at x (signs of the origin's quadrant)
                    v0 = (x0 if y0 >= 0.0 else -x0) / (e0 * e0)
                    v1 = (x1 if y1 >= 0.0 else -x1) / (e1 * e1)
                    if sg == 1:  # the mirror image of a point on an axis
                        if a1 == 0.0:
                            v1 = -v1
                        else:
                            v0 = -v0
                    ux = v0 * d1x + v1 * gx
                    uy = v0 * d1y + v1 * gy
                    uz = v1 * gz
                    uu = math.sqrt(ux * ux + uy * uy + uz * uz)
                    if uu > 0.0:
                        best = min(best, _cyl_h(P, R, h, ux / uu, uy / uu, uz / uu))
    return best


@njit(cache=True, _nrt=False)
def box_triangle_mtd(W, h, T):
    """Overlap of a box (world frame W, half extents h) and triangle T: the minimum
    translation distance when they overlap (> 0), else <= 0.

    Both are polytopes, so the depth is the smallest overlap over the separating-axis
    candidates: the box's 3 axes, the triangle's normal, and the 9 cross products of box
    axes and triangle edges.
    """
    cx, cy, cz = W[0, 3], W[1, 3], W[2, 3]
    best = math.inf
    for ax in range(13):
        if ax < 3:
            ux, uy, uz = W[0, ax], W[1, ax], W[2, ax]
        elif ax == 3:
            e1x, e1y, e1z = T[1, 0] - T[0, 0], T[1, 1] - T[0, 1], T[1, 2] - T[0, 2]
            e2x, e2y, e2z = T[2, 0] - T[0, 0], T[2, 1] - T[0, 1], T[2, 2] - T[0, 2]
            ux, uy, uz = e1y * e2z - e1z * e2y, e1z * e2x - e1x * e2z, e1x * e2y - e1y * e2x
        else:
            m = ax - 4
            bi = m // 3
            k = m % 3
            j = (k + 1) % 3
            ex, ey, ez = T[j, 0] - T[k, 0], T[j, 1] - T[k, 1], T[j, 2] - T[k, 2]
            bx, by, bz = W[0, bi], W[1, bi], W[2, bi]
            ux, uy, uz = by * ez - bz * ey, bz * ex - bx * ez, bx * ey - by * ex
        uu = ux * ux + uy * uy + uz * uz
        if not uu > 1e-24:
            continue
        c = ux * cx + uy * cy + uz * cz
        rad = (h[0] * abs(ux * W[0, 0] + uy * W[1, 0] + uz * W[2, 0])
               + h[1] * abs(ux * W[0, 1] + uy * W[1, 1] + uz * W[2, 1])
               + h[2] * abs(ux * W[0, 2] + uy * W[1, 2] + uz * W[2, 2]))
        tlo, thi = _tri_extent(T, ux, uy, uz)
        o = _overlap(c - rad, c + rad, tlo, thi, uu)
        if o < best:
            best = o
            if best <= 0.0:
                return best
    return best


@njit(cache=True, inline="always", _nrt=False)
def _axis_sep(px, py, pz, ax, ay, az, hx, hy, hz, t0, t1, t2):
    """Whether axis a separates the box (half h, centre 0) from the triangle (its vertices'
    projections t0, t1, t2 on a)."""
    r = hx * abs(ax) + hy * abs(ay) + hz * abs(az)
    lo = min(t0, min(t1, t2))
    hi = max(t0, max(t1, t2))
    return lo > r or hi < -r


@njit(cache=True, _nrt=False)
def triangle_box_overlap(T, cx, cy, cz, hx, hy, hz):
    """Whether triangle T (3, 3) meets the axis-aligned box (centre c, half h) (SAT)."""
    v0x, v0y, v0z = T[0, 0] - cx, T[0, 1] - cy, T[0, 2] - cz
    v1x, v1y, v1z = T[1, 0] - cx, T[1, 1] - cy, T[1, 2] - cz
    v2x, v2y, v2z = T[2, 0] - cx, T[2, 1] - cy, T[2, 2] - cz
    if (min(v0x, min(v1x, v2x)) > hx or max(v0x, max(v1x, v2x)) < -hx
            or min(v0y, min(v1y, v2y)) > hy or max(v0y, max(v1y, v2y)) < -hy
            or min(v0z, min(v1z, v2z)) > hz or max(v0z, max(v1z, v2z)) < -hz):
        return False
    ex = (v1x - v0x, v2x - v1x, v0x - v2x)
    ey = (v1y - v0y, v2y - v1y, v0y - v2y)
    ez = (v1z - v0z, v2z - v1z, v0z - v2z)
    nx = ey[0] * ez[1] - ez[0] * ey[1]
    ny = ez[0] * ex[1] - ex[0] * ez[1]
    nz = ex[0] * ey[1] - ey[0] * ex[1]
    t = nx * v0x + ny * v0y + nz * v0z
    if _axis_sep(0.0, 0.0, 0.0, nx, ny, nz, hx, hy, hz, t, t, t):
        return False
    for k in range(3):
        # box axis u_i x edge k
        for i in range(3):
            if i == 0:
                ax, ay, az = 0.0, -ez[k], ey[k]
            elif i == 1:
                ax, ay, az = ez[k], 0.0, -ex[k]
            else:
                ax, ay, az = -ey[k], ex[k], 0.0
            if ax == 0.0 and ay == 0.0 and az == 0.0:
                continue
            if _axis_sep(0.0, 0.0, 0.0, ax, ay, az, hx, hy, hz,
                         ax * v0x + ay * v0y + az * v0z, ax * v1x + ay * v1y + az * v1z,
                         ax * v2x + ay * v2y + az * v2z):
                return False
    return True


#: grid cell states of a closed component's occupancy grid
OUT, IN, SURFACE = 0, 1, 2


@njit(cache=True, inline="always", _nrt=False)
def _cell_index(mesh, c, px, py, pz):
    """Flat grid index of the cell of component c holding p, or -1 outside the grid."""
    g0 = mesh.grid_start[c]
    if g0 < 0:
        return -1
    nx, ny, nz = mesh.grid_dims[c, 0], mesh.grid_dims[c, 1], mesh.grid_dims[c, 2]
    i = math.floor((px - mesh.grid_lo[c, 0]) / mesh.grid_h[c, 0])
    j = math.floor((py - mesh.grid_lo[c, 1]) / mesh.grid_h[c, 1])
    k = math.floor((pz - mesh.grid_lo[c, 2]) / mesh.grid_h[c, 2])
    if i < 0 or j < 0 or k < 0 or i >= nx or j >= ny or k >= nz:
        return -1
    return g0 + (i * ny + j) * nz + k


@njit(cache=True, _nrt=False)
def inside_fast(mesh, c, px, py, pz, stack):
    """:func:`inside`, answered by the occupancy grid where the cell holds no surface."""
    g = _cell_index(mesh, c, px, py, pz)
    if g < 0:
        if mesh.grid_start[c] >= 0:
            return False  # outside the component's box
    elif mesh.grid[g] != SURFACE:
        return mesh.grid[g] == IN
    return inside(mesh, c, px, py, pz, stack)


@njit(cache=True)
def build_grid(mesh, c, lo, h, dims, out):
    """Fill ``out`` (nx*ny*nz int8) with the cell states of closed component c.

    Cells a triangle meets (exact SAT test) are SURFACE; the others are grouped into
    face-connected regions (a segment between the centres of two such neighbours meets no
    triangle, so a region is all inside or all outside) and one inside test per region
    labels it.
    """
    nx, ny, nz = dims[0], dims[1], dims[2]
    for g in range(out.shape[0]):
        out[g] = -1
    hx, hy, hz = 0.5 * h[0], 0.5 * h[1], 0.5 * h[2]
    for t in range(mesh.comp_tstart[c], mesh.comp_tstart[c] + mesh.comp_tcount[c]):
        T = mesh.tri[t]
        i0 = max(0, math.floor((min(T[0, 0], min(T[1, 0], T[2, 0])) - lo[0]) / h[0]) - 1)
        i1 = min(nx - 1, math.floor((max(T[0, 0], max(T[1, 0], T[2, 0])) - lo[0]) / h[0]) + 1)
        j0 = max(0, math.floor((min(T[0, 1], min(T[1, 1], T[2, 1])) - lo[1]) / h[1]) - 1)
        j1 = min(ny - 1, math.floor((max(T[0, 1], max(T[1, 1], T[2, 1])) - lo[1]) / h[1]) + 1)
        k0 = max(0, math.floor((min(T[0, 2], min(T[1, 2], T[2, 2])) - lo[2]) / h[2]) - 1)
        k1 = min(nz - 1, math.floor((max(T[0, 2], max(T[1, 2], T[2, 2])) - lo[2]) / h[2]) + 1)
        for i in range(i0, i1 + 1):
            for j in range(j0, j1 + 1):
                for k in range(k0, k1 + 1):
                    g = (i * ny + j) * nz + k
                    if out[g] == SURFACE:
                        continue
                    # a slightly larger cell: rounding must not hide a triangle on a face
                    if triangle_box_overlap(T, lo[0] + (i + 0.5) * h[0], lo[1] + (j + 0.5) * h[1],
                                            lo[2] + (k + 0.5) * h[2], hx * (1 + 1e-9),
                                            hy * (1 + 1e-9), hz * (1 + 1e-9)):
                        out[g] = SURFACE
    stack = make_stack()
    queue = np.empty(out.shape[0], np.int64)
    for g0 in range(out.shape[0]):
        if out[g0] != -1:
            continue
        k = g0 % nz
        j = (g0 // nz) % ny
        i = g0 // (ny * nz)
        state = IN if inside(mesh, c, lo[0] + (i + 0.5) * h[0], lo[1] + (j + 0.5) * h[1],
                             lo[2] + (k + 0.5) * h[2], stack) else OUT
        out[g0] = state
        head = 0
        tail = 1
        queue[0] = g0
        while head < tail:
            g = queue[head]
            head += 1
            k = g % nz
            j = (g // nz) % ny
            i = g // (ny * nz)
            for d in range(6):
                ii, jj, kk = i, j, k
                if d == 0:
                    ii -= 1
                elif d == 1:
                    ii += 1
                elif d == 2:
                    jj -= 1
                elif d == 3:
                    jj += 1
                elif d == 4:
                    kk -= 1
                else:
                    kk += 1
                if ii < 0 or jj < 0 or kk < 0 or ii >= nx or jj >= ny or kk >= nz:
                    continue
                gg = (ii * ny + jj) * nz + kk
                if out[gg] == -1:
                    out[gg] = state
                    queue[tail] = gg
                    tail += 1


# ------------------------------------------------------------------------------ probes


@njit(cache=True, inline="always", _nrt=False)
def n_probes(kind):
    """Number of probe points of a shape kind (module docstring)."""
    if kind == SPHERE:
        return 1
    if kind == CAPSULE:
        return 3
    if kind == BOX:
        return 9
    if kind == CYLINDER:
        return 11
    return 15


@njit(cache=True, _nrt=False)
def probe(sh, s, st, k):
    """World position of probe k of shape s (placed in state st)."""
    W, A, B = st[0], st[1], st[2]
    kind = sh.kind[s]
    if kind == SPHERE:
        return A[s, 0], A[s, 1], A[s, 2]
    if kind == CAPSULE:
        t = 0.5 * k
        return (A[s, 0] + t * (B[s, 0] - A[s, 0]), A[s, 1] + t * (B[s, 1] - A[s, 1]),
                A[s, 2] + t * (B[s, 2] - A[s, 2]))
    prm = sh.params[s]
    if k == 0:
        return A[s, 0], A[s, 1], A[s, 2]
    if kind == BOX:
        j = k - 1
        x = prm[0] if j & 1 else -prm[0]
        y = prm[1] if j & 2 else -prm[1]
        z = prm[2] if j & 4 else -prm[2]
    elif kind == CYLINDER:
        j = k - 1
        if j < 2:
            x, y, z = 0.0, 0.0, prm[1] if j == 0 else -prm[1]
        else:
            j -= 2
            z = prm[1] if j < 4 else -prm[1]
            a = (j % 4) * 0.5 * math.pi
            x, y = prm[0] * math.cos(a), prm[0] * math.sin(a)
    else:  # CONVEX: support point along one of 14 local directions
        j = k - 1
        if j < 6:
            dx = dy = dz = 0.0
            sgn = 1.0 if j % 2 == 0 else -1.0
            if j < 2:
                dx = sgn
            elif j < 4:
                dy = sgn
            else:
                dz = sgn
        else:
            j -= 6
            dx = 1.0 if j & 1 else -1.0
            dy = 1.0 if j & 2 else -1.0
            dz = 1.0 if j & 4 else -1.0
        vs = sh.vstart[s]
        best = vs
        bd = -math.inf
        for v in range(vs, vs + sh.vcount[s]):
            d = sh.verts[v, 0] * dx + sh.verts[v, 1] * dy + sh.verts[v, 2] * dz
            if d > bd:
                bd = d
                best = v
        x, y, z = sh.verts[best, 0], sh.verts[best, 1], sh.verts[best, 2]
    Ws = W[s]
    return (Ws[0, 0] * x + Ws[0, 1] * y + Ws[0, 2] * z + Ws[0, 3],
            Ws[1, 0] * x + Ws[1, 1] * y + Ws[1, 2] * z + Ws[1, 3],
            Ws[2, 0] * x + Ws[2, 1] * y + Ws[2, 2] * z + Ws[2, 3])


# ------------------------------------------------------------------------- penetration


@njit(cache=True, _nrt=False)
def _tri_sd(sh, s, st, T, tol, ws, stop):
    """Signed distance of shape s's core to triangle T (GJK/EPA; > stop: a lower bound).

    A cylinder that meets the triangle takes the exact depth
    (:func:`cylinder_triangle_depth`) instead of EPA. For convex pieces the scale handed to
    GJK/EPA is 1000 times the coordinates': EPA stops at 1e-6 of them here (1e-9 for
    primitive pairs); a depth is then at most that much short (GJK's distances and its
    overlap test keep their accuracy: they are relative to the distance itself).
    """
    W, A, B, _, _, SZ = st
    if sh.kind[s] == CYLINDER and cylinder_triangle_overlap(W[s], sh.params[s], T, ws[1]):
        return -cylinder_triangle_depth(W[s], sh.params[s], T, ws[1])
    dx = 0.5 * (A[s, 0] + B[s, 0]) - (T[0, 0] + T[1, 0] + T[2, 0]) / 3.0
    dy = 0.5 * (A[s, 1] + B[s, 1]) - (T[0, 1] + T[1, 1] + T[2, 1]) / 3.0
    dz = 0.5 * (A[s, 2] + B[s, 2]) - (T[0, 2] + T[1, 2] + T[2, 2]) / 3.0
    sd, _ = core_signed_distance(
        sh.kind[s], W[s], sh.params[s], sh.verts, sh.vstart[s], sh.vcount[s], A[s], B[s],
        TRIANGLE, W[s], sh.params[s], T, 0, 3, A[s], B[s], dx, dy, dz, stop,
        1e3 * max(SZ[s], tol * 1e9), ws)
    return sd


@njit(cache=True, _nrt=False)
def _tri_bounds(sh, s, st, T, nrm):
    """Cheap facts about a core (margin 0) and triangle T with unit normal nrm.

    Returns (apart, exact, depth, upper): ``apart`` - the triangle's plane or an edge's
    in-plane normal separates them; ``exact`` - the core's projection lies inside the
    triangle by at least the plane push, so that push is the depth (``depth``); ``upper``
    - an upper bound of the depth: the shortest of five translations that clear the
    triangle (along +-normal, or across one of its edges in its plane).
    """
    W, A, B = st[0], st[1], st[2]
    k = sh.kind[s]
    nx, ny, nz = nrm[0], nrm[1], nrm[2]
    d0 = nx * T[0, 0] + ny * T[0, 1] + nz * T[0, 2]
    px, py, pz = support(k, W[s], sh.params[s], sh.verts, sh.vstart[s], sh.vcount[s],
                         A[s], B[s], nx, ny, nz)
    mx, my, mz = support(k, W[s], sh.params[s], sh.verts, sh.vstart[s], sh.vcount[s],
                         A[s], B[s], -nx, -ny, -nz)
    up = nx * px + ny * py + nz * pz - d0
    down = d0 - (nx * mx + ny * my + nz * mz)
    if up <= 0.0 or down <= 0.0:
        return True, False, 0.0, 0.0
    push = min(up, down)
    upper = push
    inset = math.inf
    for e in range(3):
        i = e
        j = (e + 1) % 3
        o = (e + 2) % 3
        ex, ey, ez = T[j, 0] - T[i, 0], T[j, 1] - T[i, 1], T[j, 2] - T[i, 2]
        # in-plane normal of edge e, pointing away from the opposite vertex
        ux, uy, uz = ey * nz - ez * ny, ez * nx - ex * nz, ex * ny - ey * nx
        uu = math.sqrt(ux * ux + uy * uy + uz * uz)
        if not uu > 0.0:
            return False, False, 0.0, push
        ux /= uu
        uy /= uu
        uz /= uu
        line = ux * T[i, 0] + uy * T[i, 1] + uz * T[i, 2]
        if ux * T[o, 0] + uy * T[o, 1] + uz * T[o, 2] > line:
            ux, uy, uz, line = -ux, -uy, -uz, -line
        qx, qy, qz = support(k, W[s], sh.params[s], sh.verts, sh.vstart[s], sh.vcount[s],
                             A[s], B[s], ux, uy, uz)
        wx, wy, wz = support(k, W[s], sh.params[s], sh.verts, sh.vstart[s], sh.vcount[s],
                             A[s], B[s], -ux, -uy, -uz)
        lo = ux * wx + uy * wy + uz * wz  # the core's extent along the edge normal
        hi = ux * qx + uy * qy + uz * qz
        if lo >= line:
            return True, False, 0.0, 0.0  # wholly beyond this edge
        upper = min(upper, line - lo)
        inset = min(inset, line - hi)
    if inset >= push:
        return False, True, push, push
    if k == CYLINDER:
        upper = min(upper, _cylinder_upper(W[s], sh.params[s], T))
    return False, False, 0.0, upper


@njit(cache=True, _nrt=False)
def _cylinder_upper(W, prm, T):
    """An upper bound of the depth of a cylinder's core and triangle T: the smallest overlap
    of their extents along the axis and along axis x edge for each edge (four face normals
    of their Minkowski sum; translating by the overlap along any direction separates them).
    """
    R, h = prm[0], prm[1]
    wx, wy, wz = W[0, 2], W[1, 2], W[2, 2]
    cx, cy, cz = W[0, 3], W[1, 3], W[2, 3]
    c = wx * cx + wy * cy + wz * cz
    tlo, thi = _tri_extent(T, wx, wy, wz)
    best = min(c + h - tlo, thi - (c - h))  # the axis is a unit vector
    for e in range(3):
        i = e
        j = (e + 1) % 3
        ex, ey, ez = T[j, 0] - T[i, 0], T[j, 1] - T[i, 1], T[j, 2] - T[i, 2]
        ux, uy, uz = wy * ez - wz * ey, wz * ex - wx * ez, wx * ey - wy * ex
        uu = ux * ux + uy * uy + uz * uz
        if not uu > 1e-24 * (ex * ex + ey * ey + ez * ez):
            continue  # the edge is parallel to the axis
        n = math.sqrt(uu)  # u is normal to the axis: the core's extent is c.u +- R |u|
        cu = ux * cx + uy * cy + uz * cz
        tlo, thi = _tri_extent(T, ux, uy, uz)
        best = min(best, min(cu + R * n - tlo, thi - (cu - R * n)) / n)
    return best


@njit(cache=True, _nrt=False)
def _surface(sh, s, st, mesh, c, tol, ws, stack):
    """The crossing term's cheap part for component c.

    Returns (best, crossing, n, known): ``known`` is a triangle the shape meets; ``best`` = the largest depth found with closed forms or
    bounds (and ``margin - distance`` for cores apart but within the margin); ``crossing``:
    the shape meets the surface; the n triangles whose cores overlap a cylinder's or convex
    piece's in a way the bounds do not settle (they need EPA) are listed in
    ``stack[STACK:STACK + n]`` (beyond MAX_CAND they are done at once).
    """
    W, A, B, LO, HI, SZ = st
    r = sh.margin[s]
    kind = sh.kind[s]
    best = 0.0
    crossing = False
    ncand = 0
    nmet = 0
    known = -1
    top = 1
    stack[0] = mesh.comp_root[c]
    pad = tol
    while top > 0:
        top -= 1
        k = stack[top]
        if not _box_overlap(LO, HI, s, mesh.node_lo, mesh.node_hi, k, pad):
            continue
        if mesh.node_count[k] > 0:
            for t in range(mesh.node_start[k], mesh.node_start[k] + mesh.node_count[k]):
                T = mesh.tri[t]
                if (min(T[0, 0], min(T[1, 0], T[2, 0])) > HI[s, 0] + pad
                        or max(T[0, 0], max(T[1, 0], T[2, 0])) < LO[s, 0] - pad
                        or min(T[0, 1], min(T[1, 1], T[2, 1])) > HI[s, 1] + pad
                        or max(T[0, 1], max(T[1, 1], T[2, 1])) < LO[s, 1] - pad
                        or min(T[0, 2], min(T[1, 2], T[2, 2])) > HI[s, 2] + pad
                        or max(T[0, 2], max(T[1, 2], T[2, 2])) < LO[s, 2] - pad):
                    continue
                if kind <= CAPSULE:  # a point or segment core: closed forms
                    sd = segment_triangle_distance(A[s], B[s], T)
                    if sd >= r + tol:
                        continue
                    if sd == 0.0 and kind == CAPSULE:
                        sd = -segment_triangle_mtd(A[s], B[s], T)
                elif kind == BOX:  # two polytopes: separating axes give the depth
                    o = box_triangle_mtd(W[s], sh.params[s], T)
                    if o <= tol:
                        continue
                    sd = -o
                    crossing = True
                    known = t
                    if nmet < MAX_MET:
                        stack[MET0 + nmet] = t
                        nmet += 1
                    best = max(best, o)
                    continue
                else:  # cylinder, convex piece: bounds first, GJK/EPA later if needed
                    cyl = kind == CYLINDER and r == 0.0  # (exact overlap test, small call)
                    if cyl and not cylinder_triangle_overlap(W[s], sh.params[s], T, ws[1]):
                        continue
                    apart, exact, depth, up = _tri_bounds(sh, s, st, T, mesh.normal[t])
                    if apart:
                        continue
                    if exact:
                        crossing = True
                        known = t
                        if nmet < MAX_MET:
                            stack[MET0 + nmet] = t
                            nmet += 1
                        best = max(best, depth)
                        continue
                    if cyl:  # they meet (tested above)
                        status = 1
                        d = 0.0
                    else:  # do they meet? (GJK, stopping at a separating plane)
                        d, _, status = gjk(kind, W[s], sh.params[s], sh.verts, sh.vstart[s],
                                           sh.vcount[s], A[s], B[s], TRIANGLE, W[s], sh.params[s],
                                           T, 0, 3, A[s], B[s], 0.5 * (A[s, 0] + B[s, 0]) - T[0, 0],
                                           0.5 * (A[s, 1] + B[s, 1]) - T[0, 1],
                                           0.5 * (A[s, 2] + B[s, 2]) - T[0, 2], r + tol,
                                           max(SZ[s], tol * 1e9), ws[0])
                    if status != 1:  # apart: within the margin counts, beyond it not
                        if r - d > tol:
                            crossing = True
                            known = t
                            best = max(best, r - d)
                        continue
                    crossing = True
                    known = t
                    if nmet < MAX_MET:
                        stack[MET0 + nmet] = t
                        nmet += 1
                    if ncand < MAX_CAND:  # overlapping cores: EPA later, if it can matter
                        stack[STACK + ncand] = t
                        stack[KEY0 + ncand] = math.floor(min(up, 1e6) * 1e12)  # order only
                        ncand += 1
                    else:
                        best = max(best, r - _tri_sd(sh, s, st, T, tol, ws, math.inf))
                    continue
                crossing = True
                known = t
                if nmet < MAX_MET:
                    stack[MET0 + nmet] = t
                    nmet += 1
                best = max(best, r - sd)
            continue
        if top + 2 <= STACK:
            stack[top] = mesh.node_left[k]
            stack[top + 1] = mesh.node_right[k]
            top += 2
    return best, crossing, ncand, known, nmet


@njit(cache=True, _nrt=False)
def _probe_depths(sh, s, st, mesh, c, test_each, stack, known, floor, nmet):
    """max over the shape's probes inside component c of (margin + depth), or ``floor``.

    ``test_each``: test every probe for being inside (else all are inside). ``known``: a
    triangle of c (or -1): the distance to it bounds a probe's depth, so a probe that
    cannot beat ``floor`` is skipped and the others' searches start bounded.
    """
    best = floor
    r = sh.margin[s]
    for k in range(n_probes(sh.kind[s])):
        px, py, pz = probe(sh, s, st, k)
        surface = True  # whether the rays must decide (inside_fast, its rays cast last)
        if test_each:
            g = _cell_index(mesh, c, px, py, pz)
            if g < 0 and mesh.grid_start[c] >= 0:
                continue  # outside the component's box
            if g >= 0 and mesh.grid[g] != SURFACE:
                if mesh.grid[g] != IN:
                    continue
                surface = False
        b2 = math.inf
        if known >= 0:
            b2 = point_triangle_dist2(px, py, pz, mesh.tri[known])
        thr = best - r
        thr2 = thr * thr if thr > 0.0 else -1.0
        for k2 in range(nmet):  # an inside probe is at most this far from the surface
            if b2 <= thr2:
                break  # (a hint: the exact test follows)
            t2 = stack[MET0 + k2]
            if t2 != known:
                b2 = min(b2, point_triangle_dist2(px, py, pz, mesh.tri[t2]))
        if r + math.sqrt(b2) <= best:
            continue
        if test_each and surface:  # a surface cell (or no grid): the surface is near
            d = r + math.sqrt(nearest_dist2(mesh, c, px, py, pz, stack, b2))
            if d > best and inside(mesh, c, px, py, pz, stack):
                best = d
            continue
        d = r + math.sqrt(nearest_dist2(mesh, c, px, py, pz, stack, b2))
        best = max(best, d)
    return best


@njit(cache=True, _nrt=False)
def _wholly_inside(sh, s, st, mesh, c, stack):
    """Whether shape s, which crosses no triangle of closed component c, lies inside it.

    Its centre decides (:func:`inside_fast`). When the centre's grid cell holds surface, the
    other probes' cells are looked at before casting rays: all the core's points are on the
    same side. (A box counted as not crossing may still overlap a triangle by the touching
    tolerance, so that a corner could lie across; boxes take the centre's answer alone.)
    """
    px, py, pz = probe(sh, s, st, 0)
    g = _cell_index(mesh, c, px, py, pz)
    if g < 0 or mesh.grid[g] != SURFACE or sh.kind[s] == BOX:
        return inside_fast(mesh, c, px, py, pz, stack)
    for k in range(1, n_probes(sh.kind[s])):
        qx, qy, qz = probe(sh, s, st, k)
        h = _cell_index(mesh, c, qx, qy, qz)
        if h < 0:
            return False  # outside the component's box (it has a grid: g >= 0)
        if mesh.grid[h] != SURFACE:
            return mesh.grid[h] == IN
    return inside(mesh, c, px, py, pz, stack)


@njit(cache=True, _nrt=False)
def shape_mesh_penetration(sh, s, st, mesh, m, rtol, ws, stack):
    """Penetration depth of shape s (placed in st) into mesh obstacle m (module docstring).

    Work is saved without changing the value: boxes, spheres and capsules have closed-form
    depths against a triangle (separating axes, segment distances); for cylinders and
    convex pieces cheap bounds (:func:`_tri_bounds`) settle most triangles (for a cylinder
    an exact overlap test, :func:`cylinder_triangle_overlap`, comes first), the probes (a
    lower bound of the result) come next, and a triangle left over gets its depth (exact for
    a cylinder, :func:`cylinder_triangle_depth`; EPA for a convex piece) only if its upper
    bound could raise the result.
    """
    _, A, B, LO, HI, SZ = st
    scale = max(mesh.obs_scale[m], SZ[s])
    scale = max(scale, max(abs(A[s, 0]), max(abs(A[s, 1]), abs(A[s, 2]))))
    scale = max(scale, max(abs(B[s, 0]), max(abs(B[s, 1]), abs(B[s, 2]))))
    tol = rtol * scale
    r = sh.margin[s]
    pen = 0.0
    for c in range(mesh.obs_cstart[m], mesh.obs_cstart[m] + mesh.obs_ccount[m]):
        root = mesh.comp_root[c]
        if not _box_overlap(LO, HI, s, mesh.node_lo, mesh.node_hi, root, tol):
            continue
        best, crossing, ncand, known, nmet = _surface(sh, s, st, mesh, c, tol, ws, stack)
        if ncand > 0 and mesh.comp_closed[c]:
            # the candidate of the largest upper bound first: its depth lets the probes and
            # the other candidates be skipped (the maximum does not depend on the order)
            k0 = 0
            for k in range(1, ncand):
                if stack[KEY0 + k] > stack[KEY0 + k0]:
                    k0 = k
            t = stack[STACK + k0]
            stack[STACK + k0] = -1
            T = mesh.tri[t]
            _, _, _, upper = _tri_bounds(sh, s, st, T, mesh.normal[t])
            if r + upper > best:
                best = max(best, r - _tri_sd(sh, s, st, T, tol, ws, math.inf))
        if mesh.comp_closed[c]:
            if crossing:
                best = _probe_depths(sh, s, st, mesh, c, True, stack, known, best, nmet)
            elif (LO[s, 0] >= mesh.node_lo[root, 0] and LO[s, 1] >= mesh.node_lo[root, 1]
                  and LO[s, 2] >= mesh.node_lo[root, 2] and HI[s, 0] <= mesh.node_hi[root, 0]
                  and HI[s, 1] <= mesh.node_hi[root, 1]
                  and HI[s, 2] <= mesh.node_hi[root, 2]):
                # the centre's grid cell first, here: outside the solid (the usual answer)
                # it decides without a call that passes the mesh's arrays
                g = _cell_index(mesh, c, A[s, 0], A[s, 1], A[s, 2])
                if g >= 0 and mesh.grid[g] == OUT:
                    pass
                elif _wholly_inside(sh, s, st, mesh, c, stack):
                    best = _probe_depths(sh, s, st, mesh, c, False, stack, -1, best, 0)
        for k in range(ncand):
            t = stack[STACK + k]
            if t < 0:
                continue  # done first
            T = mesh.tri[t]
            _, _, _, upper = _tri_bounds(sh, s, st, T, mesh.normal[t])
            if r + upper <= best:
                continue
            p = r - _tri_sd(sh, s, st, T, tol, ws, math.inf)
            best = max(best, p)
        pen = max(pen, best)
    return pen if pen > tol else 0.0


@njit(cache=True, inline="always", _nrt=False)
def _near(sh, s, st, mesh, m, rtol):
    """Whether shape s's bounding box meets one of obstacle m's components' (padded by the
    touching tolerance, as :func:`shape_mesh_penetration` pads them): else its depth is 0.
    Tested here, inline, because a call passes the mesh's ~30 arrays (a third of a clear
    posture's time went to calls that found nothing)."""
    _, A, B, LO, HI, SZ = st
    scale = max(mesh.obs_scale[m], SZ[s])
    scale = max(scale, max(abs(A[s, 0]), max(abs(A[s, 1]), abs(A[s, 2]))))
    scale = max(scale, max(abs(B[s, 0]), max(abs(B[s, 1]), abs(B[s, 2]))))
    tol = rtol * scale
    for c in range(mesh.obs_cstart[m], mesh.obs_cstart[m] + mesh.obs_ccount[m]):
        if _box_overlap(LO, HI, s, mesh.node_lo, mesh.node_hi, mesh.comp_root[c], tol):
            return True
    return False


@njit(cache=True, _nrt=False)
def mesh_terms(rob, st, mesh, rtol, ws, stack, out):
    """Penetration of each robot shape into each mesh obstacle, into out (R, M); the sum."""
    total = 0.0
    for m in range(mesh.obs_cstart.shape[0]):
        for i in range(rob.kind.shape[0]):
            p = 0.0
            if _near(rob, i, st, mesh, m, rtol):
                p = shape_mesh_penetration(rob, i, st, mesh, m, rtol, ws, stack)
            out[i, m] = p
            total += p
    return total


@njit(cache=True, _nrt=False)
def mesh_total(rob, st, mesh, rtol, ws, stack):
    """Sum of :func:`mesh_terms` without storing them."""
    total = 0.0
    for m in range(mesh.obs_cstart.shape[0]):
        for i in range(rob.kind.shape[0]):
            if _near(rob, i, st, mesh, m, rtol):
                total += shape_mesh_penetration(rob, i, st, mesh, m, rtol, ws, stack)
    return total


_ = CONVEX  # probes dispatch on the other kinds, convex pieces take the last branch
