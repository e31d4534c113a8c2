"""timor-python's own verdict on modarm's CoBRA files (opt-in: set MODARM_TIMOR_PYTHON).

timor-python 1.1.1 pins numpy < 2 and builds C++ at install, so it is not a test dependency:
these tests run ``benchmarks/timor_check.py`` with the interpreter MODARM_TIMOR_PYTHON names
(e.g. ``/work/tvenv/bin/python``) and skip otherwise.
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
import subprocess
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from modarm.modules import sample_db_path
from modarm.task import load_task, write_cobra
from modarm.task.cobra_format import cobra_document, sample_task_path
from modarm.task.tolerance import PoseTolerance, ToleranceBound, within

TIMOR = os.environ.get("MODARM_TIMOR_PYTHON")
CHECK = Path(__file__).parents[2] / "benchmarks" / "timor_check.py"
pytestmark = pytest.mark.skipif(not TIMOR, reason="MODARM_TIMOR_PYTHON is not set")


def _timor(*args) -> dict:
    r = subprocess.run([TIMOR, str(CHECK), *map(str, args)], capture_output=True, text=True,
                       timeout=600, check=False)
    assert r.returncode == 0, r.stderr[-2000:]
    return json.loads(r.stdout.strip().splitlines()[-1])


def _ptp1_checked(db, seed, tmp_path) -> dict:
    """PTP_1 designed with module set ``db``, exported, and timor's verdict on it."""
    from modarm.design.search import design
    from modarm.export.cobra import export_cobra

    task = load_task(sample_task_path("PTP_1"), modules=sample_db_path(db))
    r = design(task, seed=seed, budget=3000)
    assert r.success
    export_cobra(task, r.assembly, r.breakdown.q, tmp_path, seed=seed)
    sol = json.loads((tmp_path / "solution-simple_PTP_1.json").read_text())
    assert sol["moduleSet"] == db and (tmp_path / db / "modules.json").is_file()
    return _timor("solution", tmp_path / "solution-simple_PTP_1.json",
                  "--task", tmp_path / "simple" / "PTP_1.json")


# benchmarks/cobra.py lists which seeds timor accepts (10/10 for both sets on the code of
# 2026-12-18: seeds 1, 2, 4 and IMPROV's 5 were rejected for self-collisions of pairs that
# modarm dropped because they overlap at q = 0, which timor's robot of an assembly keeps)
@pytest.mark.parametrize("db, seed", [("geometric_primitive_modules", 0), ("IMPROV", 0),
                                      ("geometric_primitive_modules", 2)])
def test_timor_accepts_a_ptp1_solution_with_either_module_set(db, seed, tmp_path):
    out = _ptp1_checked(db, seed, tmp_path)
    assert out["valid"], out
    assert out["goals"] == {"1": True, "2": True}


def _modarm_pairs(db_name, modules):
    """modarm's self-collision body pairs of a serial chain, as [[module index, body ID]]."""
    from modarm.design.bodies import body_problem
    from modarm.modules import compile_chain, parse_chain
    from modarm.task.model import Task, TaskOptions, TaskPoint, load_module_catalog

    cat = load_module_catalog(sample_db_path(db_name))
    db = cat.db
    cm = compile_chain(parse_chain(" ".join(modules), db), db)
    task = Task(dof=cm.dof, dims=3, catalog=cat, mi_min=0.0,
                points=(TaskPoint((0.3, 0.2, 0.5), (0.0, 0.0, 0.0)),), obstacles=(),
                options=TaskOptions(first_joint_vertical=False), source="pairs-test")
    bp = body_problem(task, cm.dh, chain_model=cm, db=db)
    rob = bp.collision.robot

    def body(b):
        return (int(cm.body_element[b]), str(cm.body_ids[b]))

    return {tuple(sorted((body(int(rob.body[i])), body(int(rob.body[j])))))
            for i, j in bp.collision.pairs}


@pytest.mark.parametrize("db_name, modules", [
    ("IMPROV", "1 21 7 22 8 29 13"),                     # ignore_collisions: rigid_via_joint
    ("IMPROV", "1 14 22 6 8 8 8 5 23 4 29 14 4 16"),
    ("geometric_primitive_modules", "base J1 l_15 l_15 J2 i_15 J1 i_15 l_45 i_15 J1 J2 J1 eef"),
    ("geometric_primitive_modules", "base J2 J2 i_45 J2 J1 J2 J2 eef"),
])
def test_self_collision_pairs_are_timors(db_name, modules):
    """The body pairs modarm checks for self-collision are exactly those of timor's robot of
    the same assembly (by the DB's ignore_collisions; pairs overlapping at q = 0 kept: the
    first geometric_primitive_modules chain has some, which timor reports at q = 0)."""
    ids = modules.split()
    out = _timor("pairs", sample_db_path(db_name), *ids)
    theirs = {tuple(sorted(tuple(b) for b in p)) for p in out["pairs"]}
    assert _modarm_pairs(db_name, ids) == theirs
    if ids[1] == "J1" and ids[2] == "l_15":
        assert [[0, "base"], [5, "i_15"]] in out["home"]


def test_timor_accepts_a_paper_catalog_solution(tmp_path):
    from test_cobra_export import _paper_task_and_design

    from modarm.export.cobra import export_cobra

    task, a, Q = _paper_task_and_design()
    export_cobra(task, a, Q, tmp_path, seed=0)
    out = _timor("solution", tmp_path / "solution-paper-two.json",
                 "--task", tmp_path / "paper-two.json")
    assert out["valid"], out


@pytest.mark.parametrize("name", ["PTP_1", "PTP_3", "PTP_pause", "Empty"])
def test_timor_reads_modarms_writing_of_the_samples_as_the_samples(name, tmp_path):
    """Written from the Task alone (no kept metadata: authors, dates, obstacle names, visual
    meshes, constraint order), timor sees the same goals, obstacle geometry, frames,
    constraints and interpreted header; with the kept metadata, the same task in every part."""
    import shutil

    src = sample_task_path(name)
    task = load_task(src)
    bare = dataclasses.replace(task, cobra=None)
    out = tmp_path / "simple" / f"{name}.json"
    out.parent.mkdir()
    out.write_text(json.dumps(cobra_document(bare)))
    if task.obstacles:            # timor loads the meshes: give both copies the assets
        assets = Path("/work/shared/cobra/tasks/assets")
        if not assets.exists():
            pytest.skip("the PTP_3 mesh assets are not on this machine")
        for d in (tmp_path / "assets", tmp_path / "orig" / "assets"):
            shutil.copytree(assets, d)
    orig = tmp_path / "orig" / "simple" / f"{name}.json"
    orig.parent.mkdir(parents=True)
    shutil.copy(src, orig)
    res = _timor("task-equal", orig, out)["parts"]
    parts = ["goals", "obstacle_geometry", "frames", "constraints_any_order",
             "header_interpreted"]
    if any("is dropped" in n for n in task.notes):
        parts.remove("goals")        # the Task holds no pause goal: only the metadata does
    assert all(res[k] for k in parts), res
    out.write_text(json.dumps(cobra_document(task)))
    assert _timor("task-equal", orig, out)["equal"]


def test_timor_loads_the_paper_task_written_as_cobra(tmp_path):
    task = load_task("examples/paper-fig4.task")
    (path, _) = write_cobra(task, tmp_path / "fig4.json")
    res = _timor("task-equal", path, path)
    assert res["equal"]


def _random_tolerance(rng):
    names = ["x", "y", "z", "r_cyl", "phi_cyl", "r_sph", "theta", "phi_sph", "N_x", "N_y", "N_z",
             "Theta_R"]
    bounds = []
    for p in rng.choice(names, size=int(rng.integers(1, 4)), replace=False):
        frame = str(rng.choice(["nominal", "world"]))
        if p in ("x", "y", "z"):
            lo, hi = sorted(rng.uniform(-0.05, 0.05, 2))
        elif p in ("r_cyl", "r_sph"):
            lo, hi = 0.0, float(rng.uniform(0.01, 0.06))
        elif p in ("theta", "Theta_R"):
            lo, hi = 0.0, float(rng.uniform(0.1, 2.5))
        else:
            lo, hi = sorted(rng.uniform(-math.pi, math.pi, 2))
        bounds.append(ToleranceBound(str(p), float(lo), float(hi), frame))
    return PoseTolerance(tuple(bounds))


def test_tolerance_projections_agree_with_timor(tmp_path):
    """modarm's exact boxes give timor's verdicts (away from the 1e-12 slack at the bounds)."""
    from modarm.task.tolerance import bound_values

    rng = np.random.default_rng(31)
    cases, mine = [], []
    for _ in range(300):
        tol = _random_tolerance(rng)
        D = np.eye(4)
        D[:3, :3] = Rotation.random(random_state=int(rng.integers(1 << 30))).as_matrix()
        D[:3, 3] = rng.normal(size=3)
        d = np.eye(4)
        d[:3, :3] = Rotation.from_rotvec(rng.normal(scale=0.8, size=3)).as_matrix()
        d[:3, 3] = rng.normal(scale=0.03, size=3)
        T = D @ d
        v = bound_values(T, D, tol)
        lo = np.array([b.lo for b in tol.bounds])
        hi = np.array([b.hi for b in tol.bounds])
        if np.min(np.abs(np.concatenate([v - lo, v - hi]))) < 1e-9:
            continue
        cases.append({"nominal": D.tolist(), "real": T.tolist(),
                      "pose": {"toleranceProjection": [b.projection for b in tol.bounds],
                               "tolerance": [[b.lo, b.hi] for b in tol.bounds],
                               "toleranceFrame": [b.frame for b in tol.bounds]}})
        mine.append(bool(within(T, D, tol)))
    assert sum(mine) > 30 and len(mine) - sum(mine) > 30      # both verdicts well represented
    path = tmp_path / "cases.json"
    path.write_text(json.dumps({"cases": cases}))
    assert _timor("tolerance", path)["valid"] == mine
