"""Task files: the paper's format (Fig. 4) and TOML, both loading into one frozen Task.

``load_task(path)`` picks the format from the suffix (``.toml``) or the content (a first data
line that is a ``[table]`` header or ``key = value`` is TOML; anything else is the paper's
format). Every malformed input raises :class:`modarm.errors.TaskFileError` naming the file,
line, what was expected and what was found. Importing this package loads no numba.
"""

from __future__ import annotations

import os

from modarm.task.model import (
    JOINT_TYPES,
    Box,
    Catalog,
    JointModule,
    LinkModule,
    Task,
    TaskOptions,
    TaskPoint,
    WristModule,
)
from modarm.task.paper_format import format_paper, parse_paper, read_paper, write_paper
from modarm.task.toml_format import format_toml, looks_like_toml, parse_toml, read_toml, write_toml
from modarm.task.validate import read_text, validate_task


def detect_format(path: str | os.PathLike, text: str) -> str:
    """``"toml"`` or ``"paper"`` for a file's name and content (see the package docstring)."""
    if os.fspath(path).lower().endswith(".toml") or looks_like_toml(text):
        return "toml"
    return "paper"


def load_task(path: str | os.PathLike) -> Task:
    """Load a task file in either format into a validated :class:`Task`.

    Parameters
    ----------
    path : str or PathLike

    Raises
    ------
    TaskFileError
        Missing file, directory, undecodable or malformed content (with the line).
    """
    file = os.fspath(path)
    text = read_text(file)
    if detect_format(file, text) == "toml":
        return parse_toml(text, file)
    return parse_paper(text, file)


__all__ = [
    "JOINT_TYPES", "Box", "Catalog", "JointModule", "LinkModule", "Task", "TaskOptions",
    "TaskPoint", "WristModule", "detect_format", "format_paper", "format_toml", "load_task",
    "parse_paper", "parse_toml", "read_paper", "read_text", "read_toml", "validate_task",
    "write_paper", "write_toml",
]
