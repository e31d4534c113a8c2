"""Benchmark: the certified first-order check (issue 17) against the sampled one it follows.

Cases: the 8-DOF fault tolerant design of ``examples/ft-task.toml`` (seed 1, or ``--design``)
on ``examples/ft-task.points.csv`` (pose, joint limits), and Table 3's template on
``examples/template5-points.csv`` (positions, no limits). For each, the sampled check
(:func:`modarm.faults.ftcheck.check_points`, ft-check's defaults) and the certification
(:func:`modarm.faults.certify.certify_points`) are timed ``--reps`` times, alternating their
order, after one warm-up (numba compilation); prints medians of wall and CPU seconds, their
ratio, cells, and the verdicts with the certified sigma margins.

    python benchmarks/certify.py [--design ft.json] [--reps 3] [--record]

``--record`` saves the table in ``benchmarks/results/certify.json`` (the README embeds it).
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np

from _record import Recorder  # benchmarks/_record.py; the record's start and load are taken here

ROOT = Path(__file__).resolve().parents[1]


def _timed(fn):
    w, c = time.perf_counter(), time.process_time()
    out = fn()
    return out, time.perf_counter() - w, time.process_time() - c


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--design", default=None, help="the FT design JSON (default: design it)")
    ap.add_argument("--reps", type=int, default=3)
    ap.add_argument("--record", action="store_true",
                    help="save the table in benchmarks/results/certify.json")
    args = ap.parse_args()
    table = ["| case | points | sampled check: wall, CPU | certification: wall, CPU | "
             "CPU ratio | certified cells | verdicts |", "|---|---|---|---|---|---|---|"]

    from modarm.cli import main as cli
    from modarm.cli_inputs import load_robot
    from modarm.faults.certify import certify_points
    from modarm.faults.commands import read_points
    from modarm.faults.ftcheck import check_points

    design = args.design
    if design is None:
        design = str(Path(tempfile.mkdtemp()) / "ft.json")
        cli(["design", str(ROOT / "examples/ft-task.toml"), "--seed", "1",
             "--fault-tolerance", "1", "-o", design])
    cases = [("ft-task FT design (8 DOF, pose, joint limits)", load_robot(design),
              "examples/ft-task.points.csv", "pose", True),
             ("template:5dof (positions)", load_robot("template:5dof"),
              "examples/template5-points.csv", "position", False)]
    for name, chain, pts, space, lim in cases:
        T, _ = read_points(str(ROOT / pts), space)
        sampled = lambda: check_points(chain, T, 1, space=space, joint_limits=lim)  # noqa: E731
        cert = lambda: certify_points(chain, T, space=space, joint_limits=lim)      # noqa: E731
        sampled()
        cert()
        ts, tc = [], []
        for r in range(args.reps):
            order = (sampled, cert) if r % 2 == 0 else (cert, sampled)
            for fn in order:
                res, w, c = _timed(fn)
                (ts if fn is sampled else tc).append((w, c))
                if fn is cert:
                    last = res
        sw = statistics.median(w for w, _ in ts)
        sc = statistics.median(c for _, c in ts)
        cw = statistics.median(w for w, _ in tc)
        cc = statistics.median(c for _, c in tc)
        print(f"{name}: {len(T)} points")
        print(f"  sampled check : {sw:.2f} s wall, {sc:.2f} s CPU")
        print(f"  certification : {cw:.2f} s wall, {cc:.2f} s CPU "
              f"({cc / max(sc, 1e-9):.2f}x the sampled CPU), {int(last.cells.sum())} cells")
        verdicts = []
        for i in range(len(T)):
            m = "" if np.isnan(last.margin[i]) else f", sigma margin {last.margin[i]:.4f}"
            print(f"    point {i + 1}: {last.verdict(i)}{m}")
            verdicts.append(last.verdict(i).split(":")[0])
        kinds = ", ".join(f"{verdicts.count(k)} {k}" for k in sorted(set(verdicts)))
        margins = last.margin[~np.isnan(last.margin)]
        if margins.size:
            kinds += f" (sigma margin >= {margins.min():.4f})"
        table.append(f"| {name} | {len(T)} | {sw:.2f} s, {sc:.2f} s | {cw:.2f} s, {cc:.2f} s | "
                     f"{cc / max(sc, 1e-9):.2f}x | {int(last.cells.sum()):,} | {kinds} |")
    if args.record:
        rec = Recorder("certify")
        rec.table("certify", table)
        rec.save()


if __name__ == "__main__":
    main()
