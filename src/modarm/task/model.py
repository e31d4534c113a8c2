"""The task model: module catalog, task points, obstacles and options.

All values are frozen dataclasses holding plain Python numbers and tuples, so that two tasks
compare equal exactly when their content does and ``paper -> Task -> TOML -> Task`` round
trips exactly. Angles are stored in **degrees, as the files give them** (fields end in
``_deg``); the properties without the suffix return radians, which is what the code uses.
Lengths are in the task's length unit.

**CoBRA tasks** (:mod:`modarm.task.cobra_format`) use more of the model, every addition with a
default under which a paper or TOML task is unchanged:

* a task point may carry an exact 4x4 pose (``matrix``, nested tuples, kept where a file gave
  one; ``position``/``rotation_deg`` then describe the same pose to rounding), a goal kind
  (``"at"`` or ``"reach"``: at rest), an ID (None: its position, ``"1"``, ``"2"``, ...), a
  parent frame, and its own tolerance (:class:`modarm.task.tolerance.PoseTolerance`, a box in
  CoBRA's projection space; None: the task's ``tolerance_position`` / ``tolerance_angle_deg``);
* obstacles are boxes, spheres, cylinders, capsules and meshes (:data:`SHAPES`);
* the task has a time step, gravity, named frames, a goal order, an exact base pose
  (``base_matrix``) with an optional tolerance (the base-pose design variable), and
  :class:`Requirements` (CoBRA's joint, collision and goal constraints).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np

from modarm.geometry.rotations import pose_matrix
from modarm.task.tolerance import PoseTolerance

#: a 4x4 matrix as nested tuples of floats (hashable, compared exactly)
Matrix4 = tuple[tuple[float, float, float, float], ...]
#: CoBRA goal kinds a task point can be: "at" (pass through) and "reach" (at rest there)
GOAL_KINDS = ("at", "reach")

#: Names of the four joint module types (DESIGN.md, module model).
JOINT_TYPES = {0: "roll", 1: "turret", 2: "elbow-out", 3: "pivot"}


@dataclass(frozen=True)
class LinkModule:
    """A link module: a translation of ``length`` along its axis."""

    number: int
    length: float


@dataclass(frozen=True)
class JointModule:
    """A revolute joint module (DESIGN.md: types 0 roll, 1 turret, 2 elbow-out, 3 pivot).

    ``l1`` and ``l2`` are the input and output arms, ``d`` is measured along the joint axis;
    ``th_min_deg..th_max_deg`` bound the module joint angle q.
    """

    number: int
    type: int
    l1: float
    d: float
    l2: float
    th_min_deg: float
    th_max_deg: float

    @property
    def th_min(self) -> float:
        """Lower joint limit in radians."""
        return math.radians(self.th_min_deg)

    @property
    def th_max(self) -> float:
        """Upper joint limit in radians."""
        return math.radians(self.th_max_deg)


@dataclass(frozen=True)
class WristModule:
    """A 3-axis roll-pitch-roll wrist: ``l1`` to the wrist centre, ``l2`` to the tool point.

    ``limits_deg`` holds ``((min1, max1), (min2, max2), (min3, max3))``.
    """

    number: int
    l1: float
    l2: float
    limits_deg: tuple[tuple[float, float], tuple[float, float], tuple[float, float]]

    @property
    def limits(self) -> np.ndarray:
        """Joint limits in radians, shape (3, 2)."""
        return np.radians(np.array(self.limits_deg, dtype=float))


@dataclass(frozen=True)
class Catalog:
    """The kit of modules and the number R of relative orientations (k * 360/R degrees)."""

    orientations: int
    links: tuple[LinkModule, ...]
    joints: tuple[JointModule, ...]
    wrists: tuple[WristModule, ...]

    def link(self, number: int) -> LinkModule:
        """The link module with this catalog number (KeyError if none)."""
        return _by_number(self.links, number, "link")

    def joint(self, number: int) -> JointModule:
        """The joint module with this catalog number (KeyError if none)."""
        return _by_number(self.joints, number, "joint")

    def wrist(self, number: int) -> WristModule:
        """The wrist module with this catalog number (KeyError if none)."""
        return _by_number(self.wrists, number, "wrist")


@dataclass(frozen=True)
class ModuleCatalog:
    """A module database (CoBRA/timor module JSON) as the task's kit of modules.

    The task refers to the database by file; two catalogs are equal when the file content
    (``digest``, SHA-256) and the choices below are (the path itself is kept for messages and
    loading, not compared). The design layer loads the database (:mod:`modarm.modules`).

    base, end_effector
        Module IDs of the base and of the end effector (None: the unique module of that kind
        in the database).
    symmetry
        ``(connector type, R)`` pairs: connectors of that type can be mounted in R
        orientations 360/R degrees apart (CoBRA has no such field: R = 1 unless given here).
    max_modules
        Most modules in a chain, base and end effector included (None: from the DOF bound).
    db
        The loaded :class:`modarm.modules.ModuleDB` (travels with the task, e.g. to remote
        workers, which need no copy of the file); see :func:`load_module_catalog`.
    """

    file: str = field(compare=False)
    digest: str
    base: str | None = None
    end_effector: str | None = None
    symmetry: tuple[tuple[str, int], ...] = ()
    max_modules: int | None = None
    db: object = field(default=None, compare=False, repr=False)

    def symmetry_of(self, connector_type: str) -> int:
        """R of a connector type (1 unless given)."""
        return dict(self.symmetry).get(connector_type, 1)


def load_module_catalog(file, *, base=None, end_effector=None, symmetry=None,
                        max_modules=None) -> ModuleCatalog:
    """Read a module database file into a :class:`ModuleCatalog` (ModuleDBError if bad)."""
    import hashlib

    from modarm.modules.cobra_db import read_db

    sym = tuple(sorted((str(k), int(v)) for k, v in dict(symmetry or {}).items()))
    db = read_db(file, symmetry=dict(sym))
    with open(file, "rb") as f:
        digest = hashlib.sha256(f.read()).hexdigest()
    return ModuleCatalog(file=str(file), digest=digest, base=base, end_effector=end_effector,
                         symmetry=sym, max_modules=max_modules, db=db)


def _by_number(modules, number, kind):
    for m in modules:
        if m.number == number:
            return m
    raise KeyError(f"no {kind} module number {number}")


def as_matrix4(a) -> Matrix4:
    """A 4x4 array as nested tuples of floats (the form the model stores)."""
    a = np.asarray(a, dtype=float)
    if a.shape != (4, 4):
        raise ValueError(f"expected a 4x4 matrix, got shape {a.shape}")
    return tuple(tuple(float(x) for x in row) for row in a)


def matrix_array(m: Matrix4) -> np.ndarray:
    """A stored 4x4 (nested tuples) as an array."""
    return np.array(m, dtype=float)


def xyz_angles_deg(R) -> tuple[float, float, float]:
    """``(Xrot, Yrot, Zrot)`` in degrees with ``R = Rz(Zrot) Ry(Yrot) Rx(Xrot)`` (DESIGN.md).

    At gimbal lock (``|Yrot| = 90``) Xrot absorbs the rotation and Zrot is 0.
    """
    R = np.asarray(R, dtype=float)
    cy = math.hypot(R[0, 0], R[1, 0])
    y = math.atan2(-R[2, 0], cy)
    if cy > 1e-12:
        x = math.atan2(R[2, 1], R[2, 2])
        z = math.atan2(R[1, 0], R[0, 0])
    else:
        x = math.atan2(-R[1, 2], R[1, 1])
        z = 0.0
    return (math.degrees(x) + 0.0, math.degrees(y) + 0.0, math.degrees(z) + 0.0)


def _snap(a: float) -> float:
    """The shortest decimal within 1e-9 of ``a`` (degrees; 89.99999999999999 -> 90.0)."""
    for k in range(13):
        r = round(a, k)
        if abs(r - a) <= 1e-9 * max(1.0, abs(a)):
            return r + 0.0
    return a + 0.0


def pose_parts(matrix) -> tuple[tuple[float, float, float], tuple[float, float, float], bool]:
    """``(position, rotation_deg, exact)`` of a 4x4 pose.

    ``rotation_deg`` are fixed-axis XYZ angles, snapped to short decimals where that gives
    the same matrix; ``exact`` says whether ``pose_matrix(position, radians(rotation_deg))``
    reproduces ``matrix`` bit for bit (then the matrix need not be kept: this is how a paper
    task written as CoBRA comes back equal).
    """
    M = np.asarray(matrix, dtype=float)
    pos = tuple(float(v) + 0.0 for v in M[:3, 3])
    raw = xyz_angles_deg(M[:3, :3])
    snapped = tuple(_snap(a) for a in raw)
    pos_exact = np.array_equal(M[:3, 3], np.array(pos)) and np.array_equal(M[3], [0, 0, 0, 1])
    for rot in (snapped, raw):
        R = pose_matrix(pos, np.radians(rot))
        if pos_exact and np.array_equal(R, M):
            return pos, rot, True
    return pos, snapped, False


@dataclass(frozen=True)
class TaskPoint:
    """A task point: a full pose in 3-D, a position and heading in 2-D.

    ``rotation_deg`` is ``(Xrot, Yrot, Zrot)``, fixed-axis rotations applied X, then Y, then Z:
    ``R = Rz(Zrot) Ry(Yrot) Rx(Xrot)``. In 2-D, ``position[2] == 0`` and the heading is
    ``rotation_deg[2]``. The tool frame's z axis is the approach direction.

    The fields after these two hold what a CoBRA goal adds (defaults: a paper point):

    kind
        ``"at"`` (the tool passes through the pose) or ``"reach"`` (it is at rest there).
    id
        The goal's ID; None means its position in the task (``"1"`` for the first point).
    tolerance
        Its own :class:`~modarm.task.tolerance.PoseTolerance`; None: the task's options.
    matrix
        The exact nominal pose (4x4) where a file gave one, relative to ``parent``; then
        ``position``/``rotation_deg`` are the world pose to rounding.
    parent, parent_pose
        A named frame the nominal pose is given in (``nominalParent``) and that frame's world
        pose (resolved when the task was read).
    """

    position: tuple[float, float, float]
    rotation_deg: tuple[float, float, float]
    kind: str = "at"
    id: str | None = None
    tolerance: PoseTolerance | None = None
    matrix: Matrix4 | None = None
    parent: str | None = None
    parent_pose: Matrix4 | None = None

    @property
    def world_T_point(self) -> np.ndarray:
        """The point's pose as a 4x4 homogeneous transform."""
        if self.matrix is None:
            return pose_matrix(self.position, np.radians(self.rotation_deg))
        M = matrix_array(self.matrix)
        if self.parent_pose is not None:
            M = matrix_array(self.parent_pose) @ M
        return M

    def tolerance_in(self, options: TaskOptions) -> PoseTolerance:
        """The point's tolerance, the task's default (``r_sph`` + ``Theta_R``) where None."""
        if self.tolerance is not None:
            return self.tolerance
        return PoseTolerance.spherical(options.tolerance_position, options.tolerance_angle)


@dataclass(frozen=True)
class Box:
    """An oriented box obstacle: centre, orientation (as task points) and full side lengths.

    ``matrix`` is the exact pose where a file gave one (then ``center``/``rotation_deg``
    describe it to rounding).
    """

    kind: ClassVar[str] = "box"
    center: tuple[float, float, float]
    rotation_deg: tuple[float, float, float]
    size: tuple[float, float, float]
    matrix: Matrix4 | None = None

    @property
    def world_T_box(self) -> np.ndarray:
        """The box frame (at its centre, axes along its sides) as a 4x4 transform."""
        if self.matrix is not None:
            return matrix_array(self.matrix)
        return pose_matrix(self.center, np.radians(self.rotation_deg))

    @property
    def world_T(self) -> np.ndarray:
        """The shape's frame in the world, 4x4."""
        return self.world_T_box

    @property
    def half_extents(self) -> np.ndarray:
        """Half side lengths, shape (3,)."""
        return 0.5 * np.asarray(self.size, dtype=float)


class _NotABox:
    """Shapes other than boxes refuse to be read as boxes: code that handles only boxes
    (e.g. the design penalty before issue 14) stops with one line, not silently."""

    @property
    def world_T_box(self):
        from modarm.errors import RequestError

        raise RequestError(f"a {self.kind} obstacle is not a box: this computation handles "
                           "boxes only (the design penalty checks every kind through "
                           "modarm.design.bodies)")

    half_extents = world_T_box


@dataclass(frozen=True)
class Sphere(_NotABox):
    """A sphere obstacle: ``pose`` (its centre is the translation) and radius."""

    kind: ClassVar[str] = "sphere"
    pose: Matrix4
    radius: float

    @property
    def world_T(self) -> np.ndarray:
        """The shape's frame in the world, 4x4."""
        return matrix_array(self.pose)

    @property
    def center(self) -> np.ndarray:
        """Centre, shape (3,)."""
        return matrix_array(self.pose)[:3, 3]


@dataclass(frozen=True)
class Cylinder(_NotABox):
    """A solid cylinder obstacle about the z axis of ``pose``: radius, full length along z,
    centred on the pose (CoBRA's ``{r, z}``)."""

    kind: ClassVar[str] = "cylinder"
    pose: Matrix4
    radius: float
    length: float

    @property
    def world_T(self) -> np.ndarray:
        """The shape's frame in the world, 4x4."""
        return matrix_array(self.pose)


@dataclass(frozen=True)
class Capsule(_NotABox):
    """A capsule obstacle: the points within ``radius`` of the segment of ``length`` along the
    z axis of ``pose``, centred on it (modarm's; timor 1.1.1 tasks have no capsules)."""

    kind: ClassVar[str] = "capsule"
    pose: Matrix4
    radius: float
    length: float

    @property
    def world_T(self) -> np.ndarray:
        """The shape's frame in the world, 4x4."""
        return matrix_array(self.pose)


@dataclass(frozen=True)
class Mesh(_NotABox):
    """A mesh obstacle: file (as the task file writes it), scale per axis and pose.

    ``path`` is the file resolved against the task's folder (not part of the value); the
    design and exported trajectories check it (:mod:`modarm.design.bodies`).
    """

    kind: ClassVar[str] = "mesh"
    pose: Matrix4
    file: str
    scale: tuple[float, float, float] = (1.0, 1.0, 1.0)
    path: str = field(default="", compare=False)

    @property
    def world_T(self) -> np.ndarray:
        """The shape's frame in the world, 4x4."""
        return matrix_array(self.pose)


#: the obstacle shapes a task may hold, by CoBRA geometry type
SHAPES = {"box": Box, "sphere": Sphere, "cylinder": Cylinder, "capsule": Capsule, "mesh": Mesh}


@dataclass(frozen=True)
class NamedFrame:
    """A named frame of a task's frame tree: its pose ``matrix`` relative to ``parent``
    (``"world"`` or another named frame)."""

    id: str
    matrix: Matrix4
    parent: str = "world"


@dataclass(frozen=True)
class Requirements:
    """What a task demands besides reaching its points (CoBRA's constraints).

    joint
        The joint constraint's parts, of ``q dq ddq tau`` (``q`` and ``tau``, the position and
        torque limits of the modules, are requirements of every design posture; ``dq`` and
        ``ddq`` bound exported trajectories).
    collision_free
        No collision with obstacles (modarm's designs always avoid them).
    self_collision_free
        No self-collision (modarm's designs with bodies always avoid it).
    all_goals
        Every goal must be reached (modarm's designs always reach every point).
    """

    joint: tuple[str, ...] = ("q",)
    collision_free: bool = True
    self_collision_free: bool = False
    all_goals: bool = True

    @property
    def unchecked(self) -> tuple[str, ...]:
        """The demands modarm does not check (none since issue 14: torques and self-collision
        are design requirements, velocity and acceleration limits bound trajectories)."""
        return ()


@dataclass(frozen=True)
class TaskOptions:
    """Options beyond the paper's file (DESIGN.md).

    tolerance_position, tolerance_angle_deg
        A pose counts as reached when its position error is below the first and its
        orientation error below the second.
    characteristic_length
        Divides the position rows of the Jacobian for the isotropy measure (3-D).
    link_radius
        Radius that thickens the module skeleton for collision checks.
    base_pose
        ``(x, y, z, Xrot, Yrot, Zrot)`` of the robot base interface in the world.
    first_joint_vertical
        The paper's rule that the first joint module is of type 0 or 1 (on for paper files).
    isotropy_measure
        ``"isotropy"`` (Kim & Khosla, default) or ``"sigma_ratio"`` (sigma_min / sigma_max).
    fault_tolerance, fault_tolerance_mode
        Order k of fault tolerance required of a design (0: none) and ``"general"`` or
        ``"task"``.
    fault_tolerance_margin
        The margin asked of every surviving ROD posture: its sigma_min (the ROD Jacobian with
        position rows divided by ``characteristic_length``) at least this (0: none).
    payload_mass, payload_com
        A payload at the tool (kg, 0: none) and its centre of mass in the tool frame: the
        joints must hold it with the modules' own weight (the torque requirement).
    search
        The design search's profile (issue 16): ``"default"`` (the reference search) or
        ``"fast"`` (cheaper penalty settings, :data:`modarm.design.search.FAST_SETTINGS`);
        ``modarm design --search`` overrides it.
    """

    tolerance_position: float = 1e-3
    tolerance_angle_deg: float = 0.5
    characteristic_length: float = 1.0
    link_radius: float = 0.0
    base_pose: tuple[float, float, float, float, float, float] = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    first_joint_vertical: bool = True
    isotropy_measure: str = "isotropy"
    fault_tolerance: int = 0
    fault_tolerance_mode: str = "general"
    fault_tolerance_margin: float = 0.0
    payload_mass: float = 0.0
    payload_com: tuple[float, float, float] = (0.0, 0.0, 0.0)
    search: str = "default"

    @property
    def world_T_base(self) -> np.ndarray:
        """The base interface frame in the world, 4x4."""
        return pose_matrix(self.base_pose[:3], np.radians(self.base_pose[3:]))

    @property
    def tolerance_angle(self) -> float:
        """Orientation tolerance in radians."""
        return math.radians(self.tolerance_angle_deg)


@dataclass(frozen=True)
class Task:
    """Everything a design search needs: catalog, requirements, environment and options.

    ``catalog`` is the paper's kind of catalog (:class:`Catalog`: links, joint types, wrists),
    a module database (:class:`ModuleCatalog`), or None for a CoBRA task read without one
    (such a task can be checked and written, not designed). ``source`` (the file it came
    from) is kept for messages and ignored by ``==``.

    ``obstacles`` holds :data:`SHAPES` values (a paper or TOML task: boxes only).

    The fields after ``source`` come from CoBRA tasks (defaults: a paper task):

    task_id
        CoBRA's ``header.ID`` (a path such as ``"simple/PTP_1"``; the older integer
        ``taskID``); not part of the value, like ``source``.
    time_step, gravity
        The header's ``timeStepSize`` (s) and ``gravity`` (m/s^2, world axes).
    base_matrix
        The exact nominal base pose (4x4) where a file gave one (``options.base_pose``
        then describes it to rounding); see :attr:`world_T_base`.
    base_tolerance
        The tolerance of the base placement, the base-pose design variable (None: the base
        is fixed at its nominal pose; ``PoseTolerance(())``: any placement). The design
        search places the base at its nominal pose.
    frames
        Named frames (CoBRA's ``frames``), in file order.
    goal_order
        Goal IDs that must be reached in this order (CoBRA's ``allGoalsFulfilledInOrder``);
        None: the points' order.
    requirements
        CoBRA's joint, collision and goal constraints (:class:`Requirements`).
    notes
        What the reader dropped or does not check, one sentence each (not part of the value).
    cobra
        What a CoBRA file held that modarm does not interpret (names, visual geometry,
        authors, ...), kept so that writing the task back gives the file's values (not part
        of the value).
    """

    @property
    def uses_module_db(self) -> bool:
        """The catalog is a module database, not the paper's kind of catalog."""
        return isinstance(self.catalog, ModuleCatalog)

    dof: int
    dims: int
    catalog: Catalog | ModuleCatalog | None
    mi_min: float
    points: tuple[TaskPoint, ...]
    obstacles: tuple[Box | Sphere | Cylinder | Capsule | Mesh, ...]
    options: TaskOptions = TaskOptions()
    source: str = field(default="<memory>", compare=False)
    task_id: str | int | None = field(default=None, compare=False)
    time_step: float = 0.01
    gravity: tuple[float, float, float] = (0.0, 0.0, -9.81)
    base_matrix: Matrix4 | None = None
    base_tolerance: PoseTolerance | None = None
    frames: tuple[NamedFrame, ...] = ()
    goal_order: tuple[str, ...] | None = None
    requirements: Requirements = Requirements()
    notes: tuple[str, ...] = field(default=(), compare=False)
    cobra: object = field(default=None, compare=False, repr=False)

    @property
    def world_T_base(self) -> np.ndarray:
        """The base pose in the world, 4x4: ``base_matrix`` exactly, else from
        ``options.base_pose``."""
        if self.base_matrix is not None:
            return matrix_array(self.base_matrix)
        return self.options.world_T_base

    @property
    def point_ids(self) -> tuple[str, ...]:
        """Each point's goal ID (its position, ``"1"``, ``"2"``, ..., where it has none)."""
        return tuple(p.id if p.id is not None else str(k + 1) for k, p in enumerate(self.points))

    @property
    def boxes(self) -> tuple[Box, ...]:
        """The box obstacles."""
        return tuple(o for o in self.obstacles if isinstance(o, Box))

    def frame_poses(self) -> dict[str, np.ndarray]:
        """World pose (4x4) of every named frame (``"world"`` included)."""
        out = {"world": np.eye(4)}
        pending = list(self.frames)
        while pending:
            left = [f for f in pending if f.parent not in out]
            for f in pending:
                if f.parent in out:
                    out[f.id] = out[f.parent] @ matrix_array(f.matrix)
            if len(left) == len(pending):
                raise ValueError(f"frames {[f.id for f in left]} do not hang from the world")
            pending = left
        return out

    def point_order(self) -> tuple[int, ...]:
        """Indices of the points in the order they are to be reached: the points' order, with
        the goals named by ``goal_order`` taking their places in that order."""
        n = len(self.points)
        if not self.goal_order:
            return tuple(range(n))
        ids = self.point_ids
        ordered = [ids.index(g) for g in self.goal_order if g in ids]
        slots = sorted(ordered)
        out = list(range(n))
        for slot, k in zip(slots, ordered):
            out[slot] = k
        return tuple(out)
