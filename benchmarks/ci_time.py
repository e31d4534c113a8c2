"""Benchmark: ``bash .ci/run`` on a fresh clone of the committed code (what CI runs).

    python benchmarks/ci_time.py [--record]

Clones this repository's HEAD into a temporary folder and runs its ``.ci/run`` there (a fresh
venv with every extra and a cold numba cache), and prints the wall time and the test counts.
Targets: under 15 minutes on 2 cores (CI); issue 16: ``make test`` in 4 minutes or less.
"""

from __future__ import annotations

import argparse
import re
import subprocess
import tempfile
import time

from _record import Recorder, fresh_clone


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--record", action="store_true", help="save the performance table's row (benchmarks/results/)")
    rec = Recorder("ci_time") if ap.parse_args().record else None
    with tempfile.TemporaryDirectory() as tmp:
        clone, head, env = fresh_clone(tmp)
        t0 = time.perf_counter()
        r = subprocess.run(["bash", ".ci/run"], cwd=clone, env=env, capture_output=True,
                           text=True, check=False)
        wall = time.perf_counter() - t0
    pat = re.compile(r"(\d+) passed(?:, (\d+) skipped)?.* in ([\d.]+)s")
    summary = [ln for ln in (r.stdout + r.stderr).splitlines() if pat.search(ln)]
    m = pat.search(summary[-1]) if summary else None
    print(f".ci/run: exit {r.returncode}, {wall:.0f} s in all; "
          f"{summary[-1] if summary else 'no pytest summary line'}")
    for sec, phase, name in _slowest(r.stdout + r.stderr):
        print(f"  {sec:7.1f} s  {phase:8s} {name}")
    if r.returncode != 0:
        out = r.stdout + r.stderr
        print("\n".join(ln for ln in out.splitlines()
                        if ln.startswith(("FAILED", "ERROR")) or " Error " in ln))
        print(r.stdout[-6000:])
        return 1
    if rec is not None and m:
        passed, skipped, t = int(m.group(1)), int(m.group(2) or 0), float(m.group(3))
        rec.row("`bash .ci/run` on a fresh clone (fresh venv with every extra, cold numba "
                "cache)",
                f"**{int(wall // 60)} min {wall % 60:.0f} s** in all: {passed:,} tests passed "
                f"({skipped} skipped) in {int(t // 60)} min {t % 60:.0f} s on 2 workers",
                "< 15 min; issue 16: make test <= 4 min")
        slow = _slowest(r.stdout + r.stderr)
        if slow:
            rec.table("ci-slowest", ["| test (phase) | seconds |", "|---|---|"]
                      + [f"| `{name}` ({phase}) | {sec:.1f} |" for sec, phase, name in slow])
        rec.save(commit=head)
    return 0


def _slowest(out: str) -> list[tuple[float, str, str]]:
    """The ``--durations`` lines of pytest's output: (seconds, phase, test id)."""
    pat = re.compile(r"^\s*([\d.]+)s (call|setup|teardown)\s+(\S+)")
    return [(float(m.group(1)), m.group(2), m.group(3))
            for m in map(pat.match, out.splitlines()) if m]


if __name__ == "__main__":
    raise SystemExit(main())
