"""Assemblies of modules (the paper's Table 1), their D-H chains and the search-space size."""

from modarm.assembly.assembly import (
    Assembly,
    Row,
    assembly_from_json,
    parse_assembly,
    validate_assembly,
    validate_for_task,
)
from modarm.assembly.space import eq1_configurations, eq6_configurations
from modarm.assembly.to_dh import (
    joint_limits,
    joint_points,
    module_fk,
    module_ops,
    module_skeleton,
    skeleton_anchors,
    skeleton_from_frames,
    to_dh,
)

__all__ = [
    "Assembly",
    "Row",
    "assembly_from_json",
    "eq1_configurations",
    "eq6_configurations",
    "joint_limits",
    "joint_points",
    "module_fk",
    "module_ops",
    "module_skeleton",
    "parse_assembly",
    "skeleton_anchors",
    "skeleton_from_frames",
    "to_dh",
    "validate_assembly",
    "validate_for_task",
]
