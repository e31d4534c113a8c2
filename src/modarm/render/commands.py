"""``modarm render RESULT [--point K] [--task TASK] -o fig.png``: a picture of a design."""

from __future__ import annotations

import argparse


def register(subparsers) -> None:
    """Add the ``render`` subcommand (imports nothing heavy)."""
    from modarm.cli_inputs import TASK_HELP, InputFile, epilog

    p = subparsers.add_parser(
        "render", help="draw a design in its postures and the search's penalty history",
        description="Draw a design result (modarm.design/1) in 3-D, as the paper's Fig. 5: "
                    "the module skeleton in its posture for a task point, the joints, the "
                    "tool frame, the obstacles and all task points with their approach axes; "
                    "and the penalty history of the search in a second panel. Without "
                    "--point, every task point's posture is drawn as small multiples.",
        **epilog("modarm render out/design.json --point 2 -o out/fig5.png   # as the paper's "
                 "Fig. 5",
                 "modarm render out/design.json -o out/postures.png   # every task point",
                 "modarm render out/ft.json --failure 1:-150 -o out/ft.png   # joint 1 frozen "
                 "at -150 deg"))
    p.add_argument("result", metavar="RESULT", type=InputFile("robot"),
                   help="modarm.design/1 result file (or an example's name)")
    p.add_argument("--point", type=int, default=None, metavar="K",
                   help="task point to draw, 1-based as in the paper (default: all)")
    p.add_argument("--task", default=None, metavar="TASK", type=InputFile("task"),
                   help="task file (default: the result's inputs.task): " + TASK_HELP)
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
    from modarm.cli_inputs import Bound, check_bounds, check_picture_suffix
    from modarm.errors import RequestError
    from modarm.render.robot import check_result, parse_failure, render_design
    from modarm.robot import check_task_reference, read_robot_file

    if args.point is not None and args.point < 1:
        raise RequestError(f"--point: expected a task point number >= 1, got {args.point}")
    check_bounds(args, {"point": Bound(1, L.MAX_POINTS), "dpi": Bound(L.MIN_DPI, L.MAX_DPI)})
    check_picture_suffix(args.output, "-o")
    robot = read_robot_file(args.result)
    if args.task is None:  # the task the design names will be looked up
        check_task_reference(robot.document, str(args.result))
    check_result(robot)
    check_outputs([("RESULT", args.result), ("--task", args.task),
                   ("the result's task", None if args.task else robot.task_file),
                   ("the design's module database", robot.modules_file)],
                  [("-o", args.output, "picture")])
    task = robot.load_task(args.task)
    if task is None:
        print("modarm render: note: task file not found (give --task); obstacles and task "
              "points are not drawn", file=sys.stderr)
    elif args.point is not None and args.point > len(task.points):
        raise RequestError(f"--point: expected 1..{len(task.points)}, got {args.point}")
    failure = parse_failure(args.failure, robot.chain) if args.failure else None
    if failure is not None and task is None:
        raise RequestError("--failure needs the task file (give --task)")
    with atomic_path(args.output) as tmp:  # the picture appears whole or not at all
        render_design(robot, tmp, point=args.point, task=task, dpi=args.dpi,
                      failure=failure)
    print(f"wrote {args.output}")
    return 0
