"""Which failures the fault tolerance term samples: joint sets and frozen values (Secs. 3-5).

A failure is a set ``J`` of k joints frozen at values ``theta_J``. The term quantifies over
every k-subset of the n joints (:func:`fault_joint_sets`) and a sample of frozen values per
joint (:func:`frozen_angles`), by ``mode``:

* ``"general"`` (Secs. 3-4): any value within the joint's range ``[q_min, q_max]``
  (``n_angles`` equally spaced samples, ends included; the whole circle for an unlimited
  revolute joint). A prismatic joint is frozen anywhere along its stroke, which must be
  finite;
* ``"task"`` (Sec. 5's weaker requirement for a point task): any value the fault-free motion
  passes through, i.e. the interval ``[min_p q_pj, max_p q_pj]`` over the chosen postures
  ``q_p`` (see :mod:`modarm.design.ft_penalty`).
"""

from __future__ import annotations

import math
from itertools import combinations, product

import numpy as np

from modarm.errors import RequestError
from modarm.kinematics.dh import DHChain

MODES = ("general", "task")
#: seed of the fixed fallback IK starts (the term is a function of the assembly alone)
FT_SEED = 20261


def check_mode(mode: str) -> str:
    """Validate a fault tolerance mode."""
    if mode not in MODES:
        raise RequestError(f"fault tolerance mode: expected one of {', '.join(MODES)}, got {mode!r}")
    return mode


def fault_joint_sets(n: int, order: int) -> np.ndarray:
    """Every k-subset of the n joints, shape (C(n, k), k), int64."""
    if not 0 < order < n:
        raise RequestError(f"fault tolerance order k={order} is impossible for a chain with "
                           f"{n} joints (need 0 < k < {n})")
    return np.array(list(combinations(range(n), order)), dtype=np.int64).reshape(-1, order)


def joint_axis(lo: float, hi: float, n_angles: int, prismatic: bool = False,
               joint: int | None = None) -> np.ndarray:
    """The general-mode frozen values of one joint: ``n_angles`` from ``lo`` to ``hi``
    inclusive, or equally spaced on the circle ``[-pi, pi)`` for a revolute joint without
    limits or with a range of a whole turn. A prismatic joint needs finite limits."""
    if prismatic:
        if not (math.isfinite(lo) and math.isfinite(hi)):
            which = "" if joint is None else f" {joint + 1}"
            raise RequestError(f"prismatic joint{which} has no finite limits: its frozen "
                               "values are sampled over its stroke (give q_min and q_max)")
        return np.linspace(lo, hi, n_angles)
    if not (math.isfinite(lo) and math.isfinite(hi)) or hi - lo >= 2 * math.pi:
        return -math.pi + 2 * math.pi * np.arange(n_angles) / n_angles
    return np.linspace(lo, hi, n_angles)


def frozen_angles(chain: DHChain, sets: np.ndarray, n_angles: int, mode: str = "general",
                  postures=None) -> np.ndarray:
    """The sampled frozen values of every joint set (see the module docstring for ``mode``).

    Parameters
    ----------
    chain : DHChain
    sets : ndarray of int, shape (F, k)
    n_angles : int
        Samples per joint.
    mode : {"general", "task"}
    postures : ndarray, shape (K, n), optional
        The fault-free postures at the task points (radians / lengths; required for "task";
        rows with NaN are ignored).

    Returns
    -------
    ndarray, shape (F, n_angles ** k, k)
        Per set in product order.
    """
    check_mode(mode)
    if n_angles < 1:
        raise RequestError(f"frozen angle samples: expected at least 1, got {n_angles}")
    used = {int(j) for j in np.asarray(sets).ravel()}
    lo_hi = []
    for j in range(chain.n):
        if mode == "task":
            if postures is None:
                raise RequestError("task-specific fault tolerance needs the fault-free postures")
            col = np.asarray(postures, dtype=float)[:, j]
            col = col[np.isfinite(col)]
            if col.size:
                lo_hi.append(np.linspace(col.min(), col.max(), n_angles))
                continue
        if j not in used:
            lo_hi.append(None)
            continue
        lo_hi.append(joint_axis(float(chain.q_min[j]), float(chain.q_max[j]), n_angles,
                                bool(chain.prismatic[j]), j))
    F, k = sets.shape
    out = np.empty((F, n_angles ** k, k))
    for f in range(F):
        axes = [lo_hi[int(j)] for j in sets[f]]
        out[f] = np.array(list(product(*axes)), dtype=float).reshape(-1, k)
    return out


def unit_starts(n: int, S: int) -> np.ndarray:
    """The fixed fallback starts of the term in the unit cube, shape (S, n) (seed :data:`FT_SEED`)."""
    return np.random.default_rng([FT_SEED, n]).random((max(S, 0), n))
