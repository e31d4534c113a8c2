"""``modarm export design.json --cobra DIR``: the command line's hook for the CoBRA export
(:mod:`modarm.export.cobra`, the CoBRA work package's module; these tests run where it is
installed, i.e. once both branches are merged)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from modarm.cli import main

ROOT = Path(__file__).resolve().parents[2]
TASK = ROOT / "examples" / "improv-task.toml"

pytest.importorskip("modarm.export.cobra")


def test_export_cobra_of_a_module_design(tmp_path, capsys):
    design = tmp_path / "improv.json"
    assert main(["design", str(TASK), "--seed", "1", "-o", str(design), "--quiet"]) == 0
    doc = json.loads(design.read_text())
    capsys.readouterr()
    out = tmp_path / "cobra"
    assert main(["export", str(design), "--cobra", str(out)]) == 0
    assert f"files to {out}" in capsys.readouterr().out
    solutions = [p for p in out.glob("*.json")
                 if "moduleOrder" in json.loads(p.read_text())]
    assert len(solutions) == 1
    sol = json.loads(solutions[0].read_text())
    assert [str(m) for m in sol["moduleOrder"]] == [e["module"] for e in doc["assembly"]["chain"]]
    assert (out / sol["moduleSet"] / "modules.json").is_file()


def test_export_cobra_needs_a_design_file(tmp_path, capsys):
    robot = tmp_path / "robot.json"
    assert main(["dh", str(TASK), "--chain", "1 21 7 22 8 29 13", "--json", str(robot)]) == 0
    capsys.readouterr()
    assert main(["export", str(robot), "--cobra", str(tmp_path / "c")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "modarm.design/1" in err, err
