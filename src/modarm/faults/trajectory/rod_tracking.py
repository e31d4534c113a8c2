"""Following the repeating path with one joint frozen, and the acceptable postures (Fig. 11).

A posture at ``alpha_1`` is **acceptable** when, for every joint ``j`` frozen at its value
there, the reduced order derivative (ROD, now non-redundant) can follow the whole repeating
path from that posture without reaching an internal singularity (its smallest singular value
stays above ``sigma_tol``) and without leaving its reach. :func:`track_rods` is the readable
NumPy version, :func:`track_rods_fast` one numba kernel over all (posture, frozen joint)
pairs on the kinematics kernels (:mod:`modarm.kinematics._kernels`, one chain model) and the
one sigma_min (:mod:`modarm.kinematics.manipulability`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import prange

from modarm._jit import njit
from modarm.faults.trajectory.common import joint_distance, periodic_joints, task_fk_jac, task_rows
from modarm.faults.trajectory.planar3r import Planar3R, planar3r_rod_sigma
from modarm.faults.trajectory.preimage import Preimage, newton_project
from modarm.kinematics._kernels import posture_into
from modarm.kinematics.manipulability import sigma_min, sigma_min_one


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
    periodic = periodic_joints(chain)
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
                jump = joint_distance(qn, qi, periodic) > 0.5
                bad = (err > 1e-8) | jump
                alive[idx[bad]] = False
                qi = qn
            q[idx] = qi
            min_sig[idx] = np.minimum(min_sig[idx], sig(qi, idx))
            if return_path and period == 0:
                traj[idx, t] = qi
        # back at the start posture?
        back |= alive & (joint_distance(q, q0, periodic) < 1e-6)
        if np.all(back | ~alive):
            break
    ok = alive & back
    out = np.where(ok, min_sig, 0.0)
    return (out, traj) if return_path else out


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
def _task_point_into(model, q, rows, F, T, J6, p, J):
    """Task point ``p`` (m,) and task Jacobian ``J`` (m, dof) at ``q`` (dof,): the rows
    ``rows`` of the tool position and geometric Jacobian (the kinematics kernels)."""
    posture_into(model, q, F, T, J6)
    for a in range(rows.shape[0]):
        p[a] = T[rows[a], 3]
        for j in range(J.shape[1]):
            J[a, j] = J6[rows[a], j]


@njit(cache=True)
def _joint_step(x, periodic):
    """A joint difference, wrapped to [-pi, pi) for a revolute joint."""
    if periodic:
        return (x + math.pi) % (2.0 * math.pi) - math.pi
    return x


@njit(cache=True, parallel=True)
def _track_rods_kernel(model, rows, q_start, i_start, frozen, path, substeps, periods, periodic):
    """numba twin of :func:`track_rods` (without the trajectory output).

    ``model`` the chain's :class:`~modarm.kinematics.model.KernelModel`; ``q_start`` (N, dof)
    over its free joints, ``frozen`` (N,) a free joint index each; ``periodic`` (dof,) bool.
    """
    N, n = q_start.shape
    na, m = path.shape
    nj = model.params.shape[0]
    out = np.zeros(N)
    for k in prange(N):
        F = np.empty((nj + 1, 4, 4))
        T = np.empty((4, 4))
        J6 = np.empty((6, n))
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
        _task_point_into(model, q, rows, F, T, J6, p, J)
        for a_ in range(m):
            for b_ in range(m):
                Jr[a_, b_] = J[a_, keep[b_]]
        min_sig = sigma_min_one(Jr)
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
                        _task_point_into(model, q, rows, F, T, J6, p, J)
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
                        jump = max(jump, abs(_joint_step(q[j] - q_prev[j], periodic[j])))
                    if err > 1e-8 or jump > 0.5:
                        alive = False
                        break
                if not alive:
                    break
                _task_point_into(model, q, rows, F, T, J6, p, J)
                for a_ in range(m):
                    for b_ in range(m):
                        Jr[a_, b_] = J[a_, keep[b_]]
                min_sig = min(min_sig, sigma_min_one(Jr))
            if not alive:
                break
            d = 0.0
            for j in range(n):
                d = max(d, abs(_joint_step(q[j] - q_start[k, j], periodic[j])))
            if d < 1e-6:
                back = True
                break
        out[k] = min_sig if (alive and back) else 0.0
    return out


def track_rods_fast(chain, q_start, i_start, frozen, path, space, *, substeps: int = 2,
                    periods: int = 3) -> np.ndarray:
    """As :func:`track_rods` (``min_sigma`` only), one numba kernel over all postures
    (any chain: locked joints stay at their values, ``q`` and ``frozen`` refer to the free
    joints)."""
    return _track_rods_kernel(
        chain.kernel_model(), task_rows(space).astype(np.int64),
        np.ascontiguousarray(q_start, dtype=float), np.ascontiguousarray(i_start, np.int64),
        np.ascontiguousarray(frozen, np.int64), np.ascontiguousarray(path, dtype=float),
        int(substeps), int(periods), np.ascontiguousarray(periodic_joints(chain)))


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


def _rod_sigma_along(chain, q_traj, path, space, model, substeps):
    """ROD sigma_min (NA, n) for postures of a trajectory (each joint frozen at its sample)."""
    na, n = q_traj.shape
    if model is not None:
        return planar3r_rod_sigma(model, q_traj, model.to_base(path))
    out = track_rods_fast(chain, np.tile(q_traj, (n, 1)), np.tile(np.arange(na), n),
                          np.repeat(np.arange(n), na), path, space, substeps=substeps)
    return out.reshape(n, na).T
