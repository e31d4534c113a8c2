"""P_conf with the fifth term, and the dense confirmation of a fault tolerant design.

:class:`FTPenaltyModel` is the design search's penalty when the task asks for fault tolerance
(``P = P_conf + P_ft``, :mod:`modarm.design.ft_penalty`); a zero sum is confirmed by
:func:`confirm` (a dense grid, and in general mode ft-check's independent
:func:`modarm.faults.ftcheck.check_points`) before it is returned as zero.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from modarm.design.ft_failures import check_mode
from modarm.design.ft_penalty import (
    FTSettings,
    FTTerm,
    breakdown_reached,
    ft_penalty,
    task_ft_penalty,
)
from modarm.design.penalty import memo_bounded
from modarm.errors import RequestError
from modarm.kinematics.dh import DHChain


@dataclass(frozen=True)
class Confirmation:
    """Outcome of :func:`confirm`: the dense re-check of a design's fault tolerance.

    Attributes
    ----------
    fault_tolerant : bool
        Every point survives every densely sampled failure (and, in general mode, the
        independent ft-check agrees).
    dense : FTTerm
        The fifth term on the dense grid (reach + obstacles of the ROD postures).
    ft_check : FaultCheck or None
        :func:`modarm.faults.ftcheck.check_points` with joint limits (general mode).
    margins : ndarray, shape (K,), or None
        With a margin requirement: per point the margin the confirmation measured, the
        certified one where the point is certified, else the dense term's sampled one.
    shortfall : float
        ``sum_p max(0, sigma_req - margins[p])`` (0 without a margin requirement).
    """

    fault_tolerant: bool
    dense: FTTerm
    ft_check: object = None
    margins: np.ndarray | None = None
    shortfall: float = 0.0


def confirm(task, assembly, breakdown=None, settings: FTSettings | None = None, *,
            independent: bool = True) -> Confirmation:
    """Dense confirmation of a design's fault tolerance before it is called a solution.

    The fifth term on ``settings.dense_angles`` frozen angles per joint with
    ``settings.dense_starts`` fallback starts, and in general mode also ft-check's
    :func:`~modarm.faults.ftcheck.check_points` (joint limits on, its default 5 degree grid
    and refinement near failures; reachability only, with its own random starts; each point
    at a tenth of its own tolerance, in pose space, or position space for a position-only
    tolerance box: :func:`_check_groups`)
    followed by its certification (order 1, :mod:`modarm.faults.certify`): a failure found
    between the samples fails the confirmation, and ``dense.extra["certificate"]`` records
    per point whether it is certified or only sampled (``certified``, ``margin``,
    ``verdicts``).

    With a margin requirement ``sigma_req`` (``options.fault_tolerance_margin > 0``) the dense
    term requires it of every sampled failure, and a design is confirmed only when every
    point's certified margin (the dense term's sampled margin where the point is not
    certified) is at least ``sigma_req``: ``margins``, ``shortfall`` and
    ``dense.extra["margin_met"]`` say which. The certification's sigma is computed with the
    task's characteristic length (position rows / L_c), the normalisation of the term.
    """
    st = settings or FTSettings()
    dense = task_ft_penalty(task, assembly, breakdown, st, detail=True,
                            n_angles=st.dense_angles, n_starts=st.dense_starts)
    ok = bool(dense.complete and dense.total == 0.0)
    fc = None
    if independent and task.options.fault_tolerance_mode == "general":
        from modarm.design.penalty import conf_model
        from modarm.faults.certify import attach_certificate
        from modarm.faults.ftcheck import check_points

        model = conf_model(task)
        chain = model.chain(assembly)
        targets = model.problem.targets
        parts = []
        for (space, tp, tr), idx in _check_groups(task, model.problem).items():
            if space is None:
                continue
            # check_points(..., certify=True), with the certificate's sigma in the term's units
            t = targets[idx]
            c = check_points(chain, t, task.options.fault_tolerance, space=space,
                             joint_limits=True, tol_pos=tp, tol_rot=tr)
            parts.append((idx, attach_certificate(chain, t, c, space=space, joint_limits=True,
                                                  Lc=float(task.options.characteristic_length))))
        fc = _joined(parts, len(targets))
        ok = ok and bool(np.all(fc.fault_tolerant))
        dense.extra["certificate"] = {"certified": [bool(v) for v in fc.certified],
                                      "margin": [float(v) for v in fc.margin],
                                      "verdicts": list(fc.verdicts)}
    req = float(dense.margin_required)
    if req <= 0.0:
        return Confirmation(fault_tolerant=ok, dense=dense, ft_check=fc)
    margins = np.asarray(dense.margin, dtype=float).copy()
    if fc is not None:
        certified = np.asarray(fc.certified, dtype=bool)
        margins[certified] = np.asarray(fc.margin, dtype=float)[certified]
    margins = np.where(np.isfinite(margins), margins, -np.inf)
    met = margins >= req
    shortfall = float(np.sum(np.minimum(req - margins[~met], req + st.cap)))
    dense.extra["margin_met"] = [bool(v) for v in met]
    return Confirmation(fault_tolerant=ok and bool(np.all(met)), dense=dense, ft_check=fc,
                        margins=margins, shortfall=shortfall)


def _check_groups(task, problem) -> dict:
    """The points of a task grouped by how ft-check confirms them independently:
    ``{(space, tol_pos, tol_rot): indices}``, each tolerance a tenth of the point's own (as the
    fifth term's IK). A spherical tolerance is checked in pose space; a tolerance box that
    constrains position only in position space (at its aim, so more strictly than the box);
    any other box in pose space at its aim with the task-wide tolerances (stricter still);
    a box that constrains rotation only has no ft-check space (``space`` None: confirmed by
    the dense term alone)."""
    tl = problem.tolerances
    o = task.options
    K = problem.targets.shape[0]
    groups: dict = {}
    for k in range(K):
        if tl is None:
            key = ("pose", 0.1 * o.tolerance_position, 0.1 * o.tolerance_angle)
        else:
            tp, tr = 0.1 * float(tl.sph[k, 0]), 0.1 * float(tl.sph[k, 1])
            rows = tuple(int(r) for r in tl.rows[k, :tl.nrows[k]])
            key = (("pose" if len(rows) == 6 else "position" if rows == (0, 1, 2) else None),
                   tp, tr)
        groups.setdefault(key, []).append(k)
    return {key: np.asarray(v, dtype=np.int64) for key, v in groups.items()}


def _joined(parts, K: int):
    """One :class:`~modarm.faults.ftcheck.FaultCheck` of K points from the checks of groups
    of them ``[(indices, FaultCheck)]``; a point in no group (not checkable by ft-check) is
    fault tolerant by the dense term alone and not certified."""
    from dataclasses import replace

    if len(parts) == 1 and len(parts[0][0]) == K:
        return parts[0][1]
    first = parts[0][1] if parts else None
    k = first.failing_joints.shape[1] if first is not None else 1
    ft = np.ones(K, dtype=bool)
    fj = np.full((K, k), -1, dtype=np.int64)
    fa = np.full((K, k), np.nan)
    miss = np.full(K, np.nan)
    cert = np.zeros(K, dtype=bool)
    margin = np.full(K, np.nan)
    verdicts = ["sampled, not certified: a rotation-only tolerance (no ft-check space); "
                "confirmed by the dense term"] * K
    spaces = [None] * K
    for idx, c in parts:
        ft[idx] = c.fault_tolerant
        fj[idx] = c.failing_joints
        fa[idx] = c.failing_angles
        miss[idx] = c.miss
        cert[idx] = c.certified
        margin[idx] = c.margin
        for j, i in enumerate(idx):
            verdicts[i] = c.verdicts[j]
            spaces[i] = c.settings.get("space")
    if first is None:
        from modarm.faults.ftcheck import FaultCheck

        return FaultCheck(ft, fj, fa, miss, {"point_spaces": spaces}, None, cert, margin,
                          tuple(verdicts))
    return replace(first, fault_tolerant=ft, failing_joints=fj, failing_angles=fa, miss=miss,
                   settings={**first.settings, "point_spaces": spaces}, certified=cert,
                   margin=margin, verdicts=tuple(verdicts))


class FTPenaltyModel:
    """P_conf plus the fifth term, cached by assembly (wraps the task's P_conf model,
    :func:`modarm.design.penalty.conf_model`: paper assemblies or module DB chains).

    ``P = P_conf + P_ft`` with P_ft on the search grid (``settings.n_angles``); computed only
    when P_conf itself is complete (an early-stopped P_conf is already a bound). When that sum
    is zero, the design is confirmed (:func:`confirm`) before zero is returned: a dense miss
    replaces P_ft by the dense term, an ft-check miss by ``tolerance_position``, a margin
    below the required one (certified, or sampled where not certified) by the margins'
    shortfall (so a design is a solution exactly when the dense checks agree). The margin
    requirement is the task's ``options.fault_tolerance_margin``.

    Same interface as :class:`PenaltyModel` (``__call__(assembly, bound)``, ``breakdown``,
    ``evaluations``, ``_cache``, ``_bounds``, ``chain``, ``compiled``); :meth:`ft_term` gives
    the fifth term's breakdown of an evaluated assembly.
    """

    def __init__(self, task, settings=None, ft_settings: FTSettings | None = None,
                 confirm_solutions: bool = True):
        from modarm.design.penalty import Settings, conf_model

        o = task.options
        if o.fault_tolerance < 1:
            raise RequestError(f"{task.source}: FTPenaltyModel needs options.fault_tolerance >= 1")
        check_mode(o.fault_tolerance_mode)
        self.task = task
        self.base = conf_model(task, settings or Settings())
        self.settings = self.base.settings
        self.problem = self.base.problem
        self.ft_settings = ft_settings or FTSettings()
        self.confirm_solutions = confirm_solutions
        self.order = int(o.fault_tolerance)
        self.mode = o.fault_tolerance_mode
        self.margin = float(o.fault_tolerance_margin)
        self._cache: dict = {}
        self._bounds: dict = {}
        self._ft: dict = {}
        self._confirmed: dict = {}
        self._compiled: dict = {}

    @property
    def evaluations(self) -> int:
        return self.base.evaluations

    def chain(self, assembly) -> DHChain:
        return self.base.chain(assembly)

    def compiled(self, assembly):
        if assembly not in self._compiled:
            self._compiled[assembly] = self.base.compiled(assembly)
        return self._compiled[assembly]

    def _full(self, assembly, bound: float):
        """(P_conf + P_ft or a lower bound >= ``bound``, its Breakdown or None if stopped
        early): the ``evaluate`` of :func:`~modarm.design.penalty.memo_bounded`."""
        from dataclasses import replace as dc_replace

        b = self.base
        if assembly in b._cache:  # only the fifth term is (re)computed: still an evaluation
            bd = b._cache[assembly]
            done = True
            total = bd.total
            b.evaluations += 1
        else:
            total = b(assembly, bound)
            done = assembly in b._cache
            bd = b._cache.get(assembly)
        if not done:
            return total, None
        chain, anchors = self.compiled(assembly)
        if self.order >= chain.n:
            tot = total + self.ft_settings.cap * self.problem.targets.shape[0]
            return tot, dc_replace(bd, total=tot)
        ft = ft_penalty(chain, anchors, self.problem, bd.q, breakdown_reached(bd), self.order,
                        self.mode, self.ft_settings, bound=bound - total, detail=False,
                        body=self._body(assembly, chain, anchors), margin=self.margin)
        tot = total + ft.total
        if not ft.complete:
            return tot, None
        if tot == 0.0 and self.confirm_solutions:
            c = confirm(self.task, assembly, bd, self.ft_settings)
            self._confirmed[assembly] = c
            ft = c.dense
            if not c.fault_tolerant:
                if ft.total > 0.0:
                    tot = ft.total
                elif c.ft_check is not None and not np.all(c.ft_check.fault_tolerant):
                    tot = float(self.task.options.tolerance_position)
                elif c.shortfall > 0.0:
                    tot = c.shortfall  # only the certified margins fall short
                else:
                    tot = float(self.task.options.tolerance_position)
        self._ft[assembly] = ft
        return tot, dc_replace(bd, total=tot)

    def __call__(self, assembly, bound: float = math.inf) -> float:
        return memo_bounded(self, assembly, bound, self._full)

    def breakdown(self, assembly):
        """The :class:`~modarm.design.penalty.Breakdown` with ``total`` = P_conf + P_ft."""
        if assembly not in self._cache:
            _, self._cache[assembly] = self._full(assembly, math.inf)
        return self._cache[assembly]

    def ft_term(self, assembly, detail: bool = True) -> FTTerm:
        """The fifth term of an assembly with margins (the dense one for a confirmed design)."""
        c = self._confirmed.get(assembly)
        if c is not None:
            return c.dense
        bd = self.breakdown(assembly)
        chain, anchors = self.compiled(assembly)
        return ft_penalty(chain, anchors, self.problem, bd.q, breakdown_reached(bd),
                          self.order, self.mode, self.ft_settings, detail=detail,
                          body=self._body(assembly, chain, anchors), margin=self.margin)

    def _body(self, assembly, chain, anchors):
        """The assembly's physical side (the P_conf model's, built once per assembly)."""
        return self.base.body(assembly, chain, anchors)
