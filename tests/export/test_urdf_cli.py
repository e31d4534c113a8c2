"""``modarm export RESULT --urdf``: design and robot files to URDF, skeleton visuals that
follow the module skeleton (DESIGN.md module model; paper Table 1 assembly), bad files as
one-line errors with exit status 2."""

from __future__ import annotations

import json
import xml.etree.ElementTree as ET

import numpy as np
import pytest

from modarm.assembly import module_skeleton, parse_assembly, skeleton_anchors, to_dh
from modarm.cli import main
from modarm.export.results import (
    chain_from_dict,
    chain_to_dict,
    write_json_atomic,
)
from modarm.export.urdf import chain_to_urdf, matrix_from_rpy
from modarm.kinematics.reference import fk_frames_ref, fk_ref
from modarm.task import load_task

TABLE1 = "10/4/1 14/4/3 3/3/0 12/6/3 14/0/W"  # the paper's Table 1 (Sec. 2.4)


@pytest.fixture(scope="module")
def task(request):
    return load_task(request.path.parents[1] / "data" / "paper-fig4.task")


@pytest.fixture
def design_file(tmp_path, task):
    asm = parse_assembly(TABLE1)
    chain = to_dh(asm, task.catalog, task.options.world_T_base)
    doc = {"schema": "modarm.design/1", "success": True, "penalty": 0.0,
           "inputs": {"task": str(task.source)}, "assembly": asm.to_json(),
           **chain_to_dict(chain),
           "postures": [{"point": 1, "theta_deg": [0.0] * 7}]}
    return write_json_atomic(tmp_path / "design.json", doc)


def _visual_segments(urdf: str, frames: np.ndarray) -> dict[int, np.ndarray]:
    """World endpoints (2, 3) of every cylinder visual, by skeleton segment number."""
    root = ET.fromstring(urdf)
    out = {}
    for link in root.findall("link"):
        name = link.get("name")
        for vis in link.findall("visual"):
            assert name.startswith("frame_")
            F = frames[int(name.split("_")[1])]
            o = vis.find("origin")
            T = np.eye(4)
            T[:3, :3] = matrix_from_rpy(*map(float, o.get("rpy").split()))
            T[:3, 3] = list(map(float, o.get("xyz").split()))
            half = 0.5 * float(vis.find("geometry/cylinder").get("length"))
            ends = [(F @ T @ np.array([0, 0, s * half, 1.0]))[:3] for s in (-1, 1)]
            out[int(vis.get("name").split("_")[1])] = np.array(ends)
    return out


@pytest.mark.parametrize("text", [TABLE1, "3/2/0 0/5/2 7/1/3 2/7/1 0/3/W",
                                  "15/1/1 0/0/0 4/6/2 9/2/3 1/7/W"])
def test_skeleton_visuals_follow_the_module_skeleton(task, text):
    """Every non-zero skeleton segment (Table 1's design and assemblies with every joint
    type, zero-length links included) is one cylinder, and at random postures its ends are
    the module skeleton's points (module model, not D-H)."""
    asm = parse_assembly(text)
    chain = to_dh(asm, task.catalog, task.options.world_T_base)
    anchors = skeleton_anchors(asm, task.catalog, task.options.world_T_base, chain=chain)
    urdf = chain_to_urdf(chain, skeleton=anchors, radius=0.04)
    rng = np.random.default_rng(7)
    for q in rng.uniform(chain.q_min, chain.q_max, (5, chain.n)):
        pts = module_skeleton(asm, task.catalog, q, task.options.world_T_base)
        segs = _visual_segments(urdf, fk_frames_ref(chain, q))
        nonzero = [k for k in range(len(pts) - 1) if np.linalg.norm(pts[k + 1] - pts[k]) > 1e-9]
        assert sorted(segs) == nonzero
        for k, ends in segs.items():
            np.testing.assert_allclose(ends, pts[k:k + 2], atol=1e-9)


def test_skeleton_urdf_loads_in_yourdfpy(tmp_path, task):
    yourdfpy = pytest.importorskip("yourdfpy")
    asm = parse_assembly(TABLE1)
    chain = to_dh(asm, task.catalog)
    path = tmp_path / "r.urdf"
    path.write_text(chain_to_urdf(chain, skeleton=skeleton_anchors(asm, task.catalog)))
    robot = yourdfpy.URDF.load(str(path))
    assert robot.validate()
    q = np.radians([10, -20, 30, 40, -50, 60, 70])
    robot.update_cfg(q)
    np.testing.assert_allclose(robot.get_transform("tool", "world"), fk_ref(chain, q),
                               atol=1e-12)


def test_export_design_cli(tmp_path, design_file, task, capsys):
    """A design file with its task found: the URDF is named after the file, has the 7
    revolute joints, and one cylinder per non-zero segment of the module skeleton, whose
    ends at the design's zero posture are the skeleton's points (module model)."""
    out = tmp_path / "robot.urdf"
    assert main(["export", str(design_file), "--urdf", str(out)]) == 0
    assert "skeleton visuals" in capsys.readouterr().out
    chain = chain_from_dict(json.loads(design_file.read_text()))
    root = ET.fromstring(out.read_text())
    assert root.get("name") == "design"
    assert [j.get("name") for j in root.findall("joint") if j.get("type") == "revolute"] \
        == [f"joint_{i}" for i in range(1, 8)]
    q = np.zeros(7)
    pts = module_skeleton(parse_assembly(TABLE1), task.catalog, q, task.options.world_T_base)
    nonzero = [k for k in range(len(pts) - 1) if np.linalg.norm(pts[k + 1] - pts[k]) > 1e-9]
    # Table 1: each link one segment; joint type 1: d, l1 + l2; type 3: l1, d, l2; type 0
    # (l1 = 0): d + l2; the wrist: l1, l2 -> 3 + 4 + 2 + 4 + 3 = 16
    assert len(root.findall("link/visual")) == len(nonzero) == 16
    segs = _visual_segments(out.read_text(), fk_frames_ref(chain, q))
    assert sorted(segs) == nonzero
    for k, ends in segs.items():
        np.testing.assert_allclose(ends, pts[k:k + 2], atol=1e-9)


def test_export_robot_file_without_assembly(tmp_path, capsys, task):
    """A robot file without an assembly: kinematics only (no visual), its joints and limits,
    and a note on stderr saying why."""
    chain = to_dh(parse_assembly(TABLE1), task.catalog)
    robot = write_json_atomic(tmp_path / "arm.json",
                              {"schema": "modarm.robot/1", **chain_to_dict(chain)})
    out = tmp_path / "arm.urdf"
    assert main(["export", str(robot), "--urdf", str(out), "--name", "arm"]) == 0
    captured = capsys.readouterr()
    assert "no skeleton visuals (no assembly" in captured.err
    root = ET.fromstring(out.read_text())
    assert root.get("name") == "arm" and root.findall("link/visual") == []
    moving = [j for j in root.findall("joint") if j.get("type") != "fixed"]
    assert [j.get("name") for j in moving] == [f"joint_{i}" for i in range(1, 8)]
    lower = [float(j.find("limit").get("lower")) for j in moving]
    np.testing.assert_allclose(lower, chain.q_min, rtol=0, atol=1e-15)


@pytest.mark.parametrize("content,fragment", [
    ('{"schema": "modarm.ftws/1"}', "schema: expected"),
    ("{not json", "expected JSON"),
    ('{"schema": "modarm.robot/1", "dh": {"rows": []}}', "non-empty list 'rows'"),
])
def test_export_bad_file_is_one_line_exit_2(tmp_path, capsys, content, fragment):
    bad = tmp_path / "bad.json"
    bad.write_text(content)
    assert main(["export", str(bad), "--urdf", str(tmp_path / "x.urdf")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and fragment in err and err.startswith("modarm export:")
    assert not (tmp_path / "x.urdf").exists()


def test_export_missing_file(tmp_path, capsys):
    assert main(["export", str(tmp_path / "nope.json"), "--urdf", str(tmp_path / "x.urdf")]) == 2
    assert "cannot read" in capsys.readouterr().err


def test_skeleton_visuals_in_pinocchio(task):
    """pinocchio reads the cylinders (coal geometry) and, after its own forward kinematics,
    places each one on a module skeleton segment: centre at the midpoint, axis along it,
    length equal to it."""
    pin = pytest.importorskip("pinocchio")
    asm = parse_assembly(TABLE1)
    chain = to_dh(asm, task.catalog)
    urdf = chain_to_urdf(chain, skeleton=skeleton_anchors(asm, task.catalog), radius=0.05)
    model = pin.buildModelFromXML(urdf)
    geom = pin.buildGeomFromUrdfString(model, urdf, pin.GeometryType.VISUAL)
    data, gdata = model.createData(), pin.GeometryData(geom)
    q = np.radians([25.0, -40.0, 75.0, 30.0, -60.0, 110.0, -200.0])
    pin.forwardKinematics(model, data, q)
    pin.updateGeometryPlacements(model, data, geom, gdata)
    pts = module_skeleton(asm, task.catalog, q)
    segs = [(pts[k], pts[k + 1]) for k in range(len(pts) - 1)
            if np.linalg.norm(pts[k + 1] - pts[k]) > 1e-9]
    assert geom.ngeoms == len(segs)
    unmatched = list(range(len(segs)))
    for obj, placement in zip(geom.geometryObjects, gdata.oMg):
        assert obj.geometry.radius == pytest.approx(0.05)
        for k in unmatched:
            p0, p1 = segs[k]
            if np.allclose(placement.translation, 0.5 * (p0 + p1), atol=1e-9):
                u = (p1 - p0) / np.linalg.norm(p1 - p0)
                assert abs(placement.rotation[:, 2] @ u) == pytest.approx(1.0, abs=1e-12)
                assert 2 * obj.geometry.halfLength == pytest.approx(np.linalg.norm(p1 - p0))
                unmatched.remove(k)
                break
        else:
            raise AssertionError(f"{obj.name} is on no skeleton segment")
    assert not unmatched
