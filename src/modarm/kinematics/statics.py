"""Statics: the joint torques that hold the robot's own weight and a payload under gravity.

Convention (pinocchio's ``computeGeneralizedGravity``, the torque the motors must apply)::

    tau(q) = - sum over bodies b of  J_b(q)^T (m_b g)   - J_p(q)^T (m_p g)

``g`` is the gravity vector in world axes (e.g. ``(0, 0, -9.81)``: CoBRA's
``header.gravity``), ``m_b`` a body's mass and ``J_b`` the position Jacobian (3, dof) of its
centre of mass; ``p`` is the payload, a point mass at an offset in the tool frame. A body
moves with D-H frame k (0..n, :mod:`modarm.kinematics.dh`), so joints 0..k-1 carry it.
Column j of ``J_b`` is ``z_j x (c_b - o_j)`` for a revolute joint (axis z_j through o_j,
frame j's z axis and origin) and ``z_j`` for a prismatic one. A positive ``tau_j`` is a
torque about (force along) ``+z_j``; units are the mass unit times the gravity unit times
the length unit (N m with kg, m/s^2 and m). Locked joints (a reduced-order chain) hold
their share with their brakes: ``tau`` has the free joints only, shape ``(..., dof)``.

The kernel sums per joint in O(n + B): with ``M_j`` the mass beyond joint j and ``S_j`` its
first moment ``sum m c``, ``tau_j = -z_j . ((S_j - M_j o_j) x g)`` (revolute) and
``tau_j = -M_j z_j . g`` (prismatic). :func:`gravity_torques_ref` builds the Jacobians
instead (the readable reference); tests compare both with pinocchio.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from modarm._jit import kernel_array, njit
from modarm.kinematics.dh import DHChain


class Loads(NamedTuple):
    """What the statics kernels need besides the frames (one value, built once per robot).

    Attributes
    ----------
    body_frame : int64 (B,)
        D-H frame (0..n) each body moves with.
    body_com : float64 (B, 3)
        Each body's centre of mass in that frame.
    body_mass : float64 (B,)
    payload_mass : float
    payload_com : float64 (3,)
        The payload's centre of mass in the tool frame.
    n_T_tool : float64 (4, 4)
        The chain's tool frame in frame n.
    prismatic : bool (n,)
    free : int64 (dof,)
        The free joints (those tau is reported for).
    gravity : float64 (3,)
        Gravity in world axes.
    """

    body_frame: np.ndarray
    body_com: np.ndarray
    body_mass: np.ndarray
    payload_mass: float
    payload_com: np.ndarray
    n_T_tool: np.ndarray
    prismatic: np.ndarray
    free: np.ndarray
    gravity: np.ndarray


def make_loads(chain: DHChain, body_frame, body_com, body_mass, gravity=(0.0, 0.0, -9.81),
               payload_mass: float = 0.0, payload_com=(0.0, 0.0, 0.0)) -> Loads:
    """Validate and pack the loads of a chain.

    Parameters
    ----------
    chain : DHChain
    body_frame : array_like of int, shape (B,)
        D-H frame index (0..n) of each body.
    body_com : array_like, shape (B, 3)
        Centre of mass of each body in its frame.
    body_mass : array_like, shape (B,)
        Masses (>= 0).
    gravity : array_like, shape (3,)
    payload_mass : float
        Mass at the tool (>= 0; 0 for none).
    payload_com : array_like, shape (3,)
        Its centre of mass in the tool frame.
    """
    f = np.asarray(body_frame, dtype=np.int64).reshape(-1)
    B = f.shape[0]
    c = np.asarray(body_com, dtype=float).reshape(B, 3)
    m = np.asarray(body_mass, dtype=float).reshape(B)
    g = np.asarray(gravity, dtype=float).reshape(3)
    pc = np.asarray(payload_com, dtype=float).reshape(3)
    pm = float(payload_mass)
    if B and (f.min() < 0 or f.max() > chain.n):
        raise ValueError(f"body_frame: expected D-H frame indices 0..{chain.n}, got "
                         f"{f.min()}..{f.max()}")
    if not (np.all(np.isfinite(m)) and np.all(m >= 0) and np.isfinite(pm) and pm >= 0):
        raise ValueError("masses must be finite and >= 0")
    if not (np.all(np.isfinite(c)) and np.all(np.isfinite(g)) and np.all(np.isfinite(pc))):
        raise ValueError("centres of mass and gravity must be finite")
    A = kernel_array
    return Loads(A(f), A(c), A(m), pm, A(pc), A(chain.n_T_tool, float), A(chain.prismatic),
                 A(chain.free), A(g))


@njit(cache=True, _nrt=False)
def gravity_torques_posture(loads, frames, acc, out):
    """Torques (dof,) holding one posture, into ``out``. njit-callable.

    ``frames`` (n+1, 4, 4) are the posture's D-H frames; ``acc`` (n+1, 4) is scratch (mass
    and first moment per frame).
    """
    n = frames.shape[0] - 1
    for k in range(n + 1):
        acc[k, 0] = 0.0
        acc[k, 1] = 0.0
        acc[k, 2] = 0.0
        acc[k, 3] = 0.0
    for b in range(loads.body_frame.shape[0]):
        k = loads.body_frame[b]
        m = loads.body_mass[b]
        F = frames[k]
        x, y, z = loads.body_com[b, 0], loads.body_com[b, 1], loads.body_com[b, 2]
        acc[k, 0] += m
        acc[k, 1] += m * (F[0, 0] * x + F[0, 1] * y + F[0, 2] * z + F[0, 3])
        acc[k, 2] += m * (F[1, 0] * x + F[1, 1] * y + F[1, 2] * z + F[1, 3])
        acc[k, 3] += m * (F[2, 0] * x + F[2, 1] * y + F[2, 2] * z + F[2, 3])
    pm = loads.payload_mass
    if pm > 0.0:
        F = frames[n]
        T = loads.n_T_tool
        p = loads.payload_com
        lx = T[0, 0] * p[0] + T[0, 1] * p[1] + T[0, 2] * p[2] + T[0, 3]
        ly = T[1, 0] * p[0] + T[1, 1] * p[1] + T[1, 2] * p[2] + T[1, 3]
        lz = T[2, 0] * p[0] + T[2, 1] * p[1] + T[2, 2] * p[2] + T[2, 3]
        acc[n, 0] += pm
        acc[n, 1] += pm * (F[0, 0] * lx + F[0, 1] * ly + F[0, 2] * lz + F[0, 3])
        acc[n, 2] += pm * (F[1, 0] * lx + F[1, 1] * ly + F[1, 2] * lz + F[1, 3])
        acc[n, 3] += pm * (F[2, 0] * lx + F[2, 1] * ly + F[2, 2] * lz + F[2, 3])
    gx, gy, gz = loads.gravity[0], loads.gravity[1], loads.gravity[2]
    # suffix sums: joint j (about z of frame j) carries frames j+1..n
    M = 0.0
    Sx = Sy = Sz = 0.0
    f = loads.free.shape[0] - 1
    for j in range(n - 1, -1, -1):
        M += acc[j + 1, 0]
        Sx += acc[j + 1, 1]
        Sy += acc[j + 1, 2]
        Sz += acc[j + 1, 3]
        if f < 0 or loads.free[f] != j:
            continue
        F = frames[j]
        zx, zy, zz = F[0, 2], F[1, 2], F[2, 2]
        if loads.prismatic[j]:
            out[f] = -M * (zx * gx + zy * gy + zz * gz)
        else:
            rx = Sx - M * F[0, 3]
            ry = Sy - M * F[1, 3]
            rz = Sz - M * F[2, 3]
            # -z . (r x g)
            out[f] = -(zx * (ry * gz - rz * gy) + zy * (rz * gx - rx * gz)
                       + zz * (rx * gy - ry * gx))
        f -= 1


@njit(cache=True, _nrt=False)
def _torques_loop(loads, frames, acc, out):
    for i in range(frames.shape[0]):
        gravity_torques_posture(loads, frames[i], acc, out[i])


@njit(cache=True)
def _torques_batch(loads, frames, out):
    _torques_loop(loads, frames, np.zeros((frames.shape[1], 4)), out)


def _check_frames(chain: DHChain, frames):
    F = np.asarray(frames, dtype=np.float64)
    if F.ndim < 3 or F.shape[-3:] != (chain.n + 1, 4, 4):
        raise ValueError(f"frames must have shape (..., {chain.n + 1}, 4, 4), got {F.shape}")
    return F


def gravity_torques(chain: DHChain, frames, loads: Loads) -> np.ndarray:
    """Joint torques (free joints) holding the weights in each posture (module docstring).

    Parameters
    ----------
    chain : DHChain
        The chain ``loads`` was made for (its joint count is checked).
    frames : array_like, shape (..., n + 1, 4, 4)
        D-H frames of each posture (``fk_frames``).
    loads : Loads
        From :func:`make_loads`.

    Returns
    -------
    tau : ndarray, shape (..., dof)
    """
    F = _check_frames(chain, frames)
    if loads.prismatic.shape[0] != chain.n or loads.free.shape[0] != chain.dof:
        raise ValueError("loads were made for another chain")
    shape = F.shape[:-3]
    flat = np.ascontiguousarray(F.reshape((-1,) + F.shape[-3:]))
    out = np.zeros((flat.shape[0], chain.dof))
    _torques_batch(loads, flat, out)
    return out.reshape(shape + (chain.dof,))


def gravity_torques_ref(chain: DHChain, frames, loads: Loads) -> np.ndarray:
    """NumPy reference of :func:`gravity_torques`: ``-sum_b J_b^T m_b g`` with the CoM
    Jacobians built column by column."""
    F = _check_frames(chain, frames)
    n = chain.n
    g = loads.gravity
    points = [(k, loads.body_com[b], loads.body_mass[b]) for b, k in enumerate(loads.body_frame)]
    if loads.payload_mass > 0:
        p = (loads.n_T_tool @ np.append(loads.payload_com, 1.0))[:3]
        points.append((n, p, loads.payload_mass))
    tau = np.zeros(F.shape[:-3] + (n,))
    for k, local, m in points:
        c = np.einsum("...ij,j->...i", F[..., k, :3, :3], local) + F[..., k, :3, 3]
        for j in range(k):  # joints 0..k-1 carry frame k
            z = F[..., j, :3, 2]
            col = z if chain.prismatic[j] else np.cross(z, c - F[..., j, :3, 3])
            tau[..., j] -= np.einsum("...i,i->...", col, m * g)
    return tau[..., chain.free]


def torque_excess(tau, limits) -> np.ndarray:
    """Sum over joints of ``max(0, |tau_j| - limit_j)``: 0 exactly when every joint can
    hold its load (limits: ``peakTorque`` per free joint, ``inf`` for none)."""
    tau = np.asarray(tau, dtype=float)
    lim = np.broadcast_to(np.asarray(limits, dtype=float), tau.shape[-1:])
    if np.any(np.isnan(lim)) or np.any(lim < 0):
        raise ValueError(f"torque limits must be >= 0, got {lim}")
    return np.maximum(np.abs(tau) - lim, 0.0).sum(axis=-1)
