"""numba kernels of the certified fault tolerance check (:mod:`modarm.faults.certify`).

One call certifies every (target, frozen joint) pair of a block, for order k = 1: the frozen
joint's value range is covered by cells; at each cell centre the ROD's IK is solved (Newton
from the previous centre's solution and its tangent, else Levenberg-Marquardt from the
previous solution, the target's warm posture and fixed starts) and polished by Newton; the
cell is certified when the parametric Newton-Kantorovich bound of
:mod:`modarm.faults.certify` proves an exact ROD posture inside the joint limits for every
frozen value of the cell. Cells that cannot be certified are split; below the floor (or past
the cell budget) the pair is "sampled, not certified", with the reason. A centre where no ROD
posture is found is a failure (the target is not fault tolerant there).

Notation (position rows divided by the length ``Lc``; revolute joints only): ``x`` the free
joint values (the frozen joint's column ``jf`` among them), ``F(x)`` the task residual
(position rows ``(p(x) - p*)/Lc``, rotation rows of ``e = vee(E - E^T)/2`` with
``E = R(x) R*^T``), ``DF`` its derivative (m x dof), ``L`` a Lipschitz constant of ``DF``
over all of joint space (:func:`modarm.faults.certify.jacobian_lipschitz`).
"""

from __future__ import annotations

import math

import numpy as np

from modarm._jit import njit
from modarm.kinematics._kernels import (
    frames_into,
    ik_solve_one,
    ik_work,
    jacobian_into,
    tool_into,
    with_locks,
)

#: pair status
CERTIFIED, SAMPLED, FAILED = 0, 1, 2
#: reasons (why a pair is sampled or failed; 0 for certified)
R_NONE = 0
R_NO_POSTURE = 1        # failed: no ROD posture found at a frozen value
R_SINGULAR = 10         # sampled: the ROD Jacobian's sigma_min too small for a cell >= floor
R_LIMIT = 11            # sampled: joint-limit slack too small for a cell >= floor
R_ROTATION = 12         # sampled: the rotation guard (angle < pi/2) fails
R_BUDGET = 13           # sampled: cell budget exhausted
R_UNDERDETERMINED = 14  # sampled: fewer usable free joints than task rows

_MAX_SETS = 64


@njit(cache=True)
def residual_jacobian(model, x, Tt, rows, Lc, Fr, T, J6, res, DF):
    """Residual ``res`` (m,) and its derivative ``DF`` (m, dof) at the free joint values x.

    Returns the rotation angle of ``E = R R*^T`` (radians)."""
    dof = x.shape[0]
    n = model.params.shape[0]
    frames_into(model, x, Fr)
    tool_into(Fr[n], model.tool, T)
    jacobian_into(Fr, model, T, J6)
    E = np.empty((3, 3))
    for a in range(3):
        for b in range(3):
            E[a, b] = T[a, 0] * Tt[b, 0] + T[a, 1] * Tt[b, 1] + T[a, 2] * Tt[b, 2]
    tr = E[0, 0] + E[1, 1] + E[2, 2]
    ev0 = 0.5 * (E[2, 1] - E[1, 2])
    ev1 = 0.5 * (E[0, 2] - E[2, 0])
    ev2 = 0.5 * (E[1, 0] - E[0, 1])
    m = rows.shape[0]
    for ri in range(m):
        r = rows[ri]
        if r < 3:
            res[ri] = (T[r, 3] - Tt[r, 3]) / Lc
            for j in range(dof):
                DF[ri, j] = J6[r, j] / Lc
        else:
            c = r - 3
            res[ri] = ev0 if c == 0 else (ev1 if c == 1 else ev2)
            # d e / dt = (tr(E) I - E) w / 2 for dE/dt = [w]x E
            for j in range(dof):
                s = 0.0
                for b in range(3):
                    s += 0.5 * ((tr if b == c else 0.0) - E[c, b]) * J6[3 + b, j]
                DF[ri, j] = s
    return math.acos(min(1.0, max(-1.0, 0.5 * (tr - 1.0))))


@njit(cache=True)
def _norm(v, m):
    s = 0.0
    for i in range(m):
        s += v[i] * v[i]
    return math.sqrt(s)


@njit(cache=True)
def _gram_factor(DF, cols, nc, m, G, Lf):
    """``G = DF_c DF_c^T`` (m, m) over columns ``cols[:nc]`` and its lower Cholesky factor
    ``Lf``; False when not positive definite."""
    for a in range(m):
        for b in range(a + 1):
            s = 0.0
            for t in range(nc):
                j = cols[t]
                s += DF[a, j] * DF[b, j]
            G[a, b] = s
            G[b, a] = s
    for j in range(m):
        s = G[j, j]
        for t in range(j):
            s -= Lf[j, t] * Lf[j, t]
        if not s > 0.0:
            return False
        d = math.sqrt(s)
        Lf[j, j] = d
        for i in range(j + 1, m):
            s2 = G[i, j]
            for t in range(j):
                s2 -= Lf[i, t] * Lf[j, t]
            Lf[i, j] = s2 / d
        for i in range(j):
            Lf[i, j] = 0.0
    return True


@njit(cache=True)
def _chol_solve(Lf, b, y, m):
    """y = G^{-1} b with G = Lf Lf^T."""
    for i in range(m):
        s = b[i]
        for t in range(i):
            s -= Lf[i, t] * y[t]
        y[i] = s / Lf[i, i]
    for i in range(m - 1, -1, -1):
        s = y[i]
        for t in range(i + 1, m):
            s -= Lf[t, i] * y[t]
        y[i] = s / Lf[i, i]


@njit(cache=True)
def _sigma_min(G, m):
    """Lower estimate of ``sqrt(lambda_min(G))`` for the Gram matrix G: the eigenvalue less
    ``1e-12 tr(G)`` (a bound on LAPACK's rounding error, which is ~ machine epsilon times the
    largest eigenvalue); 0 when not positive."""
    tr = 0.0
    for i in range(m):
        tr += G[i, i]
    if m == 1:
        lam = G[0, 0]
    else:
        lam = np.linalg.eigvalsh(G.copy())[0]
    lam -= 1e-12 * tr
    return math.sqrt(lam) if lam > 0.0 else 0.0


@njit(cache=True)
def newton(model, x, cols, nc, Tt, rows, Lc, ftol, max_it, lo, hi, ws):
    """Gauss-Newton (minimum-norm steps) over the columns ``cols[:nc]`` of x, in place,
    projected into ``[lo, hi]``. Returns the final residual norm (inf on a singular Gram
    matrix or a step longer than 0.5)."""
    Fr, T, J6, res, DF, G, Lf, y, dxs = ws
    m = rows.shape[0]
    fn = np.inf
    prev = np.inf
    for it in range(max_it + 1):
        residual_jacobian(model, x, Tt, rows, Lc, Fr, T, J6, res, DF)
        fn = _norm(res, m)
        if fn <= ftol or it == max_it or (it >= 3 and fn > 0.5 * prev):
            return fn
        prev = fn
        if not _gram_factor(DF, cols, nc, m, G, Lf):
            return np.inf
        _chol_solve(Lf, res, y, m)
        st = 0.0
        for t in range(nc):
            j = cols[t]
            s = 0.0
            for a in range(m):
                s += DF[a, j] * y[a]
            dxs[t] = -s
            st += s * s
        if st > 0.25:
            return np.inf
        for t in range(nc):
            j = cols[t]
            x[j] = min(hi[j], max(lo[j], x[j] + dxs[t]))
    return fn


@njit(cache=True)
def _polish(model, x, cols, nc, pcols, m, Tt, rows, Lc, ftol, lo, hi, ws):
    """Newton polish of a ROD posture x over its columns ``cols[:nc]``, without the joints
    on a limit when enough others remain (a projected step would stall there). True when
    the residual reaches ``ftol``."""
    npc = 0
    for t in range(nc):
        i = cols[t]
        if x[i] - lo[i] > 1e-9 and hi[i] - x[i] > 1e-9:
            pcols[npc] = i
            npc += 1
    if npc >= m and npc < nc:
        if newton(model, x, pcols, npc, Tt, rows, Lc, ftol, 12, lo, hi, ws) <= ftol:
            return True
    return newton(model, x, cols, nc, Tt, rows, Lc, ftol, 12, lo, hi, ws) <= ftol


@njit(cache=True)
def kantorovich_radius(sigma0, L, kappa, e_s, f0, h_max, u_max):
    """Largest cell half-width rho for which the parametric Kantorovich condition holds
    from a centre with square-subsystem ``sigma_min = sigma0``, predictor factor
    ``kappa = sqrt(1 + |S|^2)``, predictor defect ``e_s`` and residual ``f0``.

    With ``beta0 = 1 / sigma0`` and ``u = beta0 L kappa rho``: ``beta = beta0 / (1 - u)``,
    ``eta_F = f0 + e_s rho + L (kappa rho)^2 / 2``, ``h = beta^2 L eta_F``; requires
    ``h <= h_max`` (< 1/2) and ``u <= u_max`` (< 1). Since ``(1 - u)^2 >= 1 - 2u``, the
    returned rho solves ``beta0^2 L eta_F <= h_max (1 - 2u)``, a sufficient condition.
    Returns 0 when even rho = 0 fails."""
    if not sigma0 > 0.0:
        return 0.0
    b0 = 1.0 / sigma0
    a = b0 * L * kappa
    b = b0 * b0 * L * e_s
    c = b0 * b0 * L * f0
    if c >= h_max:
        return 0.0
    A2 = 0.5 * a * a
    B = b + 2.0 * h_max * a
    C = c - h_max
    rho = (-B + math.sqrt(B * B - 4.0 * A2 * C)) / (2.0 * A2)
    return max(0.0, min(rho, u_max / a))


@njit(cache=True)
def kantorovich_cell(sigma0, L, kappa, e_s, f0, rho):
    """``(ok, r)`` for a cell of half-width rho: ``h <= 1/2`` holds (ok) and r is the
    Kantorovich radius of the exact solution about the predictor (so the solution is within
    ``|S| rho + r`` of the centre's free joint values)."""
    b0 = 1.0 / sigma0
    tau = kappa * rho
    u = b0 * L * tau
    if u >= 1.0:
        return False, np.inf
    beta = b0 / (1.0 - u)
    eta_f = f0 + e_s * rho + 0.5 * L * tau * tau
    h = beta * beta * L * eta_f
    if h > 0.5:
        return False, np.inf
    r = 2.0 * beta * eta_f / (1.0 + math.sqrt(max(0.0, 1.0 - 2.0 * h)))
    return True, r


@njit(cache=True)
def _eval_set(DF, cols, m, jf, f0, ang, need_rot, slack, w, L, h_max, u_max, sqrt_dof,
              G, Lf, y, yy, Scol):
    """The largest feasible half-width (<= w) certified from the square subsystem
    ``cols[:m]``: ``(rho, r, sigma0, kappa, snorm, why)``; ``Scol`` (dof,) gets the tangent
    (zeros off the subsystem)."""
    dof = Scol.shape[0]
    for i in range(dof):
        Scol[i] = 0.0
    if not _gram_factor(DF, cols, m, m, G, Lf):
        return 0.0, np.inf, 0.0, 1.0, 0.0, R_SINGULAR
    sigma0 = _sigma_min(G, m)
    if not sigma0 > 0.0:
        return 0.0, np.inf, 0.0, 1.0, 0.0, R_SINGULAR
    # S = -DF_c^{-1} DF_theta = -DF_c^T G^{-1} DF_theta (DF_c square, invertible)
    for a in range(m):
        y[a] = DF[a, jf]
    _chol_solve(Lf, y, yy, m)
    s2 = 0.0
    for t in range(m):
        i = cols[t]
        s = 0.0
        for a in range(m):
            s += DF[a, i] * yy[a]
        Scol[i] = -s
        s2 += s * s
    e2 = 0.0
    for a in range(m):
        s = DF[a, jf]
        for t in range(m):
            s += DF[a, cols[t]] * Scol[cols[t]]
        e2 += s * s
    snorm = math.sqrt(s2)
    kappa = math.sqrt(1.0 + s2) * (1.0 + 1e-12)
    e_s = math.sqrt(e2) * (1.0 + 1e-9) + 1e-14 * (1.0 + snorm)
    rmax = kantorovich_radius(sigma0, L, kappa, e_s, f0, h_max, u_max)
    why = R_NONE
    rho = w
    if rmax < w:
        rho = rmax
        why = R_SINGULAR
    for _ in range(60):
        if not rho > 0.0:
            return 0.0, np.inf, sigma0, kappa, snorm, why
        ok, r = kantorovich_cell(sigma0, L, kappa, e_s, f0, rho)
        if not ok:
            rho *= 0.7
            why = R_SINGULAR
            continue
        if need_rot and ang + sqrt_dof * (kappa * rho + r) >= 0.5 * math.pi:
            rho *= 0.7
            why = R_ROTATION
            continue
        bad = False
        for t in range(m):
            i = cols[t]
            if abs(Scol[i]) * rho + r > slack[i]:
                bad = True
        if bad:
            rho *= 0.7
            why = R_LIMIT
            continue
        return rho, r, sigma0, kappa, snorm, why
    return 0.0, np.inf, sigma0, kappa, snorm, why


@njit(cache=True)
def _cell_bound(model, x, Tt, rows, Lc, jf, cols, nrod, w, L, h_max, u_max, need_rot,
                sqrt_dof, lo, hi, bw, slack, Sbest, insub):
    """The certified half-width (<= w) of a cell centred at the ROD posture x:
    ``(rho, r, kappa, why, sigma_full)`` over up to ``_MAX_SETS`` square subsystems of the
    ROD joints off their limits (most slack first); fills ``slack`` (dof,), the best
    subsystem's tangent ``Sbest`` and membership ``insub``. ``sigma_full`` is the centre's
    sigma_min over every ROD joint."""
    Fr, T, J6, res, DF, G, Lf, y, yy, Scol, avail, sel, idx = bw
    m = rows.shape[0]
    dof = x.shape[0]
    ang = residual_jacobian(model, x, Tt, rows, Lc, Fr, T, J6, res, DF)
    f0 = _norm(res, m) * (1.0 + 1e-9) + 1e-15
    for i in range(dof):
        slack[i] = min(x[i] - lo[i], hi[i] - x[i])
        Sbest[i] = 0.0
        insub[i] = False
    sig_full = 0.0
    if nrod >= m and _gram_factor(DF, cols, nrod, m, G, Lf):
        sig_full = _sigma_min(G, m)
    na = 0
    for t in range(nrod):
        i = cols[t]
        if slack[i] > 1e-12:
            k2 = na
            while k2 > 0 and slack[avail[k2 - 1]] < slack[i]:
                avail[k2] = avail[k2 - 1]
                k2 -= 1
            avail[k2] = i
            na += 1
    best_rho = 0.0
    best_r = np.inf
    best_kappa = 1.0
    best_why = R_UNDERDETERMINED if nrod < m else R_LIMIT
    if na < m:
        return best_rho, best_r, best_kappa, best_why, sig_full
    for t in range(m):
        idx[t] = t
    for s_ in range(_MAX_SETS):
        for t in range(m):
            sel[t] = avail[idx[t]]
        rho, r, _sg, kap, _sn, why = _eval_set(DF, sel, m, jf, f0, ang, need_rot, slack, w,
                                               L, h_max, u_max, sqrt_dof, G, Lf, y, yy,
                                               Scol)
        if rho > best_rho:
            best_rho = rho
            best_r = r
            best_kappa = kap
            for i in range(dof):
                Sbest[i] = Scol[i]
                insub[i] = False
            for t in range(m):
                insub[sel[t]] = True
        if rho > best_rho or s_ == 0:
            best_why = why
        if best_rho >= w:
            break
        t = m - 1
        while t >= 0 and idx[t] == na - m + t:
            t -= 1
        if t < 0:
            break
        idx[t] += 1
        for t2 in range(t + 1, m):
            idx[t2] = idx[t2 - 1] + 1
    return best_rho, best_r, best_kappa, best_why, sig_full


@njit(cache=True)
def certify_block(model, targets, rows, rlo, rhi, Lc, L, h_max, u_max, floor, max_cells,
                  n_init, unit_starts, n_first, ik_iter, warm,
                  out_status, out_reason, out_sig, out_slack, out_worst, out_stop,
                  out_cells, out_x):
    """Certify every (target, frozen free joint) pair (see the module docstring).

    Parameters (dof free joints, m task rows, P targets)
    ----------
    model : KernelModel of the chain (its ``lo``/``hi`` the limits the RODs keep; -inf/inf
        for none); revolute joints only.
    targets : (P, 4, 4); rows : (m,) int64.
    rlo, rhi : (dof,) the frozen value range per free joint (closed).
    Lc, L : the length dividing position rows, and the Lipschitz constant of DF.
    h_max, u_max : Kantorovich safety (h <= h_max < 1/2) and step factor (u <= u_max < 1).
    floor : smallest cell half-width tried; max_cells : cell budget per pair.
    n_init : initial cells per joint; unit_starts : (S, dof) IK starts in [0, 1]^dof, the
        first ``n_first`` with ``ik_iter`` LM iterations, the others (tried only before a
        failure is declared) with ``3 ik_iter``; warm : (P, dof) a posture per target (NaN:
        none).
    out_status, out_reason, out_cells : (P, dof) int64; out_sig, out_slack, out_worst,
        out_stop : (P, dof) float (certified margins, the frozen value of the smallest
        sigma bound, the frozen value where the pair failed or stopped being certified);
        out_x : (P, dof, dof) the posture where a pair stopped being certified (NaN else).
    A target's remaining joints are skipped (status -1) once one joint fails.
    """
    n = model.params.shape[0]
    dof = model.free.shape[0]
    P = targets.shape[0]
    m = rows.shape[0]
    S = unit_starts.shape[0]
    need_rot = False
    for ri in range(m):
        if rows[ri] >= 3:
            need_rot = True
    lo = model.lo
    hi = model.hi
    Fr = np.empty((n + 1, 4, 4))
    T = np.empty((4, 4))
    J6 = np.empty((6, dof))
    res = np.empty(m)
    DF = np.empty((m, dof))
    G = np.empty((m, m))
    Lf = np.zeros((m, m))
    y = np.empty(m)
    yy = np.empty(m)
    dxs = np.empty(dof)
    ws = (Fr, T, J6, res, DF, G, Lf, y, dxs)
    x = np.empty(dof)
    xprev = np.empty(dof)
    Sprev = np.zeros(dof)
    Scol = np.zeros(dof)
    Sbest = np.zeros(dof)
    slack = np.empty(dof)
    cols = np.empty(dof, dtype=np.int64)
    pcols = np.empty(dof, dtype=np.int64)
    avail = np.empty(dof, dtype=np.int64)
    sel = np.empty(dof, dtype=np.int64)
    idx = np.empty(dof, dtype=np.int64)
    locked = model.locked.copy()
    locked_q = model.locked_q.copy()
    iw = ik_work(n, dof - 1)
    qs = np.empty(dof - 1)
    qo = np.empty(dof - 1)
    cap = 1 << 16
    stc = np.empty(cap)
    stw = np.empty(cap)
    insub = np.zeros(dof, dtype=np.bool_)
    insub2 = np.zeros(dof, dtype=np.bool_)
    x2 = np.empty(dof)
    S2 = np.zeros(dof)
    slack2 = np.empty(dof)
    bw = (Fr, T, J6, res, DF, G, Lf, y, yy, Scol, avail, sel, idx)
    sqrt_dof = math.sqrt(dof)
    ftol = 1e-12
    thprev = 0.0
    for p in range(P):
        Tt = targets[p]
        for f in range(dof):
            out_status[p, f] = -1
            out_reason[p, f] = R_NONE
            out_sig[p, f] = np.nan
            out_slack[p, f] = np.nan
            out_worst[p, f] = np.nan
            out_stop[p, f] = np.nan
            out_cells[p, f] = 0
        for jf in range(dof):
            joint = model.free[jf]
            locked[joint] = True
            rod = with_locks(model, locked, locked_q)
            status = CERTIFIED
            reason = R_NONE
            sig_min = np.inf
            slack_min = np.inf
            cells = 0
            evals = 0
            have_prev = False
            nrod = 0
            for i in range(dof):
                if i != jf:
                    cols[nrod] = i
                    nrod += 1
            top = 0
            wid = (rhi[jf] - rlo[jf]) / n_init
            for c in range(n_init - 1, -1, -1):
                stc[top] = rlo[jf] + (c + 0.5) * wid
                stw[top] = 0.5 * wid
                top += 1
            while top > 0:
                top -= 1
                th = stc[top]
                w = stw[top]
                if evals >= max_cells:
                    if status == CERTIFIED:
                        status = SAMPLED
                        reason = R_BUDGET
                        out_stop[p, jf] = th
                    break
                evals += 1
                locked_q[joint] = th
                # ---- a ROD posture at th
                found = False
                if have_prev:
                    for i in range(dof):
                        x[i] = min(hi[i], max(lo[i], xprev[i] + Sprev[i] * (th - thprev)))
                    x[jf] = th
                    found = _polish(model, x, cols, nrod, pcols, m, Tt, rows, Lc, ftol, lo,
                                    hi, ws)
                for attempt in range(S + 2):
                    if found:
                        break
                    if attempt == 0:
                        if not have_prev:
                            continue
                        src = xprev
                    elif attempt == 1:
                        if math.isnan(warm[p, 0]):
                            continue
                        src = warm[p]
                    else:
                        src = unit_starts[attempt - 2]
                    c2 = 0
                    for i in range(dof):
                        if i != jf:
                            v = src[i]
                            if attempt >= 2:
                                if math.isinf(lo[i]) or math.isinf(hi[i]):
                                    v = -math.pi + 2.0 * math.pi * v
                                else:
                                    v = lo[i] + (hi[i] - lo[i]) * v
                            qs[c2] = min(hi[i], max(lo[i], v))
                            c2 += 1
                    iters = ik_iter if attempt < n_first + 2 else 3 * ik_iter
                    ok_ik = ik_solve_one(rod, Tt, qs, rows, iters, 1e-7 * Lc, 1e-6, qo,
                                         iw)[0]
                    if not ok_ik:
                        continue
                    c2 = 0
                    for i in range(dof):
                        if i != jf:
                            x[i] = qo[c2]
                            c2 += 1
                    x[jf] = th
                    found = _polish(model, x, cols, nrod, pcols, m, Tt, rows, Lc, ftol, lo,
                                    hi, ws)
                if not found:
                    status = FAILED
                    reason = R_NO_POSTURE
                    out_stop[p, jf] = th
                    break
                # ---- the cell's bound
                best_rho, best_r, best_kappa, best_why, sig_full = _cell_bound(
                    model, x, Tt, rows, Lc, jf, cols, nrod, w, L, h_max, u_max, need_rot,
                    sqrt_dof, lo, hi, bw, slack, Sbest, insub)
                if best_rho < 0.1 * w:
                    # another ROD posture (branch) may be far better placed: e.g. the
                    # continuation ran into a joint limit; try the fixed restarts
                    for s_ in range(n_first):
                        if best_rho >= w:
                            break
                        src = unit_starts[s_]
                        c2 = 0
                        for i in range(dof):
                            if i != jf:
                                if math.isinf(lo[i]) or math.isinf(hi[i]):
                                    qs[c2] = -math.pi + 2.0 * math.pi * src[i]
                                else:
                                    qs[c2] = lo[i] + (hi[i] - lo[i]) * src[i]
                                c2 += 1
                        if not ik_solve_one(rod, Tt, qs, rows, ik_iter, 1e-7 * Lc, 1e-6, qo,
                                            iw)[0]:
                            continue
                        c2 = 0
                        for i in range(dof):
                            if i != jf:
                                x2[i] = qo[c2]
                                c2 += 1
                        x2[jf] = th
                        if not _polish(model, x2, cols, nrod, pcols, m, Tt, rows, Lc, ftol,
                                       lo, hi, ws):
                            continue
                        rho2, r2, k2_, why2, sf2 = _cell_bound(
                            model, x2, Tt, rows, Lc, jf, cols, nrod, w, L, h_max, u_max,
                            need_rot, sqrt_dof, lo, hi, bw, slack2, S2, insub2)
                        if rho2 > best_rho:
                            best_rho, best_r, best_kappa, best_why, sig_full = \
                                rho2, r2, k2_, why2, sf2
                            for i in range(dof):
                                x[i] = x2[i]
                                slack[i] = slack2[i]
                                Sbest[i] = S2[i]
                                insub[i] = insub2[i]
                # continuation state (also from an uncertified centre)
                for i in range(dof):
                    xprev[i] = x[i]
                    Sprev[i] = Sbest[i] if best_rho > 0.0 else 0.0
                thprev = th
                have_prev = True
                if best_rho >= w:
                    cells += 1
                    D = best_kappa * w + best_r
                    sl = sig_full - L * D
                    if sl < sig_min:
                        sig_min = sl
                        out_worst[p, jf] = th
                    for t in range(nrod):
                        i = cols[t]
                        v = slack[i] - (abs(Sbest[i]) * w + best_r if insub[i] else 0.0)
                        if v < slack_min:
                            slack_min = v
                    continue
                if best_rho < floor:
                    if status == CERTIFIED:
                        status = SAMPLED
                        reason = best_why
                        out_stop[p, jf] = th
                        for i in range(dof):
                            out_x[p, jf, i] = x[i]
                    continue
                per = int(math.ceil(w / (0.9 * best_rho)))
                per = max(2, min(per, 256))
                if top + per > cap:
                    if status == CERTIFIED:
                        status = SAMPLED
                        reason = R_BUDGET
                        out_stop[p, jf] = th
                    continue
                wd = 2.0 * w / per
                for c in range(per - 1, -1, -1):
                    stc[top] = th - w + (c + 0.5) * wd
                    stw[top] = 0.5 * wd
                    top += 1
            locked[joint] = model.locked[joint]
            locked_q[joint] = model.locked_q[joint]
            out_status[p, jf] = status
            out_reason[p, jf] = reason
            out_cells[p, jf] = cells
            if status == CERTIFIED:
                out_sig[p, jf] = sig_min
                out_slack[p, jf] = slack_min
            if status == FAILED:
                break
