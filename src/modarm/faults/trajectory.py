"""Task specific fault tolerance: fault tolerant joint trajectories for a closed path (Sec. 5).

The task is a closed Cartesian path ``p(alpha)``, ``0 <= alpha < 1``, repeated over and over.
A manipulator with one redundant degree of freedom relative to the task (``n = m + 1``) has,
at every path point, a one-dimensional preimage (self-motion), parameterised here by
``beta in T^1``: ``theta = f(p(alpha), beta)`` (the paper's Fig. 10 surface). The preimage
may have several components ("sheets"), each a closed loop in ``T^n``.

A posture at ``alpha_1`` is **acceptable** (Fig. 11) when, for every joint ``j`` frozen at its
angle there, the reduced order derivative (ROD, now non-redundant) can follow the whole
repeating path from that posture without reaching an internal singularity (its smallest
singular value stays above ``sigma_tol``) and without leaving its reach. Acceptable postures
are in particular locally fault tolerant (:mod:`modarm.faults.local`).

A **fault tolerant trajectory** is a continuous periodic ``beta(alpha)`` through acceptable
postures (Fig. 12). We search the ``(alpha, sheet, beta)`` grid with wrap-around in alpha
and beta: from a node one may step to the next alpha column with a bounded beta step
(``window``) provided the joint angles move by at most a step bound (about one grid cell,
:func:`step_threshold`); where consecutive columns are not parameterised alike (the number
of self-motion loops changes at a critical value, or a traced loop after one period) the
moves go to the nearest postures within the bound instead. Either a cycle winding once
around the path is found (the cheapest one through the best-margin start, then smoothed and
re-verified), or the exhaustive search proves, on that grid, that none exists, and says
which joint's failure cuts every path.

Two ways of computing the preimage and the acceptable set:

- the **planar 3R** (any link lengths, planar positions, m = 2) in closed form:
  ``beta`` walks the loop of absolute angles ``phi`` of the last link for which the wrist
  point ``w = p - l3 u(phi)`` is within the 2R reach, ``phi = c + h cos(beta)`` with elbow
  sign ``sign(sin(beta))`` (smooth through the fold where the elbow straightens); each ROD is
  a 2R arm whose reach and Jacobian depend only on the distance to its centre;
- any chain with ``n = m + 1`` numerically: self-motion loops traced by continuation along
  the Jacobian null space (predictor along the null vector, Newton corrector) and sampled
  at equal arc length; RODs tracked along the path by Newton continuation.

Joint limits are not considered (the paper's fault tolerance theory).
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass, field

import numpy as np
from numba import njit, prange

from modarm.errors import RequestError, TaskFileError
from modarm.kinematics.dh import DHChain

TWO_PI = 2.0 * np.pi


class PathFileError(TaskFileError):
    """A path file (CSV of ``x,y[,z]`` points of a closed path) is malformed or unusable."""


# =========================================================================================
# Paths
# =========================================================================================
def read_path_csv(file, dim: int | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Read a CSV path: rows ``x,y`` or ``x,y,z``, optional header row, ``#`` comments.

    Parameters
    ----------
    file : str or path
    dim : {2, 3} or None
        Required number of coordinates per row (None: take the first data row's).

    Returns
    -------
    points : ndarray, shape (P, dim)
    lines : ndarray of int, shape (P,)
        1-based line number of each point (for error messages).

    Raises
    ------
    PathFileError
        Missing file, non-numbers, wrong column count (with the line number).
    """
    name = str(file)
    try:
        with open(file, newline="") as f:
            text = f.read()
    except OSError as exc:
        raise PathFileError(name, None, "a readable CSV path file", exc.strerror or str(exc)) from None
    points, lines = [], []
    for lineno, row in enumerate(csv.reader(text.splitlines()), start=1):
        cells = [c.strip() for c in row]
        if not cells or all(c == "" for c in cells) or cells[0].startswith("#"):
            continue
        if not points and not lines and all(c.lower() in ("x", "y", "z") for c in cells):
            continue  # header
        want = dim if dim is not None else (len(points[0]) if points else None)
        if want is None:
            if len(cells) not in (2, 3):
                raise PathFileError(name, lineno, "2 or 3 numbers x,y[,z]",
                                    f"{len(cells)} fields {','.join(cells)!r}")
        elif len(cells) != want:
            what = "x,y" if want == 2 else "x,y,z"
            raise PathFileError(name, lineno, f"{want} numbers {what}",
                                f"{len(cells)} fields {','.join(cells)!r}")
        try:
            vals = [float(c) for c in cells]
        except ValueError:
            bad = next(c for c in cells if not _is_float(c))
            raise PathFileError(name, lineno, "a number", repr(bad)) from None
        if not all(math.isfinite(v) for v in vals):
            raise PathFileError(name, lineno, "finite numbers", ",".join(cells))
        points.append(vals)
        lines.append(lineno)
    if not points:
        raise PathFileError(name, None, "at least 3 points of a closed path", "no points")
    return np.array(points, dtype=float), np.array(lines, dtype=int)


def _is_float(s: str) -> bool:
    try:
        float(s)
        return True
    except ValueError:
        return False


def check_closed_path(points, lines=None, file: str = "<path>", jump_factor: float = 5.0):
    """Validate the points of a closed path (first point not repeated at the end).

    Parameters
    ----------
    points : array_like, shape (P, d)
    lines : array_like of int, shape (P,), optional
        Line numbers for messages (default 1..P).
    file : str
        File name for messages.
    jump_factor : float
        A step (including the closing step from the last point back to the first) longer
        than ``jump_factor`` times the median step means the path is open or has a jump.

    Raises
    ------
    PathFileError
        Fewer than 3 points, the first point repeated at the end, a zero-length path, the
        closing step or another step too long.
    """
    P = np.asarray(points, dtype=float)
    lines = np.arange(1, len(P) + 1) if lines is None else np.asarray(lines)
    if len(P) < 3:
        raise PathFileError(file, None, "at least 3 points of a closed path", f"{len(P)} point(s)")
    steps = np.linalg.norm(np.roll(P, -1, axis=0) - P, axis=1)  # step k: point k -> k+1 (last: closing)
    scale = max(float(np.max(np.abs(P))), 1.0)
    if steps[-1] <= 1e-12 * scale:
        raise PathFileError(file, int(lines[-1]), "a closed path listing each point once",
                            f"the first point (line {lines[0]}) repeated at the end; drop the last row")
    med = float(np.median(steps))
    if med <= 1e-12 * scale:
        raise PathFileError(file, None, "a path of non-zero length", "all points (nearly) equal")
    k = int(np.argmax(steps))
    if steps[k] > jump_factor * med:
        if k == len(P) - 1:
            raise PathFileError(
                file, int(lines[-1]), "a closed path (the last point next to the first)",
                f"an open path: the closing step to line {lines[0]} is {steps[k] / med:.1f} x "
                f"the median step (limit {jump_factor:g} x)")
        raise PathFileError(file, int(lines[k + 1]), "a continuous path",
                            f"a jump from line {lines[k]} of {steps[k] / med:.1f} x the median step "
                            f"(limit {jump_factor:g} x)")


def resample_closed(points, na: int) -> np.ndarray:
    """``na`` samples of the closed polygon through ``points``, equally spaced in arc length.

    Sample 0 is ``points[0]``; ``alpha_k = k / na``.

    Parameters
    ----------
    points : array_like, shape (P, d)
    na : int

    Returns
    -------
    ndarray, shape (na, d)
    """
    P = np.asarray(points, dtype=float)
    Q = np.vstack([P, P[:1]])
    seg = np.linalg.norm(np.diff(Q, axis=0), axis=1)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    t = np.arange(na) / na * s[-1]
    out = np.empty((na, P.shape[1]))
    for c in range(P.shape[1]):
        out[:, c] = np.interp(t, s, Q[:, c])
    return out


# =========================================================================================
# Task space helpers
# =========================================================================================
def task_space(chain: DHChain) -> str:
    """``"planar-position"`` for a planar chain, ``"position"`` otherwise."""
    from modarm.faults.robots import is_planar
    return "planar-position" if is_planar(chain) else "position"


def _rows(space: str) -> np.ndarray:
    return np.arange(2) if space == "planar-position" else np.arange(3)


_ARRAYS: list = [None, None]  # (chain, kernel arrays) of the last chain seen


def task_fk_jac(chain: DHChain, q, space: str):
    """Task point and task Jacobian: (..., dof) -> ((..., m), (..., m, dof)).

    Calls the kinematics' numba kernel directly (this runs in inner loops of small batches,
    where :func:`modarm.kinematics.fk_jacobian`'s per-call checks would dominate).
    """
    from modarm.kinematics import _kernels as K
    from modarm.kinematics.fk import chain_arrays
    if _ARRAYS[0] is not chain:
        _ARRAYS[:] = [chain, chain_arrays(chain)]
    q = np.asarray(q, dtype=float)
    T, J = K.fk_jac_flat(*_ARRAYS[1], np.ascontiguousarray(q.reshape(-1, q.shape[-1])))
    rows = _rows(space)
    p = T[:, rows, 3].reshape(q.shape[:-1] + (len(rows),))
    J = J[:, rows, :].reshape(q.shape[:-1] + (len(rows), q.shape[-1]))
    return p, J


def wrap(x):
    """Angles to [-pi, pi)."""
    return (np.asarray(x) + np.pi) % TWO_PI - np.pi


def joint_distance(q1, q2):
    """Largest wrapped joint-angle difference: (..., n), (..., n) -> (...)."""
    return np.max(np.abs(wrap(np.asarray(q1) - np.asarray(q2))), axis=-1)


# =========================================================================================
# The planar 3R in closed form
# =========================================================================================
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


def planar3r_of(chain: DHChain, tol: float = 1e-12) -> Planar3R | None:
    """The closed-form planar 3R model of a chain, or None if it is not one.

    A chain qualifies when it has 3 free joints, every ``alpha = 0`` and the base z axis is
    the world z axis (d and the tool's z offset only lift the plane).
    """
    if chain.n != 3 or chain.dof != 3:
        return None
    if np.any(np.abs(wrap(chain.alpha)) > tol):
        return None
    R = np.asarray(chain.world_T_base)[:3, :3]
    if abs(R[2, 2] - 1.0) > 1e-9:
        return None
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


@dataclass(frozen=True)
class Preimage:
    """The preimage surface ``theta = f(p(alpha), beta)`` on an (alpha, sheet, beta) grid.

    Attributes
    ----------
    q : ndarray, shape (NA, S, NB, n)
        Module joint angles (radians) of every grid node.
    valid : ndarray of bool, shape (NA, S, NB)
        Node exists (all True unless a sheet vanishes).
    beta : ndarray, shape (NB,)
        ``2 pi b / NB``.
    aligned : ndarray of bool, shape (NA,)
        Column i and column i + 1 (mod NA) are index-aligned (same parameterisation, so
        node (s, b) continues into (s, b) nearby); where not (the number of self-motion
        loops changes, or a traced loop's start after one period), moves go to the nearest
        postures instead.
    case : ndarray of int, shape (NA,) or None
        Planar 3R: the self-motion structure per sample (:func:`planar3r_cases`).
    method : str
        ``"planar-3r"`` or ``"continuation"``.
    """

    q: np.ndarray
    valid: np.ndarray
    beta: np.ndarray
    aligned: np.ndarray
    method: str
    case: np.ndarray | None = None

    @property
    def shape(self) -> tuple[int, int, int]:
        return self.q.shape[:3]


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


# =========================================================================================
# Numerical methods for any chain with n = m + 1
# =========================================================================================
def newton_project(chain, q, target, space, *, frozen=None, iters: int = 20, tol: float = 1e-11):
    """Minimum-norm Newton steps moving postures onto their targets.

    Parameters
    ----------
    q : array_like, shape (N, n)
    target : array_like, shape (N, m)
    frozen : array_like of int, shape (N,), optional
        A joint per posture that does not move (-1: none).

    Returns
    -------
    q : ndarray, shape (N, n)
    err : ndarray, shape (N,)
        Final position error.
    """
    q = np.array(q, dtype=float)
    target = np.asarray(target, dtype=float)
    mask = np.ones(q.shape)
    if frozen is not None:
        fr = np.asarray(frozen)
        rows = np.flatnonzero(fr >= 0)
        mask[rows, fr[rows]] = 0.0
    err = np.full(len(q), np.inf)
    for _ in range(iters):
        p, J = task_fk_jac(chain, q, space)
        r = target - p
        err = np.linalg.norm(r, axis=-1)
        todo = err > tol
        if not np.any(todo):
            break
        dq = min_norm_step(J[todo] * mask[todo][:, None, :], r[todo])
        # cap steps (a Newton step far from the solution can jump across the torus)
        big = np.max(np.abs(dq), axis=-1, keepdims=True)
        dq = dq * np.minimum(1.0, 0.5 / np.maximum(big, 1e-300))
        q[todo] += dq
    return q, err


def min_norm_step(J, r) -> np.ndarray:
    """Minimum-norm solutions of ``J dq = r``: ``J^T (J J^T + eps I)^-1 r``, (N, m, n), (N, m) -> (N, n).

    ``eps`` is 1e-14 times the trace of ``J J^T`` (never an exactly singular solve).
    """
    A = J @ np.swapaxes(J, -1, -2)
    m = A.shape[-1]
    eps = 1e-14 * np.trace(A, axis1=-2, axis2=-1)[..., None, None] + 1e-300
    y = np.linalg.solve(A + eps * np.eye(m), r[..., None])
    return (np.swapaxes(J, -1, -2) @ y)[..., 0]


def sigma_min(J) -> np.ndarray:
    """Smallest of the m singular values of (..., m, n) matrices (m <= n), via eig(J J^T)."""
    A = J @ np.swapaxes(J, -1, -2)
    return np.sqrt(np.maximum(np.linalg.eigvalsh(A)[..., 0], 0.0))


def null_vectors(J) -> np.ndarray:
    """Unit null vectors of m x (m+1) Jacobians by the generalised cross product: (..., n).

    ``t_k = (-1)^k det(J without column k)``: smooth and consistently oriented wherever J
    has full rank (``det([J; t]) > 0``).
    """
    J = np.asarray(J, dtype=float)
    n = J.shape[-1]
    t = np.empty(J.shape[:-2] + (n,))
    for k in range(n):
        cols = [c for c in range(n) if c != k]
        t[..., k] = (-1) ** k * np.linalg.det(J[..., cols])
    nrm = np.linalg.norm(t, axis=-1, keepdims=True)
    return t / np.maximum(nrm, 1e-300)


def trace_loops(chain, q0, targets, space, *, h: float = 0.02, max_steps: int = 20000):
    """Trace self-motion loops, one per start posture, by predictor-corrector continuation.

    Parameters
    ----------
    q0 : array_like, shape (N, n)
        Start postures on the preimages of ``targets``.
    targets : array_like, shape (N, m)

    Returns
    -------
    loops : list of ndarray, each (L_k, n)
        Unwrapped joint angles along each loop, from the start, not repeating it.
    closed : ndarray of bool, shape (N,)
    """
    q = np.array(q0, dtype=float)
    targets = np.asarray(targets, dtype=float)
    N = len(q)
    start = q.copy()
    pts = [[q[k].copy()] for k in range(N)]
    active = np.ones(N, bool)
    closed = np.zeros(N, bool)
    far = np.zeros(N, bool)
    for step in range(max_steps):
        idx = np.flatnonzero(active)
        if len(idx) == 0:
            break
        _, J = task_fk_jac(chain, q[idx], space)
        t = null_vectors(J)
        qp = q[idx] + h * t
        qc, err = newton_project(chain, qp, targets[idx], space, iters=8)
        if np.any(err > 1e-8):
            bad = idx[err > 1e-8]
            active[bad] = False  # not a regular loop (singular preimage): give up on it
        q[idx] = qc
        d = joint_distance(qc, start[idx])
        far[idx] |= d > 4 * h
        done = far[idx] & (d < 1.5 * h)
        for k, kk in enumerate(idx):
            if not active[kk]:
                continue
            if done[k]:
                closed[kk] = True
                active[kk] = False
            else:
                pts[kk].append(qc[k].copy())
    return [np.array(p) for p in pts], closed


def resample_loop(loop, nb: int) -> np.ndarray:
    """NB points of a closed loop (L, n) equally spaced in joint-space arc length, from loop[0]."""
    P = np.asarray(loop)
    Q = np.vstack([P, P[-1] + wrap(P[0] - P[-1])])  # close it (unwrapped continuation)
    seg = np.linalg.norm(np.diff(Q, axis=0), axis=1)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    t = np.arange(nb) / nb * s[-1]
    return np.stack([np.interp(t, s, Q[:, c]) for c in range(P.shape[1])], axis=-1)


def continuation_preimage(chain, path, space, nb: int, *, seeds: int = 64, h: float = 0.02,
                          rng=None) -> Preimage:
    """Numerical preimage of a closed path for a chain with n = m + 1.

    Self-motion loops through IK solutions at ``path[0]`` (one per component found from
    ``seeds`` random starts) are carried along the path by Newton steps; at every sample the
    loop through the carried point is traced and sampled at ``nb`` equal arc lengths, so
    ``beta = 0`` moves continuously with alpha.

    Raises
    ------
    PathFileError
        ``path[0]`` or a later sample is out of reach.
    RequestError
        A self-motion loop does not close (the path meets a singular value of the arm).
    """
    rng = np.random.default_rng(rng)
    path = np.asarray(path, dtype=float)
    na, n = len(path), chain.dof
    q0 = rng.uniform(-np.pi, np.pi, (seeds, n))
    qs, err = newton_project(chain, q0, np.broadcast_to(path[0], (seeds, path.shape[1])), space,
                             iters=60)
    qs = qs[err < 1e-9]
    if len(qs) == 0:
        raise PathFileError("<path>", None, "points within the arm's reach",
                            "sample 0 unreachable (no inverse kinematics solution found)")
    # distinct loops at alpha = 0
    loops0 = []
    for qk in qs:
        if any(np.min(joint_distance(L, qk)) < 4 * h for L in loops0):
            continue
        (L,), (ok,) = trace_loops(chain, qk[None], path[:1], space, h=h)
        if not ok:
            raise RequestError("a self-motion loop at the first path point does not close "
                               "(the point is a singular value of the arm)")
        loops0.append(L)
    S = len(loops0)
    starts = np.empty((na, S, n))
    starts[0] = [L[0] for L in loops0]
    for i in range(1, na):
        qi, e = newton_project(chain, starts[i - 1], np.broadcast_to(path[i], (S, path.shape[1])),
                               space)
        if np.any(e > 1e-9):
            raise PathFileError("<path>", None, "points within the arm's reach",
                                f"sample {i} unreachable from its neighbour")
        starts[i] = qi
    flat_starts = starts.reshape(-1, n)
    flat_targets = np.repeat(path, S, axis=0)
    loops, closed = trace_loops(chain, flat_starts, flat_targets, space, h=h)
    if not np.all(closed):
        k = int(np.flatnonzero(~closed)[0])
        raise RequestError(f"the self-motion loop at sample {k // S} does not close: the path "
                           f"meets a singular value of the arm")
    q = np.empty((na, S, nb, n))
    for k, L in enumerate(loops):
        q[k // S, k % S] = resample_loop(L, nb)
    q = q.reshape(-1, n)
    q, e = newton_project(chain, q, np.repeat(path, S * nb, axis=0), space)
    q = wrap(q).reshape(na, S, nb, n)
    aligned = np.ones(na, bool)
    aligned[-1] = False  # after one period a sheet's start may have moved along its loop
    return Preimage(q=q, valid=np.ones((na, S, nb), bool), beta=TWO_PI * np.arange(nb) / nb,
                    aligned=aligned, method="continuation")


def track_rods(chain, q_start, i_start, frozen, path, space, *, substeps: int = 2,
               periods: int = 3, return_path: bool = False):
    """Follow the repeating path with one joint frozen, by Newton continuation.

    Parameters
    ----------
    q_start : array_like, shape (N, n)
        Postures at ``path[i_start]``.
    i_start : array_like of int, shape (N,)
    frozen : array_like of int, shape (N,)
        The joint that freezes in each.
    path : array_like, shape (NA, m)
    substeps : int
        Newton corrections per path step (linear interpolation between samples).
    periods : int
        At most this many periods are followed until the ROD is back at its start posture.

    Returns
    -------
    min_sigma : ndarray, shape (N,)
        Smallest singular value of the ROD Jacobian met along the way, 0 where the tracking
        failed (no convergence, a jump, or no return within ``periods`` periods).
    traj : ndarray, shape (N, NA + 1, n), only with ``return_path``
        The ROD postures at samples ``i_start .. i_start + NA`` (the last back over
        ``path[i_start]``) of the first period.
    """
    path = np.asarray(path, dtype=float)
    q = np.array(q_start, dtype=float)
    N, n = q.shape
    na = len(path)
    i_start = np.asarray(i_start, int)
    frozen = np.asarray(frozen, int)
    q0 = q.copy()
    mask = np.ones((N, n))
    mask[np.arange(N), frozen] = 0.0
    min_sig = np.full(N, np.inf)
    alive = np.ones(N, bool)
    back = np.zeros(N, bool)
    traj = np.empty((N, na + 1, n)) if return_path else None
    if return_path:
        traj[:, 0] = q

    def sig(qq, rows):
        _, J = task_fk_jac(chain, qq, space)
        return sigma_min(J * mask[rows][:, None, :])

    min_sig = np.minimum(min_sig, sig(q, np.arange(N)))
    for period in range(periods):
        for t in range(1, na + 1):
            idx = np.flatnonzero(alive & ~back)
            if len(idx) == 0:
                break
            a = path[(i_start[idx] + t - 1) % na]
            b = path[(i_start[idx] + t) % na]
            qi = q[idx]
            for u in range(1, substeps + 1):
                tgt = a + (b - a) * (u / substeps)
                qn, err = newton_project(chain, qi, tgt, space, frozen=frozen[idx], iters=10)
                jump = joint_distance(qn, qi) > 0.5
                bad = (err > 1e-8) | jump
                alive[idx[bad]] = False
                qi = qn
            q[idx] = qi
            min_sig[idx] = np.minimum(min_sig[idx], sig(qi, idx))
            if return_path and period == 0:
                traj[idx, t] = qi
        # back at the start posture?
        back |= alive & (joint_distance(q, q0) < 1e-6)
        if np.all(back | ~alive):
            break
    ok = alive & back
    out = np.where(ok, min_sig, 0.0)
    return (out, traj) if return_path else out


@njit(cache=True)
def _fk_task_into(params, base, tool, q, rows, T, A, Z, O, p_out, J_out):
    """Task point p_out (m,) and task Jacobian J_out (m, n) of a D-H chain at q (n,)."""
    n = q.shape[0]
    for r in range(4):
        for c in range(4):
            T[r, c] = base[r, c]
    for i in range(n):
        for r in range(3):
            Z[i, r] = T[r, 2]
            O[i, r] = T[r, 3]
        th = q[i] + params[i, 3]
        d, a, al = params[i, 0], params[i, 1], params[i, 2]
        ct, st, ca, sa = math.cos(th), math.sin(th), math.cos(al), math.sin(al)
        # T <- T @ [[ct, -st ca, st sa, a ct], [st, ct ca, -ct sa, a st], [0, sa, ca, d]]
        for r in range(3):
            t0, t1, t2, t3 = T[r, 0], T[r, 1], T[r, 2], T[r, 3]
            A[r, 0] = t0 * ct + t1 * st
            A[r, 1] = -t0 * st * ca + t1 * ct * ca + t2 * sa
            A[r, 2] = t0 * st * sa - t1 * ct * sa + t2 * ca
            A[r, 3] = t0 * a * ct + t1 * a * st + t2 * d + t3
        for r in range(3):
            for c in range(4):
                T[r, c] = A[r, c]
    p = np.empty(3)
    for r in range(3):
        p[r] = T[r, 0] * tool[0, 3] + T[r, 1] * tool[1, 3] + T[r, 2] * tool[2, 3] + T[r, 3]
    for k in range(rows.shape[0]):
        p_out[k] = p[rows[k]]
    for j in range(n):
        dx, dy, dz = p[0] - O[j, 0], p[1] - O[j, 1], p[2] - O[j, 2]
        v0 = Z[j, 1] * dz - Z[j, 2] * dy
        v1 = Z[j, 2] * dx - Z[j, 0] * dz
        v2 = Z[j, 0] * dy - Z[j, 1] * dx
        for k in range(rows.shape[0]):
            J_out[k, j] = v0 if rows[k] == 0 else (v1 if rows[k] == 1 else v2)


@njit(cache=True)
def _solve_small(M, r, x):
    """Gaussian elimination with partial pivoting on a copy; False when (nearly) singular."""
    m = M.shape[0]
    A = M.copy()
    b = r.copy()
    scale = 0.0
    for i in range(m):
        for j in range(m):
            scale = max(scale, abs(A[i, j]))
    if scale == 0.0:
        return False
    for c in range(m):
        piv = c
        for i in range(c + 1, m):
            if abs(A[i, c]) > abs(A[piv, c]):
                piv = i
        if abs(A[piv, c]) <= 1e-14 * scale:
            return False
        if piv != c:
            for j in range(m):
                A[c, j], A[piv, j] = A[piv, j], A[c, j]
            b[c], b[piv] = b[piv], b[c]
        for i in range(c + 1, m):
            f = A[i, c] / A[c, c]
            for j in range(c, m):
                A[i, j] -= f * A[c, j]
            b[i] -= f * b[c]
    for i in range(m - 1, -1, -1):
        acc = b[i]
        for j in range(i + 1, m):
            acc -= A[i, j] * x[j]
        x[i] = acc / A[i, i]
    return True


@njit(cache=True)
def _sigma_min_small(M):
    """Smallest singular value of a square M (m x m): closed form for m = 2, 3 (eigenvalues
    of the symmetric M^T M, trigonometric method; absolute accuracy about sqrt(eps) times
    sigma_max, ample for comparing with ``sigma_tol``), SVD otherwise."""
    m = M.shape[0]
    if m > 3:
        return np.linalg.svd(M)[1][m - 1]
    G = M.T @ M
    if m == 1:
        return math.sqrt(max(G[0, 0], 0.0))
    if m == 2:
        tr = G[0, 0] + G[1, 1]
        det = G[0, 0] * G[1, 1] - G[0, 1] * G[1, 0]
        disc = math.sqrt(max(tr * tr / 4.0 - det, 0.0))
        return math.sqrt(max(tr / 2.0 - disc, 0.0))
    p1 = G[0, 1] ** 2 + G[0, 2] ** 2 + G[1, 2] ** 2
    q = (G[0, 0] + G[1, 1] + G[2, 2]) / 3.0
    p2 = (G[0, 0] - q) ** 2 + (G[1, 1] - q) ** 2 + (G[2, 2] - q) ** 2 + 2.0 * p1
    if p2 <= 1e-300:
        return math.sqrt(max(q, 0.0))
    pp = math.sqrt(p2 / 6.0)
    B = (G - q * np.eye(3)) / pp
    r = (B[0, 0] * (B[1, 1] * B[2, 2] - B[1, 2] * B[2, 1])
         - B[0, 1] * (B[1, 0] * B[2, 2] - B[1, 2] * B[2, 0])
         + B[0, 2] * (B[1, 0] * B[2, 1] - B[1, 1] * B[2, 0])) / 2.0
    r = min(1.0, max(-1.0, r))
    phi = math.acos(r) / 3.0
    lam_min = q + 2.0 * pp * math.cos(phi + 2.0 * math.pi / 3.0)
    return math.sqrt(max(lam_min, 0.0))


@njit(cache=True, parallel=True)
def _track_rods_kernel(params, base, tool, rows, q_start, i_start, frozen, path, substeps,
                       periods):
    """numba twin of :func:`track_rods` (without the trajectory output)."""
    N, n = q_start.shape
    na, m = path.shape
    out = np.zeros(N)
    for k in prange(N):
        T = np.empty((4, 4))
        A = np.empty((3, 4))
        Z = np.empty((n, 3))
        O = np.empty((n, 3))
        p = np.empty(m)
        J = np.empty((m, n))
        Jr = np.empty((m, m))
        dq = np.empty(m)
        r = np.empty(m)
        q = q_start[k].copy()
        j0 = frozen[k]
        keep = np.empty(m, np.int64)
        c = 0
        for j in range(n):
            if j != j0:
                keep[c] = j
                c += 1
        _fk_task_into(params, base, tool, q, rows, T, A, Z, O, p, J)
        for a_ in range(m):
            for b_ in range(m):
                Jr[a_, b_] = J[a_, keep[b_]]
        min_sig = _sigma_min_small(Jr)
        alive = True
        back = False
        for period in range(periods):
            for t in range(1, na + 1):
                ia = (i_start[k] + t - 1) % na
                ib = (i_start[k] + t) % na
                for u in range(1, substeps + 1):
                    f = u / substeps
                    q_prev = q.copy()
                    err = np.inf
                    for it in range(11):
                        _fk_task_into(params, base, tool, q, rows, T, A, Z, O, p, J)
                        err2 = 0.0
                        for a_ in range(m):
                            r[a_] = path[ia, a_] + (path[ib, a_] - path[ia, a_]) * f - p[a_]
                            err2 += r[a_] * r[a_]
                        err = math.sqrt(err2)
                        if err <= 1e-11 or it == 10:
                            break
                        for a_ in range(m):
                            for b_ in range(m):
                                Jr[a_, b_] = J[a_, keep[b_]]
                        if not _solve_small(Jr, r, dq):
                            err = np.inf
                            break
                        big = 0.0
                        for b_ in range(m):
                            big = max(big, abs(dq[b_]))
                        sc = min(1.0, 0.5 / big) if big > 0 else 1.0
                        for b_ in range(m):
                            q[keep[b_]] += sc * dq[b_]
                    jump = 0.0
                    for j in range(n):
                        x = (q[j] - q_prev[j] + math.pi) % (2.0 * math.pi) - math.pi
                        jump = max(jump, abs(x))
                    if err > 1e-8 or jump > 0.5:
                        alive = False
                        break
                if not alive:
                    break
                _fk_task_into(params, base, tool, q, rows, T, A, Z, O, p, J)
                for a_ in range(m):
                    for b_ in range(m):
                        Jr[a_, b_] = J[a_, keep[b_]]
                min_sig = min(min_sig, _sigma_min_small(Jr))
            if not alive:
                break
            d = 0.0
            for j in range(n):
                x = (q[j] - q_start[k, j] + math.pi) % (2.0 * math.pi) - math.pi
                d = max(d, abs(x))
            if d < 1e-6:
                back = True
                break
        out[k] = min_sig if (alive and back) else 0.0
    return out


def track_rods_fast(chain, q_start, i_start, frozen, path, space, *, substeps: int = 2,
                    periods: int = 3) -> np.ndarray:
    """As :func:`track_rods` (``min_sigma`` only), one numba kernel over all postures.

    Chains with locked joints go to :func:`track_rods`.
    """
    if np.any(chain.locked):
        return track_rods(chain, q_start, i_start, frozen, path, space, substeps=substeps,
                          periods=periods)
    return _track_rods_kernel(
        chain.params(), np.ascontiguousarray(chain.world_T_base, dtype=float),
        np.ascontiguousarray(chain.n_T_tool, dtype=float), _rows(space).astype(np.int64),
        np.ascontiguousarray(q_start, dtype=float), np.ascontiguousarray(i_start, np.int64),
        np.ascontiguousarray(frozen, np.int64), np.ascontiguousarray(path, dtype=float),
        int(substeps), int(periods))


# =========================================================================================
# Acceptability
# =========================================================================================
@dataclass(frozen=True)
class Acceptability:
    """Acceptable postures on the grid (the paper's Figs. 11-12).

    Attributes
    ----------
    rod_sigma : ndarray, shape (NA, S, NB, n)
        For each node and frozen joint j: the smallest singular value of the ROD's Jacobian
        along the whole repeating path (0 when it cannot follow it).
    accept : ndarray of bool, shape (NA, S, NB)
        Every ROD keeps ``rod_sigma > sigma_tol`` (and the node is valid).
    accept_joint : ndarray of bool, shape (n, NA, S, NB)
        The same, for joint j's failure alone.
    margin : ndarray, shape (NA, S, NB)
        ``min_j rod_sigma``.
    sigma_tol : float
    """

    rod_sigma: np.ndarray
    accept: np.ndarray
    accept_joint: np.ndarray
    margin: np.ndarray
    sigma_tol: float
    valid: np.ndarray | None = None

    @property
    def fraction(self) -> float:
        """Acceptable share of the (valid) grid postures."""
        v = np.ones(self.accept.shape, bool) if self.valid is None else self.valid
        return float(self.accept.sum() / max(int(v.sum()), 1))


def acceptability(chain, path, pre: Preimage, space, sigma_tol: float = 1e-3, *,
                  model: Planar3R | None = None, substeps: int = 2) -> Acceptability:
    """The acceptable postures of a preimage grid (global fault tolerance condition, Sec. 5)."""
    na, S, nb = pre.shape
    n = pre.q.shape[-1]
    flat = pre.q.reshape(-1, n)
    if model is not None:
        rs = planar3r_rod_sigma(model, flat, model.to_base(path))
    else:
        N = len(flat)
        i_start = np.repeat(np.arange(na), S * nb)
        # every (node, frozen joint) pair in one batch
        rs = track_rods_fast(chain, np.tile(flat, (n, 1)), np.tile(i_start, n),
                             np.repeat(np.arange(n), N), path, space, substeps=substeps)
        rs = rs.reshape(n, N).T
    rs = rs.reshape(na, S, nb, n)
    aj = np.moveaxis(rs > sigma_tol, -1, 0) & pre.valid[None]
    return Acceptability(rod_sigma=rs, accept=np.all(aj, axis=0), accept_joint=aj,
                         margin=rs.min(axis=-1), sigma_tol=float(sigma_tol), valid=pre.valid)


# =========================================================================================
# Graph search on the (alpha, beta) grid
# =========================================================================================
@dataclass(frozen=True)
class Edges:
    """Allowed moves between consecutive path samples, as a compressed edge list.

    The moves from column i to column i + 1 (mod NA) are ``src[ptr[i]:ptr[i + 1]] ->
    dst[ptr[i]:ptr[i + 1]]``, flat node indices ``sheet * NB + b``.
    """

    ptr: np.ndarray
    src: np.ndarray
    dst: np.ndarray

    @property
    def count(self) -> int:
        return int(self.ptr[-1])


@njit(cache=True)
def _wrapped_max(qa, qb):
    d = 0.0
    for k in range(qa.shape[0]):
        x = (qb[k] - qa[k] + math.pi) % (2.0 * math.pi) - math.pi
        d = max(d, abs(x))
    return d


@njit(cache=True)
def _edges_window(qa, va, qb, vb, S, nb, W, thr):
    """Index-aligned columns: u = (s, b) -> (s2, b + d), |d| <= W, joint step <= thr."""
    K = S * nb
    src = np.empty(K * S * (2 * W + 1), np.int64)
    dst = np.empty(K * S * (2 * W + 1), np.int64)
    e = 0
    for u in range(K):
        if not va[u]:
            continue
        b = u % nb
        for s2 in range(S):
            for d in range(-W, W + 1):
                t = s2 * nb + (b + d) % nb
                if vb[t] and _wrapped_max(qa[u], qb[t]) <= thr:
                    src[e] = u
                    dst[e] = t
                    e += 1
    return src[:e], dst[:e]


@njit(cache=True)
def _edges_nearest(qa, va, qb, vb, kmax, thr):
    """Columns not index-aligned (topology change, wrap-around of a traced loop): each node
    to its ``kmax`` nearest nodes of the next column within ``thr``."""
    K = qa.shape[0]
    src = np.empty(K * kmax, np.int64)
    dst = np.empty(K * kmax, np.int64)
    best_d = np.empty(kmax)
    best_t = np.empty(kmax, np.int64)
    e = 0
    for u in range(K):
        if not va[u]:
            continue
        nbest = 0
        for t in range(K):
            if not vb[t]:
                continue
            d = _wrapped_max(qa[u], qb[t])
            if d > thr:
                continue
            if nbest < kmax:
                best_d[nbest] = d
                best_t[nbest] = t
                nbest += 1
            else:
                worst = 0
                for k in range(1, kmax):
                    if best_d[k] > best_d[worst]:
                        worst = k
                if d < best_d[worst]:
                    best_d[worst] = d
                    best_t[worst] = t
        for k in range(nbest):
            src[e] = u
            dst[e] = best_t[k]
            e += 1
    return src[:e], dst[:e]


def build_edges(pre: Preimage, window: int, thr: float) -> Edges:
    """The allowed moves of a trajectory on the grid (bounded beta step, joint step <= thr)."""
    na, S, nb = pre.shape
    n = pre.q.shape[-1]
    qf = np.ascontiguousarray(pre.q.reshape(na, S * nb, n))
    vf = np.ascontiguousarray(pre.valid.reshape(na, S * nb))
    srcs, dsts, ptr = [], [], [0]
    for i in range(na):
        i2 = (i + 1) % na
        if pre.aligned[i]:
            a, b = _edges_window(qf[i], vf[i], qf[i2], vf[i2], S, nb, window, thr)
        else:
            a, b = _edges_nearest(qf[i], vf[i], qf[i2], vf[i2], 2 * window + 1, thr)
        srcs.append(a)
        dsts.append(b)
        ptr.append(ptr[-1] + len(a))
    return Edges(ptr=np.array(ptr, np.int64), src=np.concatenate(srcs), dst=np.concatenate(dsts))


@njit(cache=True)
def _cycle_starts(accf, ptr, src, dst, start_col):
    """Which acceptable nodes of column ``start_col`` lie on a cycle winding once in alpha."""
    na, K = accf.shape
    starts = np.flatnonzero(accf[start_col])
    Ks = starts.shape[0]
    R = np.zeros((K, Ks), np.bool_)  # R[node, start]: node reachable from start
    for u in range(Ks):
        R[starts[u], u] = True
    for step in range(na):
        i = (start_col + step) % na
        i2 = (i + 1) % na
        R2 = np.zeros((K, Ks), np.bool_)
        for e in range(ptr[i], ptr[i + 1]):
            u = src[e]
            t = dst[e]
            if not accf[i2, t]:
                continue
            for w in range(Ks):
                if R[u, w]:
                    R2[t, w] = True
        R = R2
    on = np.zeros(Ks, np.bool_)
    for u in range(Ks):
        on[u] = R[starts[u], u]
    return starts, on


@njit(cache=True)
def _viterbi(accf, ptr, src, dst, node_cost, qf, start_col, start, thr):
    """Cheapest cycle through ``start`` at ``start_col``: the node per column (na,), or -1s.

    Cost: sum over moves of (joint step / thr)^2 plus the node costs."""
    na, K = accf.shape
    INF = 1e300
    cost = np.full(K, INF)
    cost[start] = 0.0
    parent = np.full((na, K), -1, np.int64)
    n = qf.shape[-1]
    for step in range(na):
        i = (start_col + step) % na
        i2 = (i + 1) % na
        c2 = np.full(K, INF)
        for e in range(ptr[i], ptr[i + 1]):
            u = src[e]
            t = dst[e]
            if cost[u] >= INF or not accf[i2, t]:
                continue
            d2 = 0.0
            for j in range(n):
                x = (qf[i2, t, j] - qf[i, u, j] + math.pi) % (2.0 * math.pi) - math.pi
                d2 += x * x
            c = cost[u] + d2 / (thr * thr) + node_cost[i2, t]
            if c < c2[t]:
                c2[t] = c
                parent[step, t] = u
        cost = c2
    nodes = np.full(na, -1, np.int64)
    if cost[start] >= INF:
        return nodes
    k = start
    for step in range(na - 1, -1, -1):
        k = parent[step, k]
        nodes[(start_col + step) % na] = k
    return nodes


def step_threshold(pre: Preimage) -> float:
    """Largest joint step (rad) allowed between consecutive samples of a trajectory.

    Twice the sum of the 95th percentiles of the joint step between beta neighbours and of
    the step between alpha neighbours at the same beta (index-aligned columns): about one
    grid cell diagonally, so a trajectory moves like a continuous curve sampled on the grid
    and cannot jump between far-apart postures.
    """
    q, v = pre.q, pre.valid
    db = joint_distance(q, np.roll(q, -1, axis=2))[v & np.roll(v, -1, axis=2)]
    al = pre.aligned[:-1] if q.shape[0] > 1 else np.zeros(0, bool)
    da = joint_distance(q[:-1], q[1:])[al]
    va = (v[:-1] & v[1:])[al]
    da = da[va] if da.size else np.zeros(1)
    return float(2.0 * (np.quantile(db, 0.95) + np.quantile(da if da.size else [0.0], 0.95)))


@dataclass
class CycleSearch:
    """Result of :func:`find_cycle`: ``nodes`` (NA,) flat (sheet * NB + b) indices or None."""

    nodes: np.ndarray | None
    start_col: int
    n_start: int
    n_on_cycle: int


def find_cycle(acc, pre: Preimage, edges: Edges, thr: float, node_cost=None) -> CycleSearch:
    """Search the grid for a cycle of acceptable nodes winding once around the path.

    Exhaustive: reachability from every acceptable node of the column with the fewest
    (a cycle must pass through it) through one whole period; then the cheapest cycle
    through the best such node (:func:`_viterbi`).
    """
    na = acc.shape[0]
    accf = np.ascontiguousarray(acc.reshape(na, -1))
    counts = accf.sum(axis=1)
    start_col = int(np.argmin(counts))
    if counts[start_col] == 0:
        return CycleSearch(None, start_col, 0, 0)
    starts, on = _cycle_starts(accf, edges.ptr, edges.src, edges.dst, start_col)
    if not np.any(on):
        return CycleSearch(None, start_col, len(starts), 0)
    nc = np.zeros(accf.shape) if node_cost is None else np.ascontiguousarray(
        node_cost.reshape(na, -1))
    cand = starts[on]
    best = cand[np.argmin(nc[start_col][cand])]  # the candidate with the largest margin
    qf = np.ascontiguousarray(pre.q.reshape(na, accf.shape[1], -1))
    nodes = _viterbi(accf, edges.ptr, edges.src, edges.dst, nc, qf, start_col, best, thr)
    return CycleSearch(nodes, start_col, len(starts), int(on.sum()))


# =========================================================================================
# The whole analysis
# =========================================================================================
@dataclass
class TrajectoryResult:
    """A fault tolerant trajectory, or the proof on the grid that none exists.

    Attributes
    ----------
    fault_tolerant : bool
    reason : str or None
        Why none exists (None when found).
    blocking_joints : list of int
        0-based joints whose failure alone leaves no fault tolerant trajectory.
    empty_column : int or None
        A path sample where no posture is acceptable (the simplest proof), if any.
    path : ndarray, shape (NA, m)
    alpha : ndarray, shape (NA,)
    q : ndarray, shape (NA, n) or None
        The trajectory's module joint angles (radians).
    beta : ndarray, shape (NA,) or None; sheet : ndarray of int or None
        Grid beta and sheet of the (unsmoothed) grid trajectory.
    margin : float or None
        Smallest ROD sigma_min along the whole path over every joint and failure sample.
    max_step : float or None
        Largest joint step between consecutive samples (rad), wrap-around included.
    pre : Preimage; acc : Acceptability
    threshold : float
        Joint step bound of the search (rad).
    rod_sigma : ndarray, shape (NA, n) or None
        For the trajectory: joint j frozen at sample i, the smallest sigma_min of the ROD's
        Jacobian along the whole repeating path.
    window : int
    smoothed : bool
    """

    fault_tolerant: bool
    reason: str | None
    blocking_joints: list
    empty_column: int | None
    path: np.ndarray
    alpha: np.ndarray
    q: np.ndarray | None
    beta: np.ndarray | None
    sheet: np.ndarray | None
    margin: float | None
    max_step: float | None
    pre: Preimage
    acc: Acceptability
    threshold: float
    window: int
    space: str
    smoothed: bool = False
    rod_sigma: np.ndarray | None = None
    info: dict = field(default_factory=dict)


def _rod_sigma_along(chain, q_traj, path, space, model, substeps):
    """ROD sigma_min (NA, n) for postures of a trajectory (each joint frozen at its sample)."""
    na, n = q_traj.shape
    if model is not None:
        return planar3r_rod_sigma(model, q_traj, model.to_base(path))
    out = track_rods_fast(chain, np.tile(q_traj, (n, 1)), np.tile(np.arange(na), n),
                          np.repeat(np.arange(n), na), path, space, substeps=substeps)
    return out.reshape(n, na).T


def _smooth(chain, q_traj, path, space, passes: int = 3):
    """Circular moving average of the unwrapped joint trajectory, projected back on the path."""
    d = wrap(np.diff(np.vstack([q_traj, q_traj[:1]]), axis=0))
    qu = q_traj[0] + np.vstack([np.zeros((1, q_traj.shape[1])), np.cumsum(d[:-1], axis=0)])
    drift = np.cumsum(d, axis=0)[-1]  # whole turns after one period (multiples of 2 pi)
    na = len(qu)
    ramp = np.arange(na)[:, None] / na * drift
    x = qu - ramp
    for _ in range(passes):
        x = (np.roll(x, 1, 0) + 2 * x + np.roll(x, -1, 0)) / 4
    q, err = newton_project(chain, wrap(x + ramp), path, space)
    return wrap(q), err


def fault_tolerant_trajectory(chain: DHChain, path, *, order: int = 1, nb: int = 360,
                              sigma_tol: float = 1e-3, window: int = 3, smooth: bool = True,
                              substeps: int = 2, rng=0, closed_form: bool = True,
                              maximin: bool = True) -> TrajectoryResult:
    """Find a first order fault tolerant joint trajectory for a closed path, or prove none.

    Parameters
    ----------
    chain : DHChain
        Revolute chain with ``n = m + 1`` (one redundant DOF for the task; m = 2 for a planar
        chain's positions, 3 otherwise). Joint limits are ignored.
    path : array_like, shape (NA, m)
        Closed path samples ``p(alpha_k)``, ``alpha_k = k / NA`` (first not repeated).
    order : int
        Order of fault tolerance; only 1 (one redundant DOF) is supported.
    nb : int
        Beta samples per self-motion loop.
    sigma_tol : float
        A ROD whose Jacobian's smallest singular value drops to ``sigma_tol`` or below (or
        that cannot reach) counts as failed.
    window : int
        Largest beta index step between consecutive alpha columns.
    smooth : bool
        Smooth the grid trajectory (kept only if it stays acceptable and continuous).
    closed_form : bool
        Use the planar 3R closed forms when the chain is one.
    maximin : bool
        Choose, among the grid's fault tolerant trajectories, one whose smallest margin
        (ROD sigma_min over every joint, failure sample and path point) is largest, to the
        resolution of 64 quantile levels; else any, cheapest in joint motion.
    rng : seed for the numerical preimage's IK starts.

    Returns
    -------
    TrajectoryResult

    Raises
    ------
    RequestError
        ``order != 1`` or ``n != m + 1``.
    PathFileError
        A path sample out of reach.
    """
    if order != 1:
        raise RequestError(f"task specific fault tolerance is implemented for order 1 only, "
                           f"got --order {order}")
    chain = chain.without_limits()
    space = task_space(chain)
    m = len(_rows(space))
    path = np.asarray(path, dtype=float)
    if path.ndim != 2 or path.shape[1] != m:
        raise RequestError(f"the robot works in {space} (m = {m}); the path has "
                           f"{path.shape[-1] if path.ndim == 2 else '?'} coordinates per point")
    if chain.dof != m + order:
        raise RequestError(f"a fault tolerant trajectory needs exactly one redundant DOF "
                           f"(n = m + 1 = {m + 1} for {space}); the robot has n = {chain.dof}")
    model = planar3r_of(chain) if closed_form else None
    if model is not None:
        pre = planar3r_preimage(model, path, nb)
    else:
        pre = continuation_preimage(chain, path, space, nb, rng=rng)
    acc = acceptability(chain, path, pre, space, sigma_tol, model=model, substeps=substeps)
    na = pre.shape[0]
    thr = step_threshold(pre)
    edges = build_edges(pre, window, thr)
    mmax = float(acc.margin[acc.accept].max()) if acc.accept.any() else 1.0
    node_cost = np.where(acc.accept, 1.0 - acc.margin / max(mmax, 1e-300), 0.0)
    res = find_cycle(acc.accept, pre, edges, thr, node_cost)
    floor = float(sigma_tol)
    if res.nodes is not None and maximin:
        # the largest margin level t such that a cycle exists through nodes with margin >= t
        # (bisection over quantiles of the acceptable margins; each test is exhaustive)
        levels = np.unique(np.quantile(acc.margin[acc.accept], np.linspace(0, 1, 65)))
        lo, hi = 0, len(levels) - 1  # a cycle exists at levels[lo]
        best = res
        while lo < hi:
            mid = (lo + hi + 1) // 2
            r = find_cycle(acc.accept & (acc.margin >= levels[mid]), pre, edges, thr, node_cost)
            if r.nodes is not None:
                lo, best = mid, r
            else:
                hi = mid - 1
        res, floor = best, float(levels[lo])
    alpha = np.arange(na) / na
    base = {"path": path, "alpha": alpha, "pre": pre, "acc": acc, "threshold": thr,
            "window": window, "space": space}
    if res.nodes is None:
        reason, blocking, empty = _explain(acc, pre, edges, thr)
        return TrajectoryResult(fault_tolerant=False, reason=reason, blocking_joints=blocking,
                                empty_column=empty, q=None, beta=None, sheet=None, margin=None,
                                max_step=None, **base)
    sheet, b = np.divmod(res.nodes, pre.shape[2])
    q_grid = pre.q[np.arange(na), sheet, b]
    q_out, smoothed = q_grid, False
    sig_grid = None
    if smooth:
        qs, err = _smooth(chain, q_grid, path, space)
        step_g = joint_distance(q_grid, np.roll(q_grid, -1, 0)).max()
        step_s = joint_distance(qs, np.roll(qs, -1, 0)).max()
        moved = joint_distance(qs, q_grid).max()
        # keep it only if it is a small, smoother change (Newton stayed on the same branch)
        if np.all(err < 1e-9) and step_s <= step_g and moved <= step_g:
            sig_s = _rod_sigma_along(chain, qs, path, space, model, substeps)
            if np.all(sig_s > sigma_tol) and sig_s.min() >= 0.99 * floor:
                q_out, smoothed, sig_grid = qs, True, sig_s
    if sig_grid is None:
        sig_grid = _rod_sigma_along(chain, q_out, path, space, model, substeps)
    max_step = float(joint_distance(q_out, np.roll(q_out, -1, 0)).max())
    return TrajectoryResult(fault_tolerant=True, reason=None, blocking_joints=[],
                            empty_column=None, q=q_out, beta=pre.beta[b], sheet=sheet,
                            margin=float(sig_grid.min()), max_step=max_step, smoothed=smoothed,
                            rod_sigma=sig_grid,
                            info={"n_start": res.n_start, "n_on_cycle": res.n_on_cycle,
                                  "start_column": res.start_col}, **base)


def _explain(acc: Acceptability, pre: Preimage, edges: Edges, thr: float):
    """Why no cycle exists: (message, blocking joints, empty column)."""
    na = pre.shape[0]
    n = acc.accept_joint.shape[0]
    frac = acc.fraction
    blocking = []
    for j in range(n):
        aj = acc.accept_joint[j]
        cj = find_cycle(aj, pre, edges, thr)
        if cj.nodes is None:
            blocking.append(j)
    counts = acc.accept.reshape(na, -1).sum(axis=1)
    empty = int(np.argmin(counts)) if counts.min() == 0 else None
    parts = []
    if blocking:
        js = ", ".join(str(j + 1) for j in blocking)
        parts.append(f"a failure of joint {js} alone cuts every path" if len(blocking) == 1
                     else f"a failure of any one of joints {js} alone cuts every path")
        for j in blocking:
            cj = acc.accept_joint[j].reshape(na, -1).sum(axis=1)
            if cj.min() == 0:
                i = int(np.argmin(cj))
                parts.append(f"with joint {j + 1} frozen at any angle it has at sample {i} "
                             f"(alpha = {i / na:.4f}) the remaining arm cannot follow the path")
    elif empty is not None:
        v = pre.valid[empty]
        ruled = [int((~acc.accept_joint[j, empty] & v).sum()) for j in range(n)]
        who = ", ".join(f"joint {j + 1}'s failure rules out {ruled[j]}" for j in range(n))
        parts.append(f"the failures of different joints together leave no acceptable posture: "
                     f"of the {int(v.sum())} postures at sample {empty}, {who}")
    else:
        parts.append("acceptable postures exist at every sample but no continuous periodic "
                     "beta(alpha) connects them")
    if empty is not None:
        parts.append(f"no acceptable posture at sample {empty} (alpha = {empty / na:.4f})")
    parts.append(f"{100 * frac:.1f}% of the {int(pre.valid.sum())} grid postures are acceptable")
    return "; ".join(parts), blocking, empty


def alternate_trajectory(chain: DHChain, path, q_traj, joint: int, i_fail: int,
                         substeps: int = 4) -> tuple[np.ndarray, float]:
    """The ROD's joint trajectory after ``joint`` freezes at sample ``i_fail``.

    Parameters
    ----------
    q_traj : array_like, shape (NA, n)
        The fault tolerant trajectory.
    joint : int
        0-based joint that freezes at its angle ``q_traj[i_fail, joint]``.

    Returns
    -------
    q : ndarray, shape (NA + 1, n)
        Postures at samples ``i_fail, i_fail + 1, ..., i_fail + NA`` (mod NA): the rest of
        the path and its repetition, back over ``p(alpha_{i_fail})``; joint ``joint`` fixed.
    min_sigma : float
        Smallest sigma_min of the ROD's Jacobian along it (0: it could not follow the path).
    """
    chain = chain.without_limits()
    space = task_space(chain)
    q_traj = np.asarray(q_traj, dtype=float)
    sig, tr = track_rods(chain, q_traj[i_fail][None], [i_fail], [joint], path, space,
                         substeps=substeps, return_path=True)
    return wrap(tr[0]), float(sig[0])
