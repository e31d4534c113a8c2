"""The outcome of a design search, :class:`DesignResult`, and its file ``modarm.design/1``.

``result.to_dict()`` is the file contract of docs/DESIGN.md and ``result.write(path)``
writes it atomically; ``result.report()`` is the text ``modarm design`` prints (the paper's
Table 1 and Table 2, the penalty per task point). The command line is only a shell around
:func:`modarm.design` and these.

Two forms of the ``assembly`` key, by the task's catalog:

- the paper's catalog: Table 1's rows, ``[{"link", "orientation", "joint"}, ...]``, and
  postures as ``theta_deg`` (module joint angles, degrees);
- a module database: ``{"catalog": "modules", "modules_file", "base_pose", "chain"}``
  (:func:`modarm.modules.assembly_to_json`), and postures as ``joint_values`` in chain
  order (degrees for revolute joints, the task's length unit for prismatic ones) with
  ``joints``, the ``[chain index, joint ID]`` of each value.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from modarm.design.penalty import REQUIREMENTS, Breakdown
from modarm.export.results import DESIGN_SCHEMA, chain_to_dict, write_json_atomic
from modarm.kinematics.dh import DHChain

if TYPE_CHECKING:  # pragma: no cover
    from modarm.assembly import Assembly
    from modarm.modules import Chain, ChainModel
    from modarm.task import Task

#: ``DesignResult.status`` codes: the annealer's stop reasons, and a failure of the run
STATUS = {0: "zero penalty", 1: "frozen", 2: "budget", 3: "interrupted", 4: "error"}
STATUS_OF = {m: s for s, m in STATUS.items()}


@dataclass(frozen=True)
class DesignResult:
    """Outcome of :func:`modarm.design`, named like scipy's ``OptimizeResult``.

    Attributes
    ----------
    success : bool
        The assembly is a solution (P_conf == 0; with fault tolerance also confirmed).
    status : int
        Key of :data:`STATUS`: 0 "zero penalty", 1 "frozen", 2 "budget", 3 "interrupted",
        4 "error" (the chains that finished before a failure).
    message : str
        ``STATUS[status]``, the stop reason.
    assembly : Assembly or Chain
        Best assembly (of the succeeding chain, else the lowest penalty seen): Table 1 rows
        for the paper's catalog, a chain of modules for a module database.
    chain : DHChain
        Its D-H chain in the task (base pose, joint limits).
    penalty : float
        Its P_conf.
    breakdown : Breakdown
        Per point and requirement; ``breakdown.q`` the posture per point (radians, lengths).
    evaluations : int
        P_conf computations of chains ``0..winner`` (see :mod:`modarm.design.search`).
    trials : int
        Annealing trials of those chains (revisits of cached assemblies included).
    chains : int
        Annealing chains counted.
    seed, budget, workers : int
    history : dict of str to list
        Per evaluation over the counted chains: ``"evaluation"`` (running count), ``"fun"``,
        ``"current"``, ``"best"`` (over all chains so far), ``"temperature"``, ``"chain"``.
    wall_s : float
    objective : str
        What the annealer minimised (its temperatures refer to it).
    fault_tolerance : dict or None
        When the task asks for fault tolerance: the order and mode asked, the order achieved
        (confirmed by the dense checks), and per point the worst failure
        (:func:`modarm.design.ft_penalty.ft_summary`).
    inputs : dict
        What the file records as the run's inputs (task file, seed, budget, workers, and the
        fault tolerance options when they are used).
    task : Task or None
        The task designed for (not compared, not printed).
    model : ChainModel or None
        For a module database: the compiled chain (joint IDs, bodies, units of the values).
    error : str or None
        With status 4: the error that ended the run.

    ``x``, ``fun``, ``nfev`` and ``nit`` are scipy's names of ``assembly``, ``penalty``,
    ``evaluations`` and ``trials``.
    """

    success: bool
    status: int
    message: str
    assembly: Assembly | Chain
    chain: DHChain
    penalty: float
    breakdown: Breakdown
    evaluations: int
    trials: int
    chains: int
    seed: int
    budget: int
    history: dict[str, list] = field(repr=False)
    wall_s: float
    workers: int = 1
    objective: str = "log(P_conf + tolerance_position)"
    fault_tolerance: dict | None = None
    inputs: dict[str, Any] = field(default_factory=dict)
    task: Task | None = field(default=None, compare=False, repr=False)
    model: ChainModel | None = field(default=None, compare=False, repr=False)
    error: str | None = None

    # -- scipy's names --------------------------------------------------------------------
    @property
    def x(self):
        """The assembly (scipy's name)."""
        return self.assembly

    @property
    def fun(self) -> float:
        """P_conf of the assembly (scipy's name)."""
        return self.penalty

    @property
    def nfev(self) -> int:
        """Penalty evaluations (scipy's name of ``evaluations``)."""
        return self.evaluations

    @property
    def nit(self) -> int:
        """Annealing trials (scipy's name of ``trials``)."""
        return self.trials

    @property
    def postures(self) -> np.ndarray:
        """Posture per task point, joint values in radians (lengths for prismatic joints),
        shape (K, n)."""
        return self.breakdown.q

    @property
    def uses_module_db(self) -> bool:
        """The assembly is a chain of a module database."""
        return self.model is not None

    # -- what failed ----------------------------------------------------------------------
    def failures(self) -> list[str]:
        """One phrase per unmet requirement, e.g. ``"point 3: reachability (...)"``."""
        return self.breakdown.failures() + ft_failures(self.fault_tolerance)

    # -- the file -------------------------------------------------------------------------
    def to_dict(self) -> dict:
        """The ``modarm.design/1`` document (docs/DESIGN.md)."""
        bd = self.breakdown
        task = self.task
        postures = []
        per_point = []
        for k in range(bd.terms.shape[0]):
            posture = {"point": k + 1}
            if self.model is not None:
                posture["joint_values"] = [float(v) for v in self.model.q_to_file(bd.q[k])]
                posture["joints"] = [[int(i), str(j)] for i, j in self.model.joints]
            else:
                posture["theta_deg"] = [math.degrees(v) for v in bd.q[k]]
            posture.update(isotropy=float(bd.isotropy[k]), penalty=float(bd.terms[k].sum()))
            postures.append(posture)
            row = {"point": k + 1, "penalty": float(bd.terms[k].sum())}
            row.update({name: float(bd.terms[k, r]) for r, name in enumerate(REQUIREMENTS)})
            row.update({"pos_err": float(bd.pos_err[k]),
                        "rot_err_deg": math.degrees(bd.rot_err[k]),
                        "isotropy_value": float(bd.isotropy[k]),
                        "penetration": float(bd.penetration[k])})
            if bd.self_depth is not None:
                row.update({"self_penetration": float(bd.self_depth[k]),
                            "torque_ratio": float(bd.torque_ratio[k])})
            per_point.append(row)
        h = self.history
        doc = {
            "schema": DESIGN_SCHEMA,
            "success": bool(self.success),
            "penalty": float(self.penalty),
            "evaluations": int(self.evaluations),
            "seed": int(self.seed),
            "wall_s": round(float(self.wall_s), 3),
            "assembly": self._assembly_json(),
            **chain_to_dict(self.chain),
            "postures": postures,
            "task": self.inputs.get("task"),
            "inputs": dict(self.inputs),
            "stop_reason": self.message,
            "trials": int(self.trials),
            "chains": int(self.chains),
        }
        if task is not None:
            doc["mi_min"] = float(task.mi_min)
            doc["tolerance"] = {"position": task.options.tolerance_position,
                                "angle_deg": task.options.tolerance_angle_deg}
        doc.update({
            "breakdown": per_point,
            "failures": self.failures(),
            "fault_tolerance": self.fault_tolerance,
            "annealing": {"objective": self.objective,
                          "temperature": "of the objective (history.temperature)"},
            "history": {"evaluation": h["evaluation"], "current": h["current"],
                        "best": h["best"], "temperature": h["temperature"],
                        "chain": h["chain"]},
        })
        if self.error is not None:
            doc["error"] = self.error
        return doc

    def _assembly_json(self):
        if self.model is None:
            return self.assembly.to_json()
        from modarm.modules import assembly_to_json

        return assembly_to_json(self.assembly, self.task.catalog.file, self.model.base_pose)

    def write(self, path) -> Path:
        """Write :meth:`to_dict` to ``path`` atomically; returns the path."""
        return write_json_atomic(path, self.to_dict())

    # -- the text ------------------------------------------------------------------------
    @property
    def assembly_text(self) -> str:
        """The assembly as the command line writes it: Table 1 rows, or a module chain's
        shortest text form (:func:`modarm.modules.format_chain`)."""
        if self.model is not None and self.task is not None:
            from modarm.modules import format_chain

            return format_chain(self.assembly, self.task.catalog.db)
        return str(self.assembly)

    def summary(self) -> str:
        """One line: solution or not, the assembly, penalty, evaluations, time, stop."""
        status = "solution" if self.success else "no solution"
        return (f"{status}: assembly {self.assembly_text}  penalty {self.penalty:.4g}  after "
                f"{self.evaluations} evaluations ({self.chains} chain(s), {self.wall_s:.1f} s, "
                f"stop: {self.message})")

    def report(self) -> str:
        """What ``modarm design`` prints: the summary, Table 1 (the modules), Table 2 (D-H),
        the penalty per task point and, with fault tolerance, the worst failure per point."""
        from modarm.assembly.tables import (
            format_assembly_table,
            format_chain_table,
            format_dh_table,
        )

        if self.model is not None:
            modules = ("Modules (chain order)",
                       format_chain_table(self.assembly, self.task.catalog.db, self.model))
        else:
            modules = ("Table 1: modules", format_assembly_table(self.assembly))
        parts = [self.summary(), "", modules[0], modules[1], "",
                 "Table 2: D-H parameters (degrees)", format_dh_table(self.chain), "",
                 "Penalty per task point", breakdown_table(self.breakdown)]
        ft = self.fault_tolerance
        if ft is not None:
            how = "confirmed by the dense check" if ft["confirmed"] else "not confirmed"
            req = (f"; sigma_min margin >= {ft['margin_required']:g} required"
                   if ft.get("margin_required") else "")
            parts += ["", (f"Fault tolerance ({ft['mode']}, order {ft['order']}): achieved "
                           f"order {ft['achieved']} ({how}; {ft['n_angles']} frozen angles "
                           f"per joint{req})"), ft_table(ft)]
        return "\n".join(parts)


def breakdown_table(bd: Breakdown) -> str:
    """Per task point: P_task and its terms, with the raw values (the self-collision and
    torque columns where the design's bodies and loads count: :mod:`modarm.design.bodies`)."""
    phys = bd.terms.shape[1] > 4 and bool(
        np.any(bd.terms[:, 4:] > 0) or (bd.torque_ratio is not None
                                        and np.any(np.asarray(bd.torque_ratio) > 0)))
    head = (f"{'point':>5}  {'penalty':>9}  {'reach':>9}  {'limits':>9}  {'obstacles':>9}  "
            f"{'isotropy':>9}  ")
    if phys:
        head += f"{'self':>9}  {'torques':>9}  {'tau/max':>7}  "
    head += f"{'mi':>6}  {'pos err':>9}  {'rot err':>8}"
    lines = [head]
    for k in range(bd.terms.shape[0]):
        t = bd.terms[k]
        row = (f"{k + 1:>5}  {t.sum():>9.3g}  {t[0]:>9.3g}  {t[1]:>9.3g}  {t[2]:>9.3g}  "
               f"{t[3]:>9.3g}  ")
        if phys:
            row += f"{t[4]:>9.3g}  {t[5]:>9.3g}  {float(bd.torque_ratio[k]):>7.3f}  "
        row += (f"{bd.isotropy[k]:>6.3f}  {bd.pos_err[k]:>9.2e}  "
                f"{math.degrees(bd.rot_err[k]):>7.2e}d")
        lines.append(row)
    return "\n".join(lines)


def ft_failures(summary: dict | None) -> list[str]:
    """One phrase per task point that a design's fault tolerance record marks as failing."""
    out = []
    for p in (summary or {}).get("points", []):
        if p["fault_tolerant"]:
            continue
        wf = p.get("worst_failure")
        what = ("; ".join(f"joint {j} frozen at {a:.1f} deg"
                          for j, a in zip(wf["joints"], wf["angles_deg"]))
                if wf else "the fault-free posture does not reach the point")
        out.append(f"point {p['point']}: fault tolerance ({what}; score {p['score']:.3g})")
    for p in (summary or {}).get("points", []):
        if p["fault_tolerant"] and p.get("margin_met") is False:
            got = (f"certified {p['certified_margin']:.3g}" if p.get("certified")
                   else f"sampled {p['margin']:.3g}" if p["margin"] is not None else "none")
            out.append(f"point {p['point']}: fault tolerance margin ({got} < "
                       f"{summary['margin_required']:g} required)")
    if summary and not out and not summary.get("confirmed"):
        out.append("fault tolerance: not confirmed by the dense check")
    return out


def ft_table(summary: dict) -> str:
    """Per task point: fault tolerant or not, the worst failure, its score and margin."""
    lines = [f"{'point':>5}  {'tolerant':>8}  {'worst failure':>28}  {'score':>9}  {'margin':>8}"]
    for p in summary["points"]:
        wf = p.get("worst_failure")
        what = (", ".join(f"joint {j} at {a:.1f} deg" for j, a in zip(wf["joints"],
                                                                       wf["angles_deg"]))
                if wf else "-")
        sc = "-" if p["score"] is None else f"{p['score']:.3g}"
        mg = "-" if p["margin"] is None else f"{p['margin']:.3g}"
        lines.append(f"{p['point']:>5}  {'yes' if p['fault_tolerant'] else 'NO':>8}  "
                     f"{what:>28}  {sc:>9}  {mg:>8}")
    return "\n".join(lines)
