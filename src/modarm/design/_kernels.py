"""numba kernel of the configuration penalty P_conf (paper Eqs. 3-5) for one assembly.

One call evaluates every task point of one assembly: for each point it runs the limit-aware
Levenberg-Marquardt IK of :mod:`modarm.kinematics._kernels` from ``S`` starts, scores every
final posture with the four requirement terms (:func:`posture_terms`), stops at the first
posture with zero penalty, and otherwise improves the best reached postures on the posture
penalty itself (:func:`refine_posture`: steps along the self-motion, i.e. the null space of
the pose Jacobian, down the gradient of the obstacle and isotropy terms, each followed by an
IK correction back onto the pose). The readable NumPy reference of the terms is
:func:`modarm.design.penalty.posture_terms_ref`; the tests compare the two.

Inputs are three values besides the outputs: the chain's
:class:`~modarm.kinematics.model.KernelModel` (no joint locked here; ``lo``/``hi`` are the
joint limits), a :class:`PenaltyProblem` (the skeleton ``anchor_idx (P,)``/``anchor_local
(P, 3)`` of :func:`modarm.assembly.skeleton_anchors`, the boxes and the task's tolerances) and
an :class:`Effort` (how hard each point is searched). Scratch space is one
:class:`PostureWork` per call (:func:`posture_work`).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba.core import types
from numba.extending import overload

from modarm._jit import njit
from modarm.geometry._kernels import (
    _absmax3,
    _all_finite,
    _box_scale,
    _pair_penetration,
    _to_local,
    skeleton_penetration_posture,  # noqa: F401 (the reference of skeleton_penetration)
)
from modarm.kinematics._kernels import (
    frames_from_into,
    frames_into,
    ik_pose,
    ik_solve_fast,
    ik_work,
    jacobian_into,
    pose_error_into,
    posture_into,
    project_joint,
    rotation_log_into,
    tool_into,
)
from modarm.kinematics.manipulability import isotropy6, isotropy_one, scale_into, sigma_ratio_one
from modarm.design._body_kernels import physical_active, physical_terms, physical_work


class PenaltyProblem(NamedTuple):
    """The task side of the posture penalty for one assembly (floats and int64 arrays only).

    ``anchor_idx`` (P,) int64 and ``anchor_local`` (P, 3): the skeleton points (frame index,
    point in that frame); ``boxes_T`` (B, 4, 4), ``boxes_half`` (B, 3): the obstacles;
    ``radius``, ``rtol`` (touch tolerance), ``tol_pos``, ``tol_rot``, ``char_length``,
    ``mi_min`` floats; ``measure`` int (0 isotropy, 1 sigma ratio).

    Each task point k's tolerance (:class:`modarm.design.penalty.PointTolerances`):
    ``nominal`` (K, 4, 4) its nominal pose; ``tol_mode[k]`` 0: the spherical form with
    ``tol_sph[k] = (position, angle)``; 1: the box of bounds ``tol_proj[k, i]`` (projection
    index, -1 unused), ``tol_lo``, ``tol_hi``, measured in ``tol_frame[k, i]`` (0 nominal,
    1 world, 2 the named frame of world rotation ``tol_R[k, i]``); ``ik_rows[k, :ik_nrows[k]]``
    the IK rows of point k.
    """

    anchor_idx: np.ndarray
    anchor_local: np.ndarray
    boxes_T: np.ndarray
    boxes_half: np.ndarray
    radius: float
    rtol: float
    tol_pos: float
    tol_rot: float
    char_length: float
    mi_min: float
    measure: int
    nominal: np.ndarray
    tol_mode: np.ndarray
    tol_sph: np.ndarray
    tol_proj: np.ndarray
    tol_lo: np.ndarray
    tol_hi: np.ndarray
    tol_frame: np.ndarray
    tol_R: np.ndarray
    ik_rows: np.ndarray
    ik_nrows: np.ndarray
    body: tuple


class SphereTolerances(NamedTuple):
    """``PenaltyProblem.tol_mode`` of a problem whose every point has the spherical form and
    an IK of the full pose (the paper's tasks), for an assembly of at least 6 joints; ``mode``
    the original (K,) zeros. A type of its own, like
    :class:`~modarm.design._body_kernels.NoBody`: the kernels that take it compile no
    tolerance-box code (:func:`box_excess`, its projections) and only the full-pose IK
    (:func:`~modarm.kinematics._kernels.ik_pose`, not the general ``ik_solve_one``).
    :func:`lean_problem` sets it."""

    mode: np.ndarray


class IsotropyMeasure(NamedTuple):
    """``PenaltyProblem.measure`` of a problem that asks for the isotropy (``measure`` 0):
    the kernels that take it compile no sigma-ratio code (an eigenvalue solver).
    :func:`lean_problem` sets it."""

    measure: int


def lean_problem(prob, n: int):
    """``prob`` (a :class:`PenaltyProblem`) for an assembly of ``n`` joints, with
    :class:`SphereTolerances` and :class:`IsotropyMeasure` when both apply (the paper's
    tasks: spherical tolerances, the isotropy, IK rows of the full pose at every point, at
    least 6 joints), else ``prob`` itself: the same penalty, bit for bit, from kernels that
    compile only what the problem uses. Both or neither, so that the kernels have two
    variants, not four."""
    if (isinstance(prob.measure, IsotropyMeasure) or prob.measure != 0
            or prob.tol_mode.any() or n < 6 or not _pose_rows(prob)):
        return prob
    return prob._replace(measure=IsotropyMeasure(0), tol_mode=SphereTolerances(prob.tol_mode))


def _pose_rows(prob) -> bool:
    """Whether every point's IK rows are the full pose, ``[0, 1, 2, 3, 4, 5]``."""
    rows = prob.ik_rows
    return bool((prob.ik_nrows == 6).all() and rows.shape[1] >= 6
                and (rows[:, :6] == np.arange(6)).all())


def ik_task(mode, model, Tt, q_start, rows, max_iter, tol_pos, tol_rot, q_out, ws):
    """The penalty's IK of a task point (:func:`~modarm.kinematics._kernels.ik_solve_one`'s
    arguments and returns; the same bits): ``mode`` is ``prob.tol_mode``; from a kernel, a
    :class:`SphereTolerances` compiles the full-pose IK alone."""
    return ik_solve_fast(model, Tt, q_start, rows, max_iter, tol_pos, tol_rot, q_out, ws)


@overload(ik_task, inline="always", jit_options={"cache": False})
def _ik_task(mode, model, Tt, q_start, rows, max_iter, tol_pos, tol_rot, q_out, ws):
    if _is(mode, SphereTolerances):
        def pose(mode, model, Tt, q_start, rows, max_iter, tol_pos, tol_rot, q_out, ws):
            return ik_pose(model, Tt, q_start, max_iter, tol_pos, tol_rot, q_out, ws)
        return pose
    return lambda mode, model, Tt, q_start, rows, max_iter, tol_pos, tol_rot, q_out, ws: \
        ik_solve_fast(model, Tt, q_start, rows, max_iter, tol_pos, tol_rot, q_out, ws)


def _is(ty, cls) -> bool:
    return isinstance(ty, types.BaseNamedTuple) and ty.instance_class is cls


class Effort(NamedTuple):
    """How hard P_conf searches a point (:class:`modarm.design.penalty.Settings`).

    The first ``n_base`` starts always run; the others only at a point whose best posture
    penalty is in ``(0, close)``; IK runs ``max_iter`` iterations to ``ik_tol``; the
    ``n_refine`` best reached postures are refined for ``refine_iter`` iterations, each IK
    correction back onto the pose running ``refine_ik_iter`` iterations; a refinement stops
    once its step has shrunk below ``refine_min_step`` (radians; 1e-4 in the reference
    penalty: about nine failed steps in a row from the first one, 0.3).
    """

    n_base: int
    close: float
    max_iter: int
    ik_tol: float
    n_refine: int
    refine_iter: int
    refine_ik_iter: int
    refine_min_step: float


class PostureWork(NamedTuple):
    """Scratch of :func:`posture_terms`: frames ``F`` (n+1, 4, 4), tool pose ``T`` (4, 4),
    Jacobians ``J``, ``Jc`` (6, n), ``Rerr`` (3, 3), pose error ``e`` (6,), skeleton points
    ``pts`` (P, 3), the physical terms' scratch ``bw``
    (:class:`~modarm.design._body_kernels.BodyWork`)."""

    F: np.ndarray
    T: np.ndarray
    J: np.ndarray
    Jc: np.ndarray
    Rerr: np.ndarray
    e: np.ndarray
    pts: np.ndarray
    bw: tuple


@njit(cache=True)
def posture_work(n, P, body):
    """A :class:`PostureWork` for n joints, P skeleton points and the assembly's
    :class:`~modarm.design._body_kernels.BodyProblem` ``body``."""
    return PostureWork(np.empty((n + 1, 4, 4)), np.empty((4, 4)), np.empty((6, n)),
                       np.empty((6, n)), np.empty((3, 3)), np.empty(6), np.empty((P, 3)),
                       physical_work(body, n, body.tau_limit.shape[0]))


#: indices of the requirement terms in a breakdown row (DESIGN.md's four, then issue 14's
#: self-collision and joint torque; both 0 where the task and kit do not ask for them)
REACH, LIMITS, OBSTACLES, ISOTROPY, SELF, TORQUE = 0, 1, 2, 3, 4, 5
#: the number of terms (and of raw values) per posture
N_TERMS = 6


@njit(cache=True, _nrt=False)
def _measure(model, J, Jc, char_length, measure):
    """Isotropy measure of the 6 x n Jacobian scaled by the characteristic length."""
    scale_into(model, J, Jc, char_length)
    if measure == 0:
        return isotropy_one(Jc)
    return sigma_ratio_one(Jc)


def measure_of(measure, model, J, Jc, char_length):
    """:func:`_measure` of the problem's ``measure``: from a kernel, an
    :class:`IsotropyMeasure` compiles the isotropy alone."""
    if isinstance(measure, IsotropyMeasure):
        measure = measure.measure
    return _measure(model, J, Jc, char_length, measure)


@overload(measure_of, jit_options={"cache": False})
def _measure_of(measure, model, J, Jc, char_length):
    if _is(measure, IsotropyMeasure):
        def isotropy(measure, model, J, Jc, char_length):
            scale_into(model, J, Jc, char_length)
            return isotropy6(Jc)
        return isotropy
    return lambda measure, model, J, Jc, char_length: _measure(model, J, Jc, char_length,
                                                               measure)


@njit(cache=True, _nrt=False)
def _projection(p, R, t, Rerr, v):
    """Projection ``p`` (index into PROJECTION_NAMES) of the deviation ``(R, t)``; ``v`` (6,)
    scratch (its rotation vector lands in ``v[3:6]``)."""
    x, y, z = t[0], t[1] + 0.0, t[2]
    if p < 3:
        return t[p]
    if p == 3 or p == 4:
        r = math.sqrt(x * x + y * y)
        if p == 3:
            return r
        if not r > 0.0:
            return 0.0
        phi = math.acos(min(1.0, max(-1.0, x / r)))
        return phi if y >= 0.0 else -phi
    if p < 8:
        r = math.sqrt(x * x + y * y + z * z)
        if p == 5:
            return r
        if not r > 0.0:
            return 0.0
        if p == 6:
            return math.acos(min(1.0, max(-1.0, z / r)))
        return math.atan2(y, x)
    for i in range(3):
        for j in range(3):
            Rerr[i, j] = R[i, j]
    rotation_log_into(Rerr, v, 3)
    if p < 11:
        return v[3 + p - 8]
    return math.sqrt(v[3] * v[3] + v[4] * v[4] + v[5] * v[5])


@njit(cache=True, _nrt=True)
def box_excess(prob, k, T, Rerr):
    """Point k's tolerance-box excess of the tool pose ``T`` (4, 4) (see
    :func:`modarm.task.tolerance.tolerance_excess`, the NumPy reference): ``sum over bounds
    of max(0, lo - v, v - hi)``, angle projections times ``char_length``."""
    D = prob.nominal[k]
    Rn = np.empty((3, 3))       # delta = D^-1 T, in the nominal frame
    tn = np.empty(3)
    Rw = np.empty((3, 3))       # in world axes: R_T R_D^T, p_T - p_D
    tw = np.empty(3)
    Rf = np.empty((3, 3))
    tf = np.empty(3)
    v = np.empty(6)
    for i in range(3):
        tw[i] = T[i, 3] - D[i, 3]
    for i in range(3):
        tn[i] = D[0, i] * tw[0] + D[1, i] * tw[1] + D[2, i] * tw[2]
        for j in range(3):
            Rn[i, j] = D[0, i] * T[0, j] + D[1, i] * T[1, j] + D[2, i] * T[2, j]
            Rw[i, j] = T[i, 0] * D[j, 0] + T[i, 1] * D[j, 1] + T[i, 2] * D[j, 2]
    total = 0.0
    for b in range(prob.tol_proj.shape[1]):
        p = prob.tol_proj[k, b]
        if p < 0:
            break
        f = prob.tol_frame[k, b]
        if f == 0:
            val = _projection(p, Rn, tn, Rerr, v)
        elif f == 1:
            val = _projection(p, Rw, tw, Rerr, v)
        else:
            F = prob.tol_R[k, b]          # R_F^T (world deviation) R_F
            for i in range(3):
                tf[i] = F[0, i] * tw[0] + F[1, i] * tw[1] + F[2, i] * tw[2]
            for i in range(3):
                for j in range(3):
                    s = 0.0
                    for a in range(3):
                        for c in range(3):
                            s += F[a, i] * Rw[a, c] * F[c, j]
                    Rf[i, j] = s
            val = _projection(p, Rf, tf, Rerr, v)
        ex = max(0.0, max(prob.tol_lo[k, b] - val, val - prob.tol_hi[k, b]))
        total += ex if p < 3 or p == 3 or p == 5 else prob.char_length * ex
    return total


@njit(cache=True, _nrt=False)
def _sphere_excess(prob, point, pe, re):
    """The spherical reach term of task ``point`` (position and rotation errors ``pe``,
    ``re``): how far they exceed its tolerances, the rotation in length units."""
    return (max(0.0, pe - prob.tol_sph[point, 0])
            + prob.char_length * max(0.0, re - prob.tol_sph[point, 1]))


def reach_term(mode, prob, point, T, Rerr, pe, re):
    """The reach term of task ``point`` at tool pose ``T`` (position and rotation errors
    ``pe``, ``re`` from its nominal pose): the spherical form, or its tolerance box
    (:func:`box_excess`, ``Rerr`` (3, 3) scratch). ``mode`` is ``prob.tol_mode``: from a
    kernel, a :class:`SphereTolerances` compiles the spherical form alone."""
    if isinstance(mode, SphereTolerances) or mode[point] == 0:
        return _sphere_excess(prob, point, pe, re)
    return box_excess(prob, point, T, Rerr)


@overload(reach_term, jit_options={"cache": False})
def _reach_term(mode, prob, point, T, Rerr, pe, re):
    # not cached on its own (numba's cache would not see edits of box_excess's callees in
    # other files); the kernels that call it are
    if _is(mode, SphereTolerances):
        def sphere(mode, prob, point, T, Rerr, pe, re):
            return _sphere_excess(prob, point, pe, re)
        return sphere

    def either(mode, prob, point, T, Rerr, pe, re):
        if mode[point] == 0:
            return _sphere_excess(prob, point, pe, re)
        return box_excess(prob, point, T, Rerr)
    return either


@njit(cache=True, _nrt=False)
def posture_terms(model, prob, point, q, ws, terms, raw):
    """The four requirement terms of one posture ``q`` (n,) at task ``point`` into ``terms``.

    ``terms`` (6,): reach, limits, obstacles, isotropy, self-collision, torque (see :mod:`modarm.design.penalty` for
    the formulas; the reach term is the point's: the spherical form or its tolerance box);
    ``raw`` (4,): position error and rotation error (rad) from the nominal pose, isotropy
    measure, penetration depth. ``ws`` is a :class:`PostureWork`. Returns the sum.
    """
    F = ws.F
    posture_into(model, q, F, ws.T, ws.J)
    e = ws.e
    pose_error_into(prob.nominal[point], ws.T, True, ws.Rerr, e)
    pe = math.sqrt(e[0] * e[0] + e[1] * e[1] + e[2] * e[2])
    re = math.sqrt(e[3] * e[3] + e[4] * e[4] + e[5] * e[5])
    terms[REACH] = reach_term(prob.tol_mode, prob, point, ws.T, ws.Rerr, pe, re)
    _other_terms(model, prob, q, ws, terms, raw)
    raw[0] = pe
    raw[1] = re
    return terms[0] + terms[1] + terms[2] + terms[3] + terms[4] + terms[5]


@njit(cache=True, _nrt=False)
def _beyond(x, y, z, lo0, lo1, lo2, hi0, hi1, hi2):
    """Bit mask of the faces of a world box ``[lo, hi]`` that the point lies beyond."""
    m = 0
    if x > hi0:
        m |= 1
    elif x < lo0:
        m |= 2
    if y > hi1:
        m |= 4
    elif y < lo1:
        m |= 8
    if z > hi2:
        m |= 16
    elif z < lo2:
        m |= 32
    return m


@njit(cache=True, _nrt=False)
def skeleton_penetration(points, boxes_T, boxes_half, radius, rtol):
    """:func:`modarm.geometry._kernels.skeleton_penetration_posture` (the same bits), with
    the pairs that cannot touch skipped before their box coordinates are computed.

    A segment whose two end points lie beyond the same face of the box's world bounding box
    grown by ``radius`` and a margin (``1e-8`` of the coordinate scale, far above rounding) is
    farther than ``radius`` from the box: the reference adds exactly 0.0 for it, so skipping it
    leaves the running sum, summed in the same order over the other pairs, unchanged.
    """
    P = points.shape[0]
    if not _all_finite(points):
        return math.nan
    total = 0.0
    if P < 2:
        return total
    amax = 0.0
    for k in range(P):
        amax = max(amax, _absmax3(points[k, 0], points[k, 1], points[k, 2]))
    for b in range(boxes_T.shape[0]):
        T = boxes_T[b]
        h0 = boxes_half[b, 0]
        h1 = boxes_half[b, 1]
        h2 = boxes_half[b, 2]
        bscale = _box_scale(T, boxes_half[b])
        bscale = max(bscale, radius)
        grow = radius + 1e-8 * (1.0 + bscale + amax)
        e0 = abs(T[0, 0]) * h0 + abs(T[0, 1]) * h1 + abs(T[0, 2]) * h2 + grow
        e1 = abs(T[1, 0]) * h0 + abs(T[1, 1]) * h1 + abs(T[1, 2]) * h2 + grow
        e2 = abs(T[2, 0]) * h0 + abs(T[2, 1]) * h1 + abs(T[2, 2]) * h2 + grow
        lo0, hi0 = T[0, 3] - e0, T[0, 3] + e0
        lo1, hi1 = T[1, 3] - e1, T[1, 3] + e1
        lo2, hi2 = T[2, 3] - e2, T[2, 3] + e2
        m_prev = _beyond(points[0, 0], points[0, 1], points[0, 2], lo0, lo1, lo2, hi0, hi1, hi2)
        have_prev = False
        px = py = pz = pn = 0.0
        for k in range(1, P):
            m_k = _beyond(points[k, 0], points[k, 1], points[k, 2], lo0, lo1, lo2, hi0, hi1,
                          hi2)
            if m_prev & m_k:
                m_prev = m_k
                have_prev = False
                continue
            if not have_prev:
                px, py, pz = _to_local(T, points[k - 1, 0], points[k - 1, 1], points[k - 1, 2])
                pn = _absmax3(points[k - 1, 0], points[k - 1, 1], points[k - 1, 2])
            x, y, z = _to_local(T, points[k, 0], points[k, 1], points[k, 2])
            n = _absmax3(points[k, 0], points[k, 1], points[k, 2])
            scale = bscale
            scale = max(scale, pn)
            scale = max(scale, n)
            total += _pair_penetration(px, py, pz, x, y, z, h0, h1, h2, radius, rtol * scale)
            px, py, pz, pn = x, y, z, n
            have_prev = True
            m_prev = m_k
    return total


@njit(cache=True, _nrt=False)
def _other_terms(model, prob, q, ws, terms, raw):
    """Every term but the reach one of the posture ``q`` whose frames ``ws.F`` and Jacobian
    ``ws.J`` are computed: limits, obstacles, isotropy, self-collision, torque into ``terms``,
    ``raw[2:6]``."""
    F = ws.F
    q_min = model.lo
    q_max = model.hi
    lim = 0.0
    for j in range(q.shape[0]):
        if q[j] < q_min[j]:
            lim += q_min[j] - q[j]
        elif q[j] > q_max[j]:
            lim += q[j] - q_max[j]
    terms[LIMITS] = lim
    body = prob.body
    slf = 0.0
    tq = 0.0
    ratio = 0.0
    pen = 0.0
    skeleton = True
    if physical_active(body):
        physical_terms(body, F, ws.bw)
        out = ws.bw.out
        slf = out[1]
        tq = out[2]
        ratio = out[3]
        if body.collide != 0:
            skeleton = False
            pen = out[0]
    if skeleton:
        anchor_idx = prob.anchor_idx
        anchor_local = prob.anchor_local
        pts = ws.pts
        for k in range(anchor_idx.shape[0]):
            Fk = F[anchor_idx[k]]
            x = anchor_local[k, 0]
            y = anchor_local[k, 1]
            z = anchor_local[k, 2]
            for r in range(3):
                pts[k, r] = Fk[r, 0] * x + Fk[r, 1] * y + Fk[r, 2] * z + Fk[r, 3]
        pen = skeleton_penetration(pts, prob.boxes_T, prob.boxes_half, prob.radius, prob.rtol)
    terms[OBSTACLES] = pen
    terms[SELF] = slf
    terms[TORQUE] = tq
    mi = measure_of(prob.measure, model, ws.J, ws.Jc, prob.char_length)
    terms[ISOTROPY] = max(0.0, prob.mi_min - mi)
    raw[2] = mi
    raw[3] = pen
    raw[4] = slf
    raw[5] = ratio


@njit(cache=True, _nrt=False)
def _other_from(model, prob, q, ws, i0, k0, terms, raw):
    """:func:`_other` of posture ``q`` whose frames ``0 .. i0`` are already in ``ws.F``
    (``k0`` free joints before joint ``i0``): the refinement's gradient, which needs neither
    the reach term nor the frames a perturbation of joint ``i0`` leaves alone. The same bits
    as :func:`posture_terms` followed by :func:`_other`."""
    F = ws.F
    frames_from_into(model, q, F, i0, k0)
    tool_into(F[F.shape[0] - 1], model.tool, ws.T)
    jacobian_into(F, model, ws.T, ws.J)
    _other_terms(model, prob, q, ws, terms, raw)
    return _other(terms)


@njit(cache=True, _nrt=False)
def _other(terms):
    return terms[LIMITS] + terms[OBSTACLES] + terms[ISOTROPY] + terms[SELF] + terms[TORQUE]


@njit(cache=True)
def refine_posture(model, prob, point, Tt, rows, ik_tol, ik_iter, q, iters, ws, iw, terms,
                   raw, min_step=1e-4):
    """Improve a reached posture ``q`` (n,) in place on the posture penalty; returns it.

    Each iteration: the forward-difference gradient ``g`` of limits + obstacles + isotropy,
    projected on the null space of the pose Jacobian (``N g = g - J^T (J J^T + mu I)^-1 J g``),
    a step of length ``step`` along ``-N g / |N g|`` (projected on the limits), then IK back
    onto the pose from there; the step is kept when the posture penalty decreased (and grows),
    else it shrinks. Stops at zero, after ``iters`` iterations or when the step is below
    ``min_step`` (each failed step multiplies it by 0.4, from 0.3 at the start); a failed
    step leaves ``q`` as it was, so the next iteration reuses its gradient (the very bits a
    recomputation gives: the gradient is a function of ``q`` alone). The projection after a
    failed step uses the Jacobian of that failed trial (``ws.J``, which its
    :func:`posture_terms` overwrote), not of ``q``: part of the penalty's definition. Using
    ``q``'s instead made the Fig. 4 search worse (seeds 1-20: median 1,126 evaluations
    against 700, max 4,527 against 3,016, `benchmarks/design.py`). The IK
    correction runs ``ik_iter`` iterations to ``ik_tol``.
    ``terms``/``raw`` describe ``q`` on return; ``ws`` is a :class:`PostureWork`, ``iw`` an
    :class:`~modarm.kinematics._kernels.IKWork`.
    """
    n = q.shape[0]
    q_min = model.lo
    q_max = model.hi
    g = np.empty(n)
    qt = np.empty(n)
    qc = np.empty(n)
    tt = np.empty(N_TERMS)
    rt = np.empty(N_TERMS)
    A = np.empty((6, 6))
    y = np.empty(6)
    Jg = np.empty((6, n))
    J = ws.J
    cur = posture_terms(model, prob, point, q, ws, terms, raw)
    step = 0.3
    h = 1e-6
    g_q = np.empty(n)       # the gradient at q, kept while a step is rejected (q unchanged)
    have_g = False
    for it in range(iters):
        if cur <= 0.0:
            break
        for r in range(6):
            for j in range(n):
                Jg[r, j] = J[r, j]
        if not have_g:
            base_other = _other(terms)
            # one joint perturbed at a time, last joint first: perturbing joint j leaves
            # frames 0 .. free[j] alone, so the kinematics resumes there (frames of q once)
            frames_into(model, q, ws.F)
            for i in range(n):
                qt[i] = q[i]
            for j in range(n - 1, -1, -1):
                qt[j] = q[j] + h if q[j] + h <= q_max[j] else q[j] - h
                o = _other_from(model, prob, qt, ws, model.free[j], j, tt, rt)
                g_q[j] = (o - base_other) / (qt[j] - q[j])
                qt[j] = q[j]
            have_g = True
        for j in range(n):
            g[j] = g_q[j]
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
            qt[j] = project_joint(q[j] - step * g[j] / gn, q_min[j], q_max[j],
                                  model.prismatic[model.free[j]])
        ik_task(prob.tol_mode, model, Tt, qt, rows, ik_iter, ik_tol, ik_tol, qc, iw)
        new = posture_terms(model, prob, point, qc, ws, tt, rt)
        if new < cur:
            for j in range(n):
                q[j] = qc[j]
            cur = new
            step = min(step * 1.5, 1.0)
            have_g = False
        else:
            step *= 0.4
            if step < min_step:
                break
    # leave terms/raw describing q
    cur = posture_terms(model, prob, point, q, ws, terms, raw)
    return cur


#: numba's quicksort: partitions of this many elements or fewer are insertion-sorted
_SMALL_SORT = 15


@njit(cache=True, _nrt=True)
def _argsort(a):
    """``np.argsort(a)`` of a float64 vector, the very permutation numba's quicksort gives,
    ties and NaNs included (its median-of-three partition above 16 elements, insertion sort
    below, NaNs last), written as one kernel: numba's own is a tree of six small kernels whose
    compile costs about 5 % of a first design. ``tests/design/test_argsort.py`` compares the
    two on arrays full of ties."""
    N = a.shape[0]
    R = np.empty(N, dtype=np.int64)
    for i in range(N):
        R[i] = i
    if N < 2:
        return R
    stack = np.empty((100, 2), dtype=np.int64)
    stack[0, 0] = 0
    stack[0, 1] = N - 1
    n = 1
    while n > 0:
        n -= 1
        low = stack[n, 0]
        high = stack[n, 1]
        while high - low >= _SMALL_SORT:
            # partition around the median of {low, mid, high}
            mid = (low + high) >> 1
            if _lt(a[R[mid]], a[R[low]]):
                R[low], R[mid] = R[mid], R[low]
            if _lt(a[R[high]], a[R[mid]]):
                R[high], R[mid] = R[mid], R[high]
            if _lt(a[R[mid]], a[R[low]]):
                R[low], R[mid] = R[mid], R[low]
            pivot = a[R[mid]]
            R[high], R[mid] = R[mid], R[high]
            i = low
            j = high - 1
            while True:
                while i < high and _lt(a[R[i]], pivot):
                    i += 1
                while j >= low and _lt(pivot, a[R[j]]):
                    j -= 1
                if i >= j:
                    break
                R[i], R[j] = R[j], R[i]
                i += 1
                j -= 1
            R[i], R[high] = R[high], R[i]
            # the larger side waits on the stack
            if high - i > i - low:
                if high > i:
                    stack[n, 0] = i + 1
                    stack[n, 1] = high
                    n += 1
                high = i - 1
            else:
                if i > low:
                    stack[n, 0] = low
                    stack[n, 1] = i - 1
                    n += 1
                low = i + 1
        for i in range(low + 1, high + 1):
            k = R[i]
            v = a[k]
            j = i
            while j > low and _lt(v, a[R[j - 1]]):
                R[j] = R[j - 1]
                j -= 1
            R[j] = k
    return R


@njit(cache=True, _nrt=False, inline="always")
def _lt(x, y):
    """numba's (and NumPy's) sort order of floats: NaNs last."""
    return x < y or (math.isnan(y) and not math.isnan(x))


def conf_penalty(model, prob, targets, unit_starts, effort, bound, out_terms, out_raw, out_q):
    """:func:`conf_penalty_kernel` of :func:`lean_problem` ``(prob)``: a command compiles
    only the terms its task uses (the paper's tasks: no tolerance boxes, the isotropy)."""
    return conf_penalty_kernel(model, lean_problem(prob, model.params.shape[0]), targets,
                               unit_starts, effort, bound, out_terms, out_raw, out_q)


@njit(cache=True)
def conf_penalty_kernel(model, prob, targets, unit_starts, effort, bound, out_terms, out_raw,
                        out_q):
    """P_conf of one assembly: ``sum over points of min over postures of P_post``.

    Parameters
    ----------
    model : KernelModel
        The assembly's chain (no joint locked; ``lo``/``hi`` its joint limits).
    prob : PenaltyProblem
        Skeleton, boxes and tolerances.
    targets : (K, 4, 4)
        The poses the IK aims at (the task points' nominal poses, or the deepest point of a
        tolerance box that excludes its nominal pose); the IK of point k matches the rows
        ``prob.ik_rows[k, :prob.ik_nrows[k]]``.
    unit_starts : (S, n)
        IK starts in the unit cube, mapped onto each joint's range (``[-pi, pi]`` for an
        unlimited revolute joint; a prismatic joint must have finite limits); the same for
        every assembly so that the penalty is a function of the assembly alone.
    effort : Effort
        ``n_base``, ``close``: the first ``n_base`` starts are always run; the others only
        at a point whose best posture penalty after them is still positive but below
        ``close`` (effort where a solution is near); ``max_iter``, ``ik_tol``: IK iterations
        per start and its (tight) tolerance; ``n_refine``, ``refine_iter``: how many of the
        best reached postures per point are refined and for how many iterations.
    bound : float
        Stop after the first point at which the partial sum reaches ``bound`` (``inf``: never).
    out_terms (K, 4), out_raw (K, 4), out_q (K, n) : per point breakdown, raw values and best
        posture (module joint values).

    Returns
    -------
    (total, complete) : (float, bool)
        ``complete`` False when stopped at ``bound`` (then ``total`` is a lower bound and the
        rows of points not evaluated are NaN).
    """
    n = model.params.shape[0]
    q_min = model.lo
    q_max = model.hi
    K = targets.shape[0]
    S = unit_starts.shape[0]
    P = prob.anchor_idx.shape[0]
    n_base = effort.n_base
    close = effort.close
    max_iter = effort.max_iter
    ik_tol = effort.ik_tol
    n_refine = effort.n_refine
    refine_iter = effort.refine_iter
    ws = posture_work(n, P, prob.body)
    iw = ik_work(n, n)
    terms = np.empty(N_TERMS)
    raw = np.empty(N_TERMS)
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
        for c in range(N_TERMS):
            out_terms[k, c] = np.nan
            out_raw[k, c] = np.nan
        for j in range(n):
            out_q[k, j] = np.nan
    total = 0.0
    qbest = np.empty(n)
    for k in range(K):
        Tt = targets[k]
        rows = prob.ik_rows[k, :prob.ik_nrows[k]]
        best = np.inf
        nst = 0
        s0 = 0
        s1 = min(n_base, S)
        while True:
            for s in range(s0, s1):
                for j in range(n):
                    q0[j] = lo[j] + unit_starts[s, j] * width[j]
                ik_task(prob.tol_mode, model, Tt, q0, rows, max_iter, ik_tol, ik_tol, qs[s],
                        iw)
                p = posture_terms(model, prob, k, qs[s], ws, terms, raw)
                ps[s] = p
                reached[s] = terms[REACH] == 0.0
                nst = s + 1
                if p < best:
                    best = p
                    for c in range(N_TERMS):
                        out_terms[k, c] = terms[c]
                        out_raw[k, c] = raw[c]
                    for j in range(n):
                        out_q[k, j] = qs[s, j]
                if p == 0.0:
                    break
            if best > 0.0 and n_refine > 0:
                order = _argsort(ps[s0:nst]) + s0
                done = 0
                for oi in range(nst - s0):
                    s = order[oi]
                    if not reached[s]:
                        continue
                    for j in range(n):
                        qbest[j] = qs[s, j]
                    p = refine_posture(model, prob, k, Tt, rows, ik_tol, effort.refine_ik_iter,
                                       qbest, refine_iter, ws, iw, terms, raw,
                                       effort.refine_min_step)
                    if p < best:
                        best = p
                        for c in range(N_TERMS):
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
