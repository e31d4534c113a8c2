"""The 3-D view's data and page (modarm.view): geometry is modarm's FK, ROD postures reach
the target where the page says "survived" and miss where it says not, meshes are decimated
to their budget, the page is self-contained, and ``modarm view`` fails in one line."""

from __future__ import annotations

import base64
import hashlib
import json
import math
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from view_results import FIG4, dh_fk, reached_design

from modarm.cli import main
from modarm.geometry.rotations import rotation_error
from modarm.robot import read_robot_file
from modarm.task import load_task
from modarm.task.cobra_format import sample_task_path
from modarm.view import scene as S
from modarm.view import view_data, write_view
from modarm.view.page import data_json, page_html, viewer_js


@pytest.fixture(scope="module")
def design(tmp_path_factory) -> Path:
    return reached_design(tmp_path_factory.mktemp("view") / "d")


def page_data(text: str) -> dict:
    """The JSON the page holds."""
    m = re.search(r'<script type="application/json" id="modarm-data">(.*?)</script>', text,
                  re.DOTALL)
    assert m is not None
    return json.loads(m.group(1))


def frames(flat) -> np.ndarray:
    """The page's 12-number frames back to (k, 4, 4)."""
    F = np.asarray(flat, dtype=float).reshape(-1, 3, 4)
    return np.concatenate([F, np.tile([[[0, 0, 0, 1.0]]], (len(F), 1, 1))], axis=1)


# ----------------------------------------------------------------------------- geometry
def test_posture_frames_are_the_design_fk(design):
    """Each posture's last frame times the tool equals an independent D-H product of the
    file's rows at the file's joint values (to the page's rounding)."""
    doc = json.loads(design.read_text())
    sc = S.design_scene(read_robot_file(design), load_task(design.parent / "task.toml"),
                        failures="none")
    tool = frames(sc["robot"]["tool"])[0]
    assert [p["point"] for p in sc["postures"]] == [1, 2, 3]
    for post, entry in zip(sc["postures"], doc["postures"]):
        F = frames(post["F"])
        assert F.shape == (8, 4, 4)
        want = dh_fk(doc["dh"]["rows"], doc["base"], doc["tool"], entry["theta_deg"])
        assert np.allclose(F[-1] @ tool, want, atol=5e-5)
    # the module skeleton and the joints are there, on the design's anchors
    robot = sc["robot"]
    assert robot["kind"] == "module skeleton" and robot["n"] == 7
    assert len(robot["joints"]["frame"]) == 7
    assert len(robot["skeleton"]["local"]) == 3 * len(robot["skeleton"]["frame"])


def test_rod_postures_reach_where_survived_and_miss_where_not(design):
    """For every joint and frozen value the sweep's posture freezes that joint at that value,
    keeps the others within their limits, and its tool (independent D-H product) is within
    the task's tolerance of the point exactly where the score is 0 (no obstacles here)."""
    doc = json.loads(design.read_text())
    robot = read_robot_file(design)
    task = load_task(design.parent / "task.toml")
    chain = robot.chain
    tol_pos, tol_rot = task.options.tolerance_position, task.options.tolerance_angle
    seen = {True: 0, False: 0}
    for j in range(chain.n):
        sw = S.failure_sweep(robot, task, j)
        vals = sw["values"]
        lo, hi = chain.q_min[j], chain.q_max[j]
        if hi - lo >= 2 * math.pi:   # the wrist's +-266 degrees: every value once, mod 360
            lo, hi = -math.pi, math.pi
        assert vals[0] == pytest.approx(lo) and vals[-1] == pytest.approx(hi)
        assert np.all(np.diff(vals) <= 1.25 * math.radians(5.0) + 1e-12)
        inner = np.degrees(vals[1:-1])
        assert np.allclose(inner, 5.0 * np.round(inner / 5.0))   # multiples of the step
        for i, v in enumerate(vals):
            for p, point in enumerate(task.points):
                q = sw["q"][i, p]
                assert q[j] == pytest.approx(v)
                free = np.arange(chain.n) != j
                assert np.all(q[free] >= chain.q_min[free] - 1e-9)
                assert np.all(q[free] <= chain.q_max[free] + 1e-9)
                T = dh_fk(doc["dh"]["rows"], doc["base"], doc["tool"], np.degrees(q))
                target = point.world_T_point
                pe = np.linalg.norm(T[:3, 3] - target[:3, 3])
                re_ = rotation_error(target[:3, :3], T[:3, :3])
                survived = sw["score"][i, p] == 0.0
                assert survived == (pe <= tol_pos + 1e-9 and re_ <= tol_rot + 1e-9)
                assert sw["miss"][i, p] == pytest.approx(pe, abs=1e-9)
                seen[survived] += 1
    assert seen[True] > 0 and seen[False] > 0   # both kinds of marks are exercised


def test_sweep_continues_along_a_branch(design):
    """Continuation: between neighbouring frozen values (5 degrees apart) that both survive,
    the free joints move by little - the median largest joint step is at most 10 degrees
    (a fresh multi-start solve at each value would jump between branches)."""
    robot = read_robot_file(design)
    task = load_task(design.parent / "task.toml")
    steps = []
    for j in (0, 3):
        sw = S.failure_sweep(robot, task, j)
        ok = sw["score"] == 0.0
        d = np.degrees(np.abs(np.diff(sw["q"], axis=0))).max(axis=2)
        steps += list(d[ok[1:] & ok[:-1]])
    assert len(steps) > 20
    assert np.median(steps) <= 10.0


def test_sweep_starts_at_the_design_posture(design):
    """At the frozen value nearest the design's own joint value, the ROD posture is the
    design's (it reaches the point already) up to the difference of the frozen value."""
    robot = read_robot_file(design)
    task = load_task(design.parent / "task.toml")
    sw = S.failure_sweep(robot, task, 2)
    for p in range(3):
        q0 = robot.posture(p + 1)
        i0 = int(np.argmin(np.abs(sw["values"] - q0[2])))
        assert abs(sw["values"][i0] - q0[2]) <= math.radians(2.5) + 1e-12
        if abs(sw["values"][i0] - q0[2]) < 1e-12:
            assert np.allclose(sw["q"][i0, p], q0, atol=1e-6)


def test_obstacle_part_of_the_score(tmp_path):
    """Among the paper's boxes, each sweep entry's score and its obstacle part are those of
    the fault tolerance term's NumPy reference (:func:`rod_score_ref`) for that posture, and
    both kinds of failure (missing the point, entering a box) occur."""
    from modarm.design.ft_penalty import rod_score_ref
    from modarm.design.penalty import make_problem

    d = reached_design(tmp_path / "o", points=2, obstacles=True)
    robot = read_robot_file(d)
    task = load_task(d.parent / "task.toml")
    chain, pb = robot.chain, make_problem(task)
    anchors = robot.skeleton_anchors(task)
    o = task.options
    kinds = set()
    for j in (1, 2):
        sw = S.failure_sweep(robot, task, j, step_deg=20.0)
        for i, v in enumerate(sw["values"]):
            for p, point in enumerate(task.points):
                q = sw["q"][i, p]
                free = np.arange(chain.n) != j
                total, reach, obs = rod_score_ref(
                    chain, anchors, point.world_T_point, [j], [v], q[free],
                    o.tolerance_position, o.tolerance_angle, o.characteristic_length,
                    pb.boxes_T, pb.boxes_half, pb.radius)
                assert sw["obstacle"][i, p] == pytest.approx(obs, rel=1e-9, abs=1e-12)
                assert sw["score"][i, p] == pytest.approx(total, rel=1e-6, abs=1e-9)
                kinds.add((reach > 0, obs > 0))
    assert (True, False) in kinds or (True, True) in kinds
    assert (False, True) in kinds


def test_sweep_values_cover_the_range():
    from modarm.kinematics.dh import DHChain

    ch = DHChain(d=[0, 0, 0.1], a=[1, 1, 0], alpha=[0, 0, 0], theta_offset=[0, 0, 0],
                 prismatic=[False, False, True], q_min=[-np.inf, -1.0, 0.0],
                 q_max=[np.inf, 1.0, 0.5])
    full = S.sweep_values(ch, 0)
    assert full[0] == pytest.approx(-math.pi) and full[-1] == pytest.approx(math.pi)
    assert len(full) == 73
    lim = S.sweep_values(ch, 1)   # +-57.3 degrees: the ends, then -55, -50, ..., 55
    assert lim[0] == -1.0 and lim[-1] == 1.0 and np.all(np.diff(lim) > 0)
    assert np.allclose(np.degrees(lim[1:-1]), np.arange(-55.0, 56.0, 5.0))
    near = S.sweep_values(DHChain(d=[0], a=[1], alpha=[0], theta_offset=[0],
                                  q_min=[math.radians(-50.5)], q_max=[math.radians(50.5)]), 0)
    assert np.allclose(np.degrees(near), [-50.5, *np.arange(-45.0, 46.0, 5.0), 50.5])
    assert np.allclose(S.sweep_values(ch, 2), np.linspace(0.0, 0.5, 37))


def test_failures_auto_follows_the_result(tmp_path):
    """auto: every joint of a fault tolerant design result, none of a plain design."""
    ft = reached_design(tmp_path / "ft", points=1)
    ff = reached_design(tmp_path / "ff", points=1, fault_tolerance=False)
    a = S.design_scene(read_robot_file(ft), load_task(ft.parent / "task.toml"), step_deg=30)
    b = S.design_scene(read_robot_file(ff), load_task(ff.parent / "task.toml"), step_deg=30)
    assert [s["joint"] for s in a["failures"]] == [1, 2, 3, 4, 5, 6, 7]
    assert b["failures"] == []
    c = S.design_scene(read_robot_file(ff), load_task(ff.parent / "task.toml"),
                       failures=[1], step_deg=30)
    sw = c["failures"][0]
    assert sw["joint"] == 2
    assert len(sw["F"]) == len(sw["values"]) == len(sw["score"])
    # a sweep entry's frames are the posture's FK: frozen joint at the value shown
    vals = np.radians(sw["values"])
    assert np.all(np.diff(vals) <= math.radians(30) + 1e-9)


# ----------------------------------------------------------------------------- obstacles
def _icosphere(r, n):
    """A UV sphere of about 4 n^2 triangles (test data for the decimation)."""
    th = np.linspace(0, np.pi, n + 1)
    ph = np.linspace(0, 2 * np.pi, 2 * n, endpoint=False)
    v = [[0, 0, r]]
    for t in th[1:-1]:
        v += [[r * np.sin(t) * np.cos(p), r * np.sin(t) * np.sin(p), r * np.cos(t)] for p in ph]
    v.append([0, 0, -r])
    v = np.array(v)
    m = 2 * n
    f = [[0, 1 + k, 1 + (k + 1) % m] for k in range(m)]
    for i in range(n - 2):
        a, b = 1 + i * m, 1 + (i + 1) * m
        for k in range(m):
            k1 = (k + 1) % m
            f += [[a + k, b + k, b + k1], [a + k, b + k1, a + k1]]
    last = len(v) - 1
    a = 1 + (n - 2) * m
    f += [[a + k, last, a + (k + 1) % m] for k in range(m)]
    return v, np.array(f)


def test_decimate_mesh_keeps_the_budget_and_the_shape():
    v, f = _icosphere(2.0, 80)
    assert len(f) > 20_000
    vv, ff = S.decimate_mesh(v, f, 1500)
    assert 100 < len(ff) <= 1500
    assert ff.min() >= 0 and ff.max() < len(vv)
    assert np.all(ff[:, 0] != ff[:, 1]) and np.all(ff[:, 1] != ff[:, 2])
    # vertex clustering keeps the surface: every vertex near the sphere, the bounding box kept
    assert np.abs(np.linalg.norm(vv, axis=1) - 2.0).max() < 0.25
    assert np.allclose(vv.min(0), -2.0, atol=0.3) and np.allclose(vv.max(0), 2.0, atol=0.3)
    # within the budget: unchanged
    v2, f2 = S.decimate_mesh(v, f, len(f))
    assert v2 is not None and np.array_equal(f2, f)


def test_obstacles_of_every_kind_and_ptp3s_mesh():
    """PTP_3's milling machine (748 triangles) within the default budget is drawn whole; a
    smaller budget decimates it and says so; the paper's boxes are boxes."""
    from modarm.modules import sample_db_path

    ptp3 = load_task(sample_task_path("PTP_3"), modules=sample_db_path("IMPROV"))
    prims, notes = S.obstacle_prims(ptp3)
    meshes = [p for p in prims if p["t"] == "tri"]
    assert len(meshes) == 1 and len(meshes[0]["i"]) == 3 * 748 and notes == []
    prims, notes = S.obstacle_prims(ptp3, budget=200)
    tri = [p for p in prims if p["t"] == "tri"][0]
    assert len(tri["i"]) // 3 <= 200 and "748 triangles drawn as" in notes[0]
    fig4 = load_task(FIG4)
    boxes, _ = S.obstacle_prims(fig4)
    assert [p["t"] for p in boxes] == ["box"] * len(fig4.obstacles)
    half = sorted(tuple(sorted(p["h"])) for p in boxes)
    want = sorted(tuple(sorted(np.asarray(b.size) / 2)) for b in fig4.obstacles)
    assert np.allclose(half, want)


def test_module_design_bodies_have_their_volume(monkeypatch):
    """A design of a module database draws its bodies' collision shapes (IMPROV: convex
    pieces as hulls within the piece budget), placed on the D-H frames."""
    from modarm.view.scene import PIECE_BUDGET

    repo = Path(__file__).parents[2]
    robot = read_robot_file(repo / "examples" / "improv-task-ft.json")
    monkeypatch.chdir(repo)   # the file names its module database from the repository
    model = S.robot_model(robot, None)   # a module design's bodies need no task
    assert model["kind"] == "module skeleton"
    kinds = {b["t"] for b in model["bodies"]}
    assert model["bodies"] and kinds <= {"box", "cyl", "sph", "cap", "tri"}
    for b in model["bodies"]:
        assert 0 <= b["f"] <= robot.chain.n
        if b["t"] == "tri":
            assert 4 <= len(b["i"]) // 3 <= PIECE_BUDGET


# ----------------------------------------------------------------------------- other kinds
def test_ftws_and_trajectory_scenes(tmp_path):
    import modarm

    res = modarm.ftws("planar:1.5,1,1,1", order=1, plane="xy", grid=21)
    res.write(tmp_path / "ftws.json")
    sc = S.ftws_scene(json.loads((tmp_path / "ftws.json").read_text()), "ftws.json")
    inside = np.asarray(sc["ftws"]["inside"]).reshape(-1, 3)
    assert len(inside) == res.n_inside > 0
    r = np.linalg.norm(inside[:, :2], axis=1)   # the planar 3R's 1-FTWS is an annulus
    lo, hi = res.grid.annulus
    assert np.all((r >= lo - 1e-9) & (r <= hi + 1e-9))
    doc = {"schema": "modarm.trajectory/1", "robot": {"dh": {"convention": "standard",
           "rows": [{"d": 0, "a": 1, "alpha_deg": 0, "theta_offset_deg": 0}] * 2}},
           "path": [[1.5, 0.0], [0.0, 1.5], [-1.5, 0.0]], "fault_tolerant": True,
           "margin": 0.3, "theta_deg": [[0, 10], [90, 10], [180, 10]]}
    tr = S.trajectory_scene(doc, "t.json")
    assert len(tr["trajectory"]["samples"]) == 3
    F = frames(tr["trajectory"]["samples"][1]["F"])
    assert np.allclose(F[-1][:3, 3], [math.cos(math.radians(100)),
                                      1 + math.sin(math.radians(100)), 0], atol=1e-5)


# ----------------------------------------------------------------------------- the page
def test_page_is_self_contained(design, tmp_path):
    out = write_view([design], tmp_path / "v.html")
    text = out.read_text(encoding="utf-8")
    csp = re.search(r'http-equiv="Content-Security-Policy" content="([^"]*)"', text).group(1)
    assert csp.startswith("default-src 'none';")
    # the inline script and style are allowed by their hashes, nothing else
    js = re.search(r"<script>(.*)</script>", text, re.DOTALL).group(1)
    style = re.search(r"<style>(.*)</style>", text, re.DOTALL).group(1)
    for body, kind in ((js, "script-src"), (style, "style-src")):
        h = base64.b64encode(hashlib.sha256(body.encode()).digest()).decode()
        assert f"{kind} 'sha256-{h}'" in csp
    assert js == viewer_js()
    # no address anywhere: nothing to fetch, no src/href attribute
    assert not re.search(r"https?:|//[a-z]|\bsrc=|\bhref=|@import|url\(", text,
                         re.IGNORECASE)
    data = page_data(text)
    assert data["scenes"][0]["kind"] == "design" and data["scenes"][0]["name"] == "design.json"


def test_data_cannot_close_its_script_element():
    nasty = {"scenes": [], "name": "</script><script>alert(1)</script>&"}
    text = page_html(nasty)
    assert text.count("</script>") == 2   # the data's and the renderer's own
    assert page_data(text) == nasty
    assert "<" not in data_json(nasty) and ">" not in data_json(nasty)


def test_view_data_of_several_files(design, tmp_path):
    import modarm

    modarm.ftws("planar:1,1,1", order=1, plane="xy", grid=11).write(tmp_path / "w.json")
    data = view_data([design, tmp_path / "w.json"], failures="none")
    assert [s["kind"] for s in data["scenes"]] == ["design", "ftws"]
    assert [s["name"] for s in data["scenes"]] == ["design.json", "w.json"]
    json.dumps(data, allow_nan=False)   # plain JSON: no NaN reaches the page


# ----------------------------------------------------------------------------- the command
def run_cli(args, capsys):
    code = main(args)
    out, err = capsys.readouterr()
    return code, out, err


def test_view_command_writes_the_page(design, tmp_path, capsys):
    out = tmp_path / "page.html"
    code, so, err = run_cli(["view", str(design), "--failures", "2", "--step", "20", "-o",
                             str(out)], capsys)
    assert code == 0 and so.strip() == f"wrote {out}"
    data = page_data(out.read_text())
    assert [s["joint"] for s in data["scenes"][0]["failures"]] == [2]
    # the page it wrote may be replaced by the next run
    code, _, _ = run_cli(["view", str(design), "-o", str(out), "--failures", "none"], capsys)
    assert code == 0


@pytest.mark.parametrize("args, message", [
    (["{d}", "-o", "{t}/v.json"], "-o {t}/v.json: expected a file name ending in .html"),
    (["{d}", "-o", "{d}"], "refusing to write over an input"),
    (["{t}/missing.json", "-o", "{t}/v.html"], "missing.json: cannot read"),
    (["{t}/bad.json", "-o", "{t}/v.html"], "bad.json: schema: expected one of"),
    (["{d}", "--failures", "x", "-o", "{t}/v.html"], "--failures: expected auto, all, none"),
    (["{d}", "--failures", "8", "-o", "{t}/v.html"], "--failures: joint 8 out of range 1..7"),
    (["{d}", "--step", "0", "-o", "{t}/v.html"], "--step: expected degrees from 0.1 to 90"),
    (["{d}", "-o", "{t}/notes.html"], "is not a page modarm view wrote"),
])
def test_view_command_errors_are_one_line(design, tmp_path, capsys, args, message):
    (tmp_path / "bad.json").write_text('{"schema": "modarm.sweep/1"}')
    (tmp_path / "notes.html").write_text("<html>my notes</html>")
    fill = {"d": str(design), "t": str(tmp_path)}
    code, out, err = run_cli([a.format(**fill) for a in ["view", *args]], capsys)
    assert code == 2
    assert err.count("\n") == 1 and err.startswith("modarm view: error: ")
    assert message.format(**fill) in err
    assert (tmp_path / "notes.html").read_text() == "<html>my notes</html>"
    assert not (tmp_path / "v.html").exists()


def test_view_help_ends_with_examples():
    r = subprocess.run([sys.executable, "-m", "modarm", "view", "--help"], capture_output=True,
                       text=True, check=True)
    tail = r.stdout.rstrip().splitlines()
    examples = [ln for ln in tail[tail.index("examples:") + 1:]]
    assert 2 <= len(examples) <= 3 and all(ln.strip().startswith("modarm view ")
                                           for ln in examples)
    assert "-o HTML, --output HTML" in r.stdout


def test_robot_file_without_postures_shows_its_zero_posture(design, tmp_path):
    """A modarm.robot/1 file (modarm dh --json) has no postures: the view shows q = 0 and
    sweeps no failure."""
    doc = json.loads(design.read_text())
    robot_doc = {k: doc[k] for k in ("dh", "base", "tool", "assembly", "inputs")}
    robot_doc["schema"] = "modarm.robot/1"
    path = design.parent / "robot.json"
    path.write_text(json.dumps(robot_doc))
    data = view_data([path], failures="all")
    sc = data["scenes"][0]
    assert [p["point"] for p in sc["postures"]] == [0] and sc["failures"] == []
    F = frames(sc["postures"][0]["F"])
    tool = frames(sc["robot"]["tool"])[0]
    assert np.allclose(F[-1] @ tool, dh_fk(doc["dh"]["rows"], doc["base"], doc["tool"],
                                           [0.0] * 7), atol=5e-5)
