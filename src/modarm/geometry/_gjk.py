"""GJK distance and EPA penetration depth between convex cores, in numba.

A *core* is one of the convex sets of :mod:`modarm.geometry.shapes` (point, segment, box,
cylinder, convex hull of vertices) or a mesh triangle, given by its support function in world
coordinates. For two cores A and B with Minkowski difference ``M = A - B``:

* apart: GJK (Gilbert-Johnson-Keerthi, with van den Bergen's termination test) converges to
  the point of M nearest the origin; its norm is the distance;
* overlapping: EPA (the expanding polytope algorithm) grows a polytope inside M from GJK's
  last simplex until the face nearest the origin is on M's boundary; its distance is the
  penetration depth, the minimum translation distance (MTD) that separates the cores. When
  M is flat (a point against a triangle, two coplanar segments) the origin lies on its
  boundary and the depth is 0.

``core_signed_distance`` returns the distance when apart and minus the depth when
overlapping: continuous in the poses, 0 exactly when the cores touch. The shapes' margins
(sphere and capsule radii) are subtracted by the callers.

Every function is njit-callable and allocates nothing: the simplex and the EPA polytope live
in a workspace made once by :func:`make_workspace`.
"""

from __future__ import annotations

import math

import numpy as np

from modarm._jit import njit
from modarm.geometry.shapes import BOX, CAPSULE, CYLINDER, SPHERE, TRIANGLE

#: EPA polytope limits (vertices, faces, horizon edges)
MAX_V = 128
MAX_F = 2 * MAX_V
MAX_E = 3 * MAX_V
#: GJK iteration limit (it converges in ~10 for polytopes; curved cores take more)
GJK_MAX_IT = 128


@njit(cache=True)
def make_workspace():
    """Scratch arrays: (simplex (4, 3), EPA vertices, faces, normals, distances, alive, edges)."""
    return (np.zeros((4, 3)), np.zeros((MAX_V, 3)), np.zeros((MAX_F, 3), np.int64),
            np.zeros((MAX_F, 3)), np.zeros(MAX_F), np.zeros(MAX_F, np.bool_),
            np.zeros((MAX_E, 2), np.int64))


@njit(cache=True, _nrt=False)
def support(kind, W, prm, verts, vs, vc, a, b, dx, dy, dz):
    """World support point of a core in the world direction d.

    ``W`` (4, 4) is the shape's world frame (box, cylinder, convex), ``prm`` its parameters,
    ``verts[vs:vs + vc]`` a convex piece's vertices in its frame (a triangle's in the world),
    ``a``, ``b`` a segment's world end points (a point: ``a``).
    """
    if kind == SPHERE:
        return a[0], a[1], a[2]
    if kind == CAPSULE:
        if (b[0] - a[0]) * dx + (b[1] - a[1]) * dy + (b[2] - a[2]) * dz > 0.0:
            return b[0], b[1], b[2]
        return a[0], a[1], a[2]
    if kind == TRIANGLE:
        best = vs
        bd = verts[vs, 0] * dx + verts[vs, 1] * dy + verts[vs, 2] * dz
        for k in range(vs + 1, vs + 3):
            d = verts[k, 0] * dx + verts[k, 1] * dy + verts[k, 2] * dz
            if d > bd:
                bd = d
                best = k
        return verts[best, 0], verts[best, 1], verts[best, 2]
    lx = W[0, 0] * dx + W[1, 0] * dy + W[2, 0] * dz
    ly = W[0, 1] * dx + W[1, 1] * dy + W[2, 1] * dz
    lz = W[0, 2] * dx + W[1, 2] * dy + W[2, 2] * dz
    if kind == BOX:
        sx = prm[0] if lx >= 0.0 else -prm[0]
        sy = prm[1] if ly >= 0.0 else -prm[1]
        sz = prm[2] if lz >= 0.0 else -prm[2]
    elif kind == CYLINDER:
        rr = math.sqrt(lx * lx + ly * ly)
        if rr > 0.0:
            sx = prm[0] * lx / rr
            sy = prm[0] * ly / rr
        else:
            sx = 0.0
            sy = 0.0
        sz = prm[1] if lz >= 0.0 else -prm[1]
    else:  # CONVEX
        best = vs
        bd = verts[vs, 0] * lx + verts[vs, 1] * ly + verts[vs, 2] * lz
        for k in range(vs + 1, vs + vc):
            d = verts[k, 0] * lx + verts[k, 1] * ly + verts[k, 2] * lz
            if d > bd:
                bd = d
                best = k
        sx = verts[best, 0]
        sy = verts[best, 1]
        sz = verts[best, 2]
    return (W[0, 0] * sx + W[0, 1] * sy + W[0, 2] * sz + W[0, 3],
            W[1, 0] * sx + W[1, 1] * sy + W[1, 2] * sz + W[1, 3],
            W[2, 0] * sx + W[2, 1] * sy + W[2, 2] * sz + W[2, 3])


# ----------------------------------------------------------------------------- simplex


@njit(cache=True, inline="always", _nrt=False)
def _dot(ax, ay, az, bx, by, bz):
    return ax * bx + ay * by + az * bz


@njit(cache=True, _nrt=False)
def _tri_closest(S, i, j, k):
    """Closest point to the origin of triangle S[i], S[j], S[k] (Ericson, Sec. 5.1.5).

    Returns (vx, vy, vz, mask): mask bits 1, 2, 4 say which of i, j, k the closest feature
    uses.
    """
    ax, ay, az = S[i, 0], S[i, 1], S[i, 2]
    bx, by, bz = S[j, 0], S[j, 1], S[j, 2]
    cx, cy, cz = S[k, 0], S[k, 1], S[k, 2]
    abx, aby, abz = bx - ax, by - ay, bz - az
    acx, acy, acz = cx - ax, cy - ay, cz - az
    d1 = -_dot(abx, aby, abz, ax, ay, az)
    d2 = -_dot(acx, acy, acz, ax, ay, az)
    if d1 <= 0.0 and d2 <= 0.0:
        return ax, ay, az, 1
    d3 = -_dot(abx, aby, abz, bx, by, bz)
    d4 = -_dot(acx, acy, acz, bx, by, bz)
    if d3 >= 0.0 and d4 <= d3:
        return bx, by, bz, 2
    vc = d1 * d4 - d3 * d2
    if vc <= 0.0 and d1 >= 0.0 and d3 <= 0.0:
        t = d1 / (d1 - d3)
        return ax + t * abx, ay + t * aby, az + t * abz, 3
    d5 = -_dot(abx, aby, abz, cx, cy, cz)
    d6 = -_dot(acx, acy, acz, cx, cy, cz)
    if d6 >= 0.0 and d5 <= d6:
        return cx, cy, cz, 4
    vb = d5 * d2 - d1 * d6
    if vb <= 0.0 and d2 >= 0.0 and d6 <= 0.0:
        t = d2 / (d2 - d6)
        return ax + t * acx, ay + t * acy, az + t * acz, 5
    va = d3 * d6 - d5 * d4
    if va <= 0.0 and (d4 - d3) >= 0.0 and (d5 - d6) >= 0.0:
        t = (d4 - d3) / ((d4 - d3) + (d5 - d6))
        return bx + t * (cx - bx), by + t * (cy - by), bz + t * (cz - bz), 6
    den = va + vb + vc
    if not den > 0.0:  # degenerate (collinear) triangle: the best edge
        return _degenerate_tri(S, i, j, k)
    v = vb / den
    w = vc / den
    return ax + v * abx + w * acx, ay + v * aby + w * acy, az + v * abz + w * acz, 7


@njit(cache=True, inline="always", _nrt=False)
def _seg_closest(S, i, j):
    """Closest point to the origin of segment S[i]-S[j]: (vx, vy, vz, mask over (i, j))."""
    ax, ay, az = S[i, 0], S[i, 1], S[i, 2]
    dx, dy, dz = S[j, 0] - ax, S[j, 1] - ay, S[j, 2] - az
    dd = _dot(dx, dy, dz, dx, dy, dz)
    t = -_dot(ax, ay, az, dx, dy, dz)
    if t <= 0.0 or dd == 0.0:
        return ax, ay, az, 1
    if t >= dd:
        return S[j, 0], S[j, 1], S[j, 2], 2
    t /= dd
    return ax + t * dx, ay + t * dy, az + t * dz, 3


@njit(cache=True, inline="always", _nrt=False)
def _degenerate_tri(S, i, j, k):
    """Closest point of a flat (collinear) triangle: the nearest of its three edges."""
    x1, y1, z1, m1 = _seg_closest(S, i, j)
    x2, y2, z2, m2 = _seg_closest(S, i, k)
    x3, y3, z3, m3 = _seg_closest(S, j, k)
    n1 = x1 * x1 + y1 * y1 + z1 * z1
    n2 = x2 * x2 + y2 * y2 + z2 * z2
    n3 = x3 * x3 + y3 * y3 + z3 * z3
    mask2 = (1 if m2 & 1 else 0) | (4 if m2 & 2 else 0)
    mask3 = (2 if m3 & 1 else 0) | (4 if m3 & 2 else 0)
    if n1 <= n2 and n1 <= n3:
        return x1, y1, z1, m1
    if n2 <= n3:
        return x2, y2, z2, mask2
    return x3, y3, z3, mask3


@njit(cache=True, inline="always", _nrt=False)
def _keep(S, n, mask):
    """Keep the simplex vertices whose mask bit is set (in order); returns the new size."""
    m = 0
    for i in range(n):
        if mask & (1 << i):
            if m != i:
                S[m, 0] = S[i, 0]
                S[m, 1] = S[i, 1]
                S[m, 2] = S[i, 2]
            m += 1
    return m


@njit(cache=True, inline="always", _nrt=False)
def _outside(S, i, j, k, o):
    """Whether the origin is on the other side of plane (i, j, k) than vertex o (or the
    tetrahedron is flat there, so that the face must be tested)."""
    ax, ay, az = S[i, 0], S[i, 1], S[i, 2]
    ux, uy, uz = S[j, 0] - ax, S[j, 1] - ay, S[j, 2] - az
    vx, vy, vz = S[k, 0] - ax, S[k, 1] - ay, S[k, 2] - az
    nx, ny, nz = uy * vz - uz * vy, uz * vx - ux * vz, ux * vy - uy * vx
    sp = -_dot(nx, ny, nz, ax, ay, az)
    sd = _dot(nx, ny, nz, S[o, 0] - ax, S[o, 1] - ay, S[o, 2] - az)
    nn = math.sqrt(_dot(nx, ny, nz, nx, ny, nz))
    ext = math.sqrt(_dot(ux, uy, uz, ux, uy, uz) + _dot(vx, vy, vz, vx, vy, vz)) + 1e-300
    if abs(sd) <= 1e-12 * nn * ext:
        return True
    return sp * sd < 0.0


@njit(cache=True, _nrt=False)
def closest_on_simplex(S, n, boundary=False):
    """Closest point to the origin of the simplex S[:n]; reduces S to the feature holding it.

    Returns (vx, vy, vz, n_new); ``n_new == 4`` means the origin is inside the tetrahedron.
    ``boundary``: the origin is known to lie outside the tetrahedron, so the nearest point
    of its four faces is the answer (no face is skipped by the side tests, which rounding
    defeats on a nearly flat tetrahedron).
    """
    if n == 1:
        return S[0, 0], S[0, 1], S[0, 2], 1
    if n == 2:
        x, y, z, m = _seg_closest(S, 0, 1)
        return x, y, z, _keep(S, 2, m)
    if n == 3:
        x, y, z, m = _tri_closest(S, 0, 1, 2)
        return x, y, z, _keep(S, 3, m)
    # tetrahedron: the nearest of the faces the origin lies outside of
    best = math.inf
    bx = by = bz = 0.0
    bmask = 0
    found = False
    for f in range(4):
        if f == 0:
            i, j, k, o = 0, 1, 2, 3
        elif f == 1:
            i, j, k, o = 0, 2, 3, 1
        elif f == 2:
            i, j, k, o = 0, 3, 1, 2
        else:
            i, j, k, o = 1, 3, 2, 0
        if boundary or _outside(S, i, j, k, o):
            found = True
            x, y, z, m = _tri_closest(S, i, j, k)
            d = x * x + y * y + z * z
            if d < best:
                best = d
                bx, by, bz = x, y, z
                bmask = ((1 << i) if m & 1 else 0) | ((1 << j) if m & 2 else 0) | \
                        ((1 << k) if m & 4 else 0)
    if not found:
        return 0.0, 0.0, 0.0, 4
    return bx, by, bz, _keep(S, 4, bmask)


# ------------------------------------------------------------------------------- GJK


@njit(cache=True, _nrt=False)
def gjk(kA, WA, pA, vA, vsA, vcA, aA, bA, kB, WB, pB, vB, vsB, vcB, aB, bB,
        dx, dy, dz, stop, scale, S):
    """Distance between two cores (GJK). ``d`` is a first search direction (e.g. the centre
    of A minus that of B), ``scale`` the size of the coordinates (for tolerances).

    Returns (dist, n, status): status 0 converged (apart, ``dist`` the distance), 1 the cores
    overlap (``dist`` 0, the simplex ``S[:n]`` holds the origin), 2 separated by more than
    ``stop`` (``dist`` a lower bound of the distance).
    """
    if dx == 0.0 and dy == 0.0 and dz == 0.0:
        dx = 1.0
    wa = support(kA, WA, pA, vA, vsA, vcA, aA, bA, -dx, -dy, -dz)
    wb = support(kB, WB, pB, vB, vsB, vcB, aB, bB, dx, dy, dz)
    S[0, 0] = wa[0] - wb[0]
    S[0, 1] = wa[1] - wb[1]
    S[0, 2] = wa[2] - wb[2]
    n = 1
    vx, vy, vz = S[0, 0], S[0, 1], S[0, 2]
    eps_abs = 1e-13 * scale
    eps2 = eps_abs * eps_abs
    rel2 = 1e-14  # (1e-7)^2: relative accuracy of the distance
    stop2 = stop * stop
    for _ in range(GJK_MAX_IT):
        vv = vx * vx + vy * vy + vz * vz
        if vv <= eps2:
            return 0.0, n, 1
        wa = support(kA, WA, pA, vA, vsA, vcA, aA, bA, -vx, -vy, -vz)
        wb = support(kB, WB, pB, vB, vsB, vcB, aB, bB, vx, vy, vz)
        wx, wy, wz = wa[0] - wb[0], wa[1] - wb[1], wa[2] - wb[2]
        vw = vx * wx + vy * wy + vz * wz
        if vw > 0.0 and vw * vw > stop2 * vv:
            return vw / math.sqrt(vv), n, 2
        if vv - vw <= rel2 * vv + eps2:
            return math.sqrt(vv), n, 0
        for i in range(n):  # no new support point: converged
            if S[i, 0] == wx and S[i, 1] == wy and S[i, 2] == wz:
                return math.sqrt(vv), n, 0
        S[n, 0] = wx
        S[n, 1] = wy
        S[n, 2] = wz
        n += 1
        nx, ny, nz, n = closest_on_simplex(S, n)
        if n == 4:
            if not vw > 0.0:
                return 0.0, n, 1
            # v . w > 0: w minimises v . x over M, so the plane v . x = v . w separates the
            # origin from M and from every simplex in it. The side tests said "inside" on
            # a nearly flat tetrahedron (a curved core's support points crowd together as
            # GJK converges): its nearest face point is the answer.
            nx, ny, nz, n = closest_on_simplex(S, 4, True)
        nvv = nx * nx + ny * ny + nz * nz
        if nvv >= vv:  # no progress (rounding): v is as close as it gets
            return math.sqrt(vv), n, 0
        vx, vy, vz = nx, ny, nz
    return math.sqrt(vx * vx + vy * vy + vz * vz), n, 0


# ------------------------------------------------------------------------------- EPA


@njit(cache=True, _nrt=False)
def _face(V, F, FN, FD, alive, f, i, j, k, cx, cy, cz, orient):
    """Set face f = (i, j, k); ``orient``: turn it away from the interior point c (otherwise
    (i, j, k) is counter-clockwise seen from outside). False if degenerate."""
    ux, uy, uz = V[j, 0] - V[i, 0], V[j, 1] - V[i, 1], V[j, 2] - V[i, 2]
    wx, wy, wz = V[k, 0] - V[i, 0], V[k, 1] - V[i, 1], V[k, 2] - V[i, 2]
    nx, ny, nz = uy * wz - uz * wy, uz * wx - ux * wz, ux * wy - uy * wx
    nn = math.sqrt(nx * nx + ny * ny + nz * nz)
    if not nn > 0.0:
        alive[f] = False
        return False
    nx /= nn
    ny /= nn
    nz /= nn
    if orient and nx * (V[i, 0] - cx) + ny * (V[i, 1] - cy) + nz * (V[i, 2] - cz) < 0.0:
        j, k = k, j
        nx, ny, nz = -nx, -ny, -nz
    F[f, 0] = i
    F[f, 1] = j
    F[f, 2] = k
    FN[f, 0] = nx
    FN[f, 1] = ny
    FN[f, 2] = nz
    FD[f] = nx * V[i, 0] + ny * V[i, 1] + nz * V[i, 2]
    alive[f] = True
    return True


@njit(cache=True, _nrt=False)
def _msupport(kA, WA, pA, vA, vsA, vcA, aA, bA, kB, WB, pB, vB, vsB, vcB, aB, bB,
              dx, dy, dz):
    wa = support(kA, WA, pA, vA, vsA, vcA, aA, bA, dx, dy, dz)
    wb = support(kB, WB, pB, vB, vsB, vcB, aB, bB, -dx, -dy, -dz)
    return wa[0] - wb[0], wa[1] - wb[1], wa[2] - wb[2]


@njit(cache=True, _nrt=False)
def epa(kA, WA, pA, vA, vsA, vcA, aA, bA, kB, WB, pB, vB, vsB, vcB, aB, bB,
        n, scale, ws):
    """Penetration depth (MTD) of two overlapping cores from GJK's simplex ``ws[0][:n]``.

    Returns a depth >= 0 (0 when the Minkowski difference is flat, i.e. the origin is on its
    boundary). Accurate to ``1e-9 * scale`` for polytopes; curved cores stop at the vertex
    limit with a depth accurate to the polytope's resolution there (a lower bound).
    """
    S, V, F, FN, FD, alive, E = ws
    tol = 1e-9 * scale
    if n == 1:
        return 0.0
    for i in range(n):
        V[i, 0] = S[i, 0]
        V[i, 1] = S[i, 1]
        V[i, 2] = S[i, 2]
    nv = n
    if nv == 2:  # blow the segment up to a triangle
        ux, uy, uz = V[1, 0] - V[0, 0], V[1, 1] - V[0, 1], V[1, 2] - V[0, 2]
        uu = ux * ux + uy * uy + uz * uz
        # a direction perpendicular to u: u x (the axis least aligned with u)
        ax, ay, az = abs(ux), abs(uy), abs(uz)
        if ax <= ay and ax <= az:
            p1x, p1y, p1z = 0.0, -uz, uy
        elif ay <= az:
            p1x, p1y, p1z = uz, 0.0, -ux
        else:
            p1x, p1y, p1z = -uy, ux, 0.0
        p2x, p2y, p2z = uy * p1z - uz * p1y, uz * p1x - ux * p1z, ux * p1y - uy * p1x
        best = 0.0
        for t in range(6):
            c = math.cos(t * math.pi / 3.0)
            s = math.sin(t * math.pi / 3.0)
            dx = c * p1x + s * p2x
            dy = c * p1y + s * p2y
            dz = c * p1z + s * p2z
            wx, wy, wz = _msupport(kA, WA, pA, vA, vsA, vcA, aA, bA, kB, WB, pB, vB, vsB, vcB,
                                   aB, bB, dx, dy, dz)
            # distance of w from the segment's line
            rx, ry, rz = wx - V[0, 0], wy - V[0, 1], wz - V[0, 2]
            cxp = ry * uz - rz * uy
            cyp = rz * ux - rx * uz
            czp = rx * uy - ry * ux
            h = (cxp * cxp + cyp * cyp + czp * czp) / max(uu, 1e-300)
            if h > best:
                best = h
                V[2, 0], V[2, 1], V[2, 2] = wx, wy, wz
        if not math.sqrt(best) > tol:
            return 0.0  # M is (almost) a segment: flat
        nv = 3
    if nv == 3:  # add the support on the side of the triangle away from the origin's side
        ux, uy, uz = V[1, 0] - V[0, 0], V[1, 1] - V[0, 1], V[1, 2] - V[0, 2]
        wx, wy, wz = V[2, 0] - V[0, 0], V[2, 1] - V[0, 1], V[2, 2] - V[0, 2]
        nx, ny, nz = uy * wz - uz * wy, uz * wx - ux * wz, ux * wy - uy * wx
        nn = math.sqrt(nx * nx + ny * ny + nz * nz)
        if not nn > 0.0:
            return 0.0
        nx /= nn
        ny /= nn
        nz /= nn
        px, py, pz = _msupport(kA, WA, pA, vA, vsA, vcA, aA, bA, kB, WB, pB, vB, vsB, vcB,
                               aB, bB, nx, ny, nz)
        mx, my, mz = _msupport(kA, WA, pA, vA, vsA, vcA, aA, bA, kB, WB, pB, vB, vsB, vcB,
                               aB, bB, -nx, -ny, -nz)
        d0 = nx * V[0, 0] + ny * V[0, 1] + nz * V[0, 2]
        hp = nx * px + ny * py + nz * pz - d0
        hm = d0 - (nx * mx + ny * my + nz * mz)
        # The triangle's plane holds the origin (to rounding). If M lies on one side of it,
        # the origin is on M's boundary. Otherwise the tetrahedron on one side holds the
        # origin on its face, and EPA adds the other side first (keeping the hull convex,
        # which a bipyramid on the triangle need not be).
        o = abs(d0)
        if not (hp > tol + o and hm > tol + o):
            return 0.0
        V[3, 0], V[3, 1], V[3, 2] = px, py, pz
        nv = 4
    cx = (V[0, 0] + V[1, 0] + V[2, 0] + V[3, 0]) / 4.0
    cy = (V[0, 1] + V[1, 1] + V[2, 1] + V[3, 1]) / 4.0
    cz = (V[0, 2] + V[1, 2] + V[2, 2] + V[3, 2]) / 4.0
    ok = _face(V, F, FN, FD, alive, 0, 0, 1, 2, cx, cy, cz, True)
    ok &= _face(V, F, FN, FD, alive, 1, 0, 1, 3, cx, cy, cz, True)
    ok &= _face(V, F, FN, FD, alive, 2, 0, 2, 3, cx, cy, cz, True)
    ok &= _face(V, F, FN, FD, alive, 3, 1, 2, 3, cx, cy, cz, True)
    nf = 4
    if not ok:
        return 0.0  # a flat start: the origin is on M's boundary
    best = math.inf
    for _ in range(MAX_V):
        # the live face nearest the origin
        f = -1
        fd = math.inf
        for g in range(nf):
            if alive[g] and FD[g] < fd:
                fd = FD[g]
                f = g
        if f < 0:
            break
        best = fd
        nx, ny, nz = FN[f, 0], FN[f, 1], FN[f, 2]
        wx, wy, wz = _msupport(kA, WA, pA, vA, vsA, vcA, aA, bA, kB, WB, pB, vB, vsB, vcB,
                               aB, bB, nx, ny, nz)
        if nx * wx + ny * wy + nz * wz - fd <= tol or nv >= MAX_V:
            break
        # the faces w sees (strictly: faces w is coplanar with stay, which keeps the hull
        # convex to within eps and its faces from multiplying on flat parts of M)
        eps_vis = 1e-12 * scale
        nvis = 0
        nlive = 0
        for g in range(nf):
            if alive[g]:
                nlive += 1
                i0 = F[g, 0]
                if (FN[g, 0] * (wx - V[i0, 0]) + FN[g, 1] * (wy - V[i0, 1])
                        + FN[g, 2] * (wz - V[i0, 2])) > eps_vis:
                    nvis += 1
        # a polytope with V vertices has 2V - 4 faces: stop before the slots run out
        if nlive - nvis + 3 * nvis + 2 > MAX_F:
            break
        iw = nv
        V[iw, 0], V[iw, 1], V[iw, 2] = wx, wy, wz
        nv += 1
        # remove the visible faces; their unshared edges form the horizon
        ne = 0
        for g in range(nf):
            if not alive[g]:
                continue
            i0 = F[g, 0]
            if (FN[g, 0] * (wx - V[i0, 0]) + FN[g, 1] * (wy - V[i0, 1])
                    + FN[g, 2] * (wz - V[i0, 2])) > eps_vis:
                alive[g] = False
                for e in range(3):
                    p = F[g, e]
                    q = F[g, (e + 1) % 3]
                    hit = -1
                    for h in range(ne):
                        if E[h, 0] == q and E[h, 1] == p:
                            hit = h
                            break
                    if hit >= 0:
                        ne -= 1
                        E[hit, 0] = E[ne, 0]
                        E[hit, 1] = E[ne, 1]
                    elif ne < MAX_E:
                        E[ne, 0] = p
                        E[ne, 1] = q
                        ne += 1
        # new faces from the horizon to w (reuse dead slots)
        slot = 0
        for h in range(ne):
            while slot < nf and alive[slot]:
                slot += 1
            _face(V, F, FN, FD, alive, slot, E[h, 0], E[h, 1], iw, cx, cy, cz, False)
            if slot == nf:
                nf += 1
            slot += 1
    if best == math.inf:
        return 0.0
    return max(best, 0.0)


@njit(cache=True, _nrt=False)
def core_signed_distance(kA, WA, pA, vA, vsA, vcA, aA, bA, kB, WB, pB, vB, vsB, vcB, aB, bB,
                         dx, dy, dz, stop, scale, ws):
    """Distance between two cores when apart, minus their penetration depth when they overlap.

    Returns ``(sd, exact)``: ``exact`` is False when the cores are known to be more than
    ``stop`` apart, ``sd`` then being a lower bound (> stop) of the distance.
    """
    d, n, status = gjk(kA, WA, pA, vA, vsA, vcA, aA, bA, kB, WB, pB, vB, vsB, vcB, aB, bB,
                       dx, dy, dz, stop, scale, ws[0])
    if status == 2:
        return d, False
    if status == 0:
        return d, True
    return -epa(kA, WA, pA, vA, vsA, vcA, aA, bA, kB, WB, pB, vB, vsB, vcB, aB, bB, n,
                scale, ws), True
