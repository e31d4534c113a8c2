"""Closed forms for planar revolute chains without joint limits (paper Secs. 4.2-4.4).

Notation: link lengths ``l_1..l_n``, joint ``i`` (0-based here) sits before link ``i`` and
turns it. A planar chain with all joints free reaches exactly the annulus

    W(l) = [max(0, 2 max(l) - sum(l)), sum(l)]                                   (*)

about its base (a closed interval of *radii*; every set here is rotationally symmetric).

**k-RODs.** Freeze a set ``J`` of k joints at arbitrary angles. The free joints cut the chain
into groups of consecutive links rigidly joined by frozen joints; a group's length
``m_g = |sum_{i in g} l_i exp(i psi_i)|`` takes, as its frozen angles vary, every value of
``W(group)`` by (*), independently of the other groups. Two cases:

* the base joint is free: the ROD is a planar chain of lengths ``m_g``, reaching
  ``[max(0, max_g (m_g - sum_{h != g} m_h)), sum_g m_g]``. Intersecting over every
  ``m`` in the box ``prod_g [lo_g, hi_g]`` gives
  ``[max(0, max_g (hi_g - sum_{h != g} lo_h)), sum_g lo_g]``;
* the base joint is frozen: the first group is a rigid *prefix* vector ``c`` (length
  ``m_p in [lo_p, hi_p]``) and the rest an annulus ``[rho(m), S(m)]`` about ``c``. Over every
  frozen base angle, a radius ``r`` is reached iff the whole circle ``|p| = r`` lies in that
  annulus: ``r + m_p <= S`` and ``|r - m_p| >= rho``. Over the box:
  ``r <= sum lo - hi_p`` and (when ``rho* = max(0, max_g (hi_g - sum_{h != g} lo_h)) > 0``)
  ``r <= lo_p - rho*`` or ``r >= hi_p + rho*``.

The k-th order positional FTWS is the intersection over all ``C(n, k)`` joint sets, a finite
union of closed radius intervals (:func:`ftws_radii`); the paper's Sec. 4.2 calls it the
annulus ``[R_min, R_max]`` (:func:`ftws_annulus`). Its boundary radii are critical values:
``|sum_i s_i l_i|`` for signs ``s_i = +-1`` (every link collinear, the full Jacobian singular).

**Orientation** (Sec. 4.4): a planar pose ``(x, y, phi)`` is 1-fault tolerant iff the wrist
point ``w = (x, y) - l_n (cos phi, sin phi)`` is in the 1st order positional FTWS of
``M' = (l_1..l_{n-1})`` *and* ``M'`` reaches ``w`` with its last link in every heading
(then the frozen last joint can be compensated). The latter is the circle condition again:
``|w| + l_{n-1} <= sum(l_1..l_{n-2})`` and ``||w| - l_{n-1}| >= inner(l_1..l_{n-2})``
(:func:`dextrous_radii`). For ``(l, l, l, l, 0)`` this gives Eq. 11: ``|p| <= 2 l``, any heading.
"""

from __future__ import annotations

from itertools import combinations

import numpy as np

from modarm.errors import RequestError

Intervals = list[tuple[float, float]]

_EPS = 1e-12


def _lengths(lengths) -> np.ndarray:
    arr = np.asarray(lengths, dtype=float).reshape(-1)
    if arr.size == 0 or np.any(~np.isfinite(arr)) or np.any(arr < 0):
        raise RequestError(f"planar chain: expected link lengths >= 0, got {arr.tolist()}")
    return arr


def annulus(lengths) -> tuple[float, float]:
    """Radii reached by a planar chain with every joint free: Eq. (*) of the module doc.

    Parameters
    ----------
    lengths : array_like, shape (n,)

    Returns
    -------
    (r_min, r_max) : tuple of float
    """
    arr = _lengths(lengths)
    total = float(arr.sum())
    return max(0.0, 2.0 * float(arr.max()) - total), total


def _normalise(intervals) -> Intervals:
    """Sorted, merged, non-empty closed intervals clipped to r >= 0."""
    items = sorted((max(0.0, lo), hi) for lo, hi in intervals if hi >= max(0.0, lo) - _EPS)
    out: Intervals = []
    for lo, hi in items:
        hi = max(hi, lo)
        if out and lo <= out[-1][1] + _EPS:
            out[-1] = (out[-1][0], max(out[-1][1], hi))
        else:
            out.append((lo, hi))
    return out


def intersect(a: Intervals, b: Intervals) -> Intervals:
    """Intersection of two unions of closed intervals."""
    out = []
    for lo1, hi1 in a:
        for lo2, hi2 in b:
            lo, hi = max(lo1, lo2), min(hi1, hi2)
            if hi >= lo - _EPS:
                out.append((lo, max(lo, hi)))
    return _normalise(out)


def _groups(n: int, frozen: frozenset) -> tuple[list[list[int]], list[int] | None]:
    """Link groups between free joints; the rigid prefix (links before the first free
    joint) when the base joint is frozen."""
    free = [i for i in range(n) if i not in frozen]
    prefix = list(range(free[0])) if free[0] > 0 else None
    groups = []
    for s, start in enumerate(free):
        stop = free[s + 1] if s + 1 < len(free) else n
        groups.append(list(range(start, stop)))
    return groups, prefix


def _worst_inner(lo: np.ndarray, hi: np.ndarray) -> float:
    """sup over the box of the inner radius max(0, max_g (m_g - sum_{h != g} m_h))."""
    if lo.size == 0:
        return 0.0
    return max(0.0, float(np.max(hi - (lo.sum() - lo))))


def rod_radii(lengths, frozen) -> Intervals:
    """Radii reached by every ROD with ``frozen`` joints at every angle (module doc).

    Parameters
    ----------
    lengths : array_like, shape (n,)
    frozen : iterable of int
        0-based joints frozen (at least one joint must stay free).

    Returns
    -------
    list of (lo, hi)
        Union of closed radius intervals (empty list when no radius survives).
    """
    arr = _lengths(lengths)
    n = arr.size
    frozen = frozenset(int(j) for j in frozen)
    if len(frozen) >= n or any(j < 0 or j >= n for j in frozen):
        raise RequestError(f"planar chain with {n} joints: cannot freeze joints "
                           f"{sorted(frozen)}")
    groups, prefix = _groups(n, frozen)
    box = np.array([annulus(arr[g]) for g in groups])  # (G, 2) [lo, hi]
    lo, hi = box[:, 0], box[:, 1]
    if prefix is None:
        return _normalise([(_worst_inner(lo, hi), float(lo.sum()))])
    lo_p, hi_p = annulus(arr[prefix])
    top = float(lo.sum()) - hi_p
    rho = _worst_inner(lo, hi)
    if rho <= 0.0:
        return _normalise([(0.0, top)])
    return _normalise([(0.0, min(top, lo_p - rho)), (hi_p + rho, top)])


def ftws_radii(lengths, order: int = 1) -> Intervals:
    """Radii of the k-th order positional FTWS of a planar chain (no joint limits).

    Parameters
    ----------
    lengths : array_like, shape (n,)
    order : int
        k, the number of failed joints, ``0 <= k < n``.

    Returns
    -------
    list of (lo, hi)
        The FTWS as a union of closed radius intervals (usually one: the annulus).
    """
    arr = _lengths(lengths)
    n = arr.size
    if not 0 <= order < n:
        raise RequestError(f"fault tolerance order k={order} needs 0 <= k < n={n}")
    out = [annulus(arr)]
    out = _normalise(out)
    for frozen in combinations(range(n), order):
        out = intersect(out, rod_radii(arr, frozen))
        if not out:
            break
    return out


def ftws_annulus(lengths, order: int = 1) -> tuple[float, float] | None:
    """``[R_min, R_max]`` of the k-th order planar positional FTWS (Sec. 4.2).

    Returns None when the FTWS is empty. Raises RequestError if it is not one annulus (a
    union of several; use :func:`ftws_radii`).
    """
    radii = ftws_radii(lengths, order)
    if not radii:
        return None
    if len(radii) > 1:
        raise RequestError(f"the order-{order} FTWS of {list(lengths)} is not one annulus: "
                           f"{radii}")
    return radii[0]


def dextrous_radii(lengths) -> Intervals:
    """Radii at which a planar chain (no faults) reaches a point with its last link in
    every heading: the whole circle of radius ``l_n`` about the point lies in the annulus
    of ``l_1..l_{n-1}`` (a one-link chain: only the base, if ``l_1 = 0``)."""
    arr = _lengths(lengths)
    if arr.size == 1:
        return [(0.0, 0.0)] if arr[0] <= _EPS else []
    inner, outer = annulus(arr[:-1])
    ln = float(arr[-1])
    return _normalise([(0.0, min(outer - ln, ln - inner)), (ln + inner, outer - ln)])


def pose_wrist_radii(lengths, order: int = 1) -> Intervals:
    """Wrist radii ``|w|`` of the 1st order planar *pose* FTWS (Sec. 4.4).

    A pose ``(x, y, phi)`` is in the FTWS iff ``|(x, y) - l_n (cos phi, sin phi)|`` is in
    the returned set: the 1st order positional FTWS of ``l_1..l_{n-1}`` intersected with
    their dextrous radii. Only ``order = 1`` has this closed form here.
    """
    arr = _lengths(lengths)
    if order != 1:
        raise RequestError(f"closed-form planar pose FTWS: only order 1, got {order}")
    if arr.size < 3:
        raise RequestError(f"planar pose FTWS needs at least 3 joints, got {arr.size}")
    head = arr[:-1]
    return intersect(ftws_radii(head, 1), dextrous_radii(head))


def in_pose_ftws(lengths, poses, order: int = 1) -> np.ndarray:
    """Membership of planar poses ``(x, y, phi)`` (phi in radians) in the 1st order FTWS.

    Parameters
    ----------
    lengths : array_like, shape (n,)
    poses : array_like, shape (..., 3)

    Returns
    -------
    ndarray of bool, shape (...)
    """
    arr = _lengths(lengths)
    poses = np.asarray(poses, dtype=float)
    w = poses[..., :2] - arr[-1] * np.stack([np.cos(poses[..., 2]), np.sin(poses[..., 2])], -1)
    return contains(pose_wrist_radii(arr, order), np.linalg.norm(w, axis=-1))


def contains(intervals: Intervals, r, tol: float = 1e-9) -> np.ndarray:
    """Whether radii ``r`` (array_like, any shape) lie in the union of intervals."""
    r = np.asarray(r, dtype=float)
    out = np.zeros(r.shape, bool)
    for lo, hi in intervals:
        out |= (r >= lo - tol) & (r <= hi + tol)
    return out


def radial_margin(intervals: Intervals, r) -> np.ndarray:
    """Signed distance of radii to the set's boundary: > 0 inside, < 0 outside.

    The radius 0 is not a boundary (the disk's centre is interior), so an interval starting
    at 0 only has its outer end as boundary.
    """
    r = np.asarray(r, dtype=float)
    if not intervals:
        return np.full(r.shape, -np.inf)
    ends = []
    for lo, hi in intervals:
        if lo > _EPS:
            ends.append(lo)
        ends.append(hi)
    dist = np.min(np.abs(r[..., None] - np.asarray(ends)), axis=-1)
    return np.where(contains(intervals, r, tol=0.0), dist, -dist)


def critical_radii(lengths) -> np.ndarray:
    """Critical values of a planar positional chain: ``|sum_i s_i l_i|`` over the sign
    choices ``s_i = +-1`` (all links collinear, the 2 x n Jacobian has rank < 2), sorted,
    unique. Shape (c,)."""
    arr = _lengths(lengths)
    n = arr.size
    signs = 1 - 2 * ((np.arange(2 ** (n - 1))[:, None] >> np.arange(n - 1)) & 1)
    vals = np.abs(arr[0] + signs @ arr[1:]) if n > 1 else np.array([arr[0]])
    return np.unique(np.round(vals, 12))


# ------------------------------------------------------------------------------------------
# the exact ROD test at given frozen angles (numerical grids use it where it applies)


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
        lo, hi = annulus(groups)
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
    from modarm.faults.robots import planar_chain
    from modarm.faults.rod import default_n_angles, fault_sets, frozen_angle_grid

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
