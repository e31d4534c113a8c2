"""``modarm check TASK``: validate a task file and print a short summary."""

from __future__ import annotations

import argparse
from collections import Counter


def register(subparsers) -> None:
    """Add the ``check`` subcommand."""
    p = subparsers.add_parser(
        "check", help="validate a task file and summarise it",
        description="Validate a task file (the paper's Fig. 4 format or TOML) and print a "
                    "summary. A malformed file gives one line 'FILE:LINE: expected ..., got "
                    "...' and exit status 2.")
    p.add_argument("task", metavar="TASK", help="task file (.task paper format or .toml)")
    p.set_defaults(run=run)


def summary(task, fmt: str) -> str:
    """The text printed by ``modarm check`` for a loaded task."""
    from modarm.task.model import JOINT_TYPES

    cat = task.catalog
    o = task.options
    types = Counter(j.type for j in cat.joints)
    by_type = ", ".join(f"{types[k]} {name}" for k, name in JOINT_TYPES.items() if types[k])
    fault = (f"order {o.fault_tolerance} ({o.fault_tolerance_mode})" if o.fault_tolerance
             else "none")
    rows = [
        ("degrees of freedom", str(task.dof)),
        ("dimensions", str(task.dims)),
        ("relative orientations", f"{cat.orientations} (steps of {360 / cat.orientations:g} deg)"),
        ("link modules", str(len(cat.links))),
        ("joint modules", f"{len(cat.joints)}" + (f" ({by_type})" if by_type else "")),
        ("wrist modules", str(len(cat.wrists))),
        ("task points", str(len(task.points))),
        ("obstacles", str(len(task.obstacles))),
        ("mi_min", f"{task.mi_min:g} ({o.isotropy_measure})"),
        ("tolerance", f"{o.tolerance_position:g} length units, {o.tolerance_angle_deg:g} deg"),
        ("characteristic length", f"{o.characteristic_length:g}"),
        ("link radius", f"{o.link_radius:g}"),
        ("base pose", "(" + ", ".join(f"{x:g}" for x in o.base_pose) + ")"),
        ("first joint type 0/1", "yes" if o.first_joint_vertical else "no"),
        ("fault tolerance", fault),
    ]
    width = max(len(k) for k, _ in rows)
    n_modules = len(cat.links) + len(cat.joints) + len(cat.wrists)
    lines = [f"{task.source}: valid task ({fmt} format), {n_modules} modules"]
    lines += [f"  {k.ljust(width)}  {val}" for k, val in rows]
    return "\n".join(lines)


def run(args: argparse.Namespace) -> int:
    """Load and validate ``args.task``; print the summary. TaskFileError propagates."""
    from modarm.task import detect_format, parse_paper, parse_toml, read_text

    text = read_text(args.task)
    fmt = detect_format(args.task, text)
    task = parse_toml(text, args.task) if fmt == "toml" else parse_paper(text, args.task)
    print(summary(task, "TOML" if fmt == "toml" else "paper"))
    return 0
