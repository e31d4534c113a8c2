"""Benchmark: the paper's Fig. 4 task (Sec. 2.4) designed for seeds 1..20.

Prints per seed the evaluations to a solution (P_conf computations, paper Sec. 2.4's
"configurations evaluated"), then the median and quartiles, the median wall time and penalty
evaluations per second, next to the paper's about 2,700 evaluations (the baseline; ratios are
paper / ours). Targets (issue 3): every seed solved within 20,000 evaluations, median at most
1,000 evaluations and at most 30 s wall on a 2-core machine.

    python benchmarks/design.py [--seeds 1-20] [--budget 20000] [--jobs 1] [--baseline DIR]
                                [--search fast]

``--jobs N`` runs N seeds at once in processes (each search itself single-process); wall times
are then per seed under that load.

``--baseline DIR`` (a checkout of the previous code, see ``_baseline.py``) runs every seed
twice, in child processes on this tree and on DIR, alternating, and prints per seed whether
the two give the same assembly, penalty, postures and evaluation count, and the ratio of
their evaluation rates (CPU time, less sensitive to other load than wall time; both shown),
and the CPU time per evaluation split into the P_conf kernel and the rest (the Python that
prepares each assembly, the annealer).

``--search fast`` runs this tree with the fast search profile
(:func:`modarm.design.search.profile_options`) while the baseline keeps the search it has
(the default one, the reference of every ratio): the table then compares the fast search
with the old one in the same run (``same`` says whether a seed's result happens to agree).
Its record is ``design-fast``, a row of its own.
"""

from __future__ import annotations

import argparse
import hashlib
import os
import sys
import time
from concurrent.futures import ProcessPoolExecutor

import numpy as np
from _baseline import Clock, emit, modarm_origin, run_child
from _record import Recorder, fmt

PAPER_EVALUATIONS = 2700


def _options(profile: str):
    """The search options of ``profile`` (None for the default: the call any tree knows)."""
    if profile == "default":
        return None
    from modarm.design.search import profile_options

    return profile_options(profile)


def _one(args):
    seed, budget, profile = args
    from modarm.data import paper_fig4_path
    from modarm.design.search import design
    from modarm.task import load_task

    task = load_task(paper_fig4_path())
    t = time.perf_counter()
    r = design(task, seed=seed, budget=budget, options=_options(profile))
    return seed, r.success, r.evaluations, r.trials, r.chains, time.perf_counter() - t, \
        str(r.assembly)


def _time_kernel():
    """Wrap the P_conf kernel's entry (``modarm.design.penalty.K.conf_penalty``, in every
    tree since the search's first kernel) to add up its CPU time: the per-evaluation split
    between the kernel and the Python around it. Returns the running totals (seconds)."""
    import modarm.design.penalty as pen

    spent = {"kernel": 0.0, "calls": 0}
    kern = getattr(pen, "K", None)
    if kern is None or not hasattr(kern, "conf_penalty"):
        return None
    inner = kern.conf_penalty

    def timed(*args):
        t = time.thread_time()
        try:
            return inner(*args)
        finally:
            spent["kernel"] += time.thread_time() - t
            spent["calls"] += 1

    kern.conf_penalty = timed
    return spent


def _child(seed: int, budget: int, profile: str = "default") -> None:
    """One seed, timed after a warm-up that compiles (or loads) the kernels; one JSON line."""
    from modarm.data import paper_fig4_path
    from modarm.design.search import design
    from modarm.task import load_task

    task = load_task(paper_fig4_path())
    options = _options(profile)
    design(task, seed=0, budget=1, options=options)
    spent = _time_kernel()
    if spent is not None:
        spent["kernel"] = 0.0
    with Clock() as c:
        r = design(task, seed=seed, budget=budget, options=options)
    q = np.ascontiguousarray(r.breakdown.q)
    emit(seed=seed, success=bool(r.success), evaluations=int(r.evaluations), trials=int(r.trials),
         chains=int(r.chains), wall=c.wall, cpu=c.cpu, assembly=str(r.assembly),
         penalty=repr(float(r.penalty)), postures=hashlib.sha1(q.tobytes()).hexdigest(),
         origin=modarm_origin(), kernel_cpu=None if spent is None else spent["kernel"])


TARGET = ("issue 16: 20/20; evaluations median <= 400, max <= 2,000; wall median <= 1 s, "
          "max <= 5 s; >= 500 evaluations/s/core")


def _row(rec, seeds, budget, evs, walls, solved, rate, same=None, ratio=None,
         per="CPU second", profile="default", base=None) -> None:
    """The performance table's row of this run."""
    if rec is None:
        return
    q1, med, q3 = np.percentile(evs, [25, 50, 75])
    fast = profile != "default"
    if same is None:
        same_text = ""
    elif fast:   # the old search's own numbers, measured in the same run
        bmed = np.median(base["evs"])
        same_text = (f" (the baseline's default search in the same run: "
                     f"{base['solved']}/{len(evs)}, evaluations median {bmed:.0f}, max "
                     f"{base['evs'].max():,.0f}, mean {base['evs'].mean():,.0f}, wall median "
                     f"{np.median(base['walls']):.1f} s, {fmt(base['rate'])} per CPU second)")
    else:
        same_text = f"; results identical to the baseline's for {same}/{len(evs)} seeds"
    speed = f"{fmt(rate)} evaluations per {per}" + \
        ("" if ratio is None else f", {ratio:.2f}x the baseline")
    what = f"design search, Fig. 4 task, seeds {seeds[0]}-{seeds[-1]}, budget {budget:,}"
    if fast:
        what = f"{what}, `--search {profile}`"
    base_text = "" if fast else same_text
    rec.row(what,
            f"**{solved}/{len(evs)} solved**{base_text}; evaluations median **{med:.0f}** "
            f"(quartiles {q1:.0f}-{q3:.0f}, max {evs.max():,.0f}), **mean {evs.mean():,.0f}** "
            f"vs the paper's mean of about 2,700; wall median **{np.median(walls):.1f} s** "
            f"(max {walls.max():.1f} s); **{speed}**" + (same_text if fast else ""), TARGET)
    if fast:   # the numbers of both searches, for whoever combines records
        rec.data.update({"profile": profile, "evaluations": [int(e) for e in evs],
                         "wall_s": [round(float(w), 3) for w in walls],
                         "solved": int(solved), "evaluations_per_s": round(float(rate), 1)})
    if fast and base is not None:
        rec.data["baseline"] = {"evaluations": [int(e) for e in base["evs"]],
                                "wall_s": [round(float(w), 3) for w in base["walls"]],
                                "solved": int(base["solved"]),
                                "evaluations_per_cpu_s": round(float(base["rate"]), 1)}
    rec.save()


def compare(seeds, budget, baseline, rec=None, profile="default") -> None:
    """Every seed on this tree and on the baseline, alternating (see the module docstring)."""
    print(f"load average before: {os.getloadavg()[0]:.2f}; {os.cpu_count()} CPUs; baseline "
          f"{baseline}; this tree's search: {profile}, the baseline's: its default")
    print(f"{'seed':>4}  {'evals':>6}  {'same':>5}  {'cpu s':>7}  {'base':>7}  {'ratio':>6}  "
          f"{'wall s':>7}  {'base':>7}  assembly")
    rows = []
    for i, seed in enumerate(seeds):
        order = [None, baseline] if i % 2 == 0 else [baseline, None]
        got = {}
        for tree in order:
            extra = [profile] if tree is None and profile != "default" else []
            got[tree] = run_child(__file__, [str(seed), str(budget), *extra], tree)[-1]
        a, b = got[None], got[baseline]
        same = all(a[k] == b[k] for k in ("success", "evaluations", "trials", "assembly",
                                          "penalty", "postures"))
        rows.append((a, b, same))
        print(f"{seed:>4}  {a['evaluations']:>6}  {same!s:>5}  {a['cpu']:>7.1f}  {b['cpu']:>7.1f}  "
              f"{b['cpu'] / a['cpu']:>6.3f}  {a['wall']:>7.1f}  {b['wall']:>7.1f}  {a['assembly']}",
              flush=True)
    ev = sum(r[0]["evaluations"] for r in rows)
    cpu_a, cpu_b = sum(r[0]["cpu"] for r in rows), sum(r[1]["cpu"] for r in rows)
    wall_a, wall_b = sum(r[0]["wall"] for r in rows), sum(r[1]["wall"] for r in rows)
    evs = np.array([r[0]["evaluations"] for r in rows], dtype=float)
    walls = np.array([r[0]["wall"] for r in rows])
    print()
    bevs = np.array([r[1]["evaluations"] for r in rows], dtype=float)
    bwalls = np.array([r[1]["wall"] for r in rows])
    for label, e, w, side in (("this tree", evs, walls, 0), ("baseline ", bevs, bwalls, 1)):
        print(f"{label}: solved {sum(bool(r[side]['success']) for r in rows)}/{len(rows)}; "
              f"evaluations median {np.median(e):.0f} (quartiles {np.percentile(e, 25):.0f} .. "
              f"{np.percentile(e, 75):.0f}, max {e.max():.0f}), mean {e.mean():.0f}; wall median "
              f"{np.median(w):.1f} s, max {w.max():.1f} s; "
              f"{e.sum() / sum(r[side]['cpu'] for r in rows):.0f} evaluations / CPU s")
    print(f"evaluations this tree / baseline: median {np.median(evs) / np.median(bevs):.3f}x, "
          f"mean {evs.mean() / bevs.mean():.3f}x, max {evs.max() / bevs.max():.3f}x; CPU per "
          f"design (sum over seeds) {cpu_b / cpu_a:.3f}x less")
    print(f"identical results (success, evaluations, trials, assembly, penalty, postures): "
          f"{sum(r[2] for r in rows)}/{len(rows)} seeds")
    ev_b = bevs.sum()
    rate_a, rate_b = ev / cpu_a, ev_b / cpu_b
    print(f"evaluations / CPU s   this tree {rate_a:.0f}, baseline {rate_b:.0f}: "
          f"ratio {rate_a / rate_b:.3f}x")
    print(f"evaluations / wall s  this tree {ev / wall_a:.0f}, baseline {ev_b / wall_b:.0f}: "
          f"ratio {(ev / wall_a) / (ev_b / wall_b):.3f}x; load average after "
          f"{os.getloadavg()[0]:.2f}")
    _split(rows, ev, ev_b)
    base = {"evs": bevs, "walls": bwalls, "solved": sum(bool(r[1]["success"]) for r in rows),
            "rate": rate_b}
    _row(rec, seeds, budget, evs, walls, sum(bool(r[0]["success"]) for r in rows),
         rate_a, same=sum(r[2] for r in rows), ratio=rate_a / rate_b, profile=profile,
         base=base)


def _split(rows, ev, ev_b=None) -> None:
    """CPU time per evaluation: the P_conf kernel and the rest (Python around it, the
    annealer), this tree and the baseline (the kernel's share from :func:`_time_kernel`)."""
    out = []
    for side, label, n in ((0, "this tree", ev), (1, "baseline", ev if ev_b is None else ev_b)):
        k = [r[side].get("kernel_cpu") for r in rows]
        if any(v is None for v in k):
            return
        cpu = sum(r[side]["cpu"] for r in rows)
        out.append((label, 1e3 * cpu / n, 1e3 * sum(k) / n))
    print("CPU ms per evaluation  " + "; ".join(
        f"{label} {tot:.2f} (kernel {ker:.2f}, rest {tot - ker:.2f})" for label, tot, ker in out)
        + f"; ratios kernel {out[1][2] / out[0][2]:.3f}x, rest "
        f"{(out[1][1] - out[1][2]) / (out[0][1] - out[0][2]):.3f}x")


def main() -> None:
    if len(sys.argv) > 1 and sys.argv[1] == "--child":
        _child(int(sys.argv[2]), int(sys.argv[3]), *sys.argv[4:5])
        return
    from modarm.scale.sweep import parse_seeds

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", default="1-20")
    ap.add_argument("--budget", type=int, default=20_000)
    ap.add_argument("--jobs", type=int, default=1)
    ap.add_argument("--baseline", metavar="DIR", help="compare with this checkout's src/")
    ap.add_argument("--search", default="default", choices=("default", "fast"),
                    help="this tree's search profile (the baseline keeps its default)")
    ap.add_argument("--record", action="store_true",
                    help="save the performance table's row (benchmarks/results/)")
    args = ap.parse_args()
    rec = Recorder("design" if args.search == "default" else f"design-{args.search}") \
        if args.record else None
    seeds = parse_seeds(args.seeds)
    if args.baseline:
        compare(seeds, args.budget, args.baseline, rec, args.search)
        return
    # compile the kernels once before timing
    _one((0, 1, args.search))
    print(f"load average before: {os.getloadavg()[0]:.2f}; {os.cpu_count()} CPUs; "
          f"jobs {args.jobs}")
    print(f"{'seed':>4}  {'solved':>6}  {'evals':>6}  {'trials':>6}  {'chains':>6}  "
          f"{'wall s':>7}  assembly")
    rows = []
    t_all = time.perf_counter()
    work = [(s, args.budget, args.search) for s in seeds]
    if args.jobs > 1:
        with ProcessPoolExecutor(args.jobs) as ex:
            results = ex.map(_one, work)
            for r in results:
                rows.append(r)
                print(f"{r[0]:>4}  {r[1]!s:>6}  {r[2]:>6}  {r[3]:>6}  {r[4]:>6}  {r[5]:>7.1f}  "
                      f"{r[6]}", flush=True)
    else:
        for w in work:
            r = _one(w)
            rows.append(r)
            print(f"{r[0]:>4}  {r[1]!s:>6}  {r[2]:>6}  {r[3]:>6}  {r[4]:>6}  {r[5]:>7.1f}  "
                  f"{r[6]}", flush=True)
    total_wall = time.perf_counter() - t_all
    solved = [r for r in rows if r[1]]
    ev = np.array([r[2] for r in rows], dtype=float)
    wall = np.array([r[5] for r in rows])
    q1, med, q3 = np.percentile(ev, [25, 50, 75])
    rate = ev.sum() / wall.sum()
    print()
    print(f"solved                     {len(solved)}/{len(rows)} within {args.budget} evaluations")
    print(f"evaluations to a solution  median {med:.0f}  (quartiles {q1:.0f} .. {q3:.0f}, "
          f"max {ev.max():.0f}); mean {ev.mean():.0f} (the paper's statistic)")
    print(f"paper (Sec. 2.4)           about {PAPER_EVALUATIONS}  -> paper / median = "
          f"{PAPER_EVALUATIONS / med:.1f}x")
    print(f"wall time per design       median {np.median(wall):.1f} s  (quartiles "
          f"{np.percentile(wall, 25):.1f} .. {np.percentile(wall, 75):.1f}, max {wall.max():.1f})")
    print(f"penalty evaluations / s    {rate:.0f}  (all seeds, one process each)")
    print(f"total wall                 {total_wall:.0f} s; load average after "
          f"{os.getloadavg()[0]:.2f}")
    _row(rec, seeds, args.budget, ev, wall, len(solved), rate, per="second of wall time",
         profile=args.search)
    print(f"targets: all solved {'yes' if len(solved) == len(rows) else 'NO'}; median <= 1000 "
          f"{'yes' if med <= 1000 else 'NO'}; median wall <= 30 s "
          f"{'yes' if np.median(wall) <= 30 else 'NO'}")


if __name__ == "__main__":
    main()
