"""Module databases on the command line: ``--modules DB.json`` and ``[catalog] modules`` in a
TOML task, for ``check``, ``count``, ``dh --chain`` and ``design``; and issue 12's bad input,
each one line naming the file and the JSON path, exit status 2, no traceback."""

from __future__ import annotations

import copy
import json
import shutil
from pathlib import Path

import pytest

from modarm.cli import main
from modarm.modules import sample_db_path

ROOT = Path(__file__).resolve().parents[2]
FIG4 = ROOT / "examples" / "paper-fig4.task"
IMPROV_TASK = ROOT / "examples" / "improv-task.toml"
PRIMITIVES = sample_db_path("geometric_primitive_modules")


def _run(capsys, *argv):
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


def test_check_count_and_dh_of_a_toml_task_with_a_module_database(capsys, tmp_path):
    code, out, _ = _run(capsys, "check", IMPROV_TASK)
    assert code == 0 and "valid task (TOML format), 16 modules" in out
    line = next(x for x in out.splitlines() if "module database" in x)
    assert line.endswith("IMPROV (shipped with modarm)")  # a shipped database by its name
    assert "end effectors          101, 12, 13, 16 (the search may use any)" in out
    code, out, _ = _run(capsys, "count", IMPROV_TASK, "--max-modules", "9")
    assert code == 0
    assert out.splitlines()[0] == "23,401,984 chains of 6 DOF with at most 9 modules"
    robot = tmp_path / "r.json"
    code, out, _ = _run(capsys, "dh", IMPROV_TASK, "--chain", "1 21 4 22 5 23 12", "--json",
                        robot)
    assert code == 0 and out.startswith("Chain 1 21 4 22 5 23 12  (6 DOF)")
    doc = json.loads(robot.read_text())
    assert doc["schema"] == "modarm.robot/1" and doc["assembly"]["catalog"] == "modules"
    assert [e["module"] for e in doc["assembly"]["chain"]] == ["1", "21", "4", "22", "5", "23",
                                                               "12"]
    assert [r["d"] for r in doc["dh"]["rows"]] == pytest.approx(
        [0.1013, 0.1013, 0.1013, 0.3012, 0.0, 0.2378])


def test_modules_option_replaces_the_paper_catalog(capsys):
    """``--modules`` with a paper-format task: the task's points, its catalog replaced."""
    code, out, _ = _run(capsys, "check", FIG4, "--modules", PRIMITIVES)
    assert code == 0 and "valid task (paper format), 10 modules" in out
    assert "joint modules          2 (1 prismatic, 1 revolute joints)" in out
    code, out, _ = _run(capsys, "count", FIG4, "--modules", PRIMITIVES, "--max-modules", "16")
    assert code == 0 and " chains of 7 DOF with at most 16 modules" in out.splitlines()[0]
    code, _, err = _run(capsys, "count", FIG4, "--modules", PRIMITIVES, "--max-modules", "8")
    assert code == 2 and err.count("\n") == 1
    assert "no chain of 7 DOF with at most 8 modules (base base, end effector eef)" in err


def test_base_and_end_effector_options(capsys, tmp_path):
    code, out, _ = _run(capsys, "count", IMPROV_TASK, "--max-modules", "9",
                        "--end-effector", "12")
    assert code == 0 and "(base 1; end effector 12;" in out
    code, _, err = _run(capsys, "count", IMPROV_TASK, "--end-effector", "21")
    assert code == 2 and err.count("\n") == 1
    assert "module '21' of " in err and "is not an end effector" in err
    code, _, err = _run(capsys, "design", IMPROV_TASK, "--base", "nope", "-o",
                        tmp_path / "x.json")
    assert code == 2 and "expected a module ID of" in err and "got 'nope'" in err
    assert not (tmp_path / "x.json").exists()


def test_toml_catalog_keys_are_checked(capsys, tmp_path):
    text = IMPROV_TASK.read_text()
    folder = tmp_path / "tasks"
    folder.mkdir()
    cases = {
        "missing.toml": (text.replace("../src/modarm/data/modules/IMPROV/modules.json",
                                      "nowhere.json"),
                         (":13: expected modules: a module database file (relative to the "
                          "task file), got 'nowhere.json', which is not there")),
        "mixed.toml": (text.replace("[catalog]\n", "[catalog]\norientations = 8\n"),
                       (": expected a key of [catalog] (modules, base, end_effector, "
                        "max_modules, symmetry), got unknown key 'orientations'")),
        "eef.toml": (text.replace("[catalog]\n", '[catalog]\nend_effector = "21"\n'),
                     ("expected end_effector: the ID of an end effector module of the "
                      "database, got '21', which is not an end effector")),
        "sym.toml": (text.replace("[catalog]\n", "[catalog]\nsymmetry = { schunk = 0 }\n"),
                     "expected symmetry.schunk: an integer R from 1 to 3,600, got 0"),
    }
    db = (ROOT / "src/modarm/data/modules/IMPROV/modules.json").resolve()
    for name, (body, message) in cases.items():
        path = folder / name
        path.write_text(body.replace("../src/modarm/data/modules/IMPROV/modules.json", str(db)))
        code, _, err = _run(capsys, "check", path)
        assert code == 2 and err.count("\n") == 1, (name, err)
        assert f"modarm check: error: {path}" in err and message in err, (name, err)


def _bad_db(tmp_path, name, mutate):
    data = json.loads(PRIMITIVES.read_text())
    mutate(data)
    path = tmp_path / name / "modules.json"
    path.parent.mkdir()
    path.write_text(json.dumps(data, indent=1))
    return path


def _set_pose(d, path, value):
    obj = d
    for k in path[:-1]:
        obj = obj[k]
    obj[path[-1]] = value


def _no_joint_modules(d):
    d["modules"] = [m for m in d["modules"] if not m.get("joints")]


BAD = {
    "dangling": (lambda d: d["modules"][1]["joints"][0].__setitem__("parent", "b7"),
                 "modules[1].joints[0].parent: no body 'b7'"),
    "skewed": (lambda d: _set_pose(d, ["modules", 4, "bodies", 0, "connectors", 0, "pose"],
                                   [[1, 0.2, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]),
               "modules[4].bodies[0].connectors[0].pose"),
    "inverted": (lambda d: d["modules"][1]["joints"][0]["limits"].update(
        positionLower=1.0, positionUpper=-1.0), "modules[1].joints[0].limits"),
    "duplicate": (lambda d: d["modules"][5]["header"].__setitem__("ID", "i_15"),
                  "modules[5].header.ID: duplicate module ID 'i_15'"),
    "no-chain": (_no_joint_modules, "no chain"),
}


@pytest.mark.parametrize("case", sorted(BAD))
@pytest.mark.parametrize("command", ["check", "design"])
def test_bad_module_databases_are_one_line(case, command, tmp_path, capsys):
    mutate, where = BAD[case]
    db = _bad_db(tmp_path, case, copy.deepcopy(mutate))
    args = [command, FIG4, "--modules", db]
    if command == "design":
        args += ["-o", tmp_path / "d.json", "--budget", "5", "--quiet"]
    code, _, err = _run(capsys, *args)
    assert code == 2, err
    assert err.count("\n") == 1 and "Traceback" not in err, err
    assert f"modarm {command}: error: {db}" in err and where in err, err
    assert not (tmp_path / "d.json").exists()


def test_bad_module_database_named_by_a_toml_task(tmp_path, capsys):
    db = _bad_db(tmp_path, "kit", BAD["dangling"][0])
    task = tmp_path / "task.toml"
    task.write_text(IMPROV_TASK.read_text().replace(
        "../src/modarm/data/modules/IMPROV/modules.json", "kit/modules.json"))
    code, _, err = _run(capsys, "design", task, "-o", tmp_path / "d.json")
    assert code == 2 and err.count("\n") == 1
    assert f"{db}: modules[1].joints[0].parent: no body 'b7'" in err


def test_a_sweep_reruns_jobs_whose_module_database_changed(tmp_path):
    """Resume keys a job on its task's content, and for a module-database task on the
    database's content too: an edited database runs the job again."""
    import modarm

    kit = tmp_path / "kit"
    kit.mkdir()
    db = kit / "modules.json"
    db.write_text((ROOT / "src/modarm/data/modules/IMPROV/modules.json").read_text())
    # its collision meshes travel with it (the design counts the modules' bodies)
    shutil.copytree(ROOT / "src/modarm/data/modules/IMPROV/STLfiles", kit / "STLfiles")
    task = tmp_path / "improv.toml"
    task.write_text(IMPROV_TASK.read_text().replace(
        "../src/modarm/data/modules/IMPROV/modules.json", "kit/modules.json"))
    first = modarm.sweep([task], [1], tmp_path / "runs", budget=200)
    assert first.ran == [("improv", 1)]
    again = modarm.sweep([task], [1], tmp_path / "runs", budget=200)
    assert again.ran == [] and again.skipped == [("improv", 1)]
    data = json.loads(db.read_text())
    data["modules"][7]["joints"][0]["limits"]["positionUpper"] = 2.9
    db.write_text(json.dumps(data))
    third = modarm.sweep([task], [1], tmp_path / "runs", budget=200)
    assert third.ran == [("improv", 1)] and third.success
