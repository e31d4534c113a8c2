"""Scale-out benchmark (issue 7): one worker vs 2 processes vs a 2-worker Dask LocalCluster.

Measured in one run, on the same work:

1. a design sweep of 2 tasks x 8 seeds (``run_sweep``; the tasks are the Fig. 4 task of the
   paper's Sec. 2.4 cut to its task points 1-4 and 5-8, tests/data/scale/fig4-*.task);
2. a fine FTWS cross-section of the Table 3 template (Sec. 4.5; x in [0, 3], z in [-3, 3],
   ``--grid`` x ``--grid`` samples, order 1), classified by
   :func:`modarm.faults.workspace.check_points` with ``executor=``: its own interleaved
   target blocks (4 per worker), each single-threaded. (``--block`` is used only by a
   ``check_points`` without an ``executor`` argument, mapped here in blocks.)

Start-up (starting the executor and its worker processes, or a LocalCluster, whose workers
import modarm and load its numba kernels at start: :mod:`modarm.scale.preload`) is shown
apart; the speed-up is on compute time, from a started executor to the last result (the
baseline is warmed first likewise). A process pool's forkserver lives as long as this
process: the first pool pays its start-up, later ones start warm. The configurations run in ``--repeat`` rounds, one run of each
per round, so that a slow spell of this shared machine (two busy vCPUs here run each job
5-25 % slower than one, from run to run) hits all of them; each one's fastest run counts,
and every run's time is printed. Every configuration must give results identical to the
baseline; the script says so. Target: speed-up >= 1.7 on 2 cores.

Usage::

    python benchmarks/scale.py [--seeds 8] [--budget 400] [--grid 101] [--block 256] [--repeat 3]
"""

from __future__ import annotations

import argparse
import functools
import inspect
import json
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from _record import Recorder  # the record's start time and load are taken at its import

from modarm.scale.executor import blocks, executor_slots, get_executor, map_ordered
from modarm.scale.sweep import run_sweep

ROOT = Path(__file__).resolve().parent.parent
TASKS = [ROOT / "tests" / "data" / "scale" / "fig4-near.task",
         ROOT / "tests" / "data" / "scale" / "fig4-far.task"]
CONFIGS = [("1 worker (in-process)", "local", 1),
           ("2 processes", "local", 2),
           ("Dask LocalCluster, 2 workers", "dask://local", 2)]


def load() -> str:
    """The 1, 5 and 15 minute load averages."""
    return " ".join(f"{x:.2f}" for x in os.getloadavg())


def _noop(x):
    return x


def started(ex) -> None:
    """Start the executor's worker processes (counted as start-up, not compute)."""
    n = executor_slots(ex)
    map_ordered(_noop, range(2 * n), ex)


def sweep_keys(out: Path) -> dict:
    keys = {}
    for p in sorted(out.glob("*/seed-*.json")):
        d = json.loads(p.read_text())
        keys[str(p.relative_to(out))] = (d["success"], d["penalty"], d["evaluations"],
                                         json.dumps(d["assembly"]), json.dumps(d["postures"]))
    return keys


def _best(runs: dict, name: str, run: tuple) -> None:
    """Keep the fastest run (by compute time, element 1) of a configuration and every time."""
    best, times = runs.get(name, (None, []))
    times.append(run[1])
    runs[name] = (run if best is None or run[1] < best[1] else best, times)


def _spread(times: list[float]) -> str:
    return f"{min(times):.1f}-{max(times):.1f}" if len(times) > 1 else f"{times[0]:.1f}"


def bench_sweep(seeds: list[int], budget: int, configs, repeat: int) -> list[tuple]:
    runs: dict = {}
    for _ in range(repeat):  # rounds over the configurations: a slow spell hits them all
        for name, spec, workers in configs:
            with tempfile.TemporaryDirectory() as tmp:
                t = time.perf_counter()
                with get_executor(spec, workers) as ex:
                    started(ex)
                    t_in = time.perf_counter()
                    res = run_sweep(TASKS, seeds, tmp, budget=budget, executor=ex,
                                    progress=None)
                    compute = time.perf_counter() - t_in
                wall = time.perf_counter() - t
                keys = sweep_keys(Path(tmp))
                job_s = sum(r["wall_s"] or 0.0 for r in res.summary["rows"])
            _best(runs, name, (wall, compute, keys, job_s, res.summary["counts"]["done"]))
    rows = []
    base = None
    for name, _, _ in configs:
        (wall, compute, keys, job_s, done), times = runs[name]
        base = base or (compute, keys)
        rows.append((name, wall, compute, base[0] / compute, keys == base[1], job_s, done,
                     _spread(times)))
    return rows


def ftws_block(targets: np.ndarray, *, chain) -> tuple:
    """Classify one block of positions (single-threaded numba, fixed seed)."""
    from modarm.faults.workspace import check_points

    r = check_points(chain, targets, 1, space="position", parallel=False, rng=0)
    return r.fault_tolerant, r.failing_joints, r.failing_angles


def bench_ftws(grid: int, block: int, configs, repeat: int) -> tuple[list, int, float, str]:
    from modarm.faults.robots import template_5dof
    from modarm.faults.templates import in_table3_ftws
    from modarm.faults.workspace import check_points

    chain = template_5dof()
    x, z = np.meshgrid(np.linspace(0.0, 3.0, grid), np.linspace(-3.0, 3.0, grid))
    pts = np.stack([x.ravel(), np.zeros(x.size), z.ravel()], -1)
    parts = [pts[s] for s in blocks(len(pts), block)]
    fn = functools.partial(ftws_block, chain=chain)
    fn(pts[:4])  # warm the baseline's numba caches
    native = "executor" in inspect.signature(check_points).parameters
    label = f"in blocks of {block}"
    if native:  # the FTWS check takes an executor itself: benchmark that
        label = "through check_points(..., executor=ex), its own blocks"
    runs: dict = {}
    for _ in range(repeat):  # rounds over the configurations, as in bench_sweep
        for name, spec, workers in configs:
            t = time.perf_counter()
            with get_executor(spec, workers) as ex:
                started(ex)
                t_in = time.perf_counter()
                if native:
                    r = check_points(chain, pts, 1, space="position", rng=0, executor=ex)
                    out = [(r.fault_tolerant, r.failing_joints, r.failing_angles)]
                else:
                    out = map_ordered(fn, parts, ex)
                compute = time.perf_counter() - t_in
            wall = time.perf_counter() - t
            _best(runs, name, (wall, compute, np.concatenate([o[0] for o in out]),
                               np.concatenate([o[2] for o in out])))
    rows = []
    base = None
    for name, _, _ in configs:
        (wall, compute, ft, fa), times = runs[name]
        same = base is None or (np.array_equal(ft, base[1])
                                and np.array_equal(fa, base[2], equal_nan=True))
        if base is None:
            base = (compute, ft, fa)
        rows.append((name, wall, compute, base[0] / compute, same, len(pts) / compute,
                     _spread(times)))
    inside = base[1]
    analytic = in_table3_ftws(pts)
    agree = float(np.mean(analytic == inside))
    return rows, len(pts), agree, label


def table(title: str, header: list[str], rows: list[list[str]]) -> str:
    widths = [max(len(h), *(len(r[i]) for r in rows)) for i, h in enumerate(header)]
    line = "  ".join(h.ljust(w) for h, w in zip(header, widths))
    out = [title, line, "-" * len(line)]
    out += ["  ".join(c.ljust(w) for c, w in zip(r, widths)) for r in rows]
    return "\n".join(out)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seeds", type=int, default=8, help="seeds per task (default 8)")
    ap.add_argument("--budget", type=int, default=400, help="evaluations per job (400)")
    ap.add_argument("--grid", type=int, default=101, help="FTWS samples per axis (101)")
    ap.add_argument("--block", type=int, default=256, help="FTWS samples per block (256)")
    ap.add_argument("--repeat", type=int, default=3,
                    help="rounds over the configurations; each one's fastest run counts "
                         "(default 3)")
    ap.add_argument("--no-dask", action="store_true", help="skip the Dask configuration")
    ap.add_argument("--only", choices=("sweep", "ftws"), default=None,
                    help="run one of the two benchmarks only")
    ap.add_argument("--record", action="store_true",
                    help="save the README's scale-out table (benchmarks/results/)")
    args = ap.parse_args(argv)
    configs = CONFIGS
    if args.no_dask:
        configs = CONFIGS[:2]
    else:
        try:
            import dask.distributed  # noqa: F401
        except ImportError:
            print("dask not installed (pip install 'modarm[dask]'): skipping Dask",
                  file=sys.stderr)
            configs = CONFIGS[:2]
    print(f"cores: {os.cpu_count()}, load average before: {load()}")
    seeds = list(range(1, args.seeds + 1))
    head = ["executor", "start-up s", "compute s", "speed-up", "same results"]
    srows = frows = []
    if args.only != "ftws":
        srows = bench_sweep(seeds, args.budget, configs, args.repeat)
        print(table(f"\nDesign sweep: 2 tasks x {args.seeds} seeds, budget {args.budget} "
                f"(best of {args.repeat})", head + ["sum of job s", "jobs done", "all runs s"],
                [[n, f"{w - c:.1f}", f"{c:.1f}", f"{s:.2f}x", "yes" if ok else "NO",
                  f"{j:.1f}", str(d), sp] for n, w, c, s, ok, j, d, sp in srows]))
    if args.only != "sweep":
        frows, npts, agree, label = bench_ftws(args.grid, args.block, configs, args.repeat)
        print(table(f"\nFTWS, Table 3 template, order 1: {args.grid} x {args.grid} = {npts} "
                    f"samples {label} (best of {args.repeat})",
                    head + ["points/s", "all runs s"],
                    [[n, f"{w - c:.1f}", f"{c:.1f}", f"{s:.2f}x", "yes" if ok else "NO",
                      f"{p:.0f}", sp] for n, w, c, s, ok, p, sp in frows]))
        print(f"(FTWS samples agreeing with the analytic Table 3 region: {100 * agree:.1f}%)")
    print(f"\nload average after: {load()}; target speed-up >= 1.70x on 2 cores")
    if args.record and srows and frows:
        names = [r[0] for r in srows]
        rec = Recorder("scale")

        def cells(rows):
            return " | ".join(f"{c:.1f} s" + (f" (**{s:.2f}x**)" if i else "") +
                              ("" if ok else " DIFFERENT results")
                              for i, (_, _, c, s, ok, *_r) in enumerate(rows))
        rec.table("scale", ["| | " + " | ".join(names) + " |",
                            "|---|" + "---|" * len(names),
                            f"| sweep, 2 tasks x {args.seeds} seeds, budget {args.budget} | "
                            f"{cells(srows)} |",
                            f"| FTWS, Table 3 cross-section {args.grid} x {args.grid} | "
                            f"{cells(frows)} |"])
        rec.save()
    ok = all(r[3] for r in srows + frows)
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
