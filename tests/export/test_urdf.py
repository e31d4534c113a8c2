"""URDF export: the URDF's forward kinematics, as real URDF consumers compute it, equals
modarm's D-H forward kinematics (DESIGN.md's convention, paper Table 2).

The consumer tests need yourdfpy (``pip install yourdfpy``) and pinocchio
(``pip install pin``); each is skipped when its library is absent.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
import zlib

import numpy as np
import pytest

from modarm.export.urdf import (
    PLACEHOLDER_EFFORT,
    chain_to_urdf,
    matrix_from_rpy,
    rpy_from_matrix,
    write_urdf,
)
from modarm.geometry.rotations import pose_matrix, rot_xyz
from modarm.kinematics.dh import DHChain
from modarm.kinematics.reference import fk_frames_ref, fk_ref

DEG = math.pi / 180


def table2_chain() -> DHChain:
    """The paper's Table 2 (Sec. 2.4) 7-DOF design with the Fig. 4 catalog's joint limits
    (joint modules +-150 deg, wrist +-100, +-150, +-266 deg); alpha_7 is blank there (0)."""
    d = [1.1, 0.1, 1.8, 0.1, 1.6, 0.0, 0.05]
    a = [1.6, 0, 0, 0, 0, 0, 0]
    alpha = np.array([180, 90, -90, 90, 90, -90, 0]) * DEG
    lim = np.array([150, 150, 150, 150, 100, 150, 266]) * DEG
    return DHChain(d=d, a=a, alpha=alpha, theta_offset=np.zeros(7), q_min=-lim, q_max=lim)


def random_chain(rng, n, *, unlimited=(), locked=(), prismatic=()) -> DHChain:
    """A random chain with random offsets, base and tool; some joints unlimited, locked or
    prismatic (a prismatic joint's limits are lengths)."""
    lo = -rng.uniform(0.5, 3.0, n)
    hi = rng.uniform(0.5, 3.0, n)
    lo[list(unlimited)] = -np.inf
    hi[list(unlimited)] = np.inf
    slide = np.zeros(n, bool)
    slide[list(prismatic)] = True
    chain = DHChain(d=rng.normal(size=n), a=rng.normal(size=n),
                    alpha=rng.uniform(-np.pi, np.pi, n),
                    theta_offset=rng.uniform(-np.pi, np.pi, n), q_min=lo, q_max=hi,
                    world_T_base=pose_matrix(rng.normal(size=3), rng.uniform(-3, 3, 3)),
                    n_T_tool=pose_matrix(rng.normal(size=3), rng.uniform(-3, 3, 3)),
                    prismatic=slide)
    if locked:
        chain = chain.lock(list(locked), rng.uniform(-2, 2, len(locked)))
    return chain


def chains():
    rng = np.random.default_rng(20260601)
    out = [("table2", table2_chain())]
    for k in range(4):
        out.append((f"random{k}", random_chain(rng, int(rng.integers(1, 9)))))
    out.append(("unlimited", random_chain(rng, 6, unlimited=(0, 3))))
    out.append(("locked", random_chain(rng, 7, unlimited=(2,), locked=(1, 5))))
    out.append(("prismatic", random_chain(rng, 6, prismatic=(1, 4), locked=(4,))))
    # alpha = +-90 deg and theta offsets of +-90 deg put origins at gimbal lock
    g = DHChain(d=[0.3, 0.0, 0.2], a=[0.0, 0.5, 0.0], alpha=[np.pi / 2, -np.pi / 2, 0],
                theta_offset=[np.pi / 2, 0.0, -np.pi / 2],
                n_T_tool=pose_matrix([0, 0, 0.1], [0, np.pi / 2, 0]))
    out.append(("gimbal", g))
    return out


CHAINS = chains()
IDS = [name for name, _ in CHAINS]


def sample_q(chain, rng, count=6):
    """Postures within the limits (and beyond pi where the limits allow: wrist +-266 deg)."""
    lo = np.where(np.isfinite(chain.free_q_min), chain.free_q_min, -2 * np.pi)
    hi = np.where(np.isfinite(chain.free_q_max), chain.free_q_max, 2 * np.pi)
    return rng.uniform(lo, hi, (count, chain.dof))


# ------------------------------------------------------------------------- rpy
def test_rpy_round_trip_random():
    rng = np.random.default_rng(1)
    for ang in rng.uniform(-np.pi, np.pi, (200, 3)):
        R = rot_xyz(ang)
        rpy = rpy_from_matrix(R)
        assert np.abs(matrix_from_rpy(*rpy) - R).max() < 1e-14
        assert -np.pi / 2 <= rpy[1] <= np.pi / 2


@pytest.mark.parametrize("pitch", [np.pi / 2, -np.pi / 2, np.pi / 2 - 1e-9, -np.pi / 2 + 1e-7,
                                   np.pi / 2 - 1e-13, np.pi / 2 + 1e-10])
def test_rpy_near_gimbal_lock(pitch):
    """At and near pitch = +-90 deg yaw and roll are ill-determined individually, but the
    three angles must still reproduce the matrix to rounding error."""
    rng = np.random.default_rng(2)
    for roll, yaw in rng.uniform(-np.pi, np.pi, (50, 2)):
        R = matrix_from_rpy(roll, pitch, yaw)
        rpy = rpy_from_matrix(R)
        assert np.abs(matrix_from_rpy(*rpy) - R).max() < 1e-14


def test_rpy_of_dh_twists():
    """Rx(+-90 deg), Rx(180 deg), Rz(180 deg) and friends, the D-H rotations of Table 2."""
    for ang in [(np.pi, 0, 0), (np.pi / 2, 0, 0), (-np.pi / 2, 0, 0), (0, 0, np.pi),
                (np.pi, 0, np.pi), (0, np.pi / 2, np.pi), (np.pi / 2, np.pi / 2, 0)]:
        R = rot_xyz(ang)
        assert np.abs(matrix_from_rpy(*rpy_from_matrix(R)) - R).max() < 1e-15


# ------------------------------------------------------------------------- XML content
@pytest.mark.parametrize("name", ["locked", "prismatic"])
def test_structure_limits_and_locked_joints(name):
    chain = dict(CHAINS)[name]
    root = ET.fromstring(chain_to_urdf(chain, name="r&d <robot>"))
    assert root.tag == "robot" and root.get("name") == "r&d <robot>"
    joints = {j.get("name"): j for j in root.findall("joint")}
    links = {link.get("name") for link in root.findall("link")}
    assert {"world", "tool"} | {f"frame_{i}" for i in range(chain.n + 1)} <= links
    for i in range(chain.n):
        j = joints[f"joint_{i + 1}"]
        if chain.locked[i]:
            assert j.get("type") == "fixed" and j.find("limit") is None
        elif chain.prismatic[i]:
            assert j.get("type") == "prismatic"
            lim = j.find("limit")
            assert (float(lim.get("lower")), float(lim.get("upper"))) == (
                chain.q_min[i], chain.q_max[i])
        elif not np.isfinite(chain.q_min[i]):
            assert j.get("type") == "continuous"
            assert j.find("limit").get("lower") is None
        else:
            assert j.get("type") == "revolute"
            lim = j.find("limit")
            assert float(lim.get("lower")) == chain.q_min[i]
            assert float(lim.get("upper")) == chain.q_max[i]
            assert float(lim.get("effort")) == PLACEHOLDER_EFFORT
    moving = [j for j in root.findall("joint") if j.get("type") != "fixed"]
    assert [j.get("name") for j in moving] == [f"joint_{i + 1}" for i in chain.free]


def test_write_urdf(tmp_path):
    """The file written (in a folder created for it, nothing else left there) is the
    robot: its name, the Table 2 joints with the Fig. 4 limits in radians."""
    chain = table2_chain()
    path = write_urdf(chain, tmp_path / "sub" / "robot.urdf", name="table2")
    assert [p.name for p in path.parent.iterdir()] == ["robot.urdf"]
    root = ET.parse(path).getroot()
    assert root.get("name") == "table2"
    moving = [j for j in root.findall("joint") if j.get("type") != "fixed"]
    assert [j.get("type") for j in moving] == ["revolute"] * 7
    upper = [float(j.find("limit").get("upper")) for j in moving]
    np.testing.assert_allclose(upper, np.radians([150, 150, 150, 150, 100, 150, 266]),
                               rtol=0, atol=1e-15)


# ------------------------------------------------------------------------- yourdfpy
@pytest.mark.parametrize("name,chain", CHAINS, ids=IDS)
def test_yourdfpy_fk_equals_modarm(tmp_path, name, chain):
    yourdfpy = pytest.importorskip("yourdfpy")
    path = write_urdf(chain, tmp_path / f"{name}.urdf")
    robot = yourdfpy.URDF.load(str(path))
    assert robot.actuated_joint_names == [f"joint_{i + 1}" for i in chain.free]
    rng = np.random.default_rng(zlib.crc32(name.encode()))
    for q in sample_q(chain, rng):
        robot.update_cfg(q)
        F = fk_frames_ref(chain, q)
        np.testing.assert_allclose(robot.get_transform("tool", "world"), fk_ref(chain, q),
                                   atol=1e-12)
        for i in range(chain.n + 1):
            np.testing.assert_allclose(robot.get_transform(f"frame_{i}", "world"), F[i],
                                       atol=1e-12)


# ------------------------------------------------------------------------- pinocchio
def _pin_q(pin, model, chain, q):
    """pinocchio's configuration vector: continuous joints are (cos q, sin q)."""
    qp = np.zeros(model.nq)
    for k, jname in enumerate(f"joint_{i + 1}" for i in chain.free):
        jid = model.getJointId(jname)
        j = model.joints[jid]
        if j.nq == 1:
            qp[j.idx_q] = q[k]
        else:
            qp[j.idx_q:j.idx_q + 2] = np.cos(q[k]), np.sin(q[k])
    return qp


@pytest.mark.parametrize("name,chain", CHAINS, ids=IDS)
def test_pinocchio_fk_equals_modarm(name, chain):
    pin = pytest.importorskip("pinocchio")
    model = pin.buildModelFromXML(chain_to_urdf(chain))
    assert model.nv == chain.dof
    data = model.createData()
    rng = np.random.default_rng(zlib.crc32(name.encode()) + 1)
    limited = np.isfinite(chain.free_q_min)
    for q in sample_q(chain, rng):
        pin.forwardKinematics(model, data, _pin_q(pin, model, chain, q))
        pin.updateFramePlacements(model, data)
        F = fk_frames_ref(chain, q)
        tool = data.oMf[model.getFrameId("tool")].homogeneous
        np.testing.assert_allclose(tool, fk_ref(chain, q), atol=1e-12)
        for i in range(chain.n + 1):
            Ti = data.oMf[model.getFrameId(f"frame_{i}")].homogeneous
            np.testing.assert_allclose(Ti, F[i], atol=1e-12)
    # pinocchio read the same limits
    lower = np.array([model.lowerPositionLimit[model.joints[model.getJointId(f"joint_{i + 1}")].idx_q]
                      for i in chain.free])
    np.testing.assert_allclose(lower[limited], chain.free_q_min[limited])


def test_pinocchio_jacobian_equals_modarm():
    """The world-aligned tool Jacobian of pinocchio equals modarm's geometric Jacobian
    (rows [v; w], paper Sec. 2.3 isotropy is computed from it) on the Table 2 chain."""
    pin = pytest.importorskip("pinocchio")
    from modarm.kinematics.reference import jacobian_ref

    chain = table2_chain()
    model = pin.buildModelFromXML(chain_to_urdf(chain))
    data = model.createData()
    fid = model.getFrameId("tool")
    for q in sample_q(chain, np.random.default_rng(5), 4):
        qp = _pin_q(pin, model, chain, q)
        pin.computeJointJacobians(model, data, qp)
        pin.updateFramePlacements(model, data)
        J = pin.getFrameJacobian(model, data, fid, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
        np.testing.assert_allclose(J, jacobian_ref(chain, q), atol=1e-12)
