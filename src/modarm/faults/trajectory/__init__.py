"""Task specific fault tolerance: fault tolerant joint trajectories for a closed path (Sec. 5).

The task is a closed Cartesian path ``p(alpha)``, ``0 <= alpha < 1``, repeated over and over.
A manipulator with one redundant degree of freedom relative to the task (``n = m + 1``) has,
at every path point, a one-dimensional preimage (self-motion), parameterised here by
``beta in T^1``: ``theta = f(p(alpha), beta)`` (the paper's Fig. 10 surface). The preimage
may have several components ("sheets"), each a closed loop in ``T^n``.

A posture at ``alpha_1`` is **acceptable** (Fig. 11) when, for every joint ``j`` frozen at its
angle there, the reduced order derivative (ROD, now non-redundant) can follow the whole
repeating path from that posture without reaching an internal singularity (its smallest
singular value stays above ``sigma_tol``) and without leaving its reach. Acceptable postures
are in particular locally fault tolerant (:mod:`modarm.faults.local`).

A **fault tolerant trajectory** is a continuous periodic ``beta(alpha)`` through acceptable
postures (Fig. 12). We search the ``(alpha, sheet, beta)`` grid with wrap-around in alpha
and beta: from a node one may step to the next alpha column with a bounded beta step
(``window``) provided the joint angles move by at most a step bound (about one grid cell,
:func:`step_threshold`); where consecutive columns are not parameterised alike (the number
of self-motion loops changes at a critical value, or a traced loop after one period) the
moves go to the nearest postures within the bound instead. Either a cycle winding once
around the path is found (the cheapest one through the best-margin start, then smoothed and
re-verified), or the exhaustive search proves, on that grid, that none exists, and says
which joint's failure cuts every path.

Two ways of computing the preimage and the acceptable set:

- the **planar 3R** (any link lengths, planar positions, m = 2) in closed form:
  ``beta`` walks the loop of absolute angles ``phi`` of the last link for which the wrist
  point ``w = p - l3 u(phi)`` is within the 2R reach, ``phi = c + h cos(beta)`` with elbow
  sign ``sign(sin(beta))`` (smooth through the fold where the elbow straightens); each ROD is
  a 2R arm whose reach and Jacobian depend only on the distance to its centre;
- any chain with ``n = m + 1`` numerically: self-motion loops traced by continuation along
  the Jacobian null space (predictor along the null vector, Newton corrector) and sampled
  at equal arc length; RODs tracked along the path by Newton continuation.

Joint limits are not considered (the paper's fault tolerance theory); prismatic joints are
handled by the numerical methods (their values are lengths, not wrapped; their seeds drawn
within their strokes), the planar 3R closed form is revolute-only.

The package, by concept: :mod:`~modarm.faults.trajectory.paths` (reading, checking and
resampling closed paths), :mod:`~modarm.faults.trajectory.planar3r` (the closed forms),
:mod:`~modarm.faults.trajectory.preimage` (the self-motion surface, numerically),
:mod:`~modarm.faults.trajectory.rod_tracking` (following the path after a failure; the
acceptable postures), :mod:`~modarm.faults.trajectory.cycle_search` (the grid search) and
:mod:`~modarm.faults.trajectory.analysis` (the whole analysis) and
:mod:`~modarm.faults.trajectory.order2` (order 2, k = 2 redundant DOFs: the planar 4R,
with its own definition and an independent verification by simulated failure sequences).
Every public name is
importable from ``modarm.faults.trajectory`` as before the split.
"""

from __future__ import annotations

from modarm.faults.trajectory.analysis import (
    TrajectoryResult,
    alternate_trajectory,
    fault_tolerant_trajectory,
)
from modarm.faults.trajectory.common import (
    TWO_PI,
    joint_distance,
    periodic_joints,
    task_fk_jac,
    task_rows,
    task_space,
    wrap,
)
from modarm.faults.trajectory.cycle_search import (
    CycleSearch,
    Edges,
    build_edges,
    find_cycle,
    step_threshold,
)
from modarm.faults.trajectory.order2 import (
    Order2Result,
    Order2TrajectoryResult,
    Order2Verification,
    PlanarLinks,
    fault_tolerant_trajectory_order2,
    planar_links_of,
    verify_order2,
)
from modarm.faults.trajectory.paths import (
    PathFileError,
    check_closed_path,
    read_path_csv,
    resample_closed,
)
from modarm.faults.trajectory.planar3r import (
    Planar3R,
    _sigma_2r_ref,  # noqa: F401 (the tests' reference)
    planar3r_cases,
    planar3r_ik,
    planar3r_of,
    planar3r_preimage,
    planar3r_rod_sigma,
    planar3r_rod_sigma_ref,
)
from modarm.faults.trajectory.preimage import (
    Preimage,
    continuation_preimage,
    min_norm_step,
    newton_project,
    null_vectors,
    resample_loop,
    sigma_min,
    trace_loops,
)
from modarm.faults.trajectory.rod_tracking import (
    Acceptability,
    _rod_sigma_along,  # noqa: F401 (used by the tests)
    acceptability,
    track_rods,
    track_rods_fast,
)

__all__ = [
    "TWO_PI", "Acceptability", "CycleSearch", "Edges", "Order2Result", "Order2TrajectoryResult",
    "Order2Verification", "PathFileError", "Planar3R", "PlanarLinks", "Preimage",
    "TrajectoryResult", "acceptability", "alternate_trajectory", "build_edges",
    "check_closed_path", "continuation_preimage", "fault_tolerant_trajectory",
    "fault_tolerant_trajectory_order2", "find_cycle",
    "joint_distance", "min_norm_step", "newton_project", "null_vectors", "periodic_joints",
    "planar3r_cases", "planar3r_ik", "planar3r_of", "planar3r_preimage", "planar3r_rod_sigma",
    "planar_links_of",
    "planar3r_rod_sigma_ref", "read_path_csv", "resample_closed", "resample_loop", "sigma_min",
    "step_threshold", "task_fk_jac", "task_rows", "task_space", "trace_loops", "track_rods",
    "track_rods_fast", "verify_order2", "wrap",
]
