"""Design search (paper Sec. 2): the penalty of Eqs. 3-5, simulated annealing (Eq. 2) and the
search over assemblies that wires them together.

- :func:`anneal` (generic, knows nothing of robots; every early stop in one :class:`Stop`)
  -> :class:`AnnealResult`
- :class:`PenaltyModel` / :func:`assembly_penalty` -> :class:`Breakdown` (per point and requirement)
- :class:`MoveSpace` (valid random starts and one-field neighbour moves)
- :func:`design` -> :class:`DesignResult` (:mod:`modarm.design.result`: ``to_dict()`` is
  ``modarm.design/1``)

The names are loaded lazily, so that ``modarm --help`` (which imports
:mod:`modarm.design.commands`) does not import numba.

``modarm.design`` is also the public function of :mod:`modarm.api`: the package is callable,
``modarm.design(task, seed=1)`` is :func:`modarm.api.design` (the package and the API name
coincide, and Python binds a loaded subpackage to its parent's attribute).
"""

from __future__ import annotations

import importlib
import sys
import types

_NAMES = {
    "AnnealResult": "annealing", "Geometric": "annealing", "Stop": "annealing",
    "anneal": "annealing",
    "MoveSpace": "moves",
    "REQUIREMENTS": "penalty", "Breakdown": "penalty", "PenaltyModel": "penalty",
    "Settings": "penalty", "isotropy_measure": "penalty", "isotropy_penalty": "penalty",
    "limit_penalty": "penalty", "obstacle_penalty": "penalty", "assembly_penalty": "penalty",
    "reach_penalty": "penalty",
    "DesignResult": "result", "SearchOptions": "search", "design": "search",
    "run_chain": "search",
}

__all__ = [
    "REQUIREMENTS",
    "AnnealResult",
    "Breakdown",
    "DesignResult",
    "Geometric",
    "MoveSpace",
    "PenaltyModel",
    "SearchOptions",
    "Settings",
    "Stop",
    "anneal",
    "assembly_penalty",
    "design",
    "isotropy_measure",
    "isotropy_penalty",
    "limit_penalty",
    "obstacle_penalty",
    "reach_penalty",
    "run_chain",
]


class _CallablePackage(types.ModuleType):
    """The ``modarm.design`` package, callable as the API function ``modarm.design``."""

    def __call__(self, *args, **kwargs):
        """:func:`modarm.api.design` (see its docstring)."""
        from modarm.api import design

        return design(*args, **kwargs)


sys.modules[__name__].__class__ = _CallablePackage


def __getattr__(name):
    if name in _NAMES:
        return getattr(importlib.import_module(f"modarm.design.{_NAMES[name]}"), name)
    raise AttributeError(f"module 'modarm.design' has no attribute {name!r}")


def __dir__():
    return __all__
