"""The collision model: bodies on D-H frames, obstacle and self-collision terms.

The paper's capsule links against the Fig. 4 boxes must give the design penalty's skeleton
term bit for bit (radius 0 keeps today's behaviour exactly); self-collision pairs are
pruned as documented and their depths are closed forms written here again.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from modarm.assembly import parse_assembly, skeleton_anchors, to_dh
from modarm.geometry import boxes as gb
from modarm.geometry import collision as gc
from modarm.geometry import shapes as gs
from modarm.geometry.rotations import pose_matrix
from modarm.kinematics import fk_frames, random_q
from modarm.kinematics.dh import DHChain
from modarm.kinematics.reference import fk_frames_ref
from modarm.task import load_task

FIG4 = Path(__file__).resolve().parents[1] / "data" / "paper-fig4.task"


@pytest.fixture(scope="module")
def fig4():
    task = load_task(FIG4)
    assembly = parse_assembly("10/4/1 14/4/3 3/3/0 12/6/3 14/0/W")
    base = task.options.world_T_base
    chain = to_dh(assembly, task.catalog, base)
    idx, local = skeleton_anchors(assembly, task.catalog, base, chain=chain)
    return task, chain, idx, local


@pytest.mark.parametrize("radius", [0.0, 0.05, 0.3])
def test_capsule_links_give_the_skeleton_term_bit_for_bit(fig4, radius):
    task, chain, idx, local = fig4
    boxes_T, boxes_half = gb.boxes_from_task(task)
    bodies, _ = gc.skeleton_bodies(idx, local, radius)
    model = gc.collision_model(bodies, gc.obstacle_shapes_from_boxes(boxes_T, boxes_half))
    F = fk_frames(chain, random_q(chain, (3000,), 0))
    # the skeleton points as the design penalty kernel computes them
    Fk = F[:, idx]
    pts = (Fk[..., 0] * local[:, 0, None] + Fk[..., 1] * local[:, 1, None]
           + Fk[..., 2] * local[:, 2, None] + Fk[..., 3])[..., :3]
    want = gb.skeleton_penetration(pts, boxes_T, boxes_half, radius)
    got = gc.obstacle_penetration(model, F)
    np.testing.assert_array_equal(got, want)
    assert want.max() > 0.0 and len(np.unique(want)) > 2000  # real, varied depths
    # and term by term
    ob, _ = gc.penetration_breakdown(model, F[:200])
    np.testing.assert_array_equal(ob, gb.skeleton_penetration_breakdown(pts[:200], boxes_T,
                                                                         boxes_half, radius))


def planar_chain(n=4, L=1.0):
    """n revolute joints about z, links of length L along x (a planar arm)."""
    return DHChain(d=np.zeros(n), a=np.full(n, L), alpha=np.zeros(n), theta_offset=np.zeros(n))


def test_self_collision_of_a_folded_planar_arm():
    """Capsules on the links of a planar arm: straight, nothing; folded, links 1 and 3
    cross and the depth is rA + rB - their segment distance (computed here)."""
    chain = planar_chain(4)
    r = 0.1
    # link k runs from frame k's origin to frame k+1's origin: in frame k+1 it is [-L, 0, 0]..0
    bodies = [gc.Body(k + 1, (gs.capsule([-1.0, 0, 0], [0.0, 0, 0], r),), name=f"link {k}")
              for k in range(4)]
    adjacent = [(k, k + 1) for k in range(3)]
    home = fk_frames_ref(chain, np.zeros(4))
    pairs = gc.self_collision_pairs(bodies, home, adjacent)
    assert pairs.tolist() == [[0, 2], [0, 3], [1, 3]]
    model = gc.collision_model(bodies, pairs=pairs)
    q = np.array([[0.0, 0, 0, 0], [0.0, 2.8, 2.8, 0], [0.3, 2.5, 2.0, 2.4]])
    F = fk_frames_ref(chain, q)
    _, slf = gc.penetration_breakdown(model, F)
    for n in range(len(q)):
        o = F[n, :, :3, 3]
        for k, (i, j) in enumerate(pairs):
            d = segment_distance_dense(o[i], o[i + 1], o[j], o[j + 1])
            assert slf[n, k] == pytest.approx(max(0.0, 2 * r - d), abs=2e-3)
    assert slf[0].sum() == 0.0 and slf[1].sum() > 0.1
    np.testing.assert_allclose(gc.self_penetration(model, F), slf.sum(axis=1), rtol=1e-15)


def segment_distance_dense(a, b, c, d, n=2001):
    t = np.linspace(0, 1, n)
    p = a + t[:, None] * (b - a)
    s = c + t[:, None] * (d - c)
    return np.linalg.norm(p[:, None] - s[None], axis=-1).min()


def test_pair_pruning_rules():
    """Same body, adjacent bodies, bodies on the same frame and pairs touching at home go."""
    chain = planar_chain(3)
    big = gs.sphere(0.6, pose_matrix([-0.7, 0, 0], [0, 0, 0]))  # x = 1.3 at home
    bodies = [
        gc.Body(1, (gs.capsule([-1.0, 0, 0], [0, 0, 0], 0.05), gs.sphere(0.05)), name="a"),
        gc.Body(1, (gs.sphere(0.05, pose_matrix([-0.5, 0, 0], [0, 0, 0])),), name="a2"),
        gc.Body(2, (big,), name="b"),
        gc.Body(3, (gs.capsule([-1.0, 0, 0], [0, 0, 0], 0.05),), name="c"),
    ]
    home = fk_frames_ref(chain, np.zeros(3))
    rob = gc.robot_shapes(bodies)
    assert rob.n == 5 and rob.body.tolist() == [0, 0, 1, 2, 3]
    pairs = gc.self_collision_pairs(bodies, home, adjacent=[(2, 3)])
    # At home the frames sit at x = 0, 1, 2, 3. (0,1) same body; (0,2), (1,2) same frame;
    # (3,4) adjacent bodies; the big sphere (x = 0.7..1.9) overlaps body a's capsule
    # (x = 0..1) and sphere (x = 1) at home, so (0,3), (1,3) go; a2's sphere (x = 0.5) and
    # body c (x = 2..3) stay clear of it, as do all of a, a2 and c of each other.
    left = {tuple(p) for p in pairs.tolist()}
    assert left == {(0, 4), (1, 4), (2, 4), (2, 3)}
    # without a home posture (timor's robot of a module assembly) the overlapping pairs stay:
    # they are checked, and at home they collide
    kept = gc.self_collision_pairs(bodies, None, adjacent=[(2, 3)])
    assert {tuple(p) for p in kept.tolist()} == left | {(0, 3), (1, 3)}
    _, per_pair = gc.penetration_breakdown(gc.collision_model(bodies, pairs=kept), home[None])
    hit = {tuple(p) for p, d in zip(kept.tolist(), per_pair[0]) if d > 0}
    assert hit == {(0, 3), (1, 3)}
    with pytest.raises(ValueError, match="pairs"):
        gc.collision_model(bodies, pairs=[(0, 9)])


def test_nan_frames_and_validation():
    chain = planar_chain(2)
    bodies = [gc.Body(2, (gs.box([0.2, 0.2, 0.2]),))]
    model = gc.collision_model(bodies, obstacles=[gs.box([1.0, 1, 1])])
    F = fk_frames_ref(chain, np.zeros((2, 2)))
    F[1, 2, 0, 3] = np.nan
    o, s = gc.penetration(model, F)
    assert np.isnan(o[1]) and np.isnan(s[1]) and not np.isnan(o[0])
    with pytest.raises(ValueError, match="need 3 D-H frames"):
        gc.penetration(model, F[:, :2])
    with pytest.raises(ValueError, match="frames must have shape"):
        gc.penetration(model, np.zeros((3, 4)))


def test_primitive_obstacles_of_every_kind_sum_their_pairs():
    """The obstacle total is the sum of the pair depths (pairs_batch, one at a time)."""
    from modarm.geometry import _collide as C

    rng = np.random.default_rng(0)
    kinds = [gs.sphere(0.2), gs.capsule([0, 0, -0.2], [0, 0, 0.3], 0.1), gs.box([0.3, 0.2, 0.4]),
             gs.cylinder(0.15, 0.4), gs.convex(rng.normal(size=(10, 3)) * 0.2)]
    robot = [gc.Body(1, (s,), pose_matrix(rng.normal(size=3) * 0.3, rng.uniform(-3, 3, 3)))
             for s in kinds]
    obstacles = [gs.transformed(s, pose_matrix(rng.normal(size=3) * 0.2, rng.uniform(-3, 3, 3)))
                 for s in kinds]
    model = gc.collision_model(robot, obstacles)
    F = np.tile(np.eye(4), (50, 2, 1, 1))
    F[:, 1] = [pose_matrix(rng.normal(size=3) * 0.1, rng.uniform(-3, 3, 3)) for _ in range(50)]
    ob, _ = gc.penetration_breakdown(model, F)
    assert (ob > 0).mean() > 0.1
    rob = model.robot
    i, j = np.meshgrid(np.arange(5), np.arange(5), indexing="ij")
    out = np.zeros((50, 25))
    C.pairs_batch(rob, model.obstacles, F, np.zeros((50, 1, 4, 4)), i.ravel(), j.ravel(), 1e-9,
                  out)
    np.testing.assert_array_equal(ob.reshape(50, 25), out)
    np.testing.assert_allclose(gc.obstacle_penetration(model, F), ob.sum(axis=(1, 2)),
                               rtol=1e-14)


def test_cobra_obstacles_of_ptp3():
    """PTP_3's machine: one mesh obstacle, scaled by 0.001 and placed at (-4.5, 0.25, -1)."""
    import json

    data = Path(__file__).resolve().parents[1] / "data" / "geometry"
    task = json.loads((data / "PTP_3.json").read_text())
    shapes, meshes = gc.cobra_obstacles(task["obstacles"],
                                        resolve=lambda f: data / Path(f).name)
    assert shapes == [] and len(meshes) == 1
    lo, hi = meshes[0].vertices.min(axis=0), meshes[0].vertices.max(axis=0)
    np.testing.assert_allclose(lo, [-4.373367, 0.2226859, -0.9816082], atol=1e-6)
    np.testing.assert_allclose(hi, [1.62872, 2.58148, 2.37215], atol=1e-6)
    # the goals' tool points are clear of it; (0, 1, -0.1) lies inside two of its solid parts
    model = gc.collision_model([gc.Body(0, (gs.sphere(0.02, pose_matrix(p, [0, 0, 0])),))
                                for p in ([-0.4, 0, 0.25], [0, 0.5, 0.25], [0, 1.0, -0.1])],
                               meshes=meshes)
    ob, _ = gc.penetration_breakdown(model, np.eye(4)[None, None])
    assert ob[0, :2].max() == 0.0 and ob[0, 2, 0] > 0.0
    boxes, _ = gc.cobra_obstacles([{"collision": [{"type": "box", "parameters":
                                                   {"x": 1, "y": 2, "z": 3}}]}])
    assert boxes[0].kind == gs.BOX
