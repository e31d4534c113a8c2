"""Data shipped with modarm: the paper's Fig. 4 task and the fault tolerant design example."""

from __future__ import annotations

from importlib import resources
from pathlib import Path


def paper_fig4_path() -> Path:
    """Path of the paper's Fig. 4 task file (7-DOF example, paper Sec. 2.4)."""
    return Path(str(resources.files("modarm.data") / "paper-fig4.task"))


def ft_task_path() -> Path:
    """Path of the fault tolerant design example (``examples/ft-task.toml``)."""
    return Path(str(resources.files("modarm.data") / "ft-task.toml"))
