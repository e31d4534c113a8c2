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


def _body_pairs(bp):
    rob = bp.collision.robot
    return {tuple(sorted((int(rob.body[i]), int(rob.body[j])))) for i, j in bp.collision.pairs}


def _joint_counts(cm, db):
    """Per body (in the compiled order): (movable joints from the base to it, module,
    body), composed by the module DB's transforms (modules.chain.walk, no D-H)."""
    w = walk(cm.chain, db, np.zeros(cm.dof), base_pose=cm.base_pose)
    return [(int(frame), cm.chain[int(e)].module, bid) for e, bid, frame, _ in w.bodies]


def test_self_pairs_follow_timors_ignore_collisions_modes(kit):
    """The checked body pairs are timor's (``ModuleAssembly.to_pin_robot``): bodies with
    geometry on different joints, minus, by the DB's ``ignore_collisions`` -- IMPROV's
    ``rigid_via_joint``: every pair with exactly one joint between them; the default
    ``via_joint`` (geometric_primitive_modules): the two bodies a joint joins. Pairs that
    overlap at q = 0 are kept (timor checks them), so such an assembly collides at home."""
    task, db, cm = kit
    assert B.ignore_collisions(db) == "rigid_via_joint"
    bp = B.body_problem(task, cm.dh, chain_model=cm, db=db)
    assert bp.collide == 1 and bp.torque == 1
    bodies, _ = B.kit_bodies(cm, db)
    jc = _joint_counts(cm, db)
    assert [(m, b) for _, m, b in jc] == [tuple(n.name.split(".", 1)) for n in bodies]
    geo = [k for k, b in enumerate(bodies) if b.shapes]
    want = {(a, b) for a in geo for b in geo if a < b and abs(jc[a][0] - jc[b][0]) >= 2}
    assert _body_pairs(bp) == want

    from modarm.task.model import load_module_catalog

    gp = load_module_catalog(sample_db_path("geometric_primitive_modules"))
    gdb = gp.db
    assert B.ignore_collisions(gdb) == "via_joint"
    # base, J1 (prismatic), two bent links, J2 (revolute), a straight link ...: the base and
    # the first straight link overlap at q = 0 (PTP_1's design of seed 1 before the fix)
    chain = parse_chain("base J1 l_15 l_15 J2 i_15 J1 i_15 l_45 i_15 J1 J2 J1 eef", gdb)
    gcm = compile_chain(chain, gdb)
    gtask = _kit_task()
    import dataclasses

    gtask = dataclasses.replace(gtask, catalog=gp)
    gbp = B.body_problem(gtask, gcm.dh, chain_model=gcm, db=gdb)
    gbodies, _ = B.kit_bodies(gcm, gdb)
    jc = _joint_counts(gcm, gdb)
    assert [(m, b) for _, m, b in jc] == [tuple(n.name.split(".", 1)) for n in gbodies]
    joined = set()     # a module's joint: its parent and child body, in the same element
    e_of = [int(e) for e, *_ in walk(gcm.chain, gdb, np.zeros(gcm.dof),
                                     base_pose=gcm.base_pose).bodies]
    for a in range(len(jc)):
        for b in range(a + 1, len(jc)):
            if e_of[a] != e_of[b]:
                continue
            mod = gdb[jc[a][1]]
            if any({j.parent, j.child} == {jc[a][2], jc[b][2]} for j in mod.joints):
                joined.add((a, b))
    geo = [k for k, b in enumerate(gbodies) if b.shapes]
    want = {(a, b) for a in geo for b in geo
            if a < b and jc[a][0] != jc[b][0] and (a, b) not in joined}
    assert _body_pairs(gbp) == want
    home = fk_frames_ref(gcm.dh, np.zeros(gcm.dh.dof))[None]
    _, s = penetration_breakdown(gbp.collision, home)
    names = [b.name for b in gbodies]
    rob = gbp.collision.robot
    hit = {(names[int(rob.body[i])], names[int(rob.body[j])])
           for (i, j), d in zip(gbp.collision.pairs, s[0]) if d > 0}
    assert ("base.base", "i_15.i_15") in hit


def test_a_folded_posture_collides_with_itself(kit):
    """Somewhere in the joint space a longer IMPROV arm's bodies interpenetrate: the self
    term sees it."""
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
    body_terms(bp, np.ascontiguousarray(F), bw)
    out = bw.out.copy()
    tau = gravity_torques(cm.dh, F[None], bp.loads)[0]
    lim = np.asarray(cm.peak_torque)
    r = np.abs(tau) / lim
    assert r.max() > 1.0
    np.testing.assert_allclose(out[3], r.max(), rtol=1e-12)
    np.testing.assert_allclose(out[2], task.options.characteristic_length
                               * np.maximum(r - 1.0, 0.0).sum(), rtol=1e-12)


# ------------------------------------------------------------------ designs with volume


def _skeleton_design(task, seed, budget, monkeypatch):
    """The design search under the pre-issue-14 model: the chain's skeleton only."""
    from modarm.design.kit import KitPenaltyModel
    from modarm.design.search import design

    with monkeypatch.context() as m:
        m.setattr(KitPenaltyModel, "body", lambda self, a, chain, anchors: None)
        return design(task, seed=seed, budget=budget)


def _improv_task(obstacles):
    import sys
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).parent))
    from test_kit import _reachable_points, _task

    return _task(_reachable_points(3), obstacles=obstacles)


@pytest.mark.parametrize("case", ["self-collision", "volume in an obstacle"])
def test_a_skeleton_design_fails_with_volume_and_the_search_finds_another(case, monkeypatch):
    """A chain the skeleton model calls a solution collides once its bodies' volume counts
    (with itself, or with a floor slab the skeleton never enters); the search over the
    physical model then finds another chain, and coal - on bodies placed by the module
    DB's own transforms - confirms the first collides and the second does not."""
    coal = pytest.importorskip("coal")
    from coal_oracle import collides, min_distance, world_bodies

    from modarm.design.penalty import conf_model
    from modarm.design.search import design

    if case == "self-collision":
        box = Box((0.6, 0.6, 0.2), (0.0, 0.0, 0.0), (0.2, 0.2, 0.4))
        seed, budget, term = 2, 400, 4
    else:
        box = Box((0.0, 0.0, -0.05), (0.0, 0.0, 0.0), (2.0, 2.0, 0.1))  # top face at z = 0
        seed, budget, term = 1, 1500, 2
    task = _improv_task([box])
    skel = _skeleton_design(task, seed, budget, monkeypatch)
    assert skel.success
    model = conf_model(task)
    bd = model.breakdown(skel.assembly)
    assert bd.total > 0.0 and bd.terms[:, term].sum() > 0.0

    good = design(task, seed=seed, budget=budget)
    assert good.success and good.assembly != skel.assembly
    db = task.catalog.db
    box_geom = coal.Box(*box.size)
    box_T = box.world_T_box

    def worst(assembly, q_rows):
        """(deepest obstacle distance, any self-collision of the checked shape pairs) over
        the postures, by coal."""
        cm = model.model(assembly)
        bp = model.body(assembly, cm.dh, None)
        dmin, self_hit = np.inf, False
        for q in q_rows:
            shapes = [gT for geoms in world_bodies(cm, db, q) for gT in geoms]
            assert len(shapes) == bp.collision.robot.n   # packed in the same order
            for g, T in shapes:
                dmin = min(dmin, min_distance(coal, g, T, box_geom, box_T))
            self_hit |= any(collides(coal, *shapes[i], *shapes[j])
                            for i, j in bp.collision.pairs)
        return dmin, self_hit

    d_good, self_good = worst(good.assembly, good.breakdown.q)
    assert d_good > -1e-6 and not self_good
    d_bad, self_bad = worst(skel.assembly, bd.q)
    if case == "self-collision":
        assert self_bad
    else:
        assert d_bad < 0.0


def test_a_problem_without_bodies_compiles_no_physical_kernel():
    """The paper's skeleton problem carries a NoBody: the kernels pick the trivial branch by
    type, so neither the collision nor the statics kernels are compiled for it (a paper
    design's first compile took twice as long when they were)."""
    from modarm import _jit
    from modarm._jit import njit
    from modarm.design import _body_kernels as BK

    nb = B.inactive_body()
    assert isinstance(nb, BK.NoBody)

    @njit(cache=False)
    def probe(bp, F, n):
        bw = BK.physical_work(bp, n, n)
        BK.physical_terms(bp, F, bw)
        return BK.physical_active(bp), bw.out.sum(), bw.locked.shape[0]

    F = np.tile(np.eye(4), (4, 1, 1))
    assert probe(nb, F, 3) == (False, 0.0, 3)
    for kernel in (BK.active, BK.body_terms, BK.body_work):
        assert not any("NoBody" in str(sig) for sig in _jit.signatures(kernel)), kernel
