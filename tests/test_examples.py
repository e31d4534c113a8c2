"""The shipped examples (issue 18): each file once in git, every one named, names accepted
wherever a file is, ``modarm examples`` lists, locates and copies them, and a shipped
document that names files in the repository's layout still finds them elsewhere."""

from __future__ import annotations

import os
import shutil
import subprocess
from pathlib import Path

import pytest

from modarm import data
from modarm.cli import main

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "examples"


def _example_files() -> set[str]:
    """Files of examples/ that a command reads (not the pictures, not the notes)."""
    return {p.relative_to(EXAMPLES).as_posix() for p in EXAMPLES.rglob("*")
            if p.is_file() and p.relative_to(EXAMPLES).parts[0] != "figures"
            and p.suffix != ".md"}


def test_every_example_file_has_a_name_and_every_name_a_file():
    named = {ex.path.removeprefix("examples/") for ex in data.EXAMPLES
             if ex.path.startswith("examples/")}
    assert named == _example_files()
    for ex in data.EXAMPLES:
        assert (data.data_root() / ex.path).is_file(), ex
        assert ex.kind in data.KIND_NAMES and ex.description
        assert len(f"  {ex.name:<27}  {ex.description}") <= 100, ex.name
    assert len({ex.name for ex in data.EXAMPLES}) == len(data.EXAMPLES)


def test_the_package_data_is_the_examples_folder():
    """modarm/data/examples is examples/ (a symbolic link in git), so nothing is stored twice."""
    link = ROOT / "src" / "modarm" / "data" / "examples"
    assert link.is_symlink() and os.readlink(link) == "../../../examples"
    assert data.examples_root().resolve() == EXAMPLES.resolve()


def test_git_holds_each_shipped_file_once():
    if not (ROOT / ".git").exists() or shutil.which("git") is None:
        pytest.skip("not a git checkout")
    out = subprocess.run(["git", "ls-files", "-s", "--", "examples", "src/modarm/data"],
                         cwd=ROOT, capture_output=True, text=True, check=True).stdout
    rows = [line.split(None, 3) for line in out.splitlines()]
    blobs = {}
    for mode, blob, _stage, path in rows:
        if mode != "120000":  # not a symbolic link
            blobs.setdefault(blob, []).append(path)
    for paths in blobs.values():  # an example's content is stored once (the data sets'
        if any(p.startswith("examples/") for p in paths):  # licence notices may repeat)
            assert len(paths) == 1, f"stored twice: {paths}"
    paths = {r[3] for r in rows}
    assert "src/modarm/data/examples" in paths and "examples/paper-fig4.task" in paths
    assert not any(p.startswith("src/modarm/data/examples/") for p in paths)


def test_names_resolve_by_kind_and_by_file_name():
    assert data.example_path("paper-fig4").name == "paper-fig4.task"
    assert data.example_path("paper-fig4.toml").name == "paper-fig4.toml"
    assert data.example_path("paths/planar-circle-ok.csv") == data.example_path(
        "planar-circle-ok")
    assert data.example_path("paper-fig4", kinds=("points",)) is None
    assert data.example_path("IMPROV", kinds=("modules",)).name == "modules.json"
    assert data.close_examples("paper-fig", ("task",))[:1] == ["paper-fig4"]
    assert data.close_examples("ft", ("task",)) == [] or "ft-task" in data.close_examples(
        "ft", ("task",))


def test_shipped_file_maps_the_repository_layout():
    improv = data.data_root() / "modules" / "IMPROV" / "modules.json"
    assert data.shipped_file("/elsewhere/src/modarm/data/modules/IMPROV/modules.json") == improv
    assert data.shipped_file("../src/modarm/data/modules/IMPROV/modules.json") == improv
    assert data.shipped_file("examples/improv-task.toml") == data.example_path("improv-task")
    assert data.shipped_file("../examples/paths/planar-circle-ok.csv") is not None
    assert data.shipped_file("/abs/examples/improv-task.toml") is None  # not the layout
    assert data.shipped_file("mine/examples/improv-task.toml") is None
    assert data.shipped_file("examples/nothere.toml") is None
    assert data.shipped_file("src/modarm/data/../../../etc/passwd") is None


def test_commands_take_example_names(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    assert main(["check", "paper-fig4"]) == 0
    assert "valid task (paper format), " in capsys.readouterr().out
    assert main(["count", "improv-task", "--max-modules", "9"]) == 0
    assert capsys.readouterr().out.startswith("23,401,984 chains of 6 DOF")
    assert main(["check", "PTP_1", "--modules", "IMPROV"]) == 0
    assert "module database        IMPROV (shipped with modarm)" in capsys.readouterr().out
    assert main(["examples", "IMPROV", "--copy", "kit"]) == 0  # a database of one's own
    capsys.readouterr()
    assert main(["check", "PTP_1", "--modules", "kit/IMPROV/modules.json"]) == 0
    assert "module database        kit/IMPROV/modules.json" in capsys.readouterr().out
    assert main(["template", "scale", "5dof", "template5-points"]) == 0
    assert "smallest scale factor for template 5dof: 1.25" in capsys.readouterr().out


def test_a_real_file_of_that_name_wins(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    shutil.copy(EXAMPLES / "paper-fig4.task", tmp_path / "ft-task")  # a paper task named so
    assert main(["check", "ft-task"]) == 0
    out = capsys.readouterr().out
    assert out.startswith("ft-task: valid task (paper format), ")


def test_unknown_name_is_the_one_line_file_error_with_close_names(tmp_path, monkeypatch,
                                                                  capsys):
    monkeypatch.chdir(tmp_path)
    with pytest.raises(SystemExit) as e:
        main(["design", "paper-fig"])
    assert e.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith(
        "modarm design: error: paper-fig: expected an existing task file or an example name, "
        "got no such file (close example names: paper-fig4")
    assert main(["check", "zzz.task"]) == 2  # nothing close: the loader's own error
    err = capsys.readouterr().err.strip()
    assert err == "modarm check: error: zzz.task: expected an existing task file, got no such file"


def test_examples_lists_locates_and_copies(tmp_path, capsys):
    assert main(["examples"]) == 0
    out = capsys.readouterr().out.splitlines()
    assert all(len(x) <= 100 for x in out)
    assert [x.split()[0] for x in out[1:-1]] == [ex.name for ex in data.EXAMPLES]
    assert main(["examples", "improv-task"]) == 0
    assert Path(capsys.readouterr().out.strip()) == data.example_path("improv-task")
    dest = tmp_path / "ex"
    assert main(["examples", "--copy", str(dest)]) == 0
    copied = {p.relative_to(dest).as_posix() for p in dest.rglob("*") if p.is_file()}
    assert {c for c in copied if not c.endswith(".md")} == _example_files()
    for rel in copied:
        assert (dest / rel).read_bytes() == (EXAMPLES / rel).read_bytes()
    capsys.readouterr()
    assert main(["examples", "--copy", str(dest)]) == 0  # again: nothing to do
    assert "copied 0 file(s)" in capsys.readouterr().out
    (dest / "paper-fig4.task").write_text("mine\n")
    (dest / "paths" / "planar-circle-ok.csv").unlink()
    assert main(["examples", "--copy", str(dest)]) == 2  # refused, nothing copied
    assert "is in the way" in capsys.readouterr().err
    assert not (dest / "paths" / "planar-circle-ok.csv").exists()
    assert (dest / "paper-fig4.task").read_text() == "mine\n"
    assert main(["examples", "PTP_3", "--copy", str(tmp_path / "cobra")]) == 0
    assert (tmp_path / "cobra" / "simple" / "PTP_3.json").is_file()
    assert list((tmp_path / "cobra" / "assets").glob("*.stl"))
    assert main(["examples", "nope"]) == 2


def test_copied_examples_find_the_shipped_module_database(tmp_path, monkeypatch, capsys):
    """A copied IMPROV task names the database as in the repository; outside it, the
    installed copy is found (and printed by name); the shipped FT design finds it too."""
    monkeypatch.chdir(tmp_path)
    assert main(["examples", "--copy", "examples"]) == 0
    capsys.readouterr()
    assert main(["check", "examples/improv-task.toml"]) == 0
    out = capsys.readouterr().out
    assert "module database        IMPROV (shipped with modarm)" in out
    from modarm.robot import read_robot_file

    robot = read_robot_file("examples/improv-task-ft.json")
    assert robot.modules_file == data.example_path("IMPROV")
    assert robot.task_file == Path("examples/improv-task.toml")
