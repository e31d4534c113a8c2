"""Inverse kinematics: numba Levenberg-Marquardt, many targets and many starts per call.

The solver (:func:`modarm.kinematics._kernels.ik_solve_one`) minimises
``0.5 |e|^2`` over the task rows of ``e = [p_t - p; log(R_t R^T)]`` (position error and the
axis-angle vector of the orientation error, world axes) with the geometric Jacobian, Nielsen's
adaptive damping, and joint limits by projection (a step that leaves the range is shifted by
multiples of 2 pi when that lands inside it, else put on the angularly nearest bound). Every
start stops as soon as it meets the tolerances. Locked joints stay at ``chain.locked_q``.

Hot loops that cannot afford Python overhead per call use the kernels directly with
preallocated outputs::

    from modarm.kinematics import _kernels as K
    from modarm.kinematics.fk import chain_arrays
    params, locked, locked_q, base, tool = chain_arrays(chain)
    K.ik_solve_flat(params, locked, locked_q, base, tool, chain.free_q_min, chain.free_q_max,
                    targets, q0, rows, max_iter, tol_pos, tol_rot, stop_first,
                    q_out, success, pos_err, rot_err, iters)

(or ``K.ik_solve_one(...)`` for a single start from numba code; see their docstrings).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from modarm.errors import RequestError
from modarm.kinematics import _kernels as K
from modarm.kinematics.dh import DHChain
from modarm.kinematics.fk import chain_arrays
from modarm.kinematics.jacobian import space_rows

DEFAULT_MAX_ITER = 100


@dataclass(frozen=True)
class IKResult:
    """Result of :func:`ik`, one entry per (target, start).

    Attributes
    ----------
    q : ndarray, shape (..., S, dof)
        Final postures (within the limits when ``limits=True``; unlimited joints in
        ``[-pi, pi)``).
    success : ndarray of bool, shape (..., S)
        Position error <= tol_pos and rotation error <= tol_rot.
    pos_err : ndarray, shape (..., S)
        Norm of the position error over the task rows (length units).
    rot_err : ndarray, shape (..., S)
        Norm of the orientation error over the task rows (radians; the rotation angle of
        ``R_t R^T`` for "pose", ``|heading error|`` for "planar-pose", 0 for position spaces).
    iterations : ndarray of int, shape (..., S)
        FK + Jacobian evaluations spent after the start (0 for starts not run).
    """

    q: np.ndarray
    success: np.ndarray
    pos_err: np.ndarray
    rot_err: np.ndarray
    iterations: np.ndarray


def random_q(chain: DHChain, shape=(), rng: np.random.Generator | int | None = None) -> np.ndarray:
    """Uniform random free joint angles within the limits (``[-pi, pi]`` where unlimited).

    Parameters
    ----------
    chain : DHChain
    shape : int or tuple of int
        Batch shape.
    rng : numpy Generator, int seed or None

    Returns
    -------
    q : ndarray, shape (*shape, dof)
    """
    rng = np.random.default_rng(rng)
    shape = (shape,) if np.isscalar(shape) else tuple(shape)
    lo = np.array(chain.free_q_min, dtype=float)
    hi = np.array(chain.free_q_max, dtype=float)
    lo_inf, hi_inf = ~np.isfinite(lo), ~np.isfinite(hi)
    lo[lo_inf] = np.where(hi_inf[lo_inf], -np.pi, hi[lo_inf] - 2 * np.pi)
    hi[hi_inf] = lo[hi_inf] + 2 * np.pi
    hi[lo_inf & hi_inf] = np.pi
    return lo + (hi - lo) * rng.random(shape + (chain.dof,))


def _targets_4x4(target, space: str) -> np.ndarray:
    t = np.asarray(target, dtype=float)
    if space in ("pose", "planar-pose"):
        if t.ndim < 2 or t.shape[-2:] != (4, 4):
            raise RequestError(f"target for space {space!r} must have shape (..., 4, 4), "
                               f"got shape {t.shape}")
        return t
    want = (2, 3) if space == "planar-position" else (3,)
    if t.ndim < 1 or t.shape[-1] not in want:
        raise RequestError(f"target for space {space!r} must have shape (..., 3), "
                           f"got shape {t.shape}")
    T = np.zeros(t.shape[:-1] + (4, 4))
    T[..., :, :] = np.eye(4)
    T[..., : t.shape[-1], 3] = t
    return T


def _prepare(chain, target, q0, space, limits, max_iter, tol_pos, tol_rot):
    rows = space_rows(space)
    Tt = _targets_4x4(target, space)
    q0 = np.asarray(q0, dtype=float)
    if q0.ndim < 2 or q0.shape[-1] != chain.dof:
        raise RequestError(f"q0 must have shape (..., S, {chain.dof}) (S starts per target), "
                           f"got shape {q0.shape}")
    if not (int(max_iter) >= 0 and tol_pos > 0 and tol_rot > 0):
        raise RequestError(f"need max_iter >= 0 and positive tolerances, got max_iter="
                           f"{max_iter}, tol_pos={tol_pos}, tol_rot={tol_rot}")
    if not (np.all(np.isfinite(Tt)) and np.all(np.isfinite(q0))):
        raise RequestError("IK targets and start postures must be finite numbers")
    batch = np.broadcast_shapes(Tt.shape[:-2], q0.shape[:-2])
    S = q0.shape[-2]
    Tt = np.ascontiguousarray(np.broadcast_to(Tt, batch + (4, 4)).reshape(-1, 4, 4))
    q0f = np.ascontiguousarray(np.broadcast_to(q0, batch + (S, chain.dof)).reshape(-1, S, chain.dof))
    if limits:
        q_min = np.ascontiguousarray(chain.free_q_min, dtype=float)
        q_max = np.ascontiguousarray(chain.free_q_max, dtype=float)
    else:
        q_min = np.full(chain.dof, -np.inf)
        q_max = np.full(chain.dof, np.inf)
    return rows, Tt, q0f, q_min, q_max, batch, S


def _run(chain, Tt, q0f, rows, q_min, q_max, max_iter, tol_pos, tol_rot, stop_first, parallel):
    Tn, S, dof = q0f.shape
    q_out = np.empty((Tn, S, dof))
    success = np.empty((Tn, S), dtype=np.bool_)
    pos_err = np.empty((Tn, S))
    rot_err = np.empty((Tn, S))
    iters = np.empty((Tn, S), dtype=np.int64)
    params, locked, locked_q, base, tool = chain_arrays(chain)
    kern = K.ik_solve_flat_parallel if parallel else K.ik_solve_flat
    kern(params, locked, locked_q, base, tool, q_min, q_max, Tt, q0f, rows, int(max_iter),
         float(tol_pos), float(tol_rot), bool(stop_first), q_out, success, pos_err, rot_err,
         iters)
    return q_out, success, pos_err, rot_err, iters


def ik(chain: DHChain, target, q0, *, space: str = "pose", limits: bool = True,
       max_iter: int = DEFAULT_MAX_ITER, tol_pos: float = 1e-6, tol_rot: float = 1e-5,
       parallel: bool = False) -> IKResult:
    """Solve the inverse kinematics from every start for every target.

    Parameters
    ----------
    chain : DHChain
        May have locked joints; ``q`` covers the free ones.
    target : array_like, shape (..., 4, 4) or (..., 3)
        World poses of the tool for "pose"/"planar-pose", positions for
        "position"/"planar-position".
    q0 : array_like, shape (..., S, dof)
        S start postures per target (broadcast against the target batch).
    space : {"pose", "position", "planar-position", "planar-pose"}
        Which error rows to drive to zero (see :data:`SPACE_ROWS`).
    limits : bool
        Enforce the chain's joint limits (by projection) if True.
    max_iter : int
        FK + Jacobian evaluations per start.
    tol_pos, tol_rot : float
        Success tolerances, length units and radians.
    parallel : bool
        Run (target, start) pairs on numba's threads (same results).

    Returns
    -------
    IKResult
        Arrays of shape (..., S[, dof]).
    """
    rows, Tt, q0f, q_min, q_max, batch, S = _prepare(chain, target, q0, space, limits,
                                                     max_iter, tol_pos, tol_rot)
    q, ok, pe, re, it = _run(chain, Tt, q0f, rows, q_min, q_max, max_iter, tol_pos, tol_rot,
                             False, parallel)
    shp = batch + (S,)
    return IKResult(q.reshape(shp + (chain.dof,)), ok.reshape(shp), pe.reshape(shp),
                    re.reshape(shp), it.reshape(shp))


def ik_best(chain: DHChain, target, q0, *, space: str = "pose", limits: bool = True,
            max_iter: int = DEFAULT_MAX_ITER, tol_pos: float = 1e-6, tol_rot: float = 1e-5,
            rng: np.random.Generator | int | None = None, parallel: bool = False,
            return_errors: bool = False):
    """The best posture per target: starts are tried in order and the first success wins;
    if none succeeds, the start with the smallest ``pos_err^2 + rot_err^2``.

    Parameters
    ----------
    chain, target, space, limits, max_iter, tol_pos, tol_rot, parallel
        As :func:`ik`.
    q0 : array_like, shape (..., S, dof), or int
        Start postures, or a number S of random starts (:func:`random_q` with ``rng``, the
        same S starts for every target).
    rng : numpy Generator, int seed or None
        Only used when ``q0`` is an int.
    return_errors : bool
        Also return ``pos_err`` and ``rot_err`` of the chosen postures.

    Returns
    -------
    q : ndarray, shape (..., dof)
    success : ndarray of bool, shape (...)
    pos_err, rot_err : ndarray, shape (...)
        Only if ``return_errors``.
    """
    if isinstance(q0, (int, np.integer)):
        if q0 < 1:
            raise RequestError(f"need at least one start, got {q0}")
        q0 = random_q(chain, (int(q0),), rng)
    rows, Tt, q0f, q_min, q_max, batch, _S = _prepare(chain, target, q0, space, limits,
                                                     max_iter, tol_pos, tol_rot)
    q, ok, pe, re, _ = _run(chain, Tt, q0f, rows, q_min, q_max, max_iter, tol_pos, tol_rot,
                            True, parallel)
    score = np.where(ok, -1.0, pe * pe + re * re)
    best = np.argmin(score, axis=1)
    idx = np.arange(len(best))
    qb = q[idx, best].reshape(batch + (chain.dof,))
    okb = ok[idx, best].reshape(batch)
    if return_errors:
        return qb, okb, pe[idx, best].reshape(batch), re[idx, best].reshape(batch)
    return qb, okb
