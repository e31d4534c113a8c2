"""The structured TOML task format: the paper's content with names instead of positions.

Read with the standard library's :mod:`tomllib`; written by a small writer here (floats with
``repr``, so ``paper -> Task -> TOML -> Task`` round-trips exactly). Every key is checked:
unknown keys, missing keys and values of the wrong type are :class:`TaskFileError` with the
line of the key (found by scanning the text). Layout (3-D)::

    [task]
    dof = 7
    dims = 3
    mi_min = 0.6

    [catalog]
    orientations = 8

    [[catalog.links]]
    number = 0
    length = 0.0

    [[catalog.joints]]
    number = 0
    type = 0                 # 0 roll, 1 turret, 2 elbow-out, 3 pivot
    l1 = 0.0
    d = 0.1
    l2 = 0.0
    th_min_deg = -150.0
    th_max_deg = 150.0

    [[catalog.wrists]]
    number = 0
    l1 = 0.1
    l2 = 0.05
    limits_deg = [[-100.0, 100.0], [-150.0, 150.0], [-266.0, 266.0]]

    [[points]]
    position = [0.5, 0.5, 1.0]
    rotation_deg = [0.0, 0.0, 90.0]      # Xrot Yrot Zrot, R = Rz Ry Rx

    [[obstacles]]
    center = [2.0, -2.0, 0.425]
    rotation_deg = [0.0, 0.0, 0.0]
    size = [3.7, 3.7, 0.85]              # full side lengths

    [options]                # every key optional; defaults of TaskOptions
    tolerance_position = 0.001
    tolerance_angle_deg = 0.5
    characteristic_length = 1.0
    link_radius = 0.0
    base_pose = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]   # x y z Xrot Yrot Zrot
    first_joint_vertical = true
    isotropy_measure = "isotropy"                # or "sigma_ratio"
    fault_tolerance = 0
    fault_tolerance_mode = "general"             # or "task"
    fault_tolerance_margin = 0.0                 # sigma_min asked after a failure (0: none)
    payload_mass = 0.0                           # kg held at the tool (torque requirement)
    payload_com = [0.0, 0.0, 0.0]                # its centre of mass in the tool frame
    search = "default"                           # design search profile, or "fast"

A module database (a CoBRA/timor ``modules.json``) may be the catalog instead: the design
then searches chains of its modules::

    [catalog]
    modules = "kit/modules.json"   # relative to this file's folder
    base = "1"                     # optional: module IDs of the base and end effector
    end_effector = "12"            #   (default: any the database has)
    max_modules = 9                # optional: modules in a chain, both ends included
    symmetry = { schunk = 4 }      # optional: mounting orientations per connector type

In 2-D (``dims = 2``) a point is ``position = [x, y]`` and ``heading_deg = h``; an obstacle
is ``center = [x, y]``, ``rotation_deg = a`` (a number) and ``size = [xdim, ydim]``; they are
stored as in the paper format (z = 0, rotation about z, z size 0).
"""

from __future__ import annotations

import math
import os
import re
import tomllib
from dataclasses import fields as dc_fields
from typing import Any

from modarm._io import write_text_atomic
from modarm.errors import TaskFileError
from modarm.task import validate as v
from modarm.task.model import (
    Box,
    Catalog,
    JointModule,
    LinkModule,
    Task,
    TaskOptions,
    TaskPoint,
    WristModule,
)
from modarm.task.validate import Where

_HEADER_RE = re.compile(r"\s*(\[\[?)\s*([A-Za-z0-9_\-]+(?:\s*\.\s*[A-Za-z0-9_\-]+)*)\s*\]\]?"
                        r"\s*(?:#.*)?$")
_KEY_RE = re.compile(r"\s*([A-Za-z0-9_\-]+(?:\s*\.\s*[A-Za-z0-9_\-]+)*)\s*=")
_TOML_LINE_RE = re.compile(r"at line (\d+)")


class _Locator:
    """Best-effort map from a key path, e.g. ``("catalog", "joints", 2, "d")``, to its line.

    Scans table headers (``[a.b]``, ``[[a.b]]`` counting the array entries) and ``key =``
    lines; keys inside inline tables resolve to the line of their enclosing key.
    """

    def __init__(self, text: str):
        self.lines: dict[tuple, int] = {}
        self.n_lines = len(text.split("\n"))
        counts: dict[tuple, int] = {}
        current: tuple = ()
        for number, line in enumerate(text.split("\n"), start=1):
            m = _HEADER_RE.match(line)
            if m:
                path = tuple(p.strip() for p in m.group(2).split("."))
                if m.group(1) == "[[":
                    index = counts.get(path, 0)
                    counts[path] = index + 1
                    current = path + (index,)
                else:
                    current = path
                self.lines.setdefault(current, number)
                for k in range(1, len(path) + 1):  # [[a.b]] also defines a and the array a.b
                    self.lines.setdefault(path[:k], number)
                continue
            m = _KEY_RE.match(line)
            if m:
                key = tuple(p.strip() for p in m.group(1).split("."))
                self.lines.setdefault(current + key, number)

    def line(self, path: tuple) -> int | None:
        """The line of ``path`` or of its nearest located ancestor."""
        while path:
            if path in self.lines:
                return self.lines[path]
            path = path[:-1]
        return None

    def where(self, file: str, path: tuple, keys) -> Where:
        """A Where for the table at ``path`` with the lines of its ``keys``."""
        fields = {}
        for key in keys:
            line = self.lines.get(path + (key,))
            if line is not None:
                fields[key] = line
        return Where(file, self.line(path), fields)


def _table_name(path: tuple) -> str:
    parts = [p if isinstance(p, str) else f"[{p}]" for p in path]
    return ".".join(parts).replace(".[", "[") or "top level"


def _keys(table: Any, path: tuple, allowed: tuple[str, ...], required: tuple[str, ...],
          loc: _Locator, file: str) -> Where:
    """Check a table's keys (unknown and missing keys are errors); return its Where."""
    name = _table_name(path)
    if not isinstance(table, dict):
        raise TaskFileError(file, loc.line(path), f"a table [{name}]",
                            f"{type(table).__name__} {v.show(table)}")
    where = loc.where(file, path, table.keys())
    for key in table:
        if key not in allowed:
            where.fail(key, f"a key of [{name}] ({', '.join(allowed)})",
                       f"unknown key {key!r}")
    for key in required:
        if key not in table:
            where.fail(None, f"key {key!r} in [{name}]", "no such key")
    return where


def _type_name(value: Any) -> str:
    return {bool: "boolean", int: "integer", float: "float", str: "string", list: "array",
            dict: "table"}.get(type(value), type(value).__name__)


def _int(table: dict, key: str, where: Where) -> int:
    value = table[key]
    if isinstance(value, bool) or not isinstance(value, int):
        where.fail(key, f"{key}: an integer", f"{_type_name(value)} {v.show(value)}")
    return value


def _float(value: Any, where: Where, key: str, what: str | None = None) -> float:
    what = what or key
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        where.fail(key, f"{what}: a number", f"{_type_name(value)} {v.show(value)}")
    try:
        value = float(value)
    except OverflowError:  # an integer of hundreds of digits
        where.fail(key, f"{what}: a finite number", f"an integer of {len(str(value))} digits")
    if not math.isfinite(value):
        where.fail(key, f"{what}: a finite number", v.show(value))
    return value


def _vec(table: dict, key: str, n: int, where: Where) -> tuple[float, ...]:
    value = table[key]
    if not isinstance(value, list) or len(value) != n:
        where.fail(key, f"{key}: an array of {n} numbers", f"{_type_name(value)} "
                   f"{v.show(value)}")
    return tuple(_float(x, where, key) for x in value)


def _str(table: dict, key: str, where: Where) -> str:
    value = table[key]
    if not isinstance(value, str):
        where.fail(key, f"{key}: a string", f"{_type_name(value)} {v.show(value)}")
    return value


def _array_of_tables(data: dict, key: str, path: tuple, loc: _Locator, file: str,
                     kind: str) -> list:
    value = data.get(key, [])
    if not isinstance(value, list):
        raise TaskFileError(file, loc.line(path), f"an array of tables [[{_table_name(path)}]]",
                            f"{_type_name(value)} {v.show(value)}")
    most = v.MAX_ROWS[kind]
    if len(value) > most:
        raise TaskFileError(file, loc.line(path + (most,)),
                            f"at most {most:,} [[{_table_name(path)}]] entries ({kind}s)",
                            f"{len(value):,}")
    return value


#: The longest run of digits accepted in a TOML file (tomllib refuses integers longer
#: than Python's int conversion limit with a bare ValueError, without a line).
_LONG_DIGITS_RE = re.compile(r"[0-9][0-9_]{99,}")


def _long_number_line(text: str) -> tuple[int, int] | None:
    """(line, digits) of the first run of 100 or more digits in ``text``, if any."""
    for number, line in enumerate(text.split("\n"), start=1):
        m = _LONG_DIGITS_RE.search(line)
        if m:
            return number, len(m.group(0).replace("_", ""))
    return None


_LINK_KEYS = ("number", "length")
_JOINT_KEYS = ("number", "type", "l1", "d", "l2", "th_min_deg", "th_max_deg")
_WRIST_KEYS = ("number", "l1", "l2", "limits_deg")
_OPTION_KEYS = tuple(f.name for f in dc_fields(TaskOptions))


def parse_toml(text: str, source: str = "<string>") -> Task:
    """Parse the text of a TOML task file into a validated Task.

    Raises
    ------
    TaskFileError
        For TOML syntax errors (with tomllib's line), unknown or missing keys, values of the
        wrong type and every rule of :mod:`modarm.task.validate`.
    """
    text = text.removeprefix("\ufeff")  # a UTF-8 byte order mark is harmless
    file = source
    if not text.strip():
        raise TaskFileError(file, None, "a task file", "an empty file")
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        m = _TOML_LINE_RE.search(str(exc))
        line = int(m.group(1)) if m else len(text.rstrip("\n").split("\n"))
        message = re.sub(r"\s*\(at (line \d+, column \d+|end of document)\)", "", str(exc))
        raise TaskFileError(file, line, "valid TOML", message) from None
    except RecursionError:
        raise TaskFileError(file, None, "valid TOML", "values nested too deeply") from None
    except (ValueError, OverflowError) as exc:  # tomllib: an integer beyond int's digit limit
        found = _long_number_line(text)
        if found is None:
            raise TaskFileError(file, None, "valid TOML", v.show(str(exc), 80)) from None
        line, digits = found
        raise TaskFileError(file, line, "a number of a sensible size",
                            f"a number of {digits:,} digits") from None
    loc = _Locator(text)

    _keys(data, (), ("task", "catalog", "points", "obstacles", "options"),
          ("task", "catalog"), loc, file)
    task_t = data["task"]
    where = _keys(task_t, ("task",), ("dof", "dims", "mi_min"), ("dof", "dims", "mi_min"),
                  loc, file)
    dof = _int(task_t, "dof", where)
    v.check_dof(dof, where)
    dims = _int(task_t, "dims", where)
    v.check_dims(dims, where)
    mi_min = _float(task_t["mi_min"], where, "mi_min")
    v.check_mi_min(mi_min, where)

    cat_t = data["catalog"]
    if isinstance(cat_t, dict) and "modules" in cat_t:
        catalog = _module_catalog(cat_t, loc, file)
        return _finish(data, dof, dims, mi_min, catalog, loc, file, source)
    where = _keys(cat_t, ("catalog",), ("orientations", "links", "joints", "wrists"),
                  ("orientations",), loc, file)
    orientations = _int(cat_t, "orientations", where)
    v.check_orientations(orientations, where)

    links = []
    for i, t in enumerate(_array_of_tables(cat_t, "links", ("catalog", "links"), loc, file,
                                           "link")):
        where = _keys(t, ("catalog", "links", i), _LINK_KEYS, _LINK_KEYS, loc, file)
        link = LinkModule(_int(t, "number", where), _float(t["length"], where, "length"))
        v.check_link(link, where)
        links.append((link, where))
    v.check_unique(((m.number, w) for m, w in links), "link")

    joints = []
    for i, t in enumerate(_array_of_tables(cat_t, "joints", ("catalog", "joints"), loc, file,
                                           "joint")):
        where = _keys(t, ("catalog", "joints", i), _JOINT_KEYS, _JOINT_KEYS, loc, file)
        joint = JointModule(_int(t, "number", where), _int(t, "type", where),
                            *(_float(t[k], where, k) for k in _JOINT_KEYS[2:]))
        v.check_joint(joint, where)
        joints.append((joint, where))
    v.check_unique(((m.number, w) for m, w in joints), "joint")

    wrists = []
    for i, t in enumerate(_array_of_tables(cat_t, "wrists", ("catalog", "wrists"), loc, file,
                                           "wrist")):
        where = _keys(t, ("catalog", "wrists", i), _WRIST_KEYS, _WRIST_KEYS, loc, file)
        limits = t["limits_deg"]
        if (not isinstance(limits, list) or len(limits) != 3
                or any(not isinstance(r, list) or len(r) != 2 for r in limits)):
            where.fail("limits_deg", "limits_deg: three [min, max] pairs of numbers",
                       f"{_type_name(limits)} {v.show(limits)}")
        pairs = tuple((_float(lo, where, "limits_deg"), _float(hi, where, "limits_deg"))
                      for lo, hi in limits)
        wrist = WristModule(_int(t, "number", where), _float(t["l1"], where, "l1"),
                            _float(t["l2"], where, "l2"), pairs)
        v.check_wrist(wrist, where)
        wrists.append((wrist, where))
    v.check_unique(((m.number, w) for m, w in wrists), "wrist")
    catalog = Catalog(orientations, tuple(m for m, _ in links), tuple(m for m, _ in joints),
                      tuple(m for m, _ in wrists))
    return _finish(data, dof, dims, mi_min, catalog, loc, file, source)


#: keys of a module database catalog (``modules`` required)
_MODULE_CATALOG_KEYS = ("modules", "base", "end_effector", "max_modules", "symmetry")


def _module_catalog(cat_t: dict, loc: _Locator, file: str):
    """A :class:`~modarm.task.model.ModuleCatalog` from ``[catalog] modules = ...``; the
    path is relative to the task file's folder."""
    from modarm import limits as L
    from modarm.task.model import load_module_catalog

    where = _keys(cat_t, ("catalog",), _MODULE_CATALOG_KEYS, ("modules",), loc, file)
    name = _str(cat_t, "modules", where)
    folder = os.path.dirname(file) if file not in ("<string>", "") else ""
    path = os.path.normpath(os.path.join(folder, name)) if not os.path.isabs(name) else name
    try:
        found = os.path.isfile(path)
    except (OSError, ValueError):
        found = False
    if name and not found:  # a shipped database named as in the repository, or by name
        from modarm.data import shipped_file

        shipped = shipped_file(path) or shipped_file(name)
        if shipped is not None:
            path, found = str(shipped), True
    if not name or not found:
        where.fail("modules", "modules: a module database file (relative to the task file)",
                   f"{v.show(name, 80)}, which is not there ({path})")
    ids = {}
    for key in ("base", "end_effector"):
        if key in cat_t:
            ids[key] = _str(cat_t, key, where)
    max_modules = None
    if "max_modules" in cat_t:
        max_modules = _int(cat_t, "max_modules", where)
        if not 2 <= max_modules <= 10_000:
            where.fail("max_modules", "max_modules: an integer from 2 to 10,000",
                       v.show(max_modules))
    symmetry = {}
    if "symmetry" in cat_t:
        table = cat_t["symmetry"]
        if not isinstance(table, dict):
            where.fail("symmetry", "symmetry: a table of connector type = R",
                       f"{_type_name(table)} {v.show(table)}")
        for ctype, r in table.items():
            if isinstance(r, bool) or not isinstance(r, int) or not 1 <= r <= L.MAX_ORIENTATIONS:
                where.fail("symmetry", f"symmetry.{ctype}: an integer R from 1 to "
                                       f"{L.MAX_ORIENTATIONS:,}", v.show(r))
            symmetry[str(ctype)] = r
    catalog = load_module_catalog(path, base=ids.get("base"),
                                  end_effector=ids.get("end_effector"), symmetry=symmetry,
                                  max_modules=max_modules)
    db = catalog.db
    for key, kind, members in (("base", "a base", db.bases),
                               ("end_effector", "an end effector", db.end_effectors)):
        want = ids.get(key)
        if want is not None and want not in {m.id for m in members}:
            got = (f"{v.show(want)}, which is not in {path}" if want not in db
                   else f"{v.show(want)}, which is not {kind}")
            where.fail(key, f"{key}: the ID of {kind} module of the database", got)
    return catalog


def _finish(data, dof, dims, mi_min, catalog, loc, file, source) -> Task:
    """The points, obstacles and options of a TOML task, and the Task."""
    points = []
    keys = ("position", "rotation_deg") if dims == 3 else ("position", "heading_deg")
    for i, t in enumerate(_array_of_tables(data, "points", ("points",), loc, file,
                                           "task point")):
        where = _keys(t, ("points", i), keys, keys, loc, file)
        if dims == 3:
            point = TaskPoint(_vec(t, "position", 3, where), _vec(t, "rotation_deg", 3, where))
        else:
            x, y = _vec(t, "position", 2, where)
            point = TaskPoint((x, y, 0.0), (0.0, 0.0, _float(t["heading_deg"], where,
                                                             "heading_deg")))
        v.check_point(point, dims, where)
        points.append(point)

    obstacles = []
    keys = ("center", "rotation_deg", "size")
    for i, t in enumerate(_array_of_tables(data, "obstacles", ("obstacles",), loc, file,
                                           "obstacle")):
        where = _keys(t, ("obstacles", i), keys, keys, loc, file)
        if dims == 3:
            box = Box(_vec(t, "center", 3, where), _vec(t, "rotation_deg", 3, where),
                      _vec(t, "size", 3, where))
        else:
            x, y = _vec(t, "center", 2, where)
            sx, sy = _vec(t, "size", 2, where)
            box = Box((x, y, 0.0), (0.0, 0.0, _float(t["rotation_deg"], where,
                                                     "rotation_deg")), (sx, sy, 0.0))
        v.check_box(box, dims, where)
        obstacles.append(box)

    options = _parse_options(data.get("options", {}), dof, loc, file)
    task = Task(dof=dof, dims=dims, catalog=catalog, mi_min=mi_min, points=tuple(points),
                obstacles=tuple(obstacles), options=options, source=source)
    v.check_scale(task, _options_where(data.get("options", {}), loc, file))
    return task


def _options_where(t: dict, loc: _Locator, file: str) -> Where:
    return loc.where(file, ("options",), t.keys()) if isinstance(t, dict) else Where(file)


def _parse_options(t: Any, dof: int, loc: _Locator, file: str) -> TaskOptions:
    where = _keys(t, ("options",), _OPTION_KEYS, (), loc, file)
    kwargs: dict[str, Any] = {}
    for key in ("tolerance_position", "tolerance_angle_deg", "characteristic_length",
                "link_radius", "payload_mass", "fault_tolerance_margin"):
        if key in t:
            kwargs[key] = _float(t[key], where, key)
    if "base_pose" in t:
        kwargs["base_pose"] = _vec(t, "base_pose", 6, where)
    if "payload_com" in t:
        kwargs["payload_com"] = _vec(t, "payload_com", 3, where)
    if "first_joint_vertical" in t:
        if not isinstance(t["first_joint_vertical"], bool):
            value = t["first_joint_vertical"]
            where.fail("first_joint_vertical", "first_joint_vertical: true or false",
                       f"{_type_name(value)} {v.show(value)}")
        kwargs["first_joint_vertical"] = t["first_joint_vertical"]
    for key in ("isotropy_measure", "fault_tolerance_mode", "search"):
        if key in t:
            kwargs[key] = _str(t, key, where)
    if "fault_tolerance" in t:
        kwargs["fault_tolerance"] = _int(t, "fault_tolerance", where)
    options = TaskOptions(**kwargs)
    v.check_options(options, dof, where)
    return options


def read_toml(path: str | os.PathLike) -> Task:
    """Read a TOML task file; see :func:`parse_toml`."""
    file = os.fspath(path)
    return parse_toml(v.read_text(file), file)


# --------------------------------------------------------------------------- writer

def _f(x: float) -> str:
    """A TOML float that reads back exactly (repr of a finite float)."""
    return repr(float(x))


def _s(text: str) -> str:
    """A TOML basic string."""
    out = []
    for c in text:
        if c in '"\\':
            out.append("\\" + c)
        elif ord(c) < 0x20 or ord(c) == 0x7F:
            out.append(f"\\u{ord(c):04x}")
        else:
            out.append(c)
    return '"' + "".join(out) + '"'


def _arr(values) -> str:
    return "[" + ", ".join(_f(x) for x in values) + "]"


def _module_catalog_lines(cat, folder) -> list[str]:
    path = cat.file
    if folder is not None:
        try:
            path = os.path.relpath(os.path.abspath(path), os.path.abspath(folder))
        except ValueError:  # another drive
            path = os.path.abspath(path)
    out = ["[catalog]", f"modules = {_s(path)}  # a module database, relative to this file"]
    for key in ("base", "end_effector"):
        if getattr(cat, key) is not None:
            out.append(f"{key} = {_s(getattr(cat, key))}")
    if cat.max_modules is not None:
        out.append(f"max_modules = {int(cat.max_modules)}")
    if cat.symmetry:
        items = ", ".join(f"{_s(t)} = {int(r)}" for t, r in cat.symmetry)
        out.append(f"symmetry = {{ {items} }}  # mounting orientations per connector type")
    return out


def format_toml(task: Task, folder=None) -> str:
    """The TOML text of a task (every option written out); :func:`parse_toml` reads it back
    to an equal Task. A module database's path is written relative to ``folder`` (the
    folder of the file written; default: as the task holds it)."""
    v.validate_task(task)
    cat = task.catalog
    o = task.options
    out = ["# modarm task file (TOML). Lengths in the task's length unit, angles in degrees.",
           "# Rotations (Xrot, Yrot, Zrot) are fixed-axis: R = Rz(Zrot) Ry(Yrot) Rx(Xrot).",
           "", "[task]", f"dof = {task.dof}", f"dims = {task.dims}",
           f"mi_min = {_f(task.mi_min)}  # minimum measure of isotropy", ""]
    if task.uses_module_db:
        out += _module_catalog_lines(cat, folder)
    else:
        out += ["[catalog]",
                f"orientations = {cat.orientations}  # relative orientations k * 360/R degrees"]
    for m in getattr(cat, "links", ()):
        out += ["", "[[catalog.links]]", f"number = {m.number}", f"length = {_f(m.length)}"]
    for m in getattr(cat, "joints", ()):
        out += ["", "[[catalog.joints]]", f"number = {m.number}",
                f"type = {m.type}  # 0 roll, 1 turret, 2 elbow-out, 3 pivot",
                f"l1 = {_f(m.l1)}", f"d = {_f(m.d)}", f"l2 = {_f(m.l2)}",
                f"th_min_deg = {_f(m.th_min_deg)}", f"th_max_deg = {_f(m.th_max_deg)}"]
    for m in getattr(cat, "wrists", ()):
        limits = ", ".join(_arr(pair) for pair in m.limits_deg)
        out += ["", "[[catalog.wrists]]", f"number = {m.number}", f"l1 = {_f(m.l1)}",
                f"l2 = {_f(m.l2)}", f"limits_deg = [{limits}]"]
    for p in task.points:
        if task.dims == 3:
            out += ["", "[[points]]", f"position = {_arr(p.position)}",
                    f"rotation_deg = {_arr(p.rotation_deg)}"]
        else:
            out += ["", "[[points]]", f"position = {_arr(p.position[:2])}",
                    f"heading_deg = {_f(p.rotation_deg[2])}"]
    for b in task.obstacles:
        if task.dims == 3:
            out += ["", "[[obstacles]]", f"center = {_arr(b.center)}",
                    f"rotation_deg = {_arr(b.rotation_deg)}",
                    f"size = {_arr(b.size)}  # full side lengths"]
        else:
            out += ["", "[[obstacles]]", f"center = {_arr(b.center[:2])}",
                    f"rotation_deg = {_f(b.rotation_deg[2])}",
                    f"size = {_arr(b.size[:2])}  # full side lengths"]
    out += ["", "[options]",
            f"tolerance_position = {_f(o.tolerance_position)}",
            f"tolerance_angle_deg = {_f(o.tolerance_angle_deg)}",
            (f"characteristic_length = {_f(o.characteristic_length)}"
             "  # divides the Jacobian's position rows"),
            f"link_radius = {_f(o.link_radius)}",
            f"base_pose = {_arr(o.base_pose)}  # x y z Xrot Yrot Zrot",
            (f"first_joint_vertical = {'true' if o.first_joint_vertical else 'false'}"
             "  # first joint module of type 0 or 1"),
            f"isotropy_measure = {_s(o.isotropy_measure)}  # or \"sigma_ratio\"",
            f"fault_tolerance = {o.fault_tolerance}  # order k (0: none)",
            f"fault_tolerance_mode = {_s(o.fault_tolerance_mode)}  # \"general\" or \"task\"",
            (f"fault_tolerance_margin = {_f(o.fault_tolerance_margin)}"
             "  # sigma_min asked after a failure (0: none)"),
            f"payload_mass = {_f(o.payload_mass)}  # kg at the tool (0: none)",
            f"payload_com = {_arr(o.payload_com)}  # its centre of mass in the tool frame"]
    if o.search != "default":
        out.append(f"search = {_s(o.search)}  # design search profile")
    return "\n".join(out) + "\n"


def write_toml(task: Task, path: str | os.PathLike) -> None:
    """Write a task as TOML (atomically); see :func:`format_toml` (a module database's path
    is written relative to the file's folder)."""
    write_text_atomic(path, format_toml(task, os.path.dirname(os.fspath(path)) or "."))


def looks_like_toml(text: str) -> bool:
    """True when the first data line is a table header or a ``key = value`` line."""
    for line in text.split("\n"):
        data = line.split("#", 1)[0].strip()
        if data:
            return data.startswith("[") or bool(_KEY_RE.match(data) and
                                                 re.match(r"[A-Za-z_]", data))
    return False


__all__ = ["format_toml", "looks_like_toml", "parse_toml", "read_toml", "write_toml"]
