"""``modarm check TASK``: validate a task file and print a short summary."""

from __future__ import annotations

import argparse
from collections import Counter


def register(subparsers) -> None:
    """Add the ``check`` subcommand."""
    from modarm.cli_inputs import MODULES_HELP, TASK_HELP, InputFile, epilog

    p = subparsers.add_parser(
        "check", help="validate a task file and summarise it",
        description="Validate a task file (the paper's Fig. 4 format, TOML or CoBRA) and print "
                    "a summary. A malformed file gives one line 'FILE:LINE: expected ..., got "
                    "...' and exit status 2.",
        **epilog("modarm check examples/paper-fig4.task     # the paper's Fig. 4 task",
                 "modarm check paper-fig4-toml              # an example by name (TOML)",
                 "modarm check PTP_1 --modules IMPROV       # a CoBRA task with a module kit"))
    p.add_argument("task", metavar="TASK", type=InputFile("task"), help=TASK_HELP)
    p.add_argument("--modules", default=None, metavar="DB.json", type=InputFile("modules"),
                   help="check the task with this module database as its catalog: "
                        + MODULES_HELP)
    p.set_defaults(run=run)


def _catalog_rows(task) -> tuple[list[tuple[str, str]], int]:
    """(rows, number of modules) describing the task's catalog."""
    from modarm.task.model import JOINT_TYPES

    cat = task.catalog
    if task.uses_module_db:
        db = cat.db
        joints = [m for m in db.modules if m.dof > 0]
        kinds = Counter(j.type for m in db.modules for j in m.joints if j.movable)
        n_links = len(db.modules) - len(joints) - len(db.bases) - len(db.end_effectors)
        sym = ", ".join(f"{t}: {r}" for t, r in cat.symmetry) or "1 for every connector type"
        rows = [
            ("module database", _db_name(cat.file)),
            ("base modules", _ids(db.bases, cat.base)),
            ("end effectors", _ids(db.end_effectors, cat.end_effector)),
            ("joint modules", f"{len(joints)} ("
             + ", ".join(f"{kinds[k]} {k}" for k in sorted(kinds)) + " joints)"),
            ("link modules", str(max(n_links, 0))),
            ("mounting orientations", sym),
            ("max modules", "2 * DOF + 2" if cat.max_modules is None else str(cat.max_modules)),
        ]
        return rows, len(db.modules)
    types = Counter(j.type for j in cat.joints)
    by_type = ", ".join(f"{types[k]} {name}" for k, name in JOINT_TYPES.items() if types[k])
    rows = [
        ("relative orientations", f"{cat.orientations} (steps of {360 / cat.orientations:g} deg)"),
        ("link modules", str(len(cat.links))),
        ("joint modules", f"{len(cat.joints)}" + (f" ({by_type})" if by_type else "")),
        ("wrist modules", str(len(cat.wrists))),
    ]
    return rows, len(cat.links) + len(cat.joints) + len(cat.wrists)


def _db_name(path) -> str:
    """A module database file as printed: a shipped one by its name (the same wherever
    modarm is installed), another by its path."""
    import os

    from modarm.data import EXAMPLES, data_root

    for ex in EXAMPLES:
        if ex.kind == "modules":
            try:
                if os.path.samefile(path, data_root() / ex.path):
                    return f"{ex.name} (shipped with modarm)"
            except OSError:
                continue
    return str(path)


def _ids(modules, chosen) -> str:
    ids = [m.id for m in modules]
    if chosen is not None:
        return f"{chosen} (chosen; the database has {', '.join(ids)})"
    return ", ".join(ids) + (" (the search may use any)" if len(ids) > 1 else "")


def summary(task, fmt: str) -> str:
    """The text printed by ``modarm check`` for a loaded task."""
    o = task.options
    fault = (f"order {o.fault_tolerance} ({o.fault_tolerance_mode})" if o.fault_tolerance
             else "none")
    if o.fault_tolerance and o.fault_tolerance_margin > 0.0:
        fault += f", sigma_min margin >= {o.fault_tolerance_margin:g}"
    cat_rows, n_modules = _catalog_rows(task)
    rows = [
        ("degrees of freedom", str(task.dof)),
        ("dimensions", str(task.dims)),
        *cat_rows,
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
    lines = [f"{task.source}: valid task ({fmt} format), {n_modules} modules"]
    lines += [f"  {k.ljust(width)}  {val}" for k, val in rows]
    return "\n".join(lines)


def run(args: argparse.Namespace) -> int:
    """Load and validate ``args.task`` (:func:`modarm.api.load_task`, with ``--modules`` as its
    catalog); print the summary. TaskFileError propagates."""
    from modarm.api import load_task
    from modarm.task import detect_format, read_text

    task = load_task(args.task, modules=args.modules)
    if str(args.task).lower().endswith(".json"):  # a CoBRA task (read by modarm.task)
        fmt = "CoBRA"
    else:
        fmt = "TOML" if detect_format(args.task, read_text(args.task)) == "toml" else "paper"
    print(summary(task, fmt))
    return 0
