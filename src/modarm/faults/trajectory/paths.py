"""Closed Cartesian paths of the trajectory analysis: reading, checking, resampling (Sec. 5).

A path is the closed polygon through its points (the first point not repeated at the end),
sampled at equal arc length: ``p(alpha_k)``, ``alpha_k = k / NA``.
"""

from __future__ import annotations

import csv
import math

import numpy as np

from modarm.errors import TaskFileError


class PathFileError(TaskFileError):
    """A path file (CSV of ``x,y[,z]`` points of a closed path) is malformed or unusable."""



def read_path_csv(file, dim: int | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Read a CSV path: rows ``x,y`` or ``x,y,z``, optional header row, ``#`` comments.

    Parameters
    ----------
    file : str or path
    dim : {2, 3} or None
        Required number of coordinates per row (None: take the first data row's).

    Returns
    -------
    points : ndarray, shape (P, dim)
    lines : ndarray of int, shape (P,)
        1-based line number of each point (for error messages).

    Raises
    ------
    PathFileError
        Missing file, non-numbers, wrong column count (with the line number).
    """
    name = str(file)
    try:
        with open(file, newline="") as f:
            text = f.read()
    except OSError as exc:
        raise PathFileError(name, None, "a readable CSV path file", exc.strerror or str(exc)) from None
    points, lines = [], []
    for lineno, row in enumerate(csv.reader(text.splitlines()), start=1):
        cells = [c.strip() for c in row]
        if not cells or all(c == "" for c in cells) or cells[0].startswith("#"):
            continue
        if not points and not lines and all(c.lower() in ("x", "y", "z") for c in cells):
            continue  # header
        want = dim if dim is not None else (len(points[0]) if points else None)
        if want is None:
            if len(cells) not in (2, 3):
                raise PathFileError(name, lineno, "2 or 3 numbers x,y[,z]",
                                    f"{len(cells)} fields {','.join(cells)!r}")
        elif len(cells) != want:
            what = "x,y" if want == 2 else "x,y,z"
            raise PathFileError(name, lineno, f"{want} numbers {what}",
                                f"{len(cells)} fields {','.join(cells)!r}")
        try:
            vals = [float(c) for c in cells]
        except ValueError:
            bad = next(c for c in cells if not _is_float(c))
            raise PathFileError(name, lineno, "a number", repr(bad)) from None
        if not all(math.isfinite(v) for v in vals):
            raise PathFileError(name, lineno, "finite numbers", ",".join(cells))
        points.append(vals)
        lines.append(lineno)
    if not points:
        raise PathFileError(name, None, "at least 3 points of a closed path", "no points")
    return np.array(points, dtype=float), np.array(lines, dtype=int)


def _is_float(s: str) -> bool:
    try:
        float(s)
        return True
    except ValueError:
        return False


def check_closed_path(points, lines=None, file: str = "<path>", jump_factor: float = 5.0):
    """Validate the points of a closed path (first point not repeated at the end).

    Parameters
    ----------
    points : array_like, shape (P, d)
    lines : array_like of int, shape (P,), optional
        Line numbers for messages (default 1..P).
    file : str
        File name for messages.
    jump_factor : float
        A step (including the closing step from the last point back to the first) longer
        than ``jump_factor`` times the median step means the path is open or has a jump.

    Raises
    ------
    PathFileError
        Fewer than 3 points, the first point repeated at the end, a zero-length path, the
        closing step or another step too long.
    """
    P = np.asarray(points, dtype=float)
    lines = np.arange(1, len(P) + 1) if lines is None else np.asarray(lines)
    if len(P) < 3:
        raise PathFileError(file, None, "at least 3 points of a closed path", f"{len(P)} point(s)")
    steps = np.linalg.norm(np.roll(P, -1, axis=0) - P, axis=1)  # step k: point k -> k+1 (last: closing)
    scale = max(float(np.max(np.abs(P))), 1.0)
    if steps[-1] <= 1e-12 * scale:
        raise PathFileError(file, int(lines[-1]), "a closed path listing each point once",
                            f"the first point (line {lines[0]}) repeated at the end; drop the last row")
    med = float(np.median(steps))
    if med <= 1e-12 * scale:
        raise PathFileError(file, None, "a path of non-zero length", "all points (nearly) equal")
    k = int(np.argmax(steps))
    if steps[k] > jump_factor * med:
        if k == len(P) - 1:
            raise PathFileError(
                file, int(lines[-1]), "a closed path (the last point next to the first)",
                f"an open path: the closing step to line {lines[0]} is {steps[k] / med:.1f} x "
                f"the median step (limit {jump_factor:g} x)")
        raise PathFileError(file, int(lines[k + 1]), "a continuous path",
                            f"a jump from line {lines[k]} of {steps[k] / med:.1f} x the median step "
                            f"(limit {jump_factor:g} x)")


def resample_closed(points, na: int) -> np.ndarray:
    """``na`` samples of the closed polygon through ``points``, equally spaced in arc length.

    Sample 0 is ``points[0]``; ``alpha_k = k / na``.

    Parameters
    ----------
    points : array_like, shape (P, d)
    na : int

    Returns
    -------
    ndarray, shape (na, d)
    """
    P = np.asarray(points, dtype=float)
    Q = np.vstack([P, P[:1]])
    seg = np.linalg.norm(np.diff(Q, axis=0), axis=1)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    t = np.arange(na) / na * s[-1]
    out = np.empty((na, P.shape[1]))
    for c in range(P.shape[1]):
        out[:, c] = np.interp(t, s, Q[:, c])
    return out
