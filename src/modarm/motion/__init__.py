"""Motion: timed joint trajectories through a design's goal postures (issue 13).

* :mod:`~modarm.motion.robot`: :class:`Skeleton` (D-H chain, skeleton anchors and a bound on
  how far the skeleton moves for a joint move), :func:`skeleton_of` a design in its task;
* :mod:`~modarm.motion.collision`: :class:`Scene`, exact clearance of the skeleton from boxes,
  spheres, cylinders and capsules;
* :mod:`~modarm.motion.trajectory`: :func:`plan_trajectory` (certified straight joint-space
  segments, RRT-connect detours, rest-to-rest quintic timing on the task's time step) and
  :func:`check_trajectory`.

* :mod:`~modarm.motion.bodies`: :class:`BodyChecker`, the sampled checks of a design's bodies
  (obstacles of any kind, meshes included, and self-collision) used when the design counts
  its bodies.
"""

from modarm.motion.collision import Scene
from modarm.motion.robot import Skeleton, skeleton_of
from modarm.motion.trajectory import (
    PathChecker,
    Planner,
    Trajectory,
    TrajectoryError,
    check_trajectory,
    plan_trajectory,
    quintic,
)

__all__ = ["PathChecker", "Planner", "Scene", "Skeleton", "Trajectory", "TrajectoryError",
           "check_trajectory", "plan_trajectory", "quintic", "skeleton_of"]
