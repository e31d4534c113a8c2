"""ft-check and ftws in the task's world (issue 14): after a failure, a ROD reaches a target
only with a posture that avoids the task's obstacles (with the bodies' volume), avoids
itself and holds its load with the joints still free.

The posture score is checked against the plain NumPy reference of the skeleton term and
against coal on the module bodies; the checks are shown to change their verdict exactly where
the world matters (a target inside an obstacle, a load the joints cannot hold)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from modarm import api
from modarm.cli import main

ROOT = Path(__file__).resolve().parents[2]
FT_DESIGN = ROOT / "examples" / "improv-task-ft.json"
POINTS = ROOT / "examples" / "improv-task.points.csv"
BOX_CENTER = (0.35, -0.35, 0.15)    # examples/improv-task.toml's obstacle


@pytest.fixture(scope="module")
def robot():
    return api.load_robot(FT_DESIGN)


@pytest.fixture(scope="module")
def check(robot):
    from modarm.design.posture_check import posture_check

    return posture_check(robot.load_task(), robot.assembly)


def test_skeleton_score_equals_the_numpy_reference():
    """The paper catalog with box obstacles: the score of any posture is the skeleton's
    penetration of the boxes (penalty.posture_terms_ref, plain NumPy), nothing else."""
    from modarm.assembly import parse_assembly
    from modarm.design.penalty import conf_model, posture_terms_ref
    from modarm.design.posture_check import posture_check
    from modarm.kinematics.ik import random_q

    task = api.load_task(ROOT / "examples" / "paper-fig4.task")
    a = parse_assembly("9/1/1 11/4/3 7/1/0 9/3/3 8/0/W")
    pc = posture_check(task, a)
    model = conf_model(task)
    chain, anchors = model.compiled(a)
    q = random_q(chain, (400,), 3)
    want = posture_terms_ref(chain, anchors, model.problem, 0, q)[:, 2]
    got = pc(np.zeros(chain.n, bool), q)
    assert np.count_nonzero(want > 0) > 40 and np.count_nonzero(want == 0) > 5
    np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-12)
    assert pc.what.startswith("obstacles (skeleton")


def test_module_score_agrees_with_coal_on_obstacle_contact(robot, check):
    """IMPROV bodies against the task's box: where coal (on bodies placed by the module DB's
    own composition) finds a body inside the box, the score is positive; the design's own
    postures, a solution, score 0."""
    import coal

    from tests.coal_oracle import min_distance, world_bodies

    task = robot.load_task()
    cm, db = robot.model, robot.db
    n = robot.chain.n
    stored = np.stack([robot.posture(p) for p in robot.points])
    assert np.all(check(np.zeros(n, bool), stored) == 0.0)
    ob = task.obstacles[0]
    box = coal.Box(*np.asarray(ob.size, float))
    T = np.asarray(ob.world_T_box)
    hit = 0
    rng = np.random.default_rng(5)
    for _ in range(60):
        q = robot.chain.q_min + rng.random(n) * (robot.chain.q_max - robot.chain.q_min)
        inside = any(min_distance(coal, g, Tg, box, T) < -1e-6
                     for geoms in world_bodies(cm, db, q) for g, Tg in geoms)
        if inside:
            hit += 1
            assert check(np.zeros(n, bool), q[None])[0] > 0.0
    assert hit > 0


def test_design_is_checked_in_its_tasks_world_by_default(robot):
    """A design result's ft-check runs in its task's world (the file names the task); the
    shipped IMPROV design stays 1-fault tolerant there, as its confirmation found."""
    r = api.ft_check(robot, POINTS, order=1, joint_limits=True)
    assert r.success
    world = r.settings["physical"]
    assert "obstacles (module bodies)" in world and "self-collision" in world \
        and "holding torques" in world
    assert "in the task's world" in r.message
    k = api.ft_check(robot, POINTS, order=1, joint_limits=True, physical=False)
    assert k.success and "physical" not in k.settings
    # only the reach is proved in the world: no point is called certified
    assert not r.check.certified.any() and k.check.certified.all()


def test_a_target_inside_an_obstacle_is_reachable_only_kinematically(robot):
    """The box's centre: the arm reaches it (order 0, kinematic), but never with its bodies
    outside the box."""
    row = [[*BOX_CENTER, 0.0, 180.0, 0.0]]
    k = api.ft_check(robot, row, order=0, joint_limits=True, physical=False)
    w = api.ft_check(robot, row, order=0, joint_limits=True)
    assert k.success
    assert not w.success and w.miss[0] > 0.0


def _with_payload(tmp_path, kg):
    """examples/improv-task.toml with a payload at the tool (its DB path made absolute)."""
    src = (ROOT / "examples" / "improv-task.toml").read_text()
    db = ROOT / "src" / "modarm" / "data" / "modules" / "IMPROV" / "modules.json"
    src = src.replace('"../src/modarm/data/modules/IMPROV/modules.json"', f'"{db}"')
    assert str(db) in src and "[options]" in src
    path = tmp_path / f"improv-{kg:g}kg.toml"
    path.write_text(src.replace("[options]", f"[options]\npayload_mass = {kg}", 1))
    return path


def test_after_a_failure_the_free_joints_must_hold_the_load(robot, tmp_path):
    """A 6 kg payload: every point is still reached with the load held (order 0), but some
    failure leaves joints that cannot hold it, though the ROD still reaches the pose (an
    independent multi-start IK at the reported frozen value), so the design is no longer
    1-fault tolerant in that world. Kinematically nothing changed."""
    from modarm.kinematics.ik import ik_best, random_q

    heavy = _with_payload(tmp_path, 6.0)
    assert api.ft_check(robot, POINTS, order=0, joint_limits=True, task=heavy).success
    r = api.ft_check(robot, POINTS, order=1, joint_limits=True, task=heavy)
    assert api.ft_check(robot, POINTS, order=1, joint_limits=True, physical=False).success
    bad = np.flatnonzero(~r.fault_tolerant)
    assert bad.size >= 1
    i = int(bad[0])
    j, v = int(r.failing_joints[i, 0]), float(r.failing_values[i, 0])
    rod = robot.chain.lock([j], [v])
    from modarm.api import read_points
    targets, _ = read_points(POINTS, "pose")
    sol = ik_best(rod, targets[i], random_q(rod, (64,), 1), space="pose")
    assert sol.success                    # reachable: what fails is the load
    # and far more than the joints can hold fails every point outright
    r60 = api.ft_check(robot, POINTS, order=0, joint_limits=True,
                       task=_with_payload(tmp_path, 60.0))
    assert not r60.fault_tolerant.any() and np.all(r60.miss > 0)


def test_ftws_in_the_world_excludes_the_obstacle(robot):
    """An order-0 cross-section through the box: in the task's world the cells inside the
    box are outside the workspace, and the world only removes cells."""
    kw = dict(order=0, plane="xy", offset=BOX_CENTER[2], grid=9, joint_limits=True,
              bounds=((0.2, 0.5), (-0.5, -0.2)), space="position", n_starts=4)
    k = api.ftws(robot, physical=False, **kw)
    w = api.ftws(robot, **kw)
    g = w.grid
    pts = g.points.reshape(-1, 3)
    c = np.asarray(BOX_CENTER)
    inside_box = np.all(np.abs(pts[:, :2] - c[:2]) < 0.1, axis=1)  # within the 0.3 box, rotated
    assert inside_box.sum() >= 4
    assert k.grid.fault_tolerant.reshape(-1)[inside_box].all()
    assert not g.fault_tolerant.reshape(-1)[inside_box].any()
    assert np.all(g.fault_tolerant <= k.grid.fault_tolerant)
    assert any("task's world" in line for line in w.lines())


def test_cli_options(capsys):
    """--kinematic gives the paper's check; --task on a built-in is a one-line error."""
    assert main(["ft-check", str(FT_DESIGN), str(POINTS), "--order", "1", "--joint-limits",
                 "--kinematic"]) == 0
    out = capsys.readouterr().out
    assert "task's world" not in out
    assert main(["ft-check", "template:5dof", str(ROOT / "examples" / "template5-points.csv"),
                 "--task", str(ROOT / "examples" / "paper-fig4.task")]) == 2
    err = capsys.readouterr().err
    assert "expected a design result" in err and "Traceback" not in err
    assert len(err.strip().splitlines()) == 1
