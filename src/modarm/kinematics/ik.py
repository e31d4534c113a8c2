"""Inverse kinematics: numba Levenberg-Marquardt, many targets and many starts per call.

The solver (:func:`modarm.kinematics._kernels.ik_solve_one`) minimises
``0.5 |e|^2`` over the task rows of ``e = [p_t - p; log(R_t R^T)]`` (position error and the
axis-angle vector of the orientation error, world axes) with the geometric Jacobian, Nielsen's
adaptive damping, and joint limits by projection (a revolute step that leaves the range is
shifted by multiples of 2 pi when that lands inside it, else put on the angularly nearest
bound; a prismatic one is clipped). Every start stops as soon as it meets the tolerances.
Locked joints stay at ``chain.locked_q``.

Entry points: :func:`ik` (every start of every target), :func:`ik_best` (one posture per
target), and :func:`ik_flat` for callers that prepare their arrays once and call in a loop
(no checks; the FTWS solver). Numba code calls the kernels directly::

    from modarm.kinematics import _kernels as K
    model = chain.kernel_model()
    K.ik_solve_flat(model, targets, q0, rows, max_iter, tol_pos, tol_rot, stop_first,
                    q_out, success, pos_err, rot_err, iters, status)

(or ``K.ik_solve_one(model, ...)`` for a single start; see their docstrings).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from modarm._jit import kernel_array
from modarm.errors import RequestError
from modarm.kinematics import _kernels as K
from modarm.kinematics.dh import DHChain
from modarm.kinematics.jacobian import space_rows
from modarm.kinematics.targets import as_targets

DEFAULT_MAX_ITER = 100


#: messages of the kernels' stop reasons (``IKResult.status``)
STATUS_MESSAGES = {
    K.IK_CONVERGED: "converged",
    K.IK_MAX_ITER: "iteration limit",
    K.IK_STALLED: "stalled at a minimum",
    K.IK_NO_STEP: "no step possible (against a limit)",
    K.IK_DAMPING: "damping limit",
    K.IK_NOT_RUN: "not run (an earlier start succeeded)",
}


@dataclass(frozen=True)
class IKResult:
    """Result of :func:`ik` (one entry per (target, start)) or :func:`ik_best` (one per target).

    Field names follow scipy's ``OptimizeResult``.

    Attributes
    ----------
    q : ndarray, shape (..., dof)
        Final postures (within the limits when ``limits=True``; unlimited revolute joints in
        ``[-pi, pi)``).
    success : ndarray of bool, shape (...)
        Position error <= tol_pos and rotation error <= tol_rot.
    pos_err : ndarray, shape (...)
        Norm of the position error over the task rows (length units).
    rot_err : ndarray, shape (...)
        Norm of the orientation error over the task rows (radians; the rotation angle of
        ``R_t R^T`` for "pose", ``|heading error|`` for "planar-pose", 0 for position spaces).
    iterations : ndarray of int, shape (...)
        FK + Jacobian evaluations after the start (:func:`ik`: of that start, 0 for starts
        not run; :func:`ik_best`: of every start run for the target).
    status : ndarray of int, shape (...)
        Stop reason of the (chosen) start, a key of :data:`STATUS_MESSAGES`: 0 converged,
        1 iteration limit, 2 stalled at a minimum, 3 no step possible, 4 damping limit,
        -1 not run.
    message : str
        One line for the whole call: how many succeeded and why the others stopped
        (a property).
    starts : ndarray of int, shape (...), or None
        :func:`ik_best` only: the starts run per target (the first success stops).

    ``q, success = ik_best(...)``, the two values :func:`ik_best` used to return, still
    unpacks (iterating yields ``q`` and ``success``); new code reads the attributes.
    """

    q: np.ndarray
    success: np.ndarray
    pos_err: np.ndarray
    rot_err: np.ndarray
    iterations: np.ndarray
    status: np.ndarray
    starts: np.ndarray | None = None

    @property
    def message(self) -> str:
        """One line for the whole call: how many succeeded and why the others stopped."""
        return _message(self.success, self.status,
                        "starts" if self.starts is None else "targets")

    @property
    def nit(self) -> np.ndarray:
        """``iterations`` under scipy's name."""
        return self.iterations

    def __iter__(self):
        # the former two-value return of ik_best (kept for callers written against it)
        return iter((self.q, self.success))


def _message(success, status, what: str) -> str:
    n = int(np.size(success))
    ok = int(np.count_nonzero(success))
    st = np.asarray(status).ravel()[~np.asarray(success).ravel()]
    why = [f"{STATUS_MESSAGES.get(int(c), str(int(c)))} {int(k)}"
           for c, k in zip(*np.unique(st, return_counts=True))]
    return f"{ok} of {n} {what} converged" + (f"; others: {', '.join(why)}" if why else "")


def random_q(chain: DHChain, shape=(), rng: np.random.Generator | int | None = None) -> np.ndarray:
    """Uniform random free joint values within the limits (``[-pi, pi]`` where a revolute
    joint is unlimited, a circle's width from the one finite bound where half-limited).

    Parameters
    ----------
    chain : DHChain
    shape : int or tuple of int
        Batch shape.
    rng : numpy Generator, int seed or None

    Returns
    -------
    q : ndarray, shape (*shape, dof)

    Raises
    ------
    RequestError
        A free prismatic joint without finite limits (its range cannot be sampled).
    """
    check_sampleable(chain)
    rng = np.random.default_rng(rng)
    shape = (shape,) if np.isscalar(shape) else tuple(shape)
    lo = np.array(chain.free_q_min, dtype=float)
    hi = np.array(chain.free_q_max, dtype=float)
    lo_inf, hi_inf = ~np.isfinite(lo), ~np.isfinite(hi)
    lo[lo_inf] = np.where(hi_inf[lo_inf], -np.pi, hi[lo_inf] - 2 * np.pi)
    hi[hi_inf] = lo[hi_inf] + 2 * np.pi
    hi[lo_inf & hi_inf] = np.pi
    return lo + (hi - lo) * rng.random(shape + (chain.dof,))


def check_sampleable(chain: DHChain, what: str = "random starts") -> None:
    """RequestError unless every free prismatic joint has finite limits (a revolute joint's
    range is at most a circle; a prismatic one's must be given to be sampled)."""
    pr = chain.prismatic & ~chain.locked
    bad = np.flatnonzero(pr & ~(np.isfinite(chain.q_min) & np.isfinite(chain.q_max)))
    if bad.size:
        js = ", ".join(str(int(j) + 1) for j in bad)
        raise RequestError(f"prismatic joint {js} has no finite limits: {what} need its stroke "
                           "(give q_min and q_max)")


def _prepare(chain, target, q0, space, limits, max_iter, tol_pos, tol_rot):
    rows = space_rows(space)
    Tt = as_targets(target, space)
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
    return rows, Tt, q0f, chain.kernel_model(bool(limits)), batch, S


def ik_flat(model, targets, q0, rows, *, max_iter: int = DEFAULT_MAX_ITER,
            tol_pos: float = 1e-6, tol_rot: float = 1e-5, stop_first: bool = False,
            parallel: bool = False) -> IKResult:
    """The IK on prepared arrays, without checks: the entry point of loops that call it often.

    Parameters
    ----------
    model : KernelModel
        :meth:`DHChain.kernel_model` (its ``lo``/``hi`` are the limits held).
    targets : ndarray, shape (T, 4, 4), C-contiguous float64
    q0 : ndarray, shape (T, S, dof), C-contiguous float64
    rows : ndarray of int64, shape (m,)
        :func:`~modarm.kinematics.jacobian.space_rows`.
    max_iter, tol_pos, tol_rot
        As :func:`ik`.
    stop_first : bool
        Per target, stop at the first successful start (the others: status -1).
    parallel : bool
        numba's threads (same results).

    Returns
    -------
    IKResult
        Arrays of shape (T, S[, dof]).
    """
    Tn, S, dof = q0.shape
    q_out = np.empty((Tn, S, dof))
    success = np.empty((Tn, S), dtype=np.bool_)
    pos_err = np.empty((Tn, S))
    rot_err = np.empty((Tn, S))
    iters = np.empty((Tn, S), dtype=np.int64)
    status = np.empty((Tn, S), dtype=np.int64)
    kern = K.ik_solve_flat_parallel if parallel else K.ik_solve_flat
    kern(model, kernel_array(targets, float), kernel_array(q0, float), kernel_array(rows, np.int64),
         int(max_iter), float(tol_pos), float(tol_rot),
         bool(stop_first), q_out, success, pos_err, rot_err, iters, status)
    return IKResult(q_out, success, pos_err, rot_err, iters, status)


def best_start(res: IKResult) -> IKResult:
    """Per target (first axis of a flat (T, S) result) the first successful start, else the
    one with the smallest ``pos_err^2 + rot_err^2``; arrays of shape (T[, dof])."""
    score = np.where(res.success, -1.0, res.pos_err * res.pos_err + res.rot_err * res.rot_err)
    best = np.argmin(score, axis=1)
    idx = np.arange(len(best))
    ok = res.success[idx, best]
    status = res.status[idx, best]
    return IKResult(res.q[idx, best], ok, res.pos_err[idx, best], res.rot_err[idx, best],
                    res.iterations.sum(axis=1), status, starts=np.count_nonzero(res.status != K.IK_NOT_RUN, axis=1))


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
    rows, Tt, q0f, model, batch, S = _prepare(chain, target, q0, space, limits, max_iter,
                                              tol_pos, tol_rot)
    r = ik_flat(model, Tt, q0f, rows, max_iter=max_iter, tol_pos=tol_pos, tol_rot=tol_rot,
                parallel=parallel)
    shp = batch + (S,)
    return IKResult(r.q.reshape(shp + (chain.dof,)), r.success.reshape(shp),
                    r.pos_err.reshape(shp), r.rot_err.reshape(shp), r.iterations.reshape(shp),
                    r.status.reshape(shp))


def ik_best(chain: DHChain, target, q0, *, space: str = "pose", limits: bool = True,
            max_iter: int = DEFAULT_MAX_ITER, tol_pos: float = 1e-6, tol_rot: float = 1e-5,
            rng: np.random.Generator | int | None = None, parallel: bool = False) -> IKResult:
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

    Returns
    -------
    IKResult
        Arrays of shape (...[, dof]) over the target batch: the chosen posture, its success,
        errors and stop reason; ``iterations`` and ``starts`` count every start run.
    """
    if isinstance(q0, (int, np.integer)):
        if q0 < 1:
            raise RequestError(f"need at least one start, got {q0}")
        q0 = random_q(chain, (int(q0),), rng)
    rows, Tt, q0f, model, batch, _S = _prepare(chain, target, q0, space, limits, max_iter,
                                               tol_pos, tol_rot)
    b = best_start(ik_flat(model, Tt, q0f, rows, max_iter=max_iter, tol_pos=tol_pos,
                           tol_rot=tol_rot, stop_first=True, parallel=parallel))
    return IKResult(b.q.reshape(batch + (chain.dof,)), b.success.reshape(batch),
                    b.pos_err.reshape(batch), b.rot_err.reshape(batch),
                    b.iterations.reshape(batch), b.status.reshape(batch),
                    starts=b.starts.reshape(batch))
