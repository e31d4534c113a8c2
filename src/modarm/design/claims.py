"""Paper claim reproduced by the design search: Sec. 2.4, the Fig. 4 task solved."""

from __future__ import annotations

import numpy as np

from modarm.claim import Claim

#: seeds of the claim (benchmarks/design.py runs the same 20 with timings and a baseline)
CLAIM_SEEDS = tuple(range(1, 21))
#: the paper's statistic: "about 2,700 configurations evaluated" on average (Sec. 2.4)
PAPER_EVALUATIONS = 2700


def _design(task, seed):
    from modarm.design.search import design

    return design(task, seed=seed, budget=20_000)


def claim_fig4_solved(seeds=CLAIM_SEEDS) -> Claim:
    """Sec. 2.4 over ``seeds`` (consecutive): all solved, and the mean number of evaluations
    (the paper's statistic) at most the paper's. An evaluation is one P_conf computation of
    an assembly not seen before in its chain (revisits are free); the penalty terms are
    modarm's reading of Eqs. 3-5, so the comparison with the paper's count is a rough one."""
    from concurrent.futures import ProcessPoolExecutor

    from modarm.data import paper_fig4_path
    from modarm.task import load_task

    task = load_task(paper_fig4_path())
    with ProcessPoolExecutor(2) as ex:  # independent seeds, two at a time (~2 min for 20)
        results = list(ex.map(_design, [task] * len(seeds), seeds))
    solved = sum(r.success for r in results)
    ev = [r.evaluations for r in results]
    mean, med = float(np.mean(ev)), float(np.median(ev))
    return Claim("Sec. 2.4: Fig. 4 task solved; evaluations to a solution, mean over seeds "
                 "(one evaluation: P_conf of a new assembly; the penalty terms are modarm's "
                 "own reading of Eqs. 3-5)",
                 f"solved, about {PAPER_EVALUATIONS} evaluations on average",
                 f"{solved}/{len(results)} seeds {seeds[0]}-{seeds[-1]} solved, mean "
                 f"{mean:.0f} evaluations (median {med:.0f}, range {min(ev)}-{max(ev)})",
                 solved == len(results) and mean <= PAPER_EVALUATIONS)


CLAIMS = [claim_fig4_solved]
