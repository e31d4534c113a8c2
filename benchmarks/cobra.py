"""Benchmark: CoBRA's PTP_1 designed by modarm and by timor-python's GA, side by side.

(``--task PTP_3``: another shipped CoBRA task, modarm only, recorded as ``cobra-PTP_3``.)

For each module set (geometric_primitive_modules, IMPROV) and seed: modarm's design search
(``modarm.design.search.design`` on the CoBRA task read with ``--modules``) and timor's genetic
algorithm (``../shared/peer/timor_ga_baseline.py``, timor's class defaults: population 20, 100
generations, 12 genes; its fitness builds the robot at the task's base pose and solves timor's
IK for every goal), both in this run. A run succeeds at its first *valid assembly*:

* modarm: every goal reached within its tolerance, joint limits, obstacles (P_conf == 0; the
  search stops there);
* timor's GA: every goal reached within its tolerance by timor's IK, within the joint limits,
  and free of collisions, self-collisions included (the GA runs on; the script notes when).

Evaluations are modarm's P_conf computations and timor's fitness calls up to that point; wall
time is to that point too (modarm's numba kernels are compiled before timing). modarm's
solutions are then exported (``modarm.export.cobra``, trajectory included) and checked by
timor's own ``SolutionTrajectory.valid`` (``benchmarks/timor_check.py``): the last column
counts the solutions timor accepts as complete CoBRA solutions (torques, self-collision along
the trajectory and all).

    python benchmarks/cobra.py [--seeds 0-9] [--budget 20000] [--timor /work/tvenv/bin/python]
                               [--sets geometric_primitive_modules,IMPROV] [--no-timor-ga]
                               [--record]

Without timor's interpreter (``--timor`` or MODARM_TIMOR_PYTHON) only modarm's rows run.
``--record`` saves modarm's rows in ``benchmarks/results/cobra.json`` and, when the GA ran,
the GA's in ``benchmarks/results/cobra-ga.json`` (timor's GA does not depend on modarm's
code, so ``--no-timor-ga --record`` keeps the GA's last record); ``benchmarks/results.py``
joins them into the README's table.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from _record import Recorder  # benchmarks/_record.py: the record's start and load are taken here

from modarm.scale.sweep import parse_seeds

HERE = Path(__file__).resolve().parent
PEER = Path("/work/shared/peer/timor_ga_baseline.py")
SHARED = Path("/work/shared/cobra")


def _modarm_run(db_name, seed, budget, out_dir, timor, task_name="PTP_1"):
    from modarm.design.search import design
    from modarm.export.cobra import export_cobra
    from modarm.modules import sample_db_path
    from modarm.task import load_task
    from modarm.task.cobra_format import sample_task_path

    task = load_task(sample_task_path(task_name), modules=sample_db_path(db_name))
    t0 = time.perf_counter()
    r = design(task, seed=seed, budget=budget)
    wall = time.perf_counter() - t0
    row = {"seed": seed, "ok": bool(r.success), "evals": int(r.evaluations), "wall": wall,
           "modules": len(r.assembly), "timor_valid": None, "why": "", "torque": None}
    if r.success and timor:
        out = Path(out_dir) / f"{task_name}-{db_name}-{seed}"
        try:
            export_cobra(task, r.assembly, r.breakdown.q, out, seed=seed,
                         computation_time=r.wall_s)
        except Exception as e:  # noqa: BLE001 - reported in the table
            row["timor_valid"], row["why"] = False, f"export: {e}"
            return row
        res = subprocess.run([timor, str(HERE / "timor_check.py"), "solution",
                              str(out / f"solution-simple_{task_name}.json"), "--task",
                              str(out / "simple" / f"{task_name}.json")], capture_output=True,
                             text=True, check=False)
        try:
            v = json.loads(res.stdout.strip().splitlines()[-1])
            row["timor_valid"] = bool(v["valid"])
            row["why"] = ",".join(k for k, ok in v["constraints"].items() if not ok)
            row["torque"] = v.get("max_torque_ratio")
        except (IndexError, ValueError, KeyError):
            row["timor_valid"], row["why"] = False, "checker failed: " + res.stderr[-200:]
    return row


def _timor_ga(db_name, seeds, timor, scratch):
    """Per seed: success, fitness evaluations and seconds to the first valid assembly."""
    cmd = [timor, str(PEER), "--task", "PTP_1", "--db", db_name, "--hp", "class-defaults",
           "--seeds", *map(str, seeds), "--home", str(Path(scratch) / "home"),
           "--out", str(Path(scratch) / "out"), "--tasks", str(SHARED / "tasks"),
           "--modules", str(SHARED / "modules")]
    res = subprocess.run(cmd, capture_output=True, text=True, check=False)
    rows = []
    for line in res.stderr.splitlines():
        line = line.strip()
        if line.startswith("{") and '"seed"' in line:
            d = json.loads(line)
            ok = d["first_valid_eval"] is not None
            rows.append({"seed": d["seed"], "ok": ok,
                         "evals": d["first_valid_eval"] if ok else d["evals"],
                         "wall": d["first_valid_s"] if ok else d["total_s"],
                         "ms_per_eval": d["mean_eval_ms"], "total_evals": d["evals"]})
    if not rows:
        raise RuntimeError(f"timor's GA gave no results: {res.stderr[-1000:]}")
    return rows


def _median(xs):
    return statistics.median(xs) if xs else float("nan")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--task", default="PTP_1",
                    help="the CoBRA task (simple/NAME, shipped with modarm); the GA runs only "
                         "for PTP_1")
    ap.add_argument("--seeds", default="0-9")
    ap.add_argument("--budget", type=int, default=20_000)
    ap.add_argument("--sets", default="geometric_primitive_modules,IMPROV")
    ap.add_argument("--timor", default=os.environ.get("MODARM_TIMOR_PYTHON"),
                    help="timor-python's interpreter (default $MODARM_TIMOR_PYTHON)")
    ap.add_argument("--no-timor-ga", action="store_true", help="skip timor's GA runs")
    ap.add_argument("--record", action="store_true",
                    help="save the rows in benchmarks/results/cobra.json (and cobra-ga.json)")
    args = ap.parse_args()
    seeds = parse_seeds(args.seeds)
    sets = [s for s in args.sets.split(",") if s]
    if args.timor and not Path(args.timor).exists():
        print(f"--timor: {args.timor} does not exist", file=sys.stderr)
        return 2
    scratch = tempfile.mkdtemp(prefix="modarm-cobra-bench-")
    print(f"load average before: {os.getloadavg()[0]:.2f}; {os.cpu_count()} CPUs; seeds "
          f"{seeds[0]}..{seeds[-1]}; scratch {scratch}")
    # compile every kernel before timing: a whole untimed run, success path included (a run cut
    # short by a small budget leaves the kernels of a found design uncompiled, and the first
    # timed seed paid for them: 188 s for PTP_3's seed 1, 18 s once cached)
    _modarm_run(sets[0], seeds[0], args.budget, scratch, None, args.task)
    table = []
    notes = {"modarm design": [], "timor GA": []}   # for the record: rejections, GA time
    for db_name in sets:
        rows = []
        for s in seeds:
            r = _modarm_run(db_name, s, args.budget, scratch, args.timor, args.task)
            rows.append(r)
            print(f"modarm {db_name} seed {s}: {'valid' if r['ok'] else 'none'} after "
                  f"{r['evals']} evaluations, {r['wall']:.2f} s, {r['modules']} modules"
                  + ("" if r["timor_valid"] is None else
                     f"; timor's checker: {'valid' if r['timor_valid'] else 'rejects'}"
                     + (f" ({r['why']})" if r["why"] else "")), flush=True)
        table.append((db_name, "modarm design", rows))
        bad = [f"seed {r['seed']} ({r['why'] or 'rejected'})" for r in rows
               if r["timor_valid"] is False]
        if bad:
            notes["modarm design"].append(f"timor's checker rejects modarm's {db_name} "
                                          "solutions of " + ", ".join(bad))
        torques = [r["torque"] for r in rows if r["timor_valid"] and r["torque"] is not None]
        if torques and max(torques) > 0:
            notes["modarm design"].append(
                f"{db_name}: the largest joint torque along the accepted trajectories, by "
                f"timor's inverse dynamics, is {max(torques):.2f} of its limit")
        if args.timor and not args.no_timor_ga and args.task == "PTP_1":
            t0 = time.perf_counter()
            ga = _timor_ga(db_name, seeds, args.timor, scratch)
            for r in ga:
                print(f"timor GA {db_name} seed {r['seed']}: {'valid' if r['ok'] else 'none'} "
                      f"after {r['evals']} evaluations, {r['wall']:.2f} s "
                      f"({r['ms_per_eval']} ms per evaluation)", flush=True)
            spent = time.perf_counter() - t0
            print(f"  (timor GA runs took {spent:.0f} s in all)")
            notes["timor GA"].append(f"timor's GA on {db_name}: {len(seeds)} seeds took "
                                     f"{spent:.0f} s in all")
            table.append((db_name, "timor GA", ga))
    print()
    head = ("| module set | method | valid assemblies | evaluations to the first (median, "
            "range) | wall s to the first (median, range) | ms per evaluation | timor accepts "
            "the full solution |")
    print(head)
    print("|" + "---|" * 7)
    med = {}
    lines = {"modarm design": [], "timor GA": []}
    for db_name, method, rows in table:
        ok = [r for r in rows if r["ok"]]
        ev = [r["evals"] for r in ok]
        wall = [r["wall"] for r in ok]
        per = [1000 * r["wall"] / r["evals"] for r in rows if r["evals"]] if method.startswith(
            "modarm") else [r["ms_per_eval"] for r in rows]
        med[(db_name, method)] = _median(wall)
        acc = "-"
        if method.startswith("modarm") and any(r["timor_valid"] is not None for r in rows):
            acc = f"{sum(bool(r['timor_valid']) for r in rows)}/{len(rows)}"
        rng_e = f"{min(ev)}-{max(ev)}" if ev else "-"
        rng_w = f"{min(wall):.2f}-{max(wall):.2f}" if wall else "-"
        line = (f"| {db_name} | {method} | {len(ok)}/{len(rows)} | "
                f"{_median(ev) if ev else '-'} ({rng_e}) | "
                f"{_median(wall):.2f} ({rng_w}) | {_median(per):.1f} | {acc} |")
        print(line)
        lines[method].append(line)
    print()
    for db_name in sets:
        a, b = med.get((db_name, "modarm design")), med.get((db_name, "timor GA"))
        if a and b and not (math.isnan(a) or math.isnan(b)):
            print(f"{db_name}: timor GA / modarm median wall time to the first valid assembly "
                  f"= {b / a:.1f}x")
    if args.record:
        names = ((("cobra", "modarm design"), ("cobra-ga", "timor GA")) if args.task == "PTP_1"
                 else ((f"cobra-{args.task}", "modarm design"),))
        for name, method in names:
            if lines[method]:
                rec = Recorder(name)
                rec.table(name, [head, "|" + "---|" * 7, *lines[method]])
                rec.data["median_wall_s"] = {db: None if math.isnan(v) else v
                                              for (db, m), v in med.items() if m == method}
                rec.data["notes"] = notes[method]
                rec.save()
    return 0


if __name__ == "__main__":
    sys.exit(main())
