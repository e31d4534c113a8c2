"""Geometry benchmark: skeleton-box penetration throughput (the design search's hot loop).

Run by hand (not part of the tests)::

    .venv/bin/python benchmarks/geometry.py [--quick]

Scene: the paper's Fig. 4 obstacles (5 boxes) and the module skeleton of the Table 1 design
(``10/4/1 14/4/3 3/3/0 12/6/3 14/0/W``, P = 17 points, 16 segments) at random postures within
the joint limits. Prints, measured in this run on one thread: postures per second (and
segment-box pairs per second) of the numba kernel, of the NumPy reference, and their ratio;
and that both agree.
"""

from __future__ import annotations

import os

os.environ.setdefault("NUMBA_NUM_THREADS", "1")  # before numba is imported: one core

import argparse
from pathlib import Path

import numpy as np
from _timing import best_time  # benchmarks/_timing.py, beside this script

from modarm.assembly import parse_assembly, skeleton_anchors, to_dh
from modarm.assembly.to_dh import skeleton_from_frames
from modarm.geometry import boxes as gb
from modarm.kinematics import fk_frames, random_q
from modarm.task import load_task

ROOT = Path(__file__).resolve().parents[1]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="smaller batches")
    args = ap.parse_args(argv)
    n_fast, n_ref = (20_000, 200) if args.quick else (200_000, 2_000)

    task = load_task(ROOT / "examples" / "paper-fig4.task")
    assembly = parse_assembly("10/4/1 14/4/3 3/3/0 12/6/3 14/0/W")
    base = task.options.world_T_base
    chain = to_dh(assembly, task.catalog, base)
    idx, local = skeleton_anchors(assembly, task.catalog, base, chain=chain)
    q = random_q(chain, (n_fast,), 0)
    pts = np.ascontiguousarray(skeleton_from_frames(fk_frames(chain, q), idx, local))
    boxes_T, boxes_half = gb.boxes_from_task(task)
    pairs = (pts.shape[1] - 1) * len(boxes_T)

    for radius in (0.0, 0.05):
        gb.skeleton_penetration(pts[:8], boxes_T, boxes_half, radius)  # compile / load cache
        t_fast = best_time(lambda r=radius: gb.skeleton_penetration(pts, boxes_T, boxes_half, r),
                           3)
        fast = gb.skeleton_penetration(pts[:n_ref], boxes_T, boxes_half, radius)
        t_ref = best_time(lambda r=radius: gb.skeleton_penetration_ref(pts[:n_ref], boxes_T,
                                                                       boxes_half, r), 1)
        ref = gb.skeleton_penetration_ref(pts[:n_ref], boxes_T, boxes_half, radius)
        v_fast, v_ref = n_fast / t_fast, n_ref / t_ref
        print(f"radius {radius}: P = {pts.shape[1]}, B = {len(boxes_T)}, "
              f"{np.mean(fast > 0):.0%} of postures collide")
        print(f"  numba      {v_fast:12,.0f} postures/s  ({v_fast * pairs:,.0f} pairs/s)")
        print(f"  numpy ref  {v_ref:12,.0f} postures/s  -> numba / ref = {v_fast / v_ref:,.0f}x")
        print(f"  max |numba - ref| = {np.abs(fast - ref).max():.2e}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
