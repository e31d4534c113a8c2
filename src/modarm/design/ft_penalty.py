"""Fault tolerance as a design requirement: the fifth penalty term (paper Secs. 3-5).

A design is **k-fault tolerant for the task** when at every task point, for every set ``J``
of k joints and every frozen angle ``theta_J`` of the sampled set, the k-reduced order
derivative (ROD: the chain with ``J`` locked at ``theta_J``, :meth:`DHChain.lock`) has a
posture that reaches the point's pose within its tolerance (the point's own: spherical or a
CoBRA-style tolerance box, as in the fault-free term), inside the joint limits
and without entering an obstacle. Isotropy is not required after a failure.

Frozen angles (``mode``):

* ``"general"`` (Secs. 3-4): any angle within the joint's range ``[q_min, q_max]``
  (``n_angles`` equally spaced samples, ends included; the whole circle for an unlimited
  revolute joint; a frozen prismatic joint is a failure too, frozen anywhere along its stroke,
  which must be finite);
* ``"task"`` (Sec. 5's weaker requirement for a point task): any angle the fault-free motion
  passes through. The robot visits the task points in file order in the postures the design
  chose, moving in straight joint-space lines between consecutive ones, and repeats the task;
  joint ``j`` then passes through exactly the interval ``[min_p q_pj, max_p q_pj]`` over the
  chosen postures ``q_p`` (a connected path through all of them covers their hull and no more),
  so that interval is sampled. For k >= 2 the product of the joints' intervals is used (a
  superset of the pairs the path visits: conservative).

The term (lengths in the task's unit)::

    P_ft = sum over points p of  (1 / |F|) sum over failures f = (J, theta_J) in F of
           min(cap, P_reach(q_f) + P_obs(q_f) + P_margin(q_f))

    P_margin(q) = max(0, sigma_req - sigma_min(J_c(q)))

``q_f`` the best ROD posture found (so ``P_lim(q_f) = 0``: the IK keeps free joints in their
ranges and frozen angles are in range by construction), ``P_reach``/``P_obs`` the design's
terms (:mod:`modarm.design.penalty`). ``P_margin`` is the margin requirement
(``options.fault_tolerance_margin``, ``modarm design --ft-margin``; 0 by default, and then the
term is the one without it, bit for bit): ``J_c`` the ROD's 6 x (n - k) Jacobian with its
position rows divided by the characteristic length (the normalisation of the ``margin`` this
term reports and of the certified margin of :mod:`modarm.faults.certify`); like the isotropy
term (Eq. 5) it is zero when the margin is met and grows in proportion to the shortfall, so a
ROD posture counts as surviving only when it reaches with ``sigma_min >= sigma_req``. A point
whose fault-free posture does not reach the pose scores ``cap`` (no ROD posture to continue
from). ``P_ft`` is zero exactly when every sampled failure is survived.

Speed: one numba call per assembly solves every ROD and frozen angle of every point. The
angles of a joint are swept outwards from the fault-free posture's angle, each ROD IK starting
from the neighbouring angle's solution (continuation); only when that fails do the fault-free posture and then
``n_starts`` fixed starts run. With a finite ``bound`` the sweep stops as soon as the partial sum reaches it
(the annealer's early rejection).

Confirmation: a zero ``P_ft`` on the search grid is necessary, not sufficient;
:func:`confirm` re-checks with a dense grid (5 degree steps by default) and many starts, and,
in general mode, with the independent :func:`modarm.faults.ftcheck.check_points` (ft-check's
machinery, reachability only).

The readable NumPy reference of one failure's score is :func:`rod_score_ref`.

Files: the sampled failures are :mod:`modarm.design.ft_failures`, the numba kernel
:mod:`modarm.design._ft_kernels`, P_conf with this term and the dense confirmation
:mod:`modarm.design.ft_model` (:class:`FTPenaltyModel`, :func:`confirm`, :class:`Confirmation`,
also importable from here); this module holds the term's settings, its result and entry points.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from modarm.design import _ft_kernels as FK
from modarm.design.ft_failures import (  # noqa: F401 (part of this module's interface)
    FT_SEED,
    MODES,
    check_mode,
    fault_joint_sets,
    frozen_angles,
    unit_starts,
)
from modarm.design.penalty import kernel_problem
from modarm.errors import RequestError
from modarm.geometry.boxes import skeleton_penetration
from modarm.geometry.rotations import rotation_error
from modarm.kinematics.dh import DHChain
from modarm.kinematics.ik import check_sampleable
from modarm.kinematics.reference import fk_frames_ref

#: the kernel itself (re-exported: :func:`modarm.design._ft_kernels.ft_kernel`)
ft_kernel = FK.ft_kernel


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


# ---------------------------------------------------------------------------------------
# NumPy reference of one failure's score


def rod_score_ref(chain: DHChain, anchors, target, joints, angles, q_free, tol_pos: float,
                  tol_rot: float, char_length: float, boxes_T, boxes_half,
                  radius: float = 0.0, *, tolerance=None, nominal=None,
                  frames=None) -> tuple[float, float, float]:
    """``(P_reach + P_obs, P_reach, P_obs)`` of the ROD posture ``q_free`` (plain NumPy).

    The reach part is ``max(0, |dp| - tol_pos) + char_length max(0, |dtheta| - tol_rot)``
    from ``target``, or with ``tolerance`` (a :class:`~modarm.task.tolerance.PoseTolerance`
    box) its excess around ``nominal`` (:func:`~modarm.task.tolerance.tolerance_excess`).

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
    if tolerance is None:
        reach = max(0.0, pe - tol_pos) + char_length * max(0.0, re - tol_rot)
    else:
        from modarm.task.tolerance import tolerance_excess

        reach = float(tolerance_excess(T, target if nominal is None else nominal, tolerance,
                                       char_length, frames))
    idx, local = anchors
    pts = np.einsum("kij,kj->ki", F[idx, :3, :3], local) + F[idx, :3, 3]
    obs = float(skeleton_penetration(pts, boxes_T, boxes_half, radius)) if len(boxes_T) else 0.0
    return reach + obs, reach, obs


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
        Its frozen values (radians; lengths for prismatic joints).
    worst_score : ndarray, shape (K,)
        Its score (0 when survived).
    margin : ndarray, shape (K,)
        ``sigma_min`` of the ROD Jacobian (position rows / L_c) at the worst survived failure
        when every failure is survived (distance from an internal singularity, Sec. 5), else
        minus the worst score; NaN when not computed.
    worst_q : ndarray, shape (K, n - k)
        The ROD posture of the worst failure (free joints).
    order, mode, n_angles : the requirement checked.
    margin_required : float
        The margin asked of every surviving ROD posture (``sigma_req``; 0: none).
    prismatic : ndarray of bool, shape (n,), or None
        Which joints of the chain are prismatic (their frozen values are lengths).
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
    prismatic: np.ndarray | None = None

    #: the margin required (sigma_min of every surviving ROD posture, 0: none)
    margin_required: float = 0.0

    def is_prismatic(self, joint: int) -> bool:
        """Joint ``joint`` (0-based) is prismatic."""
        return self.prismatic is not None and bool(self.prismatic[joint])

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
                    what = ", ".join(f"joint {j + 1} frozen at "
                                     + (f"{a:.4g}" if self.is_prismatic(j)
                                        else f"{math.degrees(a):.1f} deg")
                                     for j, a in zip(js, self.worst_angles[p]))
                else:
                    what = "the fault-free posture does not reach the point"
                req = (f"; sigma_min >= {self.margin_required:g} required"
                       if self.margin_required > 0.0 else "")
                out.append(f"point {p + 1}: fault tolerance ({what}; penalty "
                           f"{self.point[p]:.3g}{req})")
        return out


def ft_penalty(chain: DHChain, anchors, problem, postures, reached, order: int,
               mode: str = "general", settings: FTSettings | None = None, *,
               bound: float = math.inf, detail: bool = False, n_angles: int | None = None,
               n_starts: int | None = None, body=None, margin: float = 0.0) -> FTTerm:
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
    body : BodyProblem, optional
        The assembly's physical side (:func:`modarm.design.bodies.body_problem`): every ROD
        posture must also avoid obstacles with the bodies' volume, avoid itself, and hold
        the load with the joints still free.
    margin : float
        ``sigma_req``: a ROD posture survives only with ``sigma_min(J_c) >= margin`` (the
        module docstring's ``P_margin``); 0: no margin (the term without it, bit for bit).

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
    margin = check_margin(margin)
    total, complete, out_point, ws, wa, wsc, mg, wq = _run_ft_kernel(
        chain, anchors, problem, postures, reached, sets, angles, S, st.max_iter, st.cap,
        bound, detail, body, margin)
    wj = np.where(ws[:, None] >= 0, sets[np.maximum(ws, 0)], -1)
    return FTTerm(prismatic=chain.prismatic.copy(), total=float(total), complete=bool(complete),
                  point=out_point,
                  worst_joints=wj, worst_angles=wa, worst_score=wsc, margin=mg, worst_q=wq,
                  order=int(order), mode=mode, n_angles=A, margin_required=margin)


def check_margin(margin) -> float:
    """A valid margin requirement ``sigma_req`` (a finite number >= 0), as a float."""
    m = float(margin)
    if not (math.isfinite(m) and m >= 0.0):
        raise RequestError(f"fault tolerance margin: expected a number >= 0, got {margin!r}")
    return m


def _run_ft_kernel(chain, anchors, problem, postures, reached, sets, angles, n_starts,
                   max_iter, cap, bound, detail, body=None, margin=0.0):
    """Call :func:`~modarm.design._ft_kernels.ft_kernel` for one chain and problem with
    fresh output buffers.

    Returns ``(total, complete, point, worst_set, worst_angles, worst_score, margin,
    worst_q)``, the outputs sized (K,), (K,), (K, k), (K,), (K,), (K, n - k).
    """
    check_sampleable(chain, "the fault tolerance term's IK starts")
    n = chain.n
    k = sets.shape[1]
    Kp = problem.targets.shape[0]
    out = FK.FTOut(np.empty(Kp), np.empty(Kp, dtype=np.int64), np.empty((Kp, k)),
                   np.empty(Kp), np.empty(Kp), np.empty((Kp, n - k)))
    total, complete = FK.ft_kernel(
        chain.kernel_model(), kernel_problem(anchors, problem, body), problem.targets, postures,
        reached, sets, angles, unit_starts(n, n_starts), int(max_iter), float(cap),
        float(bound), bool(detail), out, float(margin))
    return (total, complete, out.point, out.worst_set, out.worst_angles, out.worst_score,
            out.margin, out.worst_q)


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
    from modarm.design.penalty import conf_model

    o = task.options
    if o.fault_tolerance < 1:
        raise RequestError(f"{task.source}: the task asks for no fault tolerance "
                           "(options.fault_tolerance = 0)")
    model = conf_model(task)
    chain, anchors = model.compiled(assembly)
    bd = breakdown if breakdown is not None else model.breakdown(assembly)
    kw.setdefault("body", model.body(assembly, chain, anchors))
    kw.setdefault("margin", o.fault_tolerance_margin)
    return ft_penalty(chain, anchors, model.problem, bd.q, breakdown_reached(bd),
                      o.fault_tolerance, o.fault_tolerance_mode, settings, **kw)


def failure_postures(chain: DHChain, anchors, problem, postures, joints, angles,
                     n_starts: int = 24, max_iter: int = 60, body=None,
                     margin: float = 0.0):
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
    body : BodyProblem or None
        The assembly's bodies (:meth:`modarm.design.penalty.ConfModel.body`): with it the
        postures are searched and scored with the module bodies (or capsules) against the
        obstacles, self-collision and the free joints' holding torques, as the fault
        tolerance term does; None: the skeleton against the box obstacles.
    margin : float
        ``sigma_req`` as for :func:`ft_penalty` (its shortfall is part of the score).

    Returns
    -------
    q : ndarray, shape (K, n)
        Full postures (the frozen joints at their angles).
    score : ndarray, shape (K,)
        Reach + physical (+ margin shortfall) score of each (0: the failure is survived
        there; capped at 1e6).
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
        max_iter, 1e6, math.inf, False, body, check_margin(margin))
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
    When the worst failure freezes a prismatic joint, its ``angles_deg`` entry is null and the
    failure also lists ``values`` (degrees for revolute joints, the task's length unit for
    prismatic ones) and ``prismatic`` (per frozen joint). After the dense confirmation (general
    mode) each point also has ``certified`` (its fault tolerance proved for every frozen
    value, :mod:`modarm.faults.certify`), ``certified_margin`` (the proved sigma margin, or
    null) and ``certificate`` ("certified", "sampled, not certified: ...", "fails ...").

    With a margin requirement (``term.margin_required > 0``) the record also has
    ``margin_required`` and, per point after the confirmation, ``margin_met``: the point's
    certified margin (its sampled ``margin`` where not certified) is at least the margin
    asked. Without one these keys are absent (the record of a design without the option is
    unchanged).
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
            "worst_failure": _failure_record(term, js, ang) if valid else None,
            "score": _f(term.worst_score[p]),
            "margin": _f(term.margin[p]),
        })
        cert = term.extra.get("certificate") if term.extra else None
        if cert is not None:
            points[-1].update({"certified": bool(cert["certified"][p]),
                               "certified_margin": _f(cert["margin"][p]),
                               "certificate": cert["verdicts"][p]})
        met = term.extra.get("margin_met") if term.extra else None
        if term.margin_required > 0.0 and met is not None:
            points[-1]["margin_met"] = bool(met[p])
    out = {"order": int(term.order), "mode": term.mode,
           "achieved": int(term.order) if ok else 0,
           "confirmed": ok, "n_angles": int(term.n_angles), "penalty": _f(term.total),
           "points": points}
    if term.margin_required > 0.0:
        out["margin_required"] = float(term.margin_required)
    return out


def _failure_record(term: FTTerm, joints, values) -> dict:
    pr = [term.is_prismatic(int(j)) for j in joints]
    rec = {"joints": [int(j) + 1 for j in joints],
           "angles_deg": [None if p else _f(math.degrees(a)) for p, a in zip(pr, values)]}
    if any(pr):
        rec["values"] = [_f(a) if p else _f(math.degrees(a)) for p, a in zip(pr, values)]
        rec["prismatic"] = pr
    return rec


def _f(x) -> float | None:
    x = float(x)
    return x if math.isfinite(x) else None


# P_conf with the fifth term and the dense confirmation live in modarm.design.ft_model; they
# are part of this module's interface (imported on first use: ft_model imports this module)
_FROM_MODEL = ("Confirmation", "confirm", "FTPenaltyModel")


def __getattr__(name):
    if name in _FROM_MODEL:
        from modarm.design import ft_model

        return getattr(ft_model, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
