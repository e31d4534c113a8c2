"""The paper's task-file format (Paredis & Khosla, Fig. 4): reader and writer.

The file is a sequence of whitespace-separated numbers; ``#`` starts a comment that runs to
the end of the line (the dashed rule lines ``#-----`` are comments too) and blank lines are
ignored. Every count and scalar stands alone on its line; every module, point and obstacle
is one line. In order:

=====================  ==========================================================
dof                    number of degrees of freedom (integer >= 1)
dims                   number of dimensions, 2 or 3
orientations           number R of relative orientations (k * 360/R degrees)
link modules           count, then rows ``number length``
joint modules          count, then rows ``number type l1 d l2 th_min th_max``
wrist modules          count, then rows ``number l1 l2 min1 max1 min2 max2 min3 max3``
mi_min                 minimum measure of isotropy, in [0, 1]
task points            count, then rows ``x y z Xrot Yrot Zrot`` (2-D: ``x y heading``)
obstacles              count, then rows ``x y z Xrot Yrot Zrot xdim ydim zdim``
                       (2-D: ``x y rot xdim ydim``)
=====================  ==========================================================

Angles are in degrees. In 2-D a task point is stored in the 3-D model as position
``(x, y, 0)`` and rotation ``(0, 0, heading)``, and an obstacle as a rectangle: centre
``(x, y, 0)``, rotation ``(0, 0, rot)`` and size ``(xdim, ydim, 0)`` -- its z size is
**0**, so 2-D consumers must treat boxes as rectangles in the plane.

The format has no options, so a file read from it gets ``TaskOptions()``: the defaults of
DESIGN.md with ``first_joint_vertical = True`` (the paper's rule that the first joint module
is of type 0 or 1, which Eq. 6 counts with).
"""

from __future__ import annotations

import os
import re

from modarm._io import write_text_atomic
from modarm.errors import RequestError, TaskFileError
from modarm.task import validate as v
from modarm.task.model import (
    Box,
    Catalog,
    JointModule,
    LinkModule,
    Task,
    TaskOptions,
    TaskPoint,
    WristModule,
)
from modarm.task.validate import Where

#: Characters separating tokens on a line (ASCII whitespace only: anything else is garbage).
_SPLIT_RE = re.compile(r"[ \t\r\f\v]+")


class _Rows:
    """The data lines of a file: ``(line number, tokens)`` with comments removed."""

    def __init__(self, text: str, file: str):
        self.file = file
        lines = text.split("\n")
        if lines and lines[-1] == "":
            lines.pop()
        self.n_lines = len(lines)
        self.rows: list[tuple[int, list[str]]] = []
        for number, line in enumerate(lines, start=1):
            data = line.split("#", 1)[0].strip(" \t\r\f\v")
            if data:
                self.rows.append((number, _SPLIT_RE.split(data)))
        self.pos = 0
        # the section just read, for hints about wrong counts
        self.last: tuple[str, int, int, int] | None = None  # kind, width, count, count line

    def _take(self, expected: str) -> tuple[int, list[str]]:
        if self.pos >= len(self.rows):
            raise TaskFileError(self.file, self.n_lines, expected, "end of file")
        row = self.rows[self.pos]
        self.pos += 1
        return row

    def scalar(self, what: str) -> tuple[str, Where]:
        """The next data line, which must hold exactly one token."""
        line, tokens = self._take(what)
        where = Where(self.file, line)
        if len(tokens) != 1:
            got = _n_numbers(tokens)
            if self.last is not None and len(tokens) == self.last[1]:
                kind, _, count, count_line = self.last
                got += (f": more {kind} rows than the count {count} on line {count_line}")
            where.fail(None, f"{what} alone on its line", got)
        return tokens[0], where

    def table(self, kind: str, columns: tuple[str, ...], what_count: str
              ) -> list[tuple[list[str], Where]]:
        """A count line followed by that many rows of ``len(columns)`` tokens."""
        token, where = self.scalar(what_count)
        count = v.parse_int(token, where, what_count)
        v.check_count(count, where, what_count, most=v.MAX_ROWS.get(kind))
        rows = []
        for _ in range(count):
            article = "an" if kind[0] in "aeiou" else "a"
            expected = f"{article} {kind} row: {len(columns)} numbers ({' '.join(columns)})"
            line, tokens = self._take(expected)
            row_where = Where(self.file, line)
            if len(tokens) != len(columns):
                got = _n_numbers(tokens)
                if len(tokens) == 1:
                    got += f" (fewer {kind} rows than the count {count} on line {where.line}?)"
                row_where.fail(None, expected, got)
            rows.append((tokens, row_where))
        self.last = (kind, len(columns), count, where.line)
        return rows

    def end(self, after: str) -> None:
        """No data may follow the last section."""
        if self.pos < len(self.rows):
            line, tokens = self.rows[self.pos]
            got = f"more data {show_tokens(tokens)}"
            if self.last is not None and len(tokens) == self.last[1]:
                kind, _, count, count_line = self.last
                got += f": more {kind} rows than the count {count} on line {count_line}"
            raise TaskFileError(self.file, line, f"end of file after {after}", got)


def show_tokens(tokens: list[str]) -> str:
    """Tokens as a short quoted string for messages."""
    return v.show(" ".join(tokens))


def _n_numbers(tokens: list[str]) -> str:
    return f"{len(tokens)} number{'' if len(tokens) == 1 else 's'} {show_tokens(tokens)}"


def _floats(tokens: list[str], names: tuple[str, ...], where: Where, kind: str) -> list[float]:
    return [v.parse_float(t, where, f"{kind} {n}") for t, n in zip(tokens, names)]


def parse_paper(text: str, source: str = "<string>") -> Task:
    """Parse the text of a paper-format task file (Fig. 4) into a validated Task.

    Parameters
    ----------
    text : str
        The file's content.
    source : str
        File name for messages and ``Task.source``.

    Raises
    ------
    TaskFileError
        For any malformed or invalid content, with the line it is on.
    """
    text = text.removeprefix("\ufeff")  # a UTF-8 byte order mark is harmless
    if not text.strip():
        raise TaskFileError(source, None, "a task file", "an empty file")
    rows = _Rows(text, source)
    if not rows.rows:
        raise TaskFileError(source, None, "a task file", "only comments and blank lines")

    token, where = rows.scalar("number of degrees of freedom")
    dof = v.parse_int(token, where, "number of degrees of freedom")
    v.check_dof(dof, where)
    token, where = rows.scalar("number of dimensions")
    dims = v.parse_int(token, where, "number of dimensions")
    v.check_dims(dims, where)
    token, where = rows.scalar("number of relative orientations")
    orientations = v.parse_int(token, where, "number of relative orientations")
    v.check_orientations(orientations, where)

    links = []
    for tokens, where in rows.table("link", ("number", "length"), "number of link modules"):
        link = LinkModule(v.parse_int(tokens[0], where, "link number"),
                          v.parse_float(tokens[1], where, "link length"))
        v.check_link(link, where)
        links.append((link, where))
    v.check_unique(((m.number, w) for m, w in links), "link")

    joints = []
    columns = ("number", "type", "l1", "d", "l2", "th_min", "th_max")
    for tokens, where in rows.table("joint", columns, "number of joint modules"):
        number = v.parse_int(tokens[0], where, "joint number")
        jtype = v.parse_int(tokens[1], where, "joint type")
        l1, d, l2, lo, hi = _floats(tokens[2:], columns[2:], where, "joint")
        joint = JointModule(number, jtype, l1, d, l2, lo, hi)
        v.check_joint(joint, where)
        joints.append((joint, where))
    v.check_unique(((m.number, w) for m, w in joints), "joint")

    wrists = []
    columns = ("number", "l1", "l2", "min1", "max1", "min2", "max2", "min3", "max3")
    for tokens, where in rows.table("wrist", columns, "number of wrist modules"):
        number = v.parse_int(tokens[0], where, "wrist number")
        l1, l2, a, b, c, d, e, f = _floats(tokens[1:], columns[1:], where, "wrist")
        wrist = WristModule(number, l1, l2, ((a, b), (c, d), (e, f)))
        v.check_wrist(wrist, where)
        wrists.append((wrist, where))
    v.check_unique(((m.number, w) for m, w in wrists), "wrist")

    token, where = rows.scalar("mi_min (minimum measure of isotropy)")
    mi_min = v.parse_float(token, where, "mi_min (minimum measure of isotropy)")
    v.check_mi_min(mi_min, where)

    points = []
    columns = ("x", "y", "z", "Xrot", "Yrot", "Zrot") if dims == 3 else ("x", "y", "heading")
    for tokens, where in rows.table("task point", columns, "number of task points"):
        values = _floats(tokens, columns, where, "task point")
        if dims == 3:
            point = TaskPoint(tuple(values[:3]), tuple(values[3:]))
        else:
            point = TaskPoint((values[0], values[1], 0.0), (0.0, 0.0, values[2]))
        v.check_point(point, dims, where)
        points.append(point)

    obstacles = []
    columns = (("x", "y", "z", "Xrot", "Yrot", "Zrot", "xdim", "ydim", "zdim") if dims == 3
               else ("x", "y", "rot", "xdim", "ydim"))
    for tokens, where in rows.table("obstacle", columns, "number of obstacles"):
        values = _floats(tokens, columns, where, "obstacle")
        if dims == 3:
            box = Box(tuple(values[:3]), tuple(values[3:6]), tuple(values[6:]))
        else:
            box = Box((values[0], values[1], 0.0), (0.0, 0.0, values[2]),
                      (values[3], values[4], 0.0))
        v.check_box(box, dims, where)
        obstacles.append(box)
    rows.end("the obstacles")

    catalog = Catalog(orientations, tuple(m for m, _ in links), tuple(m for m, _ in joints),
                      tuple(m for m, _ in wrists))
    task = Task(dof=dof, dims=dims, catalog=catalog, mi_min=mi_min, points=tuple(points),
                obstacles=tuple(obstacles), options=TaskOptions(first_joint_vertical=True),
                source=source)
    v.check_scale(task, Where(source))  # the default options against the task's size
    return task


def read_paper(path: str | os.PathLike) -> Task:
    """Read a paper-format task file (Fig. 4); see :func:`parse_paper`."""
    file = os.fspath(path)
    return parse_paper(v.read_text(file), file)


# --------------------------------------------------------------------------- writer

def _num(x: float) -> str:
    """A float written so that it reads back exactly (repr)."""
    return repr(float(x))


def _line(value: str, comment: str, width: int = 11) -> str:
    return f"{value.ljust(width)}# {comment}"


def _table(rows: list[list[str]]) -> list[str]:
    if not rows:
        return []
    widths = [max(6, *(len(r[k]) for r in rows)) for k in range(len(rows[0]))]
    return [" ".join(c.ljust(w) for c, w in zip(r, widths)).rstrip() for r in rows]


def format_paper(task: Task, *, lossy: bool = False) -> str:
    """The paper-format text of a task, in the layout of Fig. 4 with its comments.

    Floats are written with ``repr`` so that :func:`parse_paper` gives back an equal Task.

    Parameters
    ----------
    task : Task
    lossy : bool
        The format carries no options; a task whose options differ from the paper's
        (``TaskOptions()``) raises :class:`~modarm.errors.RequestError` unless ``lossy``.
    """
    v.validate_task(task)
    if task.options != TaskOptions(first_joint_vertical=True) and not lossy:
        raise RequestError("the paper's task format cannot carry non-default options; "
                           "write TOML instead (or pass lossy=True)")
    cat = task.catalog
    out = [_line(str(task.dof), "number of degrees of freedom"),
           _line(str(task.dims), "number of dimensions"), "",
           _line(str(cat.orientations), "number of relative orientations"),
           _line(str(len(cat.links)), "number of link modules"), "",
           "#number    |length", "#-----"]
    out += _table([[str(m.number), _num(m.length)] for m in cat.links])
    out += ["", _line(str(len(cat.joints)), "number of joint modules"),
            "#number|type |l1 |d |l2 |th_min |th_max", "#-----"]
    out += _table([[str(m.number), str(m.type), _num(m.l1), _num(m.d), _num(m.l2),
                    _num(m.th_min_deg), _num(m.th_max_deg)] for m in cat.joints])
    out += ["", _line(str(len(cat.wrists)), "number of wrist modules"),
            "#number|l1 |l2 |min1 |max1 |min2 |max2 |min3 |max3", "#-----"]
    out += _table([[str(m.number), _num(m.l1), _num(m.l2)]
                   + [_num(x) for pair in m.limits_deg for x in pair] for m in cat.wrists])
    out += ["", _line(_num(task.mi_min), "mi_min: min measure of isotropy."),
            _line(str(len(task.points)), "num_points: number of points")]
    if task.dims == 3:
        out += ["#xpos      |ypos      |zpos |Xrot |Yrot |Zrot", "#-----"]
        out += _table([[_num(x) for x in p.position + p.rotation_deg] for p in task.points])
    else:
        out += ["#xpos      |ypos      |heading", "#-----"]
        out += _table([[_num(p.position[0]), _num(p.position[1]), _num(p.rotation_deg[2])]
                       for p in task.points])
    out += ["", _line(str(len(task.obstacles)), "num_obst: number of obstacles.")]
    if task.dims == 3:
        out += ["#xpos |ypos |zpos |Xrot |Yrot |Zrot |xdim |ydim |zdim", "#-----"]
        out += _table([[_num(x) for x in b.center + b.rotation_deg + b.size]
                       for b in task.obstacles])
    else:
        out += ["#xpos |ypos |rot |xdim |ydim", "#-----"]
        out += _table([[_num(b.center[0]), _num(b.center[1]), _num(b.rotation_deg[2]),
                        _num(b.size[0]), _num(b.size[1])] for b in task.obstacles])
    return "\n".join(out) + "\n"


def write_paper(task: Task, path: str | os.PathLike, *, lossy: bool = False) -> None:
    """Write a task in the paper's format (Fig. 4 layout); see :func:`format_paper`."""
    write_text_atomic(path, format_paper(task, lossy=lossy))
