"""Readable NumPy references for the collision kernels (test oracles, not fast).

Signed distance by support functions
------------------------------------
For convex sets A and B with support functions ``h_A(u) = max_{x in A} u . x``, the
Minkowski difference ``M = A - B`` has ``h_M(u) = h_A(u) + h_B(-u)``, and

    sd(A, B) = - min over unit u of h_M(u)

is the distance when A and B are apart and minus the minimum translation distance (the
penetration depth) when they overlap: if the origin is outside M, ``-h_M(-u)`` is the
distance of M from the origin along u and its maximum is the distance; if it is inside,
``h_M(u)`` is how far M reaches along u and its minimum is the depth. This is a different
algorithm from GJK/EPA (a minimisation over the sphere of directions: dense Fibonacci
sampling, then Nelder-Mead from the best samples), with closed-form support functions
written here again. Shapes' margins (sphere, capsule radii) add to ``h``.
"""

from __future__ import annotations

import numpy as np

from modarm.geometry.shapes import BOX, CAPSULE, CONVEX, CYLINDER, SPHERE, TRIANGLE, Shape


def fibonacci_sphere(n: int) -> np.ndarray:
    """n nearly uniform unit vectors (n, 3)."""
    k = np.arange(n) + 0.5
    z = 1.0 - 2.0 * k / n
    phi = np.pi * (1.0 + 5.0 ** 0.5) * k
    r = np.sqrt(1.0 - z * z)
    return np.stack([r * np.cos(phi), r * np.sin(phi), z], axis=-1)


def support_value(shape: Shape, world_T_frame, u, frame_b_T=None) -> np.ndarray:
    """``h(u) = max over the shape of u . x`` for directions u (..., 3), world coordinates.

    ``world_T_frame`` places the frame carrying the shape; ``frame_b_T`` the frame of a
    capsule's end b (default: the same).
    """
    u = np.asarray(u, dtype=float)
    F = np.asarray(world_T_frame, dtype=float)
    k = shape.kind
    if k == CAPSULE:
        Fb = F if frame_b_T is None else np.asarray(frame_b_T, dtype=float)
        a = F[:3, :3] @ shape.params[1:4] + F[:3, 3]
        b = Fb[:3, :3] @ shape.params[4:7] + Fb[:3, 3]
        return np.maximum(u @ a, u @ b) + shape.params[0]
    T = F @ shape.pose
    R, c = T[:3, :3], T[:3, 3]
    ul = u @ R  # local directions (R^T u)
    if k == SPHERE:
        return u @ c + shape.params[0]
    if k == BOX:
        return u @ c + np.abs(ul) @ shape.params[:3]
    if k == CYLINDER:
        r, h = shape.params[0], shape.params[1]
        return u @ c + r * np.hypot(ul[..., 0], ul[..., 1]) + h * np.abs(ul[..., 2])
    if k in (CONVEX, TRIANGLE):
        return u @ c + (ul @ shape.vertices.T).max(axis=-1)
    raise ValueError(f"unknown shape kind {k}")


def signed_distance_ref(A: Shape, TA, B: Shape, TB, samples: int = 4000, starts: int = 6,
                        TA_b=None, TB_b=None) -> float:
    """Signed distance of two placed shapes (margins included): ``-min_u h_A(u) + h_B(-u)``."""
    from scipy.optimize import minimize

    def f(u):
        u = np.asarray(u, dtype=float)
        u = u / np.linalg.norm(u, axis=-1, keepdims=True)
        return support_value(A, TA, u, TA_b) + support_value(B, TB, -u, TB_b)

    U = fibonacci_sphere(samples)
    vals = f(U)
    best = vals.min()
    for i in np.argsort(vals)[:starts]:
        r = minimize(lambda x: float(f(x[None])[0]), U[i], method="Nelder-Mead",
                     options={"xatol": 1e-13, "fatol": 1e-15, "maxiter": 4000})
        best = min(best, float(r.fun))
    return -best


def penetration_ref(A: Shape, TA, B: Shape, TB, rtol: float = 1e-9, scale: float = 1.0,
                    **kw) -> float:
    """Penetration depth ``max(0, -sd)`` of two placed shapes, 0 up to ``rtol * scale``."""
    p = -signed_distance_ref(A, TA, B, TB, **kw)
    return p if p > rtol * scale else 0.0
