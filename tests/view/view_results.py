"""Results for the view's tests, built in a moment (no design search): the paper's Table 1
assembly with fixed postures, and a task whose points are those postures' tool poses (so
every posture reaches its point exactly, and a failure is survived at some frozen values
and not at others)."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np

from modarm.assembly import parse_assembly, to_dh
from modarm.export.results import chain_to_dict, write_json_atomic
from modarm.geometry.rotations import pose_matrix
from modarm.task import load_task, write_toml
from modarm.task.model import TaskPoint

TABLE1 = "10/4/1 14/4/3 3/3/0 12/6/3 14/0/W"  # the paper's Table 1 (Sec. 2.4)
FIG4 = Path(__file__).parents[1] / "data" / "paper-fig4.task"


def dh_fk(rows, base, tool, q_deg) -> np.ndarray:
    """Tool pose of a ``modarm.robot/1`` D-H table at joint values (degrees): the product
    ``base * prod Rz(theta) Tz(d) Tx(a) Rx(alpha) * tool`` written out here, independent of
    modarm's kinematics."""
    T = np.array(base, dtype=float)
    for row, q in zip(rows, q_deg):
        th = math.radians(q + row.get("theta_offset_deg", 0.0))
        al = math.radians(row.get("alpha_deg", 0.0))
        d, a = row.get("d", 0.0), row.get("a", 0.0)
        ct, st, ca, sa = math.cos(th), math.sin(th), math.cos(al), math.sin(al)
        T = T @ np.array([[ct, -st * ca, st * sa, a * ct], [st, ct * ca, -ct * sa, a * st],
                          [0, sa, ca, d], [0, 0, 0, 1.0]])
    return T @ np.array(tool, dtype=float)


def _xyz_deg(R) -> tuple[float, float, float]:
    """(Xrot, Yrot, Zrot) with R = Rz Ry Rx (the paper format's convention)."""
    b = -math.asin(max(-1.0, min(1.0, R[2, 0])))
    a = math.atan2(R[2, 1], R[2, 2])
    c = math.atan2(R[1, 0], R[0, 0])
    return math.degrees(a), math.degrees(b), math.degrees(c)


def reached_design(folder: Path, *, points: int = 3, seed: int = 5, obstacles=False,
                   fault_tolerance: bool = True) -> Path:
    """Write ``folder/task.toml`` and ``folder/design.json``: the Table 1 design whose fixed
    postures reach the task's points exactly; the design marked as a fault tolerant design
    result (a ``fault_tolerance`` block) when asked. Returns the design's path."""
    fig4 = load_task(FIG4)
    asm = parse_assembly(TABLE1)
    chain = to_dh(asm, fig4.catalog, fig4.options.world_T_base)
    rng = np.random.default_rng(seed)
    q = np.degrees(rng.uniform(0.6 * chain.q_min, 0.6 * chain.q_max, (points, chain.n)))
    doc = {"schema": "modarm.design/1", "success": True, "penalty": 0.0, "evaluations": 1,
           "seed": seed, "inputs": {"task": "task.toml"}, "assembly": asm.to_json(),
           **chain_to_dict(chain)}
    pts = []
    for k in range(points):
        T = dh_fk(doc["dh"]["rows"], doc["base"], doc["tool"], q[k])
        p = TaskPoint(tuple(float(x) for x in T[:3, 3]), _xyz_deg(T[:3, :3]))
        assert np.allclose(p.world_T_point, T, atol=1e-9)
        assert np.allclose(pose_matrix(p.position, np.radians(p.rotation_deg)), T, atol=1e-9)
        pts.append(p)
    task = dataclasses.replace(fig4, points=tuple(pts),
                               obstacles=fig4.obstacles if obstacles else ())
    folder.mkdir(parents=True, exist_ok=True)
    write_toml(task, folder / "task.toml")
    doc["postures"] = [{"point": k + 1, "theta_deg": q[k].tolist(), "penalty": 0.0}
                       for k in range(points)]
    if fault_tolerance:
        doc["fault_tolerance"] = {"order": 1, "mode": "general", "achieved": 0,
                                  "confirmed": False, "points": []}
    write_json_atomic(folder / "design.json", doc)
    return folder / "design.json"
