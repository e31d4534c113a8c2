"""Numba kernels of the physical requirements of one posture (issue 14).

The posture penalty (:func:`modarm.design._kernels.posture_terms`) and the fault tolerant
kernels add three terms when an assembly has a :class:`BodyProblem` that asks for them:

* **obstacles** of the collision model: every robot shape (capsules of the paper's link
  radius, a module's boxes, cylinders, spheres, capsules and convex pieces) against every
  primitive and mesh obstacle, as a sum of penetration depths
  (:func:`modarm.geometry.collision.posture_terms`). This replaces the skeleton-vs-boxes
  term only when the task or the kit needs it (non-box obstacles or module bodies with
  geometry); the paper's catalog with box obstacles keeps the skeleton kernel bit for bit;
* **self-collision**: the sum of penetration depths over the model's pairs;
* **torque**: ``char_length * sum_j max(0, |tau_j| / tau_max_j - 1)``, tau the joint torques
  holding every body's weight and the payload (:mod:`modarm.kinematics.statics`) - a
  dimensionless excess scaled to the penalty's length unit like the angle terms.

All three are 0 when met and grow continuously with the violation.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba.core import types
from numba.extending import overload

from modarm._jit import njit
from modarm.geometry import _collide as _c
from modarm.geometry import _mesh as _m
from modarm.geometry._gjk import make_workspace
from modarm.geometry.collision import CollisionModel
from modarm.geometry.collision import posture_terms as collision_terms
from modarm.kinematics.statics import Loads, gravity_torques_posture


class BodyProblem(NamedTuple):
    """The physical side of one assembly's penalty (one value for the kernels).

    ``collide`` 1 when the collision model replaces the skeleton obstacle term, 0 when only
    its self-collision pairs (if any) are checked beside the skeleton term; ``collision``
    the model (its obstacles are empty when ``collide`` is 0); ``torque`` 1 when the torque
    requirement applies, with ``loads`` and ``tau_limit`` (dof,) (``inf``: no limit);
    ``char_length`` the penalty's characteristic length.
    """

    collide: int
    collision: CollisionModel
    torque: int
    loads: Loads
    tau_limit: np.ndarray
    char_length: float


class BodyWork(NamedTuple):
    """Scratch of :func:`body_terms`: placed shapes, GJK workspace, mesh stack, statics
    accumulators ``acc`` (n+1, 4), torques ``tau`` (dof,), last values ``out`` (4,): obstacle
    depth, self depth, torque term, max |tau| / tau_max; ``locked`` (n,) the joints a failure
    froze (their brakes hold them: no torque asked of them; all False without a failure)."""

    st: tuple
    gjk: tuple
    stack: np.ndarray
    acc: np.ndarray
    tau: np.ndarray
    out: np.ndarray
    locked: np.ndarray


class NoBody(NamedTuple):
    """The physical side of a problem that has none (the paper's skeleton with box
    obstacles, no link radius, no loads). A type of its own: the kernels that take it
    compile none of the collision and statics code (:func:`physical_active` and friends
    pick the trivial branch by type), so a paper design's first compile is about half as
    long. ``collide`` is 0; ``tau_limit`` is empty."""

    collide: int
    tau_limit: np.ndarray


class NoBodyWork(NamedTuple):
    """Scratch of a :class:`NoBody` problem: ``out`` (4,) zeros, ``locked`` (n,)."""

    out: np.ndarray
    locked: np.ndarray


def _is_nobody(ty) -> bool:
    return isinstance(ty, types.BaseNamedTuple) and ty.instance_class is NoBody


def physical_active(bp):
    """Whether any physical term must be computed (``bp`` a :class:`BodyProblem` or a
    :class:`NoBody`); from a kernel, the :class:`NoBody` case compiles to ``False``."""
    return False if isinstance(bp, NoBody) else bool(active(bp))


def physical_work(bp, n, dof):
    """:func:`body_work` for a :class:`BodyProblem`, a :class:`NoBodyWork` for a
    :class:`NoBody`."""
    return no_body_work(n) if isinstance(bp, NoBody) else body_work(bp, n, dof)


def physical_terms(bp, F, bw):
    """:func:`body_terms` for a :class:`BodyProblem`; nothing for a :class:`NoBody`."""
    if not isinstance(bp, NoBody):
        body_terms(bp, F, bw)


@overload(physical_active, jit_options={"cache": True})
def _physical_active(bp):
    if _is_nobody(bp):
        return lambda bp: False
    return lambda bp: active(bp)


@overload(physical_work, jit_options={"cache": True})
def _physical_work(bp, n, dof):
    if _is_nobody(bp):
        return lambda bp, n, dof: no_body_work(n)
    return lambda bp, n, dof: body_work(bp, n, dof)


@overload(physical_terms, jit_options={"cache": True})
def _physical_terms(bp, F, bw):
    if _is_nobody(bp):
        def none(bp, F, bw):
            pass
        return none

    def some(bp, F, bw):
        body_terms(bp, F, bw)
    return some


@njit(cache=True)
def no_body_work(n):
    """The :class:`NoBodyWork` of a chain of n frames."""
    return NoBodyWork(np.zeros(4), np.zeros(n, dtype=np.bool_))


@njit(cache=True)
def body_work(bp, n, dof):
    """A :class:`BodyWork` for ``bp`` and a chain of n frames and dof free joints."""
    return BodyWork(_c.make_state(bp.collision.robot.kind.shape[0]), make_workspace(),
                    _m.make_stack(), np.zeros((n + 1, 4)), np.zeros(dof), np.zeros(4),
                    np.zeros(n, dtype=np.bool_))


@njit(cache=True, _nrt=False)
def active(bp):
    """Whether any physical term must be computed."""
    return (bp.collide != 0 or bp.collision.pairs.shape[0] > 0 or bp.torque != 0)


@njit(cache=True, _nrt=False)
def body_terms(bp, F, bw):
    """The physical terms of the posture with D-H frames ``F`` into ``bw.out`` (returns
    nothing: compiled without reference counting, like the posture penalty that calls it).

    ``out[0]`` obstacle depth of the collision model (0 unless ``bp.collide``), ``out[1]``
    self-collision depth, ``out[2]`` the torque term, ``out[3]`` max |tau| / tau_max (0 when
    no torque requirement). A posture with non-finite frames gives NaN depths.
    """
    out = bw.out
    out[0] = 0.0
    out[1] = 0.0
    out[2] = 0.0
    out[3] = 0.0
    cm = bp.collision
    if bp.collide != 0 or cm.pairs.shape[0] > 0:
        o, s = collision_terms(cm, F, bw.st, bw.gjk, bw.stack)
        out[0] = o
        out[1] = s
    if bp.torque != 0:
        tau = bw.tau
        gravity_torques_posture(bp.loads, F, bw.acc, tau)
        ex = 0.0
        worst = 0.0
        lim = bp.tau_limit
        free = bp.loads.free
        for j in range(tau.shape[0]):
            if not math.isfinite(lim[j]) or bw.locked[free[j]]:
                continue
            r = abs(tau[j]) / lim[j] if lim[j] > 0.0 else (math.inf if tau[j] != 0.0 else 0.0)
            if r > worst:
                worst = r
            if r > 1.0:
                ex += r - 1.0
        if not math.isfinite(ex):
            ex = 1e6
        out[2] = bp.char_length * ex
        out[3] = worst
