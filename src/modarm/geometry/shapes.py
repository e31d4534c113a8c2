"""Convex collision shapes with a pose, and their flat array encoding for the numba kernels.

Every shape is a convex *core* thickened by a *margin* (the radius of a sphere or capsule, 0
for the others):

=========  =====================================  ==========================================
kind       core                                   parameters
=========  =====================================  ==========================================
sphere     its centre (a point)                   ``radius``
capsule    the segment between two end points     ``radius``, end points ``a``, ``b``
box        the box ``|x_i| <= h_i``               half extents ``h`` (3,)
cylinder   ``x^2 + y^2 <= r^2``, ``|z| <= h``     ``radius``, ``half_length``
convex     the convex hull of its vertices        vertices (V, 3)
=========  =====================================  ==========================================

Boxes, cylinders and convex pieces are expressed in their own frame, ``pose`` (4, 4) placing
it in the frame that carries the shape (a D-H frame of the robot, or the world for an
obstacle). A box and a cylinder are centred on their frame's origin, the cylinder's axis
being its z axis, as in CoBRA/timor and coal (``cylinder{r, z}`` there has full length z).

A capsule's end points are given directly (each may move with a different D-H frame: the
paper's links are capsules around skeleton segments whose ends belong to consecutive
frames), as is a sphere's centre (``pose``'s origin).

:class:`ShapeArrays` is the flat encoding every kernel takes (STYLE.md principle 13): one
record of arrays, built once, with the D-H frame index each shape moves with (``-1``: the
world) and the body it belongs to.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

#: shape kinds (the ``kind`` column of :class:`ShapeArrays`)
SPHERE, CAPSULE, BOX, CYLINDER, CONVEX = 0, 1, 2, 3, 4
#: a triangle of a mesh obstacle (used inside the mesh kernels only)
TRIANGLE = 5
KIND_NAMES = ("sphere", "capsule", "box", "cylinder", "convex", "triangle")

#: the world "frame index" of obstacle shapes
WORLD = -1


def _rigid(T, what: str) -> np.ndarray:
    T = np.array(T, dtype=float)
    if T.shape != (4, 4):
        raise ValueError(f"{what}: expected a 4x4 pose, got shape {T.shape}")
    R = T[:3, :3]
    if (not np.all(np.isfinite(T)) or np.abs(R.T @ R - np.eye(3)).max() > 1e-6
            or np.linalg.det(R) < 0 or np.abs(T[3] - [0, 0, 0, 1]).max() > 1e-12):
        raise ValueError(f"{what}: expected a rigid transform, got {T.tolist()}")
    return T


def _nonneg(x, what: str) -> float:
    x = float(x)
    if not (np.isfinite(x) and x >= 0.0):
        raise ValueError(f"{what}: expected a finite number >= 0, got {x}")
    return x


@dataclass(frozen=True, eq=False)
class Shape:
    """One convex collision shape. Build it with :func:`sphere`, :func:`capsule`, :func:`box`,
    :func:`cylinder` or :func:`convex`, which validate their input.

    Attributes
    ----------
    kind : int
        One of ``SPHERE, CAPSULE, BOX, CYLINDER, CONVEX``.
    pose : ndarray, shape (4, 4)
        The shape's frame in the frame that carries it (for a capsule: identity).
    params : ndarray, shape (8,)
        sphere ``[r]``; capsule ``[r, a (3), b (3)]``; box ``[hx, hy, hz]``; cylinder
        ``[r, half_length]``; convex: the centre (3) and half extents (3) of the vertices'
        bounding box in the shape's frame.
    vertices : ndarray, shape (V, 3)
        A convex piece's vertices in its own frame (empty for the others).
    frame_b : int or None
        For a capsule whose end ``b`` moves with another frame than end ``a``: the offset of
        that frame relative to the body's frame index (see :class:`Body`); None otherwise.
    """

    kind: int
    pose: np.ndarray
    params: np.ndarray
    vertices: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    frame_b: int | None = None

    @property
    def margin(self) -> float:
        """Radius added around the core (sphere, capsule), else 0."""
        return float(self.params[0]) if self.kind in (SPHERE, CAPSULE) else 0.0

    def __repr__(self):
        return f"Shape({KIND_NAMES[self.kind]}, params={self.params[:7].round(6).tolist()})"


def _params(*values) -> np.ndarray:
    p = np.zeros(8)
    flat = np.concatenate([np.atleast_1d(np.asarray(v, dtype=float)) for v in values])
    p[: flat.size] = flat
    return p


def sphere(radius: float, pose=None) -> Shape:
    """A sphere of ``radius`` centred on ``pose``'s origin."""
    T = np.eye(4) if pose is None else _rigid(pose, "sphere pose")
    return Shape(SPHERE, T, _params(_nonneg(radius, "sphere radius")))


def capsule(a, b, radius: float, frame_b: int | None = None) -> Shape:
    """The capsule of all points within ``radius`` of the segment ``a``-``b`` (3-vectors).

    ``frame_b`` (advanced): end ``b`` is given in another frame than end ``a`` (see
    :func:`modarm.geometry.collision.skeleton_bodies`).
    """
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    if a.shape != (3,) or b.shape != (3,) or not (np.all(np.isfinite(a))
                                                   and np.all(np.isfinite(b))):
        raise ValueError(f"capsule end points: expected two finite 3-vectors, got {a}, {b}")
    return Shape(CAPSULE, np.eye(4), _params(_nonneg(radius, "capsule radius"), a, b),
                 frame_b=frame_b)


def capsule_z(radius: float, length: float, pose=None) -> Shape:
    """A capsule along the z axis of ``pose``, centred on its origin (coal's convention)."""
    T = np.eye(4) if pose is None else _rigid(pose, "capsule pose")
    h = _nonneg(length, "capsule length") / 2.0
    return capsule(T[:3, 3] - h * T[:3, 2], T[:3, 3] + h * T[:3, 2], radius)


def box(size, pose=None) -> Shape:
    """A box with full side lengths ``size`` (3,), centred on ``pose`` (CoBRA ``box{x,y,z}``)."""
    size = np.asarray(size, dtype=float)
    if size.shape != (3,) or not np.all(np.isfinite(size)) or np.any(size < 0):
        raise ValueError(f"box size: expected three finite lengths >= 0, got {size}")
    T = np.eye(4) if pose is None else _rigid(pose, "box pose")
    return Shape(BOX, T, _params(size / 2.0))


def cylinder(radius: float, length: float, pose=None) -> Shape:
    """A cylinder along ``pose``'s z axis, centred on its origin (CoBRA ``cylinder{r, z}``)."""
    T = np.eye(4) if pose is None else _rigid(pose, "cylinder pose")
    return Shape(CYLINDER, T, _params(_nonneg(radius, "cylinder radius"),
                                      _nonneg(length, "cylinder length") / 2.0))


def convex(vertices, pose=None) -> Shape:
    """The convex hull of ``vertices`` (V, 3), given in ``pose``'s frame.

    Only the hull's vertices are kept (scipy's Qhull); a non-convex point set stands for its
    hull (that is what a convex decomposition's piece means).
    """
    v = np.asarray(vertices, dtype=float)
    if v.ndim != 2 or v.shape[1] != 3 or v.shape[0] < 1 or not np.all(np.isfinite(v)):
        raise ValueError(f"convex vertices: expected a finite (V, 3) array, got {v.shape}")
    T = np.eye(4) if pose is None else _rigid(pose, "convex pose")
    hv = hull_vertices(v)
    lo, hi = hv.min(axis=0), hv.max(axis=0)
    return Shape(CONVEX, T, _params((lo + hi) / 2.0, (hi - lo) / 2.0), hv)


def hull_vertices(v: np.ndarray) -> np.ndarray:
    """The vertices of the convex hull of points (V, 3) (all of them if the set is flat)."""
    v = np.unique(np.asarray(v, dtype=float), axis=0)
    if v.shape[0] <= 4:
        return np.ascontiguousarray(v)
    from scipy.spatial import ConvexHull, QhullError

    try:
        return np.ascontiguousarray(v[np.sort(ConvexHull(v).vertices)])
    except QhullError:  # flat or degenerate: every point may be a support point
        return np.ascontiguousarray(v)


def transformed(shape: Shape, T) -> Shape:
    """The same shape carried by ``T @`` its frame (capsule end points transformed)."""
    T = np.asarray(T, dtype=float)
    if shape.kind == CAPSULE:
        if shape.frame_b is not None:
            raise ValueError("a capsule spanning two frames cannot be moved rigidly")
        p = shape.params.copy()
        p[1:4] = T[:3, :3] @ p[1:4] + T[:3, 3]
        p[4:7] = T[:3, :3] @ p[4:7] + T[:3, 3]
        return Shape(CAPSULE, np.eye(4), p)
    return Shape(shape.kind, T @ shape.pose, shape.params, shape.vertices, shape.frame_b)


def from_cobra(geometry: dict, resolve=None) -> list[Shape]:
    """Shapes of one CoBRA/timor collision geometry ``{type, parameters, pose}``.

    ``box{x, y, z}`` (full sides), ``cylinder{r, z}`` (full length), ``sphere{r}``,
    ``capsule{r, z}`` (coal's: length z along the axis), and ``mesh{file, scale}`` where the
    file is a VRML convex decomposition (``.wrl``: one convex piece per ``IndexedFaceSet``)
    - other mesh files are triangle meshes, obstacles only (:mod:`modarm.geometry.mesh`).
    ``resolve(file) -> path`` finds a mesh file (default: the path itself).

    Raises
    ------
    ValueError
        An unknown type, a bad parameter or pose (one line saying which).
    """
    kind = geometry.get("type")
    prm = geometry.get("parameters", {})
    pose = _rigid(geometry.get("pose", np.eye(4)), f"{kind} pose")
    try:
        if kind == "box":
            return [box([prm["x"], prm["y"], prm["z"]], pose)]
        if kind == "cylinder":
            return [cylinder(prm.get("r", prm.get("radius")), prm.get("z", prm.get("length")),
                             pose)]
        if kind == "sphere":
            return [sphere(prm.get("r", prm.get("radius")), pose)]
        if kind == "capsule":
            return [capsule_z(prm.get("r", prm.get("radius")), prm.get("z", prm.get("length")),
                              pose)]
    except (KeyError, TypeError) as e:
        raise ValueError(f"{kind} parameters: expected {e} in {prm}") from None
    if kind == "mesh":
        from modarm.geometry import mesh as gm

        path = prm["file"] if resolve is None else resolve(prm["file"])
        if str(path).lower().endswith(".wrl"):
            scale = gm.scale_vector(prm.get("scale", 1.0))
            return [convex(v * scale, pose) for v, _ in gm.read_wrl(path)]
        raise ValueError(f"mesh {path}: a robot body's mesh must be a convex decomposition "
                         "(.wrl); triangle meshes are obstacles (modarm.geometry.mesh)")
    raise ValueError(f"geometry type: expected box, cylinder, sphere, capsule or mesh, got {kind!r}")


# ------------------------------------------------------------------------ flat encoding


class ShapeArrays(NamedTuple):
    """Shapes as flat arrays for the numba kernels (one record, built once).

    S shapes; ``kind`` etc. as in :class:`Shape`. Shape s moves with D-H frame ``frame[s]``
    (``-1``: fixed in the world); its pose there is ``local_T[s]``. A capsule's end ``a``
    is ``params[s, 1:4]`` in frame ``frame[s]``, end ``b`` is ``params[s, 4:7]`` in frame
    ``frame_b[s]``. Convex pieces' vertices are ``verts[vstart[s]:vstart[s] + vcount[s]]``
    in the shape's own frame.
    """

    kind: np.ndarray      # int64 (S,)
    frame: np.ndarray     # int64 (S,)
    frame_b: np.ndarray   # int64 (S,)
    body: np.ndarray      # int64 (S,)
    local_T: np.ndarray   # float64 (S, 4, 4)
    params: np.ndarray    # float64 (S, 8)
    margin: np.ndarray    # float64 (S,)
    vstart: np.ndarray    # int64 (S,)
    vcount: np.ndarray    # int64 (S,)
    verts: np.ndarray     # float64 (V, 3)

    @property
    def n(self) -> int:
        """Number of shapes."""
        return int(self.kind.shape[0])


def pack(shapes, frames=None, bodies=None) -> ShapeArrays:
    """Pack shapes into :class:`ShapeArrays`.

    Parameters
    ----------
    shapes : sequence of Shape
    frames : sequence of int, optional
        The D-H frame index each shape moves with (default: ``WORLD`` for all). A capsule
        with ``frame_b`` set has its end ``b`` in frame ``frames[s] + frame_b``.
    bodies : sequence of int, optional
        The body each shape belongs to (default: one body per shape).
    """
    shapes = list(shapes)
    S = len(shapes)
    frames = np.full(S, WORLD, np.int64) if frames is None else np.asarray(frames, np.int64)
    bodies = np.arange(S, dtype=np.int64) if bodies is None else np.asarray(bodies, np.int64)
    if frames.shape != (S,) or bodies.shape != (S,):
        raise ValueError(f"frames and bodies must have shape ({S},)")
    kind = np.array([s.kind for s in shapes], np.int64).reshape(S)
    frame_b = np.array([f + (s.frame_b or 0) if s.kind == CAPSULE else f
                        for s, f in zip(shapes, frames)], np.int64).reshape(S)
    local_T = np.array([s.pose for s in shapes], float).reshape(S, 4, 4)
    params = np.array([s.params for s in shapes], float).reshape(S, 8)
    margin = np.array([s.margin for s in shapes], float).reshape(S)
    counts = np.array([s.vertices.shape[0] for s in shapes], np.int64).reshape(S)
    starts = np.concatenate([[0], np.cumsum(counts)[:-1]]).astype(np.int64) if S else counts
    verts = (np.concatenate([s.vertices for s in shapes]) if counts.sum()
             else np.zeros((1, 3)))
    return ShapeArrays(kind, frames, frame_b, bodies, np.ascontiguousarray(local_T),
                       np.ascontiguousarray(params), margin, starts, counts,
                       np.ascontiguousarray(verts, dtype=float))


def empty_arrays() -> ShapeArrays:
    """No shapes."""
    return pack([])
