"""``modarm check TASK`` through the CLI dispatcher."""

from __future__ import annotations

import subprocess
import sys

import pytest
from task_paths import DATA, FIG4, FIG4_TOML

import modarm.cli


@pytest.fixture(autouse=True)
def only_check(monkeypatch):
    """Build the parser from this package's command only, so that other capabilities being
    written at the same time cannot break these tests."""
    monkeypatch.setattr(modarm.cli, "COMMAND_MODULES", ("modarm.task.commands",))


@pytest.mark.parametrize("path, fmt", [(FIG4, "paper"), (FIG4_TOML, "TOML")])
def test_check_prints_a_summary(path, fmt, capsys):
    assert modarm.cli.main(["check", str(path)]) == 0
    out = capsys.readouterr().out
    assert out.startswith(f"{path}: valid task ({fmt} format), 21 modules")
    rows = dict(line.strip().split("  ", 1) for line in out.splitlines()[1:])
    rows = {k: v.strip() for k, v in rows.items()}
    assert rows["degrees of freedom"] == "7"
    assert rows["dimensions"] == "3"
    assert rows["relative orientations"] == "8 (steps of 45 deg)"
    assert rows["link modules"] == "16"
    assert rows["joint modules"] == "4 (1 roll, 1 turret, 1 elbow-out, 1 pivot)"
    assert rows["wrist modules"] == "1"
    assert rows["task points"] == "8"
    assert rows["obstacles"] == "5"
    assert rows["mi_min"] == "0.6 (isotropy)"
    assert rows["first joint type 0/1"] == "yes"
    assert rows["fault tolerance"] == "none"


def test_check_shows_options(capsys):
    assert modarm.cli.main(["check", str(DATA / "valid_small.toml")]) == 0
    out = capsys.readouterr().out
    assert "link radius            0.05" in out
    assert "order 1 (general)" in out


@pytest.mark.parametrize("name, line", [("th_min_gt_max.task", 9), ("toml_syntax.toml", 12),
                                        ("empty.task", None)])
def test_broken_file_gives_one_line_and_exit_2(name, line, capsys):
    path = DATA / name
    assert modarm.cli.main(["check", str(path)]) == 2
    captured = capsys.readouterr()
    assert captured.out == ""
    lines = captured.err.splitlines()
    assert len(lines) == 1
    where = f"{path}:{line}:" if line is not None else f"{path}:"
    assert lines[0].startswith(f"modarm check: error: {where} expected ")


def test_missing_file_exit_2(tmp_path, capsys):
    assert modarm.cli.main(["check", str(tmp_path / "none.task")]) == 2
    assert "no such file" in capsys.readouterr().err


def test_task_package_import_is_light():
    """Importing modarm.task (and the check command) adds no numba and no matplotlib to what
    ``import modarm`` itself loads."""
    code = ("import sys, modarm; before = set(sys.modules); "
            "import modarm.task, modarm.task.commands; "
            "new = set(sys.modules) - before; "
            "print(sorted(m for m in new if m.split('.')[0] in ('numba', 'matplotlib')))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout
    assert out.strip() == "[]"


def test_console_entry_point_end_to_end():
    """``python -m modarm check`` with the real dispatcher (every capability registered)."""
    ok = subprocess.run([sys.executable, "-m", "modarm", "check", str(FIG4)],
                        capture_output=True, text=True, check=False)
    assert ok.returncode == 0, ok.stderr
    assert "joint modules          4 (1 roll, 1 turret, 1 elbow-out, 1 pivot)" in ok.stdout
    bad = subprocess.run([sys.executable, "-m", "modarm", "check",
                          str(DATA / "missing_row.task")], capture_output=True, text=True,
                         check=False)
    assert bad.returncode == 2 and bad.stdout == ""
    assert bad.stderr.splitlines() == [(
        f"modarm check: error: {DATA / 'missing_row.task'}:8: expected a link row: 2 numbers "
        "(number length), got 1 number '1' (fewer link rows than the count 3 on line 5?)")]
