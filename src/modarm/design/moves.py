"""Neighbour moves and random starts on assemblies (paper Sec. 2.2), respecting the rules.

An assembly for a task has ``task.dof - 3 + 1`` rows (one joint module per row, the last row a
3-DOF wrist; DESIGN.md, paper Sec. 2.1); with ``options.first_joint_vertical`` the first joint
module is of type 0 or 1. A move changes exactly one of: one row's link module, one row's
relative orientation, or one row's joint module (for the last row: its wrist module, when the
catalog has more than one). Link and orientation changes are half the time a step to the
neighbouring value (links ordered by length, orientations cyclically) and otherwise uniform
over the other values, so that the search can both fine-tune and jump.

**DOF growth** (fault tolerant design, paper Secs. 4-5: two redundant DOFs per order of
general-purpose fault tolerance, one for task-specific): with ``max_rows > rows`` an assembly
may have ``rows..max_rows`` rows (DOF ``task.dof..max_dof``), and a move is, with probability
``p_resize``, the insertion of a random joint row before a random row or the removal of a
random non-wrist row (a first row whose joint may not come first after a removal gets a random
allowed one). With ``max_rows == rows`` (the default) nothing changes: the same seed gives the
same moves as without the option.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from modarm.assembly import Assembly, Row
from modarm.errors import RequestError


@dataclass(frozen=True)
class MoveSpace:
    """The choices a task allows per row.

    Attributes
    ----------
    rows : int
        Rows of every assembly.
    links : tuple of int
        Link module numbers, ordered by length.
    orientations : int
        R.
    joints : tuple of tuple of int
        Allowed joint (or, last row, wrist) module numbers per row (of a ``rows``-row
        assembly: first, middle ones, wrist).
    max_rows : int
        Most rows an assembly may grow to (0: ``rows``, no growth).
    p_resize : float
        Probability that a move inserts or removes a row (when growth is allowed).
    """

    rows: int
    links: tuple[int, ...]
    orientations: int
    joints: tuple[tuple[int, ...], ...]
    max_rows: int = 0
    p_resize: float = 0.15

    @classmethod
    def for_task(cls, task, max_dof: int | None = None) -> MoveSpace:
        """The moves a task allows; ``max_dof`` (>= ``task.dof``) lets the DOF grow."""
        cat = task.catalog
        if task.dims != 3 or not cat.wrists:
            raise RequestError(f"{task.source}: design search needs a 3-D task with a wrist module")
        nrows = task.dof - 3 + 1
        if nrows < 1:
            raise RequestError(f"{task.source}: a design with a 3-DOF wrist needs dof >= 3, "
                               f"got {task.dof}")
        if not cat.links:
            raise RequestError(f"{task.source}: the catalog has no link modules")
        links = tuple(m.number for m in sorted(cat.links, key=lambda m: (m.length, m.number)))
        all_joints = tuple(m.number for m in cat.joints)
        first = all_joints
        if task.options.first_joint_vertical:
            first = tuple(m.number for m in cat.joints if m.type in (0, 1))
        wrists = tuple(m.number for m in cat.wrists)
        joints = []
        for i in range(nrows):
            if i == nrows - 1:
                joints.append(wrists)
            elif i == 0:
                joints.append(first)
            else:
                joints.append(all_joints)
        for i, js in enumerate(joints):
            if not js:
                raise RequestError(f"{task.source}: no joint module allowed in row {i + 1} "
                                   "(the first joint must be of type 0 or 1)")
        max_rows = 0
        if max_dof is not None and int(max_dof) != task.dof:
            if int(max_dof) < task.dof:
                raise RequestError(f"--max-dof: expected at least the task's dof {task.dof}, "
                                   f"got {max_dof}")
            max_rows = int(max_dof) - 3 + 1
            if nrows == 1:  # a wrist alone: the grown rows need joint modules of their own
                joints = [first] + joints
        return cls(rows=nrows, links=links, orientations=int(cat.orientations),
                   joints=tuple(joints), max_rows=max_rows)

    @property
    def grows(self) -> bool:
        """Assemblies may have more than ``rows`` rows."""
        return self.max_rows > self.rows

    def _row_joints(self, i: int, nrows: int) -> tuple[int, ...]:
        """Allowed joints of row ``i`` of an ``nrows``-row assembly."""
        if i == nrows - 1:
            return self.joints[-1]
        if i == 0:
            return self.joints[0]
        return self.joints[1] if len(self.joints) > 2 else self.joints[0]

    def _at(self, nrows: int) -> MoveSpace:
        """The fixed-size move space of ``nrows``-row assemblies."""
        if nrows == self.rows and not self.grows:
            return self
        return MoveSpace(rows=nrows, links=self.links, orientations=self.orientations,
                         joints=tuple(self._row_joints(i, nrows) for i in range(nrows)))

    def _random_row(self, i: int, nrows: int, rng) -> Row:
        js = self._row_joints(i, nrows)
        return Row(self.links[int(rng.integers(len(self.links)))],
                   int(rng.integers(self.orientations)), js[int(rng.integers(len(js)))],
                   i == nrows - 1)

    def random(self, rng: np.random.Generator) -> Assembly:
        """A uniformly random valid assembly (row count uniform in ``rows..max_rows``)."""
        if self.grows:
            nrows = int(rng.integers(self.rows, self.max_rows + 1))
            return Assembly(tuple(self._random_row(i, nrows, rng) for i in range(nrows)))
        rows = []
        for i in range(self.rows):
            link = self.links[int(rng.integers(len(self.links)))]
            orient = int(rng.integers(self.orientations))
            js = self.joints[i]
            joint = js[int(rng.integers(len(js)))]
            rows.append(Row(link, orient, joint, i == self.rows - 1))
        return Assembly(tuple(rows))

    def _fields(self):
        out = []
        for i in range(self.rows):
            if len(self.links) > 1:
                out.append((i, "link"))
            if self.orientations > 1:
                out.append((i, "orientation"))
            if len(self.joints[i]) > 1:
                out.append((i, "joint"))
        return out

    def neighbour(self, a: Assembly, rng: np.random.Generator) -> Assembly:
        """An assembly differing from ``a`` in exactly one field of one row (or, when the DOF
        may grow, with probability ``p_resize`` one row more or less)."""
        if self.grows:
            if rng.random() < self.p_resize:
                return self._resize(a, rng)
            return self._at(len(a.rows)).neighbour(a, rng)
        fields = self._fields()
        if not fields:
            return a
        i, name = fields[int(rng.integers(len(fields)))]
        row = a.rows[i]
        if name == "link":
            idx = self.links.index(row.link)
            value = _other(self.links, idx, rng, cyclic=False)
        elif name == "orientation":
            value = _other(tuple(range(self.orientations)), row.orientation, rng, cyclic=True)
        else:
            js = self.joints[i]
            value = js[(js.index(row.joint) + 1 + int(rng.integers(len(js) - 1))) % len(js)]
        return a.replace_row(i, **{name: value})

    def _resize(self, a: Assembly, rng: np.random.Generator) -> Assembly:
        nrows = len(a.rows)
        grow = nrows < self.max_rows and (nrows <= self.rows or rng.random() < 0.5)
        rows = list(a.rows)
        if grow:
            i = int(rng.integers(nrows))  # insert before row i (the wrist stays last)
            rows.insert(i, self._random_row(i, nrows + 1, rng))
            if i == 0 and rows[1].joint not in self._row_joints(1, nrows + 1):
                rows[1] = self._random_row(1, nrows + 1, rng)
        else:
            i = int(rng.integers(nrows - 1))
            del rows[i]
            if i == 0 and len(rows) > 1 and rows[0].joint not in self.joints[0]:
                js = self.joints[0]
                r0 = rows[0]
                rows[0] = Row(r0.link, r0.orientation, js[int(rng.integers(len(js)))], False)
        return Assembly(tuple(rows))

    def neighbours(self, a: Assembly) -> list[Assembly]:
        """Every assembly one move away (for tests and exhaustive local checks; one-field
        moves only)."""
        if self.grows:
            return self._at(len(a.rows)).neighbours(a)
        out = []
        for i, name in self._fields():
            row = a.rows[i]
            if name == "link":
                values = [v for v in self.links if v != row.link]
            elif name == "orientation":
                values = [v for v in range(self.orientations) if v != row.orientation]
            else:
                values = [v for v in self.joints[i] if v != row.joint]
            out += [a.replace_row(i, **{name: v}) for v in values]
        return out


def _other(values: tuple, idx: int, rng: np.random.Generator, *, cyclic: bool):
    """A value other than ``values[idx]``: half the time a neighbouring one, else uniform."""
    n = len(values)
    if rng.random() < 0.5:
        step = 1 if rng.random() < 0.5 else -1
        j = idx + step
        if cyclic:
            j %= n
        elif j < 0 or j >= n:
            j = idx - step
        return values[j]
    return values[(idx + 1 + int(rng.integers(n - 1))) % n]
