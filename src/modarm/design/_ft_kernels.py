"""numba kernel of the fault tolerance term P_ft of one assembly (:mod:`modarm.design.ft_penalty`).

:func:`ft_kernel` solves every k-ROD (the chain with a joint set locked, built in numba by
:func:`modarm.kinematics._kernels.with_locks`) at every sampled frozen value of every task
point, with continuation along each joint's sweep (see the module docstring of
:mod:`modarm.design.ft_penalty` for the term and the traversal). Its inputs are the fault-free
chain's :class:`~modarm.kinematics.model.KernelModel`, the design kernel's
:class:`~modarm.design._kernels.PenaltyProblem` (skeleton, boxes, tolerances), the failures to
sample and an :class:`FTOut` of output arrays. The readable reference of one failure's score is
:func:`modarm.design.ft_penalty.rod_score_ref`.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from modarm._jit import njit
from modarm.design._body_kernels import physical_active, physical_terms, physical_work
from modarm.design._kernels import box_excess
from modarm.geometry._kernels import skeleton_penetration_posture
from modarm.kinematics._kernels import (
    frames_into,
    ik_solve_fast,
    ik_work,
    jacobian_into,
    pose_error_into,
    tool_into,
    with_locks,
)
from modarm.kinematics.manipulability import scale_into, sigma_min_one


class FTOut(NamedTuple):
    """Per task point outputs of :func:`ft_kernel` (K points, k frozen joints, n joints).

    ``point`` (K,): the term per point (NaN where not evaluated); ``worst_set`` (K,) int64:
    the worst failure's joint set (row of ``sets``; -1 none); ``worst_angles`` (K, k): its
    frozen values; ``worst_score`` (K,); ``margin`` (K,): sigma_min of the worst survived ROD
    when every failure is survived (``detail``), else minus the worst score; ``worst_q``
    (K, n - k): that ROD's posture (free joints).
    """

    point: np.ndarray
    worst_set: np.ndarray
    worst_angles: np.ndarray
    worst_score: np.ndarray
    margin: np.ndarray
    worst_q: np.ndarray


@njit(cache=True)
def _score(rod, prob, p, Tt, q, F, T, Rerr, e, pts, raw, bw):
    """Reach + obstacle score of one ROD posture q (dof,) at task point p; raw = (pos err,
    rot err, depth).

    The reach part is point p's own tolerance, as in the fault-free term
    (:func:`modarm.design._kernels.posture_terms`): its spherical form, or its tolerance box
    around the nominal pose. The obstacle and load part is :func:`_physical` (its docstring
    says what counts)."""
    n = rod.params.shape[0]
    frames_into(rod, q, F)
    tool_into(F[n], rod.tool, T)
    pose_error_into(Tt, T, True, Rerr, e)
    pe = math.sqrt(e[0] * e[0] + e[1] * e[1] + e[2] * e[2])
    re = math.sqrt(e[3] * e[3] + e[4] * e[4] + e[5] * e[5])
    if prob.tol_mode[p] == 0:
        reach = (max(0.0, pe - prob.tol_sph[p, 0])
                 + prob.char_length * max(0.0, re - prob.tol_sph[p, 1]))
    else:
        reach = box_excess(prob, p, T, Rerr)
    pen, extra = _physical(prob, F, pts, bw)
    raw[0] = pe
    raw[1] = re
    raw[2] = pen
    return reach + pen + extra


@njit(cache=True)
def _physical(prob, F, pts, bw):
    """(obstacle depth, torque term) of a posture whose frames F (n + 1, 4, 4) are computed.

    With the assembly's physical model (``prob.body``, scratch ``bw`` whose ``locked`` marks
    the failed joints) the obstacle depth is the collision model's where it replaces the
    skeleton, plus the self-collision depth, and the torque term of the joints still free is
    added: after a failure the arm must still avoid itself and hold its load. Without it,
    the skeleton's penetration of the task's boxes."""
    pen = 0.0
    extra = 0.0
    skeleton = True
    body = prob.body
    if physical_active(body):
        physical_terms(body, F, bw)
        bo = bw.out
        if body.collide != 0:
            skeleton = False
            pen = bo[0]
        pen += bo[1]
        extra = bo[2]
        if math.isnan(pen):
            pen = 1e3
    if skeleton and prob.boxes_T.shape[0] > 0:
        anchor_idx = prob.anchor_idx
        anchor_local = prob.anchor_local
        for k in range(anchor_idx.shape[0]):
            Fk = F[anchor_idx[k]]
            x = anchor_local[k, 0]
            y = anchor_local[k, 1]
            z = anchor_local[k, 2]
            for r in range(3):
                pts[k, r] = Fk[r, 0] * x + Fk[r, 1] * y + Fk[r, 2] * z + Fk[r, 3]
        pen = skeleton_penetration_posture(pts, prob.boxes_T, prob.boxes_half, prob.radius,
                                           prob.rtol)
        if math.isnan(pen):
            pen = 1e3
    return pen, extra


@njit(cache=True)
def physical_scores(model, prob, locked, qs, out):
    """The physical requirements of many postures of one assembly: ``out[r]`` = obstacle
    depth + self-collision depth + torque term (:func:`_physical`) of the full posture
    ``qs[r]`` (R, n), the joints marked in ``locked`` (n,) failed (braked: they hold any
    torque). 0 where a posture meets them all. ``model`` is the fault-free chain's
    KernelModel (nothing locked)."""
    n = model.params.shape[0]
    F = np.empty((n + 1, 4, 4))
    pts = np.empty((max(prob.anchor_idx.shape[0], 1), 3))
    bw = physical_work(prob.body, n, prob.body.tau_limit.shape[0])
    for i in range(n):
        bw.locked[i] = locked[i]
    for r in range(qs.shape[0]):
        frames_into(model, qs[r], F)
        pen, extra = _physical(prob, F, pts, bw)
        out[r] = pen + extra


@njit(cache=True)
def _rod_sigma_min(F, rod, T, J, Jc, char_length):
    """Smallest singular value of the ROD's 6 x dof Jacobian scaled by the characteristic
    length (:mod:`modarm.kinematics.manipulability`)."""
    jacobian_into(F, rod, T, J)
    scale_into(rod, J, Jc, char_length)
    return sigma_min_one(Jc)


@njit(cache=True)
def _margin_score(rod, prob, p, Tt, q, F, T, Rerr, e, pts, raw, bw, sigma_req, J, Jc):
    """:func:`_score` plus the margin shortfall ``max(0, sigma_req - sigma_min(J_c(q)))``
    (the ROD Jacobian, position rows / L_c, of the posture just scored). With
    ``sigma_req <= 0`` exactly :func:`_score` (no Jacobian is computed)."""
    v = _score(rod, prob, p, Tt, q, F, T, Rerr, e, pts, raw, bw)
    if sigma_req > 0.0:
        sg = _rod_sigma_min(F, rod, T, J, Jc, prob.char_length)
        if sg < sigma_req:
            v += sigma_req - sg
    return v


@njit(cache=True)
def ft_kernel(model, prob, targets, postures, reached, sets, angles, unit_starts, max_iter,
              cap, bound, detail, out, sigma_req=0.0):
    """The fifth term of one assembly (see :mod:`modarm.design.ft_penalty`).

    Parameters
    ----------
    model : KernelModel
        The fault-free chain (no joint locked; ``lo``/``hi`` its limits).
    prob : PenaltyProblem
        Skeleton, boxes and tolerances (``mi_min``/``measure`` unused).
    targets : (K, 4, 4)
    postures : (K, n) fault-free postures; reached (K,) bool: they reach their pose.
    sets : (F, k) int64 joint sets; angles : (F, A, k) frozen values per set.
    unit_starts : (S, n) fallback starts in the unit cube (first n - k columns used).
    max_iter : LM iterations per start; cap : score of one failure at most.
    bound : stop once the partial sum reaches it (inf: never).
    detail : also compute the margin (smallest ROD sigma_min over survived failures).
    sigma_req : the margin required (0: none). A ROD posture then survives only when its
        sigma_min is at least ``sigma_req``; the shortfall ``sigma_req - sigma_min`` adds to
        its score (:func:`_margin_score`), so the fallback starts also run for a posture
        that reaches with too small a margin.
    out : FTOut
        Overwritten (see :class:`FTOut`): per point the worst failure (largest score; when
        all survived, the one with the smallest sigma_min if ``detail``), its score, the
        margin and the ROD posture of the worst failure.

    Returns
    -------
    (total, complete)
    """
    out_point = out.point
    out_worst_set = out.worst_set
    out_worst_angles = out.worst_angles
    out_worst_score = out.worst_score
    out_margin = out.margin
    out_q = out.worst_q
    n = model.params.shape[0]
    K = targets.shape[0]
    Fn = sets.shape[0]
    A = angles.shape[1]
    k = sets.shape[1]
    dof = n - k
    S = unit_starts.shape[0]
    P = prob.anchor_idx.shape[0]
    F = np.empty((n + 1, 4, 4))
    T = np.empty((4, 4))
    J = np.empty((6, dof))
    Jc = np.empty((6, dof))
    Rerr = np.empty((3, 3))
    e = np.empty(6)
    pts = np.empty((max(P, 1), 3))
    raw = np.empty(3)
    iw = ik_work(n, dof)
    locked = np.zeros(n, dtype=np.bool_)
    locked_q = np.zeros(n)
    q0 = np.empty(dof)
    qt = np.empty(dof)
    qb = np.empty(dof)
    sols = np.empty((A, dof))
    okA = np.empty(A, dtype=np.bool_)
    order = np.empty(A, dtype=np.int64)
    warm = np.empty(A, dtype=np.int64)
    nfail = Fn * A
    bw = physical_work(prob.body, n, prob.body.tau_limit.shape[0])
    for p in range(K):
        out_point[p] = np.nan
        out_worst_set[p] = -1
        out_worst_score[p] = np.nan
        out_margin[p] = np.nan
        for c in range(k):
            out_worst_angles[p, c] = np.nan
        for c in range(dof):
            out_q[p, c] = np.nan
    total = 0.0
    for p in range(K):
        Tt = targets[p]
        # point p's IK rows and tolerances, as the fault-free term's (a position-only box
        # solves the position rows only)
        rows = prob.ik_rows[p, :prob.ik_nrows[p]].copy()
        ik_tp = 0.1 * prob.tol_sph[p, 0]
        ik_tr = 0.1 * prob.tol_sph[p, 1]
        if not reached[p]:
            out_point[p] = cap
            out_worst_score[p] = cap
            out_margin[p] = -cap
            total += cap
            if total >= bound and p + 1 < K:
                return total, False
            continue
        acc = 0.0
        worst = -1.0
        wsig = np.inf
        stopped = False
        for f in range(Fn):
            for i in range(n):
                locked[i] = False
            for c in range(k):
                locked[sets[f, c]] = True
            for i in range(n):
                bw.locked[i] = locked[i]
            rod = with_locks(model, locked, locked_q)  # locked_q is set per angle below
            lo = rod.lo
            hi = rod.hi
            # traversal: k = 1 outwards from the fault-free angle, else in order
            if k == 1:
                j0 = sets[f, 0]
                i0 = 0
                dmin = np.inf
                for a in range(A):
                    dd = abs(angles[f, a, 0] - postures[p, j0])
                    if dd < dmin:
                        dmin = dd
                        i0 = a
                c = 0
                for a in range(i0, A):
                    order[c] = a
                    warm[c] = -1 if a == i0 else a - 1
                    c += 1
                for a in range(i0 - 1, -1, -1):
                    order[c] = a
                    warm[c] = a + 1
                    c += 1
            else:
                for a in range(A):
                    order[a] = a
                    warm[a] = a - 1
            for c in range(A):
                a = order[c]
                for cc in range(k):
                    locked_q[sets[f, cc]] = angles[f, a, cc]
                w = warm[c]
                if w >= 0 and okA[w]:
                    for i in range(dof):
                        q0[i] = sols[w, i]
                else:
                    m = 0
                    for i in range(n):
                        if not locked[i]:
                            q0[m] = postures[p, i]
                            m += 1
                ik_solve_fast(rod, Tt, q0, rows, max_iter, ik_tp, ik_tr, qb, iw)
                best = _margin_score(rod, prob, p, Tt, qb, F, T, Rerr, e, pts, raw, bw, sigma_req,
                                     J, Jc)
                s = -1 if (w >= 0 and okA[w]) else 0
                while best > 0.0 and s < S:
                    m = 0
                    for i in range(n):
                        if not locked[i]:
                            if s < 0:  # the continuation failed: the fault-free posture
                                q0[m] = postures[p, i]
                            elif math.isinf(lo[m]) or math.isinf(hi[m]):
                                q0[m] = -math.pi + 2.0 * math.pi * unit_starts[s, i]
                            else:
                                q0[m] = lo[m] + (hi[m] - lo[m]) * unit_starts[s, i]
                            m += 1
                    ik_solve_fast(rod, Tt, q0, rows, max_iter, ik_tp, ik_tr, qt, iw)
                    v = _margin_score(rod, prob, p, Tt, qt, F, T, Rerr, e, pts, raw, bw,
                                      sigma_req, J, Jc)
                    if v < best:
                        best = v
                        for i in range(dof):
                            qb[i] = qt[i]
                    s += 1
                for i in range(dof):
                    sols[a, i] = qb[i]
                okA[a] = best == 0.0
                sc = min(best, cap)
                acc += sc
                record = False
                if sc > 0.0:
                    record = sc > worst
                elif worst <= 0.0:
                    if detail:
                        _score(rod, prob, p, Tt, qb, F, T, Rerr, e, pts, raw, bw)
                        sg = _rod_sigma_min(F, rod, T, J, Jc, prob.char_length)
                        if sg < wsig:
                            wsig = sg
                            record = True
                    elif worst < 0.0:
                        record = True
                if record:
                    worst = sc
                    out_worst_set[p] = f
                    out_worst_score[p] = sc
                    for cc in range(k):
                        out_worst_angles[p, cc] = angles[f, a, cc]
                    for i in range(dof):
                        out_q[p, i] = qb[i]
                if total + acc / nfail >= bound:
                    stopped = True
                    break
            if stopped:
                break
        out_point[p] = acc / nfail
        out_margin[p] = -worst if worst > 0.0 else (wsig if detail else np.nan)
        total += acc / nfail
        if stopped or (total >= bound and p + 1 < K):
            return total, False
    return total, True
