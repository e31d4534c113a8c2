"""Validation shared by the task-file readers (paper format and TOML).

Every problem a task file can have becomes a :class:`~modarm.errors.TaskFileError` naming the
file, the 1-based line (``None`` when there is no line: a missing file, a directory, an empty
file), what was expected there and what was found. The readers parse tokens with
:func:`parse_int` / :func:`parse_float` and then hand each module, point and box to the
``check_*`` functions below, together with a :class:`Where` that says where each field
came from. :func:`validate_task` runs the same checks on a :class:`~modarm.task.model.Task`
built in code (no lines then).

The rules (DESIGN.md; the paper's Fig. 4):

* ``dof >= 1``; ``dims`` is 2 or 3; the number of relative orientations ``R >= 1``;
* module numbers are non-negative integers, unique within their kind;
* lengths (link length, joint ``l1 d l2``, wrist ``l1 l2``) are finite and ``>= 0``
  (the paper's catalog has a link of length zero);
* joint type is 0, 1, 2 or 3; every range has ``min <= max`` (equal: a fixed joint);
* ``0 <= mi_min <= 1`` (both isotropy measures lie in [0, 1]);
* obstacle sizes are ``> 0``; in 2-D a box is a rectangle stored with ``z = 0``, rotation
  ``(0, 0, angle)`` and ``size[2] == 0``, and a task point with ``z = 0`` and rotation
  ``(0, 0, heading)``;
* options: tolerances and characteristic length ``> 0``, link radius ``>= 0``,
  ``0 <= fault_tolerance < dof``, measure ``"isotropy"`` or ``"sigma_ratio"``, mode
  ``"general"`` or ``"task"``, ``fault_tolerance_margin >= 0``.

And the bounds of :mod:`modarm.limits` (README, "Reliability"), so that nothing accepted
overflows, exhausts memory or runs for days later: ``dof <= MAX_DOF``, ``R <=
MAX_ORIENTATIONS``, at most ``MAX_MODULES`` modules of each kind, ``MAX_POINTS`` points and
``MAX_OBSTACLES`` obstacles; every length and coordinate within ``MAX_MAGNITUDE``, every
angle within ``MAX_ANGLE_DEG``; module numbers below ``MAX_MODULE_NUMBER``; and, relative to
the task's size :func:`task_extent`, a position tolerance and characteristic length of at
least ``RELATIVE_RESOLUTION`` times it and a link radius of at most it. A file larger than
``MAX_INPUT_BYTES`` is not read.
"""

from __future__ import annotations

import math
import os
import re
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from typing import NoReturn

from modarm import limits as L
from modarm._io import InputReadError, read_input
from modarm.errors import TaskFileError
from modarm.task.model import (
    JOINT_TYPES,
    Box,
    JointModule,
    LinkModule,
    Task,
    TaskOptions,
    TaskPoint,
    WristModule,
)

#: Allowed values of the string options.
ISOTROPY_MEASURES = ("isotropy", "sigma_ratio")
#: the design search's profiles (``options.search``, ``modarm design --search``)
SEARCH_PROFILES = ("default", "fast")
FAULT_TOLERANCE_MODES = ("general", "task")

_INT_RE = re.compile(r"[+-]?[0-9]+")
_FLOAT_RE = re.compile(r"[+-]?(?:[0-9]+\.?[0-9]*|\.[0-9]+)(?:[eE][+-]?[0-9]+)?")
_NONFINITE_RE = re.compile(r"[+-]?(?:nan|inf|infinity)", re.IGNORECASE)
_MAX_INT_DIGITS = 18
#: Module numbers are labels below this (they must also fit the paper format's integers).
MAX_MODULE_NUMBER = 10**_MAX_INT_DIGITS


def show(value: object, limit: int = 40) -> str:
    """A short printable rendering of a found value for messages."""
    text = repr(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."


@dataclass(frozen=True)
class Where:
    """Where a value came from: a file, a default line and optional per-field lines.

    Parameters
    ----------
    file : str
        File name used in messages.
    line : int or None
        The line of the row (paper format) or table (TOML).
    fields : mapping of str to int
        Lines of individual fields (TOML keys); fields not listed use ``line``.
    """

    file: str
    line: int | None = None
    fields: Mapping[str, int] = field(default_factory=dict)

    def at(self, name: str | None = None) -> int | None:
        """The line of field ``name`` (or of the row when unknown)."""
        if name is not None and name in self.fields:
            return self.fields[name]
        return self.line

    def fail(self, name: str | None, expected: str, got: str) -> NoReturn:
        """Raise :class:`TaskFileError` at the line of field ``name``."""
        raise TaskFileError(self.file, self.at(name), expected, got)


# --------------------------------------------------------------------------- tokens and text

def parse_int(token: str, where: Where, what: str, name: str | None = None) -> int:
    """Parse a decimal integer token (ASCII digits only), or raise TaskFileError."""
    if not _INT_RE.fullmatch(token):
        where.fail(name, f"{what} (an integer)", show(token))
    if len(token.lstrip("+-")) > _MAX_INT_DIGITS:
        where.fail(name, f"{what} (an integer of at most {_MAX_INT_DIGITS} digits)",
                   show(token))
    return int(token)


def parse_float(token: str, where: Where, what: str, name: str | None = None) -> float:
    """Parse a finite decimal number token (no NaN, no infinity), or raise TaskFileError."""
    if _NONFINITE_RE.fullmatch(token):
        where.fail(name, f"{what} (a finite number)", show(token))
    if not _FLOAT_RE.fullmatch(token):
        where.fail(name, f"{what} (a number)", show(token))
    value = float(token)
    if not math.isfinite(value):
        where.fail(name, f"{what} (a finite number)", f"{show(token)} (overflows)")
    return value


def read_text(path: str | os.PathLike) -> str:
    """Read a task file as UTF-8 text; every failure is a TaskFileError.

    Missing files, directories and files larger than ``MAX_INPUT_BYTES`` give ``line=None``;
    undecodable bytes and NUL bytes give the line they are on.
    """
    file = os.fspath(path)
    try:
        data = read_input(file, "task file")
    except InputReadError as exc:
        raise TaskFileError(file, None, exc.expected, exc.got) from None
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = data.count(b"\n", 0, exc.start) + 1
        raise TaskFileError(file, line, "UTF-8 text",
                            f"undecodable byte 0x{data[exc.start]:02x}") from None
    text = text.removeprefix("\ufeff")  # a UTF-8 byte order mark is harmless
    nul = text.find("\x00")
    if nul >= 0:
        raise TaskFileError(file, text.count("\n", 0, nul) + 1, "text",
                            "binary data (a NUL byte)")
    return text


# --------------------------------------------------------------------------- scalar rules

def check_dof(dof: int, where: Where, name: str | None = "dof") -> None:
    """The number of degrees of freedom is at least 1 and at most ``MAX_DOF``."""
    if not 1 <= dof <= L.MAX_DOF:
        where.fail(name, f"number of degrees of freedom from 1 to {L.MAX_DOF}", show(dof))


def check_dims(dims: int, where: Where, name: str | None = "dims") -> None:
    """The number of dimensions is 2 or 3."""
    if dims not in (2, 3):
        where.fail(name, "number of dimensions 2 or 3", show(dims))


def check_orientations(orientations: int, where: Where,
                       name: str | None = "orientations") -> None:
    """The number of relative orientations R is at least 1 and at most ``MAX_ORIENTATIONS``."""
    if not 1 <= orientations <= L.MAX_ORIENTATIONS:
        where.fail(name, f"number of relative orientations from 1 to {L.MAX_ORIENTATIONS}",
                   show(orientations))


#: Most rows of each kind of table (module kinds, points, obstacles), by the word that
#: names the kind in the readers' messages.
MAX_ROWS = {"link": L.MAX_MODULES, "joint": L.MAX_MODULES, "wrist": L.MAX_MODULES,
            "task point": L.MAX_POINTS, "obstacle": L.MAX_OBSTACLES}


def check_count(count: int, where: Where, what: str, name: str | None = None,
                most: int | None = None) -> None:
    """A row count is non-negative (and at most ``most``)."""
    if count < 0:
        where.fail(name, f"{what} >= 0", show(count))
    if most is not None and count > most:
        where.fail(name, f"{what} of at most {most:,}", show(count))


def check_mi_min(mi_min: float, where: Where, name: str | None = "mi_min") -> None:
    """The minimum measure of isotropy lies in [0, 1]."""
    if not (math.isfinite(mi_min) and 0.0 <= mi_min <= 1.0):
        where.fail(name, "mi_min in [0, 1]", show(mi_min))


def _finite(value: float, where: Where, what: str, name: str | None,
            bound: float = L.MAX_MAGNITUDE) -> None:
    """Finite and at most ``bound`` in magnitude (lengths: ``MAX_MAGNITUDE``)."""
    if not math.isfinite(value):
        where.fail(name, f"{what} (a finite number)", show(value))
    if abs(value) > bound:
        where.fail(name, f"{what} within +-{bound:g}", show(value))


def _angle(value: float, where: Where, what: str, name: str | None) -> None:
    _finite(value, where, f"{what} (degrees)", name, L.MAX_ANGLE_DEG)


def _length(value: float, where: Where, what: str, name: str | None) -> None:
    _finite(value, where, what, name)
    if value < 0.0:
        where.fail(name, f"{what} >= 0", show(value))


def _positive(value: float, where: Where, what: str, name: str | None) -> None:
    _finite(value, where, what, name)
    if value <= 0.0:
        where.fail(name, f"{what} > 0", show(value))


def _range(lo: float, hi: float, where: Where, what: str, name_lo: str, name_hi: str) -> None:
    _angle(lo, where, f"{what} {name_lo}", name_lo)
    _angle(hi, where, f"{what} {name_hi}", name_hi)
    if lo > hi:
        where.fail(name_lo, f"{what} {name_lo} <= {name_hi}", f"{show(lo)} > {show(hi)}")


def _module_number(number: int, where: Where, kind: str) -> None:
    if not 0 <= number < MAX_MODULE_NUMBER:
        where.fail("number", f"{kind} module number from 0 to {MAX_MODULE_NUMBER - 1}",
                   show(number))


# --------------------------------------------------------------------------- modules, points

def check_link(link: LinkModule, where: Where) -> None:
    """A link module: number >= 0, finite length >= 0."""
    _module_number(link.number, where, "link")
    _length(link.length, where, "link length", "length")


def check_joint(joint: JointModule, where: Where) -> None:
    """A joint module: known type, lengths >= 0, th_min <= th_max."""
    _module_number(joint.number, where, "joint")
    if joint.type not in JOINT_TYPES:
        types = ", ".join(f"{k} {v}" for k, v in JOINT_TYPES.items())
        where.fail("type", f"joint type ({types})", show(joint.type))
    for name in ("l1", "d", "l2"):
        _length(getattr(joint, name), where, f"joint {name}", name)
    _range(joint.th_min_deg, joint.th_max_deg, where, "joint limits", "th_min_deg",
           "th_max_deg")


def check_wrist(wrist: WristModule, where: Where) -> None:
    """A wrist module: lengths >= 0 and three ranges min <= max."""
    _module_number(wrist.number, where, "wrist")
    _length(wrist.l1, where, "wrist l1", "l1")
    _length(wrist.l2, where, "wrist l2", "l2")
    if len(wrist.limits_deg) != 3 or any(len(r) != 2 for r in wrist.limits_deg):
        where.fail("limits_deg", "three (min, max) pairs of wrist limits",
                   show(wrist.limits_deg))
    for k, (lo, hi) in enumerate(wrist.limits_deg, start=1):
        _angle(lo, where, f"wrist min{k}", "limits_deg")
        _angle(hi, where, f"wrist max{k}", "limits_deg")
        if lo > hi:
            where.fail("limits_deg", f"wrist joint {k} limits min{k} <= max{k}",
                       f"{show(lo)} > {show(hi)}")


def check_unique(numbers: Iterable[tuple[int, Where]], kind: str) -> None:
    """Module numbers are unique within a kind; the duplicate's line is reported."""
    seen: dict[int, Where] = {}
    for number, where in numbers:
        if number in seen:
            first = seen[number].at("number")
            at = f" (first at line {first})" if first is not None else ""
            where.fail("number", f"a unique {kind} module number",
                       f"duplicate number {number}{at}")
        seen[number] = where


def _vector(values, n: int, where: Where, what: str, name: str,
            bound: float = L.MAX_MAGNITUDE) -> None:
    if len(values) != n:
        where.fail(name, f"{what} of {n} numbers", show(values))
    for v in values:
        _finite(v, where, what, name, bound)


def _rotation(values, where: Where, what: str, name: str) -> None:
    _vector(values, 3, where, f"{what} (degrees)", name, L.MAX_ANGLE_DEG)


def check_point(point: TaskPoint, dims: int, where: Where) -> None:
    """A task point: finite pose; in 2-D z = 0 and only a heading (rotation about z)."""
    _vector(point.position, 3, where, "point position", "position")
    _rotation(point.rotation_deg, where, "point rotation", "rotation_deg")
    if dims == 2:
        if point.position[2] != 0.0:
            where.fail("position", "z = 0 for a planar task point", show(point.position[2]))
        if point.rotation_deg[0] != 0.0 or point.rotation_deg[1] != 0.0:
            where.fail("rotation_deg", "only a heading (Zrot) for a planar task point",
                       show(point.rotation_deg))


def check_box(box: Box, dims: int, where: Where) -> None:
    """An obstacle: finite pose, sizes > 0 (in 2-D: a rectangle, z = 0, size[2] = 0)."""
    _vector(box.center, 3, where, "obstacle centre", "center")
    _rotation(box.rotation_deg, where, "obstacle rotation", "rotation_deg")
    _vector(box.size, 3, where, "obstacle size", "size")
    axes = "xyz" if dims == 3 else "xy"
    for axis, s in zip(axes, box.size):
        if s <= 0.0:
            where.fail("size", f"obstacle {axis} size > 0", show(s))
    if dims == 2:
        if box.center[2] != 0.0 or box.size[2] != 0.0:
            where.fail("center", "z = 0 and z size 0 for a planar obstacle",
                       f"z {show(box.center[2])}, z size {show(box.size[2])}")
        if box.rotation_deg[0] != 0.0 or box.rotation_deg[1] != 0.0:
            where.fail("rotation_deg", "only a rotation about z for a planar obstacle",
                       show(box.rotation_deg))


def check_options(options: TaskOptions, dof: int, where: Where) -> None:
    """Task options (DESIGN.md): see the module docstring for the rules."""
    _positive(options.tolerance_position, where, "tolerance_position", "tolerance_position")
    _positive(options.tolerance_angle_deg, where, "tolerance_angle_deg", "tolerance_angle_deg")
    if options.tolerance_angle_deg > L.MAX_TOLERANCE_ANGLE_DEG:
        where.fail("tolerance_angle_deg",
                   f"tolerance_angle_deg of at most {L.MAX_TOLERANCE_ANGLE_DEG:g} degrees",
                   show(options.tolerance_angle_deg))
    _positive(options.characteristic_length, where, "characteristic_length",
              "characteristic_length")
    _length(options.link_radius, where, "link_radius", "link_radius")
    _vector(options.base_pose, 6, where, "base_pose (x, y, z, Xrot, Yrot, Zrot)", "base_pose")
    _rotation(options.base_pose[3:], where, "base_pose rotation", "base_pose")
    if not isinstance(options.first_joint_vertical, bool):
        where.fail("first_joint_vertical", "true or false", show(options.first_joint_vertical))
    if options.isotropy_measure not in ISOTROPY_MEASURES:
        where.fail("isotropy_measure", " or ".join(map(repr, ISOTROPY_MEASURES)),
                   show(options.isotropy_measure))
    if not 0 <= options.fault_tolerance < dof:
        where.fail("fault_tolerance", f"fault tolerance order k with 0 <= k < dof = {dof}",
                   show(options.fault_tolerance))
    if options.search not in SEARCH_PROFILES:
        where.fail("search", " or ".join(map(repr, SEARCH_PROFILES)), show(options.search))
    if options.fault_tolerance_mode not in FAULT_TOLERANCE_MODES:
        where.fail("fault_tolerance_mode", " or ".join(map(repr, FAULT_TOLERANCE_MODES)),
                   show(options.fault_tolerance_mode))
    _length(options.fault_tolerance_margin, where,
            "fault_tolerance_margin (a sigma_min margin)", "fault_tolerance_margin")
    _length(options.payload_mass, where, "payload_mass (kg)", "payload_mass")
    _vector(options.payload_com, 3, where, "payload_com (x, y, z in the tool frame)",
            "payload_com")


def task_extent(task: Task) -> float:
    """The task's size: the largest length or coordinate in it (task unit).

    The largest of: module lengths, task point and obstacle centre coordinates, obstacle
    sizes and the base position; 0 for a task with nothing but zeros.
    """
    cat = task.catalog
    values = [m.length for m in getattr(cat, "links", ())]
    values += [x for m in getattr(cat, "joints", ()) for x in (m.l1, m.d, m.l2)]
    values += [x for m in getattr(cat, "wrists", ()) for x in (m.l1, m.l2)]
    values += [x for p in task.points for x in p.position]
    values += [x for b in task.obstacles for x in b.center + b.size]
    values += list(task.options.base_pose[:3])
    return max((abs(float(x)) for x in values), default=0.0)


def check_scale(task: Task, where: Where) -> None:
    """The options that are relative to the task's size (:func:`task_extent`).

    ``tolerance_position`` and ``characteristic_length`` at least ``RELATIVE_RESOLUTION``
    times the size (smaller cannot be resolved in double precision), ``link_radius`` at
    most the size.
    """
    extent = task_extent(task)
    o = task.options
    floor = L.RELATIVE_RESOLUTION * extent
    for name in ("tolerance_position", "characteristic_length"):
        value = getattr(o, name)
        if value < floor:
            where.fail(name, f"{name} of at least {L.RELATIVE_RESOLUTION:g} times the task's "
                             f"size {extent:g} (its largest length or coordinate)", show(value))
    if o.link_radius > extent:
        where.fail("link_radius", f"link_radius of at most the task's size {extent:g} (its "
                                  "largest length or coordinate)", show(o.link_radius))


def check_counts(task: Task, where: Where) -> None:
    """At most ``MAX_MODULES`` modules of a kind, ``MAX_POINTS`` points, ``MAX_OBSTACLES``."""
    cat = task.catalog
    for kind, rows in (("link", getattr(cat, "links", ())), ("joint", getattr(cat, "joints", ())),
                       ("wrist", getattr(cat, "wrists", ())),
                       ("task point", task.points), ("obstacle", task.obstacles)):
        check_count(len(rows), where, f"number of {kind}s", None, MAX_ROWS[kind])


def validate_task(task: Task) -> None:
    """Run every check on a Task built in code (errors carry ``task.source``, no line)."""
    where = Where(task.source)
    check_dof(task.dof, where)
    check_dims(task.dims, where)
    if not task.uses_module_db:  # a module database was checked when it was read
        check_orientations(task.catalog.orientations, where)
        for link in task.catalog.links:
            check_link(link, where)
        for joint in task.catalog.joints:
            check_joint(joint, where)
        for wrist in task.catalog.wrists:
            check_wrist(wrist, where)
        for kind, modules in (("link", task.catalog.links), ("joint", task.catalog.joints),
                              ("wrist", task.catalog.wrists)):
            check_unique(((m.number, where) for m in modules), kind)
    check_mi_min(task.mi_min, where)
    for point in task.points:
        check_point(point, task.dims, where)
    for box in task.obstacles:
        check_box(box, task.dims, where)
    check_counts(task, where)
    check_options(task.options, task.dof, where)
    check_scale(task, where)
