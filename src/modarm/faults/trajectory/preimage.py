"""The preimage of a closed path: the self-motion surface ``theta = f(p(alpha), beta)``.

For a chain with one redundant DOF relative to the task (``n = m + 1``) every path point has
a one-dimensional preimage (self-motion), parameterised by ``beta in T^1``; it may have several
components ("sheets"), each a closed loop. :class:`Preimage` holds it on an (alpha, sheet,
beta) grid; :func:`continuation_preimage` computes it numerically for any such chain
(self-motion loops traced by continuation along the Jacobian null space, predictor along the
null vector, Newton corrector, sampled at equal arc length); the planar 3R has a closed form
(:mod:`modarm.faults.trajectory.planar3r`).

Prismatic joints: their values are lengths (never wrapped); the random seeds of the first
path point are drawn within their strokes, which must be finite. Joint limits are otherwise
not considered (the paper's theory).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from modarm.errors import RequestError
from modarm.faults.trajectory.common import (
    TWO_PI,
    joint_distance,
    periodic_joints,
    task_fk_jac,
    wrap,
)
from modarm.faults.trajectory.paths import PathFileError
from modarm.kinematics.ik import check_sampleable
from modarm.kinematics.manipulability import sigma_min  # noqa: F401 (re-export)


@dataclass(frozen=True)
class Preimage:
    """The preimage surface ``theta = f(p(alpha), beta)`` on an (alpha, sheet, beta) grid.

    Attributes
    ----------
    q : ndarray, shape (NA, S, NB, n)
        Module joint values (radians; lengths for prismatic joints) of every grid node.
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
    periodic : ndarray of bool, shape (n,), or None
        Which joints are revolute (compared modulo 2 pi); None: all.
    """

    q: np.ndarray
    valid: np.ndarray
    beta: np.ndarray
    aligned: np.ndarray
    method: str
    case: np.ndarray | None = None
    periodic: np.ndarray | None = None

    @property
    def shape(self) -> tuple[int, int, int]:
        return self.q.shape[:3]

    @property
    def periodic_mask(self) -> np.ndarray:
        """``periodic`` as an array (all True when None), shape (n,) bool."""
        n = self.q.shape[-1]
        return np.ones(n, bool) if self.periodic is None else np.asarray(self.periodic, bool)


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
    periodic = periodic_joints(chain)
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
        d = joint_distance(qc, start[idx], periodic)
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


def resample_loop(loop, nb: int, periodic=None) -> np.ndarray:
    """NB points of a closed loop (L, n) equally spaced in joint-space arc length, from loop[0]
    (``periodic`` (n,) bool: the joints whose values wrap; default all)."""
    P = np.asarray(loop)
    Q = np.vstack([P, P[-1] + wrap(P[0] - P[-1], periodic)])  # close it (unwrapped continuation)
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
    periodic = periodic_joints(chain)
    check_sampleable(chain, "the preimage's random seeds")
    # revolute joints on the circle, prismatic ones along their strokes
    lo = np.where(periodic, -np.pi, chain.free_q_min)
    hi = np.where(periodic, np.pi, chain.free_q_max)
    q0 = rng.uniform(lo, hi, (seeds, n))
    qs, err = newton_project(chain, q0, np.broadcast_to(path[0], (seeds, path.shape[1])), space,
                             iters=60)
    qs = qs[err < 1e-9]
    if len(qs) == 0:
        raise PathFileError("<path>", None, "points within the arm's reach",
                            "sample 0 unreachable (no inverse kinematics solution found)")
    # distinct loops at alpha = 0
    loops0 = []
    for qk in qs:
        if any(np.min(joint_distance(L, qk, periodic)) < 4 * h for L in loops0):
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
        q[k // S, k % S] = resample_loop(L, nb, periodic)
    q = q.reshape(-1, n)
    q, e = newton_project(chain, q, np.repeat(path, S * nb, axis=0), space)
    q = wrap(q, periodic).reshape(na, S, nb, n)
    aligned = np.ones(na, bool)
    aligned[-1] = False  # after one period a sheet's start may have moved along its loop
    return Preimage(q=q, valid=np.ones((na, S, nb), bool), beta=TWO_PI * np.arange(nb) / nb,
                    aligned=aligned, method="continuation", periodic=periodic)
