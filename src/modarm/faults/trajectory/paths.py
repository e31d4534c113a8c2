"""Closed Cartesian paths of the trajectory analysis: reading, checking, resampling (Sec. 5).

A path is the closed polygon through its points (the first point not repeated at the end),
sampled at equal arc length: ``p(alpha_k)``, ``alpha_k = k / NA``.
"""

from __future__ import annotations

import math

import numpy as np

from modarm.errors import TableFileError


class PathFileError(TableFileError):
    """A path file (CSV of ``x,y[,z]`` points of a closed path) is malformed or unusable."""


def read_path_csv(file, dim: int | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Read a CSV path: rows ``x,y`` or ``x,y,z``, optional header row, ``#`` comments.

    The one reader of modarm's CSV tables (:func:`modarm.task.tables.read_path`: binary,
    ragged, non-finite or oversized files are one-line errors with the line).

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
    from modarm.task.tables import read_path

    return read_path(file, dim, error=PathFileError)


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
