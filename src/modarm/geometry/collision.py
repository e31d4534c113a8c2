"""Collision model of a robot: bodies anchored to D-H frames, obstacles, self-collision pairs.

A robot body moves with one D-H frame (``frame``, 0..n; frame 0 is the base) and carries
convex shapes placed by ``frame_T_body @ shape.pose`` (:class:`Body`). A posture is given by
its D-H frames ``frames`` of shape ``(..., n + 1, 4, 4)`` (``modarm.kinematics.fk_frames``,
or the NumPy ``fk_frames_ref``), so this layer knows nothing of chains or tasks.

Obstacles are world-fixed shapes (boxes, cylinders, spheres, capsules, convex pieces) and
triangle meshes (:mod:`modarm.geometry.mesh`).

Terms (each a sum of penetration depths, :mod:`modarm.geometry._collide` and
:mod:`modarm.geometry._mesh` say how each pair is measured; all are 0 when apart or only
touching and continuous in the posture):

* :func:`obstacle_penetration` - every robot shape against every obstacle;
* :func:`self_penetration` - the shape pairs of :func:`self_collision_pairs`: shapes of
  different bodies, not adjacent, not moving rigidly together, and (optionally, what SRDF
  ``disable_collisions`` entries do) not already overlapping at the home posture.

For numba callers, one :class:`CollisionModel` value carries everything
(:func:`collision_model`); per posture the kernels :func:`modarm.geometry._collide.place`,
``obstacle_total``, ``self_total`` and :func:`modarm.geometry._mesh.mesh_total` take it
apart (see :func:`posture_terms`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from modarm._jit import kernel_array, njit
from modarm.geometry import _collide as _c
from modarm.geometry import _mesh as _m
from modarm.geometry import shapes as gs
from modarm.geometry._gjk import make_workspace
from modarm.geometry.boxes import TOUCH_RTOL
from modarm.geometry.mesh import MeshArrays, TriangleMesh, empty_mesh_arrays, mesh_arrays


@dataclass(frozen=True, eq=False)
class Body:
    """A rigid body of the robot: shapes carried by D-H frame ``frame``.

    Parameters
    ----------
    frame : int
        The D-H frame (0..n) the body moves with.
    shapes : tuple of Shape
        Its collision shapes, posed in the body frame.
    frame_T_body : (4, 4)
        The body frame in the D-H frame (``modarm.kinematics.dh_extract.rigid_anchors``).
    name : str
    """

    frame: int
    shapes: tuple
    frame_T_body: np.ndarray = field(default_factory=lambda: np.eye(4))
    name: str = ""


def robot_shapes(bodies) -> gs.ShapeArrays:
    """The shapes of all bodies, in the D-H frames they move with, as ShapeArrays."""
    shapes, frames, owner = [], [], []
    for b, body in enumerate(bodies):
        T = np.asarray(body.frame_T_body, dtype=float)
        for s in body.shapes:
            if s.kind == gs.CAPSULE and s.frame_b is not None:
                if not np.allclose(T, np.eye(4)):
                    raise ValueError(f"body {body.name or b}: a capsule spanning two frames "
                                     "needs frame_T_body = identity")
                shapes.append(s)
            else:
                shapes.append(gs.transformed(s, T))
            frames.append(int(body.frame))
            owner.append(b)
    return gs.pack(shapes, frames, owner)


def skeleton_bodies(frame_index, local_points, radius: float):
    """Capsule bodies around a skeleton polyline (the paper's links, DESIGN.md).

    Segment k joins point k (moving with frame ``frame_index[k]``) and point k + 1 (frame
    ``frame_index[k + 1]``), thickened by ``radius`` - every segment, as the design
    penalty's skeleton term counts them, so that against boxes the model gives that term's
    numbers bit for bit (radius 0 included).

    Returns
    -------
    bodies : list of Body
        One per segment, in skeleton order.
    adjacent : list of (int, int)
        Consecutive segments (they share a skeleton point, so they always touch).
    """
    idx = np.asarray(frame_index, dtype=np.int64)
    pts = np.asarray(local_points, dtype=float)
    bodies = [Body(int(idx[k]), (gs.capsule(pts[k], pts[k + 1], radius,
                                            frame_b=int(idx[k + 1] - idx[k])),),
                   name=f"segment {k}")
              for k in range(len(idx) - 1)]
    return bodies, [(i, i + 1) for i in range(len(bodies) - 1)]


def obstacle_shapes_from_boxes(boxes_T, boxes_half) -> list[gs.Shape]:
    """Box obstacles from ``boxes.boxes_from_task`` arrays (half extents kept exactly)."""
    return [gs.Shape(gs.BOX, np.array(T, dtype=float), np.r_[np.asarray(h, float), np.zeros(5)])
            for T, h in zip(boxes_T, boxes_half)]


def cobra_obstacles(obstacles, resolve=None) -> tuple[list[gs.Shape], list[TriangleMesh]]:
    """The collision geometry of CoBRA task obstacles (``task["obstacles"]``).

    Each ``collision`` entry ``{type, parameters, pose}`` (pose in the world) becomes a
    primitive shape (box, cylinder, sphere, capsule; :func:`shapes.from_cobra`) or, for a
    ``mesh``, a :class:`TriangleMesh` read once, scaled by ``parameters.scale`` and placed.
    ``resolve(file) -> path`` finds mesh files (default: as written).

    Returns
    -------
    shapes, meshes : list of Shape, list of TriangleMesh
    """
    from modarm.geometry.mesh import load_mesh

    shapes, meshes = [], []
    for k, ob in enumerate(obstacles):
        for g in ob.get("collision", []):
            if g.get("type") == "mesh":
                prm = g.get("parameters", {})
                if "file" not in prm:
                    raise ValueError(f"obstacles[{k}]: a mesh needs parameters.file")
                path = prm["file"] if resolve is None else resolve(prm["file"])
                pose = gs._rigid(g.get("pose", np.eye(4)), f"obstacles[{k}] mesh pose")
                meshes.append(load_mesh(path, prm.get("scale", 1.0), pose))
            else:
                shapes.extend(gs.from_cobra(g))
    return shapes, meshes


class CollisionModel(NamedTuple):
    """Everything the collision kernels need, one value (STYLE.md principle 13).

    ``robot`` shapes move with D-H frames; ``obstacles`` and ``meshes`` are fixed in the
    world; ``pairs`` (K, 2) are the robot shape pairs checked for self-collision;
    ``obstacle_state`` is the obstacles' placement (computed once); ``rtol`` the touching
    tolerance.
    """

    robot: gs.ShapeArrays
    obstacles: gs.ShapeArrays
    meshes: MeshArrays
    pairs: np.ndarray
    obstacle_state: tuple
    rtol: float

    @property
    def n_frames(self) -> int:
        """The number of D-H frames the robot's shapes need (max frame index + 1)."""
        f = np.concatenate([self.robot.frame, self.robot.frame_b, [0]])
        return int(f.max()) + 1


def collision_model(robot, obstacles=(), meshes=(), pairs=None,
                    rtol: float = TOUCH_RTOL) -> CollisionModel:
    """Build the one value the kernels take.

    Parameters
    ----------
    robot : sequence of Body, or ShapeArrays
    obstacles : sequence of Shape
        World-fixed primitive obstacles.
    meshes : sequence of TriangleMesh or MeshArrays
        Mesh obstacles in world coordinates (``mesh.load_mesh(path, scale, world_T_mesh)``).
    pairs : (K, 2) int, optional
        Robot shape pairs for self-collision (default: none; see
        :func:`self_collision_pairs`).
    rtol : float
        Touching tolerance relative to the coordinates' scale.
    """
    rob = robot if isinstance(robot, gs.ShapeArrays) else robot_shapes(robot)
    obs = gs.pack(obstacles)
    if isinstance(meshes, MeshArrays):
        mesh = meshes
    else:
        meshes = list(meshes)
        mesh = mesh_arrays(meshes) if meshes else empty_mesh_arrays()
        for m in meshes:
            if not isinstance(m, TriangleMesh):
                raise TypeError(f"meshes: expected TriangleMesh, got {type(m).__name__}")
    pairs = np.zeros((0, 2), np.int64) if pairs is None else np.asarray(pairs, np.int64)
    pairs = pairs.reshape(-1, 2)
    if pairs.size and (pairs.min() < 0 or pairs.max() >= rob.n):
        raise ValueError(f"pairs: expected shape indices in 0..{rob.n - 1}")
    return CollisionModel(rob, obs, mesh, kernel_array(pairs), _c.world_state(obs),
                          float(rtol))


# ----------------------------------------------------------------------------- kernels


@njit(cache=True, inline="always", _nrt=False)
def posture_terms(model, frames, st, ws, stack):
    """(obstacle total, self total) of one posture; NaN when a coordinate is not finite.

    ``st = _collide.make_state(model.robot.kind.shape[0])``, ``ws = _gjk.make_workspace()``,
    ``stack = _mesh.make_stack()``: scratch made once by the caller. Compiled without
    numba's reference counting (``_nrt=False``), like every kernel it calls: a caller in a
    hot loop should be too (array arguments otherwise cost an incref/decref each per call).
    """
    rob = model.robot
    if not _c.place(rob, frames, st):
        return math.nan, math.nan
    obs = 0.0
    slf = 0.0
    if model.obstacles.kind.shape[0] > 0:  # (a call passes ~50 arrays: skip empty terms)
        obs = _c.obstacle_total(rob, st, model.obstacles, model.obstacle_state, model.rtol, ws)
    if model.meshes.obs_cstart.shape[0] > 0:
        obs += _m.mesh_total(rob, st, model.meshes, model.rtol, ws, stack)
    if model.pairs.shape[0] > 0:
        slf = _c.self_total(rob, st, model.pairs, model.rtol, ws)
    return obs, slf


@njit(cache=True, _nrt=False)
def _totals_loop(model, frames, st, ws, stack, out_obs, out_self):
    for n in range(frames.shape[0]):
        o, s = posture_terms(model, frames[n], st, ws, stack)
        out_obs[n] = o
        out_self[n] = s


@njit(cache=True)
def _totals_batch(model, frames, out_obs, out_self):
    _totals_loop(model, frames, _c.make_state(model.robot.kind.shape[0]), make_workspace(),
                 _m.make_stack(), out_obs, out_self)


@njit(cache=True, _nrt=False)
def _breakdown_loop(model, frames, st, ws, stack, out_obs, out_self):
    O = model.obstacles.kind.shape[0]
    for n in range(frames.shape[0]):
        if not _c.place(model.robot, frames[n], st):
            out_obs[n] = math.nan
            out_self[n] = math.nan
            continue
        _c.obstacle_terms(model.robot, st, model.obstacles, model.obstacle_state, model.rtol,
                          ws, out_obs[n, :, :O])
        _m.mesh_terms(model.robot, st, model.meshes, model.rtol, ws, stack, out_obs[n, :, O:])
        _c.self_terms(model.robot, st, model.pairs, model.rtol, ws, out_self[n])


@njit(cache=True)
def _breakdown_batch(model, frames, out_obs, out_self):
    _breakdown_loop(model, frames, _c.make_state(model.robot.kind.shape[0]), make_workspace(),
                    _m.make_stack(), out_obs, out_self)


def _frames(model: CollisionModel, frames):
    F = np.asarray(frames, dtype=np.float64)
    if F.ndim < 3 or F.shape[-2:] != (4, 4):
        raise ValueError(f"frames must have shape (..., n + 1, 4, 4), got {F.shape}")
    if F.shape[-3] < model.n_frames:
        raise ValueError(f"frames: the robot's shapes need {model.n_frames} D-H frames, "
                         f"got {F.shape[-3]}")
    shape = F.shape[:-3]
    return np.ascontiguousarray(F.reshape((-1,) + F.shape[-3:])), shape


def penetration(model: CollisionModel, frames) -> tuple[np.ndarray, np.ndarray]:
    """Obstacle and self-collision totals per posture.

    Parameters
    ----------
    model : CollisionModel
    frames : array_like, shape (..., n + 1, 4, 4)
        D-H frames of each posture.

    Returns
    -------
    obstacle, self : ndarray, shape (...)
        Sums of penetration depths (NaN for a posture with non-finite frames).
    """
    F, shape = _frames(model, frames)
    o = np.empty(F.shape[0])
    s = np.empty(F.shape[0])
    _totals_batch(model, F, o, s)
    return o.reshape(shape), s.reshape(shape)


def obstacle_penetration(model: CollisionModel, frames) -> np.ndarray:
    """Sum over robot shapes and obstacles of the penetration depth, per posture (...)."""
    return penetration(model, frames)[0]


def self_penetration(model: CollisionModel, frames) -> np.ndarray:
    """Sum over the model's self-collision pairs of the penetration depth, per posture."""
    return penetration(model, frames)[1]


def penetration_breakdown(model: CollisionModel, frames) -> tuple[np.ndarray, np.ndarray]:
    """Every term: which robot shape enters which obstacle, which pair collides.

    Returns
    -------
    obstacle : ndarray, shape (..., S, O + M)
        Depth of robot shape s in primitive obstacle o (first O columns) and in mesh
        obstacle m (last M columns).
    self : ndarray, shape (..., K)
        Depth of each pair of ``model.pairs``.
    """
    F, shape = _frames(model, frames)
    S, O, M = model.robot.n, model.obstacles.n, model.meshes.n_obstacles
    o = np.zeros((F.shape[0], S, O + M))
    s = np.zeros((F.shape[0], model.pairs.shape[0]))
    _breakdown_batch(model, F, o, s)
    return o.reshape(shape + (S, O + M)), s.reshape(shape + (model.pairs.shape[0],))


# ------------------------------------------------------------------- self-collision pairs


def self_collision_pairs(robot, home_frames, adjacent=(), rtol: float = TOUCH_RTOL):
    """The robot shape pairs that self-collision must check.

    A pair (i, j) of shapes is dropped when

    * both belong to the same body, or to two bodies listed in ``adjacent`` (bodies joined
      by a joint or a connector: they touch by construction);
    * both move with the same D-H frame(s) (rigidly together: their depth never changes);
    * they already overlap at the home posture ``home_frames`` (SRDF-style disabled pairs:
      a collision there is taken as the modules' design, not a fault - and it can never be
      detected later). ``home_frames=None`` skips this rule: timor-python builds the robot
      of a module assembly (``ModuleAssembly.to_pin_robot``, what its solution checker
      uses) with every pair of bodies on different joints except those joined by one joint
      (``via_joint``), overlapping at q = 0 or not (only ``PinRobot``'s own constructor
      drops home overlaps, and an assembly's robot is built empty and grown).

    Parameters
    ----------
    robot : sequence of Body, or ShapeArrays
    home_frames : array_like, shape (n + 1, 4, 4), or None
        D-H frames of the home posture (e.g. ``fk_frames(chain, zeros)``); None: no pair is
        dropped for overlapping there.
    adjacent : iterable of (int, int)
        Body index pairs.

    Returns
    -------
    pairs : ndarray of int, shape (K, 2)
        Shape index pairs (i < j) into ``robot_shapes(robot)``.
    """
    rob = robot if isinstance(robot, gs.ShapeArrays) else robot_shapes(robot)
    adj = {tuple(sorted(map(int, p))) for p in adjacent}
    cand = []
    for i in range(rob.n):
        for j in range(i + 1, rob.n):
            bi, bj = int(rob.body[i]), int(rob.body[j])
            if bi == bj or (min(bi, bj), max(bi, bj)) in adj:
                continue
            fi = {int(rob.frame[i]), int(rob.frame_b[i])}
            fj = {int(rob.frame[j]), int(rob.frame_b[j])}
            if len(fi) == 1 and fi == fj:
                continue
            cand.append((i, j))
    cand = np.array(cand, np.int64).reshape(-1, 2)
    if not len(cand) or home_frames is None:
        return np.ascontiguousarray(cand)
    H = np.asarray(home_frames, dtype=float)[None]
    model = collision_model(rob, pairs=cand, rtol=rtol)
    _, home = penetration_breakdown(model, H)
    return np.ascontiguousarray(cand[home[0] == 0.0])
