"""CoBRA solutions (issue 13): the solution JSON, its module set, the trajectory in timor's terms."""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pytest

from modarm.errors import RequestError
from modarm.export.cobra import export_cobra, export_design_file, solution_for_design
from modarm.modules import (
    assembly_to_json,
    chain_fk,
    compile_chain,
    parse_chain,
    read_db,
    sample_db_path,
    validate_chain,
)
from modarm.task import load_task
from modarm.task.cobra_format import sample_task_path
from modarm.task.model import Task, TaskOptions, TaskPoint, pose_parts
from modarm.task.tolerance import within

KEYS = {"taskID", "version", "author", "email", "affiliation", "publication", "date",
        "computationTime", "processorName", "notes", "tags", "costFunction", "cost",
        "moduleSet", "moduleOrder", "moduleConnection", "baseConnection", "basePose",
        "trajectory"}


@pytest.fixture(scope="module")
def ptp1_primitives(tmp_path_factory):
    """PTP_1 designed with the geometric primitive modules (seed 1) and exported."""
    from modarm.design.search import design

    task = load_task(sample_task_path("PTP_1"), modules=sample_db_path("geometric_primitive_modules"))
    r = design(task, seed=1, budget=3000)
    assert r.success
    out = tmp_path_factory.mktemp("ptp1")
    sol, files = export_cobra(task, r.assembly, r.breakdown.q, out, seed=1, date="2026-01-01")
    return task, r, sol, files, out


def test_the_export_writes_task_solution_and_module_set(ptp1_primitives):
    _, r, _, files, out = ptp1_primitives
    names = [f.relative_to(out).as_posix() for f in files]
    assert names == ["simple/PTP_1.json", "solution-simple_PTP_1.json",
                     "geometric_primitive_modules/modules.json"]
    # the task is the sample's values, the module set a byte copy of the database
    assert json.loads((out / "simple/PTP_1.json").read_text()) == json.loads(
        sample_task_path("PTP_1").read_text())
    assert (out / "geometric_primitive_modules/modules.json").read_bytes() == \
        sample_db_path("geometric_primitive_modules").read_bytes()
    data = json.loads((out / "solution-simple_PTP_1.json").read_text())
    assert set(data) == KEYS
    assert data["taskID"] == "simple/PTP_1" and data["moduleSet"] == "geometric_primitive_modules"
    assert data["costFunction"] == "cyc" and data["cost"] == data["trajectory"]["t"][-1]
    chain = r.assembly
    assert data["moduleOrder"] == list(chain.modules)
    assert data["moduleConnection"] == [[i - 1, chain[i - 1].out_connector, i,
                                         chain[i].in_connector] for i in range(1, len(chain))]
    assert data["baseConnection"] == [[0, "base", 0]]
    assert data["basePose"] == [[[1.0, 0, 0, 1], [0, 1, 0, 2], [0, 0, 1, 3], [0, 0, 0, 1]]]


def test_the_trajectory_reaches_every_goal_at_its_time(ptp1_primitives):
    """An oracle independent of the D-H chain: the chain's FK composed from the module JSON."""
    task, r, sol, _, out = ptp1_primitives
    data = json.loads((out / "solution-simple_PTP_1.json").read_text())
    tr = data["trajectory"]
    t = np.array(tr["t"])
    q = np.array(tr["q"]) / sol.signs
    dq = np.array(tr["dq"])
    np.testing.assert_array_equal(t, np.arange(len(t)) * task.time_step)
    db = task.catalog.db
    assert set(tr["goal2time"]) == {"1", "2"}
    for k, p in enumerate(task.points):
        i = round(tr["goal2time"][task.point_ids[k]] / task.time_step)
        T = chain_fk(r.assembly, db, q[i], base_pose=task.world_T_base)
        assert within(T, p.world_T_point, p.tolerance)
        if p.kind == "reach":
            assert not dq[i].any()
    m = compile_chain(r.assembly, db, task.world_T_base)
    assert np.all(q >= m.dh.q_min) and np.all(q <= m.dh.q_max)
    assert np.all(np.abs(dq) <= m.velocity)
    assert np.all(np.diff(t) > 0)


def test_the_same_seed_gives_the_same_solution(ptp1_primitives, tmp_path):
    task, r, sol, _, _ = ptp1_primitives
    sol2, _ = export_cobra(task, r.assembly, r.breakdown.q, tmp_path, seed=1, date="2026-01-01")
    assert sol2.data == sol.data


def test_a_design_that_misses_a_point_is_not_exported(ptp1_primitives):
    task, r, _, _, _ = ptp1_primitives
    q = r.breakdown.q.copy()
    q[1, 0] += 0.05
    with pytest.raises(RequestError, match="point 2: the design's posture misses it by"):
        solution_for_design(task, r.assembly, q)


def test_export_design_file_reads_the_module_db_contract(ptp1_primitives, tmp_path):
    """A modarm.design/1 file of a module-database design (issue 12's contract)."""
    task, r, sol, _, _ = ptp1_primitives
    m = compile_chain(r.assembly, task.catalog.db, task.world_T_base)
    doc = {"schema": "modarm.design/1", "success": True, "seed": 1, "wall_s": 1.5,
           "assembly": assembly_to_json(r.assembly, sample_db_path("geometric_primitive_modules"),
                                        task.world_T_base),
           "postures": [{"point": k + 1, "joint_values": m.q_to_file(q).tolist(),
                         "joints": [list(j) for j in m.joints]}
                        for k, q in enumerate(r.breakdown.q)],
           "inputs": {"task": str(sample_task_path("PTP_1"))}}
    path = tmp_path / "design.json"
    path.write_text(json.dumps(doc))
    sol2, _ = export_design_file(path, tmp_path / "out", date="2026-01-01")
    want = dict(sol.data, computationTime=1.5)
    for key in ("t", "q", "dq", "ddq"):
        np.testing.assert_allclose(sol2.data["trajectory"][key], want["trajectory"][key],
                                   atol=1e-12)
    assert {k: v for k, v in sol2.data.items() if k != "trajectory"} == \
        {k: v for k, v in want.items() if k != "trajectory"}
    doc["success"] = False
    path.write_text(json.dumps(doc))
    with pytest.raises(RequestError, match="not a solution"):
        export_design_file(path, tmp_path / "out2")


def _paper_task_and_design():
    """The paper's Table 1 assembly with two points it reaches (no obstacles)."""
    from modarm.assembly import to_dh
    from modarm.assembly.assembly import parse_assembly
    from modarm.kinematics.reference import fk_ref

    fig4 = load_task("examples/paper-fig4.task")
    a = parse_assembly("10/4/1 14/4/3 3/3/0 12/6/3 14/0/W")
    dh = to_dh(a, fig4.catalog)
    Q = np.array([[0.3, -0.4, 0.5, 0.2, -0.3, 0.4, 0.1], [-0.2, 0.3, -0.6, 0.5, 0.2, -0.5, 0.3]])
    pts = []
    for q in Q:
        pos, rot, _ = pose_parts(fk_ref(dh, q))
        pts.append(TaskPoint(pos, rot))
    # the point from these angles may differ from FK in the last bits: aim at it exactly
    task = dataclasses.replace(fig4, points=tuple(pts), obstacles=(), source="paper-two.task")
    return task, a, Q


def test_a_paper_design_exports_its_catalog_as_a_cobra_module_set(tmp_path):
    from modarm.assembly import to_dh
    from modarm.kinematics.reference import fk_ref
    from modarm.modules import paper_chain

    task, a, Q = _paper_task_and_design()
    sol, _ = export_cobra(task, a, Q, tmp_path, seed=0)
    data = sol.data
    assert data["taskID"] == "paper-two" and data["moduleSet"].startswith("modarm-paper-")
    db = read_db(tmp_path / data["moduleSet"] / "modules.json")
    chain = paper_chain(a, task.catalog, expanded=True)
    assert data["moduleOrder"] == list(chain.modules)
    validate_chain(chain, db)
    # rotated connector copies: the exported set gives the paper's kinematics (R = 1 each)
    m = compile_chain(chain, db)
    dh = to_dh(a, task.catalog)
    rng = np.random.default_rng(1)
    for q in rng.uniform(-1, 1, (5, 7)):
        np.testing.assert_allclose(fk_ref(m.dh, q), fk_ref(dh, q), atol=1e-12)
    # the task file beside it is a CoBRA task of the same points
    back = load_task(tmp_path / "paper-two.json")
    for p, b in zip(task.points, back.points):
        np.testing.assert_array_equal(p.world_T_point, b.world_T_point)
    assert data["trajectory"]["goal2time"] == {"1": 0.0, "2": data["cost"]}


def _hermaphrodite_db(tmp_path):
    """The geometric primitives with every default connector hermaphroditic, so that a chain
    can pass J2 from its distal to its proximal body."""
    raw = json.loads(sample_db_path("geometric_primitive_modules").read_text())
    for m in raw["modules"]:
        for b in m["bodies"]:
            for c in b.get("connectors", []):
                if c["type"] == "default":
                    c["gender"] = "h"
    path = tmp_path / "herm" / "modules.json"
    path.parent.mkdir()
    path.write_text(json.dumps(raw))
    return path


def test_a_joint_passed_child_to_parent_is_written_in_timors_sign(tmp_path):
    """timor keeps a joint's axis when a chain passes it backwards, so its value is the
    negative of modarm's (checked here by composing the JSON transforms both ways)."""
    from modarm.export.cobra import _signs
    from modarm.modules.model import RX180

    path = _hermaphrodite_db(tmp_path)
    db = read_db(path)
    chain = parse_chain("base J2[J2_distal>J2_proximal] i_30[8-0>8-1] J2[J2_proximal>J2_distal] "
                        "eef", db)
    assert list(_signs(chain, db)) == [-1.0, 1.0]
    j2 = db["J2"].joints[0]
    q = np.array([0.7, -0.4])

    def rz(a):
        T = np.eye(4)
        T[:2, :2] = [[math.cos(a), -math.sin(a)], [math.sin(a), math.cos(a)]]
        return T

    base = db["base"]
    b0 = np.eye(4)                                       # the base body at the origin
    c_out = base.connector("base2robot").pose
    c_in = db["J2"].connector("J2_distal").pose
    distal = b0 @ c_out @ RX180 @ np.linalg.inv(c_in)   # the body entered: J2's distal
    # timor: distal . inv(poseChild) . Rz(q_timor) . inv(poseParent) with q_timor = -q_modarm
    proximal = distal @ np.linalg.inv(j2.pose_child) @ rz(-q[0]) @ np.linalg.inv(j2.pose_parent)
    # modarm's chain FK up to the proximal body's out connector agrees
    m = compile_chain(chain, db)
    body = m.body_poses(q)[list(m.body_ids).index("J2_proximal")]
    np.testing.assert_allclose(body, proximal, atol=1e-12)


def test_reversed_asymmetric_limits_shrink_to_what_both_conventions_allow(tmp_path):
    """J1 (prismatic, 0..0.06) passed backwards: timor reads -q, so only q = 0 is allowed by
    both; a posture with q > 0 cannot be exported."""
    from modarm.kinematics.reference import fk_ref
    from modarm.task.model import load_module_catalog

    path = _hermaphrodite_db(tmp_path)
    cat = load_module_catalog(path)
    chain = parse_chain("base J2[J2_proximal>J2_distal] i_30[8-0>8-1] J1[J1_distal>J1_proximal] "
                        "i_15[8-0>8-1] J2[J2_proximal>J2_distal] eef", cat.db)
    m = compile_chain(chain, cat.db)
    q = np.array([[0.2, 0.03, 0.4], [0.1, 0.0, -0.3]])
    pts = tuple(TaskPoint(*pose_parts(fk_ref(m.dh, x))[:2], matrix=None) for x in q)
    pts = tuple(dataclasses.replace(p, matrix=tuple(map(tuple, fk_ref(m.dh, x))))
                for p, x in zip(pts, q))
    task = Task(3, 3, cat, 0.0, pts, (), TaskOptions(first_joint_vertical=False),
                task_id="herm-task")
    from modarm.motion import TrajectoryError

    with pytest.raises(TrajectoryError, match=r"goal 1: joint 2 at 0.03 is outside its limits "
                                              r"\[0, 0\]"):
        solution_for_design(task, chain, q)
    q2 = q.copy()
    q2[0, 1] = 0.0
    pts2 = tuple(dataclasses.replace(p, matrix=tuple(map(tuple, fk_ref(m.dh, x))))
                 for p, x in zip(pts, q2))
    sol = solution_for_design(dataclasses.replace(task, points=pts2), chain, q2)
    assert list(sol.signs) == [1.0, -1.0, 1.0]
    qt = np.array(sol.data["trajectory"]["q"])
    np.testing.assert_allclose(qt[0], q2[0] * [1, -1, 1])


# PTP_1's IMPROV design of seed 8 (the search's result on the code of 2026-12-18) and its
# postures for goals 1 and 2
SPLIT_CHAIN = "1 21 7 7 8 7 8 4 14 22 4 8 21 16"
SPLIT_Q = [[-2.9671, 2.670475135458884, -1.0993163180495242, 0.4458600945437246,
            2.0154979473956907, 1.3963034632371083],
           [-1.7448883916377245, -2.6733008075210147, 1.1021433156741167, -0.4452908504824685,
            -2.0149315901736387, -2.9671]]


def test_goals_in_parts_of_the_free_space_no_path_joins_are_reposed(tmp_path):
    """The design's two postures meet their goals, free, but no path joins them: the links
    before and after module 22 (joints 3 and 4) interpenetrate for joint 3 in (-0.79, 0.79)
    at every joint 4 value and every value of the other joints, and joint 3 goes from -1.10
    to +1.10 (its limits, +-2.9671, leave no way round). The export reaches goal 2 with
    another posture instead (IK, the nearest to goal 1's), and the trajectory is free and
    meets every goal at every sample the checker looks at."""
    from modarm.design.bodies import body_problem
    from modarm.geometry.collision import penetration
    from modarm.kinematics.reference import fk_frames_ref, fk_ref
    from modarm.motion.bodies import check_bodies
    from modarm.motion import skeleton_of
    from modarm.task.tolerance import tolerance_excess

    task = load_task(sample_task_path("PTP_1"), modules=sample_db_path("IMPROV"))
    db = task.catalog.db
    chain = parse_chain(SPLIT_CHAIN, db)
    Q = np.array(SPLIT_Q)
    model = compile_chain(chain, db, task.options.world_T_base)
    bp = body_problem(task, model.dh, chain_model=model, db=db)
    rng = np.random.default_rng(0)
    q = rng.uniform(model.dh.q_min, model.dh.q_max, (400, 6))
    q[:, 2] = rng.uniform(-0.79, 0.79, 400)
    _, self_depth = penetration(bp.collision, fk_frames_ref(model.dh, q))
    assert np.all(self_depth > 0)                                   # the band
    _, at_goals = penetration(bp.collision, fk_frames_ref(model.dh, Q))
    assert np.all(at_goals == 0) and Q[0, 2] < -0.79 < 0.79 < Q[1, 2]

    sol, _ = export_cobra(task, chain, Q, tmp_path, seed=8)
    assert any(n.startswith("goal 2: no free path joins") for n in sol.notes)
    tr = sol.trajectory
    np.testing.assert_array_equal(tr.q[tr.goal_index["1"]], Q[0])
    q2 = tr.q[tr.goal_index["2"]]
    assert q2[2] < -0.79                                            # on goal 1's side
    assert check_bodies(tr, skeleton_of(task, chain), bp) == []
    for k, p in enumerate(task.points):
        T = fk_ref(model.dh, tr.q[tr.goal_index[task.point_ids[k]]])
        assert tolerance_excess(T, p.world_T_point, p.tolerance_in(task.options),
                                task.options.characteristic_length, task.frame_poses()) == 0
    assert np.all((tr.q >= model.dh.q_min) & (tr.q <= model.dh.q_max))
