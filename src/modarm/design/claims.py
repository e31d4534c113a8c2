"""Paper claim reproduced by the design search: Sec. 2.4, the Fig. 4 task solved."""

from __future__ import annotations

import numpy as np

from modarm.claim import Claim

#: seeds of the claim (the full 20-seed run is benchmarks/design.py)
CLAIM_SEEDS = (1, 2, 3, 4, 5)
PAPER_EVALUATIONS = 2700


def _design(task, seed):
    from modarm.design.search import design

    return design(task, seed=seed, budget=20_000)


def claim_fig4_solved() -> Claim:
    from concurrent.futures import ProcessPoolExecutor

    from modarm.data import paper_fig4_path
    from modarm.task import load_task

    task = load_task(paper_fig4_path())
    with ProcessPoolExecutor(2) as ex:  # independent seeds, two at a time (~30 s)
        results = list(ex.map(_design, [task] * len(CLAIM_SEEDS), CLAIM_SEEDS))
    solved = sum(r.success for r in results)
    ev = [r.evaluations for r in results]
    med = float(np.median(ev))
    return Claim("Sec. 2.4: Fig. 4 task solved; evaluations to a solution (median over seeds)",
                 f"solved, about {PAPER_EVALUATIONS} evaluations on average",
                 f"{solved}/{len(results)} seeds {CLAIM_SEEDS[0]}-{CLAIM_SEEDS[-1]} solved, "
                 f"median {med:.0f} evaluations (range {min(ev)}-{max(ev)})",
                 solved == len(results) and med < PAPER_EVALUATIONS)


CLAIMS = [claim_fig4_solved]
