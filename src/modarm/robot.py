"""Robots as the analyses, pictures and exports see them: :func:`load_robot` -> :class:`Robot`.

A robot is named by a spec (the ``ROBOT`` argument of the commands):

- a built-in: ``planar:1,1,1,0.5``, ``template:5dof?a=0.3&b=0.2``, ``template:8dof``
  (:mod:`modarm.faults.robots`);
- a ``modarm.robot/1`` file (``modarm dh ... --json``, ``modarm template show ... -o``);
- a ``modarm.design/1`` result (``modarm design``).

Every file is read and checked here, once, value by value (:func:`check_robot_document`),
so that a malformed file is one line ``FILE: JSON.path: expected ..., got ...``. Besides
the D-H chain a design carries its assembly (Table 1 rows of the paper's catalog, or a
chain of a module database), its posture per task point and the task file it was designed
for; :class:`Robot` gives them, looking the task file and the module database up only when
asked (an analysis of a design needs neither).
"""

from __future__ import annotations

import functools
import math
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from modarm import limits as L
from modarm.errors import ModarmError, RobotFileError
from modarm.export.results import (
    chain_from_dict,
    check_chain_document,
    check_number,
    check_schema,
    read_document,
)
from modarm.faults.robots import builtin_robot, check_chain, is_builtin, robot_file
from modarm.kinematics.dh import DHChain


def _show(value: object, limit: int = 40) -> str:
    text = repr(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."


# --------------------------------------------------------------------------- the document

def _int(value: Any, where: str, lo: int = 0, hi: int = 10**18) -> None:
    if isinstance(value, bool) or not isinstance(value, int) or not lo <= value <= hi:
        raise RobotFileError(f"{where}: expected an integer from {lo} to {hi}, got "
                             f"{_show(value)}")


def _check_rows(items: Any, source: str) -> None:
    """Table 1 rows: ``[{"link", "orientation", "joint"}, ...]``."""
    if not isinstance(items, list) or not 1 <= len(items) <= L.MAX_DOF:
        raise RobotFileError(f"{source}: assembly: expected a list of 1 to {L.MAX_DOF} rows, "
                             f"got {_show(items)}")
    for i, it in enumerate(items):
        where = f"{source}: assembly[{i}]"
        if not isinstance(it, dict):
            raise RobotFileError(f"{where}: expected an object, got {_show(it)}")
        _int(it.get("link"), f"{where}.link")
        _int(it.get("orientation"), f"{where}.orientation", 0, L.MAX_ORIENTATIONS - 1)
        joint = it.get("joint")
        if joint != "wrist":
            _int(joint, f"{where}.joint")
        if "wrist" in it:
            _int(it["wrist"], f"{where}.wrist")


def _module_assembly(value: Any, source: str):
    """``(chain, modules_file, base_pose)`` of a module database's ``assembly`` object."""
    from modarm.modules import assembly_from_json

    try:
        return assembly_from_json(value, "assembly")
    except ModarmError as exc:
        raise RobotFileError(f"{source}: {' '.join(str(exc).split())}") from None


def _check_postures(items: Any, n: int, source: str) -> None:
    if not isinstance(items, list) or len(items) > L.MAX_POINTS:
        raise RobotFileError(f"{source}: postures: expected a list of at most "
                             f"{L.MAX_POINTS} postures, got {_show(items)}")
    for i, p in enumerate(items):
        where = f"{source}: postures[{i}]"
        if not isinstance(p, dict):
            raise RobotFileError(f"{where}: expected an object, got {_show(p)}")
        _int(p.get("point"), f"{where}.point", 1, L.MAX_POINTS)
        key = "joint_values" if "joint_values" in p else "theta_deg"
        values = p.get(key)
        if not isinstance(values, list) or len(values) > L.MAX_DOF:
            raise RobotFileError(f"{where}.{key}: expected a list of joint values, got "
                                 f"{_show(values)}")
        bound = L.MAX_ANGLE_DEG if key == "theta_deg" else max(L.MAX_ANGLE_DEG, L.MAX_MAGNITUDE)
        for j, x in enumerate(values):
            check_number(x, f"{where}.{key}[{j}]", bound)
        if "joints" in p:
            joints = p["joints"]
            if (not isinstance(joints, list) or len(joints) != len(values)
                    or any(not isinstance(e, list) or len(e) != 2 for e in joints)):
                raise RobotFileError(f"{where}.joints: expected one [chain index, joint ID] "
                                     f"per joint value, got {_show(joints)}")
            for j, (idx, jid) in enumerate(joints):
                _int(idx, f"{where}.joints[{j}][0]", 0, 10**6)
                if not isinstance(jid, str):
                    raise RobotFileError(f"{where}.joints[{j}][1]: expected a joint ID, got "
                                         f"{_show(jid)}")
        for k in ("isotropy", "penalty"):
            if k in p:
                check_number(p[k], f"{where}.{k}", L.MAX_MAGNITUDE ** 2, null=True)


def check_robot_document(doc: Any, source: str) -> None:
    """Check a ``modarm.robot/1`` or ``modarm.design/1`` document before it is used.

    The ``schema``; the ``dh`` rows, ``base`` and ``tool``
    (:func:`modarm.export.results.check_chain_document`); if present, the ``assembly`` (Table 1
    rows, or a module database's object) and the ``postures``.

    Raises
    ------
    RobotFileError
        ``SOURCE: JSON.path: expected ..., got ...``.
    """
    check_schema(doc, source)
    check_chain_document(doc, source)
    if "assembly" in doc:
        if isinstance(doc["assembly"], dict):
            _module_assembly(doc["assembly"], source)
        else:
            _check_rows(doc["assembly"], source)
    if "postures" in doc:
        _check_postures(doc["postures"], len(doc["dh"]["rows"]), source)


def _check_file_name(name: str, folder: Path, where: str) -> None:
    """A string the commands will look up as a file (as given and beside the document):
    the system must be able to look it up (no NUL byte, not too long)."""
    import errno

    for cand in (name, os.path.join(folder, name)):
        try:
            os.stat(cand)
        except ValueError:
            raise RobotFileError(f"{where}: expected a file name, got a name with a NUL "
                                 "byte") from None
        except OSError as exc:
            if exc.errno == errno.ENAMETOOLONG:
                raise RobotFileError(f"{where}: expected a file name, got a name of "
                                     f"{len(name):,} characters") from None


def check_task_reference(doc: dict, source: str) -> None:
    """The task file a design names (``inputs.task``, which render and export look up): a
    name the system can look up (no NUL byte, not too long), else RobotFileError."""
    inputs = doc.get("inputs") if isinstance(doc, dict) else None
    if isinstance(inputs, dict) and isinstance(inputs.get("task"), str):
        _check_file_name(inputs["task"], Path(source).parent, f"{source}: inputs.task")


def find_file(name, document_path) -> Path | None:
    """A file a document names: as written (relative to the working directory), else
    relative to the document's folder, else the installed copy of a file modarm ships named
    as in the repository (:func:`modarm.data.shipped_file`); None when none exists."""
    if not isinstance(name, str) or not name or "\x00" in name:
        return None
    cands = [Path(name)]
    if document_path is not None:
        cands.append(Path(document_path).parent / name)
    for cand in cands:
        try:
            if cand.is_file():
                return cand
        except (OSError, ValueError):
            continue
    from modarm.data import shipped_file  # a shipped file named as in the repository

    return shipped_file(name)


# --------------------------------------------------------------------------- the robot

@dataclass(frozen=True, eq=False)
class Robot:
    """A robot: a built-in, a ``modarm.robot/1`` file or a ``modarm.design/1`` result.

    Attributes
    ----------
    chain : DHChain
        Its D-H chain (what every analysis uses).
    source : str
        The spec or file it was loaded from.
    kind : str
        ``"builtin"``, ``"robot"`` or ``"design"``.
    document : dict or None
        The file as read (None for a built-in).

    The assembly, postures, task and module database of a design are properties, computed
    on first use.
    """

    chain: DHChain
    source: str
    kind: str
    document: dict | None = None

    # -- what the file says ----------------------------------------------------------------
    @property
    def name(self) -> str:
        """A short name: the file's stem, or the built-in spec."""
        return self.source if self.kind == "builtin" else Path(self.source).stem

    @property
    def uses_module_db(self) -> bool:
        """The file's assembly is a chain of a module database."""
        return isinstance((self.document or {}).get("assembly"), dict)

    @property
    def task_name(self) -> str | None:
        """The task file the document names (``inputs.task``), as written."""
        inputs = (self.document or {}).get("inputs")
        raw = inputs.get("task") if isinstance(inputs, dict) else None
        return raw if isinstance(raw, str) else None

    @functools.cached_property
    def task_file(self) -> Path | None:
        """The task file of a design, found (as written or beside the file); None if not."""
        return find_file(self.task_name, self.source if self.document else None)

    def load_task(self, task=None):
        """The Task of a design: ``task`` (a Task or a path) if given, else its task file
        (:attr:`task_file`); None when there is none. A malformed file raises
        TaskFileError."""
        from modarm.task import load_task

        if task is not None and not isinstance(task, (str, os.PathLike)):
            return task
        if task is not None:
            return load_task(task)
        return None if self.task_file is None else load_task(self.task_file)

    @functools.cached_property
    def assembly(self):
        """The Table 1 rows (:class:`~modarm.assembly.Assembly`) or the module chain
        (:class:`~modarm.modules.Chain`) of the file; None when it has none."""
        doc = self.document or {}
        if "assembly" not in doc:
            return None
        if isinstance(doc["assembly"], dict):
            return _module_assembly(doc["assembly"], self.source)[0]
        from modarm.assembly import assembly_from_json

        try:
            return assembly_from_json(doc["assembly"], self.source)
        except ModarmError as exc:
            raise RobotFileError(str(exc)) from None

    @property
    def assembly_text(self) -> str | None:
        """The assembly as the command line writes it (a module chain's shortest text form,
        :func:`modarm.modules.format_chain`, when its database is found)."""
        a = self.assembly
        if a is None or not self.uses_module_db:
            return None if a is None else str(a)
        from modarm.modules import format_chain

        try:
            return format_chain(a, self.db)
        except ModarmError:
            return " ".join(e.module for e in a)

    @functools.cached_property
    def modules_file(self) -> Path | None:
        """The module database of a module design, found (as written or beside the file)."""
        if not self.uses_module_db:
            return None
        name = self.document["assembly"]["modules_file"]
        path = find_file(name, self.source)
        if path is None:
            raise RobotFileError(f"{self.source}: assembly.modules_file: expected a module "
                                 f"database file, got {_show(name, 80)}, which is not there "
                                 "(as written nor beside the design)")
        return path

    @functools.cached_property
    def db(self):
        """The module database of a module design (its connectors' symmetry orders read
        from the chain: the file's ``symmetry`` R of each connection)."""
        if not self.uses_module_db:
            return None
        from modarm.modules import read_db

        chain = self.assembly
        db = read_db(self.modules_file)
        sym = {}
        for prev, e in zip(chain, list(chain)[1:]):
            if e.symmetry > 1 and e.module in db and db[e.module].has_connector(e.in_connector):
                sym[db[e.module].connector(e.in_connector).type] = int(e.symmetry)
        return read_db(self.modules_file, symmetry=sym) if sym else db

    @functools.cached_property
    def model(self):
        """The compiled module chain (:class:`~modarm.modules.ChainModel`) of a module design;
        its D-H chain must be the file's (else RobotFileError)."""
        if not self.uses_module_db:
            return None
        from modarm.modules import compile_chain

        _, _, base = _module_assembly(self.document["assembly"], self.source)
        try:
            model = compile_chain(self.assembly, self.db, base)
        except ModarmError as exc:
            raise RobotFileError(f"{self.source}: assembly: {' '.join(str(exc).split())}") \
                from None
        if not _same_chain(model.dh, self.chain):
            raise RobotFileError(f"{self.source}: dh: expected the D-H chain of the assembly "
                                 f"in {self.modules_file}, got other rows (an edited file, or "
                                 "another version of the database)")
        return model

    # -- postures -------------------------------------------------------------------------
    def posture_entries(self) -> list[dict]:
        """The file's ``postures`` (dicts with ``point`` ..., and ``index``, the entry's place in
        the file), in point order."""
        post = (self.document or {}).get("postures") or []
        return sorted(({**p, "point": int(p.get("point", i + 1)), "index": i}
                       for i, p in enumerate(post)), key=lambda p: p["point"])

    @property
    def points(self) -> list[int]:
        """The 1-based task points the file has a posture for."""
        return [p["point"] for p in self.posture_entries()]

    def posture(self, point: int) -> np.ndarray:
        """Joint values of the free joints (radians; lengths for prismatic joints), shape
        (dof,), of the posture for task point ``point`` (1-based, as the paper numbers them).
        """
        chain = self.chain
        for p in self.posture_entries():
            if p["point"] != point:
                continue
            if "joint_values" in p:
                v = np.asarray(p["joint_values"], dtype=float)
                key = "joint_values"
            else:
                v = np.asarray(p["theta_deg"], dtype=float)
                key = "theta_deg"
            if v.shape == (chain.n,) and chain.dof != chain.n:
                v = v[chain.free]
                prismatic = chain.prismatic[chain.free]
            else:
                prismatic = chain.prismatic[chain.free] if v.shape == (chain.dof,) else None
            if v.shape != (chain.dof,):
                raise RobotFileError(f"{self.source}: postures[{p['index']}].{key}: expected "
                                     f"{chain.dof} joint values, got {v.size}")
            if key == "theta_deg":
                return np.radians(v)
            return np.where(prismatic, v, np.radians(v))
        raise RobotFileError(f"{self.source}: no posture for task point {point} (the file "
                             f"has points {self.points})")

    # -- geometry for pictures and URDF ---------------------------------------------------
    def skeleton_anchors(self, task=None):
        """The module skeleton as ``(frame_index (P,), local_points (P, 3))`` on the D-H
        frames (:func:`modarm.assembly.skeleton_from_frames`), or None without an assembly.

        A module design needs its database; a paper design needs its task's catalog
        (``task``, or the task file found; None when it is not found).
        """
        if self.assembly is None:
            return None
        if self.uses_module_db:
            m = self.model
            return np.asarray(m.skeleton_frame), np.asarray(m.skeleton_local)
        task = self.load_task(task)
        if task is None:
            return None
        from modarm.assembly import skeleton_anchors

        _check_design_of(self.assembly, task)  # a design of another task: one line
        return skeleton_anchors(self.assembly, task.catalog, self.chain.world_T_base,
                                chain=self.chain)

    def joint_anchors(self, task=None):
        """Where each joint sits on the hardware: ``(frame_index (n,), local_points (n, 3))``
        on the D-H frames (joint i moves with frame i-1, on its axis); D-H origins when the
        module chain is not known (no assembly, or its task not found)."""
        from modarm.kinematics.reference import fk_frames_ref

        chain = self.chain
        F0 = fk_frames_ref(chain, np.zeros(chain.dof))
        idx = np.arange(chain.n, dtype=np.int64)
        points = None
        if self.uses_module_db:
            points = _module_joint_points(self.model, self.db)
        elif self.assembly is not None:
            task = self.load_task(task)
            if task is not None:
                from modarm.assembly import joint_points

                _check_design_of(self.assembly, task)
                points = joint_points(self.assembly, task.catalog, chain.world_T_base)
        if points is None:
            return idx, np.zeros((chain.n, 3))
        Finv = np.linalg.inv(F0[idx])
        local = np.einsum("pij,pj->pi", Finv[:, :3, :3], points) + Finv[:, :3, 3]
        return idx, local

    def task_body(self, task):
        """The design's bodies in ``task`` (:meth:`modarm.design.penalty.ConfModel.body`):
        module bodies or capsules against the obstacles, self-collision, holding torques;
        None when the task needs only the skeleton model or the robot has no assembly."""
        if self.assembly is None:
            return None
        from modarm.design.penalty import conf_model

        if not self.uses_module_db:
            _check_design_of(self.assembly, task)  # a design of another task: one line
        model = conf_model(task)
        chain, anchors = model.compiled(self.assembly)
        return model.body(self.assembly, chain, anchors)

    def failure_postures(self, task, joints, values):
        """The design's postures with ``joints`` (0-based) frozen at ``values`` (radians,
        lengths): per task point the best reduced-order posture, searched from the design's
        own one (:func:`modarm.design.ft_penalty.failure_postures`: the reach, and the
        obstacles with the design's bodies, self-collision and holding torques when the
        task has them (:meth:`task_body`), else the skeleton against the box obstacles).

        Returns
        -------
        q : ndarray, shape (K, n)
        score : ndarray, shape (K,)
            Reach + physical score per point (0: the failure is survived there).
        """
        from modarm.design.ft_penalty import failure_postures
        from modarm.design.penalty import make_problem
        from modarm.errors import RequestError

        chain = self.chain
        if chain.locked.any():
            raise RequestError(f"{self.source}: a failure needs a design without locked joints")
        for j in joints:
            if not 0 <= j < chain.n:
                raise RequestError(f"failure: joint {j + 1} out of range 1..{chain.n}")
        for j, a in zip(joints, values):
            lo, hi = chain.q_min[j], chain.q_max[j]
            if not lo - 1e-9 <= a <= hi + 1e-9:
                show = (lambda x: f"{x:.4g}") if chain.prismatic[j] else (
                    lambda x: f"{math.degrees(x):.4g} deg")
                raise RequestError(f"failure: joint {j + 1} cannot freeze at {show(a)}, "
                                   f"outside its range [{show(lo)}, {show(hi)}]")
        anchors = self.skeleton_anchors(task)
        if anchors is None:
            anchors = (np.arange(chain.n + 1), np.zeros((chain.n + 1, 3)))
        q0 = np.full((len(task.points), chain.n), np.nan)
        for p in self.points:
            if 1 <= p <= len(task.points):
                q0[p - 1] = self.posture(p)
        return failure_postures(chain, anchors, make_problem(task), q0, list(joints),
                                list(values), body=self.task_body(task))


def _check_design_of(assembly, task) -> None:
    """An assembly of the task's catalog and rules (its DOF may have grown beyond the task's,
    as with fault tolerance)."""
    from modarm.assembly import validate_assembly

    validate_assembly(assembly, task.catalog, wrist_last=task.dims == 3,
                      first_joint_vertical=task.options.first_joint_vertical)


def _same_chain(a: DHChain, b: DHChain, tol: float = 1e-9) -> bool:
    if a.n != b.n or not np.array_equal(a.prismatic, b.prismatic):
        return False
    num = np.stack([a.d - b.d, a.a - b.a, np.sin(a.alpha - b.alpha),
                    np.sin(a.theta_offset - b.theta_offset)])
    lim = [np.where(np.isinf(x) & np.isinf(y) & (x == y), 0.0, x - y)
           for x, y in ((a.q_min, b.q_min), (a.q_max, b.q_max))]
    return bool(np.all(np.abs(num) <= tol) and all(np.all(np.abs(v) <= tol) for v in lim)
                and np.allclose(a.world_T_base, b.world_T_base, atol=tol)
                and np.allclose(a.n_T_tool, b.n_T_tool, atol=tol))


def _module_joint_points(model, db) -> np.ndarray:
    """World position of each joint of a compiled chain at q = 0, shape (n, 3)."""
    from modarm.modules.chain import walk

    w = walk(model.chain, db, None, model.base_pose)
    return np.array([F[:3, 3] for _, _, _, F, _ in w.joints])


def load_robot(spec) -> Robot:
    """The robot a spec names: a built-in, a ``modarm.robot/1`` file or a design result.

    Parameters
    ----------
    spec : str or path
        ``planar:1,1,1,1``, ``template:5dof?a=0.3&b=0.2``, ``template:8dof`` or a file.

    Returns
    -------
    Robot

    Raises
    ------
    RobotFileError
        Unknown built-in, bad parameters, missing or malformed file: one line naming the
        spec or file and where in it.
    """
    if isinstance(spec, Robot):
        return spec
    text = str(os.fspath(spec)).strip()
    if is_builtin(text):
        return Robot(builtin_robot(text), text, "builtin")
    return read_robot_file(robot_file(text), text)


def read_robot_file(path, source: str | None = None) -> Robot:
    """The robot of a ``modarm.robot/1`` file or a ``modarm.design/1`` result, checked value
    by value (:func:`check_robot_document`); errors name ``source`` (default: the path)."""
    source = os.fspath(path) if source is None else source
    doc = read_document(path)
    check_robot_document(doc, source)
    chain = chain_from_dict(doc, source)
    check_chain(chain, source)
    kind = "design" if str(doc.get("schema", "")).startswith("modarm.design") else "robot"
    return Robot(chain, source, kind, doc)


def as_chain(robot) -> DHChain:
    """The D-H chain of a Robot, a DHChain or a robot spec."""
    if isinstance(robot, DHChain):
        return robot
    return load_robot(robot).chain


__all__ = ["Robot", "as_chain", "check_robot_document", "check_task_reference", "find_file",
           "load_robot", "read_robot_file"]
