"""Paper claims the fault tolerant design search reproduces (Secs. 4-5, on the example task).

The paper proves that a general-purpose 1-fault tolerant manipulator needs two redundant DOFs
(Sec. 4.4, spatial templates of Sec. 4.5) and leaves the design of fault tolerant modular
manipulators as future work (Sec. 6). modarm designs one: on ``examples/ft-task.toml`` (a 6-DOF
pose task), ``modarm design --fault-tolerance 1`` returns an assembly that the independent
dense check (``modarm ft-check``'s :func:`~modarm.faults.workspace.check_points`) confirms,
and the fault-free design of the same task is not fault tolerant.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from modarm.claim import Claim

#: seeds of the claim (the 10-seed run is benchmarks/ftdesign.py)
CLAIM_SEEDS = (1, 2)


def _example_task():
    from modarm.data import ft_task_path
    from modarm.task import load_task

    return load_task(ft_task_path())


def claim_ft_design() -> Claim:
    from modarm.design.penalty import PenaltyModel
    from modarm.design.search import SearchOptions, design
    from modarm.faults.workspace import check_points

    name = ("Secs. 4.4-4.5, 6: a 1-fault tolerant modular design found by search; "
            "the designs found have two redundant DOFs")
    paper = "two redundant DOFs per order (general purpose); design of FT manipulators: future work"
    task = _example_task()
    ft_task = dataclasses.replace(task, options=dataclasses.replace(
        task.options, fault_tolerance=1, fault_tolerance_mode="general"))
    targets = np.stack([p.world_T_point for p in task.points])
    model = PenaltyModel(task)
    dofs, confirmed, evals = [], 0, []
    for s in CLAIM_SEEDS:
        r = design(ft_task, seed=s, budget=20_000, options=SearchOptions(max_dof=task.dof + 2))
        evals.append(r.evaluations)
        if r.success:
            dofs.append(r.chain.n)
            fc = check_points(model.chain(r.assembly), targets, 1, space="pose",
                              joint_limits=True)
            confirmed += bool(fc.fault_tolerant.all())
    base = design(task, seed=CLAIM_SEEDS[0], budget=20_000)
    fc0 = check_points(base.chain, targets, 1, space="pose", joint_limits=True)
    base_ft = bool(fc0.fault_tolerant.all())
    measured = (f"{confirmed}/{len(CLAIM_SEEDS)} seeds designed and confirmed by ft-check "
                f"({', '.join(str(e) for e in evals)} evaluations), DOF {sorted(set(dofs))} "
                f"for task DOF {task.dof}; fault-free design ({base.chain.n} DOF) "
                f"{'IS' if base_ft else 'is not'} fault tolerant")
    ok = (confirmed == len(CLAIM_SEEDS) and all(d - task.dof >= 2 for d in dofs)
          and base.success and not base_ft)
    return Claim(name, paper, measured, ok)


CLAIMS = [claim_ft_design]
