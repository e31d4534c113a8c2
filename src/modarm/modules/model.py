"""The general module model: modules are bodies joined by joints, with connectors.

This is the model of the CoBRA/timor module databases (STYLE.md principle 17); the paper's
catalog is one instance of it (:mod:`modarm.modules.paper`).

* A :class:`Body` is a rigid part with its own frame: mass, centre of mass ``r_com`` and
  inertia (about the centre of mass, in body axes), collision and visual
  :class:`Geometry` (each with a pose in the body frame), and :class:`Connector` s.
* A :class:`Joint` joins a parent and a child body of the same module::

      child = parent . poseParent . M(q) . poseChild
      M(q) = Rz(q) (revolute), Tz(q) (prismatic), I (fixed)

  with position limits ``q_min..q_max`` (radians or the DB's length unit) and, where given,
  velocity, acceleration and peak torque limits, gear ratio, motor inertia and friction.
* A :class:`Connector` is an interface of a body: a pose in the body frame whose z axis
  points out of the body, a gender (``m``, ``f``, ``h``), a type and a size. Two connectors
  mate when type and size are equal and the genders fit (m-f, f-m, h-h). ``symmetry`` R
  is the number of mounting orientations, ``360/R`` degrees apart about the connector
  axis: 1 in CoBRA (which writes rotated copies of a connector instead), more where the
  caller's table says so (:func:`modarm.modules.cobra_db.read_db`'s ``symmetry``). A
  connection between connectors of orders R_a and R_b has ``max(R_a, R_b)`` orientations;
  one order must divide the other.
* Connectors of type ``"base"`` attach a base module to the world; connectors of type
  ``"eef"`` mark an end effector's tool centre point (TCP).

Every pose is validated as a rigid transform (orthonormal rotation to 1e-6, determinant +1,
last row ``0 0 0 1``) when a value is built. Values are frozen; arrays are read-only; ``==``
compares content exactly (file locations are not content).
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from modarm.modules._errors import FieldError, ModuleDBError

#: tolerance of the rigid-transform check (orthonormality of the rotation)
RIGID_TOL = 1e-6
#: connector type of a base module's attachment to the world
BASE_TYPE = "base"
#: connector type of an end effector's tool centre point
EEF_TYPE = "eef"
#: joint types and the motion M(q) they apply about / along their z axis
JOINT_TYPES = ("revolute", "prismatic", "fixed")
#: genders, with the long names timor also accepts
GENDERS = {"m": "m", "f": "f", "h": "h", "male": "m", "female": "f", "hermaphroditic": "h"}
#: geometry types and the JSON names of their size parameters, in order
GEOMETRY_PARAMS = {
    "box": ("x", "y", "z"),          # full side lengths
    "cylinder": ("r", "z"),          # radius, full length along z, centred at the pose
    "sphere": ("r",),
    "capsule": ("r", "z"),           # radius, length of the cylindrical part along z
    "mesh": ("file", "scale"),
    "empty": (),
}
#: Rx(180 deg), exactly: the flip between two mated connector frames
RX180 = np.diag([1.0, -1.0, -1.0, 1.0])
RX180.setflags(write=False)


# -- helpers ---------------------------------------------------------------------------------
def _is_number(x) -> bool:
    return isinstance(x, (int, float, np.integer, np.floating)) and not isinstance(x, bool)


def _check_numbers(value, key: str, what: str):
    """Raise unless ``value`` is a (nested) list of numbers; return it as a float array."""
    def ok(v):
        if isinstance(v, (list, tuple)):
            return all(ok(e) for e in v)
        if isinstance(v, np.ndarray):
            return v.dtype.kind in "fiu"
        return _is_number(v)

    if not ok(value):
        raise FieldError(key, f"expected {what}, got {_show(value)}")
    try:
        return np.array(value, dtype=float)
    except ValueError:  # ragged lists
        raise FieldError(key, f"expected {what}, got {_show(value)}") from None


def _show(value) -> str:
    if isinstance(value, np.ndarray):
        value = value.tolist()
    try:
        text = json.dumps(value, allow_nan=True)
    except (TypeError, ValueError):
        text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


def readonly(a) -> np.ndarray:
    """A read-only float copy of ``a``."""
    a = np.array(a, dtype=float)
    a.setflags(write=False)
    return a


def rigid_problem(T) -> str | None:
    """What keeps the 4x4 array ``T`` from being a rigid transform, or None."""
    T = np.asarray(T, dtype=float)
    if T.shape != (4, 4):
        return f"expected a 4x4 matrix, got shape {T.shape}"
    if not np.all(np.isfinite(T)):
        return "expected finite numbers"
    if not np.array_equal(T[3], [0.0, 0.0, 0.0, 1.0]):
        return f"expected the last row 0 0 0 1, got {T[3].tolist()}"
    R = T[:3, :3]
    err = float(np.abs(R.T @ R - np.eye(3)).max())
    if err > RIGID_TOL:
        return f"expected an orthonormal rotation (to {RIGID_TOL:g}), got |R^T R - I| = {err:.3g}"
    if np.linalg.det(R) < 0:
        return "expected a rotation, got a reflection (determinant -1)"
    return None


def as_pose(value, key: str) -> np.ndarray:
    """``value`` as a read-only rigid 4x4 transform, or :class:`FieldError` naming ``key``."""
    T = _check_numbers(value, key, "a 4x4 pose")
    problem = rigid_problem(T)
    if problem:
        raise FieldError(key, problem)
    return readonly(T)


def _as_float(value, key: str, *, lo: float | None = None, allow_inf: bool = False,
              strict_lo: bool = False) -> float:
    if not _is_number(value):
        raise FieldError(key, f"expected a number, got {_show(value)}")
    v = float(value)
    if math.isnan(v) or (math.isinf(v) and not allow_inf):
        raise FieldError(key, f"expected a finite number, got {_show(value)}")
    if lo is not None and (v < lo or (strict_lo and v == lo)):
        rel = ">" if strict_lo else ">="
        raise FieldError(key, f"expected a number {rel} {lo:g}, got {_show(value)}")
    return v


def _as_array(value, key: str, shape: tuple, what: str) -> np.ndarray:
    a = _check_numbers(value, key, what)
    if a.shape != shape:
        raise FieldError(key, f"expected {what}, got shape {a.shape}")
    if not np.all(np.isfinite(a)):
        raise FieldError(key, f"expected finite numbers, got {_show(value)}")
    return readonly(a)


def _as_id(value, key: str) -> str:
    if not isinstance(value, str) or not value:
        raise FieldError(key, f"expected a non-empty string ID, got {_show(value)}")
    return value


def _values_equal(a, b) -> bool:
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        a, b = np.asarray(a), np.asarray(b)
        return a.shape == b.shape and bool(np.array_equal(a, b))
    if isinstance(a, tuple) and isinstance(b, tuple):
        return len(a) == len(b) and all(_values_equal(x, y) for x, y in zip(a, b))
    return a == b


class _Value:
    """Equality of frozen values holding arrays: field by field, exactly (arrays compared
    with ``array_equal``); fields declared ``compare=False`` are ignored."""

    def __eq__(self, other):
        if type(other) is not type(self):
            return NotImplemented
        return all(_values_equal(getattr(self, f.name), getattr(other, f.name))
                   for f in dataclasses.fields(self) if f.compare)

    __hash__ = None


def _set(obj, name, value):
    object.__setattr__(obj, name, value)


def _extra(extra, key: str) -> tuple[tuple[str, str], ...]:
    """Extra JSON keys as ``((key, json_text), ...)`` (values kept as JSON text)."""
    out = []
    for k, text in extra:
        try:
            json.loads(text)
        except (TypeError, ValueError):
            raise FieldError(f"{key}.{k}", f"expected JSON text, got {_show(text)}") from None
        out.append((str(k), text))
    return tuple(out)


def json_text(value) -> str:
    """``value`` as the JSON text that :class:`ModuleHeader` and :class:`ModuleDB` keep."""
    return json.dumps(value, allow_nan=True)


# -- values ----------------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class Geometry(_Value):
    """A collision or visual shape with its pose in the body frame.

    Parameters
    ----------
    type : str
        ``box`` (``size`` = full sides x, y, z), ``cylinder`` (r, full length z, centred on
        the pose), ``sphere`` (r), ``capsule`` (r, length z of the cylindrical part), ``mesh``
        (``file`` as the DB writes it, relative to the DB's folder, and ``scale`` (3,)),
        ``empty``.
    pose : array_like, shape (4, 4)
        The shape's frame in the body frame.
    size : tuple of float
        The primitive's dimensions (all > 0), as listed for ``type``.
    file, scale : str, array_like (3,)
        Mesh file and scale (meshes only).
    path : str
        The mesh file resolved against the DB's folder (not part of the value; the file
        need not exist: see :attr:`exists`).
    """

    type: str
    pose: np.ndarray = None
    size: tuple[float, ...] = ()
    file: str = ""
    scale: np.ndarray = None
    path: str = field(default="", compare=False)

    def __post_init__(self):
        if not isinstance(self.type, str) or self.type not in GEOMETRY_PARAMS:
            raise FieldError("type", f"expected one of {', '.join(GEOMETRY_PARAMS)}, "
                                     f"got {_show(self.type)}")
        _set(self, "pose", as_pose(np.eye(4) if self.pose is None else self.pose, "pose"))
        names = GEOMETRY_PARAMS[self.type]
        if self.type == "mesh":
            if not isinstance(self.file, str) or not self.file:
                raise FieldError("parameters.file", f"expected a file name, got {_show(self.file)}")
            scale = np.ones(3) if self.scale is None else self.scale
            if _is_number(scale):
                scale = [scale] * 3
            s = _as_array(scale, "parameters.scale", (3,), "3 scale factors")
            if np.any(s == 0):
                raise FieldError("parameters.scale", f"expected non-zero factors, got {s.tolist()}")
            _set(self, "scale", s)
            _set(self, "size", ())
        else:
            if len(self.size) != len(names):
                raise FieldError("parameters", f"expected {len(names)} dimensions "
                                               f"({', '.join(names) or 'none'}) for a {self.type}, "
                                               f"got {len(self.size)}")
            _set(self, "size", tuple(_as_float(v, f"parameters.{n}", lo=0.0, strict_lo=True)
                                     for n, v in zip(names, self.size)))
            _set(self, "scale", readonly(np.ones(3)))
            if self.file:
                raise FieldError("parameters.file", f"a {self.type} has no file")

    @property
    def exists(self) -> bool:
        """The mesh file is there (True for primitives)."""
        return self.type != "mesh" or (bool(self.path) and os.path.exists(self.path))


@dataclass(frozen=True, eq=False)
class Connector(_Value):
    """An interface of a body.

    Parameters
    ----------
    id : str
        Unique within its module.
    pose : array_like, shape (4, 4)
        In the body frame; z points out of the body.
    gender : str
        ``m``, ``f`` or ``h`` (``male``, ``female``, ``hermaphroditic`` accepted).
    type : str
        Connector type (``"base"``: the world side of a base; ``"eef"``: a TCP).
    size : tuple of float
        Size parameters; equal sizes are required to mate.
    symmetry : int
        Mounting orientations R >= 1, ``360/R`` degrees apart about the z axis (a modarm
        extension; CoBRA's are 1).
    """

    id: str
    pose: np.ndarray
    gender: str
    type: str
    size: tuple[float, ...] = ()
    symmetry: int = 1

    def __post_init__(self):
        _as_id(self.id, "ID")
        _set(self, "pose", as_pose(self.pose, "pose"))
        if not isinstance(self.gender, str) or self.gender not in GENDERS:
            raise FieldError("gender", f"expected m, f or h, got {_show(self.gender)}")
        _set(self, "gender", GENDERS[self.gender])
        if not isinstance(self.type, str):
            raise FieldError("type", f"expected a string, got {_show(self.type)}")
        size = self.size
        if _is_number(size):
            size = (size,)
        if not isinstance(size, (list, tuple, np.ndarray)):
            raise FieldError("size", f"expected a list of numbers, got {_show(size)}")
        _set(self, "size", tuple(_as_float(v, f"size[{i}]") for i, v in enumerate(size)))
        if (not isinstance(self.symmetry, (int, np.integer)) or isinstance(self.symmetry, bool)
                or self.symmetry < 1):
            raise FieldError("symmetry", f"expected an integer >= 1, got {_show(self.symmetry)}")
        _set(self, "symmetry", int(self.symmetry))

    def fits(self, other: Connector) -> bool:
        """Type and size equal, genders fit (m-f, f-m, h-h)."""
        return (self.type == other.type and self.size == other.size
                and genders_fit(self.gender, other.gender))

    @property
    def signature(self) -> tuple:
        """``(type, size, gender, symmetry)``: everything a connection depends on."""
        return (self.type, self.size, self.gender, self.symmetry)

    def __str__(self) -> str:
        size = " ".join(f"{s:g}" for s in self.size)
        sym = f" R={self.symmetry}" if self.symmetry != 1 else ""
        return f"{self.id} ({self.gender} {self.type} [{size}]{sym})"


def genders_fit(a: str, b: str) -> bool:
    """m-f, f-m and h-h mate."""
    return (a == "h" and b == "h") or {a, b} == {"m", "f"}


def connection_symmetry(a: Connector, b: Connector) -> int | None:
    """Mounting orientations of a connection: ``max(R_a, R_b)``, or None when neither order
    divides the other (such connectors cannot be mounted together)."""
    lo, hi = sorted((a.symmetry, b.symmetry))
    return hi if hi % lo == 0 else None


@dataclass(frozen=True, eq=False)
class Body(_Value):
    """A rigid body of a module.

    Parameters
    ----------
    id : str
        Unique within its module.
    mass : float
        >= 0.
    r_com : array_like, shape (3,)
        Centre of mass in the body frame.
    inertia : array_like, shape (3, 3)
        Inertia tensor about the centre of mass, body axes.
    connectors, collision, visual : tuple
        :class:`Connector` s and :class:`Geometry` s.
    """

    id: str
    mass: float = 0.0
    r_com: np.ndarray = None
    inertia: np.ndarray = None
    connectors: tuple[Connector, ...] = ()
    collision: tuple[Geometry, ...] = ()
    visual: tuple[Geometry, ...] = ()

    def __post_init__(self):
        _as_id(self.id, "ID")
        _set(self, "mass", _as_float(self.mass, "mass", lo=0.0))
        _set(self, "r_com", _as_array(np.zeros(3) if self.r_com is None else self.r_com,
                                      "r_com", (3,), "3 numbers"))
        _set(self, "inertia", _as_array(np.zeros((3, 3)) if self.inertia is None
                                        else self.inertia, "inertia", (3, 3), "a 3x3 matrix"))
        for key in ("connectors", "collision", "visual"):
            _set(self, key, tuple(getattr(self, key)))


@dataclass(frozen=True, eq=False)
class Joint(_Value):
    """A joint between two bodies of a module: ``child = parent . poseParent . M(q) . poseChild``.

    Parameters
    ----------
    id : str
        Unique within its module.
    type : str
        ``revolute`` (``M = Rz(q)``), ``prismatic`` (``M = Tz(q)``) or ``fixed``.
    parent, child : str
        Body IDs.
    pose_parent, pose_child : array_like, shape (4, 4)
        ``poseParent`` and ``poseChild``.
    q_min, q_max : float
        Position limits (radians, or the DB's length unit), ``-inf``/``inf`` for none.
    velocity, acceleration, peak_torque : float
        Limits (``inf`` where not given).
    gear_ratio, motor_inertia, friction_coulomb, friction_viscous : float
        Drive data (defaults 1, 0, 0, 0 as in timor).
    passive : bool
        A passive (unactuated) joint; modarm loads it but does not build chains with it.
    """

    id: str
    type: str
    parent: str
    child: str
    pose_parent: np.ndarray = None
    pose_child: np.ndarray = None
    q_min: float = -math.inf
    q_max: float = math.inf
    velocity: float = math.inf
    acceleration: float = math.inf
    peak_torque: float = math.inf
    gear_ratio: float = 1.0
    motor_inertia: float = 0.0
    friction_coulomb: float = 0.0
    friction_viscous: float = 0.0
    passive: bool = False

    def __post_init__(self):
        _as_id(self.id, "ID")
        if not isinstance(self.type, str) or self.type not in JOINT_TYPES:
            raise FieldError("type", f"expected revolute, prismatic or fixed, got {_show(self.type)}")
        _as_id(self.parent, "parent")
        _as_id(self.child, "child")
        if self.parent == self.child:
            raise FieldError("child", f"expected a body other than the parent, got {self.child!r}")
        _set(self, "pose_parent", as_pose(np.eye(4) if self.pose_parent is None
                                          else self.pose_parent, "poseParent"))
        _set(self, "pose_child", as_pose(np.eye(4) if self.pose_child is None
                                         else self.pose_child, "poseChild"))
        lo = _as_float(self.q_min, "limits.positionLower", allow_inf=True)
        hi = _as_float(self.q_max, "limits.positionUpper", allow_inf=True)
        if lo > hi:
            raise FieldError("limits", f"expected positionLower <= positionUpper, got {lo:g} > {hi:g}")
        _set(self, "q_min", lo)
        _set(self, "q_max", hi)
        for key, name in (("velocity", "limits.velocity"), ("acceleration", "limits.acceleration"),
                          ("peak_torque", "limits.peakTorque")):
            _set(self, key, _as_float(getattr(self, key), name, lo=0.0, allow_inf=True))
        for key, name in (("gear_ratio", "gearRatio"), ("motor_inertia", "motorInertia"),
                          ("friction_coulomb", "frictionCoulomb"),
                          ("friction_viscous", "frictionViscous")):
            _set(self, key, _as_float(getattr(self, key), name))
        if not isinstance(self.passive, bool):
            raise FieldError("passive", f"expected true or false, got {_show(self.passive)}")

    @property
    def movable(self) -> bool:
        """Revolute or prismatic (a degree of freedom)."""
        return self.type != "fixed"

    def motion(self, q) -> np.ndarray:
        """``M(q)``, batched: (...,) -> (..., 4, 4)."""
        q = np.asarray(q, dtype=float)
        M = np.zeros(q.shape + (4, 4))
        M[..., 0, 0] = M[..., 1, 1] = M[..., 2, 2] = M[..., 3, 3] = 1.0
        if self.type == "revolute":
            c, s = np.cos(q), np.sin(q)
            M[..., 0, 0] = c
            M[..., 0, 1] = -s
            M[..., 1, 0] = s
            M[..., 1, 1] = c
        elif self.type == "prismatic":
            M[..., 2, 3] = q
        return M


@dataclass(frozen=True, eq=False)
class ModuleHeader(_Value):
    """A module's header: ``ID``, ``name`` and any other keys (kept as JSON text)."""

    id: str
    name: str = ""
    extra: tuple[tuple[str, str], ...] = ()

    def __post_init__(self):
        _as_id(self.id, "ID")
        if not isinstance(self.name, str):
            raise FieldError("name", f"expected a string, got {_show(self.name)}")
        _set(self, "extra", _extra(self.extra, "header"))


@dataclass(frozen=True, eq=False)
class Module(_Value):
    """Bodies joined by joints (a tree), with connectors.

    Body, joint and connector IDs are unique within the module; the joints join all bodies
    into one tree (``len(joints) == len(bodies) - 1``).
    """

    header: ModuleHeader
    bodies: tuple[Body, ...]
    joints: tuple[Joint, ...] = ()

    def __post_init__(self):
        _set(self, "bodies", tuple(self.bodies))
        _set(self, "joints", tuple(self.joints))
        if not self.bodies:
            raise FieldError("bodies", "expected at least one body, got none")
        _unique([b.id for b in self.bodies], "bodies", "body")
        _unique([j.id for j in self.joints], "joints", "joint")
        seen: dict[str, int] = {}
        for bi, b in enumerate(self.bodies):
            for ci, c in enumerate(b.connectors):
                if c.id in seen:
                    raise FieldError(f"bodies[{bi}].connectors[{ci}].ID",
                                     f"duplicate connector ID {c.id!r} in this module")
                seen[c.id] = bi
        ids = {b.id: i for i, b in enumerate(self.bodies)}
        for ji, j in enumerate(self.joints):
            for key in ("parent", "child"):
                if getattr(j, key) not in ids:
                    raise FieldError(f"joints[{ji}].{key}", f"no body {getattr(j, key)!r}")
        # the joints must join the bodies into one tree
        root = {b.id: b.id for b in self.bodies}

        def find(x):
            while root[x] != x:
                root[x] = root[root[x]]
                x = root[x]
            return x

        for ji, j in enumerate(self.joints):
            a, b = find(j.parent), find(j.child)
            if a == b:
                raise FieldError(f"joints[{ji}]", f"joint {j.id!r} closes a loop: modules are "
                                                  "trees of bodies")
            root[a] = b
        groups = {find(b.id) for b in self.bodies}
        if len(groups) > 1:
            lone = [b.id for b in self.bodies if find(b.id) != find(self.bodies[0].id)]
            raise FieldError("joints", f"body {lone[0]!r} is not joined to body "
                                       f"{self.bodies[0].id!r} by joints")
        _set(self, "_body_index", ids)
        _set(self, "_connector_body", seen)

    # -- lookup ----------------------------------------------------------------------------
    @property
    def id(self) -> str:
        """The module's ID (``header.ID``)."""
        return self.header.id

    @property
    def name(self) -> str:
        """The module's name."""
        return self.header.name

    def body(self, body_id: str) -> Body:
        """The body with this ID (KeyError if none)."""
        return self.bodies[self._body_index[body_id]]

    def connector(self, connector_id: str) -> Connector:
        """The connector with this ID (KeyError if none)."""
        b = self.bodies[self._connector_body[connector_id]]
        return next(c for c in b.connectors if c.id == connector_id)

    def connector_body(self, connector_id: str) -> Body:
        """The body that carries this connector (KeyError if none)."""
        return self.bodies[self._connector_body[connector_id]]

    def has_connector(self, connector_id) -> bool:
        """A connector with this ID exists."""
        return connector_id in self._connector_body

    @property
    def connectors(self) -> tuple[Connector, ...]:
        """All connectors, body by body."""
        return tuple(c for b in self.bodies for c in b.connectors)

    @property
    def base_connectors(self) -> tuple[Connector, ...]:
        """Connectors of type ``"base"`` (world attachments)."""
        return tuple(c for c in self.connectors if c.type == BASE_TYPE)

    @property
    def eef_connectors(self) -> tuple[Connector, ...]:
        """Connectors of type ``"eef"`` (tool centre points)."""
        return tuple(c for c in self.connectors if c.type == EEF_TYPE)

    @property
    def is_base(self) -> bool:
        """Has a ``"base"`` connector."""
        return bool(self.base_connectors)

    @property
    def is_eef(self) -> bool:
        """Has an ``"eef"`` connector (an end effector)."""
        return bool(self.eef_connectors)

    @property
    def dof(self) -> int:
        """Number of revolute and prismatic joints."""
        return sum(1 for j in self.joints if j.movable)


def _unique(ids, key, what):
    seen = set()
    for i, x in enumerate(ids):
        if x in seen:
            raise FieldError(f"{key}[{i}].ID", f"duplicate {what} ID {x!r} in this module")
        seen.add(x)


@dataclass(frozen=True, eq=False)
class ModuleDB(_Value):
    """A module database: modules with unique IDs.

    Parameters
    ----------
    modules : tuple of Module
    symmetry : tuple of (str, int)
        The per-connector-type mounting orientations the DB was read with (the modarm
        extension; empty for plain CoBRA). Kept so that a DB written and read back with the
        same table compares equal.
    extra : tuple of (str, str)
        Other top-level keys of the file (e.g. IMPROV's ``ignore_collisions``), JSON text.
    source : str
        The file it came from (``"<memory>"`` if built in code); not part of the value.
    """

    modules: tuple[Module, ...]
    symmetry: tuple[tuple[str, int], ...] = ()
    extra: tuple[tuple[str, str], ...] = ()
    source: str = field(default="<memory>", compare=False)

    def __post_init__(self):
        _set(self, "modules", tuple(self.modules))
        _set(self, "symmetry", tuple((str(t), int(r)) for t, r in self.symmetry))
        _set(self, "extra", _extra(self.extra, "extra"))
        index = {}
        for i, m in enumerate(self.modules):
            if m.id in index:
                raise ModuleDBError(self.source, f"modules[{i}].header.ID",
                                    f"duplicate module ID {m.id!r} (also modules[{index[m.id]}])")
            index[m.id] = i
        _set(self, "_index", index)

    def __getitem__(self, module_id: str) -> Module:
        return self.modules[self._index[module_id]]

    def __contains__(self, module_id) -> bool:
        return module_id in self._index

    def get(self, module_id: str, default=None) -> Module | None:
        """The module with this ID, or ``default``."""
        return self.modules[self._index[module_id]] if module_id in self._index else default

    def __iter__(self):
        return iter(self.modules)

    def __len__(self) -> int:
        return len(self.modules)

    @property
    def ids(self) -> tuple[str, ...]:
        """Module IDs in file order."""
        return tuple(m.id for m in self.modules)

    @property
    def folder(self) -> Path | None:
        """The folder of the DB's file (mesh files are relative to it), or None."""
        return None if self.source == "<memory>" else Path(self.source).parent

    @property
    def bases(self) -> tuple[Module, ...]:
        """Modules with a ``"base"`` connector."""
        return tuple(m for m in self.modules if m.is_base)

    @property
    def end_effectors(self) -> tuple[Module, ...]:
        """Modules with an ``"eef"`` connector."""
        return tuple(m for m in self.modules if m.is_eef)

    def missing_files(self) -> list[str]:
        """Mesh files (collision and visual) that are not there, resolved paths."""
        out = []
        for m in self.modules:
            for b in m.bodies:
                for g in b.collision + b.visual:
                    if not g.exists:
                        out.append(g.path or g.file)
        return out

    def replace(self, **changes) -> ModuleDB:
        """A copy with some fields changed."""
        kw = {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}
        kw.update(changes)
        return ModuleDB(**kw)
