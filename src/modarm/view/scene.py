"""What the 3-D view shows, as plain JSON-ready data (NumPy only; no HTML here).

A *scene* is one input file of ``modarm view``:

- a design (``modarm.design/1``, or a ``modarm.robot/1`` with postures): the robot at each
  task point, the obstacles, the task frames, and, for a chosen failure, the ROD postures
  over the frozen value (:func:`failure_sweep`);
- an FTWS cross-section (``modarm.ftws/1``): the fault tolerant samples of the plane, the
  traced boundary, the robot at its zero posture;
- a trajectory (``modarm.trajectory/1``): the path and the robot along the joint
  trajectory, and the alternate trajectory after the failure it was asked for.

Geometry is sent as the robot's *model* once (anchors and shapes on the D-H frames, as the
library holds them: :meth:`modarm.robot.Robot.skeleton_anchors`, ``joint_anchors``, the
collision bodies of :mod:`modarm.design.bodies`) and, per posture, its D-H frames from
:func:`modarm.kinematics.fk_frames`; the page composes ``frame @ local`` itself, so that
every number it draws comes from modarm's kinematics. Lengths are in the task's unit,
angles in degrees, joints numbered from 1.

Matrices are sent as their top three rows, row-major (12 numbers), rounded to
:data:`DIGITS` decimals.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from modarm.errors import RequestError, RobotFileError

#: decimals kept in the page (lengths and rotation entries)
DIGITS = 5
#: triangles kept of all mesh obstacles of a scene together (decimated above)
MESH_BUDGET = 6000
#: triangles kept of one convex piece of a robot body (its hull, decimated above)
PIECE_BUDGET = 160
#: frozen value step of the failure sweep, degrees (prismatic joints: 1/36 of the stroke)
STEP_DEG = 5.0


def _r(x) -> list:
    """Rounded nested lists of an array (JSON-ready)."""
    return np.round(np.asarray(x, dtype=float), DIGITS).tolist()


def _m12(T) -> list:
    """A (4, 4) pose as its top three rows, row-major, rounded: 12 numbers."""
    return _r(np.asarray(T, dtype=float)[:3, :].reshape(12))


def _frames12(F) -> list:
    """D-H frames (n+1, 4, 4) as one flat list of 12 numbers per frame."""
    F = np.asarray(F, dtype=float)
    return _r(F[:, :3, :].reshape(-1))


# --------------------------------------------------------------------------- meshes

def decimate_mesh(vertices, faces, budget: int) -> tuple[np.ndarray, np.ndarray]:
    """A triangle mesh reduced to at most ``budget`` triangles by vertex clustering.

    Vertices are snapped to the centres of mass of the cells of a cubic grid over the
    mesh's bounding box; triangles whose corners fall into fewer than three cells vanish,
    and duplicates are dropped. The cell size grows (by 1.25) until the budget holds, so
    every vertex of the result lies within one cell diagonal of an input vertex. A mesh
    within the budget is returned unchanged.

    Parameters
    ----------
    vertices : ndarray, shape (V, 3)
    faces : ndarray of int, shape (F, 3)
    budget : int
        At least 4.

    Returns
    -------
    vertices : ndarray, shape (V', 3)
    faces : ndarray of int, shape (F', 3), F' <= budget
    """
    v = np.asarray(vertices, dtype=float).reshape(-1, 3)
    f = np.asarray(faces, dtype=np.int64).reshape(-1, 3)
    if len(f) <= budget:
        return v, f
    lo, hi = v.min(0), v.max(0)
    span = float(np.max(hi - lo)) or 1.0
    cells = max(2.0, math.sqrt(budget / 2.0))   # a closed surface: about 2 c^2 triangles
    while True:
        h = span / cells
        key = np.floor((v - lo) / h).astype(np.int64)
        _, cell_of, counts = np.unique(key, axis=0, return_inverse=True, return_counts=True)
        cell_of = cell_of.reshape(-1)
        centre = np.zeros((counts.size, 3))
        np.add.at(centre, cell_of, v)
        centre /= counts[:, None]
        g = cell_of[f]
        keep = (g[:, 0] != g[:, 1]) & (g[:, 1] != g[:, 2]) & (g[:, 0] != g[:, 2])
        g = g[keep]
        if len(g):   # the same triangle twice (either winding kept once)
            _, first = np.unique(np.sort(g, axis=1), axis=0, return_index=True)
            g = g[np.sort(first)]
        if len(g) <= budget or cells <= 2.0:
            used, new = np.unique(g, return_inverse=True)
            return centre[used], new.reshape(-1, 3)
        cells = max(2.0, cells / 1.25)


def _hull(points) -> np.ndarray:
    """Triangles (T, 3) of the convex hull of ``points`` (indices into them); empty when
    the points are flat or too few."""
    from scipy.spatial import ConvexHull, QhullError

    try:
        return np.asarray(ConvexHull(points).simplices, dtype=np.int64)
    except (QhullError, ValueError):
        return np.zeros((0, 3), dtype=np.int64)


# --------------------------------------------------------------------------- shapes

def _shape_prims(arr, world: bool) -> list[dict]:
    """Primitives of a :class:`~modarm.geometry.shapes.ShapeArrays`.

    Each is ``{"t": "box"|"cyl"|"sph"|"cap"|"tri", ...}`` with its pose ``T`` (12 numbers)
    in the frame ``f`` that carries it (``-1``: the world); a capsule has its two ends
    ``a`` (frame ``f``) and ``b`` (frame ``fb``); a convex piece its hull as ``v`` (flat
    vertices in its own frame) and ``i`` (flat triangle indices).
    """
    from modarm.geometry import shapes as gs

    out = []
    for k in range(arr.n):
        kind = int(arr.kind[k])
        prm = arr.params[k]
        f = -1 if world else int(arr.frame[k])
        T = arr.local_T[k]
        if kind == gs.SPHERE:
            out.append({"t": "sph", "f": f, "T": _m12(T), "r": _r(prm[0])})
        elif kind == gs.CAPSULE:
            fb = -1 if world else int(arr.frame_b[k])
            out.append({"t": "cap", "f": f, "fb": fb, "a": _r(prm[1:4]), "b": _r(prm[4:7]),
                        "r": _r(prm[0])})
        elif kind == gs.BOX:
            out.append({"t": "box", "f": f, "T": _m12(T), "h": _r(prm[:3])})
        elif kind == gs.CYLINDER:
            out.append({"t": "cyl", "f": f, "T": _m12(T), "r": _r(prm[0]), "hh": _r(prm[1])})
        else:
            v = arr.verts[arr.vstart[k]:arr.vstart[k] + arr.vcount[k]]
            tri = _hull(v)
            if len(tri) == 0:
                continue
            used = np.unique(tri)
            remap = np.full(len(v), -1, dtype=np.int64)
            remap[used] = np.arange(used.size)
            vv, tt = decimate_mesh(v[used], remap[tri], PIECE_BUDGET)
            out.append({"t": "tri", "f": f, "T": _m12(T), "v": _r(vv.reshape(-1)),
                        "i": tt.reshape(-1).tolist()})
    return out


def obstacle_prims(task, budget: int = MESH_BUDGET) -> tuple[list[dict], list[str]]:
    """The task's obstacles as primitives in the world, and notes (meshes decimated).

    Boxes, spheres, cylinders and capsules exactly; every triangle mesh decimated
    (:func:`decimate_mesh`) to its share of ``budget`` triangles (by its size).
    """
    from modarm.design.bodies import task_obstacles
    from modarm.geometry import shapes as gs

    shapes, meshes = task_obstacles(task)
    prims = _shape_prims(gs.pack(shapes), world=True) if shapes else []
    notes = []
    total = sum(len(m.faces) for m in meshes)
    for m in meshes:
        share = max(4, int(budget * len(m.faces) / max(total, 1)))
        v, f = decimate_mesh(m.vertices, m.faces, share)
        if len(f) < len(m.faces):
            notes.append(f"mesh {m.name or 'obstacle'}: {len(m.faces):,} triangles drawn as "
                         f"{len(f):,} (vertex clustering)")
        prims.append({"t": "tri", "f": -1, "T": _m12(np.eye(4)), "v": _r(v.reshape(-1)),
                      "i": f.reshape(-1).tolist(), "mesh": True})
    return prims, notes


# --------------------------------------------------------------------------- the robot

def robot_model(robot, task) -> dict:
    """The robot's drawing model on its D-H frames.

    ``n``, ``prismatic``; ``skeleton`` (``frame`` (P,), ``local`` (P*3)) - the module
    skeleton, or the D-H origins (``kind`` says which); ``joints`` (``frame`` (n,),
    ``local`` (n*3)) - where each joint sits, its axis the z axis of its frame; ``tool``
    (12: n_T_tool); ``bodies`` - the collision shapes with their real volume where the
    task or the module database gives them (else empty); ``radius`` - the link radius of
    the paper's capsules, or None.
    """
    chain = robot.chain
    skel = robot.skeleton_anchors(task) if robot.assembly is not None else None
    if skel is not None:
        idx, local = skel
        kind = "module skeleton"
        jidx, jloc = robot.joint_anchors(task)
    else:
        idx, local = np.arange(chain.n + 1), np.zeros((chain.n + 1, 3))
        kind = "D-H origins"
        jidx, jloc = np.arange(chain.n), np.zeros((chain.n, 3))
    bodies, radius = [], None
    if skel is not None:
        bodies, radius = _bodies(robot, task)
    return {"n": int(chain.n), "prismatic": [bool(p) for p in chain.prismatic],
            "kind": kind, "skeleton": {"frame": [int(i) for i in idx], "local": _r(
                np.asarray(local).reshape(-1))},
            "joints": {"frame": [int(i) for i in jidx], "local": _r(np.asarray(jloc).reshape(-1))},
            "tool": _m12(chain.n_T_tool), "bodies": bodies, "radius": radius}


def _bodies(robot, task) -> tuple[list[dict], float | None]:
    """Body primitives on D-H frames (a module database's geometry), or the radius of the
    paper's capsules (the task's ``link_radius``; None when 0 or no task)."""
    from modarm.design.bodies import kit_bodies
    from modarm.geometry.collision import robot_shapes

    if robot.uses_module_db:
        bodies, _ = kit_bodies(robot.model, robot.db)
        if not any(b.shapes for b in bodies):
            return [], None
        return _shape_prims(robot_shapes(bodies), world=False), None
    r = 0.0 if task is None else float(task.options.link_radius)
    return [], (r if r > 0.0 else None)


def _target_prims(task) -> list[dict]:
    return [{"T": _m12(p.world_T_point), "label": str(k)}
            for k, p in enumerate(task.points, start=1)]


def _extent(points) -> list:
    pts = np.asarray(points, dtype=float).reshape(-1, 3)
    pts = pts[np.all(np.isfinite(pts), axis=1)]
    if len(pts) == 0:
        pts = np.zeros((1, 3))
    return [_r(pts.min(0)), _r(pts.max(0))]


# --------------------------------------------------------------------------- failures

def sweep_values(chain, joint: int, step_deg: float = STEP_DEG) -> np.ndarray:
    """The frozen values of ``joint`` (0-based) the view offers: both ends of its range
    and the multiples of ``step_deg`` degrees between them (none within a quarter step of
    an end, so neighbours are at most 1.25 steps apart) (the circle, -180..180, without limits or with a
    range of a full turn or more: a revolute joint's pose repeats every turn; a prismatic
    joint's stroke in 36 steps). Radians (lengths)."""
    lo, hi = float(chain.q_min[joint]), float(chain.q_max[joint])
    if bool(chain.prismatic[joint]):
        if not (math.isfinite(lo) and math.isfinite(hi)):
            raise RequestError(f"joint {joint + 1}: a prismatic joint needs a finite stroke "
                               "to sweep its frozen value")
        return np.linspace(lo, hi, 37)
    if not (math.isfinite(lo) and math.isfinite(hi)) or hi - lo >= 2 * math.pi:
        lo, hi = -math.pi, math.pi
    step = math.radians(step_deg)
    k0, k1 = math.ceil(lo / step - 1e-9), math.floor(hi / step + 1e-9)
    # the multiples of the step, less those within a quarter step of an end, and both ends
    inner = [k * step for k in range(k0, k1 + 1)
             if lo + 0.25 * step < k * step < hi - 0.25 * step]
    return np.array([lo, *inner, hi])


def failure_sweep(robot, task, joint: int, values=None, step_deg: float = STEP_DEG) -> dict:
    """The ROD postures of every task point with ``joint`` (0-based) frozen at each value.

    For each point, the sweep starts at the value nearest the point's own (fault-free)
    joint value, from the design's posture, and continues outwards in both directions,
    each solve starting from its neighbour's solution (continuation), through
    :func:`modarm.design.ft_penalty.failure_postures` (the reach, and the design's bodies
    against the obstacles and each other with the free joints' holding torques when the task
    has them, else its skeleton against the box obstacles; its fixed restarts when the
    continuation start fails).

    Returns
    -------
    dict
        ``values`` (A,) radians or lengths; ``q`` (A, K, n) postures; ``score`` (A, K) the
        reach + physical score (0: survived); ``obstacle`` (A, K) its physical part (with
        bodies: their depths into the obstacles and each other plus the torque term; else
        the skeleton's penetration depths into the box obstacles);
        ``miss`` (A, K) position error of the tool (lengths); ``angle_miss`` (A, K)
        orientation error (radians).
    """
    from modarm.design.ft_penalty import failure_postures
    from modarm.design.penalty import make_problem
    from modarm.geometry.rotations import rotation_error
    from modarm.kinematics import fk

    chain = robot.chain
    vals = sweep_values(chain, joint, step_deg) if values is None else np.asarray(values, float)
    anchors = robot.skeleton_anchors(task)
    if anchors is None:
        anchors = (np.arange(chain.n + 1), np.zeros((chain.n + 1, 3)))
    body = robot.task_body(task)
    K, A, n = len(task.points), len(vals), chain.n
    q = np.full((A, K, n), np.nan)
    score = np.full((A, K), np.nan)
    for p in range(K):
        if p + 1 not in robot.points:
            continue
        q0 = robot.posture(p + 1)
        sub = dataclasses.replace(task, points=(task.points[p],))
        problem = make_problem(sub)
        i0 = int(np.argmin(np.abs(vals - q0[joint])))
        for order in (range(i0, A), range(i0 - 1, -1, -1)):
            start = q0
            for i in order:
                qi, si = failure_postures(chain, anchors, problem, start[None], [joint],
                                          [vals[i]], body=body)
                q[i, p], score[i, p] = qi[0], si[0]
                start = qi[0]
    T = fk(chain, np.where(np.isfinite(q), q, 0.0))
    targets = np.stack([pt.world_T_point for pt in task.points])
    miss = np.linalg.norm(T[..., :3, 3] - targets[None, :, :3, 3], axis=-1)
    ang = np.array([[rotation_error(targets[p, :3, :3], T[i, p, :3, :3]) for p in range(K)]
                    for i in range(A)]).reshape(A, K)
    bad = ~np.all(np.isfinite(q), axis=-1)
    miss[bad] = np.nan
    ang[bad] = np.nan
    obstacle = (_penetration(chain, anchors, task, q) if body is None
                else _physical(robot, task, joint, q))
    return {"values": vals, "q": q, "score": score, "obstacle": obstacle,
            "blocked": ("enters an obstacle" if body is None
                        else "collides (an obstacle or itself) or overloads a joint"),
            "miss": miss, "angle_miss": ang}


def _physical(robot, task, joint, q) -> np.ndarray:
    """The physical part of the score at postures q (A, K, n) with ``joint`` failed: the
    bodies' depths into the obstacles and each other plus the holding-torque term
    (:mod:`modarm.design.posture_check`, the terms the fault tolerance term counts), (A, K)."""
    from modarm.design.posture_check import posture_check

    pc = posture_check(task, robot.assembly)
    locked = np.zeros(q.shape[-1], dtype=bool)
    locked[joint] = True
    flat = q.reshape(-1, q.shape[-1])
    ok = np.all(np.isfinite(flat), axis=1)
    out = np.full(flat.shape[0], np.nan)
    if ok.any():
        out[ok] = pc(locked, flat[ok])
    return out.reshape(q.shape[:2])


def _penetration(chain, anchors, task, q) -> np.ndarray:
    """The skeleton's penetration into the task's box obstacles at postures q (A, K, n),
    as the fault tolerance term counts it (:func:`modarm.geometry.boxes
    .skeleton_penetration` with the task's link radius), shape (A, K)."""
    from modarm.assembly import skeleton_from_frames
    from modarm.design.penalty import make_problem
    from modarm.geometry.boxes import skeleton_penetration
    from modarm.kinematics import fk_frames

    pb = make_problem(task)
    out = np.zeros(q.shape[:2])
    if len(pb.boxes_T) == 0:
        return out
    for i in range(q.shape[0]):
        for p in range(q.shape[1]):
            if not np.all(np.isfinite(q[i, p])):
                out[i, p] = np.nan
                continue
            pts = skeleton_from_frames(fk_frames(chain, q[i, p]), *anchors)
            out[i, p] = skeleton_penetration(pts, pb.boxes_T, pb.boxes_half, pb.radius)
    return out


# --------------------------------------------------------------------------- scenes

def _design_title(robot) -> str:
    doc = robot.document or {}
    text = robot.assembly_text
    bits = [f"assembly {text}" if text else robot.name]
    if "success" in doc:
        bits.append("solution" if doc["success"] else "not a solution")
    if isinstance(doc.get("evaluations"), int):
        bits.append(f"{doc['evaluations']:,} evaluations")
    ft = doc.get("fault_tolerance")
    if isinstance(ft, dict) and isinstance(ft.get("order"), int):
        bits.append(f"fault tolerance order {ft['order']} asked, {ft.get('achieved', 0)} "
                    "achieved")
    return ", ".join(bits)


def is_fault_tolerant_design(robot) -> bool:
    """The result comes from a fault tolerant design search (``fault_tolerance`` block)."""
    return isinstance((robot.document or {}).get("fault_tolerance"), dict)


def design_scene(robot, task, *, failures="auto", step_deg: float = STEP_DEG,
                 name: str | None = None) -> dict:
    """The scene of a design (see the module docstring).

    Parameters
    ----------
    robot : modarm.robot.Robot
        With postures.
    task : Task or None
        Its task (obstacles, task frames, the catalog of a paper design); None draws the
        robot from its D-H frames only.
    failures : "auto", "all", "none" or a list of 0-based joints
        Which joints get a failure sweep: "auto" every joint of a fault tolerant design
        result, none otherwise.
    step_deg : float
        The sweep's step.
    """
    from modarm.kinematics import fk_frames

    chain = robot.chain
    model = robot_model(robot, task)
    notes = []
    if task is None:
        notes.append("task file not found: obstacles and task frames are not drawn")
    if model["kind"] == "D-H origins":
        notes.append("no module skeleton (no assembly, or its task not found): the D-H "
                     "frame origins are drawn")
    elif not model["bodies"] and model["radius"] is None:
        notes.append("links drawn as tubes of a nominal radius: the task gives no link "
                     "volume (link_radius 0)")
    pts = [chain.world_T_base[:3, 3][None]]
    postures = []
    for e in robot.posture_entries():
        q = robot.posture(e["point"])
        F = fk_frames(chain, q)
        pts.append(F[:, :3, 3])
        note = []
        if isinstance(e.get("penalty"), (int, float)):
            note.append(f"penalty {e['penalty']:.3g}")
        if isinstance(e.get("isotropy"), (int, float)):
            note.append(f"isotropy {e['isotropy']:.3f}")
        postures.append({"point": int(e["point"]), "F": _frames12(F), "note": ", ".join(note)})
    if not postures:   # a robot file (modarm dh --json): its zero posture
        F = fk_frames(chain, np.zeros(chain.dof))
        pts.append(F[:, :3, 3])
        postures.append({"point": 0, "F": _frames12(F), "note": "q = 0 (the file has no "
                                                                "postures)"})
        failures = "none"
    obstacles, targets = [], []
    if task is not None:
        obstacles, mesh_notes = obstacle_prims(task)
        notes += mesh_notes
        targets = _target_prims(task)
        pts.append(np.array([p.world_T_point[:3, 3] for p in task.points]))
    joints = _failure_joints(robot, task, failures)
    sweeps, rod_pts = [], []
    for j in joints:
        s = failure_sweep(robot, task, j, step_deg=step_deg)
        pr = bool(chain.prismatic[j])
        frames = []
        for i in range(len(s["values"])):
            row = []
            for p in range(len(task.points)):
                qi = s["q"][i, p]
                if not np.all(np.isfinite(qi)):
                    row.append(None)
                    continue
                F = fk_frames(chain, qi)
                row.append(_frames12(F))
                rod_pts.append(F[:, :3, 3])
            frames.append(row)
        sweeps.append({"joint": j + 1, "prismatic": pr,
                       "values": _r(s["values"] if pr else np.degrees(s["values"])),
                       "F": frames, "score": _nan_none(s["score"]),
                       "obstacle": _nan_none(s["obstacle"]), "blocked": s["blocked"],
                       "miss": _nan_none(s["miss"]),
                       "angle_miss_deg": _nan_none(np.degrees(s["angle_miss"]))})
    if rod_pts:   # the view's box holds most of the ROD postures too (not every outlier)
        rp = np.concatenate(rod_pts)
        pts.append(np.percentile(rp, [10.0, 90.0], axis=0))
    return {"kind": "design", "name": name or robot.source, "title": _design_title(robot),
            "notes": notes, "robot": model, "obstacles": obstacles, "targets": targets,
            "postures": postures, "failures": sweeps, "extent": _extent(np.concatenate(pts)),
            "step_deg": step_deg}


def _nan_none(a) -> list:
    a = np.asarray(a, dtype=float)
    out = np.round(a, 6).astype(object)
    out[~np.isfinite(a)] = None
    return out.tolist()


def _failure_joints(robot, task, failures) -> list[int]:
    chain = robot.chain
    if task is None or failures == "none":
        return []
    if failures == "auto":
        failures = "all" if is_fault_tolerant_design(robot) else "none"
        if failures == "none":
            return []
    if chain.locked.any():
        raise RequestError(f"{robot.source}: a failure sweep needs a design without locked "
                           "joints")
    if failures == "all":
        return list(range(chain.n))
    out = []
    for j in failures:
        if not 0 <= int(j) < chain.n:
            raise RequestError(f"--failures: joint {int(j) + 1} out of range 1..{chain.n}")
        out.append(int(j))
    return sorted(set(out))


def ftws_scene(doc: dict, source: str) -> dict:
    """The scene of a ``modarm.ftws/1`` document: its robot (D-H origins, zero posture),
    the fault tolerant samples of the cross-section as cells, the traced boundary."""
    from modarm.export.results import chain_from_dict
    from modarm.kinematics import fk_frames

    pts = _array(doc, "points", source, (-1, 3))
    inside = doc.get("fault_tolerant")
    if not isinstance(inside, list) or len(inside) != len(pts) or any(
            not isinstance(b, bool) for b in inside):
        raise RobotFileError(f"{source}: fault_tolerant: expected one true/false per point "
                             f"({len(pts)}), got {_show(inside)}")
    sampling = doc.get("sampling") if isinstance(doc.get("sampling"), dict) else {}
    plane = sampling.get("plane", "xz")
    axes = {"xz": (0, 2, 1), "xy": (0, 1, 2), "yz": (1, 2, 0)}
    if plane not in axes:
        raise RobotFileError(f"{source}: sampling.plane: expected one of xz, xy, yz, got "
                             f"{_show(plane)}")
    robot_doc = doc.get("robot")
    if not isinstance(robot_doc, dict):
        raise RobotFileError(f"{source}: robot: expected an object with 'dh', got "
                             f"{_show(robot_doc)}")
    chain = chain_from_dict(robot_doc, f"{source}: robot")
    iu, iv, iw = axes[plane]
    g = int(round(math.sqrt(len(pts)))) or 1
    cell = _cell_size(pts[:, iu], pts[:, iv])
    bnd = doc.get("boundary") or []
    b = _array(doc, "boundary", source, (-1, 2)) if bnd else np.zeros((0, 2))
    w = float(pts[0, iw]) if len(pts) else 0.0
    B = np.zeros((len(b), 3))
    B[:, iu], B[:, iv], B[:, iw] = b[:, 0], b[:, 1], w
    F = fk_frames(chain, np.zeros(chain.dof))
    model = {"n": int(chain.n), "prismatic": [bool(p) for p in chain.prismatic],
             "kind": "D-H origins",
             "skeleton": {"frame": list(range(chain.n + 1)), "local": [0.0] * (3 * chain.n + 3)},
             "joints": {"frame": list(range(chain.n)), "local": [0.0] * (3 * chain.n)},
             "tool": _m12(chain.n_T_tool), "bodies": [], "radius": None}
    summary = doc.get("summary") if isinstance(doc.get("summary"), dict) else {}
    title = (f"order-{doc.get('order')} FTWS of {_spec(robot_doc)}, plane {plane}: "
             f"{summary.get('inside', sum(inside))} of {len(pts)} samples fault tolerant")
    return {"kind": "ftws", "name": source, "title": title,
            "notes": ["robot drawn at its zero posture (D-H frame origins)"],
            "robot": model, "postures": [{"point": 0, "F": _frames12(F), "note": "q = 0"}],
            "obstacles": [], "targets": [], "failures": [],
            "ftws": {"plane": plane, "axes": [iu, iv, iw], "cell": _r(cell),
                     "inside": _r(pts[np.asarray(inside, bool)].reshape(-1)),
                     "boundary": _r(B.reshape(-1)), "grid": g},
            "view": {"xz": {"az": -75, "el": 12}, "xy": {"az": -90, "el": 70},
                     "yz": {"az": -15, "el": 12}}[plane],
            "extent": _extent(np.concatenate([pts[np.asarray(inside, bool)], B,
                                              F[:, :3, 3]]))}


def _cell_size(u, v) -> list:
    out = []
    for c in (u, v):
        d = np.diff(np.unique(np.round(c, 9)))
        out.append(float(d.min()) if d.size else 0.1)
    return out


def trajectory_scene(doc: dict, source: str) -> dict:
    """The scene of a ``modarm.trajectory/1`` document: the path, the robot along its
    joint trajectory (D-H origins), and the alternate trajectory after the failure."""
    from modarm.export.results import chain_from_dict
    from modarm.kinematics import fk_frames

    robot_doc = doc.get("robot")
    if not isinstance(robot_doc, dict):
        raise RobotFileError(f"{source}: robot: expected an object with 'dh', got "
                             f"{_show(robot_doc)}")
    chain = chain_from_dict(robot_doc, f"{source}: robot")
    path = np.asarray(_array(doc, "path", source, None))
    if path.ndim != 2 or path.shape[1] not in (2, 3) or len(path) < 2:
        raise RobotFileError(f"{source}: path: expected rows of 2 or 3 numbers, got shape "
                             f"{path.shape}")
    P = np.zeros((len(path), 3))
    P[:, :path.shape[1]] = path
    theta = doc.get("theta_deg") or []
    q = (np.radians(_array(doc, "theta_deg", source, (-1, chain.dof))) if theta
         else np.zeros((0, chain.dof)))
    model = {"n": int(chain.n), "prismatic": [bool(p) for p in chain.prismatic],
             "kind": "D-H origins",
             "skeleton": {"frame": list(range(chain.n + 1)), "local": [0.0] * (3 * chain.n + 3)},
             "joints": {"frame": list(range(chain.n)), "local": [0.0] * (3 * chain.n)},
             "tool": _m12(chain.n_T_tool), "bodies": [], "radius": None}
    samples = [{"F": _frames12(fk_frames(chain, qi))} for qi in q]
    pts = [P, chain.world_T_base[:3, 3][None]]
    pts += [fk_frames(chain, qi)[:, :3, 3] for qi in q[:: max(1, len(q) // 40)]]
    alternate = None
    alt = doc.get("alternate")
    if isinstance(alt, dict) and alt.get("theta_deg"):
        qa = np.radians(_array(alt, "theta_deg", f"{source}: alternate", (-1, chain.dof)))
        alternate = {"joint": int(alt.get("joint", 0)), "sample": alt.get("sample"),
                     "frozen_deg": alt.get("frozen_deg"), "min_sigma": alt.get("min_sigma"),
                     "samples": [{"F": _frames12(fk_frames(chain, qi))} for qi in qa]}
    if doc.get("fault_tolerant"):
        title = (f"fault tolerant trajectory: sigma_min >= {doc.get('margin', float('nan')):.4g}"
                 f" along the path, {len(q)} samples")
    else:
        title = f"no fault tolerant trajectory: {doc.get('reason')}"
    return {"kind": "trajectory", "name": source, "title": title, "notes": [],
            "robot": model, "postures": [], "obstacles": [], "targets": [], "failures": [],
            "trajectory": {"path": _r(P.reshape(-1)), "samples": samples,
                           "alternate": alternate},
            "view": {"az": -60, "el": 55 if path.shape[1] == 2 else 20},
            "extent": _extent(np.concatenate(pts))}


def _spec(robot_doc) -> str:
    s = robot_doc.get("spec")
    return s if isinstance(s, str) else "the robot"


def _show(value, limit: int = 40) -> str:
    text = repr(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."


def _array(doc, key, source, shape) -> np.ndarray:
    """``doc[key]`` as a finite float array (reshaped), else one line naming the key."""
    value = doc.get(key)
    try:
        a = np.asarray(value, dtype=float)
        if shape is not None:
            a = a.reshape(shape)
    except (TypeError, ValueError):
        want = f"an array of shape {shape}" if shape else "an array of numbers"
        raise RobotFileError(f"{source}: {key}: expected {want}, got {_show(value)}") from None
    if not np.all(np.isfinite(a)):
        raise RobotFileError(f"{source}: {key}: expected finite numbers, got a NaN or an "
                             "infinity")
    return a


__all__ = ["DIGITS", "MESH_BUDGET", "STEP_DEG", "decimate_mesh", "design_scene",
           "failure_sweep", "ftws_scene", "is_fault_tolerant_design", "obstacle_prims",
           "robot_model", "sweep_values", "trajectory_scene"]
