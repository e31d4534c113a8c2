"""CoBRA/timor module databases: both sample sets load, write/read round trips are exact,
and every kind of bad input gives one line naming the file and the JSON path."""

import copy
import json
import math

import numpy as np
import pytest
from kit_data import GEOMETRIC, IMPROV, SETS, random_db_json, write_json

from modarm.errors import ModarmError
from modarm.modules import ModuleDBError, db_from_json, db_to_json, read_db, write_db
from modarm.modules.model import Body, Connector, Module, ModuleHeader


def test_geometric_primitive_modules_load():
    db = read_db(GEOMETRIC)
    raw = json.loads(GEOMETRIC.read_text())
    assert db.ids == tuple(m["header"]["ID"] for m in raw["modules"])
    assert len(db) == 10
    assert [m.id for m in db.bases] == ["base"] and [m.id for m in db.end_effectors] == ["eef"]
    j1 = db["J1"].joints[0]
    assert (j1.type, j1.parent, j1.child) == ("prismatic", "J1_proximal", "J1_distal")
    assert (j1.q_min, j1.q_max) == (0.0, 0.06) and math.isinf(j1.velocity)
    np.testing.assert_array_equal(j1.pose_parent, raw["modules"][0]["joints"][0]["poseParent"])
    j2 = db["J2"].joints[0]
    assert (j2.q_min, j2.q_max, j2.peak_torque, j2.velocity) == (-math.pi, math.pi, 1000.0, 10.0)
    prox = db["J2"].body("J2_proximal")
    assert [g.type for g in prox.collision] == ["cylinder", "sphere"]
    assert prox.collision[0].size == (0.04, 0.15)
    c = db["i_30"].connector("8-1")
    assert (c.gender, c.type, c.size, c.symmetry) == ("m", "default", (0.08,), 1)
    assert db["eef"].connector("end-effector").type == "eef"


def test_improv_loads_with_meshes_and_two_joint_modules():
    db = read_db(IMPROV)
    assert len(db) == 16
    assert [m.id for m in db.bases] == ["1"]
    assert sorted(m.id for m in db.end_effectors) == ["101", "12", "13", "16"]
    assert [m.id for m in db if m.dof == 2] == ["21", "22", "23", "29"]
    j = db["21"].joints[0]
    assert (j.gear_ratio, j.motor_inertia, j.friction_coulomb, j.friction_viscous) == \
        (160.0, 5.23e-05, 7.14, 15.68)
    assert (j.q_min, j.q_max, j.peak_torque, j.velocity, j.acceleration) == \
        (-2.9671, 2.9671, 75.504, 1.2566, 2.618)
    b = db["14"].body("14")
    assert b.mass == 1.62 and b.r_com.tolist() == [0.0, -0.175, 0.0132]
    (mesh,) = b.collision
    assert mesh.type == "mesh" and mesh.file == "STLfiles/convexDecompose/L8.stl.wrl"
    assert mesh.exists and mesh.path.endswith("IMPROV/STLfiles/convexDecompose/L8.stl.wrl")
    # the full visual STLs are not shipped: listed, but loading does not stop
    missing = db.missing_files()
    assert len(missing) == 6 and all(p.endswith(".stl") and "convexDecompose" not in p
                                     for p in missing)
    assert dict(db.extra) == {"ignore_collisions": '"rigid_via_joint"'}


@pytest.mark.parametrize("name", sorted(SETS))
def test_sample_sets_round_trip_exactly(name, tmp_path):
    db = read_db(SETS[name])
    out = write_db(db, tmp_path / name / "modules.json")
    back = read_db(out)
    assert back == db
    # written again, the text is the same (nothing drifts)
    again = write_db(back, tmp_path / "again.json")
    assert again.read_text() == out.read_text()
    # and the written file keeps every number of the original
    raw = json.loads(SETS[name].read_text())
    new = json.loads(out.read_text())
    for m0, m1 in zip(raw["modules"], new["modules"]):
        assert m0["header"] == m1["header"]
        for b0, b1 in zip(m0["bodies"], m1["bodies"]):
            assert b0["connectors"] == b1["connectors"]
            assert b0.get("collision", []) == b1["collision"]


@pytest.mark.parametrize("seed", range(25))
def test_random_dbs_round_trip_exactly(seed, tmp_path):
    rng = np.random.default_rng(seed)
    data = random_db_json(rng)
    table = {"t1": int(rng.integers(1, 5)), "t2": int(rng.integers(1, 5))}
    path = write_json(tmp_path / "in" / "modules.json", data)
    db = read_db(path, symmetry=table)
    assert db["base"].connector("out").symmetry == table["t1"]
    out = write_db(db, tmp_path / "out" / "modules.json")
    back = read_db(out, symmetry=dict(db.symmetry))
    assert back == db
    # a different symmetry table is a different DB
    other = {k: v + 1 for k, v in table.items()}
    assert read_db(out, symmetry=other) != db


def test_equality_sees_every_number(tmp_path):
    data = random_db_json(np.random.default_rng(3))
    a = db_from_json(data)
    for mutate in (lambda d: d["modules"][2]["bodies"][0].__setitem__("mass", 1.25),
                   lambda d: d["modules"][0]["bodies"][0]["connectors"][1]["pose"][0]
                   .__setitem__(3, 0.123),
                   lambda d: d["modules"][2]["joints"][0]["limits"].__setitem__("velocity", 9.0),
                   lambda d: d["modules"][1]["header"].__setitem__("cost", 7.5)):
        d = copy.deepcopy(data)
        mutate(d)
        assert db_from_json(d) != a
    assert db_from_json(copy.deepcopy(data)) == a


def test_symmetry_that_cobra_cannot_hold_is_refused(tmp_path):
    body = Body("b", connectors=(Connector("world", np.diag([1, -1, -1, 1.0]), "f", "base"),
                                 Connector("out", np.eye(4), "m", "x", symmetry=4)))
    from modarm.modules import ModuleDB

    db = ModuleDB((Module(ModuleHeader("base"), (body,)),))
    with pytest.raises(ModuleDBError, match=r"modules\[0\]\.bodies\[0\]\.connectors\[1\]: "
                                            r"connector 'out' has 4 mounting orientations"):
        db_to_json(db)
    # as a per-type table it can be written and read back
    db2 = db.replace(symmetry=(("x", 4),))
    path = write_db(db2, tmp_path / "m.json")
    assert read_db(path, symmetry={"x": 4}, require_chain=False) == db2


# -- bad input: one line, the file and the JSON path --------------------------------------
def _geo():
    return json.loads(GEOMETRIC.read_text())


def _cases():
    """(name, mutation of the geometric set's JSON, expected message after 'modules.json: ')."""
    def setp(*path_value):
        *path, value = path_value

        def f(d):
            x = d
            for k in path[:-1]:
                x = x[k]
            x[path[-1]] = value
        return f

    def delete(*path):
        def f(d):
            x = d
            for k in path[:-1]:
                x = x[k]
            del x[path[-1]]
        return f

    nonortho = [[1.0, 0.1, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]
    return [
        ("dangling body", setp("modules", 1, "joints", 0, "parent", "b7"),
         "modules[1].joints[0].parent: no body 'b7'"),
        ("non-orthonormal pose", setp("modules", 4, "bodies", 0, "connectors", 1, "pose", nonortho),
         ("modules[4].bodies[0].connectors[1].pose: expected an orthonormal rotation (to 1e-06), "
         "got |R^T R - I| = 0.1")),
        ("reflection", setp("modules", 1, "joints", 0, "poseChild",
                            [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, -1, 0], [0, 0, 0, 1]]),
         "modules[1].joints[0].poseChild: expected a rotation, got a reflection (determinant -1)"),
        ("last row", setp("modules", 1, "joints", 0, "poseParent",
                          [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 1, 1]]),
         "modules[1].joints[0].poseParent: expected the last row 0 0 0 1, got [0.0, 0.0, 1.0, 1.0]"),
        ("pose shape", setp("modules", 1, "bodies", 0, "connectors", 0, "pose",
                            [[1, 0, 0], [0, 1, 0], [0, 0, 1]]),
         "modules[1].bodies[0].connectors[0].pose: expected a 4x4 matrix, got shape (3, 3)"),
        ("inverted limits", setp("modules", 0, "joints", 0, "limits", "positionLower", 0.1),
         "modules[0].joints[0].limits: expected positionLower <= positionUpper, got 0.1 > 0.06"),
        ("negative velocity", setp("modules", 1, "joints", 0, "limits", "velocity", -1),
         "modules[1].joints[0].limits.velocity: expected a number >= 0, got -1"),
        ("duplicate module", setp("modules", 5, "header", "ID", "i_15"),
         "modules[5].header.ID: duplicate module ID 'i_15' (also modules[4])"),
        ("duplicate body", setp("modules", 1, "bodies", 1, "ID", "J2_distal"),
         "modules[1].bodies[1].ID: duplicate body ID 'J2_distal' in this module"),
        ("duplicate connector", setp("modules", 4, "bodies", 0, "connectors", 1, "ID", "8-0"),
         "modules[4].bodies[0].connectors[1].ID: duplicate connector ID '8-0' in this module"),
        ("duplicate joint", lambda d: d["modules"][1]["joints"].append(
            dict(d["modules"][1]["joints"][0])),
         "modules[1].joints[1].ID: duplicate joint ID 'Revolute' in this module"),
        ("loop", lambda d: d["modules"][1]["joints"].append(
            {**d["modules"][1]["joints"][0], "ID": "again"}),
         "modules[1].joints[1]: joint 'again' closes a loop: modules are trees of bodies"),
        ("unjoined body", lambda d: d["modules"][1].__setitem__("joints", []),
         "modules[1].joints: body 'J2_proximal' is not joined to body 'J2_distal' by joints"),
        ("unknown joint type", setp("modules", 1, "joints", 0, "type", "helical"),
         "modules[1].joints[0].type: expected revolute, prismatic or fixed, got \"helical\""),
        ("unknown geometry", setp("modules", 1, "bodies", 0, "collision", 0, "type", "cone"),
         ("modules[1].bodies[0].collision[0].type: expected one of box, cylinder, sphere, capsule, "
         "mesh, empty, got \"cone\"")),
        ("geometry parameter", setp("modules", 1, "bodies", 0, "collision", 0, "parameters",
                                    {"r": 0.04}),
         "modules[1].bodies[0].collision[0].parameters: missing key 'z'"),
        ("zero radius", setp("modules", 1, "bodies", 0, "collision", 0, "parameters", "r", 0),
         "modules[1].bodies[0].collision[0].parameters.r: expected a number > 0, got 0"),
        ("mass type", setp("modules", 1, "bodies", 0, "mass", "heavy"),
         "modules[1].bodies[0].mass: expected a number, got \"heavy\""),
        ("mass bool", setp("modules", 1, "bodies", 0, "mass", True),
         "modules[1].bodies[0].mass: expected a number, got true"),
        ("inertia shape", setp("modules", 1, "bodies", 0, "inertia", [1, 2, 3]),
         "modules[1].bodies[0].inertia: expected a 3x3 matrix, got shape (3,)"),
        ("r_com nan", setp("modules", 1, "bodies", 0, "r_com", [0, float("nan"), 0]),
         "modules[1].bodies[0].r_com: expected finite numbers, got [0, NaN, 0]"),
        ("gender", setp("modules", 1, "bodies", 0, "connectors", 0, "gender", "x"),
         "modules[1].bodies[0].connectors[0].gender: expected m, f or h, got \"x\""),
        ("size type", setp("modules", 1, "bodies", 0, "connectors", 0, "size", "big"),
         "modules[1].bodies[0].connectors[0].size: expected a list of numbers, got \"big\""),
        ("ID type", setp("modules", 1, "bodies", 0, "ID", 7),
         "modules[1].bodies[0].ID: expected a non-empty string ID, got 7"),
        ("missing key", delete("modules", 1, "joints", 0, "poseChild"),
         "modules[1].joints[0]: missing key 'poseChild'"),
        ("missing header ID", delete("modules", 2, "header", "ID"),
         "modules[2].header: missing key 'ID'"),
        ("unknown key", lambda d: d["modules"][1]["joints"][0]["limits"].__setitem__(
            "positionlower", 0.0),
         ("modules[1].joints[0].limits.positionlower: unknown key (expected one of acceleration, "
         "peakTorque, positionLower, positionUpper, velocity)")),
        ("bodies not a list", setp("modules", 1, "bodies", {"ID": "x"}),
         "modules[1].bodies: expected a list, got {\"ID\": \"x\"}"),
        ("no modules", lambda d: d.__setitem__("modules", []),
         "modules: expected at least one module, got none"),
        ("no end effector", lambda d: d["modules"].pop(3),
         ("modules: no chain can be assembled: no end effector (a module with a connector of "
         "type 'eef')")),
        ("no chain", setp("modules", 3, "bodies", 0, "connectors", 1, "size", [0.05]),
         ("modules: no chain with a joint can be assembled: no sequence of modules joins a base "
         "(out connectors default/m) to an end effector (in connectors default/f) through a joint")),
    ]


@pytest.mark.parametrize("name,mutate,message", _cases(), ids=[c[0] for c in _cases()])
def test_bad_input_is_one_line_with_file_and_json_path(name, mutate, message, tmp_path,
                                                       monkeypatch):
    data = _geo()
    mutate(data)
    (tmp_path / "modules.json").write_text(json.dumps(data))
    monkeypatch.chdir(tmp_path)
    with pytest.raises(ModuleDBError) as e:
        read_db("modules.json")
    assert str(e.value) == f"modules.json: {message}"
    assert "\n" not in str(e.value)
    assert isinstance(e.value, ModarmError)


def test_file_level_errors(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    with pytest.raises(ModuleDBError, match=r"^nope.json: cannot read the file \(No such file"):
        read_db("nope.json")
    (tmp_path / "syntax.json").write_text('{"modules": [\n  {"header": }\n]}')
    with pytest.raises(ModuleDBError, match=r"^syntax.json:2: expected JSON, got a syntax error"):
        read_db("syntax.json")
    (tmp_path / "dup.json").write_text('{"modules": [], "modules": []}')
    with pytest.raises(ModuleDBError, match=r"^dup.json: expected unique keys, got a duplicate "
                                            r"key 'modules' in a JSON object$"):
        read_db("dup.json")
    (tmp_path / "list.json").write_text("[1, 2]")
    with pytest.raises(ModuleDBError, match=r'^list.json: expected a JSON object \{"modules": '):
        read_db("list.json")
    (tmp_path / "bin.json").write_bytes(b"\xff\xfe\x00garbage")
    with pytest.raises(ModuleDBError, match=r"^bin.json: expected UTF-8 JSON text"):
        read_db("bin.json")
    with pytest.raises(ModuleDBError, match=r"symmetry\['default'\]: expected an integer R >= 1"):
        read_db(GEOMETRIC, symmetry={"default": 0})


def test_mutated_sample_json_only_ever_raises_module_db_error():
    """Hypothesis: replace any value of the sample set by another JSON value; the reader
    either accepts the result or raises ModuleDBError, never anything else."""
    hypothesis = pytest.importorskip("hypothesis")
    st = hypothesis.strategies
    base = _geo()
    paths = []

    def collect(x, p):
        paths.append(p)
        if isinstance(x, dict):
            for k, v in x.items():
                collect(v, p + (k,))
        elif isinstance(x, list):
            for i, v in enumerate(x):
                collect(v, p + (i,))

    collect(base, ())
    values = st.recursive(st.none() | st.booleans() | st.integers(-3, 3)
                          | st.floats(allow_nan=True) | st.text(max_size=4),
                          lambda c: st.lists(c, max_size=4) | st.dictionaries(
                              st.text(max_size=4), c, max_size=3), max_leaves=8)

    @hypothesis.settings(max_examples=300, deadline=None, derandomize=True)
    @hypothesis.given(st.sampled_from(paths[1:]), values)
    def check(path, value):
        d = copy.deepcopy(base)
        x = d
        for k in path[:-1]:
            x = x[k]
        x[path[-1]] = value
        try:
            db_from_json(d, source="m.json", require_chain=True)
        except ModuleDBError as e:
            assert str(e).startswith("m.json") and "\n" not in str(e)

    check()
