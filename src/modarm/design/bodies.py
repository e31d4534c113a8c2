"""The physical robot of a design: collision bodies, self-collision pairs and loads (issue 14).

Every evaluation of an assembly needs, besides its D-H chain, what its bodies are made of:

* **collision bodies** on the D-H frames: for the paper's catalog, capsules of the task's
  ``link_radius`` along the module skeleton (DESIGN.md; radius 0 gives exactly the skeleton
  term of the paper's obstacle requirement); for a module database, each body's collision
  geometry (boxes, cylinders, spheres, capsules, convex pieces) where the DB gives it;
* **obstacles** of the task (:func:`task_obstacles`, built once per task);
* **self-collision pairs**: shapes of different bodies, not joined directly by a joint, not
  moving rigidly together (:func:`modarm.geometry.collision.self_collision_pairs`); a module
  database's bodies keep the pairs that overlap at q = 0, as timor's robot of an assembly
  does (``ModuleAssembly.to_pin_robot``: only ``via_joint`` and same-joint pairs are left
  out, so timor's checker rejects a posture where they overlap); the paper's capsules drop
  them (they meet at the joints by construction);
* **loads** for the statics (module masses and centres of mass, a payload at the tool,
  gravity; :mod:`modarm.kinematics.statics`) with the joints' torque limits.

:func:`physical_model` puts them into one :class:`Physical` value per assembly.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np

from modarm.errors import RequestError
from modarm.geometry import shapes as gs
from modarm.geometry.boxes import boxes_from_task
from modarm.geometry.collision import (
    Body,
    CollisionModel,
    collision_model,
    obstacle_shapes_from_boxes,
    self_collision_pairs,
    skeleton_bodies,
)
from modarm.kinematics.reference import fk_frames_ref


@dataclass(frozen=True, eq=False)
class Physical:
    """An assembly's collision model and loads.

    Attributes
    ----------
    collision : CollisionModel
        Robot shapes on D-H frames, the task's obstacles, the self-collision pairs.
    loads : modarm.kinematics.statics.Loads or None
        Masses, centres of mass, payload and gravity (None: nothing to hold, e.g. the
        paper's massless modules without a payload).
    torque_limit : ndarray, shape (dof,) or None
        Peak torque of each joint (``inf`` where the DB gives none; None with ``loads``).
    """

    collision: CollisionModel
    loads: object = None
    torque_limit: np.ndarray | None = None

    @property
    def checks_self(self) -> bool:
        """Any self-collision pair is checked."""
        return self.collision.pairs.shape[0] > 0

    @property
    def checks_torque(self) -> bool:
        """The torque requirement applies (loads and at least one finite limit)."""
        return self.loads is not None and bool(np.isfinite(self.torque_limit).any())


# ----------------------------------------------------------------------------- obstacles


def task_obstacles(task) -> tuple[list, list]:
    """The task's obstacles as collision shapes and triangle meshes (cached per task)."""
    return _task_obstacles(task)


@functools.lru_cache(maxsize=8)
def _task_obstacles(task):
    boxes = [o for o in task.obstacles if _is_box(o)]
    others = [o for o in task.obstacles if not _is_box(o)]
    shapes, meshes = [], []
    if boxes:
        bt, bh = boxes_from_task(_only(task, boxes))
        shapes += obstacle_shapes_from_boxes(bt, bh)
    for ob in others:
        s, m = _obstacle_geometry(ob, task)
        shapes += s
        meshes += m
    return shapes, meshes


def _is_box(ob) -> bool:
    from modarm.task.model import Box

    return isinstance(ob, Box)


def _only(task, boxes):
    import dataclasses

    return dataclasses.replace(task, obstacles=tuple(boxes))


def _obstacle_geometry(ob, task):
    """(shapes, meshes) of a non-box obstacle of the task model (sphere, cylinder, capsule,
    triangle mesh)."""
    kind = getattr(ob, "kind", None)
    T = np.asarray(ob.world_T, dtype=float) if hasattr(ob, "world_T") else None
    if kind == "sphere":
        return [gs.sphere(float(ob.radius), T)], []
    if kind == "cylinder":
        return [gs.cylinder(float(ob.radius), float(ob.length), T)], []
    if kind == "capsule":
        return [gs.capsule_z(float(ob.radius), float(ob.length), T)], []
    if kind == "mesh":
        from modarm.geometry.mesh import load_mesh

        return [], [load_mesh(ob.path or ob.file, ob.scale, T)]
    raise RequestError(f"{task.source}: obstacle {ob!r}: modarm cannot check this kind of "
                       "obstacle")


# ----------------------------------------------------------------------------- robot bodies


def geometry_shapes(g) -> list:
    """Collision shapes of one module body geometry (:class:`modarm.modules.Geometry`)."""
    pose = np.asarray(g.pose, dtype=float)
    if g.type == "box":
        return [gs.box(g.size, pose)]
    if g.type == "cylinder":
        return [gs.cylinder(g.size[0], g.size[1], pose)]
    if g.type == "sphere":
        return [gs.sphere(g.size[0], pose)]
    if g.type == "capsule":
        return [gs.capsule_z(g.size[0], g.size[1], pose)]
    if g.type == "empty":
        return []
    if g.type == "mesh":
        return _mesh_shapes(g.path or g.file, tuple(np.asarray(g.scale, float)), pose)
    raise RequestError(f"collision geometry type {g.type!r} is not supported")


def _mesh_shapes(path, scale, pose):
    return [gs.transformed(s, pose) for s in _mesh_pieces(path, scale)]


@functools.lru_cache(maxsize=256)
def _mesh_pieces(path, scale):
    """The convex pieces of a body mesh (read once per file and scale)."""
    import os

    if not os.path.exists(path):
        raise RequestError(f"{path}: the collision mesh of a module body is missing")
    return tuple(gs.from_cobra({"type": "mesh", "parameters": {"file": path, "scale": list(scale)},
                                "pose": np.eye(4)}))


#: timor's ``ignore_collisions`` modes (a module DB's top-level key; ``via_joint`` by default)
IGNORE_COLLISIONS = ("rigid", "via_joint", "rigid_via_joint")


def ignore_collisions(db) -> str:
    """The DB's ``ignore_collisions`` mode, as timor's ``ModuleAssembly.to_pin_robot`` reads
    it from the file's top level (IMPROV: ``rigid_via_joint``); ``via_joint`` without one."""
    import json

    raw = dict(getattr(db, "extra", ()) or ()).get("ignore_collisions")
    mode = "via_joint" if raw is None else json.loads(raw)
    if mode not in IGNORE_COLLISIONS:
        raise RequestError(f"{getattr(db, 'source', '<memory>')}: ignore_collisions: expected "
                           f"one of {', '.join(IGNORE_COLLISIONS)}, got {mode!r}")
    return mode


def kit_bodies(cm, db) -> tuple[list, list]:
    """Collision bodies of a compiled chain of modules (:class:`modarm.modules.ChainModel`)
    and the pairs of bodies never checked against each other, by the DB's
    :func:`ignore_collisions` mode as timor applies it (bodies moving rigidly together are
    dropped anyway):

    * ``rigid``: none more;
    * ``via_joint`` (the default): the bodies a module's joint joins (parent and child);
    * ``rigid_via_joint``: any two bodies with exactly one joint between them (in a chain:
      bodies on consecutive D-H frames), e.g. a link and the far body of the next joint.
      (timor counts a ``fixed`` joint on the way as one too; no shipped DB has one.)
    """
    bodies = []
    index = {}
    for b in range(len(cm.body_ids)):
        shapes = []
        for g in cm.collision[b]:
            shapes += geometry_shapes(g)
        e = int(cm.body_element[b])
        index[(e, cm.body_ids[b])] = b
        bodies.append(Body(int(cm.body_frame[b]), tuple(shapes), np.asarray(cm.frame_T_body[b]),
                           name=f"{cm.chain[e].module}.{cm.body_ids[b]}"))
    mode = ignore_collisions(db)
    adjacent = []
    if mode == "via_joint":
        for e, el in enumerate(cm.chain):
            for j in db[el.module].joints:
                a, b = index.get((e, j.parent)), index.get((e, j.child))
                if a is not None and b is not None:
                    adjacent.append((a, b))
    elif mode == "rigid_via_joint":
        f = [int(x) for x in cm.body_frame]
        adjacent = [(a, b) for a in range(len(f)) for b in range(a + 1, len(f))
                    if abs(f[a] - f[b]) == 1]
    return bodies, adjacent


# ----------------------------------------------------------------------------- the model


def physical_model(task, dh, *, anchors=None, chain_model=None, db=None) -> Physical:
    """The collision model and loads of one assembly in ``task``.

    Parameters
    ----------
    task : Task
    dh : DHChain
        The assembly's D-H chain in the task.
    anchors : (frame_index, local_points), optional
        The paper catalog's skeleton (:func:`modarm.assembly.skeleton_anchors`): capsules of
        ``task.options.link_radius`` along it.
    chain_model : modarm.modules.ChainModel, optional
        A module database's compiled chain: its bodies' collision geometry and masses.
    db : modarm.modules.ModuleDB
        The database of ``chain_model``.
    """
    shapes, meshes = task_obstacles(task)
    if chain_model is None:
        idx, local = anchors
        r = float(task.options.link_radius)
        bodies, adjacent = skeleton_bodies(idx, local, r)
        home = fk_frames_ref(dh, np.zeros(dh.dof)) if r > 0.0 else None
        pairs = self_collision_pairs(bodies, home, adjacent) if r > 0.0 else None
        cm = collision_model(bodies, shapes, meshes, pairs)
        return Physical(cm, *_loads(task, dh, None))
    bodies, adjacent = kit_bodies(chain_model, db)
    pairs = self_collision_pairs(bodies, None, adjacent)     # timor's pairs: no home pruning
    cm = collision_model(bodies, shapes, meshes, pairs)
    return Physical(cm, *_loads(task, dh, chain_model))


def _loads(task, dh, chain_model):
    """(Loads or None, torque limits or None) of an assembly in the task."""
    from modarm.kinematics.statics import make_loads

    o = task.options
    payload = float(getattr(o, "payload_mass", 0.0))
    gravity = tuple(getattr(task, "gravity", (0.0, 0.0, -9.81)))
    if chain_model is None:
        if payload == 0.0:
            return None, None
        frames, coms, masses = np.zeros(0, np.int64), np.zeros((0, 3)), np.zeros(0)
        limit = np.full(dh.dof, np.inf)
    else:
        cm = chain_model
        frames = np.asarray(cm.body_frame, np.int64)
        coms = np.einsum("bij,bj->bi", np.asarray(cm.frame_T_body)[:, :3, :3],
                         np.asarray(cm.r_com)) + np.asarray(cm.frame_T_body)[:, :3, 3]
        masses = np.asarray(cm.mass, float)
        limit = np.asarray(cm.peak_torque, float)
        if not (masses > 0).any() and payload == 0.0:
            return None, None
    loads = make_loads(dh, frames, coms, masses, gravity=gravity, payload_mass=payload,
                       payload_com=tuple(getattr(o, "payload_com", (0.0, 0.0, 0.0))))
    return loads, limit


# ----------------------------------------------------------------------------- kernel value


def inactive_body():
    """The physical side that checks nothing (the paper's skeleton with box obstacles,
    radius 0, no loads): a :class:`~modarm.design._body_kernels.NoBody`, for which the
    kernels compile and run no physical term, so results are bit-identical to the skeleton
    model."""
    from modarm.design._body_kernels import NoBody

    return NoBody(0, np.zeros(0))


def _no_loads():
    """Loads of nothing (a :class:`BodyProblem` whose torque requirement is off)."""
    from modarm.kinematics.statics import Loads

    return Loads(np.zeros(0, np.int64), np.zeros((0, 3)), np.zeros(0), 0.0, np.zeros(3),
                 np.eye(4), np.zeros(0, np.bool_), np.zeros(0, np.int64), np.zeros(3))


def needs_bodies(task) -> bool:
    """Whether a task's designs need the physical model beyond the skeleton kernel: a
    non-box obstacle, a link radius (self-collision of the paper's capsules), a payload, or
    a module database (bodies with geometry and masses)."""
    o = task.options
    return bool(task.uses_module_db or any(not _is_box(ob) for ob in task.obstacles)
                or float(o.link_radius) > 0.0 or float(getattr(o, "payload_mass", 0.0)) > 0.0)


def body_problem(task, dh, *, anchors=None, chain_model=None, db=None):
    """The physical side of one assembly's penalty for the kernels.

    The paper's catalog with only box obstacles keeps the skeleton-vs-boxes term (bit for
    bit) and adds the self-collision of its capsules when ``link_radius > 0``; any other
    obstacle, or a module database whose bodies carry geometry, switches the obstacle term
    to the collision model (robot shapes against every obstacle).
    """
    from modarm.design._body_kernels import BodyProblem

    if not needs_bodies(task):
        return inactive_body()
    char = float(task.options.characteristic_length)
    shapes, meshes = task_obstacles(task)
    if chain_model is None:
        idx, local = anchors
        r = float(task.options.link_radius)
        bodies, adjacent = skeleton_bodies(idx, local, r)
        collide = int(any(not _is_box(ob) for ob in task.obstacles))
    else:
        bodies, adjacent = kit_bodies(chain_model, db)
        collide = int(any(b.shapes for b in bodies))
        if not collide:   # no geometry in the DB: the skeleton term, as before
            idx, local = chain_model.skeleton_frame, chain_model.skeleton_local
            bodies, adjacent = skeleton_bodies(idx, local, float(task.options.link_radius))
    has_volume = any(_has_volume(s) for b in bodies for s in b.shapes)
    pairs = None
    if has_volume:    # timor's pairs of an assembly keep the overlaps at q = 0
        home = None if chain_model is not None and collide else fk_frames_ref(
            dh, np.zeros(dh.dof))
        pairs = self_collision_pairs(bodies, home, adjacent)
    cm = collision_model(bodies, shapes if collide else (), meshes if collide else (), pairs)
    loads, limit = _loads(task, dh, chain_model)
    if loads is None or not np.isfinite(limit).any():
        return BodyProblem(collide, cm, 0, _no_loads(), np.zeros(0), char)
    return BodyProblem(collide, cm, 1, loads, np.ascontiguousarray(limit, float), char)


def _has_volume(s) -> bool:
    """A shape with volume (a zero-radius capsule is a segment: it cannot self-collide)."""
    if s.kind == gs.CAPSULE:
        return float(s.params[0]) > 0.0 or float(s.margin) > 0.0
    return True
