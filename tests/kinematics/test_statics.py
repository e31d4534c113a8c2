"""Statics: joint torques holding the bodies' weights and a payload (kinematics/statics.py).

Oracles: pinocchio's ``computeGeneralizedGravity`` on a model built here from the D-H chain
(independent kinematics and dynamics code), the principle of virtual work by finite
differences of the potential energy, and hand-computed cases.
"""

from __future__ import annotations

import numpy as np
import pytest

from modarm.kinematics.dh import DHChain
from modarm.kinematics.reference import fk_frames_ref
from modarm.kinematics.statics import (
    gravity_torques,
    gravity_torques_ref,
    make_loads,
    torque_excess,
)


def random_chain(rng, n, p_prismatic=0.3, p_locked=0.0):
    prismatic = rng.random(n) < p_prismatic
    locked = rng.random(n) < p_locked
    if locked.all():
        locked[rng.integers(n)] = False
    tool = np.eye(4)
    tool[:3, 3] = rng.normal(size=3) * 0.2
    base = np.eye(4)
    angle = rng.uniform(-3, 3)
    c, s = np.cos(angle), np.sin(angle)
    base[:2, :2] = [[c, -s], [s, c]]
    base[:3, 3] = rng.normal(size=3)
    return DHChain(d=rng.normal(size=n) * 0.5, a=rng.normal(size=n) * 0.5,
                   alpha=rng.uniform(-np.pi, np.pi, n), theta_offset=rng.uniform(-np.pi, np.pi, n),
                   q_min=np.full(n, -np.pi), q_max=np.full(n, np.pi), world_T_base=base,
                   n_T_tool=tool, prismatic=prismatic, locked=locked,
                   locked_q=rng.uniform(-1, 1, n))


def random_loads(rng, chain, nbodies):
    frames = rng.integers(0, chain.n + 1, nbodies)
    coms = rng.normal(size=(nbodies, 3)) * 0.3
    masses = rng.uniform(0.0, 5.0, nbodies)
    g = rng.normal(size=3) * 5.0
    return make_loads(chain, frames, coms, masses, g, payload_mass=rng.uniform(0, 3),
                      payload_com=rng.normal(size=3) * 0.1)


def dh_fixed(theta_offset, d, a, alpha):
    """Rz(offset) Tz(d) Tx(a) Rx(alpha) as a 4x4 (the part of A_i after the joint motion)."""
    ct, st, ca, sa = np.cos(theta_offset), np.sin(theta_offset), np.cos(alpha), np.sin(alpha)
    return np.array([[ct, -st * ca, st * sa, a * ct], [st, ct * ca, -ct * sa, a * st],
                     [0, sa, ca, d], [0, 0, 0, 1.0]])


def pinocchio_gravity(chain, loads, q_full):
    """g(q) of a pinocchio model of the chain: joint i sits on D-H frame i and turns about
    (slides along) its z axis; frame i + 1 is joint i's frame times the fixed D-H part."""
    pin = pytest.importorskip("pinocchio")
    model = pin.Model()
    model.gravity.linear = np.asarray(loads.gravity)
    parent = 0
    place = pin.SE3(chain.world_T_base[:3, :3].copy(), chain.world_T_base[:3, 3].copy())
    K = []
    for i in range(chain.n):
        jm = pin.JointModelPZ() if chain.prismatic[i] else pin.JointModelRZ()
        parent = model.addJoint(parent, jm, place, f"j{i}")
        K.append(dh_fixed(chain.theta_offset[i], chain.d[i], chain.a[i], chain.alpha[i]))
        place = pin.SE3(K[-1][:3, :3].copy(), K[-1][:3, 3].copy())

    def add(frame, local, mass):
        if frame == 0:
            return  # the base: no joint carries it
        lever = (K[frame - 1] @ np.append(local, 1.0))[:3]
        model.appendBodyToJoint(frame, pin.Inertia(float(mass), lever, np.eye(3) * 1e-3),
                                pin.SE3.Identity())

    for k, c, m in zip(loads.body_frame, loads.body_com, loads.body_mass):
        add(int(k), c, m)
    if loads.payload_mass > 0:
        add(chain.n, (chain.n_T_tool @ np.append(loads.payload_com, 1.0))[:3],
            loads.payload_mass)
    data = model.createData()
    return pin.computeGeneralizedGravity(model, data, np.asarray(q_full, dtype=float))


def test_matches_pinocchio_on_random_chains():
    """Revolute, prismatic and locked joints, bodies on every frame, a payload: 1e-9."""
    rng = np.random.default_rng(0)
    worst = 0.0
    for trial in range(60):
        chain = random_chain(rng, int(rng.integers(1, 9)), p_locked=0.25 if trial % 2 else 0.0)
        loads = random_loads(rng, chain, int(rng.integers(0, 12)))
        q = rng.uniform(-np.pi, np.pi, (4, chain.dof))
        q[:, chain.prismatic[chain.free]] *= 0.2
        F = fk_frames_ref(chain, q)
        tau = gravity_torques(chain, F, loads)
        ref = gravity_torques_ref(chain, F, loads)
        for k in range(q.shape[0]):
            want = pinocchio_gravity(chain, loads, chain.full_q(q[k]))[chain.free]
            scale = 1.0 + np.abs(want).max()
            assert np.abs(tau[k] - want).max() <= 1e-9 * scale
            assert np.abs(ref[k] - want).max() <= 1e-9 * scale
            worst = max(worst, np.abs(want).max())
    assert worst > 10.0  # the cases carry real loads


def test_virtual_work():
    """tau_j = dV/dq_j with V = -sum m g . c (finite differences of the potential)."""
    rng = np.random.default_rng(1)
    for _ in range(10):
        chain = random_chain(rng, 6, p_locked=0.2)
        loads = random_loads(rng, chain, 8)

        def potential(q, chain=chain, loads=loads):
            F = fk_frames_ref(chain, q)
            V = 0.0
            for k, c, m in zip(loads.body_frame, loads.body_com, loads.body_mass):
                V -= m * loads.gravity @ (F[k, :3, :3] @ c + F[k, :3, 3])
            p = F[-1] @ chain.n_T_tool @ np.append(loads.payload_com, 1.0)
            return V - loads.payload_mass * loads.gravity @ p[:3]

        q = rng.uniform(-1, 1, chain.dof)
        tau = gravity_torques(chain, fk_frames_ref(chain, q), loads)
        h = 1e-6
        fd = [(potential(q + h * e) - potential(q - h * e)) / (2 * h) for e in np.eye(chain.dof)]
        np.testing.assert_allclose(tau, fd, atol=1e-6 * (1 + np.abs(fd).max()))


def test_hand_computed_planar_arm():
    """Two horizontal revolute links along x, axes along world z turned to y by the base:
    a point mass m at distance L from joint 1 needs tau_1 = m g L; a prismatic joint along
    gravity holds the weight of everything beyond it, m g."""
    base = np.array([[1.0, 0, 0, 0], [0, 0, -1, 0], [0, 1, 0, 0], [0, 0, 0, 1]])  # z -> -y
    chain = DHChain(d=[0.0, 0.0], a=[1.0, 0.5], alpha=[0.0, 0.0], theta_offset=[0.0, 0.0],
                    world_T_base=base)
    F = fk_frames_ref(chain, np.zeros(2))
    # a 2 kg mass at the end of link 2 (frame 2 origin, 1.5 m out), g = 9.81 down
    loads = make_loads(chain, [2], [[0.0, 0, 0]], [2.0], (0, 0, -9.81))
    tau = gravity_torques(chain, F, loads)
    # joint axes along -y: the weight at +x makes a torque about +y, so about -y it is
    # negative; the motors push back with +m g L about z = -y
    np.testing.assert_allclose(tau, [2 * 9.81 * 1.5, 2 * 9.81 * 0.5], rtol=1e-12)
    up = DHChain(d=[0.0], a=[0.0], alpha=[0.0], theta_offset=[0.0], prismatic=[True])
    loads = make_loads(up, [1, 1], [[0, 0, 0], [0.3, 0.1, 0]], [1.0, 2.0], (0, 0, -9.81),
                       payload_mass=0.5)
    tau = gravity_torques(up, fk_frames_ref(up, [[0.2]]), loads)
    np.testing.assert_allclose(tau, [[3.5 * 9.81]], rtol=1e-12)


def test_batch_equals_loop_and_validation():
    rng = np.random.default_rng(2)
    chain = random_chain(rng, 5, p_locked=0.3)
    loads = random_loads(rng, chain, 6)
    q = rng.uniform(-1, 1, (3, 4, chain.dof))
    F = fk_frames_ref(chain, q)
    tau = gravity_torques(chain, F, loads)
    assert tau.shape == (3, 4, chain.dof)
    for i in range(3):
        for j in range(4):
            np.testing.assert_array_equal(tau[i, j], gravity_torques(chain, F[i, j], loads))
    with pytest.raises(ValueError, match="body_frame"):
        make_loads(chain, [chain.n + 1], [[0, 0, 0]], [1.0])
    with pytest.raises(ValueError, match="masses"):
        make_loads(chain, [1], [[0, 0, 0]], [-1.0])
    with pytest.raises(ValueError, match="frames must have shape"):
        gravity_torques(chain, F[..., :-1, :, :], loads)


def test_torque_excess():
    tau = np.array([[1.0, -5.0, 2.0], [0.0, 0.0, 0.0]])
    np.testing.assert_array_equal(torque_excess(tau, [2.0, 3.0, np.inf]), [2.0, 0.0])
    assert torque_excess(tau[0], [1.0, 5.0, 2.0]) == 0.0  # exactly at the limit holds
    with pytest.raises(ValueError, match="torque limits"):
        torque_excess(tau, [-1.0, 1.0, 1.0])
