"""Shared data for the module tests: the two sample sets and random module databases.

(A module of its own, not conftest.py: test folders each have a conftest, and
``from conftest import`` would find whichever was imported first.)
"""

import json
import math
from pathlib import Path

import numpy as np

DATA = Path(__file__).resolve().parents[2] / "src" / "modarm" / "data" / "modules"
GEOMETRIC = DATA / "geometric_primitive_modules" / "modules.json"
IMPROV = DATA / "IMPROV" / "modules.json"
SETS = {"geometric_primitive_modules": GEOMETRIC, "IMPROV": IMPROV}


def random_rotation(rng) -> np.ndarray:
    q = rng.normal(size=4)
    w, x, y, z = q / np.linalg.norm(q)
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def random_pose(rng, scale=0.3) -> list:
    T = np.eye(4)
    T[:3, :3] = random_rotation(rng)
    T[:3, 3] = rng.uniform(-scale, scale, 3)
    return T.tolist()


def _connector(rng, cid, kind, gender, size):
    return {"ID": cid, "pose": random_pose(rng), "gender": gender, "type": kind, "size": size}


def _geometry(rng):
    kind = rng.choice(["box", "cylinder", "sphere", "capsule", "mesh"])
    pose = random_pose(rng)
    if kind == "box":
        params = {"x": 0.1, "y": float(rng.uniform(.01, .2)), "z": 0.3}
    elif kind in ("cylinder", "capsule"):
        params = {"r": float(rng.uniform(.01, .1)), "z": float(rng.uniform(.01, .3))}
    elif kind == "sphere":
        params = {"r": float(rng.uniform(.01, .1))}
    else:
        params = {"file": f"meshes/m{int(rng.integers(5))}.stl", "scale": [1.0, 0.001, 2.0]}
    return {"type": str(kind), "parameters": params, "pose": pose}


def _body(rng, bid, connectors):
    A = rng.normal(size=(3, 3))
    return {"ID": bid, "mass": float(rng.uniform(0, 3)), "r_com": rng.normal(size=3).tolist(),
            "inertia": (A @ A.T).tolist(), "connectors": connectors,
            "collision": [_geometry(rng) for _ in range(int(rng.integers(0, 3)))],
            "visual": [_geometry(rng) for _ in range(int(rng.integers(0, 2)))]}


def _joint(rng, jid, a, b, kind):
    if rng.random() < 0.5:  # parent and child either way round: chains pass joints both ways
        a, b = b, a
    lo = float(rng.uniform(-3, 0))
    d = {"ID": jid, "parent": a, "child": b, "type": kind, "passive": False,
         "poseParent": random_pose(rng), "poseChild": random_pose(rng),
         "limits": {"positionLower": lo, "positionUpper": lo + float(rng.uniform(0, 4)),
                    "velocity": float(rng.uniform(1, 5)), "acceleration": math.inf,
                    "peakTorque": float(rng.uniform(10, 100))},
         "gearRatio": 100.0, "motorInertia": 1e-5, "frictionCoulomb": 0.1,
         "frictionViscous": 0.2}
    return d


def random_db_json(rng, n_mid=6) -> dict:
    """A random CoBRA module DB (JSON data) in which chains with joints can be assembled.

    Connector types ``t1`` and ``t2``, genders m/f/h, bodies in a line joined by revolute,
    prismatic and fixed joints whose parent/child sides are random (so chains pass joints
    child to parent), sometimes a third connector, a body hanging off by a fixed joint, every
    geometry type. Always holds a base (outs m t1 and h t1), an end effector (ins f t1 and
    h t1) and a joint module ``J`` f t1 -> m t1.
    """
    mods = []

    def module(mid, bodies, joints):
        mods.append({"header": {"ID": mid, "name": f"module {mid}", "cost": float(len(mods))},
                     "bodies": bodies, "joints": joints})

    module("base", [_body(rng, "b", [
        _connector(rng, "world", "base", "f", []),
        _connector(rng, "out", "t1", "m", [0.1]),
        _connector(rng, "out2", "t1", "h", [0.1])])], [])
    module("tool", [_body(rng, "t", [
        _connector(rng, "in", "t1", "f", [0.1]),
        _connector(rng, "in2", "t1", "h", [0.1]),
        _connector(rng, "tcp", "eef", "m", [])])], [])
    kinds = ["revolute", "prismatic", "fixed"]
    pairs = ["fm", "mf", "hh", "ff"]
    for k in range(n_mid + 1):
        mid = "J" if k == 0 else f"m{k}"
        nb = 2 if k == 0 else int(rng.integers(1, 4))
        if k == 0:
            cin, cout = ("t1", "f"), ("t1", "m")
        else:
            t1, t2 = rng.choice(["t1", "t1", "t2"], 2)
            g = pairs[int(rng.choice(4, p=[0.4, 0.2, 0.3, 0.1]))]
            cin, cout = (str(t1), g[0]), (str(t2), g[1])
        size = [0.1]
        bodies = []
        for i in range(nb):
            conns = []
            if i == 0:
                conns.append(_connector(rng, "a", cin[0], cin[1], size))
            if i == nb - 1:
                conns.append(_connector(rng, "b", cout[0], cout[1], size))
            bodies.append(_body(rng, f"{mid}.{i}", conns))
        if k and rng.random() < 0.3:
            bodies[int(rng.integers(nb))]["connectors"].append(
                _connector(rng, "c", "t1", str(rng.choice(["m", "f", "h"])), size))
        joints = []
        for i in range(nb - 1):
            kind = "revolute" if k == 0 else str(rng.choice(kinds))
            joints.append(_joint(rng, f"j{i}", f"{mid}.{i}", f"{mid}.{i + 1}", kind))
        if nb > 1 and rng.random() < 0.4:  # a body hanging off the way, fixed to it
            bodies.append(_body(rng, f"{mid}.x", []))
            joints.append(_joint(rng, "jx", f"{mid}.{int(rng.integers(nb))}", f"{mid}.x", "fixed"))
        module(mid, bodies, joints)
    return {"modules": mods, "ignore_collisions": "rigid"}


def write_json(path: Path, data) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(data, indent=1))
    return path
