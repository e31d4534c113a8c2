"""``modarm export RESULT --urdf robot.urdf``: a design or robot file as a URDF."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path


def register(subparsers) -> None:
    """Add the ``export`` subcommand."""
    p = subparsers.add_parser(
        "export", help="export a design or robot as URDF",
        description="Write the D-H chain of a design result (modarm.design/1) or robot file "
                    "(modarm.robot/1) as a URDF: revolute joints with the joint limits "
                    "(continuous where unlimited, fixed where locked), a fixed joint from "
                    "'world' for the base, links frame_0..frame_n for the D-H frames and a "
                    "'tool' link. Effort and velocity limits are placeholders. For a design "
                    "whose task file is found, the module skeleton is drawn as cylinders.")
    p.add_argument("result", metavar="RESULT", help="modarm.design/1 or modarm.robot/1 file")
    p.add_argument("--urdf", required=True, metavar="FILE", help="URDF file to write")
    p.add_argument("--name", default=None, help="robot name (default: the file's stem)")
    p.add_argument("--task", default=None, metavar="TASK",
                   help="task file for the skeleton visuals (default: the design's inputs.task)")
    p.add_argument("--radius", type=float, default=0.03,
                   help="radius of the skeleton cylinders (default 0.03 length units)")
    p.add_argument("--no-visuals", action="store_true", help="write kinematics only")
    p.set_defaults(run=run)


def find_task_path(doc: dict, result_path, task=None) -> Path | None:
    """The task file of a design result: ``task`` if given, else ``inputs.task`` as written
    or relative to the result's folder; None when there is none or it does not exist."""
    if task is not None:
        return Path(task)
    inputs = doc.get("inputs") if isinstance(doc, dict) else None
    raw = inputs.get("task") if isinstance(inputs, dict) else None
    if not isinstance(raw, str):
        return None
    for cand in (Path(raw), Path(result_path).parent / raw):
        if cand.is_file():
            return cand
    return None


def skeleton_for(doc: dict, result_path, task=None):
    """Skeleton anchors ``(frame_index, local_points)`` of a design result, or None with a
    reason when the file has no assembly or its task cannot be found."""
    from modarm.assembly import skeleton_anchors
    from modarm.export.results import assembly_from_list, chain_from_dict

    if "assembly" not in doc:
        return None, "no assembly in the file"
    path = find_task_path(doc, result_path, task)
    if path is None:
        return None, "task file not found (give --task)"
    from modarm.assembly import validate_for_task
    from modarm.task import load_task

    t = load_task(path)
    assembly = assembly_from_list(doc["assembly"], str(result_path))
    validate_for_task(assembly, t)  # a design of another task: one line, not a KeyError
    chain = chain_from_dict(doc, str(result_path))
    return skeleton_anchors(assembly, t.catalog, chain.world_T_base, chain=chain), None


def run(args: argparse.Namespace) -> int:
    """Load the robot (RobotFileError on a bad file) and write the URDF."""
    from modarm import limits as L
    from modarm._io import check_outputs
    from modarm.cli_inputs import (
        Bound,
        check_bounds,
        check_chain,
        check_robot_document,
        check_task_reference,
        read_document,
    )
    from modarm.errors import RequestError
    from modarm.export.results import chain_from_dict
    from modarm.export.urdf import write_urdf

    check_bounds(args, {"radius": Bound(0.0, L.MAX_MAGNITUDE)})
    if args.name is not None and (not args.name.strip() or not args.name.isprintable()):
        raise RequestError(f"--name: expected a printable robot name, got {args.name!r}")
    doc = read_document(args.result)
    check_robot_document(doc, str(args.result))
    if args.task is None:  # the task the design names will be looked up
        check_task_reference(doc, str(args.result))
    task_path = None if args.no_visuals else find_task_path(doc, args.result, args.task)
    check_outputs([("RESULT", args.result), ("--task", args.task),
                   ("the design's task", task_path)], [("--urdf", args.urdf, "urdf")])
    chain = chain_from_dict(doc, str(args.result))
    check_chain(chain, str(args.result))
    skeleton = None
    if not args.no_visuals:
        skeleton, why = skeleton_for(doc, args.result, args.task)
        if skeleton is None:
            print(f"modarm export: note: no skeleton visuals ({why})", file=sys.stderr)
    name = args.name or Path(args.result).stem
    path = write_urdf(chain, args.urdf, name=name, skeleton=skeleton, radius=args.radius)
    print(f"wrote {path}: {chain.n} joints ({chain.dof} free)"
          + (", skeleton visuals" if skeleton is not None else ""))
    return 0
