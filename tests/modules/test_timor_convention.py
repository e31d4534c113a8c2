"""The connection rule and the TCP agree with timor-python's robot construction.

timor's ``ModuleAssembly.to_pin_robot`` (read from its source) walks the assembly graph from
the base connector, whose frame sits at ``Rx(180 deg)`` in the world: body -> connector by
the connector's pose, connector -> connector across a connection by ``Rx(180 deg)``,
connector -> body by the inverse pose, body -> joint by ``poseParent`` (a pinocchio RZ or PZ
joint placed there), joint -> child body by ``poseChild``; the TCP is the last frame added,
the end effector's ``eef`` connector. This test builds that pinocchio model for chains of the
sample sets (which have one mounting orientation per connector and pass every joint parent
to child, as timor does) and compares its TCP with the compiled chain's.
"""

import math

import numpy as np
import pytest
from kit_data import GEOMETRIC, IMPROV

from modarm.kinematics.reference import fk_ref
from modarm.modules import compile_chain, random_chain, read_db, validate_chain

pin = pytest.importorskip("pinocchio")

RX = np.diag([1.0, -1, -1, 1])


def timor_style_model(chain, db):
    """The pinocchio model timor would build; returns (model, tcp frame id)."""
    model = pin.Model()
    parent_joint = 0
    # the base connector's frame is Rx(180) in the world (timor's base placement identity)
    res = validate_chain(chain, db)
    world = res[0].world
    T = RX @ np.linalg.inv(world.pose)  # base body relative to the current parent joint
    tcp = None
    for i, r in enumerate(res):
        m = r.module
        if i > 0:
            T = T @ res[i - 1].c_out.pose @ RX @ np.linalg.inv(r.c_in.pose)
        for j, forward in r.passage.path:
            joint = m.joints[j]
            assert forward  # timor keeps the axis of a joint it passes child to parent
            T = T @ joint.pose_parent
            if joint.movable:
                kind = pin.JointModelRZ() if joint.type == "revolute" else pin.JointModelPZ()
                parent_joint = model.addJoint(parent_joint, kind, pin.SE3(T[:3, :3], T[:3, 3]),
                                              f"{i}.{joint.id}")
                T = np.eye(4)
            T = T @ joint.pose_child
        if r.tcp is not None:
            Tt = T @ r.tcp.pose
            tcp = model.addFrame(pin.Frame("tcp", parent_joint, 0, pin.SE3(Tt[:3, :3], Tt[:3, 3]),
                                           pin.FrameType.OP_FRAME))
    return model, tcp


@pytest.mark.parametrize("seed", range(12))
def test_tcp_matches_timors_construction(seed):
    rng = np.random.default_rng(seed)
    db = read_db((GEOMETRIC, IMPROV)[seed % 2])
    chain = random_chain(db, rng, max_modules=int(rng.integers(4, 11)), min_dof=1, max_dof=7)
    model, tcp = timor_style_model(chain, db)
    data = model.createData()
    ours = compile_chain(chain, db)  # base pose identity = timor's identity base placement
    assert model.nq == ours.dof
    for _ in range(10):
        q = rng.uniform(-math.pi, math.pi, ours.dof)
        q[ours.prismatic] = rng.uniform(0, 0.06, int(ours.prismatic.sum()))
        pin.framesForwardKinematics(model, data, q)
        np.testing.assert_allclose(fk_ref(ours.dh, q), data.oMf[tcp].homogeneous, atol=1e-12)
