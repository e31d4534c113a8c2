"""Read and write CoBRA/timor module databases (``{"modules": [...]}`` JSON).

The format (as timor-python writes and reads it)::

    {"modules": [
      {"header": {"ID": "J2", "name": "Revolute Joint", ...},
       "bodies": [{"ID": "J2_proximal", "mass": 0.4, "r_com": [3], "inertia": [[3x3]],
                   "connectors": [{"ID": "...", "pose": [[4x4]], "gender": "m|f|h",
                                   "type": "default", "size": [0.08]}],
                   "collision": [{"type": "box|cylinder|sphere|capsule|mesh|empty",
                                  "parameters": {...}, "pose": [[4x4]]}],
                   "visual": [...]}],
       "joints": [{"ID": "...", "parent": BODY, "child": BODY, "type": "revolute|prismatic|fixed",
                   "passive": false, "poseParent": [[4x4]], "poseChild": [[4x4]],
                   "limits": {"positionLower": ..., "positionUpper": ..., "velocity": ...,
                              "acceleration": ..., "peakTorque": ...},
                   "gearRatio": ..., "motorInertia": ..., "frictionCoulomb": ...,
                   "frictionViscous": ...}]}],
     ...other top-level settings (kept)}

Numbers may be ``Infinity`` (timor writes unbounded limits so). Mesh files are relative to
the DB's folder (a ``package://`` prefix is dropped); a missing mesh file does not stop
loading (:meth:`ModuleDB.missing_files` lists them). Header keys other than ``ID`` and
``name`` and top-level keys other than ``modules`` are kept as they are; any other unknown key
is an error (a misspelt ``positionLower`` must not silently mean "no limit").

**Symmetry (a modarm extension).** CoBRA has no mounting-orientation variable: a kit writes
rotated copies of a connector instead. ``read_db(..., symmetry={"schunk": 4})`` gives every
connector of a type R mounting orientations ``360/R`` degrees apart; the table is kept in the
DB value and is not written into the JSON (:func:`write_db` refuses symmetries that are not
such a table, so nothing is lost silently).

Every problem raises :class:`ModuleDBError` with one line ``FILE: JSON.path: message``.
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Mapping
from pathlib import Path

from modarm.modules._errors import FieldError, ModuleDBError
from modarm.modules.model import (
    GEOMETRY_PARAMS,
    Body,
    Connector,
    Geometry,
    Joint,
    Module,
    ModuleDB,
    ModuleHeader,
    _show,
    json_text,
)

_MODULE_KEYS = ({"header", "bodies"}, {"joints"})
_BODY_KEYS = ({"ID"}, {"mass", "r_com", "inertia", "connectors", "collision", "visual"})
_CONNECTOR_KEYS = ({"ID", "pose", "gender", "type"}, {"size"})
_JOINT_KEYS = ({"ID", "type", "parent", "child", "poseParent", "poseChild"},
               {"passive", "limits", "gearRatio", "motorInertia", "frictionCoulomb",
                "frictionViscous"})
_LIMIT_KEYS = (set(), {"positionLower", "positionUpper", "velocity", "acceleration",
                       "peakTorque"})
_GEOMETRY_KEYS = ({"type"}, {"parameters", "pose"})


class _Reader:
    """Reads one JSON document; knows the file (for messages) and the folder (for meshes)."""

    def __init__(self, file: str, folder: Path | None, symmetry: dict[str, int]):
        self.file = file
        self.folder = folder
        self.symmetry = symmetry

    def fail(self, path: str, message: str):
        raise ModuleDBError(self.file, path, message)

    def obj(self, value, path: str, keys: tuple[set, set]) -> dict:
        if not isinstance(value, dict):
            self.fail(path, f"expected a JSON object, got {_show(value)}")
        required, optional = keys
        for k in value:
            if k not in required and k not in optional:
                known = ", ".join(sorted(required | optional))
                self.fail(f"{path}.{k}" if path else k,
                          f"unknown key (expected one of {known})")
        for k in sorted(required):
            if k not in value:
                self.fail(path, f"missing key {k!r}")
        return value

    def list(self, value, path: str) -> list:
        if not isinstance(value, list):
            self.fail(path, f"expected a list, got {_show(value)}")
        return value

    def build(self, cls, where: str, **kw):
        try:
            return cls(**kw)
        except FieldError as e:
            self.fail(f"{where}.{e.field}" if where else e.field, e.message)

    # -- documents -------------------------------------------------------------------------
    def db(self, data) -> ModuleDB:
        if not isinstance(data, dict):
            self.fail("", f'expected a JSON object {{"modules": [...]}}, got {_show(data)}')
        if "modules" not in data:
            self.fail("", "missing key 'modules'")
        modules = [self.module(m, f"modules[{i}]")
                   for i, m in enumerate(self.list(data["modules"], "modules"))]
        if not modules:
            self.fail("modules", "expected at least one module, got none")
        extra = [(k, json_text(v)) for k, v in data.items() if k != "modules"]
        try:
            return ModuleDB(tuple(modules), symmetry=tuple(sorted(self.symmetry.items())),
                            extra=extra, source=self.file)
        except ModuleDBError as e:
            raise ModuleDBError(self.file, e.path, e.message) from None

    def module(self, d, p) -> Module:
        d = self.obj(d, p, _MODULE_KEYS)
        h = d["header"]
        if not isinstance(h, dict):
            self.fail(f"{p}.header", f"expected a JSON object, got {_show(h)}")
        if "ID" not in h:
            self.fail(f"{p}.header", "missing key 'ID'")
        header = self.build(ModuleHeader, f"{p}.header", id=h["ID"], name=h.get("name", ""),
                            extra=[(k, json_text(v)) for k, v in h.items()
                                   if k not in ("ID", "name")])
        bodies = [self.body(b, f"{p}.bodies[{i}]")
                  for i, b in enumerate(self.list(d["bodies"], f"{p}.bodies"))]
        joints = [self.joint(j, f"{p}.joints[{i}]")
                  for i, j in enumerate(self.list(d.get("joints", []), f"{p}.joints"))]
        return self.build(Module, p, header=header, bodies=bodies, joints=joints)

    def body(self, d, p) -> Body:
        d = self.obj(d, p, _BODY_KEYS)
        connectors = [self.connector(c, f"{p}.connectors[{i}]")
                      for i, c in enumerate(self.list(d.get("connectors", []), f"{p}.connectors"))]
        geoms = {key: tuple(self.geometry(g, f"{p}.{key}[{i}]")
                            for i, g in enumerate(self.list(d.get(key, []), f"{p}.{key}")))
                 for key in ("collision", "visual")}
        return self.build(Body, p, id=d["ID"], mass=d.get("mass", 0.0), r_com=d.get("r_com"),
                          inertia=d.get("inertia"), connectors=tuple(connectors), **geoms)

    def connector(self, d, p) -> Connector:
        d = self.obj(d, p, _CONNECTOR_KEYS)
        t = d["type"]
        return self.build(Connector, p, id=d["ID"], pose=d["pose"], gender=d["gender"], type=t,
                          size=d.get("size", ()),
                          symmetry=self.symmetry.get(t, 1) if isinstance(t, str) else 1)

    def joint(self, d, p) -> Joint:
        d = self.obj(d, p, _JOINT_KEYS)
        lim = self.obj(d.get("limits", {}), f"{p}.limits", _LIMIT_KEYS)
        kw = {"q_min": lim.get("positionLower", -math.inf),
              "q_max": lim.get("positionUpper", math.inf),
              "velocity": lim.get("velocity", math.inf),
              "acceleration": lim.get("acceleration", math.inf),
              "peak_torque": lim.get("peakTorque", math.inf)}
        for key, name in (("gear_ratio", "gearRatio"), ("motor_inertia", "motorInertia"),
                          ("friction_coulomb", "frictionCoulomb"),
                          ("friction_viscous", "frictionViscous"), ("passive", "passive")):
            if name in d:
                kw[key] = d[name]
        return self.build(Joint, p, id=d["ID"], type=d["type"], parent=d["parent"],
                          child=d["child"], pose_parent=d["poseParent"],
                          pose_child=d["poseChild"], **kw)

    def geometry(self, d, p) -> Geometry:
        d = self.obj(d, p, _GEOMETRY_KEYS)
        t = d["type"]
        if not isinstance(t, str) or t not in GEOMETRY_PARAMS:
            self.fail(f"{p}.type", f"expected one of {', '.join(GEOMETRY_PARAMS)}, got {_show(t)}")
        names = GEOMETRY_PARAMS[t]
        params = d.get("parameters", {})
        if not isinstance(params, dict):
            self.fail(f"{p}.parameters", f"expected a JSON object, got {_show(params)}")
        for k in params:
            if k not in names:
                self.fail(f"{p}.parameters.{k}",
                          f"unknown parameter of a {t} (expected {', '.join(names) or 'none'})")
        if t == "mesh":
            if "file" not in params:
                self.fail(f"{p}.parameters", "missing key 'file'")
            file = params["file"]
            path = ""
            if isinstance(file, str) and file:
                rel = file.removeprefix("package://")
                base = self.folder if self.folder is not None else Path(".")
                path = os.path.abspath(str(base / rel))
            return self.build(Geometry, p, type=t, pose=d.get("pose"), file=file,
                              scale=params.get("scale"), path=path)
        for k in names:
            if k not in params:
                self.fail(f"{p}.parameters", f"missing key {k!r}")
        return self.build(Geometry, p, type=t, pose=d.get("pose"),
                          size=tuple(params[k] for k in names))


def _no_duplicate_keys(pairs):
    out = {}
    for k, v in pairs:
        if k in out:
            raise ValueError(f"duplicate key {k!r} in a JSON object")
        out[k] = v
    return out


def _symmetry_table(symmetry, file) -> dict[str, int]:
    if symmetry is None:
        return {}
    if not isinstance(symmetry, Mapping):
        raise ModuleDBError(file, "symmetry", f"expected a table connector type -> R, got "
                                              f"{_show(symmetry)}")
    out = {}
    for t, r in symmetry.items():
        if (not isinstance(t, str) or isinstance(r, bool) or not isinstance(r, int)
                or r < 1):
            raise ModuleDBError(file, f"symmetry[{t!r}]",
                                f"expected an integer R >= 1 for a connector type, got {_show(r)}")
        out[t] = int(r)
    return out


def db_from_json(data, *, source: str = "<memory>", folder=None, symmetry=None,
                 require_chain: bool = False) -> ModuleDB:
    """A :class:`ModuleDB` from parsed JSON (see :func:`read_db`)."""
    table = _symmetry_table(symmetry, source)
    folder = Path(folder) if folder is not None else None
    db = _Reader(source, folder, table).db(data)
    if require_chain:
        from modarm.modules.chain import assembly_problem

        problem = assembly_problem(db)
        if problem:
            raise ModuleDBError(source, "modules", problem)
    return db


def read_db(path, *, symmetry: Mapping[str, int] | None = None,
            require_chain: bool = True) -> ModuleDB:
    """Read a CoBRA/timor module database.

    Parameters
    ----------
    path : str or Path
        The ``modules.json`` file; mesh files are resolved against its folder.
    symmetry : mapping of str to int, optional
        Mounting orientations R per connector type (the modarm extension; default 1).
    require_chain : bool
        Also check that at least one chain (a base, modules, an end effector) can be
        assembled from the catalog, and fail with the reason otherwise.

    Raises
    ------
    ModuleDBError
        One line ``FILE: JSON.path: message`` for any problem.
    """
    file = str(path)
    try:
        with open(path, encoding="utf-8") as f:
            text = f.read()
    except OSError as e:
        raise ModuleDBError(file, "", f"cannot read the file ({e.strerror})") from None
    except UnicodeDecodeError:
        raise ModuleDBError(file, "", "expected UTF-8 JSON text, got undecodable bytes") from None
    try:
        data = json.loads(text, object_pairs_hook=_no_duplicate_keys)
    except json.JSONDecodeError as e:
        raise ModuleDBError(f"{file}:{e.lineno}", "", f"expected JSON, got a syntax error "
                                                      f"({e.msg}, column {e.colno})") from None
    except ValueError as e:  # a duplicate key
        raise ModuleDBError(file, "", f"expected unique keys, got a {e}") from None
    return db_from_json(data, source=file, folder=Path(path).parent, symmetry=symmetry,
                        require_chain=require_chain)


# -- writing ---------------------------------------------------------------------------------
def _pose(T) -> list:
    return [[float(x) for x in row] for row in T]


def _geometry_json(g: Geometry) -> dict:
    if g.type == "mesh":
        params = {"file": g.file, "scale": [float(s) for s in g.scale]}
    else:
        params = dict(zip(GEOMETRY_PARAMS[g.type], g.size))
    return {"type": g.type, "parameters": params, "pose": _pose(g.pose)}


def _connector_json(c: Connector) -> dict:
    return {"ID": c.id, "pose": _pose(c.pose), "gender": c.gender, "type": c.type,
            "size": list(c.size)}


def _body_json(b: Body) -> dict:
    d = {"ID": b.id, "mass": b.mass, "inertia": _pose(b.inertia),
         "r_com": [float(x) for x in b.r_com],
         "connectors": [_connector_json(c) for c in b.connectors],
         "collision": [_geometry_json(g) for g in b.collision]}
    if b.visual:
        d["visual"] = [_geometry_json(g) for g in b.visual]
    return d


def _joint_json(j: Joint) -> dict:
    return {"ID": j.id, "parent": j.parent, "child": j.child, "type": j.type,
            "passive": j.passive, "poseParent": _pose(j.pose_parent),
            "poseChild": _pose(j.pose_child),
            "limits": {"positionLower": j.q_min, "positionUpper": j.q_max,
                       "peakTorque": j.peak_torque, "velocity": j.velocity,
                       "acceleration": j.acceleration},
            "gearRatio": j.gear_ratio, "motorInertia": j.motor_inertia,
            "frictionCoulomb": j.friction_coulomb, "frictionViscous": j.friction_viscous}


def db_to_json(db: ModuleDB) -> dict:
    """The DB as CoBRA/timor JSON data (``{"modules": [...]}`` plus the kept top-level keys).

    Raises
    ------
    ModuleDBError
        If a connector's symmetry is not the DB's per-type table (CoBRA cannot hold it:
        write rotated copies of the connector instead).
    """
    table = dict(db.symmetry)
    modules = []
    for mi, m in enumerate(db.modules):
        for bi, b in enumerate(m.bodies):
            for ci, c in enumerate(b.connectors):
                if c.symmetry != table.get(c.type, 1):
                    raise ModuleDBError(
                        db.source, f"modules[{mi}].bodies[{bi}].connectors[{ci}]",
                        f"connector {c.id!r} has {c.symmetry} mounting orientations, which "
                        "CoBRA JSON cannot hold: write rotated copies of it (R = 1 each)")
        header = {"ID": m.header.id, "name": m.header.name}
        header.update((k, json.loads(v)) for k, v in m.header.extra)
        modules.append({"header": header, "bodies": [_body_json(b) for b in m.bodies],
                        "joints": [_joint_json(j) for j in m.joints]})
    data = {"modules": modules}
    data.update((k, json.loads(v)) for k, v in db.extra)
    return data


def write_db(db: ModuleDB, path) -> Path:
    """Write the DB as a CoBRA/timor ``modules.json`` (atomically); returns the path.

    ``read_db(path, symmetry=dict(db.symmetry)) == db`` (mesh file names are written as the
    DB holds them, relative to its folder: copy the mesh files along if you move it).
    """
    from modarm._io import write_text_atomic

    text = json.dumps(db_to_json(db), indent=2, allow_nan=True) + "\n"
    return write_text_atomic(path, text)


#: the module sets shipped with modarm (copied from timor-python, MIT licence)
SAMPLE_SETS = ("geometric_primitive_modules", "IMPROV")


def sample_db_path(name: str) -> Path:
    """Path of a shipped sample set's ``modules.json`` (``"IMPROV"``,
    ``"geometric_primitive_modules"``)."""
    from importlib import resources

    if name not in SAMPLE_SETS:
        raise ModuleDBError(name, "", f"expected one of the sample sets {', '.join(SAMPLE_SETS)}")
    return Path(str(resources.files("modarm.data") / "modules" / name / "modules.json"))
