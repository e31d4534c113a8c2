"""The planar 3R in closed form: preimage and ROD acceptability (paper Sec. 5, Figs. 10-12).

``beta`` walks the loop of absolute angles ``phi`` of the last link for which the wrist point
``w = p - l3 u(phi)`` is within the 2R reach, ``phi = c + h cos(beta)`` with elbow sign
``sign(sin(beta))`` (smooth through the fold where the elbow straightens); each ROD is a 2R
arm whose reach and Jacobian depend only on the distance to its centre. Revolute chains only:
:func:`planar3r_of` declines any other chain (the numerical methods take it).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import prange

from modarm._jit import njit
from modarm.faults.trajectory.common import TWO_PI, wrap
from modarm.faults.trajectory.paths import PathFileError
from modarm.faults.trajectory.preimage import Preimage
from modarm.kinematics.dh import DHChain


@dataclass(frozen=True)
class Planar3R:
    """A planar 3R chain reduced to link vectors in the base plane.

    The absolute angle of link k's vector is ``theta_1 + .. + theta_k + e_k`` (D-H thetas),
    its length ``l_k``; the tool point is the tip of the third (which includes the tool
    offset). Positions are in the base frame: ``p_base = R^T (p - b)`` in 2-D.
    """

    l: np.ndarray        # (3,)
    e: np.ndarray        # (3,)
    offset: np.ndarray   # (3,) D-H theta offsets
    base_xy: np.ndarray  # (2,)
    base_R: np.ndarray   # (2, 2)

    def to_base(self, p):
        """World x-y points (..., 2) -> base frame (..., 2)."""
        return (np.asarray(p, dtype=float)[..., :2] - self.base_xy) @ self.base_R

    def reach(self) -> tuple[float, float]:
        """The 3R annulus ``(r_min, r_max)`` about the base."""
        lmax = float(np.max(self.l))
        return max(0.0, 2 * lmax - float(np.sum(self.l))), float(np.sum(self.l))


def planar_revolute(chain: DHChain, tol: float = 1e-12) -> bool:
    """Every joint a free revolute one, every ``alpha = 0``, the base z axis the world's:
    a planar revolute chain (d and the tool's z offset only lift the plane)."""
    if chain.dof != chain.n or chain.has_prismatic:
        return False
    if np.any(np.abs(wrap(chain.alpha)) > tol):
        return False
    R = np.asarray(chain.world_T_base)[:3, :3]
    return abs(R[2, 2] - 1.0) <= 1e-9


def planar3r_of(chain: DHChain, tol: float = 1e-12) -> Planar3R | None:
    """The closed-form planar 3R model of a chain, or None if it is not one.

    A chain qualifies when it has 3 free revolute joints, every ``alpha = 0`` and the base z
    axis is the world z axis (d and the tool's z offset only lift the plane).
    """
    if chain.n != 3 or not planar_revolute(chain, tol):
        return None
    R = np.asarray(chain.world_T_base)[:3, :3]
    a = np.asarray(chain.a, dtype=float)
    tx, ty = chain.n_T_tool[0, 3], chain.n_T_tool[1, 3]
    v3 = np.array([a[2] + tx, ty])
    l = np.array([abs(a[0]), abs(a[1]), float(np.hypot(*v3))])
    e = np.array([np.pi if a[0] < 0 else 0.0, np.pi if a[1] < 0 else 0.0,
                  float(np.arctan2(v3[1], v3[0]))])
    return Planar3R(l=l, e=e, offset=np.asarray(chain.theta_offset, float).copy(),
                    base_xy=np.asarray(chain.world_T_base)[:2, 3].copy(),
                    base_R=R[:2, :2].copy())


def _u(phi):
    return np.stack([np.cos(phi), np.sin(phi)], axis=-1)


def planar3r_cases(m: Planar3R, pb) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Self-motion structure at base-frame points ``pb`` (..., 2).

    Returns ``(case, centres (..., 2), half_widths (..., 2))``: case 0 unreachable; 1 one
    loop (an arc of last-link angles phi about the angle of p, limited by the 2R's outer
    reach; elbow up one way and down the other); 4 the same about the opposite angle
    (limited by the inner reach); 2 two loops (two arcs); 3 two loops (every phi; elbow up
    and elbow down). For cases 1, 2, 4 the arcs are ``phi in centre +- half_width``; for
    case 3 centre is the angle of p. The case changes exactly at the critical radii.
    """
    l1, l2, l3 = m.l
    r = np.linalg.norm(pb, axis=-1)
    ang = np.arctan2(pb[..., 1], pb[..., 0])
    Lp, Lm = l1 + l2, abs(l1 - l2)
    with np.errstate(divide="ignore", invalid="ignore"):
        x_out = (r**2 + l3**2 - Lp**2) / (2 * r * l3)
        x_in = (r**2 + l3**2 - Lm**2) / (2 * r * l3)
    small = r < 1e-12
    # at r = 0 |w| = l3 for every phi
    x_out = np.where(small, np.where(l3 <= Lp, -np.inf, np.inf), x_out)
    x_in = np.where(small, np.where(l3 >= Lm, np.inf, -np.inf), x_in)
    out_act, in_act = x_out > -1, x_in < 1
    empty = (x_out > np.minimum(x_in, 1.0)) | (x_in < -1) | (x_out > 1)
    A_out = np.arccos(np.clip(x_out, -1, 1))  # |phi - ang| <= A_out
    A_in = np.arccos(np.clip(x_in, -1, 1))    # |phi - ang| >= A_in
    case = np.where(empty, 0, np.where(out_act & in_act, 2, np.where(
        out_act, 1, np.where(in_act, 4, 3))))
    c0 = np.where(out_act & ~in_act, ang, np.where(~out_act & in_act, ang + np.pi, ang))
    h0 = np.where(out_act & ~in_act, A_out, np.pi - A_in)
    mid, half = (A_in + A_out) / 2, (A_out - A_in) / 2
    centres = np.stack([np.where(case == 2, ang + mid, np.where(case == 3, ang, c0)),
                        np.where(case == 2, ang - mid, ang)], axis=-1)
    halves = np.stack([np.where(case == 2, half, h0), np.where(case == 2, half, 0.0)], axis=-1)
    return case, centres, halves


def planar3r_ik(m: Planar3R, pb, phi, elbow) -> np.ndarray:
    """Module joint angles q (..., 3) with last-link angle ``phi`` and elbow sign (+-1).

    ``pb`` (..., 2) base-frame points; the wrist point is clipped to the 2R reach (exact on
    the preimage loops, where it is within reach).
    """
    l1, l2, l3 = m.l
    w = pb - l3 * _u(phi)
    x2 = np.clip((np.sum(w * w, axis=-1) - l1**2 - l2**2) / (2 * l1 * l2), -1.0, 1.0)
    g = elbow * np.arccos(x2)
    psi1 = np.arctan2(w[..., 1], w[..., 0]) - np.arctan2(l2 * np.sin(g), l1 + l2 * np.cos(g))
    t1 = psi1 - m.e[0]
    t2 = psi1 + g - m.e[1] - t1
    t3 = phi - m.e[2] - t1 - t2
    th = np.stack([t1, t2, t3], axis=-1)
    return wrap(th - m.offset)



def planar3r_preimage(m: Planar3R, path, nb: int) -> Preimage:
    """Closed-form preimage of a closed path for the planar 3R.

    Parameters
    ----------
    m : Planar3R
    path : array_like, shape (NA, 2)
        World x-y path samples.
    nb : int
        Number of beta samples per loop.

    Where the path crosses a critical radius the number of self-motion loops changes
    (one loop <-> two); the grid then has two sheets, the second invalid where there is one
    loop, and those columns are marked not index-aligned.

    Raises
    ------
    PathFileError
        A point out of reach.
    """
    pb = m.to_base(path)
    case, centres, halves = planar3r_cases(m, pb)
    if np.any(case == 0):
        i = int(np.flatnonzero(case == 0)[0])
        lo, hi = m.reach()
        raise PathFileError("<path>", None, f"points within the arm's reach {lo:g} <= r <= {hi:g}",
                            f"sample {i} at r = {np.linalg.norm(pb[i]):.6g}")
    beta = TWO_PI * np.arange(nb) / nb
    two = (case == 2) | (case == 3)
    S = 2 if np.any(two) else 1
    na = len(pb)
    q = np.zeros((na, S, nb, 3))
    valid = np.ones((na, S, nb), bool)
    if S == 2:
        valid[~two, 1] = False
    arc_el = np.where(np.sin(beta) >= 0, 1.0, -1.0)[None, :]
    for s in range(S):
        full = (case == 3)[:, None]
        phi_full = centres[:, None, 0] + beta[None, :]
        phi_arc = centres[:, None, s] + halves[:, None, s] * np.cos(beta)[None, :]
        phi = np.where(full, phi_full, phi_arc)
        el = np.where(full, 1.0 if s == 0 else -1.0, arc_el)
        q[:, s] = planar3r_ik(m, pb[:, None, :], phi, el)
    q[~valid] = 0.0
    aligned = case == np.roll(case, -1)
    return Preimage(q=q, valid=valid, beta=beta, aligned=aligned, method="planar-3r", case=case)


# ---- planar ROD acceptability: kernel + NumPy reference ----------------------------------
def _sigma_2r_ref(a, b, c):
    """sigma_min of a 2R arm (links a, b) whose tool is at distance c from its base; 0 out of reach."""
    a, b, c = np.broadcast_arrays(*(np.asarray(v, dtype=float) for v in (a, b, c)))
    with np.errstate(divide="ignore", invalid="ignore"):
        x = (c * c - a * a - b * b) / (2 * a * b)
    T = a * a + 2 * b * b + 2 * a * b * x
    D = a * a * b * b * (1 - x * x)
    s2 = (T - np.sqrt(np.maximum(T * T - 4 * D, 0.0))) / 2
    ok = (a > 0) & (b > 0) & (np.abs(x) <= 1)
    return np.where(ok, np.sqrt(np.maximum(s2, 0.0)), 0.0)


def _rod_geometry_ref(m: Planar3R, q):
    """Per ROD j (frozen joint j): centre (..., 3, 2) and links a, b (..., 3)."""
    th = np.asarray(q) + m.offset
    l1, l2, l3 = m.l
    e1, e2, e3 = m.e
    zero = np.zeros(th.shape[:-1])
    c0 = l1 * _u(th[..., 0] + e1)
    centre = np.stack([c0, np.zeros_like(c0), np.zeros_like(c0)], axis=-2)
    a12 = np.hypot(l1 * np.cos(e1) + l2 * np.cos(th[..., 1] + e2),
                   l1 * np.sin(e1) + l2 * np.sin(th[..., 1] + e2))
    a23 = np.hypot(l2 * np.cos(e2) + l3 * np.cos(th[..., 2] + e3),
                   l2 * np.sin(e2) + l3 * np.sin(th[..., 2] + e3))
    a = np.stack([zero + l2, a12, zero + l1], axis=-1)
    b = np.stack([zero + l3, zero + l3, a23], axis=-1)
    return centre, a, b


def planar3r_rod_sigma_ref(m: Planar3R, q, pb) -> np.ndarray:
    """NumPy reference: min over the path of each ROD's sigma_min.

    Parameters
    ----------
    q : array_like, shape (N, 3)
        Postures (module angles); joint j freezes at ``q[:, j]``.
    pb : array_like, shape (NA, 2)
        Path in the base frame.

    Returns
    -------
    ndarray, shape (N, 3)
        ``min_alpha sigma_min`` of the ROD with joint j frozen (0 when it cannot reach).
    """
    centre, a, b = _rod_geometry_ref(m, q)
    d = np.linalg.norm(np.asarray(pb)[None, None, :, :] - centre[:, :, None, :], axis=-1)
    return _sigma_2r_ref(a[..., None], b[..., None], d).min(axis=-1)


@njit(cache=True)
def _sigma_2r(a, b, c):
    if a <= 0.0 or b <= 0.0:
        return 0.0
    x = (c * c - a * a - b * b) / (2.0 * a * b)
    if x > 1.0 or x < -1.0:
        return 0.0
    T = a * a + 2.0 * b * b + 2.0 * a * b * x
    D = a * a * b * b * (1.0 - x * x)
    disc = max(T * T - 4.0 * D, 0.0)
    s2 = 0.5 * (T - math.sqrt(disc))
    return math.sqrt(s2) if s2 > 0.0 else 0.0


@njit(cache=True, parallel=True)
def _planar3r_rod_sigma_kernel(th, pb, l, e):
    # sigma_min of a 2R is unimodal in the distance c on its reach interval and 0 outside, so
    # its minimum over the path is attained at the nearest or the farthest path point.
    N = th.shape[0]
    out = np.empty((N, 3))
    l1, l2, l3 = l[0], l[1], l[2]
    r2min = np.inf
    r2max = 0.0
    for i in range(pb.shape[0]):
        r2 = pb[i, 0] * pb[i, 0] + pb[i, 1] * pb[i, 1]
        r2min = min(r2min, r2)
        r2max = max(r2max, r2)
    rmin = math.sqrt(r2min)
    rmax = math.sqrt(r2max)
    for k in prange(N):
        t1, t2, t3 = th[k, 0], th[k, 1], th[k, 2]
        cx = l1 * math.cos(t1 + e[0])
        cy = l1 * math.sin(t1 + e[0])
        a12 = math.hypot(l1 * math.cos(e[0]) + l2 * math.cos(t2 + e[1]),
                         l1 * math.sin(e[0]) + l2 * math.sin(t2 + e[1]))
        a23 = math.hypot(l2 * math.cos(e[1]) + l3 * math.cos(t3 + e[2]),
                         l2 * math.sin(e[1]) + l3 * math.sin(t3 + e[2]))
        d2min = np.inf
        d2max = 0.0
        for i in range(pb.shape[0]):
            dx = pb[i, 0] - cx
            dy = pb[i, 1] - cy
            d2 = dx * dx + dy * dy
            d2min = min(d2min, d2)
            d2max = max(d2max, d2)
        out[k, 0] = min(_sigma_2r(l2, l3, math.sqrt(d2min)), _sigma_2r(l2, l3, math.sqrt(d2max)))
        out[k, 1] = min(_sigma_2r(a12, l3, rmin), _sigma_2r(a12, l3, rmax))
        out[k, 2] = min(_sigma_2r(l1, a23, rmin), _sigma_2r(l1, a23, rmax))
    return out


def planar3r_rod_sigma(m: Planar3R, q, pb) -> np.ndarray:
    """As :func:`planar3r_rod_sigma_ref`, numba kernel: (..., 3) postures -> (..., 3)."""
    q = np.asarray(q, dtype=float)
    th = np.ascontiguousarray((q + m.offset).reshape(-1, 3))
    out = _planar3r_rod_sigma_kernel(th, np.ascontiguousarray(pb, dtype=float),
                                     np.ascontiguousarray(m.l), np.ascontiguousarray(m.e))
    return out.reshape(q.shape)
