"""CLI: modarm ftws, ft-check, template."""

import json

import numpy as np
import pytest

from modarm.cli import main
from modarm.faults.robots import load_robot
from modarm.kinematics import fk


def _points(tmp_path, rows, name="pts.csv", header="x,y,z"):
    p = tmp_path / name
    p.write_text(header + "\n" + "\n".join(",".join(str(v) for v in r) for r in rows) + "\n")
    return str(p)


def test_ftws_planar_closed_form_json_and_png(tmp_path, capsys):
    out = tmp_path / "f.json"
    png = tmp_path / "f.png"
    rc = main(["ftws", "planar:1,1,1,0.5", "--grid", "21", "-o", str(out), "--png", str(png)])
    assert rc == 0
    doc = json.loads(out.read_text())
    assert doc["schema"] == "modarm.ftws/1" and doc["order"] == 1
    assert doc["annulus"] == [0.5, 1.5]
    assert len(doc["points"]) == 21 * 21 == len(doc["fault_tolerant"]) == len(doc["failing"])
    r = np.linalg.norm(np.array(doc["points"])[:, :2], axis=1)
    np.testing.assert_array_equal(doc["fault_tolerant"], (r >= 0.5) & (r <= 1.5))
    bad = [f for f, ok in zip(doc["failing"], doc["fault_tolerant"]) if not ok]
    assert all(f is not None and f["joints"][0] >= 1 for f in bad)
    assert "modarm_version" in doc and doc["robot"]["dh"]["rows"][3]["a"] == 0.5
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "R_min = 0.5, R_max = 1.5" in capsys.readouterr().out


def test_ftws_spatial_small_grid(tmp_path):
    out = tmp_path / "t.json"
    rc = main(["ftws", "template:5dof", "--grid", "9", "--bounds", "0", "3", "-3", "3",
               "--angles", "24", "-o", str(out)])
    assert rc == 0
    doc = json.loads(out.read_text())
    pts = np.array(doc["points"])
    ft = np.array(doc["fault_tolerant"])
    assert doc["axisymmetric"] and doc["method"] == "numeric"
    assert ft[np.argmin(np.linalg.norm(pts - [1.5, 0, 0], axis=1))]       # inside
    assert not ft[np.argmin(np.linalg.norm(pts - [3.0, 0, 0], axis=1))]   # x > 2: outside


def test_ft_check_exit_status_and_lines(tmp_path, capsys):
    good = _points(tmp_path, [[1.0, 0.0, 0.5], [0.0, 1.5, -1.0]], "good.csv")
    assert main(["ft-check", "template:5dof", good]) == 0
    out = capsys.readouterr().out
    assert out.count("fault tolerant") >= 2 and "NOT" not in out
    mixed = _points(tmp_path, [[1.0, 0.0, 0.5], [2.5, 0.0, 0.0]], "mixed.csv")
    assert main(["ft-check", "template:5dof", mixed]) == 1
    out = capsys.readouterr().out
    assert "point 2 (2.5, 0, 0): NOT fault tolerant: joint " in out and " deg" in out


def test_ft_check_planar_closed_form(tmp_path, capsys):
    pts = _points(tmp_path, [[1.0, 0.0], [0.2, 0.1]], header="x,y")
    assert main(["ft-check", "planar:1,1,1,0.5", pts]) == 1
    out = capsys.readouterr().out
    assert "point 1 (1, 0): fault tolerant" in out and "point 2 (0.2, 0.1): NOT" in out


@pytest.mark.parametrize("argv", [
    ["ftws", "planar:1,1,1", "--order", "3"],
    ["ftws", "template:5dof", "--plane", "xw"],
    ["ftws", "template:7dof"],
    ["ftws", "template:5dof", "--space", "orbit"],
    ["ft-check", "planar:1,1", "PTS", "--order", "2"],
])
def test_impossible_requests_exit_2(argv, tmp_path, capsys):
    argv = [a if a != "PTS" else _points(tmp_path, [[1, 0, 0]]) for a in argv]
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith(f"modarm {argv[0]}: error:") and "\n" not in err


def test_bad_robot_and_points_files_exit_2(tmp_path, capsys):
    bad = tmp_path / "bad.json"
    bad.write_text('{"schema": "modarm.robot/1"}')
    pts = _points(tmp_path, [[1, 0, 0]])
    assert main(["ft-check", str(bad), pts]) == 2
    assert "\n" not in capsys.readouterr().err.strip()
    broken = tmp_path / "broken.csv"
    broken.write_text("x,y,z\n1,0,0\n1,zz,0\n")
    assert main(["ft-check", "template:5dof", str(broken)]) == 2
    err = capsys.readouterr().err
    assert "broken.csv:3: expected" in err


def test_template_scale_and_show_roundtrip(tmp_path, capsys):
    pts = _points(tmp_path, [[4.0, 0.0, 0.0], [0.0, 0.0, 1.5]])
    assert main(["template", "scale", "5dof", pts]) == 0
    assert "smallest scale factor for template 5dof: 2" in capsys.readouterr().out
    robot = tmp_path / "t8.json"
    assert main(["template", "show", "8dof", "--scale", "2", "-o", str(robot)]) == 0
    chain = load_robot(str(robot))
    ref = load_robot("template:8dof?scale=2")
    q = np.random.default_rng(0).uniform(-3, 3, (5, 8))
    np.testing.assert_allclose(fk(chain, q), fk(ref, q), atol=1e-12)
    assert main(["template", "scale", "5dof"]) == 2


def test_ft_check_poses_8dof_and_planar_pose(tmp_path, capsys):
    """Pose CSV columns x,y,z,Xrot,Yrot,Zrot (deg); planar poses x,y,heading (deg)."""
    poses = _points(tmp_path, [[1.0, 0.0, 0.5, 0, 90, 0], [1.2, 0.3, -0.4, 30, 0, 45]],
                    "poses.csv", header="x,y,z,Xrot,Yrot,Zrot")
    assert main(["ft-check", "template:8dof", poses, "--angles", "12", "--space", "pose"]) in (0, 1)
    out = capsys.readouterr().out
    assert "points fault tolerant (order 1, pose)" in out
    planar = _points(tmp_path, [[1.0, 0.5, 30], [2.5, 0.0, 0]], "pp.csv", header="x,y,h")
    assert main(["ft-check", "planar:1,1,1,1,0", planar, "--space", "planar-pose",
                 "--angles", "36"]) == 1
    out = capsys.readouterr().out
    assert "point 1 (1, 0.5, 30): fault tolerant" in out and "point 2 (2.5, 0, 0): NOT" in out


def test_ftws_joint_limits_flag_uses_numerics(tmp_path):
    out = tmp_path / "l.json"
    assert main(["ftws", "planar:1,1,1,1", "--grid", "7", "--angles", "12", "--joint-limits",
                 "-o", str(out)]) == 0
    doc = json.loads(out.read_text())
    assert doc["method"] == "numeric" and doc["sampling"]["joint_limits"] is True
    assert "annulus" not in doc
