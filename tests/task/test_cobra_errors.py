"""CoBRA task files: every refusal is one line naming the file and the JSON path (issue 13)."""

from __future__ import annotations

import copy
import json

import pytest

from modarm.task import load_task
from modarm.task.cobra_format import CobraTaskError, sample_task_path

PTP1 = json.loads(sample_task_path("PTP_1").read_text())
PTP3 = json.loads(sample_task_path("PTP_3").read_text())
EYE = [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]


def _goal(gid="9", kind="at", **pose):
    return {"ID": gid, "type": kind, "goalPose": {"nominal": EYE, **pose}}


def _box(**kw):
    g = {"type": "box", "parameters": {"x": 1, "y": 1, "z": 1}, "pose": EYE}
    g.update(kw)
    return g


def _with(base, edit):
    d = copy.deepcopy(base)
    edit(d)
    return d


def _set(path, value):
    """An edit setting d[path...] = value (path: keys and indices)."""
    def edit(d):
        for k in path[:-1]:
            d = d[k]
        d[path[-1]] = value
    return edit


def _delete(path):
    def edit(d):
        for k in path[:-1]:
            d = d[k]
        del d[path[-1]]
    return edit


def _append(path, value):
    def edit(d):
        for k in path:
            d = d[k]
        d.append(value)
    return edit


CASES = [
    # what modarm cannot represent
    ("follow", _append(["goals"], {"ID": "3", "type": "follow", "constraints": [],
                                   "trajectory": {"pose": []}}),
     "goals[2].type: 'follow' is not supported"),
    ("pick", _append(["goals"], {"ID": "3", "type": "pick"}), "goals[2].type: 'pick' is not supported"),
    ("place", _append(["goals"], {"ID": "3", "type": "place"}), "goals[2].type: 'place' is not supported"),
    ("goal constraint", _set(["goals", 0, "constraints"], [{"type": "joint", "parts": ["q"]}]),
     "goals[0].constraints[0]: goal-level constraints are not supported"),
    ("end effector", _append(["constraints"], {"type": "endEffector"}),
     "constraints[4].type: 'endEffector' is not supported"),
    ("same robot", _append(["constraints"], {"type": "goalsBySameRobot", "goals": ["1"]}),
     "constraints[4].type: 'goalsBySameRobot' is not supported"),
    ("objects", _set(["objects"], [{"ID": "cube"}]), "objects[0]: task objects"),
    # unknown types
    ("goal type", _append(["goals"], {"ID": "3", "type": "teleport"}),
     "goals[2].type: unknown goal type 'teleport'"),
    ("constraint type", _append(["constraints"], {"type": "gentle"}),
     "constraints[4].type: unknown constraint type \"gentle\""),
    ("geometry type", _set(["obstacles"], [{"ID": "a", "collision": [_box(type="torus")]}]),
     "obstacles[0].collision[0].type: expected one of box, cylinder, sphere, capsule, mesh"),
    ("projection", _set(["goals", 0, "goalPose", "toleranceProjection", 0], "r_polar"),
     "goals[0].goalPose.toleranceProjection[0]: expected one of x, y, z"),
    # missing keys
    ("no header", _delete(["header"]), ": missing key 'header'"),
    ("no obstacles", _delete(["obstacles"]), ": missing key 'obstacles'"),
    ("no ID", _delete(["header", "ID"]), "header: missing key 'ID' (or the older integer 'taskID')"),
    ("no goal pose", _delete(["goals", 1, "goalPose"]), "goals[1]: missing key 'goalPose'"),
    ("no nominal", _delete(["goals", 1, "goalPose", "nominal"]), "goals[1].goalPose: missing key 'nominal'"),
    ("no goal type", _delete(["goals", 0, "type"]), "goals[0]: missing key 'type'"),
    ("no collision", _set(["obstacles"], [{"ID": "a"}]), "obstacles[0]: missing key 'collision'"),
    ("no box size", _set(["obstacles"], [{"ID": "a", "collision": {"type": "box", "parameters": {"x": 1, "y": 1}}}]),
     "obstacles[0].collision.parameters: missing key 'z'"),
    ("no mesh file", _set(["obstacles"], [{"ID": "a", "collision": {"type": "mesh", "parameters": {}}}]),
     "obstacles[0].collision.parameters: missing key 'file'"),
    ("no base pose", _set(["constraints", 3], {"type": "basePlacement"}), "constraints[3]: missing key 'pose'"),
    ("no parts", _set(["constraints", 0], {"type": "joint"}), "constraints[0]: missing key 'parts'"),
    ("no frame parent", _set(["frames"], {"table": {"transformation": EYE}}), "frames.table: missing key 'parent'"),
    # unknown keys
    ("top key", _set(["extras"], 1), "extras: unknown key"),
    ("header key", _set(["header", "colour"], "red"), "header.colour: unknown key"),
    ("goal key", _set(["goals", 0, "speed"], 1), "goals[0].speed: unknown key"),
    ("pose key", _set(["goals", 0, "goalPose", "nominalParant"], "world"),
     "goals[0].goalPose.nominalParant: unknown key"),
    ("parameter", _set(["obstacles"], [{"ID": "a", "collision": _box(parameters={"x": 1, "y": 1, "z": 1, "w": 2})}]),
     "obstacles[0].collision.parameters.w: unknown key"),
    ("constraint key", _set(["constraints", 1, "strict"], True), "constraints[1].strict: unknown key"),
    # wrong types and shapes
    ("goals not a list", _set(["goals"], {"1": {}}), "goals: expected a list"),
    ("nominal 3x3", _set(["goals", 0, "goalPose", "nominal"], [[1, 0, 0], [0, 1, 0], [0, 0, 1]]),
     "goals[0].goalPose.nominal: expected a 4x4 pose"),
    ("nominal text", _set(["goals", 0, "goalPose", "nominal", 0, 3], "1"),
     "goals[0].goalPose.nominal: expected a 4x4 pose"),
    ("time step", _set(["header", "timeStepSize"], -0.01), "header.timeStepSize: expected a number > 0"),
    ("gravity", _set(["header", "gravity"], [0, -9.81]), "header.gravity: expected 3 numbers"),
    ("tolerance pair", _set(["goals", 0, "goalPose", "tolerance", 1], [0.1]),
     "goals[0].goalPose.tolerance[1]: expected [lo, hi]"),
    ("tolerance count", _set(["goals", 0, "goalPose", "tolerance"], [[0, 0.01]]),
     "goals[0].goalPose.tolerance: expected 2 [lo, hi] pairs"),
    ("frame count", _set(["goals", 0, "goalPose", "toleranceFrame"], ["world"]),
     "goals[0].goalPose.toleranceFrame: expected 2 frames"),
    ("part", _set(["constraints", 0, "parts"], ["q", "jerk"]), "constraints[0].parts[1]: expected one of q, dq, ddq, tau"),
    ("box size", _set(["obstacles"], [{"ID": "a", "collision": _box(parameters={"x": 1, "y": 0, "z": 1})}]),
     "obstacles[0].collision.parameters.y: expected a number > 0"),
    ("mesh scale", _set(["obstacles"], [{"ID": "a", "collision": {"type": "mesh", "parameters": {"file": "m.stl", "scale": [1, 2]}}}]),
     "obstacles[0].collision.parameters.scale: expected a number or 3 numbers"),
    ("task ID", _set(["header", "ID"], 7), "header.ID: expected a non-empty string"),
    # poses that are not rigid transforms
    ("scaled", _set(["goals", 1, "goalPose", "nominal"], [[2, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]),
     "goals[1].goalPose.nominal: expected an orthonormal rotation"),
    ("reflection", _set(["constraints", 3, "pose", "nominal"], [[-1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]),
     "constraints[3].pose.nominal: expected a rotation, got a reflection"),
    ("last row", _set(["goals", 0, "goalPose", "nominal", 3], [0, 0, 1, 1]),
     "goals[0].goalPose.nominal: expected the last row 0 0 0 1"),
    ("obstacle pose", _set(["obstacles"], [{"ID": "a", "collision": _box(pose=[[1, 1, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]])}]),
     "obstacles[0].collision.pose: expected an orthonormal rotation"),
    ("frame pose", _set(["frames"], {"t": {"parent": "world", "transformation": [[0, 0, 0, 0]] * 3 + [[0, 0, 0, 1]]}}),
     "frames.t.transformation: expected an orthonormal rotation"),
    # bounds
    ("inverted", _set(["goals", 0, "goalPose", "tolerance", 0], [0.02, 0.01]),
     "goals[0].goalPose.tolerance[0]: expected lo <= hi"),
    ("negative radius", _set(["goals", 0, "goalPose", "tolerance", 0], [-0.01, 0.01]),
     "goals[0].goalPose.tolerance[0]: expected bounds within [0, inf] for r_sph"),
    ("angle above pi", _set(["goals", 0, "goalPose", "tolerance", 1], [0, 4]),
     "goals[0].goalPose.tolerance[1]: expected bounds within [0, 3.14159] for Theta_R"),
    # references
    ("tolerance frame", _set(["goals", 0, "goalPose", "toleranceFrame"], ["nominal", "table"]),
     "goals[0].goalPose.toleranceFrame[1]: expected a frame (nominal, world)"),
    ("parent", _set(["goals", 0, "goalPose", "nominalParent"], "table"),
     "goals[0].goalPose.nominalParent: expected a frame of the task (world)"),
    ("frame cycle", _set(["frames"], {"a": {"parent": "b"}, "b": {"parent": "a"}}),
     "frames.a.parent: the frames a, b form a cycle"),
    ("frame parent", _set(["frames"], {"a": {"parent": "ceiling"}}), "frames.a.parent: no frame 'ceiling'"),
    ("reserved frame", _set(["frames"], {"world": {"parent": "world"}}), "frames.world: expected a frame name"),
    ("order", _append(["constraints"], {"type": "allGoalsFulfilledInOrder", "order": ["2", "7"]}),
     "constraints[4].order[1]: expected a goal ID of the task, got \"7\""),
    # duplicates
    ("goal ID", _set(["goals", 1, "ID"], "1"), "goals[1].ID: duplicate goal ID '1' (also goals[0])"),
    ("obstacle ID", _set(["obstacles"], [{"ID": "a", "collision": _box()}, {"ID": "a", "collision": _box()}]),
     "obstacles[1].ID: duplicate obstacle ID 'a'"),
    ("base twice", _append(["constraints"], {"type": "basePlacement", "pose": {"nominal": EYE}}),
     "constraints[4]: expected one base placement, got a second"),
]


@pytest.mark.parametrize("name,edit,message", CASES, ids=[c[0] for c in CASES])
def test_refusals_name_the_file_and_the_json_path(name, edit, message, tmp_path):
    path = tmp_path / "PTP_x.json"
    path.write_text(json.dumps(_with(PTP1, edit)))
    with pytest.raises(CobraTaskError) as exc:
        load_task(path)
    text = str(exc.value)
    assert "\n" not in text
    assert text.startswith(f"{path}: "), text
    assert message in text, text


@pytest.mark.parametrize("text,message", [
    ("{", ":1: expected JSON, got a syntax error"),
    ('{"header": {}, "header": {}}', "expected unique keys, got a duplicate key 'header'"),
    ("[]", "expected a JSON object, got []"),
    ("\udcff", "expected UTF-8 JSON text"),
])
def test_unreadable_files(text, message, tmp_path):
    path = tmp_path / "bad.json"
    path.write_bytes(text.encode("utf-8", "surrogateescape"))
    with pytest.raises(CobraTaskError, match=message.replace("[", r"\[").replace("]", r"\]")):
        load_task(path)


def test_missing_file_and_directory(tmp_path):
    with pytest.raises(CobraTaskError, match="no such file"):
        load_task(tmp_path / "none.json")
    (tmp_path / "d.json").mkdir()
    with pytest.raises(CobraTaskError, match="expected a file, got a directory"):
        load_task(tmp_path / "d.json")


def test_dropped_returnto_and_its_note(tmp_path):
    path = tmp_path / "r.json"
    path.write_text(json.dumps(_with(PTP1, _append(["goals"], {"ID": "back", "type": "returnTo",
                                                                "returnToGoal": "1"}))))
    t = load_task(path)
    assert len(t.points) == 2
    assert any("goals[2]: the 'returnTo' goal 'back' is dropped" in n for n in t.notes)


def test_the_command_line_exits_2_with_one_line(tmp_path, capsys):
    from modarm.cli import main

    path = tmp_path / "PTP_x.json"
    path.write_text(json.dumps(_with(PTP1, _append(["goals"], {"ID": "3", "type": "follow"}))))
    code = main(["design", str(path), "--quiet", "-o", str(tmp_path / "d.json")])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2
    assert len(err) == 1, err
    assert err[0].endswith(f"{path}: goals[2].type: 'follow' is not supported (a Cartesian path "
                           "to follow)"), err


def test_visual_geometry_is_checked_but_not_an_obstacle(tmp_path):
    d = _with(PTP1, _set(["obstacles"], [{"ID": "a", "collision": _box(),
                                          "visual": [_box(type="blob")]}]))
    path = tmp_path / "v.json"
    path.write_text(json.dumps(d))
    with pytest.raises(CobraTaskError, match=r"obstacles\[0\].visual\[0\].type"):
        load_task(path)


def test_mesh_obstacles_load_and_are_kept(tmp_path):
    t = load_task(sample_task_path("PTP_3"))
    assert [o.kind for o in t.obstacles] == ["mesh"]
    assert PTP3["obstacles"][0]["collision"][0]["parameters"]["scale"] == 0.001
