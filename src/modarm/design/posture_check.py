"""The physical requirements of an assembly's postures, for ft-check and ftws (issue 14).

A design is checked in its task's world: :class:`PostureCheck` scores full postures of the
assembly against the task's obstacles (with the bodies' volume, or the skeleton with the
task's link radius), self-collision, and the holding torques of the joints still free, the
same terms the design's penalty and its fault tolerance term use
(:func:`modarm.design._ft_kernels.physical_scores`). The fault tolerance checks of
:mod:`modarm.faults` take it as their ``posture_check``: a ROD reaches a target only with a
posture that scores 0.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from modarm._jit import kernel_array
from modarm.errors import RequestError


@dataclass(frozen=True)
class PostureCheck:
    """Scores postures of one assembly in its task (picklable, for worker processes).

    Attributes
    ----------
    model : KernelModel
        The fault-free chain's kernel model (nothing locked).
    problem : PenaltyProblem
        The design kernels' problem of the assembly: skeleton, boxes, body model, loads.
    what : str
        What is checked, for reports ("obstacles (bodies), self-collision, torques").
    """

    model: object
    problem: object
    what: str

    @property
    def n(self) -> int:
        return int(self.model.params.shape[0])

    def __call__(self, locked, q) -> np.ndarray:
        """Scores (R,) of full postures ``q`` (R, n), radians, with the joints ``locked``
        (n,) bool failed: 0 where a posture meets every requirement, else the obstacle and
        self-collision depths plus the torque term (length units)."""
        from modarm.design._ft_kernels import physical_scores

        q = kernel_array(np.asarray(q, dtype=float).reshape(-1, self.n), np.float64)
        out = np.empty(q.shape[0])
        physical_scores(self.model, self.problem, kernel_array(locked, np.bool_), q, out)
        return out


def posture_check(task, assembly) -> PostureCheck:
    """The :class:`PostureCheck` of an assembly (a paper assembly or a module chain) in
    ``task``: its obstacles, link volumes or radius, self-collision and loads."""
    from modarm.design.penalty import conf_model, kernel_problem

    model = conf_model(task)
    chain, anchors = model.compiled(assembly)
    if np.any(chain.locked):
        raise RequestError(f"{task.source}: the assembly's chain has locked joints; the "
                           "physical check needs every joint free")
    body = model.body(assembly, chain, anchors)
    parts = []
    if body is not None and body.collide:
        parts.append("obstacles (module bodies)" if task.uses_module_db
                     else f"obstacles (capsules of radius {model.problem.radius:g})")
    elif model.problem.boxes_T.shape[0]:
        parts.append(f"obstacles (skeleton, radius {model.problem.radius:g})")
    if body is not None and body.collision.pairs.shape[0]:
        parts.append("self-collision")
    if body is not None and body.torque:
        parts.append("holding torques")
    return PostureCheck(chain.kernel_model(), kernel_problem(anchors, model.problem, body),
                        ", ".join(parts) or "nothing (no obstacles, bodies or loads)")
