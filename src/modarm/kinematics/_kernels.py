"""numba kernels for forward kinematics, Jacobians and Levenberg-Marquardt IK.

These are the hot loops behind :mod:`modarm.kinematics`; the public functions there reshape
and validate, these do not. Every kernel takes the chain as one
:class:`~modarm.kinematics.model.KernelModel` (``model``; its fields and the rules that keep
one numba type per model are documented in :mod:`modarm.kinematics.model`) and works on a
*flat* batch, so that other numba code (the design penalty, the fault tolerance term, the
FTWS solver, trajectory tracking) calls them directly:

``model``   KernelModel       the chain (params, cos/sin of twists, prismatic, locks, base,
                             tool, free joints and their limits)
``q``       (N, dof) float64 free joint values (radians / length units), one posture per row

Convention (DESIGN.md): ``A_i = Rz(theta_i) Tz(d_i) Tx(a_i) Rx(alpha_i)`` with
``theta_i = q_i + theta_offset_i`` (revolute) or ``theta_i = theta_offset_i``, ``d_i + q_i``
(prismatic); joint ``i`` (0-based) turns about, or slides along, z of frame ``i``; the
Jacobian is geometric, at the tool point, world axes, rows ``[v; w]``, free joints only: column
``[z x (p - o); z]`` for a revolute joint, ``[z; 0]`` for a prismatic one. The plain NumPy
oracle is :mod:`modarm.kinematics.reference`; the tests compare the two.

The IK entry point for hot loops is :func:`ik_solve_flat` (one thread) or
:func:`ik_solve_flat_parallel` (``prange`` over targets or (target, start) pairs); both write
into preallocated output arrays, and :func:`ik_solve_one` solves a single start from numba code
with a caller's :class:`IKWork` scratch (:func:`ik_work`).
Joint limits (``model.lo``/``model.hi``) hold by projection: a revolute joint is shifted by
multiples of 2 pi into its range when that lands inside (else put on the angularly nearest
bound), a prismatic one is clipped.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import prange

from modarm._jit import njit
from modarm.kinematics.manipulability import isotropy_flat, isotropy_one  # noqa: F401 (re-export)
from modarm.kinematics.model import KernelModel, twist_trig

#: IK stop reasons (``status`` of a start): converged; iteration limit; stalled at a minimum
#: (a local one, or the closest approach to an unreachable target); the projected step
#: vanished (pushing against a limit); the damping grew past its limit; not run (an earlier
#: start of the same target succeeded, ``stop_first``)
IK_CONVERGED, IK_MAX_ITER, IK_STALLED, IK_NO_STEP, IK_DAMPING, IK_NOT_RUN = 0, 1, 2, 3, 4, -1

# ---------------------------------------------------------------------------------------
# forward kinematics


alpha_trig = twist_trig  # the former name


@njit(cache=True, _nrt=False)
def frames_into(model, q, F):
    """World poses of frames 0..n of one posture into ``F`` (n + 1, 4, 4).

    ``q`` (dof,) are the free joint values.
    """
    base = model.base
    for r in range(4):
        for c in range(4):
            F[0, r, c] = base[r, c]
    frames_from_into(model, q, F, 0, 0)


@njit(cache=True, _nrt=False)
def frames_from_into(model, q, F, i0, k0):
    """Frames ``i0 + 1 .. n`` of one posture into ``F`` (n + 1, 4, 4), frames ``0 .. i0``
    being already those of ``q`` (dof,); ``k0`` is the number of free joints before joint
    ``i0``. :func:`frames_into` is this from joint 0 after the base: a posture that differs
    from the last one only in joints ``i0`` and later resumes there, with the same bits."""
    params = model.params
    ca = model.ca
    sa = model.sa
    n = params.shape[0]
    k = k0
    for i in range(i0, n):
        if model.locked[i]:
            v = model.locked_q[i]
        else:
            v = q[k]
            k += 1
        if model.prismatic[i]:
            th = params[i, 3]
            d = params[i, 0] + v
        else:
            th = v + params[i, 3]
            d = params[i, 0]
        ct = math.cos(th)
        st = math.sin(th)
        c_a = ca[i]
        s_a = sa[i]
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


@njit(cache=True, _nrt=False)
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


@njit(cache=True, _nrt=False)
def jacobian_into(F, model, T, J):
    """Geometric Jacobian (6, dof) at the tool point ``T[:3, 3]`` from frames ``F``."""
    locked = model.locked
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
        if model.prismatic[i]:
            J[0, j] = zx
            J[1, j] = zy
            J[2, j] = zz
            J[3, j] = 0.0
            J[4, j] = 0.0
            J[5, j] = 0.0
        else:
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


@njit(cache=True, _nrt=False)
def posture_into(model, q, F, T, J):
    """Frames ``F`` (n + 1, 4, 4), tool pose ``T`` (4, 4) and Jacobian ``J`` (6, dof) of one
    posture ``q`` (dof,)."""
    frames_into(model, q, F)
    tool_into(F[F.shape[0] - 1], model.tool, T)
    jacobian_into(F, model, T, J)


@njit(cache=True)
def fk_frames_flat(model, q):
    """All frames for a flat batch: q (N, dof) -> (N, n + 1, 4, 4)."""
    N = q.shape[0]
    n = model.params.shape[0]
    out = np.empty((N, n + 1, 4, 4))
    for b in range(N):
        frames_into(model, q[b], out[b])
    return out


@njit(cache=True)
def fk_flat(model, q):
    """Tool poses for a flat batch: q (N, dof) -> (N, 4, 4)."""
    N = q.shape[0]
    n = model.params.shape[0]
    F = np.empty((n + 1, 4, 4))
    out = np.empty((N, 4, 4))
    for b in range(N):
        frames_into(model, q[b], F)
        tool_into(F[n], model.tool, out[b])
    return out


@njit(cache=True)
def fk_jac_into(model, q, T_out, J_out):
    """Tool poses and Jacobians into preallocated ``T_out`` (N, 4, 4), ``J_out`` (N, 6, dof)."""
    N = q.shape[0]
    n = model.params.shape[0]
    F = np.empty((n + 1, 4, 4))
    for b in range(N):
        frames_into(model, q[b], F)
        tool_into(F[n], model.tool, T_out[b])
        jacobian_into(F, model, T_out[b], J_out[b])


@njit(cache=True, parallel=True)
def fk_jac_into_parallel(model, q, T_out, J_out):
    """:func:`fk_jac_into` on numba's threads (chunks of 256 postures); same results."""
    N = q.shape[0]
    n = model.params.shape[0]
    chunk = 256
    for c in prange((N + chunk - 1) // chunk):
        F = np.empty((n + 1, 4, 4))
        for b in range(c * chunk, min(N, (c + 1) * chunk)):
            frames_into(model, q[b], F)
            tool_into(F[n], model.tool, T_out[b])
            jacobian_into(F, model, T_out[b], J_out[b])


@njit(cache=True)
def fk_jac_flat(model, q):
    """Tool poses (N, 4, 4) and Jacobians (N, 6, dof) for q (N, dof)."""
    N = q.shape[0]
    dof = q.shape[1]
    T = np.empty((N, 4, 4))
    J = np.empty((N, 6, dof))
    fk_jac_into(model, q, T, J)
    return T, J


@njit(cache=True)
def with_locks(model, locked, locked_q):
    """The model with joints ``locked`` (n,) bool frozen at ``locked_q`` (n,) (a k-ROD,
    paper Sec. 3), built in numba. The two arrays are referenced, not copied, so a caller may
    change the frozen values in place between kernel calls. Joints free in the result keep
    their limits from ``model`` (where they must be free)."""
    n = model.params.shape[0]
    lo_all = np.full(n, -np.inf)
    hi_all = np.full(n, np.inf)
    for j in range(model.free.shape[0]):
        lo_all[model.free[j]] = model.lo[j]
        hi_all[model.free[j]] = model.hi[j]
    dof = 0
    for i in range(n):
        if not locked[i]:
            dof += 1
    free = np.empty(dof, dtype=np.int64)
    lo = np.empty(dof)
    hi = np.empty(dof)
    k = 0
    for i in range(n):
        if not locked[i]:
            free[k] = i
            lo[k] = lo_all[i]
            hi[k] = hi_all[i]
            k += 1
    return KernelModel(model.params, model.ca, model.sa, model.prismatic, locked, locked_q,
                      model.base, model.tool, free, lo, hi)


# ---------------------------------------------------------------------------------------
# inverse kinematics


@njit(cache=True, _nrt=False)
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


@njit(cache=True, _nrt=False)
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


@njit(cache=True, _nrt=False)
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


@njit(cache=True, _nrt=False)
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


@njit(cache=True, _nrt=False)
def project_joint(x, lo, hi, prismatic):
    """Bring a joint value into ``[lo, hi]``: :func:`project_angle` for a revolute joint,
    clipping for a prismatic one."""
    if prismatic:
        return min(max(x, lo), hi)
    return project_angle(x, lo, hi)


@njit(cache=True, _nrt=False)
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


@njit(cache=True, _nrt=False)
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


class IKWork(NamedTuple):
    """Scratch space of :func:`ik_solve_one` for a chain of n joints, dof free (the ``Data``
    beside the model): frames ``F`` (n + 1, 4, 4), tool pose ``T`` (4, 4), Jacobians ``J``,
    ``Jn`` (6, dof), ``Rerr`` (3, 3), errors ``e``, ``en`` (6,), postures ``q``, ``qn``, step
    ``dx``, gradient ``g``, column weights ``w`` (dof,), normal matrix ``A`` (6, 6), ``y`` (6,).
    Every entry is written before it is read, so one work serves any number of solves."""

    F: np.ndarray
    T: np.ndarray
    J: np.ndarray
    Jn: np.ndarray
    Rerr: np.ndarray
    e: np.ndarray
    en: np.ndarray
    q: np.ndarray
    qn: np.ndarray
    dx: np.ndarray
    g: np.ndarray
    w: np.ndarray
    A: np.ndarray
    y: np.ndarray


@njit(cache=True)
def ik_work(n, dof):
    """An :class:`IKWork` for n joints of which dof are free (one allocation per array: a
    third of the compile of the views into one buffer it was, for a few allocations more
    per solve set)."""
    return IKWork(np.empty((n + 1, 4, 4)), np.empty((4, 4)), np.empty((6, dof)),
                  np.empty((6, dof)), np.empty((3, 3)), np.empty(6), np.empty(6), np.empty(dof),
                  np.empty(dof), np.empty(dof), np.empty(dof), np.empty(dof), np.empty((6, 6)),
                  np.empty(6))


@njit(cache=True, _nrt=False)
def ik_solve_one(model, Tt, q_start, rows, max_iter, tol_pos, tol_rot, q_out, ws):
    """Levenberg-Marquardt IK for one target ``Tt`` (4, 4) from one start (dof,).

    ``rows`` (m,) int64 are the task rows of ``[vx vy vz wx wy wz]`` to match (e.g.
    ``[0, 1, 2, 3, 4, 5]`` for a pose, ``[0, 1, 5]`` planar pose). Joint limits
    ``model.lo``/``model.hi`` are enforced by projection after every step
    (:func:`project_joint`) with an active set (a joint on a bound that the step pushes
    outwards is held for that step). Damping follows Nielsen's gain-ratio rule (Madsen, Nielsen &
    Tingleff, *Methods for non-linear least squares problems*, 2004, Alg. 3.16) with
    ``lambda_0 = 1e-3 max diag(J^T J)``. Writes the final posture to ``q_out`` (dof,) and returns
    ``(success, pos_err, rot_err, iterations, status)``; one iteration is one FK + Jacobian
    evaluation after the start; ``status`` is one of the ``IK_*`` stop reasons. ``ws`` is an
    :class:`IKWork` for the model (:func:`ik_work`).
    """
    n = model.params.shape[0]
    q_min = model.lo
    q_max = model.hi
    free = model.free
    prism = model.prismatic
    dof = q_start.shape[0]
    m = rows.shape[0]
    need_rot = False
    for r in range(m):
        if rows[r] >= 3:
            need_rot = True
    F = ws.F
    T = ws.T
    J = ws.J
    Jn = ws.Jn
    Rerr = ws.Rerr
    e = ws.e
    en = ws.en
    q = ws.q
    qn = ws.qn
    dx = ws.dx
    g = ws.g
    A = ws.A
    y = ws.y
    w = ws.w
    for j in range(dof):
        q[j] = project_joint(q_start[j], q_min[j], q_max[j], prism[free[j]])
    frames_into(model, q, F)
    tool_into(F[n], model.tool, T)
    jacobian_into(F, model, T, J)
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
    status = IK_MAX_ITER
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
                        and project_joint(q[j] + dx[j], q_min[j], q_max[j],
                                          prism[free[j]]) == q[j]):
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
            qn[j] = project_joint(q[j] + dx[j], q_min[j], q_max[j], prism[free[j]])
            step += (qn[j] - q[j]) ** 2
            qnorm += q[j] * q[j]
        pred *= 0.5
        if step <= 1e-30 * (qnorm + 1e-30):
            status = IK_NO_STEP
            break  # stalled (e.g. pushing against a limit)
        frames_into(model, qn, F)
        tool_into(F[n], model.tool, T)
        jacobian_into(F, model, T, Jn)
        pose_error_into(Tt, T, need_rot, Rerr, en)
        pen, ren = _errs(en, rows, m)
        cost_n = 0.5 * (pen * pen + ren * ren)
        it += 1
        if cost_n < cost:
            rho = (cost - cost_n) / pred if pred > 0.0 else 1.0
            q, qn = qn, q
            e, en = en, e
            J, Jn = Jn, J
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
                status = IK_DAMPING
                break
        # stagnation: a start whose cost fell by less than STALL_DROP (relative) over the
        # last STALL_WINDOW iterations sits at a minimum (a local one, or the closest
        # approach to an unreachable target); stop there
        if stall_window > 0 and it >= next_check:
            if cost > (1.0 - STALL_DROP) * cost_check:
                status = IK_STALLED
                break
            cost_check = cost
            next_check = it + stall_window
    if success:
        status = IK_CONVERGED
    # tidy: unlimited revolute joints into [-pi, pi)
    for j in range(dof):
        v = q[j]
        if math.isinf(q_min[j]) and math.isinf(q_max[j]) and not prism[free[j]]:
            v = (v + math.pi) % (2.0 * math.pi) - math.pi
        q_out[j] = v
    return success, pe, re, it, status


@njit(cache=True)
def _ik_target(model, Tt, q0t, rows, max_iter, tol_pos, tol_rot, stop_first, q_out, success,
               pos_err, rot_err, iters, status, ws):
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
            status[s] = IK_NOT_RUN
            continue
        ok, pe, re, it, st = ik_solve_one(model, Tt, q0t[s], rows, max_iter, tol_pos, tol_rot,
                                          q_out[s], ws)
        success[s] = ok
        pos_err[s] = pe
        rot_err[s] = re
        iters[s] = it
        status[s] = st
        if ok and stop_first:
            done = True


@njit(cache=True)
def ik_solve_flat(model, targets, q0, rows, max_iter, tol_pos, tol_rot, stop_first, q_out,
                  success, pos_err, rot_err, iters, status):
    """Solve T targets from S starts each, one thread, into preallocated outputs.

    Parameters
    ----------
    model : KernelModel
        The chain; ``model.lo``/``model.hi`` are the limits held (``-inf``/``inf``: none).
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
        ``success=False``, errors ``inf``, 0 iterations and status ``IK_NOT_RUN``.
    q_out : ndarray, shape (T, S, dof); success (T, S) bool; pos_err, rot_err (T, S) float;
    iters (T, S) int64; status (T, S) int64
        Outputs, overwritten.
    """
    ws = ik_work(model.params.shape[0], q0.shape[2])
    for t in range(targets.shape[0]):
        _ik_target(model, targets[t], q0[t], rows, max_iter, tol_pos, tol_rot, stop_first,
                   q_out[t], success[t], pos_err[t], rot_err[t], iters[t], status[t], ws)


@njit(cache=True, parallel=True)
def ik_solve_flat_parallel(model, targets, q0, rows, max_iter, tol_pos, tol_rot, stop_first,
                           q_out, success, pos_err, rot_err, iters, status):
    """:func:`ik_solve_flat` in parallel: ``prange`` over targets when ``stop_first``, else
    over (target, start) pairs. Same results as the serial kernel."""
    T = targets.shape[0]
    S = q0.shape[1]
    n = model.params.shape[0]
    dof = q0.shape[2]
    if stop_first:
        for t in prange(T):
            ws = ik_work(n, dof)
            _ik_target(model, targets[t], q0[t], rows, max_iter, tol_pos, tol_rot, True,
                       q_out[t], success[t], pos_err[t], rot_err[t], iters[t], status[t], ws)
    else:
        for k in prange(T * S):
            t = k // S
            s = k % S
            ws = ik_work(n, dof)
            ok, pe, re, it, st = ik_solve_one(model, targets[t], q0[t, s], rows, max_iter,
                                              tol_pos, tol_rot, q_out[t, s], ws)
            success[t, s] = ok
            pos_err[t, s] = pe
            rot_err[t, s] = re
            iters[t, s] = it
            status[t, s] = st


# ---------------------------------------------------------------------------------------
# the full-pose IK of the design penalty: ik_solve_one's operations, specialised


@njit(cache=True, _nrt=False)
def _chol_solve6(A, b, shift=0.0):
    """:func:`_chol_solve` of the 6 x 6 ``A + shift I`` (the same operations in the same
    order, so the same ``b`` and return as when ``shift`` is added to the diagonal first),
    unrolled on scalars; ``A`` is read, not overwritten (a damped solver keeps its Gram
    matrix across damping changes)."""
    a00 = A[0, 0] + shift
    a10, a11 = A[1, 0], A[1, 1] + shift
    a20, a21, a22 = A[2, 0], A[2, 1], A[2, 2] + shift
    a30, a31, a32, a33 = A[3, 0], A[3, 1], A[3, 2], A[3, 3] + shift
    a40, a41, a42, a43, a44 = A[4, 0], A[4, 1], A[4, 2], A[4, 3], A[4, 4] + shift
    a50, a51, a52, a53, a54 = A[5, 0], A[5, 1], A[5, 2], A[5, 3], A[5, 4]
    a55 = A[5, 5] + shift
    s = a00
    if not s > 0.0:
        return False
    l00 = math.sqrt(s)
    s = a10
    l10 = s / l00
    s = a20
    l20 = s / l00
    s = a30
    l30 = s / l00
    s = a40
    l40 = s / l00
    s = a50
    l50 = s / l00
    s = a11
    s -= l10 * l10
    if not s > 0.0:
        return False
    l11 = math.sqrt(s)
    s = a21
    s -= l20 * l10
    l21 = s / l11
    s = a31
    s -= l30 * l10
    l31 = s / l11
    s = a41
    s -= l40 * l10
    l41 = s / l11
    s = a51
    s -= l50 * l10
    l51 = s / l11
    s = a22
    s -= l20 * l20
    s -= l21 * l21
    if not s > 0.0:
        return False
    l22 = math.sqrt(s)
    s = a32
    s -= l30 * l20
    s -= l31 * l21
    l32 = s / l22
    s = a42
    s -= l40 * l20
    s -= l41 * l21
    l42 = s / l22
    s = a52
    s -= l50 * l20
    s -= l51 * l21
    l52 = s / l22
    s = a33
    s -= l30 * l30
    s -= l31 * l31
    s -= l32 * l32
    if not s > 0.0:
        return False
    l33 = math.sqrt(s)
    s = a43
    s -= l40 * l30
    s -= l41 * l31
    s -= l42 * l32
    l43 = s / l33
    s = a53
    s -= l50 * l30
    s -= l51 * l31
    s -= l52 * l32
    l53 = s / l33
    s = a44
    s -= l40 * l40
    s -= l41 * l41
    s -= l42 * l42
    s -= l43 * l43
    if not s > 0.0:
        return False
    l44 = math.sqrt(s)
    s = a54
    s -= l50 * l40
    s -= l51 * l41
    s -= l52 * l42
    s -= l53 * l43
    l54 = s / l44
    s = a55
    s -= l50 * l50
    s -= l51 * l51
    s -= l52 * l52
    s -= l53 * l53
    s -= l54 * l54
    if not s > 0.0:
        return False
    l55 = math.sqrt(s)
    s = b[0]
    x0 = s / l00
    s = b[1]
    s -= l10 * x0
    x1 = s / l11
    s = b[2]
    s -= l20 * x0
    s -= l21 * x1
    x2 = s / l22
    s = b[3]
    s -= l30 * x0
    s -= l31 * x1
    s -= l32 * x2
    x3 = s / l33
    s = b[4]
    s -= l40 * x0
    s -= l41 * x1
    s -= l42 * x2
    s -= l43 * x3
    x4 = s / l44
    s = b[5]
    s -= l50 * x0
    s -= l51 * x1
    s -= l52 * x2
    s -= l53 * x3
    s -= l54 * x4
    x5 = s / l55
    s = x5
    z5 = s / l55
    s = x4
    s -= l54 * z5
    z4 = s / l44
    s = x3
    s -= l43 * z4
    s -= l53 * z5
    z3 = s / l33
    s = x2
    s -= l32 * z3
    s -= l42 * z4
    s -= l52 * z5
    z2 = s / l22
    s = x1
    s -= l21 * z2
    s -= l31 * z3
    s -= l41 * z4
    s -= l51 * z5
    z1 = s / l11
    s = x0
    s -= l10 * z1
    s -= l20 * z2
    s -= l30 * z3
    s -= l40 * z4
    s -= l50 * z5
    z0 = s / l00
    b[0] = z0
    b[1] = z1
    b[2] = z2
    b[3] = z3
    b[4] = z4
    b[5] = z5
    return True


@njit(cache=True, _nrt=False)
def _lm_step_pose(J, e, dof, lam, w, weighted, A, y, g, dx, have_gram=False):
    """:func:`_lm_step` for the rows ``[0, 1, 2, 3, 4, 5]`` and ``dof >= 6`` (its m x m form),
    the same operations in the same order; ``weighted`` False when every ``w`` is 1 (the
    multiplications by it, exact, are left out). ``A`` is left holding the Gram matrix
    ``J W J^T`` without the damping; ``have_gram``: it already holds the unweighted one of
    this ``J`` (a step rejected, tried again with more damping), not computed again."""
    for j in range(dof):
        s = 0.0
        for r in range(6):
            s += J[r, j] * e[r]
        g[j] = s * w[j] if weighted else s
    if weighted:
        for a_ in range(6):
            for b_ in range(a_ + 1):
                s = 0.0
                for j in range(dof):
                    s += J[a_, j] * J[b_, j] * w[j]
                A[a_, b_] = s
                A[b_, a_] = s
    elif not have_gram:
        # the 21 sums side by side (each over the columns in order, from 0.0)
        s00 = 0.0
        s10 = s11 = 0.0
        s20 = s21 = s22 = 0.0
        s30 = s31 = s32 = s33 = 0.0
        s40 = s41 = s42 = s43 = s44 = 0.0
        s50 = s51 = s52 = s53 = s54 = s55 = 0.0
        for j in range(dof):
            j0 = J[0, j]
            j1 = J[1, j]
            j2 = J[2, j]
            j3 = J[3, j]
            j4 = J[4, j]
            j5 = J[5, j]
            s00 += j0 * j0
            s10 += j1 * j0
            s11 += j1 * j1
            s20 += j2 * j0
            s21 += j2 * j1
            s22 += j2 * j2
            s30 += j3 * j0
            s31 += j3 * j1
            s32 += j3 * j2
            s33 += j3 * j3
            s40 += j4 * j0
            s41 += j4 * j1
            s42 += j4 * j2
            s43 += j4 * j3
            s44 += j4 * j4
            s50 += j5 * j0
            s51 += j5 * j1
            s52 += j5 * j2
            s53 += j5 * j3
            s54 += j5 * j4
            s55 += j5 * j5
        A[0, 0] = s00
        A[1, 0] = s10
        A[0, 1] = s10
        A[1, 1] = s11
        A[2, 0] = s20
        A[0, 2] = s20
        A[2, 1] = s21
        A[1, 2] = s21
        A[2, 2] = s22
        A[3, 0] = s30
        A[0, 3] = s30
        A[3, 1] = s31
        A[1, 3] = s31
        A[3, 2] = s32
        A[2, 3] = s32
        A[3, 3] = s33
        A[4, 0] = s40
        A[0, 4] = s40
        A[4, 1] = s41
        A[1, 4] = s41
        A[4, 2] = s42
        A[2, 4] = s42
        A[4, 3] = s43
        A[3, 4] = s43
        A[4, 4] = s44
        A[5, 0] = s50
        A[0, 5] = s50
        A[5, 1] = s51
        A[1, 5] = s51
        A[5, 2] = s52
        A[2, 5] = s52
        A[5, 3] = s53
        A[3, 5] = s53
        A[5, 4] = s54
        A[4, 5] = s54
        A[5, 5] = s55
    for a_ in range(6):
        y[a_] = e[a_]
    if not _chol_solve6(A, y, lam):
        return False
    for j in range(dof):
        s = 0.0
        for r in range(6):
            s += J[r, j] * y[r]
        dx[j] = s * w[j] if weighted else s
    return True


@njit(cache=True, _nrt=False)
def ik_pose(model, Tt, q_start, max_iter, tol_pos, tol_rot, q_out, ws):
    """:func:`ik_solve_one` for the rows ``[0, 1, 2, 3, 4, 5]`` (a full pose) and at least 6
    free joints (the design penalty's IK), with the same floating-point operations in the same
    order, so the same bits and the same returns; the caller checks that it applies
    (:func:`ik_pose_applies`). Cheaper per iteration: the rows are known (no indirection, the
    m x m normal equations of a fixed size), the column weights are multiplied in only once a
    joint is held, and the Jacobian of a trial posture is computed only when the step is
    accepted and the IK goes on (a rejected trial, or the last accepted one, needs none)."""
    n = model.params.shape[0]
    q_min = model.lo
    q_max = model.hi
    free = model.free
    prism = model.prismatic
    dof = q_start.shape[0]
    F = ws.F
    T = ws.T
    J = ws.J
    Rerr = ws.Rerr
    e = ws.e
    en = ws.en
    q = ws.q
    qn = ws.qn
    dx = ws.dx
    g = ws.g
    A = ws.A
    y = ws.y
    w = ws.w
    for j in range(dof):
        q[j] = project_joint(q_start[j], q_min[j], q_max[j], prism[free[j]])
    frames_into(model, q, F)
    tool_into(F[n], model.tool, T)
    jacobian_into(F, model, T, J)
    pose_error_into(Tt, T, True, Rerr, e)
    pe = math.sqrt(0.0 + e[0] * e[0] + e[1] * e[1] + e[2] * e[2])
    re = math.sqrt(0.0 + e[3] * e[3] + e[4] * e[4] + e[5] * e[5])
    cost = 0.5 * (pe * pe + re * re)
    dmax = 0.0
    for j in range(dof):
        s = 0.0
        for r in range(6):
            s += J[r, j] ** 2
        dmax = max(dmax, s)
    lam = 1e-3 * max(dmax, 1e-12)
    nu = 2.0
    it = 0
    stall_window = STALL_WINDOW
    next_check = stall_window
    cost_check = cost
    success = pe <= tol_pos and re <= tol_rot
    status = IK_MAX_ITER
    need_jac = False   # F and T hold q's frames, J does not yet hold its Jacobian
    gram = False       # A holds the unweighted Gram matrix of J
    while not success and it < max_iter:
        if need_jac:
            jacobian_into(F, model, T, J)
            need_jac = False
            gram = False
        for j in range(dof):
            w[j] = 1.0
        weighted = False
        for _pass in range(4):
            ok = _lm_step_pose(J, e, dof, lam, w, weighted, A, y, g, dx, gram and not weighted)
            gram = not weighted
            if not ok:
                break
            changed = False
            for j in range(dof):
                if (w[j] == 1.0 and (q[j] == q_min[j] or q[j] == q_max[j])
                        and project_joint(q[j] + dx[j], q_min[j], q_max[j],
                                          prism[free[j]]) == q[j]):
                    w[j] = 0.0
                    changed = True
            if not changed:
                break
            weighted = True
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
            qn[j] = project_joint(q[j] + dx[j], q_min[j], q_max[j], prism[free[j]])
            step += (qn[j] - q[j]) ** 2
            qnorm += q[j] * q[j]
        pred *= 0.5
        if step <= 1e-30 * (qnorm + 1e-30):
            status = IK_NO_STEP
            break
        frames_into(model, qn, F)
        tool_into(F[n], model.tool, T)
        pose_error_into(Tt, T, True, Rerr, en)
        pen = math.sqrt(0.0 + en[0] * en[0] + en[1] * en[1] + en[2] * en[2])
        ren = math.sqrt(0.0 + en[3] * en[3] + en[4] * en[4] + en[5] * en[5])
        cost_n = 0.5 * (pen * pen + ren * ren)
        it += 1
        if cost_n < cost:
            rho = (cost - cost_n) / pred if pred > 0.0 else 1.0
            q, qn = qn, q
            e, en = en, e
            pe = pen
            re = ren
            cost = cost_n
            t = 2.0 * rho - 1.0
            lam *= max(1.0 / 3.0, 1.0 - t * t * t)
            nu = 2.0
            success = pe <= tol_pos and re <= tol_rot
            need_jac = True
        else:
            lam *= nu
            nu *= 2.0
            if lam > 1e16 * max(dmax, 1e-12):
                status = IK_DAMPING
                break
        if stall_window > 0 and it >= next_check:
            if cost > (1.0 - STALL_DROP) * cost_check:
                status = IK_STALLED
                break
            cost_check = cost
            next_check = it + stall_window
    if success:
        status = IK_CONVERGED
    for j in range(dof):
        v = q[j]
        if math.isinf(q_min[j]) and math.isinf(q_max[j]) and not prism[free[j]]:
            v = (v + math.pi) % (2.0 * math.pi) - math.pi
        q_out[j] = v
    return success, pe, re, it, status


@njit(cache=True, _nrt=False, inline="always")
def ik_pose_applies(rows, dof):
    """Whether :func:`ik_pose` is :func:`ik_solve_one` for these task rows and free joints."""
    if rows.shape[0] != 6 or dof < 6:
        return False
    for r in range(6):
        if rows[r] != r:
            return False
    return True


@njit(cache=True, _nrt=False, inline="always")
def ik_solve_fast(model, Tt, q_start, rows, max_iter, tol_pos, tol_rot, q_out, ws):
    """:func:`ik_solve_one` (same arguments, same bits and returns), by :func:`ik_pose` where
    that applies (a full pose, at least 6 free joints)."""
    if ik_pose_applies(rows, q_start.shape[0]):
        return ik_pose(model, Tt, q_start, max_iter, tol_pos, tol_rot, q_out, ws)
    return ik_solve_one(model, Tt, q_start, rows, max_iter, tol_pos, tol_rot, q_out, ws)
