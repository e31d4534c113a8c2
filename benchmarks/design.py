"""Benchmark: the paper's Fig. 4 task (Sec. 2.4) designed for seeds 1..20.

Prints per seed the evaluations to a solution (P_conf computations, paper Sec. 2.4's
"configurations evaluated"), then the median and quartiles, the median wall time and penalty
evaluations per second, next to the paper's about 2,700 evaluations (the baseline; ratios are
paper / ours). Targets (issue 3): every seed solved within 20,000 evaluations, median at most
1,000 evaluations and at most 30 s wall on a 2-core machine.

    python benchmarks/design.py [--seeds 1-20] [--budget 20000] [--jobs 1]

``--jobs N`` runs N seeds at once in processes (each search itself single-process); wall times
are then per seed under that load.
"""

from __future__ import annotations

import argparse
import os
import time
from concurrent.futures import ProcessPoolExecutor

import numpy as np

from modarm.scale.sweep import parse_seeds

PAPER_EVALUATIONS = 2700


def _one(args):
    seed, budget = args
    from modarm.data import paper_fig4_path
    from modarm.design.search import design
    from modarm.task import load_task

    task = load_task(paper_fig4_path())
    t = time.perf_counter()
    r = design(task, seed=seed, budget=budget)
    return seed, r.success, r.evaluations, r.trials, r.chains, time.perf_counter() - t, \
        str(r.assembly)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", default="1-20")
    ap.add_argument("--budget", type=int, default=20_000)
    ap.add_argument("--jobs", type=int, default=1)
    args = ap.parse_args()
    seeds = parse_seeds(args.seeds)
    # compile the kernels once before timing
    _one((0, 1))
    print(f"load average before: {os.getloadavg()[0]:.2f}; {os.cpu_count()} CPUs; "
          f"jobs {args.jobs}")
    print(f"{'seed':>4}  {'solved':>6}  {'evals':>6}  {'trials':>6}  {'chains':>6}  "
          f"{'wall s':>7}  assembly")
    rows = []
    t_all = time.perf_counter()
    work = [(s, args.budget) for s in seeds]
    if args.jobs > 1:
        with ProcessPoolExecutor(args.jobs) as ex:
            results = ex.map(_one, work)
            for r in results:
                rows.append(r)
                print(f"{r[0]:>4}  {r[1]!s:>6}  {r[2]:>6}  {r[3]:>6}  {r[4]:>6}  {r[5]:>7.1f}  "
                      f"{r[6]}", flush=True)
    else:
        for w in work:
            r = _one(w)
            rows.append(r)
            print(f"{r[0]:>4}  {r[1]!s:>6}  {r[2]:>6}  {r[3]:>6}  {r[4]:>6}  {r[5]:>7.1f}  "
                  f"{r[6]}", flush=True)
    total_wall = time.perf_counter() - t_all
    solved = [r for r in rows if r[1]]
    ev = np.array([r[2] for r in rows], dtype=float)
    wall = np.array([r[5] for r in rows])
    q1, med, q3 = np.percentile(ev, [25, 50, 75])
    rate = ev.sum() / wall.sum()
    print()
    print(f"solved                     {len(solved)}/{len(rows)} within {args.budget} evaluations")
    print(f"evaluations to a solution  median {med:.0f}  (quartiles {q1:.0f} .. {q3:.0f}, "
          f"max {ev.max():.0f})")
    print(f"paper (Sec. 2.4)           about {PAPER_EVALUATIONS}  -> paper / median = "
          f"{PAPER_EVALUATIONS / med:.1f}x")
    print(f"wall time per design       median {np.median(wall):.1f} s  (quartiles "
          f"{np.percentile(wall, 25):.1f} .. {np.percentile(wall, 75):.1f}, max {wall.max():.1f})")
    print(f"penalty evaluations / s    {rate:.0f}  (all seeds, one process each)")
    print(f"total wall                 {total_wall:.0f} s; load average after "
          f"{os.getloadavg()[0]:.2f}")
    print(f"targets: all solved {'yes' if len(solved) == len(rows) else 'NO'}; median <= 1000 "
          f"{'yes' if med <= 1000 else 'NO'}; median wall <= 30 s "
          f"{'yes' if np.median(wall) <= 30 else 'NO'}")


if __name__ == "__main__":
    main()
