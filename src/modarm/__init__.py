"""modarm: design modular robot manipulators from task requirements and prove what they can
still do when joints fail (after Paredis & Khosla, *Design of Modular Fault Tolerant
Manipulators*).

Importing modarm has no side effects: no matplotlib, no network, no files written.
"""

from modarm._version import __version__
from modarm.errors import AssemblyError, ModarmError, RequestError, RobotFileError, TaskFileError
from modarm.kinematics.dh import DHChain

__all__ = [
    "AssemblyError",
    "DHChain",
    "ModarmError",
    "RequestError",
    "RobotFileError",
    "TaskFileError",
    "__version__",
]
