"""Benchmark: a new user's first design, with an empty numba cache, then the same cached.

    python benchmarks/first_run.py [--record] [--baseline DIR]

Runs ``modarm design examples/paper-fig4.task --seed 1`` in a child process with
``NUMBA_CACHE_DIR`` a fresh empty folder (every kernel compiles), then again with that cache
(every kernel loads), and prints both wall and CPU times, their difference (the compile, the
search being the same), the evaluations and whether the command announced the compile.
Target (issue 16): the kernels compile in 20 s or less.

``--baseline DIR`` (a checkout of the previous code) runs the same pair on DIR's ``src/``,
interleaved with this tree's (baseline cold, this cold, baseline cached, this cached), and
prints the ratios: on a shared machine only they mean something.

``--kernels`` also runs the design once more with an empty cache, in a child that listens
to numba's compile events, and prints every compile's own CPU time (the compiles it
triggers subtracted), the kernels compiled for more than one signature, and the sum.
"""

from __future__ import annotations

import argparse
import os
import re
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from _record import Recorder

ROOT = Path(__file__).resolve().parents[1]
#: this tree's notice and the previous code's ("compiling numba kernels (first run only: ...")
NOTICE = re.compile(r"^compiling (numba )?kernels \(first run only", re.M)


def _children_cpu() -> float:
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def run(cache: str, root: Path = ROOT) -> tuple[float, float, str]:
    """(wall s, CPU s, output) of the design in a child process on ``root``'s sources."""
    env = dict(os.environ, NUMBA_CACHE_DIR=cache,
               PYTHONPATH=os.pathsep.join([str(root / "src")] +
                                          [p for p in [os.environ.get("PYTHONPATH")] if p]))
    with tempfile.TemporaryDirectory() as out:
        c0, t0 = _children_cpu(), time.perf_counter()
        r = subprocess.run([sys.executable, "-m", "modarm", "design",
                            str(ROOT / "examples" / "paper-fig4.task"), "--seed", "1",
                            "-o", str(Path(out) / "d.json")], env=env, capture_output=True,
                           text=True, check=False)
        wall, cpu = time.perf_counter() - t0, _children_cpu() - c0
    if r.returncode != 0:
        raise SystemExit(f"modarm design failed ({root}):\n{r.stderr[-2000:]}")
    return wall, cpu, r.stdout + r.stderr


#: the --kernels child: numba's compile events, each compile's own CPU time (process time,
#: less sensitive to other load than wall time)
_PROFILE = r"""
import sys, time
from collections import defaultdict
from numba.core import event
stack, rows = [], []
class L(event.Listener):
    def on_start(self, ev):
        stack.append([time.process_time(), 0.0])
    def on_end(self, ev):
        t0, inner = stack.pop()
        dt = time.process_time() - t0
        if stack:
            stack[-1][1] += dt
        f = getattr(ev.data.get("dispatcher"), "py_func", None)
        name = f"{f.__module__}.{f.__qualname__}" if f is not None else "?"
        rows.append((dt - inner, name, str(ev.data.get("args"))))
event.register("numba:compile", L())
from modarm.cli import main
try:
    main(sys.argv[1:])
except SystemExit:
    pass
rows.sort(reverse=True)
sigs = defaultdict(set)
for _, name, args in rows:
    sigs[name].add(args)
print("KERNELS")
for own, name, args in rows:
    if own >= 0.05:
        print(f"{own:7.2f} s  {name}  {args[:100]}")
print(f"{sum(r[0] for r in rows):7.2f} s CPU in {len(rows)} compiles")
twice = sorted(n for n, a in sigs.items() if len(a) > 1 and n.startswith("modarm"))
print("modarm kernels compiled for more than one signature:", ", ".join(twice) or "none")
"""


def profile_kernels(root: Path = ROOT) -> str:
    """The --kernels table of a cold design on ``root``'s sources."""
    with tempfile.TemporaryDirectory() as cache, tempfile.TemporaryDirectory() as out:
        env = dict(os.environ, NUMBA_CACHE_DIR=cache,
                   PYTHONPATH=os.pathsep.join([str(root / "src")] +
                                              [p for p in [os.environ.get("PYTHONPATH")] if p]))
        r = subprocess.run([sys.executable, "-c", _PROFILE, "design",
                            str(ROOT / "examples" / "paper-fig4.task"), "--seed", "1",
                            "-o", str(Path(out) / "d.json")], env=env, capture_output=True,
                           text=True, check=False)
    if r.returncode != 0 or "KERNELS" not in r.stdout:
        raise SystemExit(f"profiling the compile failed ({root}):\n{r.stderr[-2000:]}")
    return r.stdout[r.stdout.index("KERNELS") + len("KERNELS\n"):]


def _evaluations(text: str) -> int | None:
    m = re.search(r"after (\d+) evaluations", text)
    return int(m.group(1)) if m else None


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--record", action="store_true", help="save the performance table's row (benchmarks/results/)")
    ap.add_argument("--baseline", metavar="DIR", help="also the previous code's checkout DIR, for ratios")
    ap.add_argument("--kernels", action="store_true",
                    help="also each kernel's compile time (numba's compile events, CPU s)")
    args = ap.parse_args()
    rec = Recorder("first_run") if args.record else None
    print(f"load average before {os.getloadavg()[0]:.2f}")
    roots = [ROOT] + ([Path(args.baseline).resolve()] if args.baseline else [])
    got: dict[Path, dict] = {}
    with tempfile.TemporaryDirectory() as tmp:
        caches = {r: os.path.join(tmp, f"cache{i}") for i, r in enumerate(roots)}
        for phase in ("cold", "cached"):
            for r in reversed(roots):
                got.setdefault(r, {})[phase] = run(caches[r], r)
    for r in roots:
        (cw, cc, text), (ww, wc, _) = got[r]["cold"], got[r]["cached"]
        name = "this tree" if r == ROOT else f"baseline {r}"
        print(f"{name}: empty cache {cw:.1f} s wall, {cc:.1f} s CPU ({_evaluations(text)} "
              f"evaluations; compile announced: {bool(NOTICE.search(text))}); cached {ww:.1f} s "
              f"wall, {wc:.1f} s CPU; compile (the difference) {cw - ww:.1f} s wall, "
              f"{cc - wc:.1f} s CPU")
    if args.baseline:
        b = got[roots[1]]
        a = got[ROOT]
        ratio = lambda i, j: (a["cold"][i] - a["cached"][i]) / max(b["cold"][i] - b["cached"][i], 1e-9)  # noqa: E731
        print(f"compile time, this tree / baseline: {ratio(0, 0):.2f} (wall), "
              f"{ratio(1, 1):.2f} (CPU); empty-cache run {a['cold'][0] / b['cold'][0]:.2f} (wall)")
    if args.kernels:
        for r in roots:
            print(f"compiles of {'this tree' if r == ROOT else f'baseline {r}'} (own CPU s, "
                  "the compiles each triggers subtracted):")
            print(profile_kernels(r), end="")
    print(f"load average after {os.getloadavg()[0]:.2f}")
    if rec is not None:
        (cold, _, text), (warm, _, _) = got[ROOT]["cold"], got[ROOT]["cached"]
        announced = bool(NOTICE.search(text))
        rec.row("first run of `modarm design examples/paper-fig4.task --seed 1` with an empty "
                "numba cache",
                f"**{cold:.1f} s** in all ({'compiling, announced by the command, then ' if announced else ''}"
                f"{_evaluations(text)} evaluations); the same command cached {warm:.1f} s",
                "issue 16: compile <= 20 s")
        rec.save()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
