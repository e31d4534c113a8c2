"""Pictures of a design: the manipulator in its posture among the obstacles (the paper's
Fig. 5) and the penalty history of the search.

Geometry is computed with NumPy (:func:`arm_geometry`); matplotlib is imported inside the
drawing functions only, and always through the object-oriented API with the Agg canvas
(``matplotlib.figure.Figure`` + ``FigureCanvasAgg``): no pyplot, no window, no global state.

What is drawn for a posture, all of it from the library (:class:`modarm.robot.Robot`: the
design's anchors on the D-H frames, moved by :func:`modarm.kinematics.fk_frames`):

- the module skeleton (:meth:`~modarm.robot.Robot.skeleton_anchors`: the paper catalog's
  module model, or a module database's connector and joint origins) as thick segments; a
  robot file without an assembly, or whose task is not found, draws the D-H frame origins
  instead (and says so);
- the joints as dots on the hardware (:meth:`~modarm.robot.Robot.joint_anchors`), each with
  a short stroke along its axis, labelled J1..Jn (the CLI's numbering; joints whose dots
  coincide share a label, "J5-7"); for a failure (:func:`failure_result`) the frozen joints
  are crossed out in red and each view says whether the point survives, or by how much the
  tool misses it;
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
FROZEN_COLOR = "#e8001c"


# --------------------------------------------------------------------------------------
# the robot drawn
# --------------------------------------------------------------------------------------
def as_robot(result, source: str = "<result>"):
    """A :class:`~modarm.robot.Robot` from a Robot, a result file or a result dict (checked
    value by value, RobotFileError naming ``source``)."""
    from modarm.robot import Robot, check_robot_document, load_robot

    if isinstance(result, Robot):
        return result
    if isinstance(result, dict):
        from modarm.export.results import chain_from_dict

        check_robot_document(result, source)
        kind = "design" if str(result.get("schema", "")).startswith("modarm.design") else "robot"
        return Robot(chain_from_dict(result, source), source, kind, result)
    return load_robot(result)


def check_result(robot) -> None:
    """Raise RobotFileError (one line, naming the file) unless the robot can be drawn: at
    least one posture with the chain's number of values, and a readable assembly."""
    if not robot.posture_entries():
        raise RobotFileError(f"{robot.source}: the result has no postures to draw (expected "
                             "'postures')")
    for p in robot.points:
        robot.posture(p)
    robot.assembly  # noqa: B018 - parses it (one line if it is malformed)


def parse_failure(text: str, chain=None) -> tuple[list[int], list[float]]:
    """``"J:ANGLE[,J:ANGLE...]"`` (joints 1-based, degrees) -> (0-based joints, radians).

    With the ``chain``, the value of a prismatic joint is a length (kept as it is).
    """
    from modarm.errors import RequestError

    joints, angles = [], []
    for part in str(text).split(","):
        j, sep, a = part.partition(":")
        try:
            if not sep:
                raise ValueError
            joints.append(int(j) - 1)
            prismatic = (chain is not None and 0 <= joints[-1] < chain.n
                         and bool(chain.prismatic[joints[-1]]))
            angles.append(float(a) if prismatic else math.radians(float(a)))
        except ValueError:
            raise RequestError(f"--failure: expected J:ANGLE (joint number, degrees), got "
                               f"{part!r}") from None
        if not math.isfinite(angles[-1]):
            raise RequestError(f"--failure: angle must be finite, got {a!r}")
    return joints, angles


def failure_result(result, task, joints, values, source: str = "<result>") -> dict:
    """A copy of a design's document whose postures are the ROD postures for one failure.

    The ``joints`` (0-based) are frozen at ``values`` (radians; lengths for prismatic
    joints); the postures come from :meth:`modarm.robot.Robot.failure_postures`. Each
    posture's ``penalty`` is its reach + obstacle score (0: the failure is survived there);
    ``"failure"`` records the failure for the title.
    """
    from modarm.errors import RequestError

    if task is None:
        raise RequestError("--failure needs the task file (give --task)")
    robot = as_robot(result, source)
    q, score = robot.failure_postures(task, joints, values)
    chain = robot.chain
    out = dict(robot.document or {})
    posts = []
    for p in range(len(task.points)):
        entry = {"point": p + 1, "penalty": float(score[p])}
        if robot.uses_module_db:
            entry["joint_values"] = np.where(chain.prismatic, q[p], np.degrees(q[p])).tolist()
        else:
            entry["theta_deg"] = np.degrees(q[p]).tolist()
        posts.append(entry)
    out["postures"] = posts
    out["failure"] = {"joints": [j + 1 for j in joints],
                      "angles_deg": [float(v) if chain.prismatic[j] else math.degrees(v)
                                     for j, v in zip(joints, values)],
                      "survived": [bool(s == 0.0) for s in score]}
    return out


# --------------------------------------------------------------------------------------
# geometry (NumPy only)
# --------------------------------------------------------------------------------------
def arm_geometry(chain, q, skeleton=None, joints=None) -> dict:
    """Everything drawn for one posture.

    Parameters
    ----------
    chain : DHChain
    q : array_like, shape (dof,)
        Joint values of the free joints (radians, lengths).
    skeleton : (frame_index (P,), local_points (P, 3)), optional
        The module skeleton on the D-H frames (:meth:`modarm.robot.Robot.skeleton_anchors`);
        without it the polyline is the D-H frame origins.
    joints : (frame_index (n,), local_points (n, 3)), optional
        Where each joint sits on the hardware (:meth:`modarm.robot.Robot.joint_anchors`);
        default: the D-H origins.

    Returns
    -------
    dict
        ``"skeleton"`` (P, 3) polyline; ``"joints"`` (n, 3) joint positions and
        ``"axes"`` (n, 3) unit joint axes; ``"tool"`` (4, 4) world_T_tool; ``"frames"``
        (n+1, 4, 4) D-H frames; ``"kind"``: ``"module skeleton"`` or ``"D-H origins"``.
    """
    from modarm.assembly import skeleton_from_frames
    from modarm.kinematics import fk_frames

    q = np.asarray(q, dtype=float)
    F = fk_frames(chain, q)
    tool = F[-1] @ chain.n_T_tool
    if skeleton is not None:
        skel = skeleton_from_frames(F, *skeleton)
        kind = "module skeleton"
    else:
        skel = np.concatenate([F[:, :3, 3], tool[None, :3, 3]])
        kind = "D-H origins"
    if joints is not None:
        pos = skeleton_from_frames(F, *joints)
    else:
        pos = F[:-1, :3, 3]
    return {"skeleton": skel, "joints": pos, "axes": F[:-1, :3, 2], "tool": tool, "frames": F,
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

    from modarm.task.model import Box

    faces = []
    for ob in task.obstacles:
        if not isinstance(ob, Box):   # spheres, cylinders, capsules, meshes
            from modarm.render.bodies import draw_obstacle

            draw_obstacle(ax, ob, lo, hi)
            continue
        for quad in box_faces(ob.world_T_box, ob.half_extents):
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


def _style_3d(ax, lo, hi, elev, azim, zoom: float = 1.0, nbins: int | None = None):
    ax.computed_zorder = False  # boxes below, arm on top: the translucent boxes never hide it
    for axis in (ax.xaxis, ax.yaxis, ax.zaxis):
        axis.set_pane_color((1.0, 1.0, 1.0, 0.0))
        axis._axinfo["grid"]["color"] = (0.8, 0.8, 0.8, 0.6)
        if nbins is not None:  # few ticks: small panels' labels do not run into each other
            from matplotlib.ticker import MaxNLocator

            axis.set_major_locator(MaxNLocator(nbins=nbins, steps=[1, 2, 2.5, 5, 10]))
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_zlim(lo[2], hi[2])
    ax.set_box_aspect(tuple(hi - lo), zoom=zoom)  # equal scale on the three axes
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


def _failure_of(robot) -> dict | None:
    """The ``"failure"`` record of :func:`failure_result` (joints 1-based), or None."""
    fail = (robot.document or {}).get("failure")
    return fail if isinstance(fail, dict) and "joints" in fail else None


def _frozen_handle():
    from matplotlib.lines import Line2D

    return Line2D([], [], marker="X", ls="", color=FROZEN_COLOR, markeredgecolor="k",
                  markersize=11, label="frozen joint (failed)")


def joint_label_groups(positions, eps: float) -> list[tuple[list[int], np.ndarray]]:
    """Joints (1-based) grouped where their dots coincide (within ``eps``: a wrist's three
    axes meet in one point), each group with its position, in joint order."""
    pos = np.asarray(positions, dtype=float).reshape(-1, 3)
    groups: list[tuple[list[int], np.ndarray]] = []
    for i, p in enumerate(pos, start=1):
        for members, at in groups:
            if np.linalg.norm(at - p) <= eps:
                members.append(i)
                break
        else:
            groups.append(([i], p))
    return groups


def _group_text(members: list[int]) -> str:
    if len(members) > 2 and members == list(range(members[0], members[-1] + 1)):
        return f"J{members[0]}-{members[-1]}"
    return "J" + ",".join(str(m) for m in members)


def draw_joint_numbers(ax, geom: dict, frozen=(), fontsize: float = 8.0) -> None:
    """Label the joints J1..Jn (the CLI's numbering) beside their dots (coinciding joints
    share one label, "J5-7"), and mark the ``frozen`` joints (1-based) with a large red
    cross."""
    j = geom["joints"]
    span = float(np.ptp(geom["skeleton"], axis=0).max()) if len(geom["skeleton"]) else 1.0
    off = 0.045 * max(span, 0.5)
    frozen = set(int(f) for f in frozen)
    for members, p in joint_label_groups(j, 1e-3 * max(span, 1e-9)):
        hot = bool(frozen.intersection(members))
        ax.text(p[0], p[1], p[2] + off, _group_text(members),
                fontsize=fontsize + (1 if hot else 0), fontweight="bold",
                color=FROZEN_COLOR if hot else "k", ha="center", va="bottom", zorder=9,
                bbox={"boxstyle": "round,pad=0.12", "fc": "white", "ec": "none",
                      "alpha": 0.75})
    for i in sorted(frozen):
        if 1 <= i <= len(j):
            p = j[i - 1]
            ax.scatter(*p, marker="X", s=190, color=FROZEN_COLOR, edgecolors="k",
                       linewidths=0.8, depthshade=False, zorder=8)


def _anchors(robot, task):
    """(skeleton, joints) anchors of a robot for a task (None, None without an assembly or
    its task)."""
    skeleton = robot.skeleton_anchors(task)
    joints = robot.joint_anchors(task) if skeleton is not None else None
    return skeleton, joints


def _scene_points(robot, anchors, task) -> tuple[list, np.ndarray]:
    chain = robot.chain
    geoms = []
    for p in robot.posture_entries():
        q = robot.posture(p["point"])
        geoms.append((p["point"], p, arm_geometry(chain, q, *anchors)))
    pts = [chain.world_T_base[:3, 3][None]]
    pts += [g["skeleton"] for _, _, g in geoms]
    if task is not None:
        pts += [np.array([tp.position for tp in task.points])]
    return geoms, np.concatenate(pts)


def pose_error(geom, task, point) -> tuple[float, float] | None:
    """Position error (task length unit) and orientation error (degrees) of the drawn tool
    frame from task point ``point`` (1-based); None without the task."""
    if task is None or not 1 <= point <= len(task.points):
        return None
    from modarm.geometry.rotations import rotation_error

    T = task.points[point - 1].world_T_point
    return (float(np.linalg.norm(geom["tool"][:3, 3] - T[:3, 3])),
            math.degrees(float(rotation_error(T[:3, :3], geom["tool"][:3, :3]))))


def _posture_note(entry, geom, task, point, failed: bool = False) -> tuple[str, bool | None]:
    """The line under a posture's view and whether the point is met (None: unknown).

    A design's posture: its pose error, isotropy and penalty. A failure's (ROD) posture
    (``failed``): "survived" with its pose error, or the miss distance of the tool from the
    task point (position, orientation), or, when it reaches but its score is not zero, that
    it collides.
    """
    err = pose_error(geom, task, point)
    pen = float(entry["penalty"]) if "penalty" in entry else None
    ok = None if pen is None else pen == 0.0
    bits = []
    if failed:
        if ok:
            bits.append("survived" + (f": pose error {err[0]:.1e}" if err else ""))
        elif err is not None and err[0] > task.options.tolerance_position:
            bits.append(f"MISSED by {err[0]:.3g} ({err[1]:.3g} deg)")
        elif err is not None:
            bits.append(f"reaches (error {err[0]:.1e}) but collides")
        if pen is not None and pen > 0:
            bits.append(f"score {pen:.3g}")
        return ", ".join(bits), ok
    if err is not None:
        bits.append(f"pose error {err[0]:.1e}, {err[1]:.2g} deg")
    if "isotropy" in entry:
        bits.append(f"isotropy {entry['isotropy']:.3f}")
    if pen is not None:
        bits.append(f"penalty {pen:.3g}")
    return ", ".join(bits), ok


def _title(robot) -> str:
    doc = robot.document or {}
    text = robot.assembly_text
    head = f"assembly {text}" if text is not None else "robot (D-H file)"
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


def _draw_bodies(ax, robot, task, anchors, q):
    """The design's bodies (module geometry, the paper's capsules of ``link_radius``) when
    its task counts them (:func:`modarm.design.bodies.needs_bodies`); the number of shapes
    drawn in red (colliding), or None when nothing was drawn."""
    if task is None or robot.assembly is None or anchors[0] is None:
        return None
    from modarm.design.bodies import body_problem, needs_bodies
    from modarm.kinematics import fk_frames
    from modarm.render.bodies import draw_bodies

    if not needs_bodies(task):
        return None
    if robot.uses_module_db:
        bp = body_problem(task, robot.chain, chain_model=robot.model, db=robot.db)
    else:
        if float(task.options.link_radius) <= 0.0:
            return None
        bp = body_problem(task, robot.chain, anchors=anchors[0])
    if bp.collision.robot.n == 0:
        return None
    return draw_bodies(ax, bp.collision, fk_frames(robot.chain, np.asarray(q, float)))


def draw_design(result, task=None, point: int = 1, ax=None, *, elev: float = 18.0,
                azim: float = -25.0, bounds=None, legend: bool = True, anchors=None):
    """Draw the design in its posture for task point ``point`` on a 3-D axes.

    Parameters
    ----------
    result : Robot, path or dict
        A ``modarm.design/1`` result (or ``modarm.robot/1`` with ``postures``).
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
    anchors : (skeleton, joints), optional
        The robot's anchors for this task (computed if not given).

    Returns
    -------
    ax : the 3-D axes drawn on.
    """
    robot = as_robot(result)
    chain = robot.chain
    anchors = _anchors(robot, task) if anchors is None else anchors
    geoms, scene = _scene_points(robot, anchors, task)
    if ax is None:
        ax = _new_figure((8, 7.6)).add_subplot(projection="3d")
    lo, hi = view_bounds(scene) if bounds is None else bounds
    entry = next(e for p, e, _ in geoms if p == point) if point in robot.points else None
    if entry is None:
        robot.posture(point)  # raises: no posture for that point
    geom = arm_geometry(chain, robot.posture(point), *anchors)
    if task is not None:
        draw_environment(ax, task, lo, hi, highlight=point)
    red = _draw_bodies(ax, robot, task, anchors, robot.posture(point))
    draw_arm(ax, geom, lw=2.5 if red is not None else 5.0)
    fail = _failure_of(robot)
    draw_joint_numbers(ax, geom, frozen=fail["joints"] if fail else ())
    _style_3d(ax, lo, hi, elev, azim, zoom=1.4)
    n_pts = len(task.points) if task is not None else len(geoms)
    note, ok = _posture_note(entry, geom, task, point, failed=fail is not None)
    if red:
        note += (", " if note else "") + f"{red} body shape(s) colliding (red)"
    head = f"task point {point} of {n_pts}"
    if fail is not None:
        head += " (" + ", ".join(f"joint {j} frozen at {a:.4g} deg" for j, a in
                                 zip(fail["joints"], fail.get("angles_deg", []))) + ")"
    ax.set_title(head + (f"\n{note}" if note else ""), fontsize=10,
                 color=FROZEN_COLOR if ok is False else "k")
    if task is None:
        ax.text2D(0.02, 0.02, "task not found: obstacles and task points not drawn",
                  transform=ax.transAxes, color="tab:red", fontsize=8)
    if legend:  # below the view, never over the boxes
        handles = _legend_handles(geom["kind"]) + ([_frozen_handle()] if fail else [])
        ax.legend(handles=handles, loc="upper center", bbox_to_anchor=(0.5, -0.08),
                  ncols=3, fontsize=8, frameon=False)
    return ax


def paper_reference(task) -> float | None:
    """The paper's mean of about 2,700 evaluations to a solution (Sec. 2.4) as a reference
    for the history, only where it applies: the paper's own Fig. 4 task (its points and
    obstacles) searched without fault tolerance; None otherwise."""
    if task is None or task.uses_module_db or task.options.fault_tolerance:
        return None
    from modarm.data import paper_fig4_path
    from modarm.design.claims import PAPER_EVALUATIONS
    from modarm.task import load_task

    paper = load_task(paper_fig4_path())
    same = (len(task.points) == len(paper.points)
            and len(task.obstacles) == len(paper.obstacles)
            and all(np.allclose(a.world_T_point, b.world_T_point)
                    for a, b in zip(task.points, paper.points))
            and all(type(a) is type(b) and np.allclose(a.world_T_box, b.world_T_box)
                    and np.allclose(a.size, b.size)
                    for a, b in zip(task.obstacles, paper.obstacles)))
    return float(PAPER_EVALUATIONS) if same else None


def figure_design(result, task=None, point: int | None = None):
    """The whole picture as a matplotlib Figure (Agg canvas attached).

    With ``point`` given: one large 3-D view of that posture (the paper's Fig. 5) beside the
    penalty history. With ``point=None``: small multiples, one 3-D view per task point that
    has a posture (same view box and angles for all, so they compare), above the penalty
    history.
    """
    from modarm.render.history import draw_history

    robot = as_robot(result)
    check_result(robot)
    anchors = _anchors(robot, task)
    entries = robot.posture_entries()
    _, scene = _scene_points(robot, anchors, task)
    bounds = view_bounds(scene)
    history = (robot.document or {}).get("history")
    fail = _failure_of(robot)
    if point is not None:
        fig = _new_figure((14, 7.6))
        gs = fig.add_gridspec(1, 2, width_ratios=[2, 1])
        ax = fig.add_subplot(gs[0, 0], projection="3d")
        draw_design(robot, task, point, ax, bounds=bounds, anchors=anchors, legend=False)
        kind = "module skeleton" if anchors[0] is not None else "D-H origins"
        handles = _legend_handles(kind) + ([_frozen_handle()] if fail else [])
        fig.legend(handles=handles, loc="outside lower left", ncols=4, fontsize=9,
                   frameon=False)  # below the view (the layout keeps room for it)
        draw_history(fig.add_subplot(gs[0, 1]), history,
                     paper_evaluations=paper_reference(task))
    else:
        k = len(entries)
        cols = min(4, k)
        rows = math.ceil(k / cols)
        fig = _new_figure((4.2 * cols, 4.1 * rows + 4.4))
        gs = fig.add_gridspec(rows + 1, cols, height_ratios=[4.1] * rows + [3.9])
        for i, e in enumerate(entries):
            ax = fig.add_subplot(gs[i // cols, i % cols], projection="3d")
            draw_design(robot, task, e["point"], ax, bounds=bounds, legend=False,
                        anchors=anchors)
            geom = arm_geometry(robot.chain, robot.posture(e["point"]), *anchors)
            note, ok = _posture_note(e, geom, task, e["point"], failed=fail is not None)
            ax.set_title(f"point {e['point']}" + (f"\n{_wrap(note)}" if note else ""),
                         fontsize=10, color=FROZEN_COLOR if ok is False else "k")
            _style_3d(ax, *bounds, 18.0, -25.0, zoom=1.2, nbins=4)
            ax.tick_params(labelsize=7, pad=0)
            for axis in (ax.xaxis, ax.yaxis, ax.zaxis):
                axis.label.set_fontsize(9)
                axis.labelpad = -1  # beside its own panel, not the next one's
        hax = fig.add_subplot(gs[rows, :])
        draw_history(hax, history, paper_evaluations=paper_reference(task))
        kind = "module skeleton" if anchors[0] is not None else "D-H origins"
        handles = _legend_handles(kind) + ([_frozen_handle()] if fail else [])
        fig.legend(handles=handles, loc="outside lower center", ncols=len(handles),
                   fontsize=9)
        fig.get_layout_engine().set(h_pad=0.12, hspace=0.06)  # 3-D labels clear of the row below
    fig.suptitle(_title(robot), fontsize=13)
    return fig


def _wrap(note: str, width: int = 44) -> str:
    """A panel's note on at most two lines, broken at a comma."""
    if len(note) <= width or ", " not in note:
        return note
    parts = note.split(", ")
    best = min(range(1, len(parts)), key=lambda i: abs(len(", ".join(parts[:i])) - len(note) / 2))
    return ", ".join(parts[:best]) + ",\n" + ", ".join(parts[best:])


def render_design(result, out_png, point: int | None = None, task=None,
                  dpi: int = 110, failure=None) -> Path:
    """Draw a result and write its picture (PNG, or the suffix's format).

    Parameters
    ----------
    result : path, Robot or dict
        ``modarm.design/1`` result (or ``modarm.robot/1`` with postures).
    out_png : path
        Image to write.
    point : int or None
        1-based task point; None draws all postures as small multiples.
    task : path or Task, optional
        Default: the result's ``inputs.task`` (as written, or beside the result).
    dpi : int
    failure : (joints, values) or None
        Draw the ROD postures for this failure (0-based joints, radians or lengths; see
        :func:`failure_result`) instead of the design's own postures.

    Returns
    -------
    Path of the image written.
    """
    robot = as_robot(result)
    check_result(robot)
    t = robot.load_task(task)
    if failure is not None:
        robot = as_robot(failure_result(robot, t, failure[0], failure[1]), robot.source)
    fig = figure_design(robot, t, point)
    out = Path(out_png)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=dpi)
    return out
