"""The kinematics kernels as they were before the kernel model (commit ffc4c33), kept below
verbatim as the baseline that benchmarks/kinematics.py measures in the same run: revolute
joints only, the chain as positional arrays. Not used by modarm."""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

# ---------------------------------------------------------------------------------------
# forward kinematics


@njit(cache=True)
def alpha_trig(params):
    """cos and sin of the twists: (n, 4) -> (n,), (n,)."""
    n = params.shape[0]
    ca = np.empty(n)
    sa = np.empty(n)
    for i in range(n):
        ca[i] = math.cos(params[i, 2])
        sa[i] = math.sin(params[i, 2])
    return ca, sa


@njit(cache=True)
def frames_into(params, ca, sa, locked, locked_q, base, q, F):
    """World poses of frames 0..n of one posture into ``F`` (n + 1, 4, 4).

    ``q`` (dof,) are the free joint angles; ``ca``/``sa`` the cos/sin of the twists.
    """
    n = params.shape[0]
    for r in range(4):
        for c in range(4):
            F[0, r, c] = base[r, c]
    k = 0
    for i in range(n):
        if locked[i]:
            th = locked_q[i] + params[i, 3]
        else:
            th = q[k] + params[i, 3]
            k += 1
        ct = math.cos(th)
        st = math.sin(th)
        c_a = ca[i]
        s_a = sa[i]
        d = params[i, 0]
        a = params[i, 1]
        # T_{i+1} = T_i Rz(th) Tz(d) Tx(a) Rx(alpha), column by column
        for r in range(3):
            x = F[i, r, 0]
            y = F[i, r, 1]
            z = F[i, r, 2]
            x1 = ct * x + st * y
            y1 = ct * y - st * x
            F[i + 1, r, 0] = x1
            F[i + 1, r, 1] = c_a * y1 + s_a * z
            F[i + 1, r, 2] = c_a * z - s_a * y1
            F[i + 1, r, 3] = F[i, r, 3] + d * z + a * x1
        F[i + 1, 3, 0] = 0.0
        F[i + 1, 3, 1] = 0.0
        F[i + 1, 3, 2] = 0.0
        F[i + 1, 3, 3] = 1.0


@njit(cache=True)
def tool_into(Fn, tool, T):
    """``T = Fn @ tool`` for rigid transforms (4, 4)."""
    for r in range(3):
        for c in range(4):
            s = Fn[r, 0] * tool[0, c] + Fn[r, 1] * tool[1, c] + Fn[r, 2] * tool[2, c]
            if c == 3:
                s += Fn[r, 3]
            T[r, c] = s
    T[3, 0] = 0.0
    T[3, 1] = 0.0
    T[3, 2] = 0.0
    T[3, 3] = 1.0


@njit(cache=True)
def jacobian_into(F, locked, T, J):
    """Geometric Jacobian (6, dof) at the tool point ``T[:3, 3]`` from frames ``F``."""
    n = locked.shape[0]
    px = T[0, 3]
    py = T[1, 3]
    pz = T[2, 3]
    j = 0
    for i in range(n):
        if locked[i]:
            continue
        zx = F[i, 0, 2]
        zy = F[i, 1, 2]
        zz = F[i, 2, 2]
        rx = px - F[i, 0, 3]
        ry = py - F[i, 1, 3]
        rz = pz - F[i, 2, 3]
        J[0, j] = zy * rz - zz * ry
        J[1, j] = zz * rx - zx * rz
        J[2, j] = zx * ry - zy * rx
        J[3, j] = zx
        J[4, j] = zy
        J[5, j] = zz
        j += 1


@njit(cache=True)
def fk_frames_flat(params, locked, locked_q, base, q):
    """All frames for a flat batch: q (N, dof) -> (N, n + 1, 4, 4)."""
    N = q.shape[0]
    n = params.shape[0]
    ca, sa = alpha_trig(params)
    out = np.empty((N, n + 1, 4, 4))
    for b in range(N):
        frames_into(params, ca, sa, locked, locked_q, base, q[b], out[b])
    return out


@njit(cache=True)
def fk_flat(params, locked, locked_q, base, tool, q):
    """Tool poses for a flat batch: q (N, dof) -> (N, 4, 4)."""
    N = q.shape[0]
    n = params.shape[0]
    ca, sa = alpha_trig(params)
    F = np.empty((n + 1, 4, 4))
    out = np.empty((N, 4, 4))
    for b in range(N):
        frames_into(params, ca, sa, locked, locked_q, base, q[b], F)
        tool_into(F[n], tool, out[b])
    return out


@njit(cache=True)
def fk_jac_into(params, locked, locked_q, base, tool, q, T_out, J_out):
    """Tool poses and Jacobians into preallocated ``T_out`` (N, 4, 4), ``J_out`` (N, 6, dof)."""
    N = q.shape[0]
    n = params.shape[0]
    ca, sa = alpha_trig(params)
    F = np.empty((n + 1, 4, 4))
    for b in range(N):
        frames_into(params, ca, sa, locked, locked_q, base, q[b], F)
        tool_into(F[n], tool, T_out[b])
        jacobian_into(F, locked, T_out[b], J_out[b])


@njit(cache=True, parallel=True)
def fk_jac_into_parallel(params, locked, locked_q, base, tool, q, T_out, J_out):
    """:func:`fk_jac_into` on numba's threads (chunks of 256 postures); same results."""
    N = q.shape[0]
    n = params.shape[0]
    ca, sa = alpha_trig(params)
    chunk = 256
    for c in prange((N + chunk - 1) // chunk):
        F = np.empty((n + 1, 4, 4))
        for b in range(c * chunk, min(N, (c + 1) * chunk)):
            frames_into(params, ca, sa, locked, locked_q, base, q[b], F)
            tool_into(F[n], tool, T_out[b])
            jacobian_into(F, locked, T_out[b], J_out[b])


@njit(cache=True)
def fk_jac_flat(params, locked, locked_q, base, tool, q):
    """Tool poses (N, 4, 4) and Jacobians (N, 6, dof) for q (N, dof)."""
    N = q.shape[0]
    dof = q.shape[1]
    T = np.empty((N, 4, 4))
    J = np.empty((N, 6, dof))
    fk_jac_into(params, locked, locked_q, base, tool, q, T, J)
    return T, J


# ---------------------------------------------------------------------------------------
# isotropy


@njit(cache=True)
def _chol_solve(A, b, m):
    """Solve ``A x = b`` in place for SPD ``A`` (m, m) (lower Cholesky); False if not PD."""
    for j in range(m):
        s = A[j, j]
        for k in range(j):
            s -= A[j, k] * A[j, k]
        if not s > 0.0:
            return False
        ljj = math.sqrt(s)
        A[j, j] = ljj
        for i in range(j + 1, m):
            s = A[i, j]
            for k in range(j):
                s -= A[i, k] * A[j, k]
            A[i, j] = s / ljj
    for i in range(m):
        s = b[i]
        for k in range(i):
            s -= A[i, k] * b[k]
        b[i] = s / A[i, i]
    for i in range(m - 1, -1, -1):
        s = b[i]
        for k in range(i + 1, m):
            s -= A[k, i] * b[k]
        b[i] = s / A[i, i]
    return True


@njit(cache=True)
def isotropy_one(J):
    """Measure of isotropy of one J (m, n): ``det(J J^T)^(1/m) / (trace(J J^T) / m)``.

    Uses a pivot-free Cholesky of ``J J^T``; 0 when ``J J^T`` is singular (to round-off)
    and when m > n.
    """
    m = J.shape[0]
    n = J.shape[1]
    if n < m:
        return 0.0
    A = np.empty((m, m))
    tr = 0.0
    for i in range(m):
        for j in range(i + 1):
            s = 0.0
            for k in range(n):
                s += J[i, k] * J[j, k]
            A[i, j] = s
            A[j, i] = s
        tr += A[i, i]
    if not tr > 0.0:
        return 0.0
    # log det via Cholesky, scaled by the mean eigenvalue for range safety
    mean = tr / m
    logdet = 0.0
    for j in range(m):
        s = A[j, j]
        for k in range(j):
            s -= A[j, k] * A[j, k]
        if not s > 1e-300:
            return 0.0
        ljj = math.sqrt(s)
        A[j, j] = ljj
        logdet += math.log(s / mean)
        for i in range(j + 1, m):
            s2 = A[i, j]
            for k in range(j):
                s2 -= A[i, k] * A[j, k]
            A[i, j] = s2 / ljj
    return math.exp(logdet / m)


@njit(cache=True)
def isotropy_flat(J):
    """Measure of isotropy for a flat batch J (N, m, n) -> (N,)."""
    N = J.shape[0]
    out = np.empty(N)
    for b in range(N):
        out[b] = isotropy_one(J[b])
    return out


# ---------------------------------------------------------------------------------------
# inverse kinematics


@njit(cache=True)
def rotation_log_into(R, out, off):
    """Axis-angle vector of a rotation R (3, 3) (``log(R)^vee``) into ``out[off:off + 3]``.

    Accurate near 0 (series) and near pi (axis from the symmetric part).
    """
    r00 = R[0, 0]
    r11 = R[1, 1]
    r22 = R[2, 2]
    c = 0.5 * (r00 + r11 + r22 - 1.0)
    vx = 0.5 * (R[2, 1] - R[1, 2])
    vy = 0.5 * (R[0, 2] - R[2, 0])
    vz = 0.5 * (R[1, 0] - R[0, 1])
    s = math.sqrt(vx * vx + vy * vy + vz * vz)
    th = math.atan2(s, c)
    if c > -0.7:
        if s < 1e-6:
            f = 1.0 + s * s / 6.0
        else:
            f = th / s
        out[off] = f * vx
        out[off + 1] = f * vy
        out[off + 2] = f * vz
        return
    # near pi: (R + R^T)/2 = c I + (1 - c) a a^T
    omc = 1.0 - c
    if r00 >= r11 and r00 >= r22:
        a0 = math.sqrt(max((r00 - c) / omc, 0.0))
        a1 = 0.5 * (R[0, 1] + R[1, 0]) / (omc * a0)
        a2 = 0.5 * (R[0, 2] + R[2, 0]) / (omc * a0)
    elif r11 >= r22:
        a1 = math.sqrt(max((r11 - c) / omc, 0.0))
        a0 = 0.5 * (R[0, 1] + R[1, 0]) / (omc * a1)
        a2 = 0.5 * (R[1, 2] + R[2, 1]) / (omc * a1)
    else:
        a2 = math.sqrt(max((r22 - c) / omc, 0.0))
        a0 = 0.5 * (R[0, 2] + R[2, 0]) / (omc * a2)
        a1 = 0.5 * (R[1, 2] + R[2, 1]) / (omc * a2)
    if a0 * vx + a1 * vy + a2 * vz < 0.0:
        a0 = -a0
        a1 = -a1
        a2 = -a2
    nrm = math.sqrt(a0 * a0 + a1 * a1 + a2 * a2)
    out[off] = th * a0 / nrm
    out[off + 1] = th * a1 / nrm
    out[off + 2] = th * a2 / nrm


@njit(cache=True)
def rotation_log_flat(R):
    """Axis-angle vectors of a flat batch of rotations (N, 3, 3) -> (N, 3)."""
    N = R.shape[0]
    out = np.empty((N, 3))
    for b in range(N):
        rotation_log_into(R[b], out[b], 0)
    return out


@njit(cache=True)
def pose_error_into(Tt, T, need_rot, Rerr, e):
    """Error ``e`` (6,) of pose T towards target Tt: ``[p_t - p, log(R_t R^T)]`` (world axes)."""
    e[0] = Tt[0, 3] - T[0, 3]
    e[1] = Tt[1, 3] - T[1, 3]
    e[2] = Tt[2, 3] - T[2, 3]
    if need_rot:
        for i in range(3):
            for j in range(3):
                Rerr[i, j] = Tt[i, 0] * T[j, 0] + Tt[i, 1] * T[j, 1] + Tt[i, 2] * T[j, 2]
        rotation_log_into(Rerr, e, 3)
    else:
        e[3] = 0.0
        e[4] = 0.0
        e[5] = 0.0


@njit(cache=True)
def project_angle(x, lo, hi):
    """Bring a joint angle into ``[lo, hi]``: shift by multiples of 2 pi when that lands
    inside, else the angularly nearest bound. Unbounded sides are left alone."""
    if x >= lo and x <= hi:
        return x
    twopi = 2.0 * math.pi
    if math.isinf(lo) or math.isinf(hi):
        if math.isinf(lo) and math.isinf(hi):
            return x
        if math.isinf(lo):  # only x > hi can happen
            return x - twopi * math.ceil((x - hi) / twopi)
        return x + twopi * math.ceil((lo - x) / twopi)
    w = lo + (x - lo) % twopi  # in [lo, lo + 2 pi)
    if w <= hi:
        return w
    if w - hi <= lo + twopi - w:
        return hi
    return lo


@njit(cache=True)
def _errs(e, rows, m):
    pe = 0.0
    re = 0.0
    for r in range(m):
        v = e[rows[r]]
        if rows[r] < 3:
            pe += v * v
        else:
            re += v * v
    return math.sqrt(pe), math.sqrt(re)


#: iterations over which a start's cost must halve (0 disables the check)
STALL_WINDOW = 10
#: relative cost drop a start must make per STALL_WINDOW iterations
STALL_DROP = 1e-4


@njit(cache=True)
def _lm_step(J, e, rows, m, dof, lam, w, A, y, g, dx):
    """Damped step ``dx = (J^T J + lam I)^-1 J^T e`` over the task rows, columns weighted by
    ``w`` (0 drops a joint); the m x m form ``J^T (J J^T + lam I)^-1 e`` when m <= dof.
    Also sets ``g = J^T e``. False if the system is not positive definite."""
    for j in range(dof):
        s = 0.0
        for r in range(m):
            s += J[rows[r], j] * e[rows[r]]
        g[j] = s * w[j]
    if m <= dof:
        for a_ in range(m):
            for b_ in range(a_ + 1):
                s = 0.0
                for j in range(dof):
                    s += J[rows[a_], j] * J[rows[b_], j] * w[j]
                A[a_, b_] = s
                A[b_, a_] = s
            A[a_, a_] += lam
            y[a_] = e[rows[a_]]
        if not _chol_solve(A, y, m):
            return False
        for j in range(dof):
            s = 0.0
            for r in range(m):
                s += J[rows[r], j] * y[r]
            dx[j] = s * w[j]
    else:
        for a_ in range(dof):
            for b_ in range(a_ + 1):
                s = 0.0
                for r in range(m):
                    s += J[rows[r], a_] * J[rows[r], b_]
                s *= w[a_] * w[b_]
                A[a_, b_] = s
                A[b_, a_] = s
            A[a_, a_] += lam
            y[a_] = g[a_]
        if not _chol_solve(A, y, dof):
            return False
        for j in range(dof):
            dx[j] = y[j]
    return True


@njit(cache=True)
def ik_solve_one(params, ca, sa, locked, locked_q, base, tool, q_min, q_max, Tt, q_start,
                 rows, max_iter, tol_pos, tol_rot, q_out):
    """Levenberg-Marquardt IK for one target ``Tt`` (4, 4) from one start (dof,).

    ``rows`` (m,) int64 are the task rows of ``[vx vy vz wx wy wz]`` to match (e.g.
    ``[0, 1, 2, 3, 4, 5]`` for a pose, ``[0, 1, 5]`` planar pose). Joint limits
    ``q_min``/``q_max`` (dof,) are enforced by projection after every step
    (:func:`project_angle`) with an active set (a joint on a bound that the step pushes
    outwards is held for that step). Damping follows Nielsen's gain-ratio rule (Madsen, Nielsen &
    Tingleff, *Methods for non-linear least squares problems*, 2004, Alg. 3.16) with
    ``lambda_0 = 1e-3 max diag(J^T J)``. Writes the final posture to ``q_out`` (dof,) and returns
    ``(success, pos_err, rot_err, iterations)``; one iteration is one FK + Jacobian evaluation
    after the start.
    """
    n = params.shape[0]
    dof = q_start.shape[0]
    m = rows.shape[0]
    need_rot = False
    for r in range(m):
        if rows[r] >= 3:
            need_rot = True
    F = np.empty((n + 1, 4, 4))
    T = np.empty((4, 4))
    J = np.empty((6, dof))
    Jn = np.empty((6, dof))
    Rerr = np.empty((3, 3))
    e = np.empty(6)
    en = np.empty(6)
    q = np.empty(dof)
    qn = np.empty(dof)
    dx = np.empty(dof)
    g = np.empty(dof)
    msz = min(m, dof)
    A = np.empty((msz, msz))
    y = np.empty(msz)
    w = np.empty(dof)
    for j in range(dof):
        q[j] = project_angle(q_start[j], q_min[j], q_max[j])
    frames_into(params, ca, sa, locked, locked_q, base, q, F)
    tool_into(F[n], tool, T)
    jacobian_into(F, locked, T, J)
    pose_error_into(Tt, T, need_rot, Rerr, e)
    pe, re = _errs(e, rows, m)
    cost = 0.5 * (pe * pe + re * re)
    # initial damping
    dmax = 0.0
    for j in range(dof):
        s = 0.0
        for r in range(m):
            s += J[rows[r], j] ** 2
        dmax = max(dmax, s)
    lam = 1e-3 * max(dmax, 1e-12)
    nu = 2.0
    it = 0
    stall_window = STALL_WINDOW
    next_check = stall_window
    cost_check = cost
    success = pe <= tol_pos and re <= tol_rot
    while not success and it < max_iter:
        # active set: a joint sitting on a bound that the step would push further out is
        # held (its column dropped) and the step recomputed, so the others keep converging
        for j in range(dof):
            w[j] = 1.0
        for _pass in range(4):
            ok = _lm_step(J, e, rows, m, dof, lam, w, A, y, g, dx)
            if not ok:
                break
            changed = False
            for j in range(dof):
                if (w[j] == 1.0 and (q[j] == q_min[j] or q[j] == q_max[j])
                        and project_angle(q[j] + dx[j], q_min[j], q_max[j]) == q[j]):
                    w[j] = 0.0
                    changed = True
            if not changed:
                break
        if not ok:
            lam *= nu
            nu *= 2.0
            it += 1
            continue
        pred = 0.0
        step = 0.0
        qnorm = 0.0
        for j in range(dof):
            pred += dx[j] * (lam * dx[j] + g[j])
            qn[j] = project_angle(q[j] + dx[j], q_min[j], q_max[j])
            step += (qn[j] - q[j]) ** 2
            qnorm += q[j] * q[j]
        pred *= 0.5
        if step <= 1e-30 * (qnorm + 1e-30):
            break  # stalled (e.g. pushing against a limit)
        frames_into(params, ca, sa, locked, locked_q, base, qn, F)
        tool_into(F[n], tool, T)
        jacobian_into(F, locked, T, Jn)
        pose_error_into(Tt, T, need_rot, Rerr, en)
        pen, ren = _errs(en, rows, m)
        cost_n = 0.5 * (pen * pen + ren * ren)
        it += 1
        if cost_n < cost:
            rho = (cost - cost_n) / pred if pred > 0.0 else 1.0
            for j in range(dof):
                q[j] = qn[j]
            for r in range(6):
                e[r] = en[r]
                for j in range(dof):
                    J[r, j] = Jn[r, j]
            pe = pen
            re = ren
            cost = cost_n
            t = 2.0 * rho - 1.0
            lam *= max(1.0 / 3.0, 1.0 - t * t * t)
            nu = 2.0
            success = pe <= tol_pos and re <= tol_rot
        else:
            lam *= nu
            nu *= 2.0
            if lam > 1e16 * max(dmax, 1e-12):
                break
        # stagnation: a start whose cost fell by less than STALL_DROP (relative) over the
        # last STALL_WINDOW iterations sits at a minimum (a local one, or the closest
        # approach to an unreachable target); stop there
        if stall_window > 0 and it >= next_check:
            if cost > (1.0 - STALL_DROP) * cost_check:
                break
            cost_check = cost
            next_check = it + stall_window
    # tidy: unlimited joints into [-pi, pi)
    for j in range(dof):
        v = q[j]
        if math.isinf(q_min[j]) and math.isinf(q_max[j]):
            v = (v + math.pi) % (2.0 * math.pi) - math.pi
        q_out[j] = v
    return success, pe, re, it


@njit(cache=True)
def _ik_target(params, ca, sa, locked, locked_q, base, tool, q_min, q_max, Tt, q0t, rows,
               max_iter, tol_pos, tol_rot, stop_first, q_out, success, pos_err, rot_err, iters):
    S = q0t.shape[0]
    done = False
    for s in range(S):
        if done:
            for j in range(q0t.shape[1]):
                q_out[s, j] = q0t[s, j]
            success[s] = False
            pos_err[s] = np.inf
            rot_err[s] = np.inf
            iters[s] = 0
            continue
        ok, pe, re, it = ik_solve_one(params, ca, sa, locked, locked_q, base, tool, q_min,
                                      q_max, Tt, q0t[s], rows, max_iter, tol_pos, tol_rot,
                                      q_out[s])
        success[s] = ok
        pos_err[s] = pe
        rot_err[s] = re
        iters[s] = it
        if ok and stop_first:
            done = True


@njit(cache=True)
def ik_solve_flat(params, locked, locked_q, base, tool, q_min, q_max, targets, q0, rows,
                  max_iter, tol_pos, tol_rot, stop_first, q_out, success, pos_err, rot_err,
                  iters):
    """Solve T targets from S starts each, one thread, into preallocated outputs.

    Parameters
    ----------
    params, locked, locked_q, base, tool : chain arrays (see the module docstring).
    q_min, q_max : ndarray, shape (dof,)
        Limits of the free joints (``-inf``/``inf`` for none).
    targets : ndarray, shape (T, 4, 4)
        Target tool poses (only the rows in ``rows`` matter).
    q0 : ndarray, shape (T, S, dof)
        Start postures.
    rows : ndarray of int64, shape (m,)
        Task rows of ``[vx vy vz wx wy wz]`` to match.
    max_iter : int
        Iterations per start.
    tol_pos, tol_rot : float
        Success when the position error norm <= tol_pos and the rotation error norm (of the
        selected axis-angle components) <= tol_rot.
    stop_first : bool
        Per target, stop at the first successful start; later starts get ``q0``,
        ``success=False``, errors ``inf`` and 0 iterations.
    q_out : ndarray, shape (T, S, dof); success (T, S) bool; pos_err, rot_err (T, S) float;
    iters (T, S) int64
        Outputs, overwritten.
    """
    ca, sa = alpha_trig(params)
    for t in range(targets.shape[0]):
        _ik_target(params, ca, sa, locked, locked_q, base, tool, q_min, q_max, targets[t],
                   q0[t], rows, max_iter, tol_pos, tol_rot, stop_first, q_out[t], success[t],
                   pos_err[t], rot_err[t], iters[t])


@njit(cache=True, parallel=True)
def ik_solve_flat_parallel(params, locked, locked_q, base, tool, q_min, q_max, targets, q0,
                           rows, max_iter, tol_pos, tol_rot, stop_first, q_out, success,
                           pos_err, rot_err, iters):
    """:func:`ik_solve_flat` in parallel: ``prange`` over targets when ``stop_first``, else
    over (target, start) pairs. Same results as the serial kernel."""
    ca, sa = alpha_trig(params)
    T = targets.shape[0]
    S = q0.shape[1]
    if stop_first:
        for t in prange(T):
            _ik_target(params, ca, sa, locked, locked_q, base, tool, q_min, q_max, targets[t],
                       q0[t], rows, max_iter, tol_pos, tol_rot, True, q_out[t], success[t],
                       pos_err[t], rot_err[t], iters[t])
    else:
        for k in prange(T * S):
            t = k // S
            s = k % S
            ok, pe, re, it = ik_solve_one(params, ca, sa, locked, locked_q, base, tool, q_min,
                                          q_max, targets[t], q0[t, s], rows, max_iter, tol_pos,
                                          tol_rot, q_out[t, s])
            success[t, s] = ok
            pos_err[t, s] = pe
            rot_err[t, s] = re
            iters[t, s] = it
