"""Joint torques along a trajectory: rigid-body inverse dynamics, rotor inertia and friction.

The torque model of timor-python 1.1.1 (``PinRobot.id``), so that modarm can time a trajectory
within the modules' torque limits before timor checks it::

    tau = RNEA(q, dq, ddq)  +  G^2 I_rotor ddq  +  damping dq  +  coulomb sin(atan(100 dq))

``RNEA`` is the rigid-body torque (Newton-Euler) of the bodies with gravity, ``G`` a joint's
gear ratio, ``I_rotor`` its motor inertia, ``damping`` and ``coulomb`` its viscous and Coulomb
friction (the smooth signum is timor's). The bodies are those of a compiled chain
(:class:`modarm.modules.ChainModel`: mass, centre of mass and inertia, each body anchored to a
D-H frame), lumped per frame.

The rigid-body part is computed in world axes: for joint j (about or along the z axis of D-H
frame j, through its origin ``o_j``) the torque is the moment about that axis of what the
bodies moved by the joint need,

    tau_j = z_j . sum over bodies b after j of [ I_b alpha_b + w_b x (I_b w_b)
                                               + (c_b - o_j) x m_b (a_b - g) ]

(prismatic: ``tau_j = z_j . sum m_b (a_b - g)``), with the bodies' angular velocities ``w``,
accelerations ``alpha`` and centre-of-mass accelerations ``a`` from the forward recursion.
This is a direct O(n^2) form of the recursion, batched over samples: the NumPy reference.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np

from modarm.kinematics.reference import fk_frames_ref


@dataclass(frozen=True, eq=False)
class Dynamics:
    """A chain's dynamic parameters, lumped per D-H frame (see the module docstring).

    Attributes
    ----------
    dh : DHChain
    mass : ndarray, shape (n + 1,)
        Mass moving with each D-H frame (frame 0: the base, which no joint moves).
    com : ndarray, shape (n + 1, 3)
        Its centre of mass in that frame.
    inertia : ndarray, shape (n + 1, 3, 3)
        Its inertia about that centre of mass, frame axes.
    rotor : ndarray, shape (n,)
        ``gear_ratio^2 * motor_inertia`` per joint.
    damping, coulomb : ndarray, shape (n,)
        Viscous and Coulomb friction per joint.
    gravity : ndarray, shape (3,)
    """

    dh: object
    mass: np.ndarray
    com: np.ndarray
    inertia: np.ndarray
    rotor: np.ndarray
    damping: np.ndarray
    coulomb: np.ndarray
    gravity: np.ndarray

    @classmethod
    def of_chain(cls, model, db, gravity=(0.0, 0.0, -9.81)) -> Dynamics:
        """From a compiled chain and its module DB (joint drive data from the modules)."""
        from modarm.modules.chain import validate_chain

        n = model.dof
        mass = np.zeros(n + 1)
        first = np.zeros((n + 1, 3))
        second = np.zeros((n + 1, 3, 3))
        for b in range(len(model.body_ids)):
            f = int(model.body_frame[b])
            T = model.frame_T_body[b]
            R, p = T[:3, :3], T[:3, 3]
            m = float(model.mass[b])
            c = R @ model.r_com[b] + p                      # centre of mass in frame f
            Ic = R @ model.inertia[b] @ R.T                 # about c, frame axes
            mass[f] += m
            first[f] += m * c
            # inertia about the frame origin (parallel axis), summed
            second[f] += Ic + m * (np.dot(c, c) * np.eye(3) - np.outer(c, c))
        com = np.where(mass[:, None] > 0, first / np.where(mass > 0, mass, 1.0)[:, None], 0.0)
        inertia = second - mass[:, None, None] * (
            np.einsum("fi,fi->f", com, com)[:, None, None] * np.eye(3)
            - np.einsum("fi,fj->fij", com, com))
        joints = []
        for r in validate_chain(model.chain, db):
            joints += [r.module.joints[j] for j, _ in r.passage.movable()]
        rotor = np.array([j.gear_ratio ** 2 * j.motor_inertia for j in joints])
        return cls(dh=model.dh, mass=mass, com=com, inertia=inertia, rotor=rotor,
                   damping=np.array([j.friction_viscous for j in joints]),
                   coulomb=np.array([j.friction_coulomb for j in joints]),
                   gravity=np.asarray(gravity, dtype=float))

    def rigid_body(self, q, dq, ddq) -> np.ndarray:
        """The rigid-body torques (gravity included): (..., n) x 3 -> (..., n)."""
        q, dq, ddq = (np.asarray(x, dtype=float) for x in (q, dq, ddq))
        n = self.dh.n
        pris = np.asarray(self.dh.prismatic, dtype=bool)
        F = fk_frames_ref(self.dh, q)                               # (..., n+1, 4, 4)
        R = F[..., :3, :3]
        o = F[..., :3, 3]
        z = F[..., :3, 2]
        c = np.einsum("...fij,fj->...fi", R, self.com) + o          # world centres of mass
        Iw = R @ self.inertia @ np.swapaxes(R, -1, -2)             # world inertia per frame
        shape = q.shape[:-1]
        w = np.zeros(shape + (n + 1, 3))
        al = np.zeros(shape + (n + 1, 3))
        a = np.zeros(shape + (n + 1, 3))                            # origin accelerations
        a[..., 0, :] = -self.gravity
        for k in range(1, n + 1):
            j = k - 1
            zj = z[..., j, :]
            r = o[..., k, :] - o[..., j, :]
            wp, alp = w[..., k - 1, :], al[..., k - 1, :]
            if pris[j]:
                w[..., k, :] = wp
                al[..., k, :] = alp
                a[..., k, :] = (a[..., k - 1, :] + np.cross(alp, r) + np.cross(wp, np.cross(wp, r))
                                + 2.0 * np.cross(wp, dq[..., j, None] * zj)
                                + ddq[..., j, None] * zj)
            else:
                w[..., k, :] = wp + dq[..., j, None] * zj
                al[..., k, :] = alp + ddq[..., j, None] * zj + np.cross(wp, dq[..., j, None] * zj)
                wk, alk = w[..., k, :], al[..., k, :]
                a[..., k, :] = (a[..., k - 1, :] + np.cross(alk, r)
                                + np.cross(wk, np.cross(wk, r)))
        rc = c - o
        ac = a + np.cross(al, rc) + np.cross(w, np.cross(w, rc))
        force = self.mass[:, None] * ac                              # (..., n+1, 3)
        Iw_w = np.einsum("...fij,...fj->...fi", Iw, w)
        moment_c = np.einsum("...fij,...fj->...fi", Iw, al) + np.cross(w, Iw_w)
        tau = np.empty(shape + (n,))
        for j in range(n):
            zj = z[..., j, :]
            f = force[..., j + 1:, :]
            if pris[j]:
                tau[..., j] = np.einsum("...i,...i->...", zj, f.sum(-2))
            else:
                arm = c[..., j + 1:, :] - o[..., j, None, :]
                m = (moment_c[..., j + 1:, :] + np.cross(arm, f)).sum(-2)
                tau[..., j] = np.einsum("...i,...i->...", zj, m)
        return tau

    @functools.cached_property
    def _loads(self):
        from modarm.kinematics.statics import make_loads

        return make_loads(self.dh, np.arange(self.dh.n + 1), self.com, self.mass,
                          gravity=self.gravity)

    def gravity_torques(self, q) -> np.ndarray:
        """The torques at rest, ``torques(q, 0, 0)`` (gravity only: timor's drive terms
        vanish at rest), by the O(n) statics kernel of :mod:`modarm.kinematics.statics`
        on the lumped frames: (..., n) -> (..., n), for the planner's many postures."""
        from modarm.kinematics import fk_frames
        from modarm.kinematics.statics import gravity_torques

        q = np.asarray(q, dtype=float)
        if self.dh.dof != self.dh.n:          # locked joints: the reference handles them
            return self.rigid_body(q, np.zeros_like(q), np.zeros_like(q))
        return gravity_torques(self.dh, fk_frames(self.dh, q), self._loads)

    def torques(self, q, dq, ddq) -> np.ndarray:
        """Joint torques as timor computes them: rigid body + rotor inertia + friction."""
        dq = np.asarray(dq, dtype=float)
        ddq = np.asarray(ddq, dtype=float)
        return (self.rigid_body(q, dq, ddq) + self.rotor * ddq + self.damping * dq
                + self.coulomb * np.sin(np.arctan(100.0 * dq)))


__all__ = ["Dynamics"]
