"""Second order task specific fault tolerance for planar chains with n = m + 2 (planar 4R).

**Definition** (recursive, the paper's Sec. 5 definition applied k times). The task is the
closed path ``p(alpha)`` repeated forever; a joint motion follows it when it is continuous,
maps onto ``p`` at every instant and never meets an internal singularity (the task Jacobian
of the joints still free keeps ``sigma_min > sigma_tol``) or leaves the reach.

- order 0: a chain at a posture on the path is *0-fault tolerant* when it can follow the
  repeating path forever from there;
- order k: a joint trajectory ``theta(alpha)`` is *k-fault tolerant* when for every joint
  ``j`` and every failure time ``alpha_1`` the chain with ``j`` frozen at
  ``theta_j(alpha_1)`` (one DOF fewer) has, starting from the posture it is in, a
  continuation that follows the repeating path forever and is (k - 1)-fault tolerant.

A planar revolute chain with a frozen joint is again a planar revolute chain with one link
fewer (:meth:`PlanarLinks.freeze`: two links merged into one rigid link with a fixed angle
offset, or, for the base joint, a moved and rotated base), so a frozen 4R is a planar 3R and
the order-1 machinery (:mod:`~modarm.faults.trajectory.planar3r`,
:mod:`~modarm.faults.trajectory.cycle_search`) applies to it.

**Method** (:func:`fault_tolerant_trajectory_order2`), every step on grids:

1. The frozen value of joint ``j`` can be any angle, a continuum: it is **sampled** at ``nv``
   angles ``v_s = -pi + (s + 1/2) 2 pi / nv``. For each (j, v_s) the 3R's (alpha, sheet,
   beta) grid (closed form), its order-1 acceptable nodes (every 2R after a second failure
   follows the whole path, closed-form sigma_min), its moves (as for order 1) and its
   **viable set**: the nodes from which an infinite forward walk through acceptable nodes
   exists (the greatest set of acceptable nodes each with a successor in the set, by
   pruning). A 3R posture is 1-fault tolerant (from there on) iff it is viable.
2. The 4R's preimage of each path point is 2-D: parameterised by the last link's absolute
   angle ``phi`` (``nphi`` samples) and, for the 3R of the first three links reaching the
   wrist ``p - l4 u(phi)``, its sheet and beta (``nb`` samples), in closed form.
3. A 4R node is **order-2 acceptable** when for every joint ``j`` its projection (the other
   three joints, a posture of the frozen 3R) is, for *both* frozen samples bracketing its
   value ``theta_j``, within the 3R grid's step bound of a viable 3R node at the same path
   sample (the projection lands on a nearest node: sampled too).
4. A trajectory is a cycle winding once around the path through order-2 acceptable nodes,
   moving between consecutive path samples to one of the ``kmax`` nearest nodes within a
   local joint step bound (about one grid cell there, :func:`step_bounds_4r`); existence is decided
   exhaustively on the grid (viable set, then reachability with bit sets from the column
   with the fewest viable nodes), the cheapest cycle (joint motion plus a penalty for small
   local 2-ROD sigma_min) is returned.

The result is therefore a statement about the grid and the frozen-value samples, not a
proof for every frozen angle. :func:`verify_order2` checks a trajectory independently of
those samples: every first failure (each joint, each path sample) is simulated with the
*exact* frozen angle, a continuation planned on a finer 3R grid for that exact angle, and
every second failure along that continuation (each remaining joint, each sample of the
continuation, the instant of the first failure included) simulated by Newton tracking of
the D-H chain with both joints locked, for whole periods until the 2R is back where it
started. Failure times are the path samples (not instants between them).

Joint limits are not considered (the paper's theory). Only planar revolute chains with
four free joints and planar positions (m = 2, k = 2).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numba import prange

from modarm._jit import njit
from modarm.errors import RequestError
from modarm.faults.trajectory.common import (
    TWO_PI,
    joint_distance,
    task_fk_jac,
    task_space,
    wrap,
)
from modarm.faults.trajectory.cycle_search import Edges, _viterbi, build_edges, step_threshold
from modarm.faults.trajectory.paths import PathFileError
from modarm.faults.trajectory.planar3r import (
    Planar3R,
    planar3r_cases,
    planar3r_ik,
    planar3r_preimage,
    planar_revolute,
    planar3r_rod_sigma,
)
from modarm.faults.trajectory.rod_tracking import track_rods_fast
from modarm.kinematics.dh import DHChain


def _rot(a) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s], [s, c]])


def _u(phi):
    return np.stack([np.cos(phi), np.sin(phi)], axis=-1)


@dataclass(frozen=True)
class PlanarLinks:
    """A planar revolute chain as link vectors in its base plane.

    Link k's absolute angle (base frame) is ``theta_1 + .. + theta_k + e_k`` with D-H thetas
    ``theta = q + offset``, its length ``l_k``; the tool point is the tip of the last link
    (which includes the tool offset). World x-y: ``p = base_xy + base_R p_base``.
    """

    l: np.ndarray
    e: np.ndarray
    offset: np.ndarray
    base_xy: np.ndarray
    base_R: np.ndarray

    @property
    def n(self) -> int:
        return len(self.l)

    def to_base(self, p):
        """World x-y points (..., 2) -> base frame (..., 2)."""
        return (np.asarray(p, dtype=float)[..., :2] - self.base_xy) @ self.base_R

    def fk(self, q) -> np.ndarray:
        """Tool point in the world x-y plane: (..., n) -> (..., 2)."""
        psi = np.cumsum(np.asarray(q, dtype=float) + self.offset, axis=-1) + self.e
        pb = np.sum(self.l[:, None] * _u(psi), axis=-2)
        return self.base_xy + pb @ self.base_R.T

    def freeze(self, j: int, x: float) -> PlanarLinks:
        """The chain with joint ``j`` (0-based) frozen at module angle ``x``: n - 1 links.

        The base joint: link 1 becomes part of the base (moved and rotated). Another joint:
        links ``j - 1`` and ``j`` merge into one rigid link ``l_{j-1} e^{i e_{j-1}} + l_j
        e^{i (theta_j + e_j)}`` and the later links' angle offsets grow by ``theta_j``. The
        remaining joints keep their order and D-H offsets.
        """
        th = float(x) + float(self.offset[j])
        keep = [k for k in range(self.n) if k != j]
        if j == 0:
            R = self.base_R @ _rot(th)
            xy = self.base_xy + self.base_R @ (self.l[0] * _u(th + self.e[0]))
            return PlanarLinks(self.l[1:].copy(), self.e[1:].copy(), self.offset[keep].copy(),
                               xy, R)
        z = self.l[j - 1] * np.exp(1j * self.e[j - 1]) + self.l[j] * np.exp(1j * (th + self.e[j]))
        l = np.concatenate([self.l[:j - 1], [abs(z)], self.l[j + 1:]])
        e = np.concatenate([self.e[:j - 1], [float(np.angle(z))], self.e[j + 1:] + th])
        return PlanarLinks(l, e, self.offset[keep].copy(), self.base_xy.copy(),
                           self.base_R.copy())

    def as_planar3r(self) -> Planar3R:
        if self.n != 3:
            raise ValueError(f"expected 3 links, got {self.n}")
        return Planar3R(l=self.l.copy(), e=self.e.copy(), offset=self.offset.copy(),
                        base_xy=self.base_xy.copy(), base_R=self.base_R.copy())


def planar_links_of(chain: DHChain, tol: float = 1e-12) -> PlanarLinks | None:
    """The link model of a planar revolute chain (every joint free, every ``alpha = 0``,
    base z up), or None."""
    if not planar_revolute(chain, tol):
        return None
    R = np.asarray(chain.world_T_base)[:3, :3]
    a = np.asarray(chain.a, dtype=float).copy()
    vlast = np.array([a[-1] + chain.n_T_tool[0, 3], chain.n_T_tool[1, 3]])
    l = np.abs(a)
    l[-1] = float(np.hypot(*vlast))
    e = np.where(a < 0, np.pi, 0.0)
    e[-1] = float(np.arctan2(vlast[1], vlast[0]))
    return PlanarLinks(l=l, e=e, offset=np.asarray(chain.theta_offset, float).copy(),
                       base_xy=np.asarray(chain.world_T_base)[:2, 3].copy(),
                       base_R=R[:2, :2].copy())


# ---- the viable set: nodes with an infinite forward walk ---------------------------------
@njit(cache=True)
def _viable_kernel(accf, ptr, src, dst):
    """Greatest subset of ``accf`` (NA, K) in which every node has a successor (pruning)."""
    na, K = accf.shape
    V = accf.copy()
    changed = True
    while changed:
        changed = False
        for step in range(na):
            i = na - 1 - step
            i2 = (i + 1) % na
            has = np.zeros(K, np.bool_)
            for e in range(ptr[i], ptr[i + 1]):
                if V[i2, dst[e]]:
                    has[src[e]] = True
            for u in range(K):
                if V[i, u] and not has[u]:
                    V[i, u] = False
                    changed = True
    return V


def viable_set(accept, edges: Edges) -> np.ndarray:
    """Acceptable nodes (NA, ...) from which a walk through acceptable nodes goes on forever."""
    na = accept.shape[0]
    accf = np.ascontiguousarray(accept.reshape(na, -1))
    return _viable_kernel(accf, edges.ptr, edges.src, edges.dst).reshape(accept.shape)


@njit(cache=True)
def _cycle_starts_bits(accf, ptr, src, dst, start_col):
    """As :func:`~modarm.faults.trajectory.cycle_search._cycle_starts`, with bit sets."""
    na, K = accf.shape
    starts = np.flatnonzero(accf[start_col])
    Ks = starts.shape[0]
    W = (Ks + 63) // 64
    R = np.zeros((K, W), np.uint64)
    one = np.uint64(1)
    for u in range(Ks):
        R[starts[u], u // 64] |= one << np.uint64(u % 64)
    for step in range(na):
        i = (start_col + step) % na
        i2 = (i + 1) % na
        R2 = np.zeros((K, W), np.uint64)
        for e in range(ptr[i], ptr[i + 1]):
            t = dst[e]
            if not accf[i2, t]:
                continue
            u = src[e]
            for w in range(W):
                R2[t, w] |= R[u, w]
        R = R2
    on = np.zeros(Ks, np.bool_)
    for u in range(Ks):
        on[u] = (R[starts[u], u // 64] >> np.uint64(u % 64)) & one
    return starts, on


# ---- the frozen 3Rs ---------------------------------------------------------------------
@dataclass(frozen=True)
class Frozen3R:
    """Order-1 tables of the 3Rs left by one frozen joint at sampled angles.

    ``q`` (n, nv, NA, K3, 3) grid postures of the other joints (flat (sheet, beta) nodes,
    padded to two sheets), ``valid`` (n, nv, NA, K3) which nodes exist, ``viable`` (n, nv,
    NA, K3) the viable ones, ``accept`` the order-1 acceptable ones, ``thr`` (n, nv) each
    grid's step bound, ``values`` (nv,) the sampled frozen angles.
    """

    q: np.ndarray
    valid: np.ndarray
    viable: np.ndarray
    accept: np.ndarray
    thr: np.ndarray
    values: np.ndarray

    @property
    def viable_fraction(self) -> np.ndarray:
        """Per joint and sample: viable share of the 3R's grid nodes, (n, nv)."""
        return self.viable.reshape(self.viable.shape[:2] + (-1,)).mean(axis=-1)


def analyse_3r(m3: Planar3R, path, nb: int, sigma_tol: float, window: int):
    """Order-1 tables of one planar 3R: (pre, accept (NA, S, NB), viable, edges, thr), or
    None when a path point is out of its reach."""
    try:
        pre = planar3r_preimage(m3, path, nb)
    except PathFileError:
        return None
    na, S, _ = pre.shape
    sig = planar3r_rod_sigma(m3, pre.q.reshape(-1, 3), m3.to_base(path)).reshape(pre.shape + (3,))
    accept = np.all(sig > sigma_tol, axis=-1) & pre.valid
    thr = step_threshold(pre)
    edges = build_edges(pre, window, thr)
    return pre, accept, viable_set(accept, edges), edges, thr


def frozen_tables(m4: PlanarLinks, path, nv: int, nb3: int, sigma_tol: float,
                  window: int) -> Frozen3R:
    """:class:`Frozen3R` for every joint of ``m4`` at ``nv`` sampled frozen angles."""
    n, na = m4.n, len(path)
    values = -np.pi + (np.arange(nv) + 0.5) * TWO_PI / nv
    q = np.zeros((n, nv, na, 2 * nb3, n - 1))
    viable = np.zeros((n, nv, na, 2 * nb3), bool)
    accept = np.zeros_like(viable)
    valid = np.zeros_like(viable)
    thr = np.zeros((n, nv))
    for j in range(n):
        for s, v in enumerate(values):
            out = analyse_3r(m4.freeze(j, v).as_planar3r(), path, nb3, sigma_tol, window)
            if out is None:
                continue
            pre, acc, via, _, t = out
            S = pre.shape[1]
            q[j, s, :, :S * nb3] = pre.q.reshape(na, S * nb3, 3)
            viable[j, s, :, :S * nb3] = via.reshape(na, -1)
            accept[j, s, :, :S * nb3] = acc.reshape(na, -1)
            valid[j, s, :, :S * nb3] = pre.valid.reshape(na, -1)
            thr[j, s] = t
    return Frozen3R(q=q, valid=valid, viable=viable, accept=accept, thr=thr, values=values)


@njit(cache=True)
def _nearest(q3, cand, skip, x):
    """Index of the node of ``q3`` (K, 3) nearest (wrapped max norm) to ``x`` (4,) without
    its joint ``skip``, restricted to ``cand``; and its distance."""
    best, bd = -1, np.inf
    for k in range(q3.shape[0]):
        if not cand[k]:
            continue
        d = 0.0
        c = 0
        for jj in range(x.shape[0]):
            if jj == skip:
                continue
            y = (q3[k, c] - x[jj] + math.pi) % (2.0 * math.pi) - math.pi
            d = max(d, abs(y))
            c += 1
        if d < bd:
            bd, best = d, k
    return best, bd


@njit(cache=True, parallel=True)
def _order2_accept(q4, valid4, Q3, V3, P3, thr3, v0, dv):
    """Per 4R node (NA, K4) and joint: the projection is viable in both bracketing samples.

    ``P3`` (n, nv, NA, K3): which 3R nodes exist (a projection lands on the nearest one)."""
    na, K4, n = q4.shape
    nv = Q3.shape[1]
    out = np.zeros((n, na, K4), np.bool_)
    for i in prange(na):
        for u in range(K4):
            if not valid4[i, u]:
                continue
            x = q4[i, u]
            for j in range(n):
                f = (((x[j] - v0) % (2.0 * math.pi)) / dv)
                s0 = int(math.floor(f)) % nv
                ok = True
                for s in (s0, (s0 + 1) % nv):
                    k, d = _nearest(Q3[j, s, i], P3[j, s, i], j, x)
                    if k < 0 or d > thr3[j, s] or not V3[j, s, i, k]:
                        ok = False
                        break
                out[j, i, u] = ok
    return out


# ---- the 4R preimage ---------------------------------------------------------------------
@dataclass(frozen=True)
class Preimage4R:
    """The 4R's 2-D preimage: ``q`` (NA, nphi, 2, nb, 4), ``valid`` (NA, nphi, 2, nb)."""

    q: np.ndarray
    valid: np.ndarray
    phi: np.ndarray
    beta: np.ndarray


def planar4r_preimage(m4: PlanarLinks, path, nphi: int, nb: int) -> Preimage4R:
    """Closed-form preimage grid of a planar 4R: last link's absolute angle ``phi``, then the
    first three links' 3R preimage of the wrist ``p - l4 u(phi)`` (sheet, beta)."""
    if m4.n != 4:
        raise ValueError(f"expected 4 links, got {m4.n}")
    pb = m4.to_base(path)
    phi = TWO_PI * (np.arange(nphi) + 0.5) / nphi
    w = pb[:, None, :] - m4.l[3] * _u(phi)[None]  # (NA, nphi, 2)
    m3 = Planar3R(l=m4.l[:3], e=m4.e[:3], offset=m4.offset[:3], base_xy=np.zeros(2),
                  base_R=np.eye(2))
    case, centres, halves = planar3r_cases(m3, w)
    beta = TWO_PI * np.arange(nb) / nb
    na = len(pb)
    q = np.zeros((na, nphi, 2, nb, 4))
    valid = np.zeros((na, nphi, 2, nb), bool)
    valid[:, :, 0] = (case != 0)[..., None]
    valid[:, :, 1] = ((case == 2) | (case == 3))[..., None]
    arc_el = np.where(np.sin(beta) >= 0, 1.0, -1.0)
    full = (case == 3)[..., None]
    for s in range(2):
        phi_full = centres[..., 0, None] + beta
        phi_arc = centres[..., s, None] + halves[..., s, None] * np.cos(beta)
        p3 = np.where(full, phi_full, phi_arc)
        el = np.where(full, 1.0 if s == 0 else -1.0, arc_el)
        q3 = planar3r_ik(m3, w[..., None, :], p3, el)
        q[:, :, s, :, :3] = q3
        tsum = np.sum(q3 + m4.offset[:3], axis=-1)
        q[:, :, s, :, 3] = wrap(phi[None, :, None] - m4.e[3] - tsum - m4.offset[3])
    q[~valid] = 0.0
    return Preimage4R(q=q, valid=valid, phi=phi, beta=beta)


def step_bounds_4r(pre: Preimage4R) -> np.ndarray:
    """Largest joint step (rad) from each node to the next path sample, (NA, nphi, 2, nb):
    about one grid cell there (the largest joint step to a valid beta neighbour plus the
    largest to a valid phi neighbour) plus the 95th percentile of the step between alpha
    neighbours with the same grid indices. A local bound, as the grid's cells are far from
    uniform in joint space (large near the folds of the parameterisation)."""
    q, v = pre.q, pre.valid
    cell = np.zeros(v.shape)
    for ax in (3, 1):
        c = np.zeros(v.shape)
        for sh in (-1, 1):
            qn, vn = np.roll(q, sh, axis=ax), np.roll(v, sh, axis=ax)
            c = np.maximum(c, np.where(v & vn, joint_distance(q, qn), 0.0))
        cell += c
    d = joint_distance(q[:-1], q[1:])[v[:-1] & v[1:]]
    da = float(np.quantile(d, 0.95)) if d.size else 0.0
    return np.where(v, cell + da, 0.0)


def edges_4r(qf, accf, bound, kmax: int) -> Edges:
    """Moves between consecutive columns of acceptable nodes: each node to its ``kmax``
    nearest nodes of the next column (wrapped max norm, a periodic k-d tree) within its
    step bound ``bound`` (NA, K)."""
    from scipy.spatial import cKDTree

    na, K, _ = qf.shape
    srcs, dsts, ptr = [], [], [0]
    for i in range(na):
        i2 = (i + 1) % na
        a = np.flatnonzero(accf[i])
        b = np.flatnonzero(accf[i2])
        if len(a) and len(b):
            tree = cKDTree(qf[i2, b] % TWO_PI, boxsize=TWO_PI)
            d, idx = tree.query(qf[i, a] % TWO_PI, k=min(kmax, len(b)), p=np.inf,
                                distance_upper_bound=float(bound[i, a].max()))
            d, idx = d.reshape(len(a), -1), idx.reshape(len(a), -1)
            ok = d <= bound[i, a][:, None]
            srcs.append(np.repeat(a, ok.sum(axis=1)))
            dsts.append(b[idx[ok]])
        else:
            srcs.append(np.zeros(0, np.int64))
            dsts.append(np.zeros(0, np.int64))
        ptr.append(ptr[-1] + len(srcs[-1]))
    return Edges(ptr=np.array(ptr, np.int64), src=np.concatenate(srcs).astype(np.int64),
                 dst=np.concatenate(dsts).astype(np.int64))


def local_2rod_sigma(m: PlanarLinks, q) -> np.ndarray:
    """Smallest sigma_min over the 2-RODs (two joints free, the others frozen) at postures
    ``q`` (..., n): the local order-(n - 2) fault tolerance measure of Sec. 5."""
    psi = np.cumsum(np.asarray(q) + m.offset, axis=-1) + m.e
    steps = m.l[:, None] * _u(psi)                       # (..., n, 2)
    tip = steps.sum(axis=-2)
    o = np.cumsum(steps, axis=-2) - steps                # joint origins
    r = tip[..., None, :] - o                            # (..., n, 2): column k = perp(r_k)
    n = m.n
    out = np.full(np.shape(q)[:-1], np.inf)
    for a in range(n):
        for b in range(a + 1, n):
            # the 2 x 2 Jacobian's columns are r_a, r_b turned by 90 degrees: same singular
            # values, sigma_min^2 = (F - sqrt(F^2 - 4 det^2)) / 2 with F the squared norm
            ra, rb = r[..., a, :], r[..., b, :]
            F = np.sum(ra * ra, axis=-1) + np.sum(rb * rb, axis=-1)
            det = ra[..., 0] * rb[..., 1] - ra[..., 1] * rb[..., 0]
            s2 = 0.5 * (F - np.sqrt(np.maximum(F * F - 4 * det * det, 0.0)))
            out = np.minimum(out, np.sqrt(np.maximum(s2, 0.0)))
    return out


# ---- the analysis ------------------------------------------------------------------------
@dataclass
class Order2Result:
    """A second order fault tolerant trajectory of a planar 4R, or the reason none was found.

    Attributes
    ----------
    fault_tolerant : bool
    reason : str or None
    path : ndarray (NA, 2); alpha : ndarray (NA,)
    q : ndarray (NA, 4) or None
        The trajectory (grid nodes, module angles, radians).
    max_step : float or None
        Largest joint step between consecutive samples (rad), wrap-around included.
    local_margin : float or None
        Smallest 2-ROD sigma_min along the trajectory (local order-2 measure).
    threshold : float
        The median over the grid of the 4R's local joint step bounds (rad,
        :func:`step_bounds_4r`).
    accept : ndarray (NA, nphi, 2, nb) bool; accept_joint : ndarray (4, ...)
    valid : ndarray (NA, nphi, 2, nb) bool
    frozen : Frozen3R
    blocking_joints : list of int (0-based), empty_column : int or None
    info : dict (grid sizes, counts)
    """

    fault_tolerant: bool
    reason: str | None
    path: np.ndarray
    alpha: np.ndarray
    q: np.ndarray | None
    max_step: float | None
    local_margin: float | None
    threshold: float
    accept: np.ndarray
    accept_joint: np.ndarray
    valid: np.ndarray
    frozen: Frozen3R
    space: str = "planar-position"
    order: int = 2
    blocking_joints: list = field(default_factory=list)
    empty_column: int | None = None
    sigma_tol: float = 1e-3
    info: dict = field(default_factory=dict)

    @property
    def fraction(self) -> float:
        """Order-2 acceptable share of the valid grid postures."""
        return float(self.accept.sum() / max(int(self.valid.sum()), 1))


def _has_cycle(accf, edges):
    """Winding-once cycle through ``accf`` nodes: (found, start column, start nodes, on)."""
    V = _viable_kernel(accf, edges.ptr, edges.src, edges.dst)
    counts = V.sum(axis=1)
    col = int(np.argmin(counts))
    if counts[col] == 0:
        return V, col, None, None
    starts, on = _cycle_starts_bits(V, edges.ptr, edges.src, edges.dst, col)
    return V, col, starts, on


def fault_tolerant_trajectory_order2(chain: DHChain, path, *, nphi: int = 36, nb: int = 36,
                                     nv: int = 48, nb3: int = 72, sigma_tol: float = 1e-3,
                                     window: int = 3, kmax: int = 25) -> Order2Result:
    """Find a second order fault tolerant trajectory of a planar 4R for a closed path.

    Parameters
    ----------
    chain : DHChain
        A planar revolute chain with 4 free joints (n = m + 2 for planar positions).
    path : array_like, shape (NA, 2)
        Closed path samples (first not repeated).
    nphi, nb : int
        4R grid: last-link angle samples, beta samples of the 3R of the first three links.
    nv : int
        Sampled frozen angles per joint.
    nb3 : int
        Beta samples of the frozen 3Rs' grids.
    sigma_tol : float
        A chain whose free joints' Jacobian has sigma_min <= this counts as singular.
    window : int
        The 3R grids' beta window (as for order 1).
    kmax : int
        A 4R node moves to at most this many nearest nodes of the next sample.

    Raises
    ------
    RequestError
        Not a planar revolute 4R.
    PathFileError
        A path sample out of the 4R's reach.
    """
    chain = chain.without_limits()
    m4 = planar_links_of(chain)
    space = task_space(chain)
    if m4 is None or m4.n != 4 or space != "planar-position":
        raise RequestError(f"order 2 task specific fault tolerance is implemented for planar "
                           f"revolute chains with n = m + 2 = 4 joints (planar positions); the "
                           f"robot has n = {chain.dof}"
                           + ("" if space == "planar-position" else f" and works in {space}")
                           + "; order 1 needs n = m + 1")
    path = np.asarray(path, dtype=float)
    if path.ndim != 2 or path.shape[1] != 2:
        raise RequestError(f"the robot works in planar positions (m = 2); the path has "
                           f"{path.shape[-1] if path.ndim == 2 else '?'} coordinates per point")
    r = np.linalg.norm(m4.to_base(path), axis=-1)
    lo, hi = max(0.0, 2 * m4.l.max() - m4.l.sum()), m4.l.sum()
    bad = np.flatnonzero((r < lo) | (r > hi))
    if bad.size:
        raise PathFileError("<path>", None, f"points within the arm's reach {lo:g} <= r <= {hi:g}",
                            f"sample {bad[0]} at r = {r[bad[0]]:.6g}")
    na = len(path)
    frozen = frozen_tables(m4, path, nv, nb3, sigma_tol, window)
    pre = planar4r_preimage(m4, path, nphi, nb)
    qf = np.ascontiguousarray(pre.q.reshape(na, -1, 4))
    vf = np.ascontiguousarray(pre.valid.reshape(na, -1))
    aj = _order2_accept(qf, vf, frozen.q, frozen.viable, frozen.valid, frozen.thr,
                        float(frozen.values[0]), float(TWO_PI / nv))
    accf = np.all(aj, axis=0) & vf
    bound = step_bounds_4r(pre).reshape(na, -1)
    thr = float(np.median(bound[vf]))
    edges = edges_4r(qf, accf, bound, kmax)
    V, col, starts, on = _has_cycle(accf, edges)
    shape = pre.valid.shape
    alpha = np.arange(na) / na
    info = {"grid": [na, nphi, 2, nb], "frozen_samples": nv, "grid_3r": [na, 2, nb3],
            "edges": edges.count, "viable_4r": int(V.sum()), "start_column": col,
            "viable_3r_fraction": [float(x) for x in frozen.viable_fraction.mean(axis=1)]}
    base = dict(path=path, alpha=alpha, threshold=thr, accept=accf.reshape(shape),
                accept_joint=aj.reshape((4,) + shape), valid=pre.valid, frozen=frozen,
                space=space, sigma_tol=float(sigma_tol), info=info)
    if starts is None or not np.any(on):
        reason, blocking, empty = _explain2(aj, vf, accf, V, qf, bound, kmax, starts)
        return Order2Result(fault_tolerant=False, reason=reason, q=None, max_step=None,
                            local_margin=None, blocking_joints=blocking, empty_column=empty,
                            **base)
    loc = np.zeros(V.shape)
    loc[V] = local_2rod_sigma(m4, qf[V])
    lmax = float(loc[V].max())
    node_cost = np.where(V, 1.0 - loc / max(lmax, 1e-300), 0.0)
    cand = starts[on]
    best = cand[np.argmin(node_cost[col][cand])]
    nodes = _viterbi(V, edges.ptr, edges.src, edges.dst, np.ascontiguousarray(node_cost), qf,
                     col, best, thr, np.ones(4, np.bool_))
    q = qf[np.arange(na), nodes]
    info["n_start"], info["n_on_cycle"] = int(len(starts)), int(on.sum())
    return Order2Result(fault_tolerant=True, reason=None, q=q,
                        max_step=float(joint_distance(q, np.roll(q, -1, 0)).max()),
                        local_margin=float(local_2rod_sigma(m4, q).min()), **base)


def _explain2(aj, vf, accf, V, qf, bound, kmax, starts):
    """Why no order-2 trajectory: (message, blocking joints, empty column)."""
    na = accf.shape[0]
    counts = accf.sum(axis=1)
    empty = int(np.argmin(counts)) if counts.min() == 0 else None
    blocking = []
    for j in range(aj.shape[0]):
        a = aj[j] & vf
        e = edges_4r(qf, a, bound, kmax)
        _, _, s, on = _has_cycle(a, e)
        if s is None or not np.any(on):
            blocking.append(j)
    parts = []
    if blocking:
        js = ", ".join(str(j + 1) for j in blocking)
        parts.append(f"a first failure of joint {js} alone leaves no continuation that survives "
                     f"a second failure" if len(blocking) == 1 else
                     f"a first failure of any one of joints {js} alone leaves no continuation "
                     f"that survives a second failure")
    if empty is not None:
        parts.append(f"no order-2 acceptable posture at path sample {empty + 1} of {na} "
                     f"(alpha = {empty / na:.4f})")
    elif starts is None:
        parts.append("no walk through order-2 acceptable postures goes on forever")
    else:
        parts.append("order-2 acceptable postures exist at every sample but no periodic "
                     "trajectory connects them")
    parts.append(f"{100 * accf.sum() / max(int(vf.sum()), 1):.1f}% of the {int(vf.sum())} grid "
                 f"postures are order-2 acceptable (frozen angles sampled)")
    return "; ".join(parts), blocking, empty


# ---- independent verification ------------------------------------------------------------
@dataclass
class Order2Verification:
    """Simulated failure sequences on a trajectory (:func:`verify_order2`).

    Attributes
    ----------
    ok : bool
        The trajectory follows the path, and every simulated sequence of one and two
        failures follows the repeating path.
    fk_error : float
        Largest task error of the trajectory (D-H forward kinematics).
    max_step : float
        Largest joint step of the trajectory (rad).
    first : int
        First failures simulated (joint, path sample).
    sequences : int
        Sequences of two failures simulated (first, then each remaining joint at each sample
        of the continuation).
    failed_first : list of (joint, sample, why)
        First failures with no 1-fault tolerant continuation (0-based).
    failed_second : list of (joint1, sample1, joint2, step, sigma)
        Second failures after which the 2R could not follow the path.
    min_sigma_2r : float
        Smallest 2R sigma_min met in all second-failure simulations (Newton tracking).
    min_sigma_3r : float
        Smallest sigma_min of the 3R along all continuations.
    max_step_3r : float
        Largest joint step of a continuation (rad).
    continuation_len : (int, int)
        Shortest and longest continuation (samples until it repeats).
    """

    ok: bool
    fk_error: float
    max_step: float
    first: int
    sequences: int
    failed_first: list
    failed_second: list
    min_sigma_2r: float
    min_sigma_3r: float
    max_step_3r: float
    continuation_len: tuple


def _continuation(m3: Planar3R, path, x0, i0, nb3, sigma_tol, window):
    """A 1-fault tolerant continuation of a 3R from posture ``x0`` at sample ``i0``: the
    greedy walk (smallest joint step) through its viable set until a (sample, node) state
    repeats. Returns (postures (L, 3), samples (L,), step bound) or (None, why, None)."""
    out = analyse_3r(m3, path, nb3, sigma_tol, window)
    if out is None:
        return None, "the path leaves the 3R's reach", None
    pre, _, via, edges, thr = out
    na = pre.shape[0]
    qf = pre.q.reshape(na, -1, 3)
    vf = via.reshape(na, -1)
    i1 = (i0 + 1) % na
    d = joint_distance(qf[i1], x0)
    d = np.where(vf[i1], d, np.inf)
    k = int(np.argmin(d))
    if not np.isfinite(d[k]) or d[k] > thr:
        return None, "no viable posture within the step bound at the next sample", None
    qs, cols = [np.asarray(x0, float), qf[i1, k]], [i0, i1]
    seen = {(i1, k)}
    col = i1
    while True:
        nxt = (col + 1) % na
        sl = slice(edges.ptr[col], edges.ptr[col + 1])
        src, dst = edges.src[sl], edges.dst[sl]
        t = dst[(src == k) & vf[nxt, dst]]
        if t.size == 0:  # cannot happen in a viable set
            return None, "the continuation got stuck", None
        step = joint_distance(qf[nxt, t], qf[col, k])
        k, col = int(t[np.argmin(step)]), nxt
        qs.append(qf[col, k])
        cols.append(col)
        if (col, k) in seen:
            break
        seen.add((col, k))
    return np.array(qs), np.array(cols), thr


def verify_order2(chain: DHChain, path, q_traj, *, sigma_tol: float = 1e-3, nb3: int = 144,
                  window: int = 3, first=None, pairs=None, rng=0) -> Order2Verification:
    """Simulate failure sequences of up to two joints on a 4R trajectory.

    For each first failure (joint ``j1``, path sample ``i1``; all of them, or ``first`` of
    them drawn at random with ``rng``, or the 0-based ``pairs`` given) the 3R with ``j1``
    frozen at its *exact* angle ``q_traj[i1, j1]`` plans a continuation from the posture it
    is in on its own grid (``nb3`` beta samples, closed form: the greedy walk through its
    viable set). Every second failure (each remaining joint, each sample of the continuation
    including the first failure's instant) is then simulated by Newton tracking of the D-H
    chain with both joints locked
    (:func:`~modarm.faults.trajectory.rod_tracking.track_rods_fast`): it must follow the
    repeating path back to its start posture with sigma_min > ``sigma_tol``.
    """
    chain = chain.without_limits()
    m4 = planar_links_of(chain)
    space = task_space(chain)
    path = np.asarray(path, float)
    q_traj = np.asarray(q_traj, float)
    na, n = q_traj.shape
    p, _ = task_fk_jac(chain, q_traj, space)
    fk_err = float(np.abs(p - path).max())
    max_step = float(joint_distance(q_traj, np.roll(q_traj, -1, 0)).max())
    if pairs is not None:
        pairs = [(int(j), int(i)) for j, i in pairs]
    else:
        pairs = [(j, i) for j in range(n) for i in range(na)]
    if first is not None and first < len(pairs):
        pick = np.random.default_rng(rng).choice(len(pairs), size=first, replace=False)
        pairs = [pairs[k] for k in np.sort(pick)]
    failed_first, failed_second = [], []
    min2, min3, step3, lens, seqs = np.inf, np.inf, 0.0, [], 0
    for j1, i1 in pairs:
        x = float(q_traj[i1, j1])
        keep = [k for k in range(n) if k != j1]
        x0 = q_traj[i1, keep]
        qs, cols, thr = _continuation(m4.freeze(j1, x).as_planar3r(), path, x0, i1, nb3,
                                      sigma_tol, window)
        if qs is None:
            failed_first.append((j1, i1, cols))
            continue
        lens.append(len(qs))
        c3 = chain.lock([j1], [x])
        pq, J3 = task_fk_jac(c3, qs, space)
        if np.abs(pq - path[cols]).max() > 1e-6:
            failed_first.append((j1, i1, "a continuation posture is off the path"))
            continue
        step3 = max(step3, float(joint_distance(qs[1:], qs[:-1]).max()))
        s3 = np.linalg.svd(J3, compute_uv=False)[:, -1]
        min3 = min(min3, float(s3.min()))
        if s3.min() <= sigma_tol:
            failed_first.append((j1, i1, "the 3R meets a singularity"))
            continue
        L = len(qs)
        sig = track_rods_fast(c3, np.repeat(qs, 3, axis=0), np.repeat(cols, 3),
                              np.tile(np.arange(3), L), path, space).reshape(L, 3)
        seqs += sig.size
        min2 = min(min2, float(sig.min()))
        for t, jj in zip(*np.nonzero(sig <= sigma_tol)):
            failed_second.append((j1, i1, keep[jj], int(t), float(sig[t, jj])))
    ok = bool(fk_err < 1e-6 and not failed_first and not failed_second)
    return Order2Verification(ok=ok, fk_error=fk_err, max_step=max_step, first=len(pairs),
                              sequences=seqs, failed_first=failed_first,
                              failed_second=failed_second, min_sigma_2r=float(min2),
                              min_sigma_3r=float(min3), max_step_3r=step3,
                              continuation_len=(min(lens), max(lens)) if lens else (0, 0))


# ---- the command's result ------------------------------------------------------------------
@dataclass
class Order2TrajectoryResult:
    """Outcome of :func:`modarm.trajectory` with ``order=2`` (a ``modarm.trajectory/1``
    document with ``"order": 2``).

    ``analysis`` the :class:`Order2Result`, ``verification`` the :class:`Order2Verification`
    of the trajectory found (None when none was found). ``alternate`` is always None (the
    alternate trajectory of ``--fail`` is order 1's).
    """

    robot: str
    chain: DHChain = field(repr=False)
    analysis: Order2Result = field(repr=False)
    verification: Order2Verification | None = None
    inputs: dict = field(default_factory=dict)
    seed: int = 0
    wall_s: float = 0.0
    alternate: None = None

    @property
    def success(self) -> bool:
        """A trajectory was found on the grid and the verification passed."""
        return bool(self.analysis.fault_tolerant and self.verification is not None
                    and self.verification.ok)

    @property
    def status(self) -> int:
        """0: found and verified; 1: none found on the grid, or the verification failed."""
        return 0 if self.success else 1

    @property
    def message(self) -> str:
        res, v = self.analysis, self.verification
        na, nphi, _, nb = res.info["grid"]
        grid = (f"{na} x {nphi} x {nb} grid, {res.info['frozen_samples']} sampled frozen "
                f"angles per joint, {100 * res.fraction:.1f}% of postures acceptable")
        if not res.fault_tolerant:
            return f"no order 2 fault tolerant trajectory on the {grid}: {res.reason}"
        found = (f"order 2 fault tolerant trajectory found ({grid}); largest joint step "
                 f"{math.degrees(res.max_step):.3f} deg")
        if v.ok:
            return (f"{found}; verified: {v.first} first failures (exact frozen angles) x every "
                    f"second failure along their continuations = {v.sequences} sequences "
                    f"simulated, all follow the path, 2R sigma_min >= {v.min_sigma_2r:.4g}")
        return (f"{found}; but the verification failed: {len(v.failed_first)} first failures "
                f"without a continuation, {len(v.failed_second)} second failures that cannot "
                f"follow the path (of {v.sequences} simulated)")

    def to_dict(self) -> dict:
        from modarm.export.results import chain_to_dict

        res, v = self.analysis, self.verification
        out = {
            "schema": "modarm.trajectory/1",
            "robot": chain_to_dict(self.chain),
            "space": res.space,
            "order": 2,
            "grid": res.info["grid"],
            "frozen_samples": res.info["frozen_samples"],
            "grid_3r": res.info["grid_3r"],
            "preimage": "planar-4r",
            "alpha": res.alpha,
            "path": res.path,
            "fault_tolerant": bool(res.fault_tolerant),
            "verified": self.success,
            "reason": res.reason,
            "blocking_joints": [j + 1 for j in res.blocking_joints],
            "empty_sample": res.empty_column,
            "acceptable_fraction": res.fraction,
            "acceptable_fraction_per_joint": [float(a[res.valid].mean())
                                              for a in res.accept_joint],
            "sigma_tol": res.sigma_tol,
            "step_bound_deg": float(np.degrees(res.threshold)),
            "theta_deg": [] if res.q is None else np.degrees(res.q),
        }
        if res.fault_tolerant:
            out.update({"max_step_deg": float(np.degrees(res.max_step)),
                        "local_margin": res.local_margin})
        if v is not None:
            out["verification"] = {
                "ok": v.ok, "fk_error": v.fk_error, "first_failures": v.first,
                "sequences": v.sequences,
                "failed_first": [{"joint": j + 1, "sample": i, "why": w}
                                 for j, i, w in v.failed_first],
                "failed_second": [{"joint1": j + 1, "sample1": i, "joint2": k + 1, "step": t,
                                   "sigma": s} for j, i, k, t, s in v.failed_second],
                "min_sigma_2r": v.min_sigma_2r, "min_sigma_3r": v.min_sigma_3r,
                "max_step_3r_deg": float(np.degrees(v.max_step_3r)),
                "continuation_len": list(v.continuation_len)}
            out["margin"] = v.min_sigma_2r
        out["inputs"] = {"robot": self.robot, **self.inputs}
        out["seed"] = self.seed
        out["wall_s"] = self.wall_s
        return out

    def write(self, path):
        from modarm.export.results import write_json_atomic

        return write_json_atomic(path, self.to_dict())
