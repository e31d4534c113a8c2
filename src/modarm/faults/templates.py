"""Spatial fault tolerant design templates (paper Sec. 4.5, Tables 3 and 4).

**Table 3** (5 DOF, positional). With ``alpha_2 = alpha_4 = 0`` the offsets ``d_2 = a``,
``d_3 = -a`` (and ``b``, ``-b``) cancel exactly, so the tool point ``u_1 + ... + u_5`` (unit
link directions) does not depend on ``a``, ``b``. Joint 1 swings the first link about the
vertical; joints 2-3 are a planar 2R in the vertical plane of link 1; joints 4-5 a planar 2R
in the plane spanned by link 3 and that plane's normal. The paper's FTWS cross-section in the
x-z half-plane ``x >= 0`` (x = distance from the first axis, the FTWS being symmetric about
it) is

    A = {(x, z) : x <= 2  and  (x - 1)^2 + z^2 <= 4}

bounded by two arcs of radius 2 about ``(x = 1, z = 0)`` and the line ``x = 2`` between
``z = +-sqrt(3)``. (Why ``x <= 2``: with joint 1 frozen the tool reaches at most 2 out of the
vertical plane of link 1, and a frozen joint 1 must still reach the whole circle of radius x.)
On the axis (``x = 0``) the two arcs meet the mirrored half-section at ``z = +-sqrt(3)``, a
corner; ``A`` contains the origin and is convex in the half-plane, so the FTWS has no holes
or central void and is star-shaped about the base: scaling the robot by ``lambda > 1``
scales ``A`` and contains it. Tests check ``A`` against :func:`modarm.faults.workspace.ftws_grid`.

**Table 4** (8 DOF): Table 3's robot with a zero-length 3-roll wrist. The paper finds by
Monte Carlo that it is 1-fault tolerant in *every* orientation at the points of Table 3's
FTWS (the *dextrous* FTWS). :func:`dextrous_monte_carlo` confirms this for failures of joints
1-6 and 8, but not for the wrist's middle joint: frozen at (or near) 0 or 180 deg it makes
joints 6 and 8 collinear, the approach must then lie along the last link, and about one
random pose in ten of the FTWS is out of reach; :func:`wrist_pitch_straight_residual`
confirms each such miss by an exhaustive search that does not use the IK.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from modarm.errors import RequestError
from modarm.faults.robots import template_5dof, template_8dof

SQRT3 = float(np.sqrt(3.0))
TEMPLATES = {"5dof": template_5dof, "8dof": template_8dof}


def _rz(points):
    p = np.asarray(points, dtype=float)
    if p.shape[-1] != 3:
        raise RequestError(f"points: expected (x, y, z) rows, got shape {p.shape}")
    return np.hypot(p[..., 0], p[..., 1]), p[..., 2]


def in_table3_ftws(points, scale: float = 1.0) -> np.ndarray:
    """Whether positions (..., 3) lie in the Table 3 template's FTWS (scaled by ``scale``)."""
    r, z = _rz(points)
    r, z = r / scale, z / scale
    return (r <= 2.0 + 1e-12) & ((r - 1.0) ** 2 + z ** 2 <= 4.0 + 1e-12)


def _arc_distance(px, pz, cx, lo, hi):
    """Distance from points to the arc of radius 2 about (cx, 0), polar angles [lo, hi]."""
    dx, dz = px - cx, pz
    ang = np.arctan2(dz, dx)
    on = (ang >= lo) & (ang <= hi)
    radial = np.abs(np.hypot(dx, dz) - 2.0)
    ends = [(cx + 2 * np.cos(t), 2 * np.sin(t)) for t in (lo, hi)]
    end_d = np.minimum(*[np.hypot(px - ex, pz - ez) for ex, ez in ends])
    return np.where(on, radial, end_d)


def table3_boundary_distance(x, z) -> np.ndarray:
    """Distance from cross-section points (x >= 0, z) to the boundary of the Table 3 FTWS
    (the two arcs, the line x = 2, and, for points near the axis, the mirrored arcs)."""
    x = np.asarray(x, dtype=float)
    z = np.asarray(z, dtype=float)
    t60 = np.pi / 3
    d_line = np.hypot(x - 2.0, np.maximum(np.abs(z) - SQRT3, 0.0))
    d = d_line
    for cx, ranges in ((1.0, ((t60, 2 * t60), (-2 * t60, -t60))),
                       (-1.0, ((t60, 2 * t60), (-2 * t60, -t60)))):
        for lo, hi in ranges:
            d = np.minimum(d, _arc_distance(x, z, cx, lo, hi))
    return d


def table3_scale(points) -> float:
    """Smallest ``lambda`` so that every point is in the FTWS of Table 3 scaled by lambda.

    Per point ``(r, z)``: ``lambda >= r / 2`` (the line) and
    ``3 lambda^2 + 2 r lambda - (r^2 + z^2) >= 0`` (the arc), i.e.
    ``lambda >= (-r + sqrt(4 r^2 + 3 z^2)) / 3``. The region is star-shaped about the base,
    so every larger lambda works too (no holes, Sec. 4.5).

    Parameters
    ----------
    points : array_like, shape (P, 3)

    Returns
    -------
    float
        0 when all points are at the base.
    """
    r, z = _rz(np.atleast_2d(points))
    lam = np.maximum(r / 2.0, (-r + np.sqrt(4 * r * r + 3 * z * z)) / 3.0)
    return float(lam.max()) if lam.size else 0.0


def scale_by_bisection(points, inside_at_scale, lo: float, hi: float, tol: float = 1e-3,
                       max_steps: int = 40) -> float:
    """Smallest scale in ``[lo, hi]`` with ``inside_at_scale(lambda)`` True (all points in the
    scaled FTWS), by bisection; valid because the FTWS has no holes (monotone in lambda).

    ``inside_at_scale(hi)`` must be True, else RequestError."""
    if not inside_at_scale(hi):
        raise RequestError(f"the points are not in the template's FTWS even at scale {hi:g}")
    for _ in range(max_steps):
        if hi - lo <= tol * max(1.0, hi):
            break
        mid = 0.5 * (lo + hi)
        if inside_at_scale(mid):
            hi = mid
        else:
            lo = mid
    return hi


def template_scale(name: str, points, *, numeric: bool = False, tol: float = 1e-3,
                   rng=0, **check_kw) -> float:
    """Smallest scale factor putting ``points`` (P, 3) in the FTWS of a scaled template.

    ``numeric=False`` uses the analytic region (:func:`table3_scale`; Table 4's dextrous
    FTWS is the same region); ``numeric=True`` bisects with the numerical FTWS check
    (:func:`modarm.faults.ftcheck.check_points`) on the scaled robot.
    """
    if name not in TEMPLATES:
        raise RequestError(f"unknown template {name!r}; expected one of {', '.join(TEMPLATES)}")
    points = np.atleast_2d(np.asarray(points, dtype=float))
    lam = table3_scale(points)
    if not numeric:
        return lam
    from modarm.faults.ftcheck import check_points

    def inside(s):
        chain = template_5dof(scale=s)
        return bool(check_points(chain, points, 1, space="position", rng=rng,
                                 **check_kw).fault_tolerant.all())

    hi = max(lam * 1.25, 1e-3)
    return scale_by_bisection(points, inside, 0.5 * lam, hi, tol)


def sample_table3_ftws(n: int, rng, min_margin: float = 0.05, scale: float = 1.0) -> np.ndarray:
    """Points (n, 3) uniform in the Table 3 FTWS (by volume) at least ``min_margin`` inside."""
    rng = np.random.default_rng(rng)
    out = []
    while sum(len(o) for o in out) < n:
        p = rng.uniform([-2, -2, -2], [2, 2, 2], (4 * n, 3))
        r, z = _rz(p)
        ok = in_table3_ftws(p) & (table3_boundary_distance(r, z) >= min_margin)
        out.append(p[ok])
    return np.concatenate(out)[:n] * scale


@dataclass(frozen=True)
class MonteCarloResult:
    """Outcome of :func:`dextrous_monte_carlo`: trials, successes and the failures' rows
    ``(point x, y, z, joint, angle_rad, residual)``."""

    trials: int
    successes: int
    failures: np.ndarray


def dextrous_monte_carlo(n_points: int = 6, n_orientations: int = 2, n_faults: int = 3,
                         rng=0, a: float = 0.3, b: float = 0.2, n_starts: int = 16,
                         max_iter: int = 200, joints=None, angles=None,
                         min_margin: float = 0.05) -> MonteCarloResult:
    """Monte Carlo check of Table 4's claim (Sec. 4.5): the 8-DOF template is 1-fault
    tolerant in every orientation at points of Table 3's FTWS.

    Samples points in the FTWS (at least ``min_margin`` inside), uniform random orientations,
    a random failed joint (from ``joints``, 0-based; default all 8) and a frozen angle
    (uniform on the circle, or uniform from the array ``angles``, radians); each 7-DOF ROD
    must reach the pose (multi-start IK, ``n_starts`` starts).

    Finding (see :func:`wrist_pitch_straight_unreachable`): with the wrist's middle joint
    (joint 7) frozen near 0 or 180 deg, joints 6 and 8 are (nearly) collinear and some poses
    of the FTWS are out of reach, so the claim holds for joints 1-6 and 8 but not for every
    frozen angle of joint 7.
    """
    from modarm.faults.workspace import random_rotations
    from modarm.kinematics import ik_best

    rng = np.random.default_rng(rng)
    chain = template_8dof(a, b)
    choices = np.arange(chain.n) if joints is None else np.asarray(joints, dtype=int)
    pts = sample_table3_ftws(n_points, rng, min_margin=min_margin)
    fails = []
    trials = ok_count = 0
    for p in pts:
        for R in random_rotations(n_orientations, rng):
            T = np.eye(4)
            T[:3, :3] = R
            T[:3, 3] = p
            for _ in range(n_faults):
                j = int(rng.choice(choices))
                ang = float(rng.uniform(-np.pi, np.pi) if angles is None else rng.choice(angles))
                rod = chain.lock([j], [ang])
                q0 = rng.uniform(-np.pi, np.pi, (n_starts, rod.dof))
                res = ik_best(rod, T, q0, space="pose", limits=False, max_iter=max_iter)
                trials += 1
                if bool(res.success):
                    ok_count += 1
                else:
                    fails.append([*p, j, ang, float(np.hypot(res.pos_err, res.rot_err))])
    return MonteCarloResult(trials, ok_count, np.asarray(fails).reshape(-1, 6))


def wrist_pitch_straight_residual(pose, a: float = 0.3, b: float = 0.2, grid: int = 61,
                                  refine: int = 20) -> float:
    """Exhaustive check, independent of the IK, of one pose for Table 4 with joint 7 frozen
    at 0 (wrist straight): the least residual of the three conditions it must meet.

    With ``q7 = 0`` the approach is ``-z_5`` and the tool is ``o_5 + z_5``, so the arm must
    put ``w = p + approach`` at ``o_3 + x_4`` (``x_4`` a unit vector normal to ``z_3``; the
    offsets a, b cancel) with ``z_3`` normal to the approach: ``|w - o_3| = 1``,
    ``(w - o_3) . z_3 = 0``, ``z_3 . approach = 0`` in the three angles ``q_1..q_3``
    (``q_4``, ``q_5``, ``q_6 + q_8`` then follow). Searched on a ``grid^3`` grid, the best
    ``refine`` cells polished by least squares. Returns the smallest
    ``sqrt(sum of squared conditions)``: 0 (to ~1e-8) iff the pose is reachable.
    """
    from scipy.optimize import least_squares

    from modarm.kinematics import fk_frames

    T = np.asarray(pose, dtype=float)
    p, appr = T[:3, 3], T[:3, 2]
    w = p + appr
    arm = template_8dof(a, b)
    sub = arm.replace(d=arm.d[:3], a=arm.a[:3], alpha=arm.alpha[:3],
                      theta_offset=np.zeros(3), q_min=None, q_max=None, locked=None,
                      locked_q=None, prismatic=None)
    g = np.linspace(-np.pi, np.pi, int(grid), endpoint=False)
    Q = np.stack(np.meshgrid(g, g, g, indexing="ij"), -1).reshape(-1, 3)
    F = fk_frames(sub, Q)[:, 3]
    dv = w - F[:, :3, 3]
    z3 = F[:, :3, 2]
    f = (np.sum(dv * dv, 1) - 1) ** 2 + np.sum(dv * z3, 1) ** 2 + (z3 @ appr) ** 2

    def res(x):
        Fx = fk_frames(sub, x)[3]
        d = w - Fx[:3, 3]
        z = Fx[:3, 2]
        return [d @ d - 1.0, d @ z, z @ appr]

    best = np.argsort(f)[:refine]
    return float(min(np.sqrt(2 * least_squares(res, Q[i]).cost) for i in best))
