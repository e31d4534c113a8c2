"""The whole analysis: a fault tolerant trajectory for a closed path, or the proof of none.

A **fault tolerant trajectory** is a continuous periodic ``beta(alpha)`` through acceptable
postures (paper Fig. 12): :func:`fault_tolerant_trajectory` computes the preimage
(:mod:`~modarm.faults.trajectory.preimage`, or :mod:`~modarm.faults.trajectory.planar3r` in
closed form), the acceptable set (:mod:`~modarm.faults.trajectory.rod_tracking`) and searches
the grid (:mod:`~modarm.faults.trajectory.cycle_search`); :func:`alternate_trajectory` follows
the path after a failure.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from modarm.errors import RequestError
from modarm.faults.trajectory.common import (
    joint_distance,
    periodic_joints,
    task_rows,
    task_space,
    wrap,
)
from modarm.faults.trajectory.cycle_search import Edges, build_edges, find_cycle, step_threshold
from modarm.faults.trajectory.planar3r import planar3r_of, planar3r_preimage
from modarm.faults.trajectory.preimage import Preimage, continuation_preimage, newton_project
from modarm.faults.trajectory.rod_tracking import (
    Acceptability,
    _rod_sigma_along,
    acceptability,
    track_rods,
)
from modarm.kinematics.dh import DHChain


@dataclass
class TrajectoryResult:
    """A fault tolerant trajectory, or the proof on the grid that none exists.

    Attributes
    ----------
    fault_tolerant : bool
    reason : str or None
        Why none exists (None when found).
    blocking_joints : list of int
        0-based joints whose failure alone leaves no fault tolerant trajectory.
    empty_column : int or None
        A path sample where no posture is acceptable (the simplest proof), if any.
    path : ndarray, shape (NA, m)
    alpha : ndarray, shape (NA,)
    q : ndarray, shape (NA, n) or None
        The trajectory's module joint angles (radians).
    beta : ndarray, shape (NA,) or None; sheet : ndarray of int or None
        Grid beta and sheet of the (unsmoothed) grid trajectory.
    margin : float or None
        Smallest ROD sigma_min along the whole path over every joint and failure sample.
    max_step : float or None
        Largest joint step between consecutive samples (rad), wrap-around included.
    pre : Preimage; acc : Acceptability
    threshold : float
        Joint step bound of the search (rad).
    rod_sigma : ndarray, shape (NA, n) or None
        For the trajectory: joint j frozen at sample i, the smallest sigma_min of the ROD's
        Jacobian along the whole repeating path.
    window : int
    smoothed : bool
    """

    fault_tolerant: bool
    reason: str | None
    blocking_joints: list
    empty_column: int | None
    path: np.ndarray
    alpha: np.ndarray
    q: np.ndarray | None
    beta: np.ndarray | None
    sheet: np.ndarray | None
    margin: float | None
    max_step: float | None
    pre: Preimage
    acc: Acceptability
    threshold: float
    window: int
    space: str
    smoothed: bool = False
    rod_sigma: np.ndarray | None = None
    info: dict = field(default_factory=dict)



def _smooth(chain, q_traj, path, space, passes: int = 3):
    """Circular moving average of the unwrapped joint trajectory, projected back on the path."""
    per = periodic_joints(chain)
    d = wrap(np.diff(np.vstack([q_traj, q_traj[:1]]), axis=0), per)
    qu = q_traj[0] + np.vstack([np.zeros((1, q_traj.shape[1])), np.cumsum(d[:-1], axis=0)])
    drift = np.cumsum(d, axis=0)[-1]  # whole turns after one period (multiples of 2 pi)
    na = len(qu)
    ramp = np.arange(na)[:, None] / na * drift
    x = qu - ramp
    for _ in range(passes):
        x = (np.roll(x, 1, 0) + 2 * x + np.roll(x, -1, 0)) / 4
    q, err = newton_project(chain, wrap(x + ramp, per), path, space)
    return wrap(q, per), err


def fault_tolerant_trajectory(chain: DHChain, path, *, order: int = 1, nb: int | None = None,
                              sigma_tol: float = 1e-3, window: int = 3, smooth: bool = True,
                              substeps: int = 2, rng=0, closed_form: bool = True,
                              maximin: bool = True) -> TrajectoryResult:
    """Find a first (or, planar 4R, second) order fault tolerant joint trajectory for a
    closed path, or prove on the grid that none exists.

    Parameters
    ----------
    chain : DHChain
        A chain with ``n = m + 1`` (one redundant DOF for the task; m = 2 for a planar
        revolute chain's positions, 3 otherwise). Revolute joint limits are ignored; a
        prismatic joint needs a finite stroke (its seeds are drawn in it).
    path : array_like, shape (NA, m)
        Closed path samples ``p(alpha_k)``, ``alpha_k = k / NA`` (first not repeated).
    order : int
        Order of fault tolerance: 1 (one redundant DOF), or 2 for a planar revolute 4R
        (n = m + 2), dispatched to
        :func:`~modarm.faults.trajectory.order2.fault_tolerant_trajectory_order2` with
        ``nphi = nb`` and ``nb3 = 2 nb`` (it returns an
        :class:`~modarm.faults.trajectory.order2.Order2Result`; ``smooth``, ``maximin``,
        ``substeps``, ``closed_form`` and ``rng`` are order 1's).
    nb : int, optional
        Beta samples per self-motion loop (default 360; order 2: 36).
    sigma_tol : float
        A ROD whose Jacobian's smallest singular value drops to ``sigma_tol`` or below (or
        that cannot reach) counts as failed.
    window : int
        Largest beta index step between consecutive alpha columns.
    smooth : bool
        Smooth the grid trajectory (kept only if it stays acceptable and continuous).
    closed_form : bool
        Use the planar 3R closed forms when the chain is one.
    maximin : bool
        Choose, among the grid's fault tolerant trajectories, one whose smallest margin
        (ROD sigma_min over every joint, failure sample and path point) is largest, to the
        resolution of 64 quantile levels; else any, cheapest in joint motion.
    rng : seed for the numerical preimage's IK starts.

    Returns
    -------
    TrajectoryResult

    Raises
    ------
    RequestError
        ``order`` not 1 or 2, ``n != m + order``, or order 2 for a chain that is not a
        planar revolute 4R.
    PathFileError
        A path sample out of reach.
    """
    if order == 2:
        from modarm.faults.trajectory.order2 import fault_tolerant_trajectory_order2

        nb = 36 if nb is None else nb
        return fault_tolerant_trajectory_order2(chain, path, nphi=nb, nb=nb, nb3=2 * nb,
                                                sigma_tol=sigma_tol, window=window)
    nb = 360 if nb is None else nb
    if order != 1:
        raise RequestError(f"task specific fault tolerance is implemented for order 1 (n = m + "
                           f"1) and order 2 (planar 4R, n = m + 2), got --order {order}")
    chain = chain.without_limits()
    space = task_space(chain)
    m = len(task_rows(space))
    per = periodic_joints(chain)
    path = np.asarray(path, dtype=float)
    if path.ndim != 2 or path.shape[1] != m:
        raise RequestError(f"the robot works in {space} (m = {m}); the path has "
                           f"{path.shape[-1] if path.ndim == 2 else '?'} coordinates per point")
    if chain.dof != m + order:
        raise RequestError(f"a fault tolerant trajectory needs exactly one redundant DOF "
                           f"(n = m + 1 = {m + 1} for {space}); the robot has n = {chain.dof}")
    model = planar3r_of(chain) if closed_form else None
    if model is not None:
        pre = planar3r_preimage(model, path, nb)
    else:
        pre = continuation_preimage(chain, path, space, nb, rng=rng)
    acc = acceptability(chain, path, pre, space, sigma_tol, model=model, substeps=substeps)
    na = pre.shape[0]
    thr = step_threshold(pre)
    edges = build_edges(pre, window, thr)
    mmax = float(acc.margin[acc.accept].max()) if acc.accept.any() else 1.0
    node_cost = np.where(acc.accept, 1.0 - acc.margin / max(mmax, 1e-300), 0.0)
    res = find_cycle(acc.accept, pre, edges, thr, node_cost)
    floor = float(sigma_tol)
    if res.nodes is not None and maximin:
        # the largest margin level t such that a cycle exists through nodes with margin >= t
        # (bisection over quantiles of the acceptable margins; each test is exhaustive)
        levels = np.unique(np.quantile(acc.margin[acc.accept], np.linspace(0, 1, 65)))
        lo, hi = 0, len(levels) - 1  # a cycle exists at levels[lo]
        best = res
        while lo < hi:
            mid = (lo + hi + 1) // 2
            r = find_cycle(acc.accept & (acc.margin >= levels[mid]), pre, edges, thr, node_cost)
            if r.nodes is not None:
                lo, best = mid, r
            else:
                hi = mid - 1
        res, floor = best, float(levels[lo])
    alpha = np.arange(na) / na
    base = {"path": path, "alpha": alpha, "pre": pre, "acc": acc, "threshold": thr,
            "window": window, "space": space}
    if res.nodes is None:
        reason, blocking, empty = _explain(acc, pre, edges, thr)
        return TrajectoryResult(fault_tolerant=False, reason=reason, blocking_joints=blocking,
                                empty_column=empty, q=None, beta=None, sheet=None, margin=None,
                                max_step=None, **base)
    sheet, b = np.divmod(res.nodes, pre.shape[2])
    q_grid = pre.q[np.arange(na), sheet, b]
    q_out, smoothed = q_grid, False
    sig_grid = None
    if smooth:
        qs, err = _smooth(chain, q_grid, path, space)
        step_g = joint_distance(q_grid, np.roll(q_grid, -1, 0), per).max()
        step_s = joint_distance(qs, np.roll(qs, -1, 0), per).max()
        moved = joint_distance(qs, q_grid, per).max()
        # keep it only if it is a small, smoother change (Newton stayed on the same branch)
        if np.all(err < 1e-9) and step_s <= step_g and moved <= step_g:
            sig_s = _rod_sigma_along(chain, qs, path, space, model, substeps)
            if np.all(sig_s > sigma_tol) and sig_s.min() >= 0.99 * floor:
                q_out, smoothed, sig_grid = qs, True, sig_s
    if sig_grid is None:
        sig_grid = _rod_sigma_along(chain, q_out, path, space, model, substeps)
    max_step = float(joint_distance(q_out, np.roll(q_out, -1, 0), per).max())
    return TrajectoryResult(fault_tolerant=True, reason=None, blocking_joints=[],
                            empty_column=None, q=q_out, beta=pre.beta[b], sheet=sheet,
                            margin=float(sig_grid.min()), max_step=max_step, smoothed=smoothed,
                            rod_sigma=sig_grid,
                            info={"n_start": res.n_start, "n_on_cycle": res.n_on_cycle,
                                  "start_column": res.start_col}, **base)


def _alpha(i: int, na: int) -> str:
    """Where 0-based sample ``i`` of ``na`` lies, as text: alpha, the fraction of the path."""
    return f"alpha = {i / na:.4f}, the fraction of the path's length from its first point"


def _explain(acc: Acceptability, pre: Preimage, edges: Edges, thr: float):
    """Why no cycle exists: (message, blocking joints, empty column)."""
    na = pre.shape[0]
    n = acc.accept_joint.shape[0]
    frac = acc.fraction
    blocking = []
    for j in range(n):
        aj = acc.accept_joint[j]
        cj = find_cycle(aj, pre, edges, thr)
        if cj.nodes is None:
            blocking.append(j)
    counts = acc.accept.reshape(na, -1).sum(axis=1)
    empty = int(np.argmin(counts)) if counts.min() == 0 else None
    parts = []
    if blocking:
        js = ", ".join(str(j + 1) for j in blocking)
        parts.append(f"a failure of joint {js} alone cuts every path" if len(blocking) == 1
                     else f"a failure of any one of joints {js} alone cuts every path")
        for j in blocking:
            cj = acc.accept_joint[j].reshape(na, -1).sum(axis=1)
            if cj.min() == 0:
                i = int(np.argmin(cj))
                parts.append(f"with joint {j + 1} frozen at any angle it has at path sample "
                             f"{i + 1} of {na} ({_alpha(i, na)}) the remaining arm cannot "
                             "follow the path")
    elif empty is not None:
        v = pre.valid[empty]
        ruled = [int((~acc.accept_joint[j, empty] & v).sum()) for j in range(n)]
        who = ", ".join(f"joint {j + 1}'s failure rules out {ruled[j]}" for j in range(n))
        parts.append(f"the failures of different joints together leave no acceptable posture: "
                     f"of the {int(v.sum())} postures at path sample {empty + 1} of {na}, {who}")
    else:
        parts.append("acceptable postures exist at every sample but no continuous periodic "
                     "beta(alpha) connects them")
    if empty is not None:
        parts.append(f"no acceptable posture at path sample {empty + 1} of {na} "
                     f"({_alpha(empty, na)})")
    parts.append(f"{100 * frac:.1f}% of the {int(pre.valid.sum())} grid postures are acceptable")
    return "; ".join(parts), blocking, empty


def alternate_trajectory(chain: DHChain, path, q_traj, joint: int, i_fail: int,
                         substeps: int = 4) -> tuple[np.ndarray, float]:
    """The ROD's joint trajectory after ``joint`` freezes at sample ``i_fail``.

    Parameters
    ----------
    q_traj : array_like, shape (NA, n)
        The fault tolerant trajectory.
    joint : int
        0-based joint that freezes at its angle ``q_traj[i_fail, joint]``.

    Returns
    -------
    q : ndarray, shape (NA + 1, n)
        Postures at samples ``i_fail, i_fail + 1, ..., i_fail + NA`` (mod NA): the rest of
        the path and its repetition, back over ``p(alpha_{i_fail})``; joint ``joint`` fixed.
    min_sigma : float
        Smallest sigma_min of the ROD's Jacobian along it (0: it could not follow the path).
    """
    chain = chain.without_limits()
    space = task_space(chain)
    q_traj = np.asarray(q_traj, dtype=float)
    sig, tr = track_rods(chain, q_traj[i_fail][None], [i_fail], [joint], path, space,
                         substeps=substeps, return_path=True)
    return wrap(tr[0], periodic_joints(chain)), float(sig[0])
