"""``modarm view RESULT [RESULT ...] -o view.html``: a 3-D view to turn, one HTML page."""

from __future__ import annotations

import argparse

EPILOG = """\
examples:
  modarm view design.json -o view.html                  # the design at each task point
  modarm view ft.json --failures all -o ft-view.html    # + ROD postures of every failure
  modarm view design.json ftws.json traj.json -o all.html   # one page, a file selector
"""

#: what the head of a page ``modarm view`` wrote holds (an existing -o file must have it)
_OURS = b"<title>modarm view"


def register(subparsers) -> None:
    """Add the ``view`` subcommand (imports nothing heavy)."""
    p = subparsers.add_parser(
        "view", help="write a 3-D view to turn (one self-contained HTML page)",
        description="Write one self-contained HTML page (no network: data and renderer "
                    "inline) with a 3-D view of each RESULT: a design (modarm.design/1, or "
                    "modarm.robot/1 with postures) at each task point among its obstacles "
                    "and task frames, with the ROD postures over the frozen value of each "
                    "failure (--failures); an FTWS cross-section (modarm.ftws/1); a "
                    "trajectory (modarm.trajectory/1) along its path. Several RESULTs give "
                    "one page with a file selector. Drag to turn, wheel to zoom, shift-drag "
                    "to move.",
        epilog=EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("results", nargs="+", metavar="RESULT",
                   help="result file: modarm.design/1, modarm.robot/1, modarm.ftws/1 or "
                        "modarm.trajectory/1")
    p.add_argument("-o", "--output", required=True, metavar="HTML",
                   help="page to write (.html)")
    p.add_argument("--task", default=None, metavar="TASK",
                   help="task file of the first RESULT, a design (default: the result's "
                        "inputs.task, as written or beside the result)")
    p.add_argument("--failures", default="auto", metavar="WHICH",
                   help="joints whose failure is swept for a design: auto (every joint of a "
                        "fault tolerant design result, none otherwise; the default), all, "
                        "none, or joint numbers J[,J...] (1-based)")
    p.add_argument("--step", type=float, default=5.0, metavar="DEG",
                   help="frozen value step of a failure sweep, degrees (default 5)")
    p.set_defaults(run=run)


def _failures(text: str):
    from modarm.errors import RequestError

    t = str(text).strip().lower()
    if t in ("auto", "all", "none"):
        return t
    try:
        joints = [int(x) - 1 for x in t.split(",") if x.strip()]
    except ValueError:
        joints = []
    if not joints or min(joints) < 0:
        raise RequestError(f"--failures: expected auto, all, none or joint numbers J[,J...] "
                           f"from 1, got {text!r}")
    return joints


def _check_page_output(path: str) -> None:
    """``-o`` names an .html file; an existing one must be a page this command wrote."""
    import os

    from modarm.errors import OutputError

    if not path.lower().endswith((".html", ".htm")):
        raise OutputError(f"-o {path}: expected a file name ending in .html, got "
                          f"{os.path.splitext(path)[1] or 'no suffix'}")
    try:
        with open(path, "rb") as f:
            head = f.read(4096)
    except OSError:
        return
    if head.strip() and _OURS not in head:
        raise OutputError(f"-o {path}: cannot write there (it exists and is not a page "
                          "modarm view wrote; delete it or choose another output)")


def run(args: argparse.Namespace) -> int:
    """Write the page; one-line errors (RobotFileError, TaskFileError, RequestError) go to
    the dispatcher (exit 2)."""
    import math

    from modarm._io import check_outputs
    from modarm.errors import ModarmError, RequestError
    from modarm.export.results import read_document
    from modarm.view import input_kind, write_view

    if not (math.isfinite(args.step) and 0.1 <= args.step <= 90.0):
        raise RequestError(f"--step: expected degrees from 0.1 to 90, got {args.step:g}")
    failures = _failures(args.failures)
    inputs = [("RESULT", r) for r in args.results] + [("--task", args.task)]
    for r in args.results:
        kind = input_kind(read_document(r), r)
        if kind == "design":
            from modarm.robot import read_robot_file

            robot = read_robot_file(r)
            inputs.append(("the result's task", robot.task_file))
            try:
                inputs.append(("the design's module database", robot.modules_file))
            except ModarmError:
                pass   # said when the scene is built
    check_outputs(inputs, [("-o", args.output, None)])
    _check_page_output(args.output)
    write_view(args.results, args.output, task=args.task, failures=failures,
               step_deg=args.step)
    print(f"wrote {args.output}")
    return 0
