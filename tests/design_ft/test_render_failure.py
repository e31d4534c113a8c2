"""``modarm render --failure J:ANGLE``: the ROD postures of a design for one failure."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from modarm.assembly import parse_assembly, to_dh
from modarm.cli import main
from modarm.errors import RequestError
from modarm.export.results import chain_to_dict, write_json_atomic
from modarm.kinematics.reference import fk_ref
from modarm.render.robot import FROZEN_COLOR, failure_result, parse_failure
from modarm.task import load_task

ROOT = Path(__file__).resolve().parents[2]
TASK = ROOT / "examples" / "ft-task.toml"
#: an 8-DOF design of the example task (found by modarm design --fault-tolerance 1)
FT_DESIGN = "12/0/1 8/4/1 1/6/3 4/1/3 6/4/3 9/6/W"
#: a 6-DOF design of it without fault tolerance (modarm design, seed 1)
FF_DESIGN = "15/2/1 6/5/2 1/0/3 5/1/W"


@pytest.fixture(scope="module")
def task():
    return load_task(TASK)


def _result(task, spec):
    from modarm.design.penalty import PenaltyModel

    a = parse_assembly(spec)
    bd = PenaltyModel(task).breakdown(a)
    chain = to_dh(a, task.catalog, task.options.world_T_base)
    post = [{"point": k + 1, "theta_deg": np.degrees(bd.q[k]).tolist(), "penalty": 0.0}
            for k in range(len(task.points))]
    return {"schema": "modarm.design/1", "success": bool(bd.total == 0), "penalty": bd.total,
            "inputs": {"task": str(TASK)}, "assembly": a.to_json(),
            **chain_to_dict(chain), "postures": post}


def test_parse_failure():
    j, a = parse_failure("2:30,7:-150")
    assert j == [1, 6]
    np.testing.assert_allclose(a, np.radians([30, -150]))
    for bad in ("2", "x:3", "2:nan"):
        with pytest.raises(RequestError):
            parse_failure(bad)


def test_failure_postures_freeze_the_joint_and_reach(task):
    """Every ROD posture keeps the frozen joint at its angle; where survived it reaches the
    task pose (independent NumPy FK) within the task's tolerances."""
    doc = _result(task, FT_DESIGN)
    out = failure_result(doc, task, [6], [math.radians(150.0)])
    chain = to_dh(parse_assembly(FT_DESIGN), task.catalog, task.options.world_T_base)
    assert out["failure"]["joints"] == [7]
    for e, tp, ok in zip(out["postures"], task.points, out["failure"]["survived"]):
        q = np.radians(e["theta_deg"])
        assert q[6] == pytest.approx(math.radians(150.0))
        T = fk_ref(chain, q)
        if ok:
            assert np.linalg.norm(T[:3, 3] - tp.world_T_point[:3, 3]) < 1e-3
    assert all(out["failure"]["survived"])  # the design is 1-fault tolerant


def test_failure_outside_range_is_refused(task):
    doc = _result(task, FT_DESIGN)
    with pytest.raises(RequestError, match="outside its range"):
        failure_result(doc, task, [0], [math.radians(170.0)])


def test_cli_render_failure(tmp_path, task, capsys):
    """``--failure 1:150``: the picture is the small multiples of the ROD postures (its
    size is that figure's), titled with the failure and how many points survive it, and
    each view draws joint 1 frozen at 150 deg."""
    import matplotlib.image as mpimg

    from modarm.render.robot import figure_design

    doc = _result(task, FT_DESIGN)
    res = tmp_path / "r.json"
    write_json_atomic(res, doc)
    png = tmp_path / "f.png"
    assert main(["render", str(res), "--failure", "1:150", "-o", str(png), "--dpi", "60"]) == 0
    failed = failure_result(doc, task, [0], [math.radians(150.0)])
    fig = figure_design(failed, task)
    img = mpimg.imread(png)
    w, h = fig.get_size_inches() * 60
    assert img.shape[:2] == (round(h), round(w))
    title = fig.get_suptitle()
    survived = sum(failed["failure"]["survived"])
    assert f"joint 1 frozen at 150 deg: survived at {survived} of 4 task points" in title
    assert survived == 4  # the design is 1-fault tolerant
    assert all(e["theta_deg"][0] == pytest.approx(150.0) for e in failed["postures"])
    views = [ax for ax in fig.axes if ax.name == "3d"]
    for ax in views:  # the frozen joint is crossed out and named in red; each panel's fate
        assert any(190.0 in np.asarray(getattr(c, "get_sizes", list)())
                   for c in ax.collections)  # the cross
        crosses = [t for t in ax.texts if t.get_text().startswith("J1")
                   and t.get_color() == FROZEN_COLOR]
        assert len(crosses) == 1
        assert "survived" in ax.get_title()
    assert any(h.get_label() == "frozen joint (failed)" for h in fig.legends[0].legend_handles)
    assert main(["render", str(res), "--failure", "1", "-o", str(png)]) == 2



def test_failure_panels_give_the_miss_distance(task):
    """A failure the design does not survive: the panels say by how much the tool misses
    the point, the distance being that of the ROD posture's FK from the task point."""
    from modarm.render.robot import _posture_note, arm_geometry, as_robot

    doc = _result(task, FF_DESIGN)
    chain = to_dh(parse_assembly(FF_DESIGN), task.catalog, task.options.world_T_base)
    failed = failure_result(doc, task, [0], [math.radians(-150.0)])
    robot = as_robot(failed)
    checked = 0
    for e in failed["postures"]:
        q = np.radians(e["theta_deg"])
        geom = arm_geometry(chain, q)
        note, ok = _posture_note(e, geom, task, e["point"], failed=True)
        miss = np.linalg.norm(fk_ref(chain, q)[:3, 3] - task.points[e["point"] - 1].position)
        if e["penalty"] > 0 and miss > task.options.tolerance_position:
            assert ok is False and f"MISSED by {miss:.3g}" in note
            checked += 1
        elif e["penalty"] == 0:
            assert ok is True and note.startswith("survived")
    assert robot.points == [1, 2, 3, 4]
    assert checked >= 1  # the test saw a miss
