"""Fault tolerance as a design requirement inside the annealing search.

The acceptance run of 10 seeds is benchmarks/ftdesign.py; here one seed end to end, checked
by the independent dense check (``modarm ft-check``'s machinery), the fault-free design of the
same task shown NOT fault tolerant, the DOF growth moves, and the CLI and JSON contract.
"""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path

import numpy as np
import pytest

from modarm.cli import main
from modarm.design.moves import MoveSpace
from modarm.task import load_task

ROOT = Path(__file__).resolve().parents[2]
TASK = ROOT / "examples" / "ft-task.toml"
POINTS = ROOT / "examples" / "ft-task.points.csv"
SEED = 1


@pytest.fixture(scope="module")
def task():
    return load_task(TASK)


def _ft(task, k=1, mode="general"):
    return dataclasses.replace(task, options=dataclasses.replace(
        task.options, fault_tolerance=k, fault_tolerance_mode=mode))


def test_points_csv_is_the_task(task):
    """The ft-check points file holds exactly the task's poses (no drift between the two)."""
    from modarm.api import read_points

    T, _ = read_points(POINTS, "pose")
    np.testing.assert_allclose(T, np.stack([p.world_T_point for p in task.points]), atol=1e-12)


def test_dof_growth_moves_stay_valid_and_in_range(task):
    """Insert/remove moves keep ``task.dof <= dof <= max_dof``, the wrist last, the first joint
    of type 0 or 1 (paper Sec. 2.1), and reach every row count in the range."""
    from modarm.assembly.assembly import validate_for_task

    space = MoveSpace.for_task(task, max_dof=task.dof + 2)
    rng = np.random.default_rng(0)
    a = space.random(rng)
    seen = set()
    first_types = {m.number for m in task.catalog.joints if m.type in (0, 1)}
    for _ in range(2000):
        a = space.neighbour(a, rng)
        dof = a.dof if isinstance(a.dof, int) else a.dof()
        assert task.dof <= dof <= task.dof + 2
        seen.add(dof)
        assert a.rows[-1].is_wrist and not any(r.is_wrist for r in a.rows[:-1])
        assert a.rows[0].joint in first_types
        validate_for_task(a, dataclasses.replace(task, dof=dof))
    assert seen == {task.dof, task.dof + 1, task.dof + 2}


def test_without_growth_the_moves_are_unchanged(task):
    """``max_dof = task.dof`` is the fixed-size move space: same seed, same moves."""
    s0 = MoveSpace.for_task(task)
    s1 = MoveSpace.for_task(task, max_dof=task.dof)
    r0, r1 = np.random.default_rng(7), np.random.default_rng(7)
    a0, a1 = s0.random(r0), s1.random(r1)
    for _ in range(300):
        a0, a1 = s0.neighbour(a0, r0), s1.neighbour(a1, r1)
        assert a0 == a1


@pytest.fixture(scope="module")
def ft_result(task):
    from modarm.design.search import SearchOptions, design

    return design(_ft(task), seed=SEED, budget=20_000,
                  options=SearchOptions(max_dof=task.dof + 2))


def test_ft_design_is_confirmed_by_ft_check(task, ft_result):
    """``--fault-tolerance 1`` returns a design that the independent dense check (ft-check's
    check_points: every joint, 144 frozen angles within its range, 16 starts, refinement)
    confirms 1-fault tolerant at every task point; it has at least the paper's two redundant
    DOFs for general-purpose fault tolerance (Sec. 4.4)."""
    from modarm.faults.workspace import check_points

    r = ft_result
    assert r.success
    assert r.chain.n >= task.dof + 2
    targets = np.stack([p.world_T_point for p in task.points])
    fc = check_points(r.chain, targets, 1, space="pose", joint_limits=True, n_angles=144,
                      n_starts=16, rng=11)
    assert fc.fault_tolerant.all()
    ft = r.fault_tolerance
    assert ft["order"] == 1 and ft["achieved"] == 1 and ft["mode"] == "general"
    assert len(ft["points"]) == len(task.points)
    for p in ft["points"]:
        assert p["fault_tolerant"] and p["margin"] > 0


def test_ft_design_survives_failures_by_an_independent_solver(task, ft_result):
    """Independently of modarm's IK and fault tolerance code (own D-H FK, scipy's bounded
    least squares; :mod:`rod_oracle`): at every task point, every joint frozen at both ends
    of its range and at its middle, the remaining joints still reach the pose within their
    limits and the task's tolerances."""
    from rod_oracle import rod_reaches

    r = ft_result
    chain = r.chain
    tol_p = task.options.tolerance_position
    tol_r = math.radians(task.options.tolerance_angle_deg)
    for k, point in enumerate(task.points):
        goal = point.world_T_point
        for j in range(chain.n):
            for v in np.linspace(chain.q_min[j], chain.q_max[j], 3):
                assert rod_reaches(chain, goal, {j: float(v)}, warm=r.postures[k], seed=j,
                                   starts=32,
                                   tol_pos=tol_p, tol_rot=tol_r), (k + 1, j + 1, v)


def test_fault_free_design_is_not_fault_tolerant(task):
    """The same task without the option: a solution that ft-check shows NOT 1-fault tolerant
    (6 DOF for a 6-D pose: a frozen joint leaves too few), and each failure it names is one:
    the fault-free chain reaches the point, and with that joint frozen at that angle an
    independent solver (:mod:`rod_oracle`) finds no posture either."""
    from rod_oracle import rod_reaches

    from modarm.design.search import design
    from modarm.faults.workspace import check_points

    r = design(task, seed=SEED, budget=20_000)
    assert r.success and r.fault_tolerance is None and r.chain.n == task.dof
    targets = np.stack([p.world_T_point for p in task.points])
    fc = check_points(r.chain, targets, 1, space="pose", joint_limits=True)
    assert not fc.fault_tolerant.any()
    tol_p = task.options.tolerance_position
    tol_r = math.radians(task.options.tolerance_angle_deg)
    for k, goal in enumerate(targets):
        assert rod_reaches(r.chain, goal, {}, warm=r.postures[k], tol_pos=tol_p, tol_rot=tol_r)
        j, v = int(fc.failing_joints[k, 0]), float(fc.failing_angles[k, 0])
        assert r.chain.q_min[j] <= v <= r.chain.q_max[j]
        assert fc.miss[k] > 0
        assert not rod_reaches(r.chain, goal, {j: v}, warm=r.postures[k], starts=16,
                               tol_pos=tol_p, tol_rot=tol_r), (k + 1, j + 1, v)


def test_cli_design_then_ft_check(tmp_path, task, capsys):
    out = tmp_path / "ft.json"
    code = main(["design", str(TASK), "--fault-tolerance", "1", "--seed", str(SEED),
                 "--quiet", "-o", str(out)])
    text = capsys.readouterr().out
    assert code == 0
    assert "fault tolerance" in text.lower()
    doc = json.loads(out.read_text())
    assert doc["success"] and doc["fault_tolerance"]["achieved"] == 1
    assert doc["inputs"]["fault_tolerance"] == 1 and doc["inputs"]["max_dof"] == task.dof + 2
    for p in doc["fault_tolerance"]["points"]:
        wf = p["worst_failure"]
        assert len(wf["joints"]) == 1 and 1 <= wf["joints"][0] <= len(doc["dh"]["rows"])
        assert math.isfinite(wf["angles_deg"][0])
    assert main(["ft-check", str(out), str(POINTS), "--order", "1", "--joint-limits"]) == 0
    capsys.readouterr()
    # the picture of the worst failure of point 1
    wf = doc["fault_tolerance"]["points"][0]["worst_failure"]
    png = tmp_path / "f.png"
    assert main(["render", str(out), "--failure", f"{wf['joints'][0]}:{wf['angles_deg'][0]}",
                 "-o", str(png)]) == 0


def test_cli_bad_requests(tmp_path, capsys):
    out = tmp_path / "x.json"
    assert main(["design", str(TASK), "--fault-tolerance", "-1", "-o", str(out)]) == 2
    assert main(["design", str(TASK), "--fault-tolerance", "1", "--max-dof", "5",
                 "-o", str(out)]) == 2
    with pytest.raises(SystemExit) as exc:
        main(["design", str(TASK), "--ft-mode", "sometimes", "-o", str(out)])
    assert exc.value.code == 2
    assert not out.exists()


def test_general_implies_task_specific(task, ft_result):
    """Task-specific angles (Sec. 5: those the fault-free motion passes through) lie within
    the joints' ranges, so a design confirmed general-purpose 1-fault tolerant also has a zero
    task-mode term, here on a dense 31-angle grid."""
    from modarm.design.ft_penalty import FTSettings, task_ft_penalty

    term = task_ft_penalty(_ft(task, 1, "task"), ft_result.assembly,
                           settings=FTSettings(n_starts=16), n_angles=31)
    assert term.complete and term.total == 0.0


def test_ft_model_counts_one_evaluation_per_assembly(task, ft_result):
    """An evaluation is one P_conf (the fifth term included) of one assembly; a cache hit is
    free (the Sec. 2.4 accounting of the fault-free search, unchanged)."""
    from modarm.design.ft_penalty import FTPenaltyModel

    m = FTPenaltyModel(_ft(task))
    a = ft_result.assembly
    assert m(a) == 0.0 and m.evaluations == 1
    assert m(a) == 0.0 and m.evaluations == 1
    assert m.breakdown(a).total == 0.0 and m.evaluations == 1
    term = m.ft_term(a)  # the dense confirmation's term, with margins
    assert term.n_angles == m.ft_settings.dense_angles and np.all(term.margin > 0)


def test_ft_design_record_says_certified_or_sampled_per_point(task, ft_result):
    """The dense confirmation certifies (modarm.faults.certify): every point of the
    record says whether its fault tolerance is proved for every frozen value, and the
    certified margin agrees with an independent certification of the returned chain."""
    from modarm.faults.certify import certify_points

    ft = ft_result.fault_tolerance
    targets = np.stack([p.world_T_point for p in task.points])
    res = certify_points(ft_result.chain, targets, space="pose", joint_limits=True)
    for i, p in enumerate(ft["points"]):
        assert p["certificate"] == res.verdict(i)
        assert p["certified"] == bool(res.certified[i])
        if p["certified"]:
            assert p["certified_margin"] == pytest.approx(res.margin[i], rel=1e-9)
            assert p["certified_margin"] > 0
