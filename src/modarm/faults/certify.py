"""Certified first-order fault tolerance: proved for every frozen value, not sampled.

:func:`modarm.faults.ftcheck.check_points` samples each joint's frozen value (5 degree steps)
and cannot see a failure between two samples. :func:`certify_points` proves, for each target
and each free joint ``j`` (order k = 1), that **for every frozen value** ``theta`` in the
joint's whole range (the circle ``[-pi, pi]``, or ``[q_min, q_max]`` with joint limits) the
ROD with joint ``j`` frozen at ``theta`` has an exact posture reaching the target, inside the
joint limits of the other joints (when they are kept).

How (continuation with a parametric Newton-Kantorovich bound)
----------------------------------------------------------
Residual ``F(x)`` over the chain's free joint values ``x`` (the frozen joint's value among
them): position rows ``(p(x) - p*) / Lc``, rotation rows ``e = vee(E - E^T) / 2`` with
``E = R(x) R*^T``. ``DF`` is Lipschitz over all of joint space with the constant ``L`` of
:func:`jacobian_lipschitz` (a closed-form bound on the second derivatives, see there).

The range is covered by cells ``[c - w, c + w]``. At each centre ``c`` a ROD posture ``x_c``
is solved (continuation from the previous centre, else IK restarts) and polished by Newton.
Then, for a square subsystem ``C`` of m free ROD joints (the others held at ``x_c``), with
``sigma0 = sigma_min(DF_C(x_c))``, the tangent ``S = -DF_C^{-1} DF_theta``, ``kappa =
sqrt(1 + |S|^2)``, the residual ``f0 = |F(x_c)|`` and the tangent defect
``e_s = |DF_C S + DF_theta|``, for every ``theta = c + delta``, ``|delta| <= w``:

* the predictor ``x0 = x_c + S delta`` has ``|F(x0)| <= eta_F = f0 + e_s w + L (kappa w)^2/2``
  and ``|DF_C(x0)^{-1}| <= beta = 1 / (sigma0 - L kappa w)`` (Weyl);
* when ``h = beta^2 L eta_F <= h_max < 1/2``, Kantorovich's theorem gives an exact solution
  ``x*`` of ``F(., theta) = 0`` (over C) with ``|x* - x0| <= r = 2 beta eta_F / (1 +
  sqrt(1 - 2h))``;
* ``x*`` keeps the joint limits when every joint ``i`` of C has slack ``s_i >= |S_i| w + r``;
* with rotation rows, the rotation of ``x*`` differs from the centre's by at most
  ``sqrt(dof) (kappa w + r)``, and the cell requires ``angle(E(x_c)) + sqrt(dof) (kappa w +
  r) < pi/2``, so that ``e = 0`` means ``R = R*`` (``e`` also vanishes at a half turn).

Then the cell is **certified**; otherwise it is split (to the largest width that passes),
down to ``floor``. The subsystem C is chosen among up to 64 m-subsets of the ROD joints off
their limits (most slack first) for the widest certified cell.

What a result says
------------------
* ``certified``: the above holds for every cell, so for every frozen value of the range an
  exact ROD posture exists; the certified margins are lower bounds over the whole range, for
  that posture: ``sigma`` (the smallest singular value of the ROD's Jacobian over all its
  free joints, position rows divided by ``Lc``: ``sigma_min(x_c) - L (kappa w + r)``, Weyl)
  and ``slack`` (the smallest joint-limit slack of the free joints, radians; inf without
  limits). "Distance to failure" is therefore reported as these two numbers.
* ``sampled, not certified`` (with the reason and the frozen value where it stopped): some
  cell could not be certified above the floor (the ROD Jacobian nearly singular, a joint at
  its limit with no other subsystem, the rotation guard, the cell budget, or prismatic
  joints, for which no Lipschitz bound is implemented); there the result is what the cell
  centres sampled (every centre had a posture), i.e. no better than the sampled check.
* ``fails``: at some frozen value no ROD posture was found (numerically, as in the sampled
  check: IK from the continuation, a warm posture and fixed restarts).

What is not proved: rounding. The centre's quantities are floating point (``f0``, ``e_s``
inflated by a relative 1e-9 and an absolute 1e-15, ``sigma0`` by 1e-12 of the Gram matrix's
trace); the bound is rigorous for exact arithmetic with those inflations, not an interval
computation. Obstacles are not part of the certificate. Order k >= 2 is not certified.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from modarm.errors import RequestError
from modarm.faults import _certify_kernels as K
from modarm.faults.robots import robot_space_default
from modarm.faults.rod import joint_angle_range
from modarm.kinematics.dh import DHChain
from modarm.kinematics.jacobian import space_rows

CERTIFIED, SAMPLED, FAILED = K.CERTIFIED, K.SAMPLED, K.FAILED
#: sampled because a free joint is prismatic (no Lipschitz bound implemented)
R_PRISMATIC = 20

REASONS = {
    K.R_NONE: "",
    K.R_NO_POSTURE: "no ROD posture found",
    K.R_SINGULAR: "ROD Jacobian nearly singular (cell below the floor)",
    K.R_LIMIT: "a joint at its limit (cell below the floor)",
    K.R_ROTATION: "rotation guard (cell below the floor)",
    K.R_BUDGET: "cell budget exhausted",
    K.R_UNDERDETERMINED: "fewer free ROD joints than task rows",
    R_PRISMATIC: "prismatic joints are not certified",
}


def reach_bounds(chain: DHChain) -> np.ndarray:
    """Per joint i (all n), an upper bound of the distance from the tool point to joint i's
    axis over every posture: ``|a_i| + sum_{l > i} (|d_l| + |a_l|) + |tool offset|`` (the
    ``d_i`` translation runs along the axis itself). Locked prismatic joints count their
    frozen ``d``."""
    d = np.abs(np.where(chain.locked & chain.prismatic, chain.d + chain.locked_q, chain.d))
    a = np.abs(chain.a)
    t = float(np.linalg.norm(np.asarray(chain.n_T_tool)[:3, 3]))
    n = chain.n
    out = np.empty(n)
    tail = t
    for i in range(n - 1, -1, -1):
        out[i] = a[i] + tail
        tail += d[i] + a[i]
    return out


def jacobian_lipschitz(chain: DHChain, space: str, Lc: float = 1.0) -> float:
    """A Lipschitz constant L of the residual's derivative DF over all of joint space:
    ``|DF(x) - DF(y)|_2 <= L |x - y|`` for every x, y (free joints, revolute only).

    For revolute joints ``i <= j``, ``d2p / dq_i dq_j = z_i x (z_j x (p - o_j))``, of norm at
    most the distance from the tool point to axis j (:func:`reach_bounds`), and the rotation
    residual ``e = 1/2 sum_a r*_a x r_a`` (columns of R* and R) has
    ``d2e / dq_i dq_j = 1/2 sum_a r*_a x (z_i x (z_j x r_a))``, of norm at most 3/2. With the
    nonnegative matrices ``B_p[i, j] = rho_max(i, j) / Lc`` and ``B_r[i, j] = 3/2``,
    ``|D2F[u, v]| <= sqrt(|B_p|_2^2 + |B_r|_2^2) |u| |v|``, and L is that constant (the
    rotation term only when the space has rotation rows)."""
    free = np.asarray(chain.free)
    if np.any(np.asarray(chain.prismatic)[free]):
        raise RequestError("certification: prismatic joints are not supported")
    rho = reach_bounds(chain)[free] / float(Lc)
    idx = np.maximum.outer(np.arange(free.size), np.arange(free.size))
    Bp = rho[idx]
    L2 = np.linalg.norm(Bp, 2) ** 2
    rows = space_rows(space)
    if np.any(rows >= 3):
        L2 += (1.5 * free.size) ** 2
    return float(math.sqrt(L2)) * (1.0 + 1e-12)


@dataclass(frozen=True)
class Certification:
    """Per (target, free joint) outcome of :func:`certify_points` (P targets, dof joints).

    Attributes
    ----------
    joints : ndarray of int, shape (dof,)
        The chain's free joints (0-based), the columns of every array below.
    status : ndarray of int, shape (P, dof)
        CERTIFIED (0), SAMPLED (1), FAILED (2), or -1 (not examined: an earlier joint of the
        target failed).
    reason : ndarray of int, shape (P, dof)
        Key of :data:`REASONS` (0 where certified).
    sigma, slack : ndarray, shape (P, dof)
        Certified lower bounds over the range (nan unless certified): the ROD Jacobian's
        smallest singular value and the joint-limit slack (radians; inf without limits).
    worst : ndarray, shape (P, dof)
        Frozen value (radians) of the cell with the smallest sigma bound.
    stop : ndarray, shape (P, dof)
        Frozen value where the pair failed or stopped being certified (nan otherwise).
    cells : ndarray of int, shape (P, dof)
        Certified cells.
    settings : dict
    """

    joints: np.ndarray
    status: np.ndarray
    reason: np.ndarray
    sigma: np.ndarray
    slack: np.ndarray
    worst: np.ndarray
    stop: np.ndarray
    cells: np.ndarray
    settings: dict = field(default_factory=dict)

    @property
    def certified(self) -> np.ndarray:
        """(P,) bool: every joint certified."""
        return np.all(self.status == CERTIFIED, axis=1)

    @property
    def failed(self) -> np.ndarray:
        """(P,) bool: some joint has a frozen value without a ROD posture."""
        return np.any(self.status == FAILED, axis=1)

    @property
    def margin(self) -> np.ndarray:
        """(P,) the certified sigma margin (min over joints; nan unless certified)."""
        return np.where(self.certified, np.min(np.where(np.isnan(self.sigma), np.inf,
                                                        self.sigma), axis=1), np.nan)

    @property
    def slack_margin(self) -> np.ndarray:
        """(P,) the certified joint-limit slack (min over joints; nan unless certified)."""
        return np.where(self.certified, np.min(np.where(np.isnan(self.slack), np.inf,
                                                        self.slack), axis=1), np.nan)

    def verdict(self, i: int) -> str:
        """One phrase for target i: "certified", "sampled, not certified: ..." or "fails: ..."."""
        st = self.status[i]
        if np.all(st == CERTIFIED):
            return "certified"
        bad = np.flatnonzero(st == FAILED)
        if bad.size:
            c = int(bad[0])
            return (f"fails: joint {int(self.joints[c]) + 1} frozen at "
                    f"{math.degrees(self.stop[i, c]):.3f} deg has no ROD posture")
        c = int(np.flatnonzero(st == SAMPLED)[0])
        where = "" if np.isnan(self.stop[i, c]) else \
            f" near {math.degrees(self.stop[i, c]):.3f} deg"
        return (f"sampled, not certified: joint {int(self.joints[c]) + 1}{where}: "
                f"{REASONS[int(self.reason[i, c])]}")


def certify_points(chain: DHChain, targets, *, space: str | None = None,
                   joint_limits: bool = False, Lc: float = 1.0, floor: float = 1e-7,
                   max_cells: int = 50_000, n_init: int = 72, n_starts: int = 16,
                   n_more: int = 512,
                   ik_iter: int = 100, h_max: float = 0.45, u_max: float = 0.5,
                   warm=None, rng: np.random.Generator | int | None = 0) -> Certification:
    """Certify first-order fault tolerance of targets (see the module docstring).

    Parameters
    ----------
    chain : DHChain
    targets : array_like
        As for :func:`modarm.faults.ftcheck.check_points`, or world poses (P, 4, 4).
    space : str, optional
        Default :func:`modarm.faults.robots.robot_space_default`.
    joint_limits : bool
        The RODs keep the limits and joints freeze only within them (off: the paper's
        theory, the whole circle).
    Lc : float
        Length dividing the position rows (sigma is in these units).
    floor, max_cells, n_init : smallest cell half-width, cell budget per (target, joint),
        initial cells per joint.
    n_starts, n_more, ik_iter : fixed IK restarts (seeded by ``rng``) used where
        continuation fails, with ``ik_iter`` LM iterations, and ``n_more`` more with
        ``3 ik_iter`` tried before a frozen value is declared without ROD posture.
    h_max, u_max : Kantorovich safety (``h <= h_max < 1/2``) and step factor (``< 1``).
    warm : array_like (P, dof), optional
        A posture per target to start from (e.g. the sampled check's).

    Returns
    -------
    Certification
    """
    from modarm.faults.ftcheck import targets_4x4

    space = space or robot_space_default(chain)
    t = np.asarray(targets, dtype=float)
    Tt = np.ascontiguousarray(t if t.ndim == 3 and t.shape[1:] == (4, 4)
                              else targets_4x4(t, space))
    rows = space_rows(space)
    base = chain if joint_limits else chain.without_limits()
    free = np.asarray(base.free, dtype=int)
    dof = free.size
    P = Tt.shape[0]
    if not 0 < h_max < 0.5 or not 0 < u_max < 1 or floor <= 0 or Lc <= 0:
        raise RequestError(f"certification: need 0 < h_max < 1/2, 0 < u_max < 1, floor > 0, "
                           f"Lc > 0; got {h_max}, {u_max}, {floor}, {Lc}")
    settings = {"order": 1, "space": space, "joint_limits": bool(joint_limits), "Lc": Lc,
                "floor": floor, "max_cells": max_cells, "h_max": h_max}
    if np.any(np.asarray(base.prismatic)[free]) or dof < 2:
        st = np.full((P, dof), SAMPLED)
        rs = np.full((P, dof), R_PRISMATIC if dof >= 2 else K.R_UNDERDETERMINED)
        nan = np.full((P, dof), np.nan)
        return Certification(free, st, rs, nan, nan.copy(), nan.copy(), nan.copy(),
                             np.zeros((P, dof), int), settings)
    L = jacobian_lipschitz(base, space, Lc)
    settings["lipschitz"] = L
    rlo = np.empty(dof)
    rhi = np.empty(dof)
    for c, j in enumerate(free):
        rlo[c], rhi[c], _ = joint_angle_range(base, int(j), joint_limits)
    model = base.kernel_model()
    gen = np.random.default_rng(rng)
    n_first = max(int(n_starts), 1)
    starts = np.ascontiguousarray(gen.random((n_first + max(int(n_more), 0), dof)))
    w = np.full((P, dof), np.nan) if warm is None else np.ascontiguousarray(warm, dtype=float)
    if w.shape != (P, dof):
        raise RequestError(f"certification: warm postures: expected shape {(P, dof)}, "
                           f"got {w.shape}")
    st = np.empty((P, dof), np.int64)
    rs = np.empty((P, dof), np.int64)
    cells = np.empty((P, dof), np.int64)
    sig = np.empty((P, dof))
    sl = np.empty((P, dof))
    worst = np.empty((P, dof))
    stop = np.empty((P, dof))
    xstop = np.full((P, dof, dof), np.nan)
    K.certify_block(model, Tt, rows, rlo, rhi, float(Lc), L, float(h_max), float(u_max),
                    float(floor), int(max_cells), int(n_init), starts, n_first, int(ik_iter), w,
                    st, rs, sig, sl, worst, stop, cells, xstop)
    settings["stop_postures"] = xstop
    return Certification(free, st, rs, sig, sl, worst, stop, cells, settings)


def attach_certificate(chain: DHChain, targets, fc, *, space: str,
                       joint_limits: bool = False, rng=0, workers: int | None = 1,
                       executor=None, progress=None, **kw):
    """A :class:`~modarm.faults.ftcheck.FaultCheck` with the certificate added.

    Every target the sampled check passed is certified (:func:`certify_points`, order 1):
    ``certified`` (P,) says which are proved, ``margin`` (P,) their sigma margin (nan
    otherwise), ``verdicts`` one phrase each. A target where the certified check finds a
    frozen value without ROD posture (between the samples) becomes not fault tolerant, with
    that joint and value, and ``miss`` the best residual of 64 IK starts there.
    Order k != 1: nothing is certified (verdict "sampled"). ``workers``/``executor`` as
    for :func:`~modarm.faults.ftcheck.check_points` (chunks of targets, :func:`certify_many`;
    the result does not depend on them: every target uses the same seeded restarts);
    ``progress(done, total)`` after each chunk of the targets certified.
    """
    from dataclasses import replace

    from modarm.kinematics.ik import best_start, ik_flat, random_q

    ft = np.asarray(fc.fault_tolerant).copy()
    P = ft.size
    k = fc.failing_joints.shape[-1]
    certified = np.zeros(P, bool)
    margin = np.full(P, np.nan)
    verdicts = ["fails (sampled)" if not t else "sampled" for t in ft]
    settings = {**fc.settings, "certify": True}
    if k != 1:
        verdicts = [v if v != "sampled" else "sampled, not certified: order k != 1"
                    for v in verdicts]
        return replace(fc, certified=certified, margin=margin, verdicts=tuple(verdicts),
                       settings=settings)
    Tt = _targets(targets, space)
    todo = np.flatnonzero(ft)
    fj, fa, miss = fc.failing_joints.copy(), fc.failing_angles.copy(), fc.miss.copy()
    if todo.size:
        res = _certify_blocks(chain, Tt[todo], space, joint_limits, rng, workers, executor,
                              kw, progress)
        settings["lipschitz"] = res.settings.get("lipschitz")
        base = chain if joint_limits else chain.without_limits()
        rows = space_rows(space)
        for c, i in enumerate(todo):
            verdicts[i] = res.verdict(c)
            if res.certified[c]:
                certified[i] = True
                margin[i] = res.margin[c]
            elif res.failed[c]:
                col = int(np.flatnonzero(res.status[c] == FAILED)[0])
                j, th = int(res.joints[col]), float(res.stop[c, col])
                ft[i] = False
                fj[i] = [j]
                fa[i] = [th]
                rod = base.lock([j], [th])
                q0 = random_q(rod, (1, 64), 0)
                r = best_start(ik_flat(rod.kernel_model(), np.ascontiguousarray(Tt[i:i + 1]),
                                       np.ascontiguousarray(q0), rows, max_iter=100,
                                       stop_first=True))
                miss[i] = float(np.hypot(r.pos_err[0], r.rot_err[0]))
                verdicts[i] += " (between the samples: found by the certified check)"
    return replace(fc, fault_tolerant=ft, failing_joints=fj, failing_angles=fa, miss=miss,
                   certified=certified, margin=margin, verdicts=tuple(verdicts),
                   settings=settings)


#: targets per certification job: the unit of progress and of load balance (the result does
#: not depend on it: every target is certified alone, with the same seeded restarts)
CHUNK = 32


def _certify_job(job) -> Certification:
    chain, Tt, space, joint_limits, rng, kw = job
    return certify_points(chain, Tt, space=space, joint_limits=joint_limits, rng=rng, **kw)


def certify_many(chain: DHChain, Tt, *, space: str, joint_limits: bool = False, rng=0,
                 workers: int | None = 1, executor=None, progress=None,
                 chunk: int = CHUNK, **kw) -> Certification:
    """:func:`certify_points` of many targets, in chunks of ``chunk`` targets run on
    ``executor`` (else ``workers`` local processes; None: one per usable core when there are
    at least two chunks), merged in target order.

    The result is the same whatever ``workers``, ``executor`` and ``chunk`` are: a target's
    certificate depends only on it, the chain and the seeded restarts, which every chunk
    draws alike from ``rng``. ``progress(done, total)`` is called in this process after each
    chunk (in target order) with the number of targets certified so far.
    """
    import contextlib
    import os

    from modarm.scale.executor import get_executor

    Tt = np.ascontiguousarray(Tt, dtype=float)
    P = Tt.shape[0]
    chunk = max(1, int(chunk))
    pieces = [np.arange(s, min(s + chunk, P)) for s in range(0, P, chunk)] or [np.arange(0)]
    if workers is None:
        try:
            cores = len(os.sched_getaffinity(0))
        except (AttributeError, OSError):  # pragma: no cover
            cores = 1
        workers = cores if len(pieces) >= 2 else 1
    workers = max(1, min(int(workers), len(pieces)))
    jobs = [(chain, Tt[g], space, joint_limits, rng, kw) for g in pieces]
    parts = []
    if executor is None and workers == 1:
        for g, job in zip(pieces, jobs):
            parts.append(_certify_job(job))
            if progress is not None:
                progress(int(g[-1]) + 1 if g.size else 0, P)
    else:
        with (contextlib.nullcontext(executor) if executor is not None
              else get_executor(None, workers)) as ex:
            futures = [ex.submit(_certify_job, job) for job in jobs]
            try:
                for g, f in zip(pieces, futures):
                    parts.append(f.result())
                    if progress is not None:
                        progress(int(g[-1]) + 1 if g.size else 0, P)
            finally:
                for f in futures:
                    f.cancel()
    if len(parts) == 1:
        return parts[0]

    def merged(name):
        return np.concatenate([getattr(part, name) for part in parts], axis=0)

    settings = dict(parts[0].settings)
    settings.pop("stop_postures", None)
    return Certification(parts[0].joints, *(merged(f) for f in (
        "status", "reason", "sigma", "slack", "worst", "stop", "cells")), settings=settings)


def _certify_blocks(chain, Tt, space, joint_limits, rng, workers, executor, kw,
                    progress=None):
    """:func:`certify_many` (the name ft-check's certificate used)."""
    return certify_many(chain, Tt, space=space, joint_limits=joint_limits, rng=rng,
                        workers=workers, executor=executor, progress=progress, **kw)


def _targets(targets, space):
    from modarm.faults.ftcheck import targets_4x4
    return np.ascontiguousarray(targets_4x4(targets, space))


def cert_note(fc, i: int) -> str:
    """The CLI's note for target i of a certified :class:`FaultCheck` ("" without one):
    ``" (certified: sigma margin >= 0.044)"``, ``" (sampled, not certified: ...)"``."""
    if getattr(fc, "certified", None) is None or not fc.verdicts:
        return ""
    if fc.certified[i]:
        return f" (certified for every frozen value: sigma margin >= {fc.margin[i]:.3g})"
    v = fc.verdicts[i]
    if v.startswith("fails (sampled)"):
        return ""
    if v.startswith("fails"):
        return " (between the samples: found by the certified check)"
    return f" ({v})"


def cert_summary(fc) -> str:
    """The CLI's last line: how many targets are certified, how many only sampled."""
    n_ok = int(np.sum(fc.fault_tolerant))
    n_c = int(np.sum(fc.certified))
    world = (fc.settings or {}).get("physical")
    if world:   # only the reach is proved (modarm.faults.ftcheck._reach_only_certificate)
        n_r = int(fc.settings.get("reach_certified", 0))
        return (f"reach certified for every frozen value: {n_r} of {n_ok} fault tolerant "
                f"points; {world}: checked at the sampled values only")
    return (f"certified for every frozen value: {n_c} of {n_ok} fault tolerant points "
            f"({n_ok - n_c} sampled, not certified)")
