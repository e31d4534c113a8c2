"""Skeleton clearance: exact distances per shape, numba kernel = NumPy reference."""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).parent))
from motion_data import mixed_scene, planar3, pose, spatial_rp

from modarm.motion import PathChecker, Scene
from modarm.task.model import Box, Capsule, Cylinder, Mesh, Sphere


def _poly(*pts):
    return np.array(pts, dtype=float)


def test_sphere_capsule_cylinder_box_distances_by_hand():
    line = _poly([-2, 0, 0], [2, 0, 0])
    s = Scene((Sphere(pose(p=(0, 1.5, 0)), 0.5),))
    assert s.clearance(line) == pytest.approx(1.0)
    s = Scene((Sphere(pose(p=(3, 0, 0)), 0.25),))
    assert s.clearance(line) == pytest.approx(0.75)             # beyond the end point
    # a capsule along z through (0, 2, 0): distance 2 - r
    s = Scene((Capsule(pose(p=(0, 2, 0)), 0.5, 1.0),))
    assert s.clearance(line) == pytest.approx(1.5)
    # parallel capsule (axis along x), offset 1 in z: distance 1 - r
    Rx = np.array([[0, 0, 1], [0, 1, 0], [-1, 0, 0]], float)      # z axis -> x
    s = Scene((Capsule(pose(Rx, (0.5, 0, 1.0)), 0.25, 1.0),))
    assert s.clearance(line) == pytest.approx(0.75)
    # cylinder r 0.5, length 1 (|z| <= 0.5) about z at (0, 0, 2): the line at z = 0 is 1.5 below
    s = Scene((Cylinder(pose(p=(0, 0, 2.0)), 0.5, 1.0),))
    assert s.clearance(line) == pytest.approx(1.5, abs=1e-12)
    # beside it: the segment x = 1, z in [-1, 1] is 0.5 from the side
    s = Scene((Cylinder(pose(), 0.5, 1.0),))
    assert s.clearance(_poly([1, 0, -1], [1, 0, 1])) == pytest.approx(0.5, abs=1e-12)
    # corner: the point (1, 0, 1) is sqrt(0.5^2 + 0.5^2) from the rim
    assert s.clearance(_poly([1, 0, 1], [1, 0, 1])) == pytest.approx(math.sqrt(0.5), abs=1e-12)
    # through it: deepest point of the z axis segment is 0.5 inside (the radius)
    assert s.clearance(_poly([0, 0, -2], [0, 0, 2])) == pytest.approx(-0.5, abs=1e-12)
    # a box: the line through it at depth 0.2 below its top face
    s = Scene((Box((0, 0, -0.3), (0, 0, 0), (1.0, 1.0, 1.0)),))
    assert s.clearance(line) == pytest.approx(-0.2)
    # the link radius thickens the skeleton
    s = Scene((Sphere(pose(p=(0, 1.5, 0)), 0.5),), radius=0.1)
    assert s.clearance(line) == pytest.approx(0.9)


def test_touching_is_not_a_collision():
    s = Scene((Box((0, 0, -0.5), (0, 0, 0), (1, 1, 1)),), scale=1.0)
    on_face = _poly([-0.5, 0, 0], [0.5, 0, 0])
    assert s.clearance(on_face) == pytest.approx(0.0, abs=1e-15)
    assert not s.collides(on_face)
    assert s.collides(on_face - [0, 0, 1e-6])


@pytest.mark.parametrize("make", [planar3, spatial_rp])
def test_kernel_clearance_equals_the_numpy_reference(make):
    sk = make()
    sc = mixed_scene(radius=0.05)
    ch = PathChecker(sk, sc)
    rng = np.random.default_rng(2)
    q = rng.uniform(sk.dh.q_min, sk.dh.q_max, size=(300, sk.n))
    np.testing.assert_allclose(ch.clearance(q), sc.clearance(sk.points(q)), atol=1e-11)


def test_no_obstacles_means_infinite_clearance():
    sk = planar3()
    ch = PathChecker(sk, Scene(()))
    assert np.all(np.isinf(ch.clearance(np.zeros((3, 3)))))
    assert ch.segment_free(np.zeros(3), np.ones(3))


def test_a_mesh_obstacle_is_refused_in_one_line():
    from modarm.errors import RequestError
    from modarm.task import load_task
    from modarm.task.cobra_format import sample_task_path

    task = load_task(sample_task_path("PTP_3"))
    with pytest.raises(RequestError, match=r"obstacle 1 is a mesh \(assets/QUASER.*body="):
        Scene.from_task(task)


def test_shapes_refuse_to_be_read_as_boxes():
    """Code that handles only boxes (the skeleton's box arrays) stops with one line on
    others."""
    from modarm.errors import RequestError

    for shape in (Sphere(pose(), 1.0), Cylinder(pose(), 1, 1), Capsule(pose(), 1, 1),
                  Mesh(pose(), "m.stl")):
        with pytest.raises(RequestError, match=f"a {shape.kind} obstacle is not a box"):
            _ = shape.world_T_box
