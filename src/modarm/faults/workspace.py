"""The fault tolerant workspace (paper Secs. 3, 4.2, 4.5), numerically, for any chain.

A point (or pose) is in the k-th order FTWS when every k-ROD, for every frozen angle, still
reaches it. :func:`check_points` decides this for given targets:

* for each k-subset J of the free joints, the frozen angles are swept over a dense grid
  (:func:`modarm.faults.rod.frozen_angle_grid`, 5 degree steps for k = 1 by default) in an
  order where neighbours are consecutive;
* at each angle all still-undecided targets are solved together by the numba
  Levenberg-Marquardt IK of :mod:`modarm.kinematics` (both cores, one thread per target so
  results do not depend on the thread count): first from the previous angle's solution
  (continuation), then from ``n_starts`` random starts, then from ``4 n_starts`` more with a
  larger iteration budget. Only if all fail is the target declared unreachable by that ROD,
  and the (joints, angles) pair reported with the best residual (``miss``: how far the ROD
  stays from the target, a margin outside);
* "refined near failures": after the sweep, surviving targets are re-tested at the angles
  halfway between each grid angle that made some target fail and its neighbours.

"Not reachable" from a finite multi-start is the hard case near a boundary (a miss of
1e-3 is "outside" only at IK tolerance); :func:`ftws_grid` therefore reports a grid-resolution
signed margin to the traced boundary for every sample, and uses the closed form where one is
exact (planar positional chains without limits, :mod:`modarm.faults.planar`).

Structure used: a chain whose first joint turns about the base z axis (no limit) has an
FTWS symmetric about that axis (a free first joint spins every ROD's workspace, and a frozen
one is intersected over all its angles), so an x-z cross-section with x >= 0 determines it
(``FTWSGrid.axisymmetric``).
"""

from __future__ import annotations

import contextlib
from concurrent.futures import Executor
from dataclasses import dataclass, field

import numpy as np

from modarm.errors import RequestError
from modarm.faults import planar as P
from modarm.faults.robots import is_planar, planar_chain, robot_space_default
from modarm.faults.rod import check_order, fault_sets, frozen_angle_grid
from modarm.geometry.rotations import rot_xyz
from modarm.kinematics import _kernels as K
from modarm.kinematics.dh import DHChain
from modarm.kinematics.fk import chain_arrays
from modarm.kinematics.ik import random_q
from modarm.kinematics.jacobian import space_rows
from modarm.scale.executor import executor_slots, get_executor, map_ordered

SPACES = ("position", "pose", "planar-position", "planar-pose")
PLANES = {"xz": (0, 2, 1), "xy": (0, 1, 2), "yz": (1, 2, 0)}


@dataclass(frozen=True)
class FaultCheck:
    """Per-target outcome of :func:`check_points`.

    Attributes
    ----------
    fault_tolerant : ndarray of bool, shape (P,)
    failing_joints : ndarray of int, shape (P, k)
        The first joint set found whose ROD misses the target (-1 where tolerant).
    failing_angles : ndarray, shape (P, k)
        Its frozen angles, radians (nan where tolerant).
    miss : ndarray, shape (P,)
        Best residual ``sqrt(pos_err^2 + rot_err^2)`` of that ROD (nan where tolerant).
    settings : dict
        order, space, n_angles, n_starts, joint_limits, max_iter, seed.
    """

    fault_tolerant: np.ndarray
    failing_joints: np.ndarray
    failing_angles: np.ndarray
    miss: np.ndarray
    settings: dict = field(default_factory=dict)


def targets_4x4(targets, space: str) -> np.ndarray:
    """Targets as world poses, shape (P, 4, 4).

    ``position``: (P, 3); ``planar-position``: (P, 2) or (P, 3); ``pose``: (P, 4, 4);
    ``planar-pose``: (P, 4, 4) or (P, 3) rows ``(x, y, heading_rad)``.
    """
    t = np.asarray(targets, dtype=float)
    if space not in SPACES:
        raise RequestError(f"unknown space {space!r}; expected one of {', '.join(SPACES)}")
    if space in ("pose", "planar-pose") and t.ndim == 3 and t.shape[1:] == (4, 4):
        return np.ascontiguousarray(t)
    if t.ndim != 2:
        raise RequestError(f"targets for space {space!r}: expected shape (P, 3), got {t.shape}")
    T = np.zeros((t.shape[0], 4, 4))
    T[:] = np.eye(4)
    if space == "planar-pose":
        if t.shape[1] != 3:
            raise RequestError(f"planar-pose targets: expected rows (x, y, heading), got {t.shape}")
        c, s = np.cos(t[:, 2]), np.sin(t[:, 2])
        T[:, 0, 0], T[:, 0, 1], T[:, 1, 0], T[:, 1, 1] = c, -s, s, c
        T[:, :2, 3] = t[:, :2]
        return T
    if space == "pose" or t.shape[1] not in ((2, 3) if space == "planar-position" else (3,)):
        raise RequestError(f"targets for space {space!r}: expected shape (P, 3), got {t.shape}")
    T[:, : t.shape[1], 3] = t
    return T


class _Solver:
    """Batched multi-stage IK of one ROD, straight on the numba kernels (no per-call checks)."""

    def __init__(self, rows, max_iter, tol_pos, tol_rot, parallel, limits):
        self.limits = limits
        self.rows = rows
        self.max_iter = max_iter
        self.tol_pos = tol_pos
        self.tol_rot = tol_rot
        self.parallel = parallel

    def solve(self, rod: DHChain, Tt, q0, max_iter):
        Tn, S, dof = q0.shape
        q_out = np.empty((Tn, S, dof))
        ok = np.empty((Tn, S), dtype=np.bool_)
        pe = np.empty((Tn, S))
        re = np.empty((Tn, S))
        it = np.empty((Tn, S), dtype=np.int64)
        params, locked, locked_q, base, tool = chain_arrays(rod)
        lo = np.full(dof, -np.inf)
        hi = np.full(dof, np.inf)
        if self.limits:
            lo = np.ascontiguousarray(rod.free_q_min, dtype=float)
            hi = np.ascontiguousarray(rod.free_q_max, dtype=float)
        # numba's thread pool costs milliseconds per call on a busy machine: worth it only
        # for large batches (the kernels give identical results either way)
        kern = K.ik_solve_flat_parallel if (self.parallel and Tn * S >= 512) else K.ik_solve_flat
        kern(params, locked, locked_q, base, tool, lo, hi, np.ascontiguousarray(Tt),
                  np.ascontiguousarray(q0), self.rows, int(max_iter), self.tol_pos,
                  self.tol_rot, True, q_out, ok, pe, re, it)
        score = np.where(ok, -1.0, pe * pe + re * re)
        best = np.argmin(score, axis=1)
        idx = np.arange(Tn)
        return q_out[idx, best], ok[idx, best], np.sqrt(np.maximum(score[idx, best], 0.0))


def _reach(solver, rod, Tt, warm, starts_a, starts_b, max_iter):
    """Reachability of targets Tt (T, 4, 4) by ``rod``: continuation from ``warm`` (T, dof) or
    None, then random starts. Returns (q (T, dof), ok (T,), miss (T,))."""
    T = Tt.shape[0]
    dof = rod.dof
    q = np.zeros((T, dof))
    ok = np.zeros(T, bool)
    miss = np.full(T, np.inf)
    todo = np.arange(T)
    if warm is not None:
        q1, ok1, m1 = solver.solve(rod, Tt, warm[:, None, :], max_iter)
        q[:], ok[:], miss[:] = q1, ok1, m1
        todo = np.flatnonzero(~ok1)
    for starts, iters in ((starts_a, max_iter), (starts_b, 3 * max_iter)):
        if todo.size == 0:
            break
        q0 = np.broadcast_to(starts, (todo.size,) + starts.shape)
        q2, ok2, m2 = solver.solve(rod, Tt[todo], q0, iters)
        better = ok2 | (m2 < miss[todo])
        q[todo[better]] = q2[better]
        miss[todo[better]] = m2[better]
        ok[todo[ok2]] = True
        todo = todo[~ok2]
    return q, ok, miss


def default_n_angles(order: int) -> int:
    """Frozen angle samples per joint: 72 (5 deg) for k = 1, 24 for k = 2, 12 beyond."""
    return {0: 1, 1: 72, 2: 24}.get(order, 12)


def check_points(chain: DHChain, targets, order: int = 1, *, space: str | None = None,
                 joint_limits: bool = False, n_angles: int | None = None, n_starts: int = 8,
                 max_iter: int = 60, tol_pos: float = 1e-6, tol_rot: float = 1e-5,
                 refine: bool = True, workers: int | None = 1, parallel: bool = False,
                 continuation: bool = True, symmetry: bool = True,
                 rng: np.random.Generator | int | None = 0,
                 executor: Executor | None = None) -> FaultCheck:
    """Decide k-th order general-purpose fault tolerance of targets, numerically.

    Parameters
    ----------
    chain : DHChain
    targets : array_like
        Shape (P, 3) positions, (P, 4, 4) poses, or (P, 3) ``(x, y, heading)`` for
        "planar-pose" (see :func:`targets_4x4`).
    order : int
        k, ``0 <= k < chain.dof``.
    space : str, optional
        "position", "pose", "planar-position" or "planar-pose"; default
        :func:`modarm.faults.robots.robot_space_default`.
    joint_limits : bool
        Respect joint limits in the RODs and freeze only within the limits (off: the
        paper's theory).
    n_angles : int, optional
        Frozen angle samples per joint (default :func:`default_n_angles`).
    n_starts : int
        Random IK starts per target in the second stage (``4 n_starts`` in the third).
    max_iter : int
        LM iterations per start (3x in the last stage).
    tol_pos, tol_rot : float
        IK success tolerances.
    refine : bool
        Re-test survivors halfway around every grid angle that made any target fail.
    workers : int or None
        Processes, each taking a block of targets (None: one per available core when there
        are enough targets). The result does not depend on it: every target's computation
        uses only its own continuation and the same shared random starts, and the refined
        angles are gathered from all blocks before the refinement pass.
    parallel : bool
        Use numba's threads inside the IK kernel for large batches (same results).
    continuation : bool
        Start each angle's IK from the previous angle's solution (off: random starts only;
        the benchmark's baseline).
    symmetry : bool
        For positions and a chain whose first joint turns about the base z axis without
        limit (:func:`is_axisymmetric`), rotate each target about that axis into the
        half-plane ``y = 0, x >= 0`` and solve each distinct ``(r, z)`` once: with joint 1
        free a ROD reaches ``p`` iff it reaches the rotated point, and with joint 1 frozen at
        ``phi`` iff the ROD frozen at ``phi - psi`` does, so reported joint-1 angles are
        shifted back by the rotation ``psi``.
    rng : Generator, int or None
        Seed of the random starts (same seed, same result).
    executor : concurrent.futures.Executor or None
        Run the target blocks on this executor (:mod:`modarm.scale.executor`; 4 blocks per
        slot, for balance) instead of ``workers`` local processes. Same result.

    Returns
    -------
    FaultCheck
    """
    space = space or robot_space_default(chain)
    k = check_order(chain, order)
    Tt = targets_4x4(targets, space)
    rng = np.random.default_rng(rng)
    n_angles = int(n_angles or default_n_angles(k))
    if n_angles < 1 or n_starts < 1:
        raise RequestError(f"need n_angles >= 1 and n_starts >= 1, got {n_angles}, {n_starts}")
    if symmetry and space == "position" and is_axisymmetric(chain, joint_limits) \
            and not chain.locked[0]:
        return _check_symmetric(chain, Tt, k, space=space, joint_limits=joint_limits,
                                n_angles=n_angles, n_starts=n_starts, max_iter=max_iter,
                                tol_pos=tol_pos, tol_rot=tol_rot, refine=refine,
                                workers=workers, parallel=parallel,
                                continuation=continuation, rng=rng, executor=executor)
    base = chain if joint_limits else chain.without_limits()
    plan = []
    for joints in fault_sets(base, k):
        template = base.lock(list(joints), np.zeros(k)) if k else base
        plan.append((tuple(int(j) for j in joints),
                     frozen_angle_grid(base, joints, n_angles, joint_limits),
                     random_q(template, (n_starts,), rng),
                     random_q(template, (4 * n_starts,), rng)))
    cfg = (space, max_iter, tol_pos, tol_rot, parallel, joint_limits, continuation)
    Pn = Tt.shape[0]
    n_blocks = workers if executor is None else 4 * executor_slots(executor)
    groups = _groups(Pn, n_blocks)
    # the caller's executor (any object with submit), else this process (one block) or
    # one local pool for both phases
    with (contextlib.nullcontext(executor) if executor is not None
          else get_executor(None, len(groups))) as ex:
        jobs = [(base, Tt[g], k, plan, cfg) for g in groups]
        parts = map_ordered(_sweep_block, jobs, ex)
        ft = np.empty(Pn, bool)
        fj = np.empty((Pn, k), dtype=int)
        fa = np.empty((Pn, k))
        miss = np.empty(Pn)
        for g, p in zip(groups, parts):
            ft[g], fj[g], fa[g], miss[g] = p[:4]
        if refine and k:
            step = 2 * np.pi / n_angles
            extra_plan = []
            for s_, (joints, grid, sa, sb) in enumerate(plan):
                bad = sorted(set().union(*[p[4][s_] for p in parts]))
                if not bad:
                    continue
                extra = np.unique(np.concatenate([grid[bad] + h * step / 2 for h in (-1.0, 1.0)]),
                                  axis=0)
                if joint_limits:
                    keep = np.all((extra >= base.q_min[list(joints)])
                                  & (extra <= base.q_max[list(joints)]), axis=1)
                    extra = extra[keep]
                extra_plan.append((joints, extra, sa, sb))
            alive = np.flatnonzero(ft)
            if extra_plan and alive.size:
                groups = [alive[g] for g in _groups(alive.size, n_blocks)]
                jobs = [(base, Tt[g], k, extra_plan, cfg) for g in groups]
                parts = map_ordered(_refine_block, jobs, ex)
                for g, p in zip(groups, parts):
                    ft[g], fj[g], fa[g], miss[g] = p[:4]
    settings = {"order": k, "space": space, "n_angles": n_angles, "n_starts": n_starts,
                "max_iter": max_iter, "joint_limits": bool(joint_limits), "refine": refine,
                "tol_pos": tol_pos, "tol_rot": tol_rot}
    return FaultCheck(ft, fj, fa, miss, settings)


def _check_symmetric(chain, Tt, k, **kw) -> FaultCheck:
    """:func:`check_points` on targets rotated into the x-z half-plane (see ``symmetry``)."""
    p = Tt[:, :3, 3]
    psi = np.arctan2(p[:, 1], p[:, 0])
    r = np.hypot(p[:, 0], p[:, 1])
    key = np.round(np.stack([r, p[:, 2]], -1), 12)
    uniq, inv = np.unique(key, axis=0, return_inverse=True)
    inv = np.asarray(inv).reshape(-1)
    U = np.stack([uniq[:, 0], np.zeros(uniq.shape[0]), uniq[:, 1]], -1)
    res = check_points(chain, U, k, symmetry=False, **kw)
    fj = res.failing_joints[inv]
    fa = res.failing_angles[inv].copy()
    first = chain.free[0]
    shift = np.where(fj == first, psi[:, None], 0.0)
    fa = np.where(np.isnan(fa), fa, (fa + shift + np.pi) % (2 * np.pi) - np.pi)
    settings = {**res.settings, "symmetry": "about the first joint axis",
                "distinct_targets": int(uniq.shape[0])}
    return FaultCheck(res.fault_tolerant[inv], fj, fa, res.miss[inv], settings)


def _groups(n: int, workers: int | None) -> list[np.ndarray]:
    """Target index groups, one per block: block ``i`` of ``b`` takes targets ``i, i + b, ...``.

    ``b`` is ``workers`` (None: one per usable core, if n >= 2000). Interleaved rather than
    contiguous, so that every block samples the whole target set alike: the cost of a
    target varies a lot over a grid (outside the workspace every start runs to its
    iteration limit), and contiguous blocks of a grid left one worker idle while another
    finished the expensive rows. No target's result depends on its block.
    """
    if workers is None:
        try:
            import os
            cores = len(os.sched_getaffinity(0))
        except (AttributeError, OSError):  # pragma: no cover
            cores = 1
        workers = cores if n >= 2000 else 1
    w = max(1, min(int(workers), max(n, 1)))
    return [np.arange(i, n, w) for i in range(w)]


def _block_start(job):
    """A block job's solver and its empty answers: all fault tolerant, nothing failing yet."""
    base, Tt, k, plan, (space, max_iter, tol_pos, tol_rot, parallel, limits, cont) = job
    solver = _Solver(space_rows(space), max_iter, tol_pos, tol_rot, parallel, limits)
    Pn = Tt.shape[0]
    answers = (np.ones(Pn, bool), np.full((Pn, k), -1, dtype=int), np.full((Pn, k), np.nan),
               np.full(Pn, np.nan))
    return base, Tt, k, plan, solver, max_iter, cont, answers


def _sweep_block(job):
    """Phase 1 for a block of targets: every joint set, every grid angle, in order."""
    base, Tt, k, plan, solver, max_iter, cont, (ft, fj, fa, miss) = _block_start(job)
    bad_sets = []
    for joints, grid, starts_a, starts_b in plan:
        alive = np.flatnonzero(ft)
        warm = None
        bad = set()
        for g, angles in enumerate(grid):
            if alive.size == 0:
                break
            rod = base.lock(list(joints), angles) if k else base
            q, ok, m = _reach(solver, rod, Tt[alive], warm, starts_a, starts_b, max_iter)
            if np.any(~ok):
                idx = alive[~ok]
                ft[idx] = False
                fj[idx] = joints
                fa[idx] = angles
                miss[idx] = m[~ok]
                bad.add(g)
            alive = alive[ok]
            warm = q[ok] if (rod.dof and cont) else None
        bad_sets.append(bad)
    return ft, fj, fa, miss, bad_sets


def _refine_block(job):
    """Phase 2 for a block of surviving targets: the extra angles of each joint set."""
    base, Tt, _k, plan, solver, max_iter, _cont, (ft, fj, fa, miss) = _block_start(job)
    for joints, extra, starts_a, starts_b in plan:
        for angles in extra:
            alive = np.flatnonzero(ft)
            if alive.size == 0:
                break
            rod = base.lock(list(joints), angles)
            _, ok, m = _reach(solver, rod, Tt[alive], None, starts_a, starts_b, max_iter)
            idx = alive[~ok]
            ft[idx] = False
            fj[idx] = joints
            fa[idx] = angles
            miss[idx] = m[~ok]
    return ft, fj, fa, miss


# ------------------------------------------------------------------------------------------
# grids over a plane cross-section


@dataclass(frozen=True)
class FTWSGrid:
    """A sampled FTWS cross-section.

    Attributes
    ----------
    plane : str
        "xz", "xy" or "yz" (world axes; the third coordinate is ``offset``).
    u, v : ndarray, shape (Nu,), (Nv,)
        Sample coordinates along the plane's first and second axis.
    points : ndarray, shape (Nv, Nu, 3)
        World positions.
    fault_tolerant : ndarray of bool, shape (Nv, Nu)
    failing_joints : ndarray of int, shape (Nv, Nu, k)
    failing_angles : ndarray, shape (Nv, Nu, k)
        Radians; nan / -1 inside.
    margin : ndarray, shape (Nv, Nu)
        Signed distance to the boundary, > 0 inside: exact for the planar closed form,
        else to the traced boundary (midpoints between unlike neighbours; grid resolution).
    boundary : ndarray, shape (B, 2)
        Traced boundary points (u, v).
    annulus : tuple or None
        ``(R_min, R_max)`` when the planar closed form applies and is one annulus.
    axisymmetric : bool
        The FTWS is symmetric about the base z axis (then this x-z half-section with
        ``u = x >= 0`` determines it).
    method : str
        "closed-form" or "numeric".
    settings : dict
    """

    plane: str
    u: np.ndarray
    v: np.ndarray
    points: np.ndarray
    fault_tolerant: np.ndarray
    failing_joints: np.ndarray
    failing_angles: np.ndarray
    margin: np.ndarray
    boundary: np.ndarray
    annulus: tuple | None
    axisymmetric: bool
    method: str
    settings: dict = field(default_factory=dict)


def is_axisymmetric(chain: DHChain, joint_limits: bool = False) -> bool:
    """FTWS symmetric about the base z axis: the base is the identity and the first joint is
    free and unlimited (or limits are ignored)."""
    if chain.locked[0]:
        return False
    lim = np.isfinite(chain.q_min[0]) and np.isfinite(chain.q_max[0]) and \
        chain.q_max[0] - chain.q_min[0] < 2 * np.pi
    return bool(np.allclose(chain.world_T_base, np.eye(4)) and not (joint_limits and lim))


def reach_bound(chain: DHChain) -> float:
    """An upper bound of the distance from the base origin to the tool point."""
    return float(np.sum(np.hypot(chain.a, chain.d)) + np.linalg.norm(chain.n_T_tool[:3, 3]))


def planar_lengths(chain: DHChain) -> np.ndarray | None:
    """Effective link lengths when a planar closed form applies (planar, no locked joints),
    the tool offset folded into the last link; else None."""
    if not is_planar(chain) or chain.locked.any():
        return None
    lengths = np.array(chain.a, dtype=float)
    t = chain.n_T_tool[:2, 3]
    lengths[-1] = float(np.hypot(lengths[-1] + t[0], t[1]))
    return lengths


def trace_boundary(u, v, inside) -> np.ndarray:
    """Midpoints between horizontally or vertically adjacent samples of unlike class.

    Parameters
    ----------
    u, v : ndarray, shape (Nu,), (Nv,)
    inside : ndarray of bool, shape (Nv, Nu)

    Returns
    -------
    ndarray, shape (B, 2)
    """
    U, V = np.meshgrid(u, v)
    pts = []
    dh = inside[:, 1:] != inside[:, :-1]
    pts.append(np.stack([(U[:, 1:] + U[:, :-1])[dh] / 2, V[:, 1:][dh]], -1))
    dv = inside[1:, :] != inside[:-1, :]
    pts.append(np.stack([U[1:, :][dv], (V[1:, :] + V[:-1, :])[dv] / 2], -1))
    return np.concatenate(pts, 0) if pts else np.zeros((0, 2))


def _grid_margin(u, v, inside, boundary) -> np.ndarray:
    if boundary.shape[0] == 0:
        return np.where(inside, np.inf, -np.inf)
    from scipy.spatial import cKDTree

    U, V = np.meshgrid(u, v)
    d, _ = cKDTree(boundary).query(np.stack([U.ravel(), V.ravel()], -1))
    d = d.reshape(U.shape)
    return np.where(inside, d, -d)


def ftws_grid(chain: DHChain, order: int = 1, *, plane: str = "xz", grid: int = 101,
              bounds=None, offset: float = 0.0, space: str | None = None,
              joint_limits: bool = False, method: str = "auto", n_orientations: int = 8,
              rng: np.random.Generator | int | None = 0, **check_kw) -> FTWSGrid:
    """Classify a ``grid x grid`` sample of a plane cross-section as inside/outside the FTWS.

    Parameters
    ----------
    chain : DHChain
    order : int
        k.
    plane : {"xz", "xy", "yz"}
    grid : int
        Samples per axis (>= 2).
    bounds : ((u0, u1), (v0, v1)), optional
        Default: the reach bound ``R`` in every direction; ``u`` in ``[0, R]`` when the FTWS
        is axisymmetric and the plane is "xz".
    offset : float
        The third coordinate of the plane.
    space : str, optional
        Default :func:`robot_space_default`. For "pose", each sample is tested in
        ``n_orientations`` random orientations (the *dextrous* FTWS, Sec. 4.5); for
        "planar-pose", in ``n_orientations`` equally spaced headings.
    joint_limits : bool
    method : {"auto", "closed-form", "numeric"}
        "auto" uses the planar closed form when exact (planar positional, no limits).
    rng : seed of the random IK starts and orientations.
    **check_kw
        Passed to :func:`check_points` (n_angles, n_starts, max_iter, parallel, ...).

    Returns
    -------
    FTWSGrid
    """
    if plane not in PLANES:
        raise RequestError(f"unknown plane {plane!r}; expected one of {', '.join(PLANES)}")
    space = space or robot_space_default(chain)
    if space not in SPACES:
        raise RequestError(f"unknown space {space!r}; expected one of {', '.join(SPACES)}")
    if int(grid) < 2:
        raise RequestError(f"grid needs at least 2 samples per axis, got {grid}")
    k = check_order(chain, order)
    if space.startswith("planar") and plane != "xy":
        raise RequestError(f"space {space!r} lives in the x-y plane; got plane {plane!r}")
    iu, iv, iw = PLANES[plane]
    axisym = is_axisymmetric(chain, joint_limits) and not space.startswith("planar")
    R = reach_bound(chain) * 1.05
    if bounds is None:
        bounds = ((0.0 if (axisym and plane == "xz") else -R, R), (-R, R))
    (u0, u1), (v0, v1) = bounds
    u = np.linspace(u0, u1, int(grid))
    v = np.linspace(v0, v1, int(grid))
    U, V = np.meshgrid(u, v)
    pts = np.zeros(U.shape + (3,))
    pts[..., iu], pts[..., iv], pts[..., iw] = U, V, offset
    flat = pts.reshape(-1, 3)
    lengths = planar_lengths(chain)
    closed = (lengths is not None and not joint_limits and space == "planar-position"
              and plane == "xy" and offset == 0.0)
    if method == "closed-form" and not closed:
        raise RequestError("the closed form applies only to planar positional chains "
                           "without joint limits, in the x-y plane")
    annulus = None
    rng = np.random.default_rng(rng)
    settings = {"order": k, "space": space, "plane": plane, "grid": int(grid),
                "bounds": [[float(u0), float(u1)], [float(v0), float(v1)]],
                "offset": float(offset), "joint_limits": bool(joint_limits)}
    if closed and method != "numeric":
        radii = P.ftws_radii(lengths, k)
        r = np.linalg.norm(flat[:, :2], axis=1)
        inside = P.contains(radii, r)
        fj, fa = planar_failing(lengths, k, flat[:, :2], inside)
        margin = P.radial_margin(radii, r).reshape(U.shape)
        if len(radii) == 1:
            annulus = (float(radii[0][0]), float(radii[0][1]))
        inside = inside.reshape(U.shape)
        settings.update({"method": "closed-form", "radii": [list(x) for x in radii]})
        boundary = trace_boundary(u, v, inside)
        return FTWSGrid(plane, u, v, pts, inside, fj.reshape(U.shape + (k,)),
                        fa.reshape(U.shape + (k,)), margin, boundary, annulus, axisym,
                        "closed-form", settings)
    targets, n_or = _grid_targets(flat, space, n_orientations, rng)
    res = check_points(chain, targets, k, space=space, joint_limits=joint_limits, rng=rng,
                       **check_kw)
    ft = res.fault_tolerant.reshape(-1, n_or)
    inside = ft.all(axis=1)
    first_bad = np.argmin(ft, axis=1)
    rows = np.arange(flat.shape[0]) * n_or + first_bad
    fj = np.where(inside[:, None], -1, res.failing_joints[rows])
    fa = np.where(inside[:, None], np.nan, res.failing_angles[rows])
    inside = inside.reshape(U.shape)
    boundary = trace_boundary(u, v, inside)
    margin = _grid_margin(u, v, inside, boundary)
    settings.update({"method": "numeric", "orientations": n_or, **res.settings})
    return FTWSGrid(plane, u, v, pts, inside, fj.reshape(U.shape + (k,)),
                    fa.reshape(U.shape + (k,)), margin, boundary, None, axisym, "numeric",
                    settings)


def random_rotations(n: int, rng) -> np.ndarray:
    """Uniform random rotations (unit quaternions), shape (n, 3, 3)."""
    q = rng.normal(size=(n, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    w, x, y, z = q.T
    return np.stack([
        np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)], -1),
        np.stack([2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)], -1),
        np.stack([2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)], -1),
    ], 1)


def _grid_targets(flat, space, n_orientations, rng):
    """Targets for grid positions (N, 3): the positions, or N x O poses."""
    if space in ("position", "planar-position"):
        return flat if space == "position" else flat[:, :2], 1
    O = max(1, int(n_orientations))
    N = flat.shape[0]
    T = np.zeros((N, O, 4, 4))
    T[:] = np.eye(4)
    T[..., :3, 3] = flat[:, None, :]
    if space == "pose":
        T[..., :3, :3] = random_rotations(O, rng)[None]
    else:
        h = 2 * np.pi * np.arange(O) / O
        T[..., :3, :3] = rot_xyz(np.stack([np.zeros(O), np.zeros(O), h], -1))[None]
    return T.reshape(N * O, 4, 4), O


def planar_rod_reaches(lengths, joints, angles, points) -> np.ndarray:
    """Exact reachability of points by a planar ROD (no limits), from Eq. (*) of planar.py.

    Frozen joints merge links rigidly; a frozen prefix (base joint frozen) is a fixed vector.

    Parameters
    ----------
    lengths : array_like, shape (n,)
    joints : sequence of int, frozen joints
    angles : array_like, shape (k,) or (A, k)
        Frozen module angles (radians).
    points : array_like, shape (N, 2)

    Returns
    -------
    ndarray of bool, shape (A, N) (or (N,) for one angle set)
    """
    lengths = np.asarray(lengths, float)
    n = lengths.size
    angles = np.asarray(angles, float)
    single = angles.ndim == 1
    angles = np.atleast_2d(angles)
    pts = np.asarray(points, float)
    frozen = {int(j): c for c, j in enumerate(joints)}
    out = np.empty((angles.shape[0], pts.shape[0]), bool)
    for a, ang in enumerate(angles):
        # walk the chain: heading accumulates frozen angles; free joints start a new group
        prefix = 0j
        groups = []
        heading = 0.0
        cur = None
        for i in range(n):
            if i in frozen:
                heading += ang[frozen[i]]
            else:
                if cur is not None:
                    groups.append(abs(cur))
                cur = 0j
                heading = 0.0
            vec = lengths[i] * np.exp(1j * heading)
            if cur is None:
                prefix += vec
            else:
                cur += vec
        groups.append(abs(cur))
        lo, hi = P.annulus(groups)
        r = np.abs(pts[:, 0] + 1j * pts[:, 1] - prefix)
        out[a] = (r >= lo - 1e-9) & (r <= hi + 1e-9)
    return out[0] if single else out


def planar_failing(lengths, order, points, inside, n_angles: int | None = None):
    """A failing (joints, angles) pair for every outside point, by the exact ROD test.

    Returns (joints (N, k) int, angles (N, k)), -1 / nan for inside points (or where no
    sampled angle fails: the boundary between samples)."""
    N = points.shape[0]
    fj = np.full((N, order), -1, int)
    fa = np.full((N, order), np.nan)
    if order == 0:
        return fj, fa
    todo = np.flatnonzero(~inside)
    chain = planar_chain(lengths)
    for joints in fault_sets(chain, order):
        if todo.size == 0:
            break
        grid = frozen_angle_grid(chain, joints, n_angles or default_n_angles(order))
        reach = planar_rod_reaches(lengths, joints, grid, points[todo])  # (A, T)
        miss = ~reach
        hit = miss.any(axis=0)
        first = np.argmax(miss, axis=0)
        fj[todo[hit]] = joints
        fa[todo[hit]] = grid[first[hit]]
        todo = todo[~hit]
    return fj, fa


# ------------------------------------------------------------------------------------------
# critical values (Sec. 4.2, Fig. 8): images of postures where the full Jacobian is singular


def _sigma_min(chain, q, rows):
    from modarm.kinematics.jacobian import fk_jacobian

    T, J = fk_jacobian(chain, q)
    s = np.linalg.svd(J[..., rows, :], compute_uv=False)[..., -1]
    return T, s


def critical_values(chain: DHChain, space: str | None = None, *, plane: str = "xz",
                    n: int = 3000, iters: int = 60, rng=0, tol: float = 1e-6) -> np.ndarray:
    """Sample the critical values of the full chain: tool positions at singular postures.

    Random postures are driven to the singular set by Newton steps on the smallest singular
    value ``sigma(q)`` of the task Jacobian (position rows: ``q <- q - sigma grad / |grad|^2``,
    forward-difference gradient); converged postures' tool points are returned. For a planar
    chain the critical values are exactly the circles ``|sum +-l_i|`` (see
    :func:`modarm.faults.planar.critical_radii`), sampled instead.

    Returns
    -------
    ndarray, shape (M, 2)
        Cross-section coordinates ``(u, v)`` of the plane (for an axisymmetric chain and the
        "xz" plane, ``u`` is the distance from the first axis).
    """
    space = space or robot_space_default(chain)
    iu, iv, _ = PLANES.get(plane, (0, 2, 1))
    rng = np.random.default_rng(rng)
    lengths = planar_lengths(chain)
    if lengths is not None and space.startswith("planar"):
        radii = P.critical_radii(lengths)
        t = np.linspace(0, 2 * np.pi, 361)
        pts = np.concatenate([np.stack([r * np.cos(t), r * np.sin(t)], -1) for r in radii])
        return pts
    rows = list(space_rows("planar-position" if space.startswith("planar") else "position"))
    base = chain.without_limits()
    q = random_q(base, (n,), rng)
    eye = np.eye(base.dof)[None]
    for _ in range(iters):
        _, s = _sigma_min(base, q, rows)
        # central differences with a step below sigma: sigma is smooth away from its zeros
        h = np.clip(0.1 * s, 1e-9, 1e-5)[:, None, None]
        _, sp = _sigma_min(base, q[:, None, :] + h * eye, rows)
        _, sm = _sigma_min(base, q[:, None, :] - h * eye, rows)
        grad = (sp - sm) / (2 * h[:, :, 0])
        g2 = np.sum(grad * grad, axis=1)
        step = np.where(g2 > 1e-18, s / np.maximum(g2, 1e-18), 0.0)
        q = q - np.clip(step, 0, 0.5)[:, None] * grad
    T, s = _sigma_min(base, q, rows)
    keep = s < tol * max(1.0, reach_bound(chain))
    p = T[keep, :3, 3]
    if is_axisymmetric(chain) and plane == "xz":
        return np.stack([np.hypot(p[:, 0], p[:, 1]), p[:, 2]], -1)
    return np.stack([p[:, iu], p[:, iv]], -1)


# ------------------------------------------------------------------------------------------
# radial monotonicity: the boundary along rays by bisection


def ray_boundary(chain: DHChain, order: int, centre, directions, r_max: float, *,
                 steps: int = 14, space: str | None = None, **check_kw) -> np.ndarray:
    """Distance from ``centre`` to the FTWS boundary along each ray, by bisection.

    Uses the monotonic nature of reach along a ray from an inside point of an FTWS without
    holes (star-shaped about ``centre``, e.g. Table 3's, Sec. 4.5): each bisection step
    classifies one point per ray, all rays in one :func:`check_points` call, so ``steps``
    calls locate every crossing to ``r_max / 2**steps``.

    Parameters
    ----------
    chain : DHChain
    order : int
    centre : array_like, shape (3,)
        An inside point (checked).
    directions : array_like, shape (D, 3)
        Ray directions (normalised here).
    r_max : float
        Search radius; rays still inside at ``r_max`` return ``inf``.
    steps : int
    space : str, optional
        A positional space ("position" or "planar-position").
    **check_kw
        Passed to :func:`check_points`.

    Returns
    -------
    ndarray, shape (D,)
    """
    space = space or robot_space_default(chain)
    if space not in ("position", "planar-position"):
        raise RequestError(f"ray_boundary works on positional spaces, got {space!r}")
    c = np.asarray(centre, dtype=float).reshape(3)
    d = np.asarray(directions, dtype=float).reshape(-1, 3)
    d = d / np.linalg.norm(d, axis=1, keepdims=True)

    def inside(p):
        t = p if space == "position" else p[:, :2]
        return check_points(chain, t, order, space=space, **check_kw).fault_tolerant

    if not inside(c[None])[0]:
        raise RequestError(f"ray_boundary: the centre {c.tolist()} is not in the FTWS")
    lo = np.zeros(d.shape[0])
    hi = np.full(d.shape[0], float(r_max))
    out_far = ~inside(c + hi[:, None] * d)
    for _ in range(int(steps)):
        mid = 0.5 * (lo + hi)
        ok = inside(c + mid[:, None] * d)
        lo = np.where(ok, mid, lo)
        hi = np.where(ok, hi, mid)
    return np.where(out_far, 0.5 * (lo + hi), np.inf)
