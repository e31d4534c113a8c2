"""Benchmark: fault tolerant design of the example task (issue 6), seeds 1..10.

For each seed, ``modarm design examples/ft-task.toml --fault-tolerance 1`` (general purpose,
DOF free to grow from the task's 6 to 8, the paper's two redundant DOFs per order), then the
independent dense check of ``modarm ft-check`` (:func:`modarm.faults.ftcheck.check_points`,
pose space, joint limits, 144 frozen angles per joint (2.5 degrees), 16 starts, refinement near
failures) on the design found. Prints per seed evaluations and wall time to a solution, the
DOF found and the ft-check verdict; then the median and quartiles. The baseline measured in the
same run is the same task **without** the option (the fault-free search): its evaluations and
wall time, and its designs' ft-check verdict (expected: not fault tolerant), with the ratio of
the medians. Target: every seed solved and confirmed, median wall under 5 minutes on 2 cores.

    python benchmarks/ftdesign.py [--seeds 1-10] [--budget 20000] [--jobs 1] [--mode general]
                                  [--baseline DIR] [--ft-margin S]

``--ft-margin S`` (issue 17, thin margins) instead compares the fault tolerant design without
a margin (the baseline of the same run) with the one asking every surviving ROD posture for
``sigma_min >= S``: per seed solved, evaluations, wall time and the margins obtained (the
smallest over the points of the search's sampled margin and of the certified margin, with
how many points are certified); with ``--record`` saved as the ``ftdesign-margin`` record.

``--baseline DIR`` (a checkout of the previous code, see ``_baseline.py``) instead runs each
seed's fault tolerant design in child processes on this tree and on DIR, alternating, and
prints whether assembly, evaluations and the fault tolerance record are identical, and the
ratio of the times.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np
from _baseline import Clock, emit, run_child
from _record import Recorder

from modarm.scale.sweep import parse_seeds

TASK = Path(__file__).resolve().parents[1] / "examples" / "ft-task.toml"


def _one(args):
    seed, budget, order, mode = args[:4]
    margin = args[4] if len(args) > 4 else 0.0
    import dataclasses

    from modarm.design.penalty import PenaltyModel
    from modarm.design.search import SearchOptions, design
    from modarm.faults.ftcheck import check_points
    from modarm.task import load_task

    task = load_task(TASK)
    if order:
        task = dataclasses.replace(task, options=dataclasses.replace(
            task.options, fault_tolerance=order, fault_tolerance_mode=mode))
    if margin:
        task = dataclasses.replace(task, options=dataclasses.replace(
            task.options, fault_tolerance_margin=margin))
    extra = (2 if mode == "general" else 1) * order
    t = time.perf_counter()
    r = design(task, seed=seed, budget=budget,
               options=SearchOptions(max_dof=task.dof + extra) if order else None)
    wall = time.perf_counter() - t
    ok = None
    if r.success:
        fc = check_points(PenaltyModel(task).chain(r.assembly),
                          np.stack([p.world_T_point for p in task.points]), 1, space="pose",
                          joint_limits=True, n_angles=144, n_starts=16)
        ok = bool(fc.fault_tolerant.all())
    if len(args) > 4:  # the margins obtained (the --ft-margin comparison)
        pts = (r.fault_tolerance or {}).get("points", [])
        sampled = min((p["margin"] for p in pts if p["margin"] is not None), default=np.nan)
        cert = [p["certified_margin"] for p in pts if p.get("certified")]
        return (seed, r.success, r.evaluations, r.chains, wall, r.chain.n, ok,
                str(r.assembly), sampled, min(cert, default=np.nan), len(cert), len(pts))
    return seed, r.success, r.evaluations, r.chains, wall, r.chain.n, ok, str(r.assembly)


def _run(work, jobs):
    rows = []
    head = (f"{'seed':>4}  {'solved':>6}  {'evals':>6}  {'chains':>6}  {'wall s':>7}  "
            f"{'dof':>3}  {'ft-check':>8}  assembly")
    print(head)

    def show(r):
        rows.append(r)
        v = "-" if r[6] is None else ("FT" if r[6] else "not FT")
        print(f"{r[0]:>4}  {r[1]!s:>6}  {r[2]:>6}  {r[3]:>6}  {r[4]:>7.1f}  {r[5]:>3}  "
              f"{v:>8}  {r[7]}", flush=True)

    _each(work, jobs, show)
    return rows


def _each(work, jobs, show):
    """``show(_one(w))`` for every ``w`` of ``work``, in order, on ``jobs`` processes."""
    if jobs > 1:
        with ProcessPoolExecutor(jobs) as ex:
            for r in ex.map(_one, work):
                show(r)
    else:
        for w in work:
            show(_one(w))


def _run_margins(work, jobs):
    """The --ft-margin table: :func:`_run` plus the margins obtained."""
    rows = []
    print(f"{'seed':>4}  {'solved':>6}  {'evals':>6}  {'wall s':>7}  {'dof':>3}  "
          f"{'sampled':>7}  {'certified':>9}  {'cert pts':>8}  assembly")

    def show(r):
        rows.append(r)
        print(f"{r[0]:>4}  {r[1]!s:>6}  {r[2]:>6}  {r[4]:>7.1f}  {r[5]:>3}  {r[8]:>7.4f}  "
              f"{r[9]:>9.4f}  {r[10]:>4}/{r[11]:<3}  {r[7]}", flush=True)

    _each(work, jobs, show)
    return rows


def margins(seeds, budget, mode, margin, jobs, rec=None) -> None:
    """Fault tolerant design without and with ``--ft-margin margin`` (module docstring)."""
    _one((seeds[0], budget, 1, mode, margin))  # compile the kernels before timing
    print(f"task {TASK.name}, --fault-tolerance 1 --ft-mode {mode}; load average before "
          f"{os.getloadavg()[0]:.2f}; {os.cpu_count()} CPUs; jobs {jobs}")
    print("\nwithout a margin")
    base = _run_margins([(s, budget, 1, mode, 0.0) for s in seeds], jobs)
    print(f"\n--ft-margin {margin:g}")
    got = _run_margins([(s, budget, 1, mode, margin) for s in seeds], jobs)
    print()
    bm, bw = _summary(base, "without a margin")
    fm, fw = _summary(got, f"--ft-margin {margin:g}")

    def lowest(rows, i):
        v = [r[i] for r in rows if r[1] and np.isfinite(r[i])]
        return (min(v), max(v)) if v else (np.nan, np.nan)

    bs, bc, ms, mc = lowest(base, 8), lowest(base, 9), lowest(got, 8), lowest(got, 9)
    print(f"  smallest margin per design, sampled: without {bs[0]:.3f}-{bs[1]:.3f}, with "
          f"{ms[0]:.3f}-{ms[1]:.3f}; certified: without {bc[0]:.3f}-{bc[1]:.3f}, with "
          f"{mc[0]:.3f}-{mc[1]:.3f}")
    n_ok = sum(1 for r in got if r[1] and r[8] >= margin
               and (not np.isfinite(r[9]) or r[9] >= margin))
    print(f"  designs with every margin >= {margin:g}: {n_ok}/{len(got)}; ratio with / without:"
          f" evaluations {fm / bm:.1f}x, wall {fw / bw:.1f}x")
    if rec is not None:
        solved = sum(bool(r[1]) for r in got)
        rec.row(f"fault tolerant design with `--ft-margin {margin:g}`, `examples/ft-task.toml`, "
                f"seeds {seeds[0]}-{seeds[-1]} ({mode})",
                f"{solved}/{len(got)} designed and confirmed, {n_ok}/{len(got)} with every "
                f"margin >= {margin:g} (certified {mc[0]:.3f}-{mc[1]:.3f}, sampled "
                f"{ms[0]:.3f}-{ms[1]:.3f}; without the option sampled {bs[0]:.3f}-{bs[1]:.3f});"
                f" evaluations median {fm:.0f}, wall median **{fw:.1f} s** (without: {bm:.0f},"
                f" {bw:.1f} s)", "issue 17: margins >= the one asked")
        rec.save()


def _summary(rows, label):
    ev = np.array([r[2] for r in rows if r[1]])
    wall = np.array([r[4] for r in rows if r[1]])
    solved = sum(r[1] for r in rows)
    if not ev.size:
        print(f"{label}: 0/{len(rows)} solved")
        return math_nan(), math_nan()
    q1, med, q3 = np.percentile(ev, [25, 50, 75])
    print(f"{label}: {solved}/{len(rows)} solved; evaluations median {med:.0f} "
          f"(quartiles {q1:.0f}-{q3:.0f}); wall median {np.median(wall):.1f} s "
          f"(max {wall.max():.1f} s)")
    return med, float(np.median(wall))


def math_nan():
    return float("nan")


def _child(seed: int, budget: int, mode: str) -> None:
    """One fault tolerant design (after a warm-up: the same design once, so that every kernel
    it uses, the confirmation's included, is loaded), one JSON line: answer digests and
    times."""
    import dataclasses

    from modarm.design.search import SearchOptions, design
    from modarm.task import load_task

    task = load_task(TASK)
    task = dataclasses.replace(task, options=dataclasses.replace(
        task.options, fault_tolerance=1, fault_tolerance_mode=mode))
    opts = SearchOptions(max_dof=task.dof + (2 if mode == "general" else 1))
    design(task, seed=seed, budget=budget, options=opts)
    with Clock() as c:
        r = design(task, seed=seed, budget=budget, options=opts)
    emit(seed=seed, success=bool(r.success), evaluations=int(r.evaluations),
         assembly=str(r.assembly), penalty=repr(float(r.penalty)), wall=c.wall, cpu=c.cpu,
         postures=hashlib.sha1(np.ascontiguousarray(r.breakdown.q).tobytes()).hexdigest(),
         ft=hashlib.sha1(json.dumps(r.fault_tolerance, sort_keys=True).encode()).hexdigest(),
         ft_search=hashlib.sha1(json.dumps(_without_certificate(r.fault_tolerance),
                                           sort_keys=True).encode()).hexdigest())


#: what issue 17's certification added to each point of the fault tolerance record
CERTIFICATE_KEYS = ("certified", "certified_margin", "certificate")


def _without_certificate(record):
    """The fault tolerance record as the search and its sampled check give it (the
    certification's keys left out), so that code from before certification compares."""
    if not record:
        return record
    out = dict(record)
    out["points"] = [{k: v for k, v in p.items() if k not in CERTIFICATE_KEYS}
                     for p in record.get("points", [])]
    return out


def compare(seeds, budget, mode, baseline, rec=None) -> None:
    print(f"task {TASK.name}, --fault-tolerance 1 --ft-mode {mode}; load average before "
          f"{os.getloadavg()[0]:.2f}; baseline {baseline}")
    print(f"{'seed':>4}  {'evals':>6}  {'same':>5}  {'cpu s':>7}  {'base':>7}  {'wall s':>7}  "
          f"{'base':>7}  assembly")
    same_all, ta, tb = 0, 0.0, 0.0
    runs = []
    for i, seed in enumerate(seeds):
        order = [None, baseline] if i % 2 == 0 else [baseline, None]
        got = {t: run_child(__file__, [str(seed), str(budget), mode], t)[-1] for t in order}
        a, b = got[None], got[baseline]
        same = all(a[k] == b[k] for k in ("success", "evaluations", "assembly", "penalty",
                                          "postures"))
        same = same and a.get("ft_search", a["ft"]) == b.get("ft_search", b["ft"])
        same_all += same
        ta, tb = ta + a["cpu"], tb + b["cpu"]
        runs.append(a)
        print(f"{seed:>4}  {a['evaluations']:>6}  {same!s:>5}  {a['cpu']:>7.1f}  {b['cpu']:>7.1f}  "
              f"{a['wall']:>7.1f}  {b['wall']:>7.1f}  {a['assembly']}", flush=True)
    print(f"identical (assembly, evaluations, penalty, postures, fault tolerance record but "
          f"for the certification's keys): "
          f"{same_all}/{len(seeds)}; CPU time ratio baseline / this tree {tb / ta:.3f}x")
    if rec is not None:
        ev = np.array([r["evaluations"] for r in runs])
        cpu = np.array([r["cpu"] for r in runs])
        wall = np.array([r["wall"] for r in runs])
        rec.row(f"fault tolerant design, `examples/ft-task.toml`, seeds {seeds[0]}-{seeds[-1]} "
                f"({mode})",
                f"{sum(bool(r['success']) for r in runs)}/{len(runs)} designed and confirmed, "
                f"identical to the baseline's for {same_all}/{len(runs)} (the fault tolerance "
                f"record but for the certification's keys); evaluations {ev.min()}-{ev.max()} "
                f"(median {np.median(ev):.0f}); wall median **{np.median(wall):.1f} s** (max "
                f"{wall.max():.1f} s); CPU {tb / ta:.2f}x the baseline's",
                "issue 16: median <= 1 s")
        rec.save()


def main() -> None:
    if len(sys.argv) > 1 and sys.argv[1] == "--child":
        _child(int(sys.argv[2]), int(sys.argv[3]), sys.argv[4])
        return
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--record", action="store_true",
                    help="save the performance table's row (benchmarks/results/; with "
                         "--baseline)")
    ap.add_argument("--seeds", default="1-10")
    ap.add_argument("--budget", type=int, default=20_000)
    ap.add_argument("--jobs", type=int, default=1)
    ap.add_argument("--mode", choices=("general", "task"), default="general")
    ap.add_argument("--baseline", metavar="DIR", help="compare with this checkout's src/")
    ap.add_argument("--ft-margin", type=float, default=0.0, metavar="S",
                    help="compare the design without a margin and with --ft-margin S")
    args = ap.parse_args()
    if args.ft_margin and args.baseline:
        ap.error("--ft-margin: the --baseline comparison is of the design without a margin")
    if not args.ft_margin >= 0.0:
        ap.error(f"--ft-margin: expected a number >= 0, got {args.ft_margin}")
    rec = (Recorder("ftdesign-margin" if args.ft_margin else "ftdesign") if args.record
           else None)
    seeds = parse_seeds(args.seeds)
    if args.ft_margin:
        margins(seeds, args.budget, args.mode, args.ft_margin, args.jobs, rec)
        return
    if args.baseline:
        compare(seeds, args.budget, args.mode, args.baseline, rec)
        return
    _one((0, 1, 1, args.mode))  # compile the kernels before timing
    print(f"task {TASK.name}; load average before: {os.getloadavg()[0]:.2f}; "
          f"{os.cpu_count()} CPUs; jobs {args.jobs}")
    print("\nbaseline: no fault tolerance asked (task DOF)")
    base = _run([(s, args.budget, 0, args.mode) for s in seeds], args.jobs)
    print(f"\n--fault-tolerance 1 --ft-mode {args.mode}")
    ft = _run([(s, args.budget, 1, args.mode) for s in seeds], args.jobs)
    print()
    bm, bw = _summary(base, "baseline (no FT)")
    nft = sum(1 for r in base if r[6] is False)
    print(f"  baseline designs ft-check shows NOT 1-fault tolerant: {nft}/{len(base)}")
    fm, fw = _summary(ft, "fault tolerant")
    conf = sum(1 for r in ft if r[6])
    print(f"  fault tolerant designs confirmed by ft-check: {conf}/{len(ft)}")
    print(f"ratio FT / baseline: evaluations {fm / bm:.1f}x, wall {fw / bw:.1f}x; "
          f"target median wall < 300 s: {'met' if fw < 300 else 'NOT met'}")
    if rec is not None:
        rec.row(f"fault tolerant design, `examples/ft-task.toml`, seeds {seeds[0]}-{seeds[-1]} "
                f"({args.mode})",
                f"{conf}/{len(ft)} designed and confirmed by ft-check; evaluations median "
                f"{fm:.0f}, wall median **{fw:.1f} s** (the fault-free search of the same task: "
                f"{bm:.0f} evaluations, {bw:.1f} s; {nft}/{len(base)} of its designs not fault "
                "tolerant)", "issue 16: median <= 1 s")
        rec.save()


if __name__ == "__main__":
    main()
