"""Data shipped with modarm: the examples, the sample module databases and CoBRA tasks.

The examples are the repository's ``examples/`` folder, shipped in the wheel as
``modarm/data/examples`` (in a clone that path is a symbolic link to ``examples/``, so each
file is in git once). Each example has a short name (:data:`EXAMPLES`), which the command
line accepts wherever it expects a file (``modarm design paper-fig4``; a real file of that
name wins): :func:`example_path`. ``modarm examples`` lists and copies them.

Documents written in the repository's layout name shipped files by their paths there
(``examples/improv-task.toml``, ``../src/modarm/data/modules/IMPROV/modules.json``);
:func:`shipped_file` finds the installed copy of such a path when the path itself is not
there (a wheel install, examples copied elsewhere).

Importing this module reads no file.
"""

from __future__ import annotations

import difflib
from dataclasses import dataclass
from importlib import resources
from pathlib import Path, PurePosixPath


@dataclass(frozen=True)
class Example:
    """A shipped file with a short name.

    Attributes
    ----------
    name : str
        What the command line accepts in place of the file.
    path : str
        Its path under ``modarm/data`` (POSIX separators).
    kind : str
        ``task``, ``points`` (a CSV of task points), ``path`` (a CSV of a closed path),
        ``robot`` (a robot or design file), ``modules`` (a module database).
    description : str
        One line for ``modarm examples``.
    """

    name: str
    path: str
    kind: str
    description: str


#: every named example, in the order ``modarm examples`` lists them
EXAMPLES: tuple[Example, ...] = (
    Example("paper-fig4", "examples/paper-fig4.task", "task",
            "the paper's Fig. 4 task: 7 DOF, 8 points, 5 boxes (paper format)"),
    Example("paper-fig4-toml", "examples/paper-fig4.toml", "task",
            "the same task as TOML, with every option"),
    Example("ft-task", "examples/ft-task.toml", "task",
            "6-DOF pose task for fault tolerant design: 4 points, table, pillar"),
    Example("ft-task-points", "examples/ft-task.points.csv", "points",
            "ft-task's 4 poses as a points CSV (for ft-check)"),
    Example("improv-task", "examples/improv-task.toml", "task",
            "a 6-DOF pose task for TUM's IMPROV kit: 4 poses, one box"),
    Example("improv-task-points", "examples/improv-task.points.csv", "points",
            "improv-task's 4 poses as a points CSV (for ft-check)"),
    Example("improv-task-ft", "examples/improv-task-ft.json", "robot",
            "a 1-fault tolerant 8-DOF IMPROV design of improv-task (a result)"),
    Example("improv-ft-task", "examples/improv-ft-task.toml", "task",
            "2 of improv-task's poses, for a quick fault tolerant design"),
    Example("improv-ft-task-points", "examples/improv-ft-task.points.csv", "points",
            "improv-ft-task's 2 poses as a points CSV (for ft-check)"),
    Example("template5-points", "examples/template5-points.csv", "points",
            "4 positions for Table 3's template (ft-check, template scale)"),
    Example("planar-circle-ok", "examples/paths/planar-circle-ok.csv", "path",
            "a circle a planar 3R follows fault tolerantly (Sec. 5)"),
    Example("planar-circle-impossible", "examples/paths/planar-circle-impossible.csv", "path",
            "a circle with no fault tolerant trajectory for the planar 3R"),
    Example("planar4r-circle-ok", "examples/paths/planar4r-circle-ok.csv", "path",
            "a circle the unit planar 4R follows 2-fault tolerantly (--order 2)"),
    Example("spatial4-robot", "examples/paths/spatial4.robot.json", "robot",
            "a positional spatial 4R (modarm.robot/1) for the spatial paths"),
    Example("spatial4-circle-ok", "examples/paths/spatial4-circle-ok.csv", "path",
            "a circle spatial4-robot follows fault tolerantly"),
    Example("spatial4-circle-impossible", "examples/paths/spatial4-circle-impossible.csv",
            "path", "a circle with no fault tolerant trajectory for spatial4-robot"),
    Example("IMPROV", "modules/IMPROV/modules.json", "modules",
            "TUM's IMPROV module kit: 16 modules, collision meshes (MIT)"),
    Example("geometric_primitive_modules", "modules/geometric_primitive_modules/modules.json",
            "modules", "10 CoBRA modules of primitive shapes (timor-python, MIT)"),
    Example("PTP_1", "tasks/cobra/simple/PTP_1.json", "task",
            "CoBRA point-to-point task (timor-python, MIT)"),
    Example("PTP_3", "tasks/cobra/simple/PTP_3.json", "task",
            "CoBRA task: a milling machine as a 748-triangle mesh (MIT)"),
    Example("PTP_pause", "tasks/cobra/simple/PTP_pause.json", "task",
            "CoBRA point-to-point task with a pause (timor-python, MIT)"),
    Example("Empty", "tasks/cobra/simple/Empty.json", "task",
            "CoBRA's empty task (timor-python, MIT)"),
)

#: the kinds of input a command may ask for, as its error messages name them
KIND_NAMES = {"task": "task file", "points": "CSV points file", "path": "CSV path file",
              "robot": "robot or design file", "modules": "module database"}


def data_root() -> Path:
    """The folder of modarm's shipped data (``modarm/data``)."""
    return Path(str(resources.files("modarm.data")))


def examples_root() -> Path:
    """The folder of the shipped examples (``modarm/data/examples``)."""
    return data_root() / "examples"


def find_example(name: str, kinds=None) -> Example | None:
    """The example called ``name`` (or whose file is ``name`` under ``examples/``, e.g.
    ``paper-fig4.toml``, ``paths/planar-circle-ok.csv``), of one of ``kinds`` (all when
    None); None when there is none."""
    text = str(name).strip().replace("\\", "/")
    for ex in EXAMPLES:
        if kinds is not None and ex.kind not in kinds:
            continue
        rel = ex.path.removeprefix("examples/")
        if text in (ex.name, rel, ex.path) or (ex.path.startswith("examples/")
                                              and text == f"examples/{rel}"):
            return ex
    return None


def example_path(name: str, kinds=None) -> Path | None:
    """The installed path of the example called ``name`` (:func:`find_example`), or None."""
    ex = find_example(name, kinds)
    return None if ex is None else data_root() / ex.path


def close_examples(name: str, kinds=None, n: int = 3) -> list[str]:
    """Up to ``n`` example names close to ``name`` (of ``kinds``), best first."""
    names = [ex.name for ex in EXAMPLES if kinds is None or ex.kind in kinds]
    stem = PurePosixPath(str(name).replace("\\", "/")).name
    for suffix in (".points.csv", ".robot.json", ".task", ".toml", ".csv", ".json"):
        if stem.endswith(suffix):
            stem = stem[: -len(suffix)]
            break
    found = difflib.get_close_matches(stem, names, n=n, cutoff=0.6)
    if len(stem) >= 4:
        found += [x for x in names if stem.lower() in x.lower() and x not in found]
    return found[:n]


def shipped_file(name) -> Path | None:
    """The installed copy of a shipped file named in the repository's layout (a path ending
    in ``src/modarm/data/REL``, or a relative ``examples/REL``) or by its example name;
    None when it is none of these or the copy is not there. Callers use it only for a path that is not
    there itself."""
    text = str(name).replace("\\", "/")
    parts = [p for p in PurePosixPath(text).parts if p not in ("", ".")]
    rel = None
    for k in range(len(parts) - 2):
        if parts[k:k + 3] == ["src", "modarm", "data"]:
            rel = "/".join(parts[k + 3:])
    rest = parts[next((k for k, p in enumerate(parts) if p != ".."), len(parts)):]
    if rel is None and not text.startswith("/") and rest[:1] == ["examples"]:
        rel = "/".join(rest)
    if rel is None or ".." in rel.split("/"):
        ex = find_example(text)
        return None if ex is None else _existing(data_root() / ex.path)
    return _existing(data_root() / rel)


def _existing(path: Path) -> Path | None:
    try:
        return path if path.is_file() else None
    except (OSError, ValueError):
        return None


def paper_fig4_path() -> Path:
    """Path of the paper's Fig. 4 task file (7-DOF example, paper Sec. 2.4)."""
    return examples_root() / "paper-fig4.task"


def ft_task_path() -> Path:
    """Path of the fault tolerant design example (``examples/ft-task.toml``)."""
    return examples_root() / "ft-task.toml"


__all__ = ["EXAMPLES", "KIND_NAMES", "Example", "close_examples", "data_root", "example_path",
           "examples_root", "find_example", "ft_task_path", "paper_fig4_path", "shipped_file"]
