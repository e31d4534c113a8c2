"""Benchmark: a new user's first design, with an empty numba cache, then the same cached.

    python benchmarks/first_run.py [--record]

Runs ``modarm design examples/paper-fig4.task --seed 1`` in a child process with
``NUMBA_CACHE_DIR`` a fresh empty folder (every kernel compiles), then again with that cache
(every kernel loads), and prints both wall times, the evaluations and whether the command
announced the compile. Target (issue 16): the kernels compile in 20 s or less.
"""

from __future__ import annotations

import argparse
import os
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from _record import Recorder

ROOT = Path(__file__).resolve().parents[1]


def run(cache: str) -> tuple[float, str]:
    env = dict(os.environ, NUMBA_CACHE_DIR=cache,
               PYTHONPATH=os.pathsep.join([str(ROOT / "src")] +
                                          [p for p in [os.environ.get("PYTHONPATH")] if p]))
    with tempfile.TemporaryDirectory() as out:
        t0 = time.perf_counter()
        r = subprocess.run([sys.executable, "-m", "modarm", "design",
                            str(ROOT / "examples" / "paper-fig4.task"), "--seed", "1",
                            "-o", str(Path(out) / "d.json")], env=env, capture_output=True,
                           text=True, check=False)
        wall = time.perf_counter() - t0
    if r.returncode != 0:
        raise SystemExit(f"modarm design failed:\n{r.stderr[-2000:]}")
    return wall, r.stdout + r.stderr


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--record", action="store_true", help="save the performance table's row (benchmarks/results/)")
    rec = Recorder("first_run") if ap.parse_args().record else None
    print(f"load average before {os.getloadavg()[0]:.2f}")
    with tempfile.TemporaryDirectory() as cache:
        cold, text = run(cache)
        warm, _ = run(cache)
    m = re.search(r"after (\d+) evaluations", text)
    evals = int(m.group(1)) if m else None
    sys.path.insert(0, str(ROOT / "src"))
    from modarm._jit import COMPILE_NOTICE

    announced = COMPILE_NOTICE in text
    print(f"empty cache: {cold:.1f} s ({evals} evaluations; compile announced: {announced}); "
          f"cached: {warm:.1f} s; load average after {os.getloadavg()[0]:.2f}")
    if rec is not None:
        rec.row("first run of `modarm design examples/paper-fig4.task --seed 1` with an empty "
                "numba cache",
                f"**{cold:.1f} s** in all ({'compiling, announced by the command, then ' if announced else ''}"
                f"{evals} evaluations); the same command cached {warm:.1f} s",
                "issue 16: compile <= 20 s")
        rec.save()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
