"""Shared by every test folder: tests/ itself on the import path, for the oracles kept here
(coal_oracle), and how ``--dist loadgroup`` (``make test``) hands the tests to the workers.

Every test is in an ``xdist_group``: its file's (so a file's tests run on one worker, one
after another, and its module fixtures are computed once, as with ``--dist loadfile``),
unless it names its own (tests/test_readme.py: one group per chain of README steps). The
groups are handed out in collection order (``--no-loadscope-reorder``: xdist's default
hands out the groups with the most tests first, which puts the README's short chains last),
but for :data:`LONG_FIRST`: the groups that take
longest on a fresh machine (benchmarks/RESULTS.md, table ``ci-slowest``) go first, so that
no long group starts last while the other worker has nothing left to do. This is an order,
not a selection: every test runs, with or without xdist.
"""

import sys
from pathlib import Path

import pytest

_HERE = str(Path(__file__).parent)
if _HERE not in sys.path:
    sys.path.insert(0, _HERE)

#: the longest groups, long first (README chains are named by their first step's line; a
#: name that matches no group is harmless, a test checks that each matches one). The first
#: three need different kernel trees, so that the two workers do not compile the same kernels
#: at the same time on a cold cache: in a clean-clone run with readme-line272 and
#: test_recheck_modules first, their first tests took 95-98 s each, for a 68-evaluation
#: IMPROV design and its checks: mostly, it seems, both compiling the IMPROV kernel tree
LONG_FIRST = (
    "tests/design/test_recheck_modules.py",             # IMPROV designs and rechecks
    "readme-line598",                                   # FTWS, FT design, trajectory, 3-D view
    "readme-line461",                                   # Fig. 4 design, library, sweep
    "readme-line272",                                   # kit workflow: IMPROV design, ft-check
    "tests/export/test_cobra_export.py",
    "readme-line323",                                   # IMPROV FT design
    "tests/design_ft/test_ft_design.py",
    "tests/hardening/test_hardening_reproducers.py",
    "tests/geometry/test_mesh.py",
    "tests/design/test_recheck.py",
)


def group_of(item) -> str:
    """The item's xdist group (the name its mark gives, else its file)."""
    mark = item.get_closest_marker("xdist_group")
    if mark is not None:
        return str(mark.args[0] if mark.args else mark.kwargs.get("name", "default"))
    return item.nodeid.split("::")[0]


@pytest.hookimpl(tryfirst=True)
def pytest_collection_modifyitems(config, items):
    for item in items:
        if item.get_closest_marker("xdist_group") is None:
            item.add_marker(pytest.mark.xdist_group(group_of(item)))
    rank = {g: k for k, g in enumerate(LONG_FIRST)}
    # a stable sort: within a group, and among the other groups, the collection order stays
    items.sort(key=lambda it: rank.get(group_of(it), len(LONG_FIRST)))
