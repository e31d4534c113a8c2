"""``modarm trajectory`` end to end: the result file (modarm.trajectory/1), exit codes 0/1/2,
one-line errors for bad paths, pictures."""

import json
from pathlib import Path

import numpy as np
import pytest

from modarm.cli import main

ROOT = Path(__file__).resolve().parents[2]
PATHS = ROOT / "examples" / "paths"
DATA = ROOT / "tests" / "data" / "trajectory"


def run(capsys, *argv):
    rc = main(["trajectory", *map(str, argv)])
    out, err = capsys.readouterr()
    return rc, out, err


def test_found_trajectory_written(tmp_path, capsys):
    out = tmp_path / "traj.json"
    rc, stdout, _ = run(capsys, "planar:1,1,1", PATHS / "planar-circle-ok.csv", "--order", "1",
                        "--grid", "90,120", "-o", out, "--fail", "2:31")  # 1-based: sample 30
    assert rc == 0 and "fault tolerant trajectory found" in stdout
    doc = json.loads(out.read_text())
    assert doc["schema"] == "modarm.trajectory/1" and doc["modarm_version"]
    assert doc["fault_tolerant"] is True and doc["reason"] is None
    assert doc["grid"] == [90, 120] and doc["inputs"]["grid"] == [90, 120]
    assert len(doc["robot"]["dh"]["rows"]) == 3
    q = np.radians(np.array(doc["theta_deg"]))
    p = np.array(doc["path"])
    assert q.shape == (90, 3) and p.shape == (90, 2)
    # own FK of the written angles reproduces the written path samples
    c = np.cumsum(q, axis=1)
    tool = np.c_[np.cos(c).sum(1), np.sin(c).sum(1)]
    np.testing.assert_allclose(tool, p, atol=1e-6)
    # the path samples lie on the CSV polygon and start at its first point
    csv = np.loadtxt(PATHS / "planar-circle-ok.csv", delimiter=",", skiprows=1)
    np.testing.assert_allclose(p[0], csv[0], atol=1e-12)
    alt = doc["alternate"]
    assert alt["joint"] == 2 and alt["sample"] == 30 and alt["min_sigma"] > 0
    qa = np.radians(np.array(alt["theta_deg"]))
    np.testing.assert_allclose(qa[:, 1], q[30, 1], atol=1e-9)


def test_no_trajectory_still_written_exit_1(tmp_path, capsys):
    """The proof by exhaustion is in the file: the sample it names has no acceptable
    posture on the grid, and the samples before it do (it is the first such sample)."""
    import re

    import modarm

    out = tmp_path / "traj.json"
    rc, stdout, _ = run(capsys, "planar:1,1,1", PATHS / "planar-circle-impossible.csv",
                        "--grid", "90,180", "-o", out)
    assert rc == 1 and "no fault tolerant trajectory" in stdout
    doc = json.loads(out.read_text())
    assert doc["fault_tolerant"] is False and doc["theta_deg"] == []
    m = re.search(r"no acceptable posture at path sample (\d+) of (\d+)", doc["reason"])
    assert m and int(m.group(1)) == doc["empty_sample"] + 1 and int(m.group(2)) == 90
    res = modarm.trajectory("planar:1,1,1", PATHS / "planar-circle-impossible.csv",
                            grid=(90, 180))
    accept = res.analysis.acc.accept  # (NA, sheets, NB)
    empty = [i for i in range(accept.shape[0]) if not accept[i].any()]
    assert empty and empty[0] == doc["empty_sample"]
    assert res.to_dict()["empty_sample"] == doc["empty_sample"] and res.status == 1


@pytest.mark.parametrize("robot, name, match", [
    ("planar:1,1,1", "two-points.csv", "at least 3 points"),
    ("planar:1,1,1", "repeated-first.csv", "repeated-first.csv:6: .*repeated at the end"),
    ("planar:1,1,1", "open-arc.csv", "open-arc.csv:41: .*an open path"),
    ("planar:1,1,1", "not-a-number.csv", "not-a-number.csv:6: expected a number, got 'abc'"),
    ("planar:1,1,1", "out-of-reach.csv",
     r"out-of-reach.csv:2: expected a point within the arm's reach 0 <= r <= 3, got r = 3.1"),
    ("planar:1,1,1", "three-columns.csv", "three-columns.csv:4: expected 2 numbers x,y"),
    ("planar:1,1,1,1", "two-points.csv", "needs one redundant DOF"),
])
def test_bad_input_one_line_exit_2(tmp_path, capsys, robot, name, match):
    out = tmp_path / "traj.json"
    rc, _, err = run(capsys, robot, DATA / name, "-o", out)
    assert rc == 2
    assert err.count("\n") == 1 and err.startswith("modarm trajectory: error: ")
    import re
    assert re.search(match, err), err
    assert not out.exists()


def test_spatial_point_out_of_reach(tmp_path, capsys):
    f = tmp_path / "far.csv"
    th = np.linspace(0, 2 * np.pi, 10, endpoint=False)
    f.write_text("x,y,z\n" + "".join(f"{4 + 0.1 * np.cos(t)},{0.1 * np.sin(t)},0\n" for t in th))
    rc, _, err = run(capsys, PATHS / "spatial4.robot.json", f, "-o", tmp_path / "o.json")
    assert rc == 2 and "far.csv:2: expected a point within the arm's reach" in err


def test_order_and_grid_checked(tmp_path, capsys):
    rc, _, err = run(capsys, "planar:1,1,1", PATHS / "planar-circle-ok.csv", "--order", "2",
                     "-o", tmp_path / "o.json")
    assert rc == 2 and "order 1" in err
    rc, _, err = run(capsys, "planar:1,1,1", PATHS / "planar-circle-ok.csv", "--grid", "10",
                     "-o", tmp_path / "o.json")
    assert rc == 2 and "--grid" in err


@pytest.mark.parametrize("fail", ["2:0", "2:91", "0:5", "4:5", "2"])
def test_fail_is_1_based_in_both_numbers(tmp_path, capsys, fail):
    """--fail J:I: joint 1..n and path sample 1..NA; anything else is one line, exit 2,
    naming both ranges."""
    rc, _, err = run(capsys, "planar:1,1,1", PATHS / "planar-circle-ok.csv", "--grid", "90,120",
                     "-o", tmp_path / "o.json", "--fail", fail)
    assert rc == 2 and len(err.strip().splitlines()) == 1
    assert "joint 1..3" in err and "path sample 1..90" in err


def test_pictures(tmp_path, capsys):
    """The four pictures are the figures of this result: each PNG decodes to its figure's
    size and is drawn on (not blank); the beta(alpha) figure's dashed line is the file's
    beta_deg, and the path figure's path is the file's path."""
    import matplotlib.image as mpimg

    import modarm
    from modarm.render import trajectory as figures

    rc, stdout, _ = run(capsys, "planar:1,1,1", PATHS / "planar-circle-ok.csv", "--grid", "36,72",
                        "-o", tmp_path / "t.json", "--png", tmp_path / "png")
    assert rc == 0
    doc = json.loads((tmp_path / "t.json").read_text())
    res = modarm.trajectory("planar:1,1,1", PATHS / "planar-circle-ok.csv", grid=(36, 72))
    made = {"path": figures.figure_path(res.analysis, res.chain),
            "preimage": figures.figure_preimage(res.analysis),
            "acceptable": figures.figure_acceptable(res.analysis),
            "beta": figures.figure_beta(res.analysis)}
    for name, fig in made.items():
        png = tmp_path / "png" / f"{name}.png"
        assert f"{name}.png" in stdout
        img = mpimg.imread(png)
        w, h = fig.get_size_inches() * fig.dpi
        assert img.shape[:2] == (round(h), round(w)), name
        assert (img[..., :3].min(axis=-1) < 0.5).mean() > 0.005, name  # dark ink drawn
    dashed = [ln for ln in made["beta"].axes[0].lines if ln.get_linestyle() == "--"]
    y = np.asarray(dashed[0].get_ydata(), float)
    y = y[np.isfinite(y)][:36]
    beta = np.asarray(doc["beta_deg"]) + 360 * np.asarray(doc["sheet"])
    np.testing.assert_allclose(y, beta, atol=1e-9)
    path_line = made["path"].axes[0].lines[0]
    np.testing.assert_allclose(np.c_[path_line.get_xdata(), path_line.get_ydata()][:36],
                               doc["path"], atol=1e-12)
    # the path is labelled: axes with units, the start, and path fractions along it
    pax = made["path"].axes[0]
    assert "x (" in pax.get_xlabel() and "y (" in pax.get_ylabel()
    labels = pax.get_legend_handles_labels()[1]
    assert any(lab.startswith("start = end") for lab in labels)
    marks = [t.get_text() for t in pax.texts]
    assert sum("=0.25" in m or "=0.5" in m or "=0.75" in m for m in marks) == 3
    # the joint-space scatters: degrees on every axis, readable marker sizes, at most
    # _MAX_NODES nodes, and the trajectory drawn
    for name in ("preimage", "acceptable"):
        ax = next(a for a in made[name].axes if a.name == "3d")
        for lab in (ax.get_xlabel(), ax.get_ylabel(), ax.get_zlabel()):
            assert "(deg)" in lab, name
        n = sum(len(c.get_offsets()) for c in ax.collections if hasattr(c, "get_offsets"))
        assert 0 < n <= figures._MAX_NODES, name
        assert min(float(np.min(c.get_sizes())) for c in ax.collections
                   if hasattr(c, "get_sizes") and len(c.get_sizes())) >= 4, name
        assert "fault tolerant trajectory" in ax.get_legend_handles_labels()[1], name


def test_spatial_example_paths(tmp_path, capsys):
    """The spatial 4R (one redundant DOF for positions): radius 0.2 has a fault tolerant
    trajectory, radius 0.3 has none on the grid."""
    robot = PATHS / "spatial4.robot.json"
    rc, _, _ = run(capsys, robot, PATHS / "spatial4-circle-ok.csv", "--grid", "24,24",
                   "-o", tmp_path / "ok.json")
    assert rc == 0
    doc = json.loads((tmp_path / "ok.json").read_text())
    assert doc["space"] == "position" and doc["preimage"] == "continuation"
    assert np.array(doc["theta_deg"]).shape == (24, 4)
    assert np.array(doc["rod_sigma"]).min() > doc["sigma_tol"]
    rc, _, _ = run(capsys, robot, PATHS / "spatial4-circle-impossible.csv", "--grid", "24,24",
                   "-o", tmp_path / "none.json")
    assert rc == 1
    assert json.loads((tmp_path / "none.json").read_text())["fault_tolerant"] is False
