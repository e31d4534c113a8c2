"""Physical-model benchmark: what the bodies, self-collision and torques cost in a design
evaluation (issue 14).

Run by hand (not part of the tests)::

    .venv/bin/python benchmarks/physical.py [--chains N] [--repeat R] [--record]

(``--record``: the table goes to ``benchmarks/results/physical.json``, which the README embeds.)

For random chains of a module set in CoBRA's PTP_3 (the milling machine as a triangle mesh,
self-collision and torque limits), each P_conf evaluation (the design penalty of one chain:
IK starts, refinement, every requirement term) is timed three ways in this run, on one
thread, best of ``R`` repeats:

* **full**: the collision bodies of the modules against the mesh, self-collision, torques;
* **no torque**: the same without the torque term (its share of an evaluation is
  ``1 - no_torque / full``; the issue's target is at most 10 %; the column "torque term"
  says for how many chains the term applies: geometric_primitive_modules gives no torque
  limits, so there the difference is noise);
* **skeleton**: the pre-issue-14 model (the chain's skeleton, no obstacles it can check, no
  self-collision, no torques): the baseline the physical model is a ratio of.

The evaluations are of the same chains and IK starts; only the requirement terms differ.
"""

from __future__ import annotations

import os

os.environ.setdefault("NUMBA_NUM_THREADS", "1")  # before numba is imported: one core

import argparse
import dataclasses

import numpy as np
from _record import Recorder  # benchmarks/_record.py: the record's start and load are taken here
from _timing import best_cpu_time  # benchmarks/_timing.py, beside this script

from modarm.design.bodies import body_problem, inactive_body
from modarm.design.kit import KitSpace
from modarm.design.penalty import conf_penalty, conf_model
from modarm.modules import sample_db_path
from modarm.task import load_task
from modarm.task.cobra_format import sample_task_path
from modarm.task.model import load_module_catalog


def run(kit: str, chains: int, repeat: int, seed: int = 0) -> dict:
    task = load_task(sample_task_path("PTP_3"))
    task = dataclasses.replace(task, catalog=load_module_catalog(sample_db_path(kit)))
    model = conf_model(task)
    space = KitSpace.for_task(task)
    rng = np.random.default_rng(seed)
    rows = []
    limited = 0
    for _ in range(chains):
        c = space.random(rng)
        cm = model.model(c)
        chain, anchors = model.compiled(c)
        full = body_problem(task, chain, chain_model=cm, db=model.db)
        limited += int(full.torque)
        no_tau = full._replace(torque=0)
        skel = inactive_body()
        units = model._unit_starts(chain.n)

        def ev(body):
            return conf_penalty(chain, anchors, model.problem, model.settings, units,
                                body=body)

        for b in (full, no_tau, skel):   # compile and warm up
            ev(b)
        rows.append([best_cpu_time(lambda b=b: ev(b), repeat) for b in (full, no_tau, skel)])
    t = np.array(rows)
    return {"kit": kit, "chains": chains, "with_torque": limited, "full_ms": 1e3 * t[:, 0].mean(),
            "no_torque_ms": 1e3 * t[:, 1].mean(), "skeleton_ms": 1e3 * t[:, 2].mean(),
            "torque_share": float(1.0 - t[:, 1].sum() / t[:, 0].sum()),
            "full_over_skeleton": float(t[:, 0].sum() / t[:, 2].sum())}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--chains", type=int, default=10)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--record", action="store_true",
                    help="save the table in benchmarks/results/physical.json")
    a = ap.parse_args(argv)
    table = ["| module set | chains with a torque term | full model | without the torque term | "
             "skeleton only | torque share | full / skeleton |", "|---|---|---|---|---|---|---|"]
    print("PTP_3, random 6-DOF chains, CPU time per P_conf evaluation (one thread)")
    print(f"{'module set':30s} {'torque term':>12s} {'full ms':>9s} {'no torque':>10s} "
          f"{'skeleton':>9s} {'torque share':>13s} {'full/skeleton':>14s}")
    for kit in ("geometric_primitive_modules", "IMPROV"):
        r = run(kit, a.chains, a.repeat)
        tt = f"{r['with_torque']}/{r['chains']}"
        print(f"{kit:30s} {tt:>12s} {r['full_ms']:9.2f} {r['no_torque_ms']:10.2f} "
              f"{r['skeleton_ms']:9.2f} {100 * r['torque_share']:12.1f}% "
              f"{r['full_over_skeleton']:13.2f}x")
        table.append(f"| {kit} | {tt} | {r['full_ms']:.2f} ms | {r['no_torque_ms']:.2f} ms | "
                     f"{r['skeleton_ms']:.2f} ms | {100 * r['torque_share']:.1f} % | "
                     f"{r['full_over_skeleton']:.2f}x |")
    if a.record:
        rec = Recorder("physical")
        rec.table("physical", table)
        rec.save()


if __name__ == "__main__":
    main()
