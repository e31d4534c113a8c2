"""``modarm export RESULT --urdf robot.urdf``: a design or robot file as a URDF;
``modarm export design.json --cobra DIR``: a design as a CoBRA solution with its module set
(:func:`modarm.export.cobra.export_design_file`, imported when asked for)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path


def register(subparsers) -> None:
    """Add the ``export`` subcommand."""
    from modarm.cli_inputs import TASK_HELP, InputFile, epilog

    p = subparsers.add_parser(
        "export", help="export a design or robot as URDF, or a design as a CoBRA solution",
        description="Write the D-H chain of a design result (modarm.design/1) or robot file "
                    "(modarm.robot/1) as a URDF: revolute and prismatic joints with the "
                    "joint limits (continuous where unlimited, fixed where locked), a fixed "
                    "joint from 'world' for the base, links frame_0..frame_n for the D-H "
                    "frames and a 'tool' link. A design from a module database also gets "
                    "one link per module body (mass, inertia, collision and visual shapes) "
                    "and the database's effort and velocity limits; elsewhere they are "
                    "placeholders. For a paper-catalog design whose task file is found, the "
                    "module skeleton is drawn as cylinders. --cobra DIR writes a design as "
                    "a CoBRA solution (timed trajectory through its postures) with its task "
                    "and module set, as timor-python checks them.",
        **epilog("modarm export out/design.json -o out/robot.urdf   # a URDF (--urdf FILE "
                 "too)",
                 "modarm export out/robot.json -o out/robot.urdf --no-visuals   # kinematics "
                 "only",
                 "modarm export out/improv.json --cobra out/improv-cobra   # a CoBRA solution"))
    p.add_argument("result", metavar="RESULT", type=InputFile("robot"),
                   help="modarm.design/1 or modarm.robot/1 file (or an example's name)")
    out = p.add_mutually_exclusive_group(required=True)
    out.add_argument("-o", "--output", "--urdf", dest="urdf", metavar="FILE",
                     help="URDF file to write (--urdf is the same option)")
    out.add_argument("--cobra", metavar="DIR",
                     help="folder for the CoBRA solution, its task and module set "
                          "(a modarm.design/1 file only)")
    p.add_argument("--name", default=None, help="robot name (default: the file's stem)")
    p.add_argument("--task", default=None, metavar="TASK", type=InputFile("task"),
                   help="task file for the skeleton visuals or the CoBRA solution (default: "
                        "the design's inputs.task): " + TASK_HELP)
    p.add_argument("--radius", type=float, default=0.03,
                   help="radius of the skeleton cylinders (default 0.03 length units)")
    p.add_argument("--no-visuals", action="store_true", help="write kinematics only")
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    """Load the robot (RobotFileError on a bad file) and write the URDF."""
    from modarm import limits as L
    from modarm._io import check_outputs
    from modarm.cli_inputs import Bound, check_bounds
    from modarm.errors import RequestError
    from modarm.export.urdf import write_urdf
    from modarm.robot import check_task_reference, read_robot_file

    check_bounds(args, {"radius": Bound(0.0, L.MAX_MAGNITUDE)})
    if args.name is not None and (not args.name.strip() or not args.name.isprintable()):
        raise RequestError(f"--name: expected a printable robot name, got {args.name!r}")
    if args.cobra is not None:
        return _run_cobra(args)
    robot = read_robot_file(args.result)
    if args.task is None:  # the task the design names will be looked up
        check_task_reference(robot.document, str(args.result))
    modules = robot.uses_module_db
    task_path = None if (args.no_visuals or modules) else (args.task or robot.task_file)
    check_outputs([("RESULT", args.result), ("--task", args.task),
                   ("the design's task", task_path),
                   ("the design's module database", robot.modules_file)],
                  [("-o", args.urdf, "urdf")])
    chain = robot.chain
    name = args.name or Path(args.result).stem
    if modules:  # every module body a link, with its inertia and shapes
        path = write_urdf(chain, args.urdf, name=name, model=robot.model, db=robot.db)
        print(f"wrote {path}: {chain.n} joints ({chain.dof} free), "
              f"{len(robot.model.body_ids)} module bodies")
        return 0
    skeleton = None
    if not args.no_visuals:
        if robot.assembly is None:
            why = "no assembly in the file"
        else:
            skeleton = robot.skeleton_anchors(args.task)
            why = "task file not found (give --task)"
        if skeleton is None:
            print(f"modarm export: note: no skeleton visuals ({why})", file=sys.stderr)
    path = write_urdf(chain, args.urdf, name=name, skeleton=skeleton, radius=args.radius)
    print(f"wrote {path}: {chain.n} joints ({chain.dof} free)"
          + (", skeleton visuals" if skeleton is not None else ""))
    return 0


def _run_cobra(args: argparse.Namespace) -> int:
    """``--cobra DIR``: the design as a CoBRA solution (its module set and task beside it)."""
    from modarm._io import check_outputs
    from modarm.export.cobra import export_design_file

    check_outputs([("RESULT", args.result), ("--task", args.task)], [])
    _, written = export_design_file(args.result, args.cobra, task=args.task)
    print(f"wrote {len(written)} files to {args.cobra}: "
          + ", ".join(Path(w).name for w in written[:3]) + (" ..." if len(written) > 3 else ""))
    return 0
