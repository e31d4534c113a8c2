"""URDF export in MuJoCo: ``mujoco.MjModel.from_xml_path`` loads what ``modarm export`` and
:func:`write_urdf` write (the paper's Table 1 design, plain D-H chains and robot files, module
designs of IMPROV and the geometric primitives, meshes included), MuJoCo reads the joints
and limits modarm wrote, and its forward kinematics (``mj_kinematics``) of every D-H frame,
joint body, module body and the tool equals modarm's (1e-9). Every inertial in the files is
physically valid, the placeholders are marked as such, and MuJoCo's masses are the files'.

Needs ``mujoco`` (``pip install 'modarm[mujoco]'``); skipped without it, as the pinocchio
and yourdfpy tests beside it are without theirs.
"""

from __future__ import annotations

import json
import xml.etree.ElementTree as ET
import zlib
from pathlib import Path

import numpy as np
import pytest
from test_urdf import CHAINS, IDS, sample_q, table2_chain
from test_urdf_modules import IDS as MODEL_IDS
from test_urdf_modules import MODELS

from modarm.cli import main
from modarm.export.results import chain_to_dict, write_json_atomic
from modarm.export.urdf import (
    PLACEHOLDER_INERTIA,
    PLACEHOLDER_MASS,
    link_name,
    mesh_folder,
    model_bodies,
    readable_meshes,
    valid_inertia,
    write_urdf,
)
from modarm.geometry.mesh import read_stl, read_wrl
from modarm.kinematics.reference import fk_frames_ref, fk_ref

TABLE1 = "10/4/1 14/4/3 3/3/0 12/6/3 14/0/W"  # the paper's Table 1 (Sec. 2.4)


def _mujoco():
    return pytest.importorskip("mujoco")


def _load(path):
    mujoco = _mujoco()
    model = mujoco.MjModel.from_xml_path(str(path))
    return mujoco, model, mujoco.MjData(model)


def _rz(q):
    T = np.eye(4)
    T[:2, :2] = [[np.cos(q), -np.sin(q)], [np.sin(q), np.cos(q)]]
    return T


def _tz(z):
    T = np.eye(4)
    T[2, 3] = z
    return T


def _expected_poses(chain, q):
    """Oracle poses (reference FK, not the exporter's code) of every D-H link by name:
    ``frame_i`` is D-H frame i, ``link_i`` is frame i-1 moved by joint i alone, ``tool``."""
    F = fk_frames_ref(chain, q)
    qf = chain.full_q(q)
    out = {f"frame_{i}": F[i] for i in range(chain.n + 1)}
    for i in range(chain.n):
        move = _tz(qf[i]) if chain.prismatic[i] else _rz(qf[i])
        out[f"link_{i + 1}"] = F[i] @ move
    out["tool"] = fk_ref(chain, q)
    return out


def _mj_pose(mujoco, model, data, name):
    bid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, name)
    assert bid >= 0, f"no MuJoCo body {name!r}"
    T = np.eye(4)
    T[:3, :3] = data.xmat[bid].reshape(3, 3)
    T[:3, 3] = data.xpos[bid]
    return T


def _set_q(mujoco, model, data, chain, q):
    """MuJoCo's qpos from the free joint values (its order need not be the chain's)."""
    data.qpos[:] = 0.0
    for k, i in enumerate(chain.free):
        jid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, f"joint_{i + 1}")
        data.qpos[model.jnt_qposadr[jid]] = q[k]
    mujoco.mj_kinematics(model, data)


def _check_joints(mujoco, model, chain):
    """MuJoCo's joints are the chain's free joints, hinge or slide, limited exactly where
    modarm's limits are finite, with modarm's limits (an unlimited slide: the stroke)."""
    assert model.njnt == model.nq == chain.dof
    for i in chain.free:
        jid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, f"joint_{i + 1}")
        assert jid >= 0
        want = mujoco.mjtJoint.mjJNT_SLIDE if chain.prismatic[i] else mujoco.mjtJoint.mjJNT_HINGE
        assert model.jnt_type[jid] == want
        lo, hi = chain.q_min[i], chain.q_max[i]
        finite = np.isfinite(lo) and np.isfinite(hi)
        if chain.prismatic[i] and not finite:
            from modarm.export.urdf import UNLIMITED_STROKE

            lo, hi, finite = (lo if np.isfinite(lo) else -UNLIMITED_STROKE,
                              hi if np.isfinite(hi) else UNLIMITED_STROKE, True)
        assert bool(model.jnt_limited[jid]) == finite
        if finite:  # MuJoCo's number parser may miss the written value's last bit
            np.testing.assert_allclose(model.jnt_range[jid], (lo, hi), rtol=4e-16, atol=0)
        np.testing.assert_allclose(model.jnt_axis[jid], [0, 0, 1], atol=0)


def _postures(chain, rng, count=6):
    """Random postures within the limits, and the limits themselves where finite."""
    q = list(sample_q(chain, rng, count))
    lo, hi = chain.free_q_min, chain.free_q_max
    if np.isfinite(lo).any():
        q.append(np.where(np.isfinite(lo), lo, 0.0))
        q.append(np.where(np.isfinite(hi), hi, 0.0))
    return q


def _check_fk(path, chain, body_poses=None, names=(), seed=0):
    mujoco, model, data = _load(path)
    _check_joints(mujoco, model, chain)
    for q in _postures(chain, np.random.default_rng(seed)):
        _set_q(mujoco, model, data, chain, q)
        for name, T in _expected_poses(chain, q).items():
            np.testing.assert_allclose(_mj_pose(mujoco, model, data, name), T, atol=1e-9,
                                       err_msg=name)
        if body_poses is not None:
            for name, T in zip(names, body_poses(q)):
                np.testing.assert_allclose(_mj_pose(mujoco, model, data, name), T, atol=1e-9,
                                           err_msg=name)
    return mujoco, model


def _comment_tree(path):
    parser = ET.XMLParser(target=ET.TreeBuilder(insert_comments=True))
    return ET.parse(str(path), parser=parser).getroot()


def _inertials(root):
    """{link name: (mass, principal moments, comment texts in the link)}."""
    out = {}
    for link in root.findall("link"):
        comments = [c.text for c in link if c.tag is ET.Comment]
        inertial = link.find("inertial")
        if inertial is None:
            out[link.get("name")] = (None, None, comments)
            continue
        mass = float(inertial.find("mass").get("value"))
        a = {k: float(v) for k, v in inertial.find("inertia").attrib.items()}
        inertia = np.array([[a["ixx"], a["ixy"], a["ixz"]], [a["ixy"], a["iyy"], a["iyz"]],
                            [a["ixz"], a["iyz"], a["izz"]]])
        out[link.get("name")] = (mass, np.linalg.eigvalsh(inertia), comments)
    return out


def _check_inertials(path, chain, known=()):
    """Every link but the world has an inertial; each is physically valid (moments >= 0,
    triangle inequality); a mass is either a body's (``known``: name -> mass), the marked
    placeholder on a joint body, or 0; and every free joint's rigid group has a mass."""
    links = _inertials(_comment_tree(path))
    known = dict(known)
    assert links.pop("world")[0] is None
    for name, (mass, w, comments) in links.items():
        assert mass is not None, f"{name} has no inertial"
        assert w[0] >= 0 and w[0] + w[1] >= w[2] * (1 - 1e-12), (name, w)
        placeholder = any("placeholder" in c for c in comments)
        if name in known:
            assert mass == known[name] and not placeholder
        elif placeholder:
            assert name.startswith("link_") and mass == PLACEHOLDER_MASS
            np.testing.assert_allclose(w, [PLACEHOLDER_INERTIA] * 3, rtol=1e-15)
            assert w[0] > 0  # positive definite
        else:
            assert mass == 0.0 and not w.any(), name
    return links


def _placeholder_links(links):
    return sorted(n for n, (_, _, c) in links.items() if any("placeholder" in t for t in c))


# ----------------------------------------------------------------------- plain D-H chains
@pytest.mark.parametrize("name,chain", CHAINS, ids=IDS)
def test_mujoco_loads_dh_chain_with_modarm_fk(tmp_path, name, chain):
    """Table 2 and random chains (unlimited, locked, prismatic, gimbal-lock origins): each
    free joint's body carries the placeholder (nothing of known mass moves), none else."""
    path = write_urdf(chain, tmp_path / f"{name}.urdf")
    _, model = _check_fk(path, chain, seed=zlib.crc32(name.encode()))
    links = _check_inertials(path, chain)
    assert _placeholder_links(links) == sorted(f"link_{i + 1}" for i in chain.free)
    assert model.body_mass.sum() == pytest.approx(chain.dof * PLACEHOLDER_MASS, rel=1e-12)


def test_mujoco_loads_exported_robot_file(tmp_path, capsys):
    """``modarm export`` of a plain robot file (modarm.robot/1, no assembly): MuJoCo loads
    it, with modarm's FK."""
    chain = dict(CHAINS)["locked"]
    robot = write_json_atomic(tmp_path / "arm.json",
                              {"schema": "modarm.robot/1", **chain_to_dict(chain)})
    out = tmp_path / "arm.urdf"
    assert main(["export", str(robot), "--urdf", str(out)]) == 0
    capsys.readouterr()
    _check_fk(out, chain, seed=3)
    _check_inertials(out, chain)


def test_mujoco_loads_exported_paper_design(tmp_path, capsys):
    """``modarm export`` of the paper's Table 1 design with its skeleton visuals: MuJoCo
    loads it (the visuals dropped), with modarm's FK at random postures and at the limits."""
    from modarm.assembly import parse_assembly, to_dh
    from modarm.task import load_task

    task = load_task(Path(__file__).resolve().parents[1] / "data" / "paper-fig4.task")
    asm = parse_assembly(TABLE1)
    chain = to_dh(asm, task.catalog, task.options.world_T_base)
    design = write_json_atomic(tmp_path / "design.json", {
        "schema": "modarm.design/1", "success": True, "penalty": 0.0,
        "inputs": {"task": str(task.source)}, "assembly": asm.to_json(),
        **chain_to_dict(chain), "postures": [{"point": 1, "theta_deg": [0.0] * 7}]})
    out = tmp_path / "design.urdf"
    assert main(["export", str(design), "--urdf", str(out)]) == 0
    assert "skeleton visuals" in capsys.readouterr().out
    assert ET.parse(out).getroot().findall("link/visual")  # there were visuals to drop
    _, model = _check_fk(out, chain, seed=4)
    assert model.ngeom == 0
    links = _check_inertials(out, chain)
    assert _placeholder_links(links) == [f"link_{i}" for i in range(1, 8)]


# ----------------------------------------------------------------------- module designs
def _body_links(model):
    return [link_name(int(model.body_element[b]), model.chain[int(model.body_element[b])].module,
                      model.body_ids[b]) for b in range(len(model.body_ids))]


@pytest.mark.parametrize("kit,db,model", MODELS, ids=MODEL_IDS)
def test_mujoco_loads_module_design_with_modarm_fk(tmp_path, kit, db, model):
    """IMPROV (collision meshes converted to STL) and the geometric primitives (prismatic
    joint): MuJoCo's FK of the tool, every D-H frame and every module body is modarm's, and
    MuJoCo's mass of every body is the database's."""
    path = write_urdf(model.dh, tmp_path / "robot.urdf", model=model, db=db)
    names = _body_links(model)
    mujoco, mj = _check_fk(path, model.dh, model.body_poses, names, seed=5)
    links = _check_inertials(path, model.dh, zip(names, model.mass))
    for name, b in zip(names, range(len(names))):
        bid = mujoco.mj_name2id(mj, mujoco.mjtObj.mjOBJ_BODY, name)
        assert mj.body_mass[bid] == pytest.approx(model.mass[b], rel=1e-12, abs=0)
        if model.mass[b] > 0:
            body = db[model.chain[int(model.body_element[b])].module].body(model.body_ids[b])
            np.testing.assert_allclose(mj.body_ipos[bid], body.r_com, atol=1e-12)
            want = np.linalg.eigvalsh(valid_inertia(body.inertia)[0])
            np.testing.assert_allclose(np.sort(mj.body_inertia[bid]), want, rtol=1e-9)
    # nothing but the files' masses: the bodies' plus the marked placeholders
    n_placeholder = len(_placeholder_links(links))
    assert mj.body_mass.sum() == pytest.approx(model.mass.sum() + n_placeholder
                                               * PLACEHOLDER_MASS, rel=1e-12)
    # MuJoCo read every converted mesh (IMPROV's second chain has some, the others none)
    assert mj.nmesh == len(list(mesh_folder(path).glob("*.stl")))
    assert (mj.nmesh > 0) == (model is MODELS[1][2])


def test_mujoco_loads_exported_module_design(tmp_path, capsys):
    """``modarm design`` over IMPROV then ``modarm export --urdf``: MuJoCo loads the file,
    and its tool at the design's first posture is modarm's."""
    from modarm.robot import load_robot

    task = Path(__file__).resolve().parents[2] / "examples" / "improv-task.toml"
    design = tmp_path / "d.json"
    assert main(["design", str(task), "--seed", "1", "-o", str(design), "--quiet"]) == 0
    urdf = tmp_path / "robot.urdf"
    assert main(["export", str(design), "--urdf", str(urdf)]) == 0
    capsys.readouterr()
    robot = load_robot(design)
    names = _body_links(robot.model)
    _check_fk(urdf, robot.chain, robot.model.body_poses, names, seed=6)
    mujoco, mj, data = _load(urdf)
    q = robot.posture(1)
    _set_q(mujoco, mj, data, robot.chain, q)
    np.testing.assert_allclose(_mj_pose(mujoco, mj, data, "tool"), fk_ref(robot.chain, q),
                               atol=1e-9)
    assert json.loads(design.read_text())["success"] is True


def test_mujoco_without_placeholders_when_masses_are_known():
    """A module chain whose every moving group holds a body of known mass gets no
    placeholder (IMPROV's first test chain)."""
    kit, db, model = MODELS[0]
    from modarm.export.urdf import model_to_urdf

    text = model_to_urdf(model, db)
    assert "placeholder inertial" not in text.split("-->", 1)[1]
    assert "0 link(s) carry a placeholder inertial" in text


# ----------------------------------------------------------------------- pieces
def test_valid_inertia():
    """Valid tensors (random rotated, with and without equality) are kept as given;
    IMPROV module 7's diagonal (0.000328, 0.000328, 0.000743), which breaks the triangle
    inequality, has its two smaller moments raised until it holds, the largest and the
    axes kept; negative moments are raised to 0."""
    rng = np.random.default_rng(11)
    for _ in range(50):
        a, b = rng.uniform(0.1, 1.0, 2)
        w = np.array([a, b, rng.uniform(abs(a - b), a + b)])
        Q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
        inertia = Q @ np.diag(w) @ Q.T
        out, changed = valid_inertia(inertia)
        assert not changed and out is inertia
    rod = np.diag([1.0, 1.0, 0.0])  # a thin rod: 0 + 1 = 1, valid
    assert not valid_inertia(rod)[1]
    bad = np.diag([0.000328, 0.000328, 0.000743])
    out, changed = valid_inertia(bad)
    w = np.linalg.eigvalsh(out)
    assert changed and w[0] + w[1] >= w[2] and w[2] == pytest.approx(0.000743, rel=1e-12)
    assert w[0] == pytest.approx(w[1], rel=1e-12)
    assert w[0] + w[1] == pytest.approx(0.000743, rel=1e-8)  # the least raise that holds
    np.testing.assert_allclose(out - np.diag(np.diag(out)), 0, atol=1e-18)  # axes kept
    neg = np.diag([-1e-3, 1.0, 1.0])
    w = np.linalg.eigvalsh(valid_inertia(neg)[0])
    assert w[0] >= 0 and w[0] + w[1] >= w[2]


def test_improv_inertia_correction_is_marked(tmp_path):
    """The URDF says where it corrected a database inertia, and gives the database's."""
    from modarm.modules import compile_chain, parse_chain

    _, db, _ = MODELS[0]
    model = compile_chain(parse_chain("1 21 7 22 8 29 13", db), db)
    path = write_urdf(model.dh, tmp_path / "r.urdf", model=model, db=db)
    links = _inertials(_comment_tree(path))
    marked = [n for n, (_, _, c) in links.items() if any("inertia corrected" in t for t in c)]
    assert marked == [link_name(2, "7", "7")]
    assert "0.000328, 0.000328, 0.000743" in path.read_text()


def test_converted_meshes_are_the_wrl_pieces(tmp_path):
    """Each STL written for a VRML collision mesh is one of its IndexedFaceSets: the same
    triangles (float32, as STL stores them); re-exporting elsewhere removes the STL files
    no longer named, and leaves other files alone."""
    kit, db, model = MODELS[1]
    assert kit == "IMPROV"
    folder = tmp_path / "m"
    bodies, written = readable_meshes(model_bodies(model, db), folder)
    assert written and all(p.parent == folder for p in written)
    sources = {g.path for b in model_bodies(model, db) for g in b.collision
               if g.type == "mesh"}
    assert len(sources) >= 2
    n_pieces = 0
    for src in sources:
        pieces = read_wrl(src)
        n_pieces += len(pieces)
        for k, (v, f) in enumerate(pieces):
            stl = [p for p in written if p.name.startswith(src.rsplit("/", 1)[1].replace(".", "_"))
                   and p.name.endswith(f"_{k}.stl")]
            assert len(stl) == 1
            sv, sf = read_stl(stl[0])
            want = np.sort(v[f].astype(np.float32).reshape(-1, 9), axis=0)
            got = np.sort(sv[sf].reshape(-1, 9), axis=0)
            np.testing.assert_allclose(got, want, atol=1e-7)
    assert len(written) == n_pieces
    meshes = [g for b in bodies for g in b.collision if g.type == "mesh"]
    assert all(g.path.endswith(".stl") for g in meshes)
    # a chain without those meshes into the same folder: the old files go, a user's stays
    (folder / "mine.stl").write_bytes(b"solid mine\nendsolid mine\n")
    _, again = readable_meshes(model_bodies(MODELS[0][2], db), folder)
    left = sorted(p.name for p in folder.iterdir())
    assert left == sorted([p.name for p in again] + ["mine.stl"])


def test_urdf_with_converted_meshes_in_yourdfpy_and_pinocchio(tmp_path):
    """The written file (STL collision meshes) still loads in yourdfpy with its collision
    meshes, and in pinocchio with the same tool pose."""
    kit, db, model = MODELS[1]
    path = write_urdf(model.dh, tmp_path / "r.urdf", model=model, db=db)
    yourdfpy = pytest.importorskip("yourdfpy")
    robot = yourdfpy.URDF.load(str(path), load_meshes=False, build_scene_graph=True,
                               build_collision_scene_graph=True, load_collision_meshes=True)
    assert len(robot.collision_scene.geometry) >= len(list(mesh_folder(path).glob("*.stl")))
    pin = pytest.importorskip("pinocchio")
    pm = pin.buildModelFromUrdf(str(path))
    data = pm.createData()
    q = _postures(model.dh, np.random.default_rng(9))[0]
    pin.forwardKinematics(pm, data, q)
    pin.updateFramePlacements(pm, data)
    np.testing.assert_allclose(data.oMf[pm.getFrameId("tool")].homogeneous, fk_ref(model.dh, q),
                               atol=1e-9)


def test_table2_placeholders_are_the_only_mass(tmp_path):
    """The paper's catalog gives no masses: MuJoCo's model of Table 2 has 7 placeholder
    masses, on the joint bodies, and nothing else."""
    mujoco = _mujoco()
    path = write_urdf(table2_chain(), tmp_path / "t.urdf")
    model = mujoco.MjModel.from_xml_path(str(path))
    for i in range(model.nbody):
        name = model.body(i).name
        want = PLACEHOLDER_MASS if name.startswith("link_") else 0.0
        assert model.body_mass[i] == want, name


def test_write_urdf_to_a_non_file_writes_no_meshes(tmp_path):
    """A target that is not a file (a folder here, a device in use) is refused before any
    mesh is written beside it."""
    from modarm._io import OutputWriteError

    kit, db, model = MODELS[1]
    target = tmp_path / "adir"
    target.mkdir()
    with pytest.raises(OutputWriteError, match="not a file"):
        write_urdf(model.dh, target, model=model, db=db)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["adir"]
