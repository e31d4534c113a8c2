"""The public API (``import modarm``): each function returns a typed result with scipy's
``success``, ``status`` and ``message``, and ``to_dict()`` / ``write()`` give the same file
as the command line; the command line is a shell over these calls."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import modarm
from modarm.cli import main

ROOT = Path(__file__).resolve().parents[1]
EX = ROOT / "examples"
SCALE = ROOT / "tests" / "data" / "scale"


def _same_file(api_doc: dict, cli_doc: dict, volatile=("wall_s", "modarm_version")):
    """The two documents are equal but for run times and the version stamp."""
    from modarm.export.results import jsonable

    strip = lambda d: {k: v for k, v in d.items() if k not in volatile}
    assert json.loads(json.dumps(jsonable(strip(api_doc)))) == strip(cli_doc)


def test_import_is_light_and_the_names_load_on_first_use():
    code = ("import sys, modarm\n"
            "heavy = [m for m in ('numpy', 'numba', 'scipy', 'modarm.api') if m in sys.modules]\n"
            "assert not heavy, heavy\n"
            "names = ['load_task', 'load_robot', 'design', 'ft_check', 'ftws', 'trajectory',"
            " 'sweep', 'DesignResult', 'FTWSResult', 'FTCheckResult', 'FTTrajectoryResult',"
            " 'SweepResult', 'Robot', 'DHChain']\n"
            "assert set(names) <= set(dir(modarm)) and set(names) <= set(modarm.__all__)\n"
            "assert callable(modarm.design) and callable(modarm.ftws)\n"
            "import modarm.design.search\n"
            "assert callable(modarm.design), 'the package binding must stay callable'\n"
            "print('ok')\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=False)
    assert out.returncode == 0 and out.stdout.strip() == "ok", out.stderr
    with pytest.raises(AttributeError, match="no attribute 'nope'"):
        modarm.nope  # noqa: B018


def test_design_result_is_the_command_lines_file(tmp_path, capsys):
    task = modarm.load_task(SCALE / "reach4.task")
    r = modarm.design(task, seed=2, budget=300)
    assert isinstance(r, modarm.DesignResult)
    assert (r.success, r.status, r.message) == (True, 0, "zero penalty")
    assert r.nfev == r.evaluations and r.nit == r.trials and r.x == r.assembly
    assert r.fun == r.penalty == 0.0 and r.postures.shape == (2, 4)
    out = tmp_path / "cli.json"
    assert main(["design", str(SCALE / "reach4.task"), "--seed", "2", "--budget", "300",
                 "--quiet", "-o", str(out)]) == 0
    printed = capsys.readouterr().out  # the same report (but the run's time, on line 1)
    assert printed.split("\n", 1)[1].startswith(r.report().split("\n", 1)[1])
    _same_file(r.to_dict(), json.loads(out.read_text()))
    written = r.write(tmp_path / "api.json")
    assert json.loads(written.read_text())["modarm_version"] == modarm.__version__
    # a path works for the task, and the package modarm.design is the same function
    again = modarm.design(str(SCALE / "reach4.task"), seed=2, budget=300)
    assert again.evaluations == r.evaluations and str(again.assembly) == str(r.assembly)


def test_a_failed_search_reports_why():
    r = modarm.design(modarm.load_task(EX / "paper-fig4.task"), seed=5, budget=20)
    assert (r.success, r.status, r.message) == (False, 2, "budget")
    assert r.evaluations == 20 and r.failures() and r.to_dict()["failures"] == r.failures()


def test_ftws_result(tmp_path, capsys):
    ws = modarm.ftws("planar:1,1,1,0.5", order=1, grid=21)
    assert isinstance(ws, modarm.FTWSResult)
    assert (ws.success, ws.status) == (True, 0) and "samples fault tolerant" in ws.message
    assert ws.grid.annulus == pytest.approx((0.5, 1.5))
    out = tmp_path / "cli.json"
    assert main(["ftws", "planar:1,1,1,0.5", "--order", "1", "--grid", "21", "-o",
                 str(out)]) == 0
    assert ws.lines()[0].split(",")[0] in capsys.readouterr().out
    _same_file(ws.to_dict(), json.loads(out.read_text()))
    doc = json.loads(ws.write(tmp_path / "api.json").read_text())
    assert doc["schema"] == "modarm.ftws/1" and doc["annulus"] == pytest.approx([0.5, 1.5])


def test_ft_check_result(capsys):
    points = EX / "template5-points.csv"
    r = modarm.ft_check("template:5dof", points, order=1)
    assert isinstance(r, modarm.FTCheckResult)
    assert r.status == 1 and not r.success and 0 < r.n_tolerant < len(r.fault_tolerant)
    assert main(["ft-check", "template:5dof", str(points), "--order", "1"]) == 1
    assert capsys.readouterr().out.splitlines() == r.lines()
    doc = r.to_dict()
    assert doc["schema"] == "modarm.ftcheck/1" and doc["success"] is False
    bad = [p for p in doc["points"] if not p["fault_tolerant"]]
    assert bad and all(p["failing"] is None or p["failing"]["joints"] for p in bad)
    # an array of points works as the file does
    rows = np.loadtxt(points, delimiter=",", comments="#", skiprows=1, ndmin=2)
    same = modarm.ft_check(modarm.load_robot("template:5dof"), rows[:, :3], order=1)
    np.testing.assert_array_equal(same.fault_tolerant, r.fault_tolerant)


def test_trajectory_result(tmp_path):
    path = EX / "paths" / "planar-circle-ok.csv"
    t = modarm.trajectory("planar:1,1,1", path, grid=(36, 72), fail=(2, 5))
    assert isinstance(t, modarm.FTTrajectoryResult)
    assert (t.success, t.status) == (True, 0) and t.message.startswith("fault tolerant")
    assert t.alternate["joint"] == 2 and t.alternate["sample"] == 5
    out = tmp_path / "cli.json"
    # the command line's sample is 1-based: --fail 2:6 is the library's fail=(2, 5)
    assert main(["trajectory", "planar:1,1,1", str(path), "--grid", "36,72", "--fail", "2:6",
                 "-o", str(out)]) == 0
    _same_file(t.to_dict(), json.loads(out.read_text()))


def test_sweep_result(tmp_path):
    r = modarm.sweep([SCALE / "reach4.task"], "1-2", tmp_path / "runs", budget=200,
                     progress=None)
    assert isinstance(r, modarm.SweepResult)
    assert (r.success, r.status) == (True, 0) and r.message.startswith("2 of 2 jobs done")
    doc = r.to_dict()
    assert doc["schema"] == "modarm.sweep/1" and doc["counts"]["done"] == 2
    assert json.loads((tmp_path / "runs" / "summary.json").read_text())["rows"] == doc["rows"]
    one = json.loads((tmp_path / "runs" / "reach4" / "seed-1.json").read_text())
    direct = modarm.design(modarm.load_task(SCALE / "reach4.task"), seed=1, budget=200)
    assert one["evaluations"] == direct.evaluations and one["assembly"] == direct.to_dict()[
        "assembly"]


def test_load_robot_of_every_kind(tmp_path):
    builtin = modarm.load_robot("template:5dof")
    assert isinstance(builtin, modarm.Robot) and builtin.kind == "builtin"
    assert builtin.chain.dof == 5 and builtin.assembly is None and builtin.document is None
    r = modarm.design(modarm.load_task(SCALE / "reach4.task"), seed=1, budget=200)
    path = r.write(tmp_path / "d.json")
    robot = modarm.load_robot(path)
    assert robot.kind == "design" and str(robot.assembly) == str(r.assembly)
    assert robot.chain == r.chain
    for k in range(2):
        np.testing.assert_allclose(robot.posture(k + 1), r.postures[k], atol=1e-12)
    assert robot.task_file is not None and robot.load_task().dof == 4


def test_module_database_design_through_the_api(tmp_path):
    task = modarm.load_task(EX / "improv-task.toml")
    assert task.uses_module_db and task.catalog.db is not None
    r = modarm.design(task, seed=1)
    assert r.success and r.uses_module_db
    doc = r.to_dict()
    assert doc["assembly"]["catalog"] == "modules" and doc["postures"][0]["joints"]
    robot = modarm.load_robot(r.write(tmp_path / "d.json"))
    assert robot.uses_module_db and robot.model.dof == r.chain.dof
    np.testing.assert_allclose(robot.posture(1), r.postures[0], atol=1e-12)
    ws = modarm.ft_check(robot, [[0.3, 0.0, 0.5]], order=1, space="position", n_angles=8)
    assert ws.status in (0, 1) and len(ws.fault_tolerant) == 1


@pytest.mark.parametrize("package", ["modarm", "modarm.design", "modarm.faults",
                                     "modarm.render", "modarm.modules", "modarm.kinematics",
                                     "modarm.assembly", "modarm.task", "modarm.scale"])
def test_every_public_name_resolves(package):
    """Each name a package lists in ``__all__`` (many load lazily) is there."""
    import importlib

    mod = importlib.import_module(package)
    missing = [n for n in mod.__all__ if not hasattr(mod, n)]
    assert missing == []
