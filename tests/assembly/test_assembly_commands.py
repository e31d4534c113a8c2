import json
from pathlib import Path

import numpy as np

from modarm.cli import main
from modarm.export.results import load_robot_file
from modarm.kinematics.reference import fk_ref

FIG4 = Path(__file__).resolve().parents[2] / "examples" / "paper-fig4.task"
TABLE1 = "10/4/1 14/4/3 3/3/0 12/6/3 14/0/W"


def test_count_prints_eq6(capsys):
    assert main(["count", str(FIG4)]) == 0
    out = capsys.readouterr().out
    assert "4,398,046,511,104" in out  # paper Eq. 6


def test_dh_prints_table2_and_writes_robot(tmp_path, capsys):
    out_json = tmp_path / "robot.json"
    assert main(["dh", str(FIG4), "--assembly", TABLE1, "--json", str(out_json)]) == 0
    out = capsys.readouterr().out
    rows = [line.split() for line in out.splitlines() if line.split()[:1] in (["1"], ["2"], ["3"],
                                                                              ["4"], ["5"], ["6"],
                                                                              ["7"])]
    dh_rows = [r for r in rows if len(r) >= 5 and r[3] in ("180", "90", "-90", "-")]
    assert [float(r[1]) for r in dh_rows] == [1.1, 0.1, 1.8, 0.1, 1.6, 0.0, 0.05]  # Table 2 d
    assert [float(r[2]) for r in dh_rows] == [1.6, 0, 0, 0, 0, 0, 0]  # Table 2 a
    doc = json.loads(out_json.read_text())
    assert doc["schema"] == "modarm.robot/1" and doc["dh"]["convention"] == "standard"
    chain = load_robot_file(out_json)
    assert chain.n == 7
    np.testing.assert_allclose(chain.d, [1.1, 0.1, 1.8, 0.1, 1.6, 0.0, 0.05], atol=1e-12)
    q = np.random.default_rng(0).uniform(-1, 1, (5, 7))
    from modarm.assembly import module_fk, parse_assembly
    from modarm.task import load_task

    cat = load_task(FIG4).catalog
    np.testing.assert_allclose(fk_ref(chain, q), module_fk(parse_assembly(TABLE1), cat, q),
                               atol=1e-9)


def test_bad_assembly_is_one_line_exit_2(capsys):
    assert main(["dh", str(FIG4), "--assembly", "10/4/3 14/4/3 3/3/0 12/6/3 14/0/W"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "type 0 or 1" in err[0]


def test_broken_task_is_one_line_with_line_number(tmp_path, capsys):
    bad = tmp_path / "bad.task"
    bad.write_text("7\n3\nfoo\n")
    assert main(["count", str(bad)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and f"{bad}:3" in err[0]
