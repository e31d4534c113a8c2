"""Record ``modarm reproduce --markdown`` (every claim of the paper, measured now) for the
README's generated reproduce table.

    python benchmarks/reproduce.py [--record]

Runs the command in a child process on this tree and prints its output; with ``--record``
saves it with the machine, date, load and commit (benchmarks/results/reproduce.json).
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
from pathlib import Path

from _record import Recorder

ROOT = Path(__file__).resolve().parents[1]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--record", action="store_true", help="save the output (benchmarks/results/)")
    rec = Recorder("reproduce") if ap.parse_args().record else None
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(
        [str(ROOT / "src")] + [p for p in [os.environ.get("PYTHONPATH")] if p]))
    r = subprocess.run([sys.executable, "-m", "modarm", "reproduce", "--markdown"], env=env,
                       capture_output=True, text=True, check=False)
    print(r.stdout, end="")
    if r.returncode != 0:
        print(r.stderr[-2000:], file=sys.stderr)
        return r.returncode
    if rec is not None:
        rec.table("reproduce", r.stdout.rstrip("\n").splitlines())
        rec.save()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
