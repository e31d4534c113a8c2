"""The paper's catalog is one instance of the general module model (DESIGN.md, module model):
each module's transforms, whole assemblies (FK, D-H, skeleton) against assembly.to_dh, the
CoBRA export with rotated connector copies, and Eq. 6."""

import dataclasses
import math

import numpy as np
import pytest

from modarm.assembly import Assembly, Row, module_fk, module_skeleton, parse_assembly, skeleton_anchors, to_dh
from modarm.assembly.to_dh import skeleton_from_frames
from modarm.kinematics.reference import fk_frames_ref, fk_ref
from modarm.modules import (
    ChainError,
    ModuleDBError,
    compile_chain,
    count_chains,
    db_to_json,
    format_chain,
    parse_chain,
    read_db,
    validate_chain,
    write_db,
)
from modarm.modules.chain import chain_fk, walk
from modarm.modules.paper import paper_chain, paper_db
from modarm.task.model import Catalog, JointModule, LinkModule, WristModule

TOL = 1e-12
S = np.array([[0.0, 0, 1, 0], [0, -1, 0, 0], [1, 0, 0, 0], [0, 0, 0, 1]])


def Tz(L):
    T = np.eye(4)
    T[2, 3] = L
    return T


def Rz(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0, 0], [s, c, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1.0]])


def fig4():
    """The paper's Fig. 4 catalog, by hand."""
    links = tuple(LinkModule(i, i / 10) for i in range(16))
    joints = (JointModule(0, 0, 0.0, 0.1, 0.0, -150.0, 150.0),
              JointModule(1, 1, 0.1, 0.1, 0.0, -150.0, 150.0),
              JointModule(2, 2, 0.1, 0.1, 0.1, -150.0, 150.0),
              JointModule(3, 3, 0.1, 0.1, 0.1, -150.0, 150.0))
    wrists = (WristModule(0, 0.1, 0.05, ((-100.0, 100.0), (-150.0, 150.0), (-266.0, 266.0))),)
    return Catalog(8, links, joints, wrists)


def random_catalog(rng):
    links = tuple(LinkModule(i, float(v)) for i, v in enumerate(rng.uniform(0, 1.5, 6)))
    joints = []
    for t in range(4):
        l1, d, l2 = (float(x) for x in rng.choice([0.0, 0.05, 0.1, 0.3], 3))
        joints.append(JointModule(t, t, l1, d, l2, -150.0, 150.0))
    wrists = (WristModule(0, float(rng.uniform(0, .2)), float(rng.uniform(0, .2)),
                          ((-100.0, 100.0), (-150.0, 150.0), (-266.0, 266.0))),)
    return Catalog(int(rng.integers(1, 9)), links, tuple(joints), wrists)


def random_assembly(rng, cat, n_joints, wrist=True):
    rows = [Row(int(rng.integers(len(cat.links))), int(rng.integers(cat.orientations)),
                int(rng.integers(len(cat.joints)))) for _ in range(n_joints)]
    if wrist:
        rows.append(Row(int(rng.integers(len(cat.links))), int(rng.integers(cat.orientations)),
                        0, True))
    return Assembly(tuple(rows))


# -- each module ------------------------------------------------------------------------------
def module_transform(module_json, c_in, c_out, q):
    """In-interface -> out-interface of a module, composed from its JSON: the input interface
    is ``C_in Rx(180)`` (the frame a previous module's output lands on)."""
    bodies = {c["ID"]: (b["ID"], np.array(c["pose"])) for b in module_json["bodies"]
              for c in b["connectors"]}
    b_in, C_in = bodies[c_in]
    b_out, C_out = bodies[c_out]
    T = {b_in: np.linalg.inv(C_in @ np.diag([1.0, -1, -1, 1]))}
    qs = iter(q)
    todo = list(module_json["joints"])
    while todo:  # the paper's modules are chains of bodies, parent before child
        j = todo.pop(0)
        if j["parent"] not in T:
            todo.append(j)
            continue
        M = Rz(next(qs)) if j["type"] == "revolute" else np.eye(4)
        T[j["child"]] = T[j["parent"]] @ np.array(j["poseParent"]) @ M @ np.array(j["poseChild"])
    return T[b_out] @ C_out


@pytest.mark.parametrize("seed", range(10))
def test_every_module_is_designs_transform(seed):
    rng = np.random.default_rng(seed)
    cat = random_catalog(rng) if seed else fig4()
    R = cat.orientations
    data = {m["header"]["ID"]: m for m in db_to_json(paper_db(cat, expanded=True))["modules"]}
    sym = paper_db(cat)
    for lk in cat.links:
        m = data[f"L{lk.number}"]
        for k in range(R):  # the CoBRA form: copy k of the output is the orientation
            np.testing.assert_allclose(module_transform(m, "in", f"out{k}", []),
                                       Tz(lk.length) @ Rz(2 * math.pi * k / R), atol=TOL)
        # the symmetric form: one output of symmetry R, the orientation at the connection
        out = sym[f"L{lk.number}"].connector("out")
        assert out.symmetry == R and sym["J0"].connector("in").symmetry == 1
    for jm in cat.joints:
        q = rng.uniform(-math.pi, math.pi)
        l1, d, l2 = jm.l1, jm.d, jm.l2
        expect = {0: Tz(l1) @ Rz(q) @ Tz(d + l2),
                  1: Rz(q) @ Tz(d) @ S @ Tz(l1 + l2),
                  2: Tz(l1) @ S @ Rz(q) @ Tz(d + l2),
                  3: Tz(l1) @ S @ Rz(q) @ Tz(d) @ S @ Tz(l2)}[jm.type]
        np.testing.assert_allclose(module_transform(data[f"J{jm.number}"], "in", "out", [q]),
                                   expect, atol=TOL)
    w = cat.wrists[0]
    q = rng.uniform(-math.pi, math.pi, 3)
    np.testing.assert_allclose(module_transform(data["W0"], "in", "tcp", q),
                               Tz(w.l1) @ Rz(q[0]) @ S @ Rz(q[1]) @ S @ Rz(q[2]) @ Tz(w.l2),
                               atol=TOL)
    np.testing.assert_allclose(module_transform(data["base"], "world", "out", []),
                               np.diag([1.0, -1, -1, 1]) @ np.diag([1.0, -1, -1, 1]), atol=TOL)


# -- whole assemblies -------------------------------------------------------------------------
def _angles_equal(a, b):
    d = np.angle(np.exp(1j * (np.asarray(a) - np.asarray(b))))
    np.testing.assert_allclose(d, 0, atol=TOL)


def _same_dh(general, paper):
    for key in ("d", "a", "q_min", "q_max", "world_T_base", "n_T_tool"):
        np.testing.assert_allclose(getattr(general, key), getattr(paper, key), rtol=0, atol=TOL,
                                   err_msg=key)
    _angles_equal(general.alpha, paper.alpha)
    _angles_equal(general.theta_offset, paper.theta_offset)
    assert general.prismatic.tolist() == paper.prismatic.tolist()


def test_table1_as_a_general_chain_gives_table2():
    cat = fig4()
    A = parse_assembly("10/4/1 14/4/3 3/3/0 12/6/3 14/0/W")
    db = paper_db(cat)
    chain = paper_chain(A, cat)
    assert format_chain(chain, db) == "base L10 J1@4 L14 J3@4 L3 J0@3 L12 J3@6 L14 W0"
    assert parse_chain("base L10 J1@4 L14 J3@4 L3 J0@3 L12 J3@6 L14 W0", db) == chain
    dh = compile_chain(chain, db).dh
    np.testing.assert_allclose(dh.d, [1.1, 0.1, 1.8, 0.1, 1.6, 0.0, 0.05], atol=TOL)
    np.testing.assert_allclose(dh.a, [1.6, 0, 0, 0, 0, 0, 0], atol=TOL)
    np.testing.assert_allclose(np.abs(np.degrees(dh.alpha[:6])), [180, 90, 90, 90, 90, 90])


@pytest.mark.parametrize("seed", range(40))
def test_random_paper_assemblies_equal_the_module_model(seed):
    """FK, D-H chain and skeleton of the general chain equal assembly.to_dh's (1e-12), for all
    four joint types, with and without a wrist, with a base placed anywhere."""
    rng = np.random.default_rng(seed)
    cat = random_catalog(rng)
    A = random_assembly(rng, cat, int(rng.integers(1, 7)), wrist=bool(seed % 3))
    base = np.eye(4)
    if seed % 2:
        from modarm.geometry.rotations import pose_matrix

        base = pose_matrix(rng.normal(size=3), rng.uniform(-3, 3, 3))
    expanded = bool(seed % 4 == 1)
    db = paper_db(cat, expanded=expanded)
    chain = paper_chain(A, cat, expanded=expanded)
    validate_chain(chain, db)
    q = rng.uniform(-math.pi, math.pi, (30, A.dof))
    np.testing.assert_allclose(chain_fk(chain, db, q, base), module_fk(A, cat, q, base),
                               rtol=0, atol=TOL)
    model = compile_chain(chain, db, base)
    paper = to_dh(A, cat, base)
    _same_dh(model.dh, paper)
    np.testing.assert_allclose(fk_ref(model.dh, q), module_fk(A, cat, q, base), rtol=0,
                               atol=1e-10)  # the same bound as tests/assembly/test_to_dh.py
    got = model.skeleton(q)
    # the exact skeleton (direct composition of DESIGN.md's transforms) to 1e-12 ...
    np.testing.assert_allclose(got, module_skeleton(A, cat, q, base), rtol=0, atol=TOL)
    # ... and the paper path's anchored skeleton within its 12-decimal rounding of the D-H
    # values (clean_paper moves a twist of pi by 2e-13 rad; the same bound as its FK above)
    idx, local = skeleton_anchors(A, cat, base)
    expect = skeleton_from_frames(fk_frames_ref(paper, q), idx, local)
    assert got.shape == expect.shape
    np.testing.assert_allclose(got, expect, rtol=0, atol=1e-10)
    # the skeleton passes through the module chain's points, not only D-H origins
    w = walk(chain, db, q, base)
    assert len(w.points) >= got.shape[1]


def test_cobra_export_reads_back_with_the_same_kinematics(tmp_path):
    cat = fig4()
    db = paper_db(cat, expanded=True)
    path = write_db(db, tmp_path / "paper" / "modules.json")
    back = read_db(path)
    assert back == db
    assert back["L3"].connector("out5").symmetry == 1
    rng = np.random.default_rng(4)
    for _ in range(10):
        A = random_assembly(rng, cat, 4)
        chain = paper_chain(A, cat, expanded=True)
        _same_dh(compile_chain(chain, back).dh, to_dh(A, cat))
    # the symmetric form cannot be written: CoBRA has no mounting orientations
    with pytest.raises(ModuleDBError, match=r"connector 'out' has 8 mounting orientations, "
                                            r"which CoBRA JSON cannot hold"):
        write_db(paper_db(cat), tmp_path / "no.json")


def test_paper_rules_are_connector_rules():
    cat = fig4()
    db = paper_db(cat)
    # a link cannot follow a link, a joint cannot follow the base
    with pytest.raises(ChainError, match=r"does not mate"):
        parse_chain("base L1[in>out] L2[in>out] J0 L1 W0", db)
    with pytest.raises(ChainError, match=r"does not mate"):
        parse_chain("base J0[in>out] L1 W0", db)
    # the orientation sits between a link and the next joint, 0..R-1
    with pytest.raises(ChainError, match=r"expected an orientation in 0\.\.7, got 8"):
        parse_chain("base L1 J0@8 L1 W0", db)
    with pytest.raises(ChainError, match=r"expected an orientation in 0\.\.0, got 1"):
        parse_chain("base L1@1 J0 L1 W0", db)


def test_paper_catalog_count_is_eq6_without_the_first_joint_rule():
    """Paper Eq. 6 counts 4,398,046,511,104 assemblies with the first joint of type 0 or 1
    (2 of 4 types); the general count has no such rule, so it is twice that, and it equals
    eq6_configurations of the task with the rule off."""
    from modarm.assembly.space import eq6_configurations
    from modarm.data import paper_fig4_path
    from modarm.task import load_task

    task = load_task(paper_fig4_path())
    free = dataclasses.replace(task, options=dataclasses.replace(task.options,
                                                                 first_joint_vertical=False))
    db = paper_db(task.catalog)
    s = count_chains(db, dof=7, end_effectors=["W0"])  # the alternation bounds the length
    assert s.total == eq6_configurations(free).total == 2 * 4_398_046_511_104
    assert s.by_size == {(11, 7): s.total}
    assert s.lines()[0] == "8,796,093,022,208 chains of 7 DOF"
    # the CoBRA form (R rotated copies of each link output) spans the same space
    assert count_chains(paper_db(task.catalog, expanded=True), dof=7,
                        end_effectors=["W0"]).total == s.total
    # planar assemblies: n joint modules, n links, the tool point (no wrist)
    planar = count_chains(db, dof=3, end_effectors=["tool"])
    assert planar.total == (16 * 4 * 8) ** 3
