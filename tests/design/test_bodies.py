"""The physical model of an assembly (issue 14): collision bodies on the D-H frames,
self-collision pairs, loads - checked against the module DB's own composition."""

import numpy as np
import pytest

from modarm.design import bodies as B
from modarm.geometry.collision import penetration_breakdown
from modarm.kinematics.reference import fk_frames_ref
from modarm.modules import compile_chain, parse_chain, sample_db_path
from modarm.modules.chain import walk
from modarm.task import load_task
from modarm.task.model import Box, Task, TaskOptions, TaskPoint, load_module_catalog

CHAIN = "1 21 7 22 8 29 13"


def _kit_task(obstacles=(), **opts):
    c = load_module_catalog(sample_db_path("IMPROV"))
    return Task(dof=6, dims=3, catalog=c, mi_min=0.0,
                points=(TaskPoint((0.3, 0.2, 0.5), (0.0, 0.0, 0.0)),),
                obstacles=tuple(obstacles), options=TaskOptions(first_joint_vertical=False,
                                                                **opts),
                source="bodies-test")


@pytest.fixture(scope="module")
def kit():
    task = _kit_task()
    db = task.catalog.db
    cm = compile_chain(parse_chain(CHAIN, db), db)
    return task, db, cm


def test_paper_task_with_zero_radius_checks_nothing_more():
    task = load_task("examples/paper-fig4.task")
    assert not B.needs_bodies(task)


def test_kit_body_poses_equal_the_dbs_own_composition(kit):
    """Each body's frame, carried by its D-H frame, is the pose the module DB's transforms
    compose to (modules.chain.walk, no D-H) at random joint values."""
    task, db, cm = kit
    bodies, adjacent = B.kit_bodies(cm, db)
    rng = np.random.default_rng(1)
    for _ in range(5):
        q = rng.uniform(cm.dh.q_min, cm.dh.q_max)
        F = fk_frames_ref(cm.dh, q)
        w = walk(cm.chain, db, q, base_pose=cm.base_pose)
        assert len(w.bodies) == len(bodies)
        for body, (_, bid, frame, pose) in zip(bodies, w.bodies):
            assert body.frame == frame
            np.testing.assert_allclose(F[body.frame] @ body.frame_T_body, pose, atol=1e-9)
    # joined bodies are adjacent, never checked against each other
    assert adjacent and all(a != b for a, b in adjacent)


def test_self_pairs_skip_adjacent_and_home_overlaps(kit):
    task, db, cm = kit
    bp = B.body_problem(task, cm.dh, chain_model=cm, db=db)
    assert bp.collide == 1 and bp.torque == 1
    rob = bp.collision.robot
    bodies, adjacent = B.kit_bodies(cm, db)
    adj = {tuple(sorted(p)) for p in adjacent}
    for i, j in bp.collision.pairs:
        bi, bj = int(rob.body[i]), int(rob.body[j])
        assert bi != bj and (min(bi, bj), max(bi, bj)) not in adj
    home = fk_frames_ref(cm.dh, np.zeros(cm.dh.dof))[None]
    _, s = penetration_breakdown(bp.collision, home)
    assert np.all(s == 0.0)


def test_a_folded_posture_collides_with_itself(kit):
    """Somewhere in the joint space a longer IMPROV arm's bodies interpenetrate: the self
    term sees it (and it is 0 at home, by the pruning)."""
    task, db, _ = kit
    cm = compile_chain(parse_chain("1 21 22 7 22 22 8 29 13", db), db)
    bp = B.body_problem(task, cm.dh, chain_model=cm, db=db)
    rng = np.random.default_rng(0)
    q = rng.uniform(cm.dh.q_min, cm.dh.q_max, size=(3000, cm.dh.dof))
    F = fk_frames_ref(cm.dh, q)
    _, s = penetration_breakdown(bp.collision, F)
    assert (s.sum(1) > 0).any()


def test_paper_capsules_with_radius_self_collide_and_keep_boxes_on_the_skeleton():
    """A link radius adds the capsules' self-collision (consecutive segments never pair);
    box obstacles stay on the skeleton kernel (collide 0, no obstacles in the model)."""
    import dataclasses

    from modarm.assembly import parse_assembly, skeleton_anchors, to_dh

    task = load_task("examples/paper-fig4.task")
    task = dataclasses.replace(task, options=dataclasses.replace(task.options, link_radius=0.05))
    assert B.needs_bodies(task)
    a = parse_assembly("10/4/1 14/4/3 3/3/0 12/6/3 14/0/W")
    T0 = task.options.world_T_base
    dh = to_dh(a, task.catalog, T0)
    idx, local = skeleton_anchors(a, task.catalog, T0, chain=dh)
    bp = B.body_problem(task, dh, anchors=(idx, local))
    assert bp.collide == 0 and bp.collision.obstacles.n == 0 and bp.torque == 0
    pairs = bp.collision.pairs
    assert pairs.shape[0] > 0
    assert np.all(np.abs(pairs[:, 0] - pairs[:, 1]) > 1)


def test_torque_limits_bind_with_a_payload(kit):
    """A payload far beyond the modules' peak torque violates the torque requirement at a
    stretched posture; the excess matches the statics' torques and the DB's limits."""
    from modarm.design._body_kernels import body_terms, body_work
    from modarm.kinematics.statics import gravity_torques

    task, db, cm = kit
    heavy = _kit_task(payload_mass=200.0)
    bp = B.body_problem(heavy, cm.dh, chain_model=cm, db=db)
    assert bp.torque == 1
    q = np.zeros(cm.dh.dof)
    q[1] = np.pi / 2
    F = fk_frames_ref(cm.dh, q)
    bw = body_work(bp, cm.dh.n, cm.dh.dof)
    out = body_terms(bp, np.ascontiguousarray(F), bw).copy()
    tau = gravity_torques(cm.dh, F[None], bp.loads)[0]
    lim = np.asarray(cm.peak_torque)
    r = np.abs(tau) / lim
    assert r.max() > 1.0
    np.testing.assert_allclose(out[3], r.max(), rtol=1e-12)
    np.testing.assert_allclose(out[2], task.options.characteristic_length
                               * np.maximum(r - 1.0, 0.0).sum(), rtol=1e-12)
