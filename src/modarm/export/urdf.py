"""URDF export of a D-H chain, for ROS, pinocchio, yourdfpy and every other URDF consumer.

Structure of the written robot (``n`` joints, standard D-H, :mod:`modarm.kinematics.dh`)::

    world --fixed(world_T_base)--> frame_0
    frame_0 --joint_1(about z, origin I)--> link_1
    link_{i-1} --joint_i(about z, origin F_{i-1})--> link_i        (i = 2..n)
    link_i --fixed(F_i)--> frame_i                                   (i = 1..n, leaf links)
    frame_n --fixed(n_T_tool)--> tool

Joint ``i`` turns about the z axis of D-H frame ``i-1`` by the module joint angle ``q_i``.
Because ``A_i = Rz(q_i) F_i`` with the *fixed part* ``F_i = Rz(theta_offset_i) Tz(d_i)
Tx(a_i) Rx(alpha_i)``, the body ``link_i`` of joint ``i`` is frame ``i-1`` turned by
``q_i``, and ``F_i`` is the origin of joint ``i+1`` in ``link_i``. The links ``frame_i``
are the D-H frames themselves (``frame_0`` is the robot base), so that
``world_T_frame_i(q) == fk_frames(chain, q)[i]`` and ``world_T_tool(q) == fk(chain, q)``
for a URDF consumer with joint values ``q`` (radians, the module joint angles).

Joints with finite limits are ``revolute`` with ``lower/upper = q_min/q_max``; joints with
an infinite limit are ``continuous``. Locked joints (a reduced-order derivative) become
``fixed`` joints at their frozen angle, so the URDF's actuated joints are the chain's free
joints in order. modarm designs kinematics only: the ``effort`` and ``velocity`` of every
limit are placeholders (:data:`PLACEHOLDER_EFFORT` N m, :data:`PLACEHOLDER_VELOCITY`
rad/s), and links carry no inertia.

With a module skeleton (:func:`modarm.assembly.skeleton_anchors`), every non-degenerate
skeleton segment becomes a cylinder ``<visual>`` on the D-H frame link it is rigid with.
"""

from __future__ import annotations

import math
from pathlib import Path
from xml.sax.saxutils import quoteattr

import numpy as np

from modarm._io import write_text_atomic
from modarm.kinematics.dh import DHChain, dh_matrix

#: placeholder joint effort limit (N m) written into every ``<limit>``: not a design value
PLACEHOLDER_EFFORT = 100.0
#: placeholder joint velocity limit (rad/s) written into every ``<limit>``: not a design value
PLACEHOLDER_VELOCITY = 1.0


# --------------------------------------------------------------------------------------
# rotation matrix -> URDF rpy
# --------------------------------------------------------------------------------------
def _rx(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[1.0, 0, 0], [0, c, -s], [0, s, c]])


def _ry(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0, s], [0, 1.0, 0], [-s, 0, c]])


def _rz(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]])


def rpy_from_matrix(R) -> tuple[float, float, float]:
    """URDF roll, pitch, yaw of a rotation matrix: ``R = Rz(yaw) Ry(pitch) Rx(roll)``.

    Robust near gimbal lock (``pitch = +-90 deg``): pitch comes from ``atan2`` (full
    precision at +-90 deg), yaw from the direction of the first column (any value when it
    vanishes), and roll from what is left, ``Ry(pitch)^T Rz(yaw)^T R``, so the three angles reproduce ``R`` to
    rounding error even when yaw and roll are individually ill-determined.

    Parameters
    ----------
    R : array_like, shape (3, 3)
        A rotation matrix.

    Returns
    -------
    roll, pitch, yaw : float
        Radians; ``pitch`` in ``[-pi/2, pi/2]``.
    """
    R = np.asarray(R, dtype=float)
    pitch = math.atan2(-R[2, 0], math.hypot(R[0, 0], R[1, 0]))
    # (cy cp, sy cp) is the first column's top: its direction gives yaw to within
    # eps / cos(pitch), and a yaw error e leaves a residual of only e * cos(pitch) ~ eps
    # below, which roll absorbs. At exact gimbal lock atan2(0, 0) = 0 is as good as any yaw.
    yaw = math.atan2(R[1, 0], R[0, 0])
    rest = _ry(pitch).T @ _rz(yaw).T @ R  # = Rx(roll) up to rounding
    roll = math.atan2(rest[2, 1], rest[1, 1])
    return roll, pitch, yaw


def matrix_from_rpy(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """The URDF rotation ``Rz(yaw) Ry(pitch) Rx(roll)``, shape (3, 3)."""
    return _rz(yaw) @ _ry(pitch) @ _rx(roll)


# --------------------------------------------------------------------------------------
# XML helpers
# --------------------------------------------------------------------------------------
def _f(x: float) -> str:
    """A float with full round-trip precision, tiny values cleaned to 0."""
    x = float(x)
    if abs(x) < 1e-15:
        x = 0.0
    return repr(x)


def _origin(T) -> str:
    T = np.asarray(T, dtype=float)
    r, p, y = rpy_from_matrix(T[:3, :3])
    xyz = " ".join(_f(v) for v in T[:3, 3])
    return f'<origin xyz="{xyz}" rpy="{_f(r)} {_f(p)} {_f(y)}"/>'


def _fixed_part(chain: DHChain, i: int) -> np.ndarray:
    """``F_i = Rz(theta_offset_i) Tz(d_i) Tx(a_i) Rx(alpha_i)`` (0-based i), 4x4."""
    return dh_matrix(chain.theta_offset[i], chain.d[i], chain.a[i], chain.alpha[i])


def _rot_z4(q: float) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = _rz(q)
    return T


def _cylinder_visuals(chain: DHChain, skeleton, radius: float) -> dict[int, list[str]]:
    """Cylinder ``<visual>`` elements per D-H frame index from skeleton anchors.

    A segment from point k (rigid with frame f_k) to point k+1 (frame f_{k+1} >= f_k) is
    drawn on frame f_{k+1}, with point k expressed there at the module zero q = 0. Segments
    that cross a joint lie along its axis in the module model, so they do not depend on q.
    """
    frame_index, local = skeleton
    frame_index = np.asarray(frame_index, dtype=int)
    local = np.asarray(local, dtype=float)
    # frame poses at q = 0 relative to frame 0 (base) to move points between frames
    F = [np.eye(4)]
    q0 = chain.full_q(np.zeros(chain.dof))
    for i in range(chain.n):
        F.append(F[-1] @ _rot_z4(q0[i]) @ _fixed_part(chain, i))
    out: dict[int, list[str]] = {}
    for k in range(len(frame_index) - 1):
        fa, fb = int(frame_index[k]), int(frame_index[k + 1])
        host = max(fa, fb)
        pa = np.linalg.inv(F[host]) @ F[fa] @ np.append(local[k], 1.0)
        pb = np.linalg.inv(F[host]) @ F[fb] @ np.append(local[k + 1], 1.0)
        seg = pb[:3] - pa[:3]
        length = float(np.linalg.norm(seg))
        if length < 1e-9:
            continue
        z = seg / length
        # any rotation taking z to the segment direction
        helper = np.array([1.0, 0, 0]) if abs(z[0]) < 0.9 else np.array([0, 1.0, 0])
        x = np.cross(helper, z)
        x /= np.linalg.norm(x)
        y = np.cross(z, x)
        T = np.eye(4)
        T[:3, :3] = np.column_stack([x, y, z])
        T[:3, 3] = 0.5 * (pa[:3] + pb[:3])
        out.setdefault(host, []).append(
            f'    <visual name="segment_{k}">\n'
            f"      {_origin(T)}\n"
            f'      <geometry><cylinder radius="{_f(radius)}" length="{_f(length)}"/></geometry>\n'
            f'      <material name="module"/>\n'
            f"    </visual>")
    return out


# --------------------------------------------------------------------------------------
# public API
# --------------------------------------------------------------------------------------
def chain_to_urdf(chain: DHChain, name: str = "modarm_robot", skeleton=None,
                  radius: float = 0.03) -> str:
    """A URDF document (string) of a D-H chain.

    Parameters
    ----------
    chain : DHChain
        The robot; locked joints become fixed joints at their frozen angle.
    name : str
        The ``<robot name>``.
    skeleton : tuple (frame_index (P,), local_points (P, 3)), optional
        Module skeleton anchors (:func:`modarm.assembly.skeleton_anchors`): drawn as
        cylinder visuals of ``radius``. Without it the URDF has no geometry.
    radius : float
        Cylinder radius of the skeleton visuals (length unit).

    Returns
    -------
    str
        The URDF XML. Link names: ``world``, ``frame_0`` .. ``frame_n`` (the D-H frames),
        ``link_1`` .. ``link_n`` (joint bodies), ``tool``; joint names ``joint_1`` ..
        ``joint_n`` (1-based, as the paper's tables).
    """
    n = chain.n
    visuals = _cylinder_visuals(chain, skeleton, radius) if skeleton is not None else {}
    lines = ['<?xml version="1.0"?>',
             (f"<!-- written by modarm: standard D-H chain, {n} joints ({chain.dof} free); "
              f"effort/velocity limits are placeholders -->"),
             f"<robot name={quoteattr(str(name))}>"]
    if visuals:
        lines.append('  <material name="module"><color rgba="0.35 0.45 0.75 1"/></material>')

    def link(lname: str, frame: int | None = None):
        vis = visuals.get(frame, []) if frame is not None else []
        if vis:
            lines.append(f'  <link name="{lname}">')
            lines.extend(vis)
            lines.append("  </link>")
        else:
            lines.append(f'  <link name="{lname}"/>')

    def joint(jname, jtype, parent, child, T, axis=False, limits=None):
        lines.append(f'  <joint name="{jname}" type="{jtype}">')
        lines.append(f'    <parent link="{parent}"/>')
        lines.append(f'    <child link="{child}"/>')
        lines.append(f"    {_origin(T)}")
        if axis:
            lines.append('    <axis xyz="0 0 1"/>')
        if limits is not None:
            lo, hi = limits
            bounds = "" if lo is None else f'lower="{_f(lo)}" upper="{_f(hi)}" '
            lines.append(f'    <limit {bounds}effort="{_f(PLACEHOLDER_EFFORT)}" '
                         f'velocity="{_f(PLACEHOLDER_VELOCITY)}"/>')
        lines.append("  </joint>")

    link("world")
    link("frame_0", 0)
    joint("base_joint", "fixed", "world", "frame_0", chain.world_T_base)
    parent, origin = "frame_0", np.eye(4)
    for i in range(n):
        jname, body = f"joint_{i + 1}", f"link_{i + 1}"
        link(body)
        if chain.locked[i]:
            joint(jname, "fixed", parent, body, origin @ _rot_z4(chain.locked_q[i]))
        else:
            lo, hi = float(chain.q_min[i]), float(chain.q_max[i])
            if math.isfinite(lo) and math.isfinite(hi):
                joint(jname, "revolute", parent, body, origin, axis=True, limits=(lo, hi))
            else:
                joint(jname, "continuous", parent, body, origin, axis=True,
                      limits=(None, None))
        F = _fixed_part(chain, i)
        link(f"frame_{i + 1}", i + 1)
        joint(f"frame_{i + 1}_joint", "fixed", body, f"frame_{i + 1}", F)
        parent, origin = body, F
    link("tool")
    joint("tool_joint", "fixed", f"frame_{n}", "tool", chain.n_T_tool)
    lines.append("</robot>")
    return "\n".join(lines) + "\n"


def write_urdf(chain: DHChain, path, name: str = "modarm_robot", skeleton=None,
               radius: float = 0.03) -> Path:
    """Write :func:`chain_to_urdf` to ``path`` atomically (temporary file, then rename).

    Returns the path written.
    """
    return write_text_atomic(path, chain_to_urdf(chain, name=name, skeleton=skeleton,
                                                 radius=radius))
