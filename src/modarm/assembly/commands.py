"""``modarm count TASK`` and ``modarm dh TASK --assembly ...`` (or ``--chain ...``).

Both work for the paper's catalog (Table 1 rows, Eq. 6) and for a module database (the
task's ``[catalog] modules``, or ``--modules DB.json``): chains of modules, their count and
their D-H chain.
"""

from __future__ import annotations


def _module_options(p) -> None:
    from modarm.cli_inputs import MODULES_HELP, InputFile

    p.add_argument("--modules", default=None, metavar="DB.json", type=InputFile("modules"),
                   help="design with this module database instead of the task's catalog: "
                        + MODULES_HELP)
    p.add_argument("--base", default=None, metavar="ID",
                   help="module database: the base module (default: the task's, else any)")
    p.add_argument("--end-effector", default=None, metavar="ID",
                   help="module database: the end effector (default: the task's, else any)")
    p.add_argument("--max-modules", type=int, default=None, metavar="N",
                   help="module database: most modules in a chain, base and end effector "
                        "included (default: the task's, else 2 * DOF + 2)")


def register(sub) -> None:
    from modarm.cli_inputs import TASK_HELP, InputFile, epilog

    p = sub.add_parser("count", help="size of the task's assembly space (paper Eq. 6)",
                       description="Print the number of assemblies of the task's DOF that the "
                                   "catalog allows (paper Eq. 6) and how it is made up; for a "
                                   "module database, the number of chains the design search "
                                   "chooses from.",
                       **epilog("modarm count examples/paper-fig4.task   # Eq. 6: "
                                "4,398,046,511,104",
                                "modarm count improv-task --max-modules 9   # IMPROV chains "
                                "of 6 DOF"))
    p.add_argument("task", metavar="TASK", type=InputFile("task"), help=TASK_HELP)
    _module_options(p)
    p.set_defaults(run=run_count)

    p = sub.add_parser("dh", help="D-H parameters of an assembly (paper Table 1 -> Table 2)",
                       description="Convert an assembly of modules into standard D-H "
                                   "parameters and print them like the paper's Table 2 "
                                   "(joints numbered from 1, angles in degrees).",
                       **epilog('modarm dh paper-fig4 --assembly "10/4/1 14/4/3 3/3/0 12/6/3 '
                                '14/0/W"   # Table 1 -> Table 2',
                                'modarm dh paper-fig4 --assembly "10/4/1 14/4/3 3/3/0 12/6/3 '
                                '14/0/W" --json out/robot.json',
                                'modarm dh improv-task --chain "1 21 7 22 8 29 13"   # a chain '
                                'of IMPROV modules'))
    p.add_argument("task", metavar="TASK", type=InputFile("task"),
                   help="the task whose module catalog builds the assembly: " + TASK_HELP)
    which = p.add_mutually_exclusive_group(required=True)
    which.add_argument("--assembly",
                       help='Table 1 rows link/orientation/joint, e.g. "10/4/1 14/4/3 3/3/0 '
                            '12/6/3 14/0/W"')
    which.add_argument("--chain",
                       help='module database: a chain of module IDs, base first, e.g. '
                            '"1 21 4 22 5 23 12" (MODULE[IN>OUT]@K where the kit needs it)')
    _module_options(p)
    p.add_argument("--json", metavar="OUT", help="also write a modarm.robot/1 file")
    p.set_defaults(run=run_dh)


def _task(args):
    from modarm import api
    from modarm.cli_inputs import Bound, check_bounds

    check_bounds(args, {"max_modules": Bound(2, 10_000)})
    return api.load_task(args.task, modules=args.modules, base=args.base,
                         end_effector=args.end_effector, max_modules=args.max_modules)


def run_count(args) -> int:
    task = _task(args)
    if task.uses_module_db:
        from modarm.design.kit import KitSpace
        from modarm.modules import count_chains

        space = KitSpace.for_task(task)
        size = count_chains(space.db, max_modules=space.max_modules, min_dof=space.min_dof,
                            max_dof=space.max_dof, bases=space.bases,
                            end_effectors=space.end_effectors)
        print("\n".join(size.lines()))
        print(f"  (module database {task.catalog.file})")
        return 0
    from modarm.assembly.space import eq6_configurations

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
    from modarm.assembly.tables import format_assembly_table, format_chain_table, format_dh_table
    from modarm.cli_inputs import task_inputs
    from modarm.errors import RequestError
    from modarm.export.results import robot_payload, write_json_atomic

    check_outputs([("TASK", args.task), ("--modules", args.modules)], [("--json", args.json)])
    task = _task(args)
    check_outputs(task_inputs(args.task, task), [("--json", args.json)])  # and its database
    if task.uses_module_db:
        if args.chain is None:
            raise RequestError("--assembly: Table 1 rows are for the paper's catalog; this "
                               f"task's catalog is the module database {task.catalog.file} "
                               "(give --chain)")
        from modarm.modules import assembly_to_json, compile_chain, format_chain, parse_chain

        db = task.catalog.db
        chain = parse_chain(args.chain, db)
        model = compile_chain(chain, db, task.options.world_T_base)
        dh = model.dh
        text = format_chain(chain, db)
        print(f"Chain {text}  ({dh.dof} DOF)\n")
        print(format_chain_table(chain, db, model))
        extra = {"assembly": assembly_to_json(chain, task.catalog.file, model.base_pose),
                 "inputs": {"task": str(args.task), "chain": text}}
    else:
        if args.assembly is None:
            raise RequestError("--chain: a chain of modules needs a module database (give "
                               "--modules DB.json or [catalog] modules in a TOML task)")
        from modarm.assembly.assembly import parse_assembly, validate_for_task
        from modarm.assembly.to_dh import to_dh

        assembly = parse_assembly(args.assembly)
        validate_for_task(assembly, task)
        dh = to_dh(assembly, task.catalog, task.options.world_T_base)
        print(f"Assembly {assembly}  ({assembly.dof} DOF)\n")
        print(format_assembly_table(assembly))
        extra = {"assembly": assembly.to_json(),
                 "inputs": {"task": str(args.task), "assembly": str(assembly)}}
    print()
    print(format_dh_table(dh))
    if args.json:
        path = write_json_atomic(args.json, robot_payload(dh, **extra))
        print(f"\nwrote {path}")
    return 0
