"""Failure pictures and the 3-D view count the design's bodies (issue 14): after a failure,
a task point is marked survived only with a posture that keeps the module bodies out of the
obstacles and each other and whose free joints hold the load, the terms ft-check counts
(:mod:`modarm.design.posture_check`)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from modarm import api

ROOT = Path(__file__).resolve().parents[2]
FT_DESIGN = ROOT / "examples" / "improv-task-ft.json"
FAILURES = [(j, v) for j in range(8) for v in (-120.0, -60.0, 0.0, 60.0, 120.0)]


@pytest.fixture(scope="module")
def world():
    from modarm.design.posture_check import posture_check

    robot = api.load_robot(FT_DESIGN)
    task = robot.load_task()
    return robot, task, posture_check(task, robot.assembly)


def _locked(n, j):
    m = np.zeros(n, dtype=bool)
    m[j] = True
    return m


def test_a_survived_mark_is_a_posture_free_in_the_tasks_world(world):
    """Every point Robot.failure_postures calls survived (score 0) scores 0 in the task's
    world too; the skeleton-only search of the same failures leaves postures that the world
    refuses (bodies in the box or in each other), which the marks used to call survived."""
    from modarm.design.ft_penalty import failure_postures
    from modarm.design.penalty import make_problem

    robot, task, pc = world
    n = robot.chain.n
    q0 = np.stack([robot.posture(p) for p in robot.points])
    anchors = robot.skeleton_anchors(task)
    survived = refused_by_world = 0
    for j, v in FAILURES:
        q, score = robot.failure_postures(task, [j], [math.radians(v)])
        assert np.allclose(q[:, j], math.radians(v))
        phys = pc(_locked(n, j), q)
        assert np.all(phys[score == 0.0] == 0.0), (j + 1, v)
        survived += int(np.count_nonzero(score == 0.0))
        qk, sk = failure_postures(robot.chain, anchors, make_problem(task), q0, [j],
                                  [math.radians(v)])
        refused_by_world += int(np.count_nonzero((sk == 0.0) & (pc(_locked(n, j), qk) > 0)))
    assert survived > len(FAILURES)          # most failures are survived at most points
    assert refused_by_world > 0              # the skeleton alone is not the world


def test_view_failure_sweep_reports_the_physical_part(world):
    """modarm view's failure sweep: its obstacle column is the posture check's score of the
    swept postures, and a survived sample (score 0) has none."""
    from modarm.view import scene as S

    robot, task, pc = world
    sw = S.failure_sweep(robot, task, 2, step_deg=60.0)
    q = sw["q"]
    for i in range(q.shape[0]):
        ok = np.all(np.isfinite(q[i]), axis=1)
        want = pc(_locked(robot.chain.n, 2), q[i][ok])
        np.testing.assert_array_equal(sw["obstacle"][i][ok], want)
        assert np.all(want[sw["score"][i][ok] == 0.0] == 0.0)
