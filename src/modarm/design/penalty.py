"""The design penalty (paper Sec. 2.3, Eqs. 3-5): how far an assembly is from meeting the task.

One term per requirement, each zero exactly when the requirement is met and growing with the
violation (lengths in the task's unit, angles in radians; ``L_c`` is
``task.options.characteristic_length``):

* reachability  ``P_reach = max(0, |p_t - p| - tol_pos) + L_c max(0, angle(R_t R^T) - tol_rot)``
  (the pose error beyond the task's tolerances, DESIGN.md: 1e-3 and 0.5 degrees by default);
  a point with its own tolerance box (a CoBRA goal, :mod:`modarm.task.tolerance`) has
  ``P_reach`` = the excess over the box, ``sum over bounds of max(0, lo - v, v - hi)`` with
  angle projections times ``L_c`` (a box ``r_sph in [0, a]``, ``Theta_R in [0, b]`` is the
  formula above with ``a``, ``b``); its IK aims at the nominal pose (at the box's deepest
  point when the box excludes the nominal) on the rows the box constrains (position,
  orientation or both);
* joint limits  ``P_lim = sum_i max(0, q_min_i - q_i) + max(0, q_i - q_max_i)``;
* obstacles     ``P_obs = sum over skeleton segments and boxes of the penetration depth``
  ``max(0, r - dist(segment, box))``, ``r = options.link_radius``; the skeleton is the module
  polyline of DESIGN.md (:func:`modarm.assembly.skeleton_anchors`); a segment that only touches
  a face (within :data:`modarm.geometry.boxes.TOUCH_RTOL` of the scene size) is free;
* isotropy      ``P_iso = max(0, mi_min - mi(J_c))``, ``mi`` the measure of
  ``options.isotropy_measure`` (Kim & Khosla's ``det(J J^T)^(1/6) / (tr(J J^T)/6)`` or
  ``sigma_min / sigma_max``) of the 6 x n geometric Jacobian at the tool point scaled by
  ``L_c`` (position rows divided by it, prismatic columns multiplied by it:
  :mod:`modarm.kinematics.manipulability`).

Units: a revolute joint's value and its limits are radians, a prismatic joint's are lengths
(so ``P_lim`` adds radians and lengths, each zero exactly when its joint is in range).

``P_post = P_reach + P_lim + P_obs + P_iso`` (Eq. 3); ``P_task = min over postures`` (Eq. 4),
the postures coming from the limit-aware multi-start IK and then improved on ``P_post``
itself along the self-motion (:mod:`modarm.design._kernels`); ``P_conf = sum over task points``
(Eq. 5). Because the IK keeps joints inside their ranges, ``P_lim`` of the postures found is 0;
an unreachable pose shows up as ``P_reach``.

A design is a **solution** when ``P_conf == 0``: every task point has a posture meeting all
four requirements with the pose inside the task's tolerances.

The IK starts are a fixed set (seeded by :data:`PENALTY_SEED`), so ``P_conf`` is a function of
the assembly alone; :class:`PenaltyModel` caches it per assembly.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field

import numpy as np

from modarm._jit import kernel_array
from modarm.assembly import skeleton_anchors, to_dh
from modarm.assembly.to_dh import WalkMemo, walk_dh
from modarm.design import _kernels as K
from modarm.errors import RequestError
from modarm.geometry.boxes import TOUCH_RTOL, boxes_from_task, skeleton_penetration
from modarm.geometry.rotations import rotation_error
from modarm.kinematics.dh import DHChain
from modarm.kinematics.ik import check_sampleable
from modarm.kinematics.manipulability import measure as _measure_of
from modarm.kinematics.manipulability import scale_jacobian
from modarm.kinematics.reference import fk_frames_ref, jacobian_ref
from modarm.kinematics.targets import stack_poses

#: names of the requirement terms, in breakdown order: DESIGN.md's four, then issue 14's
#: self-collision and joint torques (0 unless the task's bodies and loads ask for them)
REQUIREMENTS = ("reachability", "joint limits", "obstacles", "isotropy", "self-collision",
                "joint torques")
#: seed of the fixed IK start set (the penalty must not depend on the search's seed)
PENALTY_SEED = 20260
_MEASURES = {"isotropy": 0, "sigma_ratio": 1}


# ---------------------------------------------------------------------------------------
# one function per requirement (plain NumPy; the readable reference of the kernel)


def reach_penalty(world_T_tool, world_T_target, tol_pos: float, tol_rot: float,
                  char_length: float = 1.0) -> np.ndarray:
    """Reachability: pose error beyond the tolerances (zero exactly when within them).

    ``max(0, |p_t - p| - tol_pos) + char_length * max(0, angle(R_t R^T) - tol_rot)``

    Parameters
    ----------
    world_T_tool, world_T_target : ndarray, shape (..., 4, 4)
    tol_pos : float
        Position tolerance (length units).
    tol_rot : float
        Orientation tolerance (radians).
    char_length : float
        Converts the orientation excess to a length.

    Returns
    -------
    ndarray, shape (...)
    """
    T = np.asarray(world_T_tool, dtype=float)
    Tt = np.asarray(world_T_target, dtype=float)
    pe = np.linalg.norm(Tt[..., :3, 3] - T[..., :3, 3], axis=-1)
    re = rotation_error(Tt[..., :3, :3], T[..., :3, :3])
    return np.maximum(0.0, pe - tol_pos) + char_length * np.maximum(0.0, re - tol_rot)


def limit_penalty(q, q_min, q_max) -> np.ndarray:
    """Joint limits: total excess beyond the ranges (radians; lengths for prismatic joints).

    ``sum_i max(0, q_min_i - q_i) + max(0, q_i - q_max_i)``; q (..., n) -> (...).
    """
    q = np.asarray(q, dtype=float)
    return (np.maximum(0.0, np.asarray(q_min) - q) + np.maximum(0.0, q - np.asarray(q_max))).sum(-1)


def obstacle_penalty(points, boxes_T, boxes_half, radius: float = 0.0) -> np.ndarray:
    """Obstacle avoidance: summed penetration depth of the skeleton polyline into the boxes.

    ``sum_{segments s, boxes b} max(0, radius - dist(s, b))`` with touching free
    (:func:`modarm.geometry.boxes.skeleton_penetration`); points (..., P, 3) -> (...).
    """
    return skeleton_penetration(points, boxes_T, boxes_half, radius)


def isotropy_measure(J, char_length: float = 1.0, measure: str = "isotropy",
                     prismatic=None) -> np.ndarray:
    """The measure of isotropy of J (..., 6, n) scaled by the characteristic length.

    ``J_c`` = :func:`modarm.kinematics.manipulability.scale_jacobian` (position rows / L,
    ``prismatic`` (n,) bool columns * L); ``"isotropy"``: ``det(A)^(1/6) / (trace(A)/6)``,
    ``A = J_c J_c^T`` (Kim & Khosla); ``"sigma_ratio"``: ``sigma_min / sigma_max`` of ``J_c``.
    """
    return _measure_of(scale_jacobian(J, char_length, prismatic), measure)


def isotropy_penalty(J, mi_min: float, char_length: float = 1.0,
                     measure: str = "isotropy", prismatic=None) -> np.ndarray:
    """Isotropy: shortfall below the minimum, ``max(0, mi_min - mi(J_c))``; (..., 6, n) -> (...)."""
    return np.maximum(0.0, mi_min - isotropy_measure(J, char_length, measure, prismatic))


# ---------------------------------------------------------------------------------------
# the compiled problem


@dataclass(frozen=True, eq=False)
class PointTolerances:
    """Every task point's tolerance as kernel arrays (K points, at most M bounds each).

    ``mode`` (K,) 0: the spherical form with ``sph`` (K, 2) = (position, angle) tolerance
    (DESIGN.md's reach term); 1: a box of bounds ``proj`` (K, M) (index into
    :data:`modarm.task.tolerance.PROJECTION_NAMES`, -1 unused), ``lo``, ``hi`` (K, M),
    ``frame`` (K, M) (0 nominal, 1 world, 2 the named frame of rotation ``R`` (K, M, 3, 3)).
    ``rows`` (K, 6) / ``nrows`` (K,): the IK rows each point's IK matches.
    """

    mode: np.ndarray
    sph: np.ndarray
    proj: np.ndarray
    lo: np.ndarray
    hi: np.ndarray
    frame: np.ndarray
    R: np.ndarray
    rows: np.ndarray
    nrows: np.ndarray
    boxes: tuple     # the PoseTolerance of each box-mode point (None for spherical ones)


@dataclass(frozen=True)
class Problem:
    """The task's arrays, prepared once for the kernel.

    ``targets`` (K, 4, 4) are the poses the IK aims at, ``nominal`` (K, 4, 4) the points'
    nominal poses (the same unless a point's tolerance box excludes its nominal pose);
    ``tolerances`` every point's tolerance; ``frames`` the task's named frames' world poses.
    """

    targets: np.ndarray      # (K, 4, 4)
    boxes_T: np.ndarray      # (B, 4, 4)
    boxes_half: np.ndarray   # (B, 3)
    radius: float
    tol_pos: float
    tol_rot: float
    char_length: float
    mi_min: float
    measure: int
    world_T_base: np.ndarray
    nominal: np.ndarray = None
    tolerances: PointTolerances = None
    frames: dict = None


def _spherical(tol):
    """``(a, b)`` when a tolerance is exactly ``r_sph in [0, a]``, ``Theta_R in [0, b]``
    (nominal frames), else None."""
    b = tol.bounds
    if (len(b) == 2 and b[0].projection == "r_sph" and b[1].projection == "Theta_R"
            and b[0].lo == 0.0 and b[1].lo == 0.0 and b[0].frame == b[1].frame == "nominal"):
        return float(b[0].hi), float(b[1].hi)
    return None


def _vacuous(bound) -> bool:
    from modarm.task.tolerance import PROJECTIONS

    _, lo, hi = PROJECTIONS[bound.projection]
    return bound.lo <= lo and bound.hi >= hi


def _deepest_delta(nominal, tol, frames) -> np.ndarray:
    """The deviation (4x4, in the nominal frame) deepest inside a tolerance box that excludes
    the nominal pose: the maximum over deviations of the smallest margin to a bound, each
    margin relative to its bound's width (Nelder-Mead over translation and rotation vector,
    from the nominal)."""
    from scipy.optimize import minimize
    from scipy.spatial.transform import Rotation

    from modarm.task.tolerance import bound_values

    lo = np.array([b.lo for b in tol.bounds])
    hi = np.array([b.hi for b in tol.bounds])

    def delta(x):
        D = np.eye(4)
        D[:3, :3] = Rotation.from_rotvec(x[3:]).as_matrix()
        D[:3, 3] = x[:3]
        return D

    width = hi - lo
    finite = np.isfinite(width)
    width = np.where(finite & (width > 0), width, 1.0)

    def neg_margin(x):                  # margins relative to each bound's width
        v = bound_values(nominal @ delta(x), nominal, tol, frames)
        m = np.minimum(v - lo, hi - v) / width
        return -float(np.min(m[finite], initial=np.inf))

    scale = max(1e-3, float(np.max(np.abs(np.concatenate([lo, hi])[np.isfinite(
        np.concatenate([lo, hi]))]), initial=1e-3)))
    x0 = np.zeros(6)
    res = minimize(neg_margin, x0, method="Nelder-Mead",
                   options={"initial_simplex": np.vstack([x0, scale * np.eye(6)]),
                            "xatol": 1e-12, "fatol": 1e-14, "maxiter": 4000})
    return delta(res.x)


def point_tolerances(task, targets) -> tuple[PointTolerances, np.ndarray]:
    """Each point's tolerance as kernel arrays, and the IK target of each point."""
    from modarm.task.tolerance import (
        POSITION_PROJECTIONS,
        PROJECTION_NAMES,
        ROTATION_PROJECTIONS,
        tolerance_excess,
    )

    o = task.options
    K = len(task.points)
    frames = task.frame_poses() if task.frames else {"world": np.eye(4)}
    tols = [p.tolerance_in(o) if p.tolerance is not None else None for p in task.points]
    M = max([len(t.bounds) for t in tols if t is not None and _spherical(t) is None] + [1])
    mode = np.zeros(K, dtype=np.int64)
    sph = np.empty((K, 2))
    proj = np.full((K, M), -1, dtype=np.int64)
    lo = np.zeros((K, M))
    hi = np.zeros((K, M))
    frame = np.zeros((K, M), dtype=np.int64)
    R = np.zeros((K, M, 3, 3))
    rows = np.tile(np.arange(6, dtype=np.int64), (K, 1))
    nrows = np.full(K, 6, dtype=np.int64)
    boxes = []
    aims = np.array(targets, dtype=float, copy=True)
    for k, t in enumerate(tols):
        s = (float(o.tolerance_position), float(o.tolerance_angle)) if t is None else _spherical(t)
        if s is not None:
            sph[k] = s
            boxes.append(None)
            continue
        mode[k] = 1
        sph[k] = (float(o.tolerance_position), float(o.tolerance_angle))
        boxes.append(t)
        for i, b in enumerate(t.bounds):
            proj[k, i] = PROJECTION_NAMES.index(b.projection)
            lo[k, i], hi[k, i] = b.lo, b.hi
            if b.frame == "world":
                frame[k, i] = 1
            elif b.frame != "nominal":
                frame[k, i] = 2
                R[k, i] = frames[b.frame][:3, :3]
        pos = any(b.projection in POSITION_PROJECTIONS and not _vacuous(b) for b in t.bounds)
        rot = any(b.projection in ROTATION_PROJECTIONS and not _vacuous(b) for b in t.bounds)
        if pos != rot:
            r = [0, 1, 2] if pos else [3, 4, 5]
            rows[k, :3] = r
            nrows[k] = 3
        D = np.asarray(targets[k], dtype=float)
        if tolerance_excess(D, D, t, 1.0, frames) > 0.0:
            aims[k] = D @ _deepest_delta(D, t, frames)
    return PointTolerances(mode, sph, proj, lo, hi, frame, R, rows, nrows, tuple(boxes)), aims


def make_problem(task) -> Problem:
    """The kernel's view of a task (3-D tasks only)."""
    if task.dims != 3:
        raise RequestError(f"{task.source}: design search supports 3-D tasks (dims 3), "
                           f"got dims {task.dims}")
    o = task.options
    # the skeleton term's boxes; other obstacle kinds go to the collision model
    # (modarm.design.bodies), which then replaces the skeleton term
    boxes_T, boxes_half = boxes_from_task(_box_obstacles(task))
    nominal = stack_poses([p.world_T_point for p in task.points])
    tolerances, aims = point_tolerances(task, nominal)
    targets = np.ascontiguousarray(aims) if not np.array_equal(aims, nominal) else nominal
    return Problem(targets=targets, boxes_T=np.ascontiguousarray(boxes_T, dtype=float).reshape(-1, 4, 4),
                   boxes_half=np.ascontiguousarray(boxes_half, dtype=float).reshape(-1, 3),
                   radius=float(o.link_radius), tol_pos=float(o.tolerance_position),
                   tol_rot=float(o.tolerance_angle), char_length=float(o.characteristic_length),
                   mi_min=float(task.mi_min), measure=_MEASURES[o.isotropy_measure],
                   world_T_base=o.world_T_base, nominal=nominal, tolerances=tolerances,
                   frames=task.frame_poses() if task.frames else None)


def _box_obstacles(task):
    """The task with its box obstacles only (itself when all are boxes)."""
    import dataclasses

    from modarm.task.model import Box

    boxes = tuple(o for o in task.obstacles if isinstance(o, Box))
    return task if len(boxes) == len(task.obstacles) else dataclasses.replace(task,
                                                                              obstacles=boxes)


def posture_terms_ref(chain: DHChain, anchors, problem: Problem, point: int, q) -> np.ndarray:
    """Plain NumPy reference of the four terms of postures q (..., n) at one task point.

    Returns
    -------
    ndarray, shape (..., 6)
        reach, limits, obstacles, isotropy, then 0, 0 (the skeleton model has no self-collision
        or torque term).
    """
    idx, local = anchors
    q = np.asarray(q, dtype=float)
    F = fk_frames_ref(chain, q)
    T = F[..., -1, :, :] @ chain.n_T_tool
    Fk = np.take(F, idx, axis=-3)  # (..., P, 4, 4)
    pts = np.einsum("...kij,kj->...ki", Fk[..., :3, :3], local) + Fk[..., :3, 3]
    J = jacobian_ref(chain, q)
    pr = problem
    tl = pr.tolerances
    if tl is None or tl.mode[point] == 0:
        tp, tr = (pr.tol_pos, pr.tol_rot) if tl is None else tl.sph[point]
        nominal = pr.targets[point] if pr.nominal is None else pr.nominal[point]
        reach = reach_penalty(T, nominal, tp, tr, pr.char_length)
    else:
        from modarm.task.tolerance import tolerance_excess

        reach = tolerance_excess(T, pr.nominal[point], tl.boxes[point], pr.char_length,
                                 pr.frames)
    return np.stack([
        reach,
        limit_penalty(q, chain.q_min, chain.q_max),
        obstacle_penalty(pts, pr.boxes_T, pr.boxes_half, pr.radius),
        isotropy_penalty(J, pr.mi_min, pr.char_length,
                         "isotropy" if pr.measure == 0 else "sigma_ratio", chain.prismatic),
        np.zeros(q.shape[:-1]),     # self-collision and torques: the skeleton model has
        np.zeros(q.shape[:-1]),     # neither (modarm.design.bodies adds them)
    ], axis=-1)


def kernel_problem(anchors, problem: Problem, body=None) -> K.PenaltyProblem:
    """The kernels' :class:`~modarm.design._kernels.PenaltyProblem` of one assembly's skeleton
    ``anchors = (frame_index (P,), local_points (P, 3))`` in a task's :class:`Problem`;
    ``body`` its physical side (:func:`modarm.design.bodies.body_problem`; None: the
    skeleton model only)."""
    idx, local = anchors
    tl = problem.tolerances
    if tl is None:                           # a Problem built in code: the task-wide form
        Kp = problem.targets.shape[0]
        tl = PointTolerances(np.zeros(Kp, dtype=np.int64),
                             np.tile([problem.tol_pos, problem.tol_rot], (Kp, 1)),
                             np.full((Kp, 1), -1, dtype=np.int64), np.zeros((Kp, 1)),
                             np.zeros((Kp, 1)), np.zeros((Kp, 1), dtype=np.int64),
                             np.zeros((Kp, 1, 3, 3)), np.tile(np.arange(6), (Kp, 1)),
                             np.full(Kp, 6, dtype=np.int64), (None,) * Kp)
    nominal = problem.targets if problem.nominal is None else problem.nominal
    A = kernel_array
    return K.PenaltyProblem(A(idx, np.int64), A(local, np.float64), A(problem.boxes_T, float),
                            A(problem.boxes_half, float), float(problem.radius),
                            float(TOUCH_RTOL), float(problem.tol_pos), float(problem.tol_rot),
                            float(problem.char_length), float(problem.mi_min),
                            int(problem.measure), A(nominal, float), A(tl.mode, np.int64),
                            A(tl.sph, float), A(tl.proj, np.int64), A(tl.lo, float),
                            A(tl.hi, float), A(tl.frame, np.int64), A(tl.R, float),
                            A(tl.rows, np.int64), A(tl.nrows, np.int64),
                            _inactive_body() if body is None else body)


@functools.lru_cache(maxsize=1)
def _inactive_body():
    from modarm.design.bodies import inactive_body

    return inactive_body()


def conf_penalty(chain: DHChain, anchors, problem: Problem, settings, unit_starts,
                 bound: float = math.inf, body=None):
    """P_conf of one chain by the kernel (:func:`modarm.design._kernels.conf_penalty`).

    Returns ``(total, complete, terms (K, 6), raw (K, 6), q (K, n))``; ``body`` as in
    :func:`kernel_problem`.
    """
    check_sampleable(chain, "the penalty's IK starts")
    st = settings
    n = chain.n
    Kp = problem.targets.shape[0]
    terms = np.empty((Kp, K.N_TERMS))
    raw = np.empty((Kp, K.N_TERMS))
    q = np.empty((Kp, n))
    effort = K.Effort(int(st.starts), float(st.close), int(st.max_iter), float(st.ik_tol),
                      int(st.n_refine), int(st.refine_iter), int(st.refine_ik_iter),
                      float(st.refine_min_step))
    total, complete = K.conf_penalty(chain.kernel_model(), kernel_problem(anchors, problem, body),
                                     problem.targets, np.ascontiguousarray(unit_starts), effort,
                                     float(bound), terms, raw, q)
    return float(total), bool(complete), terms, raw, q


# ---------------------------------------------------------------------------------------
# results


@dataclass(frozen=True)
class Breakdown:
    """P_conf of one assembly with its breakdown per task point and requirement.

    Attributes
    ----------
    total : float
        P_conf (Eq. 5).
    terms : ndarray, shape (K, 6)
        Per point: reachability, joint limits, obstacles, isotropy, self-collision, joint
        torques of the best posture (:data:`REQUIREMENTS`).
    q : ndarray, shape (K, n)
        Best posture per point (module joint angles, radians).
    pos_err, rot_err, isotropy, penetration : ndarray, shape (K,)
        Raw values at the best posture (length, radians, measure, depth).
    self_depth, torque_ratio : ndarray, shape (K,), optional
        Self-collision depth and the largest ``|tau| / tau_max`` of the joints (0 where not
        checked).
    """

    total: float
    terms: np.ndarray
    q: np.ndarray
    pos_err: np.ndarray
    rot_err: np.ndarray
    isotropy: np.ndarray
    penetration: np.ndarray
    self_depth: np.ndarray | None = None
    torque_ratio: np.ndarray | None = None

    @property
    def point_penalty(self) -> np.ndarray:
        """P_task per point (Eq. 4), shape (K,)."""
        return self.terms.sum(1)

    @property
    def is_solution(self) -> bool:
        """Every point has a posture meeting all requirements (P_conf == 0)."""
        return bool(self.total == 0.0)

    def failures(self) -> list[str]:
        """One phrase per unmet (point, requirement), e.g. ``"point 3: reachability (pose error 0.42)"``.

        Points are numbered from 1 as in the task file.
        """
        out = []
        for k in range(self.terms.shape[0]):
            for r, name in enumerate(REQUIREMENTS):
                v = self.terms[k, r]
                if not v > 0.0:
                    continue
                if r == 0:
                    detail = (f"position error {self.pos_err[k]:.3g}, "
                              f"orientation error {math.degrees(self.rot_err[k]):.3g} deg")
                elif r == 1:
                    detail = f"excess {math.degrees(v):.3g} deg"
                elif r == 2:
                    detail = f"penetration {self.penetration[k]:.3g}"
                elif r == 3:
                    detail = f"isotropy {self.isotropy[k]:.3g}"
                elif r == 4:
                    detail = ("penetration " + (f"{self.self_depth[k]:.3g}"
                                                if self.self_depth is not None else "?"))
                else:
                    detail = ("torque " + (f"{self.torque_ratio[k]:.3g}"
                                           if self.torque_ratio is not None else "?")
                              + " x the joint's limit")
                out.append(f"point {k + 1}: {name} ({detail}; penalty {v:.3g})")
        return out


@dataclass(frozen=True)
class Settings:
    """How hard P_conf searches each point (part of the penalty's definition).

    ``starts`` IK starts per point always; ``extra_starts`` more at a point whose best posture
    penalty is still in ``(0, close)``; the ``n_refine`` best reached postures are refined for
    ``refine_iter`` iterations, each ending with an IK correction of ``refine_ik_iter``
    iterations; IK runs ``max_iter`` iterations to ``ik_tol``; a refinement gives up once its
    step (shrunk by 0.4 per failed step from 0.3) is below ``refine_min_step``.
    """

    starts: int = 16
    extra_starts: int = 48
    close: float = 0.1
    max_iter: int = 60
    ik_tol: float = 1e-11
    n_refine: int = 3
    refine_iter: int = 25
    refine_ik_iter: int = 20
    refine_min_step: float = 1e-4


@dataclass
class PenaltyModel:
    """P_conf of assemblies for one task, cached by assembly.

    ``evaluations`` counts the P_conf computations actually run (cache misses); a bounded
    call that stopped early is cached as a lower bound and counted as an evaluation too.
    """

    task: object
    settings: Settings = field(default_factory=Settings)

    def __post_init__(self):
        self.problem = make_problem(self.task)
        self.evaluations = 0
        self._cache: dict = {}
        self._bounds: dict = {}
        self._units: dict = {}

    def _unit_starts(self, n: int) -> np.ndarray:
        if n not in self._units:
            rng = np.random.default_rng([PENALTY_SEED, n])
            self._units[n] = rng.random((self.settings.starts + self.settings.extra_starts, n))
        return self._units[n]

    def chain(self, assembly) -> DHChain:
        """The assembly's D-H chain in this task (base pose, joint limits)."""
        return to_dh(assembly, self.task.catalog, self.problem.world_T_base)

    def compiled(self, assembly):
        """The assembly's D-H chain and skeleton anchors (one module walk for both, its
        prefixes shared with earlier assemblies through this model's walk memo)."""
        cat = self.task.catalog
        base = self.problem.world_T_base
        memo = self.__dict__.get("_walks")
        if memo is None:
            memo = self._walks = WalkMemo()
        walk, chain = walk_dh(assembly, cat, base, memo)
        idx, local = skeleton_anchors(assembly, cat, base, chain=chain, walk=walk)
        return chain, (np.ascontiguousarray(idx, dtype=np.int64),
                       np.ascontiguousarray(local, dtype=float))

    def body(self, assembly, chain, anchors):
        """The assembly's physical side (:func:`modarm.design.bodies.body_problem`), or None
        when the task needs only the skeleton model; built once per assembly for the P_conf
        evaluation and the fault tolerance term alike (the last ones kept)."""
        from modarm.design.bodies import needs_bodies

        if not needs_bodies(self.task):
            return None
        cache = self.__dict__.setdefault("_bodies", {})
        if assembly not in cache:
            if len(cache) >= 64:
                cache.clear()
            cache[assembly] = self._make_body(assembly, chain, anchors)
        return cache[assembly]

    def _make_body(self, assembly, chain, anchors):
        from modarm.design.bodies import body_problem

        return body_problem(self.task, chain, anchors=anchors)

    def _run(self, assembly, bound: float):
        chain, anchors = self.compiled(assembly)
        total, complete, terms, raw, q = conf_penalty(chain, anchors, self.problem,
                                                      self.settings, self._unit_starts(chain.n),
                                                      bound, self.body(assembly, chain, anchors))
        self.evaluations += 1
        return total, complete, terms, raw, q

    def _evaluate(self, assembly, bound: float) -> tuple[float, Breakdown | None]:
        """(P_conf or a lower bound >= ``bound``, its Breakdown or None if stopped early)."""
        total, complete, terms, raw, q = self._run(assembly, bound)
        if not complete:
            return total, None
        return total, Breakdown(total=total, terms=terms, q=q, pos_err=raw[:, 0],
                                rot_err=raw[:, 1], isotropy=raw[:, 2], penetration=raw[:, 3],
                                self_depth=raw[:, 4], torque_ratio=raw[:, 5])

    def breakdown(self, assembly) -> Breakdown:
        """The full P_conf with its breakdown (cached)."""
        if assembly not in self._cache:
            _, self._cache[assembly] = self._evaluate(assembly, math.inf)
            self._bounds.pop(assembly, None)
        return self._cache[assembly]

    def __call__(self, assembly, bound: float = math.inf) -> float:
        """P_conf, or any value ``>= bound`` when P_conf ``>= bound`` (early stop)."""
        return memo_bounded(self, assembly, bound, self._evaluate)


def memo_bounded(model, assembly, bound: float, evaluate) -> float:
    """The penalty models' call protocol, with the annealer's early stop.

    ``model._cache`` maps an assembly to its complete :class:`Breakdown`, ``model._bounds``
    to the lower bound an early-stopped evaluation left. A cached value is returned as is, a
    known bound ``>= bound`` without evaluating; else ``evaluate(assembly, bound) -> (total,
    Breakdown or None)`` runs and its answer is kept in one of the two.
    """
    if assembly in model._cache:
        return model._cache[assembly].total
    lb = model._bounds.get(assembly)
    if lb is not None and lb >= bound:
        return lb
    total, bd = evaluate(assembly, bound)
    if bd is not None:
        model._bounds.pop(assembly, None)
        model._cache[assembly] = bd
    else:
        model._bounds[assembly] = total
    return total


def conf_model(task, settings: Settings | None = None) -> PenaltyModel:
    """The P_conf model of a task: over the paper catalog's assemblies (:class:`PenaltyModel`)
    or a module database's chains (:class:`modarm.design.kit.KitPenaltyModel`)."""
    if task.uses_module_db:
        from modarm.design.kit import KitPenaltyModel

        return KitPenaltyModel(task, settings or Settings())
    return PenaltyModel(task, settings or Settings())


def assembly_penalty(task, assembly, settings: Settings | None = None) -> Breakdown:
    """P_conf of one assembly (or chain) for a task, with its breakdown (no cache kept)."""
    return conf_model(task, settings).breakdown(assembly)
