"""Timed joint trajectories through a design's goal postures (issue 13's solution trajectory).

:func:`plan_trajectory` joins the goal postures, in the order the goals are to be reached, by
collision-free joint-space paths and times them on the task's time step:

* **Path.** Between two consecutive postures the straight joint-space segment is tried
  first. A segment is accepted only when it is **certified** collision free
  (:class:`PathChecker`): with ``c_a, c_b`` the skeleton's clearance at its two ends and ``B``
  the :meth:`~modarm.motion.robot.Skeleton.motion_bound` of the segment, every posture on it
  keeps a clearance of at least ``max(c_a - u B, c_b - (1 - u) B) > 0`` when ``c_a + c_b > B``;
  otherwise the segment is halved and both halves are checked, down to segments whose bound is
  the touching tolerance (where links may touch, as the design allows). Where the straight
  segment collides, a detour is found by RRT-connect in joint space (random postures within
  the joint limits, drawn from the seed) and shortened by random shortcuts, each edge
  certified the same way.
* **Timing.** Every path segment is a rest-to-rest move along the straight joint-space line,
  ``q(t) = (1 - s) q_a + s q_b`` with the quintic ``s(u) = 10u^3 - 15u^4 + 6u^5``,
  ``u = t / T``, so the executed path *is* the certified segment. ``T`` is the shortest
  multiple of the time step with ``|dq_j| <= v_j`` and ``|ddq_j| <= a_j`` for every joint
  (``max s' = 15/8``, ``max |s''| = 10 / sqrt(3)``); ``v`` and ``a`` are the modules' limits
  (times ``margin``), or defaults where a module gives none. The robot is at rest at every
  goal (and every detour corner): ``dq = ddq = 0`` there, exactly.
* **Torques.** Given a torque model and limits, the path first avoids postures whose static
  torques the joints cannot hold (:class:`HoldingChecker`, sampled), then each piece is
  slowed down until its dynamic torques fit.

The same seed gives the same trajectory.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from modarm.errors import ModarmError, RequestError
from modarm.motion.collision import Scene
from modarm.motion.robot import Skeleton

#: peak of s'(u) and of |s''(u)| for the quintic rest-to-rest profile
S1_MAX = 15.0 / 8.0
S2_MAX = 10.0 / math.sqrt(3.0)
#: the finest motion bound a path segment is split to, times the scene's scale (1 m: 0.1 mm)
RESOLUTION = 1e-4
#: speeds and accelerations where a module gives none (revolute rad/s, rad/s^2; prismatic
#: length units/s, /s^2)
DEFAULT_SPEED = (1.0, 0.25)
DEFAULT_ACCELERATION = (2.0, 0.5)


class TrajectoryError(ModarmError, ValueError):
    """No trajectory meets the requirements (a goal posture out of limits or colliding, no
    collision-free path found)."""


def quintic(u):
    """``s, s', s''`` of ``s(u) = 10u^3 - 15u^4 + 6u^5`` (derivatives with respect to u)."""
    u = np.asarray(u, dtype=float)
    s = u * u * u * (10.0 + u * (-15.0 + 6.0 * u))
    s1 = 30.0 * u * u * (1.0 - u) * (1.0 - u)
    s2 = 60.0 * u * (1.0 - u) * (1.0 - 2.0 * u)
    return s, s1, s2


@dataclass(frozen=True, eq=False)
class Trajectory:
    """A timed joint trajectory on a fixed time step.

    Attributes
    ----------
    t : ndarray, shape (N,)
        ``k * dt``.
    q, dq, ddq : ndarray, shape (N, n)
        Joint values (radians, or length for prismatic joints), velocities, accelerations.
    dt : float
    goal_times : dict of str to float
        When each goal is reached (a time of ``t``).
    goal_index : dict of str to int
        The sample of each goal.
    waypoints : ndarray, shape (W, n)
        The corners of the joint-space path (goal postures and detour corners), in order.
    detours : int
        Legs between goals that needed a detour.
    torque_ratio : float or None
        The largest ``|tau_j| / limit_j`` over the samples (None: no torque model given).
    static_overload : tuple of (float, int, float)
        ``(t, joint, ratio)`` where a posture of the path needs more than a joint's torque
        limit at rest, or its move does at the slowest timing tried (friction does not
        vanish with speed): no timing can help, the design's postures or path must change.
    """

    t: np.ndarray
    q: np.ndarray
    dq: np.ndarray
    ddq: np.ndarray
    dt: float
    goal_times: dict
    goal_index: dict
    waypoints: np.ndarray
    detours: int = 0
    torque_ratio: float | None = None
    static_overload: tuple = ()

    @property
    def duration(self) -> float:
        """The last time, seconds."""
        return float(self.t[-1])


class PathChecker:
    """Certified collision checks of straight joint-space segments (module docstring).

    Runs the numba kernels of :mod:`modarm.motion._kernels`; ``evaluations`` counts skeleton
    clearance evaluations and ``undecided`` the segments given up after ``budget``
    evaluations (counted as colliding).
    """

    def __init__(self, skeleton: Skeleton, scene: Scene, *, budget: int = 20000):
        from modarm.motion import _kernels as K

        self.K = K
        self.skeleton = skeleton
        self.scene = scene
        self.evaluations = 0
        self.undecided = 0
        self.budget = int(budget)
        pts0 = skeleton.points(np.zeros(skeleton.n))
        self.tol = scene.touch_tolerance(pts0)
        # the resolution limit: a segment whose motion bound is this short is decided by its
        # ends (a link may then enter an obstacle by at most eps / 2 between them)
        self.eps = max(self.tol, RESOLUTION * max(1.0, scene.scale))
        dh = skeleton.dh
        self._chain = (np.ascontiguousarray(dh.params()),
                       np.ascontiguousarray(dh.prismatic, dtype=np.bool_),
                       np.ascontiguousarray(dh.world_T_base, dtype=float),
                       skeleton.frame, skeleton.local)
        self._scene = scene.arrays() + (float(scene.radius),)
        self._arms = np.ascontiguousarray(skeleton.arms)

    def clearance(self, q) -> np.ndarray:
        """Clearance of postures (..., n) -> (...)."""
        q = np.asarray(q, dtype=float)
        batch = q.shape[:-1]
        if not self.scene.obstacles:
            return np.full(batch, np.inf)
        Q = np.ascontiguousarray(q.reshape(-1, q.shape[-1]))
        out = np.empty(Q.shape[0])
        self.K.clearance_batch(*self._chain, *self._scene, Q, out)
        self.evaluations += Q.shape[0]
        return out.reshape(batch)

    def posture_free(self, q) -> bool:
        """The posture's skeleton does not enter an obstacle (touching allowed)."""
        return bool(self.clearance(q) >= -self.tol)

    def segment_free(self, qa, qb, ca=None, cb=None) -> bool:
        """Every posture of the straight segment ``qa -> qb`` is collision free (False also
        when deciding it would take more than ``budget`` clearance evaluations)."""
        if not self.scene.obstacles:
            return True
        qa = np.ascontiguousarray(qa, dtype=float)
        qb = np.ascontiguousarray(qb, dtype=float)
        ca = float(self.clearance(qa)) if ca is None else float(ca)
        cb = float(self.clearance(qb)) if cb is None else float(cb)
        status, evals = self.K.segment_free(*self._chain, *self._scene, self._arms, qa, qb, ca,
                                            cb, self.tol, self.eps, self.budget)
        self.evaluations += evals
        if status < 0:
            self.undecided += 1
        return status == 1


class HoldingChecker:
    """A path checker whose postures must also be held at rest within the joints' torques.

    Wraps a :class:`PathChecker` or :class:`~modarm.motion.bodies.BodyChecker`: a posture is
    free when the inner checker says so *and* its static torques (gravity and the loads, at
    rest) are within ``hold`` (``|g_j(q)| <= hold_j`` for every joint); a straight segment
    when every posture on it, sampled at steps that move no skeleton point farther than
    ``step``, is held so, and the inner checker accepts the segment. The static test comes
    first (a posture that cannot be held needs no collision check).

    Parameters
    ----------
    inner : PathChecker or BodyChecker
    statics : callable
        ``statics(q) -> tau`` (arrays (..., n)): the torques that hold postures at rest.
    hold : ndarray, shape (n,)
        The largest ``|tau_j|`` a posture of a path may need (``inf``: not limited).
    step : float, optional
        Largest skeleton motion between two postures whose torques are checked (default
        the inner checker's ``step``, the bodies' sampling, or 1/400 of the skeleton's
        reach).
    """

    def __init__(self, inner, statics, hold, *, step: float | None = None):
        self.inner = inner
        self.skeleton = inner.skeleton
        self.statics = statics
        self.hold = _hold_vector(hold, inner.skeleton.n)
        self.cols = np.flatnonzero(np.isfinite(self.hold))
        if step is None:
            step = getattr(inner, "step", None) or max(inner.skeleton._reach, 1e-9) / 400.0
        self.step = float(step)
        self.held_evaluations = 0
        self.refused = 0          # postures refused for their torques

    @property
    def evaluations(self):
        return self.inner.evaluations

    @property
    def undecided(self):
        return self.inner.undecided

    def excess(self, q) -> np.ndarray:
        """``max_j |tau_j| / hold_j - 1`` of postures (..., n) -> (...); <= 0: held."""
        q = np.asarray(q, dtype=float)
        batch = q.shape[:-1]
        Q = q.reshape(-1, q.shape[-1])
        self.held_evaluations += Q.shape[0]
        if self.cols.size == 0:
            return np.full(batch, -1.0)
        tau = np.abs(np.asarray(self.statics(Q), dtype=float)[:, self.cols])
        with np.errstate(divide="ignore", invalid="ignore"):
            r = np.where(tau == 0.0, 0.0, tau / self.hold[self.cols])
        r = np.where(np.isnan(r), np.inf, r)        # a NaN torque is not held
        e = np.max(r, axis=1) - 1.0
        self.refused += int(np.count_nonzero(e > 0.0))
        return e.reshape(batch)

    def held(self, q) -> np.ndarray:
        """Whether postures (..., n) are held within ``hold`` at rest."""
        return self.excess(q) <= 0.0

    def clearance(self, q) -> np.ndarray:
        """The inner checker's clearance where the posture is held, minus its torque excess
        (a negative number) where it is not."""
        e = self.excess(q)
        c = np.asarray(self.inner.clearance(q), dtype=float)
        return np.where(e <= 0.0, c, -e)

    def posture_free(self, q) -> bool:
        return bool(self.held(q)) and self.inner.posture_free(q)

    def segment_free(self, qa, qb, ca=None, cb=None) -> bool:
        qa = np.asarray(qa, dtype=float)
        qb = np.asarray(qb, dtype=float)
        length = float(self.skeleton.motion_bound(qb - qa))
        m = max(1, math.ceil(length / self.step))
        u = np.linspace(0.0, 1.0, m + 1)[:, None]
        if not np.all(self.held(qa + u * (qb - qa))):
            return False
        return self.inner.segment_free(qa, qb, ca, cb)


@dataclass
class _Tree:
    nodes: list = field(default_factory=list)
    parent: list = field(default_factory=list)

    def add(self, q, parent):
        self.nodes.append(np.asarray(q, dtype=float))
        self.parent.append(parent)
        return len(self.nodes) - 1

    def path_to(self, i):
        out = []
        while i is not None and i >= 0:
            out.append(self.nodes[i])
            i = self.parent[i]
        return out[::-1]


class Planner:
    """Collision-free joint-space paths between postures.

    :meth:`connect` tries, in order: the straight segment; a detour through one of the
    ``hubs`` postures of largest clearance among ``hub_samples`` random ones; RRT-connect.
    Distances between postures are the skeleton's motion bound (how far any point of the
    skeleton may travel), so an RRT step moves no link farther than ``step`` times the
    skeleton's reach. Every edge is certified by the :class:`PathChecker`.

    Parameters
    ----------
    checker : PathChecker
    q_min, q_max : ndarray, shape (n,)
        Joint limits of the path (infinite limits are sampled over ``[-pi, pi]``).
    rng : numpy.random.Generator
    step : float
        RRT step as a fraction of the skeleton's reach.
    max_nodes : int
        RRT budget per leg (nodes in both trees).
    shortcuts : int
        Random shortcut attempts on a detour.
    """

    def __init__(self, checker: PathChecker, q_min, q_max, rng, *, step: float = 0.1,
                 max_nodes: int = 3000, shortcuts: int = 200, hub_samples: int = 256,
                 hubs: int = 6):
        self.checker = checker
        self.q_min = np.asarray(q_min, dtype=float)
        self.q_max = np.asarray(q_max, dtype=float)
        self.rng = rng
        sk = checker.skeleton
        self.step = step * max(sk._reach, 1e-9)
        self.max_nodes = max_nodes
        self.shortcuts = shortcuts
        self.hub_samples = hub_samples
        self.hubs = hubs
        self.lo = np.where(np.isfinite(self.q_min), self.q_min, -math.pi)
        self.hi = np.where(np.isfinite(self.q_max), self.q_max, math.pi)

    def _dist(self, a, b):
        return self.checker.skeleton.motion_bound(np.asarray(b) - np.asarray(a))

    def _random(self, shape=()):
        u = self.rng.random(tuple(np.atleast_1d(shape)) + self.lo.shape if shape else self.lo.shape)
        return self.lo + u * (self.hi - self.lo)

    def _steer(self, a, b):
        d = float(self._dist(a, b))
        if d <= self.step:
            return np.asarray(b, dtype=float), True
        return a + (b - a) * (self.step / d), False

    def connect(self, qa, qb) -> tuple[list[np.ndarray], bool]:
        """A collision-free path ``[qa, ..., qb]`` and whether it is a detour.

        Raises
        ------
        TrajectoryError
            If none is found within ``max_nodes``.
        """
        ch = self.checker
        qa, qb = np.asarray(qa, float), np.asarray(qb, float)
        if ch.segment_free(qa, qb):
            return [qa, qb], False
        path = self._via_hub(qa, qb)
        if path is None:
            path = self._rrt_connect(qa, qb)
        if path is None:
            raise TrajectoryError(f"no collision-free joint-space path found (straight, "
                                  f"through {self.hubs} free postures, or by RRT within "
                                  f"{self.max_nodes} nodes)")
        return self._shortcut(path), True

    def _via_hub(self, qa, qb):
        if self.hubs <= 0:
            return None
        cand = self._random(self.hub_samples)
        c = self.checker.clearance(cand)
        for i in np.argsort(-c)[:self.hubs]:
            if not c[i] > 0:
                break
            h = cand[i]
            if self.checker.segment_free(qa, h, cb=float(c[i])) and \
                    self.checker.segment_free(h, qb, ca=float(c[i])):
                return [qa, h, qb]
        return None

    def _extend(self, tree: _Tree, target):
        """Extend ``tree`` from its node nearest ``target`` by one step; (index, reached)."""
        near = int(np.argmin(self._dist(np.array(tree.nodes), target)))
        q_new, reached = self._steer(tree.nodes[near], target)
        if not self.checker.segment_free(tree.nodes[near], q_new):
            return None, False
        return tree.add(q_new, near), reached

    def _rrt_connect(self, qa, qb):
        ta, tb = _Tree(), _Tree()
        ta.add(qa, None)
        tb.add(qb, None)
        swapped = False
        while len(ta.nodes) + len(tb.nodes) < self.max_nodes:
            i_new, _ = self._extend(ta, self._random())
            if i_new is not None:
                target = ta.nodes[i_new]
                while len(ta.nodes) + len(tb.nodes) < self.max_nodes:
                    j, reached = self._extend(tb, target)      # connect: greedy steps
                    if j is None:
                        break
                    if reached:
                        pa, pb = ta.path_to(i_new), tb.path_to(j)
                        path = pa + pb[::-1][1:]
                        return path[::-1] if swapped else path
            ta, tb = tb, ta
            swapped = not swapped
        return None

    def _shortcut(self, path):
        path = list(path)
        for _ in range(self.shortcuts):
            if len(path) <= 2:
                break
            i, j = sorted(self.rng.choice(len(path), size=2, replace=False))
            if j - i < 2:
                continue
            if self.checker.segment_free(path[i], path[j]):
                path = path[:i + 1] + path[j:]
        return path


def _hold_vector(hold, n: int) -> np.ndarray:
    """``hold`` as n torques >= 0 (``inf``: not tested), or a RequestError."""
    try:
        h = np.asarray(hold, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        raise RequestError(f"hold: expected {n} torques, got {hold!r}") from None
    if h.size != n or np.any(np.isnan(h)) or np.any(h < 0.0):
        raise RequestError(f"hold: expected {n} torques >= 0 (inf: not tested), got "
                           f"{np.array2string(h, precision=4)}")
    return h


def holding_checker(checker, statics, hold, goals=None) -> HoldingChecker:
    """``checker`` with the static test of :class:`HoldingChecker`: the torques
    ``statics(q)`` within ``hold``, per joint raised to what the ``goals`` postures (K, n)
    need (a goal is where it is: the path should need no more than it)."""
    h = _hold_vector(hold, checker.skeleton.n).copy()
    if goals is not None:
        G = np.asarray(goals, dtype=float).reshape(-1, h.size)
        need = np.max(np.abs(statics(G)), axis=0) if G.shape[0] else np.zeros(h.size)
        fin = np.isfinite(h)
        h[fin] = np.maximum(h[fin], need[fin])
    return HoldingChecker(checker, statics, h)


def _limits_per_joint(values, prismatic, defaults, margin):
    v = np.asarray(values, dtype=float)
    d = np.where(prismatic, defaults[1], defaults[0])
    return np.where(np.isfinite(v) & (v > 0), margin * v, d)


def plan_trajectory(skeleton: Skeleton, scene: Scene, postures, goal_ids, *, dt: float,
                    q_min=None, q_max=None, velocity=None, acceleration=None,
                    margin: float = 0.9, seed=0, max_nodes: int = 3000, torque=None,
                    torque_limit=None, hold=None, statics=None, body=None) -> Trajectory:
    """A timed, collision-free joint trajectory through ``postures``, in their order.

    Parameters
    ----------
    skeleton : Skeleton
    scene : Scene
        Obstacles and link radius.
    postures : array_like, shape (K, n)
        The goal postures in the order the goals are to be reached.
    goal_ids : sequence of str, length K
    dt : float
        The time step (s); every time is a multiple of it.
    q_min, q_max : array_like, shape (n,), optional
        Joint limits (default the chain's); every posture must lie within them.
    velocity, acceleration : array_like, shape (n,), optional
        Limits (``inf`` or missing: :data:`DEFAULT_SPEED`, :data:`DEFAULT_ACCELERATION`),
        used times ``margin``.
    seed : int or numpy.random.Generator
        Seeds the detours.
    torque : callable, optional
        ``torque(q, dq, ddq) -> tau`` (arrays (..., n)), e.g.
        :meth:`modarm.motion.dynamics.Dynamics.torques`. With ``torque_limit`` (n,), every
        piece is slowed down (its duration grown by 25 % steps, at most 80 times) until
        ``|tau_j| <= margin * limit_j`` at each of its samples -- or ``<= limit_j`` where
        the margin cannot be met even at the slowest timing (a posture held near the limit
        at rest, plus friction) -- unless even that cannot be met (then it keeps its speed
        and the overload is reported in ``Trajectory.static_overload``). The path itself
        avoids postures that cannot be held at rest: every posture on it (sampled) needs
        ``|tau_j(q, 0, 0)| <= hold_j`` (:class:`HoldingChecker`), where a path within that
        exists (a leg without one, where the test refused postures, is planned as without
        torques, and its overload reported).
    hold : array_like, shape (n,), optional
        The largest static torque a posture of the path may need (default ``torque_limit``;
        :func:`modarm.export.cobra.solution_for_design` leaves room for Coulomb friction,
        which a move needs on top even at the slowest timing). Never below what the goal
        postures themselves need.
    statics : callable, optional
        ``statics(q) -> tau``, the same as ``torque(q, 0, 0)`` but faster (e.g.
        :meth:`modarm.motion.dynamics.Dynamics.gravity_torques`); default that.
    body : modarm.design._body_kernels.BodyProblem, optional
        The design's bodies (:func:`modarm.design.bodies.body_problem`): every check is then
        the bodies' against every obstacle and each other (:class:`modarm.motion.bodies.
        BodyChecker`, sampled; ``scene`` is not used), and every sample of the result is
        re-checked (:func:`modarm.motion.bodies.check_bodies`).

    Raises
    ------
    TrajectoryError
        A posture outside the limits or colliding, or no path found.
    """
    dh = skeleton.dh
    n = dh.n
    P = np.asarray(postures, dtype=float).reshape(-1, n)
    ids = [str(g) for g in goal_ids]
    if len(ids) != P.shape[0]:
        raise ValueError(f"expected {P.shape[0]} goal IDs, got {len(ids)}")
    if P.shape[0] == 0:
        raise TrajectoryError("a trajectory needs at least one goal posture")
    if not dt > 0:
        raise ValueError(f"dt must be > 0, got {dt}")
    lo = dh.q_min if q_min is None else np.asarray(q_min, dtype=float)
    hi = dh.q_max if q_max is None else np.asarray(q_max, dtype=float)
    pris = np.asarray(dh.prismatic, dtype=bool)
    v = _limits_per_joint(np.full(n, np.inf) if velocity is None else velocity, pris,
                          DEFAULT_SPEED, margin)
    a = _limits_per_joint(np.full(n, np.inf) if acceleration is None else acceleration, pris,
                          DEFAULT_ACCELERATION, margin)
    if body is not None:
        from modarm.motion.bodies import BodyChecker

        checker = BodyChecker(skeleton, body)
    else:
        checker = PathChecker(skeleton, scene)
    for k, q in enumerate(P):
        bad = np.flatnonzero((q < lo) | (q > hi))
        if bad.size:
            j = int(bad[0])
            raise TrajectoryError(f"goal {ids[k]}: joint {j + 1} at {q[j]:.6g} is outside its "
                                  f"limits [{lo[j]:.6g}, {hi[j]:.6g}]")
        if not checker.posture_free(q):
            what = ("an obstacle or itself (depth " if body is not None
                    else "an obstacle (clearance ")
            c = float(checker.clearance(q))
            raise TrajectoryError(f"goal {ids[k]}: the posture collides with {what}"
                                  f"{abs(c) if body is not None else c:.3g})")
    rng = seed if isinstance(seed, np.random.Generator) else np.random.default_rng(seed)
    tl = None if torque is None or torque_limit is None else np.asarray(torque_limit, float)
    planner = Planner(checker, lo, hi, rng, max_nodes=max_nodes)
    planners = [planner]
    if tl is not None and np.isfinite(tl).any():
        if statics is None:
            def statics(q):
                return torque(q, np.zeros_like(q), np.zeros_like(q))
        held = holding_checker(checker, statics, tl if hold is None else hold, P)
        planners.insert(0, Planner(held, lo, hi, rng, max_nodes=max_nodes))
    corners = [P[0]]
    goal_corner = [0]
    detours = 0
    for k in range(1, P.shape[0]):
        for i, pl in enumerate(planners):
            refused = getattr(pl.checker, "refused", 0)
            try:
                path, detour = pl.connect(P[k - 1], P[k])
                break
            except TrajectoryError as e:
                # the planner without the static test only where that test refused a posture
                # (otherwise it would search the same free space again)
                if i + 1 == len(planners) or getattr(pl.checker, "refused", 0) == refused:
                    raise TrajectoryError(f"from goal {ids[k - 1]} to goal {ids[k]}: {e}"
                                          ) from None
        detours += int(detour)
        corners += path[1:]
        goal_corner.append(len(corners) - 1)
    W = np.array(corners)
    # rest-to-rest quintic pieces on the time grid
    pieces = []
    overload = []
    k0 = 0
    for i in range(1, len(W)):
        qa, qb = W[i - 1], W[i]
        d = np.abs(qb - qa)
        T = float(np.max(np.maximum(S1_MAX * d / v, np.sqrt(S2_MAX * d / a)), initial=0.0))
        m = 0 if T == 0.0 else max(1, math.ceil(T / dt - 1e-9))
        piece = _piece(qa, qb, m, dt)
        if tl is not None and m > 0:
            piece, m, over = _slow_for_torque(piece, qa, qb, m, dt, torque, tl, margin)
            overload += [(float((k0 + kk) * dt), j, r) for kk, j, r in over]
        pieces.append(piece)
        k0 += m
    N = k0 + 1
    q = np.empty((N, n))
    dq = np.zeros((N, n))
    ddq = np.zeros((N, n))
    q[0] = W[0]
    k0 = 0
    corner_index = [0]
    for qs, dqs, ddqs in pieces:
        m = qs.shape[0]
        q[k0 + 1:k0 + m + 1] = qs
        dq[k0 + 1:k0 + m + 1] = dqs
        ddq[k0 + 1:k0 + m + 1] = ddqs
        k0 += m
        corner_index.append(k0)
    dq[corner_index] = 0.0      # exactly at rest at every corner
    ddq[corner_index] = 0.0
    t = np.arange(N) * dt
    gidx = {g: int(corner_index[c]) for g, c in zip(ids, goal_corner)}
    ratio = None
    if tl is not None:
        tau = torque(q, dq, ddq)
        with np.errstate(divide="ignore", invalid="ignore"):
            ratio = float(np.max(np.where(np.isfinite(tl), np.abs(tau) / tl, 0.0), initial=0.0))
    traj = Trajectory(t=t, q=q, dq=dq, ddq=ddq, dt=float(dt),
                      goal_times={g: float(t[i]) for g, i in gidx.items()}, goal_index=gidx,
                      waypoints=W, detours=detours, torque_ratio=ratio,
                      static_overload=tuple(overload))
    if body is not None:
        from modarm.motion.bodies import check_bodies

        problems = check_bodies(traj, skeleton, body)
        if problems:
            raise TrajectoryError("the planned trajectory's samples collide: "
                                  + "; ".join(problems))
    return traj


def _piece(qa, qb, m, dt):
    """Samples 1..m of the rest-to-rest move qa -> qb in m steps: (q, dq, ddq), (m, n) each."""
    if m == 0:
        z = np.zeros((0, qa.shape[0]))
        return z, z, z
    T = m * dt
    s, s1, s2 = quintic(np.arange(1, m + 1) / m)
    delta = qb - qa
    # between the end points exactly: (1 - s) qa + s qb can round one ulp past them (a
    # prismatic joint held at its upper limit 0.06 gave 0.060000000000000005, and timor's
    # limit check rejected the sample)
    q = np.clip((1.0 - s)[:, None] * qa + s[:, None] * qb, np.minimum(qa, qb), np.maximum(qa, qb))
    return q, (s1 / T)[:, None] * delta, (s2 / (T * T))[:, None] * delta


def _slow_for_torque(piece, qa, qb, m, dt, torque, limit, margin, grow=1.25, most=80.0):
    """The piece stretched (duration x 1.25 steps, at most ``most`` times) until its torques
    are within ``margin * limit``, or within ``limit`` where the margin is out of reach even
    at the slowest timing; with the samples (index, joint, ratio) where the limit itself is
    out of reach (at rest, or moving at the slowest timing)."""
    finite = np.isfinite(limit)
    if not finite.any():
        return piece, m, []
    lim = limit[finite]
    idx = np.flatnonzero(finite)      # column -> joint
    qs = np.vstack([qa[None], piece[0]])
    static = np.abs(torque(qs, np.zeros_like(qs), np.zeros_like(qs)))[:, finite] / lim
    # the same path points timed ``most`` times slower: velocities / most, accelerations /
    # most^2 (a time scaling of the quintic), the floor that slowing down can reach
    slow = np.abs(torque(piece[0], piece[1] / most, piece[2] / (most * most)))[:, finite] / lim
    floor = np.vstack([static, slow])
    if np.any(floor > 1.0):
        kk, jj = np.nonzero(floor > 1.0)
        over, seen = [], set()
        for k, j in zip(kk, jj):
            if idx[j] not in seen:
                seen.add(idx[j])
                kp = int(k) if k < qs.shape[0] else int(k - qs.shape[0] + 1)
                over.append((kp, int(idx[j]), float(np.max(floor[:, j]))))
        return piece, m, over
    level = margin if np.all(floor <= margin) else 1.0
    m0 = m
    while True:
        tau = np.abs(torque(*piece))[:, finite] / lim
        if np.all(tau <= level):
            return piece, m, []
        if m > most * m0:      # as slow as it gets: within the limit, or reported
            bad = np.flatnonzero(np.any(tau > 1.0, axis=0))
            return piece, m, [(int(np.argmax(tau[:, j])) + 1, int(idx[j]), float(tau[:, j].max()))
                              for j in bad]
        m = max(m + 1, math.ceil(m * grow))
        piece = _piece(qa, qb, m, dt)


def check_trajectory(traj: Trajectory, skeleton: Skeleton, scene: Scene, *, q_min=None,
                     q_max=None, velocity=None) -> list[str]:
    """Re-check a trajectory at every sample (an independent check of its samples): joint
    limits, velocity limits (where given), obstacles; one sentence per problem (empty: fine)."""
    dh = skeleton.dh
    lo = dh.q_min if q_min is None else np.asarray(q_min, dtype=float)
    hi = dh.q_max if q_max is None else np.asarray(q_max, dtype=float)
    out = []
    bad = np.argwhere((traj.q < lo) | (traj.q > hi))
    if bad.size:
        k, j = bad[0]
        out.append(f"t = {traj.t[k]:.3f} s: joint {j + 1} at {traj.q[k, j]:.6g} outside "
                   f"[{lo[j]:.6g}, {hi[j]:.6g}]")
    if velocity is not None:
        vmax = np.asarray(velocity, dtype=float)
        bad = np.argwhere(np.abs(traj.dq) > vmax)
        if bad.size:
            k, j = bad[0]
            out.append(f"t = {traj.t[k]:.3f} s: joint {j + 1} speed {abs(traj.dq[k, j]):.6g} "
                       f"above {vmax[j]:.6g}")
    if scene.obstacles:
        pts = skeleton.points(traj.q)
        hit = np.flatnonzero(scene.collides(pts))
        if hit.size:
            k = int(hit[0])
            out.append(f"t = {traj.t[k]:.3f} s: the skeleton enters an obstacle (clearance "
                       f"{float(scene.clearance(pts[k])):.3g})")
    if not np.allclose(np.diff(traj.t), traj.dt, rtol=0, atol=1e-12 * max(1.0, traj.t[-1])):
        out.append("the samples are not on the time step")
    return out


__all__ = ["DEFAULT_ACCELERATION", "DEFAULT_SPEED", "HoldingChecker", "PathChecker", "Planner",
           "Trajectory", "TrajectoryError", "check_trajectory", "holding_checker",
           "plan_trajectory", "quintic"]
