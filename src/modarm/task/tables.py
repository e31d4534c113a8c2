"""CSV tables of numbers: the points of ``modarm ft-check`` and the path of ``modarm trajectory``.

One reader for both, robust to whatever a file holds: every problem is one
:class:`~modarm.errors.TableFileError` (``FILE:LINE: expected ..., got ...``), raised while
reading, before any computation:

- a file of more than :data:`~modarm.limits.MAX_INPUT_BYTES` (or an endless device) is not
  read; binary data (a NUL byte, bytes that are not UTF-8) is named with its line;
- one row per line; cells separated by commas or semicolons (or, on a line with neither,
  by blanks); ``#`` starts a comment; blank lines are skipped; a cell may be quoted;
- a first data line without any number is a header (``x,y,z``) and skipped;
- every row has as many numbers as the first (a ragged row is named), the first one of the
  widths the caller allows;
- every cell is a decimal number (``nan``, ``inf``, ``0x10``, ``1_0`` are not), finite, and
  within :data:`~modarm.limits.MAX_MAGNITUDE`;
- at most :data:`~modarm.limits.MAX_TABLE_ROWS` rows (the row past the limit is named).

:func:`read_path` has the signature and return values of
:func:`modarm.faults.trajectory.read_path_csv` (``error=`` picks the exception class, e.g.
``PathFileError``), so that one can delegate to the other.
"""

from __future__ import annotations

import os
import re
from collections.abc import Collection

import numpy as np

from modarm import limits as L
from modarm._io import InputReadError, read_input
from modarm.errors import TableFileError
from modarm.task import validate as v

_SEP_RE = re.compile(r"[,;]")
_BLANK_RE = re.compile(r"[ \t\r\f\v]+")


def _text(file: str, error: type[TableFileError], what: str) -> str:
    try:
        data = read_input(file, what)
    except InputReadError as exc:
        raise error(file, None, exc.expected, exc.got) from None
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = data.count(b"\n", 0, exc.start) + 1
        raise error(file, line, "UTF-8 text", f"binary data (byte 0x{data[exc.start]:02x})") \
            from None
    nul = text.find("\x00")
    if nul >= 0:
        raise error(file, text.count("\n", 0, nul) + 1, "text", "binary data (a NUL byte)")
    return text.removeprefix("\ufeff")


def _cells(data: str) -> list[str]:
    parts = _SEP_RE.split(data) if _SEP_RE.search(data) else _BLANK_RE.split(data)
    cells = []
    for c in parts:
        c = c.strip(" \t\r\f\v")
        if len(c) >= 2 and c[0] == c[-1] == '"':
            c = c[1:-1].strip()
        cells.append(c)
    return cells


def _is_number(cell: str) -> bool:
    return bool(v._FLOAT_RE.fullmatch(cell)) or bool(v._NONFINITE_RE.fullmatch(cell))


def _shown(cells: list[str]) -> str:
    return v.show(",".join(cells))


def read_table(file: str | os.PathLike, widths: Collection[int], *,
               columns: dict[int, str] | None = None, what: str = "CSV table",
               error: type[TableFileError] = TableFileError,
               max_rows: int = L.MAX_TABLE_ROWS,
               bound: float = L.MAX_MAGNITUDE) -> tuple[np.ndarray, np.ndarray]:
    """Read a table of numbers whose rows all have one of ``widths`` numbers.

    Parameters
    ----------
    file : str or PathLike
    widths : collection of int
        Allowed numbers per row (every row has the first row's).
    columns : dict of int to str, optional
        How to name a width in messages (``{3: "x,y,z"}``).
    what : str
        What the file is, for messages.
    error : subclass of TableFileError
        The exception raised (all problems are of this class).
    max_rows : int
        Most data rows.
    bound : float
        Largest magnitude of a number.

    Returns
    -------
    values : ndarray, shape (P, w)
    lines : ndarray of int, shape (P,)
        The 1-based line of each row.

    Raises
    ------
    TableFileError (or ``error``)
        See the module docstring.
    """
    name = os.fspath(file)
    columns = columns or {}
    allowed = sorted({int(w) for w in widths})

    def described(w: int) -> str:
        names = columns.get(w)
        return f"{w} numbers" + (f" {names}" if names else "")

    text = _text(name, error, what)
    rows: list[list[float]] = []
    lines: list[int] = []
    width: int | None = None
    first = True
    for lineno, line in enumerate(text.split("\n"), start=1):
        data = line.split("#", 1)[0].strip(" \t\r\f\v")
        if not data:
            continue
        cells = _cells(data)
        if first:
            first = False
            if not any(_is_number(c) for c in cells):
                continue  # a header
        if width is None:
            if len(cells) not in allowed:
                want = " or ".join(described(w) for w in allowed)
                raise error(name, lineno, want, f"{len(cells)} fields {_shown(cells)}")
            width = len(cells)
        elif len(cells) != width:
            raise error(name, lineno, f"{described(width)} (as on line {lines[0]})",
                        f"{len(cells)} fields {_shown(cells)}")
        vals = []
        for c in cells:
            if v._NONFINITE_RE.fullmatch(c):
                raise error(name, lineno, "a finite number", v.show(c))
            if not v._FLOAT_RE.fullmatch(c):
                raise error(name, lineno, "a number", v.show(c))
            x = float(c)
            if not abs(x) <= bound:  # also catches an overflow to inf
                raise error(name, lineno, f"a number within +-{bound:g}", v.show(c))
            vals.append(x)
        if len(rows) >= max_rows:
            raise error(name, lineno, f"at most {max_rows:,} rows", "more rows")
        rows.append(vals)
        lines.append(lineno)
    if not rows:
        want = " or ".join(described(w) for w in allowed)
        raise error(name, None, f"at least one row of {want}", "no rows")
    return np.array(rows, dtype=float), np.array(lines, dtype=int)


def read_path(file: str | os.PathLike, dim: int | None = None, *,
              error: type[TableFileError] = TableFileError) -> tuple[np.ndarray, np.ndarray]:
    """Read the CSV of a closed path: rows ``x,y`` or ``x,y,z`` (the contract of
    :func:`modarm.faults.trajectory.read_path_csv`).

    Parameters
    ----------
    file : str or path
    dim : {2, 3} or None
        Required number of coordinates per row (None: the first data row's, 2 or 3).
    error : subclass of TableFileError
        The exception class raised (``PathFileError`` for the trajectory module).

    Returns
    -------
    points : ndarray, shape (P, dim)
    lines : ndarray of int, shape (P,)
        1-based line number of each point (for error messages).
    """
    widths = (2, 3) if dim is None else (int(dim),)
    return read_table(file, widths, columns={2: "x,y", 3: "x,y,z"}, what="CSV path file",
                      error=error)


#: Columns of a points table per task space (``modarm ft-check``, ``template scale``).
POINT_COLUMNS = {
    "position": {3: "x,y,z"},
    "planar-position": {2: "x,y", 3: "x,y,z"},
    "pose": {6: "x,y,z,Xrot,Yrot,Zrot (degrees)"},
    "planar-pose": {3: "x,y,heading (degrees)"},
}


def read_points(file: str | os.PathLike, space: str, *,
                error: type[TableFileError] = TableFileError) -> tuple[np.ndarray, np.ndarray]:
    """Read a table of points for a task space (:data:`POINT_COLUMNS`).

    Returns
    -------
    rows : ndarray, shape (P, c)
        The numbers as read (angles in degrees).
    lines : ndarray of int, shape (P,)
    """
    columns = POINT_COLUMNS[space]
    return read_table(file, tuple(columns), columns=columns, what="CSV points file",
                      error=error)


__all__ = ["POINT_COLUMNS", "read_path", "read_points", "read_table"]
