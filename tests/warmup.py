"""Compile modarm's numba kernel trees into ``NUMBA_CACHE_DIR`` before the test suite runs
(``make test`` runs this first, with the suite's cache): each tree once, the trees spread
over the cores.

Why: on a clean clone every kernel compiles at its first call, and most of a cold suite's
CPU time is compiling (an IMPROV design's kernels: about 120 CPU seconds cold, 4 s from the
cache). With ``pytest -n 2`` both workers start on the longest groups, which share kernels
(the IMPROV design, its fault-tolerance checks, the README's kit workflow), so both compiled
the same trees at the same time, on the same two cores: the suite paid the compile twice.
Here each command below exercises one tree on a tiny problem (a few evaluations; the
results are thrown away), two commands at a time (``--jobs``, default the core count), and
the test workers then load the machine code from the cache (the README's wheel install
too: modarm files its kernels by source digest and place in the package, not by folder).

This is an optimisation only: it checks nothing and cannot fail the suite (a command's exit
status is printed, not acted on; a test that needs a kernel compiles it as before). Without
``NUMBA_CACHE_DIR`` there is no shared cache and it does nothing.

    NUMBA_CACHE_DIR=DIR python tests/warmup.py [--jobs N]
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
EX = "examples"

#: (name, modarm arguments) per kernel tree, the longest compiles first (on the
#: development machine, cold: the IMPROV design about 120 CPU s). ``{out}`` is a scratch
#: folder; a name with several argument lists runs them in order (the later read the former's
#: file).
COMMANDS = [
    ("improv-design", ["design", f"{EX}/improv-task.toml", "--seed", "1", "--budget", "3",
                       "-o", "{out}/improv.json", "--quiet"]),
    ("improv-ft-check", ["ft-check", f"{EX}/improv-task-ft.json",
                         f"{EX}/improv-task.points.csv", "--order", "1", "--joint-limits"]),
    ("paper-design", ["design", f"{EX}/paper-fig4.task", "--seed", "1", "--budget", "3",
                      "-o", "{out}/paper.json", "--quiet"]),
    ("ft-design", ["design", f"{EX}/ft-task.toml", "--seed", "1", "--fault-tolerance", "1",
                   "--budget", "3", "-o", "{out}/ft.json", "--quiet"]),
    ("improv-ft-design", ["design", f"{EX}/improv-ft-task.toml", "--seed", "2",
                          "--fault-tolerance", "1", "--budget", "3", "-o",
                          "{out}/improv-ft.json", "--quiet"]),
    ("improv-ft-check-kinematic", ["ft-check", f"{EX}/improv-task-ft.json",
                                   f"{EX}/improv-task.points.csv", "--order", "1",
                                   "--joint-limits", "--kinematic"]),
    ("ftws-certify", ["ftws", "template:5dof", "--grid", "5", "--bounds", "0", "3", "-3", "3",
                      "--certify", "-q", "-o", "{out}/ftws.json"]),
    ("ft-check-template", ["ft-check", "template:5dof", f"{EX}/template5-points.csv",
                           "--order", "1"]),
    ("trajectory", ["trajectory", "planar:1,1,1", f"{EX}/paths/planar-circle-ok.csv",
                    "-o", "{out}/traj.json"]),
    ("trajectory-spatial", ["trajectory", f"{EX}/paths/spatial4.robot.json",
                            f"{EX}/paths/spatial4-circle-ok.csv", "--grid", "8,8",
                            "-o", "{out}/sp.json"]),
    # a solution to export: seed 1 succeeds after 326 evaluations (the budget is a cap)
    ("cobra-primitives", ["design", "PTP_1", "--modules", "geometric_primitive_modules",
                          "--seed", "1", "--budget", "3000", "-o", "{out}/ptp1.json",
                          "--quiet"],
     ["export", "{out}/ptp1.json", "--cobra", "{out}/ptp1-cobra"]),
    ("cobra-mesh", ["design", "PTP_3", "--modules", "IMPROV", "--seed", "1", "--budget", "3",
                    "-o", "{out}/ptp3.json", "--quiet"]),
]


def _run(name: str, commands: tuple[list[str], ...], out: str, env: dict):
    """(name, exit statuses, seconds) of the job's commands, run one after another."""
    t0 = time.perf_counter()
    statuses = []
    for args in commands:
        argv = [sys.executable, "-m", "modarm", *(a.replace("{out}", out) for a in args)]
        statuses.append(subprocess.run(argv, cwd=ROOT, env=env, stdout=subprocess.DEVNULL,
                                       stderr=subprocess.DEVNULL, check=False).returncode)
    return name, statuses, time.perf_counter() - t0


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--jobs", type=int, default=os.cpu_count() or 1)
    a = p.parse_args(argv)
    if not os.environ.get("NUMBA_CACHE_DIR"):
        print("warmup: NUMBA_CACHE_DIR is not set, nothing to warm", file=sys.stderr)
        return 0
    # once per kernel sources: a cache already warmed for these sources is left as it is
    from modarm._jit import kernel_sources_digest

    done = Path(os.environ["NUMBA_CACHE_DIR"]) / f"warmup-{kernel_sources_digest()[:16]}"
    if done.exists():
        print(f"warmup: {done} exists, the kernels are cached", file=sys.stderr)
        return 0
    env = dict(os.environ, MPLBACKEND="Agg")
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="modarm-warmup-") as out, \
            ThreadPoolExecutor(max(1, a.jobs)) as pool:
        futures = [pool.submit(_run, name, commands, out, env)
                   for name, *commands in COMMANDS]
        for f in futures:
            name, statuses, dt = f.result()
            print(f"warmup: {name:28s} exit {statuses}  {dt:6.1f} s", file=sys.stderr)
    done.parent.mkdir(parents=True, exist_ok=True)
    done.touch()
    print(f"warmup: kernels compiled into {os.environ['NUMBA_CACHE_DIR']} in "
          f"{time.perf_counter() - t0:.1f} s", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
