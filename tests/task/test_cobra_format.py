"""CoBRA task files (issue 13): interpretation, exact round trips, settings beside the file."""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pytest
from task_paths import FIG4, FIG4_TOML

from modarm.task import load_task, read_paper, write_cobra
from modarm.task.cobra_format import (
    COBRA_OPTIONS,
    cobra_document,
    parse_cobra,
    sample_task_path,
    settings_path,
)
from modarm.task.model import (
    Box,
    Capsule,
    Cylinder,
    Mesh,
    NamedFrame,
    Requirements,
    Sphere,
    Task,
    TaskOptions,
    TaskPoint,
    as_matrix4,
    pose_parts,
)
from modarm.task.tolerance import PoseTolerance, ToleranceBound

SAMPLES = ("PTP_1", "PTP_3", "PTP_pause", "Empty")


def _raw(name):
    return json.loads(sample_task_path(name).read_text())


@pytest.mark.parametrize("name", SAMPLES)
def test_sample_tasks_round_trip_to_the_files_values(name):
    """CoBRA -> Task -> CoBRA gives the file's values (issue 13: round trips are exact)."""
    task = load_task(sample_task_path(name))
    assert cobra_document(task) == _raw(name)


@pytest.mark.parametrize("name", SAMPLES)
def test_what_modarm_interprets_is_written_from_the_task(name):
    """Without the kept metadata the writer still gives a file that reads back equal: the
    interpreted values come from the Task, not from a copy of the file."""
    task = load_task(sample_task_path(name))
    bare = dataclasses.replace(task, cobra=None)
    doc = cobra_document(bare)
    assert parse_cobra(doc, str(sample_task_path(name))) == task


def test_ptp1_is_read_as_the_file_says():
    """The values of PTP_1.json, spelled out (an oracle independent of the writer)."""
    t = load_task(sample_task_path("PTP_1"))
    assert t.task_id == "simple/PTP_1" and t.time_step == 0.01
    assert t.gravity == (0.0, 0.0, -9.81)
    assert [p.kind for p in t.points] == ["at", "reach"]
    assert t.point_ids == ("1", "2")
    assert [p.id for p in t.points] == [None, None]          # IDs equal to their positions
    np.testing.assert_array_equal(t.points[0].world_T_point[:3, 3], [1, 1, 3])
    np.testing.assert_array_equal(t.points[1].world_T_point, [[1, 0, 0, 2], [0, 1, 0, 2],
                                                             [0, 0, 1, 3], [0, 0, 0, 1]])
    tol = PoseTolerance((ToleranceBound("r_sph", 0.0, 0.01), ToleranceBound("Theta_R", 0.0, 0.1)))
    assert [p.tolerance for p in t.points] == [tol, tol]
    np.testing.assert_array_equal(t.world_T_base, [[1, 0, 0, 1], [0, 1, 0, 2], [0, 0, 1, 3],
                                                   [0, 0, 0, 1]])
    assert t.base_matrix is None and t.options.base_pose == (1.0, 2.0, 3.0, 0.0, 0.0, 0.0)
    assert t.base_tolerance == PoseTolerance(())       # no tolerance lists: any placement
    assert t.requirements == Requirements(joint=("q", "dq", "tau"), collision_free=False,
                                          self_collision_free=True, all_goals=True)
    assert t.obstacles == () and t.goal_order is None
    assert (t.dof, t.dims, t.mi_min, t.catalog) == (6, 3, 0.0, None)
    assert t.options == dataclasses.replace(COBRA_OPTIONS, base_pose=(1.0, 2.0, 3.0, 0, 0, 0))


def test_ptp3_mesh_order_and_notes():
    t = load_task(sample_task_path("PTP_3"))
    (mesh,) = t.obstacles
    assert isinstance(mesh, Mesh) and mesh.scale == (0.001,) * 3
    assert mesh.file == "assets/QUASER_MV205_v3_compressed.stl"
    # timor resolves meshes against the package folder: the path without the ID's parts
    assert mesh.path.endswith("tasks/cobra/assets/QUASER_MV205_v3_compressed.stl")
    assert t.goal_order == ("1", "2")
    assert t.point_order() == (0, 1, 2)
    assert [p.kind for p in t.points] == ["reach"] * 3
    text = "\n".join(t.notes)
    assert "tau" not in text and "self-collision" not in text   # both design requirements
    assert "constraints[4]: the goal order 1, 2 is not checked by the design" in text
    assert all(n.startswith(str(sample_task_path("PTP_3"))) for n in t.notes)


def test_pause_goal_is_dropped_with_a_note_and_written_back():
    t = load_task(sample_task_path("PTP_pause"))
    assert len(t.points) == 2
    assert any("goals[2]: the 'pause' goal '3' is dropped" in n for n in t.notes)
    assert cobra_document(t)["goals"][2] == _raw("PTP_pause")["goals"][2]


def test_goal_order_places_the_ordered_goals():
    pts = tuple(TaskPoint((float(k), 0.0, 0.0), (0.0, 0.0, 0.0), id=g)
                for k, g in enumerate("abcd"))
    t = Task(6, 3, None, 0.0, pts, (), goal_order=("d", "b"))
    assert t.point_order() == (0, 3, 2, 1)      # b and d swap places, a and c stay


# --------------------------------------------------------------------------- paper / TOML


@pytest.mark.parametrize("source", [FIG4, FIG4_TOML, "examples/ft-task.toml"])
def test_modarm_tasks_written_as_cobra_read_back_equal(source, tmp_path):
    """Issue 13: modarm's own tasks (paper format and TOML) written as CoBRA read back equal;
    what CoBRA cannot hold goes to <name>.modarm.json beside the file."""
    task = load_task(source)
    out = tmp_path / "tasks" / "fig.json"
    written = write_cobra(task, out)
    assert written == [out, settings_path(out)]
    back = load_task(out)
    assert back == task
    assert back.notes == ()
    assert back.task_id == "fig"
    # the CoBRA file alone is a plain CoBRA task: boxes, 'at' goals, the fixed base
    alone = parse_cobra(json.loads(out.read_text()), str(out))
    assert alone.catalog is None and alone.dof == 6
    assert [p.kind for p in alone.points] == ["at"] * len(task.points)
    assert all(isinstance(o, Box) for o in alone.obstacles)


def test_settings_are_not_read_when_asked_not_to(tmp_path):
    from modarm.task.cobra_format import read_cobra

    out = tmp_path / "fig.json"
    write_cobra(read_paper(FIG4), out)
    t = read_cobra(out, settings=False)
    assert t.catalog is None and t.dof == 6
    assert not t.options.first_joint_vertical


def _random_task(rng) -> Task:
    """A task with arbitrary floats everywhere (angles at full precision)."""
    base = read_paper(FIG4)

    def rot():
        return tuple(float(x) for x in rng.uniform(-180, 180, 3))

    pts = tuple(TaskPoint(tuple(float(x) for x in rng.normal(size=3)), rot())
                for _ in range(int(rng.integers(1, 6))))
    obs = tuple(Box(tuple(float(x) for x in rng.normal(size=3)), rot(),
                    tuple(float(x) for x in rng.uniform(0.1, 2, 3)))
                for _ in range(int(rng.integers(0, 4))))
    opts = TaskOptions(tolerance_position=float(rng.uniform(1e-4, 1e-2)),
                       tolerance_angle_deg=float(rng.uniform(0.1, 2)),
                       characteristic_length=float(rng.uniform(0.5, 2)),
                       link_radius=float(rng.uniform(0, 0.1)),
                       base_pose=tuple(float(x) for x in rng.normal(size=3)) + rot(),
                       first_joint_vertical=bool(rng.integers(2)))
    return dataclasses.replace(base, points=pts, obstacles=obs, options=opts,
                               mi_min=float(rng.uniform(0, 1)), dof=int(rng.integers(3, 9)))


def test_random_tasks_round_trip_exactly(tmp_path):
    rng = np.random.default_rng(13)
    for i in range(25):
        task = _random_task(rng)
        out = tmp_path / f"r{i}.json"
        write_cobra(task, out)
        assert load_task(out) == task


def test_every_cobra_field_round_trips_through_the_writer(tmp_path):
    """A task using every CoBRA addition of the model, built in code (no kept metadata)."""
    table = as_matrix4([[0, -1, 0, 1.5], [1, 0, 0, -0.25], [0, 0, 1, 0.7], [0, 0, 0, 1]])
    frames = (NamedFrame("table", table), NamedFrame("fixture", as_matrix4(np.eye(4)), "table"))
    tol = PoseTolerance((ToleranceBound("x", -0.01, 0.02, "world"),
                         ToleranceBound("z", 0.0, 0.005),
                         ToleranceBound("N_z", -math.pi, math.pi, "table"),
                         ToleranceBound("Theta_R", 0.0, 0.3)))
    rel = as_matrix4([[1, 0, 0, 0.1], [0, 1, 0, 0.2], [0, 0, 1, 0.0], [0, 0, 0, 1]])
    poses = load_task(FIG4).points
    pts = (TaskPoint(poses[0].position, poses[0].rotation_deg, kind="reach", tolerance=tol),
           TaskPoint(*pose_parts(np.array(table) @ np.array(rel))[:2], kind="at", id="pick-up",
                     matrix=rel, parent="table", parent_pose=table),
           TaskPoint(poses[2].position, poses[2].rotation_deg, tolerance=PoseTolerance(())))
    eye = np.eye(4)
    eye[:3, 3] = [0.5, 0.5, 0.5]
    obs = (Sphere(as_matrix4(eye), 0.2), Cylinder(as_matrix4(np.eye(4)), 0.1, 1.0),
           Capsule(as_matrix4(eye), 0.05, 0.3),
           Mesh(as_matrix4(np.eye(4)), "assets/thing.stl", (0.001, 0.002, 0.003)),
           Box((0.0, 0.0, -0.5), (0.0, 0.0, 30.0), (4.0, 4.0, 1.0)))
    base_tol = PoseTolerance((ToleranceBound("x", -0.5, 0.5), ToleranceBound("y", -0.5, 0.5)))
    base = as_matrix4([[0.6, -0.8, 0, 0.1], [0.8, 0.6, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]])
    pos, rot, exact = pose_parts(base)
    assert not exact                       # this rotation has no short XYZ angles
    options = dataclasses.replace(COBRA_OPTIONS, base_pose=pos + rot)
    task = Task(6, 3, None, 0.0, pts, obs, options, time_step=0.004,
                gravity=(0.0, -9.81, 0.0), frames=frames, goal_order=("pick-up", "1"),
                base_tolerance=base_tol, base_matrix=base,
                requirements=Requirements(joint=("q", "ddq"), collision_free=False,
                                          self_collision_free=True, all_goals=False))
    out = tmp_path / "lab" / "everything.json"
    write_cobra(task, out, task_id="lab/everything")
    back = load_task(out)
    assert back == task
    assert back.task_id == "lab/everything"
    # the named frame composes: world pose = table . nominal (computed here, not by modarm)
    want = np.array(table) @ np.array(rel)
    np.testing.assert_array_equal(back.points[1].world_T_point, want)
    doc = json.loads(out.read_text())
    assert doc["goals"][1]["goalPose"]["nominalParent"] == "table"
    assert doc["goals"][0]["goalPose"]["toleranceFrame"] == ["world", "nominal", "table",
                                                             "nominal"]


def test_a_task_id_must_match_the_file_path(tmp_path):
    from modarm.errors import RequestError

    task = load_task(sample_task_path("PTP_1"))
    with pytest.raises(RequestError, match="ending in simple/PTP_1.json"):
        write_cobra(task, tmp_path / "PTP_1.json")
    (path,) = write_cobra(task, tmp_path / "simple" / "PTP_1.json")
    assert json.loads(path.read_text()) == _raw("PTP_1")


def test_module_catalog_travels_in_the_settings(tmp_path):
    from modarm.modules import sample_db_path

    task = load_task(sample_task_path("PTP_1"), modules=sample_db_path("IMPROV"),
                     max_modules=9)
    assert task.uses_module_db and task.catalog.max_modules == 9
    out = tmp_path / "simple" / "PTP_1.json"
    write_cobra(task, out)
    back = load_task(out)
    assert back == task and back.catalog.db is not None


def test_load_task_refuses_a_module_db_for_other_formats():
    from modarm.errors import RequestError

    with pytest.raises(RequestError, match="CoBRA"):
        load_task(FIG4, modules="x.json")


def test_a_paper_task_saved_under_a_json_name_is_read_as_a_paper_task(tmp_path):
    """Only JSON content is a CoBRA task: a ``.json`` name alone does not make one."""
    import shutil

    from modarm.task import detect_format

    p = tmp_path / "fig4.json"
    shutil.copy("examples/paper-fig4.task", p)
    assert load_task(p) == load_task("examples/paper-fig4.task")
    assert detect_format(p, p.read_text()) == "paper"
    assert detect_format(p, '{"header": {}}') == "cobra"
