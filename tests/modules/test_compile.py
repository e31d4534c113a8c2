"""Compiled chains against an independent oracle: the JSON's transforms composed here, in the
test, for random chains of both sample sets and of random module DBs, at random q."""

import json
import math

import numpy as np
import pytest
from kit_data import GEOMETRIC, IMPROV, random_db_json, random_pose, write_json

from modarm.kinematics.reference import fk_ref, jacobian_ref
from modarm.modules import ChainError, compile_chain, random_chain, read_db
from modarm.modules.chain import chain_fk, parse_chain

TOL = 1e-12


def _rz(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0, 0], [s, c, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1.0]])


def _motion(kind, q):
    """Joint motion of JSON type ``kind`` at q, batched (B,) -> (B, 4, 4)."""
    M = np.broadcast_to(np.eye(4), q.shape + (4, 4)).copy()
    if kind == "revolute":
        M[:, 0, 0] = M[:, 1, 1] = np.cos(q)
        M[:, 0, 1] = -np.sin(q)
        M[:, 1, 0] = np.sin(q)
    elif kind == "prismatic":
        M[:, 2, 3] = q
    return M


def oracle(data, chain, q, base_pose):
    """Compose the DB's JSON transforms along ``chain`` (its JSON form) at q (B, n).

    Returns the TCP (B, 4, 4), every body's pose {(element, body ID): (B, 4, 4)} and the
    skeleton: the world positions of each module's in connector, the joints on its way and
    its out connector (the base's world connector first, the TCP last), consecutive
    coincident points merged.
    """
    mods = {m["header"]["ID"]: m for m in data["modules"]}
    B = q.shape[0]
    col = 0
    bodies, points = {}, []
    prev = None  # (pose of the previous module's out body, its out connector's pose)
    for i, el in enumerate(chain):
        m = mods[el["module"]]
        where = {c["ID"]: (b["ID"], np.array(c["pose"], float), c["type"])
                 for b in m["bodies"] for c in b["connectors"]}
        if i == 0:
            (world,) = [c for c, v in where.items() if v[2] == "base"]
            entry = where[world][0]
            T = np.broadcast_to(np.asarray(base_pose, float), (B, 4, 4))
            points.append((T @ where[world][1])[:, :3, 3])
        else:
            b_in, C_in, _ = where[el["in"]]
            P, C_out = prev
            k, R = el["orientation"], el["symmetry"]
            T = P @ C_out @ _rz(2 * math.pi * k / R) @ np.diag([1.0, -1, -1, 1]) \
                @ np.linalg.inv(C_in)
            entry = b_in
            points.append((T @ C_in)[:, :3, 3])
        if el["out"] is not None:
            exit_body, C_exit = where[el["out"]][:2]
        else:
            (tcp,) = [c for c, v in where.items() if v[2] == "eef"]
            exit_body, C_exit = where[tcp][:2]
        # the way from the entry body to the exit body through the joint tree
        nbrs = {}
        for j in m.get("joints", []):
            nbrs.setdefault(j["parent"], []).append((j, True, j["child"]))
            nbrs.setdefault(j["child"], []).append((j, False, j["parent"]))

        def way(a, b, seen, nbrs=nbrs):
            if a == b:
                return []
            for j, fwd, nb in nbrs.get(a, []):
                if nb not in seen:
                    rest = way(nb, b, seen | {nb}, nbrs)
                    if rest is not None:
                        return [(j, fwd, a, nb)] + rest
            return None

        path = way(entry, exit_body, {entry})
        pose = {entry: T}
        for j, fwd, a, b in path:
            pP, pC = np.array(j["poseParent"]), np.array(j["poseChild"])
            if j["type"] == "fixed":
                qq = np.zeros(B)
            else:
                qq = q[:, col]
                col += 1
            if fwd:
                F = pose[a] @ pP
                pose[b] = F @ _motion(j["type"], qq) @ pC
            else:
                F = pose[a] @ np.linalg.inv(pC)
                pose[b] = F @ _motion(j["type"], -qq) @ np.linalg.inv(pP)
            points.append(F[:, :3, 3])
        # the bodies off the way hang on fixed joints
        grew = True
        while grew:
            grew = False
            for j in m.get("joints", []):
                p, c = j["parent"], j["child"]
                pP, pC = np.array(j["poseParent"]), np.array(j["poseChild"])
                if p in pose and c not in pose:
                    pose[c] = pose[p] @ pP @ pC
                    grew = True
                elif c in pose and p not in pose:
                    pose[p] = pose[c] @ np.linalg.inv(pC) @ np.linalg.inv(pP)
                    grew = True
        for b in m["bodies"]:
            bodies[(i, b["ID"])] = pose[b["ID"]]
        end = pose[exit_body] @ C_exit
        points.append(end[:, :3, 3])
        prev = (pose[exit_body], C_exit)
    assert col == q.shape[1]
    merged = [points[0]]
    for p in points[1:]:
        if np.abs(p - merged[-1]).max() > 1e-9:
            merged.append(p)
    return end, bodies, np.stack(merged, axis=1)


def _check(db, data, chain, rng, n_q=20):
    """Every chain, random rotations included, is exact to 1e-12 through its D-H chain
    (dh_extract keeps arbitrary values exactly; only decimal dust is snapped)."""
    base = np.array(random_pose(rng, 1.0))
    try:
        model = compile_chain(chain, db, base)
    except ChainError as e:
        assert "no joints" in str(e)
        return None
    n = model.dof
    q = rng.uniform(-math.pi, math.pi, (n_q, n))
    pr = model.prismatic
    q[:, pr] = rng.uniform(-0.3, 0.3, (n_q, int(pr.sum())))
    tcp, bodies, skeleton = oracle(data, chain.to_json(), q, base)
    # the general model's own composition (no D-H) is exact
    np.testing.assert_allclose(chain_fk(chain, db, q, base), tcp, rtol=0, atol=TOL)
    tol = TOL
    np.testing.assert_allclose(fk_ref(model.dh, q), tcp, rtol=0, atol=tol)
    got = model.body_poses(q)
    assert got.shape[1] == len(bodies)
    for b, (i, bid) in enumerate(zip(model.body_element, model.body_ids)):
        np.testing.assert_allclose(got[:, b], bodies[(int(i), bid)], rtol=0, atol=tol)
    np.testing.assert_allclose(model.skeleton(q), skeleton, rtol=0, atol=tol)
    # the D-H chain's limits and joints are the modules'
    mods = {m["header"]["ID"]: m for m in data["modules"]}
    for (i, jid), lo, hi, p in zip(model.joints, model.dh.q_min, model.dh.q_max, pr):
        (j,) = [j for j in mods[chain[i].module]["joints"] if j["ID"] == jid]
        assert (j["limits"]["positionLower"], j["limits"]["positionUpper"]) == (lo, hi)
        assert p == (j["type"] == "prismatic")
    return model


@pytest.mark.parametrize("seed", range(20))
def test_sample_sets_compile_to_the_json_kinematics(seed):
    rng = np.random.default_rng(seed)
    path = (GEOMETRIC, IMPROV)[seed % 2]
    db = read_db(path)
    data = json.loads(path.read_text())
    chain = random_chain(db, rng, max_modules=int(rng.integers(4, 12)), min_dof=1,
                         max_dof=int(rng.integers(2, 9)))
    assert _check(db, data, chain, rng) is not None


@pytest.mark.parametrize("seed", range(40))
def test_random_dbs_compile_to_the_json_kinematics(seed, tmp_path):
    """Random DBs: prismatic and fixed joints, joints passed child to parent, bodies off the
    way, connectors with 1-4 mounting orientations."""
    rng = np.random.default_rng(1000 + seed)
    data = random_db_json(rng)
    path = write_json(tmp_path / "modules.json", data)
    db = read_db(path, symmetry={"t1": int(rng.integers(1, 5)), "t2": int(rng.integers(1, 5))})
    checked = 0
    for _ in range(3):
        chain = random_chain(db, rng, max_modules=int(rng.integers(3, 9)), min_dof=1,
                             max_dof=8)
        checked += _check(db, data, chain, rng, n_q=10) is not None
    assert checked == 3


def test_improv_six_dof_arm_by_hand_and_jacobian():
    """A 6-DOF IMPROV arm: the three two-joint modules, links between; the Jacobian of the
    compiled chain equals finite differences of the oracle's TCP."""
    db = read_db(IMPROV)
    data = json.loads(IMPROV.read_text())
    chain = parse_chain("1 21 4 22 5 23 12", db)
    model = compile_chain(chain, db)
    assert model.dof == 6 and model.joints[0] == (1, "21_joint_1")
    np.testing.assert_allclose(model.velocity, [1.2566] * 6)
    np.testing.assert_allclose(model.peak_torque, [75.504] * 4 + [40.0] * 2)
    assert model.mass.sum() == pytest.approx(sum(b["mass"] for m in data["modules"]
                                                 if m["header"]["ID"] in chain.modules
                                                 for b in m["bodies"]))
    rng = np.random.default_rng(2)
    q0 = rng.uniform(-2, 2, 6)
    J = jacobian_ref(model.dh, q0)
    h = 1e-6
    cols = []
    for i in range(6):
        dq = np.zeros(6)
        dq[i] = h
        Tp = oracle(data, chain.to_json(), (q0 + dq)[None], np.eye(4))[0][0]
        Tm = oracle(data, chain.to_json(), (q0 - dq)[None], np.eye(4))[0][0]
        v = (Tp[:3, 3] - Tm[:3, 3]) / (2 * h)
        dR = (Tp[:3, :3] - Tm[:3, :3]) / (2 * h) @ oracle(data, chain.to_json(), q0[None],
                                                         np.eye(4))[0][0][:3, :3].T
        cols.append(np.concatenate([v, [dR[2, 1], dR[0, 2], dR[1, 0]]]))
    np.testing.assert_allclose(J, np.array(cols).T, atol=1e-7)


def test_a_chain_without_joints_does_not_compile():
    db = read_db(GEOMETRIC)
    with pytest.raises(ChainError, match=r"no joints; a robot needs at least one"):
        compile_chain(parse_chain("base i_30 eef", db), db)


def test_file_units_for_joint_values():
    db = read_db(GEOMETRIC)
    model = compile_chain(parse_chain("base J2 J1 eef", db), db)
    assert model.prismatic.tolist() == [False, True]
    np.testing.assert_allclose(model.q_to_file([math.pi / 2, 0.05]), [90.0, 0.05])
    np.testing.assert_allclose(model.q_from_file([90.0, 0.05]), [math.pi / 2, 0.05])
