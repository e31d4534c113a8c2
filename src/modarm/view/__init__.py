"""A 3-D view people can turn: one self-contained HTML page of modarm's results.

:func:`write_view` turns result files into one page (``modarm view``): each file is a
*scene* the page offers in a selector,

- a design result (``modarm.design/1``; also a ``modarm.robot/1`` with postures): the
  robot at each task point, the obstacles (boxes, cylinders, spheres, capsules, triangle
  meshes, decimated to a triangle budget), the task frames; for a fault tolerant design
  result the ROD postures of every single-joint failure over its frozen value (5 degree
  steps, continuation from the design's posture), the values where the ROD misses marked;
- an FTWS cross-section (``modarm.ftws/1``): its fault tolerant samples and boundary;
- a trajectory (``modarm.trajectory/1``): the path and the robot along it, and the
  alternate trajectory after the failure it was computed for.

The page needs no network and fetches nothing: the data and the renderer
(``viewer.js``, package data: a small perspective renderer on a 2-D canvas, painter's
algorithm) are inline, and its Content-Security-Policy forbids every request
(:mod:`modarm.view.page`). The geometry is modarm's own: D-H frames from
:func:`modarm.kinematics.fk_frames`, the anchors and bodies of :class:`modarm.robot.Robot`
(:mod:`modarm.view.scene`).
"""

from __future__ import annotations

import os
from pathlib import Path

from modarm.errors import RobotFileError

#: the result kinds ``modarm view`` reads (schema prefix -> scene kind)
KINDS = {"modarm.design": "design", "modarm.robot": "design", "modarm.ftws": "ftws",
         "modarm.trajectory": "trajectory"}


def input_kind(doc, source: str) -> str:
    """The scene kind of a document (``design``, ``ftws``, ``trajectory``), else one line."""
    if not isinstance(doc, dict):
        raise RobotFileError(f"{source}: expected a JSON object with a modarm schema, got "
                             f"{type(doc).__name__}")
    schema = doc.get("schema", "modarm.robot/1")
    prefix = schema.split("/")[0] if isinstance(schema, str) else None
    if prefix not in KINDS:
        want = ", ".join(f"'{k}/1'" for k in KINDS)
        raise RobotFileError(f"{source}: schema: expected one of {want}, got {schema!r}")
    if prefix == "modarm.design" and doc.get("success") is False and "dh" not in doc:
        raise RobotFileError(f"{source}: the result records a failed run ({doc.get('error')}); "
                             "it holds no design to show")
    return KINDS[prefix]


def scene_of_file(path, *, task=None, failures="auto", step_deg: float | None = None) -> dict:
    """The scene of one result file (see the module docstring).

    Parameters
    ----------
    path : str or path
    task : str, path or Task, optional
        A design's task (default: the one the result names, as written or beside it).
    failures : "auto", "all", "none" or list of 0-based joints
        Failure sweeps of a design (:func:`modarm.view.scene.design_scene`).
    step_deg : float, optional
        Their step (default :data:`modarm.view.scene.STEP_DEG`).

    Raises
    ------
    RobotFileError, TaskFileError, RequestError
        One line naming the file.
    """
    from modarm.export.results import read_document
    from modarm.view import scene as S

    source = os.fspath(path)
    doc = read_document(path)
    kind = input_kind(doc, source)
    if kind == "ftws":
        return S.ftws_scene(doc, source)
    if kind == "trajectory":
        return S.trajectory_scene(doc, source)
    from modarm.robot import check_task_reference, read_robot_file

    robot = read_robot_file(path)
    for p in robot.points:   # every posture readable, else one line
        robot.posture(p)
    if task is None:
        check_task_reference(robot.document, source)
    t = robot.load_task(task)
    return S.design_scene(robot, t, failures=failures,
                          step_deg=S.STEP_DEG if step_deg is None else float(step_deg),
                          name=Path(source).name)


def view_data(paths, *, task=None, failures="auto", step_deg: float | None = None) -> dict:
    """The page's data: ``{"scenes": [one per file], "version"}``."""
    from modarm._version import __version__

    scenes = [scene_of_file(p, task=task if i == 0 else None, failures=failures,
                            step_deg=step_deg) for i, p in enumerate(paths)]
    for s, p in zip(scenes, paths):
        s["name"] = Path(os.fspath(p)).name
    return {"scenes": scenes, "version": __version__}


def write_view(paths, output, **kw) -> Path:
    """Write the view of result files ``paths`` as one HTML page at ``output`` (atomic).

    Keywords go to :func:`view_data`. Returns the path written.
    """
    from modarm._io import write_text_atomic
    from modarm.view.page import page_html

    if isinstance(paths, (str, os.PathLike)):
        paths = [paths]
    data = view_data(list(paths), **kw)
    title = "modarm view: " + ", ".join(s["name"] for s in data["scenes"])
    return write_text_atomic(output, page_html(data, title))


__all__ = ["KINDS", "input_kind", "scene_of_file", "view_data", "write_view"]
