"""Task files: the paper's format (Fig. 4), TOML and CoBRA JSON, all loading into one frozen Task.

``load_task(path)`` picks the format from the suffix (``.json``: a CoBRA task,
:mod:`modarm.task.cobra_format`; ``.toml``) or the content (a first data line that is a
``[table]`` header or ``key = value`` is TOML; anything else is the paper's format). Every
malformed paper or TOML input raises :class:`modarm.errors.TaskFileError` naming the file,
line, what was expected and what was found; a CoBRA file raises
:class:`~modarm.task.cobra_format.CobraTaskError` naming the file and the JSON path. A CoBRA
task's ``notes`` say what was dropped or is not checked (the command line prints them).
Importing this package loads no numba.
"""

from __future__ import annotations

import os

from modarm.task.cobra_format import CobraTaskError, read_cobra, write_cobra
from modarm.task.model import (
    JOINT_TYPES,
    SHAPES,
    Box,
    Capsule,
    Catalog,
    Cylinder,
    JointModule,
    LinkModule,
    Mesh,
    NamedFrame,
    Requirements,
    Sphere,
    Task,
    TaskOptions,
    TaskPoint,
    WristModule,
)
from modarm.task.paper_format import format_paper, parse_paper, read_paper, write_paper
from modarm.task.tolerance import PoseTolerance, ToleranceBound
from modarm.task.toml_format import format_toml, looks_like_toml, parse_toml, read_toml, write_toml
from modarm.task.validate import read_text, validate_task


def _json_like(text: str) -> bool:
    """A ``.json`` file is a CoBRA task unless its content is plainly another format (a paper
    or TOML task saved under a ``.json`` name): JSON starts with ``{`` or ``[``, or is empty."""
    head = text.lstrip()[:1]
    return head in ("{", "[", "")


def _json_file(file: str) -> bool:
    """:func:`_json_like` of a file's start; a file that cannot be read or decoded is left to
    the CoBRA reader (its errors name the problem)."""
    try:
        with open(file, "rb") as f:
            return _json_like(f.read(4096).decode("utf-8"))
    except (OSError, UnicodeDecodeError):
        return True


def detect_format(path: str | os.PathLike, text: str) -> str:
    """``"cobra"``, ``"toml"`` or ``"paper"`` for a file's name and content (see the package
    docstring)."""
    name = os.fspath(path).lower()
    if name.endswith(".json") and _json_like(text):
        return "cobra"
    if name.endswith(".toml") or looks_like_toml(text):
        return "toml"
    return "paper"


def load_task(path: str | os.PathLike, *, modules=None, **catalog) -> Task:
    """Load a task file in any of the formats into a validated :class:`Task`.

    Parameters
    ----------
    path : str or PathLike
    modules : str or PathLike, optional
        CoBRA tasks only: the module database to design with (``base``, ``end_effector``,
        ``symmetry``, ``max_modules`` may be given too; see
        :func:`~modarm.task.cobra_format.read_cobra`).

    Raises
    ------
    TaskFileError
        Missing file, directory, undecodable or malformed content (with the line).
    CobraTaskError
        A malformed CoBRA task, or one holding what modarm cannot represent (with the JSON
        path).
    """
    file = os.fspath(path)
    if file.lower().endswith(".json") and _json_file(file):
        return read_cobra(file, modules=modules, **catalog)
    if modules is not None or catalog:
        from modarm.errors import RequestError

        raise RequestError(f"{file}: a module database is given with CoBRA (.json) tasks only")
    text = read_text(file)
    if detect_format(file, text) == "toml":
        return parse_toml(text, file)
    return parse_paper(text, file)


__all__ = [
    "JOINT_TYPES", "SHAPES", "Box", "Capsule", "Catalog", "CobraTaskError", "Cylinder",
    "JointModule", "LinkModule", "Mesh", "NamedFrame", "PoseTolerance", "Requirements",
    "Sphere", "Task", "TaskOptions", "TaskPoint", "ToleranceBound", "WristModule",
    "detect_format", "format_paper", "format_toml", "load_task", "parse_paper", "parse_toml",
    "read_cobra", "read_paper", "read_text", "read_toml", "validate_task", "write_cobra",
    "write_paper", "write_toml",
]
