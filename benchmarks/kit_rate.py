"""Evaluation rate over a module database against the paper catalog's (issue 12's target).

Run by hand (not part of the tests)::

    .venv/bin/python benchmarks/kit_rate.py [--n 40] [--repeat 3]

The same task - Fig. 4's eight points and five boxes, 6 DOF - with two catalogs: the paper's
(6-DOF assemblies) and IMPROV (6-DOF chains of its two-joint modules). ``n`` random
assemblies of each are evaluated (P_conf: IK starts, refinement, every term), each timed on
one thread (CPU time, best of ``repeat``), all in this run. IMPROV is timed twice: with the
same penalty as the paper's (its skeleton, the issue 12 target: within 1.5x of the paper
catalog's rate) and with its bodies (issue 14: module geometry against the boxes,
self-collision, torques), whose cost is reported as a ratio too.
"""

from __future__ import annotations

import os

os.environ.setdefault("NUMBA_NUM_THREADS", "1")  # before numba is imported: one core

import argparse
import dataclasses

import numpy as np
from _timing import best_cpu_time  # benchmarks/_timing.py, beside this script

from modarm.design.kit import KitSpace
from modarm.design.moves import MoveSpace
from modarm.design.penalty import PenaltyModel, conf_model, conf_penalty
from modarm.modules import sample_db_path
from modarm.task import load_task
from modarm.task.model import load_module_catalog


def _rate(model, assemblies, repeat, bodies):
    """Evaluations per CPU second over ``assemblies`` (each warmed up once)."""
    total = 0.0
    for a in assemblies:
        chain, anchors = model.compiled(a)
        body = model.body(a, chain, anchors) if bodies else None
        units = model._unit_starts(chain.n)

        def ev():
            conf_penalty(chain, anchors, model.problem, model.settings, units, body=body)

        ev()
        total += best_cpu_time(ev, repeat)
    return len(assemblies) / total


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=40)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--seed", type=int, default=0)
    a = ap.parse_args(argv)
    paper = load_task("examples/paper-fig4.task")
    paper = dataclasses.replace(paper, dof=6)
    kit = dataclasses.replace(paper, catalog=load_module_catalog(sample_db_path("IMPROV")),
                              options=dataclasses.replace(paper.options,
                                                          first_joint_vertical=False))
    rng = np.random.default_rng(a.seed)
    ps = MoveSpace.for_task(paper)
    ks = KitSpace.for_task(kit)
    pa = [ps.random(rng) for _ in range(a.n)]
    ka = [ks.random(rng) for _ in range(a.n)]
    pm = PenaltyModel(paper)
    km = conf_model(kit)
    r_paper = _rate(pm, pa, a.repeat, False)
    r_kit = _rate(km, ka, a.repeat, False)
    r_bodies = _rate(km, ka, a.repeat, True)
    print(f"Fig. 4 task at 6 DOF, {a.n} random assemblies each, evaluations per CPU second "
          f"(one thread, best of {a.repeat})")
    print(f"{'catalog':40s} {'eval/s':>8s} {'paper / this':>13s}")
    print(f"{'paper catalog (skeleton)':40s} {r_paper:8.1f} {1.0:12.2f}x")
    print(f"{'IMPROV, same penalty (skeleton)':40s} {r_kit:8.1f} {r_paper / r_kit:12.2f}x")
    print(f"{'IMPROV with bodies (issue 14)':40s} {r_bodies:8.1f} {r_paper / r_bodies:12.2f}x")


if __name__ == "__main__":
    main()
