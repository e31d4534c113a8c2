"""modarm: design modular robot manipulators from task requirements and prove what they can
still do when joints fail (after Paredis & Khosla, *Design of Modular Fault Tolerant
Manipulators*).

Importing modarm has no side effects: no matplotlib, no network, no files written.
"""

from typing import TYPE_CHECKING

from modarm._version import __version__
from modarm.errors import AssemblyError, ModarmError, RequestError, RobotFileError, TaskFileError

if TYPE_CHECKING:  # pragma: no cover
    from modarm.kinematics.dh import DHChain


def __getattr__(name: str):
    """``modarm.DHChain`` on first use: importing modarm (and so starting the ``modarm``
    command, whose first act is to own Ctrl-C) does not wait for numpy and numba."""
    if name == "DHChain":
        from modarm.kinematics.dh import DHChain

        return DHChain
    raise AttributeError(f"module 'modarm' has no attribute {name!r}")


__all__ = [
    "AssemblyError",
    "DHChain",
    "ModarmError",
    "RequestError",
    "RobotFileError",
    "TaskFileError",
    "__version__",
]
