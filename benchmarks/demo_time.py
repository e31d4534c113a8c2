"""Benchmark: ``make demo`` on a fresh clone of the committed code (a new user's first command).

    python benchmarks/demo_time.py [--record] [--pip-cache]

Clones this repository's HEAD into a temporary folder and runs ``make demo`` there: a fresh
venv, modarm and its core dependencies installed, the Fig. 4 task designed with an empty numba
cache, the design drawn and exported. pip's download cache is off unless ``--pip-cache`` is
given, so that the wheels come from the package registry as on a fresh machine. Prints the wall
time, the evaluations of the design and whether the three result files were written.
Target (issue 16): 60 s or less on a fresh machine.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import tempfile
import time

from _record import Recorder, fresh_clone

OUTPUTS = ("paper-fig4-design.json", "paper-fig4-design.png", "paper-fig4-design.urdf")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--record", action="store_true",
                    help="save the performance table's row (benchmarks/results/)")
    ap.add_argument("--pip-cache", action="store_true",
                    help="let pip use its download cache (not a fresh machine)")
    args = ap.parse_args()
    rec = Recorder("demo_time") if args.record else None
    with tempfile.TemporaryDirectory() as tmp:
        clone, head, env = fresh_clone(tmp)
        env = {k: v for k, v in env.items() if not k.startswith("PIP_")}
        if not args.pip_cache:
            env["PIP_NO_CACHE_DIR"] = "1"
        t0 = time.perf_counter()
        r = subprocess.run(["make", "demo"], cwd=clone, env=env, capture_output=True, text=True,
                           check=False)
        wall = time.perf_counter() - t0
        out = clone / "out"
        written = [name for name in OUTPUTS if (out / name).is_file()]
        evals = None
        if (out / OUTPUTS[0]).is_file():
            evals = json.loads((out / OUTPUTS[0]).read_text()).get("evaluations")
    pip = "pip's download cache on" if args.pip_cache else "no pip cache"
    print(f"make demo ({head}, {pip}): exit {r.returncode}, {wall:.1f} s; design evaluations "
          f"{evals}; written {len(written)} of {len(OUTPUTS)}: {', '.join(written) or '-'}")
    if r.returncode != 0 or len(written) != len(OUTPUTS):
        print((r.stdout + r.stderr)[-6000:])
        return 1
    if rec is not None:
        rec.row(f"`make demo` on a fresh clone (fresh venv, cold numba cache, {pip})",
                f"**{wall:.0f} s**: installed, designed the Fig. 4 task ({evals:,} evaluations), "
                f"drew and exported it",
                "issue 16: <= 60 s on a fresh machine")
        rec.save(commit=head)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
