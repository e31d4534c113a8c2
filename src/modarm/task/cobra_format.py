"""CoBRA task files (TUM's benchmark of modular robot tasks, as timor-python 1.1.1 reads them).

:func:`read_cobra` turns a task JSON into a :class:`~modarm.task.model.Task`;
:func:`write_cobra` writes one back. The format::

    {"header": {"ID": "simple/PTP_1", "timeStepSize": 0.01, "gravity": [0, 0, -9.81], ...},
     "frames": {"table": {"parent": "world", "transformation": [[4x4]]}},
     "obstacles": [{"ID": "1", "name": ..., "collision": [{"type": "box", "parameters":
                    {"x": .., "y": .., "z": ..}, "pose": [[4x4]]}, ...], "visual": [...]}],
     "constraints": [{"type": "joint", "parts": ["q", "dq", "tau"]}, {"type": "basePlacement",
                      "pose": TOLERATED_POSE}, {"type": "allGoalsFulfilledInOrder", "order": [..]},
                     {"type": "selfCollisionFree"}, {"type": "collisionFree"},
                     {"type": "allGoalsFulfilled"}],
     "goals": [{"ID": "1", "type": "at" | "reach", "goalPose": TOLERATED_POSE}, ...]}

    TOLERATED_POSE = {"nominal": [[4x4]], "nominalParent": FRAME,
                      "toleranceProjection": ["r_sph", "Theta_R"],
                      "tolerance": [[0, 0.01], [0, 0.1]], "toleranceFrame": ["nominal", "world"]}

**What becomes what.** ``at`` and ``reach`` goals are task points, each with its own tolerance
(:mod:`modarm.task.tolerance`, exact: every projection with its bounds and frame); a goal
without tolerance lists accepts any pose. Box, cylinder, sphere and mesh geometries (and
modarm's capsule) are obstacles. ``basePlacement`` gives the base pose, exactly, and its
tolerance (the base-pose design variable; no tolerance lists: any placement). ``joint`` (its
parts), ``collisionFree``, ``selfCollisionFree``, ``allGoalsFulfilled`` are
:class:`~modarm.task.model.Requirements`, ``allGoalsFulfilledInOrder`` the goal order;
``frames`` and ``nominalParent`` are resolved. Joint position limits come from the modules.

**Refused**, one line naming the file and the JSON path (:class:`CobraTaskError`, exit 2):
what modarm cannot represent (``follow``, ``pick``, ``place`` goals, ``endEffector`` and
``goalsBySameRobot`` constraints, goal-level constraints, ``objects``) and bad input (missing
or unknown keys, wrong types and shapes, poses that are not rigid transforms, inverted or
out-of-range tolerance bounds, unknown goal, constraint or geometry types, unknown frames,
duplicate IDs).

**Notes** (returned in ``Task.notes``; the command line prints them on stderr, one line each):
dropped goals (``pause``, ``returnTo``), the goal order (not checked by the design: postures
are found point by point; an exported trajectory follows it). Joint ``tau`` limits and
self-collision are requirements of the design (:mod:`modarm.design.bodies`) and of exported
trajectories; ``dq``/``ddq`` limits bound the exported trajectories.

**What CoBRA cannot hold**: the catalog, the DOF, ``mi_min``, the dimension and modarm's
options. A task read from CoBRA alone gets DOF 6, ``mi_min`` 0, 3-D, ``TaskOptions`` with
``first_joint_vertical = False``, and the catalog given to :func:`read_cobra` (``modules``)
or none. :func:`write_cobra` writes these beside the task as ``<name>.modarm.json``
(``modarm.cobra-task/1``), and :func:`read_cobra` reads that file when it is there, so a paper
or TOML task written as CoBRA reads back equal. The CoBRA JSON itself stays loadable by timor.

**Round trips.** CoBRA -> Task -> CoBRA gives the file's values: what modarm interprets is
written from the Task; what it does not (authors, obstacle names, visual geometry, dropped
goals, key spellings) is kept in ``Task.cobra`` and written back. Canonical forms make a paper
task come back equal: a pose is kept as a 4x4 only where no short XYZ angles reproduce it bit
for bit; a point's tolerance ``r_sph in [0, tolerance_position]`` and ``Theta_R in [0,
tolerance_angle]`` is the task default (None); a goal ID equal to the point's position is
None; a base tolerance ``r_sph in [0, 0]``, ``Theta_R in [0, 0]`` is a fixed base (None).
"""

from __future__ import annotations

import copy
import dataclasses
import json
import math
import os
from pathlib import Path

import numpy as np

from modarm.errors import ModarmError, RequestError
from modarm.task.model import (
    GOAL_KINDS,
    SHAPES,
    Box,
    Capsule,
    Catalog,
    Cylinder,
    JointModule,
    LinkModule,
    Mesh,
    ModuleCatalog,
    NamedFrame,
    Requirements,
    Sphere,
    Task,
    TaskOptions,
    TaskPoint,
    WristModule,
    as_matrix4,
    matrix_array,
    pose_parts,
)
from modarm.task.tolerance import PROJECTION_NAMES, SPECIAL_FRAMES, PoseTolerance, ToleranceBound

#: schema of the settings file written beside a task (what CoBRA cannot hold)
SETTINGS_SCHEMA = "modarm.cobra-task/1"
#: tolerance of the rigid-transform check (as for module databases)
RIGID_TOL = 1e-6
#: the DOF, mi_min and dimension of a task read from CoBRA alone
COBRA_DOF, COBRA_MI_MIN = 6, 0.0
#: options of a task read from CoBRA alone (the paper's first-joint rule off)
COBRA_OPTIONS = TaskOptions(first_joint_vertical=False)
#: timor's defaults of the header fields modarm interprets
DEFAULT_TIME_STEP = 0.01
DEFAULT_GRAVITY = (0.0, 0.0, -9.81)

_HEADER_KEYS = ("ID", "taskID", "version", "taskName", "tags", "date", "timeStepSize", "gravity",
                "author", "email", "affiliation")
_TOP_KEYS = ("header", "obstacles", "goals", "constraints", "frames", "objects")
_POSE_KEYS = ("nominal", "nominalParent", "toleranceProjection", "tolerance", "toleranceFrame")
_GOAL_KEYS = {"at": ("ID", "type", "goalPose", "constraints"),
              "reach": ("ID", "type", "goalPose", "constraints")}
_GOAL_ALIASES = {"At": "at", "Reach": "reach", "ReturnTo": "returnTo"}
_DROPPED_GOALS = {"pause": "modarm's trajectories hold no pauses",
                  "returnTo": "modarm's trajectories do not return to earlier states"}
_UNSUPPORTED_GOALS = {"follow": "a Cartesian path to follow", "pick": "picking an object",
                      "place": "placing an object"}
_GEOMETRY_PARAMS = {"box": ("x", "y", "z"), "cylinder": ("r", "z"), "sphere": ("r",),
                    "capsule": ("r", "z"), "mesh": ("file", "scale")}
_JOINT_PARTS = ("q", "dq", "ddq", "tau")
_CONSTRAINT_TYPES = ("joint", "selfCollisionFree", "collisionFree", "allGoalsFulfilled",
                     "allGoalsFulfilledInOrder", "basePlacement", "alwaysTrue", "validAssembly",
                     "endEffector", "goalsBySameRobot")
_UNSUPPORTED_CONSTRAINTS = {"endEffector": "end-effector constraints",
                            "goalsBySameRobot": "goals shared between robots"}


class CobraTaskError(ModarmError, ValueError):
    """A CoBRA task file is malformed or holds what modarm cannot represent.

    The message is ``FILE: JSON.path: what is wrong``, e.g.
    ``PTP_x.json: goals[2].type: 'follow' is not supported (a Cartesian path to follow)``.
    """

    def __init__(self, file: str, path: str, message: str):
        self.file = str(file)
        self.path = path
        self.message = message
        where = f"{self.file}: {path}" if path else self.file
        super().__init__(f"{where}: {message}")


def _show(value) -> str:
    try:
        text = json.dumps(value, allow_nan=True)
    except (TypeError, ValueError):
        text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


def _is_number(x) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool)


def _no_duplicate_keys(pairs):
    out = {}
    for k, v in pairs:
        if k in out:
            raise ValueError(f"duplicate key {k!r} in a JSON object")
        out[k] = v
    return out


def rigid_problem(T: np.ndarray) -> str | None:
    """What keeps a 4x4 array from being a rigid transform, or None."""
    if not np.all(np.isfinite(T)):
        return "expected finite numbers"
    if not np.array_equal(T[3], [0.0, 0.0, 0.0, 1.0]):
        return f"expected the last row 0 0 0 1, got {T[3].tolist()}"
    R = T[:3, :3]
    err = float(np.abs(R.T @ R - np.eye(3)).max())
    if err > RIGID_TOL:
        return (f"expected an orthonormal rotation (to {RIGID_TOL:g}), got |R^T R - I| = "
                f"{err:.3g}")
    if np.linalg.det(R) < 0:
        return "expected a rotation, got a reflection (determinant -1)"
    return None


# ----------------------------------------------------------------------------- reading


class _Reader:
    """One task document: knows the file (messages) and the package folder (meshes)."""

    def __init__(self, file: str, package_dir: Path | None):
        self.file = file
        self.package_dir = package_dir
        self.notes: list[str] = []
        self.frames: dict[str, np.ndarray] = {"world": np.eye(4)}

    def fail(self, path: str, message: str):
        raise CobraTaskError(self.file, path, message)

    def note(self, path: str, message: str):
        self.notes.append(f"{self.file}: {path}: {message}" if path else f"{self.file}: {message}")

    def obj(self, value, path: str, allowed=None, required=()) -> dict:
        if not isinstance(value, dict):
            self.fail(path, f"expected a JSON object, got {_show(value)}")
        if allowed is not None:
            for k in value:
                if k not in allowed:
                    self.fail(f"{path}.{k}" if path else k,
                              f"unknown key (expected one of {', '.join(allowed)})")
        for k in required:
            if k not in value:
                self.fail(path, f"missing key {k!r}")
        return value

    def list(self, value, path: str) -> list:
        if not isinstance(value, list):
            self.fail(path, f"expected a list, got {_show(value)}")
        return value

    def string(self, value, path: str) -> str:
        if not isinstance(value, str) or not value:
            self.fail(path, f"expected a non-empty string, got {_show(value)}")
        return value

    def number(self, value, path: str, *, positive=False) -> float:
        if not _is_number(value) or not math.isfinite(float(value)):
            self.fail(path, f"expected a finite number, got {_show(value)}")
        v = float(value)
        if positive and not v > 0.0:
            self.fail(path, f"expected a number > 0, got {_show(value)}")
        return v

    def matrix(self, value, path: str) -> np.ndarray:
        ok = (isinstance(value, list) and len(value) == 4
              and all(isinstance(r, list) and len(r) == 4 and all(_is_number(x) for x in r)
                      for r in value))
        if not ok:
            self.fail(path, f"expected a 4x4 pose (4 rows of 4 numbers), got {_show(value)}")
        T = np.array(value, dtype=float)
        problem = rigid_problem(T)
        if problem:
            self.fail(path, problem)
        return T

    def frame_pose(self, name, path: str) -> np.ndarray:
        if not isinstance(name, str) or name not in self.frames:
            known = ", ".join(sorted(self.frames))
            self.fail(path, f"expected a frame of the task ({known}), got {_show(name)}")
        return self.frames[name]

    # -- document ----------------------------------------------------------------------
    def task(self, data) -> dict:
        d = self.obj(data, "", _TOP_KEYS, ("header", "obstacles"))
        meta: dict = {"keys": list(d)}
        out: dict = {}
        out.update(self.header(d["header"], meta))
        out["frames"] = self.frame_tree(d.get("frames", {}), meta)
        if "objects" in d:
            objs = self.list(d["objects"], "objects")
            if objs:
                self.fail("objects[0]", "task objects (things to pick and place) are not "
                                        "supported")
        out["obstacles"] = self.obstacles(d["obstacles"], meta)
        out.update(self.goals(d.get("goals", []), meta))
        out.update(self.constraints(d.get("constraints", []), meta, out["points"]))
        out["meta"] = meta
        return out

    def header(self, h, meta) -> dict:
        h = self.obj(h, "header", _HEADER_KEYS)
        if "ID" in h:
            task_id = self.string(h["ID"], "header.ID")
            meta["id_key"] = "ID"
        elif "taskID" in h:
            task_id = h["taskID"]
            if isinstance(task_id, bool) or not isinstance(task_id, (int, str)):
                self.fail("header.taskID", f"expected an integer task ID, got {_show(task_id)}")
            meta["id_key"] = "taskID"
        else:
            self.fail("header", "missing key 'ID' (or the older integer 'taskID')")
        if "ID" in h and "taskID" in h:
            self.fail("header.taskID", "expected either 'ID' or 'taskID', got both")
        dt = (self.number(h["timeStepSize"], "header.timeStepSize", positive=True)
              if "timeStepSize" in h else DEFAULT_TIME_STEP)
        if "gravity" in h:
            g = h["gravity"]
            if not (isinstance(g, list) and len(g) == 3 and all(_is_number(x) for x in g)):
                self.fail("header.gravity", f"expected 3 numbers, got {_show(g)}")
            gravity = tuple(self.number(x, f"header.gravity[{i}]") for i, x in enumerate(g))
        else:
            gravity = DEFAULT_GRAVITY
        for key in ("version", "taskName", "date"):
            if key in h and not isinstance(h[key], str):
                self.fail(f"header.{key}", f"expected a string, got {_show(h[key])}")
        for key in ("tags", "author", "email", "affiliation"):
            if key in h and not (isinstance(h[key], str) or (
                    isinstance(h[key], list) and all(isinstance(x, str) for x in h[key]))):
                self.fail(f"header.{key}", f"expected a list of strings, got {_show(h[key])}")
        meta["header"] = {k: v for k, v in h.items() if k not in ("ID", "taskID")}
        return {"task_id": task_id, "time_step": dt, "gravity": gravity}

    def frame_tree(self, value, meta) -> tuple[NamedFrame, ...]:
        f = self.obj(value, "frames")
        meta["frames_present"] = "frames" in meta["keys"]
        raw = {}
        for name, spec in f.items():
            p = f"frames.{name}"
            if name in SPECIAL_FRAMES or "." in name or not name:
                self.fail(p, "expected a frame name other than 'world' and 'nominal', without "
                             "a period")
            spec = self.obj(spec, p, ("parent", "transformation"), ("parent",))
            parent = self.string(spec["parent"], f"{p}.parent")
            T = (self.matrix(spec["transformation"], f"{p}.transformation")
                 if "transformation" in spec else np.eye(4))
            raw[name] = (parent, T, "transformation" in spec)
        pending = dict(raw)
        while pending:
            done = [n for n, (par, _, _) in pending.items() if par in self.frames]
            if not done:
                name = next(iter(pending))
                par = pending[name][0]
                if par in raw:
                    self.fail(f"frames.{name}.parent", f"the frames {', '.join(pending)} form "
                                                       "a cycle, not a tree")
                self.fail(f"frames.{name}.parent", f"no frame {par!r} (expected world or a "
                                                   "frame of the task)")
            for n in done:
                par, T, _ = pending.pop(n)
                self.frames[n] = self.frames[par] @ T
        meta["frame_has_transformation"] = {n: has for n, (_, _, has) in raw.items()}
        return tuple(NamedFrame(n, as_matrix4(T), par) for n, (par, T, _) in raw.items())

    # -- tolerated poses -----------------------------------------------------------------
    def tolerated_pose(self, d, path: str):
        """(nominal relative 4x4, parent name or None, PoseTolerance, pose meta)."""
        d = self.obj(d, path, _POSE_KEYS, ("nominal",))
        T = self.matrix(d["nominal"], f"{path}.nominal")
        parent = None
        if "nominalParent" in d:
            parent = self.string(d["nominalParent"], f"{path}.nominalParent")
            self.frame_pose(parent, f"{path}.nominalParent")
            if parent == "world":
                parent = None
        proj = d.get("toleranceProjection", [])
        tol = d.get("tolerance", [])
        n = len(self.list(proj, f"{path}.toleranceProjection"))
        self.list(tol, f"{path}.tolerance")
        frames = d.get("toleranceFrame", ["nominal"] * n)
        self.list(frames, f"{path}.toleranceFrame")
        if len(tol) != n:
            self.fail(f"{path}.tolerance", f"expected {n} [lo, hi] pairs, one per projection, "
                                           f"got {len(tol)}")
        if len(frames) != n:
            self.fail(f"{path}.toleranceFrame", f"expected {n} frames, one per projection, got "
                                                f"{len(frames)}")
        bounds = []
        for i, (p, b, f) in enumerate(zip(proj, tol, frames)):
            if not isinstance(p, str) or p not in PROJECTION_NAMES:
                self.fail(f"{path}.toleranceProjection[{i}]",
                          f"expected one of {', '.join(PROJECTION_NAMES)}, got {_show(p)}")
            if not (isinstance(b, list) and len(b) == 2 and all(_is_number(x) for x in b)):
                self.fail(f"{path}.tolerance[{i}]", f"expected [lo, hi], got {_show(b)}")
            if not isinstance(f, str) or (f not in SPECIAL_FRAMES and f not in self.frames):
                known = ", ".join(["nominal"] + sorted(self.frames))
                self.fail(f"{path}.toleranceFrame[{i}]",
                          f"expected a frame ({known}), got {_show(f)}")
            bound = ToleranceBound(p, float(b[0]), float(b[1]), f)
            problem = bound.problem()
            if problem:
                self.fail(f"{path}.tolerance[{i}]", problem)
            bounds.append(bound)
        meta = {"frames_written": "toleranceFrame" in d, "lists_written": "tolerance" in d,
                "parent_written": "nominalParent" in d,
                "parent_name": d.get("nominalParent")}
        return T, parent, PoseTolerance(tuple(bounds)), meta

    # -- obstacles -----------------------------------------------------------------------
    def geometry(self, g, path: str, keep: bool = True):
        g = self.obj(g, path, ("type", "parameters", "pose"), ("type",))
        t = g["type"]
        if t == "empty":
            return None
        if not isinstance(t, str) or t not in _GEOMETRY_PARAMS:
            self.fail(f"{path}.type", f"expected one of {', '.join(_GEOMETRY_PARAMS)}, got "
                                      f"{_show(t)}")
        names = _GEOMETRY_PARAMS[t]
        params = self.obj(g.get("parameters", {}), f"{path}.parameters", names,
                          names if t != "mesh" else ("file",))
        T = self.matrix(g["pose"], f"{path}.pose") if "pose" in g else np.eye(4)
        if t == "mesh":
            file = self.string(params["file"], f"{path}.parameters.file")
            scale = params.get("scale", 1.0)
            if _is_number(scale):
                s = (self.number(scale, f"{path}.parameters.scale"),) * 3
            elif isinstance(scale, list) and len(scale) == 3:
                s = tuple(self.number(x, f"{path}.parameters.scale[{i}]")
                          for i, x in enumerate(scale))
            else:
                self.fail(f"{path}.parameters.scale", f"expected a number or 3 numbers, got "
                                                      f"{_show(scale)}")
            if any(x == 0 for x in s):
                self.fail(f"{path}.parameters.scale", f"expected non-zero factors, got "
                                                      f"{_show(scale)}")
            rel = file.removeprefix("package://")
            base = self.package_dir if self.package_dir is not None else Path(".")
            return Mesh(as_matrix4(T), file, s, path=os.path.abspath(str(base / rel)))
        v = [self.number(params[k], f"{path}.parameters.{k}", positive=True) for k in names]
        if t == "box":
            center, rot, exact = pose_parts(T)
            return Box(center, rot, tuple(v), None if exact else as_matrix4(T))
        if t == "sphere":
            return Sphere(as_matrix4(T), v[0])
        cls = Cylinder if t == "cylinder" else Capsule
        return cls(as_matrix4(T), v[0], v[1])

    def obstacles(self, value, meta) -> tuple:
        shapes = []
        metas = []
        ids = {}
        for i, o in enumerate(self.list(value, "obstacles")):
            p = f"obstacles[{i}]"
            o = self.obj(o, p, None, ("ID", "collision"))
            oid = o["ID"]
            if isinstance(oid, bool) or not isinstance(oid, (str, int)) or oid == "":
                self.fail(f"{p}.ID", f"expected an ID, got {_show(oid)}")
            if str(oid) in ids:
                self.fail(f"{p}.ID", f"duplicate obstacle ID {str(oid)!r} (also "
                                     f"obstacles[{ids[str(oid)]}])")
            ids[str(oid)] = i
            if "name" in o and o["name"] is not None and not isinstance(o["name"], str):
                self.fail(f"{p}.name", f"expected a string, got {_show(o['name'])}")
            coll = o["collision"]
            as_list = isinstance(coll, list)
            items = coll if as_list else [coll]
            if as_list and not coll:
                self.fail(f"{p}.collision", "expected at least one geometry, got none")
            kinds = []
            for j, g in enumerate(items):
                gp = f"{p}.collision[{j}]" if as_list else f"{p}.collision"
                shape = self.geometry(g, gp)
                kinds.append(None if shape is None else shape.kind)
                if shape is not None:
                    shapes.append(shape)
            if "visual" in o:
                vis = o["visual"]
                for j, g in enumerate(vis if isinstance(vis, list) else [vis]):
                    self.geometry(g, f"{p}.visual[{j}]" if isinstance(vis, list)
                                  else f"{p}.visual")
            metas.append({"extra": {k: v for k, v in o.items() if k != "collision"},
                          "list": as_list, "kinds": kinds,
                          "raw": [copy.deepcopy(g) for g in items]})
        meta["obstacles"] = metas
        return tuple(shapes)

    # -- goals -----------------------------------------------------------------------------
    def goals(self, value, meta) -> dict:
        points = []
        metas = []
        ids: dict[str, int] = {}
        for i, g in enumerate(self.list(value, "goals")):
            p = f"goals[{i}]"
            g = self.obj(g, p, None, ("ID", "type"))
            gid = g["ID"]
            if isinstance(gid, bool) or not isinstance(gid, (str, int)) or gid == "":
                self.fail(f"{p}.ID", f"expected a goal ID, got {_show(gid)}")
            gid = str(gid)
            if gid in ids:
                self.fail(f"{p}.ID", f"duplicate goal ID {gid!r} (also goals[{ids[gid]}])")
            ids[gid] = i
            t = g["type"]
            if not isinstance(t, str):
                self.fail(f"{p}.type", f"expected a goal type, got {_show(t)}")
            t = _GOAL_ALIASES.get(t, t)
            if t in _UNSUPPORTED_GOALS:
                self.fail(f"{p}.type", f"{t!r} is not supported ({_UNSUPPORTED_GOALS[t]})")
            if t in _DROPPED_GOALS:
                self.note(p, f"the {t!r} goal {gid!r} is dropped: {_DROPPED_GOALS[t]}")
                metas.append({"raw": copy.deepcopy(g)})
                continue
            if t not in GOAL_KINDS:
                known = ", ".join(list(GOAL_KINDS) + list(_DROPPED_GOALS) + list(_UNSUPPORTED_GOALS))
                self.fail(f"{p}.type", f"unknown goal type {t!r} (expected one of {known})")
            self.obj(g, p, _GOAL_KEYS[t], ("goalPose",))
            cons = g.get("constraints", [])
            if self.list(cons, f"{p}.constraints"):
                self.fail(f"{p}.constraints[0]", "goal-level constraints are not supported")
            T, parent, tol, pmeta = self.tolerated_pose(g["goalPose"], f"{p}.goalPose")
            pp = self.frames[parent] if parent else None
            world = pp @ T if parent else T
            pos, rot, exact = pose_parts(world)
            if parent:
                matrix, ppose = as_matrix4(T), as_matrix4(pp)
            else:
                matrix, ppose = (None if exact else as_matrix4(T)), None
            points.append(TaskPoint(pos, rot, kind=t, id=gid, tolerance=tol, matrix=matrix,
                                    parent=parent, parent_pose=ppose))
            metas.append({"point": len(points) - 1, "pose": pmeta,
                          "type": g["type"], "constraints_written": "constraints" in g,
                          "id_int": isinstance(g["ID"], int)})
        meta["goals"] = metas
        meta["goal_ids"] = ids
        return {"points": tuple(points)}

    # -- constraints -------------------------------------------------------------------------
    def constraints(self, value, meta, points) -> dict:
        parts: list[str] = []
        flags = {"collision_free": False, "self_collision_free": False, "all_goals": False}
        order = None
        base = None
        metas = []
        goal_ids = meta["goal_ids"]
        for i, c in enumerate(self.list(value, "constraints")):
            p = f"constraints[{i}]"
            c = self.obj(c, p, None, ("type",))
            t = c["type"]
            if not isinstance(t, str) or t not in _CONSTRAINT_TYPES:
                self.fail(f"{p}.type", f"unknown constraint type {_show(t)} (expected one of "
                                       f"{', '.join(_CONSTRAINT_TYPES)})")
            if t in _UNSUPPORTED_CONSTRAINTS:
                self.fail(f"{p}.type", f"{t!r} is not supported ({_UNSUPPORTED_CONSTRAINTS[t]})")
            if t == "joint":
                self.obj(c, p, ("type", "parts"), ("parts",))
                raw = c["parts"]
                items = raw.split(",") if isinstance(raw, str) else raw
                if not isinstance(items, list) or not items:
                    self.fail(f"{p}.parts", f"expected a non-empty list of q, dq, ddq, tau, got "
                                            f"{_show(raw)}")
                for j, part in enumerate(items):
                    if not isinstance(part, str) or part.lower() not in _JOINT_PARTS:
                        self.fail(f"{p}.parts[{j}]", f"expected one of q, dq, ddq, tau, got "
                                                     f"{_show(part)}")
                    if part.lower() not in parts:
                        parts.append(part.lower())
                metas.append({"type": t, "raw": copy.deepcopy(c)})
            elif t in ("selfCollisionFree", "collisionFree", "allGoalsFulfilled", "alwaysTrue",
                       "validAssembly"):
                self.obj(c, p, ("type",))
                if t == "selfCollisionFree":
                    flags["self_collision_free"] = True
                elif t == "collisionFree":
                    flags["collision_free"] = True
                elif t == "allGoalsFulfilled":
                    flags["all_goals"] = True
                metas.append({"type": t, "raw": copy.deepcopy(c)})
            elif t == "allGoalsFulfilledInOrder":
                self.obj(c, p, ("type", "order"), ("order",))
                raw = self.list(c["order"], f"{p}.order")
                if order is not None:
                    self.fail(p, "expected one goal order, got a second")
                ids = []
                for j, g in enumerate(raw):
                    if isinstance(g, bool) or not isinstance(g, (str, int)) or str(g) not in goal_ids:
                        self.fail(f"{p}.order[{j}]", f"expected a goal ID of the task, got "
                                                     f"{_show(g)}")
                    if str(g) in ids:
                        self.fail(f"{p}.order[{j}]", f"goal {str(g)!r} appears twice")
                    ids.append(str(g))
                order = tuple(ids)
                self.note(p, f"the goal order {', '.join(order)} is not checked by the design "
                             "(postures are found point by point); exported trajectories "
                             "follow it")
                metas.append({"type": t, "ints": [isinstance(g, int) for g in raw]})
            elif t == "basePlacement":
                self.obj(c, p, ("type", "pose"), ("pose",))
                if base is not None:
                    self.fail(p, "expected one base placement, got a second")
                T, parent, tol, pmeta = self.tolerated_pose(c["pose"], f"{p}.pose")
                if parent:
                    pmeta["relative"] = as_matrix4(T)
                    T = self.frames[parent] @ T
                base = (T, tol, pmeta)
                metas.append({"type": t, "pose": pmeta})
        meta["constraints"] = metas
        req = Requirements(joint=tuple(x for x in _JOINT_PARTS if x in parts), **flags)
        if base is None:
            T, tol = np.eye(4), PoseTolerance(())
            meta["base"] = None
        else:
            T, tol, meta["base"] = base
        return {"requirements": req, "goal_order": order, "base": (T, tol)}


def _canonical_tolerance(tol: PoseTolerance, options: TaskOptions, pmeta: dict):
    """None where a tolerance is the task default (and written as the writer writes it)."""
    if pmeta.get("frames_written"):
        return tol
    default = PoseTolerance.spherical(options.tolerance_position, options.tolerance_angle)
    return None if tol == default else tol


#: a fixed base written as CoBRA: the nominal pose within zero tolerance
FIXED_BASE = PoseTolerance.spherical(0.0, 0.0)


def _package_dir(path: Path, task_id) -> Path | None:
    """timor's package folder: the file's path without the ID's parts (mesh files are
    relative to it), or the file's folder if the path does not end in ``<ID>.json``."""
    if isinstance(task_id, str):
        parts = Path(task_id).parts
        stem = path.with_suffix("").parts
        if len(stem) >= len(parts) and tuple(stem[-len(parts):]) == tuple(parts):
            return Path(*stem[:-len(parts)]) if len(stem) > len(parts) else Path(".")
    return path.parent


def parse_cobra(data, source: str = "<memory>", *, folder=None, settings=None,
                catalog=None) -> Task:
    """A :class:`Task` from parsed CoBRA JSON (see :func:`read_cobra`).

    ``settings`` is the parsed ``modarm.cobra-task/1`` document (or None), ``catalog`` a
    catalog that replaces the settings' one.
    """
    path = Path(source)
    task_id = None
    if isinstance(data, dict) and isinstance(data.get("header"), dict):
        task_id = data["header"].get("ID")
    pkg = _package_dir(path, task_id) if folder is None else Path(folder)
    reader = _Reader(source, pkg)
    out = reader.task(data)
    meta = out["meta"]
    s = _settings_values(settings, source, catalog)
    options = s["options"]
    T, base_tol = out["base"]
    pos, rot, exact = pose_parts(T)
    options = dataclasses.replace(options, base_pose=pos + rot)
    bmeta = meta.get("base") or {}
    if base_tol == FIXED_BASE and not bmeta.get("frames_written"):
        base_tol = None
    points = []
    for p, gm in zip(out["points"], [g for g in meta["goals"] if "point" in g]):
        tol = _canonical_tolerance(p.tolerance, options, gm["pose"])
        pid = None if p.id == str(len(points) + 1) and not gm["id_int"] else p.id
        points.append(dataclasses.replace(p, tolerance=tol, id=pid))
    obstacles = list(out["obstacles"])
    base_matrix = None if exact else as_matrix4(T)
    angles = s["angles"]
    # angles the settings file kept, used only while they give the file's 4x4 bit for bit
    for key, rot in angles.get("points", {}).items():
        k = int(key)
        if (k < len(points) and points[k].parent is None
                and _same_pose(points[k].position, rot, points[k].world_T_point)):
            points[k] = dataclasses.replace(points[k], rotation_deg=rot, matrix=None)
    for key, rot in angles.get("obstacles", {}).items():
        k = int(key)
        o = obstacles[k] if k < len(obstacles) else None
        if isinstance(o, Box) and _same_pose(o.center, rot, o.world_T_box):
            obstacles[k] = dataclasses.replace(o, rotation_deg=rot, matrix=None)
    if "base" in angles and _same_pose(pos, angles["base"], T):
        options = dataclasses.replace(options, base_pose=pos + angles["base"])
        base_matrix = None
    task = Task(dof=s["dof"], dims=s["dims"], catalog=s["catalog"], mi_min=s["mi_min"],
                points=tuple(points), obstacles=tuple(obstacles), options=options,
                source=source, task_id=out["task_id"], time_step=out["time_step"],
                gravity=out["gravity"], base_matrix=base_matrix,
                base_tolerance=base_tol, frames=out["frames"], goal_order=out["goal_order"],
                requirements=out["requirements"], notes=tuple(reader.notes + s["notes"]),
                cobra=meta)
    return task


def _same_pose(position, rotation_deg, matrix) -> bool:
    """``pose_matrix(position, radians(rotation_deg))`` is ``matrix`` bit for bit."""
    from modarm.geometry.rotations import pose_matrix

    return bool(np.array_equal(pose_matrix(position, np.radians(rotation_deg)),
                               np.asarray(matrix, dtype=float)))


def _lost_angles(task: Task) -> dict:
    """Angles of poses that the 4x4 alone does not give back (for the settings file)."""
    out: dict = {}
    for k, p in enumerate(task.points):
        if p.matrix is None:
            _, rot, exact = pose_parts(p.world_T_point)
            if not (exact and rot == tuple(p.rotation_deg)):
                out.setdefault("points", {})[str(k)] = list(p.rotation_deg)
    for k, o in enumerate(task.obstacles):
        if isinstance(o, Box) and o.matrix is None:
            _, rot, exact = pose_parts(o.world_T_box)
            if not (exact and rot == tuple(o.rotation_deg)):
                out.setdefault("obstacles", {})[str(k)] = list(o.rotation_deg)
    if task.base_matrix is None:
        _, rot, exact = pose_parts(task.options.world_T_base)
        if not (exact and rot == tuple(task.options.base_pose[3:])):
            out["base"] = list(task.options.base_pose[3:])
    return out


def read_cobra(path, *, modules=None, base=None, end_effector=None, symmetry=None,
               max_modules=None, settings: bool = True) -> Task:
    """Read a CoBRA task file (``.json``).

    Parameters
    ----------
    path : str or PathLike
    modules : str or PathLike, optional
        A module database (``modules.json``) to design with; the task's catalog becomes a
        :class:`~modarm.task.model.ModuleCatalog` with ``base``, ``end_effector``,
        ``symmetry`` and ``max_modules`` (see :func:`~modarm.task.model.load_module_catalog`).
    settings : bool
        Read ``<name>.modarm.json`` beside the file when it is there (what CoBRA cannot hold:
        catalog, DOF, mi_min, options; see the module docstring).

    Returns
    -------
    Task
        With ``notes``: what was dropped or is not checked (one sentence each).

    Raises
    ------
    CobraTaskError
        One line ``FILE: JSON.path: message`` for bad input and for what modarm cannot
        represent (ModuleDBError for a bad module database).
    """
    file = os.fspath(path)
    data = _read_json(file, CobraTaskError)
    catalog = None
    if modules is not None:
        from modarm.task.model import load_module_catalog

        catalog = load_module_catalog(modules, base=base, end_effector=end_effector,
                                      symmetry=symmetry, max_modules=max_modules)
    doc = None
    side = settings_path(file)
    if settings and side.exists():
        doc = _read_json(str(side), CobraTaskError)
        doc["__file__"] = str(side)
    return parse_cobra(data, file, settings=doc, catalog=catalog)


def _read_json(file: str, error):
    try:
        with open(file, encoding="utf-8") as f:
            text = f.read()
    except FileNotFoundError:
        raise error(file, "", "no such file") from None
    except IsADirectoryError:
        raise error(file, "", "expected a file, got a directory") from None
    except OSError as e:
        raise error(file, "", f"cannot read the file ({e.strerror})") from None
    except UnicodeDecodeError:
        raise error(file, "", "expected UTF-8 JSON text, got undecodable bytes") from None
    try:
        return json.loads(text, object_pairs_hook=_no_duplicate_keys)
    except json.JSONDecodeError as e:
        raise error(f"{file}:{e.lineno}", "", f"expected JSON, got a syntax error ({e.msg}, "
                                              f"column {e.colno})") from None
    except ValueError as e:
        raise error(file, "", f"expected unique keys, got a {e}") from None
    except RecursionError:
        raise error(file, "", "expected JSON, got values nested too deeply") from None


def settings_path(task_file) -> Path:
    """``<name>.modarm.json`` beside a task file ``<name>.json``."""
    p = Path(task_file)
    return p.with_name(p.name.removesuffix(".json") + ".modarm.json")


# ----------------------------------------------------------------------------- settings


def _settings_values(doc, task_file: str, catalog) -> dict:
    """dof, dims, mi_min, catalog, options (and a note) from a settings document or the
    CoBRA defaults; ``catalog`` (if given) replaces the document's."""
    if doc is None:
        return {"dof": COBRA_DOF, "dims": 3, "mi_min": COBRA_MI_MIN, "catalog": catalog,
                "options": COBRA_OPTIONS, "notes": [], "angles": {}}
    file = doc.pop("__file__", "<settings>")

    def fail(path, message):
        raise CobraTaskError(file, path, message)

    keys = ("schema", "dof", "dims", "mi_min", "catalog", "options", "angles")
    if not isinstance(doc, dict):
        fail("", f"expected a JSON object, got {_show(doc)}")
    for k in doc:
        if k not in keys:
            fail(k, f"unknown key (expected one of {', '.join(keys)})")
    for k in keys[:-1]:
        if k not in doc:
            fail("", f"missing key {k!r}")
    if doc["schema"] != SETTINGS_SCHEMA:
        fail("schema", f"expected {SETTINGS_SCHEMA!r}, got {_show(doc['schema'])}")
    for k in ("dof", "dims"):
        if isinstance(doc[k], bool) or not isinstance(doc[k], int):
            fail(k, f"expected an integer, got {_show(doc[k])}")
    if doc["dof"] < 1:
        fail("dof", f"expected an integer >= 1, got {doc['dof']}")
    if doc["dims"] not in (2, 3):
        fail("dims", f"expected 2 or 3, got {doc['dims']}")
    mi = doc["mi_min"]
    if not _is_number(mi) or not 0.0 <= mi <= 1.0:
        fail("mi_min", f"expected a number in [0, 1], got {_show(mi)}")
    options = _options_from_json(doc["options"], fail)
    cat = catalog if catalog is not None else _catalog_from_json(doc["catalog"], file, fail)
    return {"dof": doc["dof"], "dims": doc["dims"], "mi_min": float(mi), "catalog": cat,
            "options": options, "notes": [], "angles": _angles_from_json(doc.get("angles", {}),
                                                                         fail)}


def _angles_from_json(d, fail) -> dict:
    def rot(v, path):
        if not (isinstance(v, list) and len(v) == 3 and all(_is_number(x) for x in v)):
            fail(path, f"expected 3 angles in degrees, got {_show(v)}")
        return tuple(float(x) for x in v)

    if not isinstance(d, dict):
        fail("angles", f"expected a JSON object, got {_show(d)}")
    out: dict = {}
    for key in ("points", "obstacles"):
        table = d.get(key, {})
        if not isinstance(table, dict) or not all(k.isdigit() for k in table):
            fail(f"angles.{key}", f"expected {{index: [Xrot, Yrot, Zrot]}}, got {_show(table)}")
        out[key] = {k: rot(v, f"angles.{key}.{k}") for k, v in table.items()}
    if "base" in d:
        out["base"] = rot(d["base"], "angles.base")
    unknown = set(d) - {"points", "obstacles", "base"}
    if unknown:
        fail(f"angles.{min(unknown)}", "unknown key (expected points, obstacles, base)")
    return out


def _options_to_json(o: TaskOptions) -> dict:
    d = dataclasses.asdict(o)
    d.pop("base_pose")  # the CoBRA file's basePlacement holds it
    if d["search"] == "default":
        d.pop("search")  # written only when asked for (files before the option stay the same)
    return d


def _options_from_json(d, fail) -> TaskOptions:
    if not isinstance(d, dict):
        fail("options", f"expected a JSON object, got {_show(d)}")
    names = [f.name for f in dataclasses.fields(TaskOptions) if f.name != "base_pose"]
    kw = {}
    for k, v in d.items():
        if k not in names:
            fail(f"options.{k}", f"unknown option (expected one of {', '.join(names)})")
        default = getattr(TaskOptions(), k)
        if isinstance(default, bool):
            ok = isinstance(v, bool)
        elif isinstance(default, int):
            ok = isinstance(v, int) and not isinstance(v, bool)
        elif isinstance(default, float):
            ok = _is_number(v) and math.isfinite(v)
            v = float(v) if ok else v
        elif isinstance(default, tuple):      # a vector option (payload_com)
            ok = (isinstance(v, list) and len(v) == len(default)
                  and all(_is_number(x) and math.isfinite(x) for x in v))
            v = tuple(float(x) for x in v) if ok else v
        else:
            ok = isinstance(v, str)
        if not ok:
            fail(f"options.{k}", f"expected a value like {default!r}, got {_show(v)}")
        kw[k] = v
    return TaskOptions(**kw)


def _catalog_to_json(cat, settings_file: Path):
    if cat is None:
        return None
    if isinstance(cat, ModuleCatalog):
        file = Path(cat.file)
        try:
            rel = os.path.relpath(file.resolve(), settings_file.parent.resolve())
        except ValueError:  # another drive
            rel = str(file.resolve())
        return {"kind": "modules", "file": rel, "digest": cat.digest, "base": cat.base,
                "end_effector": cat.end_effector, "symmetry": [list(s) for s in cat.symmetry],
                "max_modules": cat.max_modules}
    return {"kind": "paper", "orientations": cat.orientations,
            "links": [[m.number, m.length] for m in cat.links],
            "joints": [[m.number, m.type, m.l1, m.d, m.l2, m.th_min_deg, m.th_max_deg]
                       for m in cat.joints],
            "wrists": [[m.number, m.l1, m.l2, [list(p) for p in m.limits_deg]]
                       for m in cat.wrists]}


def _catalog_from_json(d, file: str, fail):
    if d is None:
        return None
    if not isinstance(d, dict) or d.get("kind") not in ("paper", "modules"):
        fail("catalog", f"expected null or an object with kind 'paper' or 'modules', got "
                        f"{_show(d)}")
    if d["kind"] == "modules":
        keys = ("kind", "file", "digest", "base", "end_effector", "symmetry", "max_modules")
        for k in keys:
            if k not in d:
                fail("catalog", f"missing key {k!r}")
        from modarm.task.model import load_module_catalog

        db_file = Path(file).parent / d["file"]
        try:
            sym = {str(t): int(r) for t, r in d["symmetry"]}
        except (TypeError, ValueError):
            fail("catalog.symmetry", f"expected [[type, R], ...], got {_show(d['symmetry'])}")
        cat = load_module_catalog(db_file, base=d["base"], end_effector=d["end_effector"],
                                  symmetry=sym, max_modules=d["max_modules"])
        if cat.digest != d["digest"]:
            fail("catalog.digest", f"{db_file} has changed since the task was written (its "
                                   "SHA-256 differs)")
        return cat
    try:
        links = tuple(LinkModule(int(n), float(L)) for n, L in d["links"])
        joints = tuple(JointModule(int(n), int(t), float(a), float(b), float(c), float(lo),
                                   float(hi)) for n, t, a, b, c, lo, hi in d["joints"])
        wrists = tuple(WristModule(int(n), float(a), float(b),
                                   tuple((float(lo), float(hi)) for lo, hi in lim))
                       for n, a, b, lim in d["wrists"])
        cat = Catalog(int(d["orientations"]), links, joints, wrists)
    except (KeyError, TypeError, ValueError):
        fail("catalog", "expected orientations, links [[number, length]], joints [[number, "
                        "type, l1, d, l2, th_min_deg, th_max_deg]], wrists [[number, l1, l2, "
                        "[[min, max] x 3]]]")
    return cat


def _needs_settings(task: Task) -> bool:
    o = dataclasses.replace(task.options, base_pose=COBRA_OPTIONS.base_pose)
    return (task.catalog is not None or task.dof != COBRA_DOF or task.dims != 3
            or task.mi_min != COBRA_MI_MIN or o != COBRA_OPTIONS or bool(_lost_angles(task)))


def format_settings(task: Task, settings_file) -> dict:
    """The ``modarm.cobra-task/1`` document of a task (catalog paths relative to its file;
    ``angles``: XYZ angles of the poses whose 4x4 does not give them back by itself, used
    only while they still give that 4x4)."""
    d = {"schema": SETTINGS_SCHEMA, "dof": task.dof, "dims": task.dims,
         "mi_min": task.mi_min, "catalog": _catalog_to_json(task.catalog, Path(settings_file)),
         "options": _options_to_json(task.options)}
    lost = _lost_angles(task)
    if lost:
        d["angles"] = lost
    return d


# ----------------------------------------------------------------------------- writing


def _m(T) -> list:
    return [[float(x) for x in row] for row in np.asarray(T, dtype=float)]


def _tolerated_pose_json(nominal, parent, tol: PoseTolerance, pmeta: dict | None) -> dict:
    pmeta = pmeta or {}
    d: dict = {"nominal": _m(nominal)}
    if parent is not None:
        d["nominalParent"] = parent
    elif pmeta.get("parent_written"):
        d["nominalParent"] = pmeta.get("parent_name") or "world"
    if tol.bounds or pmeta.get("lists_written"):
        d["toleranceProjection"] = [b.projection for b in tol.bounds]
        d["tolerance"] = [[b.lo, b.hi] for b in tol.bounds]
    frames = [b.frame for b in tol.bounds]
    if pmeta.get("frames_written") or any(f != "nominal" for f in frames):
        d["toleranceFrame"] = frames
    return d


def _geometry_json(shape, raw: dict | None) -> dict:
    if isinstance(shape, Box):
        params = {"x": shape.size[0], "y": shape.size[1], "z": shape.size[2]}
        T = shape.world_T_box
    elif isinstance(shape, Sphere):
        params, T = {"r": shape.radius}, shape.world_T
    elif isinstance(shape, (Cylinder, Capsule)):
        params, T = {"r": shape.radius, "z": shape.length}, shape.world_T
    else:
        scale: object = list(shape.scale)
        if raw is not None and _is_number(raw.get("parameters", {}).get("scale")) \
                and len(set(shape.scale)) == 1:
            scale = shape.scale[0]
        params, T = {"file": shape.file, "scale": scale}, shape.world_T
        if raw is not None and "scale" not in raw.get("parameters", {}) \
                and shape.scale == (1.0, 1.0, 1.0):
            del params["scale"]
    d = {"type": shape.kind, "parameters": params, "pose": _m(T)}
    if raw is not None and "pose" not in raw and np.array_equal(T, np.eye(4)):
        del d["pose"]
    return d


def _obstacles_json(task: Task, meta) -> list:
    shapes = list(task.obstacles)
    metas = (meta or {}).get("obstacles")
    if metas is not None:
        kinds = [k for m in metas for k in m["kinds"] if k is not None]
        if kinds == [s.kind for s in shapes]:
            out, it = [], iter(shapes)
            for m in metas:
                geoms = []
                for kind, raw in zip(m["kinds"], m["raw"]):
                    geoms.append(copy.deepcopy(raw) if kind is None
                                 else _geometry_json(next(it), raw))
                o = dict(m["extra"])
                o["collision"] = geoms if m["list"] else geoms[0]
                out.append(_ordered(o, m["extra"], "collision"))
            return out
    return [{"ID": str(i + 1), "name": None, "collision": [_geometry_json(s, None)]}
            for i, s in enumerate(shapes)]


def _ordered(d: dict, template: dict, late_key: str) -> dict:
    """``d`` with the template's key order (``late_key`` where it stood, else last)."""
    keys = list(template) + [k for k in d if k not in template]
    return {k: d[k] for k in keys if k in d}


def _goals_json(task: Task, meta) -> list:
    metas = (meta or {}).get("goals")
    gmetas = None
    if metas is not None and sum(1 for g in metas if "point" in g) == len(task.points):
        gmetas = metas
    ids = task.point_ids
    out = []

    def point_json(k, gm):
        p = task.points[k]
        tol = p.tolerance_in(task.options)
        pmeta = gm["pose"] if gm else None
        nominal = matrix_array(p.matrix) if p.matrix is not None else p.world_T_point
        gid: object = ids[k]
        if gm and gm.get("id_int"):
            gid = int(gid)
        d = {"ID": gid, "type": gm["type"] if gm and _GOAL_ALIASES.get(gm["type"], gm["type"])
             == p.kind else p.kind}
        if gm and gm.get("constraints_written"):
            d["constraints"] = []
        d["goalPose"] = _tolerated_pose_json(nominal, p.parent, tol, pmeta)
        return d

    if gmetas is None:
        return [point_json(k, None) for k in range(len(task.points))]
    for gm in gmetas:
        out.append(copy.deepcopy(gm["raw"]) if "raw" in gm else point_json(gm["point"], gm))
    return out


def _constraints_json(task: Task, meta) -> list:
    req = task.requirements
    metas = (meta or {}).get("constraints")
    base_meta = (meta or {}).get("base")
    tol = task.base_tolerance if task.base_tolerance is not None else FIXED_BASE

    def base_json(bm):
        T, parent = task.world_T_base, None
        if bm and bm.get("relative") is not None:
            name = bm["parent_name"]
            rel = matrix_array(bm["relative"])
            F = task.frame_poses().get(name)
            if F is not None and np.array_equal(F @ rel, T):
                T, parent = rel, name
        return {"type": "basePlacement", "pose": _tolerated_pose_json(T, parent, tol, bm)}

    def order_json(ints):
        order = list(task.goal_order)
        if ints and len(ints) == len(order):
            order = [int(g) if i and g.isdigit() else g for g, i in zip(order, ints)]
        return {"type": "allGoalsFulfilledInOrder", "order": order}

    joint = {"type": "joint", "parts": list(req.joint)}
    if metas is None:
        out = [{"type": "allGoalsFulfilled"}] if req.all_goals else []
        out.append(joint)
        if req.collision_free:
            out.append({"type": "collisionFree"})
        if req.self_collision_free:
            out.append({"type": "selfCollisionFree"})
        if task.goal_order:
            out.append(order_json(None))
        out.append(base_json(None))
        return out
    out = []
    seen = set()
    want = {"joint": bool(req.joint), "collisionFree": req.collision_free,
            "selfCollisionFree": req.self_collision_free, "allGoalsFulfilled": req.all_goals,
            "allGoalsFulfilledInOrder": bool(task.goal_order), "basePlacement": True}
    for m in metas:
        t = m["type"]
        if t in seen and t in want:
            continue
        if t == "joint":
            raw = m["raw"]
            parts = raw["parts"]
            items = parts.split(",") if isinstance(parts, str) else parts
            same = [x.lower() for x in items]
            uniq = list(dict.fromkeys(same))
            if sorted(uniq, key=_JOINT_PARTS.index) == list(req.joint) and len(uniq) == len(same):
                out.append(copy.deepcopy(raw))
            elif req.joint:
                out.append(joint)
        elif t == "allGoalsFulfilledInOrder":
            if task.goal_order:
                out.append(order_json(m.get("ints")))
        elif t == "basePlacement":
            out.append(base_json(m.get("pose")))
        elif t in want:
            if want[t]:
                out.append(copy.deepcopy(m["raw"]))
        else:
            out.append(copy.deepcopy(m["raw"]))
        seen.add(t)
    # what the task demands and the template did not hold
    if want["allGoalsFulfilled"] and "allGoalsFulfilled" not in seen:
        out.insert(0, {"type": "allGoalsFulfilled"})
    if want["joint"] and "joint" not in seen:
        out.append(joint)
    for t in ("collisionFree", "selfCollisionFree"):
        if want[t] and t not in seen:
            out.append({"type": t})
    if want["allGoalsFulfilledInOrder"] and "allGoalsFulfilledInOrder" not in seen:
        out.append(order_json(None))
    if "basePlacement" not in seen and (base_meta is not None or task.base_tolerance is None
                                        or task.base_tolerance.bounds
                                        or not np.array_equal(task.world_T_base, np.eye(4))):
        out.append(base_json(base_meta))
    return out


def _frames_json(task: Task, meta) -> dict:
    has = (meta or {}).get("frame_has_transformation", {})
    out = {}
    for f in task.frames:
        d = {"parent": f.parent}
        M = matrix_array(f.matrix)
        if has.get(f.id, True) or not np.array_equal(M, np.eye(4)):
            d["transformation"] = _m(M)
        out[f.id] = d
    return out


def cobra_document(task: Task, task_id=None) -> dict:
    """The CoBRA JSON data of a task (see the module docstring).

    ``task_id`` replaces ``task.task_id`` (a task without one needs it: the writer passes the
    file's name).
    """
    meta = task.cobra if isinstance(task.cobra, dict) else None
    tid = task.task_id if task_id is None else task_id
    if tid is None:
        raise RequestError("a CoBRA task needs an ID (header.ID): give task_id")
    id_key = (meta or {}).get("id_key", "ID")
    header: dict = {id_key: tid}
    extra = dict((meta or {}).get("header", {}))
    if meta is None or "timeStepSize" in extra or task.time_step != DEFAULT_TIME_STEP:
        extra["timeStepSize"] = task.time_step
    if meta is None or "gravity" in extra or task.gravity != DEFAULT_GRAVITY:
        extra["gravity"] = list(task.gravity)
    header.update(extra)
    if meta is not None:
        header = _ordered(header, {id_key: None, **meta["header"]}, "")
    doc = {"header": header}
    frames = _frames_json(task, meta)
    if frames or (meta or {}).get("frames_present"):
        doc["frames"] = frames
    doc["obstacles"] = _obstacles_json(task, meta)
    doc["constraints"] = _constraints_json(task, meta)
    doc["goals"] = _goals_json(task, meta)
    if meta is not None:
        doc = _ordered(doc, {k: None for k in meta["keys"]}, "")
    return doc


def dumps(data) -> str:
    """JSON text with 2-space indents and every list of numbers (a row of a matrix, a
    vector) on one line; floats written with ``repr`` (they read back exactly)."""
    def enc(v, ind):
        pad = "  " * ind
        if isinstance(v, dict):
            if not v:
                return "{}"
            items = [f"{pad}  {json.dumps(k)}: {enc(x, ind + 1)}" for k, x in v.items()]
            return "{\n" + ",\n".join(items) + "\n" + pad + "}"
        if isinstance(v, (list, tuple)):
            if not v:
                return "[]"
            if all(_is_number(x) or x is None or isinstance(x, str) for x in v):
                return "[" + ", ".join(json.dumps(x, allow_nan=False) for x in v) + "]"
            items = [f"{pad}  {enc(x, ind + 1)}" for x in v]
            return "[\n" + ",\n".join(items) + "\n" + pad + "]"
        return json.dumps(v, allow_nan=False)

    return enc(data, 0) + "\n"


def check_writable(task: Task) -> None:
    """Raise :class:`~modarm.errors.RequestError` for what the CoBRA writer cannot hold."""
    for k, p in enumerate(task.points):
        if p.kind not in GOAL_KINDS:
            raise RequestError(f"point {k + 1}: expected a goal kind {' or '.join(GOAL_KINDS)}, "
                               f"got {p.kind!r}")
        tol = p.tolerance_in(task.options)
        for b in tol.bounds:
            problem = b.problem()
            if problem:
                raise RequestError(f"point {k + 1}: tolerance {b.projection}: {problem}")
    names = {f.id for f in task.frames} | set(SPECIAL_FRAMES)
    for k, p in enumerate(task.points):
        for f in p.tolerance_in(task.options).frames:
            if f not in names:
                raise RequestError(f"point {k + 1}: no frame {f!r} in the task")
    for o in task.obstacles:
        if type(o) not in SHAPES.values():
            raise RequestError(f"obstacle {o!r}: expected one of {', '.join(SHAPES)}")


def write_cobra(task: Task, path, *, task_id=None, settings: bool = True) -> list[Path]:
    """Write a task as a CoBRA task JSON (atomically), and its settings beside it.

    Parameters
    ----------
    task : Task
    path : str or PathLike
        ``<folder>/<ID>.json``: timor finds a task by its ID, so the file's path must end in
        the ID (``simple/PTP_1`` -> ``.../simple/PTP_1.json``). A task without an ID gets its
        file's name.
    task_id : str, optional
        The header's ID (default: the task's, else the file's name).
    settings : bool
        Also write ``<name>.modarm.json`` when the task holds what CoBRA cannot (catalog, DOF,
        mi_min, dimension, options differing from a CoBRA task's defaults).

    Returns
    -------
    list of Path
        The files written.
    """
    from modarm._io import write_text_atomic

    path = Path(path)
    if path.suffix != ".json":
        raise RequestError(f"{path}: expected a CoBRA task file name ending in .json")
    tid = task_id if task_id is not None else task.task_id
    if tid is None:
        tid = path.stem
    if isinstance(tid, str):
        parts = Path(tid).parts
        stem = path.with_suffix("").parts
        if tuple(stem[-len(parts):]) != tuple(parts):
            raise RequestError(f"{path}: a task with ID {tid!r} must be written to a path "
                               f"ending in {tid}.json (timor finds tasks by their ID)")
    check_writable(task)
    doc = cobra_document(task, tid)
    written = [write_text_atomic(path, dumps(doc))]
    side = settings_path(path)
    if settings and _needs_settings(task):
        written.append(write_text_atomic(side, dumps(format_settings(task, side))))
    return written


#: the sample tasks shipped with modarm (copied from timor-python, MIT licence)
SAMPLE_TASKS = ("PTP_1", "PTP_3", "PTP_pause", "Empty")


def sample_task_path(name: str) -> Path:
    """Path of a shipped CoBRA sample task (``"PTP_1"``, ``"PTP_3"``, ``"PTP_pause"``,
    ``"Empty"``), at ``.../simple/<name>.json`` as its ID ``simple/<name>`` requires."""
    from importlib import resources

    if name not in SAMPLE_TASKS:
        raise RequestError(f"{name}: expected one of the sample tasks {', '.join(SAMPLE_TASKS)}")
    return Path(str(resources.files("modarm.data") / "tasks" / "cobra" / "simple" / f"{name}.json"))


__all__ = [
    "COBRA_DOF",
    "COBRA_MI_MIN",
    "COBRA_OPTIONS",
    "FIXED_BASE",
    "SAMPLE_TASKS",
    "SETTINGS_SCHEMA",
    "CobraTaskError",
    "check_writable",
    "cobra_document",
    "format_settings",
    "parse_cobra",
    "read_cobra",
    "sample_task_path",
    "settings_path",
    "write_cobra",
]
