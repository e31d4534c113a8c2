"""Pictures of a robot's volume and of any obstacle (issue 14).

:func:`draw_bodies` draws every collision shape of a design's bodies at a posture (boxes,
cylinders, capsules, spheres, convex pieces) as translucent surfaces, those that enter an
obstacle or another body of a checked pair in red; :func:`draw_obstacle` draws one task
obstacle of any kind (a triangle mesh too), clipped to the view box where that is cheap.
"""

from __future__ import annotations

import numpy as np

from modarm.geometry import shapes as gs

BODY_COLOR = "#4c72b0"
HIT_COLOR = "#d62728"
OBSTACLE_COLOR = "#8c8c8c"


def _placed(rob, k, F):
    """World pose of shape k (capsules: identity) from the posture's frames F."""
    f = int(rob.frame[k])
    W = np.eye(4) if f < 0 else F[f]
    return W @ rob.local_T[k]


def _sphere_mesh(c, r, n=10):
    u, v = np.meshgrid(np.linspace(0, 2 * np.pi, n), np.linspace(0, np.pi, n // 2 + 1))
    return (c[0] + r * np.cos(u) * np.sin(v), c[1] + r * np.sin(u) * np.sin(v),
            c[2] + r * np.cos(v))


def _tube(a, b, r, n=12):
    """A cylinder surface of radius r around the segment a-b (x, y, z grids)."""
    z = b - a
    L = np.linalg.norm(z)
    if L == 0.0:
        return None
    z = z / L
    x = np.cross(z, [1.0, 0, 0] if abs(z[0]) < 0.9 else [0, 1.0, 0])
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    t = np.linspace(0, 2 * np.pi, n)
    s = np.array([0.0, 1.0])
    T, S = np.meshgrid(t, s)
    P = (a[:, None, None] + L * S[None] * z[:, None, None]
         + r * (np.cos(T)[None] * x[:, None, None] + np.sin(T)[None] * y[:, None, None]))
    return P[0], P[1], P[2]


def _box_polys(W, h):
    c = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]) * h
    p = c @ W[:3, :3].T + W[:3, 3]
    quads = [(0, 1, 3, 2), (4, 5, 7, 6), (0, 1, 5, 4), (2, 3, 7, 6), (0, 2, 6, 4), (1, 3, 7, 5)]
    return [p[list(q)] for q in quads]


def _hull_polys(W, v):
    from scipy.spatial import ConvexHull

    p = v @ W[:3, :3].T + W[:3, 3]
    try:
        hull = ConvexHull(p)
    except Exception:  # a flat or degenerate piece: draw its points' outline only
        return []
    return [p[s] for s in hull.simplices]


def draw_shape(ax, rob, k, F, color, alpha=0.35):
    """Draw shape k of ``rob`` (ShapeArrays) at the posture with D-H frames ``F``."""
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    kind = int(rob.kind[k])
    prm = rob.params[k]
    W = _placed(rob, k, F)
    if kind == gs.SPHERE:
        ax.plot_surface(*_sphere_mesh(W[:3, 3], prm[0]), color=color, alpha=alpha,
                        linewidth=0, zorder=4)
    elif kind == gs.CAPSULE:
        fa, fb = int(rob.frame[k]), int(rob.frame_b[k])
        Fa = np.eye(4) if fa < 0 else F[fa]
        Fb = np.eye(4) if fb < 0 else F[fb]
        a = Fa[:3, :3] @ prm[1:4] + Fa[:3, 3]
        b = Fb[:3, :3] @ prm[4:7] + Fb[:3, 3]
        r = float(prm[0])
        if r <= 0.0:
            ax.plot(*np.stack([a, b]).T, color=color, lw=3, zorder=4)
            return
        tube = _tube(a, b, r)
        if tube is not None:
            ax.plot_surface(*tube, color=color, alpha=alpha, linewidth=0, zorder=4)
        for c in (a, b):
            ax.plot_surface(*_sphere_mesh(c, r, 8), color=color, alpha=alpha, linewidth=0,
                            zorder=4)
    elif kind == gs.BOX:
        ax.add_collection3d(Poly3DCollection(_box_polys(W, prm[:3]), facecolors=color,
                                             alpha=alpha, edgecolors="0.3", linewidths=0.3,
                                             zorder=4))
    elif kind == gs.CYLINDER:
        h = float(prm[1])
        a = W[:3, 3] - h * W[:3, 2]
        b = W[:3, 3] + h * W[:3, 2]
        tube = _tube(a, b, float(prm[0]))
        if tube is not None:
            ax.plot_surface(*tube, color=color, alpha=alpha, linewidth=0, zorder=4)
    else:
        v = rob.verts[rob.vstart[k]:rob.vstart[k] + rob.vcount[k]]
        polys = _hull_polys(W, v)
        if polys:
            ax.add_collection3d(Poly3DCollection(polys, facecolors=color, alpha=alpha,
                                                 edgecolors="none", zorder=4))


def colliding_shapes(model, F) -> np.ndarray:
    """Which robot shapes enter an obstacle or another shape of a checked pair, (S,) bool."""
    from modarm.geometry.collision import penetration_breakdown

    ob, sf = penetration_breakdown(model, np.asarray(F)[None])
    hit = ob[0].sum(axis=1) > 0.0
    for p, (i, j) in enumerate(model.pairs):
        if sf[0, p] > 0.0:
            hit[i] = hit[j] = True
    return hit


def draw_bodies(ax, model, F) -> int:
    """Every robot shape of the collision model at frames F; returns how many are in red
    (entering an obstacle or colliding with another body)."""
    hit = colliding_shapes(model, F)
    rob = model.robot
    for k in range(rob.n):
        draw_shape(ax, rob, k, F, HIT_COLOR if hit[k] else BODY_COLOR,
                   alpha=0.6 if hit[k] else 0.3)
    return int(hit.sum())


def draw_obstacle(ax, ob, lo=None, hi=None) -> None:
    """One task obstacle of any kind (box, sphere, cylinder, capsule, triangle mesh)."""
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    from modarm.design.bodies import _obstacle_geometry, _is_box

    if _is_box(ob):
        shapes, meshes = [gs.box(np.asarray(ob.size, float), ob.world_T_box)], []
    else:
        shapes, meshes = _obstacle_geometry(ob, None)
    if shapes:
        arr = gs.pack(shapes)
        for k in range(arr.n):
            draw_shape(ax, arr, k, np.eye(4)[None], OBSTACLE_COLOR, alpha=0.12)
    for m in meshes:
        tri = m.vertices[m.faces]
        if lo is not None and hi is not None:   # the triangles with a corner in the view
            inside = np.all((tri >= lo - 1e-9) & (tri <= hi + 1e-9), axis=2).any(axis=1)
            tri = tri[inside]
        if len(tri):
            ax.add_collection3d(Poly3DCollection(list(tri), facecolors=OBSTACLE_COLOR,
                                                 alpha=0.15, edgecolors="0.5",
                                                 linewidths=0.2, zorder=1))
