"""Search of the (alpha, sheet, beta) grid for a fault tolerant trajectory (paper Fig. 12).

From a node one may step to the next alpha column with a bounded beta step (``window``)
provided the joints move by at most a step bound (about one grid cell,
:func:`step_threshold`); where consecutive columns are not parameterised alike (the number of
self-motion loops changes at a critical value, or a traced loop after one period) the moves go
to the nearest postures within the bound instead. :func:`find_cycle` decides exhaustively
whether a cycle of acceptable nodes winding once around the path exists, and returns the
cheapest through the best-margin start. Joint steps wrap for revolute joints only
(``Preimage.periodic``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from modarm._jit import njit
from modarm.faults.trajectory.common import joint_distance
from modarm.faults.trajectory.preimage import Preimage


@dataclass(frozen=True)
class Edges:
    """Allowed moves between consecutive path samples, as a compressed edge list.

    The moves from column i to column i + 1 (mod NA) are ``src[ptr[i]:ptr[i + 1]] ->
    dst[ptr[i]:ptr[i + 1]]``, flat node indices ``sheet * NB + b``.
    """

    ptr: np.ndarray
    src: np.ndarray
    dst: np.ndarray

    @property
    def count(self) -> int:
        return int(self.ptr[-1])


@njit(cache=True)
def _wrapped_max(qa, qb, periodic):
    """Largest joint difference, wrapped where ``periodic``."""
    d = 0.0
    for k in range(qa.shape[0]):
        x = qb[k] - qa[k]
        if periodic[k]:
            x = (x + math.pi) % (2.0 * math.pi) - math.pi
        d = max(d, abs(x))
    return d


@njit(cache=True)
def _edges_window(qa, va, qb, vb, S, nb, W, thr, periodic):
    """Index-aligned columns: u = (s, b) -> (s2, b + d), |d| <= W, joint step <= thr."""
    K = S * nb
    src = np.empty(K * S * (2 * W + 1), np.int64)
    dst = np.empty(K * S * (2 * W + 1), np.int64)
    e = 0
    for u in range(K):
        if not va[u]:
            continue
        b = u % nb
        for s2 in range(S):
            for d in range(-W, W + 1):
                t = s2 * nb + (b + d) % nb
                if vb[t] and _wrapped_max(qa[u], qb[t], periodic) <= thr:
                    src[e] = u
                    dst[e] = t
                    e += 1
    return src[:e], dst[:e]


@njit(cache=True)
def _edges_nearest(qa, va, qb, vb, kmax, thr, periodic):
    """Columns not index-aligned (topology change, wrap-around of a traced loop): each node
    to its ``kmax`` nearest nodes of the next column within ``thr``."""
    K = qa.shape[0]
    src = np.empty(K * kmax, np.int64)
    dst = np.empty(K * kmax, np.int64)
    best_d = np.empty(kmax)
    best_t = np.empty(kmax, np.int64)
    e = 0
    for u in range(K):
        if not va[u]:
            continue
        nbest = 0
        for t in range(K):
            if not vb[t]:
                continue
            d = _wrapped_max(qa[u], qb[t], periodic)
            if d > thr:
                continue
            if nbest < kmax:
                best_d[nbest] = d
                best_t[nbest] = t
                nbest += 1
            else:
                worst = 0
                for k in range(1, kmax):
                    if best_d[k] > best_d[worst]:
                        worst = k
                if d < best_d[worst]:
                    best_d[worst] = d
                    best_t[worst] = t
        for k in range(nbest):
            src[e] = u
            dst[e] = best_t[k]
            e += 1
    return src[:e], dst[:e]


def build_edges(pre: Preimage, window: int, thr: float) -> Edges:
    """The allowed moves of a trajectory on the grid (bounded beta step, joint step <= thr)."""
    na, S, nb = pre.shape
    n = pre.q.shape[-1]
    qf = np.ascontiguousarray(pre.q.reshape(na, S * nb, n))
    vf = np.ascontiguousarray(pre.valid.reshape(na, S * nb))
    per = np.ascontiguousarray(pre.periodic_mask)
    srcs, dsts, ptr = [], [], [0]
    for i in range(na):
        i2 = (i + 1) % na
        if pre.aligned[i]:
            a, b = _edges_window(qf[i], vf[i], qf[i2], vf[i2], S, nb, window, thr, per)
        else:
            a, b = _edges_nearest(qf[i], vf[i], qf[i2], vf[i2], 2 * window + 1, thr, per)
        srcs.append(a)
        dsts.append(b)
        ptr.append(ptr[-1] + len(a))
    return Edges(ptr=np.array(ptr, np.int64), src=np.concatenate(srcs), dst=np.concatenate(dsts))


@njit(cache=True)
def _cycle_starts(accf, ptr, src, dst, start_col):
    """Which acceptable nodes of column ``start_col`` lie on a cycle winding once in alpha."""
    na, K = accf.shape
    starts = np.flatnonzero(accf[start_col])
    Ks = starts.shape[0]
    R = np.zeros((K, Ks), np.bool_)  # R[node, start]: node reachable from start
    for u in range(Ks):
        R[starts[u], u] = True
    for step in range(na):
        i = (start_col + step) % na
        i2 = (i + 1) % na
        R2 = np.zeros((K, Ks), np.bool_)
        for e in range(ptr[i], ptr[i + 1]):
            u = src[e]
            t = dst[e]
            if not accf[i2, t]:
                continue
            for w in range(Ks):
                if R[u, w]:
                    R2[t, w] = True
        R = R2
    on = np.zeros(Ks, np.bool_)
    for u in range(Ks):
        on[u] = R[starts[u], u]
    return starts, on


@njit(cache=True)
def _viterbi(accf, ptr, src, dst, node_cost, qf, start_col, start, thr, periodic):
    """Cheapest cycle through ``start`` at ``start_col``: the node per column (na,), or -1s.

    Cost: sum over moves of (joint step / thr)^2 plus the node costs."""
    na, K = accf.shape
    INF = 1e300
    cost = np.full(K, INF)
    cost[start] = 0.0
    parent = np.full((na, K), -1, np.int64)
    n = qf.shape[-1]
    for step in range(na):
        i = (start_col + step) % na
        i2 = (i + 1) % na
        c2 = np.full(K, INF)
        for e in range(ptr[i], ptr[i + 1]):
            u = src[e]
            t = dst[e]
            if cost[u] >= INF or not accf[i2, t]:
                continue
            d2 = 0.0
            for j in range(n):
                x = qf[i2, t, j] - qf[i, u, j]
                if periodic[j]:
                    x = (x + math.pi) % (2.0 * math.pi) - math.pi
                d2 += x * x
            c = cost[u] + d2 / (thr * thr) + node_cost[i2, t]
            if c < c2[t]:
                c2[t] = c
                parent[step, t] = u
        cost = c2
    nodes = np.full(na, -1, np.int64)
    if cost[start] >= INF:
        return nodes
    k = start
    for step in range(na - 1, -1, -1):
        k = parent[step, k]
        nodes[(start_col + step) % na] = k
    return nodes


def step_threshold(pre: Preimage) -> float:
    """Largest joint step (rad) allowed between consecutive samples of a trajectory.

    Twice the sum of the 95th percentiles of the joint step between beta neighbours and of
    the step between alpha neighbours at the same beta (index-aligned columns): about one
    grid cell diagonally, so a trajectory moves like a continuous curve sampled on the grid
    and cannot jump between far-apart postures.
    """
    q, v = pre.q, pre.valid
    per = pre.periodic_mask
    db = joint_distance(q, np.roll(q, -1, axis=2), per)[v & np.roll(v, -1, axis=2)]
    al = pre.aligned[:-1] if q.shape[0] > 1 else np.zeros(0, bool)
    da = joint_distance(q[:-1], q[1:], per)[al]
    va = (v[:-1] & v[1:])[al]
    da = da[va] if da.size else np.zeros(1)
    return float(2.0 * (np.quantile(db, 0.95) + np.quantile(da if da.size else [0.0], 0.95)))


@dataclass
class CycleSearch:
    """Result of :func:`find_cycle`: ``nodes`` (NA,) flat (sheet * NB + b) indices or None."""

    nodes: np.ndarray | None
    start_col: int
    n_start: int
    n_on_cycle: int


def find_cycle(acc, pre: Preimage, edges: Edges, thr: float, node_cost=None) -> CycleSearch:
    """Search the grid for a cycle of acceptable nodes winding once around the path.

    Exhaustive: reachability from every acceptable node of the column with the fewest
    (a cycle must pass through it) through one whole period; then the cheapest cycle
    through the best such node (:func:`_viterbi`).
    """
    na = acc.shape[0]
    accf = np.ascontiguousarray(acc.reshape(na, -1))
    counts = accf.sum(axis=1)
    start_col = int(np.argmin(counts))
    if counts[start_col] == 0:
        return CycleSearch(None, start_col, 0, 0)
    starts, on = _cycle_starts(accf, edges.ptr, edges.src, edges.dst, start_col)
    if not np.any(on):
        return CycleSearch(None, start_col, len(starts), 0)
    nc = np.zeros(accf.shape) if node_cost is None else np.ascontiguousarray(
        node_cost.reshape(na, -1))
    cand = starts[on]
    best = cand[np.argmin(nc[start_col][cand])]  # the candidate with the largest margin
    qf = np.ascontiguousarray(pre.q.reshape(na, accf.shape[1], -1))
    nodes = _viterbi(accf, edges.ptr, edges.src, edges.dst, nc, qf, start_col, best, thr,
                     np.ascontiguousarray(pre.periodic_mask))
    return CycleSearch(nodes, start_col, len(starts), int(on.sum()))
