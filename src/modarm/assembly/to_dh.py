"""The module model of DESIGN.md: an assembly as a product of transforms, and its D-H chain.

Every module is a product of elementary transforms from one interface frame to the next
(``S = [[0,0,1],[0,-1,0],[1,0,0]]``, q the module joint angle)::

    link L, orientation k : Tz(L) Rz(360 k / R)
    joint type 0 (roll)   : Tz(l1) Rz(q) Tz(d + l2)
    joint type 1 (turret) : Rz(q) Tz(d) S Tz(l1 + l2)
    joint type 2 (elbow)  : Tz(l1) S Rz(q) Tz(d + l2)
    joint type 3 (pivot)  : Tz(l1) S Rz(q) Tz(d) S Tz(l2)
    wrist                 : Tz(l1) Rz(q1) S Rz(q2) S Rz(q3) Tz(l2)

:func:`module_ops` turns an assembly into that list of operations; from it come the direct
forward kinematics (:func:`module_fk`, the test oracle), the module skeleton used for
collisions (:func:`module_skeleton`, :func:`skeleton_anchors`) and the standard D-H chain
(:func:`to_dh`). The D-H frames are placed on the joint axes found at q = 0: the common
normal of consecutive axes, or, for parallel axes, the normal through the next joint's
physical point (which gives the paper's d1 = 1.1 in Table 2); frame n sits at the foot of
the tool point on the last axis (d7 = 0.05 in Table 2); see
:mod:`modarm.kinematics.dh_extract`, which does this for any serial chain.
"""

from __future__ import annotations

import math

import numpy as np

from modarm.assembly.assembly import Assembly
from modarm.geometry.rotations import hom_rot_z, trans_z
from modarm.kinematics.dh import DHChain
from modarm.kinematics.dh_extract import DHPrefix, clean_paper, dh_from_axes

#: The swap S of DESIGN.md as a 4x4 transform (a rotation: S S = I).
S4 = np.array([[0.0, 0, 1, 0], [0, -1, 0, 0], [1, 0, 0, 0], [0, 0, 0, 1]])


def module_ops(assembly: Assembly, catalog) -> list[tuple]:
    """The assembly as elementary operations, base to tool.

    Returns a list of ``("T", length)``, ``("R", angle_rad)``, ``("S",)`` and ``("J", i)``
    (rotation by the module joint angle of joint i, 0-based over all n joints).
    """
    ops: list[tuple] = []
    j = 0
    for row in assembly.rows:
        row_ops, j = _row_ops(row, catalog, j)
        ops += row_ops
    return ops


def _row_ops(row, catalog, j: int) -> tuple[list[tuple], int]:
    """The operations of one row (a link and its joint module) whose first joint is joint
    ``j``, and the index of the next row's first joint."""
    R = catalog.orientations
    ops = [("T", float(catalog.link(row.link).length))]
    if row.orientation % R:
        ops.append(("R", 2.0 * math.pi * row.orientation / R))
    if row.is_wrist:
        w = catalog.wrist(row.joint)
        ops += [("T", w.l1), ("J", j), ("S",), ("J", j + 1), ("S",), ("J", j + 2),
                ("T", w.l2)]
        return ops, j + 3
    m = catalog.joint(row.joint)
    if m.type == 0:
        ops += [("T", m.l1), ("J", j), ("T", m.d + m.l2)]
    elif m.type == 1:
        ops += [("J", j), ("T", m.d), ("S",), ("T", m.l1 + m.l2)]
    elif m.type == 2:
        ops += [("T", m.l1), ("S",), ("J", j), ("T", m.d + m.l2)]
    elif m.type == 3:
        ops += [("T", m.l1), ("S",), ("J", j), ("T", m.d), ("S",), ("T", m.l2)]
    else:  # validated at the boundary; this is a programming error
        raise ValueError(f"unknown joint type {m.type}")
    return ops, j + 1


#: nodes a :class:`WalkMemo` keeps before it starts afresh
WALK_MEMO_SIZE = 16384


def module_walk(assembly: Assembly, catalog, world_T_base=None) -> list[tuple]:
    """``(op, world_T after op)`` at q = 0 for every operation of :func:`module_ops` (a
    search reuses the walks of the prefixes it has seen through :func:`walk_dh`)."""
    base = np.eye(4) if world_T_base is None else np.asarray(world_T_base, dtype=float)
    return list(_walk(module_ops(assembly, catalog), base))


class WalkMemo:
    """What :func:`walk_dh` keeps of every prefix of rows seen (for one catalog and one
    ``world_T_base``): a tree with a node per prefix, so that a lookup hashes each row once.

    A node holds the prefix's walk, the D-H chain of its axes so far
    (:class:`~modarm.kinematics.dh_extract.DHPrefix`) and its joint limits; the memo starts
    afresh past ``size`` nodes (:data:`WALK_MEMO_SIZE`, a few kB each).
    """

    def __init__(self, size: int = WALK_MEMO_SIZE):
        self.size = size
        self.nodes = 0
        self.root: dict = {}


def walk_dh(assembly: Assembly, catalog, world_T_base, memo: WalkMemo) -> tuple[list, DHChain]:
    """``(module_walk(assembly, ...), to_dh(assembly, ...))``, the work of every prefix of rows
    already seen taken from ``memo``: a search's neighbours share their first rows, and only
    the rest is walked and converted. The same operations in the same order as the direct
    calls, so the same bits (tested): only their repetition is saved.
    """
    base = np.eye(4) if world_T_base is None else np.asarray(world_T_base, dtype=float)
    if memo.nodes >= memo.size:
        memo.root.clear()
        memo.nodes = 0
    children = memo.root
    node = None
    for row in assembly.rows:
        hit = children.get(row)
        if hit is None:
            hit = children[row] = (_extend(node, row, catalog, base), {})
            memo.nodes += 1
        node, children = hit
    if node is None or node[3].n == 0:
        raise ValueError("assembly has no joints")
    walk, _, T_end, prefix, lo, hi = node
    chain, _ = prefix.close(T_end, q_min=np.array(lo), q_max=np.array(hi), name=str(assembly))
    return list(walk), chain


def _extend(node, row, catalog, base) -> tuple:
    """The memo node of a prefix followed by ``row``: (walk, next joint, world_T after the
    walk, DHPrefix, lower limits, upper limits)."""
    if node is None:
        walk, j, T, prefix, lo, hi = (), 0, base, DHPrefix.start(base, clean_paper), (), ()
    else:
        walk, j, T, prefix, lo, hi = node
    ops, j_next = _row_ops(row, catalog, j)
    seg = list(_walk(ops, T))
    for _, Ti in seg:
        Ti.flags.writeable = False
    axes = [(Ti[:3, 3].copy(), Ti[:3, 2].copy()) for op, Ti in seg if op[0] == "J"]
    rlo, rhi = _row_limits(row, catalog)
    return walk + tuple(seg), j_next, seg[-1][1], prefix.extend(axes), lo + rlo, hi + rhi


def _row_limits(row, catalog) -> tuple[tuple, tuple]:
    """Lower and upper limits (radians) of one row's joints: a wrist's three, else one."""
    if row.is_wrist:
        lim = catalog.wrist(row.joint).limits
        return tuple(lim[:, 0]), tuple(lim[:, 1])
    m = catalog.joint(row.joint)
    return (m.th_min,), (m.th_max,)


def joint_limits(assembly: Assembly, catalog) -> tuple[np.ndarray, np.ndarray]:
    """Lower and upper limits of the module joint angles in radians, each shape (n,)."""
    lo, hi = (), ()
    for row in assembly.rows:
        rlo, rhi = _row_limits(row, catalog)
        lo, hi = lo + rlo, hi + rhi
    return np.array(lo), np.array(hi)


#: ``trans_z`` / ``hom_rot_z`` of each ("T" | "R", value) seen (read-only), for the walks at
#: q = 0: a catalog has few distinct lengths and angles, and building them cost more than the
#: products; the same matrices, so the same bits
_OP_MATRICES: dict = {}


def _op_matrix(op) -> np.ndarray:
    """The 4x4 matrix of a "T" or "R" operation, from :data:`_OP_MATRICES`."""
    v = op[1]
    key = (op[0], v, math.copysign(1.0, v))  # 0.0 == -0.0 as keys, not as matrices
    M = _OP_MATRICES.get(key)
    if M is None:
        if len(_OP_MATRICES) >= 4096:
            _OP_MATRICES.clear()
        M = trans_z(v) if op[0] == "T" else hom_rot_z(v)
        M.flags.writeable = False
        _OP_MATRICES[key] = M
    return M


def _walk(ops, world_T_base, q=None):
    """Yield (op, world_T_current after op) walking the chain; batched over q (..., n)."""
    if q is None:
        T = np.array(world_T_base, dtype=float)
    else:
        q = np.asarray(q, dtype=float)
        T = np.broadcast_to(np.asarray(world_T_base, dtype=float), q.shape[:-1] + (4, 4))
    for op in ops:
        kind = op[0]
        if kind == "T":
            T = T @ (trans_z(op[1]) if q is not None else _op_matrix(op))
        elif kind == "R":
            T = T @ (hom_rot_z(op[1]) if q is not None else _op_matrix(op))
        elif kind == "S":
            T = T @ S4
        elif q is not None:
            c, s = np.cos(q[..., op[1]]), np.sin(q[..., op[1]])
            Rz = np.zeros(q.shape[:-1] + (4, 4))
            Rz[..., 0, 0] = c
            Rz[..., 0, 1] = -s
            Rz[..., 1, 0] = s
            Rz[..., 1, 1] = c
            Rz[..., 2, 2] = 1.0
            Rz[..., 3, 3] = 1.0
            T = T @ Rz
        yield op, T


def module_fk(assembly: Assembly, catalog, q, world_T_base=None) -> np.ndarray:
    """Tool pose by direct composition of the module transforms: (..., n) -> (..., 4, 4)."""
    base = np.eye(4) if world_T_base is None else world_T_base
    T = None
    for _, T in _walk(module_ops(assembly, catalog), base, q):
        pass
    return T


def module_skeleton(assembly: Assembly, catalog, q, world_T_base=None) -> np.ndarray:
    """The module skeleton polyline: (..., n) -> (..., P, 3).

    The base interface origin, then a point after every non-zero translation (each link's
    segment; each joint module's l1, d and l2 segments; the wrist's l1 to the wrist centre and
    l2 to the tool point).
    """
    base = np.eye(4) if world_T_base is None else np.asarray(world_T_base, dtype=float)
    q = np.asarray(q, dtype=float)
    pts = [np.broadcast_to(base[:3, 3], q.shape[:-1] + (3,))]
    for op, T in _walk(module_ops(assembly, catalog), base, q):
        if op[0] == "T" and op[1] != 0.0:
            pts.append(T[..., :3, 3])
    return np.stack(pts, axis=-2)


def to_dh(assembly: Assembly, catalog, world_T_base=None, walk=None) -> DHChain:
    """The standard D-H chain of an assembly (DESIGN.md's convention), with joint limits.

    The chain's forward kinematics equals :func:`module_fk` for every q (tested), and the
    tool frame of the chain is the module chain's final interface frame. The frames are placed
    by :func:`modarm.kinematics.dh_extract.dh_from_axes` on the joint axes at q = 0.
    ``walk``: the assembly's :func:`module_walk` in ``world_T_base`` when the caller has it.
    """
    base = np.eye(4) if world_T_base is None else np.asarray(world_T_base, dtype=float)
    axes = []  # (point, direction) of each joint axis at q = 0, world frame
    T_end = base
    for op, T in (walk if walk is not None else _walk(module_ops(assembly, catalog), base)):
        if op[0] == "J":
            axes.append((T[:3, 3].copy(), T[:3, 2].copy()))
        T_end = T
    if not axes:
        raise ValueError("assembly has no joints")
    q_min, q_max = joint_limits(assembly, catalog)
    chain, _ = dh_from_axes(base, axes, T_end, q_min=q_min, q_max=q_max, name=str(assembly),
                            rounding=clean_paper)
    return chain


def skeleton_anchors(assembly: Assembly, catalog, world_T_base=None, chain: DHChain | None = None,
                     walk=None):
    """Skeleton points attached to D-H frames, for fast skeletons from ``fk_frames``.

    Returns
    -------
    frame_index : ndarray of int, shape (P,)
        The D-H frame (0..n) each skeleton point moves with.
    local_points : ndarray, shape (P, 3)
        The point in that frame, so that the world point is
        ``fk_frames(chain, q)[..., frame_index[k], :, :] @ [local_points[k], 1]``.

    ``walk``: the assembly's :func:`module_walk` in ``world_T_base`` when the caller has it.
    """
    base = np.eye(4) if world_T_base is None else np.asarray(world_T_base, dtype=float)
    if chain is None:
        chain = to_dh(assembly, catalog, base)
    from modarm.kinematics.reference import fk_frames_ref

    F0 = fk_frames_ref(chain, np.zeros(chain.dof))  # frames at q = 0
    Finv = np.linalg.inv(F0)
    idx = [0]
    pts = [base[:, 3]]       # homogeneous points: (x, y, z, 1) at q = 0
    joints_seen = 0
    for op, T in (walk if walk is not None else _walk(module_ops(assembly, catalog), base)):
        if op[0] == "J":
            joints_seen = op[1] + 1
        elif op[0] == "T" and op[1] != 0.0:
            idx.append(joints_seen)
            pts.append(T[:, 3])
    P = np.array(pts)
    P[:, 3] = 1.0
    local = np.array([(Finv[i] @ p)[:3] for i, p in zip(idx, P)])
    return np.array(idx, dtype=np.int64), local


def joint_points(assembly: Assembly, catalog, world_T_base=None) -> np.ndarray:
    """World position of each joint at q = 0 where the module model turns by ``q_i`` (on the
    hardware, unlike a D-H origin), shape (n, 3)."""
    base = np.eye(4) if world_T_base is None else np.asarray(world_T_base, dtype=float)
    pts = [T[:3, 3].copy() for op, T in _walk(module_ops(assembly, catalog), base)
           if op[0] == "J"]
    return np.array(pts).reshape(-1, 3)


def skeleton_from_frames(frames, frame_index, local_points) -> np.ndarray:
    """World skeleton points from D-H frames (..., n+1, 4, 4) and anchors -> (..., P, 3)."""
    F = np.take(np.asarray(frames), frame_index, axis=-3)  # (..., P, 4, 4)
    return np.einsum("...ij,...j->...i", F[..., :3, :3], local_points) + F[..., :3, 3]
