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
    p = sub.add_parser("design", help="design an assembly for a task (simulated annealing)",
                       description="Search the module catalog for an assembly that meets every "
                                   "requirement of the task (reachability, joint limits, "
                                   "obstacles, isotropy) by simulated annealing on the penalty "
                                   "of paper Sec. 2.3.")
    p.add_argument("task", help="task file (paper format or TOML)")
    p.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    p.add_argument("--budget", type=int, default=20_000,
                   help="maximum penalty evaluations (default 20000)")
    p.add_argument("--workers", type=int, default=1,
                   help="processes running annealing chains (same result for any number)")
    p.add_argument("-o", "--output", default=DEFAULT_OUTPUT,
                   help=f"result file, modarm.design/1 JSON (default {DEFAULT_OUTPUT})")
    p.add_argument("--executor", default=None, metavar="SPEC",
                   help="where chains run: local (default), process, dask://HOST:PORT or "
                        "dask://local; default $MODARM_EXECUTOR or local")
    p.add_argument("--quiet", action="store_true", help="no progress line")
    p.add_argument("--fault-tolerance", type=int, default=None, metavar="K",
                   help="require k-fault tolerance at every task point: any K joints frozen, "
                        "the rest still meet the task (default: the task's option, else 0)")
    p.add_argument("--ft-mode", choices=("general", "task"), default=None,
                   help="general: frozen at any angle in the joint's range (paper Secs. 3-4); "
                        "task: at any angle the fault-free motion through the task points "
                        "passes through (Sec. 5) (default: the task's option, else general)")
    p.add_argument("--max-dof", type=int, default=None, metavar="N",
                   help="let the DOF grow up to N (default with fault tolerance: dof + 2K "
                        "general, dof + K task; without: the task's dof)")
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


def breakdown_table(bd) -> str:
    """Per task point: P_task and its four terms, with the raw values."""
    head = (f"{'point':>5}  {'penalty':>9}  {'reach':>9}  {'limits':>9}  {'obstacles':>9}  "
            f"{'isotropy':>9}  {'mi':>6}  {'pos err':>9}  {'rot err':>8}")
    lines = [head]
    for k in range(bd.terms.shape[0]):
        t = bd.terms[k]
        lines.append(f"{k + 1:>5}  {t.sum():>9.3g}  {t[0]:>9.3g}  {t[1]:>9.3g}  {t[2]:>9.3g}  "
                     f"{t[3]:>9.3g}  {bd.isotropy[k]:>6.3f}  {bd.pos_err[k]:>9.2e}  "
                     f"{math.degrees(bd.rot_err[k]):>7.2e}d")
    return "\n".join(lines)


def result_payload(result, task, inputs: dict) -> dict:
    """DESIGN.md's ``modarm.design/1`` document for a :class:`~modarm.design.search.DesignResult`."""
    from modarm.design.penalty import REQUIREMENTS
    from modarm.export.results import assembly_to_list, chain_to_dict

    bd = result.breakdown
    postures = []
    per_point = []
    for k in range(bd.terms.shape[0]):
        postures.append({"point": k + 1, "theta_deg": [math.degrees(v) for v in bd.q[k]],
                         "isotropy": float(bd.isotropy[k]),
                         "penalty": float(bd.terms[k].sum())})
        row = {"point": k + 1, "penalty": float(bd.terms[k].sum())}
        row.update({name: float(bd.terms[k, r]) for r, name in enumerate(REQUIREMENTS)})
        row.update({"pos_err": float(bd.pos_err[k]), "rot_err_deg": math.degrees(bd.rot_err[k]),
                    "isotropy_value": float(bd.isotropy[k]),
                    "penetration": float(bd.penetration[k])})
        per_point.append(row)
    h = result.history
    return {
        "schema": "modarm.design/1",
        "success": bool(result.success),
        "penalty": float(result.penalty),
        "evaluations": int(result.evaluations),
        "seed": int(result.seed),
        "wall_s": round(float(result.wall_s), 3),
        "assembly": assembly_to_list(result.assembly),
        **chain_to_dict(result.chain),
        "postures": postures,
        "task": inputs.get("task"),
        "inputs": inputs,
        "stop_reason": result.message,
        "trials": int(result.trials),
        "chains": int(result.chains),
        "mi_min": float(task.mi_min),
        "tolerance": {"position": task.options.tolerance_position,
                      "angle_deg": task.options.tolerance_angle_deg},
        "breakdown": per_point,
        "failures": bd.failures() + ft_failures(getattr(result, "fault_tolerance", None)),
        "fault_tolerance": getattr(result, "fault_tolerance", None),
        "annealing": {"objective": result.objective,
                      "temperature": "of the objective (history.temperature)"},
        "history": {"evaluation": h["evaluation"], "current": h["current"],
                    "best": h["best"], "temperature": h["temperature"], "chain": h["chain"]},
    }


def ft_failures(summary: dict | None) -> list[str]:
    """One phrase per task point that a design's fault tolerance record marks as failing."""
    out = []
    for p in (summary or {}).get("points", []):
        if p["fault_tolerant"]:
            continue
        wf = p.get("worst_failure")
        what = ("; ".join(f"joint {j} frozen at {a:.1f} deg"
                          for j, a in zip(wf["joints"], wf["angles_deg"]))
                if wf else "the fault-free posture does not reach the point")
        out.append(f"point {p['point']}: fault tolerance ({what}; score {p['score']:.3g})")
    if summary and not out and not summary.get("confirmed"):
        out.append("fault tolerance: not confirmed by the dense check")
    return out


def ft_table(summary: dict) -> str:
    """Per task point: fault tolerant or not, the worst failure, its score and margin."""
    lines = [f"{'point':>5}  {'tolerant':>8}  {'worst failure':>28}  {'score':>9}  {'margin':>8}"]
    for p in summary["points"]:
        wf = p.get("worst_failure")
        what = (", ".join(f"joint {j} at {a:.1f} deg" for j, a in zip(wf["joints"],
                                                                       wf["angles_deg"]))
                if wf else "-")
        sc = "-" if p["score"] is None else f"{p['score']:.3g}"
        mg = "-" if p["margin"] is None else f"{p['margin']:.3g}"
        lines.append(f"{p['point']:>5}  {'yes' if p['fault_tolerant'] else 'NO':>8}  "
                     f"{what:>28}  {sc:>9}  {mg:>8}")
    return "\n".join(lines)


def task_with_fault_tolerance(task, order, mode):
    """The task with the command line's fault tolerance options applied (validated)."""
    import dataclasses

    from modarm.errors import RequestError

    o = task.options
    k = o.fault_tolerance if order is None else int(order)
    if k < 0:
        raise RequestError(f"--fault-tolerance: expected an order k >= 0, got {k}")
    m = mode or o.fault_tolerance_mode
    if (k, m) == (o.fault_tolerance, o.fault_tolerance_mode):
        return task
    return dataclasses.replace(task, options=dataclasses.replace(
        o, fault_tolerance=k, fault_tolerance_mode=m))


def _bounds():
    """The bounds of the numeric options (:mod:`modarm.limits`)."""
    from modarm import limits as L
    from modarm.cli_inputs import BUDGET, SEED, WORKERS, Bound

    return {"seed": SEED, "budget": BUDGET, "workers": WORKERS,
            "fault_tolerance": Bound(None, L.MAX_DOF - 1), "max_dof": Bound(1, L.MAX_DOF)}


def run(args) -> int:
    from modarm._io import check_outputs
    from modarm.assembly.tables import format_assembly_table, format_dh_table
    from modarm.cli_inputs import check_bounds
    from modarm.design.search import SearchOptions, design, max_dof_for
    from modarm.errors import ModarmError, RequestError
    from modarm.export.results import write_json_atomic
    from modarm.scale.executor import cli_spec, get_executor, stop_now
    from modarm.task import load_task

    check_bounds(args, _bounds())
    check_outputs([("TASK", args.task)], [("-o", args.output)])
    task = task_with_fault_tolerance(load_task(args.task), args.fault_tolerance, args.ft_mode)
    if args.max_dof is not None and args.max_dof < task.dof:
        raise RequestError(f"--max-dof: expected at least the task's dof {task.dof}, "
                           f"got {args.max_dof}")
    options = SearchOptions(max_dof=args.max_dof)
    max_dof = max_dof_for(task, options)
    args.result_file = (args.output, "modarm.design/1")  # what a bug below still writes
    progress = None if args.quiet else Progress(args.budget)
    inputs = {"task": str(args.task), "seed": args.seed, "budget": args.budget,
              "workers": args.workers}
    if task.options.fault_tolerance > 0 or args.max_dof is not None:
        inputs.update({"fault_tolerance": int(task.options.fault_tolerance),
                       "ft_mode": task.options.fault_tolerance_mode, "max_dof": max_dof})
    try:
        spec = cli_spec(args.executor)
        with get_executor(spec, args.workers) as ex:
            own = spec is None and args.workers == 1  # sequential chains, live progress
            result = design(task, seed=args.seed, budget=args.budget, workers=args.workers,
                            progress=progress, options=options,
                            executor=None if own else ex)
            if result.message == "interrupted":
                stop_now(ex)  # Ctrl-C: the speculative chains still running are not waited for
    except Exception as exc:
        partial = getattr(exc, "design_result", None)
        if partial is not None and not isinstance(exc, ModarmError):
            # the chains that finished before the failure: written, marked as a failure
            payload = result_payload(partial, task, inputs)
            payload.update(success=False, stop_reason="error",
                           error=f"{type(exc).__name__}: {' '.join(str(exc).split())}")
            write_json_atomic(args.output, payload)
            args.result_file = None
            args.result_written = args.output
        raise
    finally:
        if progress is not None:
            progress.close()
    path = write_json_atomic(args.output, result_payload(result, task, inputs))
    args.result_file = None  # written: a later failure must not replace it
    status = "solution" if result.success else "no solution"
    print(f"{status}: assembly {result.assembly}  penalty {result.penalty:.4g}  "
          f"after {result.evaluations} evaluations ({result.chains} chain(s), "
          f"{result.wall_s:.1f} s, stop: {result.message})\n")
    print("Table 1: modules")
    print(format_assembly_table(result.assembly))
    print("\nTable 2: D-H parameters (degrees)")
    print(format_dh_table(result.chain))
    print("\nPenalty per task point")
    print(breakdown_table(result.breakdown))
    ft = result.fault_tolerance
    if ft is not None:
        print(f"\nFault tolerance ({ft['mode']}, order {ft['order']}): achieved order "
              f"{ft['achieved']} ({'confirmed by the dense check' if ft['confirmed'] else 'not confirmed'}; "
              f"{ft['n_angles']} frozen angles per joint)")
        print(ft_table(ft))
    print(f"\nwrote {path}")
    if result.success:
        return 0
    fails = result.breakdown.failures() + ft_failures(ft)
    print("not a solution: " + "; ".join(fails), file=sys.stderr)
    return 130 if result.message == "interrupted" else 1
