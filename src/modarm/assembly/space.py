"""Size of the assembly configuration space (paper Eqs. 1 and 6)."""

from __future__ import annotations

import math
from dataclasses import dataclass


def eq1_configurations(n_modules: int, n_orientations: int) -> int:
    """Paper Eq. 1: ``Num = sum_{i=1..N} R^(i-1) N! / (N-i)!``.

    The number of configurations of up to N distinct modules (each used at most once) with
    R relative orientations between consecutive modules, as counted for a lookup table.
    """
    N, R = int(n_modules), int(n_orientations)
    return sum(R ** (i - 1) * math.perm(N, i) for i in range(1, N + 1))


@dataclass(frozen=True)
class SpaceSize:
    """The factors of Eq. 6 and their product."""

    total: int
    rows: int
    joints: int
    links: int
    joint_modules: int
    first_joint_choices: int
    wrists: int
    orientations: int

    def formula(self) -> str:
        j = self.joints
        parts = [f"{self.links}^{self.rows} (links)"]
        if j > 1:
            parts.append(f"{self.joint_modules}^{j - 1} (joints)")
        if j >= 1:
            parts.append(f"{self.first_joint_choices} (first joint)")
        parts.append(f"{self.wrists} (wrists)")
        parts.append(f"{self.orientations}^{self.rows} (relative orientations)")
        return " * ".join(parts)


def eq6_configurations(task) -> SpaceSize:
    """Paper Eq. 6: the number of assemblies of the task's DOF from its catalog.

    An n-DOF arm ending in a 3-axis wrist has n - 3 joint modules, n - 2 links and n - 2
    relative orientations; with the paper's rule the first joint is of type 0 or 1:
    ``links^(n-2) joints^(n-4) (joints of type 0 or 1) wrists R^(n-2)``
    (16^5 4^3 2 1 8^5 = 4,398,046,511,104 for Fig. 4). Planar (2-D) tasks have no wrist:
    n joint modules and n links.
    """
    cat = task.catalog
    if task.dims == 3:
        joints = task.dof - 3
        wrists = len(cat.wrists)
    else:
        joints = task.dof
        wrists = 1  # no wrist: a factor of one
    rows = joints + (1 if task.dims == 3 else 0)
    n_j = len(cat.joints)
    first = (sum(1 for m in cat.joints if m.type in (0, 1))
             if task.options.first_joint_vertical else n_j)
    if joints < 0:
        total = 0
    elif joints == 0:
        total = len(cat.links) ** rows * wrists * cat.orientations ** rows
    else:
        total = (len(cat.links) ** rows * n_j ** (joints - 1) * first * wrists
                 * cat.orientations ** rows)
    return SpaceSize(total, rows, joints, len(cat.links), n_j, first, wrists, cat.orientations)
