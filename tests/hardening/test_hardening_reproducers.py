"""Every reproducer of issue 11, as a test: exit code, one line, no traceback, and every
input byte-identical afterwards.

Run in-process through :func:`modarm.cli.main` (what the ``modarm`` script calls), except
where the entry point itself matters (a few go through a child process).
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import pytest
from hardening_helpers import (
    CIRCLE,
    FIG4,
    FIG4_TOML,
    POINTS5,
    TABLE1,
    copy,
    digest,
    one_error_line,
    replace_line,
    run_modarm,
)

from modarm.cli import main

# ------------------------------------------------------------------------------------------
# data loss: an output that is an input (or a file modarm did not write) is refused


@pytest.fixture
def work(tmp_path, monkeypatch):
    """A scratch folder holding copies of the inputs, as the working directory."""
    monkeypatch.chdir(tmp_path)
    copy(FIG4, tmp_path, "fig4.task")
    copy(CIRCLE, tmp_path, "circ.csv")
    copy(POINTS5, tmp_path, "pts.csv")
    return tmp_path


def _refused(argv, capsys, *inputs, fragment="refusing to write over an input"):
    before = {p: digest(p) for p in inputs}
    assert main([str(a) for a in argv]) == 2
    line = one_error_line(capsys.readouterr().err, argv[0])
    assert fragment in line, line
    assert {p: digest(p) for p in inputs} == before
    return line


def test_ftws_output_over_a_task_file_is_refused(work, capsys):
    """Issue 11: ``modarm ftws planar:1,1,1 -o fig4.task`` overwrote the task file."""
    line = _refused(["ftws", "planar:1,1,1", "-o", "fig4.task"], capsys, "fig4.task",
                    fragment="it exists and is not a result modarm wrote")
    assert line.startswith("modarm ftws: error: -o fig4.task: ")


def test_dh_json_over_its_task_is_refused(work, capsys):
    line = _refused(["dh", "fig4.task", "--assembly", TABLE1, "--json", "fig4.task"], capsys,
                    "fig4.task")
    assert "TASK fig4.task" in line


def test_trajectory_output_over_its_path_is_refused(work, capsys):
    _refused(["trajectory", "planar:1,1,1", "circ.csv", "-o", "circ.csv"], capsys, "circ.csv")


@pytest.mark.parametrize("how", ["symlink", "hardlink", "dotted"])
def test_an_output_that_resolves_to_an_input_through_a_link_is_refused(work, capsys, how):
    target = work / "out.task"
    if how == "symlink":
        target.symlink_to(work / "fig4.task")
    elif how == "hardlink":
        os.link(work / "fig4.task", target)
    else:
        target = Path(".") / "sub" / ".." / "fig4.task"
        (work / "sub").mkdir()
    _refused(["dh", "fig4.task", "--assembly", TABLE1, "--json", str(target)], capsys,
             "fig4.task")


def test_design_output_over_its_task_is_refused(work, capsys):
    _refused(["design", "fig4.task", "--budget", "1", "--quiet", "-o", "fig4.task"], capsys,
             "fig4.task")


def test_picture_directory_that_holds_the_input_is_refused(work, capsys):
    """``--png DIR`` writes DIR/path.png: not when DIR/path.png is the path file itself."""
    (work / "figs").mkdir()
    copy(CIRCLE, work / "figs", "path.png")
    line = _refused(["trajectory", "planar:1,1,1", "figs/path.png", "-o", "t.json",
                     "--png", "figs"], capsys, "figs/path.png")
    assert "--png figs/path.png" in line
    assert not (work / "t.json").exists()


def test_template_output_over_its_points_is_refused(work, capsys):
    _refused(["template", "show", "5dof", "pts.csv", "-o", "pts.csv"], capsys, "pts.csv")


def test_render_and_export_outputs_over_their_inputs_are_refused(work, capsys):
    assert main(["dh", "fig4.task", "--assembly", TABLE1, "--json", "robot.json"]) == 0
    capsys.readouterr()
    _refused(["export", "robot.json", "--urdf", "robot.json"], capsys, "robot.json")
    _refused(["export", "robot.json", "--urdf", "fig4.task", "--task", "fig4.task"], capsys,
             "fig4.task", "robot.json")


def test_render_picture_over_the_results_task_is_refused(work, capsys):
    """The task a result names (its ``inputs.task``) is an input of render too."""
    assert main(["design", "fig4.task", "--seed", "1", "--budget", "3", "--quiet",
                 "-o", "d.json"]) in (0, 1)
    capsys.readouterr()
    os.link(work / "fig4.task", work / "fig4.png")
    _refused(["render", "d.json", "-o", "fig4.png"], capsys, "fig4.task", "d.json")


def test_sweep_files_never_replace_a_task_file(work, capsys):
    """A task file kept in the sweep directory under a result's name is not overwritten."""
    out = work / "runs"
    (out / "fig4").mkdir(parents=True)
    copy(FIG4, out / "fig4", "seed-1.json")
    task = out / "fig4" / "seed-1.json"
    line = _refused(["sweep", "fig4.task", str(task), "--seeds", "1", "-o", str(out)], capsys,
                    task)  # fig4.task's seed 1 would be written there
    assert f"-o {task}: refusing" in line
    renamed = copy(FIG4, out, "summary.json")
    _refused(["sweep", str(renamed), "--seeds", "1", "-o", str(out)], capsys, renamed)


def test_outputs_that_are_not_files_are_refused(work, capsys):
    line = _refused(["ftws", "planar:1,1,1", "-o", "/dev/null"], capsys,
                    fragment="device, pipe or socket")
    assert "/dev/null" in line
    _refused(["ftws", "planar:1,1,1", "-o", str(work)], capsys, fragment="is a directory")
    assert os.path.exists("/dev/null") and not os.path.isfile("/dev/null")


def test_a_result_of_modarm_is_replaced(work, capsys):
    """What modarm wrote itself it may write again (the same command twice)."""
    for _ in range(2):
        assert main(["ftws", "planar:1,1,1", "-o", "ft.json", "--png", "ft.png"]) == 0
    assert json.loads(Path("ft.json").read_text())["schema"] == "modarm.ftws/1"
    assert Path("ft.png").read_bytes()[:4] == b"\x89PNG"


# ------------------------------------------------------------------------------------------
# accepted input that crashed or hung later: refused at load time with FILE:LINE

def _paper_point(work, text):
    path = work / "far.task"
    copy(FIG4, work, "far.task")
    replace_line(path, "0.5        0.5          1.0", text)
    return path


def test_a_point_at_1e308_is_refused_at_load_time(work, capsys):
    path = _paper_point(work, "1e308 1e308 1e308 0 0 0")
    line = _refused(["design", path, "--budget", "5", "--quiet", "-o", "d.json"], capsys, path,
                    fragment="far.task:44: expected point position within +-1e+09")
    assert "1e+308" in line
    assert not (work / "d.json").exists()


@pytest.mark.parametrize("key, value, fragment", [
    ("link_radius", "1e308", "link_radius within +-1e+09"),
    ("link_radius", "100.0", "link_radius of at most the task's size 4 "),
    ("tolerance_position", "1e-300", "tolerance_position of at least 1e-12 times"),
])
def test_toml_options_beyond_the_tasks_size_are_refused(work, capsys, key, value, fragment):
    path = copy(FIG4_TOML, work, "t.toml")
    text = path.read_text()
    lines = text.split("\n")
    k = next(i for i, line in enumerate(lines) if line.startswith(f"{key} ="))
    lines[k] = f"{key} = {value}"
    path.write_text("\n".join(lines))
    line = _refused(["check", path], capsys, path, fragment=fragment)
    assert line.startswith(f"modarm check: error: {path}:{k + 1}: expected ")


@pytest.mark.parametrize("line_no, text, fragment", [
    (2, "999999999", "degrees of freedom from 1 to 32"),
    (5, "999999999", "relative orientations from 1 to 3600"),
    (6, "99999999", "number of link modules of at most 1,000"),
])
def test_huge_counts_are_refused_at_their_line(work, capsys, line_no, text, fragment):
    lines = FIG4.read_text().split("\n")
    lines[line_no - 1] = text
    path = work / "huge.task"
    path.write_text("\n".join(lines))
    line = _refused(["count", path], capsys, path, fragment=fragment)
    assert f"huge.task:{line_no}: expected" in line


def test_a_toml_integer_of_5000_digits_is_one_line(work, capsys):
    path = work / "big.toml"
    path.write_text("[task]\ndof = " + "9" * 5000 + "\n")
    line = _refused(["check", path], capsys, path, fragment="a number of 5,000 digits")
    assert "big.toml:2: expected" in line


def test_sweep_of_a_hundred_billion_seeds_is_one_line(work, capsys):
    _refused(["sweep", "fig4.task", "--seeds", "1-99999999999", "-o", "runs"], capsys,
             "fig4.task", fragment="--seeds: expected at most 100,000 seeds")
    assert not (work / "runs").exists()


def test_a_path_of_too_many_rows_is_refused_at_the_first_row_too_many(work, capsys):
    path = work / "long.csv"
    with open(path, "w") as f:
        f.write("x,y\n")
        f.writelines(f"{1.5 + 1e-7 * i:.7f},0.1\n" for i in range(100_001))
    line = _refused(["trajectory", "planar:1,1,1", path, "-o", "t.json"], capsys, path,
                    fragment="expected at most 100,000 rows")
    assert "long.csv:100002:" in line


def test_a_table_larger_than_the_file_limit_is_not_read(work, capsys):
    path = work / "huge.csv"
    with open(path, "wb") as f:
        f.truncate(17 * 1024 * 1024)  # sparse: no time spent writing it
    _refused(["ft-check", "planar:1,1,1", path], capsys, path,
             fragment="expected a CSV points file of at most 16.0 MiB, got 17.0 MiB")


def test_an_exception_inside_the_search_still_writes_the_result(work, capsys, monkeypatch):
    """Issue 11: an unexpected exception in a run still writes the file (success false,
    the error) and prints one line. Here chain 1 fails after chain 0 finished."""
    from modarm.design import search

    real = search.run_chain

    def flaky(task, seed, index, budget, *a, **k):
        if index == 1:
            raise ZeroDivisionError("a bug in chain 1")
        return real(task, seed, index, min(budget, 4), *a, **k)

    monkeypatch.setattr(search, "run_chain", flaky)
    before = digest("fig4.task")
    assert main(["design", "fig4.task", "--seed", "1", "--budget", "50", "--quiet",
                 "-o", "d.json"]) == 3
    line = one_error_line(capsys.readouterr().err, "design")
    assert "internal error: ZeroDivisionError: a bug in chain 1" in line
    assert "wrote d.json with success false" in line
    doc = json.loads(Path("d.json").read_text())
    assert doc["success"] is False and doc["stop_reason"] == "error"
    assert doc["error"] == "ZeroDivisionError: a bug in chain 1"
    assert doc["evaluations"] == 4 and len(doc["postures"]) == 8  # chain 0's best design
    assert digest("fig4.task") == before


def test_an_exception_before_any_result_writes_a_failure_document(work, capsys, monkeypatch):
    from modarm.design import search

    def broken(*a, **k):
        raise RuntimeError("broken")

    monkeypatch.setattr(search, "run_chain", broken)
    assert main(["design", "fig4.task", "--quiet", "-o", "d.json"]) == 3
    line = one_error_line(capsys.readouterr().err, "design")
    assert "internal error: RuntimeError: broken (wrote d.json with success false)" in line
    doc = json.loads(Path("d.json").read_text())
    assert doc == {**doc, "schema": "modarm.design/1", "success": False,
                   "error": "RuntimeError: broken"}


def test_all_infinite_penalties_give_a_result_not_a_crash(monkeypatch):
    """Issue 11: a point at 1e308 made every penalty inf and search.py crashed
    (``'NoneType' object has no attribute 'total'``). The readers refuse it now; a task
    built in code still gets a result: infinite penalty, no success, the budget kept."""
    import dataclasses
    import math

    from modarm.design.search import SearchOptions, design
    from modarm.task import TaskPoint, load_task

    task = load_task(FIG4)
    task = dataclasses.replace(task, points=(TaskPoint((1e308,) * 3, (0.0, 0.0, 0.0)),)
                               + task.points[1:])
    for workers in (1, 2):  # (short chains: speculative ones run their whole chain budget)
        r = design(task, seed=1, budget=4, workers=workers,
                   options=SearchOptions(chain_budget=4))
        assert not r.success and math.isinf(r.penalty)
        assert r.evaluations == 4 and r.message == "budget"
        assert r.breakdown.failures()[0].startswith("point 1: reachability (position error inf")
    doc = r.to_dict()
    assert doc["success"] is False and doc["failures"] and math.isinf(doc["penalty"])


# ------------------------------------------------------------------------------------------
# tracebacks instead of one line

@pytest.mark.parametrize("command", ["ft-check", "trajectory"])
@pytest.mark.parametrize("content, fragment", [
    (b"\xff\xfe\x00\x01garbage", ":1: expected UTF-8 text, got binary data (byte 0xff)"),
    (b"1,0\n0,1\n\x00\n", ":3: expected text, got binary data (a NUL byte)"),
    (b"1,0\n0,1,2\n-1,0\n", ":2: expected 2 numbers x,y (as on line 1), got 3 fields"),
    (b"1,0\n0,nan\n-1,0\n", ":2: expected a finite number, got 'nan'"),
    (b"1,0\n0,1e999\n-1,0\n", ":2: expected a number within +-1e+09, got '1e999'"),
])
def test_binary_ragged_and_non_finite_tables_are_one_line(work, capsys, command, content,
                                                          fragment):
    path = work / "bad.csv"
    path.write_bytes(content)
    argv = [command, "planar:1,1,1", path] + (["-o", "t.json"] if command == "trajectory"
                                             else [])
    line = _refused(argv, capsys, path, fragment=fragment)
    assert f"bad.csv{fragment.split(' expected')[0]}" in line


@pytest.mark.parametrize("argv, fragment", [
    (["design", "fig4.task", "--seed", "-1", "-o", "d.json"], "--seed: expected an integer"),
    (["design", "fig4.task", "--budget", "1000000000000", "-o", "d.json"], "--budget"),
    (["design", "fig4.task", "--max-dof", "999999999", "-o", "d.json"], "--max-dof"),
    (["ftws", "planar:1,1,1", "--grid", "0"], "--grid: expected an integer from 2 to 2,001"),
    (["ftws", "planar:1,1,1", "--grid", "100000"], "--grid: expected an integer from 2"),
    (["ftws", "planar:1,1,1", "--workers", "0"], "--workers: expected an integer from 1"),
    (["ftws", "planar:1,1,1", "--workers", "-1"], "--workers: expected an integer from 1"),
    (["ftws", "planar:1,1,1", "--offset", "nan"], "--offset: expected a number"),
    (["ftws", "planar:1,1,1", "--bounds", "0", "inf", "0", "1"], "--bounds: expected a number"),
    (["ftws", "planar:0,0,0"], "expected a robot that reaches beyond its base"),
    (["ftws", "planar:" + ",".join(["1"] * 40)], "at most 32 link lengths"),
    (["ftws", "template:5dof?a=-1"], "expected the offset a of paper Table 3 from 0"),
    (["ftws", "template:5dof?scale=0"], "scale > 0"),
    (["ftws", "planar:1,1,1", "--png", "x.txt"], "expected a picture file ending in .png"),
    (["ft-check", "planar:1,1,1", "circ.csv", "--angles", "0"], "--angles: expected an integer"),
    (["ft-check", "planar:1,1,1", "circ.csv", "--starts", "0"], "--starts: expected an integer"),
    (["template", "show", "5dof", "--a", "-1"], "--a: expected a number from 0"),
    (["trajectory", "planar:1,1,1", "circ.csv", "-o", "t.json", "--grid", "99999,360"],
     "--grid: expected 3 <= NA <= 2000"),
    (["trajectory", "planar:1,1,1", "circ.csv", "-o", "t.json", "--sigma-tol", "nan"],
     "--sigma-tol: expected a number > 0"),
    (["sweep", "fig4.task", "--seeds", "1", "--workers", "-1", "-o", "runs"], "--workers"),
    (["sweep", "fig4.task", "--seeds", "9223372036854775808", "-o", "runs"], "--seeds"),
    (["render", "nope.json", "-o", "x.png", "--dpi", "100000"], "--dpi: expected an integer"),
    (["export", "nope.json", "--urdf", "x.urdf", "--radius", "-1"], "--radius: expected"),
])
def test_nonsense_options_are_one_line_exit_2(work, capsys, argv, fragment):
    before = {p: digest(p) for p in ("fig4.task", "circ.csv")}
    assert main(argv) == 2
    line = one_error_line(capsys.readouterr().err, argv[0])
    assert fragment in line, line
    assert {p: digest(p) for p in ("fig4.task", "circ.csv")} == before
    assert not any((work / n).exists() for n in ("d.json", "t.json", "x.png", "runs"))


def test_a_one_point_path_is_one_line(work, capsys):
    path = work / "one.csv"
    path.write_text("x,y\n1,2\n")
    _refused(["trajectory", "planar:1,1,1", path, "-o", "t.json"], capsys, path,
             fragment="expected at least 3 points of a closed path, got 1 point(s)")


def test_argparse_errors_are_one_line_with_exit_2(tmp_path):
    """An unknown option or a non-integer (argparse's own errors) through the real script."""
    for args in (["design", str(FIG4), "--bogus"], ["ftws", "planar:1,1,1", "--grid", "x"],
                 ["nope"]):
        r = run_modarm(args, tmp_path, timeout=120)
        assert r.returncode == 2, r.stderr
        lines = r.stderr.strip().splitlines()
        assert len(lines) == 1 and "error:" in lines[0] and "--help" in lines[0], r.stderr


def test_a_bug_is_one_line_exit_3_through_the_script(tmp_path):
    """A programming error surfaces as one line and exit 3 (MODARM_TRACEBACK=1: the
    traceback, for whoever debugs it)."""
    import subprocess
    import sys

    from hardening_helpers import child_env

    code = ("import sys, modarm.faults.workspace as w\n"
            "def boom(*a, **k): raise AssertionError('planted')\n"
            "w.ftws_grid = boom\n"
            "from modarm.cli import main\n"
            "sys.exit(main(['ftws', 'planar:1,1', '-o', 'x.json']))\n")
    r = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, capture_output=True,
                       text=True, env=child_env(), timeout=120, check=False)
    assert r.returncode == 3, r.stderr
    (line,) = r.stderr.strip().splitlines()
    assert line.startswith("modarm ftws: internal error: AssertionError: planted")
    assert "(wrote x.json with success false)" in line
    doc = json.loads((tmp_path / "x.json").read_text())
    assert (doc["schema"], doc["success"], doc["error"]) == ("modarm.ftws/1", False,
                                                             "AssertionError: planted")
    (tmp_path / "x.json").unlink()
    r = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, capture_output=True,
                       text=True, env=child_env(MODARM_TRACEBACK=1), timeout=120, check=False)
    assert r.returncode == 1 and "Traceback" in r.stderr


# ------------------------------------------------------------------------------------------
# no test may depend on uptime: the progress line with a clock that started a second ago

def test_progress_line_on_a_freshly_booted_machine(monkeypatch):
    """``time.perf_counter()`` counts from boot on Linux; CI machines are fresh. The first
    progress line is drawn whatever the clock says."""
    import io

    from modarm.design import commands

    clock = iter([1.0, 1.5, 1.6, 1.7])
    monkeypatch.setattr(commands.time, "perf_counter", lambda: next(clock))
    buf = io.StringIO()
    p = commands.Progress(100, stream=buf, interval=3.0)
    p({"evaluations": 5, "best": 0.25, "temperature": 0.5, "chain": 0})
    p({"evaluations": 6, "best": 0.25, "temperature": 0.5, "chain": 0})  # 0.1 s later
    lines = buf.getvalue().splitlines()
    assert len(lines) == 1 and lines[0].startswith("evaluations      5/100")


def test_an_exception_inside_a_trajectory_run_writes_its_result_file(work, capsys,
                                                                     monkeypatch):
    from modarm.faults import trajectory as T

    def broken(*a, **k):
        raise IndexError("planted")

    monkeypatch.setattr(T, "fault_tolerant_trajectory", broken)
    assert main(["trajectory", "planar:1,1,1", "circ.csv", "-o", "t.json"]) == 3
    line = one_error_line(capsys.readouterr().err, "trajectory")
    assert "internal error: IndexError: planted (wrote t.json with success false)" in line
    doc = json.loads(Path("t.json").read_text())
    assert (doc["schema"], doc["success"]) == ("modarm.trajectory/1", False)


def test_a_design_naming_an_impossible_task_file_is_one_line(work, capsys):
    """render and export look up the task a design names: a name the system cannot look up
    (too long, a NUL byte) is the file's error, not an OSError from deep inside."""
    assert main(["dh", "fig4.task", "--assembly", TABLE1, "--json", "r.json"]) == 0
    capsys.readouterr()
    doc = json.loads(Path("r.json").read_text())
    doc.update(inputs={"task": "x" * 5000}, postures=[{"point": 1, "theta_deg": [0.0] * 7}])
    Path("r.json").write_text(json.dumps(doc))
    for argv in (["render", "r.json", "-o", "r.png"], ["export", "r.json", "--urdf", "r.urdf"]):
        assert main(argv) == 2
        line = one_error_line(capsys.readouterr().err, argv[0])
        assert "r.json: inputs.task: expected a file name, got a name of 5,000 characters" \
            in line
    assert main(["ft-check", "r.json", "pts.csv", "--space", "position", "--angles", "2",
                 "--starts", "1"]) in (0, 1)  # analyses need no task: the file is fine there
