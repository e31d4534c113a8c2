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
    p.add_argument("--quiet", action="store_true", help="no progress line")
    p.set_defaults(run=run)


class Progress:
    """The progress line: evaluations, best penalty, temperature, chain."""

    def __init__(self, budget: int, stream=None, interval: float = 3.0):
        self.stream = stream or sys.stderr
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self.budget = budget
        self.interval = 0.1 if self.tty else interval
        self.last = 0.0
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
        if now - self.last < self.interval:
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
        "failures": bd.failures(),
        "annealing": {"objective": result.objective,
                      "temperature": "of the objective (history.temperature)"},
        "history": {"evaluation": h["evaluation"], "current": h["current"],
                    "best": h["best"], "temperature": h["temperature"], "chain": h["chain"]},
    }


def run(args) -> int:
    from modarm.assembly.tables import format_assembly_table, format_dh_table
    from modarm.design.search import design
    from modarm.export.results import write_json_atomic
    from modarm.task import load_task

    task = load_task(args.task)
    progress = None if args.quiet else Progress(args.budget)
    try:
        result = design(task, seed=args.seed, budget=args.budget, workers=args.workers,
                        progress=progress)
    finally:
        if progress is not None:
            progress.close()
    inputs = {"task": str(args.task), "seed": args.seed, "budget": args.budget,
              "workers": args.workers}
    path = write_json_atomic(args.output, result_payload(result, task, inputs))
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
    print(f"\nwrote {path}")
    if result.success:
        return 0
    fails = result.breakdown.failures()
    print("not a solution: " + "; ".join(fails), file=sys.stderr)
    return 130 if result.message == "interrupted" else 1
