"""``modarm count TASK`` and ``modarm dh TASK --assembly ...``."""

from __future__ import annotations


def register(sub) -> None:
    p = sub.add_parser("count", help="size of the task's assembly space (paper Eq. 6)",
                       description="Print the number of assemblies of the task's DOF that the "
                                   "catalog allows (paper Eq. 6) and how it is made up.")
    p.add_argument("task", help="task file (paper format or TOML)")
    p.set_defaults(run=run_count)

    p = sub.add_parser("dh", help="D-H parameters of an assembly (paper Table 1 -> Table 2)",
                       description="Convert an assembly of modules into standard D-H "
                                   "parameters and print them like the paper's Table 2.")
    p.add_argument("task", help="task file giving the module catalog")
    p.add_argument("--assembly", required=True,
                   help='Table 1 rows link/orientation/joint, e.g. "10/4/1 14/4/3 3/3/0 12/6/3 14/0/W"')
    p.add_argument("--json", metavar="OUT", help="also write a modarm.robot/1 file")
    p.set_defaults(run=run_dh)


def run_count(args) -> int:
    from modarm.assembly.space import eq6_configurations
    from modarm.task import load_task

    task = load_task(args.task)
    size = eq6_configurations(task)
    print(f"{size.total:,} assemblies of {task.dof} DOF")
    print(f"  = {size.formula()}")
    rule = ("the first joint of type 0 or 1 (paper rule)" if task.options.first_joint_vertical
            else "any first joint")
    wrist = "ending in a wrist" if task.dims == 3 else "no wrist (planar)"
    print(f"  ({size.rows} rows of link/orientation/joint, {wrist}, {rule})")
    return 0


def run_dh(args) -> int:
    from modarm._io import check_outputs
    from modarm.assembly.assembly import parse_assembly, validate_for_task
    from modarm.assembly.tables import format_assembly_table, format_dh_table
    from modarm.assembly.to_dh import to_dh
    from modarm.task import load_task

    check_outputs([("TASK", args.task)], [("--json", args.json)])
    task = load_task(args.task)
    assembly = parse_assembly(args.assembly)
    validate_for_task(assembly, task)
    chain = to_dh(assembly, task.catalog, task.options.world_T_base)
    print(f"Assembly {assembly}  ({assembly.dof} DOF)\n")
    print(format_assembly_table(assembly))
    print()
    print(format_dh_table(chain))
    if args.json:
        from modarm.export.results import assembly_to_list, robot_payload, write_json_atomic

        path = write_json_atomic(args.json, robot_payload(
            chain, assembly=assembly_to_list(assembly),
            inputs={"task": str(args.task), "assembly": str(assembly)}))
        print(f"\nwrote {path}")
    return 0
