"""General-purpose fault tolerance (paper Secs. 3-4): k-RODs, the fault tolerant workspace,
planar closed forms and the spatial design templates.

Importing :mod:`modarm.faults` imports nothing heavy; the names below load their module on
first use.

- :func:`load_robot` ``(spec) -> DHChain``: ``planar:1,1,1,1``, ``template:5dof?a=0.3&b=0.2``,
  ``template:8dof``, or a ``modarm.robot/1`` / ``modarm.design/1`` file.
- :func:`lock_joints` ``(chain, joints, angles)``, :func:`rod_jacobian`, :func:`fault_sets`,
  :func:`frozen_angle_grid`: k-reduced order derivatives.
- :func:`check_points` ``(chain, targets, order=1, *, space=None, joint_limits=False, ...)
  -> FaultCheck``: k-fault tolerance of points/poses, with the failing (joints, angles).
- :func:`ftws_grid` ``(chain, order=1, *, plane="xz", grid=101, ...) -> FTWSGrid``: a
  classified cross-section, its traced boundary and margins; :func:`critical_values`;
  :func:`ray_boundary` (the boundary along rays by bisection, for FTWS without holes).
- :func:`ftws_radii`, :func:`ftws_annulus`, :func:`pose_wrist_radii`, :func:`in_pose_ftws`,
  :func:`critical_radii`: planar closed forms (Secs. 4.2-4.4).
- :func:`template_5dof`, :func:`template_8dof`, :func:`in_table3_ftws`,
  :func:`template_scale`, :func:`dextrous_monte_carlo`: Sec. 4.5 templates.
"""

from __future__ import annotations

_WHERE = {
    "load_robot": "robots", "planar_chain": "robots", "template_5dof": "robots",
    "template_8dof": "robots", "robot_space_default": "robots", "is_planar": "robots",
    "lock_joints": "rod", "rod_jacobian": "rod", "fault_sets": "rod",
    "frozen_angle_grid": "rod", "check_order": "rod",
    "FaultCheck": "workspace", "FTWSGrid": "workspace", "check_points": "workspace",
    "ftws_grid": "workspace", "critical_values": "workspace", "trace_boundary": "workspace",
    "ray_boundary": "workspace", "targets_4x4": "workspace",
    "ftws_radii": "planar", "ftws_annulus": "planar", "rod_radii": "planar",
    "pose_wrist_radii": "planar", "in_pose_ftws": "planar", "critical_radii": "planar",
    "annulus": "planar",
    "in_table3_ftws": "templates", "table3_scale": "templates", "template_scale": "templates",
    "dextrous_monte_carlo": "templates", "table3_boundary_distance": "templates",
    "wrist_pitch_straight_residual": "templates",
}

__all__ = list(_WHERE)


def __getattr__(name):
    if name in _WHERE:
        import importlib

        return getattr(importlib.import_module(f"modarm.faults.{_WHERE[name]}"), name)
    raise AttributeError(f"module 'modarm.faults' has no attribute {name!r}")
