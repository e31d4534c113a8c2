"""numba kernel of the configuration penalty P_conf (paper Eqs. 3-5) for one assembly.

One call evaluates every task point of one assembly: for each point it runs the limit-aware
Levenberg-Marquardt IK of :mod:`modarm.kinematics._kernels` from ``S`` starts, scores every
final posture with the four requirement terms (:func:`posture_terms`), stops at the first
posture with zero penalty, and otherwise improves the best reached postures on the posture
penalty itself (:func:`refine_posture`: steps along the self-motion, i.e. the null space of
the pose Jacobian, down the gradient of the obstacle and isotropy terms, each followed by an
IK correction back onto the pose). The readable NumPy reference of the terms is
:func:`modarm.design.penalty.posture_terms_ref`; the tests compare the two.

Chain arrays follow :mod:`modarm.kinematics._kernels` (``params (n, 4)``, ``ca``/``sa``,
``locked``, ``locked_q``, ``base``, ``tool``; no joint is locked here); the skeleton is
``anchor_idx (P,)``/``anchor_local (P, 3)`` of :func:`modarm.assembly.skeleton_anchors`.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from modarm.geometry._kernels import skeleton_penetration_posture
from modarm.kinematics._kernels import (
    frames_into,
    ik_solve_one,
    isotropy_one,
    jacobian_into,
    pose_error_into,
    project_angle,
    tool_into,
)

#: indices of the four requirement terms in a breakdown row
REACH, LIMITS, OBSTACLES, ISOTROPY = 0, 1, 2, 3


@njit(cache=True)
def _measure(J, Jc, char_length, measure):
    """Isotropy measure of the 6 x n Jacobian with position rows / char_length."""
    m = 6
    n = J.shape[1]
    for j in range(n):
        for r in range(3):
            Jc[r, j] = J[r, j] / char_length
        for r in range(3, 6):
            Jc[r, j] = J[r, j]
    if measure == 0:
        return isotropy_one(Jc)
    A = Jc @ Jc.T
    ev = np.linalg.eigvalsh(A)
    if not ev[m - 1] > 0.0 or ev[0] <= 0.0:
        return 0.0
    return math.sqrt(ev[0] / ev[m - 1])


@njit(cache=True)
def posture_terms(params, ca, sa, locked, locked_q, base, tool, q_min, q_max, anchor_idx,
                  anchor_local, Tt, boxes_T, boxes_half, radius, rtol, tol_pos, tol_rot,
                  char_length, mi_min, measure, q, F, T, J, Jc, Rerr, e, pts, terms, raw):
    """The four requirement terms of one posture ``q`` (n,) for target ``Tt`` into ``terms``.

    ``terms`` (4,): reach, limits, obstacles, isotropy (see
    :mod:`modarm.design.penalty` for the formulas); ``raw`` (4,): position error, rotation
    error (rad), isotropy measure, penetration depth. Scratch: ``F (n+1, 4, 4)``, ``T (4, 4)``,
    ``J, Jc (6, n)``, ``Rerr (3, 3)``, ``e (6,)``, ``pts (P, 3)``. Returns the sum.
    """
    n = params.shape[0]
    frames_into(params, ca, sa, locked, locked_q, base, q, F)
    tool_into(F[n], tool, T)
    jacobian_into(F, locked, T, J)
    pose_error_into(Tt, T, True, Rerr, e)
    pe = math.sqrt(e[0] * e[0] + e[1] * e[1] + e[2] * e[2])
    re = math.sqrt(e[3] * e[3] + e[4] * e[4] + e[5] * e[5])
    terms[REACH] = max(0.0, pe - tol_pos) + char_length * max(0.0, re - tol_rot)
    lim = 0.0
    for j in range(n):
        if q[j] < q_min[j]:
            lim += q_min[j] - q[j]
        elif q[j] > q_max[j]:
            lim += q[j] - q_max[j]
    terms[LIMITS] = lim
    for k in range(anchor_idx.shape[0]):
        Fk = F[anchor_idx[k]]
        x = anchor_local[k, 0]
        y = anchor_local[k, 1]
        z = anchor_local[k, 2]
        for r in range(3):
            pts[k, r] = Fk[r, 0] * x + Fk[r, 1] * y + Fk[r, 2] * z + Fk[r, 3]
    pen = skeleton_penetration_posture(pts, boxes_T, boxes_half, radius, rtol)
    terms[OBSTACLES] = pen
    mi = _measure(J, Jc, char_length, measure)
    terms[ISOTROPY] = max(0.0, mi_min - mi)
    raw[0] = pe
    raw[1] = re
    raw[2] = mi
    raw[3] = pen
    return terms[0] + terms[1] + terms[2] + terms[3]


@njit(cache=True)
def _other(terms):
    return terms[LIMITS] + terms[OBSTACLES] + terms[ISOTROPY]


@njit(cache=True)
def refine_posture(params, ca, sa, locked, locked_q, base, tool, q_min, q_max, anchor_idx,
                   anchor_local, Tt, boxes_T, boxes_half, radius, rtol, tol_pos, tol_rot,
                   char_length, mi_min, measure, rows, ik_tol, q, iters, F, T, J, Jc, Rerr,
                   e, pts, terms, raw):
    """Improve a reached posture ``q`` (n,) in place on the posture penalty; returns it.

    Each iteration: the forward-difference gradient ``g`` of limits + obstacles + isotropy,
    projected on the null space of the pose Jacobian (``N g = g - J^T (J J^T + mu I)^-1 J g``),
    a step of length ``step`` along ``-N g / |N g|`` (projected on the limits), then IK back
    onto the pose from there; the step is kept when the posture penalty decreased (and grows),
    else it shrinks. Stops at zero, after ``iters`` iterations or when the step is tiny.
    """
    n = q.shape[0]
    g = np.empty(n)
    qt = np.empty(n)
    qc = np.empty(n)
    tt = np.empty(4)
    rt = np.empty(4)
    A = np.empty((6, 6))
    y = np.empty(6)
    Jg = np.empty((6, n))
    cur = posture_terms(params, ca, sa, locked, locked_q, base, tool, q_min, q_max,
                        anchor_idx, anchor_local, Tt, boxes_T, boxes_half, radius, rtol,
                        tol_pos, tol_rot, char_length, mi_min, measure, q, F, T, J, Jc,
                        Rerr, e, pts, terms, raw)
    step = 0.3
    h = 1e-6
    for it in range(iters):
        if cur <= 0.0:
            break
        base_other = _other(terms)
        for r in range(6):
            for j in range(n):
                Jg[r, j] = J[r, j]
        for j in range(n):
            for i in range(n):
                qt[i] = q[i]
            qt[j] = q[j] + h if q[j] + h <= q_max[j] else q[j] - h
            posture_terms(params, ca, sa, locked, locked_q, base, tool, q_min, q_max,
                          anchor_idx, anchor_local, Tt, boxes_T, boxes_half, radius, rtol,
                          tol_pos, tol_rot, char_length, mi_min, measure, qt, F, T, J, Jc,
                          Rerr, e, pts, tt, rt)
            g[j] = (_other(tt) - base_other) / (qt[j] - q[j])
        # null-space projection of g
        for a_ in range(6):
            for b_ in range(a_ + 1):
                s = 0.0
                for j in range(n):
                    s += Jg[a_, j] * Jg[b_, j]
                A[a_, b_] = s
                A[b_, a_] = s
            A[a_, a_] += 1e-9
            s = 0.0
            for j in range(n):
                s += Jg[a_, j] * g[j]
            y[a_] = s
        # solve A y = J g (Cholesky, small and SPD)
        ok = True
        for j in range(6):
            s = A[j, j]
            for k in range(j):
                s -= A[j, k] * A[j, k]
            if not s > 0.0:
                ok = False
                break
            ljj = math.sqrt(s)
            A[j, j] = ljj
            for i in range(j + 1, 6):
                s2 = A[i, j]
                for k in range(j):
                    s2 -= A[i, k] * A[j, k]
                A[i, j] = s2 / ljj
        if not ok:
            break
        for i in range(6):
            s = y[i]
            for k in range(i):
                s -= A[i, k] * y[k]
            y[i] = s / A[i, i]
        for i in range(5, -1, -1):
            s = y[i]
            for k in range(i + 1, 6):
                s -= A[k, i] * y[k]
            y[i] = s / A[i, i]
        gn = 0.0
        for j in range(n):
            s = g[j]
            for r in range(6):
                s -= Jg[r, j] * y[r]
            g[j] = s
            gn += s * s
        gn = math.sqrt(gn)
        if not gn > 1e-12:
            break
        for j in range(n):
            qt[j] = project_angle(q[j] - step * g[j] / gn, q_min[j], q_max[j])
        ik_solve_one(params, ca, sa, locked, locked_q, base, tool, q_min, q_max, Tt, qt, rows,
                     20, ik_tol, ik_tol, qc)
        new = posture_terms(params, ca, sa, locked, locked_q, base, tool, q_min, q_max,
                            anchor_idx, anchor_local, Tt, boxes_T, boxes_half, radius, rtol,
                            tol_pos, tol_rot, char_length, mi_min, measure, qc, F, T, J, Jc,
                            Rerr, e, pts, tt, rt)
        if new < cur:
            for j in range(n):
                q[j] = qc[j]
            cur = new
            step = min(step * 1.5, 1.0)
        else:
            step *= 0.4
            if step < 1e-4:
                break
    # leave terms/raw describing q
    cur = posture_terms(params, ca, sa, locked, locked_q, base, tool, q_min, q_max,
                        anchor_idx, anchor_local, Tt, boxes_T, boxes_half, radius, rtol,
                        tol_pos, tol_rot, char_length, mi_min, measure, q, F, T, J, Jc,
                        Rerr, e, pts, terms, raw)
    return cur


@njit(cache=True)
def conf_penalty(params, locked, locked_q, base, tool, q_min, q_max, anchor_idx, anchor_local,
                 targets, boxes_T, boxes_half, radius, rtol, tol_pos, tol_rot, char_length,
                 mi_min, measure, unit_starts, n_base, close, max_iter, ik_tol, n_refine,
                 refine_iter, bound, out_terms, out_raw, out_q):
    """P_conf of one assembly: ``sum over points of min over postures of P_post``.

    Parameters
    ----------
    targets : (K, 4, 4)
        Task point poses.
    unit_starts : (S, n)
        IK starts in the unit cube, mapped onto each joint's range (``[-pi, pi]`` when
        unlimited); the same for every assembly so that the penalty is a function of the
        assembly alone.
    n_base, close : the first ``n_base`` starts are always run; the others only at a point
        whose best posture penalty after them is still positive but below ``close`` (effort
        where a solution is near).
    max_iter, ik_tol : IK iterations per start and its (tight) tolerance.
    n_refine, refine_iter : how many of the best reached postures per point are refined and
        for how many iterations.
    bound : float
        Stop after the first point at which the partial sum reaches ``bound`` (``inf``: never).
    out_terms (K, 4), out_raw (K, 4), out_q (K, n) : per point breakdown, raw values and best
        posture (module joint angles, radians).

    Returns
    -------
    (total, complete) : (float, bool)
        ``complete`` False when stopped at ``bound`` (then ``total`` is a lower bound and the
        rows of points not evaluated are NaN).
    """
    n = params.shape[0]
    K = targets.shape[0]
    S = unit_starts.shape[0]
    P = anchor_idx.shape[0]
    ca = np.empty(n)
    sa = np.empty(n)
    for i in range(n):
        ca[i] = math.cos(params[i, 2])
        sa[i] = math.sin(params[i, 2])
    rows = np.arange(6)
    F = np.empty((n + 1, 4, 4))
    T = np.empty((4, 4))
    J = np.empty((6, n))
    Jc = np.empty((6, n))
    Rerr = np.empty((3, 3))
    e = np.empty(6)
    pts = np.empty((P, 3))
    terms = np.empty(4)
    raw = np.empty(4)
    q0 = np.empty(n)
    qs = np.empty((S, n))
    ps = np.empty(S)
    reached = np.empty(S, dtype=np.bool_)
    lo = np.empty(n)
    width = np.empty(n)
    for j in range(n):
        if math.isinf(q_min[j]) or math.isinf(q_max[j]):
            lo[j] = -math.pi
            width[j] = 2.0 * math.pi
        else:
            lo[j] = q_min[j]
            width[j] = q_max[j] - q_min[j]
    for k in range(K):
        for c in range(4):
            out_terms[k, c] = np.nan
            out_raw[k, c] = np.nan
        for j in range(n):
            out_q[k, j] = np.nan
    total = 0.0
    qbest = np.empty(n)
    for k in range(K):
        Tt = targets[k]
        best = np.inf
        nst = 0
        s0 = 0
        s1 = min(n_base, S)
        while True:
            for s in range(s0, s1):
                for j in range(n):
                    q0[j] = lo[j] + unit_starts[s, j] * width[j]
                ik_solve_one(params, ca, sa, locked, locked_q, base, tool, q_min, q_max, Tt,
                             q0, rows, max_iter, ik_tol, ik_tol, qs[s])
                p = posture_terms(params, ca, sa, locked, locked_q, base, tool, q_min, q_max,
                                  anchor_idx, anchor_local, Tt, boxes_T, boxes_half, radius,
                                  rtol, tol_pos, tol_rot, char_length, mi_min, measure, qs[s],
                                  F, T, J, Jc, Rerr, e, pts, terms, raw)
                ps[s] = p
                reached[s] = terms[REACH] == 0.0
                nst = s + 1
                if p < best:
                    best = p
                    for c in range(4):
                        out_terms[k, c] = terms[c]
                        out_raw[k, c] = raw[c]
                    for j in range(n):
                        out_q[k, j] = qs[s, j]
                if p == 0.0:
                    break
            if best > 0.0 and n_refine > 0:
                order = np.argsort(ps[s0:nst]) + s0
                done = 0
                for oi in range(nst - s0):
                    s = order[oi]
                    if not reached[s]:
                        continue
                    for j in range(n):
                        qbest[j] = qs[s, j]
                    p = refine_posture(params, ca, sa, locked, locked_q, base, tool, q_min,
                                       q_max, anchor_idx, anchor_local, Tt, boxes_T,
                                       boxes_half, radius, rtol, tol_pos, tol_rot, char_length,
                                       mi_min, measure, rows, ik_tol, qbest, refine_iter, F, T,
                                       J, Jc, Rerr, e, pts, terms, raw)
                    if p < best:
                        best = p
                        for c in range(4):
                            out_terms[k, c] = terms[c]
                            out_raw[k, c] = raw[c]
                        for j in range(n):
                            out_q[k, j] = qbest[j]
                    done += 1
                    if best == 0.0 or done >= n_refine:
                        break
            if best == 0.0 or best >= close or s1 >= S:
                break
            s0 = s1
            s1 = S
        total += best
        if total >= bound and k + 1 < K:
            return total, False
    return total, True
