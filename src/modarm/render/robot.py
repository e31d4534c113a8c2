"""Pictures of a design: the manipulator in its posture among the obstacles (the paper's
Fig. 5) and the penalty history of the search.

Geometry is computed with NumPy (:func:`arm_geometry`); matplotlib is imported inside the
drawing functions only, and always through the object-oriented API with the Agg canvas
(``matplotlib.figure.Figure`` + ``FigureCanvasAgg``): no pyplot, no window, no global state.

What is drawn for a posture:

- the module skeleton (:func:`modarm.assembly.skeleton_anchors` moved by
  :func:`modarm.kinematics.fk_frames`) as thick segments; a robot file without an assembly
  draws the D-H frame origins instead (and says so);
- the joints as dots on the hardware (where the module model turns by ``q_i``), each with a
  short stroke along its axis;
- the tool frame (x red, y green, z blue; z is the approach direction);
- every task point with its approach axis (an arrow along the point's z axis ending at the
  point), the drawn point highlighted; obstacle boxes as translucent faces in their true
  orientation, clipped to the view box.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from modarm.errors import RobotFileError

# colours (matplotlib names)
ARM_COLOR = "#2f4b8f"
JOINT_COLOR = "#f2a900"
BOX_COLOR = "#8c8c8c"
POINT_COLOR = "#6a6a6a"
TARGET_COLOR = "#d62728"


# --------------------------------------------------------------------------------------
# reading a result
# --------------------------------------------------------------------------------------
def load_result(path) -> dict:
    """Read a ``modarm.design/1`` (or ``modarm.robot/1``) file as a dict (RobotFileError)."""
    from modarm.export.results import read_document

    doc = read_document(path)
    if not isinstance(doc, dict):
        raise RobotFileError(f"{path}: expected a JSON object, got {type(doc).__name__}")
    schema = doc.get("schema", "modarm.robot/1")
    if not isinstance(schema, str) or schema.split("/")[0] not in ("modarm.design",
                                                                     "modarm.robot"):
        raise RobotFileError(
            f"{path}: schema: expected 'modarm.design/1' or 'modarm.robot/1', got {schema!r}")
    return doc


def check_result(doc: dict, source: str = "<result>") -> None:
    """Raise RobotFileError (one line, naming ``source``) unless ``doc`` can be drawn: a
    valid chain and at least one posture with the chain's number of angles."""
    chain = result_chain(doc, source)
    try:
        entries = posture_entries(doc)
        if not entries:
            raise RobotFileError("the result has no postures to draw (expected 'postures')")
        for e in entries:
            posture_q(doc, chain, e["point"])
        result_assembly(doc, source)
    except RobotFileError as exc:
        msg = str(exc)
        raise RobotFileError(msg if msg.startswith(source) else f"{source}: {msg}") from None


def resolve_task(doc: dict, result_path=None, task=None):
    """The Task of a result: ``task`` (a Task or a path) if given, else the file named by
    the result's ``inputs.task`` (as written, or relative to the result's folder).

    Returns None when no task is given or found. A task file that exists but is malformed
    raises TaskFileError.
    """
    from modarm.task import load_task

    if task is not None and not isinstance(task, (str, Path)):
        return task
    if task is not None:
        return load_task(task)
    inputs = doc.get("inputs")
    raw = inputs.get("task") if isinstance(inputs, dict) else None
    if not isinstance(raw, str):
        return None
    cands = [Path(raw)]
    if result_path is not None:
        cands.append(Path(result_path).parent / raw)
    for cand in cands:
        if cand.is_file():
            return load_task(cand)
    return None


def result_chain(doc: dict, source: str = "<result>"):
    """The DHChain of a result dict (its ``dh``, ``base``, ``tool`` keys)."""
    from modarm.export.results import chain_from_dict

    return chain_from_dict(doc, source)


def result_assembly(doc: dict, source: str = "<result>"):
    """The Assembly of a design result, or None for a robot file without one."""
    from modarm.export.results import assembly_from_list

    if "assembly" not in doc:
        return None
    return assembly_from_list(doc["assembly"], source)


def posture_entries(doc: dict) -> list[dict]:
    """The result's ``postures`` (dicts with ``point``, ``theta_deg``...), in point order."""
    post = doc.get("postures") or []
    if not isinstance(post, list):
        raise RobotFileError("postures: expected a list")
    out = []
    for i, p in enumerate(post):
        if not isinstance(p, dict) or "theta_deg" not in p:
            raise RobotFileError(f"postures[{i}]: expected an object with 'theta_deg'")
        out.append({**p, "point": int(p.get("point", i + 1))})
    return sorted(out, key=lambda p: p["point"])


def posture_q(doc: dict, chain, point: int) -> tuple[np.ndarray, dict]:
    """Joint angles (radians, free joints, shape (dof,)) of the posture for task point
    ``point`` (1-based, as the paper numbers them) and its posture entry."""
    entries = posture_entries(doc)
    for p in entries:
        if p["point"] == point:
            q = np.radians(np.asarray(p["theta_deg"], dtype=float))
            if q.shape == (chain.n,) and chain.dof != chain.n:
                q = q[chain.free]
            if q.shape != (chain.dof,):
                raise RobotFileError(f"postures (point {point}): expected {chain.dof} angles "
                                     f"in theta_deg, got {q.size}")
            return q, p
    have = [p["point"] for p in entries]
    raise RobotFileError(f"no posture for task point {point} (the result has points {have})")


def parse_failure(text: str) -> tuple[list[int], list[float]]:
    """``"J:ANGLE[,J:ANGLE...]"`` (joints 1-based, degrees) -> (0-based joints, radians)."""
    from modarm.errors import RequestError

    joints, angles = [], []
    for part in str(text).split(","):
        j, sep, a = part.partition(":")
        try:
            if not sep:
                raise ValueError
            joints.append(int(j) - 1)
            angles.append(math.radians(float(a)))
        except ValueError:
            raise RequestError(f"--failure: expected J:ANGLE (joint number, degrees), got "
                               f"{part!r}") from None
        if not math.isfinite(angles[-1]):
            raise RequestError(f"--failure: angle must be finite, got {a!r}")
    return joints, angles


def failure_result(doc: dict, task, joints, angles, source: str = "<result>") -> dict:
    """A copy of a design result whose postures are the ROD postures for one failure.

    The ``joints`` (0-based) are frozen at ``angles`` (radians); at every task point the best
    reduced-order posture is searched from the design's own posture (reach and obstacles,
    :func:`modarm.design.ft_penalty.failure_postures`). Each posture entry's ``penalty`` is that
    posture's reach + obstacle score (0: the failure is survived there); ``"failure"`` records
    the failure for the title.
    """
    from modarm.assembly import skeleton_anchors
    from modarm.design.ft_penalty import failure_postures
    from modarm.design.penalty import make_problem
    from modarm.errors import RequestError

    if task is None:
        raise RequestError("--failure needs the task file (give --task)")
    chain = result_chain(doc, source)
    if chain.locked.any():
        raise RequestError(f"{source}: --failure needs a design without locked joints")
    for j in joints:
        if not 0 <= j < chain.n:
            raise RequestError(f"--failure: joint {j + 1} out of range 1..{chain.n}")
    for j, a in zip(joints, angles):
        lo, hi = chain.q_min[j], chain.q_max[j]
        if not lo - 1e-9 <= a <= hi + 1e-9:
            raise RequestError(f"--failure: joint {j + 1} cannot freeze at "
                               f"{math.degrees(a):.4g} deg, outside its range "
                               f"[{math.degrees(lo):.4g}, {math.degrees(hi):.4g}]")
    assembly = result_assembly(doc, source)
    if assembly is not None:
        idx, local = skeleton_anchors(assembly, task.catalog, chain.world_T_base, chain=chain)
    else:
        idx, local = np.arange(chain.n + 1), np.zeros((chain.n + 1, 3))
    q0 = np.full((len(task.points), chain.n), np.nan)
    for e in posture_entries(doc):
        if 1 <= e["point"] <= len(task.points):
            q0[e["point"] - 1] = posture_q(doc, chain, e["point"])[0]
    q, score = failure_postures(chain, (idx, local), make_problem(task), q0, joints, angles)
    out = dict(doc)
    out["postures"] = [{"point": p + 1, "theta_deg": np.degrees(q[p]).tolist(),
                        "penalty": float(score[p])} for p in range(len(task.points))]
    out["failure"] = {"joints": [j + 1 for j in joints],
                      "angles_deg": [math.degrees(a) for a in angles],
                      "survived": [bool(s == 0.0) for s in score]}
    return out


# --------------------------------------------------------------------------------------
# geometry (NumPy only)
# --------------------------------------------------------------------------------------
def _walk_joints(assembly, catalog, world_T_base, q_full):
    """World position and axis of each joint where the module model turns by q_i."""
    from modarm.assembly import module_ops
    from modarm.assembly.to_dh import S4
    from modarm.geometry.rotations import hom_rot_z, trans_z

    T = np.asarray(world_T_base, dtype=float)
    pos, axis = [], []
    for op in module_ops(assembly, catalog):
        if op[0] == "T":
            T = T @ trans_z(op[1])
        elif op[0] == "R":
            T = T @ hom_rot_z(op[1])
        elif op[0] == "S":
            T = T @ S4
        else:
            pos.append(T[:3, 3].copy())
            axis.append(T[:3, 2].copy())
            T = T @ hom_rot_z(q_full[op[1]])
    return np.array(pos), np.array(axis)


def arm_geometry(chain, q, assembly=None, catalog=None) -> dict:
    """Everything drawn for one posture.

    Parameters
    ----------
    chain : DHChain
    q : array_like, shape (dof,)
        Module joint angles of the free joints, radians.
    assembly, catalog : optional
        The design's modules; without them the polyline is the D-H frame origins.

    Returns
    -------
    dict
        ``"skeleton"`` (P, 3) polyline; ``"joints"`` (n, 3) joint positions and
        ``"axes"`` (n, 3) unit joint axes; ``"tool"`` (4, 4) world_T_tool; ``"frames"``
        (n+1, 4, 4) D-H frames; ``"kind"``: ``"module skeleton"`` or ``"D-H origins"``.
    """
    from modarm.kinematics import fk_frames

    q = np.asarray(q, dtype=float)
    F = fk_frames(chain, q)
    tool = F[-1] @ chain.n_T_tool
    if assembly is not None and catalog is not None:
        from modarm.assembly import skeleton_anchors, skeleton_from_frames

        idx, local = skeleton_anchors(assembly, catalog, chain.world_T_base, chain=chain)
        skel = skeleton_from_frames(F, idx, local)
        joints, axes = _walk_joints(assembly, catalog, chain.world_T_base, chain.full_q(q))
        kind = "module skeleton"
    else:
        skel = np.concatenate([F[:, :3, 3], tool[None, :3, 3]])
        joints, axes = F[:-1, :3, 3], F[:-1, :3, 2]
        kind = "D-H origins"
    return {"skeleton": skel, "joints": joints, "axes": axes, "tool": tool, "frames": F,
            "kind": kind}


def box_faces(world_T_box, half_extents) -> np.ndarray:
    """The six faces of an oriented box as quadrilaterals, shape (6, 4, 3)."""
    h = np.asarray(half_extents, dtype=float)
    s = np.array([[-1, -1, -1], [1, -1, -1], [1, 1, -1], [-1, 1, -1],
                  [-1, -1, 1], [1, -1, 1], [1, 1, 1], [-1, 1, 1]], dtype=float)
    corners = (s * h) @ np.asarray(world_T_box)[:3, :3].T + np.asarray(world_T_box)[:3, 3]
    quads = [[0, 1, 2, 3], [4, 5, 6, 7], [0, 1, 5, 4], [2, 3, 7, 6], [1, 2, 6, 5], [0, 3, 7, 4]]
    return corners[np.array(quads)]


def clip_polygon(poly, lo, hi) -> np.ndarray:
    """Clip a planar convex polygon (k, 3) to the axis-aligned box ``lo..hi`` (Sutherland-
    Hodgman against its six planes); returns (m, 3), m = 0 when nothing is left."""
    pts = [np.asarray(p, dtype=float) for p in poly]
    for axis in range(3):
        for bound, sign in ((lo[axis], 1.0), (hi[axis], -1.0)):
            if not pts:
                return np.zeros((0, 3))
            out = []
            for i, cur in enumerate(pts):
                prev = pts[i - 1]
                dc, dp = sign * (cur[axis] - bound), sign * (prev[axis] - bound)
                if dc >= 0:
                    if dp < 0:
                        out.append(prev + (cur - prev) * dp / (dp - dc))
                    out.append(cur)
                elif dp >= 0:
                    out.append(prev + (cur - prev) * dp / (dp - dc))
            pts = out
    return np.array(pts) if pts else np.zeros((0, 3))


def view_bounds(points, pad: float = 0.35) -> tuple[np.ndarray, np.ndarray]:
    """An axis-aligned view box around ``points`` (N, 3), padded, at least 1 unit wide."""
    pts = np.asarray(points, dtype=float).reshape(-1, 3)
    lo, hi = pts.min(0) - pad, pts.max(0) + pad
    mid, half = 0.5 * (lo + hi), np.maximum(0.5 * (hi - lo), 0.5)
    return mid - half, mid + half


# --------------------------------------------------------------------------------------
# drawing (matplotlib imported here only)
# --------------------------------------------------------------------------------------
def _new_figure(figsize):
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=figsize, layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def draw_environment(ax, task, lo, hi, *, highlight: int | None = None, axis_len=0.25,
                     labels: bool = True) -> None:
    """Obstacles (translucent faces clipped to the view box ``lo..hi``) and task points with
    their approach axes on a 3-D axes; ``highlight`` is a 1-based point number."""
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    faces = []
    for box in task.obstacles:
        for quad in box_faces(box.world_T_box, box.half_extents):
            poly = clip_polygon(quad, lo, hi)
            if len(poly) >= 3:
                faces.append(poly)
    if faces:
        ax.add_collection3d(Poly3DCollection(faces, facecolors=BOX_COLOR, alpha=0.10,
                                             edgecolors="0.45", linewidths=0.6, zorder=1))
    for k, p in enumerate(task.points, start=1):
        T = p.world_T_point
        pos, z = T[:3, 3], T[:3, 2]
        hot = k == highlight
        col = TARGET_COLOR if hot else POINT_COLOR
        start = pos - axis_len * z
        ax.quiver(*start, *(axis_len * z), color=col, lw=2.2 if hot else 1.2,
                  arrow_length_ratio=0.35, zorder=2)
        ax.scatter(*pos, color=col, s=45 if hot else 18, depthshade=False, zorder=3)
        if hot:  # a ring that stays visible around the tool frame drawn on top of it
            ax.scatter(*pos, s=260, facecolors="none", edgecolors=col, linewidths=1.8,
                       depthshade=False, zorder=8)
        if labels:
            ax.text(*(pos + 0.07), str(k), color=col, fontsize=10 if hot else 8,
                    fontweight="bold" if hot else "normal", zorder=3)


def draw_arm(ax, geom: dict, *, lw: float = 5.0, tool_len: float = 0.25,
             color: str = ARM_COLOR) -> None:
    """The skeleton, joints (with axis strokes) and tool frame of :func:`arm_geometry`."""
    s = geom["skeleton"]
    ax.plot(s[:, 0], s[:, 1], s[:, 2], color=color, lw=lw, solid_capstyle="round", zorder=4,
            alpha=0.9)
    j, a = geom["joints"], geom["axes"]
    stroke = 0.5 * tool_len
    for p, u in zip(j, a):
        seg = np.stack([p - stroke * u, p + stroke * u])
        ax.plot(seg[:, 0], seg[:, 1], seg[:, 2], color="k", lw=1.0, alpha=0.6, zorder=5)
    ax.scatter(j[:, 0], j[:, 1], j[:, 2], color=JOINT_COLOR, edgecolors="k", s=36,
               depthshade=False, zorder=6)
    base = geom["frames"][0][:3, 3]
    ax.scatter(*base, marker="s", color="k", s=50, depthshade=False, zorder=6)
    T = geom["tool"]
    for c, col in enumerate(("tab:red", "tab:green", "tab:blue")):
        ax.quiver(*T[:3, 3], *(tool_len * T[:3, c]), color=col, lw=2.0, arrow_length_ratio=0.25,
                  zorder=7)


def _style_3d(ax, lo, hi, elev, azim):
    ax.computed_zorder = False  # boxes below, arm on top: the translucent boxes never hide it
    for axis in (ax.xaxis, ax.yaxis, ax.zaxis):
        axis.set_pane_color((1.0, 1.0, 1.0, 0.0))
        axis._axinfo["grid"]["color"] = (0.8, 0.8, 0.8, 0.6)
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_zlim(lo[2], hi[2])
    ax.set_box_aspect(tuple(hi - lo))  # equal scale on the three axes
    ax.view_init(elev=elev, azim=azim)
    ax.set_xlabel("x")
    ax.set_ylabel("y")
    ax.set_zlabel("z")


def _legend_handles(kind: str):
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    return [Line2D([], [], color=ARM_COLOR, lw=4, label=kind),
            Line2D([], [], marker="o", ls="", color=JOINT_COLOR, markeredgecolor="k",
                   label="joints (stroke: axis)"),
            Line2D([], [], color="tab:blue", lw=2, label="tool frame (x r, y g, z b)"),
            Line2D([], [], marker="o", color=TARGET_COLOR, lw=2, label="drawn task point"),
            Line2D([], [], marker="o", color=POINT_COLOR, lw=1,
                   label="task points (arrow: approach z)"),
            Patch(facecolor=BOX_COLOR, alpha=0.3, edgecolor="0.35", label="obstacles")]


def _scene_points(doc, chain, assembly, catalog, task) -> tuple[list, np.ndarray]:
    geoms = []
    for p in posture_entries(doc):
        q, entry = posture_q(doc, chain, p["point"])
        geoms.append((p["point"], entry, arm_geometry(chain, q, assembly, catalog)))
    pts = [chain.world_T_base[:3, 3][None]]
    pts += [g["skeleton"] for _, _, g in geoms]
    if task is not None:
        pts += [np.array([tp.position for tp in task.points])]
    return geoms, np.concatenate(pts)


def _posture_note(chain, entry, geom, task, point) -> str:
    bits = []
    if task is not None and 1 <= point <= len(task.points):
        from modarm.geometry.rotations import rotation_error

        T = task.points[point - 1].world_T_point
        bits.append(f"pose error {np.linalg.norm(geom['tool'][:3, 3] - T[:3, 3]):.1e}, "
                    f"{math.degrees(rotation_error(T[:3, :3], geom['tool'][:3, :3])):.2g} deg")
    if "isotropy" in entry:
        bits.append(f"isotropy {entry['isotropy']:.3f}")
    if "penalty" in entry:
        bits.append(f"penalty {entry['penalty']:.3g}")
    return ", ".join(bits)


def _title(doc, assembly) -> str:
    head = f"assembly {assembly}" if assembly is not None else "robot (D-H file)"
    bits = []
    if "success" in doc:
        bits.append("solution" if doc["success"] else "not a solution")
    if isinstance(doc.get("penalty"), (int, float)):
        bits.append(f"P_conf = {doc['penalty']:.3g}")
    if isinstance(doc.get("evaluations"), int):
        bits.append(f"{doc['evaluations']:,} evaluations")
    if "seed" in doc:
        bits.append(f"seed {doc['seed']}")
    out = head + (" (" + ", ".join(bits) + ")" if bits else "")
    fail = doc.get("failure")
    if isinstance(fail, dict) and "joints" in fail:
        what = ", ".join(f"joint {j} frozen at {a:.4g} deg"
                         for j, a in zip(fail["joints"], fail.get("angles_deg", [])))
        ok = fail.get("survived", [])
        out += (f"\nROD postures, {what}: survived at {sum(ok)} of {len(ok)} task points"
                if ok else f"\nROD postures, {what}")
    return out


def draw_design(result: dict, task=None, point: int = 1, ax=None, *, elev: float = 18.0,
                azim: float = -25.0, bounds=None, legend: bool = True):
    """Draw the design in its posture for task point ``point`` on a 3-D axes.

    Parameters
    ----------
    result : dict
        A ``modarm.design/1`` document (or ``modarm.robot/1`` with ``postures``).
    task : Task or None
        Its task (obstacles, task points, catalog); None draws the arm only.
    point : int
        1-based task point number (the paper's numbering: Fig. 5 shows point 2).
    ax : matplotlib 3-D Axes, optional
        Created on a new Agg figure if None.
    elev, azim : float
        View angles in degrees. The default looks from the front (+x, a little to the -y
        side) and slightly above, into the cross-shaped slots between the four stacked
        Fig. 4 obstacles, where the arm works (the paper's Fig. 5).
    bounds : (lo (3,), hi (3,)), optional
        View box; default: every posture's skeleton, the task points and the base, padded.

    Returns
    -------
    ax : the 3-D axes drawn on.
    """
    chain = result_chain(result)
    assembly = result_assembly(result)
    catalog = task.catalog if task is not None else None
    geoms, scene = _scene_points(result, chain, assembly, catalog, task)
    if ax is None:
        ax = _new_figure((8, 7)).add_subplot(projection="3d")
    lo, hi = view_bounds(scene) if bounds is None else bounds
    q, entry = posture_q(result, chain, point)
    geom = arm_geometry(chain, q, assembly, catalog)
    if task is not None:
        draw_environment(ax, task, lo, hi, highlight=point)
    draw_arm(ax, geom)
    _style_3d(ax, lo, hi, elev, azim)
    n_pts = len(task.points) if task is not None else len(geoms)
    note = _posture_note(chain, entry, geom, task, point)
    ax.set_title(f"task point {point} of {n_pts}" + (f"\n{note}" if note else ""),
                 fontsize=10)
    if task is None:
        ax.text2D(0.02, 0.02, "task not found: obstacles and task points not drawn",
                  transform=ax.transAxes, color="tab:red", fontsize=8)
    if legend:
        ax.legend(handles=_legend_handles(geom["kind"]), loc="upper left", fontsize=7,
                  framealpha=0.85)
    return ax


def figure_design(result: dict, task=None, point: int | None = None):
    """The whole picture as a matplotlib Figure (Agg canvas attached).

    With ``point`` given: one large 3-D view of that posture (the paper's Fig. 5) beside the
    penalty history. With ``point=None``: small multiples, one 3-D view per task point that
    has a posture (same view box and angles for all, so they compare), above the penalty
    history.
    """
    from modarm.render.history import draw_history

    assembly = result_assembly(result)
    entries = posture_entries(result)
    if not entries:
        raise RobotFileError("the result has no postures to draw (expected 'postures')")
    chain = result_chain(result)
    catalog = task.catalog if task is not None else None
    _, scene = _scene_points(result, chain, assembly, catalog, task)
    bounds = view_bounds(scene)
    if point is not None:
        fig = _new_figure((14, 6.8))
        gs = fig.add_gridspec(1, 2, width_ratios=[1.35, 1])
        ax = fig.add_subplot(gs[0, 0], projection="3d")
        draw_design(result, task, point, ax, bounds=bounds)
        draw_history(fig.add_subplot(gs[0, 1]), result.get("history"))
    else:
        k = len(entries)
        cols = min(4, k)
        rows = math.ceil(k / cols)
        fig = _new_figure((3.6 * cols, 3.3 * rows + 4.0))
        gs = fig.add_gridspec(rows + 1, cols, height_ratios=[3.3] * rows + [3.6])
        for i, e in enumerate(entries):
            ax = fig.add_subplot(gs[i // cols, i % cols], projection="3d")
            draw_design(result, task, e["point"], ax, bounds=bounds, legend=False)
            ax.set_title(f"point {e['point']}", fontsize=9)
            ax.tick_params(labelsize=6)
            for lab in (ax.xaxis.label, ax.yaxis.label, ax.zaxis.label):
                lab.set_fontsize(7)
        hax = fig.add_subplot(gs[rows, :])
        draw_history(hax, result.get("history"))
        kind = "module skeleton" if assembly is not None and task is not None else "D-H origins"
        fig.legend(handles=_legend_handles(kind), loc="outside lower center", ncols=6,
                   fontsize=8)
    fig.suptitle(_title(result, assembly), fontsize=12)
    return fig


def render_design(result_path, out_png, point: int | None = None, task=None,
                  dpi: int = 110, failure=None) -> Path:
    """Read a result file and write its picture as PNG.

    Parameters
    ----------
    result_path : path
        ``modarm.design/1`` result (or ``modarm.robot/1`` with postures).
    out_png : path
        Image to write (format from the suffix; PNG by default).
    point : int or None
        1-based task point; None draws all postures as small multiples.
    task : path or Task, optional
        Default: the result's ``inputs.task``.
    dpi : int
    failure : (joints, angles) or None
        Draw the ROD postures for this failure (0-based joints, radians; see
        :func:`failure_result`) instead of the design's own postures.

    Returns
    -------
    Path of the image written.
    """
    doc = load_result(result_path)
    check_result(doc, str(result_path))
    t = resolve_task(doc, result_path, task)
    if failure is not None:
        doc = failure_result(doc, t, failure[0], failure[1], str(result_path))
    fig = figure_design(doc, t, point)
    out = Path(out_png)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=dpi)
    return out
