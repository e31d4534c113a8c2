"""Joint torques (rigid body + rotor inertia + friction) against pinocchio's RNEA."""

from __future__ import annotations

import numpy as np
import pytest

from modarm.modules import compile_chain, parse_chain, read_db, sample_db_path
from modarm.motion.dynamics import Dynamics

pin = pytest.importorskip("pinocchio")


def _pin_model(dyn: Dynamics):
    """A pinocchio model of the same D-H chain and lumped bodies (joint j's frame is D-H
    frame j turned by the joint; the body on frame k hangs from joint k - 1)."""
    dh = dyn.dh
    model = pin.Model()
    model.gravity.linear = dyn.gravity

    def rz(a):
        T = np.eye(4)
        T[:2, :2] = [[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]]
        return T

    def rest(i):          # Tz(d) Tx(a) Rx(alpha) of row i
        T = np.eye(4)
        ca, sa = np.cos(dh.alpha[i]), np.sin(dh.alpha[i])
        T[:3, :3] = [[1, 0, 0], [0, ca, -sa], [0, sa, ca]]
        T[:3, 3] = [dh.a[i], 0, dh.d[i]]
        return T

    parent = 0
    place = np.asarray(dh.world_T_base) @ rz(dh.theta_offset[0])
    for j in range(dh.n):
        jm = pin.JointModelPZ() if dh.prismatic[j] else pin.JointModelRZ()
        jid = model.addJoint(parent, jm, pin.SE3(place[:3, :3], place[:3, 3]), f"j{j}")
        X = rest(j)                           # frame j+1 in joint j's frame
        inertia = pin.Inertia(float(dyn.mass[j + 1]), dyn.com[j + 1], dyn.inertia[j + 1])
        model.appendBodyToJoint(jid, pin.SE3(X[:3, :3], X[:3, 3]).act(inertia), pin.SE3.Identity())
        if j + 1 < dh.n:
            place = X @ rz(dh.theta_offset[j + 1])
        parent = jid
    return model


@pytest.mark.parametrize("name,text", [("IMPROV", "1 21 4 22 5 23 12"),
                                       ("geometric_primitive_modules", "base J2 i_30 J1 l_15 J2 J2 eef")])
def test_rigid_body_torques_equal_pinocchio(name, text):
    db = read_db(sample_db_path(name))
    m = compile_chain(parse_chain(text, db), db)
    dyn = Dynamics.of_chain(m, db)
    model = _pin_model(dyn)
    data = model.createData()
    rng = np.random.default_rng(4)
    lo = np.maximum(m.dh.q_min, -3)
    hi = np.minimum(m.dh.q_max, 3)
    q = rng.uniform(lo, hi, (20, m.dof))
    dq = rng.normal(size=(20, m.dof))
    ddq = rng.normal(size=(20, m.dof))
    got = dyn.rigid_body(q, dq, ddq)
    for k in range(20):
        want = pin.rnea(model, data, q[k], dq[k], ddq[k])
        np.testing.assert_allclose(got[k], want, atol=1e-9, rtol=1e-9)
    # the statics kernel's torques at rest are pinocchio's generalized gravity
    want = np.array([pin.computeGeneralizedGravity(model, data, x) for x in q])
    np.testing.assert_allclose(dyn.gravity_torques(q), want, atol=1e-9, rtol=1e-9)
    # at rest only gravity remains; timor's drive terms on top
    np.testing.assert_allclose(dyn.torques(q, 0 * dq, 0 * ddq), dyn.rigid_body(q, 0 * dq, 0 * ddq))
    extra = dyn.torques(q, dq, ddq) - got
    np.testing.assert_allclose(extra, dyn.rotor * ddq + dyn.damping * dq
                               + dyn.coulomb * np.sin(np.arctan(100 * dq)))


def test_lumped_bodies_keep_mass_and_centre_of_mass():
    db = read_db(sample_db_path("IMPROV"))
    m = compile_chain(parse_chain("1 21 4 22 5 23 12", db), db)
    dyn = Dynamics.of_chain(m, db)
    assert dyn.mass.sum() == pytest.approx(float(np.sum(m.mass)))
    # the total centre of mass at q = 0 (world) from bodies and from the lumped frames agree
    from modarm.kinematics.reference import fk_frames_ref

    F = fk_frames_ref(m.dh, np.zeros(m.dof))
    P = m.body_poses(np.zeros(m.dof))
    c_bodies = sum(mb * (T[:3, :3] @ r + T[:3, 3]) for mb, T, r in zip(m.mass, P, m.r_com))
    c_frames = sum(mf * (Fk[:3, :3] @ c + Fk[:3, 3]) for mf, Fk, c in zip(dyn.mass, F, dyn.com))
    np.testing.assert_allclose(c_frames, c_bodies, atol=1e-12)
