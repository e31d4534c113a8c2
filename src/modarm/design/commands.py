"""``modarm design TASK``: search an assembly that meets the task (paper Sec. 2).

Prints a progress line on stderr (redrawn in place on a terminal, else a line every few
seconds), then the paper's Table 1 (modules) and Table 2 (D-H) of the design and the per-point
breakdown of its penalty, and writes DESIGN.md's ``modarm.design/1`` JSON (default
``design.json``) atomically. Exit status: 0 for a solution, 1 when none was found (the
sentence says which requirement failed where), 130 when interrupted without a solution (the
best design so far is still written, with ``"success": false``).
"""

from __future__ import annotations

import math
import sys
import time

DEFAULT_OUTPUT = "design.json"


def register(sub) -> None:
    from modarm.cli_inputs import MODULES_HELP, TASK_HELP, InputFile, epilog

    p = sub.add_parser("design", help="design an assembly for a task (simulated annealing)",
                       description="Search the module catalog for an assembly that meets every "
                                   "requirement of the task (reachability, joint limits, "
                                   "obstacles, isotropy) by simulated annealing on the penalty "
                                   "of paper Sec. 2.3. Task points and joints are numbered "
                                   "from 1, angles in degrees.",
                       **epilog("modarm design examples/paper-fig4.task --seed 1 -o "
                                "out/design.json   # 626 evaluations",
                                "modarm design ft-task --fault-tolerance 1 --seed 1 -o "
                                "out/ft.json   # 8 DOF",
                                "modarm design PTP_3 --modules IMPROV --seed 1 -o "
                                "out/ptp3.json   # a CoBRA task, a real kit"))
    p.add_argument("task", metavar="TASK", type=InputFile("task"), help=TASK_HELP)
    p.add_argument("--modules", default=None, metavar="DB.json", type=InputFile("modules"),
                   help="design with this module database instead of the task's catalog: "
                        + MODULES_HELP)
    p.add_argument("--base", default=None, metavar="ID",
                   help="module database: the base module (default: the task's, else any "
                        "base of the database)")
    p.add_argument("--end-effector", default=None, metavar="ID",
                   help="module database: the end effector module (default: the task's, "
                        "else any end effector of the database)")
    p.add_argument("--max-modules", type=int, default=None, metavar="N",
                   help="module database: most modules in a chain, base and end effector "
                        "included (default: the task's, else 2 * DOF + 2)")
    p.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    p.add_argument("--budget", type=int, default=20_000,
                   help="maximum penalty evaluations (default 20000)")
    p.add_argument("--workers", type=int, default=1,
                   help="processes running annealing chains (default 1: in this process; "
                        "the same result for any number)")
    p.add_argument("-o", "--output", default=DEFAULT_OUTPUT,
                   help=f"result file, modarm.design/1 JSON (default {DEFAULT_OUTPUT})")
    p.add_argument("--executor", default=None, metavar="SPEC",
                   help="where chains run: local (default), process, dask://HOST:PORT or "
                        "dask://local; default $MODARM_EXECUTOR or local")
    p.add_argument("-q", "--quiet", action="store_true", help="no progress line on stderr")
    p.add_argument("--fault-tolerance", type=int, default=None, metavar="K",
                   help="require k-fault tolerance at every task point: any K joints frozen, "
                        "the rest still meet the task (default: the task's option, else 0)")
    p.add_argument("--ft-mode", choices=("general", "task"), default=None,
                   help="general: frozen at any angle in the joint's range (paper Secs. 3-4); "
                        "task: at any angle the fault-free motion through the task points "
                        "passes through (Sec. 5) (default: the task's option, else general)")
    p.add_argument("--ft-margin", type=float, default=None, metavar="S",
                   help="with --fault-tolerance: after any failure the ROD posture must keep "
                        "sigma_min >= S (its Jacobian's smallest singular value, position "
                        "rows / the characteristic length), in the search and in the "
                        "certified confirmation (default: the task's "
                        "fault_tolerance_margin, else 0: none)")
    p.add_argument("--max-dof", type=int, default=None, metavar="N",
                   help="let the DOF grow up to N (default with fault tolerance: dof + 2K "
                        "general, dof + K task; without: the task's dof)")
    p.add_argument("--search", choices=("default", "fast"), default=None,
                   help="search profile: default (the reference search) or fast (one refined "
                        "posture per point, a refinement that gives up sooner: fewer CPU "
                        "seconds per evaluation; see README \"Performance\") (default: the "
                        "task's options.search, else default)")
    p.set_defaults(run=run)


class Progress:
    """The progress line: evaluations, best penalty, temperature, chain."""

    def __init__(self, budget: int, stream=None, interval: float = 3.0):
        self.stream = stream or sys.stderr
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self.budget = budget
        self.interval = 0.1 if self.tty else interval
        self.last: float | None = None  # the first call always draws (whatever the clock says)
        self.t0 = time.perf_counter()
        self.info = None

    def line(self, info) -> str:
        T = info.get("temperature", math.nan)
        t = "-" if T is None or not math.isfinite(T) else f"{T:.3g}"
        return (f"evaluations {info['evaluations']:>6}/{self.budget}  best penalty "
                f"{info['best']:.4g}  temperature {t}  chain {info['chain']}  "
                f"{time.perf_counter() - self.t0:.0f} s")

    def __call__(self, info) -> None:
        self.info = info
        now = time.perf_counter()
        if self.last is not None and now - self.last < self.interval:
            return
        self.last = now
        if self.tty:
            self.stream.write("\r" + self.line(info).ljust(90))
        else:
            self.stream.write(self.line(info) + "\n")
        self.stream.flush()

    def close(self) -> None:
        if self.tty and self.info is not None:
            self.stream.write("\r" + self.line(self.info).ljust(90) + "\n")
            self.stream.flush()


def _bounds():
    """The bounds of the numeric options (:mod:`modarm.limits`)."""
    from modarm import limits as L
    from modarm.cli_inputs import BUDGET, SEED, WORKERS, Bound

    return {"seed": SEED, "budget": BUDGET, "workers": WORKERS,
            "fault_tolerance": Bound(None, L.MAX_DOF - 1), "max_dof": Bound(1, L.MAX_DOF),
            "ft_margin": Bound(0.0),
            "max_modules": Bound(2, 10_000)}


def run(args) -> int:
    from modarm import api
    from modarm._io import check_outputs
    from modarm.cli_inputs import check_bounds, task_inputs
    from modarm.design.search import SearchOptions, max_dof_for
    from modarm.errors import ModarmError, RequestError
    from modarm.scale.executor import cli_spec

    check_bounds(args, _bounds())
    check_outputs([("TASK", args.task), ("--modules", args.modules)], [("-o", args.output)])
    task = api.load_task(args.task, modules=args.modules, base=args.base,
                         end_effector=args.end_effector, max_modules=args.max_modules)
    check_outputs(task_inputs(args.task, task), [("-o", args.output)])
    task = api.task_with_fault_tolerance(task, args.fault_tolerance, args.ft_mode,
                                         args.ft_margin)
    if args.max_dof is not None and args.max_dof < task.dof:
        raise RequestError(f"--max-dof: expected at least the task's dof {task.dof}, "
                           f"got {args.max_dof}")
    max_dof_for(task, SearchOptions(max_dof=args.max_dof))  # the bound is valid
    args.result_file = (args.output, "modarm.design/1")  # what a bug below still writes
    progress = None if args.quiet else Progress(args.budget)
    try:
        result = api.design(task, seed=args.seed, budget=args.budget, workers=args.workers,
                            executor=cli_spec(args.executor), max_dof=args.max_dof,
                            progress=progress, search=args.search)
    except Exception as exc:
        partial = getattr(exc, "design_result", None)
        if partial is not None and not isinstance(exc, ModarmError):
            # the chains that finished before the failure: written, marked as a failure
            partial.write(args.output)
            args.result_file = None
            args.result_written = args.output
        raise
    finally:
        if progress is not None:
            progress.close()
    path = result.write(args.output)
    args.result_file = None  # written: a later failure must not replace it
    print(result.report())
    print(f"\nwrote {path}")
    if result.success:
        return 0
    print("not a solution: " + "; ".join(result.failures()), file=sys.stderr)
    return 130 if result.message == "interrupted" else 1
