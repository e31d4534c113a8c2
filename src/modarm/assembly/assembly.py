"""Assemblies of modules, written as the paper's Table 1: rows ``link, orientation, joint``.

Each row is a link module, then the relative orientation k (a rotation of k * 360/R degrees
about the link axis), then a joint module; the last row's joint is the wrist. On the command
line an assembly is ``"10/4/1 14/4/3 3/3/0 12/6/3 14/0/W"`` (``W`` or ``W<n>`` for wrist n).
"""

from __future__ import annotations

import re
from dataclasses import dataclass

from modarm.errors import AssemblyError


@dataclass(frozen=True)
class Row:
    """One row of Table 1: link module number, relative orientation, joint (or wrist) number."""

    link: int
    orientation: int
    joint: int
    is_wrist: bool = False

    def __str__(self) -> str:
        j = ("W" if self.joint == 0 else f"W{self.joint}") if self.is_wrist else str(self.joint)
        return f"{self.link}/{self.orientation}/{j}"


@dataclass(frozen=True)
class Assembly:
    """A modular assembly: a tuple of :class:`Row`, base to tool."""

    rows: tuple[Row, ...]

    def __str__(self) -> str:
        return " ".join(str(r) for r in self.rows)

    def __len__(self) -> int:
        return len(self.rows)

    @property
    def dof(self) -> int:
        """Degrees of freedom: one per joint module, three per wrist."""
        return sum(3 if r.is_wrist else 1 for r in self.rows)

    def to_json(self) -> list[dict]:
        """The ``assembly`` list of a ``modarm.design/1`` file (docs/DESIGN.md):
        ``[{"link", "orientation", "joint"}, ...]``; the wrist row has ``"joint": "wrist"``
        (and ``"wrist": number`` when it is not 0)."""
        out = []
        for row in self.rows:
            item = {"link": row.link, "orientation": row.orientation}
            if row.is_wrist:
                item["joint"] = "wrist"
                if row.joint != 0:
                    item["wrist"] = row.joint
            else:
                item["joint"] = row.joint
            out.append(item)
        return out

    def replace_row(self, index: int, **changes) -> Assembly:
        """A copy with row ``index`` changed (pure)."""
        rows = list(self.rows)
        old = rows[index]
        rows[index] = Row(**{**old.__dict__, **changes})
        return Assembly(tuple(rows))


def _is_int(v) -> bool:
    return isinstance(v, int) and not isinstance(v, bool)


def assembly_from_json(items, source: str = "<list>") -> Assembly:
    """The inverse of :meth:`Assembly.to_json`; a bad item is one AssemblyError line
    ``SOURCE: assembly[i].key: expected ..., got ...``."""
    if not isinstance(items, list) or not items:
        raise AssemblyError(f"{source}: assembly: expected a non-empty list of rows, got "
                            f"{items!r:.40}")
    rows = []
    for i, it in enumerate(items):
        where = f"{source}: assembly[{i}]"
        if not isinstance(it, dict) or not {"link", "orientation", "joint"} <= set(it):
            raise AssemblyError(f"{where}: expected {{link, orientation, joint}}, got "
                                f"{it!r:.60}")
        link, orient, joint = it["link"], it["orientation"], it["joint"]
        for key, v in (("link", link), ("orientation", orient)):
            if not _is_int(v) or v < 0:
                raise AssemblyError(f"{where}.{key}: expected an integer >= 0, got {v!r:.40}")
        if joint == "wrist":
            w = it.get("wrist", 0)
            if not _is_int(w) or w < 0:
                raise AssemblyError(f"{where}.wrist: expected an integer >= 0, got {w!r:.40}")
            rows.append(Row(link, orient, w, True))
        elif _is_int(joint) and joint >= 0:
            rows.append(Row(link, orient, joint, False))
        else:
            raise AssemblyError(f"{where}.joint: expected an integer or 'wrist', got "
                                f"{joint!r:.40}")
    return Assembly(tuple(rows))


_ROW_RE = re.compile(r"^(\d+)/(\d+)/(\d+|[Ww]\d*)$")


def parse_assembly(text: str) -> Assembly:
    """Parse ``"10/4/1 14/4/3 3/3/0 12/6/3 14/0/W"`` into an :class:`Assembly`.

    Rows are separated by white space or commas.
    """
    if not isinstance(text, str) or not text.strip():
        raise AssemblyError("assembly: expected rows like '10/4/1 ... 14/0/W', got nothing")
    rows = []
    for i, token in enumerate(re.split(r"[\s,]+", text.strip()), start=1):
        m = _ROW_RE.match(token)
        if not m:
            raise AssemblyError(
                f"assembly row {i}: expected link/orientation/joint like '10/4/1' or '14/0/W', "
                f"got {token!r}")
        link, orient, joint = m.groups()
        if joint[0] in "Ww":
            rows.append(Row(int(link), int(orient), int(joint[1:] or 0), True))
        else:
            rows.append(Row(int(link), int(orient), int(joint), False))
    return Assembly(tuple(rows))


def validate_assembly(assembly: Assembly, catalog, *, dof: int | None = None,
                      wrist_last: bool = True, first_joint_vertical: bool = False) -> None:
    """Raise :class:`AssemblyError` unless the assembly is valid for the catalog.

    Rules: every module number exists in the catalog; orientations are in ``0..R-1``; only the
    last row may hold a wrist and (``wrist_last``) it must; the DOF equals ``dof`` when given;
    with ``first_joint_vertical`` (the paper's rule, Sec. 2.1) the first joint module is of
    type 0 or 1.
    """
    if not assembly.rows:
        raise AssemblyError("assembly: expected at least one row")
    links = {m.number for m in catalog.links}
    joints = {m.number: m for m in catalog.joints}
    wrists = {m.number for m in catalog.wrists}
    R = catalog.orientations
    last = len(assembly.rows) - 1
    for i, row in enumerate(assembly.rows):
        where = f"assembly row {i + 1} ({row})"
        if row.link not in links:
            raise AssemblyError(f"{where}: no link module number {row.link} in the catalog")
        if not 0 <= row.orientation < R:
            raise AssemblyError(
                f"{where}: expected a relative orientation in 0..{R - 1}, got {row.orientation}")
        if row.is_wrist:
            if i != last:
                raise AssemblyError(f"{where}: a wrist may only be the last module")
            if row.joint not in wrists:
                raise AssemblyError(f"{where}: no wrist module number {row.joint} in the catalog")
        else:
            if row.joint not in joints:
                raise AssemblyError(f"{where}: no joint module number {row.joint} in the catalog")
            if i == last and wrist_last:
                raise AssemblyError(f"{where}: expected the last module to be a wrist (W)")
    if first_joint_vertical:
        first = assembly.rows[0]
        if first.is_wrist or joints[first.joint].type not in (0, 1):
            raise AssemblyError(
                f"assembly row 1 ({first}): the first joint module must be of type 0 or 1 "
                "(the paper's rule, Sec. 2.1)")
    if dof is not None and assembly.dof != dof:
        raise AssemblyError(f"assembly: expected {dof} degrees of freedom, got {assembly.dof}")


def validate_for_task(assembly: Assembly, task) -> None:
    """:func:`validate_assembly` with the task's DOF and rules (3-D tasks end in a wrist)."""
    validate_assembly(assembly, task.catalog, dof=task.dof, wrist_last=task.dims == 3,
                      first_joint_vertical=task.options.first_joint_vertical)
