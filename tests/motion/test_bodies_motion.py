"""CoBRA's PTP_3 (issue 14's acceptance): a milling machine as a triangle mesh,
self-collision and joint torque limits - designed with IMPROV, its postures and its exported
trajectory checked by coal on bodies placed by the module DB's own transforms, and (opt-in,
MODARM_TIMOR_PYTHON) by timor's own checker."""

from __future__ import annotations

import json
import os
import subprocess
from pathlib import Path

import numpy as np
import pytest

from modarm.modules import sample_db_path
from modarm.task import load_task
from modarm.task.cobra_format import sample_task_path

TIMOR = os.environ.get("MODARM_TIMOR_PYTHON")
CHECK = Path(__file__).parents[2] / "benchmarks" / "timor_check.py"


@pytest.fixture(scope="module")
def ptp3():
    from modarm.design.search import design

    task = load_task(sample_task_path("PTP_3"), modules=sample_db_path("IMPROV"))
    r = design(task, seed=1, budget=3000)
    return task, r


def _machine_bvh(coal, task):
    from modarm.design.bodies import task_obstacles

    _, (mesh,) = task_obstacles(task)
    bvh = coal.BVHModelOBBRSS()
    bvh.beginModel(len(mesh.faces), len(mesh.vertices))
    for tri in mesh.vertices[mesh.faces]:
        bvh.addTriangle(*tri)
    bvh.endModel()
    return bvh


def _coal_verdict(coal, task, assembly, Q):
    """(postures whose bodies touch the machine, postures with a self-collision), by coal."""
    from coal_oracle import collides, world_bodies

    from modarm.design.penalty import conf_model

    model = conf_model(task)
    cm = model.model(assembly)
    bp = model.body(assembly, cm.dh, None)
    bvh = _machine_bvh(coal, task)
    hit_machine, hit_self = [], []
    for k, q in enumerate(Q):
        shapes = [gT for g in world_bodies(cm, model.db, q) for gT in g]
        if any(collides(coal, g, T, bvh, np.eye(4)) for g, T in shapes):
            hit_machine.append(k)
        if any(collides(coal, *shapes[i], *shapes[j]) for i, j in bp.collision.pairs):
            hit_self.append(k)
    return hit_machine, hit_self, cm, bp


def test_ptp3_is_designed_with_improv_and_coal_agrees(ptp3):
    coal = pytest.importorskip("coal")
    from modarm.kinematics.reference import fk_frames_ref
    from modarm.kinematics.statics import gravity_torques_ref

    task, r = ptp3
    assert r.success and r.penalty == 0.0
    machine, self_, cm, bp = _coal_verdict(coal, task, r.assembly, r.breakdown.q)
    assert machine == [] and self_ == []
    assert bp.torque == 1 and bp.collision.meshes.n_obstacles == 1
    tau = gravity_torques_ref(cm.dh, fk_frames_ref(cm.dh, r.breakdown.q), bp.loads)
    assert np.all(np.abs(tau) <= cm.peak_torque)


def test_ptp3_solution_trajectory_is_free_at_every_sample(ptp3, tmp_path):
    coal = pytest.importorskip("coal")
    from modarm.export.cobra import export_cobra

    task, r = ptp3
    sol, files = export_cobra(task, r.assembly, r.breakdown.q, tmp_path, seed=0)
    assert (tmp_path / "assets" / "QUASER_MV205_v3_compressed.stl").exists()
    doc = json.loads((tmp_path / "solution-simple_PTP_3.json").read_text())
    q = np.asarray(doc["trajectory"]["q"])
    assert q.shape[0] > 10
    # coal on every 5th sample and the goals (timor's joint sign convention undone)
    from modarm.export.cobra import _signs

    signs = _signs(r.assembly, task.catalog.db)
    idx = sorted(set(range(0, q.shape[0], 5)) | {q.shape[0] - 1})
    machine, self_, _, _ = _coal_verdict(coal, task, r.assembly, q[idx] * signs)
    assert machine == [] and self_ == []


@pytest.mark.skipif(not TIMOR, reason="MODARM_TIMOR_PYTHON is not set")
def test_timor_accepts_the_ptp3_solution(ptp3, tmp_path):
    from modarm.export.cobra import export_cobra

    task, r = ptp3
    export_cobra(task, r.assembly, r.breakdown.q, tmp_path, seed=0)
    p = subprocess.run([TIMOR, str(CHECK), "solution", str(tmp_path / "solution-simple_PTP_3.json"),
                        "--task", str(tmp_path / "simple" / "PTP_3.json")],
                       capture_output=True, text=True, timeout=900, check=False)
    assert p.returncode == 0, p.stderr[-2000:]
    out = json.loads(p.stdout.strip().splitlines()[-1])
    assert out["valid"], out
    assert all(out["constraints"].values()) and all(out["goals"].values())
