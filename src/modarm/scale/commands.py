"""``modarm sweep``: many design searches (task x seed) on one executor, resumable."""

from __future__ import annotations

import argparse


def register(subparsers) -> None:
    """Add the ``sweep`` subcommand (imports nothing heavy)."""
    from modarm.cli_inputs import TASK_HELP, InputFile, epilog

    p = subparsers.add_parser(
        "sweep", help="run design searches for every task x seed (resumable, parallel)",
        description="Run one design search per task file and seed, each an independent job, "
                    "writing DIR/<task-stem>/seed-<S>.json (modarm.design/1) and "
                    "DIR/summary.json + DIR/summary.md as jobs finish. Rerunning the same "
                    "command resumes: finished jobs are kept and not run again. A failed job "
                    "is retried once; the exit status is 1 if any job failed.",
        **epilog("modarm sweep paper-fig4 --seeds 1-3 --budget 1000 -o out/runs/",
                 "modarm sweep paper-fig4 improv-task --seeds 1-5,9 --workers 2 -o out/runs/",
                 "modarm sweep paper-fig4 --seeds 1-100 --executor dask://HOST:8786 -o "
                 "out/runs/"))
    p.add_argument("tasks", nargs="+", metavar="TASK", type=InputFile("task"),
                   help="task files: " + TASK_HELP)
    p.add_argument("--seeds", default="1-20",
                   help="seeds: a range LO-HI, a list, or both (e.g. 1-5,9); default 1-20")
    p.add_argument("--budget", type=int, default=None,
                   help="evaluation budget per job (default: the design search's default)")
    p.add_argument("--executor", default=None, metavar="SPEC",
                   help="where jobs run: local (default), process, dask://HOST:PORT or "
                        "dask://local; default $MODARM_EXECUTOR or local")
    p.add_argument("--workers", type=int, default=1,
                   help="local worker processes, or workers of a dask://local cluster "
                        "(default 1: in this process, or a 1-worker cluster)")
    p.add_argument("-o", "--output", required=True, metavar="DIR", help="sweep directory")
    p.add_argument("-q", "--quiet", action="store_true", help="no progress on stderr")
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    """Run the sweep; exit status 0 when every job is done, 1 when some failed."""
    import sys

    from modarm import api
    from modarm.cli_inputs import BUDGET, WORKERS, check_bounds
    from modarm.scale.executor import cli_spec
    from modarm.scale.sweep import parse_seeds

    check_bounds(args, {"budget": BUDGET, "workers": WORKERS})
    seeds = parse_seeds(args.seeds)
    res = api.sweep(args.tasks, seeds, args.output, budget=args.budget,
                    executor=cli_spec(args.executor), workers=args.workers,
                    progress=None if args.quiet else sys.stderr)
    return res.status
