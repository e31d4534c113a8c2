"""Exceptions raised by modarm.

Every error a user can cause is a :class:`ModarmError`; the CLI prints it as one line and
exits with status 2. Programming errors inside modarm are left as ordinary exceptions.
"""

from __future__ import annotations


class ModarmError(Exception):
    """Base class of every user-facing modarm error."""


class TaskFileError(ModarmError, ValueError):
    """A task file (paper format or TOML) is malformed.

    Parameters
    ----------
    file : str
        Path of the file (or ``"<string>"``).
    line : int or None
        1-based line number where the problem is, if it has one.
    expected : str
        What the reader expected there.
    got : str
        What it found.
    """

    def __init__(self, file: str, line: int | None, expected: str, got: str):
        self.file = str(file)
        self.line = line
        self.expected = expected
        self.got = got
        where = f"{self.file}:{line}" if line is not None else self.file
        super().__init__(f"{where}: expected {expected}, got {got}")


class AssemblyError(ModarmError, ValueError):
    """An assembly (Table 1 rows) is malformed or invalid for its catalog or task."""


class RobotFileError(ModarmError, ValueError):
    """A robot description (``modarm.robot/1``, design result, built-in name) is malformed."""


class RequestError(ModarmError, ValueError):
    """A request that cannot be carried out (e.g. fault tolerance order k >= n)."""


class TableFileError(TaskFileError):
    """A CSV table (``ft-check`` points, a ``trajectory`` path) is malformed or too large.

    Same fields and message as :class:`TaskFileError` (``FILE:LINE: expected ..., got ...``).
    """


class OutputError(RequestError):
    """An output that modarm refuses to write (it resolves to an input) or cannot write.

    Parameters
    ----------
    message : str
        The whole one-line message (``OPTION PATH: ...``).
    """
