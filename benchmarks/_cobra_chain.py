"""A small CoBRA module-chain assembler for the geometry benchmark (not modarm's module model).

Builds a serial robot from a CoBRA/timor module JSON (``tests/data/geometry/
geometric_primitive_modules.json``) by the rules of its format: child body = parent body .
C_out . Rx(180 deg) . inverse(C_in); inside a module, child = parent . poseParent . Rz(q) .
poseChild; the tool is the end effector's ``eef`` connector. It returns what the collision
and statics layers take: a D-H chain (``dh_from_axes``), bodies anchored to D-H frames
(``rigid_anchors``) with their shapes, masses and centres of mass, and the adjacent body
pairs. modarm's own module model (``modarm.modules``) is built elsewhere; this is only a
benchmark fixture.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from modarm.geometry import collision as gc
from modarm.geometry import shapes as gs
from modarm.kinematics.dh_extract import dh_from_axes, rigid_anchors

RX180 = np.diag([1.0, -1.0, -1.0, 1.0])


def load_db(path) -> dict:
    return {m["header"]["ID"]: m for m in json.loads(Path(path).read_text())["modules"]}


def assemble(db: dict, ids, base_pose=None):
    """(chain, bodies, adjacent, masses, coms) of the module chain ``ids`` (base first)."""
    P_conn = None  # world pose of the parent's free (male) connector
    axes, prismatic, qmin, qmax = [], [], [], []
    world_bodies, frame_idx, bodies_json = [], [], []
    adjacent = []
    base = np.eye(4) if base_pose is None else np.asarray(base_pose, float)
    tcp = None
    n_joints = 0
    for k, mid in enumerate(ids):
        mod = db[mid]
        body = {b["ID"]: b for b in mod["bodies"]}
        conns = {c["ID"]: (b["ID"], np.array(c["pose"], float), c)
                 for b in mod["bodies"] for c in b["connectors"]}
        c_in = next((c for c in conns.values() if c[2]["gender"] == "f"), None)
        c_out = next((c for c in conns.values() if c[2]["gender"] == "m"
                      and c[2]["type"] != "eef"), None)
        if k == 0:
            in_body, W_in = c_out[0], base
        else:
            in_body = c_in[0]
            W_in = P_conn @ RX180 @ np.linalg.inv(c_in[1])
        W = {in_body: W_in}
        first_body = len(world_bodies)
        world_bodies.append(W_in)
        frame_idx.append(n_joints)
        bodies_json.append(body[in_body])
        if k > 0:
            adjacent.append((first_body - 1, first_body))  # across the connector
        for j in mod.get("joints", []):  # the module's joints, parent -> child
            par = W[j["parent"]]
            A = par @ np.array(j["poseParent"], float)
            axes.append((A[:3, 3].copy(), A[:3, 2].copy()))
            prismatic.append(j["type"] == "prismatic")
            qmin.append(j["limits"]["positionLower"])
            qmax.append(j["limits"]["positionUpper"])
            n_joints += 1
            W[j["child"]] = A @ np.array(j["poseChild"], float)
            world_bodies.append(W[j["child"]])
            frame_idx.append(n_joints)
            bodies_json.append(body[j["child"]])
            adjacent.append((len(world_bodies) - 2, len(world_bodies) - 1))
        if c_out is not None:
            P_conn = W[c_out[0]] @ c_out[1]
        eef = next((c for c in conns.values() if c[2]["type"] == "eef"), None)
        if eef is not None:
            tcp = W[eef[0]] @ eef[1]
    chain, frames0 = dh_from_axes(base, axes, tcp, prismatic=prismatic, q_min=qmin,
                                  q_max=qmax, name="-".join(ids))
    fTb = rigid_anchors(frames0, frame_idx, np.array(world_bodies))
    bodies = [gc.Body(int(f), tuple(s for g in b["collision"] for s in gs.from_cobra(g)), T,
                      b["ID"])
              for f, T, b in zip(frame_idx, fTb, bodies_json)]
    masses = np.array([b["mass"] for b in bodies_json])
    coms = np.array([(T @ np.append(b["r_com"], 1.0))[:3]
                     for T, b in zip(fTb, bodies_json)])  # in the D-H frame
    return chain, bodies, adjacent, np.array(frame_idx), masses, coms
