"""``modarm render RESULT [--point K] [--task TASK] -o fig.png``: a picture of a design."""

from __future__ import annotations

import argparse


def register(subparsers) -> None:
    """Add the ``render`` subcommand (imports nothing heavy)."""
    p = subparsers.add_parser(
        "render", help="draw a design in its postures and the search's penalty history",
        description="Draw a design result (modarm.design/1) in 3-D, as the paper's Fig. 5: "
                    "the module skeleton in its posture for a task point, the joints, the "
                    "tool frame, the obstacles and all task points with their approach axes; "
                    "and the penalty history of the search in a second panel. Without "
                    "--point, every task point's posture is drawn as small multiples.")
    p.add_argument("result", metavar="RESULT", help="modarm.design/1 result file")
    p.add_argument("--point", type=int, default=None, metavar="K",
                   help="task point to draw, 1-based as in the paper (default: all)")
    p.add_argument("--task", default=None, metavar="TASK",
                   help="task file (default: the result's inputs.task)")
    p.add_argument("-o", "--output", required=True, metavar="FIG",
                   help="image file to write (.png, .pdf, .svg)")
    p.add_argument("--dpi", type=int, default=110, help="resolution (default 110)")
    p.add_argument("--failure", default=None, metavar="J:ANGLE",
                   help="draw the reduced order postures with joint J (1-based) frozen at "
                        "ANGLE degrees (several: J:A,J:A), e.g. a design's worst failure")
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    """Render; RobotFileError / TaskFileError propagate to the dispatcher (exit 2)."""
    import sys

    from modarm import limits as L
    from modarm._io import atomic_path, check_outputs
    from modarm.cli_inputs import (
        Bound,
        check_bounds,
        check_picture_suffix,
        check_robot_document,
        check_task_reference,
        read_document,
    )
    from modarm.errors import RequestError
    from modarm.render.robot import (
        check_result,
        parse_failure,
        render_design,
        resolve_task,
    )

    if args.point is not None and args.point < 1:
        raise RequestError(f"--point: expected a task point number >= 1, got {args.point}")
    check_bounds(args, {"point": Bound(1, L.MAX_POINTS), "dpi": Bound(L.MIN_DPI, L.MAX_DPI)})
    check_picture_suffix(args.output, "-o")
    doc = read_document(args.result)
    check_robot_document(doc, str(args.result))
    if args.task is None:  # the task the design names will be looked up
        check_task_reference(doc, str(args.result))
    check_result(doc, str(args.result))
    check_outputs([("RESULT", args.result), ("--task", args.task),
                   ("the result's task", _task_file(doc, args.result, args.task))],
                  [("-o", args.output, "picture")])
    task = resolve_task(doc, args.result, args.task)
    if task is None:
        print("modarm render: note: task file not found (give --task); obstacles and task "
              "points are not drawn", file=sys.stderr)
    elif args.point is not None and args.point > len(task.points):
        raise RequestError(f"--point: expected 1..{len(task.points)}, got {args.point}")
    failure = parse_failure(args.failure) if args.failure else None
    if failure is not None and task is None:
        raise RequestError("--failure needs the task file (give --task)")
    with atomic_path(args.output) as tmp:  # the picture appears whole or not at all
        render_design(args.result, tmp, point=args.point, task=task, dpi=args.dpi,
                      failure=failure)
    print(f"wrote {args.output}")
    return 0


def _task_file(doc, result_path, task):
    """The task file the picture will read (given, or the result's ``inputs.task``)."""
    from pathlib import Path

    if task is not None:
        return task
    inputs = doc.get("inputs")
    raw = inputs.get("task") if isinstance(inputs, dict) else None
    if not isinstance(raw, str) or "\x00" in raw:
        return None
    for cand in (Path(raw), Path(result_path).parent / raw):
        if cand.is_file():
            return cand
    return None
