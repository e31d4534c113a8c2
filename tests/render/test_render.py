"""Pictures of designs (paper Fig. 5 and the search history): geometry drawn is the module
model's, images are written with the Agg canvas only, and importing modarm.render does not
import matplotlib."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from modarm.assembly import module_skeleton, parse_assembly, to_dh
from modarm.cli import main
from modarm.export.results import chain_to_dict, write_json_atomic
from modarm.kinematics.reference import fk_frames_ref, fk_ref
from modarm.render.history import first_zero, normalize_history
from modarm.render.robot import (
    arm_geometry,
    as_robot,
    box_faces,
    clip_polygon,
    figure_design,
    render_design,
    view_bounds,
)
from modarm.task import load_task

TABLE1 = "10/4/1 14/4/3 3/3/0 12/6/3 14/0/W"  # the paper's Table 1 (Sec. 2.4)
TASK_PATH = Path(__file__).parents[1] / "data" / "paper-fig4.task"
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def task():
    return load_task(TASK_PATH)


def synthetic_history(n=300, seed=0):
    """An annealer-style history (AnnealResult.history columns) ending at zero penalty."""
    rng = np.random.default_rng(seed)
    cur = 40.0 * np.exp(np.cumsum(rng.normal(-0.02, 0.15, n)))
    cur[-1] = 0.0
    return {"nfev": list(range(1, n + 1)), "fun": cur.tolist(), "current": cur.tolist(),
            "best": np.minimum.accumulate(cur).tolist(),
            "temperature": (5.0 * 0.99 ** np.arange(n)).tolist()}


def synthetic_result(task, *, history=True, task_path=TASK_PATH) -> dict:
    """The Table 1 design with fixed, deterministic postures (not IK solutions: pictures
    need angles, not a solved task)."""
    asm = parse_assembly(TABLE1)
    chain = to_dh(asm, task.catalog, task.options.world_T_base)
    rng = np.random.default_rng(3)
    postures = [{"point": k + 1,
                 "theta_deg": np.degrees(rng.uniform(0.8 * chain.q_min, 0.8 * chain.q_max)
                                         ).tolist(),
                 "isotropy": 0.61, "penalty": 0.0} for k in range(len(task.points))]
    doc = {"schema": "modarm.design/1", "success": True, "penalty": 0.0, "evaluations": 300,
           "seed": 4, "inputs": {"task": str(task_path)}, "assembly": asm.to_json(),
           **chain_to_dict(chain), "postures": postures}
    if history:
        doc["history"] = synthetic_history()
    return doc


def _png_ok(path: Path, min_bytes=20_000):
    data = path.read_bytes()
    assert data[:8] == PNG_MAGIC
    assert len(data) > min_bytes
    width, height = int.from_bytes(data[16:20], "big"), int.from_bytes(data[20:24], "big")
    return width, height


# ----------------------------------------------------------------------------- geometry
def test_arm_geometry_is_the_module_model(task):
    """The drawn polyline is the module skeleton, the tool is FK's, and every joint dot lies
    on its D-H joint axis (z of frame i-1) with the drawn axis parallel to it."""
    asm = parse_assembly(TABLE1)
    robot = as_robot(synthetic_result(task))
    chain = robot.chain
    anchors = robot.skeleton_anchors(task), robot.joint_anchors(task)
    for q in np.random.default_rng(1).uniform(chain.q_min, chain.q_max, (4, chain.n)):
        g = arm_geometry(chain, q, *anchors)
        np.testing.assert_allclose(g["skeleton"], module_skeleton(asm, task.catalog, q),
                                   atol=1e-9)
        np.testing.assert_allclose(g["tool"], fk_ref(chain, q), atol=1e-12)
        F = fk_frames_ref(chain, q)
        for i in range(chain.n):
            o, z = F[i][:3, 3], F[i][:3, 2]
            r = g["joints"][i] - o
            np.testing.assert_allclose(r - (r @ z) * z, 0.0, atol=1e-9)
            np.testing.assert_allclose(abs(g["axes"][i] @ z), 1.0, atol=1e-12)


def test_arm_geometry_without_assembly_uses_dh_origins(task):
    chain = to_dh(parse_assembly(TABLE1), task.catalog)
    q = np.zeros(7)
    g = arm_geometry(chain, q)
    assert g["kind"] == "D-H origins"
    np.testing.assert_allclose(g["skeleton"][:-1], fk_frames_ref(chain, q)[:, :3, 3])


def test_box_faces_orientation():
    """Faces of a rotated box lie at +-half extents along the box's own axes."""
    from modarm.geometry.rotations import pose_matrix

    T = pose_matrix([1.0, -2.0, 0.5], np.radians([10.0, 20.0, 30.0]))
    h = np.array([0.5, 1.0, 1.5])
    faces = box_faces(T, h)
    local = (faces - T[:3, 3]) @ T[:3, :3]  # corners in box axes
    np.testing.assert_allclose(np.abs(local), np.broadcast_to(h, local.shape), atol=1e-12)
    centres = np.abs(local.mean(axis=1))
    assert sorted(np.round(centres.max(axis=1), 12).tolist()) == [0.5, 0.5, 1.0, 1.0, 1.5, 1.5]


def test_clip_polygon():
    square = np.array([[-1, -1, 0], [1, -1, 0], [1, 1, 0], [-1, 1, 0]], float)
    half = clip_polygon(square, np.array([0.0, -5, -5]), np.array([5.0, 5, 5]))
    assert half[:, 0].min() == 0.0 and half[:, 0].max() == 1.0
    x, y = half[:, 0], half[:, 1]
    area = 0.5 * abs(np.dot(x, np.roll(y, 1)) - np.dot(y, np.roll(x, 1)))
    assert area == pytest.approx(2.0)
    assert len(clip_polygon(square, np.array([2.0, 2, 2]), np.array([3.0, 3, 3]))) == 0


def test_view_bounds_cover_points():
    pts = np.array([[0, 0, 0], [2, 0.1, 1]], float)
    lo, hi = view_bounds(pts, pad=0.2)
    assert np.all(lo <= pts.min(0) - 0.2 + 1e-12) and np.all(hi >= pts.max(0) + 0.2 - 1e-12)
    assert np.all(hi - lo >= 1.0 - 1e-12)


# ----------------------------------------------------------------------------- history
def test_history_forms_agree():
    """The annealer's columns, rows [evaluation, current, best, T], per-evaluation dicts
    and a per-chain list all normalise to the same arrays."""
    h = synthetic_history(50)
    rows = [[e, c, b, t] for e, c, b, t in zip(h["nfev"], h["current"], h["best"],
                                               h["temperature"])]
    dicts = [{"nfev": e, "current": c, "best": b, "temperature": t} for e, c, b, t in rows]
    ref = normalize_history(h)
    assert len(ref) == 1 and set(ref[0]) == {"evaluation", "current", "best", "temperature"}
    for other in (rows, dicts, {"chains": [h]}, [h]):
        got = normalize_history(other)
        assert len(got) == 1
        for k in ref[0]:
            np.testing.assert_array_equal(got[0][k], ref[0][k])
    assert len(normalize_history([h, h])) == 2
    assert first_zero(ref[0]) == 50.0
    assert normalize_history(None) == [] and normalize_history("junk") == []


def test_history_best_is_derived_when_missing():
    got = normalize_history([[1, 5.0], [2, 7.0], [3, 2.0]])[0]
    np.testing.assert_array_equal(got["best"], [5.0, 5.0, 2.0])


# ----------------------------------------------------------------------------- images
def _arm_line(ax):
    """The 3-D axes' thick arm polyline as (P, 3)."""
    (line,) = [ln for ln in ax.lines if ln.get_linewidth() == 5.0]
    return np.array(line.get_data_3d()).T


def test_render_one_point_png(tmp_path, task):
    """``--point 2``: one 3-D view of posture 2 beside the history; the picture's size is
    its figure's, and the arm drawn is the module skeleton at the file's posture 2."""
    doc = synthetic_result(task)
    res = write_json_atomic(tmp_path / "design.json", doc)
    out = render_design(res, tmp_path / "fig.png", point=2, dpi=80)
    w, h = _png_ok(out, 10_000)
    fig = figure_design(doc, task, point=2)
    fw, fh = fig.get_size_inches() * 80
    assert (w, h) == (round(fw), round(fh))
    views = [ax for ax in fig.axes if ax.name == "3d"]
    assert len(views) == 1 and views[0].get_title().startswith("task point 2 of 8")
    fig.canvas.draw()
    drawn = views[0].get_tightbbox(fig.canvas.get_renderer())  # the view with its labels
    assert drawn.width > 0.5 * fig.bbox.width  # the 3-D view gets over half the width
    q = np.radians(doc["postures"][1]["theta_deg"])
    asm = parse_assembly(TABLE1)
    np.testing.assert_allclose(_arm_line(views[0]),
                               module_skeleton(asm, task.catalog, q, task.options.world_T_base),
                               atol=1e-9)


def test_render_all_points_small_multiples(tmp_path, task):
    """No --point: one 3-D view per task point (the same view box), and the history."""
    fig = figure_design(synthetic_result(task), task)
    views = [ax for ax in fig.axes if ax.name == "3d"]
    assert len(views) == len(task.points)
    assert len({(ax.get_xlim(), ax.get_ylim(), ax.get_zlim()) for ax in views}) == 1
    assert TABLE1 in fig.get_suptitle()
    assert any(ax.get_title() == "Penalty history of the search" for ax in fig.axes)
    fig.savefig(tmp_path / "all.png", dpi=60)
    _png_ok(tmp_path / "all.png")


def test_missing_history_says_so(task):
    fig = figure_design(synthetic_result(task, history=False), task, point=1)
    texts = [t.get_text() for ax in fig.axes for t in ax.texts]
    assert "no search history in this result" in texts
    titles = [ax.get_title() for ax in fig.axes]
    assert any(t.startswith("task point 1 of 8") for t in titles)


def test_cli_render(tmp_path, task, capsys):
    res = write_json_atomic(tmp_path / "d.json", synthetic_result(task, task_path="nowhere"))
    out = tmp_path / "cli.png"
    assert main(["render", str(res), "--point", "3", "--task", str(TASK_PATH), "-o",
                 str(out), "--dpi", "50"]) == 0
    _png_ok(out, 5_000)
    assert main(["render", str(res), "--point", "9", "--task", str(TASK_PATH), "-o",
                 str(tmp_path / "no.png")]) == 2
    assert "expected 1..8" in capsys.readouterr().err
    assert not (tmp_path / "no.png").exists()


def test_cli_render_without_task_notes_it(tmp_path, task, capsys):
    res = write_json_atomic(tmp_path / "d.json", synthetic_result(task, task_path="nowhere"))
    assert main(["render", str(res), "--point", "1", "-o", str(tmp_path / "a.png"),
                 "--dpi", "40"]) == 0
    assert "task file not found" in capsys.readouterr().err
    _png_ok(tmp_path / "a.png", 3_000)


@pytest.mark.parametrize("content,fragment", [
    ('{"schema": "modarm.ftws/1"}', "schema: expected"),
    ("[1, 2]", "expected a JSON object"),
    ('{"schema": "modarm.design/1", "dh": {"rows": [{"d": 1}]}}', "no postures"),
    (('{"schema": "modarm.design/1", "dh": {"rows": [{"d": 1}]}, '
     '"postures": [{"point": 1, "theta_deg": [1, 2]}]}'),
     "postures[0].theta_deg: expected 1 joint values, got 2"),
    (('{"schema": "modarm.design/1", "dh": {"rows": [{"d": 1}]}, '
     '"postures": [{"point": 1, "theta_deg": [1]}], "assembly": [{"link": 1}]}'),
     "assembly[0]"),
])
def test_cli_render_bad_file(tmp_path, capsys, content, fragment):
    bad = tmp_path / "bad.json"
    bad.write_text(content)
    assert main(["render", str(bad), "-o", str(tmp_path / "x.png")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and fragment in err, err
    assert err.startswith(f"modarm render: error: {bad}")


# ----------------------------------------------------------------------------- imports
def test_import_render_does_not_import_matplotlib_and_rendering_avoids_pyplot(tmp_path, task):
    """In a fresh interpreter: importing modarm.render (and the CLI) loads no matplotlib;
    rendering then loads matplotlib but never pyplot (Agg canvas only, no window)."""
    res = write_json_atomic(tmp_path / "design.json", synthetic_result(task))
    code = ("import sys, modarm.render, modarm.render.robot, modarm.render.history, "
            "modarm.render.commands, modarm.cli; modarm.cli.build_parser(); "
            "print(sorted(m for m in sys.modules if m.split('.')[0] == 'matplotlib')); "
            "from modarm.render import render_design; "
            f"render_design({str(res)!r}, {str(tmp_path / 'p.png')!r}, point=1, dpi=30); "
            "print('matplotlib.pyplot' in sys.modules, 'matplotlib' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout.split("\n")
    assert out[0] == "[]"
    assert out[1] == "False True"
    _png_ok(tmp_path / "p.png", 2_000)


def test_search_history_with_chains():
    """modarm.design.search's history: running evaluation count over restarted chains; lines
    are broken where a new chain starts so chains are not joined."""
    from modarm.render.history import _broken

    h = {"evaluation": [1, 2, 3, 4, 5], "fun": [3.0, 2, 5, 1, 0], "current": [3.0, 2, 5, 1, 0],
         "best": [3.0, 2, 2, 1, 0], "temperature": [1.0, 0.5, 1.0, 0.5, 0.25],
         "chain": [0, 0, 1, 1, 1]}
    c = normalize_history(h)[0]
    np.testing.assert_array_equal(c["chain"], [0, 0, 1, 1, 1])
    assert np.isnan(_broken(c, c["temperature"])).tolist() == [False, False, True, False, False]
    assert first_zero(c) == 5.0


def test_the_papers_reference_line_only_for_the_papers_task():
    """The history's "paper: ~2,700" line is the paper's statistic for its Fig. 4 task
    searched without fault tolerance: drawn there, and not for a kit task, another task or
    a fault tolerant search."""
    import dataclasses

    from modarm.render.robot import paper_reference

    fig4 = load_task(TASK_PATH)
    assert paper_reference(fig4) == 2700.0
    ft = dataclasses.replace(fig4, options=dataclasses.replace(fig4.options,
                                                                fault_tolerance=1))
    assert paper_reference(ft) is None
    moved = dataclasses.replace(fig4, obstacles=fig4.obstacles[1:])
    assert paper_reference(moved) is None
    examples = Path(__file__).resolve().parents[2] / "examples"
    assert paper_reference(load_task(examples / "improv-task.toml")) is None
    assert paper_reference(None) is None


# ----------------------------------------------------------------------------- issue 18
def _joint_labels(ax) -> list[str]:
    return [t.get_text() for t in ax.texts if t.get_text().startswith("J")]


def test_joints_are_numbered_once_each(task):
    """Every joint 1..n is named by exactly one label (coinciding joints share one,
    "J5-7"); the groups are the joints whose dots coincide."""
    from modarm.render.robot import joint_label_groups

    fig = figure_design(synthetic_result(task), task, point=2)
    (view,) = [ax for ax in fig.axes if ax.name == "3d"]
    named = []
    for text in _joint_labels(view):
        body = text[1:]
        if "-" in body:
            a, b = body.split("-")
            named += list(range(int(a), int(b) + 1))
        else:
            named += [int(x) for x in body.split(",")]
    assert sorted(named) == list(range(1, 8))
    pts = np.array([[0, 0, 0], [1, 0, 0], [1, 0, 0], [1, 0, 1e-9], [2, 0, 0]], float)
    assert [g for g, _ in joint_label_groups(pts, 1e-6)] == [[1], [2, 3, 4], [5]]


def test_legend_below_the_view_not_over_it(task):
    """The one-point figure's legend sits below its 3-D view and the view's tick labels."""
    fig = figure_design(synthetic_result(task), task, point=2)
    fig.canvas.draw()
    (view,) = [ax for ax in fig.axes if ax.name == "3d"]
    assert view.get_legend() is None and len(fig.legends) == 1
    renderer = fig.canvas.get_renderer()
    assert (fig.legends[0].get_window_extent(renderer).y1
            <= view.get_tightbbox(renderer).y0 + 1.0)


def _history_axes(fig):
    return next(ax for ax in fig.axes if ax.get_title() == "Penalty history of the search")


def test_history_axis_is_the_runs_and_the_paper_reference_is_an_arrow(task):
    """A 300-evaluation run: the evaluation axis ends near 300 (not at the paper's 2,700),
    and the paper's ~2,700 (this is its Fig. 4 task) is an annotation at the right edge
    saying it is off scale."""
    fig = figure_design(synthetic_result(task), task, point=1)
    hax = _history_axes(fig)
    lo, hi = hax.get_xlim()
    assert lo == 0.0 and 300 <= hi <= 1.1 * 300
    notes = [t for t in hax.texts if "2,700" in t.get_text()]
    assert len(notes) == 1 and "off scale" in notes[0].get_text()
    assert not [ln for ln in hax.lines if ln.get_xdata()[:1] == [2700.0]]


def test_history_reference_is_a_line_when_on_scale():
    """A run longer than 2,700 evaluations: the reference is a vertical line at 2,700."""
    from modarm.render.history import draw_history
    from modarm.render.robot import _new_figure

    ax = _new_figure((6, 4)).add_subplot()
    draw_history(ax, synthetic_history(3000), paper_evaluations=2700.0)
    assert ax.get_xlim()[1] <= 1.1 * 3000
    assert any(np.allclose(ln.get_xdata(), 2700.0) for ln in ax.lines)
    assert not [t for t in ax.texts if "off scale" in t.get_text()]


def test_restarts_are_found_and_marked():
    """A reheat (the temperature rises within a chain) is a restart and is marked at its
    evaluation; a new chain is not a restart (it is marked apart)."""
    from modarm.render.history import chain_starts, draw_history, restarts
    from modarm.render.robot import _new_figure

    t = [np.nan, 1.0, 0.5, 0.25, 0.125, 0.5, 0.25, 1.0, 0.5]
    h = {"evaluation": list(range(1, 10)), "current": [9.0, 8, 7, 6, 5, 6, 4, 9, 3],
         "best": [9.0, 8, 7, 6, 5, 5, 4, 4, 3], "temperature": t,
         "chain": [0, 0, 0, 0, 0, 0, 0, 1, 1]}
    c = normalize_history(h)[0]
    assert restarts(c).tolist() == [4]  # row 4 (evaluation 5) restarts; row 7 is a new chain
    assert chain_starts(c).tolist() == [7]
    ax = _new_figure((6, 4)).add_subplot()
    draw_history(ax, h, paper_evaluations=None)
    labels = {ln.get_label(): ln for ln in ax.lines}
    (restart,) = [ln for lab, ln in labels.items() if lab.startswith("restart")]
    assert np.allclose(restart.get_xdata(), 5.0) and "(1)" in restart.get_label()
    (new,) = [ln for lab, ln in labels.items() if lab.startswith("new annealing chain")]
    assert np.allclose(new.get_xdata(), 8.0)


def test_small_multiples_give_each_panels_error(task):
    """postures.png: each panel's title gives its point, pose error and penalty, in a
    readable size."""
    fig = figure_design(synthetic_result(task), task)
    views = [ax for ax in fig.axes if ax.name == "3d"]
    for k, ax in enumerate(views, start=1):
        title = ax.get_title()
        assert title.startswith(f"point {k}\n") and "pose error" in title
        assert "penalty 0" in title
        assert ax.title.get_fontsize() >= 9
        assert _joint_labels(ax)
