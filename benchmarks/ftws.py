"""FTWS benchmark: the paper's Table 3 cross-section (Sec. 4.5, Fig. 8) on a 101 x 101 grid.

Run by hand (not part of the tests)::

    .venv/bin/python benchmarks/ftws.py [--grid 101] [--quick]

Prints, measured in this run:

- the wall time and points classified per second of ``ftws_grid`` on the Table 3 robot
  (x in [0, 3], z in [-3, 3], k = 1, 72 frozen angles per joint), with 1 worker and with one
  worker per core, their ratio, and that both give the same classification;
- agreement with the analytic region at grid points farther than 0.02 from its boundary;
- the baseline: the same check without IK continuation (random starts at every frozen
  angle) on a 300-point subset, and the speed-up of continuation per point.

Target (issue 4): under 60 s on 2 cores for the 101 x 101 grid.

``--certify`` instead measures the certification (issue 17, ``modarm ftws --certify``): the
same grid on one worker per core without and with ``certify=True`` (after warming both
kernels), the ratio of the wall times, the cells certified / sampled, not certified / failing
between the samples, that the certified grid's sampled classification is the plain grid's but
for those failures, and where the not certified cells lie (distance to the analytic
boundary). With ``--record`` its row is saved as the record ``ftws_certify``.

``--baseline DIR`` (a checkout of the previous code, see ``_baseline.py``) instead runs the
grid in child processes on this tree and on DIR, alternating (1 worker, then one per core;
``--repeat N`` times each, the best wall kept), and prints whether the classification,
failing joints and angles and margins are identical in every run and the ratio of the wall
(and CPU) times. Each child warms the numba kernels on one point before its clock starts.
"""

from __future__ import annotations

import argparse
import hashlib
import os
import sys
import time

import numpy as np
from _baseline import Clock, emit, run_child
from _record import Recorder

from modarm.faults.robots import template_5dof
from modarm.faults.templates import in_table3_ftws, table3_boundary_distance
from modarm.faults.workspace import check_points, ftws_grid


def _child(n: int, workers: int) -> None:
    """The Table 3 grid once (after a warm-up); its arrays' digests and times, one JSON line."""
    chain = template_5dof(0.3, 0.2)
    check_points(chain, np.array([[1.0, 0.0, 0.5]]), 1, n_angles=4)
    with Clock() as c:
        g = ftws_grid(chain, 1, plane="xz", grid=n, bounds=((0, 3), (-3, 3)), workers=workers)
    digest = hashlib.sha1()
    for a in (g.fault_tolerant, g.failing_joints, g.failing_angles, g.margin):
        digest.update(np.ascontiguousarray(a).tobytes())
    emit(workers=workers, wall=c.wall, cpu=c.cpu, inside=int(g.fault_tolerant.sum()),
         digest=digest.hexdigest())


TARGET = "issue 16: 2 s on 2 cores (issue 4: < 60 s)"


def compare(n: int, baseline: str, rec=None, repeat: int = 1) -> None:
    """This tree against ``baseline``, alternating children, ``repeat`` times per worker
    count; the best wall of each (the least disturbed on a shared machine) and their ratio,
    every run's wall printed, and whether the arrays are identical in every run."""
    cores = len(os.sched_getaffinity(0))
    parts, same = [], True
    print(f"{n}x{n} Table 3 grid; load average before {os.getloadavg()[0]:.2f}; baseline "
          f"{baseline}; {repeat} run(s) each")
    for i, workers in enumerate(sorted({1, cores})):
        runs = {None: [], baseline: []}
        for r in range(repeat):
            order = [None, baseline] if (i + r) % 2 == 0 else [baseline, None]
            for t in order:
                runs[t].append(run_child(__file__, [str(n), str(workers)], t)[-1])
        a = min(runs[None], key=lambda x: x["wall"])
        b = min(runs[baseline], key=lambda x: x["wall"])
        ok = len({x["digest"] for x in runs[None] + runs[baseline]}) == 1
        walls = "; ".join(f"{x['wall']:.1f}/{y['wall']:.1f}" for x, y in
                          zip(runs[None], runs[baseline]))
        print(f"  {workers} worker(s): this tree {a['wall']:6.1f} s (cpu {a['cpu']:.1f} s), "
              f"baseline {b['wall']:6.1f} s (cpu {b['cpu']:.1f} s): wall ratio "
              f"{b['wall'] / a['wall']:.3f}x, cpu ratio {b['cpu'] / a['cpu']:.3f}x; identical "
              f"arrays: {ok} ({a['inside']} inside); every run (this/baseline s): {walls}",
              flush=True)
        same = same and ok
        parts.append(f"**{a['wall']:.1f} s** on {workers} worker{'s' if workers > 1 else ''} "
                     f"({b['wall'] / a['wall']:.2f}x the baseline)")
        inside = a["inside"]
    print(f"load average after {os.getloadavg()[0]:.2f}")
    if rec is not None:
        rec.row(f"Table 3 FTWS cross-section, {n} x {n}",
                f"{', '.join(parts)}; {'identical' if same else 'DIFFERENT'} arrays, "
                f"{inside:,} points inside", TARGET)
        rec.save()


def certify_cost(n: int, rec=None) -> None:
    """The Table 3 grid on one worker per core, sampled and certified (see the docstring)."""
    from modarm.faults.certify import certify_points

    chain = template_5dof(0.3, 0.2)
    cores = len(os.sched_getaffinity(0))
    check_points(chain, np.array([[1.0, 0.0, 0.5]]), 1, n_angles=4)   # numba caches warm
    certify_points(chain, np.array([[1.0, 0.0, 0.5]]), space="position")
    print(f"{n}x{n} Table 3 grid, {cores} workers; load average before "
          f"{os.getloadavg()[0]:.2f}", flush=True)
    kw = dict(plane="xz", grid=n, bounds=((0, 3), (-3, 3)), workers=cores)
    with Clock() as plain_c:
        plain = ftws_grid(chain, 1, **kw)
    print(f"  sampled:   {plain_c.wall:7.1f} s (cpu here {plain_c.cpu:.1f} s), "
          f"{int(plain.fault_tolerant.sum())} inside", flush=True)
    with Clock() as cert_c:
        g = ftws_grid(chain, 1, certify=True, **kw)
    c = g.certificate
    ratio = cert_c.wall / plain_c.wall
    per = (cert_c.wall - plain_c.wall) / max(c.n_checked, 1)
    print(f"  certified: {cert_c.wall:7.1f} s: {ratio:.0f}x the sampled grid, "
          f"{1e3 * per:.0f} ms per fault tolerant cell ({cores} workers)")
    print(f"  {c.summary()}")
    same = np.array_equal(plain.fault_tolerant & (c.status != 2), g.fault_tolerant)
    print(f"  sampled classification unchanged but for the {c.n_failed} failing cells: {same}")
    X, Z = np.meshgrid(g.u, g.v)
    d = table3_boundary_distance(X, Z)
    ana = in_table3_ftws(np.stack([X, np.zeros_like(X), Z], -1))
    outside = int(np.sum((c.status == 0) & ~ana))
    print(f"  certified cells outside the analytic region: {outside}")
    sampled = c.status == 1
    if sampled.any():
        r0 = np.hypot(X, Z)
        print(f"  not certified cells: {int(sampled.sum())}, distance to the analytic boundary "
              f"median {np.median(d[sampled]):.3f} (max {d[sampled].max():.3f}); "
              f"{int(np.sum(sampled & (X < 1e-9)))} on the first axis, "
              f"{int(np.sum(sampled & (np.abs(r0 - 1.0) < 1e-9) & (np.abs(Z) < 1e-9)))} "
              "at (1, 0, 0)")
    m = c.margin[np.isfinite(c.margin)]
    if m.size:
        print(f"  certified sigma margin: min {m.min():.3g}, median {np.median(m):.3g}")
    print(f"load average after {os.getloadavg()[0]:.2f}")
    if rec is not None:
        rec.row(f"Table 3 FTWS cross-section, {n} x {n}, certified (`ftws --certify`)",
                f"**{cert_c.wall:.0f} s** on {cores} workers, {ratio:.0f}x the sampled grid "
                f"({plain_c.wall:.1f} s); {c.n_certified:,} of {c.n_checked:,} fault tolerant "
                f"cells certified, {c.n_sampled:,} sampled, not certified, {c.n_failed} fail "
                f"between samples; {outside} certified cells outside the paper's analytic region",
                "issue 17: certified, not sampled (no time target)")
        rec.save()


def main() -> None:
    if len(sys.argv) > 1 and sys.argv[1] == "--child":
        _child(int(sys.argv[2]), int(sys.argv[3]))
        return
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--record", action="store_true",
                    help="save the performance table's row (benchmarks/results/)")
    ap.add_argument("--grid", type=int, default=101)
    ap.add_argument("--quick", action="store_true", help="51 x 51 grid")
    ap.add_argument("--baseline", metavar="DIR", help="compare with this checkout's src/")
    ap.add_argument("--repeat", type=int, default=1,
                    help="with --baseline: runs per tree and worker count (the best is kept)")
    ap.add_argument("--certify", action="store_true",
                    help="the certification's cost: the grid sampled and certified (record "
                         "ftws_certify)")
    args = ap.parse_args()
    n = 51 if args.quick else args.grid
    if args.certify:
        certify_cost(n, Recorder("ftws_certify") if args.record else None)
        return
    rec = Recorder("ftws") if args.record else None
    if args.baseline:
        compare(n, args.baseline, rec, max(1, args.repeat))
        return
    chain = template_5dof(0.3, 0.2)
    cores = len(os.sched_getaffinity(0))
    # warm the numba cache so compile time is not measured
    check_points(chain, np.array([[1.0, 0.0, 0.5]]), 1, n_angles=4)

    results = {}
    for workers in sorted({1, cores}):
        t0 = time.perf_counter()
        g = ftws_grid(chain, 1, plane="xz", grid=n, bounds=((0, 3), (-3, 3)), workers=workers)
        wall = time.perf_counter() - t0
        results[workers] = (g, wall)
        print(f"{n}x{n} grid, {workers} worker(s): {wall:6.1f} s, "
              f"{g.fault_tolerant.size / wall:7.0f} points/s, {int(g.fault_tolerant.sum())} inside")
    g1, w1 = results[1]
    gc, wc = results[cores]
    print(f"speed-up with {cores} workers: {w1 / wc:.2f}x; same classification: "
          f"{np.array_equal(g1.fault_tolerant, gc.fault_tolerant)}")
    X, Z = np.meshgrid(gc.u, gc.v)
    ana = in_table3_ftws(np.stack([X, np.zeros_like(X), Z], -1))
    far = table3_boundary_distance(X, Z) > 0.02
    wrong = int(np.sum(far & (ana != gc.fault_tolerant)))
    print(f"analytic region: {wrong} disagreements at {int(far.sum())} points farther than 0.02 "
          f"from the boundary ({int(np.sum(ana != gc.fault_tolerant))} anywhere)")
    print(f"target < 60 s on 2 cores: {'met' if wc < 60 else 'NOT met'} ({wc:.1f} s)")
    if rec is not None:
        rec.row(f"Table 3 FTWS cross-section, {n} x {n}",
                f"**{w1:.1f} s** on 1 worker, **{wc:.1f} s** on {cores}; "
                f"{int(gc.fault_tolerant.sum()):,} points inside; {wrong} disagreements with "
                "the analytic region off its boundary", TARGET)
        rec.save()

    rng = np.random.default_rng(0)
    sub = rng.choice(X.size, 300, replace=False)
    pts = np.stack([X.ravel()[sub], np.zeros(300), Z.ravel()[sub]], -1)
    t0 = time.perf_counter()
    a = check_points(chain, pts, 1, continuation=True)
    t_cont = time.perf_counter() - t0
    t0 = time.perf_counter()
    b = check_points(chain, pts, 1, continuation=False)
    t_base = time.perf_counter() - t0
    print(f"baseline (random starts at every angle, 300 points): {t_base:.2f} s vs "
          f"{t_cont:.2f} s with continuation: {t_base / t_cont:.1f}x; same answers on "
          f"{int(np.sum(a.fault_tolerant == b.fault_tolerant))}/300")


if __name__ == "__main__":
    main()
