"""Trajectory benchmark: the Sec. 5 planar example (unit 3R, examples/paths/planar-circle-ok)
on a 360 x 360 (alpha, beta) grid.

Run by hand (not part of the tests)::

    .venv/bin/python benchmarks/trajectory.py [--grid 360] [--spatial]

Prints, measured in this run (numba compilation excluded by a warm-up on a small grid):

- the wall time of ``fault_tolerant_trajectory`` at the grid, split into preimage,
  acceptable set, edges and cycle search; target (issue 5): under 10 s on 2 cores;
- the baseline: the NumPy reference of the acceptable-set kernel (min over the whole path of
  every ROD's sigma_min) on a subset, and the kernel's speed-up per posture;
- with ``--spatial``: the 4R spatial example at 48 x 48 (numerical preimage and ROD tracking).

``--baseline DIR`` (a checkout of the previous code, see ``_baseline.py``) instead runs both
examples in child processes on this tree and on DIR, alternating, and prints the times, their
ratio, and how the answers compare (the planar closed form must agree exactly; the numerical
4R differs only by round-off since its FK/Jacobian and sigma_min moved to the kinematics
kernels).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np
from _baseline import Clock, emit, run_child

from modarm.faults import trajectory as T
from modarm.faults.robots import load_robot, planar_chain
from modarm.faults.traj_claims import example_path

ROOT = Path(__file__).resolve().parents[1]


def _child(g: int) -> None:
    """Both examples once (after a warm-up); times and answers, one JSON line each."""
    chain = planar_chain([1.0, 1.0, 1.0])
    pts = example_path("planar-circle-ok")
    sp = load_robot(str(ROOT / "examples" / "paths" / "spatial4.robot.json"))
    pts3, _ = T.read_path_csv(ROOT / "examples" / "paths" / "spatial4-circle-ok.csv")
    T.fault_tolerant_trajectory(chain, T.resample_closed(pts, 24), nb=24)
    T.fault_tolerant_trajectory(sp, T.resample_closed(pts3, 12), nb=12)
    for name, ch, path, nb in (("planar 3R", chain, T.resample_closed(pts, g), g),
                               ("spatial 4R", sp, T.resample_closed(pts3, 48), 48)):
        with Clock() as c:
            r = T.fault_tolerant_trajectory(ch, path, nb=nb)
        emit(name=name, grid=nb, wall=c.wall, cpu=c.cpu, fault_tolerant=bool(r.fault_tolerant),
             margin=None if r.margin is None else float(r.margin),
             q=None if r.q is None else np.asarray(r.q).tolist())


TARGET = "< 10 s"


def compare(g: int, baseline: str, rounds: int = 3, rec=None) -> None:
    print(f"baseline {baseline}; {rounds} rounds, alternating, fastest of each shown")
    got = {None: [], baseline: []}
    for r in range(rounds):
        for t in ((None, baseline) if r % 2 == 0 else (baseline, None)):
            got[t].append(run_child(__file__, [str(g)], t))

    def fastest(runs):
        return [min((run[i] for run in runs), key=lambda x: x["cpu"]) for i in range(len(runs[0]))]

    parts, same = [], True
    for a, b in zip(fastest(got[None]), fastest(got[baseline])):
        dq = (np.abs(np.asarray(a["q"]) - np.asarray(b["q"])).max()
              if a["q"] is not None and b["q"] is not None else None)
        print(f"  {a['name']}, {a['grid']} x {a['grid']}: this tree {a['wall']:.2f} s (cpu "
              f"{a['cpu']:.2f} s), baseline {b['wall']:.2f} s (cpu {b['cpu']:.2f} s): wall ratio "
              f"{b['wall'] / a['wall']:.3f}x, cpu ratio {b['cpu'] / a['cpu']:.3f}x; fault tolerant "
              f"{a['fault_tolerant']} / {b['fault_tolerant']}, margin {a['margin']} / "
              f"{b['margin']}, max |q - q_baseline| {dq}")
        same = same and a["fault_tolerant"] == b["fault_tolerant"] and dq == 0
        parts.append(f"{a['name']} {a['grid']} x {a['grid']}: **{a['wall']:.2f} s** "
                     f"({b['wall'] / a['wall']:.2f}x the baseline)")
    if rec is not None:
        rec.row("fault tolerant trajectory (paper Sec. 5)",
                "; ".join(parts) + ("; identical trajectories" if same else
                                    "; trajectories DIFFER from the baseline's"), TARGET)
        rec.save()


def main() -> None:
    if len(sys.argv) > 1 and sys.argv[1] == "--child":
        _child(int(sys.argv[2]))
        return
    from _record import Recorder

    ap = argparse.ArgumentParser()
    ap.add_argument("--record", action="store_true",
                    help="save the performance table's row (benchmarks/results/)")
    ap.add_argument("--grid", type=int, default=360)
    ap.add_argument("--spatial", action="store_true")
    ap.add_argument("--baseline", metavar="DIR", help="compare with this checkout's src/")
    args = ap.parse_args()
    rec = Recorder("trajectory") if args.record else None
    g = args.grid
    if args.baseline:
        compare(g, args.baseline, rec=rec)
        return
    chain = planar_chain([1.0, 1.0, 1.0])
    pts = example_path("planar-circle-ok")
    T.fault_tolerant_trajectory(chain, T.resample_closed(pts, 24), nb=24)  # warm-up (compile)

    path = T.resample_closed(pts, g)
    m = T.planar3r_of(chain)
    t0 = time.perf_counter()
    pre = T.planar3r_preimage(m, path, g)
    t1 = time.perf_counter()
    acc = T.acceptability(chain, path, pre, "planar-position", model=m)
    t2 = time.perf_counter()
    thr = T.step_threshold(pre)
    edges = T.build_edges(pre, 3, thr)
    t3 = time.perf_counter()
    T.find_cycle(acc.accept, pre, edges, thr)
    t4 = time.perf_counter()
    res = T.fault_tolerant_trajectory(chain, path, nb=g)
    t5 = time.perf_counter()
    print(f"planar 3R, circle r=0.3 about (1.5, 0), grid {g} x {g}: "
          f"fault tolerant = {res.fault_tolerant}, margin {res.margin:.4f}")
    print(f"  parts: preimage {t1 - t0:.3f} s, acceptable set {t2 - t1:.3f} s, "
          f"edges {t3 - t2:.3f} s, cycle search {t4 - t3:.3f} s")
    total = t5 - t4
    print(f"  fault_tolerant_trajectory total: {total:.3f} s  (target < 10 s: "
          f"{'OK' if total < 10 else 'MISSED'}; ratio to target {total / 10:.3f})")

    # baseline: NumPy reference of the acceptable-set kernel on a subset of postures
    flat = pre.q.reshape(-1, 3)
    sub = flat[:: max(1, len(flat) // 2000)]
    pb = m.to_base(path)
    t6 = time.perf_counter()
    ref = T.planar3r_rod_sigma_ref(m, sub, pb)
    t7 = time.perf_counter()
    ker = T.planar3r_rod_sigma(m, sub, pb)
    t8 = time.perf_counter()
    per_ref = (t7 - t6) / len(sub)
    per_ker = (t8 - t7) / len(sub)
    print(f"  baseline NumPy reference: {per_ref * 1e6:.1f} us/posture, kernel "
          f"{per_ker * 1e6:.2f} us/posture, speed-up {per_ref / per_ker:.1f}x "
          f"(max difference {np.abs(ref - ker).max():.2e}); the reference on the whole grid "
          f"would take ~{per_ref * len(flat):.1f} s")

    if rec is not None and not args.spatial:
        rec.row("fault tolerant trajectory (paper Sec. 5)",
                f"planar 3R {g} x {g}: **{total:.2f} s**, fault tolerant {res.fault_tolerant}",
                TARGET)
        rec.save()
    if args.spatial:
        sp = load_robot(str(ROOT / "examples" / "paths" / "spatial4.robot.json"))
        pts3, _ = T.read_path_csv(ROOT / "examples" / "paths" / "spatial4-circle-ok.csv")
        path3 = T.resample_closed(pts3, 48)
        t9 = time.perf_counter()
        r3 = T.fault_tolerant_trajectory(sp, path3, nb=48)
        print(f"spatial 4R, circle r=0.2, grid 48 x 48: fault tolerant = {r3.fault_tolerant}, "
              f"{time.perf_counter() - t9:.2f} s")


if __name__ == "__main__":
    main()
