"""ft-check's machinery: is each target in the k-th order FTWS? (paper Secs. 3, 4.2, 4.5)

A point (or pose) is in the k-th order FTWS when every k-ROD, for every frozen value, still
reaches it. :func:`check_points` decides this for given targets, numerically, for any chain:

* for each k-subset J of the free joints, the frozen values are swept over a dense grid
  (:func:`modarm.faults.rod.frozen_angle_grid`, 5 degree steps for k = 1 by default; a
  prismatic joint's stroke in as many steps) in an order where neighbours are consecutive;
* at each value all still-undecided targets are solved together by the numba
  Levenberg-Marquardt IK of :mod:`modarm.kinematics` (:func:`modarm.kinematics.ik.ik_flat`;
  both cores, one thread per target so results do not depend on the thread count): first
  from the previous value's solution (continuation), then from ``n_starts`` random starts,
  then from ``4 n_starts`` more with a larger iteration budget. Only if all fail is the target
  declared unreachable by that ROD, and the (joints, values) pair reported with the best
  residual (``miss``: how far the ROD stays from the target, a margin outside). The numba
  sweep (:mod:`modarm.faults._sweep_kernels`, the default without a ``posture_check``) runs
  these stages per target for all of a joint set's values in one call, with a secant
  predictor in front of the continuation, and declares a target unreachable at once where a
  lower bound of its distance to the ROD's reach exceeds the tolerance (no start could
  succeed there); the refinement then continues along its values too;
* "refined near failures": after the sweep, surviving targets are re-tested at the values
  halfway between each grid value that made some target fail and its neighbours.

Joint limits: off by default (the paper's theory drops the revolute limits; a prismatic joint
always keeps its stroke, :meth:`DHChain.without_limits`).

The world the arm works in: with a ``posture_check`` (a design's obstacles, link volumes,
self-collision and holding torques, :func:`modarm.design.posture_check.posture_check`) a ROD
reaches a target only with a posture that meets them too. Every start's solution is then
scored (not only the first success), and the best valid one is kept; ``miss`` is the residual
plus that posture's penetration depths and torque term.

Structure used: a chain whose first joint turns about the base z axis (revolute, no limit) has
an FTWS symmetric about that axis, so targets are solved once per distinct ``(r, z)``
(``symmetry``). Cross-sections and boundaries built on this are :mod:`modarm.faults.workspace`.
"""

from __future__ import annotations

import contextlib
import math
from concurrent.futures import Executor, ThreadPoolExecutor
from dataclasses import dataclass, field

import numpy as np

from modarm.errors import RequestError
from modarm.faults.robots import robot_space_default
from modarm.faults.rod import check_order, default_n_angles, fault_sets, frozen_angle_grid
from modarm.kinematics.dh import DHChain
from modarm.kinematics.ik import best_start, ik_flat, random_q
from modarm.kinematics.jacobian import space_rows
from modarm.kinematics.targets import SPACES, as_targets
from modarm.scale.executor import executor_slots, get_executor, map_ordered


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
        Best residual ``sqrt(pos_err^2 + rot_err^2)`` of that ROD (nan where tolerant); where
        the sweep kernel proved the target out of the ROD's reach without IK, that proof's
        lower bound of the distance instead (:func:`modarm.faults._sweep_kernels.
        reach_lower_bound`; exact for the Table 3 template).
    settings : dict
        order, space, n_angles, n_starts, joint_limits, max_iter, seed.
    prismatic : ndarray of bool, shape (n,), or None
        Which joints of the chain are prismatic (their frozen values are lengths).
    certified : ndarray of bool, shape (P,), or None
        With ``certify``: the targets whose fault tolerance is proved for every frozen value
        (:mod:`modarm.faults.certify`); None when not asked.
    margin : ndarray, shape (P,), or None
        Their certified margin: a lower bound, over every frozen value, of the smallest
        singular value of the ROD Jacobian at a proved posture (nan where not certified).
    verdicts : tuple of str
        Per target "certified", "sampled, not certified: <reason>", or "fails ..." (empty
        without ``certify``).

    ``success``, ``status`` and ``message`` summarise the check like scipy's
    ``OptimizeResult``: success when every target is fault tolerant (status 0), else status 1.
    """

    fault_tolerant: np.ndarray
    failing_joints: np.ndarray
    failing_angles: np.ndarray
    miss: np.ndarray
    settings: dict = field(default_factory=dict)
    prismatic: np.ndarray | None = None
    certified: np.ndarray | None = None
    margin: np.ndarray | None = None
    verdicts: tuple = ()

    @property
    def success(self) -> bool:
        """Every target is k-fault tolerant."""
        return bool(np.all(self.fault_tolerant))

    @property
    def status(self) -> int:
        """0 when every target is fault tolerant, 1 when some are not."""
        return 0 if self.success else 1

    @property
    def message(self) -> str:
        """One line: how many targets are fault tolerant, and the first failure found."""
        P = int(np.size(self.fault_tolerant))
        k = self.settings.get("order", self.failing_joints.shape[-1])
        bad = np.flatnonzero(~np.asarray(self.fault_tolerant))
        if bad.size == 0:
            cert = "" if self.certified is None else \
                f" ({int(np.sum(self.certified))} certified, the others sampled)"
            return f"all {P} targets are {k}-fault tolerant{cert}"
        i = int(bad[0])
        what = ", ".join(_frozen_phrase(int(j), float(a), self.prismatic)
                         for j, a in zip(self.failing_joints[i], self.failing_angles[i]))
        return (f"{bad.size} of {P} targets are not {k}-fault tolerant (first: target {i + 1}, "
                f"{what}; miss {self.miss[i]:.3g})")


def _frozen_phrase(j: int, value: float, prismatic) -> str:
    if prismatic is not None and bool(prismatic[j]):
        return f"joint {j + 1} frozen at {value:.4g}"
    return f"joint {j + 1} frozen at {math.degrees(value):.1f} deg"


def targets_4x4(targets, space: str) -> np.ndarray:
    """Targets as world poses, shape (P, 4, 4): a flat list of the space's targets
    (:func:`modarm.kinematics.targets.as_targets`; ``planar-pose`` rows are
    ``(x, y, heading_rad)``)."""
    t = np.asarray(targets, dtype=float)
    if space not in SPACES:
        raise RequestError(f"unknown space {space!r}; expected one of {', '.join(SPACES)}")
    pose_like = space in ("pose", "planar-pose") and t.ndim == 3 and t.shape[1:] == (4, 4)
    if not pose_like and t.ndim != 2:
        raise RequestError(f"targets for space {space!r}: expected shape (P, 3), got {t.shape}")
    try:
        return np.ascontiguousarray(as_targets(t, space))
    except RequestError:
        want = "(P, 4, 4)" if space == "pose" else "(P, 3)"
        raise RequestError(f"targets for space {space!r}: expected shape {want}, "
                           f"got {t.shape}") from None


class _Solver:
    """Batched multi-stage IK of one ROD: :func:`modarm.kinematics.ik.ik_flat` on the ROD's
    model (its own limits: with ``joint_limits`` off the chain is ``without_limits()``)."""

    def __init__(self, rows, max_iter, tol_pos, tol_rot, parallel, posture_check=None):
        self.rows = rows
        self.max_iter = max_iter
        self.tol_pos = tol_pos
        self.tol_rot = tol_rot
        self.parallel = parallel
        self.posture_check = posture_check

    def solve(self, rod: DHChain, Tt, q0, max_iter):
        """Best start per target: ``(q (T, dof), ok (T,), miss (T,))``, ``miss`` the residual
        ``sqrt(pos_err^2 + rot_err^2)`` (0 where solved)."""
        Tn, S, dof = q0.shape
        pc = self.posture_check
        # numba's thread pool costs milliseconds per call on a busy machine: worth it only
        # for large batches (the kernels give identical results either way)
        res = ik_flat(rod.kernel_model(), np.ascontiguousarray(Tt), np.ascontiguousarray(q0),
                      self.rows, max_iter=int(max_iter), tol_pos=self.tol_pos,
                      tol_rot=self.tol_rot, stop_first=pc is None,
                      parallel=self.parallel and Tn * S >= 512)
        if pc is None:
            res = best_start(res)
            score = np.where(res.success, -1.0,
                             res.pos_err * res.pos_err + res.rot_err * res.rot_err)
            return res.q, res.success, np.sqrt(np.maximum(score, 0.0))
        # every start's posture, scored in the task's world: the first valid one, else the
        # one closest to valid (residual + depths + torque term)
        phys = pc(rod.locked, rod.full_q(res.q.reshape(-1, dof))).reshape(Tn, S)
        ok = res.success & (phys == 0.0)
        miss = np.hypot(res.pos_err, res.rot_err) + phys
        best = np.argmin(np.where(ok, -1.0, miss), axis=1)
        idx = np.arange(Tn)
        return (res.q[idx, best], ok[idx, best],
                np.where(ok[idx, best], 0.0, miss[idx, best]))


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


def check_points(chain: DHChain, targets, order: int = 1, *, space: str | None = None,
                 joint_limits: bool = False, n_angles: int | None = None, n_starts: int = 8,
                 max_iter: int = 60, tol_pos: float = 1e-6, tol_rot: float = 1e-5,
                 refine: bool = True, workers: int | None = 1, parallel: bool = False,
                 continuation: bool = True, symmetry: bool = True,
                 rng: np.random.Generator | int | None = 0,
                 executor: Executor | None = None, certify: bool = False,
                 posture_check=None, kernel: bool = True) -> FaultCheck:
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
    certify : bool
        Then certify every target the sampling passed, for order 1
        (:func:`modarm.faults.certify.attach_certificate`): the result's ``certified``,
        ``margin`` and ``verdicts``; a failure the certified check finds between the samples
        makes the target not fault tolerant. With a ``posture_check`` only the reach is
        proved: no target is then ``certified`` (verdict "sampled: reach certified, ...").
    posture_check : callable, optional
        The world the arm works in (:class:`modarm.design.posture_check.PostureCheck`):
        ``posture_check(locked (n,) bool, q (R, n)) -> (R,)`` scores full postures, 0 where
        valid. A ROD then reaches a target only with a valid posture; the symmetry about the
        first axis is not used (obstacles break it).
    kernel : bool
        Sweep each joint set's frozen values in one numba call per block
        (:mod:`modarm.faults._sweep_kernels`: the stages below with a secant predictor in
        front, and the refinement continuing along its values); False: the reference loop
        in Python, one batched IK call per frozen value and stage (always with a
        ``posture_check``). Both run the same stages; the kernel adds a start in front of
        them (and, for positions without limits, a light Newton corrector in front of the
        predictor's and the continuation's LM solves), and its refinement continues from
        the last value's solution where the reference's starts afresh. So the postures
        found differ, and a (target, value) near the boundary of what the IK reaches may
        be decided differently (rarely; every success is a posture within the tolerances
        either way; on Table 3 and the tests' grids the arrays are identical).

    Returns
    -------
    FaultCheck
    """
    space = space or robot_space_default(chain)
    if certify:
        from modarm.faults.certify import attach_certificate
        res = check_points(chain, targets, order, space=space, joint_limits=joint_limits,
                           n_angles=n_angles, n_starts=n_starts, max_iter=max_iter,
                           tol_pos=tol_pos, tol_rot=tol_rot, refine=refine, workers=workers,
                           parallel=parallel, continuation=continuation, symmetry=symmetry,
                           rng=rng, executor=executor, posture_check=posture_check,
                           kernel=kernel)
        res = attach_certificate(chain, targets, res, space=space, joint_limits=joint_limits,
                                 workers=workers, executor=executor)
        return res if posture_check is None else _reach_only_certificate(res, posture_check)
    k = check_order(chain, order)
    Tt = targets_4x4(targets, space)
    rng = np.random.default_rng(rng)
    n_angles = int(n_angles or default_n_angles(k))
    if n_angles < 1 or n_starts < 1:
        raise RequestError(f"need n_angles >= 1 and n_starts >= 1, got {n_angles}, {n_starts}")
    if posture_check is not None and posture_check.n != chain.n:
        raise RequestError(f"posture_check: expected a check of a {chain.n}-joint chain, got "
                           f"one of {posture_check.n} joints")
    if symmetry and space == "position" and is_axisymmetric(chain, joint_limits) \
            and not chain.locked[0] and posture_check is None:
        return _check_symmetric(chain, Tt, k, space=space, joint_limits=joint_limits,
                                n_angles=n_angles, n_starts=n_starts, max_iter=max_iter,
                                tol_pos=tol_pos, tol_rot=tol_rot, refine=refine,
                                workers=workers, parallel=parallel,
                                continuation=continuation, rng=rng, executor=executor,
                                kernel=kernel)
    base = chain if joint_limits else chain.without_limits()
    plan = []
    for joints in fault_sets(base, k):
        template = base.lock(list(joints), np.zeros(k)) if k else base
        plan.append((tuple(int(j) for j in joints),
                     frozen_angle_grid(base, joints, n_angles, joint_limits),
                     random_q(template, (n_starts,), rng),
                     random_q(template, (4 * n_starts,), rng)))
    kern = bool(kernel) and posture_check is None
    cfg = (space, max_iter, tol_pos, tol_rot, parallel, joint_limits, continuation,
           posture_check, kern, 1)
    Pn = Tt.shape[0]
    n_blocks = workers if executor is None else 4 * executor_slots(executor)
    # the kernel without an executor: one block in this process, its blocks threads (the
    # kernel releases the GIL; no process pool to start, nothing pickled; the same answers)
    threaded = kern and executor is None
    groups = _groups(Pn, n_blocks)
    if threaded:
        cfg = cfg[:-1] + (len(groups),)
        groups = [np.arange(Pn)]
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
            extra_plan = []
            for s_, (joints, grid, sa, sb) in enumerate(plan):
                bad = sorted(set().union(*[p[4][s_] for p in parts]))
                if not bad:
                    continue
                js = list(joints)
                step = _grid_steps(base, js, n_angles)
                extra = np.unique(np.concatenate([grid[bad] + h * step / 2 for h in (-1.0, 1.0)]),
                                  axis=0)
                # within the limits where they hold (always a prismatic joint's stroke)
                held = base.prismatic[js] | bool(joint_limits)
                if held.any():
                    keep = np.all(~held | ((extra >= base.q_min[js]) & (extra <= base.q_max[js])),
                                  axis=1)
                    extra = extra[keep]
                extra_plan.append((joints, extra, sa, sb))
            alive = np.flatnonzero(ft)
            if extra_plan and alive.size:
                groups = [alive[g] for g in _groups(alive.size, n_blocks)]
                if threaded:
                    cfg = cfg[:-1] + (len(groups),)
                    groups = [alive]
                jobs = [(base, Tt[g], k, extra_plan, cfg) for g in groups]
                parts = map_ordered(_refine_block, jobs, ex)
                for g, p in zip(groups, parts):
                    ft[g], fj[g], fa[g], miss[g] = p[:4]
    settings = {"order": k, "space": space, "n_angles": n_angles, "n_starts": n_starts,
                "max_iter": max_iter, "joint_limits": bool(joint_limits), "refine": refine,
                "tol_pos": tol_pos, "tol_rot": tol_rot}
    if posture_check is not None:
        settings["physical"] = posture_check.what
    return FaultCheck(ft, fj, fa, miss, settings, prismatic=chain.prismatic.copy())


def _grid_steps(chain: DHChain, joints, n_angles: int) -> np.ndarray:
    """Per joint of a set, the step of its frozen value grid for the refinement: a revolute
    joint's 2 pi / n_angles (the circle's step, also used within limits), a prismatic joint's
    stroke / (n_angles - 1)."""
    out = np.full(len(joints), 2 * np.pi / n_angles)
    for c, j in enumerate(joints):
        if chain.prismatic[j]:
            out[c] = (chain.q_max[j] - chain.q_min[j]) / max(n_angles - 1, 1)
    return out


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
    return FaultCheck(res.fault_tolerant[inv], fj, fa, res.miss[inv], settings,
                      prismatic=res.prismatic)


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
    base, Tt, k, plan, (space, max_iter, tol_pos, tol_rot, parallel, _limits, cont, pc,
                        _kernel, _threads) = job
    solver = _Solver(space_rows(space), max_iter, tol_pos, tol_rot, parallel, pc)
    Pn = Tt.shape[0]
    answers = (np.ones(Pn, bool), np.full((Pn, k), -1, dtype=int), np.full((Pn, k), np.nan),
               np.full(Pn, np.nan))
    return base, Tt, k, plan, solver, max_iter, cont, answers


def _kernel_sweep(job, refine: bool):
    """:func:`_sweep_block` (or, with ``refine``, :func:`_refine_block`) by the numba kernel
    :func:`modarm.faults._sweep_kernels.sweep_rod`: one call per joint set, no Python per
    frozen value. Same stages as :func:`_reach`, with the secant predictor in front (see
    there); the refinement continues along its sorted extra values too."""
    from modarm.faults import _sweep_kernels as SK

    base, Tt, k, plan, solver, max_iter, cont, (ft, fj, fa, miss) = _block_start(job)
    threads = max(1, min(int(job[4][9]), Tt.shape[0]))
    model = base.kernel_model()
    targets = np.ascontiguousarray(Tt, dtype=float)
    rows = solver.rows
    sets = []
    for joints, grid, starts_a, starts_b in plan:
        locked = np.array(base.locked, dtype=np.bool_)
        jcols = np.array(joints, dtype=np.int64)
        locked[jcols] = True
        grid = np.ascontiguousarray(grid, dtype=float).reshape(len(grid), k)
        args = (model, locked, jcols, grid, targets, rows,
                np.ascontiguousarray(starts_a, dtype=float),
                np.ascontiguousarray(starts_b, dtype=float), int(max_iter),
                float(solver.tol_pos), float(solver.tol_rot), bool(cont), bool(cont), True,
                True, ft)
        sets.append((joints, grid, args, np.empty(Tt.shape[0], dtype=np.int64),
                     np.zeros((threads, grid.shape[0]), dtype=np.bool_),
                     np.zeros((threads, 11), dtype=np.int64)))

    def run(w):
        # thread w takes targets w, w + threads, ... through every joint set in turn: a
        # target's sets stay in order, and no thread waits for another between sets
        for _joints, _grid, args, fail_g, bad, n_evals in sets:
            SK.sweep_rod(*args, fail_g, miss, bad[w], n_evals[w], w, threads)

    if threads == 1:
        run(0)
    else:   # the kernel releases the GIL; this thread takes w = 0
        with ThreadPoolExecutor(threads - 1) as pool:
            futures = [pool.submit(run, w) for w in range(1, threads)]
            run(0)
            for f in futures:
                f.result()
    bad_sets = []
    for joints, grid, _args, fail_g, bad, _n in sets:
        idx = np.flatnonzero(fail_g >= 0)      # a target fails in one set at most
        fj[idx] = joints
        fa[idx] = grid[fail_g[idx]]
        bad_sets.append(set(np.flatnonzero(bad.any(axis=0)).tolist()))
    return (ft, fj, fa, miss) if refine else (ft, fj, fa, miss, bad_sets)


def _sweep_block(job):
    """Phase 1 for a block of targets: every joint set, every grid angle, in order."""
    if job[4][8]:
        return _kernel_sweep(job, refine=False)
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
    if job[4][8]:
        return _kernel_sweep(job, refine=True)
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


def _reach_only_certificate(fc: FaultCheck, posture_check) -> FaultCheck:
    """A certificate of the reach alone, said so: with a posture check the obstacles,
    self-collision and torques are checked at the samples only, so no target is certified
    (the reach proof can still turn a sampled pass into a failure between the samples)."""
    from dataclasses import replace

    verdicts = tuple(v if v != "certified" else
                     "sampled: reach certified, the task's world at the samples"
                     for v in fc.verdicts)
    P = fc.fault_tolerant.size
    settings = {**fc.settings, "reach_certified": int(np.sum(fc.certified))}
    return replace(fc, certified=np.zeros(P, bool), margin=np.full(P, np.nan),
                   verdicts=verdicts, settings=settings)


def is_axisymmetric(chain: DHChain, joint_limits: bool = False) -> bool:
    """FTWS symmetric about the base z axis: the base is the identity and the first joint is
    free, revolute and unlimited (or limits are ignored)."""
    if chain.locked[0] or chain.prismatic[0]:
        return False
    lim = np.isfinite(chain.q_min[0]) and np.isfinite(chain.q_max[0]) and \
        chain.q_max[0] - chain.q_min[0] < 2 * np.pi
    return bool(np.allclose(chain.world_T_base, np.eye(4)) and not (joint_limits and lim))


