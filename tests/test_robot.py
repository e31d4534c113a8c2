"""The one robot reader (``modarm.load_robot``): built-ins, robot files and design files, with
their assemblies (paper rows or module chains), postures, tasks and module databases; bad
files are one line naming the file and the JSON path."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

import modarm
from modarm.errors import RobotFileError
from modarm.export.results import chain_to_dict, write_json_atomic
from modarm.modules import (
    assembly_to_json,
    compile_chain,
    parse_chain,
    random_chain,
    read_db,
    sample_db_path,
)
from modarm.robot import load_robot

ROOT = Path(__file__).resolve().parents[1]
FIG4 = ROOT / "examples" / "paper-fig4.task"
TABLE1 = "10/4/1 14/4/3 3/3/0 12/6/3 14/0/W"


def _module_design(tmp_path, kit="geometric_primitive_modules", seed=3):
    """A design-like file of a random chain with a prismatic joint, postures in file units."""
    db = read_db(sample_db_path(kit))
    rng = np.random.default_rng(seed)
    while True:
        chain = random_chain(db, rng, max_modules=8, min_dof=2, max_dof=4)
        model = compile_chain(chain, db)
        if model.dh.prismatic.any():
            break
    q = rng.uniform(model.dh.q_min, model.dh.q_max)
    doc = {"schema": "modarm.design/1",
           "assembly": assembly_to_json(chain, sample_db_path(kit), model.base_pose),
           **chain_to_dict(model.dh),
           "postures": [{"point": 1, "joint_values": model.q_to_file(q).tolist(),
                         "joints": [[i, j] for i, j in model.joints]}]}
    return write_json_atomic(tmp_path / "m.json", doc), model, q, doc


def test_builtin_and_robot_file(tmp_path):
    b = load_robot("planar:1,1,1,0.5")
    assert (b.kind, b.source, b.document, b.assembly, b.points) == (
        "builtin", "planar:1,1,1,0.5", None, None, [])
    assert b.chain.a.tolist() == [1.0, 1.0, 1.0, 0.5]
    path = tmp_path / "r.json"
    from modarm.cli import main

    assert main(["dh", str(FIG4), "--assembly", TABLE1, "--json", str(path)]) == 0
    r = load_robot(path)
    assert r.kind == "robot" and str(r.assembly) == TABLE1 and r.name == "r"
    assert r.task_file == FIG4 or Path(r.task_file).resolve() == FIG4.resolve()
    idx, local = r.skeleton_anchors()
    assert len(idx) == len(local) == 17  # the base point and Table 1's 16 segments
    joints = r.joint_anchors()
    assert joints[0].tolist() == list(range(7))


def test_design_postures_and_task(tmp_path):
    task = modarm.load_task(ROOT / "tests" / "data" / "scale" / "reach4.task")
    res = modarm.design(task, seed=1, budget=200)
    r = load_robot(res.write(tmp_path / "d.json"))
    assert r.kind == "design" and r.points == [1, 2]
    np.testing.assert_allclose(r.posture(2), res.postures[1], atol=1e-12)
    with pytest.raises(RobotFileError, match=r"no posture for task point 3 \(the file has "
                                             r"points \[1, 2\]\)"):
        r.posture(3)
    assert r.load_task() == task


def test_a_module_design_in_file_units(tmp_path):
    """Postures of a module chain are in file units (degrees, lengths for the prismatic
    joint) and come back in radians and lengths; the compiled chain is the file's."""
    path, model, q, doc = _module_design(tmp_path)
    r = load_robot(path)
    assert r.uses_module_db and r.model.dof == model.dof
    np.testing.assert_allclose(r.posture(1), q, atol=1e-12)
    p = int(np.flatnonzero(model.dh.prismatic)[0])
    assert doc["postures"][0]["joint_values"][p] == pytest.approx(q[p])
    assert doc["dh"]["rows"][p]["prismatic"] is True
    idx, _ = r.skeleton_anchors()
    np.testing.assert_array_equal(idx, model.skeleton_frame)
    assert parse_chain(r.assembly_text, r.db) == model.chain  # the short text form


def test_module_design_problems_are_one_line(tmp_path):
    *_, doc = _module_design(tmp_path)
    moved = dict(doc, assembly={**doc["assembly"], "modules_file": "nowhere/modules.json"})
    p = write_json_atomic(tmp_path / "moved.json", moved)
    with pytest.raises(RobotFileError, match=r"moved.json: assembly.modules_file: expected a "
                                             r"module database file, got 'nowhere"):
        load_robot(p).model  # noqa: B018 - the DB is looked up on first use
    edited = json.loads(json.dumps(doc))
    edited["dh"]["rows"][0]["a"] += 0.01
    p = write_json_atomic(tmp_path / "edited.json", edited)
    with pytest.raises(RobotFileError, match="edited.json: dh: expected the D-H chain of the "
                                             "assembly"):
        load_robot(p).model  # noqa: B018
    bad = json.loads(json.dumps(doc))
    bad["assembly"]["chain"][1]["orientation"] = "x"
    p = write_json_atomic(tmp_path / "bad.json", bad)
    with pytest.raises(RobotFileError, match=r"bad.json: assembly.chain\[1\].orientation: "
                                             "expected an integer"):
        load_robot(p)
    bad = json.loads(json.dumps(doc))
    bad["postures"][0]["joints"] = bad["postures"][0]["joints"][:-1]
    p = write_json_atomic(tmp_path / "joints.json", bad)
    with pytest.raises(RobotFileError, match=r"joints.json: postures\[0\].joints: expected one "
                                             r"\[chain index, joint ID\] per joint value"):
        load_robot(p)


def test_failure_postures_of_a_design(tmp_path):
    """Robot.failure_postures freezes the joint at the value and keeps the rest reaching
    where it can (its own check: the frozen column equals the value)."""
    task = modarm.load_task(ROOT / "examples" / "ft-task.toml")
    res = modarm.design(task, seed=1, budget=300)
    r = load_robot(res.write(tmp_path / "d.json"))
    q, score = r.failure_postures(task, [0], [math.radians(20.0)])
    assert q.shape == (len(task.points), r.chain.n) and score.shape == (len(task.points),)
    np.testing.assert_allclose(q[:, 0], math.radians(20.0))
    with pytest.raises(modarm.RequestError, match="outside its range"):
        r.failure_postures(task, [0], [math.radians(170.0)])
