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

Revolute joints with finite limits are ``revolute`` with ``lower/upper = q_min/q_max``;
with an infinite limit they are ``continuous``. Prismatic joints are ``prismatic`` along the
same z axis (``A_i = Tz(q_i) F_i``), their limits lengths. Locked joints (a reduced-order
derivative) become ``fixed`` joints at their frozen value, so the URDF's actuated joints
are the chain's free joints in order. The paper's catalog designs kinematics only: the
``effort`` and ``velocity`` of its limits are placeholders (:data:`PLACEHOLDER_EFFORT`,
:data:`PLACEHOLDER_VELOCITY`).

Every link but ``world`` has an ``<inertial>``: a module body's own (mass, centre of mass,
inertia from the database), zero for the D-H frame links (``frame_i``, ``link_i``,
``tool``: markers whose mass the body links carry), and on ``link_i`` a *placeholder*
(:data:`PLACEHOLDER_MASS`, :data:`PLACEHOLDER_INERTIA`, an XML comment says so) when nothing
of known mass moves rigidly with joint ``i`` (every joint of a paper-catalog design or a
plain D-H robot file): simulators such as MuJoCo refuse a moving body without mass. A
database inertia that is not physically valid (a negative principal moment, or one larger
than the sum of the other two) is written corrected, with a comment giving the database's.
A ``<mujoco>`` element (ignored by other URDF readers) tells MuJoCo's URDF import to keep
every link as a body of its own name (``fusestatic="false"``), to drop the visual shapes
(``discardvisual``) and to read mesh paths as written (``strippath="false"``).

With a module skeleton (:func:`modarm.assembly.skeleton_anchors`), every non-degenerate
skeleton segment becomes a cylinder ``<visual>`` on the D-H frame link it is rigid with.

A chain of a module database (:func:`model_to_urdf`) adds one link per module body, named
``<chain index>_<module ID>_<body ID>`` and fixed to the D-H frame it moves with at its
pose there (so ``world_T_link(q)`` is the body's pose for every q), with the body's mass,
centre of mass and inertia, its collision shapes and its visual shapes (boxes, cylinders,
spheres and meshes; a capsule is written as a cylinder and two spheres); the joints'
effort and velocity limits are the database's where it gives them. :func:`write_urdf`
writes a collision mesh of a type MuJoCo cannot read (IMPROV's VRML ``.wrl`` convex
decompositions) as binary STL files, one per convex piece, in ``<stem>_meshes/`` beside the
URDF, and the URDF names those (the same triangles; every URDF reader reads STL).
"""

from __future__ import annotations

import contextlib
import math
import os
import re
from dataclasses import dataclass, replace
from pathlib import Path
from xml.sax.saxutils import quoteattr

import numpy as np

from modarm._io import OutputWriteError, atomic_path, write_text_atomic
from modarm.kinematics.dh import DHChain, dh_matrix

#: placeholder joint effort limit (N m) written into every ``<limit>``: not a design value
PLACEHOLDER_EFFORT = 100.0
#: placeholder joint velocity limit (rad/s) written into every ``<limit>``: not a design value
PLACEHOLDER_VELOCITY = 1.0
#: placeholder mass (kg) of a joint body ``link_i`` with which nothing of known mass moves:
#: not a design value, only there so that simulators accept the moving body
PLACEHOLDER_MASS = 1e-3
#: principal moment (kg m^2) of the placeholder inertia, the same about every axis at the
#: link's origin: a uniform 1 g ball of radius 0.05 m, (2/5) m r^2 = 1e-6
PLACEHOLDER_INERTIA = 1e-6
#: mesh file types MuJoCo's URDF import reads; others are converted by :func:`write_urdf`
MUJOCO_MESH_TYPES = (".stl", ".obj")
#: the ``<mujoco>`` extension element every URDF carries (other URDF readers ignore it)
MUJOCO_ELEMENT = ('  <mujoco><compiler fusestatic="false" discardvisual="true" '
                  'strippath="false"/></mujoco>')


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
    vanishes), and roll from what is left, ``Ry(pitch)^T Rz(yaw)^T R``, so the three angles
    reproduce ``R`` to rounding error even when yaw and roll are individually ill-determined.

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
@dataclass(frozen=True)
class UrdfBody:
    """A rigid body written as a URDF link fixed to a D-H frame.

    ``frame`` is the D-H frame (0..n) the body moves with and ``frame_T_body`` its pose
    there; ``r_com`` and ``inertia`` (about the centre of mass, body axes) as in a CoBRA
    module; ``collision`` and ``visual`` are :class:`modarm.modules.Geometry` values.
    """

    name: str
    frame: int
    frame_T_body: np.ndarray
    mass: float = 0.0
    r_com: np.ndarray = None
    inertia: np.ndarray = None
    collision: tuple = ()
    visual: tuple = ()


def _geometry_xml(g, tag: str, index: int, mesh_dir, owner: str = "") -> list[str]:
    """``<collision>``/``<visual>`` elements of one shape (a capsule is three of them),
    named ``<owner>_<tag>_<index>_<k>`` (unique in the robot: MuJoCo's geom names)."""
    T = np.asarray(g.pose, dtype=float)
    if g.type == "box":
        shapes = [(T, f'<box size="{" ".join(_f(v) for v in g.size)}"/>')]
    elif g.type == "cylinder":
        shapes = [(T, f'<cylinder radius="{_f(g.size[0])}" length="{_f(g.size[1])}"/>')]
    elif g.type == "sphere":
        shapes = [(T, f'<sphere radius="{_f(g.size[0])}"/>')]
    elif g.type == "capsule":
        r, length = g.size
        ends = []
        for z in (-0.5 * length, 0.5 * length):
            E = T.copy()
            E[:3, 3] = T[:3, 3] + z * T[:3, 2]
            ends.append((E, f'<sphere radius="{_f(r)}"/>'))
        shapes = [(T, f'<cylinder radius="{_f(r)}" length="{_f(length)}"/>'), *ends]
    elif g.type == "mesh":
        path = g.path or g.file
        if mesh_dir is not None and path:
            try:
                path = os.path.relpath(path, mesh_dir)
            except ValueError:  # another drive
                path = os.path.abspath(path)
        scale = " ".join(_f(v) for v in g.scale)
        shapes = [(T, f"<mesh filename={quoteattr(str(path))} scale={quoteattr(scale)}/>")]
    else:  # "empty"
        shapes = []
    prefix = f"{owner}_" if owner else ""
    return [f'    <{tag} name={quoteattr(f"{prefix}{tag}_{index}_{k}")}>\n      {_origin(E)}\n'
            f"      <geometry>{xml}</geometry>\n    </{tag}>"
            for k, (E, xml) in enumerate(shapes)]


def valid_inertia(inertia) -> tuple[np.ndarray, bool]:
    """The inertia tensor (about the centre of mass) made physically valid, and whether it
    had to change.

    A rigid body's principal moments are >= 0 and each is at most the sum of the other two
    (triangle inequality). Negative moments are raised to 0, then, if the largest exceeds
    the sum of the two others, both of these are raised by the same amount until their sum
    is the largest times ``1 + 1e-9`` (the principal axes are kept). IMPROV's module 7
    (0.000328, 0.000328, 0.000743 kg m^2) is such a case.
    """
    inertia = np.asarray(inertia, dtype=float)
    sym = 0.5 * (inertia + inertia.T)
    w, R = np.linalg.eigh(sym)
    scale = max(float(np.abs(w).max()), 1e-300)
    bad = (w < -1e-12 * scale).any() or w[0] + w[1] < w[2] * (1 - 1e-12)
    if not bad:
        return inertia, False
    w = np.maximum(w, 0.0)
    short = w[2] * (1 + 1e-9) - (w[0] + w[1])
    if short > 0:
        w[:2] += 0.5 * short
    return (R * w) @ R.T, True


def _inertial_lines(mass: float, com, inertia, indent: str = "    ") -> list[str]:
    T = np.eye(4)
    T[:3, 3] = com
    (ixx, ixy, ixz), (_, iyy, iyz), (_, _, izz) = np.asarray(inertia, dtype=float)
    tensor = (f'<inertia ixx="{_f(ixx)}" ixy="{_f(ixy)}" ixz="{_f(ixz)}" '
              f'iyy="{_f(iyy)}" iyz="{_f(iyz)}" izz="{_f(izz)}"/>')
    return [f"{indent}<inertial>", f"{indent}  {_origin(T)}",
            f'{indent}  <mass value="{_f(mass)}"/>', f"{indent}  {tensor}", f"{indent}</inertial>"]


def _zero_inertial() -> list[str]:
    return _inertial_lines(0.0, np.zeros(3), np.zeros((3, 3)))


def _placeholder_inertial(joint: str) -> list[str]:
    return [f"    <!-- placeholder inertial ({_f(PLACEHOLDER_MASS)} kg, "
            f"{_f(PLACEHOLDER_INERTIA)} kg m^2): nothing of known mass moves with {joint}; "
            "not a design value -->",
            *_inertial_lines(PLACEHOLDER_MASS, np.zeros(3),
                             PLACEHOLDER_INERTIA * np.eye(3))]


def _body_mass(b: UrdfBody) -> float:
    return float(b.mass) if b.mass > 0.0 else 0.0


def _inertial_xml(b: UrdfBody) -> list[str]:
    """A body's ``<inertial>``: the database's (zero if its mass is 0), its inertia made
    valid with a comment where the database's is not (:func:`valid_inertia`)."""
    mass = _body_mass(b)
    if mass == 0.0:
        return _zero_inertial()
    com = np.zeros(3) if b.r_com is None else np.asarray(b.r_com, dtype=float)
    given = np.zeros((3, 3)) if b.inertia is None else np.asarray(b.inertia, dtype=float)
    inertia, changed = valid_inertia(given)
    lines = []
    if changed:
        moments = ", ".join(_f(v) for v in np.linalg.eigvalsh(0.5 * (given + given.T)))
        lines.append(f"    <!-- inertia corrected: the database's principal moments ({moments})"
                     " break the triangle inequality or are negative -->")
    return lines + _inertial_lines(mass, com, inertia)


def chain_to_urdf(chain: DHChain, name: str = "modarm_robot", skeleton=None,
                  radius: float = 0.03, bodies=(), effort=None, velocity=None,
                  mesh_dir=None) -> str:
    """A URDF document (string) of a D-H chain.

    Parameters
    ----------
    chain : DHChain
        The robot; locked joints become fixed joints at their frozen value.
    name : str
        The ``<robot name>``.
    skeleton : tuple (frame_index (P,), local_points (P, 3)), optional
        Module skeleton anchors (:func:`modarm.assembly.skeleton_anchors`): drawn as
        cylinder visuals of ``radius``. Without it the URDF has no geometry.
    radius : float
        Cylinder radius of the skeleton visuals (length unit).
    bodies : sequence of UrdfBody
        Rigid bodies, each a link fixed to its D-H frame (a module database's bodies).
    effort, velocity : array_like, shape (n,), optional
        Joint limits (``inf`` or absent: the placeholders).
    mesh_dir : path, optional
        Mesh file names are written relative to this folder (the URDF's).

    Returns
    -------
    str
        The URDF XML. Link names: ``world``, ``frame_0`` .. ``frame_n`` (the D-H frames),
        ``link_1`` .. ``link_n`` (joint bodies), ``tool`` and the bodies' names; joint
        names ``joint_1`` .. ``joint_n`` (1-based, as the paper's tables).
    """
    n = chain.n
    visuals = _cylinder_visuals(chain, skeleton, radius) if skeleton is not None else {}
    eff = np.full(n, np.inf) if effort is None else np.asarray(effort, dtype=float)
    vel = np.full(n, np.inf) if velocity is None else np.asarray(velocity, dtype=float)
    # the free joint each D-H frame moves with (0: fixed to the world); a free joint whose
    # rigid group holds no known mass gets the placeholder inertial on its link
    group = np.zeros(n + 1, dtype=int)
    for i in range(n):
        group[i + 1] = i + 1 if not chain.locked[i] else group[i]
    known = np.zeros(n + 1)
    for b in bodies:
        known[group[b.frame]] += _body_mass(b)
    placeholder = [not chain.locked[i] and not known[i + 1] > 0.0 for i in range(n)]
    lines = ['<?xml version="1.0"?>',
             (f"<!-- written by modarm: standard D-H chain, {n} joints ({chain.dof} free); "
              "effort/velocity limits not given by the modules are placeholders; "
              f"{sum(placeholder)} link(s) carry a placeholder inertial (marked) -->"),
             f"<robot name={quoteattr(str(name))}>", MUJOCO_ELEMENT]
    if visuals:
        lines.append('  <material name="module"><color rgba="0.35 0.45 0.75 1"/></material>')

    def link(lname: str, frame: int | None = None, inertial=None):
        vis = visuals.get(frame, []) if frame is not None else []
        inertial = _zero_inertial() if inertial is None else inertial
        if lname == "world":  # the root: the world itself has no inertia (KDL refuses one)
            inertial = []
        if vis or inertial:
            lines.append(f'  <link name="{lname}">')
            lines.extend(inertial)
            lines.extend(vis)
            lines.append("  </link>")
        else:
            lines.append(f'  <link name="{lname}"/>')

    def joint(jname, jtype, parent, child, T, axis=False, limits=None, i=None):
        lines.append(f'  <joint name="{jname}" type="{jtype}">')
        lines.append(f'    <parent link="{parent}"/>')
        lines.append(f'    <child link="{child}"/>')
        lines.append(f"    {_origin(T)}")
        if axis:
            lines.append('    <axis xyz="0 0 1"/>')
        if limits is not None:
            lo, hi = limits
            bounds = "" if lo is None else f'lower="{_f(lo)}" upper="{_f(hi)}" '
            e = eff[i] if math.isfinite(eff[i]) else PLACEHOLDER_EFFORT
            v = vel[i] if math.isfinite(vel[i]) else PLACEHOLDER_VELOCITY
            lines.append(f'    <limit {bounds}effort="{_f(e)}" velocity="{_f(v)}"/>')
        lines.append("  </joint>")

    link("world")
    link("frame_0", 0)
    joint("base_joint", "fixed", "world", "frame_0", chain.world_T_base)
    parent, origin = "frame_0", np.eye(4)
    for i in range(n):
        jname, body = f"joint_{i + 1}", f"link_{i + 1}"
        prismatic = bool(chain.prismatic[i])
        link(body, inertial=_placeholder_inertial(jname) if placeholder[i] else None)
        lo, hi = float(chain.q_min[i]), float(chain.q_max[i])
        if chain.locked[i]:
            move = _trans_z4(chain.locked_q[i]) if prismatic else _rot_z4(chain.locked_q[i])
            joint(jname, "fixed", parent, body, origin @ move)
        elif prismatic:
            lo = lo if math.isfinite(lo) else -UNLIMITED_STROKE
            hi = hi if math.isfinite(hi) else UNLIMITED_STROKE
            joint(jname, "prismatic", parent, body, origin, axis=True, limits=(lo, hi), i=i)
        elif math.isfinite(lo) and math.isfinite(hi):
            joint(jname, "revolute", parent, body, origin, axis=True, limits=(lo, hi), i=i)
        else:
            joint(jname, "continuous", parent, body, origin, axis=True, limits=(None, None),
                  i=i)
        F = _fixed_part(chain, i)
        link(f"frame_{i + 1}", i + 1)
        joint(f"frame_{i + 1}_joint", "fixed", body, f"frame_{i + 1}", F)
        parent, origin = body, F
    link("tool")
    joint("tool_joint", "fixed", f"frame_{n}", "tool", chain.n_T_tool)
    for b in bodies:
        lines.append(f"  <link name={quoteattr(b.name)}>")
        lines.extend(_inertial_xml(b))
        for k, g in enumerate(b.visual):
            lines.extend(_geometry_xml(g, "visual", k, mesh_dir, b.name))
        for k, g in enumerate(b.collision):
            lines.extend(_geometry_xml(g, "collision", k, mesh_dir, b.name))
        lines.append("  </link>")
        joint(f"{b.name}_joint", "fixed", f"frame_{b.frame}", b.name, b.frame_T_body)
    lines.append("</robot>")
    return "\n".join(lines) + "\n"


#: the stroke written for a prismatic joint without finite limits (URDF requires limits)
UNLIMITED_STROKE = 1e9


def _trans_z4(z: float) -> np.ndarray:
    T = np.eye(4)
    T[2, 3] = z
    return T


def link_name(index: int, module: str, body: str) -> str:
    """The URDF link of a module body: ``<chain index>_<module>_<body>`` (characters other
    than letters, digits, ``_`` and ``-`` become ``_``)."""
    return re.sub(r"[^A-Za-z0-9_\-]", "_", f"{index}_{module}_{body}")


def model_bodies(model, db) -> list[UrdfBody]:
    """The bodies of a compiled module chain (:class:`modarm.modules.ChainModel`) as URDF
    links, with their inertia and shapes from the module database."""
    out = []
    for b in range(len(model.body_ids)):
        i = int(model.body_element[b])
        module = model.chain[i].module
        body = db[module].body(model.body_ids[b])
        out.append(UrdfBody(name=link_name(i, module, body.id), frame=int(model.body_frame[b]),
                            frame_T_body=np.asarray(model.frame_T_body[b]), mass=body.mass,
                            r_com=body.r_com, inertia=body.inertia,
                            collision=tuple(body.collision), visual=tuple(body.visual)))
    return out


def _stl_bytes(vertices: np.ndarray, faces: np.ndarray) -> bytes:
    """A binary STL of a triangle mesh (float32, as the format stores it)."""
    tri = np.asarray(vertices, dtype=float)[np.asarray(faces, dtype=np.int64)]
    normal = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    length = np.linalg.norm(normal, axis=1, keepdims=True)
    normal = np.divide(normal, length, out=np.zeros_like(normal), where=length > 0)
    rec = np.zeros(len(tri), dtype=[("n", "<f4", 3), ("v", "<f4", (3, 3)), ("a", "<u2")])
    rec["n"] = normal
    rec["v"] = tri
    return _STL_HEADER + np.uint32(len(tri)).tobytes() + rec.tobytes()


#: the 80-byte header of the STL files :func:`readable_meshes` writes
_STL_HEADER = b"modarm: a convex piece of a collision mesh".ljust(80, b" ")


def _mesh_pieces(path: str) -> list[tuple[np.ndarray, np.ndarray]]:
    """(vertices, faces) of each convex piece of a VRML decomposition, or the whole mesh."""
    from modarm.geometry import mesh as gm

    if path.lower().endswith(".wrl"):
        return gm.read_wrl(path)
    m = gm.load_mesh(path)
    return [(np.asarray(m.vertices), np.asarray(m.faces))]


def readable_meshes(bodies, folder) -> tuple[list[UrdfBody], list[Path]]:
    """The bodies with every collision mesh of a type MuJoCo cannot read (not in
    :data:`MUJOCO_MESH_TYPES`, e.g. IMPROV's ``.wrl``) replaced by binary STL files written
    to ``folder``, one per piece (a VRML convex decomposition's ``IndexedFaceSet``), at the
    same pose and scale; returns (bodies, files written). A mesh file that does not exist
    is left as it is (no reader can load it)."""
    folder = Path(folder)
    done: dict[str, list[Path]] = {}
    used: set[str] = set()
    written: list[Path] = []
    out = []
    for b in bodies:
        shapes, changed = [], False
        for g in b.collision:
            src = str(g.path or g.file) if g.type == "mesh" else ""
            if (not src or Path(src).suffix.lower() in MUJOCO_MESH_TYPES
                    or not Path(src).is_file()):
                shapes.append(g)
                continue
            if src not in done:
                stem = re.sub(r"[^A-Za-z0-9_\-]", "_", Path(src).name)
                while stem in used:
                    stem += "_"
                used.add(stem)
                files = []
                for k, (v, f) in enumerate(_mesh_pieces(src)):
                    target = folder / f"{stem}_{k}.stl"
                    with atomic_path(target) as tmp:
                        tmp.write_bytes(_stl_bytes(v, f))
                    files.append(target)
                written += files
                done[src] = files
            shapes += [replace(g, file=str(t), path=str(t)) for t in done[src]]
            changed = True
        out.append(replace(b, collision=tuple(shapes)) if changed else b)
    _remove_stale(folder, written)
    return out, written


def _remove_stale(folder: Path, keep: list[Path]) -> None:
    """Remove the STL files an earlier export wrote to ``folder`` (recognised by their
    header) that this one did not, so the folder holds what the URDF names; nothing else
    is touched."""
    if not folder.is_dir():
        return
    keep_names = {k.name for k in keep}
    for f in folder.glob("*.stl"):
        if f.name in keep_names or not f.is_file():
            continue
        with contextlib.suppress(OSError):
            with open(f, "rb") as fh:
                mine = fh.read(len(_STL_HEADER)) == _STL_HEADER
            if mine:
                f.unlink()


def model_to_urdf(model, db, name: str = "modarm_robot", mesh_dir=None, bodies=None) -> str:
    """A URDF of a compiled chain of a module database: its D-H chain (the same joints,
    frames and tool as :func:`chain_to_urdf`), every module body as a link with inertia and
    shapes, and the database's effort (peak torque) and velocity limits. ``bodies``
    replaces :func:`model_bodies` (e.g. by :func:`readable_meshes`)."""
    bodies = model_bodies(model, db) if bodies is None else bodies
    return chain_to_urdf(model.dh, name=name, bodies=bodies, effort=model.peak_torque,
                         velocity=model.velocity, mesh_dir=mesh_dir)


def mesh_folder(path) -> Path:
    """Where :func:`write_urdf` puts converted collision meshes: ``<stem>_meshes/`` beside
    the URDF."""
    path = Path(path)
    return path.parent / f"{path.stem}_meshes"


def write_urdf(chain: DHChain, path, name: str = "modarm_robot", skeleton=None,
               radius: float = 0.03, model=None, db=None) -> Path:
    """Write :func:`chain_to_urdf` (or, with a compiled module chain ``model`` and its
    ``db``, :func:`model_to_urdf`) to ``path`` atomically; returns the path written.

    With a module chain, collision meshes MuJoCo cannot read are written as STL files in
    :func:`mesh_folder` first (:func:`readable_meshes`), and the URDF names those.
    """
    if model is not None:
        if os.path.exists(path) and not os.path.isfile(path):  # no mesh folder for /dev/null
            raise OutputWriteError(f"{path}: cannot write (not a file)")
        bodies, _ = readable_meshes(model_bodies(model, db), mesh_folder(path))
        text = model_to_urdf(model, db, name=name, mesh_dir=Path(path).resolve().parent,
                             bodies=bodies)
    else:
        text = chain_to_urdf(chain, name=name, skeleton=skeleton, radius=radius)
    return write_text_atomic(path, text)
