"""Fault tolerance as a design requirement: the fifth penalty term (paper Secs. 3-5).

A design is **k-fault tolerant for the task** when at every task point, for every set ``J``
of k joints and every frozen angle ``theta_J`` of the sampled set, the k-reduced order
derivative (ROD: the chain with ``J`` locked at ``theta_J``, :meth:`DHChain.lock`) has a
posture that reaches the point's pose within the task's tolerances, inside the joint limits
and without entering an obstacle. Isotropy is not required after a failure.

Frozen angles (``mode``):

* ``"general"`` (Secs. 3-4): any angle within the joint's range ``[q_min, q_max]``
  (``n_angles`` equally spaced samples, ends included; the whole circle for an unlimited joint);
* ``"task"`` (Sec. 5's weaker requirement for a point task): any angle the fault-free motion
  passes through. The robot visits the task points in file order in the postures the design
  chose, moving in straight joint-space lines between consecutive ones, and repeats the task;
  joint ``j`` then passes through exactly the interval ``[min_p q_pj, max_p q_pj]`` over the
  chosen postures ``q_p`` (a connected path through all of them covers their hull and no more),
  so that interval is sampled. For k >= 2 the product of the joints' intervals is used (a
  superset of the pairs the path visits: conservative).

The term (lengths in the task's unit)::

    P_ft = sum over points p of  (1 / |F|) sum over failures f = (J, theta_J) in F of
           min(cap, P_reach(q_f) + P_obs(q_f))

``q_f`` the best ROD posture found (so ``P_lim(q_f) = 0``: the IK keeps free joints in their
ranges and frozen angles are in range by construction), ``P_reach``/``P_obs`` the design's
terms (:mod:`modarm.design.penalty`). A point whose fault-free posture does not reach the pose
scores ``cap`` (no ROD posture to continue from). ``P_ft`` is zero exactly when every sampled
failure is survived.

Speed: one numba call per assembly solves every ROD and frozen angle of every point. The
angles of a joint are swept outwards from the fault-free posture's angle, each ROD IK starting
from the neighbouring angle's solution (continuation); only when that fails do the fault-free posture and then
``n_starts`` fixed starts run. With a finite ``bound`` the sweep stops as soon as the partial sum reaches it
(the annealer's early rejection).

Confirmation: a zero ``P_ft`` on the search grid is necessary, not sufficient;
:func:`confirm` re-checks with a dense grid (5 degree steps by default) and many starts, and,
in general mode, with the independent :func:`modarm.faults.workspace.check_points` (ft-check's
machinery, reachability only).

The readable NumPy reference of one failure's score is :func:`rod_score_ref`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from itertools import combinations, product

import numpy as np
from numba import njit

from modarm.design.penalty import memo_bounded
from modarm.errors import RequestError
from modarm.geometry._kernels import skeleton_penetration_posture
from modarm.geometry.boxes import TOUCH_RTOL, skeleton_penetration
from modarm.geometry.rotations import rotation_error
from modarm.kinematics._kernels import (
    alpha_trig,
    frames_into,
    ik_solve_one,
    jacobian_into,
    pose_error_into,
    tool_into,
)
from modarm.kinematics.dh import DHChain
from modarm.kinematics.reference import fk_frames_ref

MODES = ("general", "task")
#: seed of the fixed fallback IK starts (the term is a function of the assembly alone)
FT_SEED = 20261


@dataclass(frozen=True)
class FTSettings:
    """How the fifth term samples failures (part of its definition).

    n_angles
        Frozen angle samples per joint in the search (ends of the range included).
    n_starts
        Fixed fallback IK starts of a failure whose continuation start fails.
    max_iter
        LM iterations per start.
    cap
        Score of one unsurvived failure at most (length units).
    dense_angles, dense_starts
        The confirmation's grid and starts (:func:`confirm`).
    """

    n_angles: int = 9
    n_starts: int = 8
    max_iter: int = 60
    cap: float = 1.0
    dense_angles: int = 61
    dense_starts: int = 24


def check_mode(mode: str) -> str:
    """Validate a fault tolerance mode."""
    if mode not in MODES:
        raise RequestError(f"fault tolerance mode: expected one of {', '.join(MODES)}, got {mode!r}")
    return mode


def fault_joint_sets(n: int, order: int) -> np.ndarray:
    """Every k-subset of the n joints, shape (C(n, k), k), int64."""
    if not 0 < order < n:
        raise RequestError(f"fault tolerance order k={order} is impossible for a chain with "
                           f"{n} joints (need 0 < k < {n})")
    return np.array(list(combinations(range(n), order)), dtype=np.int64).reshape(-1, order)


def _axis(lo: float, hi: float, n_angles: int) -> np.ndarray:
    if not (math.isfinite(lo) and math.isfinite(hi)) or hi - lo >= 2 * math.pi:
        return -math.pi + 2 * math.pi * np.arange(n_angles) / n_angles
    return np.linspace(lo, hi, n_angles)


def frozen_angles(chain: DHChain, sets: np.ndarray, n_angles: int, mode: str = "general",
                  postures=None) -> np.ndarray:
    """The sampled frozen angles of every joint set (see the module docstring for ``mode``).

    Parameters
    ----------
    chain : DHChain
    sets : ndarray of int, shape (F, k)
    n_angles : int
        Samples per joint.
    mode : {"general", "task"}
    postures : ndarray, shape (K, n), optional
        The fault-free postures at the task points (radians; required for "task"; rows with
        NaN are ignored).

    Returns
    -------
    ndarray, shape (F, n_angles ** k, k)
        Radians, per set in product order.
    """
    check_mode(mode)
    if n_angles < 1:
        raise RequestError(f"frozen angle samples: expected at least 1, got {n_angles}")
    lo_hi = []
    for j in range(chain.n):
        axis = _axis(float(chain.q_min[j]), float(chain.q_max[j]), n_angles)
        if mode == "task":
            if postures is None:
                raise RequestError("task-specific fault tolerance needs the fault-free postures")
            col = np.asarray(postures, dtype=float)[:, j]
            col = col[np.isfinite(col)]
            if col.size:
                axis = np.linspace(col.min(), col.max(), n_angles)
        lo_hi.append(axis)
    F, k = sets.shape
    out = np.empty((F, n_angles ** k, k))
    for f in range(F):
        axes = [lo_hi[int(j)] for j in sets[f]]
        out[f] = np.array(list(product(*axes)), dtype=float).reshape(-1, k)
    return out


# ---------------------------------------------------------------------------------------
# NumPy reference of one failure's score


def rod_score_ref(chain: DHChain, anchors, target, joints, angles, q_free, tol_pos: float,
                  tol_rot: float, char_length: float, boxes_T, boxes_half,
                  radius: float = 0.0) -> tuple[float, float, float]:
    """``(P_reach + P_obs, P_reach, P_obs)`` of the ROD posture ``q_free`` (plain NumPy).

    Parameters
    ----------
    chain : DHChain
        The fault-free chain (no joint locked).
    anchors : (frame_index (P,), local_points (P, 3))
        The skeleton (:func:`modarm.assembly.skeleton_anchors`).
    target : ndarray, shape (4, 4)
    joints, angles : the frozen joints (k,) and their angles (k,), radians.
    q_free : ndarray, shape (n - k,)
        The free joints' angles of the ROD posture.
    """
    rod = chain.lock(list(joints), angles)
    F = fk_frames_ref(rod, np.asarray(q_free, dtype=float))
    T = F[-1] @ rod.n_T_tool
    pe = float(np.linalg.norm(target[:3, 3] - T[:3, 3]))
    re = float(rotation_error(target[:3, :3], T[:3, :3]))
    reach = max(0.0, pe - tol_pos) + char_length * max(0.0, re - tol_rot)
    idx, local = anchors
    pts = np.einsum("kij,kj->ki", F[idx, :3, :3], local) + F[idx, :3, 3]
    obs = float(skeleton_penetration(pts, boxes_T, boxes_half, radius)) if len(boxes_T) else 0.0
    return reach + obs, reach, obs


# ---------------------------------------------------------------------------------------
# the kernel


@njit(cache=True)
def _score(params, ca, sa, locked, locked_q, base, tool, anchor_idx, anchor_local, Tt,
           boxes_T, boxes_half, radius, rtol, tol_pos, tol_rot, char_length, q, F, T, Rerr,
           e, pts, raw):
    """Reach + obstacle score of one ROD posture q (dof,); raw = (pos err, rot err, depth)."""
    n = params.shape[0]
    frames_into(params, ca, sa, locked, locked_q, base, q, F)
    tool_into(F[n], tool, T)
    pose_error_into(Tt, T, True, Rerr, e)
    pe = math.sqrt(e[0] * e[0] + e[1] * e[1] + e[2] * e[2])
    re = math.sqrt(e[3] * e[3] + e[4] * e[4] + e[5] * e[5])
    reach = max(0.0, pe - tol_pos) + char_length * max(0.0, re - tol_rot)
    pen = 0.0
    if boxes_T.shape[0] > 0:
        for k in range(anchor_idx.shape[0]):
            Fk = F[anchor_idx[k]]
            x = anchor_local[k, 0]
            y = anchor_local[k, 1]
            z = anchor_local[k, 2]
            for r in range(3):
                pts[k, r] = Fk[r, 0] * x + Fk[r, 1] * y + Fk[r, 2] * z + Fk[r, 3]
        pen = skeleton_penetration_posture(pts, boxes_T, boxes_half, radius, rtol)
        if math.isnan(pen):
            pen = 1e3
    raw[0] = pe
    raw[1] = re
    raw[2] = pen
    return reach + pen


@njit(cache=True)
def _sigma_min(F, locked, T, J, char_length):
    """Smallest singular value of the ROD's 6 x dof Jacobian, position rows / char_length."""
    jacobian_into(F, locked, T, J)
    Jc = J.copy()
    for r in range(3):
        for c in range(J.shape[1]):
            Jc[r, c] = J[r, c] / char_length
    if J.shape[1] < 6:
        return 0.0
    ev = np.linalg.eigvalsh(Jc @ Jc.T)
    return math.sqrt(max(ev[0], 0.0))


@njit(cache=True)
def ft_kernel(params, q_min, q_max, base, tool, anchor_idx, anchor_local, targets, boxes_T,
              boxes_half, radius, rtol, tol_pos, tol_rot, char_length, postures, reached,
              sets, angles, unit_starts, max_iter, cap, bound, detail, out_point,
              out_worst_set, out_worst_angles, out_worst_score, out_margin, out_q):
    """The fifth term of one assembly (see the module docstring).

    Parameters
    ----------
    params, q_min, q_max, base, tool : the fault-free chain's kernel arrays (n joints).
    anchor_idx (P,), anchor_local (P, 3) : the skeleton.
    targets : (K, 4, 4)
    postures : (K, n) fault-free postures; reached (K,) bool: they reach their pose.
    sets : (F, k) int64 joint sets; angles : (F, A, k) frozen angles per set.
    unit_starts : (S, n) fallback starts in the unit cube (first n - k columns used).
    bound : stop once the partial sum reaches it (inf: never).
    detail : also compute the margin (smallest ROD sigma_min over survived failures).
    out_point (K,) : per point term (NaN where not evaluated).
    out_worst_set (K,) int64, out_worst_angles (K, k), out_worst_score (K,), out_margin (K,),
    out_q (K, n - k) : per point the worst failure (largest score; when all survived, the one
        with the smallest sigma_min if ``detail``), its score, the margin (sigma_min when all
        survived, else minus the worst score) and the ROD posture of the worst failure.

    Returns
    -------
    (total, complete)
    """
    n = params.shape[0]
    K = targets.shape[0]
    Fn = sets.shape[0]
    A = angles.shape[1]
    k = sets.shape[1]
    dof = n - k
    S = unit_starts.shape[0]
    P = anchor_idx.shape[0]
    ca, sa = alpha_trig(params)
    rows = np.arange(6)
    F = np.empty((n + 1, 4, 4))
    T = np.empty((4, 4))
    J = np.empty((6, dof))
    Rerr = np.empty((3, 3))
    e = np.empty(6)
    pts = np.empty((max(P, 1), 3))
    raw = np.empty(3)
    locked = np.zeros(n, dtype=np.bool_)
    locked_q = np.zeros(n)
    lo = np.empty(dof)
    hi = np.empty(dof)
    q0 = np.empty(dof)
    qt = np.empty(dof)
    qb = np.empty(dof)
    sols = np.empty((A, dof))
    okA = np.empty(A, dtype=np.bool_)
    order = np.empty(A, dtype=np.int64)
    warm = np.empty(A, dtype=np.int64)
    ik_tp = 0.1 * tol_pos
    ik_tr = 0.1 * tol_rot
    nfail = Fn * A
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
            m = 0
            for i in range(n):
                if not locked[i]:
                    lo[m] = q_min[i]
                    hi[m] = q_max[i]
                    m += 1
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
                ik_solve_one(params, ca, sa, locked, locked_q, base, tool, lo, hi, Tt, q0,
                             rows, max_iter, ik_tp, ik_tr, qb)
                best = _score(params, ca, sa, locked, locked_q, base, tool, anchor_idx,
                              anchor_local, Tt, boxes_T, boxes_half, radius, rtol, tol_pos,
                              tol_rot, char_length, qb, F, T, Rerr, e, pts, raw)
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
                    ik_solve_one(params, ca, sa, locked, locked_q, base, tool, lo, hi, Tt,
                                 q0, rows, max_iter, ik_tp, ik_tr, qt)
                    v = _score(params, ca, sa, locked, locked_q, base, tool, anchor_idx,
                               anchor_local, Tt, boxes_T, boxes_half, radius, rtol, tol_pos,
                               tol_rot, char_length, qt, F, T, Rerr, e, pts, raw)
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
                        _score(params, ca, sa, locked, locked_q, base, tool, anchor_idx,
                               anchor_local, Tt, boxes_T, boxes_half, radius, rtol, tol_pos,
                               tol_rot, char_length, qb, F, T, Rerr, e, pts, raw)
                        sg = _sigma_min(F, locked, T, J, char_length)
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


# ---------------------------------------------------------------------------------------
# Python entry points


@dataclass(frozen=True)
class FTTerm:
    """The fifth term of one assembly with its breakdown.

    Attributes
    ----------
    total : float
        P_ft (a lower bound when ``complete`` is False).
    complete : bool
    point : ndarray, shape (K,)
        Per point term.
    worst_joints : ndarray of int, shape (K, k)
        Per point the worst failure's frozen joints (0-based; -1 when not evaluated).
    worst_angles : ndarray, shape (K, k)
        Its frozen angles (radians).
    worst_score : ndarray, shape (K,)
        Its score (0 when survived).
    margin : ndarray, shape (K,)
        ``sigma_min`` of the ROD Jacobian (position rows / L_c) at the worst survived failure
        when every failure is survived (distance from an internal singularity, Sec. 5), else
        minus the worst score; NaN when not computed.
    worst_q : ndarray, shape (K, n - k)
        The ROD posture of the worst failure (free joints).
    order, mode, n_angles : the requirement checked.
    """

    total: float
    complete: bool
    point: np.ndarray
    worst_joints: np.ndarray
    worst_angles: np.ndarray
    worst_score: np.ndarray
    margin: np.ndarray
    worst_q: np.ndarray
    order: int
    mode: str
    n_angles: int
    extra: dict = field(default_factory=dict)

    @property
    def fault_tolerant(self) -> np.ndarray:
        """Per point: every sampled failure survived, shape (K,) bool."""
        return self.complete_points & (self.point == 0.0)

    @property
    def complete_points(self) -> np.ndarray:
        return np.isfinite(self.point)

    def failures(self) -> list[str]:
        """One phrase per point that does not survive a sampled failure (points from 1)."""
        out = []
        for p in range(self.point.shape[0]):
            if self.point[p] > 0.0:
                js = self.worst_joints[p]
                if js.size and js[0] >= 0:
                    what = ", ".join(f"joint {j + 1} frozen at {math.degrees(a):.1f} deg"
                                     for j, a in zip(js, self.worst_angles[p]))
                else:
                    what = "the fault-free posture does not reach the point"
                out.append(f"point {p + 1}: fault tolerance ({what}; penalty {self.point[p]:.3g})")
        return out


def _unit_starts(n: int, S: int) -> np.ndarray:
    return np.random.default_rng([FT_SEED, n]).random((max(S, 0), n))


def ft_penalty(chain: DHChain, anchors, problem, postures, reached, order: int,
               mode: str = "general", settings: FTSettings | None = None, *,
               bound: float = math.inf, detail: bool = False, n_angles: int | None = None,
               n_starts: int | None = None) -> FTTerm:
    """The fifth penalty term of one assembly (module docstring).

    Parameters
    ----------
    chain : DHChain
        The assembly's fault-free chain (nothing locked).
    anchors : (frame_index (P,) int, local_points (P, 3))
    problem : modarm.design.penalty.Problem
        Targets, boxes, tolerances of the task.
    postures : ndarray, shape (K, n)
        Fault-free postures per task point (warm starts; define the angles in "task" mode).
    reached : ndarray of bool, shape (K,)
        The fault-free posture reaches the point's pose.
    order : int
        k >= 1.
    mode : {"general", "task"}
    settings : FTSettings
    bound : float
        Early stop (the result is then a lower bound, ``complete`` False).
    detail : bool
        Compute the margins.
    n_angles, n_starts : override the settings (the dense confirmation).

    Returns
    -------
    FTTerm
    """
    st = settings or FTSettings()
    check_mode(mode)
    n = chain.n
    sets = fault_joint_sets(n, int(order))
    A = int(n_angles or st.n_angles)
    postures = np.ascontiguousarray(postures, dtype=float).reshape(-1, n)
    reached = np.ascontiguousarray(reached, dtype=np.bool_)
    angles = np.ascontiguousarray(frozen_angles(chain, sets, A, mode,
                                                postures[reached] if mode == "task" else None))
    S = int(st.n_starts if n_starts is None else n_starts)
    total, complete, out_point, ws, wa, wsc, mg, wq = _run_ft_kernel(
        chain, anchors, problem, postures, reached, sets, angles, S, st.max_iter, st.cap,
        bound, detail)
    wj = np.where(ws[:, None] >= 0, sets[np.maximum(ws, 0)], -1)
    return FTTerm(total=float(total), complete=bool(complete), point=out_point,
                  worst_joints=wj, worst_angles=wa, worst_score=wsc, margin=mg, worst_q=wq,
                  order=int(order), mode=mode, n_angles=A)


def _run_ft_kernel(chain, anchors, problem, postures, reached, sets, angles, n_starts,
                   max_iter, cap, bound, detail):
    """Call :func:`ft_kernel` for one chain and problem with fresh output buffers.

    Returns ``(total, complete, point, worst_set, worst_angles, worst_score, margin,
    worst_q)``, the outputs sized (K,), (K,), (K, k), (K,), (K,), (K, n - k).
    """
    n = chain.n
    k = sets.shape[1]
    Kp = problem.targets.shape[0]
    out_point = np.empty(Kp)
    ws = np.empty(Kp, dtype=np.int64)
    wa = np.empty((Kp, k))
    wsc = np.empty(Kp)
    mg = np.empty(Kp)
    wq = np.empty((Kp, n - k))
    idx, local = anchors
    pr = problem
    total, complete = ft_kernel(
        chain.params(), np.ascontiguousarray(chain.q_min, dtype=float),
        np.ascontiguousarray(chain.q_max, dtype=float),
        np.ascontiguousarray(chain.world_T_base, dtype=float),
        np.ascontiguousarray(chain.n_T_tool, dtype=float),
        np.ascontiguousarray(idx, dtype=np.int64), np.ascontiguousarray(local, dtype=float),
        pr.targets, pr.boxes_T, pr.boxes_half, pr.radius, TOUCH_RTOL, pr.tol_pos, pr.tol_rot,
        pr.char_length, postures, reached, sets, angles, _unit_starts(n, n_starts),
        int(max_iter), float(cap), float(bound), bool(detail), out_point, ws, wa, wsc, mg, wq)
    return total, complete, out_point, ws, wa, wsc, mg, wq


def breakdown_reached(breakdown) -> np.ndarray:
    """Which fault-free postures of a :class:`~modarm.design.penalty.Breakdown` reach their
    pose (reachability term zero), shape (K,) bool."""
    t = np.asarray(breakdown.terms)[:, 0]
    return np.isfinite(t) & (t == 0.0) & np.all(np.isfinite(breakdown.q), axis=1)


def task_ft_penalty(task, assembly, breakdown=None, settings: FTSettings | None = None,
                    **kw) -> FTTerm:
    """:func:`ft_penalty` of an assembly for a task, from the task's fault tolerance options.

    ``breakdown`` is the fault-free :class:`~modarm.design.penalty.Breakdown` (computed if
    None); keywords go to :func:`ft_penalty`.
    """
    from modarm.design.penalty import PenaltyModel

    o = task.options
    if o.fault_tolerance < 1:
        raise RequestError(f"{task.source}: the task asks for no fault tolerance "
                           "(options.fault_tolerance = 0)")
    model = PenaltyModel(task)
    chain, anchors = model.compiled(assembly)
    bd = breakdown if breakdown is not None else model.breakdown(assembly)
    return ft_penalty(chain, anchors, model.problem, bd.q, breakdown_reached(bd),
                      o.fault_tolerance, o.fault_tolerance_mode, settings, **kw)


@dataclass(frozen=True)
class Confirmation:
    """Outcome of :func:`confirm`: the dense re-check of a design's fault tolerance.

    Attributes
    ----------
    fault_tolerant : bool
        Every point survives every densely sampled failure (and, in general mode, the
        independent ft-check agrees).
    dense : FTTerm
        The fifth term on the dense grid (reach + obstacles of the ROD postures).
    ft_check : FaultCheck or None
        :func:`modarm.faults.workspace.check_points` with joint limits (general mode).
    """

    fault_tolerant: bool
    dense: FTTerm
    ft_check: object = None


def confirm(task, assembly, breakdown=None, settings: FTSettings | None = None, *,
            independent: bool = True) -> Confirmation:
    """Dense confirmation of a design's fault tolerance before it is called a solution.

    The fifth term on ``settings.dense_angles`` frozen angles per joint with
    ``settings.dense_starts`` fallback starts, and in general mode also ft-check's
    :func:`~modarm.faults.workspace.check_points` (pose space, joint limits on, its default
    5 degree grid and refinement near failures; reachability only, with its own random starts).
    """
    st = settings or FTSettings()
    dense = task_ft_penalty(task, assembly, breakdown, st, detail=True,
                            n_angles=st.dense_angles, n_starts=st.dense_starts)
    ok = bool(dense.complete and dense.total == 0.0)
    fc = None
    if independent and task.options.fault_tolerance_mode == "general":
        from modarm.design.penalty import PenaltyModel
        from modarm.faults.workspace import check_points

        model = PenaltyModel(task)
        fc = check_points(model.chain(assembly), model.problem.targets,
                          task.options.fault_tolerance, space="pose", joint_limits=True,
                          tol_pos=0.1 * task.options.tolerance_position,
                          tol_rot=0.1 * task.options.tolerance_angle)
        ok = ok and bool(np.all(fc.fault_tolerant))
    return Confirmation(fault_tolerant=ok, dense=dense, ft_check=fc)


# ---------------------------------------------------------------------------------------
# P_conf with the fifth term


class FTPenaltyModel:
    """P_conf plus the fifth term, cached by assembly (wraps :class:`PenaltyModel`).

    ``P = P_conf + P_ft`` with P_ft on the search grid (``settings.n_angles``); computed only
    when P_conf itself is complete (an early-stopped P_conf is already a bound). When that sum
    is zero, the design is confirmed (:func:`confirm`) before zero is returned: a dense miss
    replaces P_ft by the dense term, an ft-check miss by ``tolerance_position`` (so a design
    is a solution exactly when the dense checks agree).

    Same interface as :class:`PenaltyModel` (``__call__(assembly, bound)``, ``breakdown``,
    ``evaluations``, ``_cache``, ``_bounds``, ``chain``, ``compiled``); :meth:`ft_term` gives
    the fifth term's breakdown of an evaluated assembly.
    """

    def __init__(self, task, settings=None, ft_settings: FTSettings | None = None,
                 confirm_solutions: bool = True):
        from modarm.design.penalty import PenaltyModel, Settings

        o = task.options
        if o.fault_tolerance < 1:
            raise RequestError(f"{task.source}: FTPenaltyModel needs options.fault_tolerance >= 1")
        check_mode(o.fault_tolerance_mode)
        self.task = task
        self.base = PenaltyModel(task, settings or Settings())
        self.settings = self.base.settings
        self.problem = self.base.problem
        self.ft_settings = ft_settings or FTSettings()
        self.confirm_solutions = confirm_solutions
        self.order = int(o.fault_tolerance)
        self.mode = o.fault_tolerance_mode
        self._cache: dict = {}
        self._bounds: dict = {}
        self._ft: dict = {}
        self._confirmed: dict = {}
        self._compiled: dict = {}

    @property
    def evaluations(self) -> int:
        return self.base.evaluations

    def chain(self, assembly) -> DHChain:
        return self.base.chain(assembly)

    def compiled(self, assembly):
        if assembly not in self._compiled:
            self._compiled[assembly] = self.base.compiled(assembly)
        return self._compiled[assembly]

    def _full(self, assembly, bound: float):
        """(P_conf + P_ft or a lower bound >= ``bound``, its Breakdown or None if stopped
        early): the ``evaluate`` of :func:`~modarm.design.penalty.memo_bounded`."""
        from dataclasses import replace as dc_replace

        b = self.base
        if assembly in b._cache:  # only the fifth term is (re)computed: still an evaluation
            bd = b._cache[assembly]
            done = True
            total = bd.total
            b.evaluations += 1
        else:
            total = b(assembly, bound)
            done = assembly in b._cache
            bd = b._cache.get(assembly)
        if not done:
            return total, None
        chain, anchors = self.compiled(assembly)
        if self.order >= chain.n:
            tot = total + self.ft_settings.cap * self.problem.targets.shape[0]
            return tot, dc_replace(bd, total=tot)
        ft = ft_penalty(chain, anchors, self.problem, bd.q, breakdown_reached(bd), self.order,
                        self.mode, self.ft_settings, bound=bound - total, detail=False)
        tot = total + ft.total
        if not ft.complete:
            return tot, None
        if tot == 0.0 and self.confirm_solutions:
            c = confirm(self.task, assembly, bd, self.ft_settings)
            self._confirmed[assembly] = c
            ft = c.dense
            if not c.fault_tolerant:
                tot = ft.total if ft.total > 0.0 else float(self.task.options.tolerance_position)
        self._ft[assembly] = ft
        return tot, dc_replace(bd, total=tot)

    def __call__(self, assembly, bound: float = math.inf) -> float:
        return memo_bounded(self, assembly, bound, self._full)

    def breakdown(self, assembly):
        """The :class:`~modarm.design.penalty.Breakdown` with ``total`` = P_conf + P_ft."""
        if assembly not in self._cache:
            _, self._cache[assembly] = self._full(assembly, math.inf)
        return self._cache[assembly]

    def ft_term(self, assembly, detail: bool = True) -> FTTerm:
        """The fifth term of an assembly with margins (the dense one for a confirmed design)."""
        c = self._confirmed.get(assembly)
        if c is not None:
            return c.dense
        bd = self.breakdown(assembly)
        chain, anchors = self.compiled(assembly)
        return ft_penalty(chain, anchors, self.problem, bd.q, breakdown_reached(bd),
                          self.order, self.mode, self.ft_settings, detail=detail)


def failure_postures(chain: DHChain, anchors, problem, postures, joints, angles,
                     n_starts: int = 24, max_iter: int = 60):
    """The best ROD posture at every task point for one failure (for pictures and reports).

    Parameters
    ----------
    chain : DHChain
        Fault-free chain.
    anchors, problem : as :func:`ft_penalty`.
    postures : ndarray, shape (K, n)
        Fault-free postures (the continuation starts).
    joints : sequence of int, length k
        Frozen joints, 0-based.
    angles : sequence of float, length k
        Their angles, radians.

    Returns
    -------
    q : ndarray, shape (K, n)
        Full postures (the frozen joints at their angles).
    score : ndarray, shape (K,)
        Reach + obstacle score of each (0: the failure is survived there; capped at 1e6).
    """
    n = chain.n
    joints = [int(j) for j in np.atleast_1d(joints)]
    angles = np.asarray(angles, dtype=float).reshape(len(joints))
    if not joints or len(set(joints)) != len(joints) or min(joints) < 0 or max(joints) >= n:
        raise RequestError(f"failure: expected distinct joints in 1..{n}, got "
                           f"{[j + 1 for j in joints]}")
    sets = np.array([joints], dtype=np.int64)
    ang = angles.reshape(1, 1, -1).copy()
    Kp = problem.targets.shape[0]
    post = np.ascontiguousarray(postures, dtype=float).reshape(Kp, n)
    post = np.where(np.isfinite(post), post, 0.0)
    _, _, out_point, _, _, _, _, wq = _run_ft_kernel(
        chain, anchors, problem, post, np.ones(Kp, dtype=np.bool_), sets, ang, n_starts,
        max_iter, 1e6, math.inf, False)
    free = [i for i in range(n) if i not in joints]
    q = np.empty((Kp, n))
    q[:, joints] = angles
    q[:, free] = wq
    return q, out_point


def ft_summary(term: FTTerm, confirmed: bool) -> dict:
    """The design result's ``fault_tolerance`` record (JSON-ready; joints 1-based, degrees).

    ``achieved`` is the order asked when every sampled failure is survived and the dense
    checks confirmed it (``confirmed``), else 0; per point: ``fault_tolerant``, the term's
    ``penalty``, the ``worst_failure`` (``joints``, ``angles_deg``) with its ``score`` and the
    ``margin`` (sigma_min of the worst survived ROD's Jacobian, or minus the worst score).
    """
    ok = bool(confirmed and term.complete and term.total == 0.0)
    points = []
    for p in range(term.point.shape[0]):
        js = term.worst_joints[p]
        ang = term.worst_angles[p]
        valid = bool(js.size and js[0] >= 0)
        points.append({
            "point": p + 1,
            "fault_tolerant": bool(term.point[p] == 0.0),
            "penalty": _f(term.point[p]),
            "worst_failure": ({"joints": [int(j) + 1 for j in js],
                               "angles_deg": [_f(math.degrees(a)) for a in ang]}
                              if valid else None),
            "score": _f(term.worst_score[p]),
            "margin": _f(term.margin[p]),
        })
    return {"order": int(term.order), "mode": term.mode, "achieved": int(term.order) if ok else 0,
            "confirmed": ok, "n_angles": int(term.n_angles), "penalty": _f(term.total),
            "points": points}


def _f(x) -> float | None:
    x = float(x)
    return x if math.isfinite(x) else None
