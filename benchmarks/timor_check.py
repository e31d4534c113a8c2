#!/usr/bin/env python3
"""timor-python's own verdict on modarm's CoBRA files (run with timor's interpreter).

Not part of modarm and not a test dependency: timor-python 1.1.1 pins numpy < 2 and builds
C++ at install, so it lives in a venv of its own. Run it with that venv's python::

    /work/tvenv/bin/python benchmarks/timor_check.py solution DIR/solution-simple_PTP_1.json \\
        --task DIR/simple/PTP_1.json
    /work/tvenv/bin/python benchmarks/timor_check.py task-equal ORIGINAL.json WRITTEN.json
    /work/tvenv/bin/python benchmarks/timor_check.py tolerance CASES.json
    /work/tvenv/bin/python benchmarks/timor_check.py pairs DB/modules.json MODULE_ID ...

Each mode prints one JSON object on stdout:

* ``solution``: loads the task (``Task.from_json_file``) and the solution
  (``SolutionBase.from_json_file``, the module set found by name in the solution's folder) and
  reports ``valid`` (timor's ``SolutionTrajectory.valid``: every task constraint fulfilled),
  each goal's ``achieved`` and each constraint's ``fulfilled``, with details of a failure
  (the first time a joint limit, torque or collision is violated);
* ``task-equal``: loads two task files and reports timor's ``==`` (header, obstacles, goals,
  constraints, frames) -- an oracle for modarm's CoBRA writer;
* ``tolerance``: for each case ``{"nominal": 4x4, "real": 4x4, "pose": TOLERATED_POSE}``
  reports timor's ``ToleratedPose.valid`` -- an oracle for modarm's tolerance projections;
* ``pairs``: the serial assembly of the given modules (``ModuleAssembly.from_serial_modules``)
  and the body pairs its robot checks for self-collision (``collision.collisionPairs`` of
  ``assembly.robot``, by the DB's ``ignore_collisions``), each body as ``[module index,
  body ID]``, and the pairs in collision at q = 0 -- an oracle for modarm's pair rules.
  Visual geometry is left out of the DB read (timor loads every visual mesh file, and
  modarm ships IMPROV without them; collision is unchanged).

timor cannot import offline as installed (it downloads schemata at import). As in
``../shared/peer/timor_ga_baseline.py``, HOME is pointed at a scratch folder holding a
``timor.config`` with permissive stub schemata, and cobra-io's module-DB listing is stubbed;
JSON schema validation is therefore off.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
from pathlib import Path

SCHEMAS = ("PoseSchema", "TaskSchema", "ModuleSchema", "SolutionSchema")
# this folder holds benchmarks/cobra.py, which would shadow cobra-io's package ``cobra``
_HERE = Path(__file__).resolve().parent
sys.path[:] = [p for p in sys.path if Path(p or ".").resolve() != _HERE]


def setup_offline(home: Path, tasks: Path, robots: list[Path]) -> None:
    """A timor.config in ``home`` with stub schemata; call before importing timor."""
    stub = home / "stub_schemata"
    stub.mkdir(parents=True, exist_ok=True)
    for s in SCHEMAS:
        (stub / f"{s}.json").write_text(json.dumps({
            "$schema": "https://json-schema.org/draft/2020-12/schema",
            "$id": f"https://cobra.cps.cit.tum.de/api/schemas/{s}.json"}))
    (home / ".config").mkdir(parents=True, exist_ok=True)
    (home / ".config" / "timor.config").write_text(
        "[FILE_LOCATIONS]\n"
        f"schema_dir = {stub}\n"
        f"test_data = {tasks}\n"
        f"robots = {json.dumps([str(r) for r in robots])}\n")
    os.environ["HOME"] = str(home)
    import importlib

    importlib.import_module("cobra.robot.robot")  # cobra-io: HTTP client of cobra.cps.cit.tum.de
    sys.modules["cobra.robot.robot"].get_available_module_dbs = lambda *a, **k: set()


def _quiet():
    import logging

    import timor.utilities.logging as tlog

    tlog.getLogger().setLevel("ERROR")
    logging.getLogger().setLevel("ERROR")


def _colliding_pairs(robot, q) -> list:
    """Names of the robot's geometry pairs in collision at q (at most 5)."""
    import pinocchio as pin

    robot.update_configuration(q)
    robot._update_collision_placement()
    pin.computeCollisions(robot.model, robot.data, robot.collision, robot.collision_data,
                          robot.configuration, False)
    out = []
    geoms = robot.collision.geometryObjects
    for cp, res in zip(robot.collision.collisionPairs, robot.collision_data.collisionResults):
        if res.isCollision():
            out.append([geoms[cp.first].name, geoms[cp.second].name])
    return out[:5]


def check_solution(solution: Path, task_file: Path) -> dict:
    import numpy as np
    from timor.task import Constraints, Solution, Task

    task = Task.Task.from_json_file(task_file)
    sol = Solution.SolutionBase.from_json_file(solution, {task.id: task})
    out = {"task": task.id, "solution": str(solution), "module_set": sol.module_assembly.db.name,
           "modules": list(sol.module_assembly.original_module_ids), "dof": sol.robot.dof,
           "duration_s": float(sol.time_steps[-1]), "samples": len(sol.time_steps)}
    out["goals"] = {g.id: bool(g.achieved(sol)) for g in task.goals}
    cons = {}
    details = {}
    for c in task.constraints:
        name = type(c).__name__
        ok = bool(c.fulfilled(sol))
        cons[name] = ok
        if ok:
            continue
        robot = sol.robot
        if isinstance(c, Constraints.JointLimits):
            for kind, att in zip(c.robot_limit_types, c._robot_attributs):
                if not getattr(c, kind):
                    continue
                lim = np.asarray(getattr(robot, att))
                val = np.asarray(getattr(sol, kind))
                bad = (np.any((val < lim[0]) | (val > lim[1]), axis=1) if lim.ndim == 2
                       else np.any(np.abs(val) > lim, axis=1))
                if bad.any():
                    k = int(np.argmax(bad))
                    details[f"{name}.{kind}"] = {"first_t": float(sol.time_steps[k]),
                                                 "value": val[k].tolist(),
                                                 "limit": lim.tolist()}
        elif isinstance(c, (Constraints.CollisionFree, Constraints.SelfCollisionFree)):
            for k, t in enumerate(sol.time_steps):
                if not c.is_valid_at(sol, t):
                    details[name] = {"first_t": float(t), "pairs": _colliding_pairs(robot, sol.q[k])}
                    break
    out["constraints"] = cons
    out["details"] = details
    out["valid"] = bool(sol.valid)
    tau = np.abs(sol.torques)
    lim = np.asarray(sol.robot.joint_torque_limits)
    with np.errstate(divide="ignore", invalid="ignore"):
        out["max_torque_ratio"] = float(np.nanmax(np.where(np.isfinite(lim), tau / lim, 0.0)))
    return out


def task_equal(a: Path, b: Path) -> dict:
    import numpy as np
    from timor.task import Task

    ta, tb = Task.Task.from_json_file(a), Task.Task.from_json_file(b)
    left = list(tb.constraints)
    same_set = len(ta.constraints) == len(tb.constraints)
    for c in ta.constraints:                     # the same constraints in any order
        match = next((i for i, d in enumerate(left) if type(d) is type(c) and d == c), None)
        if match is None:
            same_set = False
            break
        left.pop(match)
    h = ("ID", "timeStepSize", "gravity")
    return {"equal": bool(ta == tb), "ids": [ta.id, tb.id],
            "parts": {"header": ta.header == tb.header,
                      "header_interpreted": all(bool(np.all(getattr(ta.header, k) ==
                                                            getattr(tb.header, k))) for k in h),
                      "obstacles": ta.obstacles == tb.obstacles,
                      "obstacle_geometry": len(ta.obstacles) == len(tb.obstacles) and all(
                          oa.collision == ob.collision for oa, ob in zip(ta.obstacles, tb.obstacles)),
                      "goals": ta.goals == tb.goals,
                      "constraints": ta.constraints == tb.constraints,
                      "constraints_any_order": same_set, "frames": ta.frames == tb.frames}}


def tolerance_cases(cases_file: Path) -> dict:
    import numpy as np
    from timor.utilities.frames import FrameTree
    from timor.utilities.tolerated_pose import ToleratedPose
    from timor.utilities.transformation import Transformation

    data = json.loads(cases_file.read_text())
    frames = FrameTree(data.get("frames", {}))
    verdicts = []
    for i, c in enumerate(data["cases"]):
        pose = ToleratedPose.from_json_data(dict(c["pose"], nominal=c["nominal"]),
                                            frames=frames, frameName=f"case{i}")
        verdicts.append(bool(pose.valid(Transformation(np.array(c["real"])))))
    return {"valid": verdicts}


def assembly_pairs(db_file: Path, module_ids: list) -> dict:
    import numpy as np
    import pinocchio as pin
    from timor.Module import ModuleAssembly, ModulesDB

    raw = json.loads(db_file.read_text())
    for m in raw.get("modules", []):
        for b in m.get("bodies", []):
            b["visual"] = []
    tmp = db_file.parent / f".timor-check-{os.getpid()}.json"   # meshes resolve beside it
    tmp.write_text(json.dumps(raw))
    try:
        db = ModulesDB.from_json_file(tmp)
    finally:
        tmp.unlink()
    assembly = ModuleAssembly.from_serial_modules(db, module_ids)
    robot = assembly.robot
    ids = list(assembly.internal_module_ids)
    geoms = robot.collision.geometryObjects

    def body(k):
        inst, b = geoms[k].name.split(".")[:2]
        return [ids.index(inst), b]

    cps = list(robot.collision.collisionPairs)
    robot.update_configuration(np.zeros(robot.dof))
    robot._update_collision_placement()
    pin.computeCollisions(robot.model, robot.data, robot.collision, robot.collision_data,
                          robot.configuration, False)
    home = [[body(cp.first), body(cp.second)] for cp, res in
            zip(cps, robot.collision_data.collisionResults) if res.isCollision()]
    return {"pairs": [[body(cp.first), body(cp.second)] for cp in cps], "home": home,
            "modules": ids}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = ap.add_subparsers(dest="mode", required=True)
    s = sub.add_parser("solution")
    s.add_argument("solution", type=Path)
    s.add_argument("--task", type=Path, required=True, help="the task file (<pkg>/<ID>.json)")
    s.add_argument("--robots", type=Path, default=None,
                   help="folder of module sets (default: the solution's folder)")
    e = sub.add_parser("task-equal")
    e.add_argument("a", type=Path)
    e.add_argument("b", type=Path)
    t = sub.add_parser("tolerance")
    t.add_argument("cases", type=Path)
    p = sub.add_parser("pairs")
    p.add_argument("db", type=Path)
    p.add_argument("modules", nargs="+")
    ap.add_argument("--home", type=Path, default=None, help="scratch HOME (default: a temp dir)")
    args = ap.parse_args()
    home = args.home or Path(tempfile.mkdtemp(prefix="timor-home-"))
    robots = [(args.robots or args.solution.parent).resolve()] if args.mode == "solution" else []
    setup_offline(home.resolve(), Path.cwd(), robots)
    import numpy  # noqa: F401  (timor's numpy, < 2)

    _quiet()
    if args.mode == "solution":
        out = check_solution(args.solution.resolve(), args.task.resolve())
    elif args.mode == "pairs":
        out = assembly_pairs(args.db.resolve(), args.modules)
    elif args.mode == "task-equal":
        out = task_equal(args.a.resolve(), args.b.resolve())
    else:
        out = tolerance_cases(args.cases.resolve())
    print(json.dumps(out))
    return 0


if __name__ == "__main__":
    sys.exit(main())
