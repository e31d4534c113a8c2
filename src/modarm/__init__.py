"""modarm: design modular robot manipulators from task requirements and prove what they can
still do when joints fail (after Paredis & Khosla, *Design of Modular Fault Tolerant
Manipulators*).

The public API (:mod:`modarm.api`)::

    import modarm

    task = modarm.load_task("examples/paper-fig4.task")
    result = modarm.design(task, seed=1)        # DesignResult: success, status, message, ...
    result.write("design.json")                  # modarm.design/1
    robot = modarm.load_robot("design.json")
    ws = modarm.ftws("template:5dof", grid=31)   # FTWSResult -> modarm.ftws/1

``load_task``, ``load_robot``, ``design``, ``ft_check``, ``ftws``, ``trajectory``, ``sweep``
and the result types load on first use (PEP 562; ``modarm.design`` is the package
:mod:`modarm.design` too, which is callable as :func:`modarm.api.design`): importing modarm has no side effects (no
matplotlib, no network, no files written) and imports neither numpy nor numba, so that the
``modarm`` command owns Ctrl-C from its first line.
"""

from typing import TYPE_CHECKING

from modarm._version import __version__
from modarm.errors import AssemblyError, ModarmError, RequestError, RobotFileError, TaskFileError

if TYPE_CHECKING:  # pragma: no cover
    from modarm.api import design, ft_check, ftws, load_robot, load_task, sweep, trajectory
    from modarm.design.result import DesignResult
    from modarm.faults.results import FTCheckResult, FTTrajectoryResult, FTWSResult
    from modarm.kinematics.dh import DHChain
    from modarm.robot import Robot
    from modarm.scale.sweep import SweepResult

#: public name -> the module that defines it (imported on first use)
_LAZY = {
    "load_task": "modarm.api", "load_robot": "modarm.api", "design": "modarm.design",
    "ft_check": "modarm.api", "ftws": "modarm.api", "trajectory": "modarm.api",
    "sweep": "modarm.api",
    "DesignResult": "modarm.design.result", "FTCheckResult": "modarm.faults.results",
    "FTWSResult": "modarm.faults.results", "FTTrajectoryResult": "modarm.faults.results",
    "SweepResult": "modarm.scale.sweep", "Robot": "modarm.robot",
    "DHChain": "modarm.kinematics.dh",
}


def __getattr__(name: str):
    """The public API on first use (see the module docstring)."""
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module 'modarm' has no attribute {name!r}")
    import importlib

    if name == "design":  # the package is the function too (modarm/design/__init__.py)
        return importlib.import_module(module)
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value
    return value


def __dir__():
    return sorted(set(globals()) | set(_LAZY))


__all__ = [
    "AssemblyError",
    "DHChain",
    "DesignResult",
    "FTCheckResult",
    "FTTrajectoryResult",
    "FTWSResult",
    "ModarmError",
    "RequestError",
    "Robot",
    "RobotFileError",
    "SweepResult",
    "TaskFileError",
    "__version__",
    "design",
    "ft_check",
    "ftws",
    "load_robot",
    "load_task",
    "sweep",
    "trajectory",
]
