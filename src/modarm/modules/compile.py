"""Compile a chain of general modules to kinematics: a :class:`ChainModel`.

The D-H chain comes from :func:`modarm.kinematics.dh_extract.dh_from_axes` (the base body's
pose, the joint axes at q = 0 in chain order with their prismatic flags and limits, the TCP
at q = 0); every body is anchored to the D-H frame it moves with
(:func:`~modarm.kinematics.dh_extract.rigid_anchors`), so that for every q::

    world_T_tool(q) = fk(dh, q)
    world_T_body[b](q) = fk_frames(dh, q)[body_frame[b]] @ frame_T_body[b]
    skeleton point p(q) = fk_frames(dh, q)[skeleton_frame[p]] @ [skeleton_local[p], 1]

The skeleton (for the zero-radius obstacle term, like ``assembly.skeleton_anchors``) is the
polyline through each module's in connector, the origins of the joints on its way (fixed
joints included) and its out connector, in chain order (the base starts at its world
connector, the end effector ends at its TCP). A point that coincides with the one before it
for every q (same frame, or only revolute joints between them whose axes pass through it) is
left out, so the paper catalog gives the paper's polyline point for point.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from modarm.kinematics.dh import DHChain
from modarm.kinematics.dh_extract import dh_from_axes, rigid_anchors
from modarm.kinematics.reference import fk_frames_ref
from modarm.modules._errors import ChainError
from modarm.modules.chain import Chain, validate_chain, walk
from modarm.modules.model import Geometry, ModuleDB

#: two skeleton points closer than this (times max(1, |p|), length unit) at q = 0 may be the
#: same point (well above the 12-decimal rounding of the D-H parameters)
SAME_POINT = 1e-9


@dataclass(frozen=True, eq=False)
class ChainModel:
    """A chain of modules compiled for kinematics (built once per chain).

    Attributes
    ----------
    chain : Chain
    dh : DHChain
        Standard D-H chain; its q is the modules' joint values in chain order (radians for
        revolute, the DB's length unit for prismatic joints), limits from the modules.
    base_pose : ndarray, shape (4, 4)
        The base body's world pose.
    joints : tuple of (int, str)
        For each D-H joint: the chain element index and the module's joint ID.
    velocity, acceleration, peak_torque : ndarray, shape (n,)
        Joint limits (``inf`` where the module gives none).
    body_element : ndarray of int, shape (B,)
        The chain element of each body.
    body_ids : tuple of str
        Each body's ID in its module.
    body_frame : ndarray of int, shape (B,)
        The D-H frame (0..n) each body moves with.
    frame_T_body : ndarray, shape (B, 4, 4)
        The body in that frame.
    mass : ndarray, shape (B,)
    r_com : ndarray, shape (B, 3)
        Centre of mass in the body frame.
    inertia : ndarray, shape (B, 3, 3)
        About the centre of mass, body axes.
    collision : tuple of tuple of Geometry
        Each body's collision geometry (poses in the body frame).
    skeleton_frame : ndarray of int, shape (P,)
    skeleton_local : ndarray, shape (P, 3)
        Skeleton points in the D-H frame they move with.
    """

    chain: Chain
    dh: DHChain
    base_pose: np.ndarray
    joints: tuple[tuple[int, str], ...]
    velocity: np.ndarray
    acceleration: np.ndarray
    peak_torque: np.ndarray
    body_element: np.ndarray
    body_ids: tuple[str, ...]
    body_frame: np.ndarray
    frame_T_body: np.ndarray
    mass: np.ndarray
    r_com: np.ndarray
    inertia: np.ndarray
    collision: tuple[tuple[Geometry, ...], ...]
    skeleton_frame: np.ndarray
    skeleton_local: np.ndarray

    @property
    def dof(self) -> int:
        """Degrees of freedom."""
        return self.dh.n

    @property
    def prismatic(self) -> np.ndarray:
        """Prismatic joints, shape (n,)."""
        return self.dh.prismatic

    def body_poses(self, q) -> np.ndarray:
        """World poses of all bodies (reference kinematics): (..., n) -> (..., B, 4, 4)."""
        F = fk_frames_ref(self.dh, q)
        return np.take(F, self.body_frame, axis=-3) @ self.frame_T_body

    def skeleton(self, q) -> np.ndarray:
        """World skeleton points (reference kinematics): (..., n) -> (..., P, 3)."""
        F = np.take(fk_frames_ref(self.dh, q), self.skeleton_frame, axis=-3)
        return np.einsum("...ij,...j->...i", F[..., :3, :3], self.skeleton_local) + F[..., :3, 3]

    def q_to_file(self, q) -> np.ndarray:
        """Joint values as result files write them: degrees for revolute, length for prismatic."""
        q = np.asarray(q, dtype=float)
        return np.where(self.prismatic, q, np.degrees(q))

    def q_from_file(self, values) -> np.ndarray:
        """The inverse of :meth:`q_to_file`."""
        v = np.asarray(values, dtype=float)
        return np.where(self.prismatic, v, np.radians(v))


def compile_chain(chain: Chain, db: ModuleDB, base_pose=None) -> ChainModel:
    """Compile a validated chain to a :class:`ChainModel`.

    Parameters
    ----------
    chain : Chain
    db : ModuleDB
    base_pose : array_like, shape (4, 4), optional
        The base body's world pose (default identity).

    Raises
    ------
    ChainError
        If the chain is invalid for the DB or has no joints.
    """
    base = np.eye(4) if base_pose is None else np.asarray(base_pose, dtype=float)
    res = validate_chain(chain, db)
    w = walk(chain, db, None, base, resolved=res)
    if not w.joints:
        raise ChainError(f"chain {chain}: no joints; a robot needs at least one")
    axes = [(F[:3, 3].copy(), F[:3, 2].copy()) for _, _, _, F, _ in w.joints]
    prismatic = np.array([p for *_, p in w.joints], dtype=bool)
    jrows = []
    for i, jid, _, _, _ in w.joints:
        jrows.append(res[i].module.joints[_joint_index(res[i].module, jid)])
    q_min = np.array([j.q_min for j in jrows])
    q_max = np.array([j.q_max for j in jrows])
    dh, _ = dh_from_axes(base, axes, w.tcp, prismatic=prismatic, q_min=q_min, q_max=q_max,
                         name=str(chain))
    # anchor to the frames the D-H chain itself gives at q = 0 (its parameters are rounded to
    # 12 decimals), so that fk_frames(dh, 0)[frame] @ frame_T_body is the body's pose
    frames0 = fk_frames_ref(dh, np.zeros(dh.n))
    body_frame = np.array([f for _, _, f, _ in w.bodies], dtype=np.int64)
    poses0 = np.array([T for *_, T in w.bodies])
    frame_T_body = rigid_anchors(frames0, body_frame, poses0)
    bodies = [res[i].module.body(bid) for i, bid, _, _ in w.bodies]
    sk_frame, sk_local = _skeleton(w, frames0, prismatic)
    ro = _readonly
    return ChainModel(
        chain=chain, dh=dh, base_pose=ro(base),
        joints=tuple((i, jid) for i, jid, *_ in w.joints),
        velocity=ro([j.velocity for j in jrows]),
        acceleration=ro([j.acceleration for j in jrows]),
        peak_torque=ro([j.peak_torque for j in jrows]),
        body_element=ro(np.array([i for i, *_ in w.bodies], dtype=np.int64), np.int64),
        body_ids=tuple(bid for _, bid, _, _ in w.bodies),
        body_frame=ro(body_frame, np.int64),
        frame_T_body=ro(frame_T_body),
        mass=ro([b.mass for b in bodies]),
        r_com=ro(np.array([b.r_com for b in bodies]).reshape(-1, 3)),
        inertia=ro(np.array([b.inertia for b in bodies]).reshape(-1, 3, 3)),
        collision=tuple(b.collision for b in bodies),
        skeleton_frame=ro(sk_frame, np.int64),
        skeleton_local=ro(sk_local),
    )


def _readonly(a, dtype=float) -> np.ndarray:
    a = np.array(a, dtype=dtype)
    a.setflags(write=False)
    return a


def _joint_index(module, joint_id) -> int:
    return next(k for k, j in enumerate(module.joints) if j.id == joint_id)


def _skeleton(w, frames0, prismatic):
    """Skeleton anchors: drop a point that equals the previous one for every q."""
    idx, pts = [], []
    for f, p in w.points:
        p = np.asarray(p, dtype=float)
        if idx and _same_for_all_q(idx[-1], pts[-1], f, p, frames0, prismatic):
            continue
        idx.append(f)
        pts.append(p)
    idx = np.array(idx, dtype=np.int64)
    Finv = np.linalg.inv(frames0[idx])
    local = np.einsum("pij,pj->pi", Finv[:, :3, :3], np.array(pts)) + Finv[:, :3, 3]
    return idx, local


def _same_for_all_q(fa, pa, fb, pb, frames0, prismatic) -> bool:
    """Points ``pa`` (moving with frame fa) and ``pb`` (frame fb >= fa) coincide for every q:
    equal at q = 0 and every joint between them revolute with its axis through the point."""
    if np.linalg.norm(pb - pa) > SAME_POINT * max(1.0, float(np.abs(pa).max())):
        return False
    for j in range(fa, fb):  # joint j+1 (0-based j) turns about z of frame j
        if prismatic[j]:
            return False
        F = frames0[j]
        v = pa - F[:3, 3]
        off = v - np.dot(v, F[:3, 2]) * F[:3, 2]
        if np.linalg.norm(off) > SAME_POINT * max(1.0, float(np.abs(pa).max())):
            return False
    return True


def chain_joint_limits_deg(model: ChainModel) -> tuple[np.ndarray, np.ndarray]:
    """Joint limits as files write them (degrees for revolute, length for prismatic)."""
    return model.q_to_file(model.dh.q_min), model.q_to_file(model.dh.q_max)
