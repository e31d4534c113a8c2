"""numba kernel of ft-check's sweep: every frozen value of one joint set, for a block of targets.

:func:`sweep_rod` is :func:`modarm.faults.ftcheck._sweep_block`'s inner loop (and its
refinement's) in one call: per target, the frozen values in order, each ROD solved by the
Levenberg-Marquardt IK of :mod:`modarm.kinematics._kernels` (:func:`ik_solve_one`) in the
stages of :func:`modarm.faults.ftcheck._reach`:

0. (``predict``) from the secant predictor ``q_g = q_{g-1} + r (q_{g-1} - q_{g-2})`` of the
   last two solutions of the continuation (``r`` the ratio of the frozen value steps; only
   when both came from the continuation and the steps are parallel);
1. from the previous frozen value's solution (continuation, ``cont``), when stage 0 failed or
   did not run;
2. from every start of ``starts_a`` (``max_iter`` iterations), stopping at the first success;
3. from every start of ``starts_b`` (``3 max_iter``).

A target fails at the first frozen value where every stage failed (``miss`` the smallest
residual ``sqrt(pos_err^2 + rot_err^2)`` of all its starts there) and is not tried further.
Stage 0 only adds a start in front of the reference's stages, and a success is a posture
within the tolerances either way. Its solution is not the reference's, so the next value
continues from another posture; with the refinement's continuation (the reference's
refinement starts from random postures only), a value near the edge of what the IK reaches
may be decided differently from the reference loop (rare; the tests' grids and Table 3
give identical arrays).

For the position rows of a ROD without limits (:func:`fast_corrector`: the paper's theory
drops the revolute limits) two cheaper solvers take over. Stages 0 and 1 first try
:func:`newton_pos` from their start: undamped minimum-norm Gauss-Newton steps on the
position rows (about two per solve from the predictor), accepted only while they shorten
the error; where it declines, the stage's LM solve runs as before. Every LM solve is then
:func:`lm_pos`, the same operations as ``ik_solve_one`` in the same order for that case
(the same bits), without the projections, the rotation rows and the Jacobians of trial
postures. A Newton success is a posture within ``tol_pos`` like an LM one, so only which
posture continues the sweep changes (Table 3 and the tests' grids: identical arrays).

Failures are where the time went (40 random starts that all fail, for every target outside
the FTWS), so before stages 1-3 a target is failed at once when it is *proved* out of the
ROD's reach by more than ``tol_pos`` (:func:`reach_lower_bound`: a lower bound of the
distance from the target to every tool position of the ROD, from the link lengths grouped by
parallel axes; ``miss`` is then that bound). No IK start can then succeed, so the reference
fails it there too: the answer is the same, only cheaper.

Targets are independent (no state is shared between them), so the result does not depend on
how targets are split into blocks or threads.
"""

from __future__ import annotations

import math

import numpy as np

from modarm._jit import njit
from modarm.kinematics import _kernels as K


@njit(cache=True)
def _step_ratio(grid, g):
    """``r`` with ``grid[g] - grid[g-1] = r (grid[g-1] - grid[g-2])`` when the two steps are
    parallel and ``0 < r <= 2``; else 0 (no predictor)."""
    k = grid.shape[1]
    num = 0.0
    den = 0.0
    for c in range(k):
        s0 = grid[g - 1, c] - grid[g - 2, c]
        s1 = grid[g, c] - grid[g - 1, c]
        num += s0 * s1
        den += s0 * s0
    if not den > 0.0:
        return 0.0
    r = num / den
    if not (0.0 < r <= 2.0):
        return 0.0
    off = 0.0
    for c in range(k):
        d = (grid[g, c] - grid[g - 1, c]) - r * (grid[g - 1, c] - grid[g - 2, c])
        off += d * d
    if off > 1e-18 * den:
        return 0.0
    return r


#: how :func:`_reach_bound` proves a ROD out of reach: not at all, from a fixed frame (every
#: joint up to the first free one locked), or revolved about a free first joint
B_NONE, B_FIXED, B_REVOLVED = 0, 1, 2


@njit(cache=True)
def _link_groups(model, start):
    """Reach of links ``start..n-1`` and the tool, grouped by parallel joint axes.

    Link i adds ``d_i z_i + a_i x_{i+1}`` (``x_{i+1}`` perpendicular to ``z_i``). Links whose
    axes are parallel (the twists between them 0 or pi) form a group: its ``d`` add along the
    common axis (signed), its ``a`` lie in the plane perpendicular to it. Returns ``(c, rho,
    R)``: the first group's signed offset ``c`` along ``z_start`` and disk radius ``rho``
    (the sum of its ``|a|``), and ``R``, the sum over the other groups of ``hypot(|sum d|,
    sum |a|)`` plus the tool offset's length. Every joint is taken as turning freely (an
    outer bound, whatever is locked or limited).
    """
    n = model.params.shape[0]
    c = 0.0
    rho = 0.0
    R = 0.0
    first = True
    i = start
    while i < n:
        sgn = 1.0
        gd = 0.0
        ga = 0.0
        while True:
            gd += sgn * model.params[i, 0]
            ga += abs(model.params[i, 1])
            i += 1
            if i >= n or abs(model.sa[i - 1]) > 1e-12:
                break
            if model.ca[i - 1] < 0.0:
                sgn = -sgn
        if first:
            c = gd
            rho = ga
            first = False
        else:
            R += math.hypot(gd, ga)
    t = model.tool
    R += math.sqrt(t[0, 3] * t[0, 3] + t[1, 3] * t[1, 3] + t[2, 3] * t[2, 3])
    return c, rho, R


@njit(cache=True)
def bound_setup(rod, rows):
    """How a ROD's reach can be bounded (:func:`reach_lower_bound`): ``(mode, f, c, rho, R)``.

    ``B_FIXED``: joints ``0..f`` are locked, so frame ``f + 1`` does not move; ``B_REVOLVED``:
    joint 0 is free and revolute, joints ``1..f`` locked. Else (or with a prismatic joint, or
    without all three position rows) ``B_NONE``."""
    n = rod.params.shape[0]
    nrow = 0
    for r in range(rows.shape[0]):
        if rows[r] < 3:
            nrow += 1
    if nrow < 3:
        return B_NONE, -1, 0.0, 0.0, 0.0
    for i in range(n):
        if rod.prismatic[i]:
            return B_NONE, -1, 0.0, 0.0, 0.0
    dof = rod.free.shape[0]
    if dof == 0:
        return B_NONE, -1, 0.0, 0.0, 0.0
    mode = B_NONE
    f = -1
    if rod.free[0] > 0:
        mode = B_FIXED
        f = rod.free[0] - 1
    elif dof >= 2 and rod.free[1] >= 2:
        mode = B_REVOLVED
        f = rod.free[1] - 1
    if mode == B_NONE:
        return B_NONE, -1, 0.0, 0.0, 0.0
    c, rho, R = _link_groups(rod, f + 1)
    return mode, f, c, rho, R


@njit(cache=True)
def reach_lower_bound(rod, mode, f, c, rho, R, p, F, q0):
    """A lower bound of the distance from position ``p`` (3,) to every tool position of the
    ROD (its frozen values as they are now in ``rod.locked_q``); -inf when none is known.

    ``B_FIXED``: frame ``f + 1`` (origin ``o``, axis ``u``) is fixed; the tool is ``o + c u``
    plus a point of the disk of radius ``rho`` perpendicular to ``u`` (the first group) plus
    a vector of length at most ``R``: the bound is the distance from ``p - o - c u`` to that
    disk, minus ``R``. ``B_REVOLVED``: the same set with joint 0 at 0, inside the ball of
    radius ``rho + R`` about ``o + c u``, turned about joint 0's axis: the distance from
    ``p`` to the circle that centre sweeps, minus ``rho + R``. ``F`` (n + 1, 4, 4) and
    ``q0`` (dof,) zeros are scratch.
    """
    if mode == B_NONE:
        return -np.inf
    for j in range(q0.shape[0]):
        q0[j] = 0.0
    K.frames_into(rod, q0, F)
    ox = F[f + 1, 0, 3] + c * F[f + 1, 0, 2]
    oy = F[f + 1, 1, 3] + c * F[f + 1, 1, 2]
    oz = F[f + 1, 2, 3] + c * F[f + 1, 2, 2]
    if mode == B_FIXED:
        ux = F[f + 1, 0, 2]
        uy = F[f + 1, 1, 2]
        uz = F[f + 1, 2, 2]
        wx = p[0] - ox
        wy = p[1] - oy
        wz = p[2] - oz
        wu = wx * ux + wy * uy + wz * uz
        px = wx - wu * ux
        py = wy - wu * uy
        pz = wz - wu * uz
        wp = math.sqrt(px * px + py * py + pz * pz)
        return math.hypot(max(wp - rho, 0.0), wu) - R
    # revolved about joint 0's axis (z of frame 0, through its origin)
    ax = F[0, 0, 2]
    ay = F[0, 1, 2]
    az = F[0, 2, 2]
    bx = F[0, 0, 3]
    by = F[0, 1, 3]
    bz = F[0, 2, 3]
    hp = (p[0] - bx) * ax + (p[1] - by) * ay + (p[2] - bz) * az
    rx = p[0] - bx - hp * ax
    ry = p[1] - by - hp * ay
    rz = p[2] - bz - hp * az
    rp = math.sqrt(rx * rx + ry * ry + rz * rz)
    hc = (ox - bx) * ax + (oy - by) * ay + (oz - bz) * az
    sx = ox - bx - hc * ax
    sy = oy - by - hc * ay
    sz = oz - bz - hc * az
    rc = math.sqrt(sx * sx + sy * sy + sz * sz)
    return math.hypot(rp - rc, hp - hc) - (rho + R)


#: Newton steps of the position-only corrector (:func:`newton_pos`) before it gives up
NEWTON_ITER = 3
#: largest Newton step (radians, Euclidean over the free joints) it takes
NEWTON_MAX_STEP = 0.5


@njit(cache=True)
def fast_corrector(rod, rows):
    """Whether :func:`newton_pos` applies: the task rows are exactly the position rows
    ``[0, 1, 2]``, the ROD has at least 3 free joints, all revolute and unlimited."""
    if rows.shape[0] != 3 or rows[0] != 0 or rows[1] != 1 or rows[2] != 2:
        return False
    dof = rod.free.shape[0]
    if dof < 3:
        return False
    for j in range(dof):
        if rod.prismatic[rod.free[j]] or not (math.isinf(rod.lo[j]) and
                                              math.isinf(rod.hi[j])):
            return False
    return True


@njit(cache=True)
def newton_pos(rod, Tt, q_start, tol_pos, q_out, F, T, J, qn):
    """A light position-only corrector from a good start (the secant predictor): undamped
    Gauss-Newton steps ``dx = J^T (J J^T)^-1 e`` over the position rows (minimum norm, so it
    stays near the start on the self-motion manifold), each one accepted only when it
    shortens the position error and is at most :data:`NEWTON_MAX_STEP` long.

    Applies where :func:`fast_corrector` says so (no limits to project on). Returns ``(ok,
    pos_err, iterations)``; ``ok`` means ``pos_err <= tol_pos`` (the IK's success for the
    position rows), the posture in ``q_out`` (unlimited angles wrapped into [-pi, pi)).
    On failure (not converged in :data:`NEWTON_ITER` steps, a step rejected, a singular
    ``J J^T``) the caller falls back to the Levenberg-Marquardt IK from the same start.
    ``F`` (n + 1, 4, 4), ``T`` (4, 4), ``J`` (6, dof) and ``qn`` (dof,) are scratch."""
    dof = q_start.shape[0]
    n = rod.params.shape[0]
    for j in range(dof):
        q_out[j] = q_start[j]
    K.posture_into(rod, q_out, F, T, J)
    ex = Tt[0, 3] - T[0, 3]
    ey = Tt[1, 3] - T[1, 3]
    ez = Tt[2, 3] - T[2, 3]
    pe = math.sqrt(ex * ex + ey * ey + ez * ez)
    it = 0
    while pe > tol_pos:
        if it >= NEWTON_ITER:
            return False, pe, it
        # A = J J^T (3 x 3, symmetric), Cholesky
        a00 = 0.0
        a10 = 0.0
        a11 = 0.0
        a20 = 0.0
        a21 = 0.0
        a22 = 0.0
        for j in range(dof):
            j0 = J[0, j]
            j1 = J[1, j]
            j2 = J[2, j]
            a00 += j0 * j0
            a10 += j1 * j0
            a11 += j1 * j1
            a20 += j2 * j0
            a21 += j2 * j1
            a22 += j2 * j2
        if not a00 > 0.0:
            return False, pe, it
        l00 = math.sqrt(a00)
        l10 = a10 / l00
        l20 = a20 / l00
        d1 = a11 - l10 * l10
        if not d1 > 1e-12 * a00:
            return False, pe, it
        l11 = math.sqrt(d1)
        l21 = (a21 - l20 * l10) / l11
        d2 = a22 - l20 * l20 - l21 * l21
        if not d2 > 1e-12 * a00:
            return False, pe, it
        l22 = math.sqrt(d2)
        y0 = ex / l00
        y1 = (ey - l10 * y0) / l11
        y2 = (ez - l20 * y0 - l21 * y1) / l22
        y2 = y2 / l22
        y1 = (y1 - l21 * y2) / l11
        y0 = (y0 - l10 * y1 - l20 * y2) / l00
        step = 0.0
        for j in range(dof):
            dxj = J[0, j] * y0 + J[1, j] * y1 + J[2, j] * y2
            qn[j] = q_out[j] + dxj
            step += dxj * dxj
        it += 1
        if not step <= NEWTON_MAX_STEP * NEWTON_MAX_STEP:
            return False, pe, it
        K.frames_into(rod, qn, F)
        K.tool_into(F[n], rod.tool, T)
        fx = Tt[0, 3] - T[0, 3]
        fy = Tt[1, 3] - T[1, 3]
        fz = Tt[2, 3] - T[2, 3]
        pn = math.sqrt(fx * fx + fy * fy + fz * fz)
        if not pn < pe:
            return False, pe, it
        for j in range(dof):
            q_out[j] = qn[j]
        ex = fx
        ey = fy
        ez = fz
        pe = pn
        if pe > tol_pos:
            K.jacobian_into(F, rod, T, J)
    for j in range(dof):
        v = q_out[j]
        if v < -math.pi or v >= math.pi:
            q_out[j] = (v + math.pi) % (2.0 * math.pi) - math.pi
    return True, pe, it


@njit(cache=True)
def lm_pos(rod, Tt, q_start, max_iter, tol_pos, tol_rot, q_out, ws):
    """:func:`modarm.kinematics._kernels.ik_solve_one` for the position rows ``[0, 1, 2]`` of
    a ROD without limits (where :func:`fast_corrector` applies), with the same floating-point
    operations in the same order, so the same bits: without limits no joint is projected or
    held (every column weight is 1), the rotation error is 0, and the Jacobian of a trial
    posture is computed only once the step is accepted and the IK goes on. Same returns."""
    n = rod.params.shape[0]
    dof = q_start.shape[0]
    F = ws.F
    T = ws.T
    J = ws.J
    A = ws.A
    y = ws.y
    g = ws.g
    dx = ws.dx
    q = ws.q
    qn = ws.qn
    for j in range(dof):
        q[j] = q_start[j]
    K.posture_into(rod, q, F, T, J)
    e0 = Tt[0, 3] - T[0, 3]
    e1 = Tt[1, 3] - T[1, 3]
    e2 = Tt[2, 3] - T[2, 3]
    pe = math.sqrt(0.0 + e0 * e0 + e1 * e1 + e2 * e2)
    re = 0.0
    cost = 0.5 * (pe * pe + re * re)
    dmax = 0.0
    for j in range(dof):
        sj = 0.0 + J[0, j] ** 2 + J[1, j] ** 2 + J[2, j] ** 2
        dmax = max(dmax, sj)
    lam = 1e-3 * max(dmax, 1e-12)
    nu = 2.0
    it = 0
    stall_window = K.STALL_WINDOW
    next_check = stall_window
    cost_check = cost
    success = pe <= tol_pos and re <= tol_rot
    status = K.IK_MAX_ITER
    while not success and it < max_iter:
        for j in range(dof):
            g[j] = 0.0 + J[0, j] * e0 + J[1, j] * e1 + J[2, j] * e2
        for a_ in range(3):
            for b_ in range(a_ + 1):
                sab = 0.0
                for j in range(dof):
                    sab += J[a_, j] * J[b_, j]
                A[a_, b_] = sab
                A[b_, a_] = sab
            A[a_, a_] += lam
        y[0] = e0
        y[1] = e1
        y[2] = e2
        if not K._chol_solve(A, y, 3):
            lam *= nu
            nu *= 2.0
            it += 1
            continue
        pred = 0.0
        step = 0.0
        qnorm = 0.0
        for j in range(dof):
            dxj = 0.0 + J[0, j] * y[0] + J[1, j] * y[1] + J[2, j] * y[2]
            dx[j] = dxj
            pred += dxj * (lam * dxj + g[j])
            qn[j] = q[j] + dxj
            step += (qn[j] - q[j]) ** 2
            qnorm += q[j] * q[j]
        pred *= 0.5
        if step <= 1e-30 * (qnorm + 1e-30):
            status = K.IK_NO_STEP
            break
        K.frames_into(rod, qn, F)
        K.tool_into(F[n], rod.tool, T)
        f0 = Tt[0, 3] - T[0, 3]
        f1 = Tt[1, 3] - T[1, 3]
        f2 = Tt[2, 3] - T[2, 3]
        pen = math.sqrt(0.0 + f0 * f0 + f1 * f1 + f2 * f2)
        cost_n = 0.5 * (pen * pen + re * re)
        it += 1
        if cost_n < cost:
            rho = (cost - cost_n) / pred if pred > 0.0 else 1.0
            q, qn = qn, q
            e0 = f0
            e1 = f1
            e2 = f2
            pe = pen
            cost = cost_n
            t = 2.0 * rho - 1.0
            lam *= max(1.0 / 3.0, 1.0 - t * t * t)
            nu = 2.0
            success = pe <= tol_pos and re <= tol_rot
            if not success:
                K.jacobian_into(F, rod, T, J)
        else:
            lam *= nu
            nu *= 2.0
            if lam > 1e16 * max(dmax, 1e-12):
                status = K.IK_DAMPING
                break
        if stall_window > 0 and it >= next_check:
            if cost > (1.0 - K.STALL_DROP) * cost_check:
                status = K.IK_STALLED
                break
            cost_check = cost
            next_check = it + stall_window
    if success:
        status = K.IK_CONVERGED
    for j in range(dof):
        q_out[j] = (q[j] + math.pi) % (2.0 * math.pi) - math.pi
    return success, pe, re, it, status


@njit(cache=True)
def _lm(fast, rod, Tt, q_start, rows, max_iter, tol_pos, tol_rot, q_out, ws):
    """The LM IK of one start: :func:`lm_pos` where it applies (``fast``: the same bits),
    else :func:`modarm.kinematics._kernels.ik_solve_one`."""
    if fast:
        return lm_pos(rod, Tt, q_start, max_iter, tol_pos, tol_rot, q_out, ws)
    return K.ik_solve_one(rod, Tt, q_start, rows, max_iter, tol_pos, tol_rot, q_out, ws)


@njit(cache=True)
def _sweep_target(rod, locked_q, jcols, grid, Tt, rows, starts_a, starts_b, max_iter, tol_pos,
                  tol_rot, cont, predict, wrap, q_prev, q_prev2, q_try, q_out, ws, bad,
                  n_evals, bmode, bf, bc, brho, bR, F, q0, fast):
    """One target's sweep (see :func:`sweep_rod`): the index of the first frozen value no
    stage reaches (-1: none) and the best residual there (or the proof's distance bound)."""
    dof = rod.free.shape[0]
    k = jcols.shape[0]
    chain_len = 0          # consecutive solutions along the continuation
    for g in range(grid.shape[0]):
        for c in range(k):
            locked_q[jcols[c]] = grid[g, c]
        ok = False
        best = np.inf
        stage = 0
        if cont and dof > 0 and chain_len >= 2 and predict:
            r = _step_ratio(grid, g)
            if r > 0.0:
                for j in range(dof):
                    d = q_prev[j] - q_prev2[j]
                    if wrap[j]:
                        d = (d + math.pi) % (2.0 * math.pi) - math.pi
                    q_try[j] = q_prev[j] + r * d
                ok = False
                if fast:
                    ok, pe, it = newton_pos(rod, Tt, q_try, tol_pos, q_out, ws.F, ws.T, ws.J,
                                            ws.qn)
                    n_evals[10] += it
                    if ok:
                        n_evals[9] += 1
                if not ok:
                    ok, pe, re, it, st = _lm(fast, rod, Tt, q_try, rows, max_iter, tol_pos,
                                             tol_rot, q_out, ws)
                    n_evals[4] += it
                    if not ok:
                        best = min(best, math.sqrt(pe * pe + re * re))
        if not ok and bmode != B_NONE:
            # out of the ROD's reach by more than the tolerance: no start can succeed
            lb = reach_lower_bound(rod, bmode, bf, bc, brho, bR, Tt[:3, 3], F, q0)
            if lb > tol_pos + 1e-9 * (1.0 + brho + bR):
                n_evals[8] += 1
                bad[g] = True
                return g, lb
        if not ok and cont and dof > 0 and chain_len >= 1:
            stage = 1
            if fast:
                ok, pe, it = newton_pos(rod, Tt, q_prev, tol_pos, q_out, ws.F, ws.T, ws.J,
                                        ws.qn)
                n_evals[10] += it
                if ok:
                    n_evals[9] += 1
            if not ok:
                ok, pe, re, it, st = _lm(fast, rod, Tt, q_prev, rows, max_iter, tol_pos,
                                         tol_rot, q_out, ws)
                n_evals[5] += it
                if not ok:
                    best = min(best, math.sqrt(pe * pe + re * re))
        from_cont = ok
        if not ok:
            stage = 2
            for s in range(starts_a.shape[0]):
                ok, pe, re, it, st = _lm(fast, rod, Tt, starts_a[s], rows, max_iter,
                                         tol_pos, tol_rot, q_out, ws)
                n_evals[6] += it
                if ok:
                    break
                best = min(best, math.sqrt(pe * pe + re * re))
        if not ok:
            stage = 3
            for s in range(starts_b.shape[0]):
                ok, pe, re, it, st = _lm(fast, rod, Tt, starts_b[s], rows, 3 * max_iter,
                                         tol_pos, tol_rot, q_out, ws)
                n_evals[7] += it
                if ok:
                    break
                best = min(best, math.sqrt(pe * pe + re * re))
        n_evals[stage] += 1
        if not ok:
            bad[g] = True
            return g, best
        if cont:
            for j in range(dof):
                q_prev2[j] = q_prev[j]
                q_prev[j] = q_out[j]
            chain_len = chain_len + 1 if from_cont else 1
    return -1, np.nan


@njit(cache=True, nogil=True)
def sweep_rod(model, locked, jcols, grid, targets, rows, starts_a, starts_b, max_iter,
              tol_pos, tol_rot, cont, predict, use_bound, use_fast, ft, fail_g, miss, bad,
              n_evals, first, stride):
    """Sweep one joint set's frozen values for targets still fault tolerant.

    Parameters
    ----------
    model : KernelModel
        The chain (its limits are the ROD's: -inf/inf where the theory drops them).
    locked : ndarray of bool, shape (n,)
        The ROD's locked joints (the chain's own plus ``jcols``).
    jcols : ndarray of int64, shape (k,)
        The frozen joints (indices among all n).
    grid : ndarray, shape (G, k)
        Frozen values, in sweep order.
    targets : ndarray, shape (T, 4, 4)
    rows : ndarray of int64
        Task rows.
    starts_a, starts_b : ndarray, shape (Sa, dof), (Sb, dof)
        The shared random starts of stages 2 and 3.
    max_iter : int
    tol_pos, tol_rot : float
    cont, predict : bool
        Continuation (stage 1) and the secant predictor (stage 0, needs ``cont``).
    use_bound : bool
        Before stages 1-3, fail a target that :func:`reach_lower_bound` proves farther than
        ``tol_pos`` from every tool position of the ROD (none of their starts could succeed).
    use_fast : bool
        Try the predictor first with the position-only Newton corrector
        (:func:`newton_pos`, where :func:`fast_corrector` applies), and only if it fails
        with the Levenberg-Marquardt IK.
    ft : ndarray of bool, shape (T,)
        In: targets to sweep (the others are skipped); out: False where one failed here.
    fail_g : ndarray of int64, shape (T,)
        Out: index into ``grid`` of the failure (-1 where none here).
    miss : ndarray, shape (T,)
        Out: the failure's best residual (untouched where none).
    bad : ndarray of bool, shape (G,)
        Out: set where some target of this call failed.
    n_evals : ndarray of int64, shape (11,)
        Accumulates how many (target, value) pairs ended in stage 0, 1, 2 or 3, the IK
        iterations run in each stage, the failures proved by the bound, and the Newton
        corrector's successes and steps.
    first, stride : int
        This call sweeps targets ``first, first + stride, ...`` (the others are left as
        they are): the kernel releases the GIL, so ``stride`` threads may each take one
        ``first`` on the same arrays (interleaved, for balance: a target's cost varies a lot
        over a grid; targets share nothing, so the result does not depend on ``stride``).
    """
    n = model.params.shape[0]
    locked_q = model.locked_q.copy()
    rod = K.with_locks(model, locked, locked_q)
    dof = rod.free.shape[0]
    ws = K.ik_work(n, dof)
    q_prev = np.zeros(dof)
    q_prev2 = np.zeros(dof)
    q_try = np.zeros(dof)
    q_out = np.zeros(dof)
    wrap = np.zeros(dof, dtype=np.bool_)
    for j in range(dof):
        wrap[j] = (not rod.prismatic[rod.free[j]]) and math.isinf(rod.lo[j]) \
            and math.isinf(rod.hi[j])
    bmode, bf, bc, brho, bR = bound_setup(rod, rows) if use_bound else (B_NONE, -1, 0.0,
                                                                       0.0, 0.0)
    F = np.zeros((n + 1, 4, 4))
    q0 = np.zeros(dof)
    fast = fast_corrector(rod, rows) if use_fast else False
    for t in range(first, targets.shape[0], stride):
        fail_g[t] = -1
        if not ft[t]:
            continue
        g, best = _sweep_target(rod, locked_q, jcols, grid, targets[t], rows, starts_a,
                                starts_b, max_iter, tol_pos, tol_rot, cont, predict, wrap,
                                q_prev, q_prev2, q_try, q_out, ws, bad, n_evals, bmode, bf,
                                bc, brho, bR, F, q0, fast)
        if g >= 0:
            ft[t] = False
            fail_g[t] = g
            miss[t] = best
