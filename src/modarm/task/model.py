"""The task model: module catalog, task points, obstacles and options.

All values are frozen dataclasses holding plain Python numbers and tuples, so that two tasks
compare equal exactly when their content does and ``paper -> Task -> TOML -> Task`` round
trips exactly. Angles are stored in **degrees, as the files give them** (fields end in
``_deg``); the properties without the suffix return radians, which is what the code uses.
Lengths are in the task's length unit.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from modarm.geometry.rotations import pose_matrix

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


@dataclass(frozen=True)
class TaskPoint:
    """A task point: a full pose in 3-D, a position and heading in 2-D.

    ``rotation_deg`` is ``(Xrot, Yrot, Zrot)``, fixed-axis rotations applied X, then Y, then Z:
    ``R = Rz(Zrot) Ry(Yrot) Rx(Xrot)``. In 2-D, ``position[2] == 0`` and the heading is
    ``rotation_deg[2]``. The tool frame's z axis is the approach direction.
    """

    position: tuple[float, float, float]
    rotation_deg: tuple[float, float, float]

    @property
    def world_T_point(self) -> np.ndarray:
        """The point's pose as a 4x4 homogeneous transform."""
        return pose_matrix(self.position, np.radians(self.rotation_deg))


@dataclass(frozen=True)
class Box:
    """An oriented box obstacle: centre, orientation (as task points) and full side lengths."""

    center: tuple[float, float, float]
    rotation_deg: tuple[float, float, float]
    size: tuple[float, float, float]

    @property
    def world_T_box(self) -> np.ndarray:
        """The box frame (at its centre, axes along its sides) as a 4x4 transform."""
        return pose_matrix(self.center, np.radians(self.rotation_deg))

    @property
    def half_extents(self) -> np.ndarray:
        """Half side lengths, shape (3,)."""
        return 0.5 * np.asarray(self.size, dtype=float)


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
    payload_mass, payload_com
        A payload at the tool (kg, 0: none) and its centre of mass in the tool frame: the
        joints must hold it with the modules' own weight (the torque requirement).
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
    payload_mass: float = 0.0
    payload_com: tuple[float, float, float] = (0.0, 0.0, 0.0)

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

    ``catalog`` is the paper's kind of catalog (:class:`Catalog`: links, joint types, wrists)
    or a module database (:class:`ModuleCatalog`). ``source`` (the file it came from) is kept
    for messages and ignored by ``==``.
    """

    @property
    def uses_module_db(self) -> bool:
        """The catalog is a module database, not the paper's kind of catalog."""
        return isinstance(self.catalog, ModuleCatalog)


    dof: int
    dims: int
    catalog: Catalog | ModuleCatalog
    mi_min: float
    points: tuple[TaskPoint, ...]
    obstacles: tuple[Box, ...]
    options: TaskOptions = TaskOptions()
    source: str = field(default="<memory>", compare=False)
