"""CoBRA solutions: a design, its module set and a timed trajectory, as timor-python checks them.

:func:`export_cobra` (library) and :func:`export_design_file` (for ``modarm export
design.json --cobra DIR``) write into ``DIR``:

* ``DIR/<solution>.json``: the CoBRA solution -- ``taskID``, ``version``, the author fields
  (``author``, ``email``, ``affiliation``, ``publication``, ``date``, ``computationTime``,
  ``processorName``, ``notes``, ``tags``), ``costFunction``/``cost`` (``"cyc"``: the cycle
  time), ``moduleSet``, ``moduleOrder``, ``moduleConnection`` ``[[i, connector, i + 1,
  connector], ...]``, ``baseConnection`` ``[[0, base connector, 0]]``, ``basePose`` (timor's
  base placement) and ``trajectory {t, q, dq, ddq, goal2time}``;
* ``DIR/<moduleSet>/modules.json``: the module database it names (timor finds a set by its
  folder's name), with the mesh files it refers to.

**The module set.** A design over a module database names that database; its file is copied
byte for byte, with its mesh files. Visual meshes that are not there (modarm ships IMPROV
without its 5 MB of visual STLs) are left out of the copy's ``visual`` lists, which timor would
otherwise refuse to load (a note says so; kinematics, dynamics and collision geometry are
unchanged). A design over the paper's catalog names the catalog exported as a CoBRA module set
(:func:`modarm.modules.paper_db` with ``expanded=True``: each mounting orientation a rotated
copy of a link's output connector), ``modarm-paper-<digest>``.

**Conventions bridged.** timor's base placement is its base connector's pose turned by
``Rx(180 deg)``; the base body is ``placement . Rx(180 deg) . inverse(C_base)``, so the
placement written is ``base body . C_base . Rx(180 deg)`` (the task's nominal base pose
exactly when that is within 1e-12 of it). A joint that the chain passes from child to parent
has modarm's joint value q and timor's ``-q`` (timor keeps the joint's axis); the trajectory is
written in timor's values and planned within the limits both conventions allow.

**The trajectory** is :func:`modarm.motion.plan_trajectory`: through the design's postures in
the goals' order, on the task's time step, within the joints' position, velocity and
acceleration limits, at rest at every goal, collision free against the task's obstacles.
When the task limits torques (``joint`` part ``tau``), the path avoids postures the joints
cannot hold at rest within their limits less their Coulomb friction (the planner's
:class:`~modarm.motion.trajectory.HoldingChecker`), and every move is slowed down until the
torques of timor's model (:mod:`modarm.motion.dynamics`) are within the modules' limits; a
posture that already needs more at rest, or a move that does even at the slowest timing
(friction does not vanish with speed), is reported in the notes (the design's torque
requirement holds its postures at rest with the task's payload). Within the limits, moves
are timed to keep ``0.9`` of them where that is possible, the limit itself otherwise. When
the design counts its bodies (:func:`modarm.design.bodies.needs_bodies`), every check of the
trajectory is the bodies' against every obstacle (meshes included) and against each other
(:mod:`modarm.motion.bodies`, sampled), and each time sample is re-checked. When no path
joins two of the design's postures (parts of the free joint space that a self-collision
band separates), revolute joint values are first written whole turns apart where that is
nearer the previous goal's (:func:`_unwrapped`, the same poses), then the goals get other
postures around one goal kept as designed -- the first, else each later one in turn
(:func:`_reposed`); the notes say so.
"""

from __future__ import annotations

import datetime
import hashlib
import json
import math
import os
import shutil
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from modarm._io import write_text_atomic
from modarm._version import __version__
from modarm.errors import RequestError, RobotFileError

#: timor's cost function abbreviation of the cycle time
CYCLE_TIME = "cyc"
#: two base placements closer than this are the same (the task's nominal is written)
SAME_BASE = 1e-12
_RX180 = np.diag([1.0, -1.0, -1.0, 1.0])


@dataclass(frozen=True, eq=False)
class CobraSolution:
    """A design as a CoBRA solution, ready to write (see the module docstring).

    Attributes
    ----------
    data : dict
        The solution JSON.
    module_set : str
        ``moduleSet``: the folder name of the module database.
    db_file : Path or None
        The database file to copy (None: ``db_json`` is written).
    db_json : dict or None
        The database JSON to write (the paper catalog, or a copy without missing meshes).
    mesh_files : tuple of (Path, str)
        Mesh files to copy: source and path relative to the database's folder.
    trajectory : modarm.motion.Trajectory
        In modarm's joint values.
    signs : ndarray, shape (n,)
        timor's joint value over modarm's (+1, or -1 for a joint passed child to parent).
    notes : tuple of str
    """

    data: dict
    module_set: str
    db_file: Path | None
    db_json: dict | None
    mesh_files: tuple
    trajectory: object
    signs: np.ndarray
    notes: tuple = field(default=())


def _chain_and_db(task, assembly):
    """(chain, db, module_set, db_file, db_json, meshes, notes) of a design."""
    from modarm.modules import paper_chain, paper_db
    from modarm.modules.cobra_db import db_to_json

    if task.uses_module_db:
        db = task.catalog.db
        if db is None:
            raise RequestError(f"{task.source}: the task's module database is not loaded")
        if any(c.symmetry > 1 for m in db for c in m.connectors):
            raise RequestError(f"{db.source}: connectors with mounting orientations (a symmetry "
                               "table) cannot be named in a CoBRA solution; read the database "
                               "without one")
        src = Path(db.source)
        name = src.parent.name
        raw = json.loads(src.read_text(encoding="utf-8"))
        meshes, dropped = _mesh_files(raw, src.parent)
        notes = []
        db_json = None
        if dropped:
            db_json = raw
            notes.append(f"{src}: {dropped} visual mesh file(s) are not there; the exported "
                         f"copy of {name} leaves them out (collision meshes, kinematics and "
                         "dynamics unchanged)")
        return assembly, db, name, (None if dropped else src), db_json, meshes, notes
    db = paper_db(task.catalog, expanded=True)
    chain = paper_chain(assembly, task.catalog, expanded=True)
    data = db_to_json(db)
    digest = hashlib.sha256(json.dumps(data, sort_keys=True).encode()).hexdigest()[:10]
    return chain, db, f"modarm-paper-{digest}", None, data, (), []


def _mesh_files(raw: dict, folder: Path) -> tuple[list, int]:
    """Mesh files of a DB's JSON that exist, as (source, relative path); drops visual
    geometries whose file is missing (in place) and returns how many were dropped."""
    found = []
    dropped = 0
    for m in raw.get("modules", []):
        for b in m.get("bodies", []):
            for key in ("collision", "visual"):
                geoms = b.get(key)
                if geoms is None:
                    continue
                single = isinstance(geoms, dict)
                items = [geoms] if single else list(geoms)
                keep = []
                for g in items:
                    f = g.get("parameters", {}).get("file") if isinstance(g, dict) else None
                    if not f:
                        keep.append(g)
                        continue
                    rel = f.removeprefix("package://")
                    path = folder / rel
                    if path.exists():
                        found.append((path, rel))
                        keep.append(g)
                    elif key == "visual":
                        dropped += 1
                    else:
                        raise RequestError(f"{folder / 'modules.json'}: collision mesh {rel} is "
                                           "not there; timor cannot load the set without it")
                if key == "visual" and len(keep) != len(items):
                    b[key] = keep if not single else (keep[0] if keep else [])
    return found, dropped


def _signs(chain, db) -> np.ndarray:
    """+1 per joint the chain passes parent to child, -1 child to parent (chain order)."""
    from modarm.modules.chain import validate_chain

    out = []
    for r in validate_chain(chain, db):
        out += [1.0 if fwd else -1.0 for _, fwd in r.passage.movable()]
    return np.array(out)


def _placement(chain, db, body_pose, nominal) -> np.ndarray:
    """timor's base placement for the base body at ``body_pose``."""
    from modarm.modules.chain import world_connector

    C = world_connector(db[chain[0].module]).pose
    P = np.asarray(body_pose, dtype=float) @ C @ _RX180
    N = np.asarray(nominal, dtype=float)
    return N.copy() if np.max(np.abs(P - N)) <= SAME_BASE else P


def _m(T) -> list:
    return [[float(x) for x in row] for row in np.asarray(T, dtype=float)]


def solution_for_design(task, assembly, postures, *, seed: int = 0, author=("modarm",),
                        email=("",), affiliation=("",), computation_time: float = -1.0,
                        date: str | None = None, notes: str = "") -> CobraSolution:
    """A design as a CoBRA solution with its trajectory (not written; see :func:`export_cobra`).

    Parameters
    ----------
    task : Task
        The design's task (a CoBRA task, or a paper/TOML task: its ID is then the name of
        the task file written beside the solution, see :func:`export_cobra`).
    assembly : Assembly or Chain
        The design: Table 1 rows (paper catalog) or a chain of the task's module database.
    postures : array_like, shape (K, n)
        A posture per task point, in the task's point order (radians; prismatic: length).
    seed : int
        Seeds the trajectory's detours.

    Raises
    ------
    RequestError
        The postures do not meet the task's points (a design that is not a solution), or
        the design cannot be written as CoBRA.
    TrajectoryError
        No trajectory was found.
    """
    from modarm.kinematics.reference import fk_ref
    from modarm.modules import compile_chain
    from modarm.motion import Scene, TrajectoryError, plan_trajectory, skeleton_of
    from modarm.task.tolerance import tolerance_excess

    chain, db, module_set, db_file, db_json, meshes, out_notes = _chain_and_db(task, assembly)
    model = compile_chain(chain, db, task.options.world_T_base)
    Q = np.asarray(postures, dtype=float)
    n = model.dof
    if Q.shape != (len(task.points), n):
        raise RequestError(f"expected a posture of {n} joint values per task point "
                           f"({len(task.points)}), got shape {Q.shape}")
    # the postures must meet the task's points (each with its own tolerance)
    frames = task.frame_poses()
    reached = fk_ref(model.dh, Q)
    ids = task.point_ids
    for k, p in enumerate(task.points):
        ex = float(tolerance_excess(reached[k], p.world_T_point, p.tolerance_in(task.options),
                                    task.options.characteristic_length, frames))
        if ex > 0.0:
            raise RequestError(f"point {ids[k]}: the design's posture misses it by {ex:.3g} "
                               "(not a solution; nothing to export)")
    signs = _signs(chain, db)
    lo, hi = model.dh.q_min.copy(), model.dh.q_max.copy()
    rev = signs < 0
    lo[rev] = np.maximum(lo[rev], -model.dh.q_max[rev]) + 0.0
    hi[rev] = np.minimum(hi[rev], -model.dh.q_min[rev]) + 0.0
    order = task.point_order()
    skel = skeleton_of(task, assembly)
    torque = limit = hold = statics = None
    if "tau" in task.requirements.joint and np.isfinite(model.peak_torque).any():
        from modarm.motion.dynamics import Dynamics

        dyn = Dynamics.of_chain(model, db, task.gravity)
        torque, statics = dyn.torques, dyn.gravity_torques
        limit = model.peak_torque
        # a moving joint needs its Coulomb friction on top of the static torque, even at the
        # slowest timing: the path's postures are held within what is left
        hold = np.maximum(limit - np.abs(dyn.coulomb), 0.0)
    from modarm.design.bodies import body_problem, needs_bodies

    body = (body_problem(task, model.dh, chain_model=model, db=db) if needs_bodies(task)
            else None)
    scene = Scene.from_task(task) if body is None else None
    goal_ids = [ids[k] for k in order]

    def plan(P):
        return plan_trajectory(skel, scene, P, goal_ids, dt=task.time_step, q_min=lo,
                               q_max=hi, velocity=model.velocity,
                               acceleration=model.acceleration, seed=seed, torque=torque,
                               torque_limit=limit, hold=hold, statics=statics, body=body)

    P = Q[list(order)]
    try:
        traj = plan(P)
    except TrajectoryError as e:
        traj = None
        # the same poses by joint values a full turn apart, nearer the previous goal's
        P, wrap_notes = _unwrapped(P, lo, hi, model.dh.prismatic, [ids[k] for k in order])
        for k in np.flatnonzero(np.any(P != Q[list(order)], axis=1)):
            p = task.points[order[k]]
            if float(tolerance_excess(fk_ref(model.dh, P[k]), p.world_T_point,
                                      p.tolerance_in(task.options),
                                      task.options.characteristic_length, frames)) > 0.0:
                P[k] = Q[order[k]]        # the limit's rounding moved it out: keep it
                wrap_notes = [x for x in wrap_notes if not x.startswith(f"goal {ids[order[k]]}:")]
        if wrap_notes:
            try:
                traj = plan(P)
                out_notes += wrap_notes
            except TrajectoryError:
                traj = None
        # other postures near one goal kept as designed: the first, then each later one
        for anchor in range(len(P) if traj is None else 0):
            try:
                redo = _reposed(task, model, skel, scene, body, P, list(order), lo, hi, torque,
                                limit, seed, anchor)
            except (RequestError, ValueError):  # e.g. a chain whose limits cannot be sampled
                redo = None
            if redo is None or np.array_equal(redo[0], P):  # P itself failed above
                continue
            try:
                traj = plan(redo[0])
                out_notes += wrap_notes + redo[1]
                break
            except TrajectoryError:
                traj = None
        if traj is None:
            if not rev.any():
                raise e from None
            joints = ", ".join(str(j + 1) for j in np.flatnonzero(rev))
            raise TrajectoryError(f"{e} (joints {joints} are passed child to parent: timor "
                                  "reads them as -q, so their limits are what both "
                                  "conventions allow)") from None
    placement = _placement(chain, db, model.base_pose, task.world_T_base)
    elements = list(chain)
    base_conn = _base_connector(chain, db)
    header = task.cobra.get("header", {}) if isinstance(task.cobra, dict) else {}
    data = {
        "taskID": task.task_id,
        "version": header.get("version", "2023"),
        "author": list(author), "email": list(email), "affiliation": list(affiliation),
        "publication": "",
        "date": date or datetime.date.today().strftime("%Y-%m-%d"),
        "computationTime": float(computation_time),
        "processorName": "",
        "notes": notes or f"modarm {__version__}: design and trajectory (seed {seed})",
        "tags": ["modarm"],
        "costFunction": CYCLE_TIME,
        "cost": traj.duration,
        "moduleSet": module_set,
        "moduleOrder": [e.module for e in elements],
        "moduleConnection": [[i - 1, elements[i - 1].out_connector, i, elements[i].in_connector]
                             for i in range(1, len(elements))],
        "baseConnection": [[0, base_conn, 0]],
        "basePose": [_m(placement)],
        "trajectory": {"t": [float(x) for x in traj.t],
                       "q": (traj.q * signs).tolist(),
                       "dq": (traj.dq * signs).tolist(),
                       "ddq": (traj.ddq * signs).tolist(),
                       "goal2time": dict(traj.goal_times)},
    }
    if "tau" in task.requirements.joint and torque is None:
        out_notes.append("the task limits joint torques but the modules give no torque limit: "
                         "not checked")
    if torque is not None:
        for t, j, r in traj.static_overload:
            out_notes.append(f"joint {j + 1} needs {r:.2f} times its torque limit at t = "
                             f"{t:.2f} s, at rest or moving as slowly as the trajectory may: "
                             "timor will reject the solution")
        if traj.torque_ratio is not None and traj.torque_ratio > 1.0 and not traj.static_overload:
            out_notes.append(f"the torques reach {traj.torque_ratio:.2f} times a joint's limit: "
                             "timor will reject the solution")
    return CobraSolution(data=data, module_set=module_set, db_file=db_file, db_json=db_json,
                         mesh_files=tuple(meshes), trajectory=traj, signs=signs,
                         notes=tuple(out_notes))


#: how far past a limit a joint value a full turn away may round and be clipped back
WRAP_TOLERANCE = 1e-9


def _nearest_turns(q, ref, lo, hi, rev):
    """``q`` (..., n) with each revolute joint (``rev``) moved by whole turns (the same pose)
    to the value within the limits nearest ``ref``'s (values that round past a limit by at
    most :data:`WRAP_TOLERANCE` are clipped to it)."""
    q = np.array(q, dtype=float)
    two_pi = 2.0 * math.pi
    turns = np.round((ref - q) / two_pi)
    for extra in (0.0, -1.0, 1.0):
        cand = q + (turns + extra) * two_pi
        ok = rev & (cand >= lo - WRAP_TOLERANCE) & (cand <= hi + WRAP_TOLERANCE) & \
            (np.abs(cand - ref) < np.abs(q - ref))
        q = np.where(ok, np.clip(cand, lo, hi), q)
    return q


def _unwrapped(P, lo, hi, prismatic, goal_ids):
    """The postures with each revolute joint's value replaced, goal after goal, by the one a
    whole number of turns away (the same pose) within the limits and nearest the previous
    goal's value (:func:`_nearest_turns`; a design may hold one goal at +pi and the next at
    -pi, a full turn of the joint apart). Returns (postures, notes): a note per goal changed."""
    P = np.array(P, dtype=float)
    rev = ~np.asarray(prismatic, dtype=bool)
    notes = []
    for k in range(1, P.shape[0]):
        q = _nearest_turns(P[k], P[k - 1], lo, hi, rev)
        changed = np.flatnonzero(q != P[k])
        if changed.size:
            notes.append(f"goal {goal_ids[k]}: joint(s) {', '.join(str(j + 1) for j in changed)}"
                         " written whole turns from the design's values (the same pose), "
                         "nearer the previous goal's")
            P[k] = q
    return P, notes


#: IK starts per goal when the design's postures cannot be joined (:func:`_reposed`)
REPOSE_STARTS = 48


def _reposed(task, model, skel, scene, body, P, order, lo, hi, torque, limit, seed,
             anchor: int = 0):
    """Other postures for the goals, when no path joins the design's.

    The design's postures meet every goal, but two of them can lie in different parts of
    the free joint space (a self-collision band across a joint's whole range, with limits
    short of a full turn: PTP_1 IMPROV seed 8, PTP_3 geometric primitives seed 1). The goal
    ``anchor`` (in the order reached) keeps its posture; goal by goal away from it (the
    later ones in the order reached, then the earlier ones backwards), the inverse
    kinematics from starts around the neighbour's posture (the goal before, or after when
    going backwards) gives postures that meet the goal's tolerance, within the limits, free
    of obstacles and self-collision and held within the torque limits at rest; the one
    nearest (skeleton motion bound, revolute joints by whole turns to their nearest value)
    the neighbour's replaces the design's when the design's is not joined to it by a
    straight free segment (it may be the design's again). Returns (postures in the order
    reached, notes), or None when a goal has no such posture.
    """
    from modarm.kinematics.ik import ik, random_q
    from modarm.kinematics.reference import fk_ref
    from modarm.motion.bodies import BodyChecker
    from modarm.motion.trajectory import PathChecker
    from modarm.task.tolerance import tolerance_excess

    checker = BodyChecker(skel, body) if body is not None else PathChecker(skel, scene)
    rng = np.random.default_rng(seed)
    frames = task.frame_poses()
    out = [np.array(x, dtype=float) for x in P]
    notes = []
    ids = task.point_ids
    span = np.where(np.isfinite(hi - lo), hi - lo, 2.0 * np.pi)
    rev = ~np.asarray(model.dh.prismatic, dtype=bool)
    fin = None if torque is None else np.isfinite(limit)
    steps = [(k, k - 1) for k in range(anchor + 1, len(P))] + \
        [(k, k + 1) for k in range(anchor - 1, -1, -1)]
    for k, nb in steps:
        prev = out[nb]
        if checker.segment_free(prev, P[k]):
            continue
        pt = task.points[order[k]]
        starts = np.vstack([prev, prev + rng.normal(scale=0.15, size=(REPOSE_STARTS - 1,
                                                                       prev.size)) * span])
        starts = np.vstack([np.clip(starts, lo, hi),
                            random_q(model.dh, (REPOSE_STARTS,), rng)])
        # the IK aims at the nominal pose; a start that stalls within the tolerance box (a
        # goal at the edge of the workspace) is as good as one that converges
        q = _nearest_turns(ik(model.dh, pt.world_T_point, starts, space="pose").q, prev, lo,
                           hi, rev)
        ok = (np.all((q >= lo) & (q <= hi), axis=1)
              & (tolerance_excess(fk_ref(model.dh, q), pt.world_T_point,
                                  pt.tolerance_in(task.options),
                                  task.options.characteristic_length, frames) <= 0.0))
        if body is not None:
            ok &= checker.depth(q) == 0.0
        else:
            ok &= np.array([checker.posture_free(x) for x in q], dtype=bool)
        if torque is not None:
            tau = np.abs(torque(q, np.zeros_like(q), np.zeros_like(q)))[:, fin]
            ok &= np.all(tau <= limit[fin], axis=1)
        q = q[ok]
        if q.size == 0:
            return None
        d = skel.motion_bound(q - prev)
        best = q[int(np.argmin(d))]
        out[k] = best
        which = "previous" if nb < k else "next"
        notes.append(f"goal {ids[order[k]]}: no free path joins the design's posture to the "
                     f"{which} goal's; reached with another posture (inverse kinematics, the "
                     f"nearest to the {which} goal's): {np.round(best, 4).tolist()}")
    return np.array(out), notes


def _base_connector(chain, db) -> str:
    from modarm.modules.chain import world_connector

    return world_connector(db[chain[0].module]).id


def write_solution(sol: CobraSolution, out_dir, name: str | None = None) -> list[Path]:
    """Write the solution and its module set into ``out_dir``; returns the files written."""
    from modarm.task.cobra_format import dumps

    out = Path(out_dir)
    name = name or f"solution-{str(sol.data['taskID']).replace('/', '_')}"
    written = [write_text_atomic(out / f"{name}.json", dumps(sol.data))]
    db_dir = out / sol.module_set
    db_path = db_dir / "modules.json"
    if sol.db_file is not None:
        db_dir.mkdir(parents=True, exist_ok=True)
        if not (db_path.exists() and os.path.samefile(db_path, sol.db_file)):
            tmp = db_dir / ".modules.json.tmp"
            shutil.copyfile(sol.db_file, tmp)
            os.replace(tmp, db_path)
    else:
        write_text_atomic(db_path, json.dumps(sol.db_json, indent=2, allow_nan=True) + "\n")
    written.append(db_path)
    for src, rel in sol.mesh_files:
        dst = db_dir / rel
        if dst.exists() and os.path.samefile(src, dst):
            continue
        dst.parent.mkdir(parents=True, exist_ok=True)
        shutil.copyfile(src, dst)
        written.append(dst)
    return written


def export_cobra(task, assembly, postures, out_dir, *, seed: int = 0, task_file: bool = True,
                 **header) -> tuple[CobraSolution, list[Path]]:
    """Write a design as a CoBRA solution into ``out_dir`` (see the module docstring).

    With ``task_file`` the task is written beside it too, as ``out_dir/<ID>.json``
    (:func:`modarm.task.write_cobra`; a CoBRA task gives back its file's values), so that
    ``out_dir`` holds everything timor needs to check the solution. A task without a CoBRA ID
    (a paper or TOML task) gets its file's name as ID. ``header`` goes to
    :func:`solution_for_design` (author fields, computation time, date, notes).

    Returns
    -------
    (CobraSolution, list of Path)
        The solution and the files written.
    """
    import dataclasses

    from modarm.task.cobra_format import write_cobra

    written = []
    if task.task_id is None:
        stem = Path(task.source).stem
        task = dataclasses.replace(task, task_id=stem if stem and stem != "<memory>" else "task")
    if task_file:
        if not isinstance(task.task_id, str):
            raise RequestError(f"{task.source}: an integer taskID (older CoBRA files) cannot "
                               "be written where timor 1.1.1 can load it")
        task_path = Path(out_dir) / f"{task.task_id}.json"
        written += write_cobra(task, task_path, settings=False)
        written += _task_meshes(task, task_path, Path(out_dir))
    sol = solution_for_design(task, assembly, postures, seed=seed, **header)
    return sol, written + write_solution(sol, out_dir)


def _task_meshes(task, task_path: Path, out_dir: Path) -> list[Path]:
    """Copy the task's mesh obstacles beside the written task (``out_dir/<file>``, where
    timor looks for them) and drop the visual meshes that are not there from the written
    file (the collision mesh is what timor checks). Returns the files copied."""
    import shutil

    copied = []
    for ob in task.obstacles:
        if getattr(ob, "kind", None) != "mesh":
            continue
        src = Path(ob.path or ob.file)
        dst = out_dir / ob.file
        if src.exists() and src.resolve() != dst.resolve():
            dst.parent.mkdir(parents=True, exist_ok=True)
            shutil.copyfile(src, dst)
            copied.append(dst)
    doc = json.loads(task_path.read_text(encoding="utf-8"))
    changed = False
    for o in doc.get("obstacles", []):
        vis = o.get("visual")
        if vis is None:
            continue
        items = [vis] if isinstance(vis, dict) else list(vis)
        keep = [g for g in items if not (isinstance(g, dict) and g.get("type") == "mesh"
                                         and not (out_dir / g.get("parameters", {})
                                                  .get("file", "")).exists())]
        if len(keep) != len(items):
            changed = True
            if keep:
                o["visual"] = keep if isinstance(vis, list) else keep[0]
            else:
                o.pop("visual")
    if changed:
        write_text_atomic(task_path, json.dumps(doc, indent=2) + "\n")
    return copied


def _design_parts(doc: dict, source: str):
    """(assembly or chain, postures in radians/lengths, modules_file or None) of a design."""
    from modarm.assembly import assembly_from_json as assembly_from_list

    a = doc.get("assembly")
    postures = doc.get("postures")
    if not isinstance(postures, list):
        raise RobotFileError(f"{source}: postures: expected a list, got {postures!r}")
    if isinstance(a, dict):
        from modarm.modules import ChainError, assembly_from_json

        try:
            chain, modules_file, _ = assembly_from_json(a)
        except ChainError as e:
            raise RobotFileError(f"{source}: {e}") from None
        rows = []
        for i, p in enumerate(postures):
            v = p.get("joint_values") if isinstance(p, dict) else None
            if not isinstance(v, list):
                raise RobotFileError(f"{source}: postures[{i}].joint_values: expected a list")
            rows.append(v)
        return chain, rows, modules_file, "file"
    assembly = assembly_from_list(a, source)
    rows = []
    for i, p in enumerate(postures):
        v = p.get("theta_deg") if isinstance(p, dict) else None
        if not isinstance(v, list):
            raise RobotFileError(f"{source}: postures[{i}].theta_deg: expected a list")
        rows.append([math.radians(x) for x in v])
    return assembly, rows, None, "radians"


def export_design_file(design_file, out_dir, *, task=None, seed: int | None = None, **header
                       ) -> tuple[CobraSolution, list[Path]]:
    """``modarm export design.json --cobra DIR``: a ``modarm.design/1`` file as a CoBRA
    solution. ``task`` (a path or Task) defaults to the design's ``task`` input; a module
    database design reads its ``assembly.modules_file``."""
    from modarm.export.results import read_document
    from modarm.task import Task, load_task

    source = str(design_file)
    doc = read_document(design_file)
    if doc.get("schema") != "modarm.design/1":
        raise RobotFileError(f"{source}: expected a modarm.design/1 file, got schema "
                             f"{doc.get('schema')!r}")
    if not doc.get("success", False):
        raise RequestError(f"{source}: the design is not a solution (success false): nothing "
                           "to export")
    assembly, rows, modules_file, unit = _design_parts(doc, source)
    if not isinstance(task, Task):
        path = task if task is not None else (doc.get("inputs") or {}).get("task", doc.get("task"))
        if not path:
            raise RobotFileError(f"{source}: names no task file; give the task")
        kw = {"modules": modules_file} if str(path).lower().endswith(".json") and \
            modules_file else {}
        task = load_task(path, **kw)
    if unit == "file":
        from modarm.modules import compile_chain

        model = compile_chain(assembly, task.catalog.db, task.options.world_T_base)
        Q = np.array([model.q_from_file(r) for r in rows])
    else:
        Q = np.array(rows, dtype=float)
    wall = doc.get("wall_s")
    header.setdefault("computation_time", float(wall) if isinstance(wall, (int, float)) else -1.0)
    return export_cobra(task, assembly, Q, out_dir,
                        seed=int(doc.get("seed", 0)) if seed is None else seed, **header)


__all__ = ["CYCLE_TIME", "CobraSolution", "export_cobra", "export_design_file",
           "solution_for_design", "write_solution"]
