"""Geometry: rotations from the task file's angles, oriented boxes and segment-box distances.

``modarm.geometry.rotations`` is plain NumPy. The box functions (``modarm.geometry.boxes``)
run numba kernels; they are re-exported here lazily so that ``import modarm.geometry`` (done
by the task model) does not import numba.
"""

from __future__ import annotations

from modarm.geometry.rotations import inv_transform, pose_matrix, rot_xyz, rotation_error

_BOX_NAMES = (
    "TOUCH_RTOL",
    "box_signed_distance",
    "segment_box_distance",
    "segment_box_penetration",
    "skeleton_penetration",
    "skeleton_penetration_breakdown",
    "boxes_from_task",
)

__all__ = [
    "TOUCH_RTOL",
    "box_signed_distance",
    "boxes_from_task",
    "inv_transform",
    "pose_matrix",
    "rot_xyz",
    "rotation_error",
    "segment_box_distance",
    "segment_box_penetration",
    "skeleton_penetration",
    "skeleton_penetration_breakdown",
]


def __getattr__(name: str):
    if name in _BOX_NAMES:
        from modarm.geometry import boxes

        return getattr(boxes, name)
    raise AttributeError(f"module 'modarm.geometry' has no attribute {name!r}")
