"""URDF of chains of module databases: yourdfpy and pinocchio compute the same tool pose and
the same pose of every module body as modarm (1e-9), read the database's effort and
velocity limits, prismatic joints included, and the bodies' masses; ``modarm export`` of a
module design writes it."""

from __future__ import annotations

import json
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest

from modarm.cli import main
from modarm.export.urdf import PLACEHOLDER_EFFORT, link_name, model_to_urdf
from modarm.kinematics.reference import fk_ref
from modarm.modules import compile_chain, parse_chain, read_db, sample_db_path

ROOT = Path(__file__).resolve().parents[2]

#: chains of both sample kits: IMPROV (two-joint modules) and the geometric primitives
#: (a prismatic joint, bent links)
CHAINS = [("IMPROV", "1 21 7 22 8 29 13"), ("IMPROV", "1 22 14 22 6 5 29 13"),
          ("geometric_primitive_modules", None)]


def _models():
    out = []
    for kit, text in CHAINS:
        db = read_db(sample_db_path(kit))
        if text is None:  # a random chain with the prismatic joint
            from modarm.modules import random_chain

            rng = np.random.default_rng(7)
            while True:
                chain = random_chain(db, rng, max_modules=8, min_dof=2, max_dof=4)
                m = compile_chain(chain, db)
                if m.dh.prismatic.any() and not m.dh.prismatic.all():
                    break
        else:
            chain = parse_chain(text, db)
        base = np.eye(4)
        base[:3, 3] = (0.2, -0.1, 0.05)
        out.append((kit, db, compile_chain(chain, db, base)))
    return out


MODELS = _models()
IDS = [f"{k}-{i}" for i, (k, _, _) in enumerate(MODELS)]


def _sample(model, rng, count=5):
    dh = model.dh
    return rng.uniform(dh.q_min, dh.q_max, (count, dh.n))


def _body_links(model):
    return [link_name(int(model.body_element[b]), model.chain[int(model.body_element[b])].module,
                      model.body_ids[b]) for b in range(len(model.body_ids))]


@pytest.mark.parametrize("kit,db,model", MODELS, ids=IDS)
def test_limits_and_bodies_in_the_xml(kit, db, model):
    root = ET.fromstring(model_to_urdf(model, db, name=kit))
    joints = {j.get("name"): j for j in root.findall("joint")}
    for i in range(model.dh.n):
        j = joints[f"joint_{i + 1}"]
        assert j.get("type") == ("prismatic" if model.dh.prismatic[i] else "revolute")
        lim = j.find("limit")
        assert float(lim.get("lower")) == model.dh.q_min[i]
        effort = model.peak_torque[i] if np.isfinite(model.peak_torque[i]) else PLACEHOLDER_EFFORT
        assert float(lim.get("effort")) == effort
    links = {link.get("name"): link for link in root.findall("link")}
    for name, b in zip(_body_links(model), range(len(model.body_ids))):
        # every body link has an inertial: the database's mass, 0 for a massless body
        mass = links[name].find("inertial/mass")
        assert float(mass.get("value")) == model.mass[b]
    if kit == "IMPROV":
        assert any(float(j.find("limit").get("effort")) != PLACEHOLDER_EFFORT
                   for j in joints.values() if j.find("limit") is not None)


@pytest.mark.parametrize("kit,db,model", MODELS, ids=IDS)
def test_yourdfpy_fk_of_tool_and_bodies(tmp_path, kit, db, model):
    yourdfpy = pytest.importorskip("yourdfpy")
    path = tmp_path / "robot.urdf"
    path.write_text(model_to_urdf(model, db, mesh_dir=tmp_path))
    robot = yourdfpy.URDF.load(str(path), load_meshes=False, build_collision_scene_graph=False,
                               load_collision_meshes=False)
    names = _body_links(model)
    for q in _sample(model, np.random.default_rng(3)):
        robot.update_cfg(q)
        np.testing.assert_allclose(robot.get_transform("tool", "world"), fk_ref(model.dh, q),
                                   atol=1e-9)
        poses = model.body_poses(q)
        for name, T in zip(names, poses):
            np.testing.assert_allclose(robot.get_transform(name, "world"), T, atol=1e-9)


@pytest.mark.parametrize("kit,db,model", MODELS, ids=IDS)
def test_pinocchio_fk_and_mass(kit, db, model):
    pin = pytest.importorskip("pinocchio")
    pm = pin.buildModelFromXML(model_to_urdf(model, db))
    assert pm.nq == pm.nv == model.dh.n
    data = pm.createData()
    names = _body_links(model)
    for q in _sample(model, np.random.default_rng(4)):
        pin.forwardKinematics(pm, data, q)
        pin.updateFramePlacements(pm, data)
        np.testing.assert_allclose(data.oMf[pm.getFrameId("tool")].homogeneous,
                                   fk_ref(model.dh, q), atol=1e-9)
        for name, T in zip(names, model.body_poses(q)):
            np.testing.assert_allclose(data.oMf[pm.getFrameId(name)].homogeneous, T, atol=1e-9)
    # the bodies that move (frame >= 1) are pinocchio's mass; those fixed to the world (the
    # base module's) go to its universe joint
    moving = model.body_frame >= 1
    assert pin.computeTotalMass(pm) == pytest.approx(float(model.mass[moving].sum()), abs=1e-12)
    assert pm.inertias[0].mass == pytest.approx(float(model.mass[~moving].sum()), abs=1e-12)
    np.testing.assert_allclose(pm.velocityLimit, np.where(np.isfinite(model.velocity),
                                                          model.velocity, 1.0))


def test_export_of_a_module_design(tmp_path, capsys):
    """``modarm design`` over IMPROV, then ``modarm export --urdf``: one link per module
    body, and the URDF's tool pose at the design's posture is the task point."""
    task = ROOT / "examples" / "improv-task.toml"
    design = tmp_path / "d.json"
    assert main(["design", str(task), "--seed", "1", "-o", str(design), "--quiet"]) == 0
    urdf = tmp_path / "robot.urdf"
    assert main(["export", str(design), "--urdf", str(urdf)]) == 0
    doc = json.loads(design.read_text())
    from modarm.robot import load_robot

    robot = load_robot(design)
    n_bodies = len(robot.model.body_ids)
    assert f"{n_bodies} module bodies" in capsys.readouterr().out
    root = ET.parse(urdf).getroot()
    links = [link.get("name") for link in root.findall("link")]
    dh_links = {"world", "tool"} | {f"frame_{i}" for i in range(robot.chain.n + 1)} | {
        f"link_{i + 1}" for i in range(robot.chain.n)}
    assert sorted(set(links) - dh_links) == sorted(_body_links(robot.model))
    assert len(links) == len(dh_links) + n_bodies
    pin = pytest.importorskip("pinocchio")
    pm = pin.buildModelFromXML(urdf.read_text())
    data = pm.createData()
    q = robot.posture(1)
    pin.forwardKinematics(pm, data, q)
    pin.updateFramePlacements(pm, data)
    import tomllib

    point = tomllib.loads(task.read_text())["points"][0]
    tool = data.oMf[pm.getFrameId("tool")].homogeneous
    np.testing.assert_allclose(tool[:3, 3], point["position"], atol=1e-3)
    assert doc["postures"][0]["joints"][0][0] >= 1  # the first joint is past the base
