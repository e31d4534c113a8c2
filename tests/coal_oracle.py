"""An independent collision oracle for design tests: coal (pinocchio's collision library) on
the module bodies placed by the module DB's own composition (modules.chain.walk, no D-H)."""

import numpy as np

from modarm.design.bodies import geometry_shapes
from modarm.geometry import shapes as gs
from modarm.modules.chain import walk


def coal_shape(coal, s):
    """(coal geometry, its pose in the shape's frame) of a modarm Shape."""
    if s.kind == gs.SPHERE:
        return coal.Sphere(s.params[0]), s.pose
    if s.kind == gs.CAPSULE:
        a, b = s.params[1:4], s.params[4:7]
        z = b - a
        L = float(np.linalg.norm(z))
        R = np.eye(3)
        if L > 0:
            z = z / L
            x = np.cross(z, [1.0, 0, 0] if abs(z[0]) < 0.9 else [0, 1.0, 0])
            x /= np.linalg.norm(x)
            R = np.stack([x, np.cross(z, x), z], axis=1)
        T = np.eye(4)
        T[:3, :3] = R
        T[:3, 3] = (a + b) / 2
        return coal.Capsule(s.params[0], L), s.pose @ T
    if s.kind == gs.BOX:
        return coal.Box(*(2 * s.params[:3])), s.pose
    if s.kind == gs.CYLINDER:
        return coal.Cylinder(s.params[0], 2 * s.params[1]), s.pose
    v = coal.StdVec_Vec3s()
    for x in s.vertices:
        v.append(np.asarray(x, float))
    return coal.Convex.convexHull(v, False, ""), s.pose


def _transform(coal, T):
    return coal.Transform3s(np.asarray(T[:3, :3], float), np.asarray(T[:3, 3], float))


def world_bodies(cm, db, q):
    """[(body index, [(coal geometry, world pose)])] of a compiled chain at joint values q."""
    import coal

    w = walk(cm.chain, db, q, base_pose=cm.base_pose)
    out = []
    for b, (e, bid, frame, pose) in enumerate(w.bodies):
        geoms = []
        for g in cm.collision[b]:
            for s in geometry_shapes(g):
                geom, T = coal_shape(coal, s)
                geoms.append((geom, np.asarray(pose) @ T))
        out.append(geoms)
    return out


def min_distance(coal, ga, Ta, gb, Tb) -> float:
    req = coal.DistanceRequest()
    res = coal.DistanceResult()
    coal.distance(ga, _transform(coal, Ta), gb, _transform(coal, Tb), req, res)
    return float(res.min_distance)


def collides(coal, ga, Ta, gb, Tb) -> bool:
    req = coal.CollisionRequest()
    res = coal.CollisionResult()
    coal.collide(ga, _transform(coal, Ta), gb, _transform(coal, Tb), req, res)
    return bool(res.isCollision())
